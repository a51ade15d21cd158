// Neighbour list against brute-force pair search on random polydisperse configurations.
#include <gtest/gtest.h>

#include <omp.h>

#include <random>
#include <set>

#include "granulate/dem/neighbor.hpp"
#include "helpers.hpp"

using namespace granulate;
using namespace granulate::dem;
using namespace granulate::dem::test;

namespace {
std::set<std::pair<int, int>> brute(const std::vector<Vec3>& x, const std::vector<double>& r, double skin) {
  std::set<std::pair<int, int>> out;
  for (std::size_t i = 0; i < x.size(); ++i)
    for (std::size_t j = i + 1; j < x.size(); ++j) {
      const double c = r[i] + r[j] + skin;
      if (norm2(x[i] - x[j]) < c * c) out.insert({int(i), int(j)});
    }
  return out;
}
std::set<std::pair<int, int>> listed(const PairList& l) {
  std::set<std::pair<int, int>> out;
  for (std::size_t i = 0; i + 1 < l.offset.size(); ++i)
    for (int q = l.offset[i]; q < l.offset[i + 1]; ++q) out.insert({int(i), l.j[q]});
  return out;
}
}  // namespace

TEST(NeighborList, MatchesBruteForceOnPolydisperseConfigurations) {
  std::mt19937_64 g(7);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 5; ++trial) {
    const int n = 400 + 150 * trial;
    std::vector<Vec3> x(n);
    std::vector<double> r(n);
    for (int i = 0; i < n; ++i) {
      x[i] = {0.03 * u(g), 0.02 * u(g), 0.01 * u(g) * (trial + 1)};
      r[i] = 2e-4 + 1.8e-3 * u(g) * u(g);  // size ratio up to 10
    }
    const double skin = 1e-4 * (trial + 1);
    PairList l;
    l.build(x, r, skin);
    EXPECT_EQ(listed(l), brute(x, r, skin)) << "trial " << trial;
    // Incidence lists every pair twice, once per member, ordered by partner.
    ASSERT_EQ(l.incidence.size(), 2 * l.pairs());
    for (int k = 0; k < n; ++k) {
      int last = -1;
      for (int e = l.inc_offset[k]; e < l.inc_offset[k + 1]; ++e) {
        const int q = l.incidence[e] >> 1;
        int partner = (l.incidence[e] & 1) ? -1 : l.j[q];
        if (partner < 0) {  // k is the second member: the partner is the owner of q
          partner = int(std::upper_bound(l.offset.begin(), l.offset.end(), q) - l.offset.begin()) - 1;
        }
        EXPECT_GT(partner, last);
        last = partner;
      }
    }
  }
}

TEST(NeighborList, CoversEveryContactAcrossRebuildsInADynamicRun) {
  // A polydisperse gas in a box, integrated with many rebuilds: at every step every overlapping pair must
  // be in the list (otherwise a contact would be missed).
  SceneConfig c = basic_scene(0.9, 0.3, 0.0);
  c.simulation.gravity = {0, 0, -9.81};
  c.materials[0].radius_distribution = RadiusDistribution{"uniform", 3e-4, 1.2e-3, 0.0, 0.0};
  for (auto [p, n] : std::vector<std::pair<Vec3, Vec3>>{{{0, 0, 0}, {0, 0, 1}}, {{0, 0, 0}, {1, 0, 0}}, {{0.01, 0, 0}, {-1, 0, 0}},
                                                         {{0, 0, 0}, {0, 1, 0}}, {{0, 0.01, 0}, {0, -1, 0}}}) {
    WallConfig w;
    w.plane = PlaneWallConfig{p, n};
    c.walls.push_back(w);
  }
  InsertConfig ins;
  ins.material = "glass";
  ins.count = 150;
  ins.region.box = BoxRegion{{0, 0, 0}, {0.01, 0.01, 0.02}};
  ins.velocity = {1.0, -0.7, 0};
  c.particles.insert.push_back(ins);
  System s = build(c, {}, 0.1);
  const long long builds0 = s.list.builds;
  for (int k = 0; k < 5000; ++k) {
    s.step();
    if (k % 20 != 0) continue;
    std::set<std::pair<int, int>> in_list = listed(s.list);
    for (std::size_t i = 0; i < s.p.size(); ++i)
      for (std::size_t j = i + 1; j < s.p.size(); ++j) {
        const double rs = s.p.r[i] + s.p.r[j];
        if (norm2(s.p.x[i] - s.p.x[j]) < rs * rs) {
          ASSERT_TRUE(in_list.count({int(i), int(j)})) << "step " << k;
        }
      }
  }
  EXPECT_GT(s.list.builds - builds0, 10);
}

