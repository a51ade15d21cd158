#include "granulate/dem/system.hpp"

#include "granulate/dem/pair_batch.hpp"
#include "granulate/dem/thread_parts.hpp"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cmath>
#include <iterator>
#include <limits>
#include <sstream>
#include <type_traits>

#include <omp.h>

namespace granulate::dem {

int System::material_index(const std::string& name) const {
  for (std::size_t i = 0; i < materials.size(); ++i)
    if (materials[i].name == name) return int(i);
  return -1;
}

namespace {
/// Start of thread t's block of particle indices (of nt) in a pass over a half list: contiguous ascending
/// blocks with about equal numbers of listed pairs (offset: the list's n + 1 row offsets).
std::size_t pair_block(const std::vector<int>& offset, std::size_t n, std::size_t t, std::size_t nt) {
  if (t == 0 || n == 0) return 0;
  if (t >= nt) return n;
  const double target = double(offset[n]) * double(t) / double(nt);
  const auto it = std::lower_bound(offset.begin(), offset.begin() + long(n), target, [](int o, double v) { return double(o) < v; });
  return std::size_t(it - offset.begin());
}

}  // namespace

double System::min_rayleigh_time() const {
  double tr = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Material& m = materials[p.mat[i]];
    tr = std::min(tr, rayleigh_time(p.r[i], m.density, m.G, m.nu));
  }
  return tr;
}

void System::wall_contacts(int wall, const Vec3& x, double r, WallContactList& wl) const {
  const int np = int(planes.size()), nc = int(cylinders.size());
  if (wall < np) planes[wall].contacts(wall, x, r, wl);
  else if (wall < np + nc) cylinders[wall - np].contacts(wall, x, r, wl);
  else meshes[wall - np - nc].contacts(wall, x, r, wl);
}

bool System::touches_wall(const Vec3& x, double r) const {
  WallContactList wl;
  for (int w = 0; w < wall_count(); ++w) wall_contacts(w, x, r, wl);
  return wl.n > 0 || wl.overflow;
}

void System::set_wall_time(double t) {
  for (auto& m : meshes) m.set_time(t);
}

static std::string where(double t, long long step) {
  std::ostringstream os;
  os << "at step " << step << ", t = " << t << " s";
  return os.str();
}

void System::check_finite_properties() const {
  // A property that overflowed (radius 1e100 m: mass inf) must never reach the dynamics or the output.
  for (std::size_t i = 0; i < p.size(); ++i) {
    const bool ok = std::isfinite(p.r[i]) && p.r[i] > 0 && std::isfinite(p.m[i]) && p.m[i] > 0 && std::isfinite(p.inv_m[i]) &&
                    p.inv_m[i] > 0 && std::isfinite(p.inv_I[i]) && p.inv_I[i] > 0 && isfinite(p.x[i]) && isfinite(p.v[i]) && isfinite(p.w[i]);
    if (!ok) {
      std::ostringstream os;
      os << "non-finite or non-positive particle property: particle " << p.id[i] << " " << where(time, step_count) << " has radius "
         << p.r[i] << " m, mass " << p.m[i] << " kg, 1/I " << p.inv_I[i] << " (a radius or density beyond the floating-point range?)";
      throw InstabilityError(os.str());
    }
  }
}

void System::apply(const ParticleUpdate& u) {
  const std::size_t n = u.index.size();
  auto bad = [](const std::string& what) { throw std::invalid_argument("particle update: " + what); };
  auto sized = [&](const std::vector<double>& v, const char* name, bool required) {
    if ((required || !v.empty()) && v.size() != n)
      bad(std::string(name) + " has " + std::to_string(v.size()) + " values for " + std::to_string(n) + " particles");
  };
  sized(u.radius, "radius", true);
  sized(u.solid_mass, "solid_mass", false);
  const std::vector<double>* liquid[4] = {&u.external_water, &u.external_binder, &u.internal_water, &u.internal_binder};
  const char* liquid_name[4] = {"external_water", "external_binder", "internal_water", "internal_binder"};
  bool any_liquid = false;
  for (int k = 0; k < 4; ++k) {
    sized(*liquid[k], liquid_name[k], false);
    any_liquid = any_liquid || !liquid[k]->empty();
  }
  if (any_liquid && !wet.enabled) bad("liquid given in a dry scene");
  // Everything is checked before anything changes.
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = u.index[k];
    const std::string at = "entry " + std::to_string(k) + " (slot " + std::to_string(i) + ")";
    if (i >= p.size()) bad(at + ": no such particle (" + std::to_string(p.size()) + " particles)");
    if (!(u.radius[k] > 0) || !std::isfinite(u.radius[k])) bad(at + ": radius must be finite and > 0");
    if (!u.solid_mass.empty() && (!(u.solid_mass[k] > 0) || !std::isfinite(u.solid_mass[k]))) bad(at + ": solid_mass must be finite and > 0");
    for (int q = 0; q < 4; ++q)
      if (!liquid[q]->empty() && (!((*liquid[q])[k] >= 0) || !std::isfinite((*liquid[q])[k])))
        bad(at + ": " + liquid_name[q] + " must be finite and >= 0");
    if (wet.enabled) {
      const Kind kind = wet.kind(p.mat[i]);
      if (kind == Kind::Binder || kind == Kind::Droplet) bad(at + ": binder and droplet radii follow their mass; they are not updated");
      if (any_liquid && kind != Kind::Api) bad(at + ": only API particles hold liquid");
    }
  }
  const bool tracked = list.r_ref.size() == p.size();
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = u.index[k];
    const double r = u.radius[k];
    const double solid = u.solid_mass.empty() ? materials[std::size_t(p.mat[i])].density * 4.0 / 3.0 * M_PI * r * r * r : u.solid_mass[k];
    if (tracked) list.max_growth = std::max(list.max_growth, r - list.r_ref[i]);
    p.r[i] = r;
    p.m[i] = solid;
    p.inv_m[i] = 1 / solid;
    p.inv_I[i] = 1 / (0.4 * solid * r * r);
    if (wet.enabled) {
      LiquidState& L = wet.L;
      L.solid[i] = solid;
      if (!u.external_water.empty()) L.ew[i] = u.external_water[k];
      if (!u.external_binder.empty()) L.eb[i] = u.external_binder[k];
      if (!u.internal_water.empty()) L.iw[i] = u.internal_water[k];
      if (!u.internal_binder.empty()) L.ib[i] = u.internal_binder[k];
      wet.update_mass(p, i);  // an API moves with its liquid
    }
  }
  if (!tracked) force_rebuild_ = true;  // no list yet, or particles added since: rebuilt at the next step anyway
  fit_meshes_to_radii();
  check_finite_properties();
}

void System::initialize() {
  check_finite_properties();
  if (wall_hist.wall.size() != p.size() * WallHistory::kSlots) wall_hist.resize(p.size());
  set_wall_time(time);
  build_list();
  compute_forces_dispatch();
  if (substeps > 1 && wet.enabled) {  // the droplets' forces, which the bulk pass skips
    prepare_fast();
    sub_ = anchor_sub_ = 0;
    droplet_pass_dispatch(dt / substeps, false);
  }
  if (capture_contacts) capture_contacts_now();
  initialized_ = true;
}

void System::capture_contacts_now() {
  // Called right after the force evaluation, before the wet model may remove particles: the pair list,
  // its per-pair forces and the wall slots all describe the positions now.
  capture_contacts = false;
  ContactRecord& c = contacts;
  c = ContactRecord{};
  c.time = time;
  c.step = step_count;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (int q = list.offset[i]; q < list.offset[i + 1]; ++q) {
      if (!list.active[q]) continue;
      const int k = list.j[q];
      const Vec3 d = p.x[i] - p.x[k];
      const double dist = norm(d);
      c.pp_id.push_back(p.id[i]);
      c.pp_id.push_back(p.id[k]);
      c.pp_overlap.push_back(p.r[i] + p.r[k] - dist);
      c.pp_normal.push_back(dist > 0 ? d / dist : Vec3{0, 0, 1});
      c.pp_force.push_back(list.res[q].f_i);
    }
  for (std::size_t k = 0; k < p.size(); ++k)
    for (int sl = 0; sl < WallHistory::kSlots; ++sl) {
      const std::size_t q = k * WallHistory::kSlots + std::size_t(sl);
      const int w = wall_hist.wall[q];
      if (w < 0) break;
      // The slot keeps wall, feature and force; overlap, normal and point come from the same wall query the
      // force pass made (same positions, same wall time).
      WallContactList wl;
      wall_contacts(w, p.x[k], p.r[k], wl);
      for (int e = 0; e < wl.n; ++e)
        if (wl.items[e].feature == wall_hist.feature[q]) {
          c.pw_id.push_back(p.id[k]);
          c.pw_wall.push_back(w);
          c.pw_overlap.push_back(wl.items[e].delta);
          c.pw_normal.push_back(wl.items[e].normal);
          c.pw_point.push_back(wl.items[e].point);
          c.pw_force.push_back(wall_hist.force[q]);
          break;
        }
    }
}

void System::compute_forces_dispatch() {
  if (model == NormalModel::Hertz) compute_forces<HertzMindlin>();
  else compute_forces<LinearSpringDashpot>();
  wet_forces();
}

void System::build_list() {
  touching_parts_ = 0;
  if (wet.enabled) {
    // Droplets pass through each other (SPEC §3): their pairs are not even searched.
    no_pair_.resize(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) no_pair_[i] = wet.kind(p.mat[i]) == Kind::Droplet;
    list.build(p.x, p.r, skin, no_pair_.data());
  } else {
    list.build(p.x, p.r, skin);
  }
  force_rebuild_ = false;
  wall_skip_fresh_ = true;
}

namespace {
/// Spreads the low 21 bits of v to every third bit (Morton interleave).
std::uint64_t spread3(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffull;
  v = (v | v << 16) & 0x1f0000ff0000ffull;
  v = (v | v << 8) & 0x100f00f00f00f00full;
  v = (v | v << 4) & 0x10c30c30c30c30c3ull;
  v = (v | v << 2) & 0x1249249249249249ull;
  return v;
}
}  // namespace

