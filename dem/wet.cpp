// The wet model applied to the DEM state: bridge forces, liquid transfer, spray (SPEC §3-5).
//
// Order within a step (System::step): kick, drift, neighbour update, contact forces, bridge forces
// (WetModel::bridge_forces), kick, then WetModel::transfer: ruptured bridges return their liquid, contacts
// exchange liquid (absorption, dissolution) and form bridges, pores take up liquid (Washburn), masses are
// updated; the engine removes absorbed droplets and dissolved binder (release_removed, compact) and the
// nozzles insert droplets (spray). Transfers run serially in pair-list order, so results do not depend on
// the thread count. The physics of every term is a pure function of wet_terms.hpp.
#include <algorithm>
#include <cmath>
#include <limits>

#include <omp.h>

#include "granulate/dem/binder_solution.hpp"
#include "granulate/dem/bridge.hpp"
#include "granulate/dem/bridge_batch.hpp"
#include "granulate/dem/random.hpp"
#include "granulate/dem/system.hpp"
#include "granulate/dem/thread_parts.hpp"
#include "granulate/dem/wet_terms.hpp"

namespace granulate::dem {

int WetModel::viscosity_class(std::size_t i) const {
  const double ext = L.ew[i] + L.eb[i];
  if (ext <= 0) return 2;
  return binder::viscosity(L.eb[i] / ext) >= liq.high_viscosity ? 0 : 1;
}

void WetModel::update_mass(Particles& p, std::size_t i) const {
  const WetMaterial& wm = mat[std::size_t(p.mat[i])];
  double m = p.m[i];
  switch (wm.kind) {
    case Kind::Api: m = L.solid[i] + L.ew[i] + L.eb[i] + L.iw[i] + L.ib[i]; break;
    case Kind::Binder:
      m = L.solid[i];
      p.r[i] = wet::sphere_radius(m, wm.density);
      break;
    case Kind::Droplet:
      m = L.ew[i] + L.eb[i];
      p.r[i] = wet::sphere_radius(m, liq.density);
      break;
    case Kind::Solid: return;
  }
  if (!(m > 0)) return;  // removed by the caller
  p.m[i] = m;
  p.inv_m[i] = 1 / m;
  p.inv_I[i] = 1 / (0.4 * m * p.r[i] * p.r[i]);
}

void WetModel::build_incidence(std::size_t n) {
  inc_offset.assign(n + 1, 0);
  for (const Bridge& b : bridges) {
    if (b.broken == kDead) continue;  // (a dead slot has no entry)
    ++inc_offset[std::size_t(b.i) + 1];
    if (b.j >= 0) ++inc_offset[std::size_t(b.j) + 1];
  }
  for (std::size_t k = 0; k < n; ++k) inc_offset[k + 1] += inc_offset[k];
  incidence.assign(inc_offset[n], 0);
  inc_partner.assign(inc_offset[n], 0);
  std::vector<int>& fill = inc_fill_;
  fill.assign(inc_offset.begin(), inc_offset.end() - 1);
  for (std::size_t q = 0; q < bridges.size(); ++q) {
    const Bridge& b = bridges[q];
    if (b.broken == kDead) continue;
    inc_partner[fill[b.i]] = b.j;
    incidence[fill[b.i]++] = int(q << 1);
    if (b.j >= 0) {
      inc_partner[fill[b.j]] = b.i;
      incidence[fill[b.j]++] = int(q << 1) | 1;
    }
  }
  for (std::size_t k = 0; k < n; ++k) L.bridges[k] = inc_offset[k + 1] - inc_offset[k];
  incidence_stale = false;
  inc_bridges_ = bridges.size();
}

void WetModel::incidence_drop(const std::vector<int>& to) {
  // Each thread rewrites one block of rows into the spare arrays: it counts its block's surviving entries,
  // the blocks' starts follow from the counts in thread order, then it copies them, renumbered.
  const std::size_t n = inc_offset.size() - 1;
  const int nt = n >= kMinParallel ? omp_get_max_threads() : 1;
  inc_block_.assign(std::size_t(nt) + 1, 0);
  inc_offset2_.resize(n + 1);
  std::size_t team = 1;  // (the team the runtime gives: blocks follow it, not the request)
#pragma omp parallel num_threads(nt)
  {
    const std::size_t t = std::size_t(omp_get_thread_num()), T = std::size_t(omp_get_num_threads());
    const std::size_t lo = n * t / T, hi = n * (t + 1) / T;
    int kept = 0;
    for (int e = inc_offset[lo]; e < inc_offset[hi]; ++e) kept += to[std::size_t(incidence[std::size_t(e)] >> 1)] >= 0;
    inc_block_[t + 1] = kept;
#pragma omp barrier
#pragma omp single
    {
      team = T;
      for (std::size_t u = 0; u < T; ++u) inc_block_[u + 1] += inc_block_[u];
      incidence2_.resize(std::size_t(inc_block_[T]));
      inc_partner2_.resize(incidence2_.size());
    }
    int w = inc_block_[t];
    for (std::size_t k = lo; k < hi; ++k) {
      inc_offset2_[k] = w;
      for (int e = inc_offset[k]; e < inc_offset[k + 1]; ++e) {
        const int nq = to[std::size_t(incidence[std::size_t(e)] >> 1)];
        if (nq < 0) continue;
        incidence2_[std::size_t(w)] = (nq << 1) | (incidence[std::size_t(e)] & 1);
        inc_partner2_[std::size_t(w)] = inc_partner[std::size_t(e)];
        ++w;
      }
      L.bridges[k] = w - inc_offset2_[k];
    }
  }
  inc_offset2_[n] = inc_block_[team];
  std::swap(inc_offset, inc_offset2_);
  std::swap(incidence, incidence2_);
  std::swap(inc_partner, inc_partner2_);
  inc_bridges_ = 0;
  for (int q : to) inc_bridges_ += q >= 0;
}

void WetModel::incidence_append() {
  const std::size_t n = inc_offset.size() - 1;
  // The new bridges' entries, by member and then bridge order (the order of a row).
  inc_new_.clear();
  for (std::size_t q = inc_bridges_; q < bridges.size(); ++q) {
    const Bridge& b = bridges[q];
    inc_new_.push_back({b.i, int(q << 1), b.j});
    if (b.j >= 0) inc_new_.push_back({b.j, int(q << 1) | 1, b.i});
  }
  std::sort(inc_new_.begin(), inc_new_.end(), [](const IncEntry& a, const IncEntry& b) {
    return a.member != b.member ? a.member < b.member : a.code < b.code;
  });
  const std::size_t total = incidence.size() + inc_new_.size();
  inc_offset2_.resize(n + 1);
  incidence2_.resize(total);
  inc_partner2_.resize(total);
  // Each thread copies one block of rows, each row followed by its new entries; a block starts at its
  // first row's old offset plus the new entries of the rows before it.
  const int nt = n >= kMinParallel ? omp_get_max_threads() : 1;
#pragma omp parallel num_threads(nt)
  {
    const std::size_t t = std::size_t(omp_get_thread_num()), T = std::size_t(omp_get_num_threads());
    const std::size_t lo = n * t / T, hi = n * (t + 1) / T;
    std::size_t cur = std::size_t(std::lower_bound(inc_new_.begin(), inc_new_.end(), int(lo),
                                                   [](const IncEntry& a, int m) { return a.member < m; }) -
                                  inc_new_.begin());
    int w = inc_offset[lo] + int(cur);
    for (std::size_t k = lo; k < hi; ++k) {
      inc_offset2_[k] = w;
      int dead = 0;  // (entries of dead slots: kept until the compaction, not counted)
      for (int e = inc_offset[k]; e < inc_offset[k + 1]; ++e, ++w) {
        incidence2_[std::size_t(w)] = incidence[std::size_t(e)];
        inc_partner2_[std::size_t(w)] = inc_partner[std::size_t(e)];
        dead += inc_partner[std::size_t(e)] == kDeadPartner;
      }
      for (; cur < inc_new_.size() && std::size_t(inc_new_[cur].member) == k; ++cur, ++w) {
        incidence2_[std::size_t(w)] = inc_new_[cur].code;
        inc_partner2_[std::size_t(w)] = inc_new_[cur].partner;
      }
      L.bridges[k] = w - inc_offset2_[k] - dead;
    }
  }
  inc_offset2_[n] = int(total);
  std::swap(inc_offset, inc_offset2_);
  std::swap(incidence, incidence2_);
  std::swap(inc_partner, inc_partner2_);
  inc_bridges_ = bridges.size();
}

bool WetModel::has_bridge(int a, int c) const {
  // The partners beside the incidence: no load of the bridges themselves (this runs for every active
  // contact of every step).
  for (int e = inc_offset[a]; e < inc_offset[a + 1]; ++e)
    if (inc_partner[e] == c) return true;
  return false;
}

void WetModel::bridge_forces(Particles& p, double dt, const WallFootingQuery& footing) {
  const double t0 = omp_get_wtime();
  if (incidence_stale || inc_offset.size() != p.size() + 1) build_incidence(p.size());
  else if (inc_bridges_ < bridges.size()) incidence_append();  // formed in the last transfer
  const std::size_t nb = bridges.size(), np = p.size();
  long long limited = 0;
  long long released = 0;  // (bridges marked broken in this call: rupture_broken skips its scan at 0)
  auto release = [](Bridge& b, long long& count) {  // beyond its rupture distance: no force, ruptured by transfer
    b.broken = 1;
    b.fi = b.ti = b.tj = Vec3{};
    b.fcap = b.ca = 0;
    ++count;
  };
  // A bridge whose geometry e holds (gap, normal, radius, mass, relative velocity): beyond its rupture
  // distance it is released, otherwise it takes its capillary force (fcap(), evaluated only then) and its
  // dampers and acts.
  auto conclude = [&](Bridge& b, BridgeEval& e, long long& count, auto&& fcap) {
    b.gap = e.S;
    if (e.S > b.rupture) {
      release(b, count);
      return;
    }
    e.fcap = fcap();
    e.d = wet::bridge_dampers(e.vrel, e.S, b.mu, b.gamma, e.Rs, liq.viscous, liq.ca_switch);
    e.live = 1;
  };
  eval_.resize(nb);
  dload_.resize(nb);
  net_act_.resize(nb);
  const double cos_theta = std::cos(liq.theta);
  // 1. Per bridge: geometry, capillary force and the viscous dampers. Each bridge reads the particles and
  // writes only itself, so the order is free: in batches of BridgeBatch::kB, the particle pairs gathered
  // into lanes that bridge_batch evaluates vectorised (the same bits as the scalar forms, bridge_batch.hpp),
  // the wall bridges (a footing query each) one by one as they come.
  const int nbatch = int((nb + BridgeBatch::kB - 1) / BridgeBatch::kB);
#pragma omp parallel if (nb >= kMinParallel)
  {
    BridgeBatch bb;  // (per thread, 8 KB; left uninitialised: only lanes [0, lanes) are read)
    int lane_q[BridgeBatch::kB];
#pragma omp for schedule(static) reduction(+ : released)
    for (int u = 0; u < nbatch; ++u) {
      const std::size_t q0 = std::size_t(u) * BridgeBatch::kB, q1 = std::min(nb, q0 + BridgeBatch::kB);
      int lanes = 0;
      for (std::size_t q = q0; q < q1; ++q) {
        Bridge& b = bridges[q];
        BridgeEval& e = eval_[q];
        e.live = 0;
        if (b.broken == kDead) continue;  // (a dead slot: no force, nothing to evaluate)
        const std::size_t i = std::size_t(b.i);
        if (b.j >= 0) {
          const std::size_t j = std::size_t(b.j);
          const int l = lanes++;
          lane_q[l] = int(q);
          const Vec3 d = p.x[i] - p.x[j];
          bb.dx[l] = d.x; bb.dy[l] = d.y; bb.dz[l] = d.z;
          bb.ri[l] = p.r[i]; bb.rj[l] = p.r[j];
          bb.mi[l] = p.m[i]; bb.mj[l] = p.m[j];
          bb.vix[l] = p.v[i].x; bb.viy[l] = p.v[i].y; bb.viz[l] = p.v[i].z;
          bb.wix[l] = p.w[i].x; bb.wiy[l] = p.w[i].y; bb.wiz[l] = p.w[i].z;
          bb.vjx[l] = p.v[j].x; bb.vjy[l] = p.v[j].y; bb.vjz[l] = p.v[j].z;
          bb.wjx[l] = p.w[j].x; bb.wjy[l] = p.w[j].y; bb.wjz[l] = p.w[j].z;
          bb.V[l] = b.volume(liq.density);
          bb.gamma[l] = b.gamma;
          continue;
        }
        WallFooting ft;
        if (!footing(i, -1 - b.j, b.rupture, ft)) {  // no wall feature within reach
          b.gap = b.rupture;
          release(b, released);
          continue;
        }
        e.S = ft.gap;
        e.nrm = ft.normal;
        e.Rs = p.r[i];
        e.ms = p.m[i];
        e.arm_i = p.r[i] + 0.5 * e.S;
        e.arm_j = 0;
        const Vec3 arm_i = e.nrm * -e.arm_i;
        e.vrel = p.v[i] + cross(p.w[i], arm_i) - ft.velocity;
        conclude(b, e, released, [&] {
          const double V = b.volume(liq.density);
          return liq.wall_rabinovich ? bridge::capillary_pw_rabinovich_cos(e.Rs, b.gamma, cos_theta, V, e.S)
                                     : bridge::capillary_pw_cos(e.Rs, b.gamma, cos_theta, V, e.S);
        });
      }
      bridge_batch(bb, lanes, cos_theta);
      for (int l = 0; l < lanes; ++l) {
        Bridge& b = bridges[std::size_t(lane_q[l])];
        BridgeEval& e = eval_[std::size_t(lane_q[l])];
        e.nrm = {bb.nx[l], bb.ny[l], bb.nz[l]};
        e.S = bb.S[l];
        e.arm_i = bb.ri[l] + 0.5 * e.S;
        e.arm_j = bb.rj[l] + 0.5 * e.S;
        e.Rs = bb.Rs[l];
        e.ms = bb.ms[l];
        e.vrel = {bb.vrx[l], bb.vry[l], bb.vrz[l]};
        conclude(b, e, released, [&] { return bb.fcap[l]; });
      }
      // Each acting bridge's pair loads c dt / m* and their factors, once (pass 3 reads them from the
      // evaluation); its dampers' decay terms c phi(L) (kg/s) and each live bridge's capillary force on its
      // first member, 0 for the rest, in a dense array that pass 2 gathers from (40 B a bridge instead of
      // its evaluation's ~180: with thousands of bridges it stays in cache).
      for (std::size_t q = q0; q < q1; ++q) {
        BridgeEval& ev = eval_[q];
        // (the network solve takes the dampers themselves: no pair loads, factors or limit there)
        const bool acts = ev.live && ev.d.active && !liq.network_dampers;
        if (acts) {
          ev.ln = dt * ev.d.cn / ev.ms;
          ev.lt = dt * ev.d.ct / (2.0 / 7.0 * ev.ms);
          ev.fn = wet::damper_factors(ev.ln);
          ev.ft = wet::damper_factors(ev.lt);
        }
        dload_[q] = DamperLoad{acts ? ev.d.cn * ev.fn.decay : 0.0, acts ? ev.d.ct * ev.ft.decay : 0.0,
                               ev.live ? ev.nrm * -ev.fcap : Vec3{}};
        net_act_[q] = ev.live && ev.d.active;  // (the network solve's bridges: a dense flag, not the evaluation)
      }
    }
  }
  released_ = released;
  // 2. Per particle: the share of its velocity its bridges' decay terms would take in the step with every
  // partner held, sum_b c_b phi(L_b) dt / m (tangentially over 2/7 m), in ascending bridge order (the
  // incidence's order: thread-count independent sums, and in parallel over the particles), its dampers'
  // scale from it (wet::damper_limit: 1 unless that share exceeds 1), and the step's kick. A bridge that
  // does not act adds +0 to a sum of non-negative terms: the sum is the one that skips it. A particle
  // without bridges gets no record (pass 3 reads only bridge members').
  const bool predict = liq.viscous_predicted, network = liq.network_dampers;
  mload_.resize(np);
  long long scaled = 0;
#pragma omp parallel for schedule(static) if (np >= kMinParallel) reduction(+ : scaled)
  for (std::size_t k = 0; k < np; ++k) {
    if (inc_offset[k + 1] == inc_offset[k]) continue;
    double cn = 0, ct = 0;
    Vec3 cap{};
    for (int e = inc_offset[k]; e < inc_offset[k + 1]; ++e) {
      const int code = incidence[e];
      const DamperLoad& d = dload_[std::size_t(code >> 1)];
      cn += d.cn;
      ct += d.ct;
      if (code & 1) cap -= d.cap;
      else cap += d.cap;
    }
    MemberLoad& L = mload_[k];
    if (network) {
      L.sn = L.st = 1;  // (the network solve needs no limit)
    } else {
      L.sn = wet::damper_limit(dt * cn / p.m[k]);
      L.st = wet::damper_limit(dt * ct / (2.0 / 7.0 * p.m[k]));
    }
    scaled += (L.sn < 1 || L.st < 1);
    if (predict || network) {
      // The velocity change the step's other forces (contacts, walls, gravity, the capillary forces) give
      // from this half-step velocity to the next one (the kick the viscous force acts in, dt): the dampers'
      // exact step takes back its share psi(L) of it (wet_terms.hpp bridge_force). Without it (the form
      // before) a particle pushed steadily through its bridges' liquid ran (1 + L) times too fast, at any L
      // (docs/wet.md, WetDem.AViscousBridgeStretched...).
      L.v = (p.f[k] + cap) * (dt * p.inv_m[k]);
      L.w = p.t[k] * (dt * p.inv_I[k]);
    } else {
      L.v = L.w = Vec3{};
    }
  }
  damper_scaled += scaled;
  bres_.resize(nb);
  // 3'. The network form: the dampers of the whole network together (dem/damper_network.cpp), their forces
  // in bres_, to which pass 3 adds each bridge's capillary force.
  if (network) damper_network(p, dt);
  // 3. Per bridge: the force. The pair loads' form: each damper's exact step on its pair's load with its
  // members' kicks, scaled by the smaller of its members' scales (each member's sum stays within its
  // share); each member is one record (MemberLoad), the arms and the factors come with the bridge's
  // evaluation.
#pragma omp parallel for schedule(static) if (nb >= kMinParallel) reduction(+ : limited)
  for (std::size_t q = 0; q < nb; ++q) {
    Bridge& b = bridges[q];
    const BridgeEval& e = eval_[q];
    if (!e.live) {
      bres_[q] = BridgeResult{b.fi, b.ti, b.tj};  // (released: zero)
      continue;
    }
    if (wet::dampers_stiff(e.d, e.ms, dt)) ++limited;
    b.ca = e.d.ca;
    b.fcap = e.fcap;
    b.broken = 0;
    if (network) {
      // (damper_network wrote bres_ for its acting bridges only: a live bridge without an active damper
      // adds zero, as when bres_ was cleared for it)
      const BridgeResult R = net_t_[q] >= 0 ? bres_[q] : BridgeResult{};
      b.fi = e.nrm * -e.fcap + R.fi;
      b.ti = R.ti;
      b.tj = R.tj;
    } else {
      const MemberLoad& Li = mload_[std::size_t(b.i)];
      double sn = Li.sn, st = Li.st;
      const Vec3 arm_i = e.nrm * -e.arm_i, arm_j = b.j >= 0 ? e.nrm * e.arm_j : Vec3{};
      Vec3 kick{};
      if (predict && e.d.active) kick = Li.v + cross(Li.w, arm_i);
      if (b.j >= 0) {
        const MemberLoad& Lj = mload_[std::size_t(b.j)];
        sn = std::min(sn, Lj.sn);
        st = std::min(st, Lj.st);
        if (predict && e.d.active) kick -= Lj.v + cross(Lj.w, arm_j);
      }
      const wet::BridgeForce F = predict ? wet::bridge_force_factors(e.nrm, e.vrel, kick, e.fcap, e.d, e.fn, e.ft, sn, st)
                                         : wet::bridge_force_half_step(e.nrm, e.vrel, e.fcap, e.d, e.ln, e.lt);
      b.fi = F.normal + F.tangential;
      b.ti = cross(arm_i, F.tangential);
      b.tj = cross(arm_j, -F.tangential);
    }
    bres_[q] = BridgeResult{b.fi, b.ti, b.tj};
  }
  implicit_limited += limited;
  // Gather per particle in ascending bridge order (thread-count independent sums).
  const std::size_t n = p.size();
#pragma omp parallel for schedule(static) if (n >= kMinParallel)
  for (std::size_t k = 0; k < n; ++k) {
    Vec3 F{}, T{};
    for (int e = inc_offset[k]; e < inc_offset[k + 1]; ++e) {
      const int code = incidence[e];
      const BridgeResult& b = bres_[std::size_t(code >> 1)];  // (the bridge's fi, ti, tj, dense)
      if (code & 1) { F -= b.fi; T += b.tj; }
      else { F += b.fi; T += b.ti; }
    }
    p.f[k] += F;
    p.t[k] += T;
  }
  timers.bridges += omp_get_wtime() - t0;
}

bool WetModel::rupture_broken(std::vector<char>& changed, bool incremental) {
  // Most steps (dead_slots, the incidence current): the bridges that broke become dead slots in place (their
  // liquid back, their incidence entries marked), and nothing moves until the dead reach 1/16 of the
  // array or the next sort (sort_bridges, every neighbor.bridge_sort_interval steps) drops them: ~4 of
  // ~9000 bridges rupture a step in the wet LIGGGHTS scene, and compacting moved most of the 176-byte
  // bridges and rewrote the incidence each step (docs/performance.md "Ruptured bridges as dead slots").
  // The compaction itself, when it runs: in parallel over static blocks of bridges, about those in which
  // bridge_forces' per-bridge passes wrote them (its first pass in batches of 32, its third per bridge),
  // so that each thread mostly reads the bridges it wrote: every block lists its ruptured bridges and
  // counts its survivors, then (if anything ruptured) copies its survivors into the spare array at its
  // start. Serial and
  // compacting in place, this moved most of the 176-byte bridges each step on the core that had not
  // written them: 1.0 s of a 9.5 s film-scene run at 2 threads with the second core shared (on a quiet
  // machine both ways cost the same; docs/performance.md). The liquid goes back afterwards, serially in
  // ascending bridge order as before, so every sum is the same.
  const std::size_t nb = bridges.size();
  const int nt = nb >= kMinParallel ? omp_get_max_threads() : 1;
  auto give_back = [&](const Bridge& b) {
    L.take_back(b);
    changed[b.i] = 1;
    if (b.j >= 0) changed[b.j] = 1;
    ++bridges_ruptured;
  };
  if (released_ == 0) return false;  // (counted by bridge_forces: none broke since the last call)
  released_ = 0;                       // (after this call none is broken, whatever path it takes)
  if (incremental && dead_slots) {
    // The bridges that broke in this step's force pass, listed in parallel over the blocks of bridges the
    // force passes wrote (a serial scan of every bridge pulled the other core's lines into this one and
    // slowed its next writes), and the dead slots counted.
    std::size_t dead = 0, fresh = 0;
    if (broken_parts_.size() < std::size_t(nt)) broken_parts_.resize(std::size_t(nt));
    int team = 1;
#pragma omp parallel num_threads(nt) reduction(+ : dead, fresh)
    {
      const std::size_t t = std::size_t(omp_get_thread_num()), T = std::size_t(omp_get_num_threads());
      const std::size_t lo = nb * t / T, hi = nb * (t + 1) / T;
      Borrowed<std::vector<int>> borrowed(broken_parts_[t]);
      std::vector<int>& mine = borrowed.get();
      mine.clear();
      for (std::size_t q = lo; q < hi; ++q) {
        const std::uint8_t k = bridges[q].broken;
        dead += k == kDead;
        if (k == 1) mine.push_back(int(q));
      }
      fresh += mine.size();
      if (t == 0) team = int(T);
    }
    if (fresh == 0) return false;
    if (16 * (dead + fresh) < nb) {
      // Few dead slots: these become dead too (their liquid back, serially in ascending bridge order, as
      // the compaction gives it), their incidence entries are marked (has_bridge and the counts skip
      // them) and nothing moves. A dead slot adds +0 to every sum of the step, so the bits are those of
      // the compacted array.
      for (int u = 0; u < team; ++u)
        for (const int qq : broken_parts_[std::size_t(u)]) {
          Bridge& b = bridges[std::size_t(qq)];
          give_back(b);
          b.wi = b.bi = b.wj = b.bj = 0;
          b.broken = kDead;
          for (const int m : {b.i, b.j}) {
            if (m < 0) continue;
            for (int e = inc_offset[m]; e < inc_offset[m + 1]; ++e)
              if ((incidence[e] >> 1) == qq) {
                inc_partner[e] = kDeadPartner;
                --L.bridges[m];
              }
          }
        }
      return false;  // (the incidence is in step: nothing for incidence_drop)
    }
  }
  if (incremental) to_.resize(nb);
  if (nt == 1) {  // one thread: in place, as before (only what follows the first ruptured one moves)
    std::size_t k = 0;
    for (std::size_t q = 0; q < nb; ++q) {
      Bridge& b = bridges[q];
      if (!b.broken) {
        if (incremental) to_[q] = int(k);
        if (k != q) bridges[k] = b;
        ++k;
        continue;
      }
      if (incremental) to_[q] = -1;
      if (b.broken != kDead) give_back(b);
    }
    const bool any = k != nb;
    bridges.resize(k);
    return any;
  }
  if (broken_parts_.size() < std::size_t(nt)) broken_parts_.resize(std::size_t(nt));
  kept_start_.assign(std::size_t(nt) + 1, 0);
  int team = 1;
  std::size_t broken_total = 0;
#pragma omp parallel num_threads(nt)
  {
    const std::size_t t = std::size_t(omp_get_thread_num()), T = std::size_t(omp_get_num_threads());
    const std::size_t lo = nb * t / T, hi = nb * (t + 1) / T;
    {  // (borrowed while this thread fills it, given back before the others read it; thread_parts.hpp)
      Borrowed<std::vector<int>> borrowed(broken_parts_[t]);
      std::vector<int>& mine = borrowed.get();
      mine.clear();
      for (std::size_t q = lo; q < hi; ++q)
        if (bridges[q].broken) mine.push_back(int(q));
      kept_start_[t + 1] = (hi - lo) - mine.size();
    }
#pragma omp barrier
#pragma omp single
    {
      team = int(T);
      for (std::size_t u = 0; u < T; ++u) {
        broken_total += broken_parts_[u].size();
        kept_start_[u + 1] += kept_start_[u];
      }
      if (broken_total > 0) bridges2_.resize(kept_start_[T]);
    }
    if (broken_total > 0) {
      std::size_t w = kept_start_[t];
      for (std::size_t q = lo; q < hi; ++q) {
        if (bridges[q].broken) {
          if (incremental) to_[q] = -1;
          continue;
        }
        if (incremental) to_[q] = int(w);
        bridges2_[w++] = bridges[q];
      }
    }
  }
  if (broken_total == 0) return false;
  for (int u = 0; u < team; ++u)
    for (const int q : broken_parts_[std::size_t(u)])
      if (bridges[std::size_t(q)].broken != kDead) give_back(bridges[std::size_t(q)]);
  std::swap(bridges, bridges2_);
  return true;
}

namespace {
/// The contacts the transfer acts on, by their members' kinds: droplet on API (absorption), API on API
/// (a bridge), binder on API or on a droplet (dissolution). Anything on a solid, and two binders or two
/// droplets, exchange nothing.
bool exchanges(Kind x, Kind y) {
  if (x > y) std::swap(x, y);
  return (x == Kind::Api && (y == Kind::Api || y == Kind::Binder || y == Kind::Droplet)) || (x == Kind::Binder && y == Kind::Droplet);
}
}  // namespace

const std::vector<char>& WetModel::transfer(Particles& p, const PairList& list, const WallHistory& walls,
                                            const std::vector<ContactEvent>& began, double time, double dt,
                                            const TouchingPairs* touching) {
  const double t0 = omp_get_wtime();
  const std::size_t n = p.size();
  std::vector<char>& changed = changed_;  // mass / radius to update
  changed.assign(n, 0);
  // ---- 1. ruptured bridges return their liquid to each side ------------------------------------------
  // The incidence is kept in step with the compaction (incidence_drop, with the map old -> new index)
  // unless it is to be rebuilt anyway.
  const bool incremental = !incidence_stale && inc_offset.size() == n + 1 && inc_bridges_ == bridges.size();
  const bool bridges_changed = rupture_broken(changed, incremental);
  // ---- 2. contacts: absorption, dissolution, bridge formation ----------------------------------------
  // Existing bridges, to find whether a contact (c >= 0) or a wall (c = -1 - wall) already has one: the
  // bridge incidence of a (few per particle).
  if (!incremental) build_incidence(n);
  else if (bridges_changed) incidence_drop(to_);
  std::vector<char>& dead = dead_;
  dead.assign(n, 0);
  // A particle that disappears (droplet absorbed, binder dissolved) must also take its contact forces out
  // of its partners' forces, which the next half kick would otherwise apply without the reaction.
  auto unforce = [&](std::size_t c) {
    for (int e = list.inc_offset[c]; e < list.inc_offset[c + 1]; ++e) {
      const int code = list.incidence[e], q = code >> 1;
      if (!list.active[q]) continue;
      if (code & 1) {  // c is the second member; the partner is the first
        const std::size_t first = std::size_t(std::upper_bound(list.offset.begin(), list.offset.end(), q) - list.offset.begin() - 1);
        p.f[first] -= list.res[q].f_i;
        p.t[first] -= list.res[q].t_i;
      } else {
        const std::size_t second = std::size_t(list.j[q]);
        p.f[second] += list.res[q].f_i;
        p.t[second] -= list.res[q].t_j;
      }
    }
  };
  auto dissolve = [&](std::size_t holder, std::size_t binder_p) {
    const WetMaterial& bm = mat[std::size_t(p.mat[binder_p])];
    const double gain = wet::dissolution(L.ew[holder], L.eb[holder], liq.c_sat, liq.k_diss, dt, L.solid[binder_p], bm.density, bm.min_radius);
    if (gain <= 0) return;
    L.eb[holder] += gain;
    L.solid[binder_p] -= gain;
    changed[holder] = changed[binder_p] = 1;
  };
  std::vector<Bridge>& formed = formed_;
  formed.clear();
  auto add_bridge = [&](int i, int j, const wet::BridgeLiquid& bl) {
    Bridge b;
    b.i = i;
    b.j = j;
    b.wi = bl.wi; b.bi = bl.bi; b.wj = bl.wj; b.bj = bl.bj;
    b.mu = bl.mu;
    b.gamma = bl.gamma;
    b.rupture = bl.rupture;
    L.ew[i] -= b.wi; L.eb[i] -= b.bi; L.bridged[i] += b.wi + b.bi;
    changed[i] = 1;
    if (j >= 0) {
      L.ew[j] -= b.wj; L.eb[j] -= b.bj; L.bridged[j] += b.wj + b.bj;
      changed[j] = 1;
    }
    formed.push_back(b);
  };
  // Contacts that began in this step (System::contact_events, ordered by (i, j) as this loop is): a
  // cursor walks them alongside.
  std::size_t cursor = 0;
  auto just_began = [&](std::size_t i, std::size_t k) {
    while (cursor < began.size() && (std::size_t(began[cursor].i) < i || (std::size_t(began[cursor].i) == i && std::size_t(began[cursor].j) < k)))
      ++cursor;
    return cursor < began.size() && std::size_t(began[cursor].i) == i && std::size_t(began[cursor].j) == k;
  };
  // 2a. In parallel: the contacts that can act this step. Two APIs with a bridge between them since an
  // earlier step never do (a bridge formed in this step is in `formed`, not in the incidence, and each
  // pair is visited once), and they are most of the contacts of a wet bed; nor do pairs of kinds that
  // exchange nothing (exchanges(), the pairs the serial pass handles). What acts depends on
  // the liquid the earlier contacts of this step moved, so that is decided in the serial pass below, in
  // the same (i, j) order as before: per-thread runs of ascending i, concatenated in thread order.
  auto acts = [&](std::size_t i, Kind ki, int q) {
    const std::size_t k = std::size_t(list.j[q]);
    const Kind kk = kind(p.mat[k]);
    return exchanges(ki, kk) && !(ki == Kind::Api && kk == Kind::Api && has_bridge(int(i), int(k)));
  };
  if (touching && touching->n_parts > 0) {
    // The contact pass' touching pairs, part by part (each part's pairs ascending, the parts in order of
    // their particles): half the listed pairs or fewer, and no test of list.active.
    const std::size_t np_ = touching->n_parts;
    if (todo_parts_.size() < np_) todo_parts_.resize(np_);
#pragma omp parallel for schedule(static) if (n >= kMinParallel)
    for (std::size_t u = 0; u < np_; ++u) {
      Borrowed<std::vector<std::pair<int, int>>> borrowed(todo_parts_[u]);  // (thread_parts.hpp)
      auto& mine = borrowed.get();
      mine.clear();
      const int* tq = (*touching->parts)[u].data();
      const int cnt = (*touching->count)[u];
      std::size_t i = (*touching->first)[u];
      for (int e = 0; e < cnt; ++e) {
        const int q = tq[e];
        while (list.offset[i + 1] <= q) ++i;
        if (acts(i, kind(p.mat[i]), q)) mine.push_back({int(i), q});
      }
    }
    todo_.clear();
    for (std::size_t u = 0; u < np_; ++u) todo_.insert(todo_.end(), todo_parts_[u].begin(), todo_parts_[u].end());
  } else {
    const int nt = n >= kMinParallel ? omp_get_max_threads() : 1;
    if (int(todo_parts_.size()) < nt) todo_parts_.resize(std::size_t(nt));
    int team = 1;  // (the team the runtime gives, which may be smaller than asked for)
#pragma omp parallel num_threads(nt)
    {
      // (borrowed: the threads' work lists are pushed to at every touching pair; thread_parts.hpp)
      Borrowed<std::vector<std::pair<int, int>>> borrowed(todo_parts_[std::size_t(omp_get_thread_num())]);
      auto& mine = borrowed.get();
      mine.clear();
#pragma omp single nowait
      team = omp_get_num_threads();
#pragma omp for schedule(static)
      for (std::size_t i = 0; i < n; ++i) {
        const Kind ki = kind(p.mat[i]);
        for (int q = list.offset[i]; q < list.offset[i + 1]; ++q)
          if (list.active[q] && acts(i, ki, q)) mine.push_back({int(i), q});
      }
    }
    todo_.clear();
    for (int t = 0; t < team; ++t) todo_.insert(todo_.end(), todo_parts_[std::size_t(t)].begin(), todo_parts_[std::size_t(t)].end());
  }
  for (const auto& [ii, q] : todo_) {
    const std::size_t i = std::size_t(ii), k = std::size_t(list.j[q]);
    if (dead[i] || dead[k]) continue;  // (absorbed or dissolved earlier in this pass)
    const Kind ki = kind(p.mat[i]);
    const Kind kk = kind(p.mat[k]);
    std::size_t a = i, c = k;  // ordered so that kind(a) <= kind(c)
    Kind ka = ki, kc = kk;
    if (ka > kc) { std::swap(a, c); std::swap(ka, kc); }
    if (ka == Kind::Api && kc == Kind::Droplet) {
      // Absorption up to the retention limit; the API takes the droplet's momentum with its liquid.
      const wet::Absorption ab = absorption(p, a, c);
      if (ab.mass <= 0) {  // saturated: the contact force bounces the droplet
        if (just_began(i, k)) ++bounced;
        continue;
      }
      p.v[a] = (p.v[a] * p.m[a] + p.v[c] * ab.mass) / (p.m[a] + ab.mass);
      L.ew[a] += ab.water;
      L.eb[a] += ab.binder;
      L.ew[c] -= ab.water;
      L.eb[c] -= ab.binder;
      changed[a] = changed[c] = 1;
      if (ab.whole) {
        L.ew[c] = L.eb[c] = 0;
        dead[c] = 1;
        unforce(c);
        ++absorbed;
      }
    } else if (ka == Kind::Api && kc == Kind::Api) {
      // (the pass above left out the pairs bridged before this step, and each listed pair is visited
      // once, so a bridge formed this step cannot be formed twice)
      if (L.ew[a] + L.eb[a] <= 0 || L.ew[c] + L.eb[c] <= 0) continue;
      add_bridge(int(a), int(c), wet::pair_bridge(L.ew[a], L.eb[a], p.r[a], L.ew[c], L.eb[c], p.r[c], liq.density, liq.theta));
    } else if (ka == Kind::Api && kc == Kind::Binder) {
      // Dissolution by an unsaturated liquid (an API's external liquid, or a droplet below); dry or
      // saturated liquid takes nothing (binder::dissolved_mass).
      dissolve(a, c);
    } else if (ka == Kind::Binder && kc == Kind::Droplet) {
      dissolve(c, a);
    }
  }
  // Wall bridges: a wet API touching a wall without a bridge to it forms one with half its external liquid.
  for (std::size_t i = 0; i < n && liq.wall_bridges; ++i) {
    const int* hw = &walls.wall[i * WallHistory::kSlots];
    // (no wall contact first: most particles have none, and the slots lie in order in memory where the
    // kind takes two loads; this scan was a fifth of the transfer late in the spray at 2 threads)
    if (hw[0] < 0 || dead[i] || kind(p.mat[i]) != Kind::Api || L.ew[i] + L.eb[i] <= 0) continue;
    for (int s = 0; s < WallHistory::kSlots && hw[s] >= 0; ++s) {
      const int w = hw[s];
      // A mesh may touch the particle with several features (slots): one bridge per wall.
      bool exists = has_bridge(int(i), -1 - w);
      for (const Bridge& b : formed) exists |= b.i == int(i) && b.j == -1 - w;
      if (exists || L.ew[i] + L.eb[i] <= 0) continue;
      add_bridge(int(i), -1 - w, wet::wall_bridge(L.ew[i], L.eb[i], liq.density, liq.theta));
    }
  }
  if (!formed.empty()) {
    for (Bridge& b : formed) b.formed_at = time;
    bridges_formed += (long long)formed.size();
    bridges.insert(bridges.end(), formed.begin(), formed.end());  // (the incidence takes them at the next
                                                                  // bridge_forces: incidence_append)
  }
  // ---- 3. Washburn penetration: external -> internal liquid, limited by the pores -------------------
  // (Skipped where no material penetrates: a wet scene without Washburn uptake, e.g. the LIGGGHTS
  // comparison's film, would otherwise visit every particle every step for nothing.)
  bool penetrates = false;
  for (const WetMaterial& wm : mat) penetrates |= wm.kind == Kind::Api && wm.washburn > 0;
  if (penetrates) {
#pragma omp parallel for schedule(static) if (n >= kMinParallel)
    for (std::size_t i = 0; i < n; ++i) penetrate(p, i, dt);
  }
  // ---- 4. masses and radii; fully dissolved binder and absorbed droplets leave -----------------------
  bool any_dead = false;
  for (std::size_t i = 0; i < n; ++i) {
    if (!changed[i] || dead[i]) continue;
    const Kind k = kind(p.mat[i]);
    if (k == Kind::Binder && L.solid[i] <= 0) {  // dissolved whole (see dissolve)
      dead[i] = 1;
      unforce(i);
      ++dissolved_particles;
      continue;
    }
    update_mass(p, i);
  }
  for (std::size_t i = 0; i < n; ++i) any_dead |= dead[i] != 0;
  keep_.clear();
  if (any_dead) {
    keep_.resize(n);
    for (std::size_t i = 0; i < n; ++i) keep_[i] = !dead[i];
  }
  timers.transfer += omp_get_wtime() - t0;
  return keep_;
}

void WetModel::rupture_bridges_of(Particles& p, const std::vector<char>& keep) {
  // Every bridge with a member marked keep[i] == 0 ruptures: each side gets back what it gave.
  std::size_t k = 0;
  for (std::size_t q = 0; q < bridges.size(); ++q) {
    const Bridge& b = bridges[q];
    if (b.broken == kDead) continue;  // (dead slots go: they hold nothing)
    const bool gi = !keep[b.i], gj = b.j >= 0 && !keep[b.j];
    if (!gi && !gj) {
      if (k != q) bridges[k] = b;
      ++k;
      continue;
    }
    L.take_back(b);
    if (!gi) update_mass(p, std::size_t(b.i));  // (a marked particle's mass is its caller's business)
    if (b.j >= 0 && !gj) update_mass(p, std::size_t(b.j));
    ++bridges_ruptured;
  }
  if (k != bridges.size()) incidence_stale = true;
  bridges.resize(k);
}

void WetModel::release_removed(Particles& p, const std::vector<char>& keep) {
  // Bridges of removed particles are ruptured first: the partner gets its liquid back; what the removed
  // particle gave goes with it. Liquid on particles that leave is counted as lost (balances close).
  rupture_bridges_of(p, keep);
  for (std::size_t i = 0; i < keep.size(); ++i) {
    if (keep[i]) continue;
    water_lost += L.ew[i] + L.iw[i];
    binder_lost += L.eb[i] + L.ib[i];
    if (kind(p.mat[i]) == Kind::Binder) binder_lost += L.solid[i];
  }
}

void WetModel::compact(const std::vector<char>& keep, const std::vector<int>& map) {
  L.compact(keep);
  drop_dead();  // (a dead slot's member may be gone)
  for (Bridge& b : bridges) {  // compaction keeps the order of slots, so i < j still holds
    b.i = map[b.i];
    if (b.j >= 0) b.j = map[b.j];
  }
  incidence_stale = true;
}

void WetModel::permute(const std::vector<std::size_t>& order, const std::vector<int>& map) {
  L.permute(order);
  drop_dead();
  for (Bridge& b : bridges) {
    b.i = map[b.i];
    if (b.j < 0) continue;  // a wall bridge
    b.j = map[b.j];
    if (b.i > b.j) {  // keep i < j: i's side becomes j's
      std::swap(b.i, b.j);
      std::swap(b.wi, b.wj);
      std::swap(b.bi, b.bj);
      std::swap(b.ti, b.tj);
      b.fi = -b.fi;
    }
  }
  // Bridges in the order of their particles too (by i, then j; a wall bridge, j < 0, first): the bridge
  // passes then stream through the bridges of each thread's region (docs/performance.md "Particle order").
  std::stable_sort(bridges.begin(), bridges.end(), [](const Bridge& x, const Bridge& y) { return x.i != y.i ? x.i < y.i : x.j < y.j; });
  incidence_stale = true;
}

void WetModel::drop_dead() {
  const auto end = std::remove_if(bridges.begin(), bridges.end(), [](const Bridge& b) { return b.broken == kDead; });
  if (end == bridges.end()) return;
  bridges.erase(end, bridges.end());
  incidence_stale = true;
}

std::size_t WetModel::live_bridges() const {
  std::size_t n = 0;
  for (const Bridge& b : bridges) n += b.broken != kDead;
  return n;
}

void WetModel::sort_bridges() {
  drop_dead();
  auto before = [](const Bridge& x, const Bridge& y) { return x.i != y.i ? x.i < y.i : x.j < y.j; };
  const auto tail = std::is_sorted_until(bridges.begin(), bridges.end(), before);
  if (tail == bridges.end()) return;
  std::sort(tail, bridges.end(), before);
  bridges2_.resize(bridges.size());
  std::merge(bridges.begin(), tail, tail, bridges.end(), bridges2_.begin(), before);
  std::swap(bridges, bridges2_);
  incidence_stale = true;
  ++bridge_sorts;
}

bool WetModel::spray(Particles& p, std::int64_t& next_id, const Vec3& gravity, double time, const WallTouchQuery& touches_wall) {
  if (nozzles.empty()) return false;
  const double t0 = omp_get_wtime();
  bool added = false;
  for (Nozzle& nz : nozzles) {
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
        p.add(next_id++, nz.material, r, liq.density, x, dir * nz.speed, {});
        p.f.back() = gravity * p.m.back();
        L.add(0, nz.droplet_mass * (1 - nz.concentration), nz.droplet_mass * nz.concentration);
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
  if (added) incidence_stale = true;
  timers.spray += omp_get_wtime() - t0;
  return added;
}

WetBalance WetModel::balance(const Particles& p) const {
  WetBalance b;
  if (!enabled) return b;
  for (const Nozzle& nz : nozzles) {
    b.water_sprayed += nz.inserted_mass * (1 - nz.concentration);
    b.binder_sprayed += nz.inserted_mass * nz.concentration;
  }
  for (std::size_t i = 0; i < p.size(); ++i) {
    switch (kind(p.mat[i])) {
      case Kind::Droplet: b.water_droplets += L.ew[i]; b.binder_droplets += L.eb[i]; break;
      case Kind::Binder: b.binder_powder += L.solid[i]; [[fallthrough]];
      default:
        b.water_external += L.ew[i];
        b.water_internal += L.iw[i];
        b.binder_external += L.eb[i];
        b.binder_internal += L.ib[i];
    }
  }
  for (const Bridge& br : bridges) {
    b.water_bridges += br.wi + br.wj;
    b.binder_bridges += br.bi + br.bj;
  }
  b.water_lost = water_lost;
  b.binder_lost = binder_lost;
  b.binder_initial = binder_initial;
  b.water_coupled = water_coupled;
  b.binder_coupled = binder_coupled;
  const double w_in = b.water_sprayed + water_initial + water_coupled;
  const double w_now = b.water_droplets + b.water_external + b.water_internal + b.water_bridges + b.water_lost;
  const double b_in = b.binder_sprayed + b.binder_initial + binder_coupled;
  const double b_now = b.binder_powder + b.binder_droplets + b.binder_external + b.binder_internal + b.binder_bridges + b.binder_lost;
  b.water_error = w_in > 0 ? w_now / w_in - 1 : w_now;
  b.binder_error = b_in > 0 ? b_now / b_in - 1 : b_now;
  return b;
}

void WetModel::set_spraying(bool on, double time) {
  for (Nozzle& nz : nozzles) {
    if (on) {
      // due = rate (min(t, stop) - start) equals what was inserted at `time`, and grows at the rate from there.
      nz.start = time - (nz.rate > 0 ? nz.inserted_mass / nz.rate : 0.0);
      nz.stop = std::numeric_limits<double>::infinity();
      nz.next_insert = time;
    } else if (nz.stop > time) {
      nz.stop = std::max(nz.start, time);
    }
  }
}

void WetModel::set_liquid(Particles& p, std::size_t i, double mass, double c_new) {
  const WetMaterial& m = mat[std::size_t(p.mat[i])];
  const double capacity = wet::pore_room(m.porosity, p.r[i], liq.density, 0.0);
  const wet::LiquidSet now{L.ew[i], L.eb[i], L.iw[i], L.ib[i]};
  const wet::LiquidSet to = wet::set_liquid(now, mass, c_new, capacity);
  water_coupled += (to.ew + to.iw) - (now.ew + now.iw);
  binder_coupled += (to.eb + to.ib) - (now.eb + now.ib);
  L.ew[i] = to.ew; L.eb[i] = to.eb; L.iw[i] = to.iw; L.ib[i] = to.ib;
  update_mass(p, i);
}

double WetModel::penetrate(const Particles& p, std::size_t i, double dt) {
  const WetMaterial& wm = mat[std::size_t(p.mat[i])];
  if (wm.kind != Kind::Api || wm.washburn <= 0) return 0.0;
  const double ext = L.ew[i] + L.eb[i];
  if (ext <= 0) return 0.0;
  const double pore = wet::pore_room(wm.porosity, p.r[i], liq.density, L.iw[i] + L.ib[i]);
  if (pore <= 0) return 0.0;
  const double c = L.eb[i] / ext;
  const double K = binder::washburn_rate_constant(wm.washburn, liq.density, binder::surface_tension(c), liq.theta, binder::viscosity(c));
  const double dw = binder::washburn_uptake(L.iw[i] + L.ib[i], K, dt, ext, pore);
  if (dw <= 0) return 0.0;
  const double f = dw / ext;
  const double w = L.ew[i] * f, b = L.eb[i] * f;
  L.ew[i] -= w;
  L.eb[i] -= b;
  L.iw[i] += w;
  L.ib[i] += b;
  return dw;  // (mass unchanged: liquid moves inside the particle)
}

}  // namespace granulate::dem
