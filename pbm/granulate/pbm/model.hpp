#pragma once
// One well-mixed compartment, 1-D (solid volume): aggregation and breakage on a geometric grid, integrated
// with CVODE. The state is the number per class scaled by a reference number (so that absolute
// tolerances are meaningful), plus the volume that has left the top of the grid.
#include <optional>
#include <vector>

#include "granulate/pbm/cvode.hpp"
#include "granulate/pbm/mechanisms.hpp"

namespace granulate::pbm {

struct Moments {
  double m0 = 0, m1 = 0, m2 = 0;
};
inline Moments moments(const Grid& g, const std::vector<double>& N) {
  Moments m;
  for (std::size_t i = 0; i < g.size(); ++i) {
    m.m0 += N[i];
    m.m1 += N[i] * g.x[i];
    m.m2 += N[i] * g.x[i] * g.x[i];
  }
  return m;
}

/// Numbers per class of an exponential number density n(v) = (N0/v0) exp(-v/v0), integrated exactly over
/// each class (the standard initial condition of the analytic aggregation and breakage solutions).
std::vector<double> exponential_classes(const Grid& g, double N0, double v0);

struct SolverOptions {
  double rtol = 1e-6;
  double atol_scale = 1e-10;  // absolute tolerance relative to the reference number
  LinearSolver linear = LinearSolver::Dense;
  long max_steps = 100000;
};

class Compartment1D {
 public:
  Compartment1D(Grid g, std::optional<Aggregation> agg, std::optional<Breakage> brk);
  const Grid& grid() const { return grid_; }
  /// dN/dt for numbers N (unscaled); returns the rate at which volume leaves the grid.
  double rhs(const std::vector<double>& N, std::vector<double>& dndt) const;

 private:
  Grid grid_;
  std::optional<Aggregation> agg_;
  std::optional<Breakage> brk_;
  mutable std::vector<double> scratch_;
};

/// Integrates from N0 (numbers per class) over the given output times; returns the numbers at each time,
/// the lost volume in `lost` and the solver statistics.
struct Solution {
  std::vector<double> times;
  std::vector<std::vector<double>> N;
  std::vector<double> lost_volume;
  CvodeStats stats;
};
Solution integrate(const Compartment1D& c, const std::vector<double>& N0, const std::vector<double>& times, const SolverOptions& opt);

}  // namespace granulate::pbm
