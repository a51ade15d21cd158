#pragma once
// The DEM as the coupled run's window source (driver.hpp): at each window it brings its bed to the
// population balance's size distribution in place (resample.hpp: granules merged, split off and resized,
// grown in small stages so that no overlap jumps), lets the bed settle until its kinetic energy is steady,
// measures one statistics window (statistics.hpp) and turns it into PBM kernels (pbm_kernels.hpp).
//
// Process clock: the PBM holds it. A DEM window probes the state the PBM is in; the DEM's own clock runs
// on (its windows follow each other in DEM time) but adds no process time, and whatever liquid the DEM
// sprays during a window only measures where the spray goes: the PBM counts the sprayed liquid, once.
#include <random>
#include <string>
#include <vector>

#include "granulate/coupling/checkpoint.hpp"
#include "granulate/coupling/config.hpp"
#include "granulate/coupling/driver.hpp"
#include "granulate/coupling/pbm_kernels.hpp"
#include "granulate/coupling/statistics.hpp"
#include "granulate/dem/system.hpp"

namespace granulate::coupling {

struct DemSourceOptions {
  /// The aggregation kernel taken from a window: "wet-stokes" (collisions of wet pairs x the Stokes
  /// coalescence efficiency, the default), "wet" (wet pairs, every collision coalesces), "all" (every
  /// collision coalesces: dry tests).
  std::string kernel = "wet-stokes";
  /// The kernel per pair of liquid-carrying granules (the PBM weighting its dry class 0: couple's
  /// coalescing_pairs), else per pair of granules.
  bool liquid_pairs = false;
  CoalescenceParams coalescence;
  double settle_chunk = 0.005;    // s of DEM time per kinetic-energy sample while settling
  double settle_tolerance = 0.1;  // settled when two consecutive chunks' mean kinetic energy differ by less
  double settle_max = 0.05;       // s: the longest settling (reported when reached)
  double growth_stage = 0.02;     // largest relative radius change per growth stage
  long long stage_steps = 20;     // DEM steps after each growth stage, repeated while overlaps are large:
  double relax_overlap = 0.25;    // ... until the largest overlap is below this x the smaller radius
  long long relax_max_steps = 5000;  // ... or this many steps after the stage (counted in BedUpdate::relax_capped)
  /// Process seconds per step in which the liquid of a PBM-only stretch arrives on the bed, its surface
  /// penetrating after each (arrival.hpp). 5 ms: the pores of a dry 2 mm API under the quick scenes' WBA
  /// solution fill in ~1.5 s, so that the uptake's first-order error in the step stays below ~0.3 %.
  double arrival_step = 0.005;
  bool with_spray = false;        // the PBM has a liquid coordinate: pass the spray split on
  std::function<double(double)> sprayed_volume_rate;  // m^3/s of liquid sprayed at process time t
  unsigned seed = 1;              // placement of split-off granules
  bool balanced_exchange = true;  // the exchange from balanced_exchange (pbm_kernels.hpp), else the raw measured rates
  /// The PBM's liquid pivots (m^3 per granule, the first 0: dry), empty for a solid-volume PBM. With them the
  /// PBM state is nc x n x ny and the bed's liquid per granule follows the PBM's at every update.
  std::vector<double> liquid_pivots;
  /// The process schedule at process time t: whether the nozzles spray during a window (the DEM probes
  /// where the spray goes only while the process sprays) and the impeller speed (rpm, <= 0: unchanged).
  std::function<bool(double)> spraying;
  std::function<double(double)> rpm;
};

/// What one PBM -> DEM update did.
struct BedUpdate {
  double t = 0;                   // process time
  std::size_t granules_before = 0, granules_after = 0, merged = 0, added = 0;
  double residual = 0;            // solid volume carried to the next update, m^3
  double bed_volume = 0;          // solid volume of the bed's granules after the update, m^3
  double not_placed = 0;          // of which: split-off granules that found no room, m^3
  double settle_time = 0;         // DEM seconds it took to settle
  bool settled = true;            // false: settle_max was reached
  std::size_t too_large = 0;      // granules larger than the impeller-floor gap (reported)
  long long growth_steps = 0;     // DEM steps the growth stages took (relaxation included)
  std::size_t relax_capped = 0;   // stages whose overlaps were still above relax_overlap after relax_max_steps
  // Liquid (a PBM with a liquid coordinate): the granules' liquid volume before and after the update and
  // what the PBM holds, all m^3 (after / bed_volume = PBM liquid / PBM solid volume, to round-off);
  // droplets in flight from the last window's probe spray are removed (their liquid is the PBM's to count).
  double liquid_before = 0, liquid_after = 0, liquid_pbm = 0, solid_pbm = 0;
  double droplets_removed = 0;    // m^3
  double penetrated = 0;          // m^3 moved into the pores over the process time the DEM did not run
  double penetration_time = 0;    // that process time, s (process time since the last update less DEM time)
  double pores_before = 0, pores_after = 0;  // the granules' pore liquid before and after the liquid set, m^3
  double dem_time_between = 0;    // DEM time since the last update's liquid set (window, settling, growth), s
  std::size_t liquid_short = 0;   // granules whose bridges already hold more than their PBM liquid (kept)
};

class DemWindowSource : public WindowSource {
 public:
  /// `s`: the initialised DEM; `c`: its coupling section (the first compartment definition is measured);
  /// `pivots`: the PBM's class pivots (m^3), the same classes as c.classes. `gap`: the impeller-floor
  /// clearance (m, 0: none) above which a granule's diameter is reported.
  DemWindowSource(dem::System& s, const CouplingConfig& c, std::vector<double> pivots, DemSourceOptions o, double gap = 0);
  WindowReport window(double t, const std::vector<double>& N, const std::string& why) override;

