#pragma once
// The rate constants a population balance takes from DEM counts (docs/coupling.md), as pure functions.

namespace granulate::coupling {

/// Aggregation rate constant from a collision frequency C (1/s) between classes i and j in a volume V
/// (m^3) with window-mean pair count NN: beta = C V / <N_i N_j> for i != j and 2 C V / <N_i (N_i - 1)>
/// for i == j (each unordered pair counted once in C), in m^3/s; 0 when the classes were never both
/// present.
inline double aggregation_rate_constant(double C, double V, double NN, bool same_class) {
  return NN > 0 ? (same_class ? 2.0 : 1.0) * C * V / NN : 0.0;
}

/// The standard error of a quantity proportional to C, from C's own (the populations fluctuate far less
/// than the collision counts).
inline double proportional_error(double value, double C, double C_err) { return C > 0 ? value * C_err / C : 0.0; }

}  // namespace granulate::coupling
