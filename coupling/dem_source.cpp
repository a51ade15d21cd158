#include "granulate/coupling/dem_source.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <unordered_map>

#include "granulate/config.hpp"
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
  std::vector<double> per_class(n, 0.0);
  for (std::size_t q = 0; q < N.size(); ++q) per_class[q % n] += N[q];
  // The bed's granules and their solid volumes.
  std::vector<std::size_t> slot;
  std::vector<double> cur;
  for (std::size_t i = 0; i < s_.p.size(); ++i)
    if (is_granule(s_, i)) {
      slot.push_back(i);
      cur.push_back(granule_solid_volume(s_, i));
    }
  u.granules_before = slot.size();
  const ResamplePlan plan = resample_bed(cur, pivots_, per_class, residual_);
  if (plan.keep.empty() && plan.added.empty())
    throw std::invalid_argument("coupling: the PBM state at t = " + cfg::format_number(t) + " s leaves no granule in the bed (" +
                                std::to_string(cur.size()) + " granules of " + cfg::format_number(bed_volume()) + " m^3 against classes from " +
                                cfg::format_number(pivots_.front()) + " m^3)");
  u.merged = plan.removed.size();
  // 1. Merged granules: their bridges rupture (each side takes its liquid back), then their liquid goes to
  // a kept granule (round robin over the kept ones): the liquid stays in the bed.
  std::vector<char> keep(s_.p.size(), 1);
  for (std::size_t r : plan.removed) keep[slot[r]] = 0;
  if (s_.wet.enabled && !plan.removed.empty() && !plan.keep.empty()) {
    auto& L = s_.wet.L;
    s_.wet.rupture_bridges_of(s_.p, keep);
    std::size_t j = 0;
    for (std::size_t r : plan.removed) {
      const std::size_t from = slot[r], to = slot[plan.keep[j++ % plan.keep.size()]];
      L.ew[to] += L.ew[from]; L.eb[to] += L.eb[from]; L.iw[to] += L.iw[from]; L.ib[to] += L.ib[from];
      L.ew[from] = L.eb[from] = L.iw[from] = L.ib[from] = 0;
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
    if (st < stages || !plan.added.empty()) dem::run_window(s_, double(o_.stage_steps) * s_.dt, {});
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
  // No state, or the start: a probe of the bed as it is.
  if (!N.empty() && why != "start") updates_.push_back(update_bed(t, N));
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
  PbmKernels k = pbm_kernels(w, pivots_, o_.coalescence, c_.speed_max);
  for (std::size_t c = 0; c < k.compartments; ++c) {
    if (o_.kernel == "all") {
      k.beta[c] = w.comp[c].beta;
      k.psi[c].assign(k.psi[c].size(), 1.0);
    } else if (o_.kernel == "wet") {
      k.beta[c] = k.beta_wet[c];
      k.psi[c].assign(k.psi[c].size(), 1.0);
    }
    // The PBM counts granules per compartment (numbers, not densities): its kernel is beta / V_c, 1/s per
    // pair (0 for a compartment that was empty).
    const double V = w.comp[c].volume;
    for (double& b : k.beta[c]) b = V > 0 ? b / V : 0.0;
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
