// Coupling, part 2: what a population balance takes from a DEM window (pbm_kernels.hpp): the coalescence
// efficiency over measured impact speeds against hand values, and the assembled kernels, exchange and
// spray split of a window built by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <cstdio>

#include <H5Cpp.h>

#include <filesystem>

#include "cli_helpers.hpp"
#include "granulate/coupling/arrival.hpp"
#include "granulate/coupling/driver.hpp"
#include "granulate/coupling/pbm_kernels.hpp"
#include "granulate/coupling/resample.hpp"
#include "granulate/coupling/dem_source.hpp"
#include "granulate/dem/config.hpp"
#include "granulate/dem/setup.hpp"
#include "granulate/dem/binder_solution.hpp"
#include "granulate/dem/wet_terms.hpp"
#include "granulate/pbm/analytic.hpp"

using namespace granulate::coupling;
using granulate::dem::Kind;
using granulate::dem::SceneConfig;
using granulate::dem::SetupReport;
using granulate::dem::System;
using granulate::dem::WetBalance;
using granulate::dem::build_system;
using granulate::dem::load_scene;

TEST(DemKernels, CriticalSpeedAndTheFractionOfSlowImpactsMatchHandValues) {
  CoalescenceParams p;  // MCC 1557 kg/m^3, e = 0.575, h_a = 10 um
  // Two 2 mm granules (harmonic-mean radius 2 mm), mu = 0.05 Pa s, layer 100 um: St* = (1 + 1/0.575) ln 10
  // = 6.30708, u* = St* 9 mu / (8 rho r~) = 0.113928 m/s.
  const double st = (1 + 1 / 0.575) * std::log(10.0), u = st * 9 * 0.05 / (8 * 1557 * 2e-3);
  EXPECT_NEAR(critical_speed(p, 2e-3, 2e-3, 0.05, 1e-4), u, 1e-15);
  EXPECT_NEAR(u, 0.113928, 1e-6);
  // Unequal radii use 2 r_i r_j / (r_i + r_j): 1 and 3 mm give r~ = 1.5 mm.
  EXPECT_NEAR(critical_speed(p, 1e-3, 3e-3, 0.05, 1e-4), u * 2.0 / 1.5, 1e-14);
  // No coalescence on a layer thinner than the asperities, or without liquid.
  EXPECT_EQ(critical_speed(p, 2e-3, 2e-3, 0.05, 1e-5), 0.0);
  EXPECT_EQ(critical_speed(p, 2e-3, 2e-3, 0.0, 1e-4), 0.0);
  // Histogram on [0, 4] m/s in 4 bins: a cut at 1.5 m/s takes the first bin and half the second.
  const double h[4] = {10, 10, 10, 10};
  EXPECT_NEAR(fraction_below(h, 4, 4.0, 1.5), 15.0 / 40.0, 1e-15);
  EXPECT_EQ(fraction_below(h, 4, 4.0, 0.0), 0.0);
  EXPECT_EQ(fraction_below(h, 4, 4.0, 10.0), 1.0);
  const double empty[4] = {0, 0, 0, 0};
  EXPECT_EQ(fraction_below(empty, 4, 4.0, 1.0), 0.0);
  std::printf("measured: u* = %.6f m/s for two 2 mm granules, mu = 0.05 Pa s, h = 100 um\n", u);
}

TEST(DemKernels, AWindowGivesWetBetaTimesEfficiencyExchangeAndSpraySplit) {
  // Two classes (pivots: 1 and 2 mm spheres), two compartments, 4 speed bins on [0, 2] m/s. Compartment 0:
  // class-0 pairs hit slowly (all in bin 0), class-1 pairs fast (last bin), mixed pairs half and half.
  const std::size_t n = 2, nn = 4, bins = 4;
  const double r0 = 1e-3, r1 = 2e-3;
  const std::vector<double> pivots{4.0 / 3.0 * M_PI * r0 * r0 * r0, 4.0 / 3.0 * M_PI * r1 * r1 * r1};
  WindowStats w;
  w.start = 1.0;
  w.end = 1.5;
  w.classes = n;
  w.compartments = 2;
  w.comp.resize(2);
  for (auto& c : w.comp) {
    c.volume = 2e-5;
    c.NN_mean = {90, 50, 50, 20};
    c.wet_collisions = {30, 12, 12, 8};
    c.C_wet = {60, 24, 24, 16};
    c.speed_hist.assign(nn * bins, 0.0);
    c.viscosity_mean = {0.05, 0.05};
    // 100 um layers on the wet granules: liquid = h 4 pi r^2 rho_l; half the granules dry, so the mean over
    // all of them is half that, which must not thin the layer of the pairs that collide wet.
    c.liquid_external_wet = {1e-4 * 4 * M_PI * r0 * r0 * 1000, 1e-4 * 4 * M_PI * r1 * r1 * 1000};
    c.liquid_external = {0.5 * c.liquid_external_wet[0], 0.5 * c.liquid_external_wet[1]};
  }
  auto& h = w.comp[0].speed_hist;
  h[0 * bins + 0] = 30;                         // (0, 0): all below 0.5 m/s
  h[3 * bins + 3] = 8;                          // (1, 1): all above 1.5 m/s
  h[1 * bins + 0] = h[2 * bins + 0] = 6;        // (0, 1): half in bin 0
  h[1 * bins + 3] = h[2 * bins + 3] = 6;        //         half in the last
  w.comp[1].liquid_external = w.comp[1].liquid_external_wet = {0, 0};  // compartment 1 dry surfaces: no coalescence
  w.exchange = {0, 2.5, 0.7, 0};
  w.spray_split = {0.8, 0.2};
  CoalescenceParams p;
  p.asperity = 1e-5;
  const PbmKernels k = pbm_kernels(w, pivots, p, 2.0);
  // The critical speeds (mu 0.05, h 100 um): 0.23 m/s (0, 0), 0.15 (0, 1), 0.11 (1, 1): in bin 0, a
  // fraction u*/0.5 of it.
  const double u00 = critical_speed(p, r0, r0, 0.05, 1e-4), u01 = critical_speed(p, r0, r1, 0.05, 1e-4);
  EXPECT_NEAR(k.psi[0][0], u00 / 0.5, 1e-12);
  EXPECT_NEAR(k.psi[0][1], 0.5 * u01 / 0.5, 1e-12);
  EXPECT_EQ(k.psi[0][3], 0.0);
  // beta_wet = C_wet V / NN, doubled on the diagonal; beta = beta_wet psi.
  EXPECT_NEAR(k.beta_wet[0][0], 2 * 60.0 * 2e-5 / 90, 1e-18);
  EXPECT_NEAR(k.beta_wet[0][1], 24.0 * 2e-5 / 50, 1e-18);
  EXPECT_NEAR(k.beta[0][0], k.beta_wet[0][0] * k.psi[0][0], 1e-20);
  EXPECT_EQ(k.beta[0][1], k.beta[0][2]);  // symmetric
  for (double b : k.beta[1]) EXPECT_EQ(b, 0.0);  // no liquid layer
  // The kernel's relative error: 1 / sqrt(coalescing impacts = wet collisions x psi) (no batch errors here:
  // Poisson); 0 where nothing coalesced. Overdispersion: the batch-means error over the Poisson one.
  EXPECT_NEAR(k.beta_rel_err[0][0], 1 / std::sqrt(30 * k.psi[0][0]), 1e-12);
  EXPECT_NEAR(k.beta_rel_err[0][1], 1 / std::sqrt(12 * k.psi[0][1]), 1e-12);
  EXPECT_EQ(k.beta_rel_err[0][3], 0.0);
  EXPECT_EQ(k.beta_rel_err[1][0], 0.0);
  {
    // A window without the per-wet-granule mean (older, synthetic) takes the mean over all granules: here
    // a 50 um layer, so a lower critical speed, a smaller psi.
    WindowStats w2 = w;
    for (auto& c : w2.comp) c.liquid_external_wet.clear();
    const PbmKernels k2 = pbm_kernels(w2, pivots, p, 2.0);
    EXPECT_NEAR(k2.psi[0][0], critical_speed(p, r0, r0, 0.05, 5e-5) / 0.5, 1e-12);
    EXPECT_LT(k2.psi[0][0], k.psi[0][0]);
  }
  {
    // Per pair of the granules that carry liquid (coalescing_pairs: liquid): C_wet V / <N^L N^L>, psi the
    // same; a window without NNL_mean (synthetic) keeps the pairs of all granules.
    WindowStats w3 = w;
    for (auto& c : w3.comp) c.NNL_mean = {30, 20, 20, 6};
    const PbmKernels k3 = pbm_kernels(w3, pivots, p, 2.0, true);
    EXPECT_NEAR(k3.beta_wet[0][0], 2 * 60.0 * 2e-5 / 30, 1e-18);
    EXPECT_NEAR(k3.beta_wet[0][1], 24.0 * 2e-5 / 20, 1e-18);
    EXPECT_EQ(k3.psi[0], k.psi[0]);
    EXPECT_NEAR(k3.beta[0][0], k3.beta_wet[0][0] * k3.psi[0][0], 1e-20);
    EXPECT_EQ(pbm_kernels(w, pivots, p, 2.0, true).beta_wet[0], k.beta_wet[0]);
    // Counted with the PBM's liquid-carrying shares g (carrier_share_of its state): C_wet V / (g_i g_j
    // <N_i N_j>), so that beta g_i g_j N_i N_j is the measured rate; a class the PBM holds no carrier of
    // takes the window's NL / N.
    EXPECT_EQ(carrier_share_of({1, 2, 1, 0, 0, 0, 0, 0, 3, 5, 0, 0}, 2, 2, 3), (std::vector<double>{0.75, 0.0, 1.0, 0.0}));
    for (auto& c : w3.comp) {
      c.N_mean = {10, 5};
      c.NL_mean = {4, 2};
    }
    const std::vector<double> g{0.5, 0.0, 0.25, 1.0};  // compartment 0: class 1 without carriers in the PBM
    const PbmKernels k4 = pbm_kernels(w3, pivots, p, 2.0, true, &g);
    EXPECT_EQ(k4.carrier_share, (std::vector<double>{0.5, 0.4, 0.25, 1.0}));
    EXPECT_NEAR(k4.beta_wet[0][0], 2 * 60.0 * 2e-5 / (0.5 * 0.5 * 90), 1e-18);
    EXPECT_NEAR(k4.beta_wet[0][1], 24.0 * 2e-5 / (0.5 * 0.4 * 50), 1e-18);
    EXPECT_NEAR(k4.beta_wet[1][3], 2 * 16.0 * 2e-5 / (1.0 * 1.0 * 20), 1e-18);
    EXPECT_NEAR(k4.beta_wet[1][1], 24.0 * 2e-5 / (0.25 * 1.0 * 50), 1e-18);
    EXPECT_EQ(k4.psi[0], k.psi[0]);
    EXPECT_TRUE(pbm_kernels(w3, pivots, p, 2.0, false, &g).carrier_share.empty());  // per pair of all granules: no shares
    EXPECT_EQ(pbm_kernels(w3, pivots, p, 2.0, false, &g).beta_wet[0], k.beta_wet[0]);
  }
  EXPECT_NEAR(counting_error(100, 0.3, 0.1), 0.3, 1e-15);  // batch means 3x Poisson: 3 / sqrt(100)
  EXPECT_NEAR(counting_error(100, 0.05, 0.1), 0.1, 1e-15);  // below Poisson: Poisson stands
  EXPECT_EQ(counting_error(0, 0.3, 0.1), 0.0);
  // The update: one tabulated kernel per compartment, the exchange as from x to, the spray split of the
  // sprayed volume rate.
  const granulate::pbm::KernelUpdate u = kernel_update(k, 1e-6);
  ASSERT_EQ(u.kernels.size(), 2u);
  EXPECT_EQ(u.kernels[0].second.kind, granulate::pbm::KernelKind::Tabulated);
  EXPECT_EQ(u.kernels[0].second.table, k.beta[0]);
  ASSERT_TRUE(u.exchange);
  EXPECT_EQ((*u.exchange)[0][1], 2.5);
  EXPECT_EQ((*u.exchange)[1][0], 0.7);
  ASSERT_EQ(u.spray_rates.size(), 2u);
  EXPECT_NEAR(u.spray_rates[0].second + u.spray_rates[1].second, 1e-6, 1e-21);
  EXPECT_NEAR(u.spray_rates[0].second, 0.8e-6, 1e-21);
  std::printf("measured: psi (0,0) %.4f, (0,1) %.4f, (1,1) %.4f; beta (0,0) %.4g m^3/s\n", k.psi[0][0], k.psi[0][1], k.psi[0][3],
              k.beta[0][0]);
}

