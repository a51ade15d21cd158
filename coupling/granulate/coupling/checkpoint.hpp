#pragma once
// A coupled run's checkpoint (granulate couple --resume, docs/coupling.md "Resume"): written at the start
// and after every window, when the PBM restarts with the window's kernels. Two files beside couple.h5:
// couple.chk (this state) and couple.dem.chk (the DEM's own checkpoint, dem/checkpoint.hpp). Resuming
// restores both, re-applies the kernels in force and continues the PBM from the exact restart point, so a
// resumed run is bit-identical to one never interrupted where the DEM is deterministic (tested).
#include <cstdint>
#include <string>
#include <vector>

#include "granulate/pbm/kernels.hpp"
#include "granulate/pbm/model.hpp"

namespace granulate::coupling {

/// What the DEM window source carries from one window to the next (besides the DEM itself).
struct SourceState {
  double residual = 0;              // solid volume carried to the next update, m^3
  std::string rng;                  // the placement stream, as std::mt19937_64 writes itself
  std::vector<int> last_comp;       // compartment of each particle slot at the last window's end
  std::vector<double> last_split;   // the last spray split measured
  double rpm_now = -1;
  double last_update = 0;           // process time of the last PBM -> DEM update, s
  double last_dem_time = 0;         // the DEM's clock at that update's liquid set, s
  double penetration_credit = 0;    // process time the update's penetration still owes (< 0: DEM time ahead), s
};

struct CoupledCheckpoint {
  std::uint64_t config_hash = 0;    // of the couple, scene and PBM files' text
  std::uint64_t windows = 0;        // windows written to couple.h5
  pbm::RestartState restart;        // where the PBM continues
  pbm::KernelUpdate update;         // the kernels, exchange and spray rates in force there
  std::vector<double> N0;           // the PBM's initial state (the reference of its balances)
  double dem_wall = 0, wall = 0;    // wall seconds so far: DEM windows, the whole run
  SourceState source;
};

/// Writes atomically (temporary file, then rename): an interrupted write leaves the previous checkpoint.
void save_coupled_checkpoint(const std::string& path, const CoupledCheckpoint& c);
/// Throws InputError (exit 2) for a missing, damaged or foreign file, or one written for another
/// configuration (config_hash differs from `expected_hash`).
CoupledCheckpoint load_coupled_checkpoint(const std::string& path, std::uint64_t expected_hash);

}  // namespace granulate::coupling