void System::reorder_particles() {
  // Why: the slots otherwise keep the order in which particles were made, and mixing spreads neighbours
  // over all of memory: the pair pass reads its partners from anywhere, and each thread's block of slots
  // is spread over the whole bed, so most of what one thread reads the other thread wrote in the pass
  // before (cache lines moving between cores every step). In Morton order of cells one diameter wide,
  // neighbours sit in nearby slots and a block of slots is a compact region (docs/performance.md
  // "Particle order").
  const std::size_t n = p.size();
  if (sort_interval <= 0 || n < kMinParallel || step_count % sort_interval != 0) return;
  double rmax = 0;
  Vec3 lo = p.x[0];
  for (std::size_t i = 0; i < n; ++i) {
    rmax = std::max(rmax, p.r[i]);
    lo = {std::min(lo.x, p.x[i].x), std::min(lo.y, p.x[i].y), std::min(lo.z, p.x[i].z)};
  }
  // Cells of one diameter, not the list's (diameter + skin): the order then does not depend on the skin,
  // and runs with different skins stay bit-identical.
  const double cell = 2 * rmax;
  if (!(cell > 0) || !std::isfinite(cell) || !isfinite(lo)) return;  // (a bad state is reported by the step's checks)
  std::vector<std::pair<std::uint64_t, std::size_t>> key(n);
  auto cell_of = [&](double v, double l) {
    const double c = std::floor((v - l) / cell);
    return std::uint64_t(c > 0 ? (c < 2097151 ? c : 2097151) : 0);
  };
  for (std::size_t i = 0; i < n; ++i)
    key[i] = {spread3(cell_of(p.x[i].x, lo.x)) | spread3(cell_of(p.x[i].y, lo.y)) << 1 | spread3(cell_of(p.x[i].z, lo.z)) << 2, i};
  std::sort(key.begin(), key.end());  // (key, slot): a strict order, the same on every run
  std::vector<std::size_t> order(n);
  bool identity = true;
  for (std::size_t k = 0; k < n; ++k) {
    order[k] = key[k].second;
    identity = identity && order[k] == k;
  }
  if (identity) return;
  std::vector<int> map(n);
  for (std::size_t k = 0; k < n; ++k) map[order[k]] = int(k);
  touching_parts_ = 0;
  list.remap(map);  // the pair history, renumbered (i < j), waits for the rebuild below
  p.permute(order);
  wall_hist.permute(order);
  if (wall_cand_.size() == n * meshes.size()) permute_blocks(wall_cand_, order, meshes.size());
  if (wet.enabled) wet.permute(order, map);
  for (ContactEvent& e : contact_events) {  // (the last step's, already read by the observers)
    if (e.i >= 0) e.i = map[std::size_t(e.i)];
    if (e.j >= 0) e.j = map[std::size_t(e.j)];
    if (e.i > e.j && e.j >= 0) std::swap(e.i, e.j), std::swap(e.id_i, e.id_j);
  }
  force_rebuild_ = true;
  ++reorders_;
}

void System::size_wall_cache() {
  // Entries past a removal belong to other particles now; their id tells, and they refresh.
  const std::size_t want = p.size() * meshes.size();
  if (wall_cand_.size() != want) wall_cand_.resize(want);
}

template <class Law>
void System::particle_walls(std::size_t k, double h, Vec3& F, Vec3& T, int& contacts, WallTally& wt, WallsSkip skip,
                            const MeshPose* poses) {
  const int np = int(planes.size()), nc = int(cylinders.size());
  const Vec3 xk = p.x[k];
  const double rk = p.r[k];
  WallContactList wl;
  for (int w = 0; w < np; ++w) planes[w].contacts(w, xk, rk, wl);
  for (int w = 0; w < nc; ++w) cylinders[w].contacts(np + w, xk, rk, wl);
  MeshCandidates* cand = wall_cand_.data() + k * meshes.size();
  WallSkip* ws = skip == kWallsQuery || meshes.empty() ? nullptr : wall_skip_.data() + k * meshes.size();
  for (std::size_t w = 0; w < meshes.size(); ++w) {
    const MeshWall& mw = meshes[w];
    if (skip == kWallsSkip && rk <= ws[w].r && std::fabs(mw.angle() - wall_skip_angle_[w]) <= ws[w].turn) {
      ++wt.skipped;
      continue;
    }
    const bool refreshed = mw.contacts_cached(np + nc + int(w), xk, rk, p.id[k], cand[w], wl, poses ? poses[w] : mw.pose());
    // The record is made at the first pass after a build and renewed when the candidates were refreshed
    // (without a refresh the room only shrinks as the particle moves, so a query stays a query).
    if (ws && (skip == kWallsFresh || refreshed)) {
      double turn = -1;
      if (cand[w].n == 0) {
        // What the lab move may still add before the next list build: the rebuild rule keeps
        // |x - x_ref| <= skin/2, so from here at most skin/2 + |x - x_ref|.
        const double lab_room = 0.5 * list.skin + std::sqrt(norm2(xk - list.x_ref[k]));
        turn = mw.skip_allowance(cand[w], xk, rk, lab_room);
        if (turn >= 0) turn -= std::fabs(mw.angle() - wall_skip_angle_[w]);
      }
      ws[w] = {turn, rk};
    }
  }
  if (wl.overflow) wt.overflow = true;
  int* hw = &wall_hist.wall[k * WallHistory::kSlots];
  std::int64_t* hf = &wall_hist.feature[k * WallHistory::kSlots];
  Vec3* hx = &wall_hist.xi[k * WallHistory::kSlots];
  // New slot contents (only the first nslots entries are used; left uninitialised on purpose).
  struct Slot {
    int wall;
    std::int64_t feature;
    double xi[3], fc[3], tq;
  };
  union SlotStore {
    Slot s[WallHistory::kSlots];
    SlotStore() {}
  } ns;
  int nslots = 0;
  for (int c = 0; c < wl.n; ++c) {
    const WallContact& wc = wl.items[c];
    Vec3 xi{};
    for (int s = 0; s < WallHistory::kSlots && hw[s] >= 0; ++s)
      if (hw[s] == wc.wall && hf[s] == wc.feature) { xi = hx[s]; break; }
    const int wmat = wc.wall < np ? planes[wc.wall].material
                     : wc.wall < np + nc ? cylinders[wc.wall - np].material
                                         : meshes[wc.wall - np - nc].material;
    const int wm = wc.wall - np - nc;
    const Vec3 wwall = wm >= 0 ? meshes[std::size_t(wm)].axis * (poses ? poses[wm] : meshes[std::size_t(wm)].pose()).omega : Vec3{};
    const PairParams pp = pairs.get(p.mat[k], wmat);
    const Vec3 arm = wc.point - xk;
    const Vec3 vrel = p.v[k] + cross(p.w[k], arm) - wc.wall_velocity;
    wt.max_ov = std::max(wt.max_ov, wc.delta / rk);
    const ContactForce cf = contact_force<Law>(pp, wc.normal, wc.delta, vrel, rk, p.m[k], h, xi);
    F += cf.force;
    T += cross(arm, cf.force);
    if (pp.mu_r > 0) {
      const Vec3 wrel = p.w[k] - wwall;
      const double wn = norm(wrel);
      if (wn > 0) {
        const double M = rolling_moment(pp.mu_r, cf.fn_elastic, wn, h, rk * p.inv_I[k], 0.0);
        T -= wrel * (M * rk / wn);
      }
    }
    if (nslots < WallHistory::kSlots) {
      // Torque of this contact on a mesh about its axis (diagnostic: impeller torque and power).
      double tq = 0;
      if (wc.wall >= np + nc) {
        const MeshWall& mw = meshes[wc.wall - np - nc];
        tq = dot(cross(wc.point - mw.axis_point, -cf.force), mw.axis);
      }
      ns.s[nslots] = Slot{wc.wall, wc.feature, {xi.x, xi.y, xi.z}, {cf.force.x, cf.force.y, cf.force.z}, tq};
      ++nslots;
    } else {
      ++wt.slot_over;
    }
    ++contacts;
    ++wt.pw;
  }
  Vec3* hfc = &wall_hist.force[k * WallHistory::kSlots];
  double* htq = &wall_hist.torque[k * WallHistory::kSlots];
  for (int s = 0; s < nslots; ++s) {
    hw[s] = ns.s[s].wall;
    hf[s] = ns.s[s].feature;
    hx[s] = {ns.s[s].xi[0], ns.s[s].xi[1], ns.s[s].xi[2]};
    hfc[s] = {ns.s[s].fc[0], ns.s[s].fc[1], ns.s[s].fc[2]};
    htq[s] = ns.s[s].tq;
  }
  for (int s = nslots; s < WallHistory::kSlots && hw[s] >= 0; ++s) {  // clear slots that were in use
    hw[s] = -1;
    hf[s] = 0;
    hx[s] = Vec3{};
    hfc[s] = Vec3{};
    htq[s] = 0;
  }
}

