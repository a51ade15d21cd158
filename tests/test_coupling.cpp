// The coupling's DEM statistics: compartments as pure functions, exchange counted on scripted
// trajectories, and the collision frequency against Enskog's kinetic theory of a dilute hard-sphere gas.
#include <gtest/gtest.h>

#include <H5Cpp.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <omp.h>

#include <random>
#include <sstream>

#include "cli_helpers.hpp"
#include "granulate/coupling/compartments.hpp"
#include "granulate/coupling/granules.hpp"
#include "granulate/coupling/rates.hpp"
#include "granulate/coupling/replay.hpp"
#include "granulate/coupling/statistics.hpp"
#include "granulate/dem/setup.hpp"
#include "granulate/dem/window.hpp"
#include "helpers.hpp"

using namespace granulate;
using namespace granulate::coupling;
using namespace granulate::dem;
using namespace granulate::dem::test;

TEST(Compartments, BandsKeepTheSideAndFirstEvaluationsTakeTheBoundary) {
  // Height zone: cut 10 mm, band 1 mm.
  EXPECT_EQ(zone_by_height(0.0125, 0.01, 0.001, 0), 1);   // above the band: in, whatever before
  EXPECT_EQ(zone_by_height(0.0085, 0.01, 0.001, 1), 0);   // below the band: out
  EXPECT_EQ(zone_by_height(0.0105, 0.01, 0.001, 0), 0);   // in the band: keeps its side
  EXPECT_EQ(zone_by_height(0.0095, 0.01, 0.001, 1), 1);
  EXPECT_EQ(zone_by_height(0.0105, 0.01, 0.001, -1), 1);  // first evaluation: the boundary itself
  EXPECT_EQ(zone_by_height(0.0095, 0.01, 0.001, -1), 0);
  // A granule rattling within the band never changes compartment.
  int k = 1;
  int changes = 0;
  for (int s = 0; s < 1000; ++s) {
    const int nk = zone_by_height(0.01 + 0.0009 * std::sin(0.37 * s), 0.01, 0.001, k);
    changes += nk != k;
    k = nk;
  }
  EXPECT_EQ(changes, 0);
  // Box zone: depth inside the box against a shell of half-width band.
  const Vec3 lo{0, 0, 0}, hi{0.02, 0.02, 0.02};
  EXPECT_EQ(zone_by_box({0.01, 0.01, 0.01}, lo, hi, 0.001, 0), 1);
  EXPECT_EQ(zone_by_box({0.01, 0.01, 0.0205}, lo, hi, 0.001, 1), 1);  // 0.5 mm outside: in the band
  EXPECT_EQ(zone_by_box({0.01, 0.01, 0.0215}, lo, hi, 0.001, 1), 0);
  EXPECT_EQ(zone_by_box({0.01, 0.0195, 0.01}, lo, hi, 0.001, 0), 0);  // 0.5 mm inside: in the band
  // Annulus 30..60 mm, z 0..80 mm, band 1 mm.
  EXPECT_EQ(zone_by_annulus({0.045, 0, 0.01}, 0.03, 0.06, 0, 0.08, 0.001, 0), 1);
  EXPECT_EQ(zone_by_annulus({0, 0.02, 0.01}, 0.03, 0.06, 0, 0.08, 0.001, 1), 0);
  EXPECT_EQ(zone_by_annulus({0.0295, 0, 0.01}, 0.03, 0.06, 0, 0.08, 0.001, 1), 1);  // in the band: keeps its side
  // Viscosity: relative band, dry granules always out.
  EXPECT_EQ(zone_by_viscosity(0.021, 0.02, 0.1, 0), 0);
  EXPECT_EQ(zone_by_viscosity(0.023, 0.02, 0.1, 0), 1);
  EXPECT_EQ(zone_by_viscosity(0.019, 0.02, 0.1, 1), 1);
  EXPECT_EQ(zone_by_viscosity(0.0, 0.02, 0.1, 1), 0);
  // Quantile (nearest rank) and the size classes.
  EXPECT_EQ(height_quantile({5, 1, 4, 2, 3}, 0.99), 5);
  EXPECT_EQ(height_quantile({5, 1, 4, 2, 3}, 0.5), 3);
  ClassesConfig cl;
  cl.v_min = 1e-9;
  cl.ratio = 2;
  cl.count = 4;
  EXPECT_EQ(size_class(0.99e-9, cl), -1);
  EXPECT_EQ(size_class(1e-9, cl), 0);
  EXPECT_EQ(size_class(2e-9, cl), 1);
  EXPECT_EQ(size_class(7.99e-9, cl), 2);
  EXPECT_EQ(size_class(15.9e-9, cl), 3);
  EXPECT_EQ(size_class(16e-9, cl), -1);
}

TEST(Compartments, LayersAndTheSprayFootprintAsPureFunctions) {
  // One cut with a symmetric band is `banded`, for every value and previous side.
  const double cut = 0.01, band = 0.001, lo = cut - band, hi = cut + band;
  int mismatches = 0;
  for (int q = 0; q <= 400; ++q)
    for (int prev = -1; prev <= 1; ++prev) {
      const double z = 0.005 + 1e-5 * q;
      mismatches += layered(z, &cut, &lo, &hi, 1, prev) != banded(z, cut, band, prev);
    }
  EXPECT_EQ(mismatches, 0);
  // Three layers, cuts at 10 and 20 mm with 1 mm bands.
  const double cuts[2] = {0.01, 0.02}, los[2] = {0.009, 0.019}, his[2] = {0.011, 0.021};
  EXPECT_EQ(layered(0.005, cuts, los, his, 2, -1), 0);
  EXPECT_EQ(layered(0.015, cuts, los, his, 2, -1), 1);
  EXPECT_EQ(layered(0.025, cuts, los, his, 2, -1), 2);
  EXPECT_EQ(layered(0.0205, cuts, los, his, 2, 1), 1);   // in the upper band of layer 1: stays
  EXPECT_EQ(layered(0.0195, cuts, los, his, 2, 2), 2);   // in the lower band of layer 2: stays
  EXPECT_EQ(layered(0.0095, cuts, los, his, 2, 1), 1);   // in the lower band of layer 1: stays
  EXPECT_EQ(layered(0.0215, cuts, los, his, 2, 1), 2);   // past the band: moves up
  EXPECT_EQ(layered(0.025, cuts, los, his, 2, 0), 2);    // a jump over a whole layer lands in the right one
  EXPECT_EQ(layered(0.0085, cuts, los, his, 2, 2), 0);
  // Spray cone: nozzle at 75 mm pointing down, disc 4 mm, half angle 15 deg. At 45 mm below it the cone's
  // radius is 4 + 45 tan 15 = 16.058 mm; a point 10 mm off the axis there is 6.058 mm inside.
  const SprayCone cone{{0.045, 0, 0.075}, {0, 0, -1}, 0.004, 15 * M_PI / 180};
  EXPECT_NEAR(cone_depth({0.055, 0, 0.03}, cone), 0.004 + 0.045 * std::tan(15 * M_PI / 180) - 0.01, 1e-15);
  EXPECT_LT(cone_depth({0.045, 0, 0.08}, cone), 0);  // behind the nozzle
  EXPECT_LT(cone_depth({0.0, 0, 0.03}, cone), 0);    // 45 mm off the axis
  // Footprint: inside the cone and above the cut (z >= 25 mm), with a 1 mm shell of hysteresis.
  const std::vector<SprayCone> cones{cone};
  EXPECT_EQ(zone_by_spray({0.05, 0, 0.03}, cones, 0.025, 0.001, -1), 1);
  EXPECT_EQ(zone_by_spray({0.05, 0, 0.02}, cones, 0.025, 0.001, -1), 0);   // under the cone, below the cut
  EXPECT_EQ(zone_by_spray({0.0, 0, 0.03}, cones, 0.025, 0.001, -1), 0);    // above the cut, outside the cone
  EXPECT_EQ(zone_by_spray({0.05, 0, 0.0245}, cones, 0.025, 0.001, 1), 1);  // in the shell: keeps its side
  // Two nozzles: the union of their cones.
  const std::vector<SprayCone> two{cone, SprayCone{{-0.045, 0, 0.075}, {0, 0, -1}, 0.004, 15 * M_PI / 180}};
  EXPECT_EQ(zone_by_spray({-0.05, 0, 0.03}, two, 0.025, 0.001, -1), 1);
}

