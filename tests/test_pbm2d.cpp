// The solid x liquid population balance: the factorised aggregation against the sum over all pairs of
// cells, and the cell average and fixed pivot techniques against the exact moment equations.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "granulate/pbm/analytic.hpp"
#include "granulate/pbm/integrate.hpp"
#include "granulate/pbm/liquid.hpp"

using namespace granulate::pbm;

namespace {
const char* name(AggregationMethod m) { return m == AggregationMethod::CellAverage ? "CA" : "FP"; }

Network2D one_compartment(const Grid& g, const LiquidGrid& l, const Kernel& k, AggregationMethod m) {
  std::vector<Network2D::Compartment> comps(1);
  comps[0].kernel = k;
  return Network2D(g, l, comps, {}, {}, m);
}

/// The analytic 2-D case at rtol 1e-7 (the errors below are the discretisation's: they agree to 3 digits
/// with rtol 1e-4 in bench/pbm.sh), timed.
struct MomentErrors : analytic::Moments2DRun {
  double secs;
};
MomentErrors moment_errors(std::size_t n, double liquid_ratio, std::size_t m, AggregationMethod method, double T) {
  const auto t0 = std::chrono::steady_clock::now();
  const analytic::Moments2DRun r = analytic::constant_kernel_2d(method, n, liquid_ratio, m, T, 1e-7);
  return {r, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()};
}
}  // namespace

TEST(Pbm2D, FactorisedAggregationEqualsThePairwiseSum) {
  // Random states (a quarter of the cells empty) on liquid grids whose ratio puts the partners of a class
  // into one, two or three target runs, three kernels, both methods: the O(n_x^2 n_y) right-hand side
  // equals the O((n_x n_y)^2) sum over all pairs of cells to round-off (1e-12 of the largest rate).
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  const Grid g = Grid::spanning(1e-3, 1e3, 14);
  int cases = 0;
  for (AggregationMethod method : {AggregationMethod::CellAverage, AggregationMethod::FixedPivot})
    for (double ratio : {1.3, 2.0, 3.5})
      for (KernelKind kind : {KernelKind::Constant, KernelKind::Sum, KernelKind::Product}) {
        Kernel k;
        k.kind = kind;
        const LiquidGrid l = LiquidGrid::make(1e-2, ratio, 9);
        const Network2D net = one_compartment(g, l, k, method);
        std::vector<double> N(net.state_size());
        for (double& v : N) v = u(rng) < 0.25 ? 0.0 : u(rng);
        std::vector<double> fast(N.size()), slow(N.size(), 0.0), ex(net.extra_size(), 0.3), rates(net.extra_size());
        net.model_rhs(N.data(), fast.data(), ex.data(), rates.data());
        Aggregation2D::Losses ref;
        net.aggregation_pairwise(0, N.data(), slow.data(), ref);
        double scale = 0, worst = 0;
        for (std::size_t q = 0; q < N.size(); ++q) {
          scale = std::max(scale, std::fabs(slow[q]));
          worst = std::max(worst, std::fabs(fast[q] - slow[q]));
        }
        EXPECT_LT(worst, 1e-12 * scale) << name(method) << " ratio " << ratio << " kernel " << int(kind);
        EXPECT_NEAR(rates[0], ref.solid, 1e-12 * ref.solid);
        EXPECT_NEAR(rates[1], ref.liquid, 1e-12 * ref.liquid);
        EXPECT_NEAR(rates[2], ref.overflow, 1e-12 * (ref.overflow + 1e-300));
        ++cases;
      }
  EXPECT_EQ(cases, 18);
  // Cost per right-hand side, factorised against pairwise (printed, not asserted: timings are not tests).
  for (auto [n, m] : {std::pair<std::size_t, std::size_t>{24, 10}, {48, 20}}) {
    const Network2D net = one_compartment(Grid::spanning(1e-4, 1e4, n), LiquidGrid::make(1e-3, 2.0, m), Kernel{}, AggregationMethod::CellAverage);
    std::vector<double> N(net.state_size()), d(N.size());
    for (double& v : N) v = u(rng);
    auto time = [&](bool pairwise) {
      const int reps = 20;
      const auto t0 = std::chrono::steady_clock::now();
      for (int r = 0; r < reps; ++r) {
        Aggregation2D::Losses loss;
        std::fill(d.begin(), d.end(), 0.0);
        if (pairwise) net.aggregation_pairwise(0, N.data(), d.data(), loss);
        else {
          std::vector<double> ex(net.extra_size(), 0.3), rates(net.extra_size());
          net.model_rhs(N.data(), d.data(), ex.data(), rates.data());
        }
      }
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
    };
    const double fast = time(false), slow = time(true);
    std::printf("measured: 2-D aggregation RHS %zux%zu: factorised %.2e s, pairwise %.2e s (%.1fx)\n", n, m, fast, slow, slow / fast);
  }
}