template <class Law>
void System::compute_forces() {
  const std::size_t n = p.size();
  const bool parallel = n >= kMinParallel;
  const double t0 = omp_get_wtime();
  double max_ov = 0;
  const bool record = record_contact_events || wet.enabled;  // the wet model counts bounces from the events
  // Multi-rate: the droplets' pairs and walls belong to their sub-cycle (droplet_pass), not to this pass.
  const std::uint8_t* fast = fast_flags();
  if (touching_.size() < std::size_t(omp_get_max_threads())) {
    touching_.resize(std::size_t(omp_get_max_threads()));
    touching_n_.resize(touching_.size());
    touching_first_.resize(touching_.size());
  }
  std::size_t parts = 1;
  if (event_buffers_.size() < std::size_t(omp_get_max_threads())) event_buffers_.resize(std::size_t(omp_get_max_threads()));
  // Single rate: each thread adds its block's pair results straight into its particles' sums after the
  // pair pass (below), in the order the per-particle gather used; multi-rate keeps the gather.
  const bool direct = !fast && verify.direct_sums;
  size_wall_cache();
  if (cross_out_.size() < std::size_t(omp_get_max_threads())) {
    cross_out_.resize(std::size_t(omp_get_max_threads()));
    cross_in_.resize(cross_out_.size());
  }
  // The cross lists follow the list's blocks: made again after a build, or (in the region) when the
  // thread count moved.
  const bool cross_stale = direct && (cross_builds_ != list.builds || cross_n_ != n);
  if (direct) {
    cross_builds_ = list.builds;
    cross_n_ = n;
  }
  // The skip records (wall_skip_) are made afresh after a list build, or when a mesh was re-gridded or the
  // particles changed in number; x_ref is the list's, so they need one.
  bool fresh = wall_skip_fresh_ || wall_skip_.size() != n * meshes.size() || list.x_ref.size() != n ||
               wall_skip_gen_.size() != meshes.size();
  for (std::size_t w = 0; !fresh && w < meshes.size(); ++w) fresh = wall_skip_gen_[w] != meshes[w].generation();
  if (fresh) {
    if (wall_skip_.size() != n * meshes.size()) wall_skip_.assign(n * meshes.size(), WallSkip{});
    wall_skip_angle_.resize(meshes.size());
    wall_skip_gen_.resize(meshes.size());
    for (std::size_t w = 0; w < meshes.size(); ++w) {
      wall_skip_angle_[w] = meshes[w].angle();
      wall_skip_gen_[w] = meshes[w].generation();
    }
    wall_skip_fresh_ = false;
  }
  const WallsSkip skip_mode = !verify.wall_skip || list.x_ref.size() != n ? kWallsQuery : fresh ? kWallsFresh : kWallsSkip;
  WallTally wsum;
  double t1 = 0;
  if (record)
    for (auto& b : event_buffers_) b.clear();
  // ---- pass 1: every listed pair once (half list), results stored per pair -----------------------------
  // Each thread takes one contiguous, ascending block of i holding an equal share of the listed pairs: the
  // half list stores a pair under its lower index, so equal blocks of i would give the first thread ~3/4
  // of the pairs (docs/performance.md "Threads and the wet step").
#pragma omp parallel if (parallel) reduction(max : max_ov)
  {
  const std::size_t nt = std::size_t(omp_get_num_threads()), th = std::size_t(omp_get_thread_num());
  const std::size_t i_lo = pair_block(list.offset, n, th, nt), i_hi = pair_block(list.offset, n, th + 1, nt);
  PairParams derived;
  // The thread's contact events, borrowed (thread_parts.hpp: no two threads push to vector objects that
  // share a cache line).
  Borrowed<std::vector<ContactEvent>> borrowed_events(event_buffers_[th]);
  std::vector<ContactEvent>& events = borrowed_events.get();
  const bool cross_fresh = cross_stale || (direct && int(nt) != cross_nt_);
  if (cross_fresh) {
    // This block's listed pairs whose second member lies in a later block (its rows are ascending, so
    // the pairs of a row that cross are its last ones), ascending.
    std::vector<int> out;
    out.swap(cross_out_[th]);
    out.clear();
    for (std::size_t i = i_lo; i < i_hi; ++i) {
      int q = list.offset[i + 1];
      while (q > list.offset[i] && std::size_t(list.j[q - 1]) >= i_hi) --q;
      for (; q < list.offset[i + 1]; ++q) out.push_back(q);
    }
    out.swap(cross_out_[th]);
  }
  // (a) Which listed pairs touch: every pair is tested and its index written, the count advanced only
  // for a contact, so the outcome (about half the listed pairs touch) costs no branch; a pair that has
  // just separated (flagged, rare) gets its spring cleared.
  std::vector<int>& touching = touching_[th];
  touching.resize(i_hi > i_lo ? std::size_t(list.offset[i_hi] - list.offset[i_lo]) : 0);
  int* tq = touching.data();
  int nc = 0;
  for (std::size_t i = i_lo; i < i_hi; ++i) {
    if (fast && fast[i]) continue;
    const Vec3 xi_ = p.x[i];
    const double ri = p.r[i];
    for (int q = list.offset[i]; q < list.offset[i + 1]; ++q) {
      const int k = list.j[q];
      const double rs = ri + p.r[k];
      bool in = norm2(xi_ - p.x[k]) < rs * rs;
      bool ended = (!in) & (list.active[q] != 0);
      if (fast) {  // a droplet's pairs belong to its sub-cycle
        in = in & !fast[k];
        ended = ended & !fast[k];
      }
      tq[nc] = q;
      nc += in;
      if (ended) list.end_contact(q);
    }
  }
  touching_n_[th] = nc;
  touching_first_[th] = i_lo;
#pragma omp single nowait
  parts = nt;
  // (b) The contacts, in list order (ascending i, then j). Hertz-Mindlin with the pair table (every scene
  // up to 256 materials) in batches of PairBatch::kB: gathered, evaluated by the vectorised kernel
  // (pair_batch.hpp: the same bits as pair_contact), scattered in order; otherwise one by one.
  std::size_t i = i_lo;
  int scalar_from = 0;
  if constexpr (std::is_same_v<Law, HertzMindlin>) {
    if (pairs.row(0) != nullptr) {
      thread_local PairBatch bt;  // (~11 KB a thread)
      int ii[PairBatch::kB], kk[PairBatch::kB], qq[PairBatch::kB];
      for (int u0 = 0; u0 < nc; u0 += PairBatch::kB) {
        const int nb = std::min(PairBatch::kB, nc - u0);
        for (int l = 0; l < nb; ++l) {
          const int q = tq[u0 + l];
          while (list.offset[i + 1] <= q) ++i;
          const int k = list.j[q];
          ii[l] = int(i); kk[l] = k; qq[l] = q;
          const Vec3 d = p.x[i] - p.x[k];
          bt.dx[l] = d.x; bt.dy[l] = d.y; bt.dz[l] = d.z;
          bt.ri[l] = p.r[i]; bt.rk[l] = p.r[k]; bt.mi[l] = p.m[i]; bt.mk[l] = p.m[k];
          bt.iIi[l] = p.inv_I[i]; bt.iIk[l] = p.inv_I[k];
          bt.vix[l] = p.v[i].x; bt.viy[l] = p.v[i].y; bt.viz[l] = p.v[i].z;
          bt.wix[l] = p.w[i].x; bt.wiy[l] = p.w[i].y; bt.wiz[l] = p.w[i].z;
          bt.vkx[l] = p.v[k].x; bt.vky[l] = p.v[k].y; bt.vkz[l] = p.v[k].z;
          bt.wkx[l] = p.w[k].x; bt.wky[l] = p.w[k].y; bt.wkz[l] = p.w[k].z;
          const Vec3& sp = list.xi[q];
          bt.sx[l] = sp.x; bt.sy[l] = sp.y; bt.sz[l] = sp.z;
          const PairParams& pp = pairs.row(p.mat[i])[p.mat[k]];
          bt.E[l] = pp.E_star; bt.G[l] = pp.G_star; bt.beta[l] = pp.beta; bt.mus[l] = pp.mu_s; bt.mur[l] = pp.mu_r;
        }
        hertz_batch(bt, nb, dt);
        for (int l = 0; l < nb; ++l) {
          const int q = qq[l];
          max_ov = std::max(max_ov, bt.ov[l]);
          list.xi[q] = Vec3{bt.sx[l], bt.sy[l], bt.sz[l]};
          list.res[q] = PairList::PairResult{Vec3{bt.fx[l], bt.fy[l], bt.fz[l]}, Vec3{bt.tix[l], bt.tiy[l], bt.tiz[l]}, Vec3{bt.tkx[l], bt.tky[l], bt.tkz[l]}};
          if (!list.active[q]) {
            list.active[q] = 1;
            if (record) events.push_back(ContactEvent{ii[l], kk[l], p.id[ii[l]], p.id[kk[l]], bt.approach[l]});
          }
        }
      }
      scalar_from = nc;
    }
  }
  for (int u = scalar_from; u < nc; ++u) {
    const int q = tq[u];
    while (list.offset[i + 1] <= q) ++i;
    const int k = list.j[q];
    const Vec3 d = p.x[i] - p.x[k];
    const double ri = p.r[i], rk = p.r[k];
    const double rs = ri + rk;
    const double dist = std::sqrt(norm2(d));
    const Vec3 nrm = d / dist;
    const double delta = rs - dist;
    max_ov = std::max(max_ov, delta / std::min(ri, rk));
    const PairParams* prow = pairs.row(p.mat[i]);  // nullptr: many materials, derived per contact
    const PairParams& pp = prow ? prow[p.mat[k]] : (derived = pairs.get(p.mat[i], p.mat[k]));
    Vec3 fi, ti, tk, vrel;
    pair_contact<Law>(pp, nrm, delta, ri, rk, p.m[i], p.m[k], p.v[i], p.w[i], p.v[k], p.w[k], p.inv_I[i], p.inv_I[k], dt, list.xi[q], fi, ti, tk, vrel);
    list.res[q] = PairList::PairResult{fi, ti, tk};
    if (!list.active[q]) {  // the contact began at this evaluation
      list.active[q] = 1;
      if (record)
        events.push_back(ContactEvent{int(i), k, p.id[i], p.id[k], -dot(vrel, nrm)});
    }
  }
  if (direct) {
    // ---- pass 2 (single rate): the block's particle sums, then its walls ------------------------------
    // A particle's sum is gravity, then its pairs' results in ascending partner order, then its walls:
    // the order of the per-particle gather (incidence, multi-rate below), so the bits are the same. The
    // partners below the block come first: the pairs of earlier blocks that reach into this one (their
    // threads wrote them before the barrier), ascending, hence in ascending partner for each particle.
    // Then the block's own contacts in list order (ascending i, then j): a particle k receives from its
    // partners i < k before its own pairs (k, j > k) are reached. Pairs reaching into a later block are
    // left to that block's thread.
#pragma omp barrier
#pragma omp master
    {
      t1 = omp_get_wtime();
      cross_nt_ = int(nt);  // (every thread read it before the barrier)
    }
    if (cross_fresh) {
      std::vector<int> in;
      in.swap(cross_in_[th]);
      in.clear();
      for (std::size_t s = 0; s < th; ++s)
        for (const int q : cross_out_[s])
          if (std::size_t(list.j[q]) >= i_lo && std::size_t(list.j[q]) < i_hi) in.push_back(q);
      in.swap(cross_in_[th]);
    }
    for (std::size_t k = i_lo; k < i_hi; ++k) {
      p.f[k] = gravity * p.m[k];
      p.t[k] = Vec3{};
      p.contacts[k] = 0;
    }
    for (const int q : cross_in_[th]) {
      if (!list.active[q]) continue;
      const int k = list.j[q];
      const PairList::PairResult& r = list.res[q];
      p.f[k] -= r.f_i;
      p.t[k] += r.t_j;
      ++p.contacts[k];
    }
    std::size_t a = i_lo;
    for (int u = 0; u < nc; ++u) {
      const int q = tq[u];
      while (list.offset[a + 1] <= q) ++a;
      const std::size_t k = std::size_t(list.j[q]);
      const PairList::PairResult& r = list.res[q];
      p.f[a] += r.f_i;
      p.t[a] += r.t_i;
      ++p.contacts[a];
      if (k < i_hi) {
        p.f[k] -= r.f_i;
        p.t[k] += r.t_j;
        ++p.contacts[k];
      }
    }
    WallTally wt;
    for (std::size_t k = i_lo; k < i_hi; ++k) particle_walls<Law>(k, dt, p.f[k], p.t[k], p.contacts[k], wt, skip_mode);
#pragma omp critical
    wsum.merge(wt);
  }
  }
  if (record) {
    // Each thread had one contiguous, ascending block of i, in thread order: the concatenation is ordered
    // by (i, j) for any thread count.
    contact_events.clear();
    for (const auto& b : event_buffers_) contact_events.insert(contact_events.end(), b.begin(), b.end());
  } else if (!contact_events.empty()) {
    contact_events.clear();
  }
  // The liquid transfer of this step scans these contacts (wet_transfer); with multi-rate the droplets'
  // contacts are not among them.
  touching_parts_ = fast ? 0 : parts;
  if (!direct) t1 = omp_get_wtime();
  // ---- pass 2 (multi-rate): per particle, gather pair results in fixed order, then walls ---------------
  if (!direct) {
  // Static, as the kicks: each thread gathers the forces of the slots it kicks, so p.f, p.t stay in its
  // cache; with the slots in Morton order (reorder_particles) a thread's slots are one region of the bed
  // and most pair results it reads it wrote itself in pass 1. (Dynamic chunks of 64, chosen when the slots
  // were in creation order to spread the wall work, moved every result between the cores: 1.6x slower at
  // 2 threads, docs/performance.md "Particle order".) Every result is per particle and the reductions are
  // order-free, so the outcome does not depend on the schedule.
#pragma omp parallel if (parallel)
  {
  WallTally wt;
#pragma omp for schedule(static)
  for (std::size_t k = 0; k < n; ++k) {
    if (fast && fast[k]) {  // a droplet: its forces come from the sub-cycle
      if (skip_mode == kWallsFresh)  // (queried at every step, should it stop being one before the next build)
        for (std::size_t w = 0; w < meshes.size(); ++w) wall_skip_[k * meshes.size() + w] = WallSkip{};
      continue;
    }
    Vec3 F = gravity * p.m[k], T{};
    int contacts = 0;
    for (int e = list.inc_offset[k]; e < list.inc_offset[k + 1]; ++e) {
      const int code = list.incidence[e];
      const int q = code >> 1;
      if (!list.active[q]) continue;
      ++contacts;
      const PairList::PairResult& r = list.res[q];
      if (code & 1) { F -= r.f_i; T += r.t_j; }
      else { F += r.f_i; T += r.t_i; }
    }
    particle_walls<Law>(k, dt, F, T, contacts, wt, skip_mode);
    p.f[k] = F;
    p.t[k] = T;
    p.contacts[k] = contacts;
  }
#pragma omp critical
  wsum.merge(wt);
  }
  }
  max_ov = std::max(max_ov, wsum.max_ov);
  const long long pw = wsum.pw, slot_over = wsum.slot_over;
  const bool overflow = wsum.overflow;
  timers.pairs += t1 - t0;
  timers.walls_gather += omp_get_wtime() - t1;
  last_max_overlap_ = max_ov;
  last_pw_ = pw;
  wall_queries_skipped_ += wsum.skipped;
  slot_overflows_ += slot_over;
  if (overflow)
    throw InstabilityError("a particle touches more than " + std::to_string(WallContactList::kCapacity) +
                           " wall features at once at step " + std::to_string(step_count) + ", t = " + std::to_string(time) +
                           " s: the mesh is much finer than the particles or the particle is deep inside a wall");
}