TEST(CouplingStatistics, ExchangeBetweenThreeLayersOnScriptedTrajectoriesIsExact) {
  // Twelve particles far apart, no gravity, moving up at 0.2 m/s through three layers (cuts at 0.4 and 0.8
  // of the bed height, measured when the window opens: the highest centre, nearest rank of 12). Every
  // transition, by pair of layers, and each layer's window-mean population are counted here from the
  // same step times.
  SceneConfig c = basic_scene();
  const double v = 0.2, dt = 1e-4, z0 = 0.004;
  for (int k = 0; k < 12; ++k) add_particle(c, {0.01 * k, 0, z0 + 0.0025 * k}, {0, 0, v});
  System s = build(c, dt);
  CouplingConfig cc;
  cc.compartments.zone.cuts = {0.4, 0.8};
  cc.compartments.hysteresis = 0;
  cc.classes.v_min = 1e-9;
  cc.classes.count = 4;
  cc.window.start = 0;
  cc.window.length = 0.05;
  cc.sample_interval = 1;
  cc.evaluation_interval = 1;
  KernelStatistics st(cc, s, "", false, 0);
  ASSERT_EQ(st.compartments(), 3u);
  run_until(s, 0.0500001, {&st});
  ASSERT_EQ(st.windows().size(), 1u);
  const WindowStats& w = st.windows()[0];
  ASSERT_EQ(w.compartments, 3u);
  // The window opens after step 1: bed height = the top particle then.
  const double H = z0 + 0.0025 * 11 + v * dt, c1 = 0.4 * H, c2 = 0.8 * H;
  auto layer = [&](double z) { return z >= c2 ? 2 : z >= c1 ? 1 : 0; };
  double trans[9] = {}, inside[3] = {};
  long long steps = 0;
  for (long long n = 2; n * dt <= 0.05 + 0.5 * dt; ++n, ++steps)
    for (int k = 0; k < 12; ++k) {
      const double z = z0 + 0.0025 * k + v * (double(n) * dt), z_prev = z - v * dt;
      const int a = layer(z_prev), b = layer(z);
      inside[b] += 1;
      if (a != b) trans[a * 3 + b] += 1;
    }
  EXPECT_EQ(w.steps, steps);
  double total = 0;
  for (int q = 0; q < 9; ++q) {
    EXPECT_EQ(w.transitions[std::size_t(q)], trans[q]) << "transition " << q / 3 << " -> " << q % 3;
    total += trans[q];
  }
  EXPECT_GT(trans[0 * 3 + 1], 0);
  EXPECT_GT(trans[1 * 3 + 2], 0);
  const double T = w.end - w.start;
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(w.comp[std::size_t(k)].number, inside[k] / double(steps), 1e-12);
  const double n1 = inside[1] / double(steps);
  EXPECT_NEAR(w.exchange[1 * 3 + 2], trans[1 * 3 + 2] / T / n1, 1e-9 * trans[1 * 3 + 2] / T / n1);
  std::printf("measured: three layers, transitions 0->1 %g, 1->2 %g (independent count %g, %g), %g in all\n", w.transitions[1],
              w.transitions[5], trans[1], trans[5], total);
}

TEST(CouplingStatistics, ExchangeOnScriptedTrajectoriesIsExact) {
  // Ten particles far apart, no gravity, moving up at 0.1 m/s out of a box zone whose top is at 20 mm,
  // from heights 15.55..20.05 mm: particle k leaves in the middle of a known step. Transitions and the window-mean population
  // of the zone are counted here independently from the same step times.
  SceneConfig c = basic_scene();
  const double v = 0.1, top = 0.02, dt = 1e-4;
  for (int k = 0; k < 10; ++k) add_particle(c, {0.01 * k, 0, 0.01555 + 0.0005 * k}, {0, 0, v});
  System s = build(c, dt);
  CouplingConfig cc;
  cc.compartments.zone.box = BoxRegion{{-1, -1, 0}, {1, 1, top}};
  cc.compartments.hysteresis = 0;
  cc.classes.v_min = 1e-9;
  cc.classes.count = 4;
  cc.window.start = 0;
  cc.window.length = 0.05;
  cc.sample_interval = 1;      // the population every step, as counted below
  cc.evaluation_interval = 1;  // and the membership
  KernelStatistics st(cc, s, "", false, 0);
  run_until(s, 0.0500001, {&st});
  ASSERT_EQ(st.windows().size(), 1u);
  const WindowStats& w = st.windows()[0];
  // Independent count: the window opens after step 1 (membership evaluated there) and takes steps 2..N.
  double inside = 0, left = 0;
  long long steps = 0;
  for (long long n = 2; n * dt <= 0.05 + 0.5 * dt; ++n, ++steps)
    for (int k = 0; k < 10; ++k) {
      const double z = 0.01555 + 0.0005 * k + v * (double(n) * dt);
      const double z_prev = z - v * dt;
      const bool in = top - z >= 0, was = top - z_prev >= 0;
      inside += in;
      left += was && !in;
    }
  EXPECT_EQ(w.steps, steps);
  EXPECT_EQ(w.transitions[1 * 2 + 0], left);
  EXPECT_EQ(w.transitions[0 * 2 + 1], 0);
  const double T = w.end - w.start, n1 = inside / double(steps);
  EXPECT_NEAR(w.comp[1].number, n1, 1e-12);
  EXPECT_NEAR(w.exchange[1 * 2 + 0], left / T / n1, 1e-9 * left / T / n1);
  std::printf("measured: %g transitions out of the zone, exchange %.6f 1/s (independent count %.6f)\n", w.transitions[2],
              w.exchange[2], left / T / n1);
}

namespace {
/// A dilute gas of elastic, frictionless spheres in a closed box without gravity, Maxwellian velocities.
struct GasRun {
  double C = 0, C_err = 0, expected = 0, n = 0, kT_m = 0, collisions = 0;
  double beta = 0, beta_err = 0;  // the compartment's, with V_c = the cube (see below), m^3/s
  double g0 = 0;                  // Carnahan-Starling at the bulk solid fraction
};

/// N spheres in a cube of side L (0: the side that gives 5 % solids with 500).
GasRun gas(unsigned seed, double dt = 1.5e-6, int N = 500, double L = 0) {
  const double r = 1e-3, d = 2 * r, sigma = 3.0;  // sigma: m/s per velocity component
  const double vp = 4.0 / 3.0 * M_PI * r * r * r;
  if (L <= 0) L = std::cbrt(500 * vp / 0.05);
  SceneConfig c = basic_scene(1.0, 0.0, 0.0);
  c.materials[0].shear_modulus = 1e9;
  c.simulation.seed = seed;
  for (const auto& [p, nrm] : {std::pair{Vec3{0, 0, 0}, Vec3{1, 0, 0}}, std::pair{Vec3{L, 0, 0}, Vec3{-1, 0, 0}},
                               std::pair{Vec3{0, 0, 0}, Vec3{0, 1, 0}}, std::pair{Vec3{0, L, 0}, Vec3{0, -1, 0}},
                               std::pair{Vec3{0, 0, 0}, Vec3{0, 0, 1}}, std::pair{Vec3{0, 0, L}, Vec3{0, 0, -1}}}) {
    WallConfig w;
    w.plane = PlaneWallConfig{p, nrm};
    c.walls.push_back(w);
  }
  InsertConfig ins;
  ins.material = "glass";
  ins.count = N;
  ins.region.box = BoxRegion{{0, 0, 0}, {L, L, L}};
  c.particles.insert.push_back(ins);
  System s = build(c, dt);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, sigma);
  for (auto& v : s.p.v) v = {g(rng), g(rng), g(rng)};
  // Let the gas forget its start (a few collision times), then count in the bulk: a central cube two
  // diameters away from where the centres can reach the walls.
  run_until(s, 0.005, {});
  const double margin = r + 2 * d, a = L - 2 * margin;
  CouplingConfig cc;
  cc.compartments.zone.box = BoxRegion{{margin, margin, margin}, {L - margin, L - margin, L - margin}};
  cc.compartments.hysteresis = 0;
  cc.classes.v_min = 0.9 * vp;
  cc.classes.ratio = 2;
  cc.classes.count = 1;
  cc.window.start = 0;
  cc.window.length = 0.035;
  cc.window.batches = 10;
  cc.separation_time = 0;
  cc.solid_fraction = 1;
  KernelStatistics st(cc, s, "", false, 0);
  // Temperature from the same steps: kT/m = <c^2>/3 over the particles, sampled every 50 steps.
  struct Temp : StepObserver {
    double sum = 0;
    long long n = 0, k = 0;
    bool after_step(System& sy) override {
      if (++k % 50) return true;
      double c2 = 0;
      for (const auto& v : sy.p.v) c2 += norm2(v);
      sum += c2 / double(sy.p.size()) / 3;
      ++n;
      return true;
    }
  } temp;
  run_until(s, s.time + cc.window.length + 0.5 * s.dt, {&st, &temp});
  EXPECT_EQ(st.windows().size(), 1u);
  const WindowStats& w = st.windows().at(0);
  GasRun out;
  out.C = w.comp[1].C[0];
  out.C_err = w.comp[1].C_err[0];
  out.collisions = w.comp[1].collisions[0];
  out.n = w.comp[1].N_mean[0] / (a * a * a);
  out.kT_m = temp.sum / double(temp.n);
  // Enskog: Z = 2 n^2 d^2 g0 sqrt(pi kT / m) collisions per unit volume and time, g0 Carnahan-Starling at
  // the bulk solid fraction. Counted: pairs with both centres in the cube; at contact their separation is
  // d along an isotropic direction w, so the midpoints lie in a box of sides a - d |w_k|: the volume is
  // the average of prod_k (a - d |w_k|) over the sphere (quadrature below).
  const double phib = out.n * vp, g0 = (1 - phib / 2) / std::pow(1 - phib, 3);
  const double Z = 2 * out.n * out.n * d * d * g0 * std::sqrt(M_PI * out.kT_m);
  double Veff = 0, wsum = 0;
  const int nt = 400, np = 400;
  for (int i = 0; i < nt; ++i) {
    const double ct = -1 + (i + 0.5) * 2.0 / nt, st2 = std::sqrt(1 - ct * ct);  // uniform in cos(theta)
    for (int j = 0; j < np; ++j) {
      const double ph = (j + 0.5) * 2 * M_PI / np;
      Veff += (a - d * std::fabs(st2 * std::cos(ph))) * (a - d * std::fabs(st2 * std::sin(ph))) * (a - d * std::fabs(ct));
      wsum += 1;
    }
  }
  Veff /= wsum;
  out.expected = Z * Veff;
  out.g0 = g0;
  // beta = C V_c / <N (N - 1)/2> with V_c = solid volume / solid_fraction (1 here): rescaled to the cube's
  // volume a^3, the compartment volume of a gas.
  const double to_cube = a * a * a * cc.solid_fraction / w.comp[1].solid_volume;
  out.beta = w.comp[1].beta[0] * to_cube;
  out.beta_err = w.comp[1].beta_err[0] * to_cube;
  return out;
}
}  // namespace

