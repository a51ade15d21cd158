#pragma once
// `granulate run`: the run loop around a System — output folder, log, HDF5/XDMF output, checkpoints,
// progress, signals and failure reporting.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace granulate::dem {

class StepObserver;
class System;
struct SceneConfig;

/// Observers a run adds beyond its own (output, checkpoints, signal, progress): the coupling's statistics.
/// Called once the system is built and the output folder is ready (dir, resuming or not, the
/// configuration hash); exceptions are reported like any other.
using ObserverFactory = std::function<std::vector<std::unique_ptr<StepObserver>>(const SceneConfig&, const System&, const std::string& dir,
                                                                                 bool resume, std::uint64_t config_hash)>;

struct RunOptions {
  ObserverFactory observers;
  std::string config_path;
  std::string out_dir;     // default: runs/<config name>
  std::string resume_dir;  // non-empty: continue the run in this folder from its checkpoint
  int threads = -1;        // -1: from the configuration
  bool quiet = false;
  bool overwrite = false;  // replace an earlier run in out_dir (otherwise refused)
  std::optional<double> end_time;  // overrides simulation.end_time (extends a resumed run)
  bool end_time_after_checkpoint = false;  // end_time counts from the resumed checkpoint's time (--end-time +W)
};

/// Exit codes: 0 done, 1 internal error, 2 bad configuration or input, 3 unstable run, 4 I/O failure, 130 interrupted.
int run_scene(const RunOptions& opt);
/// One line per material pair that can meet in the scene with its restitution and friction coefficients.
std::vector<std::string> pair_coefficient_lines(const System& s, const SceneConfig& c);
/// `granulate check`: validate and print the resolved configuration. Returns the exit code.
int check_scene(const std::string& config_path);

}  // namespace granulate::dem
