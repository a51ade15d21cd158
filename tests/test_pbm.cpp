// Population balance solver against exact solutions of the Smoluchowski and breakage equations.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "granulate/pbm/analytic.hpp"
#include "granulate/pbm/integrate.hpp"
#include "granulate/pbm/liquid.hpp"
#include "granulate/pbm/model.hpp"
#include "granulate/pbm/run.hpp"
#include "tmpdir.hpp"

#include <H5Cpp.h>
#include <fstream>

using namespace granulate::pbm;

namespace {
/// Grid over [v0 * lo, v0 * hi] with n classes.
Grid grid(double lo, double hi, std::size_t n) { return Grid::spanning(lo, hi, n); }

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
  EXPECT_NEAR(moments(g, s.N.back()).m1 + s.lost_volume(s.N.size() - 1), moments(g, N0).m1, 1e-8 * moments(g, N0).m1);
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
  // Density: n(v, t) = e^{-(1+t) v} sum_k t^k v^{3k} / ((k+1)! (2k+1)!)  (N0 = v0 = beta0 = 1; its moments
  // were checked by quadrature: M0 = 1 - t/2, M1 = 1, M2 = 1/(1/2 - t)), summed in log space.
  auto exact = [&](double v) {
    if (v > 1500) return 0.0;  // below 1e-20 of the peak at t = 0.3
    const int K = std::max(60, int(2 * v) + 60);
    double mx = -1e300;
    std::vector<double> lt(K);
    for (int k = 0; k < K; ++k) {
      lt[k] = k * std::log(t) + 3 * k * std::log(v) - std::lgamma(k + 2.0) - std::lgamma(2 * k + 2.0);
      mx = std::max(mx, lt[k]);
    }
    double sum = 0;
    for (int k = 0; k < K; ++k) sum += std::exp(lt[k] - mx);
    return std::exp(-(1 + t) * v + mx) * sum;
  };
  const Errors e = errors(g, run.final_, M0, m0.m1, M2, exact);
  std::printf("measured: product kernel t=0.3: M0 %.2e, M2 %.2e, density %.2e\n", m.m0 / M0 - 1, m.m2 / M2 - 1, e.density);
  EXPECT_NEAR(m.m0 / M0, 1, 1e-3);
  EXPECT_NEAR(m.m2 / M2, 1, 3e-2);
  EXPECT_LT(e.density, 0.05);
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

TEST(PbmCompartments, ExchangeOnlyConservesEveryMomentToRoundOff) {
  const Grid g = grid(1e-3, 1e3, 30);
  std::vector<Network::Compartment> comps(3);
  const std::vector<std::vector<double>> E{{0, 0.7, 0.1}, {0.2, 0, 0.5}, {0.3, 0.05, 0}};
  std::vector<double> scale(g.size());
  for (std::size_t i = 0; i < g.size(); ++i) scale[i] = 1.0 + 0.01 * double(i);  // per-class exchange
  const Network net(g, comps, E, scale);
  std::vector<double> N0(3 * g.size(), 0.0);
  const auto e = exponential_classes(g, 1, 1);
  std::copy(e.begin(), e.end(), N0.begin());  // everything starts in compartment 0
  const auto s = integrate(net, N0, {0.0, 1.0, 5.0}, SolverOptions{});
  const Moments m0 = moments(g, e);
  for (const auto& N : s.N) {
    Moments tot;
    for (int c = 0; c < 3; ++c) {
      const std::vector<double> part(N.begin() + c * g.size(), N.begin() + (c + 1) * g.size());
      const Moments m = moments(g, part);
      tot.m0 += m.m0;
      tot.m1 += m.m1;
      tot.m2 += m.m2;
    }
    // The exchange terms cancel exactly in every right-hand side (checked below to 1e-16), and BDF/Newton
    // keeps linear invariants; what moves the totals is CVODE's correction of tiny constraint violations
    // (N >= 0), bounded by the local tolerance: 0.1 rtol (rtol = 1e-6) is the bound here (measured 5e-8).
    EXPECT_NEAR(tot.m0, m0.m0, 1e-7 * m0.m0);
    EXPECT_NEAR(tot.m1, m0.m1, 1e-7 * m0.m1);
    EXPECT_NEAR(tot.m2, m0.m2, 1e-7 * m0.m2);
    std::printf("measured: exchange only, totals drift M0 %.2e M1 %.2e M2 %.2e\n", tot.m0 / m0.m0 - 1, tot.m1 / m0.m1 - 1, tot.m2 / m0.m2 - 1);
  }
  // And the right-hand side itself sums to zero per class.
  std::vector<double> dn(N0.size());
  net.rhs(s.N.back().data(), dn.data(), nullptr);
  for (std::size_t i = 0; i < g.size(); ++i) EXPECT_NEAR(dn[i] + dn[g.size() + i] + dn[2 * g.size() + i], 0.0, 1e-16);
}

TEST(PbmCompartments, AggregationInOneCompartmentMatchesReferenceIntegration) {
  // Constant kernel in compartment A only, exchange A <-> B. The zeroth moments obey the closed system
  // dA/dt = -beta A^2/2 - kab A + kba B, dB/dt = kab A - kba B, integrated here independently with RK4.
  const double beta0 = 1, kab = 0.5, kba = 0.2, T = 10;
  const Grid g = grid(1e-4, 1e5, 50);
  Kernel k;
  k.beta0 = beta0;
  std::vector<Network::Compartment> comps(2);
  comps[0].agg = Aggregation(g, k, AggregationMethod::CellAverage);
  const Network net(g, comps, {{0, kab}, {kba, 0}});
  std::vector<double> N0(2 * g.size(), 0.0);
  const auto e = exponential_classes(g, 1, 1);
  std::copy(e.begin(), e.end(), N0.begin());
  SolverOptions o;
  o.rtol = 1e-9;
  o.atol_scale = 1e-13;
  const auto s = integrate(net, N0, {0.0, T}, o);
  double A = moments(g, e).m0, B = 0;
  auto fa = [&](double a, double b) { return -beta0 * a * a / 2 - kab * a + kba * b; };
  auto fb = [&](double a, double b) { return kab * a - kba * b; };
  const int K = 100000;
  const double h = T / K;
  for (int q = 0; q < K; ++q) {
    const double a1 = fa(A, B), b1 = fb(A, B);
    const double a2 = fa(A + h / 2 * a1, B + h / 2 * b1), b2 = fb(A + h / 2 * a1, B + h / 2 * b1);
    const double a3 = fa(A + h / 2 * a2, B + h / 2 * b2), b3 = fb(A + h / 2 * a2, B + h / 2 * b2);
    const double a4 = fa(A + h * a3, B + h * b3), b4 = fb(A + h * a3, B + h * b3);
    A += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
    B += h / 6 * (b1 + 2 * b2 + 2 * b3 + b4);
  }
  const auto& N = s.N.back();
  double gotA = 0, gotB = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    gotA += N[i];
    gotB += N[g.size() + i];
  }
  std::printf("measured: two compartments t=10: M0 A %.8f (ref %.8f), B %.8f (ref %.8f)\n", gotA, A, gotB, B);
  EXPECT_NEAR(gotA / A, 1, 1e-6);
  EXPECT_NEAR(gotB / B, 1, 1e-6);
}