TEST(CouplingStatistics, CollisionFrequencyOfADiluteGasIsEnskogs) {
  // Tolerance 5 %: the statistical error of one run is ~1.5 % (about 4,000 collisions); the soft contacts
  // last ~2 % of a free flight. The reported batch-means errors are checked against the spread of the
  // five seeds with a chi-square test (4 degrees of freedom, 99 % interval [0.21, 14.9]).
  std::vector<GasRun> runs;
  for (unsigned seed : {1u, 2u, 3u, 4u, 5u}) runs.push_back(gas(seed));
  double mean = 0;
  for (const auto& g : runs) mean += g.C / g.expected / double(runs.size());
  double chi2 = 0;
  for (const auto& g : runs) {
    const double ratio = g.C / g.expected;
    std::printf("measured: C = %.1f +- %.1f 1/s (%.0f collisions), Enskog %.1f 1/s, ratio %.4f (n = %.4g 1/m^3, kT/m = %.4f m^2/s^2)\n", g.C,
                g.C_err, g.collisions, g.expected, ratio, g.n, g.kT_m);
    EXPECT_NEAR(ratio, 1.0, 0.05);
    chi2 += std::pow((g.C - mean * g.expected) / g.C_err, 2);
  }
  std::printf("measured: mean ratio %.4f over 5 seeds, chi-square of the reported errors %.2f (4 degrees of freedom)\n", mean, chi2);
  EXPECT_NEAR(mean, 1.0, 0.03);
  EXPECT_GT(chi2, 0.21);
  EXPECT_LT(chi2, 14.9);
}

TEST(CouplingStatistics, TwoFillLevelsOfTheSameBoxGiveTheSameBetaBeyondExcludedVolume) {
  // beta is a rate constant: per pair and per volume it must not depend on how many granules share the
  // compartment. The same box at 2.5 % and 5 % solids (250 and 500 spheres, same temperature), three seeds
  // each: beta = C V / <N (N - 1) / 2> with V the counting cube's volume. Kinetic theory leaves one real
  // dependence on the fill, the contact value g0 of the pair distribution (excluded volume: Carnahan-Starling
  // 1.07 at 2.5 %, 1.14 at 5 %), and sqrt(kT) (equal here by construction): beta / (g0 sqrt(kT/m)) must
  // agree within 3 standard errors (the batch-means errors of beta, combined over the seeds).
  const double L = std::cbrt(500 * 4.0 / 3.0 * M_PI * 1e-9 / 0.05);
  struct Level {
    double b = 0, b_err2 = 0, raw = 0, raw_err2 = 0, g0 = 0;
  };
  auto level = [&](int N) {
    Level out;
    const unsigned seeds[3] = {11u, 12u, 13u};
    for (unsigned seed : seeds) {
      const GasRun g = gas(seed, 1.5e-6, N, L);
      const double scale = 1 / (g.g0 * std::sqrt(g.kT_m));
      out.b += g.beta * scale / 3;
      out.b_err2 += std::pow(g.beta_err * scale / 3, 2);
      out.raw += g.beta / 3;
      out.raw_err2 += std::pow(g.beta_err / 3, 2);
      out.g0 += g.g0 / 3;
    }
    return out;
  };
  const Level lo = level(250), hi = level(500);
  const double ratio = hi.b / lo.b, err = ratio * std::sqrt(hi.b_err2 / (hi.b * hi.b) + lo.b_err2 / (lo.b * lo.b));
  const double raw = hi.raw / lo.raw, raw_err = raw * std::sqrt(hi.raw_err2 / (hi.raw * hi.raw) + lo.raw_err2 / (lo.raw * lo.raw));
  std::printf("measured: beta(5 %%) / beta(2.5 %%) = %.4f +- %.4f as counted (g0 ratio %.4f); after g0 sqrt(kT/m): %.4f +- %.4f\n", raw,
              raw_err, hi.g0 / lo.g0, ratio, err);
  EXPECT_NEAR(ratio, 1.0, 3 * err);
  EXPECT_LT(err, 0.05);  // the test can tell a 15 % dependence on the fill apart from none
}

TEST(CouplingStatistics, ARunWithACouplingSectionWritesKernelsFile) {
  const std::string d = granulate::test::cli_dir("coupling_run");
  std::string scene = granulate::test::box_scene("0.2", 300, "0.05");
  scene += "coupling:\n  classes: {v_min: 1.0e-8, ratio: 2, count: 8}\n  window: {start: 0.1, length: 0.05, batches: 5}\n";
  const std::string cfg = granulate::test::write_file(d + "/s.yaml", scene);
  ASSERT_EQ(granulate::test::run_program({"run", cfg, "--out", d + "/r", "--quiet"}, d + "/r.txt"), 0) << granulate::test::slurp(d + "/r.txt");
  H5::H5File f(d + "/r/kernels.h5", H5F_ACC_RDONLY);
  H5::Group ws = f.openGroup("/windows");
  ASSERT_EQ(ws.getNumObjs(), 2u);  // [0.1, 0.15], [0.15, 0.2]
  H5::Group w = ws.openGroup("w00000");
  double start = 0, end = 0;
  w.openAttribute("start").read(H5::PredType::NATIVE_DOUBLE, &start);
  w.openAttribute("end").read(H5::PredType::NATIVE_DOUBLE, &end);
  EXPECT_NEAR(start, 0.1, 1e-9);
  EXPECT_NEAR(end, 0.15, 1e-9);
  auto read = [&](const std::string& ds) {
    H5::DataSet x = w.openDataSet(ds);
    std::vector<double> v(std::size_t(x.getSpace().getSimpleExtentNpoints()));
    x.read(v.data(), H5::PredType::NATIVE_DOUBLE);
    return v;
  };
  // beta_ij = C_ij V_c / <N_i N_j> (i != j), 2 C_ii V_c / <N_i (N_i - 1)>: the file's numbers agree.
  const auto C = read("c0/C"), beta = read("c0/beta"), NN = read("c0/NN_mean");
  double V = 0;
  w.openGroup("c0").openAttribute("volume").read(H5::PredType::NATIVE_DOUBLE, &V);
  ASSERT_EQ(C.size(), 64u);
  double collisions = 0;
  for (double x : read("c0/collisions")) collisions += x;
  EXPECT_GT(collisions, 0);
  for (std::size_t q = 0; q < 64; ++q)
    if (NN[q] > 0) {
      EXPECT_NEAR(beta[q], (q / 8 == q % 8 ? 2 : 1) * C[q] * V / NN[q], 1e-12 * std::fabs(beta[q]));
    }
}

