// The engine's seams for the coupling: the window runner and its observers, contact events, and particle
// updates from outside (System::apply).
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "granulate/dem/checkpoint.hpp"
#include "granulate/dem/mesh.hpp"
#include "granulate/dem/window.hpp"
#include "helpers.hpp"
#include "tmpdir.hpp"

using namespace granulate::dem;
using namespace granulate::dem::test;

namespace {

/// Gathers every contact event of every step.
class EventLog : public StepObserver {
 public:
  bool wants_contact_events() const override { return true; }
  bool after_step(System& s) override {
    for (const auto& e : s.contact_events) events.push_back(e);
    ++steps;
    return stop_at < 0 || steps < stop_at;
  }
  std::vector<ContactEvent> events;
  long long steps = 0, stop_at = -1;
};

/// Two glass spheres (r = 1 mm) approaching head-on at `v` each, frictionless.
SceneConfig head_on(double v) {
  SceneConfig c = basic_scene(0.9, 0.0, 0.0);
  add_particle(c, {-1.2e-3, 0, 0}, {v, 0, 0});
  add_particle(c, {1.2e-3, 0, 0}, {-v, 0, 0});
  return c;
}

}  // namespace

TEST(EngineSeams, AContactBeginsOnceWithItsApproachSpeedAlsoThroughACheckpoint) {
  // Relative speed 1 m/s at first touch, less what the first contact step takes off: the force at the
  // first evaluation is at most k * (v dt) over m*, so the approach speed is 1 m/s to well within 1 %.
  const SceneConfig c = head_on(0.5);
  System s = build(c);
  EventLog log;
  // Up to the first contact step, then a checkpoint in the middle of the contact: a frictionless head-on
  // contact has no tangential spring, so only the carried "in contact" flag keeps it from counting again.
  while (s.p.contacts[0] == 0) run_window(s, s.dt, {&log});
  ASSERT_EQ(log.events.size(), 1u);
  EXPECT_EQ(log.events[0].i, 0);
  EXPECT_EQ(log.events[0].j, 1);
  EXPECT_EQ(log.events[0].id_i, 0);
  EXPECT_EQ(log.events[0].id_j, 1);
  EXPECT_NEAR(log.events[0].approach_speed, 1.0, 1e-2);
  run_window(s, 2 * s.dt, {&log});
  ASSERT_GT(s.p.contacts[0], 0) << "still in contact";
  const std::string path = granulate::test::temp_dir() + "/seams_contact.bin";
  RunCounters rc;
  save_checkpoint(path, s, rc, 7);
  SceneConfig cc = c;
  cc.simulation.timestep = s.dt;
  SetupReport rep;
  System r = build_system(cc, rep);
  load_checkpoint(path, r, rc, 7);
  run_until(r, r.time + 2e-4, {&log});  // through the end of the contact and well past it
  EXPECT_EQ(r.p.contacts[0], 0) << "separated";
  EXPECT_EQ(log.events.size(), 1u) << "the contact was counted again after the checkpoint";
  std::printf("measured: 1 event, approach speed %.6f m/s (relative speed 1 m/s before contact)\n", log.events[0].approach_speed);
}

TEST(EngineSeams, RemovedParticlesTakeTheirContactEventsWithThemAlsoOverTwoRemovals) {
  // Two head-on pairs, (0, 1) and (2, 3), touching first in the same step. Removing particle 1 drops its
  // event and renumbers the other; removing another particle before any step (as a bed update does:
  // merged granules, then the probe's droplets) keeps every event's slots holding its ids. Before, a gone
  // member was left as slot -1, which the second removal looked up as map[-1] (out of bounds: the
  // statistics then counted a collision with whatever slot that gave).
  SceneConfig c = basic_scene(0.9, 0.0, 0.0);
  add_particle(c, {-1.2e-3, 0, 0}, {0.5, 0, 0});
  add_particle(c, {1.2e-3, 0, 0}, {-0.5, 0, 0});
  add_particle(c, {-1.2e-3, 0, 0.01}, {0.5, 0, 0});
  add_particle(c, {1.2e-3, 0, 0.01}, {-0.5, 0, 0});
  System s = build(c);
  EventLog log;
  while (s.p.contacts[0] == 0) run_window(s, s.dt, {&log});
  ASSERT_EQ(s.contact_events.size(), 2u) << "both pairs begin in the same step";
  s.remove_particles({1, 0, 1, 1});
  ASSERT_EQ(s.contact_events.size(), 1u);
  EXPECT_EQ(s.contact_events[0].i, 1);
  EXPECT_EQ(s.contact_events[0].j, 2);
  s.remove_particles({0, 1, 1});
  ASSERT_EQ(s.contact_events.size(), 1u);
  for (const ContactEvent& e : s.contact_events) {
    ASSERT_TRUE(e.i >= 0 && e.j >= 0 && std::size_t(e.j) < s.p.size());
    EXPECT_EQ(s.p.id[std::size_t(e.i)], e.id_i);
    EXPECT_EQ(s.p.id[std::size_t(e.j)], e.id_j);
  }
  EXPECT_EQ(s.contact_events[0].id_i, 2);
  EXPECT_EQ(s.contact_events[0].id_j, 3);
}