TEST(PbmTriggers, MeanSizeTriggerFiresAtTheExactTimes) {
  // Constant kernel: v_mean(t) = v_mean(0) (1 + a t), a = beta0 M0(0) / 2, so a 10 % trigger re-armed at each
  // firing fires at t_k with 1 + a t_k = 1.1 (1 + a t_{k-1}).
  const Grid g = grid(1e-4, 1e4, 40);
  Kernel k;
  const Network net(g, Aggregation(g, k, AggregationMethod::CellAverage), std::nullopt);
  const auto e = exponential_classes(g, 1, 1);
  Triggers tr;
  tr.mean_size_change = 0.1;
  SolverOptions o;
  o.rtol = 1e-10;
  o.atol_scale = 1e-14;
  const auto s = integrate(net, e, {0.0, 3.0}, o, tr);
  const double a = moments(g, e).m0 / 2;
  double tk = 0;
  ASSERT_GE(s.trigger_times.size(), 5u);
  for (std::size_t q = 0; q < 5; ++q) {
    tk = (1.1 * (1 + a * tk) - 1) / a;
    EXPECT_NEAR(s.trigger_times[q], tk, 1e-6 * tk) << "trigger " << q;
  }
  std::printf("measured: %zu mean-size triggers in 3 s, first at %.8f s (exact %.8f)\n", s.trigger_times.size(), s.trigger_times[0],
              (1.1 - 1) / a);
}

TEST(PbmTriggers, D50TriggerFiresWhereTheBedsMedianDiameterHasChangedByTheThreshold) {
  // Constant kernel over two compartments (aggregation in A, exchange A <-> B): the bed's d50 (the solid
  // marginal over both, percentile_diameter) at each firing is 1.03 x the one at the firing before, to the
  // root finder's tolerance, and at no output between two firings has it moved by 3 % yet (the first
  // crossing). The firings' d50 are computed here from the numbers the trigger hook receives.
  const Grid g = grid(1e-4, 1e5, 50);
  Kernel k;
  std::vector<Network::Compartment> comps(2);
  comps[0].agg = Aggregation(g, k, AggregationMethod::CellAverage);
  Network net(g, comps, {{0, 0.5}, {0.2, 0}});
  std::vector<double> N0(2 * g.size(), 0.0);
  const auto e = exponential_classes(g, 1, 1);
  std::copy(e.begin(), e.end(), N0.begin());
  auto bed_d50 = [&](const std::vector<double>& N) {
    std::vector<double> m(g.size(), 0.0);
    for (std::size_t q = 0; q < N.size(); ++q) m[q % g.size()] += N[q];
    return percentile_diameter(g, m.data(), 0.5);
  };
  Triggers tr;
  tr.d50_change = 0.03;  // (B keeps fines: the bed's d50 grows 1.48 -> 1.78 in 8 s)
  SolverOptions o;
  o.rtol = 1e-10;
  o.atol_scale = 1e-14;
  o.keep_history = true;
  std::vector<double> times;
  for (int q = 0; q <= 400; ++q) times.push_back(0.02 * q);
  std::vector<double> fired;  // d50 at each firing
  std::vector<std::string> why;
  const Solution s = integrate_model(net, N0, times, o, tr, [&](double, const std::vector<double>& N, const std::string& w) {
    fired.push_back(bed_d50(N));
    why.push_back(w);
    return std::optional<KernelUpdate>{};
  });
  ASSERT_GE(fired.size(), 4u);
  double ref = bed_d50(N0), worst = 0;
  for (std::size_t q = 0; q < fired.size(); ++q) {
    EXPECT_EQ(why[q], "d50");
    worst = std::max(worst, std::fabs(fired[q] / ref / 1.03 - 1));
    // Outputs strictly between the previous firing and this one: not yet 3 % from the reference.
    const double t0 = q == 0 ? 0.0 : s.trigger_times[q - 1], t1 = s.trigger_times[q];
    for (std::size_t it = 0; it < s.times.size(); ++it)
      if (s.times[it] > t0 + 1e-9 && s.times[it] < t1 - 1e-9) {
        EXPECT_LT(std::fabs(bed_d50(s.N[it]) / ref - 1), 0.03) << "output at " << s.times[it];
      }
    ref = fired[q];
  }
  std::printf("measured: %zu d50 triggers in 8 s, first at %.6f s; d50 at the firings 1.03 x the last to %.2e\n", fired.size(), s.trigger_times[0],
              worst);
  EXPECT_LT(worst, 1e-6);
}