void System::remove_outside(bool checked) {
  if (!has_domain) return;
  const std::size_t n = p.size();
  const bool parallel = n >= kMinParallel;
  bool any = checked;
  if (!checked) {
#pragma omp parallel for schedule(static) if (parallel) reduction(|| : any)
    for (std::size_t i = 0; i < n; ++i)
      if (outside_domain(p.x[i])) any = true;
  }
  if (!any) return;
  // Rare path: compact particles, pair history and wall history with one old-to-new map.
  std::vector<char> keep(n, 1);
  long long gone = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (outside_domain(p.x[i])) {
      keep[i] = 0;
      ++gone;
    }
  removed += gone;
  remove_particles(keep);
}

void System::remove_particles(const std::vector<char>& keep) {
  if (wet.enabled) wet.release_removed(p, keep);
  const std::vector<int> map = p.compact(keep);
  if (wet.enabled) wet.compact(keep, map);
  // Events of particles that are gone leave with them; the others take their new slots (the map is
  // monotone, so the (i, j) order holds). Observers read contact_events after the step; fast_events_ are
  // multi-rate's droplet events of this step, merged after the bulk's forces. (A gone member left as slot
  // -1 was looked up as map[-1], out of bounds, by a second removal before the next step.)
  auto remap_events = [&map](std::vector<ContactEvent>& events) {
    std::size_t k = 0;
    for (const ContactEvent& e : events) {
      const int a = map[std::size_t(e.i)], b = map[std::size_t(e.j)];
      if (a >= 0 && b >= 0) events[k++] = ContactEvent{a, b, e.id_i, e.id_j, e.approach_speed};
    }
    events.resize(k);
  };
  remap_events(contact_events);
  remap_events(fast_events_);
  touching_parts_ = 0;
  list.remap(map);
  wall_hist.compact(map, p.size());
  force_rebuild_ = true;
}

void System::fit_meshes_to_radii() {
  // A mesh's feature grid reaches so far beyond a particle's radius; a particle grown past it would miss
  // features: re-grid.
  double rmax = 0;
  for (double r : p.r) rmax = std::max(rmax, r);
  for (auto& m : meshes)
    if (rmax + wall_reach_margin > m.reach()) m.prepare(rmax + wall_reach_margin);
}

std::size_t System::add_particle(int material, double radius, const Vec3& x, const Vec3& v) {
  const double density = materials[std::size_t(material)].density;
  p.add(next_id++, material, radius, density, x, v, {});
  p.f.back() = gravity * p.m.back();
  if (wet.enabled) {
    const Kind k = wet.kind(material);
    wet.L.add(k == Kind::Droplet ? 0.0 : p.m.back(), 0, 0);
    wet.incidence_stale = true;
  }
  wall_hist.resize_keep(p.size());
  force_rebuild_ = true;
  fit_meshes_to_radii();
  return p.size() - 1;
}

bool System::wall_footing(std::size_t i, int wall, double reach, WallFooting& out) const {
  // Query the wall with the radius inflated by `reach`: an overlap delta' of the inflated sphere means a gap
  // of reach - delta' for the real one. The deepest feature of that wall is the bridge's footing.
  WallContactList wl;
  wall_contacts(wall, p.x[i], p.r[i] + reach, wl);
  int best = -1;
  for (int c = 0; c < wl.n; ++c)
    if (best < 0 || wl.items[c].delta > wl.items[best].delta) best = c;
  if (best < 0) return false;
  out.gap = reach - wl.items[best].delta;
  out.normal = wl.items[best].normal;
  out.point = wl.items[best].point;
  out.velocity = wl.items[best].wall_velocity;
  return true;
}

void System::wet_forces() {
  if (!wet.enabled) return;
  wet.bridge_forces(p, dt, [this](std::size_t i, int wall, double reach, WallFooting& out) { return wall_footing(i, wall, reach, out); });
}

void System::wet_transfer() {
  if (!wet.enabled) return;
  TouchingPairs tp;
  if (touching_parts_ > 0) tp = TouchingPairs{&touching_, &touching_n_, &touching_first_, touching_parts_};
  touching_parts_ = 0;
  const std::vector<char>& keep = wet.transfer(p, list, wall_hist, contact_events, time, dt, tp.n_parts > 0 ? &tp : nullptr);
  if (!keep.empty()) {
    const double t0 = omp_get_wtime();
    remove_particles(keep);
    wet.timers.transfer += omp_get_wtime() - t0;
  }
  if (wet.spray(p, next_id, gravity, time, [this](const Vec3& x, double r) { return touches_wall(x, r); })) {
    wall_hist.resize_keep(p.size());
    force_rebuild_ = true;
  }
}

WetBalance System::wet_balance() const { return wet.balance(p); }

