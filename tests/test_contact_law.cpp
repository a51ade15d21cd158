// Closed-form checks of the pure contact functions (SPEC §2).
#include <gtest/gtest.h>

#include "granulate/dem/contact_law.hpp"

using namespace granulate;
using namespace granulate::dem;

TEST(ContactLaw, MixingRulesMatchHandValues) {
  // Two identical materials: E* = E / (2 (1 - nu^2)), G* = E / (4 (2 - nu)(1 + nu)).
  const double G = 1e6, nu = 0.3, E = youngs_modulus(G, nu);
  EXPECT_DOUBLE_EQ(E, 2.6e6);
  EXPECT_NEAR(effective_youngs(E, nu, E, nu), E / (2 * (1 - nu * nu)), 1e-9 * E);
  EXPECT_NEAR(effective_shear(E, nu, E, nu), E / (4 * (2 - nu) * (1 + nu)), 1e-9 * E);
}

TEST(ContactLaw, DampingBetaLimits) {
  EXPECT_DOUBLE_EQ(damping_beta(1.0), 0.0);
  const double l = std::log(0.575);
  EXPECT_NEAR(damping_beta(0.575), l / std::sqrt(l * l + M_PI * M_PI), 1e-15);
  EXPECT_LT(damping_beta(0.3), damping_beta(0.9));
}

TEST(ContactLaw, RayleighTimeOfThesisDroplet) {
  // SPEC §2: the thesis step 2.70734e-6 s is ~25 % of the droplet Rayleigh time (r = 1 mm, rho = 1000,
  // G = 1e8 Pa, nu = 0.25): T_R = pi 1e-3 sqrt(1e-5) / (0.1631 * 0.25 + 0.8766) = 1.0829e-5 s.
  const double tr = rayleigh_time(1e-3, 1000, 1e8, 0.25);
  EXPECT_NEAR(tr, M_PI * 1e-3 * std::sqrt(1e-5) / (0.1631 * 0.25 + 0.8766), 1e-18);
  EXPECT_NEAR(2.70734e-6 / tr, 0.25, 0.001);
}

TEST(ContactLaw, HertzCoefficientsClosedForm) {
  const PairParams p = make_pair_params(1e8, 0.3, 1e8, 0.3, 0.5, 0.3, 0.0);
  const double R = 5e-4, m = 1e-5, d = 1e-6;
  const auto c = HertzMindlin::coefficients(p, d, R, m);
  EXPECT_NEAR(c.fn_elastic, 4.0 / 3.0 * p.E_star * std::sqrt(R) * std::pow(d, 1.5), 1e-12 * c.fn_elastic);
  const double Sn = 2 * p.E_star * std::sqrt(R * d), St = 8 * p.G_star * std::sqrt(R * d);
  EXPECT_NEAR(c.cn, -2 * std::sqrt(5.0 / 6.0) * p.beta * std::sqrt(Sn * m), 1e-12 * c.cn);
  EXPECT_NEAR(c.kt, St, 1e-12 * St);
}

TEST(ContactLaw, CoulombCapAndSpringRescale) {
  const PairParams p = make_pair_params(1e8, 0.3, 1e8, 0.3, 1.0, 0.2, 0.0);  // no damping
  Vec3 xi{};
  const Vec3 n{0, 0, 1};
  // Large tangential slip in one step: the force must sit exactly on the cone.
  const auto f = contact_force<HertzMindlin>(p, n, 1e-6, {1.0, 0, 0}, 5e-4, 1e-5, 1e-4, xi);
  EXPECT_TRUE(f.sliding);
  EXPECT_NEAR(std::hypot(f.force.x, f.force.y), 0.2 * f.fn_elastic, 1e-12 * f.fn);
  EXPECT_LT(f.force.x, 0);  // opposes the slip
  const auto c = HertzMindlin::coefficients(p, 1e-6, 5e-4, 1e-5);
  EXPECT_NEAR(norm(xi) * c.kt, 0.2 * f.fn_elastic, 1e-9 * f.fn);  // stored spring carries the capped force
}

TEST(ContactLaw, TangentialSpringRotatesWithContactPlane) {
  const PairParams p = make_pair_params(1e8, 0.3, 1e8, 0.3, 1.0, 10.0, 0.0);
  Vec3 xi{1e-7, 0, 0};
  const double a = 0.1;
  const Vec3 n{std::sin(a), 0, std::cos(a)};  // plane tilted: the old spring has a normal component
  contact_force<HertzMindlin>(p, n, 1e-6, {0, 0, 0}, 5e-4, 1e-5, 1e-4, xi);
  EXPECT_NEAR(dot(xi, n), 0.0, 1e-20);
  EXPECT_NEAR(norm(xi), 1e-7, 1e-20);  // length preserved
}

TEST(ContactLaw, RollingMomentGuard) {
  // Uncapped: mu_r |F_n|. Capped so that dt M (R_i/I_i + R_j/I_j) = |w_rel|.
  EXPECT_DOUBLE_EQ(rolling_moment(0.01, 2.0, 100.0, 1e-6, 10.0, 0.0), 0.02);
  const double M = rolling_moment(0.01, 2.0, 1e-4, 1e-3, 10.0, 5.0);
  EXPECT_LT(M, 0.02);
  EXPECT_NEAR(1e-3 * M * 15.0, 1e-4, 1e-18);
}