TEST(PbmTriggers, PopulationTriggerFiresAtTheExactTimesOfTheExchangesRelaxation) {
  // Exchange alone between two compartments, a = 1 /s from A to B and b = 1 /s back, everything in A at
  // t = 0: P_B(t) = P_eq + (P_B(t_k) - P_eq) e^{-(a + b)(t - t_k)}, P_eq = 1/2 of the total. The trigger at
  // 10 % fires first when P_B, from an empty compartment, reaches 10 % of the whole population; then, re-armed,
  // when either compartment's number has moved by 10 % of its own (B's, the smaller, moves first).
  const Grid g = grid(1e-4, 1e5, 20);
  std::vector<Network::Compartment> comps(2);
  const Network net(g, comps, {{0, 1.0}, {1.0, 0}});
  std::vector<double> N0(2 * g.size(), 0.0);
  const auto e = exponential_classes(g, 1, 1);
  std::copy(e.begin(), e.end(), N0.begin());
  const double total = moments(g, e).m0, eq = total / 2;
  Triggers tr;
  tr.population_change = 0.1;
  SolverOptions o;
  o.rtol = 1e-10;
  o.atol_scale = 1e-14;
  const auto s = integrate(net, N0, {0.0, 3.0}, o, tr);
  ASSERT_GE(s.trigger_times.size(), 5u);
  double tk = -std::log(1 - 0.1 * total / (total - eq)) / 2, pb = 0.1 * total, worst = std::fabs(s.trigger_times[0] - tk);
  for (std::size_t q = 1; q < 5; ++q) {
    const double pa = total - pb;
    // B up by 10 % of its own, or A down by 10 % of its own (the same number moves): whichever comes first.
    const double move = std::min(0.1 * pb, 0.1 * pa);
    const double dt = -std::log((eq - (pb + move)) / (eq - pb)) / 2;
    tk += dt;
    pb += move;
    worst = std::max(worst, std::fabs(s.trigger_times[q] - tk) / tk);
    EXPECT_NEAR(s.trigger_times[q], tk, 1e-6 * tk) << "trigger " << q;
    EXPECT_EQ(s.trigger_reasons[q], "compartment population");
  }
  std::printf("measured: %zu population triggers in 3 s, first at %.8f s (exact %.8f); worst relative time error %.2e\n",
              s.trigger_times.size(), s.trigger_times[0], -std::log(1 - 0.1 * total / (total - eq)) / 2, worst);
  EXPECT_NEAR(s.trigger_times[0], -std::log(0.8) / 2, 1e-6);
}

TEST(PbmCompartments, BadInputIsRejected) {
  const Grid g = grid(1e-3, 1e3, 10);
  std::vector<Network::Compartment> comps(2);
  EXPECT_THROW(Network(g, comps, {{0, -1.0}, {0.1, 0}}), std::invalid_argument);  // negative rate
  EXPECT_THROW(Network(g, comps, {{0, 1.0}}), std::invalid_argument);            // wrong shape
  const Network net(g, comps);
  std::vector<double> N0(2 * g.size(), 0.0);
  EXPECT_THROW(integrate(net, N0, {0.0, 1.0}, SolverOptions{}), CvodeError);  // empty
  N0[3] = -1;
  EXPECT_THROW(integrate(net, N0, {0.0, 1.0}, SolverOptions{}), CvodeError);  // negative
}

namespace {
/// Sums over the 2-D state: number, solid volume, liquid volume.
struct Totals2D {
  double number = 0, solid = 0, liquid = 0;
};
Totals2D totals(const Network2D& net, const std::vector<double>& N) {
  Totals2D t;
  for (std::size_t q = 0; q < N.size(); ++q) {
    t.number += N[q];
    t.solid += N[q] * net.solid_volume(q);
    t.liquid += N[q] * net.liquid_volume(q);
  }
  return t;
}
/// Exponential solid distribution (N0 = v0 = 1), all dry, in the first `compartments` compartments.
std::vector<double> dry_exponential(const Network2D& net, std::size_t compartments = 1) {
  std::vector<double> N(net.state_size(), 0.0);
  const auto e = exponential_classes(net.grid(), 1, 1);
  for (std::size_t c = 0; c < compartments; ++c)
    for (std::size_t i = 0; i < e.size(); ++i) N[(c * e.size() + i) * net.liquid_grid().size()] = e[i];
  return N;
}
}  // namespace

TEST(PbmLiquid, SprayedLiquidEqualsLiquidAddedToGranules) {
  // Spray into compartment 0 of two exchanging compartments, no aggregation: the liquid in the granules plus
  // what overflowed the liquid grid equals the liquid sprayed, to round-off, and granules move up in y.
  const Grid g = grid(1e-4, 1e4, 20);
  const LiquidGrid l = LiquidGrid::make(1e-3, 2.0, 12);
  std::vector<Network2D::Compartment> comps(2);
  comps[0].spray_rate = 0.05;
  const Network2D net(g, l, comps, {{0, 0.3}, {0.1, 0}});
  SolverOptions o;
  o.rtol = 1e-9;
  o.atol_scale = 1e-13;
  const auto s = integrate_model(net, dry_exponential(net), {0.0, 2.0, 10.0}, o, Triggers{});
  for (std::size_t t = 0; t < s.times.size(); ++t) {
    const Totals2D tot = totals(net, s.N[t]);
    const double sprayed = s.extras[t][3], overflow = s.extras[t][2];
    EXPECT_NEAR(sprayed, 0.05 * s.times[t], 1e-9 * (0.05 * s.times[t] + 1e-30));
    EXPECT_NEAR(tot.liquid + overflow, sprayed, 1e-9 * (sprayed + 1e-30)) << "t = " << s.times[t];
    EXPECT_NEAR(tot.number, moments(g, exponential_classes(g, 1, 1)).m0, 1e-9);  // spray moves, never creates
    if (t == 2) std::printf("measured: spray t=10: sprayed %.10f, in granules %.10f, overflow %.3e\n", sprayed, tot.liquid, overflow);
  }
}

