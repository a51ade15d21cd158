#pragma once
// DEM statistics for a population balance (docs/coupling.md): an observer of the window runner that,
// per window and per compartment, counts granule-granule collisions by size class (from the engine's
// contact events), averages the class populations, and turns both into the collision frequency matrix
// C_ij, the aggregation rate constant beta_ij with batch-means and Poisson errors, impact-speed
// histograms, the exchange rates between compartments and the compartment populations. Each finished
// window is written to kernels.h5.
#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "granulate/coupling/compartments.hpp"
#include "granulate/coupling/config.hpp"
#include "granulate/dem/system.hpp"
#include "granulate/dem/window.hpp"

namespace H5 {
class Group;
}

namespace granulate::coupling {

/// The statistics of one window (all per-compartment matrices n x n, row-major, symmetric).
struct WindowStats {
  double start = 0, end = 0;
  long long steps = 0, batches = 0;
  std::string reason;  // why the window ended: "length", "converged", "max_length", "end of run"
  std::size_t classes = 0, compartments = 2;  // compartments: CompartmentConfig::count()
  struct Compartment {
    std::vector<double> collisions;  // collisions counted (numbers), n x n (i != j: the unordered pair in both cells)
    std::vector<double> C, C_err, C_poisson_err;  // collision frequency, 1/s; batch-means and Poisson standard errors
    std::vector<double> beta, beta_err;           // aggregation rate constant, m^3/s; its standard error
    std::vector<std::uint8_t> beta_measured;      // 1 where collisions >= min_collisions
    std::vector<double> beta_filled;              // beta with the unmeasured pairs from the power-law fit (rates.hpp)
    double fit_K = 0, fit_exponent = 0;           // that fit, beta = K (d_i + d_j)^p (d in m); K = 0: no measured pair
    std::vector<double> N_mean;                   // window-mean number per class
    std::vector<double> NN_mean;                  // window mean of N_i N_j (i != j) and N_i (N_i - 1) (i == j)
    std::vector<double> speed_mean;               // mean normal impact speed per class pair, m/s
    std::vector<double> speed_hist;               // n x n x bins, counts
    double number = 0, solid_volume = 0, volume = 0;  // window means: granules, their solid volume (m^3), solid / solid_fraction
    // Wet scenes (empty otherwise): per class, means over the window's granule-steps of that class.
    std::vector<double> wet_collisions, C_wet;    // n x n: collisions of two granules that both carry external liquid, and their frequency
    // Granules that carry liquid at all (surface, pores or bridges: the PBM's liquid classes above the dry
    // one): window-mean number per class and pair products as NN_mean's. The basis of a kernel per pair of
    // them (pbm_kernels' `liquid_pairs`).
    std::vector<double> NL_mean, NNL_mean;        // n, n x n
    std::vector<double> bridges_per_granule;      // n
    std::vector<double> bridge_force_mean;        // n: |bridge force| per bridge end on granules of the class, N
    std::vector<double> capillary_number_mean;    // n: over the bridge ends on granules of the class
    std::vector<double> liquid_external, liquid_internal;  // n: kg per granule
    std::vector<double> liquid_external_wet;      // n: kg per wet granule (one carrying external liquid): the layer of a wet pair
    std::vector<double> viscosity_mean, surface_tension_mean;  // n: of the external liquid, over the wet granules of the class
    double spray_received = 0;                    // water absorbed by this compartment's granules in the window, kg
    // DEM granules at the window's end (wet scenes): components of the bridge graph (bridges older than
    // persistence_time), each in the compartment most of its particles are in.
    std::vector<double> dem_granules;             // n: DEM granules per class of their total solid volume (out of range: not counted)
    std::vector<double> dem_granule_members;      // kMaxMembers: DEM granules of 1, 2, ... particles (the last bin: that many or more)
    double dem_granules_total = 0, dem_granules_out_of_range = 0;
  };
  static constexpr std::size_t kMaxMembers = 64;
  std::vector<Compartment> comp;
  std::vector<double> exchange;     // nc x nc: transitions per second from a to b / window-mean population of a, 1/s
  std::vector<double> transitions;  // nc x nc: transition counts
  std::vector<double> cross;        // n x n: collisions between granules in different compartments
  std::vector<double> spray_split;  // wet: fraction of the water absorbed in the window that each compartment received
  long long out_of_range = 0;       // granule-steps outside the classes
  long long other_contacts = 0;     // contacts that involve a non-granule (binder, droplet)
};

/// Whether particle i is a granule of the statistics and the coupling: kind api or solid (not binder
/// powder, not droplets).
inline bool is_granule(const dem::System& s, std::size_t i) {
  if (!s.wet.enabled) return true;
  const dem::Kind k = s.wet.kind(s.p.mat[i]);
  return k == dem::Kind::Api || k == dem::Kind::Solid;
}
/// Liquid mass granule i carries (kg): on its surface, in its pores and its share of its bridges, water and
/// binder; 0 in a dry scene. What the coupling hands the PBM's liquid coordinate (DemWindowSource::
/// granule_liquid, over the liquid's density), and > 0 for the granules outside the PBM's dry class.
inline double granule_liquid_mass(const dem::System& s, std::size_t i) {
  if (!s.wet.enabled) return 0.0;
  const auto& L = s.wet.L;
  return L.ew[i] + L.eb[i] + L.iw[i] + L.ib[i] + L.bridged[i];
}
/// Solid volume of granule i (m^3): a wet API's dry mass over its density (the liquid it carries is not
/// solid), else the sphere's volume.
inline double granule_solid_volume(const dem::System& s, std::size_t i) {
  if (s.wet.enabled && s.wet.kind(s.p.mat[i]) == dem::Kind::Api) return s.wet.L.solid[i] / s.wet.mat[std::size_t(s.p.mat[i])].density;
  const double r = s.p.r[i];
  return 4.0 / 3.0 * M_PI * r * r * r;
}

/// Size class of a solid volume on the geometric classes (-1 below, count above... both reported as -1).
int size_class(double volume, const ClassesConfig& c);

/// Writes one window's statistics into group g: the attributes start, end, steps, batches, reason, ..., and
/// per compartment cK the counts, frequencies, rate constants, populations, histograms and (wet) liquid
/// datasets, as kernels.h5 holds them (docs/coupling.md "kernels.h5"; couple.h5 keeps the same under each
/// window's `statistics`).
void write_window_stats(H5::Group& g, const WindowStats& w);

/// kernels.h5 of a run, shared by its observers (opaque; statistics.cpp).
struct KernelFile;
/// Creates kernels.h5 (classes, provenance), or opens it when resuming (each observer then drops the
/// windows that ended after resume_time, which the resumed run writes again).
std::shared_ptr<KernelFile> open_kernel_file(const std::string& path, const CouplingConfig& c, bool resume, double resume_time,
                                             std::uint64_t config_hash);

constexpr std::size_t kMaxCompartments = 8;  // per definition (dem/config.cpp checks it)

/// The observer. Granules are the particles of kind api or solid (not binder powder, not droplets).
class KernelStatistics : public dem::StepObserver {
 public:
  /// `file`: kernels.h5 to create (or, when resuming, to open and truncate after resume_time); empty: no
  /// file (tests read windows()). Measures the first compartment definition, c.compartments.
  KernelStatistics(const CouplingConfig& c, const dem::System& s, std::string file, bool resume, std::uint64_t config_hash);
  /// Measures the definition `partition` of c.compare ("" : c.compartments) and writes its windows to
  /// `file` (null: none), under /partitions/NAME (the first definition: at the root).
  KernelStatistics(const CouplingConfig& c, const dem::System& s, std::shared_ptr<KernelFile> file, const std::string& partition);
  ~KernelStatistics() override;
  /// For verification only: follow the slots through a hash of the old ids at every change, never by the
  /// walk over both id lists (track); the statistics must be the same bits either way.
  bool verify_slots_by_hash = false;
  const std::string& partition() const { return name_; }
  std::size_t compartments() const { return nc_; }
  bool wants_contact_events() const override { return true; }
  bool after_step(dem::System& s) override;
  void end_window(dem::System& s, bool stopped) override;
  const std::vector<WindowStats>& windows() const { return done_; }
  /// Compartment of slot i now (-1: not a granule), for tests.
  int compartment(std::size_t i) const { return i < comp_.size() ? comp_[i] : -1; }