TEST(Pbm2D, SecondMomentsFollowTheExactEquations) {
  // Constant kernel, wet exponential start, to tau = beta N0 t = 10 (the mean volume grows 6-fold). Number,
  // solid and liquid volume are conserved by both methods; the second moments, which a sectional method
  // does not keep, are far closer with the cell average technique, as in 1-D. The fixed pivot's tensor
  // split keeps the mixed moment M11 exactly (its four shares are a product of 1-D shares).
  const double T = 10;
  const MomentErrors ca = moment_errors(30, 2.0, 22, AggregationMethod::CellAverage, T);
  const MomentErrors fp = moment_errors(30, 2.0, 22, AggregationMethod::FixedPivot, T);
  for (const MomentErrors* e : {&ca, &fp}) {
    std::printf("measured: 2-D %s 30x22 tau=10: M00 %.1e, M10 %.1e, M01 %.1e, M20 %.2e, M11 %.2e, M02 %.2e (%.2f s, %ld steps, %ld RHS)\n",
                e == &ca ? "CA" : "FP", e->m00, e->m10, e->m01, e->m20, e->m11, e->m02, e->secs, e->stats.steps, e->stats.rhs_evals);
    EXPECT_LT(std::fabs(e->m00), 1e-6);  // the RHS keeps dM00/dt exact: what remains is CVODE's error, ~ rtol
    EXPECT_LT(std::fabs(e->m10), 1e-9);  // linear invariants of the RHS, kept by BDF up to round-off
    EXPECT_LT(std::fabs(e->m01), 1e-9);
  }
  // Tolerances: the 1-D cell average technique on a grid of ratio ~1.85 gives M2 errors of a few per cent
  // at tau = 100 (Scott test); at tau = 10 in 2-D they stay below 5 %. The fixed pivot overpredicts them.
  for (double e : {ca.m20, ca.m11, ca.m02}) EXPECT_LT(std::fabs(e), 0.05);
  EXPECT_LT(std::fabs(ca.m20), std::fabs(fp.m20));
  EXPECT_LT(std::fabs(ca.m02), std::fabs(fp.m02));
  EXPECT_LT(std::fabs(fp.m11), 1e-9);
}

TEST(Pbm2D, GridRefinementOrderOfTheCellAverageTechnique) {
  // Both coordinates refined together (solid and liquid ratio square-rooted, classes doubled): the second
  // moment errors fall at second order or close to it; the observed orders are printed.
  const double T = 10;
  struct Level {
    std::size_t n, m;
    double ratio;
  };
  const Level levels[] = {{15, 12, 4.0}, {30, 23, 2.0}, {60, 45, std::sqrt(2.0)}};
  double prev20 = 0, prev11 = 0;
  for (int k = 0; k < 3; ++k) {
    const MomentErrors e = moment_errors(levels[k].n, levels[k].ratio, levels[k].m, AggregationMethod::CellAverage, T);
    const double e20 = std::fabs(e.m20), e11 = std::fabs(e.m11);
    if (k == 0) {
      std::printf("measured: 2-D CA %zux%zu: M20 %.2e, M11 %.2e (%.2f s)\n", levels[k].n, levels[k].m, e20, e11, e.secs);
    } else {
      const double o20 = std::log2(prev20 / e20), o11 = std::log2(prev11 / e11);
      std::printf("measured: 2-D CA %zux%zu: M20 %.2e, M11 %.2e (orders %.2f, %.2f; %.2f s)\n", levels[k].n, levels[k].m, e20, e11, o20, o11, e.secs);
      EXPECT_GT(o20, 1.5);
      EXPECT_GT(o11, 1.5);
    }
    prev20 = e20;
    prev11 = e11;
  }
}