namespace {
using namespace granulate::pbm;

/// A synthetic window source: a constant kernel every window (what a DEM in a steady state would give),
/// or one that jumps by `factor` before every window; it records when and at which state it was asked.
struct ConstantSource : WindowSource {
  double beta = 1, factor = 1;
  std::size_t n = 0, nc = 1;
  std::vector<double> times;
  std::vector<std::vector<double>> seen;
  WindowReport window(double t, const std::vector<double>& N, const std::string&) override {
    times.push_back(t);
    seen.push_back(N);
    beta *= factor;
    WindowReport r;
    for (std::size_t c = 0; c < nc; ++c) {
      Kernel k;
      k.kind = KernelKind::Tabulated;
      k.n = n;
      k.table.assign(n * n, beta);
      r.update.kernels.emplace_back(c, k);
    }
    return r;
  }
};
}  // namespace

TEST(DemKernels, BalancedExchangeMakesTheMeasuredPopulationsASteadyState) {
  // 30 transitions 0 -> 1 and 10 back in 0.1 s, populations 300 and 100: the mean flux is 200 /s each way,
  // so e01 = 200 / 300 and e10 = 200 / 100 (hand values); N0 e01 = N1 e10 (the measured split is steady).
  const std::vector<double> e = balanced_exchange({0, 30, 10, 0}, {300, 100}, 0.1);
  EXPECT_DOUBLE_EQ(e[1], 200.0 / 300.0);
  EXPECT_DOUBLE_EQ(e[2], 2.0);
  EXPECT_EQ(e[0] + e[3], 0.0);
  EXPECT_DOUBLE_EQ(300 * e[1], 100 * e[2]);
  EXPECT_EQ(balanced_exchange({0, 5, 5, 0}, {0, 100}, 0.1)[1], 0.0);  // an empty source: no rate
}

TEST(CoupledRun, ASyntheticConstantKernelSourceEqualsTheStandalonePbm) {
  // The coupled loop on a source that always reports beta = 1 (tabulated), windows at every 20 % growth
  // of the mean volume and at least every 0.5 s: the solution equals the standalone PBM with the constant
  // kernel (no triggers, no restarts) to the solver's tolerance, and each window ran at a trigger time.
  const Grid g = Grid::spanning(1e-4, 1e4, 40);
  const auto N0 = exponential_classes(g, 1, 1);
  SolverOptions o;
  o.rtol = 1e-8;
  o.atol_scale = 1e-12;
  const OutputTimes times{0.0, 1.0, 2.0, 4.0};
  Kernel k;
  k.beta0 = 1.0;
  Network standalone(g, Aggregation(g, k, AggregationMethod::CellAverage), std::nullopt);
  const Solution ref = integrate(standalone, N0, times, o);
  Kernel k0;
  k0.beta0 = 7.0;  // overwritten by the first window: a wrong start kernel must not survive
  Network coupled(g, Aggregation(g, k0, AggregationMethod::CellAverage), std::nullopt);
  ConstantSource src;
  src.n = g.size();
  Triggers tr;
  tr.mean_size_change = 0.2;
  tr.interval = 0.5;
  const CoupledResult r = run_coupled(coupled, N0, times, o, tr, src);
  ASSERT_EQ(r.windows.size(), 1 + r.solution.trigger_times.size());
  EXPECT_GE(r.solution.trigger_times.size(), 8u);  // 4 s at >= 1 window per 0.5 s
  EXPECT_EQ(r.windows[0].why, "start");
  std::size_t by_size = 0, by_clock = 0;
  for (std::size_t w = 1; w < r.windows.size(); ++w) {
    EXPECT_EQ(r.windows[w].t, r.solution.trigger_times[w - 1]);
    const double gap = r.windows[w].t - r.windows[w - 1].t;
    EXPECT_LE(gap, 0.5 + 1e-6);
    if (r.windows[w].why == "interval") {
      ++by_clock;
      EXPECT_NEAR(gap, 0.5, 1e-6);  // the clock fires at the exact root time
    } else {
      EXPECT_EQ(r.windows[w].why, "mean size");
      ++by_size;
    }
  }
  EXPECT_GT(by_size, 0u);
  EXPECT_GT(by_clock, 0u);
  double worst = 0;
  for (std::size_t t = 0; t < times.size(); ++t) {
    const Moments a = moments(g, ref.N[t]), b = moments(g, r.solution.N[t]);
    worst = std::max({worst, std::fabs(b.m0 / a.m0 - 1), std::fabs(b.m1 / a.m1 - 1)});
  }
  std::printf("measured: %zu windows (%zu by mean size, %zu by the 0.5 s clock); M0, M1 against the standalone PBM: %.2e\n",
              r.windows.size(), by_size, by_clock, worst);
  EXPECT_LT(worst, 100 * o.rtol);
}

TEST(CoupledRun, MomentsAreContinuousAcrossEveryKernelUpdate) {
  // A source whose kernel jumps 10x at every window (a DEM bed whose collisions change abruptly): at each
  // window the state the PBM restarts from (on_restart) is the state the old kernels reached (the
  // window's N), so M0 and M1 are continuous across the update to round-off, and the rates after it are
  // the new kernel's: the PBM's dM0/dt just after each restart, by a finite difference over the next
  // output, follows -beta M0^2 / 2 with the new beta.
  const Grid g = Grid::spanning(1e-4, 1e4, 40);
  const auto N0 = exponential_classes(g, 1, 1);
  SolverOptions o;
  o.rtol = 1e-10;
  o.atol_scale = 1e-14;
  ConstantSource src;
  src.beta = 0.01;
  src.factor = 10;
  src.n = g.size();
  std::vector<std::vector<double>> restarts;  // N at each restart point (y x Nref)
  o.on_restart = [&](const RestartState& rs) {
    std::vector<double> N(g.size());
    for (std::size_t q = 0; q < N.size(); ++q) N[q] = rs.y[q] * rs.Nref;
    restarts.push_back(N);
  };
  Kernel k0;
  Network net(g, Aggregation(g, k0, AggregationMethod::CellAverage), std::nullopt);
  Triggers tr;
  tr.interval = 0.25;
  const OutputTimes times{0.0, 0.5, 1.0};
  const CoupledResult r = run_coupled(net, N0, times, o, tr, src);
  ASSERT_EQ(src.seen.size(), 4u);  // start, 0.25, 0.5, 0.75
  // The start and after each trigger (one at the last output time runs no window)
  ASSERT_EQ(restarts.size(), 1 + r.solution.trigger_times.size());
  ASSERT_GE(restarts.size(), 4u);
  double worst = 0;
  for (std::size_t w = 1; w < src.seen.size(); ++w) {
    const Moments a = moments(g, src.seen[w]), b = moments(g, restarts[w]);
    worst = std::max({worst, std::fabs(b.m0 / a.m0 - 1), std::fabs(b.m1 / a.m1 - 1)});
  }
  std::printf("measured: M0, M1 across 3 kernel jumps of 10x: continuous to %.1e\n", worst);
  EXPECT_LT(worst, 1e-14);
  // And the kernel in force after the last window is the last one reported: constant beta = 100 from 0.75 s
  // (0.01 x 10^4) gives M0(1) = M0(0.75) / (1 + beta M0(0.75) 0.25 / 2) to the solver's tolerance.
  const double m0w = moments(g, restarts[3]).m0, m01 = moments(g, r.solution.N.back()).m0;
  EXPECT_NEAR(m01, m0w / (1 + 100.0 * m0w * 0.25 / 2), 1e-6 * m01);
}

