// Normal impacts against Hertz theory (SPEC §2): the restitution coefficient realised by the damped
// Hertz-Mindlin law equals the input e, and an elastic impact lasts and peaks as Hertz predicts.
#include <gtest/gtest.h>

#include <cstdio>

#include "helpers.hpp"

using namespace granulate;
using namespace granulate::dem;
using namespace granulate::dem::test;

namespace {

struct ImpactResult {
  double restitution, duration, peak_force;
};

/// Sphere of radius 1 mm dropped (no gravity) at speed v onto the floor; integrates through the contact.
ImpactResult sphere_plane(double e, double v, NormalModel model = NormalModel::Hertz) {
  SceneConfig c = basic_scene(e);
  if (model == NormalModel::Linear) c.contact.normal_model = "linear";
  add_floor(c);
  add_particle(c, {0, 0, 1e-3 + 1e-6}, {0, 0, -v});
  System s = build(c);
  double peak = 0, t_in = -1, t_out = -1;
  for (int k = 0; k < 2000000; ++k) {
    s.step();
    if (in_contact(s, 0)) {
      if (t_in < 0) t_in = s.time - s.dt;  // contact began during this step
      peak = std::max(peak, std::fabs(s.p.f[0].z));
    } else if (t_in >= 0) {
      t_out = s.time - s.dt;
      break;
    }
  }
  return {s.p.v[0].z / v, t_out - t_in, peak};
}

ImpactResult sphere_sphere(double e, double v) {
  SceneConfig c = basic_scene(e);
  add_particle(c, {-1e-3 - 1e-6, 0, 0}, {0.5 * v, 0, 0});
  add_particle(c, {1e-3 + 1e-6, 0, 0}, {-0.5 * v, 0, 0});
  System s = build(c);
  double peak = 0, t_in = -1, t_out = -1;
  for (int k = 0; k < 2000000; ++k) {
    s.step();
    if (in_contact(s, 0)) {
      if (t_in < 0) t_in = s.time - s.dt;
      peak = std::max(peak, std::fabs(s.p.f[0].x));
    } else if (t_in >= 0) {
      t_out = s.time - s.dt;
      break;
    }
  }
  return {(s.p.v[1].x - s.p.v[0].x) / v, t_out - t_in, peak};
}

}  // namespace

class Restitution : public ::testing::TestWithParam<double> {};

TEST_P(Restitution, SpherePlaneMatchesInputWithinOnePercent) {
  const double e = GetParam();
  for (double v : {0.1, 1.0}) {  // velocity-independent for the Hertz + sqrt(S_n) damping law
    const ImpactResult r = sphere_plane(e, v);
    std::printf("measured: sphere-plane e_in = %g, v = %g m/s: e_out = %.6f (error %.2e)\n", e, v, r.restitution, r.restitution / e - 1);
    EXPECT_NEAR(r.restitution, e, 0.01 * e) << "v = " << v;
  }
}

TEST_P(Restitution, SphereSphereMatchesInputWithinOnePercent) {
  const double e = GetParam();
  const ImpactResult r = sphere_sphere(e, 1.0);
  std::printf("measured: sphere-sphere e_in = %g: e_out = %.6f (error %.2e)\n", e, r.restitution, r.restitution / e - 1);
  EXPECT_NEAR(r.restitution, e, 0.01 * e);
}

TEST_P(Restitution, LinearSpringDashpotMatchesInput) {
  const double e = GetParam();
  const ImpactResult r = sphere_plane(e, 1.0, NormalModel::Linear);
  EXPECT_NEAR(r.restitution, e, 0.01 * e);
}

INSTANTIATE_TEST_SUITE_P(Table, Restitution, ::testing::Values(0.3, 0.575, 0.9));

TEST(HertzImpact, ElasticSpherePlaneDurationAndPeakForce) {
  const double v = 1.0;
  const ImpactResult r = sphere_plane(1.0, v);
  const auto pp = make_pair_params(1e8, 0.3, 7.9e10, 0.3, 1.0, 0, 0);
  const double m = 2500 * 4.0 / 3.0 * M_PI * 1e-9;
  const double tc = hertz_contact_time(pp.E_star, 1e-3, m, v);
  const double fmax = hertz_peak_force(pp.E_star, 1e-3, m, v);
  EXPECT_NEAR(r.restitution, 1.0, 1e-3);
  std::printf("measured: sphere-plane elastic: t_c = %.5g s (Hertz %.5g, error %.2e), F_max = %.5g N (Hertz %.5g, error %.2e)\n",
              r.duration, tc, r.duration / tc - 1, r.peak_force, fmax, r.peak_force / fmax - 1);
  EXPECT_NEAR(r.duration, tc, 0.02 * tc);
  EXPECT_NEAR(r.peak_force, fmax, 0.02 * fmax);
}

TEST(HertzImpact, ElasticSphereSphereDurationAndPeakForce) {
  const double v = 1.0;  // relative speed
  const ImpactResult r = sphere_sphere(1.0, v);
  const auto pp = make_pair_params(1e8, 0.3, 1e8, 0.3, 1.0, 0, 0);
  const double m = 2500 * 4.0 / 3.0 * M_PI * 1e-9;
  const double tc = hertz_contact_time(pp.E_star, 0.5e-3, 0.5 * m, v);
  const double fmax = hertz_peak_force(pp.E_star, 0.5e-3, 0.5 * m, v);
  std::printf("measured: sphere-sphere elastic: t_c = %.5g s (Hertz %.5g, error %.2e), F_max = %.5g N (Hertz %.5g, error %.2e)\n",
              r.duration, tc, r.duration / tc - 1, r.peak_force, fmax, r.peak_force / fmax - 1);
  EXPECT_NEAR(r.duration, tc, 0.02 * tc);
  EXPECT_NEAR(r.peak_force, fmax, 0.02 * fmax);
}

TEST(LinearImpact, ContactDurationIsHalfDampedPeriod) {
  // Linear spring-dashpot: t_c = pi / sqrt(k/m - (c/2m)^2) exactly.
  const double e = 0.5, v = 1.0;
  const ImpactResult r = sphere_plane(e, v, NormalModel::Linear);
  const double m = 2500 * 4.0 / 3.0 * M_PI * 1e-9, k = 1e4;
  const double zeta = damping_ratio(e);
  const double tc = M_PI / (std::sqrt(k / m) * std::sqrt(1 - zeta * zeta));
  EXPECT_NEAR(r.duration, tc, 0.02 * tc);
}
