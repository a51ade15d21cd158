#pragma once
// The two-way coupled run's loop (docs/coupling.md, "Coupled runs"): the population balance advances with
// the latest DEM-derived kernels and asks for a new window when a CVODE root function fires (its state
// changed past a threshold, or a fixed interval passed); the window source brings its bed to the PBM's
// state, measures, and returns the new kernels, exchange and spray split, which integrate_model applies
// before it restarts from the same state (moments continuous across the update).
//
// The source is an interface so that the loop is tested against a synthetic source (a constant kernel:
// the coupled run must equal the standalone PBM) and driven in production by the DEM.
#include <functional>
#include <string>
#include <vector>

#include "granulate/pbm/integrate.hpp"
#include "granulate/pbm/kernels.hpp"
#include "granulate/pbm/model.hpp"

namespace granulate::coupling {

/// What one window returned.
struct WindowReport {
  pbm::KernelUpdate update;
  long long dem_steps = 0;
  double dem_time = 0;      // simulated DEM seconds of the window
  double wall_seconds = 0;  // its wall-clock cost
  std::string note;         // e.g. the statistics' error reached
};

/// A provider of DEM windows: brought to the PBM's state N (numbers, nc x n) at process time t, it measures
/// and reports. `why`: "start", or the trigger that fired.
class WindowSource {
 public:
  virtual ~WindowSource() = default;
  virtual WindowReport window(double t, const std::vector<double>& N, const std::string& why) = 0;
};

/// One window of a coupled run, as logged and written.
struct WindowRecord {
  double t = 0;
  std::string why;
  WindowReport report;
};

struct CoupledResult {
  pbm::Solution solution;
  std::vector<WindowRecord> windows;
};

/// Runs the loop: a window at the first output time ("start"; its update applied before integrating),
/// then one at every trigger before the last output time. Model is a pbm::Network or pbm::Network2D (non-const: updates apply to it).
/// `start`: the start window's report when the caller ran it already (the PBM's initial state may come
/// from it); otherwise the loop asks the source. `on_window`: called after each window (logging, output).
template <class Model>
CoupledResult run_coupled(Model& model, const std::vector<double>& N0, const pbm::OutputTimes& times, const pbm::SolverOptions& opt,
                          const pbm::Triggers& triggers, WindowSource& source, const pbm::OutputHook& on_output = {},
                          const WindowReport* start = nullptr, const std::function<void(const WindowRecord&)>& on_window = {}) {
  CoupledResult out;
  const double t0 = times.empty() ? 0.0 : std::min(0.0, times[0]);
  // A resumed run (opt.resume) had its start window; the caller restored the kernels in force.
  if (!opt.resume) {
    WindowRecord first{t0, "start", start ? *start : source.window(t0, N0, "start")};
    if (on_window) on_window(first);
    if (!first.report.update.empty()) model.apply(first.report.update);
    out.windows.push_back(std::move(first));
  }
  const double t_last = times.empty() ? t0 : times[times.size() - 1];
  auto hook = [&](double t, const std::vector<double>& N, const std::string& why) -> std::optional<pbm::KernelUpdate> {
    // A trigger at the run's last output time (a clock trigger landing on the end) would measure kernels
    // nothing uses: no window.
    if (t >= t_last - 1e-9 * std::max(1.0, std::fabs(t_last))) return std::nullopt;
    WindowRecord w{t, why, source.window(t, N, why)};
    if (on_window) on_window(w);
    std::optional<pbm::KernelUpdate> u;
    if (!w.report.update.empty()) u = w.report.update;
    out.windows.push_back(std::move(w));
    return u;
  };
  out.solution = pbm::integrate_model(model, N0, times, opt, triggers, hook, on_output);
  return out;
}

}  // namespace granulate::coupling