TEST(Resample, TheBedTakesThePbmStateConservingVolumeWithABoundedResidual) {
  // 5000 granules of 2 mm (3.35e-8 m^3) against PBM states on 9 geometric classes (ratio 1.5 from 4e-9).
  std::vector<double> pivots(9);
  for (std::size_t k = 0; k < 9; ++k) pivots[k] = 4e-9 * std::pow(1.5, double(k) + 0.5);
  const double v2 = 4.0 / 3.0 * M_PI * 8e-9, vmax = pivots.back();
  std::vector<double> bed(5000, v2);
  // (a) Growth: the PBM says most volume is now in the top classes -> fewer, larger granules.
  const std::vector<double> grown{0, 0, 0, 0, 10, 40, 80, 60, 20};
  ResamplePlan a = resample_bed(bed, pivots, grown, 0.0);
  double V = 0;
  for (double v : bed) V += v;
  EXPECT_NEAR(a.placed + a.residual, V, 1e-12 * V);
  EXPECT_LE(std::fabs(a.residual), 0.5 * vmax);
  EXPECT_EQ(a.keep.size() + a.removed.size(), bed.size());
  EXPECT_TRUE(a.added.empty());
  EXPECT_LT(a.keep.size(), bed.size());
  // The class numbers are the PBM's, scaled to the bed's volume, within one granule per class.
  const double scale = V / [&] {
    double s = 0;
    for (std::size_t k = 0; k < 9; ++k) s += grown[k] * pivots[k];
    return s;
  }();
  for (std::size_t k = 0; k < 9; ++k) {
    const long long got = std::count(a.volume.begin(), a.volume.end(), pivots[k]);
    EXPECT_LE(std::fabs(double(got) - scale * grown[k]), 1.0 + 1e-9) << "class " << k;
  }
  // (b) Breakage: numbers in the small classes -> more granules than the bed: new ones to insert.
  const std::vector<double> broken{100, 80, 60, 20, 0, 0, 0, 0, 0};
  ResamplePlan b = resample_bed(bed, pivots, broken, 0.0);
  EXPECT_TRUE(b.removed.empty());
  EXPECT_EQ(b.keep.size(), bed.size());
  EXPECT_GT(b.added.size(), 0u);
  EXPECT_NEAR(b.placed + b.residual, V, 1e-12 * V);
  // (c) Rank: a bed of mixed sizes keeps its order (the larger before stays the larger after).
  std::vector<double> mixed(3000);
  for (std::size_t i = 0; i < mixed.size(); ++i) mixed[i] = pivots[i % 9] * (0.9 + 0.2 * double((i * 7919) % 1000) / 1000);
  const std::vector<double> flat(9, 1.0);
  ResamplePlan c = resample_bed(mixed, pivots, flat, 0.0);
  for (std::size_t x = 0; x < c.keep.size(); ++x)
    for (std::size_t y = x + 1; y < c.keep.size(); y += 97)
      if (mixed[c.keep[x]] < mixed[c.keep[y]]) {
        EXPECT_LE(c.volume[x], c.volume[y]);
      }
  // (d) 50 updates, each from the last one's bed, with the residual carried: it never accumulates, and the
  // bed's volume plus the residual stays the first bed's.
  std::vector<double> cur = bed;
  double carried = 0, worst = 0;
  for (int u = 0; u < 50; ++u) {
    std::vector<double> state(9);
    for (std::size_t k = 0; k < 9; ++k) state[k] = 1 + double((u * 31 + int(k) * 17) % 23);
    const ResamplePlan p = resample_bed(cur, pivots, state, carried);
    std::vector<double> next = p.volume;
    next.insert(next.end(), p.added.begin(), p.added.end());
    cur = std::move(next);
    carried = p.residual;
    worst = std::max(worst, std::fabs(carried));
  }
  double Vend = carried;
  for (double v : cur) Vend += v;
  EXPECT_NEAR(Vend, V, 1e-10 * V);
  EXPECT_LE(worst, 0.5 * vmax);
  std::printf("measured: growth %zu -> %zu granules (%zu merged), breakage +%zu; 50 updates: volume + residual %.3e relative off, "
              "largest residual %.3g of the largest class\n",
              bed.size(), a.keep.size(), a.removed.size(), b.added.size(), Vend / V - 1, worst / vmax);
  EXPECT_THROW(resample_bed(bed, pivots, std::vector<double>(9, 0.0), 0.0), std::invalid_argument);
  EXPECT_THROW(resample_bed(bed, pivots, std::vector<double>(8, 1.0), 0.0), std::invalid_argument);
}

TEST(Resample, LiquidGoesOnThePivotsConservingNumberAndLiquidAndTheWettestStayWettest) {
  // The fixed-pivot split of a granule's liquid (the PBM's initial state from the bed) conserves its number
  // and its liquid; the rank assignment (PBM -> DEM) gives the wettest granules the PBM's wettest pivots.
  const std::vector<double> y{0.0, 1.0, 2.0, 4.0, 8.0};
  for (double l : {0.0, 0.3, 1.0, 2.5, 7.99}) {
    const LiquidSplit s = split_liquid(l, y);
    const double b = s.a < 1 ? 1 - s.a : 0.0;
    EXPECT_NEAR(s.a + b, 1.0, 1e-15) << l;
    EXPECT_NEAR(s.a * y[s.lo] + (s.lo + 1 < y.size() ? b * y[s.lo + 1] : 0.0), l, 1e-14) << l;
  }
  EXPECT_EQ(split_liquid(9.0, y).lo, 4u);  // beyond the last pivot: there (the caller reports the excess)
  // 6 granules; the PBM: half dry, a third on pivot 2, a sixth on pivot 8.
  const std::vector<double> cur{0.5, 0.0, 3.0, 0.1, 0.0, 0.2};
  const std::vector<double> got = assign_liquid(cur, {3, 0, 2, 0, 1}, y);
  const std::vector<double> want{2.0, 0.0, 8.0, 0.0, 0.0, 2.0};  // ranks: 3.0 > 0.5 > 0.2 > 0.1 > 0 = 0
  for (std::size_t j = 0; j < cur.size(); ++j) EXPECT_EQ(got[j], want[j]) << j;
  EXPECT_EQ(assign_liquid(cur, {0, 0, 0, 0, 0}, y), std::vector<double>(6, 0.0));
}

TEST(Arrival, LiquidArrivingAtAConstantRateMeetsTheExactWashburnUptake) {
  // PBM -> DEM over a PBM-only stretch (arrival.hpp): a dry granule gains liquid at q = sqrt(1/0.6) kg/s
  // for T = 1 s, its pores taking it by Washburn, dw/dt = K / (2 w), K = 1 kg^2/s, pores never full.
  // Exact: arrival-limited (w = q t) until K / (2 w) = q, at t* = K / (2 q^2) = 0.3 s, then
  // w = sqrt(w*^2 + K (t - t*)), so w(T) = sqrt(K T - K^2 / (4 q^2)) = 0.92195 kg. The steps' only error
  // is the step holding t*. The granule's liquid runs through wet::set_liquid and the uptake through
  // binder::washburn_uptake, as WetModel's do.
  const double K = 1.0, q = std::sqrt(1 / 0.6), T = 1.0, capacity = 100.0;
  const double exact = std::sqrt(K * T - K * K / (4 * q * q));
  auto run = [&](double max_step, granulate::dem::wet::LiquidSet& L) {
    auto set = [&](double m) { L = granulate::dem::wet::set_liquid(L, m, 0.05, capacity); };
    auto penetrate = [&](double dt) {
      const double ext = L.ew + L.eb, in = L.iw + L.ib;
      const double dw = granulate::dem::binder::washburn_uptake(in, K, dt, ext, capacity - in);
      if (!(dw > 0)) return 0.0;
      const double f = dw / ext;
      L.iw += L.ew * f; L.ib += L.eb * f;
      L.ew -= L.ew * f; L.eb -= L.eb * f;
      return dw;
    };
    return arrive_and_penetrate(0.0, q * T, T, max_step, set, penetrate);
  };
  granulate::dem::wet::LiquidSet once, seven, fine;
  const double w1 = run(2 * T, once), w7 = run(T / 7, seven), w700 = run(T / 700, fine);
  std::printf("measured: pores %.6f (one step, every drop there from the start), %.6f (7 steps), %.12f (700), exact %.12f\n", w1, w7, w700, exact);
  EXPECT_NEAR(w1, 1.0, 1e-12);  // sqrt(K T): 8.5 % too much
  EXPECT_GT(w1 / exact - 1, 0.08);
  EXPECT_NEAR(w7 / exact - 1, 0.0, 1e-3);
  EXPECT_NEAR(w700 / exact - 1, 0.0, 1e-12);
  for (const granulate::dem::wet::LiquidSet* L : {&once, &seven, &fine}) {
    EXPECT_NEAR(L->ew + L->eb + L->iw + L->ib, q * T, 1e-12);  // ends at m1, nothing lost
    EXPECT_NEAR(L->eb / (L->ew + L->eb), 0.05, 1e-12);         // the surface keeps the arriving liquid's concentration
    EXPECT_NEAR(L->ib / (L->iw + L->ib), 0.05, 1e-12);
  }
  EXPECT_NEAR(fine.iw + fine.ib, w700, 1e-12);
  // No time to penetrate: one set, nothing moved.
  granulate::dem::wet::LiquidSet none;
  EXPECT_EQ(arrive_and_penetrate(0.0, 2.0, 0.0, 0.01, [&](double m) { none = granulate::dem::wet::set_liquid(none, m, 0.0, capacity); },
                                 [](double) { return 1.0; }),
            0.0);
  EXPECT_EQ(none.ew, 2.0);
}

