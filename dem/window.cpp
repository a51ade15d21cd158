#include "granulate/dem/window.hpp"

#include "granulate/stop.hpp"

namespace granulate::dem {

WindowResult run_until(System& s, double t_end, const std::vector<StepObserver*>& observers) {
  WindowResult r;
  r.start = s.time;
  const bool events_before = s.record_contact_events;
  for (const StepObserver* o : observers) s.record_contact_events = s.record_contact_events || o->wants_contact_events();
  if (!s.initialized()) s.initialize();
  try {
    while (s.time < t_end - 0.5 * s.dt) {
      for (StepObserver* o : observers) o->before_step(s);
      s.step();
      ++r.steps;
      test_hold_point();
      bool go = true;
      for (StepObserver* o : observers)
        if (!(go = o->after_step(s))) break;
      if (!go) {
        r.stopped = true;
        break;
      }
    }
  } catch (...) {
    s.record_contact_events = events_before;
    throw;
  }
  s.record_contact_events = events_before;
  r.end = s.time;
  for (StepObserver* o : observers) o->end_window(s, r.stopped);
  return r;
}

}  // namespace granulate::dem
