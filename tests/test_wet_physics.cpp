// Wet granulation physics as pure functions (SPEC §4-5): binder solution properties at their anchors,
// bridge volume, rupture distance, capillary and viscous forces against hand values, Washburn uptake and
// dissolution against their exact solutions and an independent integration.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "granulate/dem/binder_solution.hpp"
#include "granulate/dem/bridge.hpp"

namespace b = granulate::dem::binder;
namespace br = granulate::dem::bridge;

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
  const double Kw = b::washburn_rate_constant(3.65e-17, 1000, 0.0741, b::kContactAngle, 8.9e-4);
  const double Kb = b::washburn_rate_constant(3.65e-17, 1000, 0.0410319, b::kContactAngle, 0.05);
  EXPECT_NEAR(wmax * wmax / Kw, 0.014819319, 1e-8);
  EXPECT_NEAR(wmax * wmax / Kb, 1.5035048, 1e-6);
  const double Ks = b::washburn_rate_constant(3.65e-17, 1000, b::surface_tension(0.12), b::kContactAngle, b::viscosity(0.12));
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
  // Viscous: mu = 0.05, R* = 1 mm, v = 0.1 m/s, S = 10 um.
  EXPECT_NEAR(br::lubrication_normal(0.05, 1e-3, 0.1, 1e-5), 9.42477796e-3, 1e-12);
  EXPECT_NEAR(br::viscous_tangential(0.05, 1e-3, 0.1, 1e-5), 3.21845872e-4, 1e-12);
  EXPECT_NEAR(br::capillary_number(0.05, 0.1, 0.05), 0.1, 1e-15);
  // Stable step of the normal damper at the worst case of the reference systems (12 wt %, S = S_min,
  // two 2 mm API of 5.2e-5 kg): m*/c = 2.3e-6 s, below the thesis' 2.707e-6 s.
  const double m_api = 4.0 / 3.0 * M_PI * 8e-9 * 1557, c = br::normal_damping(b::viscosity(0.12), 1e-3, br::kMinGap);
  std::printf("measured: lubrication at 12 wt %%, S_min: damping %.3f kg/s, stable step m*/c = %.3e s\n", c, br::stable_step(m_api / 2, c));
  EXPECT_NEAR(br::stable_step(m_api / 2, c), m_api / 2 / (6 * M_PI * 0.59 * 1e-6 / 1e-6), 1e-15);
}
