// The wet model applied to the DEM state: bridge forces, liquid transfer, spray (SPEC §3-5).
//
// Order within a step (System::step): kick, drift, neighbour update, contact forces, bridge forces
// (wet_forces), kick, then wet_transfer: ruptured bridges return their liquid, contacts exchange liquid
// (absorption, dissolution) and form bridges, pores take up liquid (Washburn), masses are updated, absorbed
// droplets and dissolved binder are removed, and the nozzles insert droplets. Transfers run serially in
// pair-list order, so results do not depend on the thread count.
#include <algorithm>
#include <cmath>
#include <sstream>

#include <omp.h>

#include "granulate/dem/binder_solution.hpp"
#include "granulate/dem/bridge.hpp"
#include "granulate/dem/random.hpp"
#include "granulate/dem/system.hpp"

namespace granulate::dem {

namespace {
double conc(double w, double b) { return w + b > 0 ? b / (w + b) : 0.0; }
}  // namespace

int WetModel::viscosity_class(std::size_t i) const {
  const double ext = L.ew[i] + L.eb[i];
  if (ext <= 0) return 2;
  return binder::viscosity(L.eb[i] / ext) >= liq.high_viscosity ? 0 : 1;
}

void System::wet_update_mass(std::size_t i) {
  const WetMaterial& wm = wet.mat[std::size_t(p.mat[i])];
  const LiquidState& L = wet.L;
  double m = p.m[i];
  switch (wm.kind) {
    case Kind::Api: m = L.solid[i] + L.ew[i] + L.eb[i] + L.iw[i] + L.ib[i]; break;
    case Kind::Binder:
      m = L.solid[i];
      p.r[i] = sphere_radius(m, wm.density);
      break;
    case Kind::Droplet:
      m = L.ew[i] + L.eb[i];
      p.r[i] = sphere_radius(m, wet.liq.density);
      break;
    case Kind::Solid: return;
  }
  if (!(m > 0)) return;  // removed by the caller
  p.m[i] = m;
  p.inv_m[i] = 1 / m;
  p.inv_I[i] = 1 / (0.4 * m * p.r[i] * p.r[i]);
}

void System::wet_build_incidence() {
  const std::size_t n = p.size();
  wet.inc_offset.assign(n + 1, 0);
  for (const Bridge& b : wet.bridges) {
    ++wet.inc_offset[std::size_t(b.i) + 1];
    if (b.j >= 0) ++wet.inc_offset[std::size_t(b.j) + 1];
  }
  for (std::size_t k = 0; k < n; ++k) wet.inc_offset[k + 1] += wet.inc_offset[k];
  wet.incidence.assign(wet.inc_offset[n], 0);
  std::vector<int> fill(wet.inc_offset.begin(), wet.inc_offset.end() - 1);
  for (std::size_t q = 0; q < wet.bridges.size(); ++q) {
    const Bridge& b = wet.bridges[q];
    wet.incidence[fill[b.i]++] = int(q << 1);
    if (b.j >= 0) wet.incidence[fill[b.j]++] = int(q << 1) | 1;
  }
  for (std::size_t k = 0; k < n; ++k) wet.L.bridges[k] = wet.inc_offset[k + 1] - wet.inc_offset[k];
  wet.incidence_stale = false;
}

bool System::wet_wall_gap(std::size_t i, int wall, double reach, double& gap, Vec3& normal, Vec3& point, Vec3& wall_velocity) const {
  // Query the wall with the radius inflated by `reach`: an overlap delta' of the inflated sphere means a gap
  // of reach - delta' for the real one. The deepest feature of that wall is the bridge's footing.
  WallContactList wl;
  wall_contacts(wall, p.x[i], p.r[i] + reach, wl);
  int best = -1;
  for (int c = 0; c < wl.n; ++c)
    if (best < 0 || wl.items[c].delta > wl.items[best].delta) best = c;
  if (best < 0) return false;
  gap = reach - wl.items[best].delta;
  normal = wl.items[best].normal;
  point = wl.items[best].point;
  wall_velocity = wl.items[best].wall_velocity;
  return true;
}

void System::wet_forces() {
  if (!wet.enabled) return;
  const double t0 = omp_get_wtime();
  if (wet.incidence_stale) wet_build_incidence();
  const LiquidParams& lq = wet.liq;
  const std::size_t nb = wet.bridges.size();
  long long limited = 0;
  auto release = [](Bridge& b) {  // beyond its rupture distance: no force, ruptured by wet_transfer
    b.broken = 1;
    b.fi = b.ti = b.tj = Vec3{};
    b.fcap = b.ca = 0;
  };
#pragma omp parallel for schedule(static) if (nb >= kMinParallel) reduction(+ : limited)
  for (std::size_t q = 0; q < nb; ++q) {
    Bridge& b = wet.bridges[q];
    const std::size_t i = std::size_t(b.i);
    Vec3 nrm, arm_i, vrel;
    double S, Rs, ms;
    Vec3 arm_j{};
    const double V = b.volume(lq.density);
    if (b.j >= 0) {
      const std::size_t j = std::size_t(b.j);
      const Vec3 d = p.x[i] - p.x[j];
      const double dist = norm(d);
      nrm = d / dist;
      S = dist - p.r[i] - p.r[j];
      Rs = bridge::reduced_radius(p.r[i], p.r[j]);
      ms = p.m[i] * p.m[j] / (p.m[i] + p.m[j]);
      // Arms to the middle of the gap (or of the overlap).
      arm_i = nrm * -(p.r[i] + 0.5 * S);
      arm_j = nrm * (p.r[j] + 0.5 * S);
      vrel = p.v[i] + cross(p.w[i], arm_i) - p.v[j] - cross(p.w[j], arm_j);
    } else {
      Vec3 pt, vw;
      if (!wet_wall_gap(i, -1 - b.j, b.rupture, S, nrm, pt, vw)) {  // no wall feature within reach
        b.gap = b.rupture;
        release(b);
        continue;
      }
      Rs = p.r[i];
      ms = p.m[i];
      arm_i = nrm * -(p.r[i] + 0.5 * S);
      vrel = p.v[i] + cross(p.w[i], arm_i) - vw;
    }
    b.gap = S;
    if (S > b.rupture) {
      release(b);
      continue;
    }
    const double fcap = b.j >= 0 ? bridge::capillary_pp(p.r[i], p.r[b.j], b.gamma, lq.theta, V, S)
                                 : (lq.wall_rabinovich ? bridge::capillary_pw_rabinovich(Rs, b.gamma, lq.theta, V, S)
                                                       : bridge::capillary_pw(Rs, b.gamma, lq.theta, V, S));
    Vec3 F = nrm * -fcap;  // attractive: pulls i towards the partner
    Vec3 Ft{};
    const double U = norm(vrel);
    b.ca = bridge::capillary_number(b.mu, U, b.gamma);
    if (lq.viscous && b.ca >= lq.ca_switch) {
      // Viscous forces, treated implicitly in the pair's relative velocity: a damper c acting on the
      // reduced mass m* over dt gives c / (1 + c dt / m*) (backward Euler), stable for any c; it equals c
      // where the explicit step is accurate (c dt << m*). The tangential reduced mass includes rotation
      // (2/7 m* for solid spheres rolling at the contact).
      const double vn = dot(vrel, nrm);
      const Vec3 vt = vrel - nrm * vn;
      const double cn = bridge::normal_damping(b.mu, Rs, S), ct = bridge::tangential_damping(b.mu, Rs, S);
      const double mt = 2.0 / 7.0 * ms;
      if (cn * dt > ms || ct * dt > mt) ++limited;
      F -= nrm * (cn / (1 + cn * dt / ms) * vn);
      Ft = vt * -(ct / (1 + ct * dt / mt));
    }
    b.fcap = fcap;
    b.fi = F + Ft;
    b.ti = cross(arm_i, Ft);
    b.tj = cross(arm_j, -Ft);
    b.broken = 0;
  }
  wet.implicit_limited += limited;
  // Gather per particle in ascending bridge order (thread-count independent sums).
  const std::size_t n = p.size();
#pragma omp parallel for schedule(static) if (n >= kMinParallel)
  for (std::size_t k = 0; k < n; ++k) {
    Vec3 F{}, T{};
    for (int e = wet.inc_offset[k]; e < wet.inc_offset[k + 1]; ++e) {
      const int code = wet.incidence[e];
      const Bridge& b = wet.bridges[std::size_t(code >> 1)];
      if (code & 1) { F -= b.fi; T += b.tj; }
      else { F += b.fi; T += b.ti; }
    }
    p.f[k] += F;
    p.t[k] += T;
  }
  wet.timers.bridges += omp_get_wtime() - t0;
}

void System::wet_transfer() {
  if (!wet.enabled) return;
  const double t0 = omp_get_wtime();
  LiquidState& L = wet.L;
  const LiquidParams& lq = wet.liq;
  const std::size_t n = p.size();
  std::vector<char>& changed = wet.changed;  // mass / radius to update (member scratch: no allocation per step)
  changed.assign(n, 0);
  bool bridges_changed = false;
  // ---- 1. ruptured bridges return their liquid to each side ------------------------------------------
  {
    std::size_t k = 0;
    for (std::size_t q = 0; q < wet.bridges.size(); ++q) {
      Bridge& b = wet.bridges[q];
      if (!b.broken) {
        wet.bridges[k++] = b;
        continue;
      }
      L.take_back(b);
      changed[b.i] = 1;
      if (b.j >= 0) changed[b.j] = 1;
      ++wet.bridges_ruptured;
      bridges_changed = true;
    }
    wet.bridges.resize(k);
  }
  // ---- 2. contacts: absorption, dissolution, bridge formation ----------------------------------------
  // Existing bridges, to find whether a contact (c >= 0) or a wall (c = -1 - wall) already has one: the
  // bridge incidence of a (few per particle).
  if (bridges_changed || wet.incidence_stale) wet_build_incidence();
  auto has_bridge = [&](int a, int c) {
    for (int e = wet.inc_offset[a]; e < wet.inc_offset[a + 1]; ++e) {
      const Bridge& b = wet.bridges[std::size_t(wet.incidence[e] >> 1)];
      if ((b.i == a && b.j == c) || (b.i == c && b.j == a)) return true;
    }
    return false;
  };
  std::vector<char>& dead = wet.dead;
  dead.assign(n, 0);
  // A particle that disappears (droplet absorbed, binder dissolved) must also take its contact forces out
  // of its partners' forces, which the next half kick would otherwise apply without the reaction.
  auto unforce = [&](std::size_t c) {
    for (int e = list.inc_offset[c]; e < list.inc_offset[c + 1]; ++e) {
      const int code = list.incidence[e], q = code >> 1;
      if (!list.active[q]) continue;
      if (code & 1) {  // c is the second member; the partner is the first
        const std::size_t first = std::size_t(std::upper_bound(list.offset.begin(), list.offset.end(), q) - list.offset.begin() - 1);
        p.f[first] -= list.f_i[q];
        p.t[first] -= list.t_i[q];
      } else {
        const std::size_t second = std::size_t(list.j[q]);
        p.f[second] += list.f_i[q];
        p.t[second] -= list.t_j[q];
      }
    }
  };
  auto room_of = [&](std::size_t a) {  // liquid an API can still take (retention limit), kg
    const double held = L.ew[a] + L.eb[a] + L.iw[a] + L.ib[a] + L.bridged[a];
    return wet.mat[std::size_t(p.mat[a])].max_retention * L.solid[a] - held;
  };
  auto dissolve = [&](std::size_t holder, std::size_t binder_p) {
    double gain = binder::dissolved_mass(L.ew[holder], L.eb[holder], lq.c_sat, lq.k_diss, dt, L.solid[binder_p]);
    if (gain <= 0) return;
    // A crumb below the stable radius dissolves whole into this liquid (slightly past saturation).
    const WetMaterial& bm = wet.mat[std::size_t(p.mat[binder_p])];
    if (sphere_radius(L.solid[binder_p] - gain, bm.density) < bm.min_radius) gain = L.solid[binder_p];
    L.eb[holder] += gain;
    L.solid[binder_p] -= gain;
    changed[holder] = changed[binder_p] = 1;
  };
  std::vector<Bridge>& formed = wet.formed;
  formed.clear();
  // Contacts that began in this step (System::contact_events, ordered by (i, j) as this loop is): a
  // cursor walks them alongside.
  const std::vector<ContactEvent>& began = contact_events;
  std::size_t cursor = 0;
  auto just_began = [&](std::size_t i, std::size_t k) {
    while (cursor < began.size() && (std::size_t(began[cursor].i) < i || (std::size_t(began[cursor].i) == i && std::size_t(began[cursor].j) < k)))
      ++cursor;
    return cursor < began.size() && std::size_t(began[cursor].i) == i && std::size_t(began[cursor].j) == k;
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (dead[i]) continue;
    const Kind ki = wet.kind(p.mat[i]);
    for (int q = list.offset[i]; q < list.offset[i + 1]; ++q) {
      if (!list.active[q]) continue;
      const std::size_t k = std::size_t(list.j[q]);
      if (dead[k] || dead[i]) continue;
      const Kind kk = wet.kind(p.mat[k]);
      std::size_t a = i, c = k;  // ordered so that kind(a) <= kind(c)
      Kind ka = ki, kc = kk;
      if (ka > kc) { std::swap(a, c); std::swap(ka, kc); }
      if (ka == Kind::Api && kc == Kind::Droplet) {
        // Absorption up to the retention limit; the API takes the droplet's momentum with its liquid.
        const double room = room_of(a), md = L.ew[c] + L.eb[c];
        if (room <= 0 || md <= 0) {  // saturated: the contact force bounces the droplet
          if (just_began(i, k)) ++wet.bounced;
          continue;
        }
        double take = std::min(room, md);
        // What would be left must stay large enough for the time step (WetMaterial::min_radius): else the
        // API takes all of it, a little above its retention limit (counted in the balances as any liquid).
        if (sphere_radius(md - take, lq.density) < wet.mat[std::size_t(p.mat[c])].min_radius) take = md;
        const double f = take / md;
        const double dw = L.ew[c] * f, db = L.eb[c] * f;
        p.v[a] = (p.v[a] * p.m[a] + p.v[c] * take) / (p.m[a] + take);
        L.ew[a] += dw;
        L.eb[a] += db;
        L.ew[c] -= dw;
        L.eb[c] -= db;
        changed[a] = changed[c] = 1;
        if (f >= 1 - 1e-12) {
          L.ew[c] = L.eb[c] = 0;
          dead[c] = 1;
          unforce(c);
          ++wet.absorbed;
        }
      } else if (ka == Kind::Api && kc == Kind::Api) {
        // (each listed pair is visited once per step, so a bridge formed this step cannot be formed twice)
        if (L.ew[a] + L.eb[a] <= 0 || L.ew[c] + L.eb[c] <= 0 || has_bridge(int(a), int(c))) continue;
        // Shi & McCarthy volume from each side's external liquid; the bridge liquid's viscosity and surface
        // tension are the volume-weighted means of the two sides' (SPEC §4).
        const double La = L.ew[a] + L.eb[a], Lc = L.ew[c] + L.eb[c];
        const double sa = bridge::volume_share(La, p.r[a], p.r[c]) / La, sc = bridge::volume_share(Lc, p.r[c], p.r[a]) / Lc;
        Bridge b;
        b.i = int(a);
        b.j = int(c);
        b.wi = L.ew[a] * sa; b.bi = L.eb[a] * sa;
        b.wj = L.ew[c] * sc; b.bj = L.eb[c] * sc;
        const double va = b.wi + b.bi, vc = b.wj + b.bj, ca = conc(L.ew[a], L.eb[a]), cc = conc(L.ew[c], L.eb[c]);
        b.mu = (va * binder::viscosity(ca) + vc * binder::viscosity(cc)) / (va + vc);
        b.gamma = (va * binder::surface_tension(ca) + vc * binder::surface_tension(cc)) / (va + vc);
        b.rupture = bridge::rupture_distance(b.volume(lq.density), lq.theta);
        L.ew[a] -= b.wi; L.eb[a] -= b.bi; L.bridged[a] += va;
        L.ew[c] -= b.wj; L.eb[c] -= b.bj; L.bridged[c] += vc;
        changed[a] = changed[c] = 1;
        formed.push_back(b);
      } else if (ka == Kind::Api && kc == Kind::Binder) {
        // Dissolution by an unsaturated liquid (an API's external liquid, or a droplet below); dry or
        // saturated liquid takes nothing (binder::dissolved_mass).
        dissolve(a, c);
      } else if (ka == Kind::Binder && kc == Kind::Droplet) {
        dissolve(c, a);
      }
    }
  }
  // Wall bridges: a wet API touching a wall without a bridge to it forms one with half its external liquid.
  for (std::size_t i = 0; i < n; ++i) {
    if (dead[i] || wet.kind(p.mat[i]) != Kind::Api || L.ew[i] + L.eb[i] <= 0) continue;
    const int* hw = &wall_hist.wall[i * WallHistory::kSlots];
    for (int s = 0; s < WallHistory::kSlots && hw[s] >= 0; ++s) {
      const int w = hw[s];
      // A mesh may touch the particle with several features (slots): one bridge per wall.
      bool exists = has_bridge(int(i), -1 - w);
      for (const Bridge& b : formed) exists |= b.i == int(i) && b.j == -1 - w;
      if (exists || L.ew[i] + L.eb[i] <= 0) continue;
      const double Li = L.ew[i] + L.eb[i], sh = bridge::wall_volume_share(Li) / Li;
      Bridge b;
      b.i = int(i);
      b.j = -1 - w;
      b.wi = L.ew[i] * sh;
      b.bi = L.eb[i] * sh;
      const double c = conc(L.ew[i], L.eb[i]);
      b.mu = binder::viscosity(c);
      b.gamma = binder::surface_tension(c);
      b.rupture = bridge::rupture_distance(b.volume(lq.density), lq.theta);
      L.ew[i] -= b.wi;
      L.eb[i] -= b.bi;
      L.bridged[i] += b.wi + b.bi;
      changed[i] = 1;
      formed.push_back(b);
    }
  }
  if (!formed.empty()) {
    for (Bridge& b : formed) b.formed_at = time;
    wet.bridges_formed += (long long)formed.size();
    wet.bridges.insert(wet.bridges.end(), formed.begin(), formed.end());
    bridges_changed = true;
  }
  // ---- 3. Washburn penetration: external -> internal liquid, limited by the pores -------------------
#pragma omp parallel for schedule(static) if (n >= kMinParallel)
  for (std::size_t i = 0; i < n; ++i) {
    const WetMaterial& wm = wet.mat[std::size_t(p.mat[i])];
    if (wm.kind != Kind::Api || wm.washburn <= 0) continue;
    const double ext = L.ew[i] + L.eb[i];
    if (ext <= 0) continue;
    const double pore = wm.porosity * 4.0 / 3.0 * M_PI * p.r[i] * p.r[i] * p.r[i] * lq.density - (L.iw[i] + L.ib[i]);
    if (pore <= 0) continue;
    const double c = L.eb[i] / ext;
    const double K = binder::washburn_rate_constant(wm.washburn, lq.density, binder::surface_tension(c), lq.theta, binder::viscosity(c));
    const double dw = binder::washburn_uptake(L.iw[i] + L.ib[i], K, dt, ext, pore);
    if (dw <= 0) continue;
    const double f = dw / ext;
    const double w = L.ew[i] * f, b = L.eb[i] * f;
    L.ew[i] -= w;
    L.eb[i] -= b;
    L.iw[i] += w;
    L.ib[i] += b;
    // (mass unchanged: liquid moves inside the particle)
  }
  // ---- 4. masses and radii; fully dissolved binder and absorbed droplets leave -----------------------
  bool any_dead = false;
  for (std::size_t i = 0; i < n; ++i) {
    if (!changed[i] || dead[i]) continue;
    const Kind k = wet.kind(p.mat[i]);
    if (k == Kind::Binder && L.solid[i] <= 0) {  // dissolved whole (see dissolve)
      dead[i] = 1;
      unforce(i);
      ++wet.dissolved_particles;
      continue;
    }
    wet_update_mass(i);
  }
  for (std::size_t i = 0; i < n; ++i) any_dead |= dead[i] != 0;
  if (bridges_changed) wet.incidence_stale = true;
  if (any_dead) {
    std::vector<char> keep(n);
    for (std::size_t i = 0; i < n; ++i) keep[i] = !dead[i];
    wet_remove(keep);
  }
  wet.timers.transfer += omp_get_wtime() - t0;
  wet_spray();
}

void System::wet_remove(const std::vector<char>& keep) {
  // Bridges of removed particles are ruptured first: the partner gets its liquid back; what the removed
  // particle gave goes with it. Liquid on particles that leave is counted as lost (balances close).
  LiquidState& L = wet.L;
  const std::size_t n = p.size();
  std::vector<Bridge> kept;
  for (const Bridge& b : wet.bridges) {
    const bool gi = !keep[b.i], gj = b.j >= 0 && !keep[b.j];
    if (!gi && !gj) {
      kept.push_back(b);
      continue;
    }
    L.take_back(b);
    if (!gi) wet_update_mass(std::size_t(b.i));
    if (b.j >= 0 && !gj) wet_update_mass(std::size_t(b.j));
    ++wet.bridges_ruptured;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (keep[i]) continue;
    wet.water_lost += L.ew[i] + L.iw[i];
    wet.binder_lost += L.eb[i] + L.ib[i];
    if (wet.kind(p.mat[i]) == Kind::Binder) wet.binder_lost += L.solid[i];
  }
  const std::vector<int> map = p.compact(keep);
  L.compact(keep);
  for (Bridge& b : kept) {  // compaction keeps the order of slots, so i < j still holds
    b.i = map[b.i];
    if (b.j >= 0) b.j = map[b.j];
  }
  wet.bridges = std::move(kept);
  for (ContactEvent& e : contact_events) {  // observers read the events after the step
    e.i = map[std::size_t(e.i)];
    e.j = map[std::size_t(e.j)];
  }
  list.remap(map);
  wall_hist.compact(map, p.size());
  wet.incidence_stale = true;
  force_rebuild_ = true;
}

void System::wet_spray() {
  if (wet.nozzles.empty()) return;
  const double t0 = omp_get_wtime();
  bool added = false;
  for (Nozzle& nz : wet.nozzles) {
    if (time < nz.start || time < nz.next_insert) continue;
    // Droplets are inserted in batches every insert_interval (each insertion rebuilds the pair list):
    // at an insertion the inserted mass is within one droplet of rate x time.
    nz.next_insert = time + nz.insert_interval;
    const double due = nz.rate * (std::min(time, nz.stop) - nz.start);
    // Insert while a whole droplet is owed; a droplet that finds no free place waits for the next step.
    while (due - nz.inserted_mass >= nz.droplet_mass) {
      // Orthonormal frame around the spray direction.
      const Vec3 d = nz.direction;
      const Vec3 a = std::fabs(d.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
      const Vec3 e1 = normalized(cross(d, a)), e2 = cross(d, e1);
      bool placed = false;
      for (int tries = 0; tries < 20 && !placed; ++tries) {
        const double rho = nz.spray_radius * std::sqrt(uniform01(nz.rng)), phi = 2 * M_PI * uniform01(nz.rng);
        const Vec3 x = nz.position + e1 * (rho * std::cos(phi)) + e2 * (rho * std::sin(phi));
        const double r = nz.droplet_radius;
        bool free = true;
        for (std::size_t k = 0; k < p.size() && free; ++k) {
          const double s = r + p.r[k];
          if (norm2(p.x[k] - x) < s * s) free = false;
        }
        // nor into a wall (a nozzle disc reaching into the bowl wall or the impeller)
        if (!free || touches_wall(x, r)) continue;
        // Direction uniform in the cone's solid angle.
        const double ct = 1 - uniform01(nz.rng) * (1 - std::cos(nz.half_angle)), st = std::sqrt(std::max(0.0, 1 - ct * ct));
        const double psi = 2 * M_PI * uniform01(nz.rng);
        const Vec3 dir = d * ct + e1 * (st * std::cos(psi)) + e2 * (st * std::sin(psi));
        p.add(next_id++, nz.material, r, wet.liq.density, x, dir * nz.speed, {});
        p.f.back() = gravity * p.m.back();
        wet.L.add(0, nz.droplet_mass * (1 - nz.concentration), nz.droplet_mass * nz.concentration);
        nz.inserted_mass += nz.droplet_mass;
        ++nz.inserted;
        placed = added = true;
      }
      if (!placed) {
        ++nz.deferred;
        break;
      }
    }
  }
  if (added) {
    wall_hist.resize_keep(p.size());
    wet.incidence_stale = true;
    force_rebuild_ = true;
  }
  wet.timers.spray += omp_get_wtime() - t0;
}

WetBalance System::wet_balance() const {
  WetBalance b;
  if (!wet.enabled) return b;
  const LiquidState& L = wet.L;
  for (const Nozzle& nz : wet.nozzles) {
    b.water_sprayed += nz.inserted_mass * (1 - nz.concentration);
    b.binder_sprayed += nz.inserted_mass * nz.concentration;
  }
  for (std::size_t i = 0; i < p.size(); ++i) {
    switch (wet.kind(p.mat[i])) {
      case Kind::Droplet: b.water_droplets += L.ew[i]; b.binder_droplets += L.eb[i]; break;
      case Kind::Binder: b.binder_powder += L.solid[i]; [[fallthrough]];
      default:
        b.water_external += L.ew[i];
        b.water_internal += L.iw[i];
        b.binder_external += L.eb[i];
        b.binder_internal += L.ib[i];
    }
  }
  for (const Bridge& br : wet.bridges) {
    b.water_bridges += br.wi + br.wj;
    b.binder_bridges += br.bi + br.bj;
  }
  b.water_lost = wet.water_lost;
  b.binder_lost = wet.binder_lost;
  b.binder_initial = wet.binder_initial;
  const double w_in = b.water_sprayed + wet.water_initial;
  const double w_now = b.water_droplets + b.water_external + b.water_internal + b.water_bridges + b.water_lost;
  const double b_in = b.binder_sprayed + b.binder_initial;
  const double b_now = b.binder_powder + b.binder_droplets + b.binder_external + b.binder_internal + b.binder_bridges + b.binder_lost;
  b.water_error = w_in > 0 ? w_now / w_in - 1 : w_now;
  b.binder_error = b_in > 0 ? b_now / b_in - 1 : b_now;
  return b;
}

}  // namespace granulate::dem
