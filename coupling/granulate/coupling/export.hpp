#pragma once
// `granulate export-kernel RUN_DIR`: one kernel of a run's kernels.h5 in a versioned schema for other PBM
// codes (docs/kernels.md): CSV (the beta matrix alone, which `granulate pbm` reads as a table), HDF5 and
// JSON (beta with its errors, C, populations, exchange, grid and provenance).
#include <string>
#include <vector>

namespace granulate::coupling {

struct ExportOptions {
  std::string run_dir;
  std::string window = "mean";  // an index, or "mean" (all windows, weighted by their length)
  int compartment = 0;
  std::string partition;        // a definition of coupling.compare by name; empty: the first (coupling.compartments)
  std::string format;           // csv | hdf5 | json; empty: from the output file's extension
  std::string out;
  bool overwrite = false;
  bool per_pair = false;        // beta / V_c (1/s per pair, numbers per compartment) instead of m^3/s
  bool fill = false;            // unmeasured pairs from the power-law fit (rates.hpp) instead of as counted
};

/// One compartment's kernel of one window (or the mean), as exported.
struct ExportedKernel {
  std::size_t n = 0;
  std::vector<double> edges, pivots;  // m^3
  std::vector<double> beta, beta_err, beta_measured, C, C_err, collisions, N_mean;
  std::vector<double> exchange;       // compartments x compartments, 1/s
  std::size_t compartments = 2;
  std::string partition;              // empty: the first definition
  double volume = 0, start = 0, end = 0;
  double fit_K = 0, fit_exponent = 0;  // the power-law fit over the measured pairs (K = 0: none)
  std::vector<double> beta_filled;
  long long windows = 0;              // windows averaged
  std::string window_label, config_hash, granulate_version, compartment_mode;
};

/// Reads kernels.h5 of run_dir and combines the chosen windows (mean: collisions, populations and volume
/// weighted by window length, beta = C V / NN of those means, errors combined in quadrature). Throws
/// InputError for a missing file, window, compartment or partition.
ExportedKernel read_kernel(const std::string& run_dir, const std::string& window, int compartment, const std::string& partition = "");

/// The command: exit 0, 2 (bad input), 4 (cannot write).
int export_kernel(const ExportOptions& o);

}  // namespace granulate::coupling
