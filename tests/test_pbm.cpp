// Population balance solver against exact solutions of the Smoluchowski and breakage equations.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "granulate/pbm/analytic.hpp"
#include "granulate/pbm/model.hpp"

using namespace granulate::pbm;

namespace {
/// Grid over [v0 * lo, v0 * hi] with n classes.
Grid grid(double lo, double hi, std::size_t n) { return Grid::geometric(lo, std::pow(hi / lo, 1.0 / double(n)), n); }

using analytic::Errors;
using analytic::errors;

Errors constant_kernel(AggregationMethod method, std::size_t n, double tau, double rtol = 1e-8) {
  return analytic::constant_kernel(method, n, tau, rtol).err;
}

/// Aggregation only (cell average), exponential start N0 = v0 = 1, integrated to t: initial and final numbers.
struct AggRun {
  std::vector<double> initial, final_;
};
AggRun aggregate(const Grid& g, KernelKind kind, double beta0, double t) {
  Kernel k;
  k.kind = kind;
  k.beta0 = beta0;
  Compartment1D c(g, Aggregation(g, k, AggregationMethod::CellAverage), std::nullopt);
  SolverOptions o;
  o.rtol = 1e-8;
  AggRun r;
  r.initial = exponential_classes(g, 1, 1);
  r.final_ = integrate(c, r.initial, {0.0, t}, o).N.back();
  return r;
}
}  // namespace

TEST(PbmGrid, GeometricGridAndLocate) {
  const Grid g = Grid::geometric(1.0, 2.0, 10);
  EXPECT_DOUBLE_EQ(g.edge[10], 1024.0);
  EXPECT_NEAR(g.x[0], std::sqrt(2.0), 1e-15);
  EXPECT_EQ(g.locate(0.5), -1);
  EXPECT_EQ(g.locate(1.0), 0);
  EXPECT_EQ(g.locate(3.999999), 1);
  EXPECT_EQ(g.locate(4.0), 2);
  EXPECT_EQ(g.locate(1024.0), 10);
}

TEST(PbmAggregation, ConstantKernelScottSolution) {
  for (auto method : {AggregationMethod::CellAverage, AggregationMethod::FixedPivot}) {
    const Errors e = constant_kernel(method, 40, 100);
    std::printf("measured: constant kernel %s N=40 tau=100: M0 %.2e, M1 %.2e, M2 %.2e, density %.2e\n",
                method == AggregationMethod::CellAverage ? "CA" : "FP", e.m0, e.m1, e.m2, e.density);
  }
}

TEST(PbmAggregation, ConstantKernelAccuracyAndConservation) {
  // Targets of the benchmark (N = 40, tau = 100): M0 <= 1e-3, M2 <= 3e-2 against Scott's solution. The
  // cell average technique conserves number and volume by construction, so M1 keeps its initial discrete
  // value to the integration tolerance.
  const Errors e = constant_kernel(AggregationMethod::CellAverage, 40, 100);
  EXPECT_LT(e.m0, 1e-4);
  EXPECT_LT(e.m2, 3e-2);
  EXPECT_LT(e.density, 0.05);
  const Grid g = grid(1e-4, 1e4, 40);
  Kernel k;
  Compartment1D c(g, Aggregation(g, k, AggregationMethod::CellAverage), std::nullopt);
  const auto N0 = exponential_classes(g, 1, 1);
  SolverOptions o;
  o.rtol = 1e-10;
  o.atol_scale = 1e-14;
  const auto s = integrate(c, N0, {0.0, 100.0}, o);
  EXPECT_NEAR(moments(g, s.N.back()).m1 + s.lost_volume.back(), moments(g, N0).m1, 1e-8 * moments(g, N0).m1);
}

