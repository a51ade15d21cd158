#pragma once
// The rate constants a population balance takes from DEM counts (docs/coupling.md), as pure functions.

#include <cmath>
#include <vector>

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

/// A power law beta = K (d_i + d_j)^p in the pair's summed equivalent diameters, fitted to the measured
/// class pairs (least squares in log-log, weighted by their collision counts), used to fill the pairs a
/// window saw too few collisions of. `fitted` is false with fewer than one measured pair; with measured
/// pairs of one summed diameter only, p = 0 (a constant).
struct BetaFit {
  bool fitted = false;
  double K = 0, p = 0;
  double operator()(double dsum) const { return K * std::pow(dsum, p); }
};

/// The fit over an n x n matrix (row-major): beta, measured (non-zero where measured), collisions, and
/// the classes' pivots (m^3, solid volume).
inline BetaFit fit_beta(const std::vector<double>& beta, const std::vector<double>& measured, const std::vector<double>& collisions,
                        const std::vector<double>& pivots) {
  const std::size_t n = pivots.size();
  double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i; j < n; ++j) {
      const std::size_t q = i * n + j;
      if (!(measured[q] != 0) || !(beta[q] > 0)) continue;
      const double d = std::cbrt(6 * pivots[i] / M_PI) + std::cbrt(6 * pivots[j] / M_PI);
      const double w = collisions[q], x = std::log(d), y = std::log(beta[q]);
      sw += w;
      sx += w * x;
      sy += w * y;
      sxx += w * x * x;
      sxy += w * x * y;
    }
  BetaFit f;
  if (!(sw > 0)) return f;
  f.fitted = true;
  const double mx = sx / sw, my = sy / sw, vxx = sxx / sw - mx * mx;
  f.p = vxx > 1e-12 * (mx * mx + 1) ? (sxy / sw - mx * my) / vxx : 0.0;
  f.K = std::exp(my - f.p * mx);
  return f;
}

/// beta with the unmeasured pairs filled from the fit (measured pairs kept as they are).
inline std::vector<double> fill_beta(const std::vector<double>& beta, const std::vector<double>& measured, const BetaFit& f,
                                     const std::vector<double>& pivots) {
  std::vector<double> out = beta;
  if (!f.fitted) return out;
  const std::size_t n = pivots.size();
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j)
      if (!(measured[i * n + j] != 0)) out[i * n + j] = f(std::cbrt(6 * pivots[i] / M_PI) + std::cbrt(6 * pivots[j] / M_PI));
  return out;
}

}  // namespace granulate::coupling