TEST(CoupledRun, GranulateCoupleRunsAWindowAtEveryTriggerAndConservesTheBed) {
  // A dry box of 300 poured spheres and a two-compartment PBM on the coupling's 8 classes, every collision
  // coalescing (kernel: all), windows at 30 % mean-size growth or every 2 s: the PBM starts from the bed,
  // one window per trigger at the trigger's time, the bed takes the PBM's sizes with its solid volume plus
  // the carried residual equal to the first bed's, and the residual never above half the largest class.
  namespace t = granulate::test;
  const std::string d = t::cli_dir("couple");
  const std::string scene = t::box_scene("10", 300, "1") + "coupling:\n  classes: {v_min: 1.0e-8, ratio: 2, count: 8}\n"
                            "  window: {start: 0, length: 0.04, batches: 4}\n";
  t::write_file(d + "/scene.yaml", scene);
  const std::string pbm =
      "grid: {v_min: 1.0e-8, ratio: 2, classes: 8}\nmethod: cell_average\ncompartments:\n"
      "  - {name: zone, kernel: {type: constant, beta0: 1.0}, initial: {distribution: monodisperse, number: 1, mean_volume: 3.35e-8}}\n"
      "  - {name: bulk, kernel: {type: constant, beta0: 1.0}, initial: {distribution: monodisperse, number: 1, mean_volume: 3.35e-8}}\n"
      "exchange:\n  - {from: zone, to: bulk, rate: 0.1}\n  - {from: bulk, to: zone, rate: 0.1}\n"
      "triggers: {mean_size_change: 0.3, interval: 2}\nend_time: 8\noutput_interval: 0.5\n";
  t::write_file(d + "/pbm.yaml", pbm);
  const std::string cfg = t::write_file(d + "/couple.yaml", "scene: scene.yaml\npbm: pbm.yaml\nkernel: all\n");
  ASSERT_EQ(t::run_program({"couple", cfg, "--out", d + "/r", "--quiet"}, d + "/out.txt"), 0) << t::slurp(d + "/out.txt");
  EXPECT_EQ(t::h5_status(d + "/r/couple.h5"), "complete");
  H5::H5File f(d + "/r/couple.h5", H5F_ACC_RDONLY);
  auto attr = [](const H5::H5Object& o, const char* name) {
    double v = 0;
    o.openAttribute(name).read(H5::PredType::NATIVE_DOUBLE, &v);
    return v;
  };
  std::vector<double> triggers;
  {
    H5::DataSet ds = f.openDataSet("/trigger_times");
    triggers.resize(std::size_t(ds.getSpace().getSimpleExtentNpoints()));
    if (!triggers.empty()) ds.read(triggers.data(), H5::PredType::NATIVE_DOUBLE);
  }
  H5::Group ws = f.openGroup("/coupling/windows");
  ASSERT_EQ(ws.getNumObjs(), 1 + triggers.size());
  ASSERT_GE(triggers.size(), 4u);
  const double V0 = attr(f.openGroup("/"), "initial_bed_volume");
  EXPECT_NEAR(V0, 300 * 4.0 / 3.0 * M_PI * 8e-9, 1e-12 * V0);
  double worst = 0;
  std::size_t merged = 0;
  for (std::size_t k = 1; k < ws.getNumObjs(); ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "w%05zu", k);
    H5::Group g = ws.openGroup(name);
    EXPECT_EQ(attr(g, "t"), triggers[k - 1]);
    const double V = attr(g, "bed_volume"), res = attr(g, "residual_volume");
    EXPECT_NEAR(V + res, V0, 1e-9 * V0) << name;
    worst = std::max(worst, std::fabs(res));
    merged += std::size_t(attr(g, "merged"));
  }
  EXPECT_LE(worst, 0.5 * 1e-8 * std::pow(2.0, 7.5));
  EXPECT_GT(merged, 0u);
  // The PBM's volume balance over the whole coupled run (kernels changing at every window) stays at the
  // solver's tolerance: within 10 rtol (rtol 1e-6, the PBM default).
  {
    H5::DataSet ds = f.openDataSet("/mass_balance/relative_error");
    std::vector<double> e(std::size_t(ds.getSpace().getSimpleExtentNpoints()));
    ds.read(e.data(), H5::PredType::NATIVE_DOUBLE);
    double worst_e = 0;
    for (double x : e) worst_e = std::max(worst_e, std::fabs(x));
    std::printf("measured: PBM volume balance over the coupled run: largest |error| %.3g\n", worst_e);
    EXPECT_LT(worst_e, 10 * 1e-6);
  }
  // The PBM started from the bed: 300 granules.
  {
    H5::DataSet ds = f.openDataSet("/number");
    hsize_t dims[3] = {0, 0, 0};
    ds.getSpace().getSimpleExtentDims(dims);
    std::vector<double> N(std::size_t(dims[0] * dims[1] * dims[2]));
    ds.read(N.data(), H5::PredType::NATIVE_DOUBLE);
    double first = 0;
    for (std::size_t q = 0; q < std::size_t(dims[1] * dims[2]); ++q) first += N[q];
    EXPECT_NEAR(first, 300, 1e-6);
  }
  std::printf("measured: %zu windows at the %zu trigger times; %zu granules merged; bed volume + residual = first bed to 1e-9, "
              "largest residual %.3g m^3\n",
              std::size_t(ws.getNumObjs()), triggers.size(), merged, worst);
  // Named errors before any work: a PBM grid that is not the coupling's classes, a scene without coupling.
  t::write_file(d + "/pbm2.yaml", std::string(pbm).replace(pbm.find("classes: 8"), 10, "classes: 9"));
  const std::string bad = t::write_file(d + "/bad.yaml", "scene: scene.yaml\npbm: pbm2.yaml\n");
  EXPECT_EQ(t::run_program({"couple", bad, "--out", d + "/b"}, d + "/b.txt"), 2);
  EXPECT_NE(t::slurp(d + "/b.txt").find("a grid equal to the scene's coupling.classes"), std::string::npos) << t::slurp(d + "/b.txt");
  t::write_file(d + "/plain.yaml", t::box_scene("10", 300, "1"));
  const std::string bad2 = t::write_file(d + "/bad2.yaml", "scene: plain.yaml\npbm: pbm.yaml\n");
  EXPECT_EQ(t::run_program({"couple", bad2, "--out", d + "/b2"}, d + "/b2.txt"), 2);
  EXPECT_NE(t::slurp(d + "/b2.txt").find("a scene with a `coupling` section"), std::string::npos) << t::slurp(d + "/b2.txt");
  EXPECT_FALSE(std::filesystem::exists(d + "/b/couple.h5"));
  // Classes (and a PBM grid) that do not hold the bed's 2 mm spheres (3.35e-8 m^3): named, before any window.
  const std::string narrow_scene = std::string(scene).replace(scene.find("v_min: 1.0e-8"), 13, "v_min: 1.0e-7");
  t::write_file(d + "/narrow.yaml", narrow_scene);
  std::string pbm_narrow = std::string(pbm).replace(pbm.find("v_min: 1.0e-8"), 13, "v_min: 1.0e-7");
  for (std::size_t at; (at = pbm_narrow.find("mean_volume: 3.35e-8")) != std::string::npos;) pbm_narrow.replace(at, 20, "mean_volume: 2.0e-7");
  t::write_file(d + "/pbm_narrow.yaml", pbm_narrow);
  const std::string bad3 = t::write_file(d + "/bad3.yaml", "scene: narrow.yaml\npbm: pbm_narrow.yaml\nkernel: all\n");
  EXPECT_EQ(t::run_program({"couple", bad3, "--out", d + "/b3"}, d + "/b3.txt"), 2);
  EXPECT_NE(t::slurp(d + "/b3.txt").find("300 of the bed's granules lie outside the classes"), std::string::npos) << t::slurp(d + "/b3.txt");
  EXPECT_FALSE(std::filesystem::exists(d + "/b3"));  // nothing written
  // mode: dem-only: the DEM alone through its scene's 0.2 s (5 windows of 0.04 s), then the PBM on their mean
  // kernels: no triggers, no bed update.
  t::write_file(d + "/scene_short.yaml", std::string(scene).replace(scene.find("end_time: 10"), 12, "end_time: 0.2"));
  const std::string only = t::write_file(d + "/only.yaml", "scene: scene_short.yaml\npbm: pbm.yaml\nkernel: all\nmode: dem-only\n");
  ASSERT_EQ(t::run_program({"couple", only, "--out", d + "/o", "--quiet"}, d + "/o.txt"), 0) << t::slurp(d + "/o.txt");
  H5::H5File g(d + "/o/couple.h5", H5F_ACC_RDONLY);
  EXPECT_EQ(g.openGroup("/coupling/windows").getNumObjs(), 5u);
  EXPECT_EQ(g.openDataSet("/trigger_times").getSpace().getSimpleExtentNpoints(), 0);
  EXPECT_EQ(t::h5_status(d + "/o/couple.h5"), "complete");
}

TEST(CoupledRun, ABedUpdateInAWetSceneKeepsItsLiquidAndItsSolidVolume) {
  // examples/wet-cup.yaml (60 API, 10 binder, sprayed) after 0.08 s: the bed is brought to a PBM state with
  // a quarter as many, larger granules. The merged granules' bridges rupture and their liquid goes to kept
  // granules: nothing is counted as lost, the water and binder balances stay closed, and the granules'
  // solid volume plus the carried residual is what it was.
  SceneConfig c = load_scene(std::string(GRANULATE_SOURCE_DIR) + "/examples/wet-cup.yaml");
  SetupReport rep;
  System s = build_system(c, rep);
  s.initialize();
  s.advance_to(0.08);
  CouplingConfig cc;
  cc.classes = ClassesConfig{1e-8, 2, 8};
  cc.window.length = 0.01;
  cc.window.batches = 2;
  std::vector<double> pivots(8);
  for (std::size_t k = 0; k < 8; ++k) pivots[k] = 1e-8 * std::pow(2.0, double(k) + 0.5);
  DemSourceOptions o;
  o.settle_max = 0.01;
  DemWindowSource src(s, cc, pivots, o);
  const double V0 = src.bed_volume();
  (void)src.window(0.0, {}, "start");
  const double lost_w = s.wet.water_lost, lost_b = s.wet.binder_lost;
  long long api0 = 0;
  for (std::size_t i = 0; i < s.p.size(); ++i) api0 += s.wet.kind(s.p.mat[i]) == Kind::Api;
  // The PBM's state: the same volume in granules 4 x larger (class 3 instead of 1), one compartment
  // holding all (the DEM decides the compartments).
  std::vector<double> N(2 * 8, 0.0);
  N[3] = double(api0) / 4;
  const WindowReport r = src.window(1.0, N, "mean size");
  ASSERT_EQ(src.updates().size(), 1u);
  const BedUpdate& u = src.updates()[0];
  const WetBalance b = s.wet_balance();
  std::printf("measured: %zu -> %zu granules (%zu merged), water lost %.3g -> %.3g kg, balance errors water %.2e binder %.2e; "
              "bed volume + residual %.3e relative off\n",
              u.granules_before, u.granules_after, u.merged, lost_w, s.wet.water_lost, b.water_error, b.binder_error,
              (u.bed_volume + u.residual) / V0 - 1);
  EXPECT_GT(u.merged, 20u);
  EXPECT_EQ(s.wet.water_lost, lost_w);
  EXPECT_EQ(s.wet.binder_lost, lost_b);
  EXPECT_LT(std::fabs(b.water_error), 1e-12);
  EXPECT_LT(std::fabs(b.binder_error), 1e-12);
  EXPECT_NEAR(u.bed_volume + u.residual, V0, 1e-9 * V0);
  EXPECT_GT(r.dem_steps, 0);
}