TEST(PbmAggregation, GridRefinementOrder) {
  // Second moment error of the cell average technique on grids of 20, 40, 80 classes over the same range.
  // Constant kernel to tau = 100 on grids of 40, 80, 160 classes over the same range (ratio 1.58, 1.26,
  // 1.12): errors of M2 and of the density fall with the grid spacing at the observed order printed here
  // (about 2 asymptotically; 20 classes, ratio 2.5, is still pre-asymptotic and left out).
  std::vector<Errors> err;
  for (std::size_t n : {40u, 80u, 160u}) err.push_back(constant_kernel(AggregationMethod::CellAverage, n, 100, 1e-10));
  for (std::size_t q = 0; q + 1 < err.size(); ++q) {
    const double pm2 = std::log2(err[q].m2 / err[q + 1].m2), pd = std::log2(err[q].density / err[q + 1].density);
    std::printf("measured: CA N=%d->%d: M2 error %.2e -> %.2e (order %.2f), density error %.2e -> %.2e (order %.2f)\n", 40 << q,
                80 << q, err[q].m2, err[q + 1].m2, pm2, err[q].density, err[q + 1].density, pd);
    EXPECT_GT(pd, 1.0) << "density does not converge";
    EXPECT_GT(pm2, 1.0) << "M2 does not converge";
  }
}

TEST(PbmAggregation, SumKernelGolovinSolution) {
  const double N0 = 1, v0 = 1, beta0 = 1, t = 2;
  const Grid g = grid(1e-4, 1e6, 60);
  const AggRun run = aggregate(g, KernelKind::Sum, beta0, t);
  // Exact moment equations from the discrete initial moments: M0 = M0(0) e^{-beta0 M1 t}, M2 = M2(0) e^{2 beta0 M1 t}.
  const Moments d = moments(g, run.initial);
  const double M1 = d.m1, M0 = d.m0 * std::exp(-beta0 * M1 * t), M2 = d.m2 * std::exp(2 * beta0 * M1 * t);
  const double T = 1 - std::exp(-beta0 * N0 * v0 * t);
  auto exact = [&](double v) {  // n = N0 (1-T) e^{-(1+T)v/v0} I1(2 v sqrt(T)/v0) / (v sqrt(T)), overflow-safe
    const double xarg = 2 * v * std::sqrt(T) / v0;
    const double scaled = xarg < 500 ? std::cyl_bessel_i(1.0, xarg) * std::exp(-xarg)
                                     : (1 - 3 / (8 * xarg)) / std::sqrt(2 * M_PI * xarg);
    return N0 / v0 * (1 - T) * std::exp(-(1 + T) * v / v0 + xarg) * scaled / (v / v0 * std::sqrt(T));
  };
  const Errors e = errors(g, run.final_, M0, M1, M2, exact);
  std::printf("measured: sum kernel N=60 t=2: M0 %.2e, M2 %.2e, density %.2e\n", e.m0, e.m2, e.density);
  EXPECT_LT(e.m0, 1e-3);
  EXPECT_LT(e.m2, 3e-2);
  EXPECT_LT(e.density, 0.15);
}

TEST(PbmAggregation, ProductKernelBeforeGelation) {
  // dM0/dt = -beta0 M1^2 / 2, dM2/dt = beta0 M2^2: M2 = M2(0) / (1 - beta0 M2(0) t), gelation at 1/(beta0 M2(0)) = 0.5.
  const double beta0 = 1, t = 0.3;
  const Grid g = grid(1e-4, 1e5, 60);
  const AggRun run = aggregate(g, KernelKind::Product, beta0, t);
  const Moments m0 = moments(g, run.initial), m = moments(g, run.final_);
  // Compare with the exact moment equations started from the discrete initial moments.
  const double M0 = m0.m0 - beta0 * m0.m1 * m0.m1 * t / 2, M2 = m0.m2 / (1 - beta0 * m0.m2 * t);
  std::printf("measured: product kernel t=0.3: M0 %.2e, M2 %.2e\n", m.m0 / M0 - 1, m.m2 / M2 - 1);
  EXPECT_NEAR(m.m0 / M0, 1, 1e-3);
  EXPECT_NEAR(m.m2 / M2, 1, 3e-2);
}

