#pragma once
// The windows a replay applies (`granulate couple --replay`, coupling/replay.cpp; docs/coupling.md "Replay and
// the kernels' error bar"): the recorded ones, or a sparser selection of them, their kernels held from one
// kept window to the next or linear in time between two kept windows. A sparser replay is the coupled run's
// PBM as a sparser coupling would have run it on the same DEM beds: the error of holding kernels over longer
// stretches alone, without the change of the beds a sparser coupling also brings (the PBM -> DEM hand-over).
#include <cstddef>
#include <vector>

#include "granulate/coupling/pbm_kernels.hpp"

namespace granulate::coupling {

/// One recorded window: when, and what it gave the PBM (kernels per compartment, exchange, spray split; as
/// pbm_kernels makes them), with the kernels' standard errors and the total spray rate.
struct RecordedWindow {
  double t = 0;
  PbmKernels k;
  std::vector<double> kernel_err;  // nc x n x n, as the kernels
  double spray_rate = 0;           // m^3/s in total (the split shares it)
};

/// Indices of the start window and every every-th after it, of `count` windows (every >= 1).
std::vector<std::size_t> windows_every(std::size_t count, std::size_t every);

/// Indices of the start window and, for each time, the latest window at or before it (1e-6 relative), each
/// once, ascending.
std::vector<std::size_t> windows_at(const std::vector<RecordedWindow>& rec, const std::vector<double>& times);

/// The windows a replay applies: the kept ones (`kept`: ascending indices into rec, starting with 0) with
/// their kernels held to the next kept one; or, `interpolate`, every recorded window's time with the kernels,
/// exchange and spray split linear in time between the kept windows around it (held after the last kept
/// one; each window's spray rate stays its own: the process schedule's, not a measurement).
std::vector<RecordedWindow> thin_windows(const std::vector<RecordedWindow>& rec, const std::vector<std::size_t>& kept, bool interpolate);

}  // namespace granulate::coupling
