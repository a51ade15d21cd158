#pragma once
// Exact solutions used by the verification tests and the benchmark, and the error norms they report.
#include <cmath>
#include <vector>

#include "granulate/pbm/model.hpp"

namespace granulate::pbm::analytic {

struct Errors {
  double m0, m1, m2, density;
};

/// Relative errors of the moments against exact values, and the density error as the mass-weighted L1
/// norm sum_i |N_i - N_i,exact| x_i / sum_i N_i,exact x_i, with N_i,exact the exact density integrated over
/// the class (Simpson, 64 panels).
template <class Exact>
Errors errors(const Grid& g, const std::vector<double>& N, double M0, double M1, double M2, Exact n_exact) {
  const Moments m = moments(g, N);
  double num = 0, den = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    const double a = g.edge[i], b = g.edge[i + 1];
    double s = 0;
    const int K = 64;
    for (int k = 0; k <= K; ++k) {
      const double v = a + (b - a) * k / K;
      s += (k == 0 || k == K ? 1 : (k % 2 ? 4 : 2)) * n_exact(v);
    }
    const double exact = s * (b - a) / (3 * K);
    num += std::fabs(N[i] - exact) * g.x[i];
    den += exact * g.x[i];
  }
  return {std::fabs(m.m0 / M0 - 1), std::fabs(m.m1 / M1 - 1), std::fabs(m.m2 / M2 - 1), num / den};
}

/// Constant kernel beta0 from n(v, 0) = (N0/v0) e^{-v/v0} (Scott 1968) on a geometric grid over
/// [1e-4 v0, 1e4 v0], integrated to tau = beta0 N0 t. Moments are compared with the exact moment equations
/// (dM0/dt = -beta0 M0^2/2, dM2/dt = beta0 M1^2) from the discrete initial moments, so that the error is
/// the method's, not the projection of the initial exponential onto the pivots; the density with the
/// continuous solution n = 4N0/(v0 (tau+2)^2) exp(-2v/(v0 (tau+2))).
struct ConstantKernelRun {
  Errors err;
  CvodeStats stats;
};
inline ConstantKernelRun constant_kernel(AggregationMethod method, std::size_t n, double tau, double rtol,
                                         LinearSolver ls = LinearSolver::Dense) {
  const double N0 = 1, v0 = 1, beta0 = 1;
  const Grid g = Grid::spanning(1e-4, 1e4, n);
  Kernel k;
  k.kind = KernelKind::Constant;
  k.beta0 = beta0;
  Compartment1D c(g, Aggregation(g, k, method), std::nullopt);
  SolverOptions o;
  o.rtol = rtol;
  o.atol_scale = rtol * 1e-4;
  o.linear = ls;
  const auto Ni = exponential_classes(g, N0, v0);
  const Solution s = integrate(c, Ni, {0.0, tau / (beta0 * N0)}, o);
  const Moments d = moments(g, Ni);
  const double t = tau / (beta0 * N0);
  const double M0 = 2 * d.m0 / (2 + beta0 * d.m0 * t), M1 = d.m1, M2 = d.m2 + beta0 * d.m1 * d.m1 * t;
  const double lam = v0 * (tau + 2) / 2, A = 4 * N0 / (v0 * (tau + 2) * (tau + 2));
  return {errors(g, s.N.back(), M0, M1, M2, [&](double v) { return A * std::exp(-v / lam); }), s.stats};
}

}  // namespace granulate::pbm::analytic