  const std::vector<WindowStats>& windows() const { return windows_; }
  const std::vector<BedUpdate>& updates() const { return updates_; }
  const std::vector<PbmKernels>& kernels() const { return kernels_; }
  /// Solid volume of the bed's granules now, m^3.
  double bed_volume() const;
  /// The bed's granules as class numbers (the PBM's initial state is the DEM's bed).
  std::vector<double> class_numbers() const;
  /// The bed now as a solid x liquid state, nc x n x ny (compartments as the last window's statistics left
  /// them; each granule's liquid, surface + pores + its share of its bridges, on the liquid pivots by the
  /// fixed-pivot split: number and liquid conserved; liquid beyond the last pivot is counted in `above`).
  std::vector<double> liquid_state(double* above = nullptr) const;
  /// Liquid volume a granule carries (m^3): surface, pores and what it gave to its bridges.
  double granule_liquid(std::size_t i) const;
  double residual() const { return residual_; }
  const dem::System& system() const { return s_; }
  /// What carries from one window to the next besides the DEM (a coupled checkpoint), and its restoration.
  SourceState state() const;
  void restore(const SourceState& st);

 private:
  BedUpdate update_bed(double t, const std::vector<double>& N);
  void set_bed_liquid(const std::vector<double>& N, BedUpdate& u);
  void apply_process(double t);
  void settle(BedUpdate& u);

  dem::System& s_;
  CouplingConfig c_;
  std::vector<double> pivots_;
  DemSourceOptions o_;
  double gap_ = 0;
  double residual_ = 0;
  std::mt19937_64 rng_;
  std::vector<WindowStats> windows_;
  std::vector<BedUpdate> updates_;
  std::vector<PbmKernels> kernels_;
  std::vector<int> last_comp_;         // compartment of each particle slot at the last window's end
  std::vector<double> last_split_;     // the last spray split measured (a window without spray keeps it)
  double rpm_now_ = -1;
  double last_update_ = 0;             // process time of the last update (the start: 0)
  double last_dem_time_ = 0;           // the DEM's clock at the last liquid set (the start window's start), s
  double penetration_credit_ = 0;      // process time not yet penetrated less DEM time that penetrated, s
};

}  // namespace granulate::coupling
