#pragma once
// The window runner: advances a System over a stretch of simulated time and lets observers watch and
// steer it at step granularity (never per contact). `granulate run` is built on it (output, checkpoints,
// the stop signal and progress are observers), and so is the coupling: a DEM window whose statistics an
// observer gathers, ended early when they have converged.
#include <vector>

#include "granulate/dem/system.hpp"

namespace granulate::dem {

class StepObserver {
 public:
  virtual ~StepObserver() = default;
  /// True when the observer reads System::contact_events after a step (recording them costs nothing
  /// when no observer asks).
  virtual bool wants_contact_events() const { return false; }
  /// Before each step (e.g. to ask System::capture_contacts for the step that ends at a snapshot).
  virtual void before_step(System&) {}
  /// After each step, in the observers' order; false ends the window after this step (the observers
  /// after this one are not called for it).
  virtual bool after_step(System&) { return true; }
  /// Once when the window ends, reached or stopped.
  virtual void end_window(System&, bool /*stopped*/) {}
};

struct WindowResult {
  double start = 0, end = 0;  // simulated time, s
  long long steps = 0;
  bool stopped = false;       // an observer ended it before its end time
};

/// Steps until s.time reaches t_end (to within half a step) or an observer stops the window. Exceptions
/// (an instability, an output error) leave through it; the state is then that of the last full step.
WindowResult run_until(System& s, double t_end, const std::vector<StepObserver*>& observers);

/// run_until(s, s.time + duration, observers).
inline WindowResult run_window(System& s, double duration, const std::vector<StepObserver*>& observers) {
  return run_until(s, s.time + duration, observers);
}

}  // namespace granulate::dem
