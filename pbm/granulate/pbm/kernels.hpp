#pragma once
// Aggregation kernels beta(u, v) (m^3/s per particle pair, number-density form) and the viscous Stokes
// coalescence efficiency.
#include <cmath>
#include <string>
#include <optional>
#include <utility>
#include <vector>

namespace granulate::pbm {

enum class KernelKind { Constant, Sum, Product, Tabulated };

struct Kernel {
  KernelKind kind = KernelKind::Constant;
  double beta0 = 1.0;
  std::vector<double> table;  // Tabulated: size n*n, beta(i, j) between classes, symmetric
  std::size_t n = 0;
  /// beta between classes i and j of pivots u and v.
  double operator()(std::size_t i, std::size_t j, double u, double v) const {
    switch (kind) {
      case KernelKind::Constant: return beta0;
      case KernelKind::Sum: return beta0 * (u + v);
      case KernelKind::Product: return beta0 * u * v;
      case KernelKind::Tabulated: return table[i * n + j];
    }
    return 0;
  }
};

/// Viscous Stokes coalescence criterion (Ennis et al. 1991): St_v = 8 rho u r~ / (9 mu) with the harmonic
/// mean radius r~; coalescence when St_v < St* = (1 + 1/e) ln(h / h_a). Returns 1 or 0.
inline double stokes_efficiency(double rho, double u, double r1, double r2, double mu, double e, double h, double h_a) {
  const double rt = 2 * r1 * r2 / (r1 + r2);
  const double st = 8 * rho * u * rt / (9 * mu);
  const double st_crit = (1 + 1 / e) * std::log(h / h_a);
  return st < st_crit ? 1.0 : 0.0;
}

/// What a trigger changes in a model (integrate_model's hook returns it, the model applies it, and the
/// integrator restarts from the same state): new aggregation kernels of some compartments, a new exchange
/// matrix, new spray rates (liquid models). Nothing else about the model changes at a restart.
struct KernelUpdate {
  std::vector<std::pair<std::size_t, Kernel>> kernels;          // (compartment, kernel)
  std::optional<std::vector<std::vector<double>>> exchange;     // from x to, 1/s
  std::vector<std::pair<std::size_t, double>> spray_rates;      // (compartment, m^3/s)
  bool empty() const { return kernels.empty() && !exchange && spray_rates.empty(); }
};

}  // namespace granulate::pbm
