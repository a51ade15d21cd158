// Failures are detected and named: non-finite state, runaway speed, excessive overlap; particles leaving
// the domain are removed and counted.
#include <gtest/gtest.h>

#include "helpers.hpp"

using namespace granulate;
using namespace granulate::dem;
using namespace granulate::dem::test;

TEST(Safety, NonFiniteStateStopsWithParticleStepAndTime) {
  SceneConfig c = basic_scene();
  add_particle(c, {0, 0, 0.01}, {0, 0, 0});
  add_particle(c, {0.01, 0, 0.01}, {0, 0, 0});
  System s = build(c);
  s.advance_to(10 * s.dt);
  s.p.v[1].x = std::nan("");
  try {
    s.step();
    FAIL() << "no error";
  } catch (const InstabilityError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("non-finite"), std::string::npos) << m;
    EXPECT_NE(m.find("particle 1"), std::string::npos) << m;
    EXPECT_NE(m.find("step 11"), std::string::npos) << m;
  }
}

TEST(Safety, RunawaySpeedStops) {
  SceneConfig c = basic_scene();
  add_particle(c, {0, 0, 0.01}, {80, 0, 0});
  System s = build(c);
  try {
    s.step();
    FAIL() << "no error";
  } catch (const InstabilityError& e) {
    EXPECT_NE(std::string(e.what()).find("runaway"), std::string::npos) << e.what();
  }
}

TEST(Safety, ExcessiveOverlapStopsAndNamesThePair) {
  SceneConfig c = basic_scene();
  add_particle(c, {0, 0, 0}, {0, 0, 0});
  add_particle(c, {0.0009, 0, 0}, {0, 0, 0});  // overlap 1.1 radii
  System s = build(c);
  try {
    s.step();
    FAIL() << "no error";
  } catch (const InstabilityError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("overlap"), std::string::npos) << m;
    EXPECT_NE(m.find("particles 0 and 1"), std::string::npos) << m;
  }
}

TEST(Safety, ParticlesLeavingTheDomainAreRemovedAndCounted) {
  SceneConfig c = basic_scene(0.9, 0.3);
  c.safety.domain = BoxRegion{{-0.01, -0.01, -0.01}, {0.01, 0.01, 0.01}};
  add_particle(c, {0, 0, 0}, {1, 0, 0});
  add_particle(c, {0.005, 0.005, 0}, {0, 0, 0});
  add_particle(c, {-0.005, 0, 0}, {0, 0, 0});
  add_particle(c, {-0.0029, 0, 0}, {0.1, 0, 0});  // in contact with particle 2 soon
  System s = build(c);
  s.advance_to(0.02);
  EXPECT_EQ(s.removed, 1);
  ASSERT_EQ(s.p.size(), 3u);
  EXPECT_EQ(s.p.id[0], 1);  // the others keep their ids, in order
  EXPECT_EQ(s.p.id[2], 3);
}