TEST(PbmLiquid, SprayInWholeDropletsWetsThePoissonShareOfTheGranules) {
  // Droplets of volume v_d sprayed at Q onto N equal dry granules, no aggregation: each granule is hit at
  // lambda = Q / (N v_d), independently, so after time T the dry share is exp(-lambda T) and the share
  // holding exactly one droplet lambda T exp(-lambda T) (Poisson). With v_d a liquid pivot y_j, a first
  // droplet lands exactly on y_j and nothing else lands there (a second goes to 2 y_j and beyond), so both
  // shares are exact on the grid; the liquid held plus overflow is Q T. The continuous drift at the same
  // rate leaves next to no granule dry (printed for contrast).
  const Grid g = grid(1e-3, 1e3, 8);
  const LiquidGrid l = LiquidGrid::make(1e-6, 2.0, 24);
  const std::size_t j = 10, i0 = 3, m = l.size();
  const double vd = l.y[j], N = 1000, lambda = 0.8, T = 2.5, Q = lambda * N * vd;
  double dry_drift = 0;
  for (double droplet : {vd, 0.0}) {
    std::vector<Network2D::Compartment> comps(1);
    comps[0].spray_rate = Q;
    comps[0].spray_droplet = droplet;
    const Network2D net(g, l, comps);
    std::vector<double> N0(net.state_size(), 0.0);
    N0[i0 * m] = N;
    SolverOptions o;
    o.rtol = 1e-10;
    o.atol_scale = 1e-14;
    const auto s = integrate_model(net, N0, {0.0, T}, o, Triggers{});
    const Totals2D tot = totals(net, s.N.back());
    const double dry = s.N.back()[i0 * m] / N, one = s.N.back()[i0 * m + j] / N;
    EXPECT_NEAR(tot.liquid + s.extras.back()[2], Q * T, 1e-8 * Q * T);
    EXPECT_NEAR(tot.number, N, 1e-8 * N);
    if (droplet == 0) {
      dry_drift = dry;
      continue;
    }
    std::printf("measured: droplets: dry share %.10f (exact %.10f), one droplet %.10f (exact %.10f), liquid %.6e of Q T %.6e\n", dry,
                std::exp(-lambda * T), one, lambda * T * std::exp(-lambda * T), tot.liquid + s.extras.back()[2], Q * T);
    EXPECT_NEAR(dry, std::exp(-lambda * T), 1e-7);
    EXPECT_NEAR(one, lambda * T * std::exp(-lambda * T), 1e-7);
    // Every granule holds a multiple of the droplet (no cell between 0 and y_j is ever filled).
    for (std::size_t k = 1; k < j; ++k) EXPECT_EQ(s.N.back()[i0 * m + k], 0.0) << k;
  }
  std::printf("measured: the continuous drift at the same rate leaves a dry share of %.3e\n", dry_drift);
  EXPECT_LT(dry_drift, 1e-3);
  // The Jacobian block the preconditioner uses is the droplet term's exact one (linear at fixed total surface).
  std::vector<Network2D::Compartment> comps(1);
  comps[0].spray_rate = Q;
  comps[0].spray_droplet = vd;
  const Network2D net(g, l, comps);
  std::vector<double> x(net.state_size(), 0.0), f0(x.size()), f1(x.size()), ex(net.extra_size(), 0.3), er(net.extra_size());
  for (std::size_t k = 0; k < m; ++k) x[i0 * m + k] = 10.0 + double(k);
  std::vector<double> J(net.block_size() * net.block_size());
  net.jacobian_block(0, x.data(), J.data());
  net.model_rhs(x.data(), f0.data(), ex.data(), er.data());
  double worst = 0, scale = 0;
  for (std::size_t q = 0; q < x.size(); ++q) {
    double jx = 0;
    for (std::size_t r = 0; r < x.size(); ++r) jx += J[q * x.size() + r] * x[r];
    worst = std::max(worst, std::fabs(jx - f0[q]));  // linear at fixed W: J x = f(x)
    scale = std::max(scale, std::fabs(f0[q]));
  }
  EXPECT_LT(worst, 1e-12 * scale);
}