void System::check_state() {
  if (last_max_overlap_ > max_overlap_ratio) {
    // Rare path: find the offending contact to name it.
    std::ostringstream os;
    os << "overlap of " << last_max_overlap_ << " x the smaller radius exceeds safety.max_overlap_ratio = " << max_overlap_ratio
       << " " << where(time, step_count);
    for (std::size_t i = 0; i < p.size(); ++i)
      for (int q = list.offset[i]; q < list.offset[i + 1]; ++q) {
        const int k = list.j[q];
        const double delta = p.r[i] + p.r[k] - norm(p.x[i] - p.x[k]);
        if (delta / std::min(p.r[i], p.r[k]) >= last_max_overlap_ * (1 - 1e-12)) {
          char buf[256];
          std::snprintf(buf, sizeof buf, " (radii %.3g and %.3g mm, at heights %.3g and %.3g mm, speeds %.3g and %.3g m/s, approaching at %.3g m/s)",
                        1e3 * p.r[i], 1e3 * p.r[k], 1e3 * p.x[i].z, 1e3 * p.x[k].z, norm(p.v[i]), norm(p.v[k]),
                        dot(p.v[i] - p.v[k], normalized(p.x[k] - p.x[i])));
          os << " between particles " << p.id[i] << " and " << p.id[k] << buf;
          i = p.size() - 1;
          break;
        }
      }
    os << " (the time step is too large for the impact speeds, or the contact law is too soft)";
    throw InstabilityError(os.str());
  }
}

void System::report_bad(std::size_t i) const {
  std::ostringstream os;
  const Vec3 x = p.x[i], v = p.v[i];
  const bool finite = isfinite(x) && isfinite(v) && isfinite(p.w[i]);
  os << (finite ? "runaway kinetic energy: particle " : "non-finite state: particle ") << p.id[i] << " "
     << where(time, step_count) << " has position (" << x.x << ", " << x.y << ", " << x.z << ") m and velocity ("
     << v.x << ", " << v.y << ", " << v.z << ") m/s";
  if (finite) os << ", speed " << norm(v) << " m/s > safety.max_speed = " << max_speed << " m/s";
  throw InstabilityError(os.str());
}

void System::step() {
  if (!initialized_) initialize();
  reorder_particles();
  if (wet.enabled && bridge_sort_interval > 0 && step_count % bridge_sort_interval == 0) wet.sort_bridges();
  if (substeps > 1) {
    step_multirate();
    return;
  }
  const std::size_t n0 = p.size();
  const bool parallel = n0 >= kMinParallel;
  double ta = omp_get_wtime();
  const double h = 0.5 * dt;
  // The drift also tells whether a particle left the domain and whether one moved far enough from the
  // list's reference for a rebuild (PairList::needs_rebuild's rule, |x - x_ref| > rebuild_room()): one
  // pass over the positions and one parallel region fewer (docs/performance.md "The drift and the list's
  // check in one pass").
  const bool domain = has_domain;
  const bool check = !force_rebuild_ && list.x_ref.size() == n0;
  const double lim = list.rebuild_room(), lim2 = lim * lim;
  bool left = false, moved = !(lim > 0);  // (no room left: a rebuild, as needs_rebuild)
  const Vec3* xr = check ? list.x_ref.data() : nullptr;
#pragma omp parallel for schedule(static) if (parallel) reduction(|| : left, moved)
  for (std::size_t i = 0; i < n0; ++i) {
    p.v[i] += p.f[i] * (h * p.inv_m[i]);
    p.w[i] += p.t[i] * (h * p.inv_I[i]);
    p.x[i] += p.v[i] * dt;
    left = left || (domain && outside_domain(p.x[i]));
    // (a NaN position compares false, as in needs_rebuild: the step's checks report it, no build sees it)
    if (xr) moved = moved | (norm2(p.x[i] - xr[i]) > lim2);
  }
  time += dt;
  ++step_count;
  set_wall_time(time);
  if (left) remove_outside(true);
  double tb = omp_get_wtime();
  timers.integrate += tb - ta;
  // (a removal changed the particle count: the list is rebuilt; so is one that was never checked)
  if (force_rebuild_ || !check || moved || p.size() != n0) build_list();
  ta = omp_get_wtime();
  timers.neighbor += ta - tb;
  compute_forces_dispatch();
  finish_step(nullptr);
}

void System::finish_step(const std::uint8_t* skip) {
  // The second half kick (not of the particles flagged in skip: the multi-rate droplets, kicked in their
  // sub-steps), the safety checks, the contact capture and the liquid transfer.
  const double tb = omp_get_wtime(), h = 0.5 * dt;
  const std::size_t n = p.size();
  const bool parallel = n >= kMinParallel;
  long long bad = std::numeric_limits<long long>::max();
  const double vmax2 = std::min(max_speed * max_speed, std::numeric_limits<double>::max());
#pragma omp parallel for schedule(static) if (parallel) reduction(min : bad)
  for (std::size_t i = 0; i < n; ++i) {
    if (!(skip && skip[i])) {
      p.v[i] += p.f[i] * (h * p.inv_m[i]);
      p.w[i] += p.t[i] * (h * p.inv_I[i]);
    }
    const double v2 = norm2(p.v[i]);
    // !(v2 <= vmax2) is also true for NaN and inf (vmax2 is finite); v2 itself overflows to inf above
    // ~1.3e154 m/s. a - a is 0 for finite a and NaN otherwise, so one compare tests position and spin
    // (without a branch per component).
    const Vec3 &x = p.x[i], &w = p.w[i];
    const double z = (x.x - x.x) + (x.y - x.y) + (x.z - x.z) + (w.x - w.x) + (w.y - w.y) + (w.z - w.z);
    if (!(v2 <= vmax2) | !(z == 0)) bad = std::min(bad, (long long)i);
  }
  timers.integrate += omp_get_wtime() - tb;
  if (bad != std::numeric_limits<long long>::max()) report_bad(std::size_t(bad));
  check_state();
  if (capture_contacts) capture_contacts_now();
  wet_transfer();
}

// ---- multi-rate stepping (substeps > 1; docs/performance.md "Multi-rate stepping") --------------------
void System::droplet_pass_dispatch(double h, bool commit) {
  if (model == NormalModel::Hertz) droplet_pass<HertzMindlin>(h, commit);
  else droplet_pass<LinearSpringDashpot>(h, commit);
}

template <class Law>
void System::droplet_pass(double h, bool commit) {
  // The droplets' forces at sub-step sub_ (droplet_one), serial, in ascending droplet slot: the partners'
  // impulse sums do not depend on the thread count. commit = false (initialize): forces only, nothing booked.
  refresh_pair_first();
  WallTally wt;
  size_wall_cache();
  // Before the last sub-step only the droplets on the sub-step are evaluated (fine_, in the same ascending
  // order as fast_, whose coarse droplets wait for the last); the last and the initialization take every one.
  const std::vector<std::size_t>& todo = commit && sub_ < substeps ? fine_ : fast_;
  double max_ov = fast_max_ov_;
  for (const std::size_t k : todo) {
    if (frozen_[k]) continue;
    droplet_one<Law>(k, h, commit, sub_, anchor_sub_, nullptr, fast_events_, imp_touched_, wt, max_ov);
  }
  fast_max_ov_ = std::max(max_ov, wt.max_ov);
  fast_pw_ = wt.pw;
  slot_overflows_ += wt.slot_over;
  if (wt.overflow)
    throw InstabilityError("a droplet touches more than " + std::to_string(WallContactList::kCapacity) + " wall features at once at step " +
                           std::to_string(step_count) + ", sub-step " + std::to_string(sub_) + ": the mesh is much finer than the droplets");
}

template <class Law>
void System::droplet_one(std::size_t k, double h, bool commit, int sub, int anchor, const MeshPose* poses, std::vector<ContactEvent>& events,
                         std::vector<std::size_t>& touched, WallTally& wt, double& max_ov) {
  // Droplet k's forces at sub-step sub: the droplet at its own p.x, a bulk partner on its drift,
  // p.x + p.v (sub - anchor) h plus what the droplets' pushes moved it (fdx_, velocity fdv_), the walls at
  // this sub-step's time (poses, or the meshes' own). It writes the droplet's own state, its pairs' entries
  // and, with commit, its reaction impulses into its partners' imp_f_, imp_t_ (a partner it is the first to
  // touch in this bulk step goes to `touched`) and the contacts that begin to `events`.
  const double lag = double(sub - anchor) * h;
  auto pos = [&](std::size_t o) { return no_pair_[o] ? p.x[o] : p.x[o] + p.v[o] * lag + fdx_[o]; };
  // (a droplet's fdv_, fdw_ stay zero: only bulk partners are pushed)
  auto vel = [&](std::size_t o) { return p.v[o] + fdv_[o]; };
  auto spin = [&](std::size_t o) { return p.w[o] + fdw_[o]; };
  // A coarse droplet (droplet_bulk_step, its walls out of reach) is evaluated once, at the step's end,
  // over the whole step; commit = false (initialize) evaluates every droplet.
  const bool coarse = commit && coarse_[k];
  if (coarse && sub < substeps) return;
  const double hs = coarse ? dt : h;
  const Vec3 xk = p.x[k];
  const double rk = p.r[k];
  auto partner = [&](int code) { return pair_partner(code); };
  auto overlaps = [&](std::size_t o) {
    const double rs = rk + p.r[o];
    return norm2(xk - pos(o)) < rs * rs;
  };
  // First contact with an API that takes the droplet: it stops there and the transfer at the end of the
  // bulk step absorbs it, as the reference step absorbs it at its first step in contact (its momentum
  // goes to the API with its liquid; no contact force acts).
  bool freeze = false;
  if (commit && wet.enabled)
    for (int e = list.inc_offset[k]; e < list.inc_offset[k + 1] && !freeze; ++e) {
      const std::size_t o = partner(list.incidence[e]);
      freeze = wet.kind(p.mat[o]) == Kind::Api && overlaps(o) && wet.absorption(p, o, k).mass > 0;
    }
  if (freeze) {
    frozen_[k] = 1;
    for (int e = list.inc_offset[k]; e < list.inc_offset[k + 1]; ++e) {
      const int code = list.incidence[e], q = code >> 1;
      const std::size_t o = partner(code);
      if (overlaps(o)) {
        if (!list.active[q]) {
          list.active[q] = 1;
          const std::size_t a = std::min(o, k), b = std::max(o, k);
          events.push_back(ContactEvent{int(a), int(b), p.id[a], p.id[b], -dot(vel(a) - vel(b), normalized(pos(a) - pos(b)))});
        }
        list.res[q] = PairList::PairResult{};
      } else {
        list.end_contact(q);
      }
    }
    p.f[k] = gravity * p.m[k];
    p.t[k] = Vec3{};
    return;
  }
  Vec3 F = gravity * p.m[k], T{};
  int contacts = 0;
  for (int e = list.inc_offset[k]; e < list.inc_offset[k + 1]; ++e) {
    const int code = list.incidence[e], q = code >> 1;
    const std::size_t o = partner(code);
    const std::size_t a = code & 1 ? o : k, b = code & 1 ? k : o;  // the list's orientation (a < b)
    const Vec3 d = pos(a) - pos(b);
    const double rs = p.r[a] + p.r[b], dist2 = norm2(d);
    if (dist2 >= rs * rs) {
      list.end_contact(q);
      continue;
    }
    const double dist = std::sqrt(dist2);
    const Vec3 nrm = d / dist;
    const double delta = rs - dist;
    max_ov = std::max(max_ov, delta / std::min(p.r[a], p.r[b]));
    Vec3 fa, ta, tb, vrel;
    pair_contact<Law>(pairs.get(p.mat[a], p.mat[b]), nrm, delta, p.r[a], p.r[b], p.m[a], p.m[b], vel(a), spin(a), vel(b), spin(b),
                      p.inv_I[a], p.inv_I[b], hs, list.xi[q], fa, ta, tb, vrel);
    // The pair's reaction reaches the partner as an impulse after this pass (step_multirate), not through
    // the gather (which adds these zeros).
    list.res[q] = PairList::PairResult{};
    if (!list.active[q]) {
      list.active[q] = 1;
      if (commit) events.push_back(ContactEvent{int(a), int(b), p.id[a], p.id[b], -dot(vrel, nrm)});
    }
    ++contacts;
    const Vec3 fk = a == k ? fa : -fa, tk = a == k ? ta : tb, to = a == k ? tb : ta;
    F += fk;
    T += tk;
    if (commit) {
      if (!imp_flag_[o]) {
        imp_flag_[o] = 1;
        touched.push_back(o);
      }
      imp_f_[o] -= fk * hs;
      imp_t_[o] += to * hs;
    }
  }
  if (!coarse) particle_walls<Law>(k, h, F, T, contacts, wt, kWallsQuery, poses);  // (a coarse droplet's walls are out of reach)
  p.f[k] = F;
  p.t[k] = T;
  p.contacts[k] = contacts;
}