namespace {
/// examples/wet-cup.yaml (60 API, 10 binder, sprayed from above at 300 g/min = 5e-6 m^3/s) with a coupling
/// section whose classes are centred on its 2 mm spheres, and a solid x liquid PBM on those classes.
struct WetCoupledCase {
  std::string dir;
  explicit WetCoupledCase(const std::string& name) {
    namespace t = granulate::test;
    dir = t::cli_dir(name);
    std::string scene = t::slurp(std::string(GRANULATE_SOURCE_DIR) + "/examples/wet-cup.yaml");
    scene.replace(scene.find("end_time: 0.3"), 13, "end_time: 10");
    scene += "coupling:\n  classes: {v_min: 2.3695e-8, ratio: 2, count: 6}\n  window: {start: 0.02, length: 0.02, batches: 2}\n";
    t::write_file(dir + "/scene.yaml", scene);
    t::write_file(dir + "/pbm.yaml", pbm());
  }
  /// A couple file of these runs in dir/NAME: the scene and a PBM file of dir, `kernel: wet`, liquid added
  /// from 0 to 0.5 s of process time; `extra` adds keys (a dem_seed).
  std::string couple_file(const std::string& name = "couple.yaml", const std::string& pbm_file = "pbm.yaml", const std::string& extra = "") const {
    return granulate::test::write_file(dir + "/" + name, "scene: scene.yaml\npbm: " + pbm_file +
                                                             "\nkernel: wet\nsettle_max: 0.01\nprocess: {spray_start: 0, spray_stop: 0.5}\n" + extra);
  }
  static std::string pbm(const std::string& liquid = "{l_min: 1.0e-11, ratio: 2.0, classes: 20}", const std::string& extra = "") {
    return "grid: {v_min: 2.3695e-8, ratio: 2, classes: 6}\nliquid_grid: " + liquid +
           "\ncompartments:\n"
           "  - {name: bulk, kernel: {type: constant, beta0: 1.0e-3}, initial: {distribution: monodisperse, number: 1, mean_volume: 3.35e-8}" +
           extra +
           "}\n"
           "  - {name: zone, kernel: {type: constant, beta0: 1.0e-3}, initial: {distribution: monodisperse, number: 1, mean_volume: 3.35e-8}}\n"
           "exchange:\n  - {from: zone, to: bulk, rate: 0.1}\n  - {from: bulk, to: zone, rate: 0.1}\n"
           "triggers: {interval: 0.3}\nsolver: {rtol: 1.0e-8, atol: 1.0e-12}\nend_time: 1.0\noutput_interval: 0.1\n";
  }
};
double h5_attr(const H5::H5Object& o, const char* name) {
  double v = 0;
  o.openAttribute(name).read(H5::PredType::NATIVE_DOUBLE, &v);
  return v;
}
std::vector<double> h5_read(const H5::H5File& f, const char* name) {
  H5::DataSet ds = f.openDataSet(name);
  std::vector<double> v(std::size_t(ds.getSpace().getSimpleExtentNpoints()));
  if (!v.empty()) ds.read(v.data(), H5::PredType::NATIVE_DOUBLE);
  return v;
}
}  // namespace

TEST(CoupledRun, ASolidLiquidPbmTakesTheBedsLiquidAndCountsTheSprayOnce) {
  // The wet cup coupled to a solid x liquid PBM, liquid added from 0 to 0.5 s of process time, then wet
  // massing to 1 s; windows at the start, every 0.3 s and at the spray's stop (a process event).
  // - the PBM starts with the bed's liquid (the start window's granules on the liquid pivots, exactly);
  // - every PBM -> DEM update gives the bed the PBM's liquid content: liquid / solid equal to round-off;
  // - the sprayed liquid is counted once, by the PBM: its sprayed total is rate x 0.5 s and its liquid
  //   balance (held + overflow against start + sprayed) within 10 rtol, although the DEM's windows
  //   sprayed (probe) liquid of their own; the DEM's water balance, with what the coupling set booked in,
  //   closes to round-off at every window;
  // - each trigger one window at its time (1e-6), the spray's stop among them, no spray after it.
  namespace t = granulate::test;
  WetCoupledCase c("couple_wet");
  const std::string cfg = c.couple_file();
  ASSERT_EQ(t::run_program({"couple", cfg, "--out", c.dir + "/r", "--quiet"}, c.dir + "/out.txt"), 0) << t::slurp(c.dir + "/out.txt");
  EXPECT_EQ(t::h5_status(c.dir + "/r/couple.h5"), "complete");
  // coalescing_pairs auto: static compartments, a solid x liquid PBM and a wet kernel take liquid-share;
  // dynamic compartments (a liquid state the PBM's exchange does not keep) the per-granule-pair kernel.
  EXPECT_EQ(t::h5_text_attr(c.dir + "/r/couple.h5", "coupled_coalescing_pairs"), "liquid-share");
  {
    const std::string dyn = c.couple_file("dynamic.yaml", "pbm.yaml",
                                          "coupling: {compartments: {mode: dynamic}, classes: {v_min: 2.3695e-8, ratio: 2, count: 6}, "
                                          "window: {start: 0.02, length: 0.02, batches: 2}}\n");
    EXPECT_EQ(t::run_program({"couple", dyn, "--out", c.dir + "/dyn", "--stop-after-windows", "1", "--quiet"}, c.dir + "/dyn.txt"), 130)
        << t::slurp(c.dir + "/dyn.txt");
    EXPECT_EQ(t::h5_text_attr(c.dir + "/dyn/couple.h5", "coupled_coalescing_pairs"), "all");
  }
  H5::H5File f(c.dir + "/r/couple.h5", H5F_ACC_RDONLY);
  const std::vector<double> liquid = h5_read(f, "/liquid_volume"), sprayed = h5_read(f, "/mass_balance/liquid_sprayed"),
                            lerr = h5_read(f, "/mass_balance/liquid_relative_error"), trig = h5_read(f, "/trigger_times");
  H5::Group ws = f.openGroup("/coupling/windows");
  ASSERT_EQ(ws.getNumObjs(), 4u);
  ASSERT_EQ(trig.size(), 3u);
  const double want_t[] = {0.0, 0.3, 0.5, 0.8};
  const char* want_why[] = {"start", "interval", "process event", "interval"};
  double worst_ratio = 0, worst_dem = 0, probe = 0, credit = 0, t_last = 0, penetrated = 0;
  int stats_kernels = 0, pbm_shares = 0, own_shares = 0;  // kernel entries > 0 the stored statistics gave again; classes by whose share
  double max_impacts = 0;
  const std::vector<double> times = h5_read(f, "/times"), nsl = h5_read(f, "/number_solid_liquid");
  for (std::size_t k = 0; k < 4; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "w%05zu", k);
    H5::Group g = ws.openGroup(name);
    EXPECT_NEAR(h5_attr(g, "t"), want_t[k], 1e-6) << name;
    if (k > 0) {
      EXPECT_NEAR(trig[k - 1], want_t[k], 1e-6);
    }
    std::string why;
    g.openAttribute("why").read(g.openAttribute("why").getStrType(), why);
    EXPECT_EQ(why, want_why[k]);
    EXPECT_NEAR(h5_attr(g, "spray_rate"), k < 2 ? 5e-6 : 0.0, 1e-18) << name;
    worst_dem = std::max({worst_dem, std::fabs(h5_attr(g, "dem_water_error")), std::fabs(h5_attr(g, "dem_binder_error"))});
    probe = h5_attr(g, "dem_water_sprayed");
    {
      // The window's DEM statistics are kept beside its kernels and give them again, computed here from
      // the stored counts. The PBM's kernel (numbers per compartment, 1/s per pair) is beta_ij / V_c =
      // (2 if i == j) wet collisions / T / (g_i g_j <N_i N_j>) x psi_ij (liquid-share: per pair of
      // liquid-carrying granules, counted with the PBM's shares g at the window), so that the PBM's rate
      // there, kernel x g_i g_j, is the measured one. g is the PBM's own: its state at the window's time
      // (number_solid_liquid), the dry liquid class against the others; where it holds no carrier of a
      // class, the window's share NL / N.
      const std::string w = std::string("/coupling/windows/") + name, st = w + "/statistics";
      const std::vector<double> kern = h5_read(f, (w + "/kernel").c_str()), psi = h5_read(f, (w + "/psi").c_str()),
                                share = h5_read(f, (w + "/carrier_share").c_str());
      const H5::Group sg = f.openGroup(st);
      const double T = h5_attr(sg, "end") - h5_attr(sg, "start");
      ASSERT_GT(T, 0.0) << name;
      const std::size_t nc = kern.size() / 36;  // 6 classes
      ASSERT_EQ(share.size(), nc * 6) << name;
      std::size_t at = times.size();
      for (std::size_t o = 0; o < times.size(); ++o)
        if (std::fabs(times[o] - want_t[k]) < 1e-9) at = o;
      ASSERT_LT(at, times.size()) << "no PBM output at the window's time " << want_t[k];
      const std::size_t ny = nsl.size() / (times.size() * nc * 6);
      const std::vector<double> kerr = h5_read(f, (w + "/kernel_err").c_str());
      double impacts = 0, var = 0;  // the window's record of the statistics' error, recomputed
      for (std::size_t cc = 0; cc < nc; ++cc) {
        const std::string cg = st + "/c" + std::to_string(cc);
        const std::vector<double> wc = h5_read(f, (cg + "/wet_collisions").c_str()), nn = h5_read(f, (cg + "/NN_mean").c_str()),
                                  N = h5_read(f, (cg + "/N_mean").c_str()), NL = h5_read(f, (cg + "/NL_mean").c_str());
        double gs[6];
        for (std::size_t i = 0; i < 6; ++i) {
          double all = 0, wet = 0;
          for (std::size_t l = 0; l < ny; ++l) {
            const double x = nsl[((at * nc + cc) * 6 + i) * ny + l];
            all += x;
            if (l > 0) wet += x;
          }
          gs[i] = all > 0 ? wet / all : 0.0;
          if (!(gs[i] > 0)) {
            gs[i] = N[i] > 0 ? NL[i] / N[i] : 0.0;
            ++own_shares;
          } else {
            ++pbm_shares;
          }
          EXPECT_NEAR(share[cc * 6 + i], gs[i], 1e-12) << name << " c" << cc << " class " << i;
        }
        for (std::size_t q = 0; q < 36; ++q) {
          const double pairs = gs[q / 6] * gs[q % 6] * nn[q];
          const double want = pairs > 0 ? (q / 6 == q % 6 ? 2.0 : 1.0) * wc[q] / T / pairs * psi[cc * 36 + q] : 0.0;
          EXPECT_NEAR(kern[cc * 36 + q], want, 1e-12 * std::fabs(want)) << name << " c" << cc << " pair " << q;
          if (want > 0) ++stats_kernels;
          if (q / 6 <= q % 6) {  // each unordered pair once
            const double e = wc[q] * psi[cc * 36 + q], r = kern[cc * 36 + q] > 0 ? kerr[cc * 36 + q] / kern[cc * 36 + q] : 0.0;
            impacts += e;
            var += e * e * r * r;
          }
        }
      }
      EXPECT_NEAR(h5_attr(f.openGroup(w), "coalescing_impacts"), impacts, 1e-9 * std::max(1.0, impacts)) << name;
      EXPECT_NEAR(h5_attr(f.openGroup(w), "coalescing_rate_error"), impacts > 0 ? std::sqrt(var) / impacts : 0.0, 1e-12) << name;
      max_impacts = std::max(max_impacts, impacts);
    }
    if (k == 0) {
      // The PBM's initial liquid is the bed's at the start window's end.
      EXPECT_NEAR(liquid[0] + liquid[1], h5_attr(g, "bed_liquid"), 1e-12 * h5_attr(g, "bed_liquid"));
      EXPECT_GT(h5_attr(g, "bed_liquid"), 0.0);
      continue;
    }
    EXPECT_EQ(h5_attr(g, "liquid_short"), 0.0) << name;
    // The update penetrates for the process time the DEM did not run: the process time since the last
    // update less the DEM time since its liquid set, a shortfall carried as a negative credit.
    const double dem = h5_attr(g, "dem_time_between");
    EXPECT_GT(dem, 0.0) << name;
    credit += (want_t[k] - t_last) - dem;
    t_last = want_t[k];
    EXPECT_NEAR(h5_attr(g, "penetration_time"), std::max(credit, 0.0), 1e-9) << name;
    if (credit > 0) credit = 0;
    penetrated += h5_attr(g, "liquid_penetrated");
    const double ratio_dem = h5_attr(g, "liquid_after") / h5_attr(g, "bed_volume"), ratio_pbm = h5_attr(g, "liquid_pbm") / h5_attr(g, "solid_pbm");
    worst_ratio = std::max(worst_ratio, std::fabs(ratio_dem / ratio_pbm - 1));
  }
  double worst_l = 0;
  for (double e : lerr) worst_l = std::max(worst_l, std::fabs(e));
  std::printf("measured: PBM sprayed %.6e m^3 (rate x 0.5 s = 2.5e-6), liquid balance worst %.2e; the DEM's probe spray %.3e kg of water "
              "not counted; bed liquid / solid against the PBM's worst %.2e; DEM balances worst %.2e\n",
              sprayed.back(), worst_l, probe, worst_ratio, worst_dem);
  std::printf("measured: %d non-zero kernel entries given again by the windows' stored statistics; %d class shares the PBM's, %d the "
              "window's (the PBM held no carrier)\n", stats_kernels, pbm_shares, own_shares);
  EXPECT_GT(stats_kernels, 0);
  EXPECT_GT(pbm_shares, 0);
  std::printf("measured: at most %.1f coalescing impacts in a window (its record, recomputed)\n", max_impacts);
  EXPECT_GT(max_impacts, 0.0);
  EXPECT_NE(t::slurp(c.dir + "/r/couple.log").find("coalescing impacts (rate error"), std::string::npos);
  // 10 rtol (rtol 1e-8; atol 1e-12: the wet cup's static zone empties in the PBM, as its DEM exchange
  // says, and the default atol of 1e-10 granules is then too coarse for the last of them)
  EXPECT_NEAR(sprayed.back(), 5e-6 * 0.5, 1e-7 * 2.5e-6);
  EXPECT_LT(worst_l, 1e-7);
  EXPECT_LT(worst_ratio, 1e-12);
  EXPECT_LT(worst_dem, 1e-12);
  EXPECT_GT(probe, 0.0);
  EXPECT_GT(penetrated, 0.0);
}

