#pragma once
// Exact solutions used by the verification tests and the benchmark, and the error norms they report.
#include <cmath>
#include <vector>

#include "granulate/pbm/integrate.hpp"
#include "granulate/pbm/liquid.hpp"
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

/// The solid x liquid case: constant kernel beta = 1 from n(x, y) = e^{-x-y} (N0 = x0 = y0 = 1), solid grid
/// n classes over [1e-4, 1e4], liquid grid from l_min = 1e-3 with the given ratio and m classes, integrated
/// to T. The moments M_ab = sum N x^a y^b follow exactly (from the discrete initial moments) M00 = 2 M00(0)
/// / (2 + M00(0) T), M10 and M01 constant, M20 += M10^2 T, M11 += M10 M01 T, M02 += M01^2 T (birth minus
/// death of x^a y^b). Relative errors; M10 and M01 count what left the grid.
struct Moments2DRun {
  double m00, m10, m01, m20, m11, m02;
  CvodeStats stats;
};
inline Moments2DRun constant_kernel_2d(AggregationMethod method, std::size_t n, double liquid_ratio, std::size_t m, double T,
                                       double rtol) {
  const Grid g = Grid::spanning(1e-4, 1e4, n);
  const LiquidGrid l = LiquidGrid::make(1e-3, liquid_ratio, m);
  std::vector<Network2D::Compartment> comps(1);
  comps[0].kernel = Kernel{};
  const Network2D net(g, l, comps, {}, {}, method);
  std::vector<double> N0(net.state_size());
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t k = 0; k < m; ++k)
      N0[i * m + k] = (std::exp(-g.edge[i]) - std::exp(-g.edge[i + 1])) * (std::exp(-l.edge[k]) - std::exp(-l.edge[k + 1]));
  SolverOptions o;
  o.rtol = rtol;
  o.atol_scale = rtol * 1e-5;
  const Solution s = integrate_model(net, N0, {0.0, T}, o, Triggers{});
  auto mom = [&](const std::vector<double>& N) {
    double r[6] = {0, 0, 0, 0, 0, 0};
    for (std::size_t q = 0; q < N.size(); ++q) {
      const double x = net.solid_volume(q), y = net.liquid_volume(q);
      const double v[6] = {1, x, y, x * x, x * y, y * y};
      for (int z = 0; z < 6; ++z) r[z] += N[q] * v[z];
    }
    return std::vector<double>(r, r + 6);
  };
  const auto a = mom(N0), b = mom(s.N.back());
  const auto& ex = s.extras.back();  // solid and liquid off the grid, liquid overflow
  return {b[0] / (2 * a[0] / (2 + a[0] * T)) - 1,
          (b[1] + ex[0]) / a[1] - 1,
          (b[2] + ex[1] + ex[2]) / a[2] - 1,
          b[3] / (a[3] + a[1] * a[1] * T) - 1,
          b[4] / (a[4] + a[1] * a[2] * T) - 1,
          b[5] / (a[5] + a[2] * a[2] * T) - 1,
          s.stats};
}

}  // namespace granulate::pbm::analytic
