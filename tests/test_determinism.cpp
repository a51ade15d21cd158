// Reproducibility: the same scene gives bit-identical results with 1 or 2 threads and with any neighbour
// skin (pair results are summed per particle in a fixed order), and a run resumed from a checkpoint is
// bit-identical to one never interrupted.
#include <gtest/gtest.h>

#include "tmpdir.hpp"
#include <omp.h>

#include <cstring>

#include "granulate/dem/checkpoint.hpp"
#include "helpers.hpp"

using namespace granulate;
using namespace granulate::dem;
using namespace granulate::dem::test;

namespace {
/// A small granulator: 1500 particles of mixed size above a running impeller.
SceneConfig mini_granulator() {
  SceneConfig c = basic_scene(0.575, 0.176, 0.01);
  c.materials[0].shear_modulus = 1e6;
  c.materials[0].radius_distribution = RadiusDistribution{"uniform", 1.5e-3, 2.5e-3, 0.0, 0.0};
  c.simulation.gravity = {0, 0, -9.81};
  GranulatorConfig g;
  g.impeller.start_time = 0.0;
  g.impeller.rpm = 600;
  c.granulator = g;
  InsertConfig ins;
  ins.material = "glass";
  ins.count = 1500;
  ins.region.cylinder = CylinderRegion{{0, 0, 0}, 0.06, 0.027, 0.083};
  ins.velocity = {0, 0, -1.0};
  ins.max_attempts = 2000;
  c.particles.insert.push_back(ins);
  c.neighbor.skin = 4e-4;
  return c;
}

void expect_identical(const System& a, const System& b) {
  EXPECT_EQ(a.step_count, b.step_count);
  EXPECT_TRUE(same_bits(a.p.x, b.p.x));
  EXPECT_TRUE(same_bits(a.p.v, b.p.v));
  EXPECT_TRUE(same_bits(a.p.w, b.p.w));
  EXPECT_TRUE(same_bits(a.p.f, b.p.f));
  EXPECT_EQ(a.p.id, b.p.id);
}
}  // namespace

TEST(Determinism, BitIdenticalAcrossThreadCountsAndSkins) {
  const SceneConfig c = mini_granulator();
  const int saved = omp_get_max_threads();
  // One thread for the two skins (skin independence needs no second thread), two for the thread test: the
  // two-thread run is the one a shared CI core slows most (every barrier waits for a descheduled thread).
  omp_set_num_threads(1);
  System a = build(c, 2e-5);
  a.advance_to(0.06);
  SceneConfig c2 = c;
  c2.neighbor.skin = 1.5e-3;
  System d = build(c2, 2e-5);
  d.advance_to(0.06);
  omp_set_num_threads(2);
  System b = build(c, 2e-5);
  b.advance_to(0.06);
  omp_set_num_threads(saved);
  EXPECT_GT(a.diagnostics().pp_contacts, 100);  // the scene is not trivial
  EXPECT_GT(a.diagnostics().pw_contacts, 50);
  EXPECT_NE(a.list.builds, d.list.builds);
  EXPECT_GE(a.reorders(), 2);  // the slots were put in spatial order (neighbor.sort_interval) on the way
  expect_identical(a, b);
  expect_identical(a, d);
}

TEST(Checkpoint, ResumedRunIsBitIdentical) {
  const SceneConfig c = mini_granulator();
  System full = build(c, 2e-5);
  full.advance_to(0.06);

  System first = build(c, 2e-5);
  first.advance_to(0.03);
  const std::string path = granulate::test::temp_dir() + "/ck.bin";
  RunCounters rc;
  rc.outputs_written = 3;
  rc.checkpoints_written = 1;
  save_checkpoint(path, first, rc, 42);

  SceneConfig cc = c;
  cc.simulation.timestep = 2e-5;
  SetupReport rep;
  System resumed = build_system(cc, rep);
  RunCounters rc2;
  load_checkpoint(path, resumed, rc2, 42);
  EXPECT_EQ(rc2.outputs_written, 3);
  resumed.advance_to(0.06);
  expect_identical(full, resumed);
  EXPECT_GT(full.list.history().size(), 10u);  // tangential springs were carried through the checkpoint
  EXPECT_EQ(full.wall_hist.xi.size(), resumed.wall_hist.xi.size());
  EXPECT_EQ(std::memcmp(full.wall_hist.xi.data(), resumed.wall_hist.xi.data(), full.wall_hist.xi.size() * sizeof(Vec3)), 0);

  System other = build_system(cc, rep);
  EXPECT_THROW(load_checkpoint(path, other, rc2, 43), std::runtime_error);  // another configuration
}

TEST(Determinism, ThePairSumsAndTheMeshQueriesLeftOutChangeNoBit) {
  // The single-rate pass adds pair results into the particles' sums per thread block (pairs reaching
  // into a later block are left to its thread), and leaves out the mesh queries of particles that cannot
  // reach a mesh before the next list build (a fixed bowl) or before the impeller has turned so far.
  // Both must give the bits of the per-particle gather with every query made, at 1, 2 and 3 threads.
  SceneConfig c = mini_granulator();
  c.granulator->bowl_contact = "mesh";  // a fixed mesh beside the turning impeller
  c.neighbor.skin = 1.5e-3;             // builds far apart: the impeller turns farther between them
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  System ref = build(c, 2e-5);
  ref.verify.wall_skip = false;
  ref.verify.direct_sums = false;
  ref.advance_to(0.05);
  EXPECT_EQ(ref.wall_queries_skipped(), 0);
  EXPECT_GT(ref.diagnostics().pp_contacts, 100);
  EXPECT_GT(ref.diagnostics().pw_contacts, 50);
  for (const int threads : {1, 2, 3}) {
    omp_set_num_threads(threads);
    System s = build(c, 2e-5);
    s.advance_to(0.05);
    // Most of the bed is away from both meshes: most queries are left out.
    EXPECT_GT(s.wall_queries_skipped(), (long long)(s.p.size()) * s.step_count / 2) << threads << " threads";
    expect_identical(ref, s);
    EXPECT_TRUE(same_bits(ref.p.t, s.p.t)) << threads << " threads";
    EXPECT_EQ(ref.p.contacts, s.p.contacts) << threads << " threads";
    EXPECT_EQ(ref.list.builds, s.list.builds);
  }
  omp_set_num_threads(saved);
}