TEST(PbmLiquid, TwoDimensionalAggregationConservesAndMatchesTheSolidMarginal) {
  // Constant kernel on an (x, y) grid with spray: number follows the exact M0 (constant kernel is blind to
  // liquid), solid volume is conserved, and liquid in granules + lost + overflow = sprayed.
  const Grid g = grid(1e-4, 1e4, 24);
  const LiquidGrid l = LiquidGrid::make(1e-2, 2.0, 10);
  std::vector<Network2D::Compartment> comps(1);
  comps[0].kernel = Kernel{};
  comps[0].spray_rate = 0.02;
  const Network2D net(g, l, comps);
  const auto N0 = dry_exponential(net);
  SolverOptions o;
  o.rtol = 1e-9;
  o.atol_scale = 1e-13;
  const double T = 5;
  const auto t0 = std::chrono::steady_clock::now();
  const auto s = integrate_model(net, N0, {0.0, T}, o, Triggers{});
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Totals2D a = totals(net, N0), b = totals(net, s.N.back());
  const double M0 = 2 * a.number / (2 + a.number * T);
  const auto& ex = s.extras.back();
  std::printf("measured: 2-D %zux%zu: M0 %.3e rel. error, solid balance %.2e, liquid balance %.2e, %.3f s, %ld RHS (%.2e s each)\n", g.size(),
              l.size(), b.number / M0 - 1, (b.solid + ex[0]) / a.solid - 1, (b.liquid + ex[1] + ex[2]) / ex[3] - 1, secs, s.stats.rhs_evals,
              secs / double(s.stats.rhs_evals));
  EXPECT_NEAR(b.number / M0, 1, 1e-6);
  // Integrated balances: limited by CVODE's Newton iterations with a difference-quotient Jacobian (the
  // invariants are linear, but the approximate Jacobian does not keep them exactly), hence 1e-6.
  EXPECT_NEAR((b.solid + ex[0]) / a.solid, 1, 1e-6);
  EXPECT_NEAR((b.liquid + ex[1] + ex[2]) / ex[3], 1, 1e-6);
  // The right-hand side itself keeps both balances to round-off, for any state (here a wet one).
  std::vector<double> N = s.N.back(), d(N.size());
  std::vector<double> ex0(net.extra_size(), 0.3), e4(net.extra_size());
  net.model_rhs(N.data(), d.data(), ex0.data(), e4.data());
  double ds = 0, dl = 0, scale = 0;
  for (std::size_t q = 0; q < N.size(); ++q) {
    ds += d[q] * net.solid_volume(q);
    dl += d[q] * net.liquid_volume(q);
    scale += std::fabs(d[q] * net.solid_volume(q));
  }
  EXPECT_NEAR(ds + e4[0], 0.0, 1e-13 * scale);
  EXPECT_NEAR(dl + e4[1] + e4[2] - e4[3], 0.0, 1e-13 * (scale + e4[3]));
}

TEST(PbmLiquid, AggregationWeightedToTheWetClassesLeavesDryGranulesAlone) {
  // Weight 0 on the dry liquid class, 1 above (the coupling's "granules that carry liquid"), constant kernel
  // beta = 1: a dry population and a wet one (liquid class 3) of exponential solid sizes. The dry granules
  // never aggregate (their number stays, to round-off); the wet ones aggregate among themselves, so their
  // number follows the exact constant-kernel M0 = 2 N_w / (2 + N_w t) and their aggregates stay wet; solid and
  // liquid are conserved. Both methods; the weighted factorised form equals the weighted pairwise sum, and
  // the fixed pivot Jacobian block (exact for FP) equals a central difference of the right-hand side.
  const Grid g = grid(1e-4, 1e4, 24);
  const LiquidGrid l = LiquidGrid::make(1e-2, 2.0, 10);
  const std::size_t m = l.size(), wet_class = 3;
  std::vector<double> w(m, 1.0);
  w[0] = 0.0;
  for (AggregationMethod method : {AggregationMethod::CellAverage, AggregationMethod::FixedPivot}) {
    std::vector<Network2D::Compartment> comps(1);
    comps[0].kernel = Kernel{};
    Network2D net(g, l, comps, {}, {}, method);
    net.set_aggregation_weight(0, w);
    const auto e = exponential_classes(g, 1, 1);
    std::vector<double> N0(net.state_size(), 0.0);
    double dry0 = 0, wet0 = 0;
    for (std::size_t i = 0; i < g.size(); ++i) {
      N0[i * m] = 0.6 * e[i];
      N0[i * m + wet_class] = 0.4 * e[i];
      dry0 += 0.6 * e[i];
      wet0 += 0.4 * e[i];
    }
    SolverOptions o;
    o.rtol = 1e-9;
    o.atol_scale = 1e-13;
    const double T = 10;
    const auto s = integrate_model(net, N0, {0.0, T}, o, Triggers{});
    const std::vector<double>& N = s.N.back();
    double dry = 0, wet = 0;
    for (std::size_t i = 0; i < g.size(); ++i) {
      dry += N[i * m];
      for (std::size_t k = 1; k < m; ++k) wet += N[i * m + k];
    }
    const double exact = 2 * wet0 / (2 + wet0 * T);
    const Totals2D a = totals(net, N0), b = totals(net, N);
    const auto& ex = s.extras.back();
    std::printf("measured: weighted %s: dry number %.12f of %.12f, wet number %.3e rel. off the exact M0, solid %.2e, liquid %.2e\n",
                method == AggregationMethod::CellAverage ? "CA" : "FP", dry, dry0, wet / exact - 1, (b.solid + ex[0]) / a.solid - 1,
                (b.liquid + ex[1] + ex[2]) / a.liquid - 1);
    EXPECT_NEAR(dry, dry0, 1e-12 * dry0);
    EXPECT_NEAR(wet / exact, 1, 1e-6);
    EXPECT_LT(wet, 0.5 * wet0);  // the wet population did aggregate (no weight that switched it all off)
    EXPECT_NEAR((b.solid + ex[0]) / a.solid, 1, 1e-6);
    EXPECT_NEAR((b.liquid + ex[1] + ex[2]) / a.liquid, 1, 1e-6);
    // Weighted factorised right-hand side against the weighted pairwise sum, on a random state.
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<double> x(net.state_size());
    for (double& v : x) v = u(rng);
    std::vector<double> fast(x.size()), slow(x.size(), 0.0), ex0(net.extra_size(), 0.3), rates(net.extra_size());
    net.model_rhs(x.data(), fast.data(), ex0.data(), rates.data());
    Aggregation2D::Losses ref;
    net.aggregation_pairwise(0, x.data(), slow.data(), ref);
    double scale = 0, worst = 0;
    for (std::size_t q = 0; q < x.size(); ++q) {
      scale = std::max(scale, std::fabs(slow[q]));
      worst = std::max(worst, std::fabs(fast[q] - slow[q]));
      if (q % m == 0) {
        EXPECT_EQ(fast[q], 0.0) << q;  // dry cells: no births (aggregates carry liquid), no deaths
      }
    }
    EXPECT_LT(worst, 1e-12 * scale);
    if (method != AggregationMethod::FixedPivot) continue;
    const std::size_t P = x.size();
    std::vector<double> J(P * P), fp(P), fm(P);
    net.jacobian_block(0, x.data(), J.data());
    double jworst = 0, jscale = 0;
    for (std::size_t col = 0; col < P; col += 7) {
      const double hstep = 1e-6 * x[col];
      std::vector<double> xp = x, xm = x;
      xp[col] += hstep;
      xm[col] -= hstep;
      net.model_rhs(xp.data(), fp.data(), ex0.data(), rates.data());
      net.model_rhs(xm.data(), fm.data(), ex0.data(), rates.data());
      for (std::size_t row = 0; row < P; ++row) {
        const double fd = (fp[row] - fm[row]) / (2 * hstep);
        jworst = std::max(jworst, std::fabs(J[row * P + col] - fd));
        jscale = std::max(jscale, std::fabs(fd));
      }
    }
    EXPECT_LT(jworst, 1e-6 * jscale);
  }
  // Refused: a weight of the wrong length or outside [0, 1].
  std::vector<Network2D::Compartment> comps(1);
  Network2D net(g, l, comps);
  EXPECT_THROW(net.set_aggregation_weight(0, std::vector<double>(m - 1, 1.0)), std::invalid_argument);
  EXPECT_THROW(net.set_aggregation_weight(0, std::vector<double>(m, 1.5)), std::invalid_argument);
}