TEST(CouplingStatistics, SeveralCompartmentDefinitionsAreMeasuredInOneRun) {
  // The first definition (upper 30 %) at the root of kernels.h5, two more from coupling.compare (a dry
  // scene: three height layers, and a box). The partition does not change
  // what is counted: the granules (sum of the compartments' populations) and the collisions (within the
  // compartments plus across them) are the same in every definition, window by window.
  const std::string d = granulate::test::cli_dir("coupling_compare");
  std::string scene = granulate::test::box_scene("0.2", 300, "0.05");
  scene += "coupling:\n  classes: {v_min: 1.0e-8, ratio: 2, count: 4}\n  window: {start: 0.1, length: 0.05, batches: 5}\n"
           "  compare:\n    - {name: layers, zone: {cuts: [0.35, 0.7]}}\n"
           "    - {name: corner, zone: {box: {min: [0, 0, 0], max: [0.025, 0.025, 0.1]}}}\n";
  const std::string cfg = granulate::test::write_file(d + "/s.yaml", scene);
  ASSERT_EQ(granulate::test::run_program({"run", cfg, "--out", d + "/r", "--quiet"}, d + "/r.txt"), 0) << granulate::test::slurp(d + "/r.txt");
  H5::H5File f(d + "/r/kernels.h5", H5F_ACC_RDONLY);
  auto attr_ll = [](const H5::Group& g, const char* name) {
    long long v = 0;
    g.openAttribute(name).read(H5::PredType::NATIVE_LLONG, &v);
    return v;
  };
  auto vec = [](const H5::Group& g, const std::string& ds) {
    H5::DataSet x = g.openDataSet(ds);
    std::vector<double> v(std::size_t(x.getSpace().getSimpleExtentNpoints()));
    x.read(v.data(), H5::PredType::NATIVE_DOUBLE);
    return v;
  };
  struct Totals {
    double number = 0, collisions = 0;
  };
  auto totals = [&](const std::string& root, std::size_t nc, int window) {
    char wn[32];
    std::snprintf(wn, sizeof wn, "w%05d", window);
    H5::Group w = f.openGroup(root + "/windows/" + wn);
    Totals t;
    for (std::size_t k = 0; k < nc; ++k) {
      char cn[32];
      std::snprintf(cn, sizeof cn, "c%zu", k);
      H5::Group c = w.openGroup(cn);
      double num = 0;
      c.openAttribute("number").read(H5::PredType::NATIVE_DOUBLE, &num);
      t.number += num;
      const auto col = vec(c, "collisions");
      for (std::size_t a = 0; a < 4; ++a)
        for (std::size_t b = a; b < 4; ++b) t.collisions += col[a * 4 + b];
    }
    const auto cross = vec(w, "cross_collisions");
    for (std::size_t a = 0; a < 4; ++a)
      for (std::size_t b = a; b < 4; ++b) t.collisions += cross[a * 4 + b];
    return t;
  };
  EXPECT_EQ(attr_ll(f.openGroup("/"), "compartments"), 2);
  EXPECT_EQ(attr_ll(f.openGroup("/partitions/layers"), "compartments"), 3);
  EXPECT_EQ(attr_ll(f.openGroup("/partitions/corner"), "compartments"), 2);
  ASSERT_EQ(f.openGroup("/partitions/layers/windows").getNumObjs(), 2u);
  for (int w = 0; w < 2; ++w) {
    const Totals a = totals("", 2, w), b = totals("/partitions/layers", 3, w), c = totals("/partitions/corner", 2, w);
    EXPECT_GT(a.collisions, 100);
    EXPECT_NEAR(b.number, a.number, 1e-9 * a.number);
    EXPECT_NEAR(c.number, a.number, 1e-9 * a.number);
    EXPECT_EQ(b.collisions, a.collisions);
    EXPECT_EQ(c.collisions, a.collisions);
    std::printf("measured: window %d: %g granules, %g collisions in each of the three definitions\n", w, a.number, a.collisions);
  }
  // export-kernel picks a definition by name and a compartment of it; a compartment it lacks is refused.
  using granulate::test::run_program;
  EXPECT_EQ(run_program({"export-kernel", d + "/r", "--partition", "layers", "--compartment", "2", "--out", d + "/k.json"}, d + "/e.txt"), 0)
      << granulate::test::slurp(d + "/e.txt");
  EXPECT_NE(granulate::test::slurp(d + "/k.json").find("\"compartments\": 3"), std::string::npos);
  EXPECT_EQ(run_program({"export-kernel", d + "/r", "--partition", "corner", "--compartment", "2", "--out", d + "/k2.json"}, d + "/e2.txt"), 2);
  EXPECT_NE(granulate::test::slurp(d + "/e2.txt").find("expected 0 to 1"), std::string::npos) << granulate::test::slurp(d + "/e2.txt");
  EXPECT_EQ(run_program({"export-kernel", d + "/r", "--partition", "nope", "--out", d + "/k3.json"}, d + "/e3.txt"), 2);
  EXPECT_NE(granulate::test::slurp(d + "/e3.txt").find("corner, layers"), std::string::npos) << granulate::test::slurp(d + "/e3.txt");
  // Bad definitions are configuration errors with their key.
  std::string bad = granulate::test::box_scene("0.2", 300, "0.05") +
                    "coupling:\n  compare:\n    - {name: a, zone: {cuts: [0.7, 0.35]}}\n    - {name: a, mode: dynamic}\n";
  const std::string bcfg = granulate::test::write_file(d + "/bad.yaml", bad);
  EXPECT_EQ(run_program({"check", bcfg}, d + "/b.txt"), 2);
  const std::string msg = granulate::test::slurp(d + "/b.txt");
  EXPECT_NE(msg.find("coupling.compare[0].zone.cuts"), std::string::npos) << msg;
  EXPECT_NE(msg.find("coupling.compare[1].name"), std::string::npos) << msg;
  EXPECT_NE(msg.find("coupling.compare[1].mode"), std::string::npos) << msg;
}

TEST(CouplingStatistics, ExportedKernelsMatchTheRunAndRoundTripThroughGranulatePbm) {
  using namespace granulate::test;
  const std::string d = cli_dir("coupling_export");
  std::string scene = box_scene("0.2", 300, "0.05");
  scene += "coupling:\n  classes: {v_min: 1.0e-8, ratio: 2, count: 8}\n  window: {start: 0.1, length: 0.05, batches: 5}\n";
  const std::string cfg = write_file(d + "/s.yaml", scene);
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/r", "--quiet"}, d + "/r.txt"), 0) << slurp(d + "/r.txt");
  const std::string run = d + "/r";
  for (const char* f : {"w0.csv", "w0.json", "w0.h5", "mean.csv"}) {
    const std::string w = std::string(f).starts_with("mean") ? "mean" : "0";
    ASSERT_EQ(run_program({"export-kernel", run, "--window", w, "--out", d + "/" + f}, d + "/e.txt"), 0) << slurp(d + "/e.txt");
  }
  // The CSV holds window 0's beta of compartment 0 to all 17 digits.
  H5::H5File k(run + "/kernels.h5", H5F_ACC_RDONLY);
  auto read = [&](const std::string& ds) {
    H5::DataSet x = k.openDataSet(ds);
    std::vector<double> v(std::size_t(x.getSpace().getSimpleExtentNpoints()));
    x.read(v.data(), H5::PredType::NATIVE_DOUBLE);
    return v;
  };
  auto csv = [&](const std::string& path) {
    std::vector<double> v;
    std::istringstream in(slurp(path));
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream ls(line);
      std::string cell;
      while (std::getline(ls, cell, ',')) v.push_back(std::stod(cell));
    }
    return v;
  };
  const auto b0 = read("/windows/w00000/c0/beta"), e0 = csv(d + "/w0.csv");
  ASSERT_EQ(e0.size(), 64u);
  for (std::size_t q = 0; q < 64; ++q) EXPECT_EQ(e0[q], b0[q]) << q;
  EXPECT_NE(slurp(d + "/w0.json").find("\"schema\": \"granulate-kernel\""), std::string::npos);
  {
    H5::H5File h(d + "/w0.h5", H5F_ACC_RDONLY);
    H5::DataSet x = h.openDataSet("/collision_frequency");
    std::vector<double> v(64);
    x.read(v.data(), H5::PredType::NATIVE_DOUBLE);
    EXPECT_EQ(v, b0);
  }
  // The mean: collisions and time-weighted populations of both windows, then beta = C V / NN.
  double T = 0, V = 0;
  std::vector<double> coll(64, 0.0), NN(64, 0.0);
  for (const char* w : {"w00000", "w00001"}) {
    H5::Group g = k.openGroup(std::string("/windows/") + w);
    double t0 = 0, t1 = 0, vol = 0;
    g.openAttribute("start").read(H5::PredType::NATIVE_DOUBLE, &t0);
    g.openAttribute("end").read(H5::PredType::NATIVE_DOUBLE, &t1);
    g.openGroup("c0").openAttribute("volume").read(H5::PredType::NATIVE_DOUBLE, &vol);
    const auto c = read(std::string("/windows/") + w + "/c0/collisions"), nn = read(std::string("/windows/") + w + "/c0/NN_mean");
    for (std::size_t q = 0; q < 64; ++q) {
      coll[q] += c[q];
      NN[q] += nn[q] * (t1 - t0);
    }
    V += vol * (t1 - t0);
    T += t1 - t0;
  }
  const auto em = csv(d + "/mean.csv");
  for (std::size_t q = 0; q < 64; ++q) {
    const double expect = NN[q] > 0 ? (q / 8 == q % 8 ? 2 : 1) * (coll[q] / T) * (V / T) / (NN[q] / T) : 0.0;
    EXPECT_NEAR(em[q], expect, 1e-12 * std::fabs(expect)) << q;
  }
  // Bad input: no kernels file, no such window, an existing output, an unknown format.
  EXPECT_EQ(run_program({"export-kernel", d, "--out", d + "/x.csv"}, d + "/bad1.txt"), 2);
  EXPECT_NE(slurp(d + "/bad1.txt").find("no kernels file"), std::string::npos);
  EXPECT_EQ(run_program({"export-kernel", run, "--window", "7", "--out", d + "/x.csv"}, d + "/bad2.txt"), 2);
  EXPECT_NE(slurp(d + "/bad2.txt").find("window index 0 to 1"), std::string::npos) << slurp(d + "/bad2.txt");
  EXPECT_EQ(run_program({"export-kernel", run, "--out", d + "/w0.csv"}, d + "/bad3.txt"), 2);
  EXPECT_NE(slurp(d + "/bad3.txt").find("--overwrite"), std::string::npos);
  EXPECT_EQ(run_program({"export-kernel", run, "--out", d + "/x.txt"}, d + "/bad4.txt"), 2);
  // --fill: measured pairs as before, the others from the power law written in the file.
  ASSERT_EQ(run_program({"export-kernel", run, "--window", "0", "--fill", "--out", d + "/filled.h5"}, d + "/e3.txt"), 0) << slurp(d + "/e3.txt");
  {
    H5::H5File h(d + "/filled.h5", H5F_ACC_RDONLY);
    std::vector<double> v(64), m(64), piv(8);
    h.openDataSet("/collision_frequency").read(v.data(), H5::PredType::NATIVE_DOUBLE);
    h.openDataSet("/beta_measured").read(m.data(), H5::PredType::NATIVE_DOUBLE);
    h.openDataSet("/pivots").read(piv.data(), H5::PredType::NATIVE_DOUBLE);
    double K = 0, p = 0;
    h.openAttribute("fit_K").read(H5::PredType::NATIVE_DOUBLE, &K);
    h.openAttribute("fit_exponent").read(H5::PredType::NATIVE_DOUBLE, &p);
    ASSERT_GT(K, 0);
    for (std::size_t q = 0; q < 64; ++q) {
      const double dsum = std::cbrt(6 * piv[q / 8] / M_PI) + std::cbrt(6 * piv[q % 8] / M_PI);
      if (m[q] != 0) EXPECT_EQ(v[q], b0[q]);
      else EXPECT_NEAR(v[q], K * std::pow(dsum, p), 1e-12 * K * std::pow(dsum, p));
    }
  }

  // Round trip: `granulate pbm` reads the exported table (per pair, numbers per compartment). Start
  // monodisperse in the best-sampled class k: over a short time the number falls at the rate
  // beta_kk N^2 / 2 (the first aggregates are too few to aggregate again), so M0(T) tells the kernel
  // entry that was used.
  ASSERT_EQ(run_program({"export-kernel", run, "--window", "0", "--per-pair", "--out", d + "/pair.csv"}, d + "/e2.txt"), 0) << slurp(d + "/e2.txt");
  const auto bp = csv(d + "/pair.csv");
  const auto cnt = read("/windows/w00000/c0/collisions");
  std::size_t kk = 0;
  for (std::size_t i = 0; i < 8; ++i)
    if (cnt[i * 9] > cnt[kk * 9]) kk = i;
  ASSERT_GT(bp[kk * 9], 0);
  const double N0 = 1000, beta = bp[kk * 9], Tp = 1e-4 / (beta * N0 / 2), pivot = 1e-8 * std::pow(2.0, double(kk)) * std::sqrt(2.0);
  char pcfg[1024];
  std::snprintf(pcfg, sizeof pcfg,
                "grid: {v_min: 1.0e-8, ratio: 2, classes: 8}\ncompartments:\n  - name: bed\n    kernel: {type: table, file: pair.csv}\n"
                "    initial: {distribution: monodisperse, number: %.17g, mean_volume: %.17g}\nend_time: %.17g\noutput_interval: %.17g\n"
                "solver: {rtol: 1.0e-10}\n",
                N0, pivot, Tp, Tp);
  write_file(d + "/pbm.yaml", pcfg);
  ASSERT_EQ(run_program({"pbm", d + "/pbm.yaml", "--out", d + "/p"}, d + "/p.txt"), 0) << slurp(d + "/p.txt");
  H5::H5File p(d + "/p/pbm.h5", H5F_ACC_RDONLY);
  H5::DataSet m = p.openDataSet("/moments");
  std::vector<double> mom(std::size_t(m.getSpace().getSimpleExtentNpoints()));
  m.read(mom.data(), H5::PredType::NATIVE_DOUBLE);
  const double M0T = mom[mom.size() - 3];
  const double expected = N0 / (1 + beta * N0 * Tp / 2);
  std::printf("measured: exported beta_%zu%zu = %.6g 1/s per pair; granulate pbm M0(T) = %.9f, single-class solution %.9f\n", kk, kk, beta, M0T,
              expected);
  EXPECT_NEAR((N0 - M0T) / (N0 - expected), 1.0, 1e-3);
}