TEST(EngineSeams, ContactEventsAreTheSameForOneAndTwoThreads) {
  const SceneConfig c = poured_bed(0.001);
  const int saved = omp_get_max_threads();
  std::vector<ContactEvent> ev[2];
  for (int t = 0; t < 2; ++t) {
    omp_set_num_threads(t + 1);
    System s = build(c, 2e-5);
    EventLog log;
    run_until(s, 0.06, {&log});
    ev[t] = log.events;
  }
  omp_set_num_threads(saved);
  ASSERT_GT(ev[0].size(), 500u);
  ASSERT_EQ(ev[0].size(), ev[1].size());
  EXPECT_EQ(std::memcmp(ev[0].data(), ev[1].data(), ev[0].size() * sizeof(ContactEvent)), 0);
  std::printf("measured: %zu contact events, bit-identical for 1 and 2 threads\n", ev[0].size());
}

TEST(EngineSeams, ObserversSeeEveryStepAndCanEndTheWindow) {
  System s = build(head_on(0.1), 1e-7);
  EventLog log;
  log.stop_at = 10;
  const WindowResult w = run_window(s, 1e-3, {&log});
  EXPECT_TRUE(w.stopped);
  EXPECT_EQ(w.steps, 10);
  EXPECT_EQ(s.step_count, 10);
  EXPECT_FALSE(s.record_contact_events) << "the runner restores the recording flag";
  EventLog all;
  const WindowResult w2 = run_window(s, 50 * s.dt, {&all});
  EXPECT_FALSE(w2.stopped);
  EXPECT_EQ(w2.steps, 50);
  EXPECT_EQ(all.steps, 50);
  EXPECT_NEAR(s.time, 60 * s.dt, 1e-9 * s.time);
}

TEST(EngineSeams, AGrowingParticleNeverMissesAContact) {
  // Two particles at rest, 2 skins apart: not in the pair list. Particle 0 grows by 3 skins, so they
  // overlap by one skin without moving: the next step must see the contact (displacement alone would
  // not have rebuilt the list).
  SceneConfig c = basic_scene(0.9, 0.0, 0.0);
  const double skin = c.neighbor.skin, r = 1e-3;
  add_particle(c, {0, 0, 0}, {0, 0, 0});
  add_particle(c, {2 * r + 2 * skin, 0, 0}, {0, 0, 0});
  System s = build(c, 1e-7);
  ASSERT_EQ(s.list.pairs(), 0u);
  ParticleUpdate u;
  u.index = {0};
  u.radius = {r + 3 * skin};
  s.apply(u);
  const double m = 2500 * 4.0 / 3.0 * M_PI * std::pow(r + 3 * skin, 3);
  EXPECT_DOUBLE_EQ(s.p.m[0], m);
  EXPECT_DOUBLE_EQ(s.p.inv_I[0], 1 / (0.4 * m * std::pow(r + 3 * skin, 2)));
  s.step();
  EXPECT_EQ(s.p.contacts[0], 1);
  EXPECT_EQ(s.p.contacts[1], 1);
  EXPECT_LT(s.p.f[0].x, 0) << "pushed apart";
  // A growth below half a skin keeps the list (no needless rebuild).
  System q = build(c, 1e-7);
  const long long builds = q.list.builds;
  ParticleUpdate small;
  small.index = {1};
  small.radius = {r + 0.2 * skin};
  q.apply(small);
  q.step();
  EXPECT_EQ(q.list.builds, builds);
}

TEST(EngineSeams, AGrowingParticleReachesAMeshWallOutsideTheOldGrid) {
  // A one-triangle floor as an STL mesh; a particle 4 mm above it grows to 5 mm: the mesh's broad phase,
  // sized for 1 mm particles, must follow (MeshWall::reach), or the contact is missed.
  TriMesh floor;
  floor.vertices = {{-0.1, -0.1, 0}, {0.1, -0.1, 0}, {0, 0.1, 0}};
  floor.triangles = {{0, 1, 2}};
  const std::string stl = granulate::test::temp_dir() + "/seams_floor.stl";
  write_stl_binary(stl, floor);
  SceneConfig c = basic_scene(0.9, 0.0, 0.0);
  WallConfig w;
  w.mesh = MeshWallConfig{stl, 1.0, {0, 0, 0}, std::nullopt};
  c.walls.push_back(w);
  add_particle(c, {0, 0, 0.004}, {0, 0, 0});
  System s = build(c, 1e-7);
  s.step();
  ASSERT_EQ(s.p.contacts[0], 0);
  ParticleUpdate u;
  u.index = {0};
  u.radius = {0.005};
  s.apply(u);
  EXPECT_GE(s.meshes[0].reach(), 0.005);
  s.step();
  EXPECT_EQ(s.p.contacts[0], 1);
  EXPECT_GT(s.p.f[0].z, 0) << "pushed up by the floor";
}

TEST(EngineSeams, AnUpdateIsCheckedBeforeAnythingChanges) {
  SceneConfig c = basic_scene();
  add_particle(c, {0, 0, 0}, {0, 0, 0});
  add_particle(c, {0.01, 0, 0}, {0, 0, 0});
  System s = build(c, 1e-7);
  ParticleUpdate u;
  u.index = {0, 5};
  u.radius = {2e-3, 2e-3};
  try {
    s.apply(u);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("entry 1 (slot 5): no such particle"), std::string::npos) << e.what();
  }
  EXPECT_EQ(s.p.r[0], 1e-3) << "the valid first entry was not applied either";
  u.index = {0};
  u.radius = {std::nan("")};
  EXPECT_THROW(s.apply(u), std::invalid_argument);
  u.radius = {2e-3};
  u.external_water = {1e-6};
  EXPECT_THROW(s.apply(u), std::invalid_argument);  // liquid in a dry scene
  u.external_water.clear();
  u.solid_mass = {1e-5, 2e-5};
  EXPECT_THROW(s.apply(u), std::invalid_argument);  // wrong length
  EXPECT_EQ(s.p.r[0], 1e-3);
}