TEST(CoupledRun, AReplayOnTheRecordedKernelsReproducesTheRunAndItsNoiseFollowsTheKernelErrors) {
  // The wet cup's coupled run (as above), then `--replay`: the PBM alone on the kernels, exchange and
  // spray split the windows recorded, applied at the windows' times. The bed updates feed nothing back into
  // the PBM but through those records, so the replay reproduces the run's numbers to the solver's tolerance
  // (rtol 1e-8: 1e-6 of the total number allows for the root times, located to 1e-6 s x the rates).
  // With --kernel-noise the kernels carry their recorded statistical error: the same seed replays
  // bit-identically, another seed differs. A changed configuration and an incomplete run are refused.
  namespace t = granulate::test;
  WetCoupledCase c("couple_replay");
  const std::string cfg = c.couple_file();
  const std::string r = c.dir + "/r";
  ASSERT_EQ(t::run_program({"couple", cfg, "--out", r, "--quiet"}, c.dir + "/r.txt"), 0) << t::slurp(c.dir + "/r.txt");
  // Its PBM sprays as a drift while the scene sprays droplets: said (docs/pbm.md, spray in whole droplets).
  EXPECT_NE(t::slurp(c.dir + "/r.txt").find("spray_droplet_volume 0 m^3 (a continuous drift"), std::string::npos) << t::slurp(c.dir + "/r.txt");
  ASSERT_EQ(t::run_program({"couple", cfg, "--replay", r, "--out", c.dir + "/p", "--quiet"}, c.dir + "/p.txt"), 0) << t::slurp(c.dir + "/p.txt");
  for (const char* s : {"1", "1", "2"})
    ASSERT_EQ(t::run_program({"couple", cfg, "--replay", r, "--out", c.dir + "/n" + s, "--overwrite", "--quiet", "--kernel-noise", s}, c.dir + "/n.txt"), 0)
        << t::slurp(c.dir + "/n.txt");
  ASSERT_EQ(t::run_program({"couple", cfg, "--replay", r, "--out", c.dir + "/n1b", "--quiet", "--kernel-noise", "1"}, c.dir + "/n.txt"), 0);
  EXPECT_EQ(t::h5_status(c.dir + "/p/couple.h5"), "complete");
  H5::H5File fr(r + "/couple.h5", H5F_ACC_RDONLY), fp(c.dir + "/p/couple.h5", H5F_ACC_RDONLY);
  const std::vector<double> a = h5_read(fr, "/number_solid_liquid"), b = h5_read(fp, "/number_solid_liquid");
  ASSERT_EQ(a.size(), b.size());
  double total = 0, worst = 0;
  for (std::size_t q = 0; q < a.size(); ++q) total = std::max(total, std::fabs(a[q]));
  for (std::size_t q = 0; q < a.size(); ++q) worst = std::max(worst, std::fabs(a[q] - b[q]));
  // Every window recorded its kernel's error: >= 0, 0 where the kernel is 0, and some > 0.
  H5::Group ws = fr.openGroup("/coupling/windows");
  double largest_rel = 0;
  bool some = false;
  for (hsize_t k = 0; k < ws.getNumObjs(); ++k) {
    const std::string w = "/coupling/windows/" + ws.getObjnameByIdx(k);
    const std::vector<double> kern = h5_read(fr, (w + "/kernel").c_str()), err = h5_read(fr, (w + "/kernel_err").c_str());
    ASSERT_EQ(kern.size(), err.size());
    for (std::size_t q = 0; q < kern.size(); ++q) {
      EXPECT_GE(err[q], 0.0);
      if (kern[q] == 0) EXPECT_EQ(err[q], 0.0);
      else largest_rel = std::max(largest_rel, err[q] / kern[q]);
      some = some || err[q] > 0;
    }
  }
  EXPECT_TRUE(some);
  H5::H5File f1(c.dir + "/n1/couple.h5", H5F_ACC_RDONLY), f1b(c.dir + "/n1b/couple.h5", H5F_ACC_RDONLY), f2(c.dir + "/n2/couple.h5", H5F_ACC_RDONLY);
  const std::vector<double> n1 = h5_read(f1, "/number_solid_liquid"), n1b = h5_read(f1b, "/number_solid_liquid"), n2 = h5_read(f2, "/number_solid_liquid");
  EXPECT_EQ(n1, n1b);
  double noise = 0;
  for (std::size_t q = 0; q < a.size(); ++q) noise = std::max(noise, std::fabs(n1[q] - n2[q]));
  std::printf("measured: replay against the run: %.2e of the largest number; kernel relative errors up to %.3f; two noise seeds differ by %.3g "
              "granules at most, one seed twice bit-identical\n",
              worst / total, largest_rel, noise);
  EXPECT_LT(worst, 1e-6 * total);
  EXPECT_GT(noise, 1e-9 * total);
  // A run recorded before couple.h5 said how its kernels apply (no coupled_coalescing_pairs: per pair of
  // granules, `all`) is replayed as recorded, not as this version's `auto` (liquid-share here) would: the
  // log says so and the replay differs from the liquid-share one.
  {
    const std::string old = c.dir + "/r_old";
    std::filesystem::copy(r, old, std::filesystem::copy_options::recursive);
    {
      H5::H5File fo(old + "/couple.h5", H5F_ACC_RDWR);
      fo.openGroup("/").removeAttr("coupled_coalescing_pairs");
    }
    ASSERT_EQ(t::run_program({"couple", cfg, "--replay", old, "--out", c.dir + "/po"}, c.dir + "/po.txt"), 0) << t::slurp(c.dir + "/po.txt");
    EXPECT_NE(t::slurp(c.dir + "/po.txt").find("recorded with coalescing_pairs all"), std::string::npos) << t::slurp(c.dir + "/po.txt");
    EXPECT_EQ(t::h5_text_attr(c.dir + "/po/couple.h5", "coupled_coalescing_pairs"), "all");
    H5::H5File fo(c.dir + "/po/couple.h5", H5F_ACC_RDONLY);
    const std::vector<double> o = h5_read(fo, "/number_solid_liquid");
    ASSERT_EQ(o.size(), b.size());
    double apart = 0;
    for (std::size_t q = 0; q < o.size(); ++q) apart = std::max(apart, std::fabs(o[q] - b[q]));
    std::printf("measured: the same kernels applied per pair of granules (all) instead of liquid-share: %.3g granules apart at most\n", apart);
    EXPECT_GT(apart, 1e-6 * total);
  }
  // A sparser replay (Replay.* tests the selection): the windows it kept are the ones it applied and
  // recorded; --replay-interpolate alone and unordered --replay-at times are refused.
  ASSERT_EQ(t::run_program({"couple", cfg, "--replay", r, "--out", c.dir + "/e", "--replay-every", "2", "--replay-interpolate", "--quiet"}, c.dir + "/e.txt"), 0)
      << t::slurp(c.dir + "/e.txt");
  ASSERT_EQ(t::run_program({"couple", cfg, "--replay", r, "--out", c.dir + "/h", "--replay-at", "0.4", "--quiet"}, c.dir + "/h.txt"), 0)
      << t::slurp(c.dir + "/h.txt");
  {
    H5::H5File fe(c.dir + "/e/couple.h5", H5F_ACC_RDONLY), fh(c.dir + "/h/couple.h5", H5F_ACC_RDONLY);
    EXPECT_EQ(fe.openGroup("/coupling/windows").getNumObjs(), ws.getNumObjs());  // interpolated: every window's time
    EXPECT_EQ(fh.openGroup("/coupling/windows").getNumObjs(), 2u);                // the start window and the latest before 0.4 s (0.3 s)
  }
  EXPECT_EQ(t::run_program({"couple", cfg, "--replay", r, "--out", c.dir + "/f", "--replay-interpolate", "--quiet"}, c.dir + "/f.txt"), 2);
  EXPECT_EQ(t::run_program({"couple", cfg, "--replay", r, "--out", c.dir + "/g", "--replay-at", "0.6,0.3", "--quiet"}, c.dir + "/g.txt"), 2);
  EXPECT_NE(t::slurp(c.dir + "/g.txt").find("ascending"), std::string::npos) << t::slurp(c.dir + "/g.txt");
  // Refused: writing over the run it replays (even with --overwrite; the run stays complete), a
  // configuration changed since the run (exit 2, nothing written), a folder without a run.
  EXPECT_EQ(t::run_program({"couple", cfg, "--replay", r, "--out", r, "--overwrite", "--quiet"}, c.dir + "/z.txt"), 2) << t::slurp(c.dir + "/z.txt");
  EXPECT_NE(t::slurp(c.dir + "/z.txt").find("the run being replayed"), std::string::npos) << t::slurp(c.dir + "/z.txt");
  EXPECT_EQ(t::h5_status(r + "/couple.h5"), "complete");
  const std::string cfg2 = t::write_file(c.dir + "/couple.yaml", t::slurp(cfg) + "asperity: 2.0e-5\n");
  EXPECT_EQ(t::run_program({"couple", cfg2, "--replay", r, "--out", c.dir + "/x", "--quiet"}, c.dir + "/x.txt"), 2);
  EXPECT_NE(t::slurp(c.dir + "/x.txt").find("other configuration files"), std::string::npos) << t::slurp(c.dir + "/x.txt");
  EXPECT_FALSE(std::filesystem::exists(c.dir + "/x/couple.h5"));
  EXPECT_EQ(t::run_program({"couple", cfg2, "--replay", c.dir + "/none", "--out", c.dir + "/y", "--quiet"}, c.dir + "/y.txt"), 2);
  EXPECT_EQ(t::run_program({"couple", cfg2, "--kernel-noise", "1", "--out", c.dir + "/y", "--quiet"}, c.dir + "/y.txt"), 2);
}