TEST(CouplingStatistics, CollisionFrequencyDoesNotDependOnTheTimeStep) {
  // The same gas (seed) at the default step and at half of it: the trajectories part ways (chaos), so
  // the two frequencies agree within their combined statistical error (3 sigma), not to round-off.
  const GasRun a = gas(11), b = gas(11, 0.75e-6);
  const double diff = std::fabs(a.C - b.C), sigma = std::hypot(a.C_err, b.C_err);
  std::printf("measured: C = %.1f +- %.1f 1/s at dt = 1.5e-6 s, %.1f +- %.1f 1/s at 0.75e-6 s: difference %.2f sigma\n", a.C, a.C_err, b.C,
              b.C_err, diff / sigma);
  EXPECT_LT(diff, 3 * sigma);
  EXPECT_NEAR(a.C / a.expected, b.C / b.expected, 3 * sigma / a.expected);
}

TEST(CouplingStatistics, SprayReceivedByTheCompartmentsIsTheWaterTheGranulesGained) {
  // examples/wet-cup.yaml for 0.1 s with dynamic compartments: the water absorbed by the granules of both
  // compartments in a window equals the rise of the run's water on API surfaces, in pores and in bridges
  // between the rows at the window's ends (no water leaves a closed cup). Independent: the time series is
  // the wet model's balance, the statistics sum per-granule increments.
  using namespace granulate::test;
  const std::string d = cli_dir("coupling_wet");
  std::string scene = slurp(std::string(GRANULATE_SOURCE_DIR) + "/examples/wet-cup.yaml");
  scene.replace(scene.find("end_time: 0.3"), 13, "end_time: 0.1");
  scene += "coupling:\n  compartments: {mode: dynamic}\n  classes: {v_min: 1.0e-8, ratio: 2, count: 4}\n"
           "  window: {start: 0.05, length: 0.05, batches: 5}\n";
  const std::string cfg = write_file(d + "/s.yaml", scene);
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/r", "--quiet"}, d + "/r.txt"), 0) << slurp(d + "/r.txt");
  H5::H5File k(d + "/r/kernels.h5", H5F_ACC_RDONLY), r(d + "/r/run.h5", H5F_ACC_RDONLY);
  ASSERT_EQ(k.openGroup("/windows").getNumObjs(), 1u) << "no one-step remainder window";
  auto series = [&](const char* col) {
    H5::DataSet x = r.openDataSet(std::string("/timeseries/") + col);
    std::vector<double> v(std::size_t(x.getSpace().getSimpleExtentNpoints()));
    x.read(v.data(), H5::PredType::NATIVE_DOUBLE);
    return v;
  };
  const auto t = series("time"), we = series("water_external"), wi = series("water_internal"), wb = series("water_bridges");
  H5::Group w = k.openGroup("/windows/w00000");
  double start = 0, end = 0, rec0 = 0, rec1 = 0;
  w.openAttribute("start").read(H5::PredType::NATIVE_DOUBLE, &start);
  w.openAttribute("end").read(H5::PredType::NATIVE_DOUBLE, &end);
  w.openGroup("c0").openAttribute("spray_received").read(H5::PredType::NATIVE_DOUBLE, &rec0);
  w.openGroup("c1").openAttribute("spray_received").read(H5::PredType::NATIVE_DOUBLE, &rec1);
  auto row = [&](double time) {
    std::size_t best = 0;
    for (std::size_t i = 0; i < t.size(); ++i)
      if (std::fabs(t[i] - time) < std::fabs(t[best] - time)) best = i;
    EXPECT_NEAR(t[best], time, 1e-9);
    return we[best] + wi[best] + wb[best];
  };
  const double gained = row(end) - row(start);
  std::printf("measured: spray received %.9g kg (c0 %.4g, c1 %.4g); time series rise %.9g kg\n", rec0 + rec1, rec0, rec1, gained);
  ASSERT_GT(gained, 0);
  EXPECT_NEAR(rec0 + rec1, gained, 1e-9 * gained);
  H5::DataSet sp = w.openDataSet("spray_split");
  double split[2];
  sp.read(split, H5::PredType::NATIVE_DOUBLE);
  EXPECT_NEAR(split[0] + split[1], 1.0, 1e-12);
  // Wet collisions are a part of all collisions.
  H5::DataSet cw = w.openDataSet("c0/C_wet"), ca = w.openDataSet("c0/C");
  std::vector<double> a(16), b(16);
  cw.read(a.data(), H5::PredType::NATIVE_DOUBLE);
  ca.read(b.data(), H5::PredType::NATIVE_DOUBLE);
  for (std::size_t q = 0; q < 16; ++q) EXPECT_LE(a[q], b[q]);
  // The granules that carry liquid are a part of all, per class and in the pair products; the spray has
  // wetted some.
  auto read = [&](const char* name, std::size_t size) {
    std::vector<double> v(size);
    w.openDataSet(name).read(v.data(), H5::PredType::NATIVE_DOUBLE);
    return v;
  };
  double carriers = 0;
  for (const char* c : {"c0", "c1"}) {
    const std::string g(c);
    const auto nl = read((g + "/NL_mean").c_str(), 4), n = read((g + "/N_mean").c_str(), 4);
    const auto nnl = read((g + "/NNL_mean").c_str(), 16), nn = read((g + "/NN_mean").c_str(), 16);
    for (std::size_t q = 0; q < 4; ++q) {
      EXPECT_GE(nl[q], 0);
      EXPECT_LE(nl[q], n[q]);
      carriers += nl[q];
    }
    for (std::size_t q = 0; q < 16; ++q) {
      EXPECT_GE(nnl[q], 0);
      EXPECT_LE(nnl[q], nn[q]);
    }
  }
  EXPECT_GT(carriers, 0);
  std::printf("measured: %.2f granules carrying liquid in the window's mean\n", carriers);
  // DEM granules: every API particle is in exactly one (60 APIs; binder crumbs are no granules).
  double particles = 0, granules = 0;
  for (const char* c : {"c0", "c1"}) {
    H5::DataSet m = w.openDataSet(std::string(c) + "/dem_granule_members");
    std::vector<double> v(64);
    m.read(v.data(), H5::PredType::NATIVE_DOUBLE);
    for (std::size_t q = 0; q < 64; ++q) {
      particles += double(q + 1) * v[q];
      granules += v[q];
    }
  }
  EXPECT_EQ(particles, 60);
  std::printf("measured: %g DEM granules of the 60 API particles at t = %.3f s\n", granules, end);
}

