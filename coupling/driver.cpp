#include "granulate/coupling/driver.hpp"

namespace granulate::coupling {

std::string trigger_reason(const pbm::Triggers& tr, double mean_size_change, double class_number_change, double liquid_change) {
  // The fired condition is the one at (or past) its threshold; with several, the one furthest past it.
  std::string why = tr.interval > 0 ? "interval" : "trigger";
  double best = 0;
  auto consider = [&](double threshold, double change, const char* name) {
    if (threshold <= 0) return;
    const double r = change / threshold;
    if (r >= 1 - 1e-6 && r > best) {
      best = r;
      why = name;
    }
  };
  consider(tr.mean_size_change, mean_size_change, "mean size");
  consider(tr.class_number_change, class_number_change, "class number");
  consider(tr.liquid_content_change, liquid_change, "liquid content");
  return why;
}

}  // namespace granulate::coupling
