// Wet granulation physics as pure functions (SPEC §3-5): binder solution properties at their anchors,
// bridge volume, rupture distance, capillary and viscous forces against hand values, Washburn uptake and
// dissolution against their exact solutions and an independent integration, and the terms the wet model
// applies in a step (wet_terms.hpp) against hand values, backward Euler and conservation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <utility>
#include <vector>

#include "granulate/dem/binder_solution.hpp"
#include "granulate/dem/bridge.hpp"
#include "granulate/dem/bridge_batch.hpp"
#include "granulate/dem/wet_terms.hpp"

#include "lcg.hpp"

namespace b = granulate::dem::binder;
namespace br = granulate::dem::bridge;
namespace wt = granulate::dem::wet;
using granulate::Vec3;

namespace {
constexpr double kTheta = 1.0487;  // contact angle of both reference systems, rad (table 2.4)
}

TEST(BinderSolution, RegressionsPassThroughTheirAnchorsAndAreMonotone) {
  EXPECT_NEAR(b::viscosity(0.0), 8.9e-4, 1e-12 * 8.9e-4);
  EXPECT_NEAR(b::viscosity(0.05547), 0.05, 1e-12 * 0.05);
  EXPECT_NEAR(b::viscosity(0.12), 0.59, 1e-12 * 0.59);
  EXPECT_NEAR(b::surface_tension(0.0), 0.0741, 1e-15);
  EXPECT_NEAR(b::surface_tension(0.05547), 0.0410319, 1e-12);
  for (double c = 0; c < 0.12; c += 0.001) {
    EXPECT_GT(b::viscosity(c + 0.001), b::viscosity(c)) << c;
    EXPECT_LT(b::surface_tension(c + 0.001), b::surface_tension(c)) << c;
  }
  // Levels off: between 5.5 and 12 wt % the surface tension changes by less than 1e-6 N/m.
  EXPECT_LT(b::surface_tension(0.05547) - b::surface_tension(0.12), 1e-6);
  // Clamped outside the validity range.
  EXPECT_EQ(b::viscosity(-0.1), b::viscosity(0.0));
  EXPECT_EQ(b::viscosity(0.5), b::viscosity(0.12));
  std::printf("measured: mu(0.03) = %.4g Pa s, mu(0.09) = %.4g Pa s, gamma(0.01) = %.5g N/m\n", b::viscosity(0.03), b::viscosity(0.09),
              b::surface_tension(0.01));
}

TEST(BinderSolution, WashburnFillTimesMatchHandValuesAndTheStepIsExact) {
  // Pores of a 2 mm API: 0.1 x 33.51 mm^3 of liquid at 1000 kg/m^3 = 3.3510e-6 kg. Fill time w^2 / K with
  // K = c rho^2 gamma cos(theta) / (2 mu), c = 3.65e-17 m^5: water 0.014819 s, the WBA solution (5.547 wt %:
  // mu = 0.05, gamma = 0.0410319) 1.5035 s (hand values; SPEC §5 quotes ~0.015 s and ~1.5 s).
  const double wmax = 0.1 * 4.0 / 3.0 * M_PI * 8e-9 * 1000;
  const double Kw = b::washburn_rate_constant(3.65e-17, 1000, 0.0741, kTheta, 8.9e-4);
  const double Kb = b::washburn_rate_constant(3.65e-17, 1000, 0.0410319, kTheta, 0.05);
  EXPECT_NEAR(wmax * wmax / Kw, 0.014819319, 1e-8);
  EXPECT_NEAR(wmax * wmax / Kb, 1.5035048, 1e-6);
  const double Ks = b::washburn_rate_constant(3.65e-17, 1000, b::surface_tension(0.12), kTheta, b::viscosity(0.12));
  std::printf("measured: pore fill times of a 2 mm API: water %.4f s, 5.547 wt %% %.3f s, 12 wt %% %.2f s\n", wmax * wmax / Kw,
              wmax * wmax / Kb, wmax * wmax / Ks);
  // The step integrates dw/dt = K / (2w) exactly: 1000 small steps = one large step = sqrt(K t).
  double w = 0;
  for (int k = 0; k < 1000; ++k) w += b::washburn_uptake(w, Kb, 1e-3, 1.0, 1.0);
  EXPECT_NEAR(w, std::sqrt(Kb * 1.0), 1e-12 * w);
  EXPECT_NEAR(b::washburn_uptake(0, Kb, 1.0, 1.0, 1.0), std::sqrt(Kb), 1e-18);
  // Limited by the external liquid and the pore room.
  EXPECT_EQ(b::washburn_uptake(0, Kw, 1.0, 1e-7, 1.0), 1e-7);
  EXPECT_EQ(b::washburn_uptake(0, Kw, 1.0, 1.0, 2e-7), 2e-7);
}