TEST(Compartments, DemGranulesAreTheComponentsOfPersistentBridges) {
  // A chain 0-1-2-3, a ring 4-5-6-4, a pair 7-8 whose bridge is too young, a lone 9, and links to
  // nodes that do not exist (a wall, a removed particle): ignored.
  const std::vector<BridgeLink> links = {{2, 3, 0.1}, {0, 1, 0.1}, {1, 2, 0.1}, {5, 6, 0.1}, {6, 4, 0.1}, {4, 5, 0.1},
                                         {7, 8, 0.001}, {9, -1, 0.1}, {9, 12, 0.1}};
  const auto label = bridge_components(10, links, 0.01);
  EXPECT_EQ(label, (std::vector<int>{0, 0, 0, 0, 4, 4, 4, 7, 8, 9}));
  // With no persistence required the young bridge joins 7 and 8.
  EXPECT_EQ(bridge_components(10, links, 0.0)[8], 7);
  // The labels do not depend on the order of the links.
  std::vector<BridgeLink> reversed(links.rbegin(), links.rend());
  EXPECT_EQ(bridge_components(10, reversed, 0.01), label);
}

TEST(CouplingStatistics, StatisticsAreBitIdenticalForOneAndTwoThreads) {
  // 600 particles poured onto a floor (more than kMinParallel: the passes run threaded), polydisperse,
  // static zone compartments: every number of the windows is the same to the bit.
  SceneConfig c = poured_bed();
  c.materials[0].radius_distribution = RadiusDistribution{"uniform", 0.7e-3, 1.3e-3, 0.0, 0.0};
  CouplingConfig cc;
  cc.classes = ClassesConfig{1e-9, 1.5, 8};
  cc.window.start = 0.02;
  cc.window.length = 0.02;
  const int saved = omp_get_max_threads();
  std::vector<WindowStats> w[2];
  for (int t = 0; t < 2; ++t) {
    omp_set_num_threads(t + 1);
    System s = build(c, 2e-5);
    KernelStatistics st(cc, s, "", false, 0);
    run_until(s, 0.06, {&st});
    w[t] = st.windows();
  }
  omp_set_num_threads(saved);
  ASSERT_EQ(w[0].size(), 2u);
  ASSERT_EQ(w[1].size(), 2u);
  double collisions = 0;
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_TRUE(same_bits(w[0][k].transitions, w[1][k].transitions));
    for (std::size_t q = 0; q < 2; ++q) {
      const auto &a = w[0][k].comp[q], &b = w[1][k].comp[q];
      for (const auto& [x, y] : {std::pair{&a.collisions, &b.collisions}, std::pair{&a.C_err, &b.C_err}, std::pair{&a.beta, &b.beta},
                                 std::pair{&a.NN_mean, &b.NN_mean}, std::pair{&a.speed_hist, &b.speed_hist}, std::pair{&a.speed_mean, &b.speed_mean}})
        EXPECT_TRUE(same_bits(*x, *y));
      for (double v : a.collisions) collisions += v;
    }
  }
  EXPECT_GT(collisions, 100);
  std::printf("measured: %.0f collisions in 2 windows, every statistic bit-identical for 1 and 2 threads\n", collisions);
}

TEST(CouplingStatistics, ExchangeDoesNotDependOnTheEvaluationIntervalOrTheTimeStep) {
  // Particles poured through the upper zone onto a floor, membership evaluated every step and every 5
  // steps on the same trajectories (the statistics do not act on the bed): a granule moves far less than
  // the band in 5 steps, so the transitions agree within their Poisson error. Then the time step halved:
  // the trajectories differ (a granular flow is chaotic), so the counts agree as two independent
  // samples do, within 3 standard errors of their difference.
  SceneConfig c = poured_bed();
  double transitions[3] = {0, 0, 0}, rate[3] = {0, 0, 0};
  for (int k = 0; k < 3; ++k) {
    CouplingConfig cc;
    cc.classes = ClassesConfig{1e-9, 2, 4};
    cc.compartments.zone.box = BoxRegion{{-1, -1, 0.006}, {1, 1, 1}};  // above 6 mm
    cc.compartments.hysteresis = 5e-4;                                   // band 0.5 mm (of the 0.994 m side)
    cc.window.start = 0;
    cc.window.length = 0.08;
    cc.evaluation_interval = k == 1 ? 5 : 1;
    System s = build(c, k == 2 ? 1e-5 : 2e-5);
    KernelStatistics st(cc, s, "", false, 0);
    run_until(s, 0.08, {&st});
    ASSERT_EQ(st.windows().size(), 1u);
    transitions[k] = st.windows()[0].transitions[2] + st.windows()[0].transitions[1];
    rate[k] = st.windows()[0].exchange[2];
  }
  std::printf("measured: %g transitions evaluated every step, %g every 5 steps, %g at dt / 2; exchange 1->0 %.4g, %.4g and %.4g 1/s\n",
              transitions[0], transitions[1], transitions[2], rate[0], rate[1], rate[2]);
  ASSERT_GT(transitions[0], 100);
  EXPECT_LT(std::fabs(transitions[0] - transitions[1]), 2 * std::sqrt(transitions[0]));
  EXPECT_NEAR(rate[1] / rate[0], 1.0, 2 / std::sqrt(transitions[0]));
  EXPECT_LT(std::fabs(transitions[0] - transitions[2]), 3 * std::sqrt(transitions[0] + transitions[2]));
}

TEST(CouplingStatistics, APythonPbmOfItsOwnMatchesGranulatePbmOnAnExportedPolydisperseKernel) {
  // examples/kernel-export/own_pbm.py (numpy, scipy, h5py only; no code of this project) integrates its
  // own fixed-pivot population balance on a kernel exported from a polydisperse run; granulate pbm does
  // the same from the same start. M0 must agree within 1e-3 at every output time.
  using namespace granulate::test;
  const std::string d = cli_dir("coupling_python");
  std::string scene = box_scene("0.2", 400, "0.05");
  scene.replace(scene.find("    radius: 0.002\n"), 18, "    radius: 0.002\n    radius_distribution: {kind: uniform, min: 0.001, max: 0.003}\n");
  scene += "coupling:\n  classes: {v_min: 4.0e-9, ratio: 1.6, count: 10}\n  window: {start: 0.02, length: 0.06, batches: 5}\n";
  const std::string cfg = write_file(d + "/s.yaml", scene);
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/r", "--quiet"}, d + "/r.txt"), 0) << slurp(d + "/r.txt");
  ASSERT_EQ(run_program({"export-kernel", d + "/r", "--per-pair", "--out", d + "/beta.h5"}, d + "/e.txt"), 0) << slurp(d + "/e.txt");
  H5::H5File k(d + "/beta.h5", H5F_ACC_RDONLY);
  std::vector<double> beta(100), coll(100);
  k.openDataSet("/collision_frequency").read(beta.data(), H5::PredType::NATIVE_DOUBLE);
  k.openDataSet("/collisions").read(coll.data(), H5::PredType::NATIVE_DOUBLE);
  int classes_measured = 0;
  std::size_t kk = 0;
  for (std::size_t i = 0; i < 10; ++i) {
    bool any = false;
    for (std::size_t j = 0; j < 10; ++j) any = any || beta[i * 10 + j] > 0;
    classes_measured += any;
    if (coll[i * 11] > coll[kk * 11]) kk = i;
  }
  EXPECT_GE(classes_measured, 8) << "a polydisperse kernel";
  // Start: N0 in the best-sampled class, run until about a third of them have aggregated.
  const double N0 = 1000, T = 1.0 / (beta[kk * 11] * N0 / 2), pivot = 4e-9 * std::pow(1.6, double(kk)) * std::sqrt(1.6);
  char pcfg[1024];
  std::snprintf(pcfg, sizeof pcfg,
                "grid: {v_min: 4.0e-9, ratio: 1.6, classes: 10}\nmethod: fixed_pivot\ncompartments:\n  - name: bed\n"
                "    kernel: {type: table, file: beta.h5}\n    initial: {distribution: monodisperse, number: %.17g, mean_volume: %.17g}\n"
                "end_time: %.17g\noutput_interval: %.17g\nsolver: {rtol: 1.0e-10}\n",
                N0, pivot, T, T / 20);
  write_file(d + "/pbm.yaml", pcfg);
  ASSERT_EQ(run_program({"pbm", d + "/pbm.yaml", "--out", d + "/p"}, d + "/p.txt"), 0) << slurp(d + "/p.txt");
  char cmd[2048];
  std::snprintf(cmd, sizeof cmd, "/usr/bin/python3 %s/examples/kernel-export/own_pbm.py %s/beta.h5 --number %.17g --cls %zu --end %.17g "
                "--compare %s/p/pbm.h5 > %s/py.txt 2>&1", GRANULATE_SOURCE_DIR, d.c_str(), N0, kk, T, d.c_str(), d.c_str());
  ASSERT_EQ(std::system(cmd), 0) << slurp(d + "/py.txt");
  const std::string out = slurp(d + "/py.txt");
  const auto at = out.rfind("max relative M0 difference: ");
  ASSERT_NE(at, std::string::npos) << out;
  const double diff = std::stod(out.substr(at + 28));
  std::printf("measured: %d classes in the kernel; own_pbm.py against granulate pbm: max relative M0 difference %.3g\n", classes_measured, diff);
  EXPECT_LT(diff, 1e-3) << out;
}