TEST(NeighborList, HistorySurvivesRebuild) {
  std::vector<Vec3> x{{0, 0, 0}, {1.9e-3, 0, 0}, {5e-3, 0, 0}};
  std::vector<double> r{1e-3, 1e-3, 1e-3};
  PairList l;
  l.build(x, r, 5e-4);
  ASSERT_EQ(l.pairs(), 1u);
  l.xi[0] = {0, 1e-6, 0};
  x[2] = {2.3e-3, 0.5e-3, 0};  // particle 2 now neighbours both others
  l.build(x, r, 5e-4);
  ASSERT_EQ(l.pairs(), 3u);  // (0,1), (0,2), (1,2)
  EXPECT_EQ(l.xi[0].y, 1e-6);
  EXPECT_EQ(l.xi[1].y, 0.0);
}

TEST(NeighborList, TheListItsIncidenceAndItsCarriedHistoryDoNotDependOnTheThreadCount) {
  // The build's passes over the pairs (the blocks' copy into j, the springs' and flags' reset, the carried
  // history, the incidence) run in parallel: each must give one thread's arrays element for element, also
  // on a rebuild that carries springs and contact flags over, and with three threads (blocks of unequal
  // length). An incidence built in the serial order (ascending i, own entry then the partner's) is the
  // reference for its order.
  std::mt19937_64 g(11);
  std::uniform_real_distribution<double> u(0, 1);
  const int n = 3000;
  std::vector<Vec3> x(n), x2(n);
  std::vector<double> r(n);
  for (int i = 0; i < n; ++i) {
    x[i] = {0.03 * u(g), 0.03 * u(g), 0.02 * u(g)};
    r[i] = 5e-4 + 1e-3 * u(g);
    x2[i] = x[i] + Vec3{2e-4 * (u(g) - 0.5), 2e-4 * (u(g) - 0.5), 2e-4 * (u(g) - 0.5)};
  }
  auto make = [&](int threads) {
    const int before = omp_get_max_threads();
    omp_set_num_threads(threads);
    PairList l;
    l.build(x, r, 3e-4);
    for (std::size_t q = 0; q < l.pairs(); q += 3) {  // springs on some pairs, flags on others
      l.xi[q] = {1e-7 * double(q % 17 + 1), 0, 0};
      if (q % 2 == 0) l.active[q] = 1;
    }
    for (std::size_t q = 1; q < l.pairs(); q += 7) l.active[q] = 2;
    l.build(x2, r, 3e-4);
    omp_set_num_threads(before);
    return l;
  };
  const PairList one = make(1);
  ASSERT_GT(one.pairs(), std::size_t(2 * n));
  std::vector<int> serial(2 * one.pairs()), fill(one.inc_offset.begin(), one.inc_offset.end() - 1);
  for (int i = 0; i < n; ++i)
    for (int p = one.offset[i]; p < one.offset[i + 1]; ++p) {
      serial[std::size_t(fill[i]++)] = p << 1;
      serial[std::size_t(fill[one.j[p]]++)] = (p << 1) | 1;
    }
  EXPECT_EQ(one.incidence, serial);
  std::size_t carried = 0, flagged = 0;
  for (std::size_t q = 0; q < one.pairs(); ++q) {
    carried += norm2(one.xi[q]) > 0;
    flagged += one.active[q] != 0;
    if (norm2(one.xi[q]) > 0) {
      EXPECT_NE(one.active[q], 0) << "a pair with a spring must be flagged, pair " << q;
    }
  }
  EXPECT_GT(carried, one.pairs() / 5);  // the rebuild kept most of the pairs and their springs
  EXPECT_GT(flagged, carried);          // flags without a spring survive too
  for (int threads : {2, 3}) {
    const PairList many = make(threads);
    EXPECT_EQ(many.offset, one.offset) << threads;
    EXPECT_EQ(many.j, one.j) << threads;
    EXPECT_EQ(many.inc_offset, one.inc_offset) << threads;
    EXPECT_EQ(many.incidence, one.incidence) << threads;
    EXPECT_EQ(many.active, one.active) << threads;
    ASSERT_EQ(many.xi.size(), one.xi.size());
    for (std::size_t q = 0; q < one.xi.size(); ++q) ASSERT_EQ(many.xi[q].x, one.xi[q].x) << threads << ", pair " << q;
  }
}