namespace {
/// Every floating-point dataset of two coupled runs' couple.h5 (the PBM's state at every output, balances,
/// trigger times, each window's kernels, exchange, split) and every window attribute but its wall time
/// bit-identical; `compared` counts the values, `windows` the windows.
void expect_same_coupled_run(const std::string& a, const std::string& b, std::size_t& compared, std::size_t& windows) {
  H5::H5File fa(a + "/couple.h5", H5F_ACC_RDONLY), fb(b + "/couple.h5", H5F_ACC_RDONLY);
  for (const char* name : {"/times", "/number", "/number_solid_liquid", "/liquid_volume", "/d50", "/moments", "/trigger_times",
                           "/mass_balance/relative_error", "/mass_balance/liquid_relative_error", "/mass_balance/liquid_sprayed"}) {
    const std::vector<double> x = h5_read(fa, name), y = h5_read(fb, name);
    ASSERT_EQ(x.size(), y.size()) << name;
    for (std::size_t q = 0; q < x.size(); ++q) ASSERT_EQ(x[q], y[q]) << name << "[" << q << "]";
    compared += x.size();
  }
  H5::Group wa = fa.openGroup("/coupling/windows"), wb = fb.openGroup("/coupling/windows");
  ASSERT_EQ(wa.getNumObjs(), wb.getNumObjs());
  for (hsize_t k = 0; k < wa.getNumObjs(); ++k) {
    const std::string w = "/coupling/windows/" + wa.getObjnameByIdx(k);
    for (const char* d : {"kernel", "psi", "exchange", "dem_population", "spray_split"}) {
      const std::vector<double> x = h5_read(fa, (w + "/" + d).c_str()), y = h5_read(fb, (w + "/" + d).c_str());
      ASSERT_EQ(x, y) << w << "/" << d;
      compared += x.size();
    }
    H5::Group ga = fa.openGroup(w), gb = fb.openGroup(w);
    for (const char* at : {"t", "dem_start", "dem_end", "dem_time", "bed_liquid", "dem_water_error", "spray_rate"}) EXPECT_EQ(h5_attr(ga, at), h5_attr(gb, at)) << w << " " << at;
    if (k == 0) continue;
    for (const char* at : {"bed_volume", "residual_volume", "liquid_after", "merged"}) EXPECT_EQ(h5_attr(ga, at), h5_attr(gb, at)) << w << " " << at;
  }
  windows = std::size_t(wa.getNumObjs());
}
}  // namespace

TEST(CoupledRun, AStoppedRunResumedFromItsCheckpointIsBitIdenticalToAnUninterruptedOne) {
  // The wet cup's coupled run (as above) once straight through and once stopped after 2 windows
  // (--stop-after-windows, exit 130, status "stopped ...") and continued with --resume: every floating-point
  // dataset of couple.h5 (the PBM's state at every output, balances, trigger times, each window's kernels,
  // exchange, split) and every window attribute but its wall time are bit-identical. A changed
  // configuration is refused at resume (exit 2), and so is a folder without a checkpoint.
  namespace t = granulate::test;
  WetCoupledCase c("couple_resume");
  const std::string cfg = c.couple_file();
  const std::string a = c.dir + "/a", b = c.dir + "/b";
  ASSERT_EQ(t::run_program({"couple", cfg, "--out", a, "--quiet"}, c.dir + "/a.txt"), 0) << t::slurp(c.dir + "/a.txt");
  ASSERT_EQ(t::run_program({"couple", cfg, "--out", b, "--quiet", "--stop-after-windows", "2"}, c.dir + "/b1.txt"), 130) << t::slurp(c.dir + "/b1.txt");
  EXPECT_NE(t::h5_status(b + "/couple.h5").find("stopped after 2 windows"), std::string::npos) << t::h5_status(b + "/couple.h5");
  ASSERT_EQ(t::run_program({"couple", cfg, "--resume", b, "--quiet"}, c.dir + "/b2.txt"), 0) << t::slurp(c.dir + "/b2.txt");
  EXPECT_EQ(t::h5_status(b + "/couple.h5"), "complete");
  std::size_t compared = 0, windows = 0;
  expect_same_coupled_run(a, b, compared, windows);
  std::printf("measured: %zu windows, %zu values compared, all bit-identical after the resume\n", windows, compared);
  // A configuration changed since: refused, the run untouched.
  t::write_file(c.dir + "/couple2.yaml", t::slurp(cfg) + "growth_stage: 0.05\n");
  std::filesystem::copy_file(b + "/couple.h5", c.dir + "/b_copy.h5");
  EXPECT_EQ(t::run_program({"couple", c.dir + "/couple2.yaml", "--resume", b, "--quiet"}, c.dir + "/b3.txt"), 2);
  EXPECT_NE(t::slurp(c.dir + "/b3.txt").find("written for another configuration"), std::string::npos) << t::slurp(c.dir + "/b3.txt");
  EXPECT_EQ(t::slurp(b + "/couple.h5"), t::slurp(c.dir + "/b_copy.h5"));
  std::filesystem::create_directories(c.dir + "/empty");
  EXPECT_EQ(t::run_program({"couple", cfg, "--resume", c.dir + "/empty", "--quiet"}, c.dir + "/b4.txt"), 2);
  EXPECT_NE(t::slurp(c.dir + "/b4.txt").find("to resume from"), std::string::npos) << t::slurp(c.dir + "/b4.txt");
}

TEST(CoupledRun, ARunStartedFromAnotherRunsDemStartIsBitIdenticalAndAnotherSceneIsRefused) {
  // The wet cup's coupled run (window.start 0.02 s: the DEM settles 0.02 s first) once preparing its own
  // start and once from the first run's couple.start.chk (--start-from): every floating-point dataset and
  // window attribute bit-identical, and the second run skipped the approach (approach_wall_seconds 0, its
  // log names the start). --start-only writes the same start file, byte for byte, and no couple.h5. A PBM
  // of its own (another trigger interval) may start there too. A start made for another seed is refused
  // with exit 2 before any output, and so is a folder without a start.
  namespace t = granulate::test;
  WetCoupledCase c("couple_start_from");
  const std::string cfg = c.couple_file();
  const std::string a = c.dir + "/a", b = c.dir + "/b";
  ASSERT_EQ(t::run_program({"couple", cfg, "--out", a, "--quiet"}, c.dir + "/a.txt"), 0) << t::slurp(c.dir + "/a.txt");
  ASSERT_TRUE(std::filesystem::is_regular_file(a + "/couple.start.chk"));
  ASSERT_EQ(t::run_program({"couple", cfg, "--out", b, "--start-from", a, "--quiet"}, c.dir + "/b.txt"), 0) << t::slurp(c.dir + "/b.txt");
  std::size_t compared = 0, windows = 0;
  expect_same_coupled_run(a, b, compared, windows);
  {
    H5::H5File fa(a + "/couple.h5", H5F_ACC_RDONLY), fb(b + "/couple.h5", H5F_ACC_RDONLY);
    EXPECT_GT(h5_attr(fa.openGroup("/"), "approach_wall_seconds"), 0.0);
    EXPECT_EQ(h5_attr(fb.openGroup("/"), "approach_wall_seconds"), 0.0);
  }
  EXPECT_NE(t::slurp(b + "/couple.log").find("DEM start from " + a + "/couple.start.chk: t = 0.02 s"), std::string::npos) << t::slurp(b + "/couple.log");
  EXPECT_EQ(t::slurp(b + "/couple.log").find("before the first window"), std::string::npos) << t::slurp(b + "/couple.log");
  std::printf("measured: %zu windows, %zu values compared, all bit-identical from the shared start\n", windows, compared);
  // --start-only writes the same start and nothing of a coupled run.
  ASSERT_EQ(t::run_program({"couple", cfg, "--out", c.dir + "/s0", "--start-only", "--quiet"}, c.dir + "/s0.txt"), 0) << t::slurp(c.dir + "/s0.txt");
  EXPECT_EQ(t::slurp(c.dir + "/s0/couple.start.chk"), t::slurp(a + "/couple.start.chk"));
  EXPECT_FALSE(std::filesystem::exists(c.dir + "/s0/couple.h5"));
  EXPECT_NE(t::slurp(c.dir + "/s0/couple.log").find("DEM start written"), std::string::npos) << t::slurp(c.dir + "/s0/couple.log");
  // Another PBM on the same start: runs (its own trigger interval, so its own windows).
  std::string pbm2 = t::slurp(c.dir + "/pbm.yaml");
  pbm2.replace(pbm2.find("triggers: {interval: 0.3}"), 25, "triggers: {interval: 0.4}");
  t::write_file(c.dir + "/pbm2.yaml", pbm2);
  const std::string cfg2 = c.couple_file("couple2.yaml", "pbm2.yaml");
  EXPECT_EQ(t::run_program({"couple", cfg2, "--out", c.dir + "/p2", "--start-from", a + "/couple.start.chk", "--quiet"}, c.dir + "/p2.txt"), 0)
      << t::slurp(c.dir + "/p2.txt");
  // Another seed: its start is another state; refused before the folder is touched.
  const std::string seeded = c.couple_file("seeded.yaml", "pbm.yaml", "dem_seed: 7\n");
  EXPECT_EQ(t::run_program({"couple", seeded, "--out", c.dir + "/s", "--start-from", a, "--quiet"}, c.dir + "/s.txt"), 2) << t::slurp(c.dir + "/s.txt");
  EXPECT_NE(t::slurp(c.dir + "/s.txt").find("made from another scene, seed"), std::string::npos) << t::slurp(c.dir + "/s.txt");
  EXPECT_FALSE(std::filesystem::exists(c.dir + "/s"));
  std::filesystem::create_directories(c.dir + "/empty");
  EXPECT_EQ(t::run_program({"couple", cfg, "--out", c.dir + "/e", "--start-from", c.dir + "/empty", "--quiet"}, c.dir + "/e.txt"), 2);
  EXPECT_NE(t::slurp(c.dir + "/e.txt").find("no DEM start there"), std::string::npos) << t::slurp(c.dir + "/e.txt");
  EXPECT_FALSE(std::filesystem::exists(c.dir + "/e"));
  EXPECT_EQ(t::run_program({"couple", cfg, "--resume", b, "--start-from", a, "--quiet"}, c.dir + "/r.txt"), 2);
}

