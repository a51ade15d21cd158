// Tangential contact: oblique impacts (Coulomb sliding regime and angular momentum about the contact
// point), the 5/7 rolling transition and rolling resistance (SPEC §2).
#include <gtest/gtest.h>

#include <cstdio>

#include "helpers.hpp"

using namespace granulate;
using namespace granulate::dem;
using namespace granulate::dem::test;

namespace {
struct Oblique {
  double vt_in, vn_in, vt_out, vn_out, w_out;
};

/// Sphere hits the floor at `angle_deg` from the normal with speed v, no initial spin. At 0.1 m/s the
/// peak overlap is 0.25 % of the radius, so the lever arm R - delta differs from the rigid-body R by less
/// than the 1 % tolerance.
Oblique oblique_impact(double angle_deg, double e, double mu, double v = 0.1) {
  SceneConfig c = basic_scene(e, mu);
  add_floor(c);
  const double a = angle_deg * M_PI / 180;
  const double vt = v * std::sin(a), vn = v * std::cos(a);
  add_particle(c, {0, 0, 1e-3 + 1e-7}, {vt, 0, -vn});
  System s = build(c);
  bool touched = false;
  for (int k = 0; k < 2000000; ++k) {
    s.step();
    if (in_contact(s, 0)) touched = true;
    else if (touched) break;
  }
  return {vt, vn, s.p.v[0].x, s.p.v[0].z, s.p.w[0].y};
}
}  // namespace

TEST(ObliqueImpact, SlidingRegimeMatchesCoulombImpulse) {
  // Rigid-body theory (Walton; Di Renzo & Di Maio 2004, test 6): the contact slides throughout when
  // v_t / v_n > 7/2 mu (1 + e). Then dv_t = mu (1 + e) v_n and dw = 5 mu (1 + e) v_n / (2 R).
  const double e = 0.575, mu = 0.176, R = 1e-3;
  const double limit = std::atan(3.5 * mu * (1 + e)) * 180 / M_PI;  // ~44 degrees
  int checked = 0;
  for (double ang = 5; ang <= 85; ang += 5) {
    if (ang < limit + 5) continue;  // keep clear of the transition
    const Oblique o = oblique_impact(ang, e, mu);
    const double dvt = mu * (1 + o.vn_out / o.vn_in) * o.vn_in;  // use the realised e
    std::printf("measured: %2.0f deg: dv_t = %.6f m/s (Coulomb %.6f, error %.2e), w = %.4f rad/s (error %.2e)\n", ang,
                o.vt_in - o.vt_out, dvt, (o.vt_in - o.vt_out) / dvt - 1, o.w_out, o.w_out / (5 * dvt / (2 * R)) - 1);
    EXPECT_NEAR(o.vt_in - o.vt_out, dvt, 0.01 * dvt) << ang << " deg";
    // Spin about +y for motion along +x: w_y = 5 dv_t / (2 R) (rolling direction).
    EXPECT_NEAR(o.w_out, 5 * dvt / (2 * R), 0.01 * 5 * dvt / (2 * R)) << ang << " deg";
    ++checked;
  }
  EXPECT_GE(checked, 7);
}

TEST(ObliqueImpact, AngularMomentumAboutContactPointConservedAtAllAngles) {
  // The contact force acts at the contact point, so L = m R v_t + I w_y (about the contact point, for a
  // sphere moving along +x with spin about y) is conserved through any impact, sticking or sliding. In the
  // sticking regime a compliant (Mindlin) contact has no closed form; there we check the Coulomb bound.
  const double e = 0.575, mu = 0.176, R = 1e-3;
  const double m = 2500 * 4.0 / 3.0 * M_PI * R * R * R, I = 0.4 * m * R * R;
  for (double ang = 5; ang <= 85; ang += 10) {
    const Oblique o = oblique_impact(ang, e, mu);
    const double L_in = m * R * o.vt_in, L_out = m * R * o.vt_out + I * o.w_out;
    EXPECT_NEAR(L_out, L_in, 2e-3 * L_in) << ang << " deg";  // lever arm R - delta, delta/R < 3e-3 at 0.1 m/s
    EXPECT_LE(o.vt_in - o.vt_out, mu * (1 + e) * o.vn_in * 1.01) << ang << " deg";
  }
}