TEST(PbmLiquid, AggregationScaledByTheClassesLiquidCarryingSharesIsThatKernelOnEveryGranule) {
  // set_aggregation_share: beta_ij g_i g_j with g the classes' shares of granules above the dry liquid
  // class, acting on every granule. Against an independent network whose tabulated kernel is that product,
  // computed here from the state: the same right-hand side (1e-13). An all-dry bed does not aggregate; an
  // all-wet one aggregates with beta itself.
  const Grid g = grid(1e-4, 1e4, 10);
  const LiquidGrid l = LiquidGrid::make(1e-2, 2.0, 6);
  const std::size_t n = g.size(), m = l.size();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  Kernel k;
  k.kind = KernelKind::Tabulated;
  k.n = n;
  k.table.assign(n * n, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j <= i; ++j) k.table[i * n + j] = k.table[j * n + i] = u(rng);
  for (AggregationMethod method : {AggregationMethod::CellAverage, AggregationMethod::FixedPivot}) {
    std::vector<Network2D::Compartment> comps(1);
    comps[0].kernel = k;
    Network2D shared(g, l, comps, {}, {}, method), plain(g, l, comps, {}, {}, method);
    shared.set_aggregation_share(0, true);
    std::vector<double> x(shared.state_size());
    for (double& v : x) v = u(rng) < 0.2 ? 0.0 : u(rng);
    for (std::size_t k0 = 0; k0 < m; ++k0) x[4 * m + k0] = 0;  // an empty class: share 0
    std::vector<double> share(n, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      double all = 0, wet = 0;
      for (std::size_t q = 0; q < m; ++q) (q ? wet : all) += x[i * m + q];
      all += wet;
      share[i] = all > 0 ? wet / all : 0.0;
    }
    Kernel kk = k;
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < n; ++j) kk.table[i * n + j] = k.table[i * n + j] * share[i] * share[j];
    std::vector<Network2D::Compartment> comps2(1);
    comps2[0].kernel = kk;
    const Network2D reference(g, l, comps2, {}, {}, method);
    std::vector<double> a(x.size()), b(x.size()), ex(shared.extra_size(), 0.3), ra(shared.extra_size()), rb(shared.extra_size());
    shared.model_rhs(x.data(), a.data(), ex.data(), ra.data());
    reference.model_rhs(x.data(), b.data(), ex.data(), rb.data());
    double worst = 0, scale = 0;
    for (std::size_t q = 0; q < x.size(); ++q) {
      worst = std::max(worst, std::fabs(a[q] - b[q]));
      scale = std::max(scale, std::fabs(b[q]));
    }
    EXPECT_GT(scale, 0);
    EXPECT_LT(worst, 1e-13 * scale);
    // All dry: nothing aggregates. All wet (nothing in class 0): the plain kernel.
    std::vector<double> dry(x.size(), 0.0), wet = x;
    for (std::size_t i = 0; i < n; ++i) {
      dry[i * m] = 1.0 + double(i);
      wet[i * m] = 0.0;
    }
    shared.model_rhs(dry.data(), a.data(), ex.data(), ra.data());
    for (double v : a) EXPECT_EQ(v, 0.0);
    shared.model_rhs(wet.data(), a.data(), ex.data(), ra.data());
    plain.model_rhs(wet.data(), b.data(), ex.data(), rb.data());
    for (std::size_t q = 0; q < x.size(); ++q) EXPECT_NEAR(a[q], b[q], 1e-13 * scale);
  }
}

