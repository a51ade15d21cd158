#include "granulate/coupling/statistics.hpp"

#include <H5Cpp.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <stdexcept>

#include "granulate/coupling/compartments.hpp"
#include "granulate/coupling/granules.hpp"
#include "granulate/coupling/rates.hpp"
#include "granulate/dem/binder_solution.hpp"
#include "granulate/errors.hpp"
#include "granulate/h5.hpp"
#include "granulate/version.hpp"

namespace granulate::coupling {

using dem::Kind;
using dem::System;

int size_class(double volume, const ClassesConfig& c) {
  if (!(volume >= c.v_min)) return -1;
  const double k = std::floor(std::log(volume / c.v_min) / std::log(c.ratio));
  if (!(k < double(c.count))) return -1;
  // Guard the edges against rounding in the logarithm: the class is the one whose [edge, edge ratio) holds v.
  long i = long(k);
  const double lo = c.v_min * std::pow(c.ratio, double(i));
  if (volume < lo && i > 0) --i;
  else if (volume >= lo * c.ratio && i + 1 < c.count) ++i;
  return int(i);
}

// ---- one window's statistics in HDF5 (kernels.h5, and couple.h5's windows) --------------------------------

void write_window_stats(H5::Group& g, const WindowStats& w) {
  const std::size_t n = w.classes;
  const std::size_t bins = !w.comp.empty() && n > 0 ? w.comp[0].speed_hist.size() / (n * n) : 0;
  h5::attr(g, "start", w.start);
  h5::attr(g, "end", w.end);
  h5::attr(g, "steps", w.steps);
  h5::attr(g, "batches", w.batches);
  h5::attr(g, "reason", w.reason);
  h5::attr(g, "out_of_range_granule_steps", w.out_of_range);
  h5::attr(g, "other_contacts", w.other_contacts);
  const std::size_t nc = w.compartments;
  h5::dataset(g, "exchange", w.exchange, {nc, nc});
  h5::dataset(g, "transitions", w.transitions, {nc, nc});
  h5::dataset(g, "cross_collisions", w.cross, {n, n});
  for (std::size_t k = 0; k < nc; ++k) {
    const auto& c = w.comp[k];
    char cname[32];
    std::snprintf(cname, sizeof cname, "c%zu", k);  // (not "c" + to_string: GCC 12's -Wrestrict false positive)
    H5::Group cg = g.createGroup(cname);
    h5::attr(cg, "number", c.number);
    h5::attr(cg, "solid_volume", c.solid_volume);
    h5::attr(cg, "volume", c.volume);
    h5::dataset(cg, "collisions", c.collisions, {n, n});
    h5::dataset(cg, "C", c.C, {n, n});
    h5::dataset(cg, "C_err", c.C_err, {n, n});
    h5::dataset(cg, "C_poisson_err", c.C_poisson_err, {n, n});
    h5::dataset(cg, "beta", c.beta, {n, n});
    h5::dataset(cg, "beta_err", c.beta_err, {n, n});
    std::vector<double> measured(c.beta_measured.begin(), c.beta_measured.end());
    h5::dataset(cg, "beta_measured", measured, {n, n});
    h5::dataset(cg, "beta_filled", c.beta_filled, {n, n});
    h5::attr(cg, "fit_K", c.fit_K);
    h5::attr(cg, "fit_exponent", c.fit_exponent);
    h5::dataset(cg, "N_mean", c.N_mean, {n});
    h5::dataset(cg, "NN_mean", c.NN_mean, {n, n});
    h5::dataset(cg, "impact_speed_mean", c.speed_mean, {n, n});
    h5::dataset(cg, "impact_speed_histogram", c.speed_hist, {n, n, bins});
    if (!c.C_wet.empty()) {
      h5::attr(cg, "spray_received", c.spray_received);
      h5::dataset(cg, "wet_collisions", c.wet_collisions, {n, n});
      h5::dataset(cg, "C_wet", c.C_wet, {n, n});
      h5::dataset(cg, "NL_mean", c.NL_mean, {n});
      h5::dataset(cg, "NNL_mean", c.NNL_mean, {n, n});
      h5::dataset(cg, "bridges_per_granule", c.bridges_per_granule, {n});
      h5::dataset(cg, "bridge_force_mean", c.bridge_force_mean, {n});
      h5::dataset(cg, "capillary_number_mean", c.capillary_number_mean, {n});
      h5::dataset(cg, "liquid_external", c.liquid_external, {n});
      h5::dataset(cg, "liquid_internal", c.liquid_internal, {n});
      h5::dataset(cg, "liquid_external_wet", c.liquid_external_wet, {n});
      h5::dataset(cg, "viscosity_mean", c.viscosity_mean, {n});
      h5::dataset(cg, "surface_tension_mean", c.surface_tension_mean, {n});
      h5::dataset(cg, "dem_granules", c.dem_granules, {n});
      h5::dataset(cg, "dem_granule_members", c.dem_granule_members, {WindowStats::kMaxMembers});
      h5::attr(cg, "dem_granules_total", c.dem_granules_total);
      h5::attr(cg, "dem_granules_out_of_range", c.dem_granules_out_of_range);
    }
  }
  if (!w.spray_split.empty()) h5::dataset(g, "spray_split", w.spray_split, {nc});
}

// ---- kernels.h5 ------------------------------------------------------------------------------------------

/// kernels.h5, shared by the observers of one run (the first compartment definition at the root, the
/// others under /partitions/NAME).
struct KernelFile {
  std::unique_ptr<H5::H5File> file;
  bool resumed = false;
  double resume_time = 0;
};

std::shared_ptr<KernelFile> open_kernel_file(const std::string& path, const CouplingConfig& c, bool resume, double resume_time,
                                             std::uint64_t hash) {
  H5::Exception::dontPrint();
  auto k = std::make_shared<KernelFile>();
  k->resume_time = resume_time;
  if (resume && std::filesystem::exists(path)) {
    k->file = std::make_unique<H5::H5File>(path, H5F_ACC_RDWR);
    k->resumed = true;
    return k;
  }
  const std::size_t n = std::size_t(c.classes.count);
  k->file = std::make_unique<H5::H5File>(path, H5F_ACC_TRUNC);
  H5::Group root = k->file->openGroup("/");
  h5::attr(root, "format", std::string("granulate-kernels"));
  h5::attr(root, "schema_version", 2LL);
  h5::attr(root, "granulate_version", std::string(kVersion));
  char hb[32];
  std::snprintf(hb, sizeof hb, "%016llx", (unsigned long long)hash);
  h5::attr(root, "config_hash", std::string(hb));
  h5::attr(root, "solid_fraction", c.solid_fraction);
  h5::attr(root, "separation_time", c.separation_time);
  h5::attr(root, "min_collisions", double(c.window.min_collisions));
  H5::Group cl = k->file->createGroup("/classes");
  std::vector<double> edges(n + 1), pivots(n);
  for (std::size_t i = 0; i <= n; ++i) edges[i] = c.classes.v_min * std::pow(c.classes.ratio, double(i));
  for (std::size_t i = 0; i < n; ++i) pivots[i] = edges[i] * std::sqrt(c.classes.ratio);
  h5::dataset(cl, "edges", edges, {n + 1});
  h5::dataset(cl, "pivots", pivots, {n});
  if (!c.compare.empty()) k->file->createGroup("/partitions");
  k->file->flush(H5F_SCOPE_GLOBAL);
  return k;
}

namespace {
/// What kernels.h5 says of a compartment definition (attributes of its root group).
std::string describe_definition(const CompartmentConfig& d) {
  char buf[160];
  if (d.mode == "dynamic") {
    std::string t = "external-liquid viscosity";
    if (!d.viscosities.empty()) {
      t += " thresholds [";
      for (std::size_t k = 0; k < d.viscosities.size(); ++k) {
        std::snprintf(buf, sizeof buf, "%s%g", k ? ", " : "", d.viscosities[k]);
        t += buf;
      }
      return t + "] Pa s";
    }
    if (d.viscosity) {
      std::snprintf(buf, sizeof buf, " threshold %g Pa s", *d.viscosity);
      return t + buf;
    }
    return t + " threshold liquid.high_viscosity";
  }
  const auto& z = d.zone;
  if (z.box) return "box";
  if (z.cylinder) return "annulus";
  if (z.spray) {
    std::snprintf(buf, sizeof buf, "spray cone footprint on the upper %g of the bed height", z.upper());
    return buf;
  }
  if (!z.cuts.empty()) {
    std::string t = "layers of the bed height, cuts at [";
    for (std::size_t k = 0; k < z.cuts.size(); ++k) {
      std::snprintf(buf, sizeof buf, "%s%g", k ? ", " : "", z.cuts[k]);
      t += buf;
    }
    return t + "]";
  }
  std::snprintf(buf, sizeof buf, "upper %g of the bed height", z.upper());
  return buf;
}
}  // namespace

struct KernelStatistics::Writer {
  std::shared_ptr<KernelFile> kf;
  std::string root;  // "" (the file's root) or "/partitions/NAME"
  long long next = 0;
  std::size_t n = 0;
  Writer(std::shared_ptr<KernelFile> f, const std::string& partition, const CouplingConfig& c) : kf(std::move(f)) {
    n = std::size_t(c.classes.count);
    root = partition.empty() ? "" : "/partitions/" + partition;
    H5::H5File& file = *kf->file;
    if (kf->resumed) {
      H5::Group w = file.openGroup(root + "/windows");
      std::vector<std::string> names;
      for (hsize_t i = 0; i < w.getNumObjs(); ++i) names.push_back(w.getObjnameByIdx(i));
      std::sort(names.begin(), names.end());
      for (const auto& nm : names) {
        double end = 0;
        w.openGroup(nm).openAttribute("end").read(H5::PredType::NATIVE_DOUBLE, &end);
        if (end > kf->resume_time + 1e-12) w.unlink(nm);  // written after the checkpoint: the resumed run writes it again
        else ++next;
      }
      file.flush(H5F_SCOPE_GLOBAL);
      return;
    }
    H5::Group g = partition.empty() ? file.openGroup("/") : file.createGroup(root);
    h5::attr(g, "compartment_mode", c.compartments.mode);
    h5::attr(g, "compartments", (long long)c.compartments.count());
    h5::attr(g, "definition", describe_definition(c.compartments));
    if (!partition.empty()) h5::attr(g, "name", partition);
    file.createGroup(root + "/windows");
    file.flush(H5F_SCOPE_GLOBAL);
  }
  void write(const WindowStats& w) {
    char name[32];
    std::snprintf(name, sizeof name, "/windows/w%05lld", next++);
    H5::H5File& file = *kf->file;
    H5::Group g = file.createGroup(root + name);
    write_window_stats(g, w);
    file.flush(H5F_SCOPE_GLOBAL);
  }
};

// ---- the observer ----------------------------------------------------------------------------------------

namespace {
/// The concentration at which the binder solution reaches viscosity mu (the viscosity rises with it,
/// binder_solution.hpp), by bisection; 0 below water's, infinity above the solubility's.
double concentration_at(double mu) {
  if (mu <= dem::binder::viscosity(0.0)) return 0.0;
  if (mu > dem::binder::viscosity(dem::binder::kMaxConcentration)) return std::numeric_limits<double>::infinity();
  double lo = 0, hi = dem::binder::kMaxConcentration;
  for (int it = 0; it < 200 && hi - lo > 1e-15; ++it) {
    const double mid = 0.5 * (lo + hi);
    (dem::binder::viscosity(mid) >= mu ? hi : lo) = mid;
  }
  return hi;
}

CouplingConfig with_definition(const CouplingConfig& c, const std::string& partition) {
  if (partition.empty()) return c;
  for (const auto& d : c.compare)
    if (d.name == partition) {
      CouplingConfig out = c;
      out.compartments = d;  // (the CompartmentConfig part)
      return out;
    }
  throw std::invalid_argument("coupling.compare has no entry named '" + partition + "'");
}
}  // namespace

KernelStatistics::KernelStatistics(const CouplingConfig& c, const System& s, std::string file, bool resume, std::uint64_t hash)
    : KernelStatistics(c, s, file.empty() ? nullptr : open_kernel_file(file, c, resume, s.time, hash), "") {}

KernelStatistics::KernelStatistics(const CouplingConfig& c, const System& s, std::shared_ptr<KernelFile> file, const std::string& partition)
    : c_(with_definition(c, partition)), name_(partition) {
  n_ = std::size_t(c.classes.count);
  const CompartmentConfig& d = c_.compartments;
  nc_ = d.count();
  dynamic_ = d.mode == "dynamic";
  box_ = bool(d.zone.box);
  cyl_ = bool(d.zone.cylinder);
  spray_ = d.zone.spray;
  if (cyl_) cyl_zone_ = *d.zone.cylinder;
  if (box_) {
    box_lo_ = d.zone.box->min;
    box_hi_ = d.zone.box->max;
  }
  if (spray_) {
    for (const auto& nz : s.wet.nozzles) cones_.push_back(SprayCone{nz.position, normalized(nz.direction), nz.spray_radius, nz.half_angle});
    if (cones_.empty()) throw InputError("coupling: zone.spray needs a spray nozzle");
  }
  if (dynamic_) {
    if (!s.wet.enabled) throw InputError("coupling.compartments.mode: dynamic compartments need a wet scene (a `liquid` section)");
    // Thresholds in viscosity, classified in concentration (one division per granule and step): each
    // boundary's band edges are found once here.
    std::vector<double> mus = d.viscosities;
    if (mus.empty()) mus.push_back(d.viscosity ? *d.viscosity : s.wet.liq.high_viscosity);
    threshold_ = mus.front();
    for (double mu : mus) {
      const double band = d.hysteresis * mu;
      cut_.push_back(concentration_at(mu));
      cut_lo_.push_back(concentration_at(mu - band));
      cut_hi_.push_back(concentration_at(mu + band));
    }
  }
  if (file) writer_ = std::make_unique<Writer>(std::move(file), partition, c_);
}

std::vector<std::unique_ptr<KernelStatistics>> kernel_statistics(const CouplingConfig& c, const System& s, const std::string& file, bool resume,
                                                                 std::uint64_t hash) {
  std::vector<std::unique_ptr<KernelStatistics>> out;
  std::shared_ptr<KernelFile> kf = file.empty() ? nullptr : open_kernel_file(file, c, resume, s.time, hash);
  out.push_back(std::make_unique<KernelStatistics>(c, s, kf, ""));
  for (const auto& d : c.compare) out.push_back(std::make_unique<KernelStatistics>(c, s, kf, d.name));
  return out;
}

KernelStatistics::~KernelStatistics() = default;

int KernelStatistics::evaluate(const System& s, std::size_t i, int previous) const {
  if (!is_granule(s, i)) return -1;
  if (dynamic_) {
    // zone_by_viscosity(viscosity(c), threshold, hysteresis, previous) for each threshold, with the bands in
    // concentration (`layered`); a dry granule is in compartment 0.
    const auto& L = s.wet.L;
    const double ext = L.ew[i] + L.eb[i];
    if (!(ext > 0)) return 0;
    return layered(L.eb[i] / ext, cut_.data(), cut_lo_.data(), cut_hi_.data(), int(cut_.size()), previous);
  }
  if (box_) return zone_by_box(s.p.x[i], box_lo_, box_hi_, band_, previous);
  if (cyl_) return zone_by_annulus(s.p.x[i], cyl_zone_.r_min, cyl_zone_.r_max, cyl_zone_.z_min, cyl_zone_.z_max, band_, previous);
  if (spray_) return zone_by_spray(s.p.x[i], cones_, z_cut_, band_, previous);
  if (!cut_.empty()) return layered(s.p.x[i].z, cut_.data(), cut_lo_.data(), cut_hi_.data(), int(cut_.size()), previous);
  return zone_by_height(s.p.x[i].z, z_cut_, band_, previous);
}

void KernelStatistics::track(const System& s) {
  new_slots_ = false;
  // Slots change when particles are removed (absorbed droplets, particles leaving the domain) and grow
  // when droplets are sprayed: the compartments follow the ids.
  const std::size_t np = s.p.size();
  if (ids_.size() == np && std::equal(ids_.begin(), ids_.end(), s.p.id.begin())) return;
  // Where each slot's particle was before (or none: a new particle). Usually the survivors kept their
  // order (a removal compacts in order, an insertion appends a new, larger id): one walk over both id
  // lists finds them, in O(n) and without hashing (during a spray the slots change every ~10-20 steps).
  // After a reordering of the slots the walk fails and a hash of the old ids does it.
  std::vector<std::size_t>& from = from_;
  from.assign(np, std::size_t(-1));
  std::int64_t max_old = std::numeric_limits<std::int64_t>::min();
  for (const std::int64_t id : ids_) max_old = std::max(max_old, id);
  bool walked = !verify_slots_by_hash;
  for (std::size_t i = 0, o = 0; i < np && walked; ++i) {
    const std::int64_t id = s.p.id[i];
    if (id > max_old) continue;  // newer than every old particle
    while (o < ids_.size() && ids_[o] != id) ++o;
    if (o == ids_.size()) walked = false;
    else from[i] = o++;
  }
  if (!walked) {
    std::unordered_map<std::int64_t, std::size_t> old;
    old.reserve(ids_.size());
    for (std::size_t i = 0; i < ids_.size(); ++i) old.emplace(ids_[i], i);
    for (std::size_t i = 0; i < np; ++i) {
      const auto it = old.find(s.p.id[i]);
      from[i] = it == old.end() ? std::size_t(-1) : it->second;
    }
  }
  std::vector<int> comp(np, -1), cls(np, -1);
  std::vector<double> water(np, -1.0), vol(np, -1.0);  // -1: not known yet (a new particle)
  for (std::size_t i = 0; i < np; ++i) {
    const std::size_t o = from[i];
    if (o == std::size_t(-1)) continue;
    comp[i] = comp_[o];
    if (o < water_.size()) water[i] = water_[o];
    if (o < vol_.size()) vol[i] = vol_[o];
    if (o < cls_.size()) cls[i] = cls_[o];
  }
  ids_.assign(s.p.id.begin(), s.p.id.end());
  new_slots_ = true;
  comp_ = std::move(comp);
  water_ = std::move(water);
  vol_ = std::move(vol);
  cls_ = std::move(cls);
}

void KernelStatistics::begin(const System& s) {
  open_ = true;
  t0_ = s.time;
  samples_ = 0;
  // Fixed windows end on a counted schedule (start + k length, as the output rows are), so that window
  // boundaries and rows meet at the same steps and never drift.
  // The schedule starts at window.start, or where the first window really began if that was later (a
  // resumed run, a system already past the start).
  if (begun_ == 0) anchor_ = s.time > c_.window.start + s.dt ? s.time : c_.window.start;
  ++begun_;
  due_ = c_.window.max_relative_error > 0 ? t0_ + c_.window.length : anchor_ + double(begun_) * c_.window.length;
  steps_ = 0;
  const std::size_t nc = nc_, nn = n_ * n_;
  batch_len_ = c_.window.length / double(c_.window.batches);
  const auto& z = c_.compartments.zone;
  if (c_.compartments.mode == "static") {
    if (z.box) {
      const Vec3 d = z.box->max - z.box->min;
      band_ = c_.compartments.hysteresis * std::min({d.x, d.y, d.z});
    } else if (z.cylinder) {
      band_ = c_.compartments.hysteresis * std::min(z.cylinder->r_max - z.cylinder->r_min, z.cylinder->z_max - z.cylinder->z_min);
    } else {
      std::vector<double> h;
      for (std::size_t i = 0; i < s.p.size(); ++i)
        if (is_granule(s, i)) h.push_back(s.p.x[i].z);
      double H = height_quantile(h, 0.99);
      if (spray_) {
        // The footprint's depth is measured from the bed under the spray, not from the bed's highest part
        // (at speed the bed is a ring whose height varies with the radius): the bed height inside the cones.
        std::vector<double> hc;
        for (std::size_t i = 0; i < s.p.size(); ++i) {
          if (!is_granule(s, i)) continue;
          double inside = -1;
          for (const SprayCone& cone : cones_) inside = std::max(inside, cone_depth(s.p.x[i], cone));
          if (inside >= 0) hc.push_back(s.p.x[i].z);
        }
        if (!hc.empty()) H = height_quantile(hc, 0.99);
      }
      z_cut_ = (1 - z.upper()) * H;
      band_ = c_.compartments.hysteresis * H;
      cut_.clear();
      cut_lo_.clear();
      cut_hi_.clear();
      for (double f : z.cuts) {  // layers: their boundaries at fractions of the bed height, each with the band
        cut_.push_back(f * H);
        cut_lo_.push_back(f * H - band_);
        cut_hi_.push_back(f * H + band_);
      }
    }
  }
  // The zone may move with the window (the bed height is measured anew): membership is re-evaluated here,
  // keeping each granule's side within the band, and a change of definition is not counted as exchange.
  for (std::size_t i = 0; i < comp_.size() && i < s.p.size(); ++i) comp_[i] = evaluate(s, i, comp_[i]);
  count_.assign(nc, std::vector<double>(nn, 0.0));
  // Batches of length/batches; a window under the convergence rule may run to max_length, so it has room
  // for the batches that fit there.
  nbatch_ = c_.window.max_relative_error > 0 ? std::max<long long>(c_.window.batches, (long long)std::ceil(c_.window.max_length / batch_len_) + 1)
                                             : c_.window.batches;
  batch_.assign(nc, std::vector<double>(std::size_t(nbatch_) * nn, 0.0));
  speed_sum_.assign(nc, std::vector<double>(nn, 0.0));
  hist_.assign(nc, std::vector<double>(nn * std::size_t(c_.speed_bins), 0.0));
  N_sum_.assign(nc, std::vector<double>(n_, 0.0));
  NN_sum_.assign(nc, std::vector<double>(nn, 0.0));
  pop_n_.assign(nc, 0.0);
  pop_v_.assign(nc, 0.0);
  cross_.assign(nn, 0.0);
  trans_.assign(nc * nc, 0.0);
  out_of_range_ = other_ = 0;
  wet_.assign(s.wet.enabled ? nc : 0, WetSums{});
  for (auto& w : wet_) {
    for (auto* v : {&w.bridges, &w.bridge_force, &w.bridge_ends, &w.ca, &w.ext, &w.in, &w.visc, &w.gamma, &w.wet_granules, &w.granules})
      v->assign(n_, 0.0);
    w.wet_count.assign(nn, 0.0);
    w.NL.assign(n_, 0.0);
    w.NNL.assign(nn, 0.0);
  }
}

void KernelStatistics::sample(const System& s) {
  // Class populations (their window means and pair products) and, in wet scenes, the per-class liquid
  // means, the spray received and the bridges: every sample_interval steps and at the window's end.
  const std::size_t np = s.p.size(), nc = nc_;
  Nk_.assign(nc * n_, 0.0);
  for (std::size_t i = 0; i < np; ++i) {
    const int k = comp_[i];
    if (k < 0) continue;
    const double v = granule_solid_volume(s, i);  // a size changed from outside (System::apply) moves class here
    if (v != vol_[i]) {
      vol_[i] = v;
      cls_[i] = size_class(v, c_.classes);
    }
    pop_n_[std::size_t(k)] += 1;
    pop_v_[std::size_t(k)] += vol_[i];
    if (cls_[i] < 0) {
      ++out_of_range_;
      continue;
    }
    Nk_[std::size_t(k) * n_ + std::size_t(cls_[i])] += 1;
  }
  for (std::size_t k = 0; k < nc; ++k) add_pair_products(&Nk_[k * n_], N_sum_[k].data(), NN_sum_[k].data());
  ++samples_;
  if (s.wet.enabled) wet_step(s);
}

void KernelStatistics::add_pair_products(const double* count, double* sum, double* pair_sum) {
  // Over the occupied classes only (most of the n x n products are of empty classes).
  occupied_.clear();
  for (std::size_t i = 0; i < n_; ++i)
    if (count[i] > 0) occupied_.push_back(int(i));
  for (int a : occupied_) {
    const double na = count[std::size_t(a)];
    sum[std::size_t(a)] += na;
    for (int b : occupied_) pair_sum[std::size_t(a) * n_ + std::size_t(b)] += a == b ? na * (na - 1) : na * count[std::size_t(b)];
  }
}

void KernelStatistics::water_now(const System& s, std::vector<double>& w) {
  // Water a particle holds: on its surface, in its pores, and its share of each of its bridges.
  const auto& L = s.wet.L;
  w.assign(s.p.size(), 0.0);
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = L.ew[i] + L.iw[i];
  for (const auto& b : s.wet.bridges) {  // (a dead slot holds no liquid: +0)
    w[std::size_t(b.i)] += b.wi;
    if (b.j >= 0) w[std::size_t(b.j)] += b.wj;
  }
}

void KernelStatistics::wet_step(const System& s) {
  // Per granule: its bridges (count, |force| and capillary number per end), its liquid, and the water it
  // received since the last step. Water reaches a granule only by absorbing a droplet: bridges and
  // penetration move it between places the sum below already counts (surface, pores, its share of each
  // bridge), so a rise is spray received.
  const std::size_t np = s.p.size();
  const auto& L = s.wet.L;
  scratch_force_.assign(np, 0.0);
  scratch_ends_.assign(np, 0.0);
  scratch_ca_.assign(np, 0.0);
  water_now(s, scratch_water_);
  for (const auto& b : s.wet.bridges) {
    if (b.broken == dem::kDead) continue;  // (a ruptured bridge's slot, awaiting the compaction)
    const double f = norm(b.fi);
    scratch_force_[std::size_t(b.i)] += f;
    scratch_ends_[std::size_t(b.i)] += 1;
    scratch_ca_[std::size_t(b.i)] += b.ca;
    if (b.j >= 0) {
      scratch_force_[std::size_t(b.j)] += f;
      scratch_ends_[std::size_t(b.j)] += 1;
      scratch_ca_[std::size_t(b.j)] += b.ca;
    }
  }
  if (water_.size() != np) water_.assign(np, -1.0);
  NkL_.assign(nc_ * n_, 0.0);
  for (std::size_t i = 0; i < np; ++i) {
    const int k = comp_[i], c = cls_[i];
    if (k >= 0 && water_[i] >= 0 && scratch_water_[i] > water_[i]) wet_[std::size_t(k)].received += scratch_water_[i] - water_[i];
    water_[i] = scratch_water_[i];
    if (k < 0 || c < 0) continue;
    WetSums& w = wet_[std::size_t(k)];
    const std::size_t a = std::size_t(c);
    if (granule_liquid_mass(s, i) > 0) NkL_[std::size_t(k) * n_ + a] += 1;  // not in the PBM's dry class
    const double ext = L.ew[i] + L.eb[i];
    w.granules[a] += 1;
    w.bridges[a] += L.bridges[i];
    w.bridge_force[a] += scratch_force_[i];
    w.bridge_ends[a] += scratch_ends_[i];
    w.ca[a] += scratch_ca_[i];
    w.ext[a] += ext;
    w.in[a] += L.iw[i] + L.ib[i];
    if (ext > 0) {
      const double conc = L.eb[i] / ext;
      w.wet_granules[a] += 1;
      w.visc[a] += dem::binder::viscosity(conc);
      w.gamma[a] += dem::binder::surface_tension(conc);
    }
  }
  for (std::size_t k = 0; k < nc_; ++k) add_pair_products(&NkL_[k * n_], wet_[k].NL.data(), wet_[k].NNL.data());
}

bool KernelStatistics::after_step(System& s) {
  if (!open_) {
    if (s.time < c_.window.start - 0.5 * s.dt) return true;
    track(s);
    std::fill(comp_.begin(), comp_.end(), -1);  // first evaluation: each granule on the side of the boundary itself
    begin(s);
    if (s.wet.enabled) water_now(s, water_);  // the water each granule holds as the window opens
    return true;
  }
  track(s);
  const std::size_t np = s.p.size(), nc = nc_;
  // Membership and transitions, every step, in parallel like the engine's passes (the counts are
  // integers: the sums do not depend on the thread count). Size classes are refreshed at the samples
  // (sizes change only from outside the engine, between steps; a logarithm per granule per step would cost
  // more than the rest together).
  if (vol_.size() != np) vol_.assign(np, -1.0);
  long long tr[kMaxCompartments * kMaxCompartments] = {};  // transitions a -> b in this step
  const bool evaluate_now = steps_ % c_.evaluation_interval == 0;
  if (evaluate_now) {
#pragma omp parallel for schedule(static) if (np >= dem::kMinParallel) reduction(+ : tr[:kMaxCompartments * kMaxCompartments])
  for (std::size_t i = 0; i < np; ++i) {
    const int prev = comp_[i];
    const int k = evaluate(s, i, prev);
    comp_[i] = k;
    if (k < 0) {
      cls_[i] = -1;
      continue;
    }
    if (prev >= 0 && prev != k) tr[prev * int(kMaxCompartments) + k] += 1;
    if (vol_[i] < 0) {  // a granule not seen before: its class now (volume changes are caught by sample())
      vol_[i] = granule_solid_volume(s, i);
      cls_[i] = size_class(vol_[i], c_.classes);
    }
  }
  } else if (new_slots_) {
    // Between evaluations only granules not seen before (new slots) need a compartment and a class.
    for (std::size_t i = 0; i < np; ++i)
      if (vol_[i] < 0) {
        comp_[i] = evaluate(s, i, comp_[i]);
        if (comp_[i] >= 0) {
          vol_[i] = granule_solid_volume(s, i);
          cls_[i] = size_class(vol_[i], c_.classes);
        }
      }
  }
  for (std::size_t a = 0; a < nc; ++a)
    for (std::size_t b = 0; b < nc; ++b) trans_[a * nc + b] += double(tr[a * kMaxCompartments + b]);
  const double half_step = 0.5 * s.dt;
  // Whether (and why) the window ends at this step, decided once, before this step's collisions count.
  const char* ending = nullptr;
  if (c_.window.max_relative_error <= 0) {
    if (s.time >= due_ - half_step) ending = "length";
  } else if (s.time - t0_ >= c_.window.length - half_step && converged(s)) {
    ending = "converged";
  } else if (s.time - t0_ >= c_.window.max_length - half_step) {
    ending = "max_length";
  }
  if (steps_ % c_.sample_interval == 0 || ending) sample(s);
  // Collisions: contacts that began in this step, between granules, not within separation_time of the
  // same pair's previous contact.
  const long long batch = std::min<long long>(nbatch_ - 1, (long long)std::floor((s.time - t0_) / batch_len_));
  const std::size_t nn = n_ * n_, bins = std::size_t(c_.speed_bins);
  for (const dem::ContactEvent& e : s.contact_events) {
    if (e.i < 0 || e.j < 0) continue;
    const int ki = comp_[std::size_t(e.i)], kj = comp_[std::size_t(e.j)];
    if (ki < 0 || kj < 0) {
      ++other_;
      continue;
    }
    const std::uint64_t key = (std::uint64_t(e.id_i) << 32) ^ std::uint64_t(std::uint32_t(e.id_j));
    auto [it, fresh] = last_start_.try_emplace(key, s.time);
    if (!fresh) {
      const double since = s.time - it->second;
      it->second = s.time;
      if (since < c_.separation_time) continue;  // chatter within one impact
    }
    const int ci = cls_[std::size_t(e.i)], cj = cls_[std::size_t(e.j)];
    if (ci < 0 || cj < 0) continue;  // out of the classes (counted in out_of_range)
    const std::size_t a = std::size_t(ci), b = std::size_t(cj);
    if (ki != kj) {
      cross_[a * n_ + b] += 1;
      if (a != b) cross_[b * n_ + a] += 1;
      continue;
    }
    const std::size_t k = std::size_t(ki);
    const double v = std::max(0.0, e.approach_speed);
    const std::size_t bin = std::min(bins - 1, std::size_t(v / c_.speed_max * double(bins)));
    const bool wet_pair = s.wet.enabled && s.wet.L.ew[std::size_t(e.i)] + s.wet.L.eb[std::size_t(e.i)] > 0 &&
                          s.wet.L.ew[std::size_t(e.j)] + s.wet.L.eb[std::size_t(e.j)] > 0;
    for (const auto& [x, y] : {std::pair{a, b}, std::pair{b, a}}) {
      if (wet_pair) wet_[k].wet_count[x * n_ + y] += 1;
      count_[k][x * n_ + y] += 1;
      batch_[k][std::size_t(batch) * nn + x * n_ + y] += 1;
      speed_sum_[k][x * n_ + y] += v;
      hist_[k][(x * n_ + y) * bins + bin] += 1;
      if (a == b) break;
    }
  }
  ++steps_;
  if (steps_ % 1000 == 0)  // forget pairs whose last contact is long past
    for (auto it = last_start_.begin(); it != last_start_.end();)
      it = s.time - it->second > c_.separation_time ? last_start_.erase(it) : std::next(it);
  if (ending) finish(s, ending);
  return true;
}

void KernelStatistics::dem_granules(const System& s, WindowStats& w) const {
  const std::size_t np = s.p.size();
  std::vector<BridgeLink> links;
  for (const auto& b : s.wet.bridges)
    if (b.broken != dem::kDead && b.j >= 0 && comp_[std::size_t(b.i)] >= 0 && comp_[std::size_t(b.j)] >= 0) links.push_back({b.i, b.j, s.time - b.formed_at});
  const std::vector<int> label = bridge_components(np, links, c_.persistence_time);
  // Per component (keyed by its label): solid volume, members, and the members in each compartment.
  const std::size_t nc = nc_;
  std::vector<double> vol(np, 0.0), members(np, 0.0), in(np * nc, 0.0);
  for (std::size_t i = 0; i < np; ++i) {
    if (comp_[i] < 0) continue;
    const std::size_t r = std::size_t(label[i]);
    vol[r] += granule_solid_volume(s, i);
    members[r] += 1;
    in[r * nc + std::size_t(comp_[i])] += 1;
  }
  for (auto& c : w.comp) {
    c.dem_granules.assign(n_, 0.0);
    c.dem_granule_members.assign(WindowStats::kMaxMembers, 0.0);
  }
  for (std::size_t r = 0; r < np; ++r) {
    if (members[r] == 0) continue;
    // The compartment most of its members are in (a tie: the lower one).
    std::size_t home = 0;
    for (std::size_t k = 1; k < nc; ++k)
      if (in[r * nc + k] > in[r * nc + home]) home = k;
    WindowStats::Compartment& c = w.comp[home];
    c.dem_granules_total += 1;
    c.dem_granule_members[std::min(WindowStats::kMaxMembers, std::size_t(members[r])) - 1] += 1;
    const int k = size_class(vol[r], c_.classes);
    if (k < 0) c.dem_granules_out_of_range += 1;
    else c.dem_granules[std::size_t(k)] += 1;
  }
}

bool KernelStatistics::converged(const System& s) const {
  // Every pair with at least min_collisions collisions must be known to max_relative_error: the larger
  // of its Poisson and batch-means relative errors, over the batches completed so far (at least 2).
  const long long done = std::min<long long>(nbatch_, (long long)std::floor((s.time - t0_ + 0.5 * s.dt) / batch_len_));
  if (done < 2) return false;
  const std::size_t nn = n_ * n_;
  bool any = false;
  for (std::size_t k = 0; k < count_.size(); ++k)
    for (std::size_t a = 0; a < n_; ++a)
      for (std::size_t b = a; b < n_; ++b) {
        const std::size_t q = a * n_ + b;
        if (count_[k][q] < double(c_.window.min_collisions)) continue;
        any = true;
        double mean = 0, m2 = 0;
        for (long long t = 0; t < done; ++t) {
          const double f = batch_[k][std::size_t(t) * nn + q] / batch_len_;
          mean += f;
          m2 += f * f;
        }
        mean /= double(done);
        const double var = std::max(0.0, (m2 / double(done) - mean * mean) * double(done) / double(done - 1));
        const double rel = std::max(1 / std::sqrt(count_[k][q]), mean > 0 ? std::sqrt(var / double(done)) / mean : 1.0);
        if (rel > c_.window.max_relative_error) return false;
      }
  return any;
}

void KernelStatistics::finish(const System& s, const std::string& reason) {
  WindowStats w;
  w.start = t0_;
  w.end = s.time;
  w.steps = steps_;
  w.reason = reason;
  w.classes = n_;
  w.compartments = nc_;
  const double T = w.end - w.start;
  const std::size_t nc = nc_, nn = n_ * n_;
  // Batches that began before the window's end (fewer than `batches` in a short last window); with a
  // window longer than `length` (convergence rule) the last batch holds the extra time.
  long long B = 0;
  while (B < nbatch_ && double(B) * batch_len_ < T - 0.5 * s.dt) ++B;
  w.batches = B;
  const double steps = double(std::max<long long>(samples_, 1));  // population means are over the samples
  w.comp.resize(nc);
  for (std::size_t k = 0; k < nc; ++k) {
    WindowStats::Compartment& c = w.comp[k];
    c.collisions = count_[k];
    c.C.assign(nn, 0.0);
    c.C_err.assign(nn, 0.0);
    c.C_poisson_err.assign(nn, 0.0);
    c.beta.assign(nn, 0.0);
    c.beta_err.assign(nn, 0.0);
    c.beta_measured.assign(nn, 0);
    c.N_mean.assign(n_, 0.0);
    c.NN_mean.assign(nn, 0.0);
    c.speed_mean.assign(nn, 0.0);
    c.speed_hist = hist_[k];
    c.number = pop_n_[k] / steps;
    c.solid_volume = pop_v_[k] / steps;
    c.volume = c.solid_volume / c_.solid_fraction;
    for (std::size_t i = 0; i < n_; ++i) c.N_mean[i] = N_sum_[k][i] / steps;
    for (std::size_t q = 0; q < nn; ++q) {
      c.NN_mean[q] = NN_sum_[k][q] / steps;
      const double cnt = count_[k][q];
      c.C[q] = T > 0 ? cnt / T : 0.0;
      c.C_poisson_err[q] = T > 0 ? std::sqrt(cnt) / T : 0.0;
      c.speed_mean[q] = cnt > 0 ? speed_sum_[k][q] / cnt : 0.0;
      // Batch means: each batch's frequency over its own duration (the last one to the window's end).
      double mean = 0, m2 = 0;
      for (long long b = 0; b < B; ++b) {
        const double len = b + 1 < B ? batch_len_ : T - double(B - 1) * batch_len_;
        const double f = len > 0 ? batch_[k][std::size_t(b) * nn + q] / len : 0.0;
        mean += f;
        m2 += f * f;
      }
      if (B >= 2) {
        mean /= double(B);
        const double var = std::max(0.0, (m2 / double(B) - mean * mean) * double(B) / double(B - 1));
        c.C_err[q] = std::sqrt(var / double(B));
      } else {
        c.C_err[q] = c.C_poisson_err[q];  // one batch: no spread to measure, the Poisson error stands in
      }
      const std::size_t i = q / n_, j = q % n_;
      c.beta[q] = aggregation_rate_constant(c.C[q], c.volume, c.NN_mean[q], i == j);
      c.beta_err[q] = proportional_error(c.beta[q], c.C[q], c.C_err[q]);
      c.beta_measured[q] = cnt >= double(c_.window.min_collisions) ? 1 : 0;
    }
    std::vector<double> pivots(n_), measured(c.beta_measured.begin(), c.beta_measured.end());
    for (std::size_t i = 0; i < n_; ++i) pivots[i] = c_.classes.v_min * std::pow(c_.classes.ratio, double(i) + 0.5);
    const BetaFit fit = fit_beta(c.beta, measured, c.collisions, pivots);
    c.beta_filled = fill_beta(c.beta, measured, fit, pivots);
    c.fit_K = fit.K;
    c.fit_exponent = fit.p;
  }
  if (!wet_.empty()) {
    double received = 0;
    for (const auto& x : wet_) received += x.received;
    w.spray_split.assign(nc, 0.0);
    for (std::size_t k = 0; k < nc; ++k) {
      const WetSums& x = wet_[k];
      WindowStats::Compartment& c = w.comp[k];
      auto ratio = [](double a, double b) { return b > 0 ? a / b : 0.0; };
      c.wet_collisions = x.wet_count;
      c.C_wet.assign(nn, 0.0);
      for (std::size_t q = 0; q < nn; ++q) c.C_wet[q] = T > 0 ? x.wet_count[q] / T : 0.0;
      c.NL_mean.assign(n_, 0.0);
      c.NNL_mean.assign(nn, 0.0);
      for (std::size_t a = 0; a < n_; ++a) c.NL_mean[a] = x.NL[a] / steps;
      for (std::size_t q = 0; q < nn; ++q) c.NNL_mean[q] = x.NNL[q] / steps;
      for (auto* v : {&c.bridges_per_granule, &c.bridge_force_mean, &c.capillary_number_mean, &c.liquid_external, &c.liquid_internal,
                      &c.liquid_external_wet, &c.viscosity_mean, &c.surface_tension_mean})
        v->assign(n_, 0.0);
      for (std::size_t a = 0; a < n_; ++a) {
        c.bridges_per_granule[a] = ratio(x.bridges[a], x.granules[a]);
        c.bridge_force_mean[a] = ratio(x.bridge_force[a], x.bridge_ends[a]);
        c.capillary_number_mean[a] = ratio(x.ca[a], x.bridge_ends[a]);
        c.liquid_external[a] = ratio(x.ext[a], x.granules[a]);
        c.liquid_internal[a] = ratio(x.in[a], x.granules[a]);
        c.liquid_external_wet[a] = ratio(x.ext[a], x.wet_granules[a]);  // dry granules add nothing to ext
        c.viscosity_mean[a] = ratio(x.visc[a], x.wet_granules[a]);
        c.surface_tension_mean[a] = ratio(x.gamma[a], x.wet_granules[a]);
      }
      c.spray_received = x.received;
      w.spray_split[k] = received > 0 ? x.received / received : 0.0;
    }
  }
  if (!wet_.empty()) dem_granules(s, w);
  w.transitions = trans_;
  w.exchange.assign(nc * nc, 0.0);
  for (std::size_t a = 0; a < nc; ++a)
    for (std::size_t b = 0; b < nc; ++b)
      if (a != b && w.comp[a].number > 0 && T > 0) w.exchange[a * nc + b] = trans_[a * nc + b] / T / w.comp[a].number;
  w.cross = cross_;
  w.out_of_range = out_of_range_;
  w.other_contacts = other_;
  if (writer_) writer_->write(w);
  done_.push_back(std::move(w));
  begin(s);  // the next window starts here
}

void KernelStatistics::end_window(System& s, bool stopped) {
  // At the run's end a window in progress is written as it stands (marked `end of run`) if it spans at
  // least one batch; after a signal it is not: the resumed run starts a new window at the checkpoint.
  // A remainder shorter than one batch (the run's end a few steps past a window's) is not a window.
  if (open_ && !stopped && steps_ > 0 && s.time - t0_ >= batch_len_ - 0.5 * s.dt) finish(s, "end of run");
  open_ = false;
}

}  // namespace granulate::coupling