TEST(CouplingStatistics, TheConvergenceRuleEndsAWindowWhenItsErrorsAreReached) {
  // The poured bed: a window may run past `length` until every pair with at least min_collisions has a
  // Poisson and batch-means relative error below the target, or to max_length.
  SceneConfig c = poured_bed();
  std::string reason[2];
  double rel[2] = {0, 0}, length[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    CouplingConfig cc;
    cc.classes = ClassesConfig{1e-9, 2, 4};
    cc.window.start = 0.02;
    cc.window.length = 0.004;
    cc.window.batches = 4;
    cc.window.max_length = 0.04;
    cc.window.min_collisions = 50;
    cc.window.max_relative_error = k == 0 ? 0.15 : 1e-4;  // reachable, and not
    System s = build(c, 2e-5);
    KernelStatistics st(cc, s, "", false, 0);
    run_until(s, 0.07, {&st});
    ASSERT_GE(st.windows().size(), 1u);
    const WindowStats& w = st.windows()[0];
    reason[k] = w.reason;
    length[k] = w.end - w.start;
    for (std::size_t q = 0; q < 16; ++q)
      if (w.comp[0].collisions[q] >= 50) rel[k] = std::max(rel[k], std::max(w.comp[0].C_err[q], w.comp[0].C_poisson_err[q]) / w.comp[0].C[q]);
  }
  std::printf("measured: target 0.15 -> '%s' after %.4f s (largest relative error %.3f); target 1e-4 -> '%s' after %.4f s\n", reason[0].c_str(),
              length[0], rel[0], reason[1].c_str(), length[1]);
  EXPECT_EQ(reason[0], "converged");
  EXPECT_LT(length[0], 0.04 - 1e-9);
  EXPECT_LE(rel[0], 0.15 * 1.5) << "the final errors (with the last partial batch) are near the target";
  EXPECT_EQ(reason[1], "max_length");
  EXPECT_NEAR(length[1], 0.04, 1e-4);
}

TEST(CouplingStatistics, CollisionFrequenciesOfABimodalGasAreEnskogs) {
  // 250 spheres of r = 1 mm and 250 of r = 1.5 mm, elastic and frictionless, 5 % solids, in a closed box
  // without gravity. Per pair type (i, j) Enskog gives Z_ij = n_i n_j pi d_ij^2 g_ij <v_rel> per unit
  // volume (halved for i = j), d_ij = r_i + r_j, <v_rel> = sqrt(8/pi (kT_i/m_i + kT_j/m_j)) from each
  // species' measured temperature, g_ij the BMCSL contact value at the measured bulk densities; counted in
  // the central cube as in the one-size test (the midpoint volume for the pair's contact distance).
  const int Ns = 250, Nl = 250;
  const double rs = 1e-3, rl = 1.5e-3, phi = 0.05, sigma = 3.0;
  const double vs = 4.0 / 3.0 * M_PI * rs * rs * rs, vl = 4.0 / 3.0 * M_PI * rl * rl * rl;
  const double L = std::cbrt((Ns * vs + Nl * vl) / phi);
  SceneConfig c = basic_scene(1.0, 0.0, 0.0);
  c.materials[0].shear_modulus = 1e9;
  MaterialConfig large = c.materials[0];
  large.name = "large";
  large.radius = rl;
  c.materials.push_back(large);
  for (const auto& [p, nrm] : {std::pair{Vec3{0, 0, 0}, Vec3{1, 0, 0}}, std::pair{Vec3{L, 0, 0}, Vec3{-1, 0, 0}},
                               std::pair{Vec3{0, 0, 0}, Vec3{0, 1, 0}}, std::pair{Vec3{0, L, 0}, Vec3{0, -1, 0}},
                               std::pair{Vec3{0, 0, 0}, Vec3{0, 0, 1}}, std::pair{Vec3{0, 0, L}, Vec3{0, 0, -1}}}) {
    WallConfig w;
    w.plane = PlaneWallConfig{p, nrm};
    c.walls.push_back(w);
  }
  for (const auto& [mat, count] : {std::pair{std::string("large"), Nl}, std::pair{std::string("glass"), Ns}}) {
    InsertConfig ins;
    ins.material = mat;
    ins.count = count;
    ins.region.box = BoxRegion{{0, 0, 0}, {L, L, L}};
    c.particles.insert.push_back(ins);
  }
  System s = build(c, 1.5e-6);
  std::mt19937_64 rng(21);
  std::normal_distribution<double> g(0.0, sigma);
  for (std::size_t i = 0; i < s.p.size(); ++i) {
    const double scale = std::sqrt(s.p.m[0] / s.p.m[i]);  // the same temperature for both species
    s.p.v[i] = Vec3{g(rng), g(rng), g(rng)} * scale;
  }
  run_until(s, 0.005, {});
  const double margin = rl + 2 * (2 * rl), a = L - 2 * margin;
  CouplingConfig cc;
  cc.compartments.zone.box = BoxRegion{{margin, margin, margin}, {L - margin, L - margin, L - margin}};
  cc.compartments.hysteresis = 0;
  cc.evaluation_interval = 1;
  cc.classes = ClassesConfig{3e-9, 2, 4};  // small in class 0, large in class 2
  cc.window.start = 0;
  cc.window.length = 0.07;
  cc.separation_time = 0;
  KernelStatistics st(cc, s, "", false, 0);
  struct Temp : StepObserver {  // kT/m per species, sampled every 50 steps
    double sum[2] = {0, 0};
    long long n[2] = {0, 0}, k = 0;
    bool after_step(System& sy) override {
      if (++k % 50) return true;
      for (std::size_t i = 0; i < sy.p.size(); ++i) {
        const int sp = sy.p.r[i] > 1.2e-3 ? 1 : 0;
        sum[sp] += norm2(sy.p.v[i]) * sy.p.m[i] / 3;  // kT
        ++n[sp];
      }
      return true;
    }
  } temp;
  run_until(s, s.time + cc.window.length + 0.5 * s.dt, {&st, &temp});
  ASSERT_EQ(st.windows().size(), 1u);
  const WindowStats::Compartment& w = st.windows()[0].comp[1];
  const double kT[2] = {temp.sum[0] / double(temp.n[0]), temp.sum[1] / double(temp.n[1])};
  const double m[2] = {2500 * vs, 2500 * vl}, r[2] = {rs, rl};
  const std::size_t cls[2] = {0, 2};
  const double n[2] = {w.N_mean[0] / (a * a * a), w.N_mean[2] / (a * a * a)};
  // BMCSL contact values.
  double xi2 = 0, xi3 = 0;
  for (int i = 0; i < 2; ++i) {
    xi2 += M_PI / 6 * n[i] * std::pow(2 * r[i], 2);
    xi3 += M_PI / 6 * n[i] * std::pow(2 * r[i], 3);
  }
  auto veff = [&](double dist) {  // volume of the midpoints of pairs with both centres in the cube
    double sum = 0, cnt = 0;
    for (int i = 0; i < 200; ++i) {
      const double ct = -1 + (i + 0.5) / 100.0, st2 = std::sqrt(1 - ct * ct);
      for (int j = 0; j < 200; ++j) {
        const double ph = (j + 0.5) * 2 * M_PI / 200;
        sum += (a - dist * std::fabs(st2 * std::cos(ph))) * (a - dist * std::fabs(st2 * std::sin(ph))) * (a - dist * std::fabs(ct));
        cnt += 1;
      }
    }
    return sum / cnt;
  };
  for (int i = 0; i < 2; ++i)
    for (int j = i; j < 2; ++j) {
      const double di = 2 * r[i], dj = 2 * r[j], dij = r[i] + r[j], h = di * dj / (di + dj);
      const double gij = 1 / (1 - xi3) + 3 * xi2 / std::pow(1 - xi3, 2) * h + 2 * xi2 * xi2 / std::pow(1 - xi3, 3) * h * h;
      const double vrel = std::sqrt(8 / M_PI * (kT[i] / m[i] + kT[j] / m[j]));
      const double Z = (i == j ? 0.5 : 1.0) * n[i] * n[j] * M_PI * dij * dij * gij * vrel;
      const double expected = Z * veff(dij), got = w.C[cls[i] * 4 + cls[j]];
      std::printf("measured: pair (%s, %s): C = %.1f +- %.1f 1/s (%.0f collisions), Enskog/BMCSL %.1f 1/s (g = %.4f), ratio %.4f\n",
                  i ? "large" : "small", j ? "large" : "small", got, w.C_err[cls[i] * 4 + cls[j]], w.collisions[cls[i] * 4 + cls[j]], expected,
                  gij, got / expected);
      EXPECT_NEAR(got / expected, 1.0, 0.05);
    }
}