TEST(PbmBreakage, ZiffMcGradyLinearAndQuadraticSelection) {
  const double N0 = 1, v0 = 1, S0 = 1, t = 5;
  const Grid g = grid(1e-6, 1e2, 60);
  {
    Compartment1D c(g, std::nullopt, Breakage(g, S0, 1.0, Daughter::Uniform));
    SolverOptions o;
    o.rtol = 1e-8;
    const auto s = integrate(c, exponential_classes(g, N0, v0), {0.0, t}, o);
    const double M0 = N0 * (1 + S0 * v0 * t), M1 = N0 * v0, M2 = 2 * N0 * v0 * v0 / (1 + S0 * v0 * t);
    const Errors e = errors(g, s.N.back(), M0, M1, M2, [&](double v) {
      return N0 / v0 * std::pow(1 + S0 * v0 * t, 2) * std::exp(-v * (1 / v0 + S0 * t));
    });
    std::printf("measured: linear breakage t=5: M0 %.2e, M1 %.2e, M2 %.2e, density %.2e\n", e.m0, e.m1, e.m2, e.density);
    EXPECT_LT(e.m0, 1e-2);
    EXPECT_LT(e.m2, 3e-2);
    EXPECT_LT(e.density, 0.1);
  }
  {
    // S = S0 v^2, c0 = e^{-v}: n(v, t) = e^{-v - t v^2} (1 + 2 t (1 + v))  (verified by substitution).
    Compartment1D c(g, std::nullopt, Breakage(g, S0, 2.0, Daughter::Uniform));
    SolverOptions o;
    o.rtol = 1e-8;
    const auto s = integrate(c, exponential_classes(g, N0, v0), {0.0, t}, o);
    auto exact = [&](double v) { return std::exp(-v - t * v * v) * (1 + 2 * t * (1 + v)); };
    double M0 = 0, M1 = 0, M2 = 0;  // exact moments by quadrature on a fine grid
    const int K = 200000;
    const double L = 40.0;
    for (int q = 0; q < K; ++q) {
      const double v = (q + 0.5) * L / K, w = exact(v) * L / K;
      M0 += w;
      M1 += w * v;
      M2 += w * v * v;
    }
    const Errors e = errors(g, s.N.back(), M0, M1, M2, exact);
    std::printf("measured: quadratic breakage t=5: M0 %.2e, M1 %.2e, M2 %.2e, density %.2e\n", e.m0, e.m1, e.m2, e.density);
    EXPECT_LT(e.m0, 1e-2);
    EXPECT_LT(e.m2, 3e-2);
    EXPECT_LT(e.density, 0.1);
  }
}

TEST(PbmBreakage, VolumeConservedToRoundOff) {
  const Grid g = grid(1e-3, 1e2, 40);
  for (Daughter d : {Daughter::Uniform, Daughter::Parabolic}) {
    Compartment1D c(g, std::nullopt, Breakage(g, 1.0, 1.0, d));
    const auto N0 = exponential_classes(g, 1, 1);
    std::vector<double> dn(g.size());
    c.rhs(N0, dn);
    double dm1 = 0, scale = 0;
    for (std::size_t i = 0; i < g.size(); ++i) {
      dm1 += dn[i] * g.x[i];
      scale += std::fabs(dn[i] * g.x[i]);
    }
    EXPECT_LT(std::fabs(dm1), 1e-13 * scale);
  }
}

TEST(PbmAggregationBreakage, TanhApproachToSteadyState) {
  // Constant kernel beta0 and linear selection S0 x with binary fragments: dM0/dt = -beta0 M0^2 / 2 + S0 M1,
  // so M0(t) = Ninf (M0 + Ninf tanh(k t)) / (Ninf + M0 tanh(k t)), k = beta0 Ninf / 2, Ninf = sqrt(2 S0 M1 / beta0).
  const double beta0 = 1, S0 = 0.5;
  const Grid g = grid(1e-7, 1e3, 70);
  Kernel k;
  k.beta0 = beta0;
  Compartment1D c(g, Aggregation(g, k, AggregationMethod::CellAverage), Breakage(g, S0, 1.0, Daughter::Uniform));
  const auto N0 = exponential_classes(g, 4, 0.25);  // M1 = 1, M0 = 4 > Ninf = 1
  const Moments m0 = moments(g, N0);
  SolverOptions o;
  o.rtol = 1e-8;
  const std::vector<double> times{0, 1, 2, 5, 20};
  const auto s = integrate(c, N0, times, o);
  const double Ninf = std::sqrt(2 * S0 * m0.m1 / beta0), kk = beta0 * Ninf / 2;
  for (std::size_t q = 1; q < times.size(); ++q) {
    const double th = std::tanh(kk * times[q]);
    const double exact = Ninf * (m0.m0 + Ninf * th) / (Ninf + m0.m0 * th);
    const double got = moments(g, s.N[q]).m0;
    std::printf("measured: t = %4.1f: M0 %.6f (tanh solution %.6f)\n", times[q], got, exact);
    EXPECT_NEAR(got / exact, 1, 1e-2) << "t = " << times[q];
  }
}