TEST(BinderSolution, DissolutionReachesNinetyFivePercentInOneSecondAndMatchesRk4) {
  const double cs = 0.12, k = b::dissolution_rate_constant(cs);
  EXPECT_NEAR(k, std::log(0.886 / 0.006 * 0.12) / 0.88, 1e-12);  // 3.2667 1/s
  EXPECT_NEAR(b::dissolved_concentration(0, cs, k, 1.0), 0.95 * cs, 1e-12);
  // Independent check: RK4 on dc/dt = k (cs - c)(1 - c), 10^4 steps over 2 s, against the exact step.
  double c = 0;
  const int n = 10000;
  const double h = 2.0 / n;
  auto f = [&](double x) { return k * (cs - x) * (1 - x); };
  for (int i = 0; i < n; ++i) {
    const double k1 = f(c), k2 = f(c + 0.5 * h * k1), k3 = f(c + 0.5 * h * k2), k4 = f(c + h * k3);
    c += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  EXPECT_NEAR(b::dissolved_concentration(0, cs, k, 2.0), c, 1e-12);
  // The step composes exactly: two half steps = one step.
  const double c_half = b::dissolved_concentration(0.02, cs, k, 0.3);
  EXPECT_NEAR(b::dissolved_concentration(c_half, cs, k, 0.3), b::dissolved_concentration(0.02, cs, k, 0.6), 1e-14);
  // Mass: a droplet of 4.19e-6 kg water (r = 1 mm) gains m with (m_b + m) / (m_w + m_b + m) = c'.
  const double mw = 4.18879e-6, m = b::dissolved_mass(mw, 0, cs, k, 1.0, 1.0);
  EXPECT_NEAR(m / (mw + m), 0.95 * cs, 1e-12);
  // Limited by the powder left; a saturated liquid takes nothing; diluting it lets it take binder again.
  EXPECT_EQ(b::dissolved_mass(mw, 0, cs, k, 1.0, 1e-9), 1e-9);
  const double msat = mw * cs / (1 - cs);
  EXPECT_EQ(b::dissolved_mass(mw, msat, cs, k, 1.0, 1.0), 0.0);
  EXPECT_GT(b::dissolved_mass(2 * mw, msat, cs, k, 1.0, 1.0), 0.0);
  std::printf("measured: dissolution k = %.4f 1/s; c(1 s) = %.6f (95 %% of 0.12 = 0.114)\n", k, b::dissolved_concentration(0, cs, k, 1.0));
}

TEST(Bridge, VolumeRuptureAndForcesMatchHandValues) {
  const double th = 1.0487, g = 0.0741;
  // Shi & McCarthy: equal spheres give (1 - sqrt(3)/2)/2 = 0.0669873 of the liquid; a wall half of it.
  EXPECT_NEAR(br::volume_share(1.0, 2e-3, 2e-3), 0.0669872981, 1e-10);
  EXPECT_EQ(br::wall_volume_share(1.0), 0.5);
  EXPECT_NEAR(br::volume_share(1.0, 2e-3, 1e3), 0.5, 2e-3);  // a huge sphere tends to the wall as 1 - sqrt(2 r_i / r_j)
  // Lian: S_c = (1 + theta/2) V^(1/3): 1 mm^3 -> 1.52435 mm.
  EXPECT_NEAR(br::rupture_distance(1e-9, th), 1.52435e-3, 1e-12);
  // Capillary, r = 2 mm spheres, V = 1e-10 m^3, S = 10 um (hand values from the formulas of SPEC §4).
  EXPECT_NEAR(br::capillary_pp(2e-3, 2e-3, g, th, 1e-10, 1e-5), 4.3838469e-4, 1e-11);
  EXPECT_NEAR(br::capillary_pw(2e-3, g, th, 1e-10, 1e-5), 8.6053239e-4, 1e-11);
  EXPECT_NEAR(br::capillary_pw_rabinovich(2e-3, g, th, 1e-10, 1e-5), 8.7676939e-4, 1e-11);
  // Contact limit: 4 pi r gamma cos(theta) with the reduced radius; gaps below S_min act as S_min.
  const double contact = 4 * M_PI * 1e-3 * g * std::cos(th);
  // (at S_min with V = 1 mm^3 the bracket is 1 - 1/sqrt(1 + 3.2e5) = 0.9982)
  EXPECT_NEAR(br::capillary_pp(2e-3, 2e-3, g, th, 1e-9, 1e-9), contact, 2e-3 * contact);
  EXPECT_EQ(br::capillary_pp(2e-3, 2e-3, g, th, 1e-10, 0.0), br::capillary_pp(2e-3, 2e-3, g, th, 1e-10, br::kMinGap));
  // Decreasing with the gap.
  EXPECT_GT(br::capillary_pp(2e-3, 2e-3, g, th, 1e-10, 1e-5), br::capillary_pp(2e-3, 2e-3, g, th, 1e-10, 2e-5));
  // Viscous dampers (force per relative speed): mu = 0.05, R* = 1 mm, S = 10 um; at v = 0.1 m/s Reynolds'
  // 6 pi mu R*^2 v / S = 9.42477796e-3 N and Goldman-Cox-Brenner's (8/15 ln(R*/S) + 0.9588) 6 pi mu R* v =
  // 3.21845872e-4 N.
  EXPECT_NEAR(br::normal_damping(0.05, 1e-3, 1e-5) * 0.1, 9.42477796e-3, 1e-12);
  EXPECT_NEAR(br::tangential_damping(0.05, 1e-3, 1e-5) * 0.1, 3.21845872e-4, 1e-12);
  EXPECT_EQ(br::tangential_damping(0.05, 1e-3, 1.0), 0.0);  // the log form would turn negative: clamped
  EXPECT_NEAR(br::capillary_number(0.05, 0.1, 0.05), 0.1, 1e-15);
  // Stiffness at the worst case of the reference systems (12 wt %, S = S_min, two 2 mm API of 5.2e-5 kg):
  // m*/c = 2.3e-6 s, below the thesis' 2.707e-6 s step, so the damper is treated implicitly (WetTerms).
  const double m_api = 4.0 / 3.0 * M_PI * 8e-9 * 1557, c = br::normal_damping(b::viscosity(0.12), 1e-3, br::kMinGap);
  std::printf("measured: lubrication at 12 wt %%, S_min: damping %.3f kg/s, m*/c = %.3e s\n", c, m_api / 2 / c);
  EXPECT_NEAR(c, 6 * M_PI * 0.59 * 1e-6 / 1e-6, 1e-12 * c);
}

TEST(WetTerms, TheDampersStepIsExactUnderConstantForcesAndTheBridgeForceSplitsAsStated) {
  // m dv/dt = F - c v over a step dt: v' = v e^{-a} + (F / c)(1 - e^{-a}), a = c dt / m. An explicit kick
  // with the damper's force -c (phi(a) v + psi(a) dt F / m) gives exactly that, for soft and for stiff
  // dampers (a = 1e-6 ... 1e3), with and without the other force; the factors against their series.
  const double m = 2.6e-5, dt = 2.7e-6, v = 0.3;
  for (double ratio : {1e-6, 1e-2, 0.3, 1.0, 1e3}) {
    const double c = ratio * m / dt, ce = wt::implicit_damping(c, m, dt);
    EXPECT_NEAR(v - ce * v * dt / m, v * std::exp(-ratio), 1e-15);
    EXPECT_LE(ce, c);
    EXPECT_LE(ce * dt / m, 1.0 + 1e-15);  // never reverses the relative velocity, whatever c (1 - e^-a)
    for (double F : {-2e-3, 5e-4}) {
      const double Fd = -c * (wt::damper_decay(ratio) * v + wt::damper_kick(ratio) * dt * F / m);
      const double exact = v * std::exp(-ratio) + F / c * -std::expm1(-ratio);
      EXPECT_NEAR(v + dt * (F + Fd) / m, exact, 1e-14 * (std::fabs(exact) + std::fabs(v))) << ratio << " " << F;
    }
  }
  // The factors against their full series, phi = sum (-D)^k / (k + 1)!, psi = sum (-D)^k / (k + 2)! (20
  // terms: converged to round-off for D <= 1), on both sides of the switches to the short forms.
  for (double D : {0.0, 1e-9, 1e-4, 9.99e-4, 1.001e-3, 1e-2, 0.1, 0.5, 1.0}) {
    double phi = 0, psi = 0, term = 1;  // term = (-D)^k / (k + 1)!
    for (int k = 0; k < 20; ++k) {
      phi += term;
      psi += term / (k + 2);
      term *= -D / (k + 2);
    }
    EXPECT_NEAR(wt::damper_decay(D), phi, 1e-15) << D;
    EXPECT_NEAR(wt::damper_kick(D), psi, 3e-13) << D;  // (1 - phi) / D above the series: ~1e-13 at 1e-3
  }
  EXPECT_NEAR(wt::damper_decay(1e3), 1e-3, 1e-18);  // stiff: 1 / D
  EXPECT_NEAR(wt::damper_kick(1e3), 1e-3 - 1e-6, 1e-18);
  EXPECT_NEAR(wt::implicit_damping(1e9, m, dt), m / dt, 1e-6 * m / dt);  // stiff: m / dt
  // Bridge force: capillary only below the switch; above it the normal part adds -c_n' v_n and the
  // tangential part is -c_t' v_t (on 2/7 m*), perpendicular to the normal.
  const Vec3 n{0, 0, 1}, vrel{0.05, 0.0, -0.2};
  const double mu = 0.05, gamma = 0.04, Rs = 1e-3, S = 2e-5, fcap = 3e-4, ms = 2.6e-5;
  const wt::BridgeForce slow = wt::bridge_force(n, vrel, S, fcap, mu, gamma, Rs, ms, dt, true, 1.0);  // Ca = 0.26 < 1
  EXPECT_FALSE(slow.viscous);
  EXPECT_EQ(slow.normal.z, -fcap);
  EXPECT_EQ(norm(slow.tangential), 0.0);
  EXPECT_NEAR(slow.ca, mu * norm(vrel) / gamma, 1e-15);
  const wt::BridgeForce f = wt::bridge_force(n, vrel, S, fcap, mu, gamma, Rs, ms, dt, true, 1e-3);
  EXPECT_TRUE(f.viscous);
  const double cn = wt::implicit_damping(br::normal_damping(mu, Rs, S), ms, dt);
  const double ct = wt::implicit_damping(br::tangential_damping(mu, Rs, S), 2.0 / 7.0 * ms, dt);
  EXPECT_NEAR(f.normal.z, -fcap + cn * 0.2, 1e-15);
  EXPECT_NEAR(f.tangential.x, -ct * 0.05, 1e-15);
  EXPECT_EQ(f.tangential.z, 0.0);
  EXPECT_EQ(f.stiff, br::normal_damping(mu, Rs, S) * dt > ms || br::tangential_damping(mu, Rs, S) * dt > 2.0 / 7.0 * ms);
  const wt::BridgeForce off = wt::bridge_force(n, vrel, S, fcap, mu, gamma, Rs, ms, dt, false, 1e-3);  // liquid.viscous: false
  EXPECT_FALSE(off.viscous);
  std::printf("measured: c dt/m = 1e3 -> effective damper %.6g x m/dt; bridge normal force %.6e N (capillary %.1e)\n",
              wt::implicit_damping(1e3 * m / dt, m, dt) * dt / m, f.normal.z, -fcap);
}

namespace {
// One step of linear normal dampers on a network of particles moving along one common normal (1-D), with
// the functions WetModel::bridge_forces applies (wet_terms.hpp): each bridge (i, j; j < 0 a fixed partner,
// a wall) with coefficient c, the masses m. Loads: "pair" c dt / m* of each bridge alone, "summed" the
// members' summed loads dt (C_i / m_i + C_j / m_j) (the form before 2026-12-21), "limited" the pair loads
// with each particle's dampers scaled by wet::damper_limit of the share sum_b c_b phi(L_b) dt / m its
// bridges take (the form now).
enum class Loads { pair, summed, limited };
struct Net {
  std::vector<double> m;
  std::vector<std::pair<int, int>> b;
  double c = 0;
};
void damper_step(const Net& net, std::vector<double>& v, double dt, Loads mode) {
  const std::size_t n = v.size();
  const Vec3 nz{0, 0, 1};
  wt::BridgeDampers d;
  d.cn = net.c;
  d.active = true;
  std::vector<double> C(n, 0.0), share(n, 0.0), F(n, 0.0);
  auto pair_load = [&](int i, int j) { return net.c * dt * (1 / net.m[std::size_t(i)] + (j >= 0 ? 1 / net.m[std::size_t(j)] : 0.0)); };
  for (auto [i, j] : net.b) {
    C[std::size_t(i)] += net.c;
    if (j >= 0) C[std::size_t(j)] += net.c;
    const double phi = wt::damper_factors(pair_load(i, j)).decay;
    share[std::size_t(i)] += net.c * phi * dt / net.m[std::size_t(i)];
    if (j >= 0) share[std::size_t(j)] += net.c * phi * dt / net.m[std::size_t(j)];
  }
  for (auto [i, j] : net.b) {
    const double u = v[std::size_t(i)] - (j >= 0 ? v[std::size_t(j)] : 0.0);
    double L = pair_load(i, j), s = 1;
    if (mode == Loads::summed) L = dt * (C[std::size_t(i)] / net.m[std::size_t(i)] + (j >= 0 ? C[std::size_t(j)] / net.m[std::size_t(j)] : 0.0));
    if (mode == Loads::limited) s = std::min(wt::damper_limit(share[std::size_t(i)]), j >= 0 ? wt::damper_limit(share[std::size_t(j)]) : 1.0);
    const wt::DamperFactors f = wt::damper_factors(L);
    const double fz = wt::bridge_force_factors(nz, Vec3{0, 0, u}, Vec3{}, 0.0, d, f, wt::DamperFactors{}, s, 1.0).normal.z;
    F[std::size_t(i)] += fz;
    if (j >= 0) F[std::size_t(j)] -= fz;
  }
  for (std::size_t k = 0; k < n; ++k) v[k] += dt * F[k] / net.m[k];
}
}  // namespace

TEST(WetTerms, ManyBridgesAtALargeStepStayStableWithTheLimitedPairLoads) {
  // A particle held by k bridges (partners fixed: walls), and a free cluster of equal particles all bridged
  // to each other, at a step where each damper alone has a = c dt / m = 23 (the worst case at a
  // 20x step). With each bridge's factor from its own pair's load alone the dampers act together like one
  // Jacobi step: v' = v (1 - k a phi(a)) = v (1 - k (1 - e^{-a})), unstable once that passes -1 (k = 3
  // here). With the limit (wet::damper_limit) each particle's dampers take at most its whole velocity with
  // its partners held: the star stops and never reverses, a bridged cluster's kinetic energy never grows.
  // (The summed loads, the form before, were stable too: the star's v e^{-k a} exactly.)
  const double m = 2.6e-5, dt = 5.4e-5, a = 23, c = a * m / dt;
  auto star = [&](int k, Loads mode, int steps, bool* reversed = nullptr) {
    Net net{{m}, {}, c};
    for (int b = 0; b < k; ++b) net.b.push_back({0, -1});
    std::vector<double> v{0.1};
    for (int s = 0; s < steps; ++s) {
      damper_step(net, v, dt, mode);
      if (reversed && v[0] < -1e-15) *reversed = true;  // (stopped: 0 to round-off)
    }
    return v[0];
  };
  for (int k : {1, 2, 3, 6, 12}) {
    bool reversed = false;
    EXPECT_LT(std::fabs(star(k, Loads::limited, 50, &reversed)), 1e-9) << k;
    EXPECT_FALSE(reversed) << k;
    EXPECT_NEAR(star(k, Loads::summed, 1), 0.1 * std::exp(-k * a), 1e-15) << k;
  }
  EXPECT_NEAR(star(1, Loads::limited, 1), 0.1 * std::exp(-a), 1e-15);  // one bridge: the pair's exact decay
  EXPECT_GT(std::fabs(star(3, Loads::pair, 50)), 1.0);                    // unlimited, 3 bridges: 1 - 3 (1 - e^-a) = -2
  EXPECT_GT(std::fabs(star(6, Loads::pair, 20)), 1e6);                    // 6 bridges: -5 per step
  // A cluster of 7 particles each bridged to the other 6: unlimited, a velocity mode changes by
  // 1 - 7 a phi(2a) = -2.5 per step.
  auto cluster = [&](Loads mode) {
    Net net{std::vector<double>(7, m), {}, c};
    for (int i = 0; i < 7; ++i)
      for (int j = i + 1; j < 7; ++j) net.b.push_back({i, j});
    std::vector<double> v{0.1, -0.05, 0.02, -0.08, 0.06, -0.03, -0.02};
    double ke0 = 0, worst = 0;
    for (double x : v) ke0 += x * x;
    for (int s = 0; s < 60; ++s) {
      damper_step(net, v, dt, mode);
      double ke = 0;
      for (double x : v) ke += x * x;
      worst = std::max(worst, ke / ke0);
    }
    return worst;
  };
  const double grow_limited = cluster(Loads::limited), grow_summed = cluster(Loads::summed), grow_pair = cluster(Loads::pair);
  std::printf("measured: a = 23: star of 6 bridges, limited pair loads: v x %.3e per step; unlimited x %.2f; cluster of 7, largest "
              "kinetic energy over 60 steps: %.3g (limited), %.3g (summed) against %.3g (unlimited) of the start\n",
              star(6, Loads::limited, 1) / 0.1, star(6, Loads::pair, 1) / 0.1, grow_limited, grow_summed, grow_pair);
  EXPECT_LE(grow_limited, 1.0);
  EXPECT_LE(grow_summed, 1.0);
  EXPECT_GT(grow_pair, 1e6);
}

TEST(WetTerms, ABridgedChainMovingTogetherKeepsItsVelocitiesWithThePairLoads) {
  // Why the pair loads: bridged neighbours in a flowing bed move nearly together, and the summed loads damp
  // each pair as if its members' other partners were held. A chain of 8 equal particles, each bridged to
  // the next, at a = c dt / m = 0.1 (the WBA solution's pair bridge at S_min at the reference step), starts
  // in its smoothest relative mode on top of a common velocity; exact: each mode k of the chain's graph
  // Laplacian (eigenvalues 2 - 2 cos(k pi / 8), vectors cos((i + 1/2) k pi / 8)) decays by
  // e^{-a lambda_k} per step. Both forms are first order: the pair loads damp at phi(2a) = 0.91 of the rate,
  // the summed loads of the interior bridges at phi(4a) = 0.82, so after 20 steps the smooth mode's
  // amplitude is off by ~3 % with the pair loads (limited: none is scaled here, the shares are
  // 2 a phi(2a) < 1) and ~5 % with the summed ones. The chain's most alternating mode, each particle moving
  // against both neighbours, goes the other way (there the summed load is the interior bridges' exact one
  // and the pair loads over-damp it by 5 % a step); the film scene's mean viscous force, docs/wet.md "The
  // dampers' loads", says which kind a bed has: 15 % low at the reference step with the summed loads, 1 %
  // with the pair loads.
  const int N = 8;
  const double m = 2.6e-5, dt = 2.70734e-6, a = 0.1, c = a * m / dt;
  Net net{std::vector<double>(N, m), {}, c};
  for (int i = 0; i + 1 < N; ++i) net.b.push_back({i, i + 1});
  auto mode = [&](int k, int i) { return std::cos((i + 0.5) * k * M_PI / N); };
  auto run = [&](int k, Loads loads) {
    std::vector<double> v(N);
    for (int i = 0; i < N; ++i) v[std::size_t(i)] = 0.5 + 0.01 * mode(k, i);
    for (int s = 0; s < 20; ++s) damper_step(net, v, dt, loads);
    // The mode's amplitude now (the common velocity is mode 0 and stays).
    double amp = 0, norm2 = 0;
    for (int i = 0; i < N; ++i) {
      amp += v[std::size_t(i)] * mode(k, i);
      norm2 += mode(k, i) * mode(k, i);
    }
    return amp / norm2 / 0.01;
  };
  auto exact = [&](int k) { return std::exp(-20 * a * (2 - 2 * std::cos(k * M_PI / N))); };
  const double e1p = run(1, Loads::limited) / exact(1) - 1, e1s = run(1, Loads::summed) / exact(1) - 1;
  const double e7p = run(7, Loads::limited) / exact(7) - 1, e7s = run(7, Loads::summed) / exact(7) - 1;
  EXPECT_DOUBLE_EQ(run(1, Loads::limited), run(1, Loads::pair));  // no share above 1: nothing scaled
  std::printf("measured: chain of 8 at a = 0.1, 20 steps: smoothest mode's amplitude off by %+.3e (pair loads), %+.3e (summed); "
              "most alternating mode %+.3e (pair), %+.3e (summed)\n", e1p, e1s, e7p, e7s);
  EXPECT_LT(std::fabs(e1p), 0.6 * std::fabs(e1s));
  // The first-order estimate of the pair loads' error, (1 - phi(2a)) x the mode's decay exponent, within 15 %.
  const double first_order = (1 - wt::damper_factors(2 * a).decay) * 20 * a * (2 - 2 * std::cos(M_PI / N));
  EXPECT_NEAR(e1p, first_order, 0.15 * first_order);
  EXPECT_LT(std::fabs(e7s), std::fabs(e7p));  // the trade-off, stated above
}

TEST(WetTerms, AbsorptionTakesWhatTheApiHasRoomForInTheDropletsProportions) {
  const double rho = 1000, w = 3e-7, bnd = 1.8e-8, rmin = 1e-4;  // a droplet of 3.18e-7 kg, c = 0.0566
  // Room for a third: taken in the droplet's proportions; the rest stays a droplet (r = 0.37 mm > rmin).
  const wt::Absorption part = wt::absorb(1.06e-7, w, bnd, rmin, rho);
  EXPECT_NEAR(part.mass, 1.06e-7, 1e-22);
  EXPECT_NEAR(part.water + part.binder, part.mass, 1e-22);
  EXPECT_NEAR(part.binder / part.mass, bnd / (w + bnd), 1e-14);
  EXPECT_FALSE(part.whole);
  // Room for all of it but 1e-12 kg: what would be left (r = 6.2 um) is below rmin, so all is taken.
  const wt::Absorption nearly = wt::absorb(w + bnd - 1e-12, w, bnd, rmin, rho);
  EXPECT_TRUE(nearly.whole);
  EXPECT_EQ(nearly.water, w);
  EXPECT_EQ(nearly.binder, bnd);
  EXPECT_TRUE(wt::absorb(1.0, w, bnd, rmin, rho).whole);  // plenty of room
  // Saturated API (room <= 0), or nothing to take: the droplet bounces.
  EXPECT_EQ(wt::absorb(0.0, w, bnd, rmin, rho).mass, 0.0);
  EXPECT_EQ(wt::absorb(-1e-9, w, bnd, rmin, rho).mass, 0.0);
  EXPECT_EQ(wt::absorb(1e-7, 0, 0, rmin, rho).mass, 0.0);
  // Retention room: MCC-like limit 1.2 kg/kg of 5.2e-5 kg solid, holding 4e-5 kg.
  EXPECT_NEAR(wt::retention_room(1.2, 5.2e-5, 4e-5), 2.24e-5, 1e-20);
  // Pore room: porosity 0.3 of a 1 mm sphere filled with water holds 1.2566371e-6 kg.
  EXPECT_NEAR(wt::pore_room(0.3, 1e-3, rho, 0.0), 0.3 * 4.0 / 3.0 * M_PI * 1e-9 * rho, 1e-18);
  EXPECT_NEAR(wt::pore_room(0.3, 1e-3, rho, 2e-7), 1.0566371e-6, 1e-13);
}

TEST(WetTerms, BridgesTakeTheirSharesAndMixViscosityAndSurfaceTensionByVolume) {
  const double rho = 1000, r = 2e-3;
  // Equal spheres with the same liquid: each gives 6.699 % (Shi & McCarthy), the bridge liquid is theirs.
  const double w = 1e-7, bnd = 5.87e-9, c = bnd / (w + bnd);
  const wt::BridgeLiquid same = wt::pair_bridge(w, bnd, r, w, bnd, r, rho, kTheta);
  EXPECT_NEAR((same.wi + same.bi) / (w + bnd), 0.0669872981, 1e-10);
  EXPECT_NEAR(same.bi / (same.wi + same.bi), c, 1e-14);  // each side gives in its own proportions
  EXPECT_NEAR(same.mu, b::viscosity(c), 1e-15);
  EXPECT_NEAR(same.gamma, b::surface_tension(c), 1e-15);
  EXPECT_NEAR(same.rupture, (1 + kTheta / 2) * std::cbrt(2 * 0.0669872981 * (w + bnd) / rho), 1e-12);
  // Water on one side, saturated binder solution (c = 0.12) on the other, twice the volume: the bridge's
  // viscosity is the volume-weighted mean of 8.9e-4 and 0.59 Pa s (1/3, 2/3), not of their logarithms.
  const double ws = 2e-7 * 0.88, bs = 2e-7 * 0.12;
  const wt::BridgeLiquid mix = wt::pair_bridge(1e-7, 0, r, ws, bs, r, rho, kTheta);
  const double va = mix.wi + mix.bi, vc = mix.wj + mix.bj;
  EXPECT_NEAR(vc / va, 2.0, 1e-12);
  EXPECT_EQ(mix.bi, 0.0);
  EXPECT_NEAR(mix.mu, (8.9e-4 + 2 * 0.59) / 3, 1e-12);
  EXPECT_NEAR(mix.gamma, (b::surface_tension(0) + 2 * b::surface_tension(0.12)) / 3, 1e-15);
  // A smaller partner takes less of the larger sphere's liquid (V_i falls with r_j / (r_i + r_j)).
  EXPECT_LT(wt::pair_bridge(w, 0, r, w, 0, 0.5e-3, rho, kTheta).wi, same.wi);
  // Wall: half of the particle's liquid, its properties.
  const wt::BridgeLiquid wall = wt::wall_bridge(w, bnd, rho, kTheta);
  EXPECT_NEAR(wall.wi, w / 2, 1e-22);
  EXPECT_NEAR(wall.bi, bnd / 2, 1e-22);
  EXPECT_EQ(wall.wj + wall.bj, 0.0);
  EXPECT_NEAR(wall.mu, b::viscosity(c), 1e-15);
  EXPECT_NEAR(wall.rupture, (1 + kTheta / 2) * std::cbrt((w + bnd) / 2 / rho), 1e-12);
  // Dissolution: a crumb that would be left below its stable radius goes whole.
  const double k = b::dissolution_rate_constant(0.12);
  const double gain = wt::dissolution(4e-6, 0, 0.12, k, 1e-3, 1.0, 1200, 1e-5);
  EXPECT_NEAR(gain, b::dissolved_mass(4e-6, 0, 0.12, k, 1e-3, 1.0), 1e-20);
  EXPECT_EQ(wt::dissolution(4e-6, 0, 0.12, k, 1e-3, gain * 1.001, 1200, 1e-5), gain * 1.001);
  EXPECT_EQ(wt::dissolution(4e-6, 4e-6 * 0.12 / 0.88, 0.12, k, 1e-3, 1.0, 1200, 1e-5), 0.0);  // saturated
  std::printf("measured: equal-sphere share %.7f; mixed bridge mu %.6f Pa s (volume mean 0.393627)\n", (same.wi + same.bi) / (w + bnd), mix.mu);
}

TEST(WetTerms, SetLiquidChangesTheSurfaceLiquidAndKeepsThePores) {
  // PBM -> DEM (wet::set_liquid): liquid a wet particle gains arrives on its surface at c_new; liquid it
  // loses leaves the surface in its proportions, the pores only once the surface is empty; each part keeps
  // its concentration; a dry one takes it all on its surface at c_new; pore liquid beyond the pores'
  // capacity moves to the surface. Hand values, to round-off.
  const wt::LiquidSet now{0.6, 0.03, 0.3, 0.015};  // kg: surface c = 0.0476, pores the same
  const wt::LiquidSet a = wt::set_liquid(now, 2 * 0.945, 0.1, 10.0);  // gains 0.945 kg at c = 0.1
  EXPECT_NEAR(a.ew, 0.6 + 0.8505, 1e-14);
  EXPECT_NEAR(a.eb, 0.03 + 0.0945, 1e-15);
  EXPECT_EQ(a.iw, 0.3);
  EXPECT_EQ(a.ib, 0.015);
  const wt::LiquidSet half = wt::set_liquid(now, 0.5 * 0.945, 0.1, 10.0);  // loses 0.4725 of the 0.63 kg surface
  EXPECT_NEAR(half.ew, 0.15, 1e-15);
  EXPECT_NEAR(half.eb, 0.0075, 1e-16);
  EXPECT_EQ(half.iw, 0.3);
  EXPECT_EQ(half.ib, 0.015);
  const wt::LiquidSet low = wt::set_liquid(now, 0.105, 0.1, 10.0);  // below the 0.315 kg of pore liquid
  EXPECT_EQ(low.ew + low.eb, 0.0);
  EXPECT_NEAR(low.iw, 0.1, 1e-15);
  EXPECT_NEAR(low.ib, 0.005, 1e-16);
  const wt::LiquidSet dry = wt::set_liquid(wt::LiquidSet{}, 0.5, 0.05, 10.0);
  EXPECT_NEAR(dry.ew, 0.475, 1e-15);
  EXPECT_NEAR(dry.eb, 0.025, 1e-15);
  EXPECT_EQ(dry.iw + dry.ib, 0.0);
  // Pores of 0.21 kg: of the 0.315 kg in them, 0.105 kg (1/3 of each part) moves to the surface.
  const wt::LiquidSet full = wt::set_liquid(now, 3 * 0.945, 0.0, 0.21);
  EXPECT_NEAR(full.iw + full.ib, 0.21, 1e-14);
  EXPECT_NEAR(full.iw, 0.2, 1e-14);
  EXPECT_NEAR(full.ew + full.eb + full.iw + full.ib, 3 * 0.945, 1e-14);
  EXPECT_NEAR(full.eb, 0.03 + 0.005, 1e-15);
  const wt::LiquidSet none = wt::set_liquid(now, -1.0, 0.0, 1.0);
  EXPECT_EQ(none.ew + none.eb + none.iw + none.ib, 0.0);
}

TEST(BridgeBatch, TheBatchedBridgesGiveTheScalarGeometryAndCapillaryForceBits) {
  // bridge_batch (vectorised, AVX2 where the CPU has it) must give the bits of the scalar forms that
  // WetModel::bridge_forces used before it, over bridges in overlap, below the minimum gap (the clamp),
  // in the open gap and beyond any rupture distance, of unequal sizes and masses.
  using namespace granulate::dem;
  using granulate::Vec3;
  granulate::test::Lcg u{7};
  auto vec = [&](double s) { return u.vec(s); };
  const double cos_theta = std::cos(1.04877);
  auto same = [](double x, double y) { return std::memcmp(&x, &y, sizeof x) == 0; };
  int overlap = 0, clamped = 0, open = 0, cases = 0;
  for (int round = 0; round < 300; ++round) {
    BridgeBatch bt;
    struct In {
      Vec3 d, vi, wi, vj, wj;
      double ri, rj, mi, mj, V, gamma;
    } in[BridgeBatch::kB];
    const int n = 1 + round % BridgeBatch::kB;
    for (int l = 0; l < n; ++l) {
      In& c = in[l];
      c.ri = 1e-3 + 2e-3 * u();
      c.rj = 1e-3 + 2e-3 * u();
      c.mi = 1557 * 4.0 / 3.0 * M_PI * c.ri * c.ri * c.ri;
      c.mj = 1000 * 4.0 / 3.0 * M_PI * c.rj * c.rj * c.rj;
      const Vec3 dir = granulate::normalized(vec(1.0));
      // gap: overlap up to 5 % of the radii, below S_min (1e-6 m), or open up to 1 mm
      const int kind = l % 3;
      const double S = kind == 0 ? -0.05 * (c.ri + c.rj) * u() : kind == 1 ? bridge::kMinGap * u() : 1e-3 * u();
      c.d = dir * (c.ri + c.rj + S);
      c.vi = vec(2.0);
      c.vj = vec(2.0);
      c.wi = vec(300.0);
      c.wj = vec(300.0);
      c.V = 1e-10 * (0.01 + u());
      c.gamma = 0.03 + 0.05 * u();
      bt.dx[l] = c.d.x; bt.dy[l] = c.d.y; bt.dz[l] = c.d.z;
      bt.ri[l] = c.ri; bt.rj[l] = c.rj; bt.mi[l] = c.mi; bt.mj[l] = c.mj;
      bt.vix[l] = c.vi.x; bt.viy[l] = c.vi.y; bt.viz[l] = c.vi.z; bt.wix[l] = c.wi.x; bt.wiy[l] = c.wi.y; bt.wiz[l] = c.wi.z;
      bt.vjx[l] = c.vj.x; bt.vjy[l] = c.vj.y; bt.vjz[l] = c.vj.z; bt.wjx[l] = c.wj.x; bt.wjy[l] = c.wj.y; bt.wjz[l] = c.wj.z;
      bt.V[l] = c.V;
      bt.gamma[l] = c.gamma;
    }
    bridge_batch(bt, n, cos_theta);
    for (int l = 0; l < n; ++l) {
      const In& c = in[l];
      // The scalar forms, as bridge_forces wrote them.
      const double dist = granulate::norm(c.d);
      const Vec3 nrm = c.d / dist;
      const double S = dist - c.ri - c.rj;
      const double Rs = bridge::reduced_radius(c.ri, c.rj), ms = c.mi * c.mj / (c.mi + c.mj);
      const Vec3 arm_i = nrm * -(c.ri + 0.5 * S), arm_j = nrm * (c.rj + 0.5 * S);
      const Vec3 vrel = c.vi + cross(c.wi, arm_i) - c.vj - cross(c.wj, arm_j);
      const double fcap = bridge::capillary_pp_cos(c.ri, c.rj, c.gamma, cos_theta, c.V, S);
      const double want[] = {nrm.x, nrm.y, nrm.z, S, Rs, ms, vrel.x, vrel.y, vrel.z, fcap};
      const double got[] = {bt.nx[l], bt.ny[l], bt.nz[l], bt.S[l], bt.Rs[l], bt.ms[l], bt.vrx[l], bt.vry[l], bt.vrz[l], bt.fcap[l]};
      for (int e = 0; e < 10; ++e)
        ASSERT_TRUE(same(want[e], got[e])) << "lane " << l << " of round " << round << ", output " << e << ": " << want[e] << " against " << got[e];
      ++cases;
      if (S < 0) ++overlap;
      else if (S < bridge::kMinGap) ++clamped;
      else ++open;
    }
  }
  std::printf("measured: %d bridges bit-identical: %d in overlap, %d below the minimum gap, %d open\n", cases, overlap, clamped, open);
  EXPECT_GT(overlap, 500);
  EXPECT_GT(clamped, 500);
  EXPECT_GT(open, 500);
}