TEST(PbmLiquid, ConsolidationDecaysPorosityAndExchangeMixesIt) {
  // Two compartments with equal solid volume and symmetric exchange k: the mean porosity decays as
  // eps_min + (eps0 - eps_min) e^{-rate t} in each consolidating compartment, and the difference between the
  // compartments (same rate) decays at rate + 2 k (exact for equal volumes).
  const Grid g = grid(1e-3, 1e3, 12);
  const LiquidGrid l = LiquidGrid::make(1e-2, 2.0, 4);
  std::vector<Network2D::Compartment> comps(2);
  comps[0].porosity = 0.5;
  comps[1].porosity = 0.3;
  for (auto& c : comps) {
    c.porosity_min = 0.1;
    c.consolidation_rate = 0.2;
  }
  const double k = 0.4, T = 3;
  const Network2D net(g, l, comps, {{0, k}, {k, 0}});
  const auto N0 = dry_exponential(net, 2);
  SolverOptions o;
  o.rtol = 1e-10;
  o.atol_scale = 1e-14;
  const auto s = integrate_model(net, N0, {0.0, T}, o, Triggers{});
  const double ea = s.extras.back()[4], eb = s.extras.back()[5];
  const double mean = 0.1 + (0.4 - 0.1) * std::exp(-0.2 * T), diff = 0.2 * std::exp(-(0.2 + 2 * k) * T);
  std::printf("measured: porosity after %.0f s: %.8f / %.8f (exact %.8f / %.8f)\n", T, ea, eb, mean + diff / 2, mean - diff / 2);
  EXPECT_NEAR(0.5 * (ea + eb), mean, 1e-7);
  EXPECT_NEAR(ea - eb, diff, 1e-7);
}

TEST(PbmLiquid, LiquidContentTriggerFires) {
  // Constant spray Q onto N granules, no aggregation: liquid L(t) = Q t; from dry the first trigger fires when
  // L reaches 5 % of the solid volume, then each time L grows by 5 % of itself.
  const Grid g = grid(1e-3, 1e3, 10);
  const LiquidGrid l = LiquidGrid::make(1e-3, 1.5, 40);
  std::vector<Network2D::Compartment> comps(1);
  comps[0].spray_rate = 0.01;
  const Network2D net(g, l, comps);
  const auto N0 = dry_exponential(net);
  const double V = totals(net, N0).solid;
  Triggers tr;
  tr.liquid_content_change = 0.05;
  SolverOptions o;
  o.rtol = 1e-10;
  o.atol_scale = 1e-14;
  const auto s = integrate_model(net, N0, {0.0, 12.0}, o, tr);
  ASSERT_GE(s.trigger_times.size(), 3u);
  const double t1 = 0.05 * V / 0.01;
  EXPECT_NEAR(s.trigger_times[0], t1, 1e-6 * t1);
  EXPECT_NEAR(s.trigger_times[1], 1.05 * t1, 1e-6 * t1);
  EXPECT_NEAR(s.trigger_times[2], 1.05 * 1.05 * t1, 1e-6 * t1);
  {
    // Per compartment: two equal beds, no exchange, the spray into the first only. The trigger follows the
    // first's liquid against its own solid (5 % of V at t1), not the bed's (5 % of 2 V, at 2 t1).
    std::vector<Network2D::Compartment> two(2);
    two[0].spray_rate = 0.01;
    const Network2D net2(g, l, two);
    const auto s2 = integrate_model(net2, dry_exponential(net2, 2), {0.0, 12.0}, o, tr);
    ASSERT_GE(s2.trigger_times.size(), 2u);
    EXPECT_NEAR(s2.trigger_times[0], t1, 1e-6 * t1);
    EXPECT_NEAR(s2.trigger_times[1], 1.05 * t1, 1e-6 * t1);
    std::printf("measured: liquid trigger per compartment at %.8f s and %.8f s (exact %.8f, %.8f)\n", s2.trigger_times[0], s2.trigger_times[1],
                t1, 1.05 * t1);
  }
}

TEST(PbmSolver, BlockPreconditionerAgreesWithDenseAndCutsIterations) {
  // Two wet compartments, 24 x 10 classes (482 unknowns): dense Newton, SPGMR without and with the
  // compartment-block preconditioner. Same answer; the preconditioner cuts linear iterations and time.
  const Grid g = grid(1e-4, 1e4, 24);
  const LiquidGrid l = LiquidGrid::make(1e-2, 2.0, 10);
  std::vector<Network2D::Compartment> comps(2);
  comps[0].kernel = Kernel{};
  comps[0].spray_rate = 0.05;
  comps[1].kernel = Kernel{};
  comps[1].kernel->beta0 = 0.2;
  const Network2D net(g, l, comps, {{0, 0.5}, {0.2, 0}});
  const auto N0 = dry_exponential(net, 2);
  struct Run {
    Solution s;
    double secs;
  };
  auto run = [&](LinearSolver ls, bool prec) {
    SolverOptions o;
    o.rtol = 1e-7;
    o.atol_scale = 1e-11;
    o.linear = ls;
    o.preconditioner = prec;
    const auto t0 = std::chrono::steady_clock::now();
    Run r{integrate_model(net, N0, {0.0, 5.0}, o, Triggers{}), 0};
    r.secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  };
  const Run dense = run(LinearSolver::Dense, false), plain = run(LinearSolver::Spgmr, false), prec = run(LinearSolver::Spgmr, true);
  for (const Run* r : {&dense, &plain, &prec})
    std::printf("measured: %s: %.3f s, %ld steps, %ld RHS, %ld linear iterations\n",
                r == &dense ? "dense" : (r == &plain ? "SPGMR" : "SPGMR + block precond."), r->secs, r->s.stats.steps,
                r->s.stats.rhs_evals, r->s.stats.lin_iters);
  double worst = 0, total = 0;
  for (std::size_t q = 0; q < N0.size(); ++q) {
    worst = std::max({worst, std::fabs(prec.s.N.back()[q] - dense.s.N.back()[q]), std::fabs(plain.s.N.back()[q] - dense.s.N.back()[q])});
    total += dense.s.N.back()[q];
  }
  EXPECT_LT(worst, 1e-5 * total);
  EXPECT_LT(prec.s.stats.lin_iters, plain.s.stats.lin_iters);
}