 private:
  struct Writer;
  void begin(const dem::System& s);
  void track(const dem::System& s);  // ids to slots after particle removal
  int evaluate(const dem::System& s, std::size_t i, int previous) const;
  void finish(const dem::System& s, const std::string& reason);
  bool converged(const dem::System& s) const;

  CouplingConfig c_;      // with c_.compartments the definition measured
  std::string name_;      // its name in c.compare ("" for the first)
  std::size_t nc_ = 2;    // compartments
  double threshold_ = 0;  // dynamic mode, Pa s (the first threshold)
  bool dynamic_ = false, box_ = false, cyl_ = false, spray_ = false;  // the mode, decided once (not per granule and step)
  std::vector<SprayCone> cones_;                  // spray footprint: the nozzles' cones
  std::vector<double> cut_, cut_lo_, cut_hi_;     // layers: boundaries and their bands (heights, m; or concentrations)
  CylinderZone cyl_zone_;
  Vec3 box_lo_, box_hi_;
  std::unique_ptr<Writer> writer_;
  std::vector<WindowStats> done_;
  // window in progress
  bool open_ = false;
  double t0_ = 0, z_cut_ = 0, band_ = 0, batch_len_ = 0, due_ = 0, anchor_ = 0;
  long long begun_ = 0;   // windows begun (the schedule of fixed windows)
  long long nbatch_ = 0;  // batches the window has room for
  long long steps_ = 0;
  std::vector<std::int64_t> ids_;  // id of each slot when last seen
  std::vector<int> comp_, cls_;     // compartment and class of each slot
  std::size_t n_ = 0;
  std::vector<std::vector<double>> count_;      // per compartment n x n
  std::vector<std::vector<double>> batch_;      // per compartment: batches x n x n
  std::vector<std::vector<double>> speed_sum_, hist_;
  std::vector<std::vector<double>> N_sum_, NN_sum_;
  std::vector<double> pop_n_, pop_v_, cross_, trans_;
  long long out_of_range_ = 0, other_ = 0;
  std::unordered_map<std::uint64_t, double> last_start_;  // pair key -> start of its last contact
  // wet accumulators, per compartment
  struct WetSums {
    std::vector<double> wet_count, bridges, bridge_force, bridge_ends, ca, ext, in, visc, gamma, wet_granules, granules;
    std::vector<double> NL, NNL;  // sums over the samples: liquid-carrying granules per class, their pair products
    double received = 0;
  };
  std::vector<WetSums> wet_;
  std::vector<double> water_;  // water each slot held (surface, pores, its share of bridges) after the last step
  std::vector<double> scratch_force_, scratch_ends_, scratch_ca_, scratch_water_;
  void wet_step(const dem::System& s);
  void dem_granules(const dem::System& s, WindowStats& w) const;
  static void water_now(const dem::System& s, std::vector<double>& w);
  std::vector<int> occupied_;
  std::vector<double> Nk_, vol_;       // scratch: numbers per (compartment, class); cached solid volume per slot
  std::vector<double> NkL_;            // scratch (wet): liquid-carrying granules per (compartment, class)
  long long samples_ = 0;             // population samples in the window
  bool new_slots_ = false;            // track() renumbered the slots in this step
  std::vector<std::size_t> from_;     // (track: each slot's previous slot, or -1; kept for its storage)
  void sample(const dem::System& s);
  /// Adds one sample's class numbers (n) to their sums and their pair products (n x n: N_a N_b, a != b;
  /// N_a (N_a - 1), a == b) to theirs: the populations' and (wet) the liquid-carrying granules'.
  void add_pair_products(const double* count, double* sum, double* pair_sum);
};

/// The observers of a run's `coupling` section: one per compartment definition (c.compartments, then each
/// of c.compare), sharing kernels.h5 at `file` (empty: none).
std::vector<std::unique_ptr<KernelStatistics>> kernel_statistics(const CouplingConfig& c, const dem::System& s, const std::string& file,
                                                                 bool resume, std::uint64_t config_hash);

}  // namespace granulate::coupling
