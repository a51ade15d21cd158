#pragma once
// `granulate pbm CONFIG [--out DIR]`: a standalone population balance run with HDF5 output
// (layout in docs/output.md).
#include <string>
#include <vector>

#include <optional>

#include "granulate/pbm/config.hpp"
#include "granulate/pbm/grid.hpp"
#include "granulate/pbm/liquid.hpp"
#include "granulate/pbm/model.hpp"

namespace granulate::pbm {

/// Reads a collision-frequency matrix (CSV or HDF5, docs/kernels.md) for a grid of n classes. Throws
/// std::runtime_error naming the file, the line or dataset and what is wrong.
std::vector<double> read_kernel_table(const std::string& path, std::size_t n);

/// A population balance built from its configuration: what `granulate pbm` integrates and what the
/// coupling drives, made by one function for both. Exactly one of net1 (solid volume only) and net2
/// (solid x liquid, when the configuration has a liquid_grid) is set; N0 is its initial state.
struct PbmModel {
  PbmConfig config;
  Grid grid;
  std::optional<Network> net1;
  std::optional<Network2D> net2;
  std::vector<double> N0;
  SolverOptions solver;
  Triggers triggers;
  std::size_t compartments() const { return config.compartments.size(); }
};

/// Builds the model of a loaded configuration (`config_path` for messages). Throws cfg::ConfigError for
/// problems only visible now (a grid that does not hold the initial distribution) and std::runtime_error
/// for an unreadable kernel file.
PbmModel build_model(const PbmConfig& c, const std::string& config_path);

/// Exit codes: 0 done (also `complete with warnings`), 2 bad configuration or input, 3 solver failure (the outputs reached are still written, with
/// root attribute status = "failed: ..."), 4 I/O error, 130 interrupted (SIGINT/SIGTERM; outputs kept).
/// The folder must not hold an earlier pbm.h5 / pbm.log unless `overwrite` (then they are replaced, never
/// truncated in place).
int run_pbm(const std::string& config_path, const std::string& out_dir, bool overwrite = false);

/// The spray rate of compartment cc at process time t (m^3/s): spray_rate from spray_start until spray_stop.
double spray_rate_at(const CompartmentConfig& cc, double t);
/// The spray rates of every sprayed compartment at t, as a trigger's update (the hook at process events);
/// none when no compartment is sprayed.
std::optional<KernelUpdate> spray_schedule(const PbmConfig& c, double t);

/// What to change after a CVODE failure, from the failing call's message (the flag name).
std::string solver_advice(const std::string& message);

}  // namespace granulate::pbm