TEST(PbmKernels, TableFilesCsvAndHdf5AreReadAndChecked) {
  const std::string dir = granulate::test::temp_dir();
  const std::size_t n = 4;
  {
    std::ofstream f(dir + "/k.csv");
    f << "# granulate kernel v1\n";
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < n; ++j) f << double(i + j) << (j + 1 < n ? "," : "\n");
  }
  const auto t = read_kernel_table(dir + "/k.csv", n);
  EXPECT_DOUBLE_EQ(t[1 * n + 2], 3.0);
  {
    H5::H5File f(dir + "/k.h5", H5F_ACC_TRUNC);
    hsize_t dims[2] = {n, n};
    H5::DataSet ds = f.createDataSet("/collision_frequency", H5::PredType::NATIVE_DOUBLE, H5::DataSpace(2, dims));
    ds.write(t.data(), H5::PredType::NATIVE_DOUBLE);
  }
  EXPECT_EQ(read_kernel_table(dir + "/k.h5", n), t);
  EXPECT_THROW(read_kernel_table(dir + "/k.h5", n + 1), std::runtime_error);  // wrong size
  {
    std::ofstream f(dir + "/bad.csv");
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < n; ++j) f << (i == 0 && j == 1 ? 5.0 : 1.0) << (j + 1 < n ? "," : "\n");
  }
  try {
    read_kernel_table(dir + "/bad.csv", n);
    FAIL() << "accepted a non-symmetric matrix";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("not symmetric"), std::string::npos) << e.what();
  }
}

TEST(PbmLiquid, BreakageOnTheSolidLiquidGridMatches1DAndKeepsTheLiquid) {
  // Linear selection, uniform binary fragments, wet start (all granules in liquid class 5): the solid
  // marginal equals the 1-D solution on the same solid grid, and the liquid is conserved (fragments carry
  // liquid in proportion to their solid volume).
  const Grid g = grid(1e-6, 1e2, 30);
  const LiquidGrid l = LiquidGrid::make(1e-3, 2.0, 8);
  std::vector<Network2D::Compartment> comps(1);
  comps[0].breakage = Breakage(g, 1.0, 1.0, Daughter::Uniform);
  const Network2D net(g, l, comps);
  const Network one(g, std::nullopt, Breakage(g, 1.0, 1.0, Daughter::Uniform));
  const auto e = exponential_classes(g, 1, 1);
  std::vector<double> N0(net.state_size(), 0.0);
  for (std::size_t i = 0; i < g.size(); ++i) N0[i * l.size() + 5] = e[i];
  SolverOptions o;
  o.rtol = 1e-10;
  o.atol_scale = 1e-14;
  const auto s2 = integrate_model(net, N0, {0.0, 3.0}, o, Triggers{});
  const auto s1 = integrate(one, e, {0.0, 3.0}, o);
  std::vector<double> marg(g.size(), 0.0);
  for (std::size_t q = 0; q < N0.size(); ++q) marg[q / l.size()] += s2.N.back()[q];
  const Moments a = moments(g, marg), b = moments(g, s1.N.back());
  EXPECT_NEAR(a.m0 / b.m0, 1, 1e-7);
  EXPECT_NEAR(a.m2 / b.m2, 1, 1e-7);
  double L0 = 0, L1 = 0;
  for (std::size_t q = 0; q < N0.size(); ++q) {
    L0 += N0[q] * net.liquid_volume(q);
    L1 += s2.N.back()[q] * net.liquid_volume(q);
  }
  const auto& ex = s2.extras.back();
  std::printf("measured: 2-D breakage: M0 %.6f (1-D %.6f), liquid balance %.2e\n", a.m0, b.m0, (L1 + ex[1] + ex[2]) / L0 - 1);
  EXPECT_NEAR((L1 + ex[1] + ex[2]) / L0, 1, 1e-7);
}

TEST(PbmTriggers, KernelUpdateAtATriggerRestartsCleanly) {
  // Constant kernel beta1 until the mean volume has grown 20 %, then the hook switches to beta2 (as the
  // coupling will after a new DEM window). Exact: M0 = 2 M0(0) / (2 + beta1 M0(0) t) up to the trigger t1,
  // then M0 = 2 M0(t1) / (2 + beta2 M0(t1) (t - t1)).
  const double beta1 = 1.0, beta2 = 0.25, T = 4;
  const Grid g = grid(1e-4, 1e4, 40);
  Kernel k;
  k.beta0 = beta1;
  Network net(g, Aggregation(g, k, AggregationMethod::CellAverage), std::nullopt);
  const auto e = exponential_classes(g, 1, 1);
  Triggers tr;
  tr.mean_size_change = 0.2;
  SolverOptions o;
  o.rtol = 1e-10;
  o.atol_scale = 1e-14;
  int switches = 0;
  const auto s = integrate_model(net, e, {0.0, T}, o, tr, [&](double, const std::vector<double>&, const std::string&) -> std::optional<KernelUpdate> {
    if (switches++ != 0) return std::nullopt;
    Kernel k2;
    k2.beta0 = beta2;
    KernelUpdate u;
    u.kernels.push_back({0, k2});
    return u;
  });
  ASSERT_GE(s.trigger_times.size(), 1u);
  const double M00 = moments(g, e).m0, t1 = s.trigger_times[0];
  const double M0t1 = 2 * M00 / (2 + beta1 * M00 * t1);
  EXPECT_NEAR(t1, 0.2 / (beta1 * M00 / 2), 1e-6 * t1);  // mean grows as 1 + beta1 M0(0) t / 2
  const double exact = 2 * M0t1 / (2 + beta2 * M0t1 * (T - t1));
  const double got = moments(g, s.N.back()).m0;
  std::printf("measured: kernel switched at t = %.6f s: M0(T) %.8f (exact %.8f)\n", t1, got, exact);
  EXPECT_NEAR(got / exact, 1, 1e-6);
}