namespace {
/// Independent reference for an oblique sphere-wall impact: the planar rigid-body equations (z, v_z, v_x,
/// w_y) with the contact law re-implemented here from SPEC §2 (not calling contact_law.hpp), integrated with
/// a step 200x finer than the engine's. Covers the sticking regime, where no closed form exists for a
/// compliant (Mindlin) contact.
Oblique reference_impact(double angle_deg, double e, double mu, double v) {
  const double R = 1e-3, rho = 2500, m = rho * 4.0 / 3.0 * M_PI * R * R * R, I = 0.4 * m * R * R;
  const double E1 = 2 * 1e8 * 1.3, E2 = 2 * 7.9e10 * 1.3, nu = 0.3;
  const double Es = 1 / ((1 - nu * nu) / E1 + (1 - nu * nu) / E2);
  const double Gs = 1 / (2 * (2 - nu) * (1 + nu) / E1 + 2 * (2 - nu) * (1 + nu) / E2);
  const double beta = std::log(e) / std::sqrt(std::log(e) * std::log(e) + M_PI * M_PI);
  const double a = angle_deg * M_PI / 180;
  double z = R, vz = -v * std::cos(a), vx = v * std::sin(a), w = 0, xi = 0;
  const double vx0 = vx, vz0 = -vz;
  const double dt = 0.02 * M_PI * R * std::sqrt(rho / 1e8) / (0.1631 * nu + 0.8766) / 200;
  while (true) {
    const double d = R - z;
    if (d <= 0 && vz > 0) break;
    double fz = 0, fx = 0;
    if (d > 0) {
      const double an = std::sqrt(R * d), Sn = 2 * Es * an, St = 8 * Gs * an;
      const double fel = 4.0 / 3.0 * Es * an * d;
      fz = fel + 2 * std::sqrt(5.0 / 6.0) * beta * std::sqrt(Sn * m) * vz;  // beta < 0: opposes v_z
      const double slip = vx - w * (R - d);  // velocity of the contact point
      xi += slip * dt;
      fx = -St * xi + 2 * std::sqrt(5.0 / 6.0) * beta * std::sqrt(St * m) * slip;
      if (std::fabs(fx) > mu * fel) {
        fx = std::copysign(mu * fel, fx);
        xi = -fx / St;
      }
    } else {
      xi = 0;
    }
    vz += fz / m * dt;
    z += vz * dt;
    vx += fx / m * dt;
    w += -fx * (R - std::max(d, 0.0)) / I * dt;  // torque of F_x at the contact point about y
  }
  return {vx0, vz0, vx, vz, w};
}
}  // namespace

TEST(ObliqueImpact, AllRegimesMatchAnIndependentIntegration) {
  const double e = 0.575, mu = 0.176, v = 0.1;
  for (double ang = 5; ang <= 85; ang += 10) {
    const Oblique o = oblique_impact(ang, e, mu, v);
    const Oblique r = reference_impact(ang, e, mu, v);
    std::printf("measured: %2.0f deg: v_t out %.6f m/s (reference %.6f), w out %.4f rad/s (reference %.4f)\n", ang, o.vt_out,
                r.vt_out, o.w_out, r.w_out);
    // 1 % of the incident tangential speed (and of the matching spin scale v_t/R): rebound v_t can be near
    // zero or negative in the sticking regime, so a relative tolerance on it would be meaningless.
    EXPECT_NEAR(o.vt_out, r.vt_out, 0.01 * o.vt_in) << ang << " deg";
    EXPECT_NEAR(o.w_out, r.w_out, 0.01 * o.vt_in / 1e-3) << ang << " deg";
    EXPECT_NEAR(o.vn_out, r.vn_out, 0.01 * o.vn_in) << ang << " deg";
  }
}

TEST(Rolling, SlidingSphereReachesFiveSeventhsOfInitialSpeed) {
  // Sphere resting on the floor, launched sliding at v0 with no spin: friction brings it to pure rolling
  // at v = 5/7 v0 (I = 2/5 m R^2).
  SceneConfig c = basic_scene(0.5, 0.3);
  c.materials[0].shear_modulus = 1e6;  // soft (table 2.4 API): 10x longer stable step; static overlap < 0.1 % of R
  c.simulation.gravity = {0, 0, -9.81};
  add_floor(c);
  const double R = 1e-3;
  add_particle(c, {0, 0, R - 1.5e-6}, {0, 0, 0});
  System s = build(c, {}, 0.05);
  s.advance_to(0.01);  // settle the normal contact
  const double v0 = 0.5;
  s.p.v[0] = {v0, 0, 0};
  s.p.w[0] = {0, 0, 0};
  // Sliding lasts 2 v0 / (7 mu g) = 0.049 s; run well past it.
  s.advance_to(0.01 + 0.1);
  std::printf("measured: rolling speed / v0 = %.6f (5/7 = %.6f)\n", s.p.v[0].x / v0, 5.0 / 7.0);
  EXPECT_NEAR(s.p.v[0].x, 5.0 / 7.0 * v0, 0.01 * 5.0 / 7.0 * v0);
  EXPECT_NEAR(s.p.w[0].y * R, s.p.v[0].x, 0.01 * s.p.v[0].x);  // rolling: v = w R
}

TEST(Rolling, RollingFrictionDeceleratesAtAnalyticRate) {
  // Pure rolling with resistance torque mu_r F_n R: a = -mu_r g / (1 + I/(m R^2)) = -5/7 mu_r g.
  const double mu_r = 0.05, R = 1e-3, g = 9.81;
  SceneConfig c = basic_scene(0.5, 0.5, mu_r);
  c.materials[0].shear_modulus = 1e6;
  c.simulation.gravity = {0, 0, -g};
  add_floor(c);
  add_particle(c, {0, 0, R - 1.5e-6}, {0, 0, 0});
  System s = build(c, {}, 0.05);
  s.advance_to(0.01);
  const double v0 = 0.2;
  s.p.v[0] = {v0, 0, 0};
  s.p.w[0] = {0, v0 / R, 0};
  const double t0 = s.time;
  s.advance_to(t0 + 0.05);
  const double a = (s.p.v[0].x - v0) / (s.time - t0);
  const double expected = -5.0 / 7.0 * mu_r * g;
  std::printf("measured: rolling deceleration %.6f m/s^2 (5/7 mu_r g = %.6f)\n", -a, -expected);
  EXPECT_NEAR(a, expected, 0.02 * std::fabs(expected));
  // The guard: once stopped, rolling friction does not drive it backwards.
  s.advance_to(t0 + 0.7);
  EXPECT_GE(s.p.v[0].x, -1e-4);
  EXPECT_LT(std::fabs(s.p.v[0].x), 1e-3);
}