void System::refresh_pair_first() {
  if (first_builds_ == list.builds && pair_first_.size() == list.j.size()) return;
  pair_first_.resize(list.j.size());
  const std::size_t n = list.offset.empty() ? 0 : list.offset.size() - 1;
  for (std::size_t i = 0; i < n; ++i)
    for (int q = list.offset[i]; q < list.offset[i + 1]; ++q) pair_first_[std::size_t(q)] = int(i);
  first_builds_ = list.builds;
}

void System::droplet_open(std::size_t k, double h) {
  // The mode is judged on the velocity after the leading half kick; a droplet's first step (p.kick 0) is
  // judged with the bulk step's kick, the one it takes if its walls are out of reach.
  const bool kicked = p.kick[k] > 0;
  const double judged = kicked ? p.kick[k] : dt;
  coarse_[k] = droplet_bulk_step && droplet_walls_out_of_reach(k, p.v[k] + p.f[k] * (0.5 * judged * p.inv_m[k]));
  const double hk = 0.5 * (kicked ? p.kick[k] : coarse_[k] ? dt : h);
  p.v[k] += p.f[k] * (hk * p.inv_m[k]);
  p.w[k] += p.t[k] * (hk * p.inv_I[k]);
  p.x[k] += p.v[k] * (coarse_[k] ? dt : h);
}

void System::droplet_close(std::size_t k, int sub, double h) {
  if (frozen_[k] || (coarse_[k] && sub < substeps)) return;
  const double hk = 0.5 * (coarse_[k] ? dt : h);
  p.v[k] += p.f[k] * (hk * p.inv_m[k]);
  p.w[k] += p.t[k] * (hk * p.inv_I[k]);
  p.kick[k] = coarse_[k] ? dt : h;
}

void System::droplet_substep(std::size_t k, double h) {
  if (frozen_[k]) return;
  const double hh = 0.5 * h;
  p.v[k] += p.f[k] * (hh * p.inv_m[k]);
  p.w[k] += p.t[k] * (hh * p.inv_I[k]);
  p.x[k] += p.v[k] * h;
}

void System::partners_drift(const std::size_t* b, const std::size_t* e, double h) {
  for (; b != e; ++b) fdx_[*b] += fdv_[*b] * h;
}

void System::partners_react(const std::size_t* b, const std::size_t* e) {
  // This sub-step's impulse on each, in full (a partner is 12x a droplet's mass or more; momentum is exact
  // either way).
  for (; b != e; ++b) {
    const std::size_t o = *b;
    fdv_[o] += imp_f_[o] * p.inv_m[o];
    fdw_[o] += imp_t_[o] * p.inv_I[o];
    imp_f_[o] = imp_t_[o] = Vec3{};
  }
}

void System::droplet_groups() {
  // Union-find over the droplets of fast_ (by their place in it): two droplets listed with the same bulk
  // partner are in one group. Each group's root is its first droplet, so the groups come numbered by their
  // first droplet and each lists its droplets in ascending slot.
  const std::size_t nf = fast_.size();
  uf_.resize(nf);
  for (std::size_t i = 0; i < nf; ++i) uf_[i] = int(i);
  if (owner_.size() != p.size()) owner_.assign(p.size(), -1);
  auto find = [&](int a) {
    while (uf_[std::size_t(a)] != a) {
      uf_[std::size_t(a)] = uf_[std::size_t(uf_[std::size_t(a)])];
      a = uf_[std::size_t(a)];
    }
    return a;
  };
  auto partner = [&](int code) { return pair_partner(code); };
  for (std::size_t i = 0; i < nf; ++i) {
    const std::size_t k = fast_[i];
    for (int e = list.inc_offset[k]; e < list.inc_offset[k + 1]; ++e) {
      const std::size_t o = partner(list.incidence[e]);
      if (owner_[o] < 0) {
        owner_[o] = int(i);
      } else {
        const int a = find(int(i)), b = find(owner_[o]);
        if (a != b) uf_[std::size_t(std::max(a, b))] = std::min(a, b);
      }
    }
  }
  for (std::size_t i = 0; i < nf; ++i) {
    const std::size_t k = fast_[i];
    for (int e = list.inc_offset[k]; e < list.inc_offset[k + 1]; ++e) owner_[partner(list.incidence[e])] = -1;
  }
  // gcount_[root]: the group's size, then its first place in group_k_.
  gcount_.assign(nf, 0);
  for (std::size_t i = 0; i < nf; ++i) {
    uf_[i] = find(int(i));
    ++gcount_[std::size_t(uf_[i])];
  }
  group_off_.clear();
  int at = 0;
  for (std::size_t i = 0; i < nf; ++i)
    if (uf_[i] == int(i)) {
      group_off_.push_back(at);
      const int c = gcount_[i];
      gcount_[i] = at;
      at += c;
    }
  group_off_.push_back(at);
  group_k_.resize(nf);
  for (std::size_t i = 0; i < nf; ++i) group_k_[std::size_t(gcount_[std::size_t(uf_[i])]++)] = fast_[i];
}

void System::DropletBook::clear() {
  events.clear();
  keys.clear();
  touched.clear();
  wt = wt_last = WallTally{};
  max_ov = 0;
  coarse = fine_steps = done = 0;
  sp.clear();
  hw.clear();
  hf.clear();
  hx.clear();
  hfc.clear();
  htq.clear();
  q.clear();
  xi.clear();
  act.clear();
  res.clear();
}

void System::save_group(std::size_t g, DropletBook& b) {
  const std::size_t S = WallHistory::kSlots;
  for (int u = group_off_[g]; u < group_off_[g + 1]; ++u) {
    const std::size_t k = group_k_[std::size_t(u)];
    // The wall slots in use only: slots fill from the first, and a freed one is cleared (-1 and zeros), so
    // the free ones past the prefix are clear (WallHistory) and the restore clears them.
    int used = 0;
    while (used < int(S) && wall_hist.wall[k * S + std::size_t(used)] >= 0) ++used;
    b.sp.push_back(DropletBook::Saved{k, p.x[k], p.v[k], p.w[k], p.f[k], p.t[k], p.kick[k], p.contacts[k], used});
    for (std::size_t s = k * S; s < k * S + std::size_t(used); ++s) {
      b.hw.push_back(wall_hist.wall[s]);
      b.hf.push_back(wall_hist.feature[s]);
      b.hx.push_back(wall_hist.xi[s]);
      b.hfc.push_back(wall_hist.force[s]);
      b.htq.push_back(wall_hist.torque[s]);
    }
    for (int e = list.inc_offset[k]; e < list.inc_offset[k + 1]; ++e) {
      const int q = list.incidence[e] >> 1;
      b.q.push_back(q);
      b.xi.push_back(list.xi[std::size_t(q)]);
      b.act.push_back(list.active[std::size_t(q)]);
      b.res.push_back(list.res[std::size_t(q)]);
    }
  }
}