TEST(CoupledRun, ContradictorySchedulesAndALiquidGridTooSmallAreRefusedBeforeAnyOutput) {
  // Each bad input exits 2 with the key named and writes no couple.h5.
  namespace t = granulate::test;
  WetCoupledCase c("couple_bad_schedule");
  t::write_file(c.dir + "/pbm_spray.yaml", WetCoupledCase::pbm("{l_min: 1.0e-11, ratio: 2.0, classes: 20}", ", spray_rate: 1.0e-6"));
  t::write_file(c.dir + "/pbm_small.yaml", WetCoupledCase::pbm("{l_min: 1.0e-15, ratio: 2.0, classes: 3}"));
  const std::string base = "scene: scene.yaml\nkernel: wet\nsettle_max: 0.01\n";
  const std::vector<std::pair<std::string, std::string>> cases{
      {"pbm: pbm.yaml\nprocess: {spray_start: 0.6, spray_stop: 0.5}\n", "process.spray_stop"},
      {"pbm: pbm.yaml\nprocess: {spray_stop: 2.0}\n", "process.spray_stop"},
      {"pbm: pbm_spray.yaml\n", "spray schedule of its own"},
      {"pbm: pbm.yaml\nprocess: {rpm: [{time: 0.5, rpm: 300}, {time: 0.4, rpm: 200}]}\n", "process.rpm[1].time"},
      {"pbm: pbm.yaml\nprocess: {rpm: [{time: 0.5, rpm: 300}]}\n", "a scene with an impeller"},
      {"pbm: pbm_small.yaml\n", "beyond the grid's last pivot"},
      {"pbm: pbm.yaml\nsafety: {max_overlap_ratio: 5}\n", "safety.max_overlap_ratio"},
      {"pbm: pbm.yaml\nsafety: {max_overlap: 1.0}\n", "safety.max_overlap"},
  };
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const std::string cfg = t::write_file(c.dir + "/bad" + std::to_string(k) + ".yaml", base + cases[k].first);
    const std::string out = c.dir + "/out" + std::to_string(k) + ".txt", run = c.dir + "/r" + std::to_string(k);
    EXPECT_EQ(t::run_program({"couple", cfg, "--out", run, "--quiet"}, out), 2) << cases[k].first << t::slurp(out);
    EXPECT_NE(t::slurp(out).find(cases[k].second), std::string::npos) << cases[k].first << t::slurp(out);
    EXPECT_FALSE(std::filesystem::exists(run + "/couple.h5")) << cases[k].first;
  }
  // Granules carrying liquid cannot be told apart by a kernel that lets every collision coalesce.
  const std::string pairs = t::write_file(c.dir + "/pairs.yaml", "scene: scene.yaml\nkernel: all\ncoalescing_pairs: liquid\npbm: pbm.yaml\n");
  EXPECT_EQ(t::run_program({"couple", pairs, "--out", c.dir + "/pairs", "--quiet"}, c.dir + "/pairs.txt"), 2) << t::slurp(c.dir + "/pairs.txt");
  EXPECT_NE(t::slurp(c.dir + "/pairs.txt").find("coalescing_pairs"), std::string::npos) << t::slurp(c.dir + "/pairs.txt");
  EXPECT_FALSE(std::filesystem::exists(c.dir + "/pairs/couple.h5"));
  // The couple file's safety section replaces the scene's: a speed limit below what the cup's falling
  // particles reach stops the DEM (exit 3, the limit named), which the scene's own 50 m/s never does.
  const std::string slow = t::write_file(c.dir + "/slow.yaml", base + "pbm: pbm.yaml\nsafety: {max_speed: 0.01}\n");
  EXPECT_EQ(t::run_program({"couple", slow, "--out", c.dir + "/slow", "--quiet"}, c.dir + "/slow.txt"), 3) << t::slurp(c.dir + "/slow.txt");
  EXPECT_NE(t::slurp(c.dir + "/slow.txt").find("safety.max_speed = 0.01"), std::string::npos) << t::slurp(c.dir + "/slow.txt");
}

TEST(ProcessSchedule, TheSprayStartsAndStopsAtItsTimesAndIsCountedOnce) {
  // configs/pbm-wet-two-compartment.yaml with the spray zone sprayed from 1 s to 3 s of a 5 s run: a root
  // at each switch (the trigger times are the schedule's), nothing sprayed before 1 s, and the liquid
  // sprayed by the end is rate x 2 s exactly (to the solver's tolerance), with the liquid balance closed.
  namespace t = granulate::test;
  const std::string d = t::cli_dir("schedule");
  std::string cfg = t::slurp(std::string(GRANULATE_SOURCE_DIR) + "/configs/pbm-wet-two-compartment.yaml");
  auto put = [&](const std::string& from, const std::string& to) {
    const std::size_t at = cfg.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    cfg.replace(at, from.size(), to);
  };
  put("    spray_rate: 4.567e-6\n", "    spray_rate: 4.567e-6\n    spray_start: 1.0\n    spray_stop: 3.0\n");
  put("end_time: 42", "end_time: 5");
  put("output_interval: 2", "output_interval: 0.5");
  put("triggers: {liquid_content_change: 0.25}", "triggers: {liquid_content_change: 0.5}");
  const std::string path = t::write_file(d + "/s.yaml", cfg);
  ASSERT_EQ(t::run_program({"pbm", path, "--out", d + "/r"}, d + "/out.txt"), 0) << t::slurp(d + "/out.txt");
  H5::H5File f(d + "/r/pbm.h5", H5F_ACC_RDONLY);
  auto read = [&](const char* name) {
    H5::DataSet ds = f.openDataSet(name);
    std::vector<double> v(std::size_t(ds.getSpace().getSimpleExtentNpoints()));
    if (!v.empty()) ds.read(v.data(), H5::PredType::NATIVE_DOUBLE);
    return v;
  };
  const auto times = read("/times"), sprayed = read("/mass_balance/liquid_sprayed"), trig = read("/trigger_times"),
             err = read("/mass_balance/liquid_relative_error");
  ASSERT_EQ(times.size(), 11u);
  std::vector<double> events;
  for (double x : trig)
    if (std::fabs(x - 1.0) < 1e-6 || std::fabs(x - 3.0) < 1e-6) events.push_back(x);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_NEAR(events[0], 1.0, 1e-9);
  EXPECT_NEAR(events[1], 3.0, 1e-9);
  for (std::size_t k = 0; k < times.size(); ++k) {
    const double expect = 4.567e-6 * std::clamp(times[k] - 1.0, 0.0, 2.0);
    EXPECT_NEAR(sprayed[k], expect, 1e-6 * 4.567e-6 * 2) << "t = " << times[k];
  }
  double worst = 0;
  for (std::size_t k = 1; k < err.size(); ++k) worst = std::max(worst, std::fabs(err[k]));
  std::printf("measured: spray switched at t = %.10f and %.10f s; sprayed by 5 s %.6e m^3 (rate x 2 s = %.6e); liquid balance %.2e\n",
              events[0], events[1], sprayed.back(), 4.567e-6 * 2, worst);
  EXPECT_LT(worst, 10 * 1e-6);
  // A clock trigger firing more often than max_outputs allows is refused (it would never end).
  std::string fast = cfg;
  fast.replace(fast.find("triggers: {liquid_content_change: 0.5}"), 38, "triggers: {interval: 1.0e-12}");
  const std::string fast_path = t::write_file(d + "/fast.yaml", fast);
  EXPECT_EQ(t::run_program({"pbm", fast_path, "--out", d + "/f"}, d + "/f.txt"), 2);
  EXPECT_NE(t::slurp(d + "/f.txt").find("triggers.interval"), std::string::npos) << t::slurp(d + "/f.txt");
  // A stop before the start is refused with its key.
  cfg.replace(cfg.find("spray_stop: 3.0"), 15, "spray_stop: 0.5");
  const std::string bad = t::write_file(d + "/bad.yaml", cfg);
  EXPECT_EQ(t::run_program({"pbm", bad, "--out", d + "/b"}, d + "/b.txt"), 2);
  EXPECT_NE(t::slurp(d + "/b.txt").find("spray_stop"), std::string::npos) << t::slurp(d + "/b.txt");
}
