// Conservation checks: elastic frictionless bouncing keeps the total energy; a settled column's wall
// reaction balances its weight.
#include <gtest/gtest.h>

#include <cstdio>

#include "helpers.hpp"

using namespace granulate;
using namespace granulate::dem;
using namespace granulate::dem::test;

namespace {
double total_energy(const System& s, double g) {
  const Diagnostics d = s.diagnostics();
  double pe = 0;
  for (std::size_t i = 0; i < s.p.size(); ++i) pe += s.p.m[i] * g * s.p.x[i].z;
  // Elastic Hertz energy stored in the contacts: 2/5 k delta^{5/2} with k = 4/3 E* sqrt(R*).
  double el = 0;
  for (std::size_t i = 0; i < s.p.size(); ++i) {
    for (const auto& pl : s.planes) {
      const double delta = s.p.r[i] - dot(s.p.x[i] - pl.point, pl.normal);
      if (delta > 0) {
        const auto& pp = s.pair(s.p.mat[i], pl.material);
        el += 0.4 * (4.0 / 3.0) * pp.E_star * std::sqrt(s.p.r[i]) * std::pow(delta, 2.5);
      }
    }
    for (std::size_t j = i + 1; j < s.p.size(); ++j) {
      const double delta = s.p.r[i] + s.p.r[j] - norm(s.p.x[i] - s.p.x[j]);
      if (delta > 0) {
        const auto& pp = s.pair(s.p.mat[i], s.p.mat[j]);
        const double R = s.p.r[i] * s.p.r[j] / (s.p.r[i] + s.p.r[j]);
        el += 0.4 * (4.0 / 3.0) * pp.E_star * std::sqrt(R) * std::pow(delta, 2.5);
      }
    }
  }
  return d.kinetic_energy + d.rotational_energy + pe + el;
}
}  // namespace

TEST(Energy, ElasticFrictionlessBouncingConservesEnergy) {
  // Three spheres bouncing on the floor and off each other under gravity, e = 1, mu = 0: over ~100
  // impacts the total (kinetic + potential + elastic) energy stays within 1e-4.
  const double g = 9.81;
  SceneConfig c = basic_scene(1.0, 0.0);
  c.materials[0].shear_modulus = 1e6;  // soft: 10x longer Rayleigh time, same physics
  c.simulation.gravity = {0, 0, -g};
  add_floor(c);
  add_particle(c, {0, 0, 0.004}, {0.01, 0, 0});
  add_particle(c, {0.0021, 0, 0.006}, {-0.01, 0, 0.1});
  add_particle(c, {0.001, 0.0005, 0.009}, {0, 0, -0.2});
  System s = build(c);
  const double e0 = total_energy(s, g);
  long long impacts = 0;
  std::vector<int> was(3, 0);
  double worst = 0;
  while (s.time < 1.5) {
    s.step();
    for (int i = 0; i < 3; ++i) {
      if (s.p.contacts[i] > 0 && !was[i]) ++impacts;
      was[i] = s.p.contacts[i] > 0;
    }
    if (s.step_count % 50 == 0) worst = std::max(worst, std::fabs(total_energy(s, g) - e0) / e0);
  }
  std::printf("measured: %lld impacts, largest relative energy error %.2e\n", impacts, worst);
  EXPECT_GT(impacts, 50);
  EXPECT_LT(worst, 1e-4);
}

TEST(Energy, SettledColumnWallReactionBalancesWeight) {
  // A vertical column of 10 spheres with strong damping (e = 0.1) and friction settles on the floor. Static equilibrium:
  // the floor carries the total weight and the contact between spheres k and k+1 carries the weight of
  // the 9 - k spheres above it, each to 1e-6 relative.
  const double g = 9.81;
  SceneConfig c = basic_scene(0.1, 0.3, 0.0);
  c.materials[0].shear_modulus = 1e6;
  c.simulation.gravity = {0, 0, -g};
  add_floor(c);
  for (int k = 0; k < 10; ++k) add_particle(c, {0, 0, 1e-3 + k * 2.05e-3}, {0, 0, 0});
  System s = build(c, {}, 0.1);
  s.advance_to(0.8);
  const Vec3 F = s.wall_forces()[0];  // force of the particles on the floor: the weight, downwards
  double W = 0;
  for (std::size_t i = 0; i < s.p.size(); ++i) W += s.p.m[i] * g;
  std::printf("measured: floor force / weight - 1 = %.2e\n", -F.z / W - 1);
  EXPECT_NEAR(-F.z, W, 1e-6 * W);
  EXPECT_LT(s.diagnostics().max_speed, 1e-5);
  const double mg = s.p.m[0] * g;
  for (int k = 0; k + 1 < 10; ++k) {
    const int q = s.list.offset[k];  // first partner of k is k + 1
    ASSERT_EQ(s.list.j[q], k + 1);
    ASSERT_TRUE(s.list.active[q]);
    EXPECT_NEAR(-s.list.res[q].f_i.z, (9 - k) * mg, 1e-6 * (9 - k) * mg) << "contact " << k;
  }
}