void System::restore_droplets() {
  const std::size_t S = WallHistory::kSlots;
  for (DropletBook& b : books_) {
    std::size_t at = 0;  // the droplet's first saved slot
    for (std::size_t i = 0; i < b.sp.size(); ++i) {
      const DropletBook::Saved& d = b.sp[i];
      const std::size_t k = d.k;
      p.x[k] = d.x;
      p.v[k] = d.v;
      p.w[k] = d.w;
      p.f[k] = d.f;
      p.t[k] = d.t;
      p.kick[k] = d.kick;
      p.contacts[k] = d.contacts;
      frozen_[k] = 0;
      coarse_[k] = 0;
      for (std::size_t s = 0; s < S; ++s) {
        const bool kept = s < std::size_t(d.slots);
        wall_hist.wall[k * S + s] = kept ? b.hw[at + s] : -1;
        wall_hist.feature[k * S + s] = kept ? b.hf[at + s] : 0;
        wall_hist.xi[k * S + s] = kept ? b.hx[at + s] : Vec3{};
        wall_hist.force[k * S + s] = kept ? b.hfc[at + s] : Vec3{};
        wall_hist.torque[k * S + s] = kept ? b.htq[at + s] : 0.0;
      }
      at += std::size_t(d.slots);
    }
    for (std::size_t u = 0; u < b.q.size(); ++u) {
      const std::size_t q = std::size_t(b.q[u]);
      list.xi[q] = b.xi[u];
      list.active[q] = b.act[u];
      list.res[q] = b.res[u];
    }
    for (const std::size_t o : b.touched) {
      fdx_[o] = fdv_[o] = fdw_[o] = imp_f_[o] = imp_t_[o] = Vec3{};
      imp_flag_[o] = 0;
    }
  }
}

template <class Law>
bool System::droplet_group_cycle(std::size_t g, DropletBook& b) {
  // Group g's N sub-steps, as the serial sub-cycle (step_multirate) takes them, restricted to its droplets
  // and their partners. false: a droplet strayed past the skin (the serial sub-cycle rebuilds the list
  // there, which moves every group's bulk positions: the step is taken again serially).
  const int N = substeps;
  const double h = dt / N;
  const double lim = list.rebuild_room(), lim2 = lim * lim;
  const std::size_t* k0 = group_k_.data() + group_off_[g];
  const std::size_t* k1 = group_k_.data() + group_off_[g + 1];
  const std::size_t nm = meshes.size();
  save_group(g, b);
  b.fine.clear();
  const std::size_t t_first = b.touched.size();  // this group's partners: b.touched[t_first ..]
  for (int sub = 1; sub <= N; ++sub) {
    if (sub == 1) {
      for (const std::size_t* it = k0; it != k1; ++it) {
        const std::size_t k = *it;
        coarse_[k] = 0;
        if (frozen_[k]) continue;
        droplet_open(k, h);
        ++(coarse_[k] ? b.coarse : b.fine_steps);
        if (!coarse_[k]) b.fine.push_back(k);
      }
    } else {
      for (const std::size_t k : b.fine) droplet_substep(k, h);
    }
    partners_drift(b.touched.data() + t_first, b.touched.data() + b.touched.size(), h);
    bool stray = false;
    if (sub == 1)
      for (const std::size_t* it = k0; it != k1; ++it) stray |= norm2(p.x[*it] - list.x_ref[*it]) > lim2;
    else
      for (const std::size_t k : b.fine) stray |= norm2(p.x[k] - list.x_ref[k]) > lim2;
    if (stray) return false;
    const MeshPose* ps = nm ? poses_.data() + std::size_t(sub) * nm : nullptr;
    WallTally& wt = sub < N ? b.wt : b.wt_last;
    auto eval = [&](std::size_t k) {
      if (frozen_[k]) return;
      const std::size_t e0 = b.events.size();
      droplet_one<Law>(k, h, true, sub, 0, ps, b.events, b.touched, wt, b.max_ov);
      for (std::size_t e = e0; e < b.events.size(); ++e) b.keys.push_back(std::uint64_t(sub) << 32 | std::uint64_t(k));
    };
    if (sub < N)
      for (const std::size_t k : b.fine) eval(k);
    else
      for (const std::size_t* it = k0; it != k1; ++it) eval(*it);
    partners_react(b.touched.data() + t_first, b.touched.data() + b.touched.size());
    if (sub < N)
      for (const std::size_t k : b.fine) droplet_close(k, sub, h);
    else
      for (const std::size_t* it = k0; it != k1; ++it) droplet_close(*it, sub, h);
  }
  return true;
}

template <class Law>
bool System::droplet_cycle_groups(double t0) {
  // The sub-cycle of step_multirate by groups (droplet_groups) on the team; false (the state as it was):
  // the caller takes the serial sub-cycle.
  const int N = substeps;
  const double h = dt / N;
  refresh_pair_first();
  size_wall_cache();
  if (group_builds_ != list.builds || group_nf_ != fast_.size()) {  // (the groups follow the list)
    droplet_groups();
    group_builds_ = list.builds;
    group_nf_ = fast_.size();
  }
  const std::size_t ng = group_off_.size() - 1;
  if (ng < 2 && !verify.droplet_groups_always) return false;
  const std::size_t nm = meshes.size();
  poses_.resize(std::size_t(N + 1) * nm);
  for (int s = 0; s <= N; ++s)  // (the serial sub-cycle's set_wall_time(t0 + s h), to the bit)
    for (std::size_t w = 0; w < nm; ++w) poses_[std::size_t(s) * nm + w] = meshes[w].pose_at(t0 + double(s) * h);
  const int team = omp_get_max_threads();
  if (books_.size() < std::size_t(team)) books_.resize(std::size_t(team));
  for (DropletBook& b : books_) b.clear();
  // group_w_[g]: the estimated work of groups 0 .. g - 1 (ng + 1 entries).
  group_w_.resize(ng + 1);
  group_w_[0] = 0;
  for (std::size_t g = 0; g < ng; ++g) {
    double w = 0;
    for (int u = group_off_[g]; u < group_off_[g + 1]; ++u) {
      const std::size_t k = group_k_[std::size_t(u)];
      w += p.kick[k] > 0 && p.kick[k] < dt ? double(N) : 1.0;
    }
    group_w_[g + 1] = group_w_[g] + w;
  }
  std::atomic<bool> failed{false};
#pragma omp parallel num_threads(team)
  {
    const std::size_t id = std::size_t(omp_get_thread_num()), nt = std::size_t(omp_get_num_threads());
    DropletBook& b = books_[id];
    // Groups in any order on any thread give the same bits: each writes only its droplets, their pairs and
    // its partners. Each thread takes a contiguous run of the groups (numbered by their first droplet, so a
    // compact run of slots, mostly in its core's cache from the bulk passes) with an equal share of the
    // estimated work: a droplet sub-cycled in the last step (its last kick shorter than the bulk step)
    // weighs N, one at the bulk step 1 (group_w_: the groups' cumulative weights).
    const std::size_t g_lo = std::size_t(std::lower_bound(group_w_.begin(), group_w_.end(), group_w_.back() * double(id) / double(nt)) - group_w_.begin());
    const std::size_t g_hi = id + 1 == nt ? ng : std::size_t(std::lower_bound(group_w_.begin(), group_w_.end(), group_w_.back() * double(id + 1) / double(nt)) - group_w_.begin());
    for (std::size_t g = g_lo; g < g_hi; ++g)
      if (!failed.load(std::memory_order_relaxed)) {
        if (droplet_group_cycle<Law>(g, b)) ++b.done;
        else failed.store(true, std::memory_order_relaxed);
      }
  }
  bool overflow = false;
  for (const DropletBook& b : books_) overflow = overflow || b.wt.overflow || b.wt_last.overflow;
  if (failed.load() || overflow) {  // (the serial sub-cycle stops on the overflow with its message)
    for (const DropletBook& b : books_) droplet_groups_undone += b.done;
    restore_droplets();
    ++droplet_group_fallbacks;
    return false;
  }
  ++droplet_group_steps;
  // The contacts that began, in the serial order (sub-step, then droplet slot; a droplet's own in order).
  ev_all_.clear();
  ev_order_.clear();
  for (const DropletBook& b : books_)
    for (std::size_t e = 0; e < b.events.size(); ++e) {
      ev_order_.emplace_back(b.keys[e], ev_all_.size());
      ev_all_.push_back(b.events[e]);
    }
  std::stable_sort(ev_order_.begin(), ev_order_.end(), [](const auto& a, const auto& c) { return a.first < c.first; });
  for (const auto& e : ev_order_) fast_events_.push_back(ev_all_[e.second]);
  long long pw = 0;
  for (const DropletBook& b : books_) {
    imp_touched_.insert(imp_touched_.end(), b.touched.begin(), b.touched.end());
    droplet_steps_coarse += b.coarse;
    droplet_steps_fine += b.fine_steps;
    fast_max_ov_ = std::max({fast_max_ov_, b.max_ov, b.wt.max_ov, b.wt_last.max_ov});
    pw += b.wt_last.pw;
    slot_overflows_ += b.wt.slot_over + b.wt_last.slot_over;
  }
  fast_pw_ = pw;
  sub_ = N + 1;
  set_wall_time(t0 + double(N) * h);  // (where the serial sub-cycle leaves the meshes)
  return true;
}

const std::uint8_t* System::fast_flags() const {
  return substeps > 1 && wet.enabled && no_pair_.size() == p.size() ? no_pair_.data() : nullptr;
}

bool System::droplet_walls_out_of_reach(std::size_t k, const Vec3& v) const {
  // Droplet k drifts v dt over the bulk step (v: its velocity after the leading half kick), a straight
  // segment: the sphere of radius r + |v| dt / 2 about the segment's middle holds every position of it.
  // A droplet holding wall history, or touching a wall at its last evaluation, stays on the sub-step.
  const int* hw = &wall_hist.wall[k * WallHistory::kSlots];
  if (hw[0] >= 0) return false;
  const double travel = std::sqrt(norm2(v)) * dt;
  const Vec3 mid = p.x[k] + v * (0.5 * dt);
  const double reach = p.r[k] + 0.5 * travel + 1e-9;  // (1 nm against round-off)
  WallContactList wl;
  const int np = int(planes.size()), nc = int(cylinders.size());
  for (int w = 0; w < np; ++w) planes[w].contacts(w, mid, reach, wl);
  for (int w = 0; w < nc; ++w) cylinders[w].contacts(np + w, mid, reach, wl);
  if (wl.n > 0) return false;
  // A mesh, at its pose now: the step's turn moves the droplet in the mesh's frame by at most
  // rho |omega| dt more (rho: its distance from the axis). A query of the whole cell, not of the candidate
  // cache, so that the choice is a function of the state alone (the cache is not checkpointed). The mesh's
  // grid holds every triangle within its reach (the largest radius): enough while the droplet's reach,
  // about its radius, stays below it; beyond that the droplet sub-cycles.
  for (std::size_t w = 0; w < meshes.size(); ++w) {
    const MeshWall& mw = meshes[w];
    const Vec3 rel = p.x[k] - mw.axis_point;
    const double rho = std::sqrt(std::max(0.0, norm2(rel) - dot(rel, mw.axis) * dot(rel, mw.axis))) + travel;
    const double rw = reach + rho * std::sqrt(norm2(mw.angular_velocity())) * dt;
    if (rw > mw.reach()) return false;
    mw.contacts(np + nc + int(w), mid, rw, wl);
    if (wl.n > 0) return false;
  }
  return true;
}