TEST(Compartments, UnmeasuredPairsAreFilledFromAPowerLawOfTheMeasuredOnes) {
  // beta = K (d_i + d_j)^p exactly on the measured pairs (the small classes); the fit recovers K and p and
  // fills the rest with the same law; measured entries stay as they were.
  const std::size_t n = 5;
  std::vector<double> pivots(n), beta(n * n, 0.0), measured(n * n, 0.0), coll(n * n, 0.0);
  for (std::size_t i = 0; i < n; ++i) pivots[i] = 1e-9 * std::pow(2.0, double(i) + 0.5);
  const double K = 3.7e2, p = 1.3;
  auto d = [&](std::size_t i) { return std::cbrt(6 * pivots[i] / M_PI); };
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j) {
      beta[i * n + j] = K * std::pow(d(i) + d(j), p);
      measured[i * n + j] = 1;
      coll[i * n + j] = 100 + double(10 * i + j);
    }
  const BetaFit f = fit_beta(beta, measured, coll, pivots);
  ASSERT_TRUE(f.fitted);
  EXPECT_NEAR(f.p, p, 1e-9);
  EXPECT_NEAR(f.K / K, 1.0, 1e-8);
  const auto filled = fill_beta(beta, measured, f, pivots);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) EXPECT_NEAR(filled[i * n + j] / (K * std::pow(d(i) + d(j), p)), 1.0, 1e-8);
  EXPECT_EQ(filled[0], beta[0]);
  // Nothing measured: nothing to fit, the matrix is returned as it is.
  const std::vector<double> none(n * n, 0.0);
  EXPECT_FALSE(fit_beta(beta, none, coll, pivots).fitted);
  EXPECT_EQ(fill_beta(beta, none, fit_beta(beta, none, coll, pivots), pivots), beta);
}

TEST(Replay, ASparserReplayHoldsOrInterpolatesTheKeptWindowsKernels) {
  // Five recorded windows at t = 0, 1, 2, 3, 4 s whose one kernel entry doubles each time (1, 2, 4, 8, 16),
  // with an exchange rising by 1 and a spray rate of their own. Kept every 2nd: the windows at 0, 2 and 4
  // alone, as recorded. Interpolated between the kept ones: every window's time, the kernel and exchange on
  // the straight line between the two kept windows around it, the spray rate each window's own; after the
  // last kept window (every 3rd: 0 and 3) its kernel holds. Kept at times 0.5, 2.9999999, 3.5: the latest
  // windows at or before them, the start window always, each once.
  using namespace granulate::coupling;
  std::vector<RecordedWindow> rec;
  for (int w = 0; w < 5; ++w) {
    RecordedWindow r;
    r.t = w;
    r.k.classes = 1;
    r.k.compartments = 1;
    r.k.beta = {{std::ldexp(1.0, w)}};
    r.kernel_err = {0.1 * std::ldexp(1.0, w)};
    r.k.exchange = {double(w)};
    r.spray_rate = 10.0 + w;
    rec.push_back(r);
  }
  const auto held = thin_windows(rec, windows_every(rec.size(), 2), false);
  ASSERT_EQ(held.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(held[k].t, 2.0 * double(k));
    EXPECT_EQ(held[k].k.beta[0][0], std::ldexp(1.0, int(2 * k)));
  }
  const auto lin = thin_windows(rec, windows_every(rec.size(), 2), true);
  ASSERT_EQ(lin.size(), 5u);
  const double want[] = {1, 2.5, 4, 10, 16};
  for (std::size_t w = 0; w < 5; ++w) {
    EXPECT_EQ(lin[w].t, double(w));
    EXPECT_DOUBLE_EQ(lin[w].k.beta[0][0], want[w]) << w;
    EXPECT_DOUBLE_EQ(lin[w].kernel_err[0], 0.1 * want[w]) << w;
    EXPECT_DOUBLE_EQ(lin[w].k.exchange[0], double(w)) << w;
    EXPECT_EQ(lin[w].spray_rate, 10.0 + double(w)) << w;
  }
  const auto tail = thin_windows(rec, windows_every(rec.size(), 3), true);
  ASSERT_EQ(tail.size(), 5u);
  EXPECT_DOUBLE_EQ(tail[1].k.beta[0][0], 1 + 7.0 / 3);
  EXPECT_DOUBLE_EQ(tail[2].k.beta[0][0], 1 + 14.0 / 3);
  EXPECT_EQ(tail[3].k.beta[0][0], 8.0);
  EXPECT_EQ(tail[4].k.beta[0][0], 8.0);  // held after the last kept window
  EXPECT_EQ(tail[4].spray_rate, 14.0);
  EXPECT_EQ(windows_at(rec, {0.5, 2.9999999, 3.5}), (std::vector<std::size_t>{0, 3}));
  EXPECT_EQ(windows_at(rec, {1.0, 2.5}), (std::vector<std::size_t>{0, 1, 2}));
  // Every window kept: the records unchanged.
  const auto all = thin_windows(rec, windows_every(rec.size(), 1), true);
  for (std::size_t w = 0; w < 5; ++w) EXPECT_EQ(all[w].k.beta[0][0], rec[w].k.beta[0][0]);
  EXPECT_THROW(thin_windows(rec, {1, 2}, false), std::invalid_argument);
}

TEST(CouplingStatistics, FollowingTheSlotsByTheWalkOrByTheHashGivesTheSameBits) {
  // examples/wet-cup.yaml with its spray: droplets are inserted (appended) and absorbed (removed, the
  // slots compacted) throughout the window, so the statistics follow the slots at many steps. The walk
  // over the old and new ids (track) must find what a hash of the old ids finds: the same windows to the bit.
  SceneConfig c = load_scene(std::string(GRANULATE_SOURCE_DIR) + "/examples/wet-cup.yaml");
  CouplingConfig cc;
  cc.compartments.mode = "dynamic";
  cc.classes = ClassesConfig{1e-8, 2, 4};
  cc.window.start = 0.04;
  cc.window.length = 0.03;
  cc.window.batches = 3;
  std::vector<WindowStats> w[2];
  long long absorbed[2] = {0, 0};
  for (int h = 0; h < 2; ++h) {
    SetupReport rep;
    System s = build_system(c, rep);
    s.initialize();
    KernelStatistics st(cc, s, "", false, 0);
    st.verify_slots_by_hash = h == 1;
    run_until(s, 0.07, {&st});
    w[h] = st.windows();
    absorbed[h] = s.wet.absorbed;
  }
  ASSERT_EQ(w[0].size(), 1u);
  ASSERT_EQ(w[1].size(), 1u);
  EXPECT_GT(absorbed[0], 10) << "droplets must come and go during the window";
  EXPECT_EQ(absorbed[0], absorbed[1]);
  EXPECT_TRUE(same_bits(w[0][0].transitions, w[1][0].transitions));
  double collisions = 0;
  for (std::size_t q = 0; q < 2; ++q) {
    const auto &a = w[0][0].comp[q], &b = w[1][0].comp[q];
    for (const auto& [x, y] : {std::pair{&a.collisions, &b.collisions}, std::pair{&a.beta, &b.beta}, std::pair{&a.N_mean, &b.N_mean},
                               std::pair{&a.NN_mean, &b.NN_mean}, std::pair{&a.speed_hist, &b.speed_hist},
                               std::pair{&a.bridge_force_mean, &b.bridge_force_mean}})
      EXPECT_TRUE(same_bits(*x, *y));
    EXPECT_EQ(a.spray_received, b.spray_received);
    for (double v : a.collisions) collisions += v;
  }
  EXPECT_GT(collisions, 0);
  std::printf("measured: %lld droplets absorbed, %.0f collisions in the window, the same bits both ways\n", absorbed[0], collisions);
}
