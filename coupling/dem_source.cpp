#include "granulate/coupling/dem_source.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "granulate/config.hpp"
#include "granulate/coupling/arrival.hpp"
#include "granulate/coupling/resample.hpp"
#include "granulate/dem/window.hpp"

namespace granulate::coupling {

using dem::Kind;
using dem::System;

DemWindowSource::DemWindowSource(System& s, const CouplingConfig& c, std::vector<double> pivots, DemSourceOptions o, double gap)
    : s_(s), c_(c), pivots_(std::move(pivots)), o_(std::move(o)), gap_(gap), rng_(o_.seed) {
  if (pivots_.size() != std::size_t(c_.classes.count))
    throw std::invalid_argument("coupling: " + std::to_string(pivots_.size()) + " PBM classes against " + std::to_string(c_.classes.count) +
                                " coupling classes");
  if (o_.kernel != "wet-stokes" && o_.kernel != "wet" && o_.kernel != "all")
    throw std::invalid_argument("coupling kernel '" + o_.kernel + "': expected wet-stokes, wet or all");
  c_.compare.clear();  // the coupled run measures the first definition only
  last_dem_time_ = s_.time;
}

double DemWindowSource::bed_volume() const {
  double v = 0;
  for (std::size_t i = 0; i < s_.p.size(); ++i)
    if (is_granule(s_, i)) v += granule_solid_volume(s_, i);
  return v;
}

std::vector<double> DemWindowSource::class_numbers() const {
  std::vector<double> n(pivots_.size(), 0.0);
  std::size_t outside = 0;
  for (std::size_t i = 0; i < s_.p.size(); ++i) {
    if (!is_granule(s_, i)) continue;
    const int k = size_class(granule_solid_volume(s_, i), c_.classes);
    if (k < 0) ++outside;
    else n[std::size_t(k)] += 1;
  }
  if (outside > 0)
    throw std::invalid_argument("coupling.classes: " + std::to_string(outside) + " of the bed's granules lie outside the classes [" +
                                cfg::format_number(c_.classes.v_min) + ", " +
                                cfg::format_number(c_.classes.v_min * std::pow(c_.classes.ratio, double(c_.classes.count))) +
                                ") m^3: widen v_min / count");
  return n;
}

double DemWindowSource::granule_liquid(std::size_t i) const {
  return s_.wet.enabled ? granule_liquid_mass(s_, i) / s_.wet.liq.density : 0.0;
}

SourceState DemWindowSource::state() const {
  SourceState st;
  st.residual = residual_;
  std::ostringstream os;
  os << rng_;
  st.rng = os.str();
  st.last_comp = last_comp_;
  st.last_split = last_split_;
  st.rpm_now = rpm_now_;
  st.last_update = last_update_;
  st.last_dem_time = last_dem_time_;
  st.penetration_credit = penetration_credit_;
  return st;
}

void DemWindowSource::restore(const SourceState& st) {
  residual_ = st.residual;
  std::istringstream is(st.rng);
  is >> rng_;
  if (!is) throw std::invalid_argument("coupled checkpoint: the window source's random stream cannot be read");
  last_comp_ = st.last_comp;
  last_split_ = st.last_split;
  rpm_now_ = st.rpm_now;
  last_update_ = st.last_update;
  last_dem_time_ = st.last_dem_time;
  penetration_credit_ = st.penetration_credit;
}

namespace {
/// Class of a granule's solid volume, or the nearest class at the grid's ends (the bed after an update
/// holds pivot volumes; before the first it is checked to lie in the classes).
std::size_t class_of(double v, const ClassesConfig& c) {
  const int k = size_class(v, c);
  if (k >= 0) return std::size_t(k);
  return v < c.v_min ? 0 : std::size_t(c.count - 1);
}
}  // namespace

std::vector<double> DemWindowSource::liquid_state(double* above) const {
  const std::vector<double>& y = o_.liquid_pivots;
  const std::size_t n = pivots_.size(), ny = y.size(), nc = std::size_t(c_.compartments.count());
  if (ny == 0) throw std::logic_error("liquid_state: the source has no liquid pivots");
  std::vector<double> N(nc * n * ny, 0.0);
  double excess = 0;
  for (std::size_t i = 0; i < s_.p.size(); ++i) {
    if (!is_granule(s_, i)) continue;
    const int cc = i < last_comp_.size() ? last_comp_[i] : 0;
    const std::size_t c = cc >= 0 && std::size_t(cc) < nc ? std::size_t(cc) : 0;
    const std::size_t k = class_of(granule_solid_volume(s_, i), c_.classes);
    const double l = granule_liquid(i);
    const LiquidSplit sp = split_liquid(l, y);
    const std::size_t base = (c * n + k) * ny;
    N[base + sp.lo] += sp.a;
    if (sp.a < 1) N[base + sp.lo + 1] += 1 - sp.a;
    if (l > y.back()) excess += l - y.back();
  }
  if (above) *above = excess;
  return N;
}

void DemWindowSource::apply_process(double t) {
  if (o_.rpm) {
    const double rpm = o_.rpm(t);
    if (rpm > 0 && rpm != rpm_now_) {
      for (auto& m : s_.meshes)
        if (m.rotating) m.set_speed(rpm * 2 * M_PI / 60.0, s_.time);
      rpm_now_ = rpm;
    }
  }
}

void DemWindowSource::set_bed_liquid(const std::vector<double>& N, BedUpdate& u) {
  const std::vector<double>& y = o_.liquid_pivots;
  const std::size_t n = pivots_.size(), ny = y.size();
  auto& w = s_.wet;
  const double rho = w.liq.density;
  // The PBM's numbers per (solid class, liquid class), summed over its compartments, and its totals.
  std::vector<double> number(n * ny, 0.0);
  for (std::size_t q = 0; q < N.size(); ++q) number[q % (n * ny)] += N[q];
  for (std::size_t q = 0; q < number.size(); ++q) {
    u.liquid_pbm += number[q] * y[q % ny];
    u.solid_pbm += number[q] * pivots_[q / ny];
  }
  // Droplets still in flight from the last window's probe spray: their liquid is not the process's (the
  // PBM counts the sprayed liquid), so they leave, booked as set by the coupling.
  std::vector<char> keep(s_.p.size(), 1);
  bool any = false;
  for (std::size_t i = 0; i < s_.p.size(); ++i)
    if (w.kind(s_.p.mat[i]) == Kind::Droplet) {
      u.droplets_removed += (w.L.ew[i] + w.L.eb[i]) / rho;
      w.water_coupled -= w.L.ew[i];
      w.binder_coupled -= w.L.eb[i];
      w.L.ew[i] = w.L.eb[i] = 0;
      keep[i] = 0;
      any = true;
    }
  if (any) s_.remove_particles(keep);
  // The granules by class, with their liquid now.
  std::vector<std::vector<std::size_t>> members(n);
  double solid = 0, ext_binder = 0, ext_liquid = 0;
  for (std::size_t i = 0; i < s_.p.size(); ++i) {
    if (!is_granule(s_, i)) continue;
    const double v = granule_solid_volume(s_, i);
    solid += v;
    members[class_of(v, c_.classes)].push_back(i);
    u.liquid_before += granule_liquid(i);
    ext_binder += w.L.eb[i];
    ext_liquid += w.L.ew[i] + w.L.eb[i];
  }
  // A granule that was dry takes its liquid at the bed's mean surface concentration (the nozzle's when
  // nothing is wet yet: WBA's binder solution, DBA's water).
  double c_new = ext_liquid > 0 ? ext_binder / ext_liquid : (w.nozzles.empty() ? 0.0 : w.nozzles[0].concentration);
  std::vector<std::pair<std::size_t, double>> target;
  double assigned = 0;
  for (std::size_t k = 0; k < n; ++k) {
    std::vector<double> cur;
    for (std::size_t i : members[k]) cur.push_back(granule_liquid(i));
    const std::vector<double> l = assign_liquid(cur, std::vector<double>(number.begin() + long(k * ny), number.begin() + long((k + 1) * ny)), y);
    for (std::size_t j = 0; j < l.size(); ++j) {
      target.emplace_back(members[k][j], l[j]);
      assigned += l[j];
    }
  }
  // The bed's liquid-to-solid ratio is the PBM's (its numbers are the bed's up to the whole-granule
  // rounding): one factor on the rank assignment. A PBM whose liquid fell on no granule of the bed (too
  // few of a class) gives it by surface, x^(2/3).
  const double total = u.solid_pbm > 0 ? u.liquid_pbm * solid / u.solid_pbm : 0.0;
  if (!(assigned > 0) && total > 0) {
    assigned = 0;
    for (auto& [i, l] : target) assigned += (l = std::pow(granule_solid_volume(s_, i), 2.0 / 3.0));
  }
  const double f = assigned > 0 ? total / assigned : 0.0;
  // A granule whose bridges hold more than its new liquid: its bridges rupture first (each side takes back
  // what it gave, so no granule's liquid changes), then it takes its share.
  std::vector<char> intact(s_.p.size(), 1);
  bool rupture = false;
  for (const auto& [i, l] : target)
    if (w.L.bridged[i] > 0 && l * f * rho < w.L.bridged[i]) {
      intact[i] = 0;
      rupture = true;
    }
  if (rupture) w.rupture_bridges_of(s_.p, intact);
  for (const auto& [i, l] : target) u.pores_before += (w.L.iw[i] + w.L.ib[i]) / rho;
  // Penetration over the process time the DEM did not run: the process time since the last update less
  // the DEM time since the last liquid set (the window, its settling and this update's growth stages, in
  // all of which the DEM penetrated by its own Washburn term). DEM time beyond the process time (windows
  // that follow each other, each with its settling) is carried as a negative credit against later
  // updates, so that over the run the bed penetrates for the process time once (docs/coupling.md
  // "PBM -> DEM"). Over that time each granule's liquid arrives as it came, in steps of at most
  // arrival_step, its surface penetrating the pores by the DEM's exact Washburn uptake (WetModel::penetrate)
  // after each (arrival.hpp: set once and penetrated for the whole time, every drop had been there from the
  // stretch's start).
  u.dem_time_between = s_.time - last_dem_time_;
  penetration_credit_ += (u.t - last_update_) - u.dem_time_between;
  const double T = penetration_credit_ > 0 ? penetration_credit_ : 0.0;
  for (auto& [i, l] : target) {
    double mass = l * f * rho - w.L.bridged[i];
    if (mass < 0) {
      ++u.liquid_short;
      mass = 0;
    }
    const double m0 = w.L.ew[i] + w.L.eb[i] + w.L.iw[i] + w.L.ib[i];
    const std::size_t g = i;
    u.penetrated += arrive_and_penetrate(
                        m0, mass, T, o_.arrival_step, [&](double m) { w.set_liquid(s_.p, g, m, c_new); },
                        [&](double dt) { return w.penetrate(s_.p, g, dt); }) /
                    rho;
  }
  // What the set itself did to the pores (capacity overflow, losses beyond the surface): the pores now less
  // what penetrated.
  for (const auto& [i, l] : target) u.pores_after += (w.L.iw[i] + w.L.ib[i]) / rho;
  u.pores_after -= u.penetrated;
  if (T > 0) {
    u.penetration_time = T;
    penetration_credit_ = 0;
  }
  last_update_ = u.t;
  last_dem_time_ = s_.time;
  for (std::size_t i = 0; i < s_.p.size(); ++i)
    if (is_granule(s_, i)) u.liquid_after += granule_liquid(i);
}

namespace {
/// Ends a window as soon as the statistics have finished one.
struct StopAfterOne : dem::StepObserver {
  const KernelStatistics* st = nullptr;
  bool after_step(System&) override { return st->windows().empty(); }
};
/// Mean kinetic energy over the steps of a window, sampled every 10 steps.
struct KineticEnergy : dem::StepObserver {
  double sum = 0;
  long long n = 0, k = 0;
  bool after_step(System& s) override {
    if (k++ % 10) return true;
    double e = 0;
    for (std::size_t i = 0; i < s.p.size(); ++i) e += 0.5 * s.p.m[i] * norm2(s.p.v[i]);
    sum += e;
    ++n;
    return true;
  }
  double mean() const { return n ? sum / double(n) : 0.0; }
};
}  // namespace

void DemWindowSource::settle(BedUpdate& u) {
  const double t0 = s_.time;
  double prev = -1;
  u.settled = false;
  while (s_.time - t0 < o_.settle_max - 0.5 * s_.dt) {
    KineticEnergy ke;
    dem::run_window(s_, std::min(o_.settle_chunk, o_.settle_max - (s_.time - t0)), {&ke});
    const double e = ke.mean();
    if (prev >= 0 && std::fabs(e - prev) <= o_.settle_tolerance * std::max(e, prev)) {
      u.settled = true;
      break;
    }
    prev = e;
  }
  u.settle_time = s_.time - t0;
}

BedUpdate DemWindowSource::update_bed(double t, const std::vector<double>& N) {
  BedUpdate u;
  u.t = t;
  const std::size_t n = pivots_.size();
  if (N.empty() || N.size() % n != 0) throw std::invalid_argument("coupling: a PBM state of " + std::to_string(N.size()) + " numbers for " + std::to_string(n) + " classes");
  const std::size_t ny = std::max<std::size_t>(1, o_.liquid_pivots.size());
  if (N.size() % (n * ny) != 0)
    throw std::invalid_argument("coupling: a PBM state of " + std::to_string(N.size()) + " numbers for " + std::to_string(n) + " x " +
                                std::to_string(ny) + " classes");
  std::vector<double> per_class(n, 0.0);
  for (std::size_t q = 0; q < N.size(); ++q) per_class[(q / ny) % n] += N[q];
  // The bed's granules and their solid volumes.
  std::vector<std::size_t> slot;
  std::vector<double> cur;
  for (std::size_t i = 0; i < s_.p.size(); ++i)
    if (is_granule(s_, i)) {
      slot.push_back(i);
      cur.push_back(granule_solid_volume(s_, i));
    }
  u.granules_before = slot.size();
  // Rank: by size class, and within a class by height in the bed, so that the granules that grow are the
  // highest of their class. Large granules ride on top of a high-shear bed, and a sphere grown in place
  // under the impeller would be squeezed between blade and floor (measured: with the size order alone, a
  // WBA run with dynamic compartments went unstable at 41 granules larger than the 8 mm gap).
  double z_lo = INFINITY, z_hi = -INFINITY;
  for (std::size_t i : slot) {
    z_lo = std::min(z_lo, s_.p.x[i].z);
    z_hi = std::max(z_hi, s_.p.x[i].z);
  }
  std::vector<double> key(slot.size());
  for (std::size_t k = 0; k < slot.size(); ++k)
    key[k] = double(class_of(cur[k], c_.classes)) + 0.999 * (z_hi > z_lo ? (s_.p.x[slot[k]].z - z_lo) / (z_hi - z_lo) : 0.0);
  const ResamplePlan plan = resample_bed(cur, pivots_, per_class, residual_, &key);
  if (plan.keep.empty() && plan.added.empty())
    throw std::invalid_argument("coupling: the PBM state at t = " + cfg::format_number(t) + " s leaves no granule in the bed (" +
                                std::to_string(cur.size()) + " granules of " + cfg::format_number(bed_volume()) + " m^3 against classes from " +
                                cfg::format_number(pivots_.front()) + " m^3)");
  u.merged = plan.removed.size();
  // 1. Merged granules: their bridges rupture (each side takes its liquid back), then their liquid goes
  // where their solid went: to the kept granules that grow, in proportion to their growth (surface to
  // surface, pores to pores), round robin over the kept ones where none grows. Sent to granules
  // regardless of their growth, the merged pores' liquid overflowed the small ones' pores at every
  // update and left the pores (measured: docs/performance.md "Coupling", measurement 5).
  std::vector<char> keep(s_.p.size(), 1);
  for (std::size_t r : plan.removed) keep[slot[r]] = 0;
  if (s_.wet.enabled && !plan.removed.empty() && !plan.keep.empty()) {
    auto& L = s_.wet.L;
    s_.wet.rupture_bridges_of(s_.p, keep);
    std::vector<double> gain(plan.keep.size());
    double total_gain = 0;
    for (std::size_t k = 0; k < plan.keep.size(); ++k) total_gain += (gain[k] = std::max(0.0, plan.volume[k] - cur[plan.keep[k]]));
    if (total_gain > 0) {
      double ew = 0, eb = 0, iw = 0, ib = 0;
      for (std::size_t r : plan.removed) {
        const std::size_t from = slot[r];
        ew += L.ew[from]; eb += L.eb[from]; iw += L.iw[from]; ib += L.ib[from];
        L.ew[from] = L.eb[from] = L.iw[from] = L.ib[from] = 0;
      }
      for (std::size_t k = 0; k < plan.keep.size(); ++k) {
        if (gain[k] <= 0) continue;
        const std::size_t to = slot[plan.keep[k]];
        const double f = gain[k] / total_gain;
        L.ew[to] += ew * f; L.eb[to] += eb * f; L.iw[to] += iw * f; L.ib[to] += ib * f;
      }
    } else {
      std::size_t j = 0;
      for (std::size_t r : plan.removed) {
        const std::size_t from = slot[r], to = slot[plan.keep[j++ % plan.keep.size()]];
        L.ew[to] += L.ew[from]; L.eb[to] += L.eb[from]; L.iw[to] += L.iw[from]; L.ib[to] += L.ib[from];
        L.ew[from] = L.eb[from] = L.iw[from] = L.ib[from] = 0;
      }
    }
  }
  // The kept granules by id (slots move when the merged ones are removed), with their old and new radii.
  std::vector<std::int64_t> ids;
  std::vector<double> r_old, r_new;
  double worst = 0;
  for (std::size_t k = 0; k < plan.keep.size(); ++k) {
    const std::size_t i = slot[plan.keep[k]];
    ids.push_back(s_.p.id[i]);
    r_old.push_back(s_.p.r[i]);
    // A wet API's radius follows its solid volume as a dry sphere's does (the DEM's API is a solid
    // sphere whose pores hold liquid); its liquid is kept.
    const double r = std::cbrt(3 * plan.volume[k] / (4 * M_PI));
    r_new.push_back(r);
    worst = std::max(worst, std::fabs(r / s_.p.r[i] - 1));
  }
  if (!plan.removed.empty()) s_.remove_particles(keep);
  // Slots by id, found anew after every DEM stretch (particles leave the domain, droplets are absorbed).
  std::unordered_map<std::int64_t, std::size_t> at;
  auto locate = [&] {
    at.clear();
    for (std::size_t i = 0; i < s_.p.size(); ++i) at.emplace(s_.p.id[i], i);
  };
  // 2. Growth (or shrinkage) in stages, each followed by a few steps: overlaps grow by at most
  // growth_stage of a radius at a time and the contacts push the bed apart gently.
  const long long stages = std::clamp<long long>((long long)std::ceil(worst / o_.growth_stage), 1, 1000);
  for (long long st = 1; st <= stages; ++st) {
    locate();
    const double f = double(st) / double(stages);
    dem::ParticleUpdate pu;
    for (std::size_t k = 0; k < ids.size(); ++k) {
      const auto it = at.find(ids[k]);
      if (it == at.end()) continue;  // left the domain meanwhile
      pu.index.push_back(it->second);
      pu.radius.push_back(r_old[k] + (r_new[k] - r_old[k]) * f);
    }
    s_.apply(pu);
    if (st < stages || !plan.added.empty()) {
      // Relax: a soft bed (G = 1 MPa: a contact lasts ~170 steps) needs more than a few steps when
      // neighbours grow together, so the stage's steps repeat while the largest overlap stays above
      // relax_overlap (measured: with 20 steps a stage, two neighbouring granules grown from 2 to 2.52 mm
      // reached half a radius of overlap).
      long long done = 0;
      do {
        const long long s0 = s_.step_count;
        dem::run_window(s_, double(o_.stage_steps) * s_.dt, {});
        done += s_.step_count - s0;
      } while (s_.diagnostics().max_overlap_ratio > o_.relax_overlap && done < o_.relax_max_steps);
      if (s_.diagnostics().max_overlap_ratio > o_.relax_overlap) ++u.relax_capped;
      u.growth_steps += done;
    }
  }
  locate();
  // 3. Split-off granules beside a kept one of the largest sizes, where they overlap nothing.
  double not_placed = 0;
  if (!plan.added.empty()) {
    std::vector<std::size_t> parents;
    for (std::int64_t id : ids)
      if (at.count(id)) parents.push_back(at.at(id));
    std::sort(parents.begin(), parents.end(), [&](std::size_t a, std::size_t b) { return s_.p.r[a] > s_.p.r[b]; });
    std::uniform_real_distribution<double> uni(-1.0, 1.0);
    std::size_t next_parent = 0;
    for (double v : plan.added) {
      const double r = std::cbrt(3 * v / (4 * M_PI));
      bool placed = false;
      for (int tries = 0; tries < 200 && !placed && !parents.empty(); ++tries) {
        const std::size_t par = parents[next_parent++ % parents.size()];
        Vec3 d{uni(rng_), uni(rng_), uni(rng_)};
        if (norm2(d) < 1e-6 || norm2(d) > 1) continue;
        d = normalized(d);
        const Vec3 x = s_.p.x[par] + d * (s_.p.r[par] + r + 1e-6);
        bool free = !s_.touches_wall(x, r);
        if (s_.has_domain)
          free = free && x.x - r > s_.domain_lo.x && x.y - r > s_.domain_lo.y && x.z - r > s_.domain_lo.z && x.x + r < s_.domain_hi.x &&
                 x.y + r < s_.domain_hi.y && x.z + r < s_.domain_hi.z;
        for (std::size_t k = 0; k < s_.p.size() && free; ++k) {
          const double sep = r + s_.p.r[k];
          if (norm2(s_.p.x[k] - x) < sep * sep) free = false;
        }
        if (!free) continue;
        s_.add_particle(s_.p.mat[par], r, x, s_.p.v[par]);
        placed = true;
        ++u.added;
      }
      if (!placed) not_placed += v;
    }
  }
  residual_ = plan.residual + not_placed;
  u.residual = residual_;
  u.not_placed = not_placed;
  if (!o_.liquid_pivots.empty() && s_.wet.enabled) set_bed_liquid(N, u);
  settle(u);
  u.bed_volume = bed_volume();
  for (std::size_t i = 0; i < s_.p.size(); ++i) {
    if (!is_granule(s_, i)) continue;
    ++u.granules_after;
    if (gap_ > 0 && 2 * s_.p.r[i] > gap_) ++u.too_large;
  }
  return u;
}

WindowReport DemWindowSource::window(double t, const std::vector<double>& N, const std::string& why) {
  WindowReport rep;
  const double w0 = omp_get_wtime(), d0 = s_.time;
  const long long steps0 = s_.step_count;
  // The process schedule at t: the impeller's speed before the bed settles, the nozzles off while the
  // bed is updated and settles and on for the statistics window only while the process sprays.
  apply_process(t);
  const bool spray = s_.wet.enabled && !s_.wet.nozzles.empty() && o_.spraying;
  // No state, or the start: a probe of the bed as it is (the penetration clock starts with it).
  if (why == "start") last_dem_time_ = s_.time;
  if (!N.empty() && why != "start") {
    if (spray) s_.wet.set_spraying(false, s_.time);
    updates_.push_back(update_bed(t, N));
  }
  if (spray) s_.wet.set_spraying(o_.spraying(t), s_.time);
  // One statistics window from now.
  CouplingConfig cc = c_;
  cc.window.start = s_.time;
  KernelStatistics st(cc, s_, std::string(), false, 0);
  StopAfterOne stop;
  stop.st = &st;
  const double longest = cc.window.max_relative_error > 0 ? cc.window.max_length : cc.window.length;
  dem::run_window(s_, longest + 10 * s_.dt, {&st, &stop});
  if (st.windows().empty())
    throw std::runtime_error("coupling: the DEM window at process time " + std::to_string(t) + " s ended before its statistics did");
  const WindowStats& w = st.windows()[0];
  windows_.push_back(w);
  last_comp_.assign(s_.p.size(), 0);
  for (std::size_t i = 0; i < s_.p.size(); ++i) last_comp_[i] = st.compartment(i);
  // A kernel per pair of liquid-carrying granules is counted over the PBM's carriers at this window (its
  // state N; at the start, the bed it starts from), so that the PBM's rate here is the one measured.
  std::vector<double> share;
  if (o_.liquid_pairs && !o_.liquid_pivots.empty() && s_.wet.enabled) {
    const std::size_t nc = std::size_t(c_.compartments.count()), ny = o_.liquid_pivots.size();
    const std::vector<double> state = why == "start" || N.size() != nc * pivots_.size() * ny ? liquid_state() : N;
    share = carrier_share_of(state, nc, pivots_.size(), ny);
  }
  PbmKernels k = pbm_kernels(w, pivots_, o_.coalescence, c_.speed_max, o_.liquid_pairs, share.empty() ? nullptr : &share);
  if (o_.balanced_exchange && k.compartments > 1) {
    std::vector<double> pop;
    for (const auto& c : w.comp) pop.push_back(c.number);
    k.exchange = balanced_exchange(w.transitions, pop, w.end - w.start);
  }
  for (std::size_t c = 0; c < k.compartments; ++c) {
    if (o_.kernel == "all" || o_.kernel == "wet") {
      const WindowStats::Compartment& wc = w.comp[c];
      const bool all = o_.kernel == "all";
      k.beta[c] = all ? wc.beta : k.beta_wet[c];
      k.psi[c].assign(k.psi[c].size(), 1.0);
      for (std::size_t q = 0; q < k.beta_rel_err[c].size(); ++q) {
        const double events = all ? wc.collisions[q] : (wc.wet_collisions.empty() ? 0.0 : wc.wet_collisions[q]);
        k.events[c][q] = events;
        k.beta_rel_err[c][q] = counting_error(events, wc.C_err.empty() ? 0.0 : wc.C_err[q], wc.C_poisson_err.empty() ? 0.0 : wc.C_poisson_err[q]);
      }
    }
    // The PBM counts granules per compartment (numbers, not densities): its kernel is beta / V_c, 1/s per
    // pair (0 for a compartment that was empty).
    const double V = w.comp[c].volume;
    for (double& b : k.beta[c]) b = V > 0 ? b / V : 0.0;
  }
  // The spray split: where the window's spray went. A window without spray (the process is not spraying,
  // or nothing was absorbed yet) keeps the last measured split, or shares by the compartments' populations.
  double split_sum = 0;
  for (double x : k.spray_split) split_sum += x;
  if (split_sum > 0) last_split_ = k.spray_split;
  else if (!last_split_.empty()) k.spray_split = last_split_;
  else {
    double pop = 0;
    for (const auto& c : w.comp) pop += c.number;
    k.spray_split.assign(k.compartments, pop > 0 ? 0.0 : 1.0 / double(k.compartments));
    for (std::size_t c = 0; c < k.compartments && pop > 0; ++c) k.spray_split[c] = w.comp[c].number / pop;
  }
  // A compartment the PBM holds less than one granule in cannot take a share of the spray (its few
  // granules' liquid would run off the grid): its share goes to the others in proportion to theirs.
  if (!N.empty() && k.spray_split.size() == k.compartments) {
    const std::size_t per = N.size() / k.compartments;
    std::vector<double> split = k.spray_split;
    double kept = 0;
    for (std::size_t c = 0; c < k.compartments; ++c) {
      double pop = 0;
      for (std::size_t q = c * per; q < (c + 1) * per; ++q) pop += N[q];
      if (pop < 1) split[c] = 0;
      kept += split[c];
    }
    if (kept > 0 && kept < 1 - 1e-15) {
      for (double& x : split) x /= kept;
      k.spray_split = split;
    }
  }
  kernels_.push_back(k);
  const double rate = o_.with_spray && o_.sprayed_volume_rate ? o_.sprayed_volume_rate(t) : 0.0;
  rep.update = kernel_update(k, rate);
  if (!o_.with_spray) rep.update.spray_rates.clear();
  rep.dem_steps = s_.step_count - steps0;
  rep.dem_time = s_.time - d0;
  rep.wall_seconds = omp_get_wtime() - w0;
  rep.note = w.reason;
  return rep;
}

}  // namespace granulate::coupling