void System::prepare_fast() {
  // After a list build (no_pair_ flags the droplets): the droplets' slots and the sub-cycle's scratch.
  const std::size_t n = p.size();
  fast_.clear();
  if (wet.enabled && no_pair_.size() == n)
    for (std::size_t i = 0; i < n; ++i)
      if (no_pair_[i]) fast_.push_back(i);
  frozen_.assign(n, 0);
  coarse_.assign(n, 0);
  if (imp_f_.size() != n) {  // (all zero between steps)
    imp_f_.assign(n, Vec3{});
    imp_t_.assign(n, Vec3{});
    fdx_.assign(n, Vec3{});
    fdv_.assign(n, Vec3{});
    fdw_.assign(n, Vec3{});
    imp_flag_.assign(n, 0);
  }
}

void System::step_multirate() {
  const int N = substeps;
  const double h = dt / N, half = 0.5 * dt;
  const std::size_t n = p.size();
  const bool parallel = n >= kMinParallel;
  double ta = omp_get_wtime();
  // (fast_flags() is read again after every list build: a build resizes the flags)
  auto is_fast = [&](std::size_t i) { const std::uint8_t* f = fast_flags(); return f && f[i]; };
  // 1. The bulk's first half kick (a droplet kicks in its sub-steps).
  if (force_rebuild_ || list.x_ref.size() != n) build_list();  // (droplets inserted at the last step's end)
#pragma omp parallel for schedule(static) if (parallel)
  for (std::size_t i = 0; i < n; ++i) {
    if (is_fast(i)) continue;
    p.v[i] += p.f[i] * (half * p.inv_m[i]);
    p.w[i] += p.t[i] * (half * p.inv_I[i]);
  }
  // 2. The list must hold every pair that can touch within this step: a bulk particle moves |v| dt on its
  // drift, a droplet about as far (gravity and its contacts aside; a droplet that strays farther rebuilds
  // the list at that sub-step).
  {
    const double tb = omp_get_wtime();
    timers.integrate += tb - ta;
    const double lim = list.rebuild_room();
    bool need = !(lim > 0);
#pragma omp parallel for schedule(static) reduction(|| : need) if (parallel)
    for (std::size_t i = 0; i < n; ++i) {
      const double reach = std::sqrt(norm2(p.x[i] - list.x_ref[i])) + std::sqrt(norm2(p.v[i])) * dt * (is_fast(i) ? 1.5 : 1.0);
      if (reach > lim) need = true;
    }
    if (need) build_list();
    ta = omp_get_wtime();
    timers.neighbor += ta - tb;
  }
  prepare_fast();
  fast_events_.clear();
  fast_max_ov_ = 0;
  fast_pw_ = 0;
  anchor_sub_ = 0;
  const double t0 = time;
  // What the droplets' pushes added to their partners, into the partners' state.
  auto apply_pushes = [&] {
    for (const std::size_t o : imp_touched_) {
      p.x[o] += fdx_[o];
      p.v[o] += fdv_[o];
      p.w[o] += fdw_[o];
      fdx_[o] = fdv_[o] = fdw_[o] = Vec3{};
    }
  };
  // 3. The droplets' sub-cycle: N velocity-Verlet steps of h; with droplet_bulk_step, one step of dt for
  // a droplet whose walls are out of its reach (coarse_). A droplet's leading half kick takes the width of
  // its last trailing one (p.kick; h before its first), so that momentum stays exact when it changes mode.
  // With a team of threads the droplets take their sub-cycle in independent groups (the same bits; a stray
  // or a wall list's overflow sends the step back here, rolled back).
  const bool groups = !fast_.empty() && verify.droplet_groups && (verify.droplet_groups_always || (parallel && omp_get_max_threads() > 1));
  const bool grouped = groups && (model == NormalModel::Hertz ? droplet_cycle_groups<HertzMindlin>(t0) : droplet_cycle_groups<LinearSpringDashpot>(t0));
  if (!fast_.empty() && !grouped) {
    const double lim = list.rebuild_room(), lim2 = lim * lim;
    for (sub_ = 1; sub_ <= N; ++sub_) {
      if (sub_ == 1) {
        fine_.clear();
        for (const std::size_t k : fast_) {
          coarse_[k] = 0;
          if (frozen_[k]) continue;
          droplet_open(k, h);
          ++(coarse_[k] ? droplet_steps_coarse : droplet_steps_fine);
          if (!coarse_[k]) fine_.push_back(k);
        }
      } else {
        for (const std::size_t k : fine_) droplet_substep(k, h);
      }
      partners_drift(imp_touched_.data(), imp_touched_.data() + imp_touched_.size(), h);  // pushed partners drift their extra velocity
      set_wall_time(t0 + double(sub_) * h);
      // (after sub-step 1 only the droplets on the sub-step move: a coarse or frozen one was judged there)
      bool stray = false;
      for (const std::size_t k : sub_ == 1 ? fast_ : fine_) stray |= norm2(p.x[k] - list.x_ref[k]) > lim2;
      if (stray) {  // bulk positions to this sub-step, then a new list
#pragma omp parallel for schedule(static) if (parallel)
        for (std::size_t i = 0; i < n; ++i)
          if (!is_fast(i)) p.x[i] += p.v[i] * (double(sub_ - anchor_sub_) * h);
        apply_pushes();
        anchor_sub_ = sub_;
        build_list();
        ++droplet_stray_builds;
      }
      droplet_pass_dispatch(h, true);
      partners_react(imp_touched_.data(), imp_touched_.data() + imp_touched_.size());
      for (const std::size_t k : sub_ < N ? fine_ : fast_) droplet_close(k, sub_, h);
    }
  }
  // 4. The bulk's drift to the step's end, with what the droplets' pushes added to their partners.
  const double rest = anchor_sub_ == 0 ? dt : double(N - anchor_sub_) * h;
#pragma omp parallel for schedule(static) if (parallel)
  for (std::size_t i = 0; i < n; ++i)
    if (!is_fast(i)) p.x[i] += p.v[i] * rest;
  apply_pushes();
  for (const std::size_t o : imp_touched_) imp_flag_[o] = 0;
  imp_touched_.clear();
  double tb = omp_get_wtime();
  timers.droplets += tb - ta;
  time += dt;
  ++step_count;
  set_wall_time(time);
  remove_outside();
  ta = omp_get_wtime();
  if (force_rebuild_ || list.needs_rebuild(p.x)) build_list();
  tb = omp_get_wtime();
  timers.neighbor += tb - ta;
  // 5. The bulk's forces (the droplets' pairs and walls skipped) and its second half kick.
  compute_forces_dispatch();
  // The droplets' contact events join the bulk's, ordered by (i, j) as the wet transfer walks them.
  if (!fast_events_.empty()) {
    auto by_pair = [](const ContactEvent& x, const ContactEvent& y) { return x.i != y.i ? x.i < y.i : x.j < y.j; };
    std::sort(fast_events_.begin(), fast_events_.end(), by_pair);
    std::vector<ContactEvent> merged;
    merged.reserve(contact_events.size() + fast_events_.size());
    std::merge(contact_events.begin(), contact_events.end(), fast_events_.begin(), fast_events_.end(), std::back_inserter(merged), by_pair);
    contact_events.swap(merged);
  }
  last_max_overlap_ = std::max(last_max_overlap_, fast_max_ov_);
  last_pw_ += fast_pw_;
  finish_step(fast_flags());
}

void System::advance_to(double t_end) {
  while (time < t_end - 0.5 * dt) step();
}

std::vector<Vec3> System::wall_forces() const {
  std::vector<Vec3> out(wall_count());
  for (std::size_t q = 0; q < wall_hist.wall.size(); ++q)
    if (wall_hist.wall[q] >= 0) out[wall_hist.wall[q]] -= wall_hist.force[q];  // reaction on the wall
  return out;
}

Diagnostics System::diagnostics() const {
  Diagnostics d;
  // Impeller: torque the particles exert on the rotating meshes about their axes, and the power the drive
  // supplies to keep them turning (minus that torque times the angular velocity), summed in a fixed order.
  const int base = int(planes.size() + cylinders.size());
  for (std::size_t q = 0; q < wall_hist.wall.size(); ++q) {
    const int w = wall_hist.wall[q] - base;
    if (w < 0 || !meshes[w].rotating) continue;
    d.impeller_torque += wall_hist.torque[q];
    d.impeller_power -= wall_hist.torque[q] * dot(meshes[w].angular_velocity(), meshes[w].axis);
  }
  d.time = time;
  d.step = step_count;
  d.particles = (long long)p.size();
  d.removed = removed;
  double speed_sum = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double v2 = norm2(p.v[i]);
    d.kinetic_energy += 0.5 * p.m[i] * v2;
    d.rotational_energy += 0.5 * norm2(p.w[i]) / p.inv_I[i];
    const double s = std::sqrt(v2);
    speed_sum += s;
    d.max_speed = std::max(d.max_speed, s);
  }
  d.mean_speed = p.size() ? speed_sum / double(p.size()) : 0.0;
  long long pp = 0;
  for (auto a : list.active) pp += a != 0;
  d.pp_contacts = pp;
  d.pw_contacts = last_pw_;
  d.max_overlap_ratio = last_max_overlap_;
  return d;
}

}  // namespace granulate::dem
