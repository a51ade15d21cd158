// The wet model in the DEM (SPEC §3-5): bridges, absorption, dissolution, spray and the mass balances,
// each against an independent calculation.
#include <gtest/gtest.h>

#include <map>

#include <omp.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <random>

#include "granulate/dem/binder_solution.hpp"
#include "granulate/dem/bridge.hpp"
#include "granulate/dem/checkpoint.hpp"
#include "helpers.hpp"
#include "tmpdir.hpp"

using namespace granulate::dem;
using granulate::Vec3;
namespace b = granulate::dem::binder;

namespace {
/// Table 2.4 materials (api, binder, droplet) and steel; no gravity; the liquid section's defaults.
SceneConfig wet_scene(double washburn = 3.65e-17) {
  SceneConfig c;
  MaterialConfig api;
  api.name = "api";
  api.kind = "api";
  api.washburn_constant = washburn;
  c.materials.push_back(api);
  MaterialConfig bin;
  bin.name = "binder";
  bin.kind = "binder";
  bin.density = 1210;
  bin.poisson_ratio = 0.33;
  c.materials.push_back(bin);
  MaterialConfig d;
  d.name = "droplet";
  d.kind = "droplet";
  d.density = 1000;
  d.shear_modulus = 1e8;
  d.poisson_ratio = 0.25;
  d.radius = 1e-3;
  c.materials.push_back(d);
  c.materials.push_back(steel_material());
  c.liquid = LiquidConfig{};
  c.simulation.gravity = {0, 0, 0};
  c.neighbor.skin = 3e-4;
  return c;
}
void add(SceneConfig& c, const std::string& mat, const Vec3& x, const Vec3& v = {}, double liquid = 0, double conc = 0) {
  granulate::dem::test::add_particle(c, x, v, {}, {}, mat);
  c.particles.explicit_.back().liquid = liquid;
  c.particles.explicit_.back().concentration = conc;
}
System make(const SceneConfig& c, double fraction = 0.05) {
  SetupReport rep;
  SceneConfig cc = c;
  cc.simulation.timestep_fraction = fraction;
  System s = build_system(cc, rep);
  s.initialize();
  return s;
}
double total_liquid(const System& s, std::size_t i) { return s.wet.L.ew[i] + s.wet.L.eb[i]; }
constexpr double kApiMass = 1557 * 4.0 / 3.0 * M_PI * 8e-9;  // dry 2 mm API, kg
constexpr double kDropMass = 1000 * 4.0 / 3.0 * M_PI * 1e-9;  // 1 mm droplet, kg
}  // namespace

TEST(WetDem, StretchedBridgeRupturesAtTheLianDistanceAndReturnsItsLiquid) {
  // Two wet APIs (5e-6 kg of the 5.547 wt % solution each, no penetration) touch, then B is pulled away at
  // 5 mm/s while A is held. Capillary force on A against SPEC §4 with V from Shi & McCarthy computed here;
  // rupture when the gap passes S_c = (1 + theta/2) V^(1/3); each side gets its liquid back exactly.
  SceneConfig c = wet_scene(0);
  c.liquid->viscous_forces = false;  // the quasi-static capillary force alone
  const double L0 = 5e-6, conc = 0.05547;
  add(c, "api", {0, 0, 0}, {}, L0, conc);
  add(c, "api", {4e-3 - 1e-7, 0, 0}, {}, L0, conc);
  System s = make(c);
  const double rho = 1000, theta = 1.0487, V = 2 * (L0 / rho) * 0.5 * (1 - std::sqrt(0.75)), Sc = (1 + 0.5 * theta) * std::cbrt(V);
  const double pull = 5e-3;
  double worst = 0, rupture_gap = -1;
  bool formed = false;
  for (long long k = 0; k < 2000000 && rupture_gap < 0; ++k) {
    s.p.x[0] = {0, 0, 0};
    s.p.v[0] = {0, 0, 0};
    s.p.v[1] = {pull, 0, 0};
    s.step();
    const double gap = s.p.x[1].x - s.p.x[0].x - 4e-3;
    if (!s.wet.bridges.empty()) {
      formed = true;
      if (gap > 2e-5) {  // past contact: the force on A is the bridge's alone
        const double Fexp = 4 * M_PI * 1e-3 * 0.0410319 * std::cos(theta) * (1 - 1 / std::sqrt(1 + V / (M_PI * 1e-3 * gap * gap)));
        worst = std::max(worst, std::fabs(s.p.f[0].x - Fexp) / Fexp);
      }
    } else if (formed) {
      rupture_gap = s.wet.bridges_ruptured > 0 ? gap : -1;
    }
  }
  ASSERT_TRUE(formed);
  ASSERT_GT(rupture_gap, 0);
  std::printf("measured: bridge V %.4e m^3, S_c %.4e m, ruptured at gap %.4e m; capillary force worst rel. error %.2e\n", V, Sc, rupture_gap,
              worst);
  // The gap is evaluated with the positions of the force pass; it exceeds S_c by at most one step's travel.
  EXPECT_GE(rupture_gap, Sc - pull * s.dt);
  EXPECT_LE(rupture_gap, Sc + 2 * pull * s.dt);
  EXPECT_LT(worst, 1e-9);
  EXPECT_NEAR(total_liquid(s, 0), L0, 1e-15 * L0);
  EXPECT_NEAR(total_liquid(s, 1), L0, 1e-15 * L0);
  EXPECT_NEAR(s.wet.L.eb[0] / total_liquid(s, 0), conc, 1e-14);
}

TEST(WetDem, DropletIsAbsorbedPartlyAbsorbedOrBounced) {
  // A droplet at 0.5 m/s meets (a) a dry API: absorbed whole, momentum conserved; (b) an API with room for
  // half of it: the API fills to the retention limit and the droplet keeps half its mass (radius shrinks
  // by 2^(-1/3)); (c) a saturated API: bounced as a solid contact, its mass intact.
  const double max_liquid = 0.45 * kApiMass;
  for (int k = 0; k < 3; ++k) {
    SceneConfig c = wet_scene(0);
    const double start = k == 0 ? 0.0 : k == 1 ? max_liquid - 0.5 * kDropMass : max_liquid;
    add(c, "api", {0, 0, 0}, {}, start);
    add(c, "droplet", {3.2e-3, 0, 0}, {-0.5, 0, 0});
    System s = make(c);
    const double m_tot = s.p.m[0] + s.p.m[1];
    const Vec3 P0 = s.p.v[0] * s.p.m[0] + s.p.v[1] * s.p.m[1];
    s.advance_to(2e-3);
    if (k == 0) {
      ASSERT_EQ(s.p.size(), 1u);
      EXPECT_NEAR(total_liquid(s, 0), kDropMass, 1e-15);
      EXPECT_NEAR(s.p.m[0], m_tot, 1e-15 * m_tot);
      EXPECT_NEAR(s.p.v[0].x * s.p.m[0], P0.x, 1e-12 * std::fabs(P0.x));
      std::printf("measured: dry API absorbed the droplet: liquid %.6e kg (droplet %.6e), v %.6f m/s (momentum/mass %.6f)\n",
                  total_liquid(s, 0), kDropMass, s.p.v[0].x, P0.x / m_tot);
    } else if (k == 1) {
      ASSERT_EQ(s.p.size(), 2u);
      EXPECT_NEAR(total_liquid(s, 0), max_liquid, 1e-15);
      EXPECT_NEAR(total_liquid(s, 1), 0.5 * kDropMass, 1e-15);
      EXPECT_NEAR(s.p.r[1], 1e-3 * std::cbrt(0.5), 1e-12);
    } else if (k == 3) {
      ASSERT_EQ(s.p.size(), 1u);
      EXPECT_NEAR(total_liquid(s, 0), max_liquid + 0.001 * kDropMass, 1e-15);
      EXPECT_GT(s.wet.mat[2].min_radius, 1e-3 * std::cbrt(0.001));
    } else {
      ASSERT_EQ(s.p.size(), 2u);
      EXPECT_NEAR(total_liquid(s, 1), kDropMass, 1e-18);
      EXPECT_GT(s.p.v[1].x, 0);  // bounced back
      EXPECT_EQ(s.wet.absorbed, 0);
    }
  }
}

TEST(WetDem, DissolutionApproachesSolubilityAndConservesBinder) {
  // A water droplet held against a binder particle for 1 s (the thesis' "fast process": 95 % of the 12 %
  // solubility in about one second of contact): its concentration follows the exact solution and reaches
  // 0.114, and the binder loses exactly what the droplet gains (to the round-off of 370000 subtractions,
  // 1e-11). The pair is held kinematically, so the step can be the thesis' 0.25 x Rayleigh time.
  SceneConfig c = wet_scene(0);
  add(c, "binder", {0, 0, 0});
  add(c, "droplet", {3e-3 - 1e-6, 0, 0});
  System s = make(c, 0.25);
  const double powder0 = s.wet.L.solid[0];
  const double steps = std::round(1.0 / s.dt);
  for (long long k = 0; k < (long long)steps; ++k) {
    const Vec3 x0 = s.p.x[0], x1 = s.p.x[1];
    s.step();
    s.p.x[0] = x0;  // held in contact
    s.p.x[1] = x1;
    s.p.v[0] = s.p.v[1] = {};
  }
  const double cd = s.wet.L.eb[1] / total_liquid(s, 1), t = steps * s.dt;
  const double exact = b::dissolved_concentration(0, 0.12, b::dissolution_rate_constant(0.12), t);
  std::printf("measured: droplet on binder for %.6f s: c = %.6f (exact %.6f; 95 %% of 0.12 = 0.114), binder lost %.4e kg, droplet gained %.4e kg\n",
              t, cd, exact, powder0 - s.wet.L.solid[0], s.wet.L.eb[1]);
  EXPECT_NEAR(cd, exact, 1e-9);
  EXPECT_NEAR(cd, 0.114, 2e-4);
  EXPECT_NEAR(powder0 - s.wet.L.solid[0], s.wet.L.eb[1], 1e-11 * powder0);
  EXPECT_LT(s.p.r[0], 2e-3);  // the binder particle shrinks
}

TEST(WetDem, DilutionLetsASaturatedApiDissolveAgain) {
  SceneConfig c = wet_scene(0);
  const double L = 0.2 * kApiMass;
  add(c, "api", {0, 0, 0}, {}, L, 0.12);  // saturated external liquid
  add(c, "binder", {4e-3 - 1e-6, 0, 0});
  System s = make(c);
  auto hold = [&](int steps) {
    for (int k = 0; k < steps; ++k) {
      const Vec3 x0 = s.p.x[0], x1 = s.p.x[1];
      s.step();
      s.p.x[0] = x0;
      s.p.x[1] = x1;
      s.p.v[0] = s.p.v[1] = {};
    }
  };
  const double powder0 = s.wet.L.solid[1];
  hold(2000);
  EXPECT_EQ(s.wet.L.solid[1], powder0);  // saturated: takes nothing
  // Dilute: pour water onto the API's surface (as an absorbed droplet would).
  s.wet.L.ew[0] += 0.1 * kApiMass;
  s.wet.update_mass(s.p, 0);
  hold(2000);
  EXPECT_LT(s.wet.L.solid[1], powder0);
  std::printf("measured: diluted saturated API dissolved %.3e kg of binder in %.3f s\n", powder0 - s.wet.L.solid[1], 2000 * s.dt);
}

TEST(WetDem, SprayBridgesPenetrationAndDissolutionKeepBothBalancesClosed) {
  // A box floor with APIs and binder, a nozzle spraying a 5.547 wt % solution at a high rate: every
  // mechanism acts (absorption, bounce, bridges to particles and the floor, penetration, dissolution).
  // Water and binder balances close to 1e-9 at every output; the inserted mass follows rate x time to one
  // droplet; no droplet pair is in the neighbour list.
  SceneConfig c = wet_scene();
  c.simulation.gravity = {0, 0, -9.81};
  granulate::dem::test::add_floor(c);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) add(c, (i + j) % 3 == 0 ? "binder" : "api", {-6e-3 + 4.1e-3 * i, -6e-3 + 4.1e-3 * j, 2.05e-3});
  NozzleConfig nz;
  nz.material = "droplet";
  nz.position = {0, 0, 0.012};
  nz.direction = {0, 0, -1};
  nz.cone_angle = 60;
  nz.spray_radius = 3e-3;
  nz.speed = 1.0;
  nz.mass_rate = 60;  // g/min: one droplet every 4.2 ms
  nz.start_time = 0.0;
  nz.stop_time = 0.08;
  nz.concentration = 0.05547;
  c.nozzles.push_back(nz);
  System s = make(c, 0.1);
  double worst_w = 0, worst_b = 0;
  for (double t = 0.01; t <= 0.1 + 1e-12; t += 0.01) {
    s.advance_to(t);
    const WetBalance bal = s.wet_balance();
    worst_w = std::max(worst_w, std::fabs(bal.water_error));
    worst_b = std::max(worst_b, std::fabs(bal.binder_error));
    for (std::size_t i = 0; i < s.p.size(); ++i)
      for (int q = s.list.offset[i]; q < s.list.offset[i + 1]; ++q)
        ASSERT_FALSE(s.wet.kind(s.p.mat[i]) == Kind::Droplet && s.wet.kind(s.p.mat[s.list.j[q]]) == Kind::Droplet);
  }
  const WetBalance bal = s.wet_balance();
  const Nozzle& n = s.wet.nozzles[0];
  const double due = n.rate * (std::min(s.time, n.stop) - n.start);
  std::printf("measured: wet box: %lld droplets (%.4e kg, due %.4e), %lld absorbed, %lld bridges formed, %lld ruptured, internal water %.3e kg, "
              "binder dissolved %.3e kg; balance errors water %.2e binder %.2e\n",
              n.inserted, n.inserted_mass, due, s.wet.absorbed, s.wet.bridges_formed, s.wet.bridges_ruptured, bal.water_internal,
              bal.binder_external + bal.binder_internal + bal.binder_bridges + bal.binder_droplets - bal.binder_sprayed, worst_w, worst_b);
  EXPECT_LT(worst_w, 1e-9);
  EXPECT_LT(worst_b, 1e-9);
  EXPECT_LE(due - n.inserted_mass, n.droplet_mass);
  EXPECT_GE(due - n.inserted_mass, 0);
  EXPECT_GT(s.wet.absorbed, 0);
  EXPECT_GT(s.wet.bridges_formed, 0);
  EXPECT_GT(bal.water_internal, 0);
}

namespace {
/// A small wet granulator: 700 APIs and 40 binder particles under a heavy spray, impeller running.
SceneConfig mini_wet_granulator() {
  SceneConfig c = wet_scene();
  c.simulation.gravity = {0, 0, -9.81};
  GranulatorConfig g;
  g.impeller.start_time = 0.0;
  c.granulator = g;
  InsertConfig a;
  a.material = "api";
  a.count = 700;
  a.region.cylinder = CylinderRegion{{0, 0, 0}, 0.06, 0.004, 0.03};
  a.max_attempts = 2000;
  c.particles.insert.push_back(a);
  InsertConfig bi = a;
  bi.material = "binder";
  bi.count = 40;
  c.particles.insert.push_back(bi);
  NozzleConfig nz;
  nz.material = "droplet";
  nz.position = {0.02, 0, 0.036};
  nz.cone_angle = 40;
  nz.spray_radius = 4e-3;
  nz.speed = 3.0;
  nz.mass_rate = 6000;
  nz.start_time = 0;
  nz.stop_time = 1;
  nz.concentration = 0.05547;
  c.nozzles.push_back(nz);
  c.simulation.timestep = 2.70734e-6;
  return c;
}
using granulate::dem::test::same_bits;
void expect_identical(const System& a, const System& b) {
  ASSERT_EQ(a.p.size(), b.p.size());
  EXPECT_TRUE(same_bits(a.p.x, b.p.x));
  EXPECT_TRUE(same_bits(a.p.v, b.p.v));
  EXPECT_TRUE(same_bits(a.wet.L.ew, b.wet.L.ew));
  EXPECT_TRUE(same_bits(a.wet.L.iw, b.wet.L.iw));
  EXPECT_TRUE(same_bits(a.wet.L.eb, b.wet.L.eb));
  EXPECT_TRUE(same_bits(a.wet.L.solid, b.wet.L.solid));
  EXPECT_EQ(a.wet.bridges.size(), b.wet.bridges.size());
  EXPECT_EQ(a.wet.bridges_formed, b.wet.bridges_formed);
}
/// Scene c to 0.02 s three ways: a on 1 thread; b on 2 threads, checkpointed (file `name`) at 0.01 s;
/// r resumed from that checkpoint.
void run_threads_and_resume(const SceneConfig& c, const char* name, System& a, System& b, System& r) {
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  a = make(c);
  a.advance_to(0.02);
  omp_set_num_threads(2);
  b = make(c);
  b.advance_to(0.01);
  const std::string path = granulate::test::temp_dir() + "/" + name;
  save_checkpoint(path, b, RunCounters{}, 7);
  b.advance_to(0.02);
  SetupReport rep;
  r = build_system(c, rep);
  RunCounters rc;
  load_checkpoint(path, r, rc, 7);
  r.advance_to(0.02);
  omp_set_num_threads(saved);
}
}  // namespace

TEST(WetDem, BitIdenticalAcrossThreadsAndThroughACheckpoint) {
  // Transfers run serially in pair order and bridge forces are gathered in bridge order: 1 and 2 threads
  // give the same bits; a run resumed from a checkpoint (liquid, bridges, nozzle streams) continues
  // bit-identically.
  const SceneConfig c = mini_wet_granulator();
  System a, b, r;
  run_threads_and_resume(c, "wet.ck", a, b, r);
  std::printf("measured: mini wet granulator at 0.02 s: %zu elements, %lld absorbed, %lld bridges formed, %zu bridges\n", a.p.size(),
              a.wet.absorbed, a.wet.bridges_formed, a.wet.bridges.size());
  EXPECT_GT(a.wet.absorbed, 20);
  EXPECT_GT(a.wet.bridges_formed, 5);
  expect_identical(a, b);
  expect_identical(a, r);
}

TEST(WetDem, ReorderingTheSlotsKeepsThreadAndResumeIdentityAndThePhysics) {
  // neighbor.sort_interval: the slots are put in Morton order every 37 steps (the default is 1000; this
  // scene reorders ~200 times). Bit-identity across thread counts and through a checkpoint holds, and
  // the physics are those of the unsorted run: every particle, found by id, where the run that never
  // reorders has it, up to the round-off of the changed summation order that the contacts amplify.
  SceneConfig c = mini_wet_granulator();
  c.neighbor.sort_interval = 37;
  System a, b, r;
  run_threads_and_resume(c, "wet-sorted.ck", a, b, r);
  bool reordered = false;
  for (std::size_t k = 1; k < a.p.size(); ++k) reordered = reordered || a.p.id[k] < a.p.id[k - 1];
  std::printf("measured: mini wet granulator, sort_interval 37, at 0.02 s: %lld reorderings, %zu elements, %lld absorbed, %lld bridges formed\n",
              a.reorders(), a.p.size(), a.wet.absorbed, a.wet.bridges_formed);
  EXPECT_GT(a.reorders(), 100);
  EXPECT_TRUE(reordered) << "the slots must be out of id order";
  EXPECT_GT(a.wet.bridges_formed, 5);
  EXPECT_LT(std::fabs(a.wet_balance().water_error), 1e-12);
  expect_identical(a, b);
  expect_identical(a, r);

  // Against the run that never reorders, over the same 0.02 s.
  SceneConfig c0 = c;
  c0.neighbor.sort_interval = 0;
  System s = make(c), u = make(c0);
  s.advance_to(0.02);
  u.advance_to(0.02);
  ASSERT_GT(s.reorders(), 100);
  ASSERT_EQ(u.reorders(), 0);
  ASSERT_EQ(s.p.size(), u.p.size());
  std::map<std::int64_t, std::size_t> at;
  for (std::size_t k = 0; k < u.p.size(); ++k) at[u.p.id[k]] = k;
  double dx = 0, dl = 0;
  for (std::size_t k = 0; k < s.p.size(); ++k) {
    const auto it = at.find(s.p.id[k]);
    ASSERT_NE(it, at.end());
    dx = std::max(dx, norm(s.p.x[k] - u.p.x[it->second]));
    dl = std::max(dl, std::fabs(s.wet.L.ew[k] - u.wet.L.ew[it->second]));
  }
  std::printf("measured: sorted against unsorted at 0.02 s: largest position difference %.3e m, external liquid %.3e kg; bridges %zu and %zu, absorbed %lld and %lld\n",
              dx, dl, s.wet.bridges.size(), u.wet.bridges.size(), s.wet.absorbed, u.wet.absorbed);
  // The same discrete history (bridges, absorptions: equal counts above) and continuous amounts equal to
  // round-off grown over 7387 steps: positions within 5e-6 of a radius, liquid within 1e-5 of a droplet.
  EXPECT_LT(dx, 1e-8);
  EXPECT_LT(dl, 1e-5 * s.wet.nozzles[0].droplet_mass);
  EXPECT_EQ(s.wet.live_bridges(), u.wet.live_bridges());
  EXPECT_EQ(s.wet.absorbed, u.wet.absorbed);
  EXPECT_EQ(s.wet.bridges_formed, u.wet.bridges_formed);
}

TEST(WetDem, ReferenceSystemsLoadWithTheThesisNumbers) {
  // Tables 2.2 / 2.4: 5180 API (+ 278 binder in DBA), and the thesis' step 2.70734e-6 s is 0.25 x the
  // droplet Rayleigh time, so `timestep: auto` reproduces it.
  for (const char* name : {"wba", "dba"}) {
    SceneConfig c = load_scene(std::string(GRANULATE_SOURCE_DIR) + "/configs/" + name + ".yaml");
    EXPECT_DOUBLE_EQ(*c.simulation.timestep, 2.70734e-6);
    EXPECT_EQ(c.simulation.end_time, 44);
    c.simulation.timestep.reset();
    c.simulation.timestep_fraction = 0.25;
    SetupReport rep;
    const System s = build_system(c, rep);
    // (the scenes run multi-rate: rep.dt is the bulk's step, bulk_steps x the droplets')
    EXPECT_EQ(c.simulation.bulk_steps, 8) << name;
    EXPECT_EQ(s.substeps, 8) << name;
    EXPECT_TRUE(s.wet.liq.network_dampers) << name;  // (viscous_solve auto at bulk_steps > 1)
    EXPECT_NEAR(rep.dt / double(s.substeps), 2.70734e-6, 1e-5 * 2.70734e-6) << name;
    EXPECT_EQ(s.p.size(), std::string(name) == "wba" ? 5180u : 5458u);
    ASSERT_EQ(s.wet.nozzles.size(), 1u);
    EXPECT_NEAR(s.wet.nozzles[0].rate * 60 * 1000, 274.02, 1e-9);
    EXPECT_EQ(s.wet.nozzles[0].start, 2.0);
    EXPECT_EQ(s.wet.nozzles[0].stop, 44.0);
    std::printf("measured: %s: %zu particles, auto time step %.6e s (bulk %.6e s)\n", name, s.p.size(), rep.dt / double(s.substeps), rep.dt);
  }
  for (const char* name : {"wba-quick", "dba-quick"}) EXPECT_NO_THROW(load_scene(std::string(GRANULATE_SOURCE_DIR) + "/configs/" + name + ".yaml"));
}

TEST(WetDem, AFilmOnAFileBedAndWallBridgesOff) {
  // particles.from_file[].liquid puts the same external liquid on every API of the file (a uniform film,
  // bench/compare-liggghts.sh's wet variant), none on binder; liquid.wall_bridges off: a wet API resting
  // on the floor forms no wall bridge, while its pair bridge forms as before. A film without a liquid
  // section is refused by name.
  const std::string dir = granulate::test::temp_dir() + "/film";
  std::filesystem::create_directories(dir);
  const std::string csv = dir + "/bed.csv";
  {
    std::FILE* f = std::fopen(csv.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("x,y,z,r,material\n0,0,0.002,0.002,api\n0.00399,0,0.002,0.002,api\n0.012,0,0.002,0.002,binder\n", f);
    std::fclose(f);
  }
  const double film = 5e-6, conc = 0.05547;
  auto scene = [&](bool wall_bridges) {
    SceneConfig c = wet_scene(0);
    c.simulation.gravity = {0, 0, -9.81};
    granulate::dem::test::add_floor(c);
    ParticleFileConfig pf;
    pf.file = csv;
    pf.liquid = film;
    pf.concentration = conc;
    c.particles.from_file.push_back(pf);
    c.liquid->wall_bridges = wall_bridges;
    return c;
  };
  for (bool on : {true, false}) {
    System s = make(scene(on));
    ASSERT_EQ(s.p.size(), 3u);
    EXPECT_NEAR(s.wet.L.ew[0], film * (1 - conc), 1e-20);
    EXPECT_NEAR(s.wet.L.eb[1], film * conc, 1e-20);
    EXPECT_EQ(s.wet.L.ew[2] + s.wet.L.eb[2], 0.0);
    EXPECT_NEAR(s.p.m[0], kApiMass + film, 1e-15 * kApiMass);  // the liquid moves with the particle
    for (int k = 0; k < 200; ++k) s.step();
    int pair = 0, wall = 0;
    for (const auto& b : s.wet.bridges) (b.j >= 0 ? pair : wall)++;
    std::printf("measured: wall_bridges %s: %d pair bridge(s), %d wall bridge(s)\n", on ? "on" : "off", pair, wall);
    EXPECT_EQ(pair, 1);
    EXPECT_EQ(wall, on ? 2 : 0);
    EXPECT_NEAR(s.wet.L.ew[0] + s.wet.L.eb[0] + s.wet.L.bridged[0], film, 1e-12 * film);  // nothing lost to the bridges
  }
  SceneConfig dry = scene(true);
  dry.liquid.reset();
  granulate::cfg::Diagnostics d("film.yaml", std::make_shared<granulate::cfg::Locations>());
  validate_scene(dry, d);
  std::string what;
  try {
    d.throw_if_errors();
  } catch (const granulate::cfg::ConfigError& e) {
    what = e.what();
  }
  EXPECT_NE(what.find("particles.from_file[0].liquid"), std::string::npos) << what;
}

TEST(WetDem, AViscousBridgeStretchedByAConstantPullFollowsTheExactMotionAtALargeStep) {
  // A wet API hangs from a ceiling by a wall bridge of the 5.547 wt % solution and is pulled off it by
  // 3 g. Past contact its gap S obeys m S'' = m g - F_cap(S) - c_n(S) S' (SPEC §4: the wall capillary
  // force, Reynolds' lubrication 6 pi mu R^2 / S): over most of the way overdamped, S' ~ (m g - F_cap) /
  // c_n. Integrated here by RK4 at 1/200 of the DEM step from the DEM's state at release (an independent
  // calculation), the times at which S passes 10, 30 and 100 um are compared with the DEM's at a step of
  // 0.05 Rayleigh times, where c_n dt / m reaches 0.9 near contact. The dampers take their exact step
  // under the step's other forces (wet_terms.hpp bridge_force: exact in steady motion at any step); with
  // backward Euler on the half-step velocity alone (the form before, measured: below) the motion ran ahead
  // by up to ~(1 + c dt / m).
  auto run = [](bool predicted, bool network = false) {
    SceneConfig c = wet_scene(0);
    c.simulation.gravity = {0, 0, -3 * 9.81};
    c.liquid->viscous_capillary_number = 0;  // the dampers at every speed (this one creeps at ~0.3 mm/s)
    if (network) c.liquid->viscous_solve = "network";  // (the wall bridge alone: backward Euler with the kick)
    WallConfig w;
    w.name = "ceiling";
    w.plane = PlaneWallConfig{{0, 0, 0}, {0, 0, -1}};
    c.walls.push_back(w);
    add(c, "api", {0, 0, -(2e-3 - 1e-7)}, {}, 5e-6, 0.05547);
    System s = make(c);
    s.wet.liq.viscous_predicted = predicted;
    std::vector<double> t_dem;
    const double marks[3] = {1e-5, 3e-5, 1e-4};
    double S0 = -1, v0 = 0, t0 = 0, m = 0, mu = 0, gamma = 0, V = 0;
    for (long long k = 0; k < 200000 && t_dem.size() < 3; ++k) {
      s.step();
      const double S = -s.p.x[0].z - s.p.r[0];
      if (S0 < 0) {
        if (s.wet.bridges.size() == 1 && S > 0 && s.p.contacts[0] == 0) {  // released: the bridge alone
          S0 = S, v0 = -s.p.v[0].z, t0 = s.time, m = s.p.m[0];
          mu = s.wet.bridges[0].mu, gamma = s.wet.bridges[0].gamma, V = s.wet.bridges[0].volume(s.wet.liq.density);
        }
        continue;
      }
      EXPECT_EQ(s.wet.bridges.size(), 1u);
      if (S >= marks[t_dem.size()]) t_dem.push_back(s.time - t0);
    }
    EXPECT_EQ(t_dem.size(), 3u);
    // The same forces in the exact equation of motion.
    const double R = s.p.r[0], g = 3 * 9.81, ct = std::cos(s.wet.liq.theta), h = s.dt / 200;
    auto acc = [&](double S, double v) {
      const double fc = s.wet.liq.wall_rabinovich ? bridge::capillary_pw_rabinovich_cos(R, gamma, ct, V, S)
                                                   : bridge::capillary_pw_cos(R, gamma, ct, V, S);
      return g - fc / m - bridge::normal_damping(mu, R, S) * v / m;
    };
    std::vector<double> t_ode;
    double S = S0, v = v0, t = 0;
    while (t_ode.size() < 3 && t < 1) {
      const double k1s = v, k1v = acc(S, v);
      const double k2s = v + 0.5 * h * k1v, k2v = acc(S + 0.5 * h * k1s, k2s);
      const double k3s = v + 0.5 * h * k2v, k3v = acc(S + 0.5 * h * k2s, k3s);
      const double k4s = v + h * k3v, k4v = acc(S + h * k3s, k4s);
      const double Sn = S + h / 6 * (k1s + 2 * k2s + 2 * k3s + k4s);
      v += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
      t += h;
      if (Sn >= marks[t_ode.size()]) t_ode.push_back(t - h * (Sn - marks[t_ode.size()]) / (Sn - S));
      S = Sn;
    }
    std::vector<double> err;
    for (std::size_t q = 0; q < 3 && q < t_dem.size() && q < t_ode.size(); ++q) err.push_back(t_dem[q] / t_ode[q] - 1);
    std::printf("measured: %s: released at S %.3e m, dt %.3e s, c_n dt / m there %.2f; S = 10 / 30 / 100 um at %.4e / %.4e / %.4e s "
                "(exact %.4e / %.4e / %.4e s)\n",
                network ? "network solve" : predicted ? "dampers' exact step" : "backward Euler on the half-step velocity", S0, s.dt,
                bridge::normal_damping(mu, R, S0) * s.dt / m, t_dem.size() > 0 ? t_dem[0] : -1, t_dem.size() > 1 ? t_dem[1] : -1,
                t_dem.size() > 2 ? t_dem[2] : -1, t_ode.size() > 0 ? t_ode[0] : -1, t_ode.size() > 1 ? t_ode[1] : -1,
                t_ode.size() > 2 ? t_ode[2] : -1);
    return err;
  };
  const std::vector<double> now = run(true), before = run(false), network = run(true, true);
  ASSERT_EQ(now.size(), 3u);
  ASSERT_EQ(before.size(), 3u);
  ASSERT_EQ(network.size(), 3u);
  for (std::size_t q = 0; q < 3; ++q) {
    std::printf("measured: mark %zu: time error %+.2f %% (exact step), %+.2f %% (half-step backward Euler), %+.2f %% (network solve)\n", q,
                100 * now[q], 100 * before[q], 100 * network[q]);
    EXPECT_LT(std::fabs(now[q]), 0.02);
    // The network's backward Euler with the kick is exact in steady motion too (its transient differs).
    EXPECT_LT(std::fabs(network[q]), 0.02);
  }
  EXPECT_LT(before[0], -0.1);  // the old form ran ahead: the test tells the two apart
}

TEST(WetDem, AViscousImpactConvergesFasterWithTheDampersExactStep) {
  // Two APIs with a film of the 5.547 wt % solution (bench/compare-liggghts.sh's wet film) meet head-on at
  // 1 m/s. At contact the bridge forms and its lubrication (c_n at S_min = 0.94 kg/s on m* = 2.6e-5 kg)
  // stops them within ~m*/c = 28 us, ten steps at the reference step: the deepest overlap depends on how
  // the step resolves that stop. Against its limit (Richardson from steps of 1/32 and 1/16 of the
  // reference, where the overlap converges at first order: measured 2.6325e-5 and 2.6363e-5 m), the
  // dampers' exact step has under 0.7 x the error of backward Euler on the half-step velocity at 4, 2 and 1
  // times the reference step; what remains is mostly the bridge's start, a step after the contact's.
  auto deepest = [](double fraction, bool exact) {
    SceneConfig c = wet_scene(0);
    c.liquid->viscous_capillary_number = 0;
    add(c, "api", {0, 0, 0}, {0.5, 0, 0}, 3.351032164e-07, 0.05547);
    add(c, "api", {4.01e-3, 0, 0}, {-0.5, 0, 0}, 3.351032164e-07, 0.05547);
    System s = make(c, fraction);
    s.wet.liq.viscous_predicted = exact;
    double worst = 0;
    while (s.time < 1e-3) {
      s.step();
      worst = std::max(worst, 4e-3 - (s.p.x[1].x - s.p.x[0].x));
    }
    EXPECT_EQ(s.wet.bridges.size(), 1u);
    return worst;
  };
  const double limit = 2 * deepest(0.0003125, true) - deepest(0.000625, true);
  double previous = 1e300;
  for (double f : {0.04, 0.02, 0.01}) {  // 4, 2 and 1 x the reference step (2.7e-6 s at 0.01)
    const double e_exact = deepest(f, true) / limit - 1, e_half = deepest(f, false) / limit - 1;
    std::printf("measured: step %.2f Rayleigh times: deepest overlap %+.2f %% (exact step), %+.2f %% (half-step backward Euler) "
                "of the limit %.5e m\n", f, 100 * e_exact, 100 * e_half, limit);
    EXPECT_GT(e_exact, 0) << f;  // (both overshoot: the bridge acts from the step after contact)
    EXPECT_LT(e_exact, 0.7 * e_half) << f;
    EXPECT_LT(e_exact, previous) << f;
    previous = e_exact;
  }
  EXPECT_LT(previous, 0.08);
}

// ---- multi-rate stepping (simulation.bulk_steps; docs/performance.md "Multi-rate stepping") ------------
namespace {
/// The wet scene at the droplets' reference step 2.70734e-6 s, the bulk at bulk_steps times it.
System make_multirate(SceneConfig c, int bulk_steps) {
  c.simulation.timestep = 2.70734e-6;
  c.simulation.bulk_steps = bulk_steps;
  SetupReport rep;
  System s = build_system(c, rep);
  s.initialize();
  return s;
}
Vec3 momentum(const System& s) {
  Vec3 P{};
  for (std::size_t i = 0; i < s.p.size(); ++i) P += s.p.v[i] * s.p.m[i];
  return P;
}
}  // namespace

TEST(Multirate, FreeFlightIsBallisticForDropletAndBulk) {
  // Under gravity alone, velocity Verlet is exact for a constant force: a droplet (sub-cycled, 8 steps of
  // dt/8) and an API (one bulk step dt) both follow x0 + v0 t + g t^2 / 2 to round-off.
  SceneConfig c = wet_scene(0);
  c.simulation.gravity = {0, 0, -9.81};
  add(c, "api", {0, 0, 0}, {0.3, 0, 1.0});
  add(c, "droplet", {0.02, 0, 0}, {0, 0.5, 2.0});
  System s = make_multirate(c, 8);
  ASSERT_EQ(s.substeps, 8);
  ASSERT_NEAR(s.dt, 8 * 2.70734e-6, 1e-18);
  s.advance_to(0.05);
  const double t = s.time;
  const Vec3 api{0.3 * t, 0, 1.0 * t - 0.5 * 9.81 * t * t}, drop{0.02, 0.5 * t, 2.0 * t - 0.5 * 9.81 * t * t};
  std::printf("measured: after %.6f s, API off the parabola by %.2e m, droplet by %.2e m\n", t, norm(s.p.x[0] - api), norm(s.p.x[1] - drop));
  EXPECT_LT(norm(s.p.x[0] - api), 1e-12);
  EXPECT_LT(norm(s.p.x[1] - drop), 1e-12);
}

TEST(Multirate, ADropletBouncingOffAWallMatchesTheReferenceStep) {
  // Droplet on steel, the stiffest contact of the scenes (contact time ~3e-5 s, ~11 reference steps): the
  // droplet sub-cycles at the reference step, so with no bulk partner its bounce is the reference's to
  // round-off. Its rebound speed is e = 0.575 of the impact speed within the 3 % by which the Hertz
  // dashpot's restitution departs from e at 1 m/s (measured 0.5578).
  Vec3 rebound[2];
  for (int k = 0; k < 2; ++k) {
    SceneConfig c = wet_scene(0);
    granulate::dem::test::add_floor(c, 0);
    add(c, "droplet", {0, 0, 1.2e-3}, {0, 0, -1.0});
    add(c, "api", {0.05, 0, 0.01});  // a bulk particle far away: the bulk steps dt
    System s = make_multirate(c, k == 0 ? 1 : 8);
    s.advance_to(1e-3);
    rebound[k] = s.p.v[0];
  }
  std::printf("measured: rebound %.12f m/s (reference step) and %.12f m/s (bulk_steps 8)\n", rebound[0].z, rebound[1].z);
  EXPECT_NEAR(rebound[1].z, rebound[0].z, 1e-9);
  EXPECT_NEAR(rebound[0].z, 0.575, 0.04 * 0.575);
}

TEST(Multirate, ABounceOffASaturatedApiConservesMomentum) {
  // A droplet meets a saturated API head-on (no gravity): its contact is sub-cycled and the API gets the
  // reaction as an impulse after each sub-step, so the total momentum is exact, and the API answers the
  // push within the sub-step: the droplet's rebound is the reference step's (measured equal to 9 digits).
  const double max_liquid = 0.45 * kApiMass;
  double rebound[2];
  for (int k = 0; k < 2; ++k) {
    SceneConfig c = wet_scene(0);
    add(c, "api", {0, 0, 0}, {}, max_liquid);
    add(c, "droplet", {3.2e-3, 0, 0}, {-0.5, 0, 0});
    System s = make_multirate(c, k == 0 ? 1 : 8);
    const Vec3 P0 = momentum(s);
    s.advance_to(2e-3);
    ASSERT_EQ(s.p.size(), 2u);
    EXPECT_EQ(s.wet.absorbed, 0);
    EXPECT_EQ(s.wet.bounced, 1);
    const Vec3 P = momentum(s);
    EXPECT_LT(norm(P - P0), 1e-12 * norm(P0));
    rebound[k] = s.p.v[1].x;
  }
  std::printf("measured: droplet rebound %.9f m/s (reference step), %.9f m/s (bulk_steps 8)\n", rebound[0], rebound[1]);
  EXPECT_GT(rebound[1], 0);
  EXPECT_NEAR(rebound[1], rebound[0], 1e-6 * rebound[0]);
}

TEST(Multirate, ADryApiAbsorbsTheDropletAtFirstContact) {
  // A droplet falls onto a dry API: absorbed whole at the bulk step of its first contact (the reference
  // absorbs it at its first step in contact), momentum conserved to round-off.
  double when[2], v_api[2];
  for (int k = 0; k < 2; ++k) {
    SceneConfig c = wet_scene(0);
    add(c, "api", {0, 0, 0}, {0.1, 0, 0});
    add(c, "droplet", {0, 0, 3.5e-3}, {0, 0, -1.0});
    System s = make_multirate(c, k == 0 ? 1 : 8);
    const Vec3 P0 = momentum(s);
    while (s.p.size() == 2 && s.time < 2e-3) s.step();
    ASSERT_EQ(s.p.size(), 1u);
    EXPECT_LT(norm(momentum(s) - P0), 1e-12 * norm(P0));
    EXPECT_NEAR(total_liquid(s, 0), kDropMass, 1e-15);
    when[k] = s.time;
    v_api[k] = s.p.v[0].z;
    if (k == 1) {
      EXPECT_LE(std::fabs(when[1] - when[0]), s.dt);
    }
  }
  // Touching at t = 0.5e-3 / 1 m/s = 5e-4 s.
  std::printf("measured: absorbed at %.6e s (reference step), %.6e s (bulk_steps 8, bulk step %.3e s); API v_z %.6e, %.6e m/s\n",
              when[0], when[1], 8 * 2.70734e-6, v_api[0], v_api[1]);
  EXPECT_NEAR(when[0], 5e-4, 2 * 2.70734e-6);
  EXPECT_NEAR(v_api[1], v_api[0], 1e-3 * std::fabs(v_api[0]));
}

TEST(Multirate, BitIdenticalAcrossThreadsAndThroughACheckpoint) {
  // The sub-cycle runs serially in droplet order, the bulk passes as at the reference step: 1 and 2
  // threads give the same bits, and a resumed run continues bit-identically.
  SceneConfig c = mini_wet_granulator();
  c.simulation.bulk_steps = 4;
  System a, b, r;
  run_threads_and_resume(c, "wet-multirate.ck", a, b, r);
  std::printf("measured: mini wet granulator, bulk_steps 4, at 0.02 s: %zu elements, %lld absorbed, %lld bounced, %lld bridges formed\n",
              a.p.size(), a.wet.absorbed, a.wet.bounced, a.wet.bridges_formed);
  EXPECT_EQ(a.substeps, 4);
  EXPECT_GT(a.wet.absorbed, 20);
  EXPECT_GT(a.wet.bridges_formed, 5);
  EXPECT_LT(std::fabs(a.wet_balance().water_error), 1e-12);
  expect_identical(a, b);
  expect_identical(a, r);
}

TEST(Multirate, DropletsAtTheBulkStepAreBitIdenticalAcrossThreadsAndThroughACheckpoint) {
  // simulation.droplet_bulk_step: a droplet's mode is chosen from its state at each bulk step, its kick
  // widths are checkpointed (p.kick), and the sub-cycle stays serial: 1 and 2 threads and a resumed run
  // give the same bits. The mini granulator's droplets fly, land on the bed and meet the bowl and the
  // turning impeller (a mesh): both modes occur.
  SceneConfig c = mini_wet_granulator();
  c.simulation.bulk_steps = 4;
  c.simulation.droplet_bulk_step = true;
  System a, b, r;
  run_threads_and_resume(c, "wet-multirate-coarse.ck", a, b, r);
  std::printf("measured: mini wet granulator, bulk_steps 4, droplets at the bulk step: %zu elements, %lld absorbed, %lld bounced; "
              "droplet steps %lld at the bulk step, %lld sub-cycled\n",
              a.p.size(), a.wet.absorbed, a.wet.bounced, a.droplet_steps_coarse, a.droplet_steps_fine);
  EXPECT_GT(a.wet.absorbed, 20);
  EXPECT_GT(a.droplet_steps_coarse, 0);
  EXPECT_GT(a.droplet_steps_fine, 0);
  EXPECT_LT(std::fabs(a.wet_balance().water_error), 1e-12);
  expect_identical(a, b);
  expect_identical(a, r);
}

TEST(Multirate, TheDropletsSubCycleInGroupsGivesTheSerialBits) {
  // verify.droplet_groups: droplets linked through no shared partner take their sub-steps apart, in
  // groups on any thread, with the meshes' poses of each sub-step given; a stray past the skin hands the
  // step back, rolled back, to the serial sub-cycle. The mini granulator (mesh impeller) to 0.02 s: the
  // serial sub-cycle against the groups forced on one thread and on two, with the default skin (few or no
  // strays) and with a skin of 60 um (a droplet of the spray strays at every bulk step: each step is rolled back, groups that had
  // finished their sub-cycle included, and taken serially).
  for (const double skin : {-1.0, 6e-5}) {
    SceneConfig c = mini_wet_granulator();
    c.simulation.bulk_steps = 4;
    c.simulation.droplet_bulk_step = true;
    if (skin > 0) c.neighbor.skin = skin;
    const int saved = omp_get_max_threads();
    omp_set_num_threads(1);
    System a = make(c);
    a.verify.droplet_groups = false;
    a.advance_to(0.02);
    System g = make(c);
    g.verify.droplet_groups_always = true;
    g.advance_to(0.02);
    omp_set_num_threads(2);
    System g2 = make(c);
    g2.verify.droplet_groups_always = true;
    g2.advance_to(0.02);
    omp_set_num_threads(saved);
    std::printf("measured: skin %g m: %zu elements, %lld absorbed, %lld bounced; droplet steps %lld at the bulk step, %lld sub-cycled; "
                "groups: %lld bulk steps, %lld handed back with %lld whole groups rolled back (1 thread), %lld and %lld (2 threads); "
                "serial stray builds %lld\n",
                c.neighbor.skin, a.p.size(), a.wet.absorbed, a.wet.bounced, a.droplet_steps_coarse, a.droplet_steps_fine, g.droplet_group_steps,
                g.droplet_group_fallbacks, g.droplet_groups_undone, g2.droplet_group_steps, g2.droplet_group_fallbacks, a.droplet_stray_builds);
    EXPECT_EQ(a.droplet_group_steps + a.droplet_group_fallbacks, 0);
    if (skin < 0) {  // no stray: every bulk step in groups
      EXPECT_EQ(a.droplet_stray_builds, 0);
      EXPECT_GT(g.droplet_group_steps, 1000);  // (of 1827)
      EXPECT_EQ(g.droplet_group_fallbacks, 0);
    } else {  // a droplet of the spray strays in every bulk step: each handed back, groups that had finished undone
      EXPECT_GT(g.droplet_group_fallbacks, 1000);
      EXPECT_GT(g.droplet_groups_undone, 1000);
    }
    EXPECT_EQ(g.droplet_steps_coarse, a.droplet_steps_coarse);
    EXPECT_EQ(g.droplet_steps_fine, a.droplet_steps_fine);
    expect_identical(a, g);
    expect_identical(a, g2);
  }
}

namespace {
/// A droplet falling at 1 m/s onto a wall of scene c (a far bulk particle beside it), sub-cycled and with
/// simulation.droplet_bulk_step: its velocity at 1.2 ms in each, and the second run's droplet steps.
struct FallOntoWall {
  Vec3 sub_cycled, at_bulk;
  long long coarse = 0, fine = 0;
};
FallOntoWall fall_onto_wall(SceneConfig c, const Vec3& drop, const Vec3& far) {
  FallOntoWall out;
  add(c, "droplet", drop, {0, 0, -1.0});
  add(c, "api", far);
  for (int k = 0; k < 2; ++k) {
    c.simulation.droplet_bulk_step = k == 1;
    System s = make_multirate(c, 8);
    s.advance_to(1.2e-3);
    (k == 0 ? out.sub_cycled : out.at_bulk) = s.p.v[0];
    if (k == 1) out.coarse = s.droplet_steps_coarse, out.fine = s.droplet_steps_fine;
  }
  return out;
}
}  // namespace

TEST(Multirate, ADropletAtTheBulkStepSubCyclesBeforeItReachesTheFloor) {
  // A droplet falling onto steel (the contact only the reference step resolves: ~1.5 bulk steps long at
  // 8 x) takes the bulk step while the floor is out of its reach and the sub-step before it can touch it.
  // Without gravity its flight is exact in either mode and the change of mode shifts nothing, so the
  // bounce must be the all-sub-cycled one's to round-off.
  SceneConfig c = wet_scene(0);
  granulate::dem::test::add_floor(c, 0);
  const FallOntoWall r = fall_onto_wall(c, {0, 0, 2.0e-3}, {0.05, 0, 0.01});
  std::printf("measured: rebound %.12f m/s (sub-cycled), %.12f m/s (at the bulk step away from the floor: %lld bulk steps, %lld "
              "sub-cycled)\n", r.sub_cycled.z, r.at_bulk.z, r.coarse, r.fine);
  EXPECT_GT(r.coarse, 20);  // the 1 mm gap at 1 m/s: ~46 bulk steps of flight
  EXPECT_GE(r.fine, 2);     // the contact: 2.9e-5 s, 1.3 bulk steps
  EXPECT_GT(r.sub_cycled.z, 0.3);
  EXPECT_NEAR(r.at_bulk.z, r.sub_cycled.z, 1e-9);
}

TEST(Multirate, ADropletAtTheBulkStepSubCyclesBeforeItReachesTheMeshBowlsFloor) {
  // The same against a triangle mesh (the granulator's bowl as a mesh, the impeller turning at 443 rpm
  // inside the droplet's radius from the axis): the choice queries the mesh itself. With gravity, the
  // change from the bulk step to the sub-step carries the bulk step's half kick of gravity into the first
  // sub-step's drift (momentum exact, the position off by h (dt - h) g / 2 = 2.5e-10 m): the bounce off the
  // mesh floor is the all-sub-cycled one's within 1e-3 (measured 2.3e-4). A droplet meeting the steel at the
  // bulk step (1.3 bulk steps a contact, omega dt ~3) is far off it.
  SceneConfig c = wet_scene(0);
  c.simulation.gravity = {0, 0, -9.81};
  GranulatorConfig g;
  g.bowl_contact = "mesh";
  g.impeller.start_time = 0.0;
  c.granulator = g;
  // (beyond the blades' tip, 52.6 mm, inside the bowl, 62 mm)
  const FallOntoWall r = fall_onto_wall(c, {0.057, 0.003, 2.0e-3}, {0, 0.03, 0.05});
  std::printf("measured: rebound off the mesh floor %.12f m/s (sub-cycled), %.12f m/s (at the bulk step away from it: %lld bulk steps, "
              "%lld sub-cycled)\n", r.sub_cycled.z, r.at_bulk.z, r.coarse, r.fine);
  EXPECT_GT(r.coarse, 20);
  EXPECT_GE(r.fine, 2);
  EXPECT_GT(r.sub_cycled.z, 0.3);
  EXPECT_NEAR(r.at_bulk.z, r.sub_cycled.z, 1e-3 * r.sub_cycled.z);
}

TEST(Multirate, ADropletAtTheBulkStepBouncesOffASaturatedApi) {
  // Droplet on a saturated API (G = 1 MPa), no walls, no gravity: at the bulk step (8 x) the contact lasts
  // ~10 steps (docs/performance.md "Droplets at the bulk step": omega dt ~0.4, stable below 2). The
  // reaction reaches the API as one impulse of the whole step, so momentum is exact; the rebound differs
  // from the reference step's by the Verlet discretisation of ~10 steps a contact, within 2 % here.
  const double max_liquid = 0.45 * kApiMass;
  double rebound[2];
  long long coarse = 0, fine = 0;
  for (int k = 0; k < 2; ++k) {
    SceneConfig c = wet_scene(0);
    add(c, "api", {0, 0, 0}, {}, max_liquid);
    add(c, "droplet", {3.2e-3, 0, 0}, {-0.5, 0, 0});
    c.simulation.droplet_bulk_step = k == 1;
    System s = k == 0 ? make_multirate(c, 1) : make_multirate(c, 8);
    const Vec3 P0 = momentum(s);
    s.advance_to(2e-3);
    ASSERT_EQ(s.p.size(), 2u);
    EXPECT_EQ(s.wet.bounced, 1);
    EXPECT_LT(norm(momentum(s) - P0), 1e-12 * norm(P0));
    rebound[k] = s.p.v[1].x;
    if (k == 1) coarse = s.droplet_steps_coarse, fine = s.droplet_steps_fine;
  }
  std::printf("measured: droplet rebound %.9f m/s (reference step), %.9f m/s (bulk step 8 x: %lld bulk steps, %lld sub-cycled), "
              "%+.3f %%\n", rebound[0], rebound[1], coarse, fine, 100 * (rebound[1] / rebound[0] - 1));
  EXPECT_EQ(fine, 0);
  EXPECT_GT(coarse, 0);
  EXPECT_GT(rebound[1], 0);
  EXPECT_NEAR(rebound[1], rebound[0], 0.02 * rebound[0]);
}

namespace {
/// Random velocities (to 0.3 m/s), spins (to 100 1/s) and other forces (to 1 mN, 1 uN m) on every particle,
/// from `seed`: the network solve's tests evaluate one step's bridge forces from such a state.
void random_motion(System& s, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (std::size_t i = 0; i < s.p.size(); ++i) {
    s.p.v[i] = Vec3{u(rng), u(rng), u(rng)} * 0.3;
    s.p.w[i] = Vec3{u(rng), u(rng), u(rng)} * 100.0;
    s.p.f[i] = Vec3{u(rng), u(rng), u(rng)} * 1e-3;
    s.p.t[i] = Vec3{u(rng), u(rng), u(rng)} * 1e-6;
  }
}
}  // namespace

TEST(Multirate, TheDampersNetworkSolveIsBitIdenticalAcrossThreadsAndThroughACheckpoint) {
  // liquid.viscous_solve: network: its passes write their own slots and its dot products sum per-particle
  // terms serially, so 1 and 2 threads give the same bits, and a resumed run continues bit-identically.
  SceneConfig c = mini_wet_granulator();
  c.simulation.bulk_steps = 4;
  c.liquid->viscous_solve = "network";
  System a, b, r;
  run_threads_and_resume(c, "wet-network.ck", a, b, r);
  std::printf("measured: mini wet granulator, bulk_steps 4, network dampers, at 0.02 s: %lld bridges formed, %lld solves, %lld iterations\n",
              a.wet.bridges_formed, a.wet.network_solves, a.wet.network_iterations);
  EXPECT_GT(a.wet.bridges_formed, 5);
  EXPECT_GT(a.wet.network_iterations, 0);
  EXPECT_EQ(a.wet.network_unconverged, 0);
  EXPECT_LT(std::fabs(a.wet_balance().water_error), 1e-12);
  expect_identical(a, b);
  expect_identical(a, r);
}

TEST(WetDem, TheDampersNetworkSolveGivesTheSameBitsOnOneTwoAndThreeThreads) {
  // The mini granulator above bridges too few particles for the solve's parallel passes (they start at
  // kMinParallel = 512 nodes). A simple cubic lattice of 9 x 9 x 8 touching wet APIs holds ~1800 bridges on
  // 648 nodes: one evaluation at 16 x the reference step, with random velocities, spins and other forces,
  // on one thread, on two and on three, must give the same forces and torques to the bit (a bridge is
  // evaluated once where both members are in one thread's block of nodes and by each member where its
  // members are in two: three blocks put the boundaries elsewhere than two).
  SceneConfig c = wet_scene(0);
  c.liquid->viscous_capillary_number = 0;
  c.liquid->viscous_solve = "network";
  const double d = 4e-3 - 5e-7;
  for (int x = 0; x < 9; ++x)
    for (int y = 0; y < 9; ++y)
      for (int z = 0; z < 8; ++z) add(c, "api", {x * d, y * d, z * d}, {}, 3.351032164e-07, 0.05547);
  System a = make(c);
  a.step();  // the transfer forms the contacts' bridges
  random_motion(a, 5);
  System b = a, c3 = a;
  const int saved = omp_get_max_threads();
  auto no_walls = [](std::size_t, int, double, granulate::dem::WallFooting&) { return false; };
  omp_set_num_threads(1);
  a.wet.bridge_forces(a.p, 4.3e-5, no_walls);
  omp_set_num_threads(2);
  b.wet.bridge_forces(b.p, 4.3e-5, no_walls);
  omp_set_num_threads(3);
  c3.wet.bridge_forces(c3.p, 4.3e-5, no_walls);
  omp_set_num_threads(saved);
  std::printf("measured: %zu particles, %zu bridges, %lld iterations\n", a.p.size(), a.wet.bridges.size(), a.wet.network_iterations);
  EXPECT_GE(a.wet.bridges.size(), 1500u);
  EXPECT_GT(a.wet.network_iterations, 0);
  EXPECT_EQ(a.wet.network_iterations, b.wet.network_iterations);
  EXPECT_TRUE(same_bits(a.p.f, b.p.f));
  EXPECT_TRUE(same_bits(a.p.t, b.p.t));
  EXPECT_EQ(a.wet.network_iterations, c3.wet.network_iterations);
  EXPECT_TRUE(same_bits(a.p.f, c3.p.f));
  EXPECT_TRUE(same_bits(a.p.t, c3.p.t));
}

namespace {
/// x = A^-1 y by Gaussian elimination with partial pivoting (dense, small: the test's independent solve).
std::vector<double> dense_solve(std::vector<std::vector<double>> A, std::vector<double> y) {
  const std::size_t n = y.size();
  for (std::size_t c = 0; c < n; ++c) {
    std::size_t piv = c;
    for (std::size_t r = c + 1; r < n; ++r)
      if (std::fabs(A[r][c]) > std::fabs(A[piv][c])) piv = r;
    std::swap(A[c], A[piv]);
    std::swap(y[c], y[piv]);
    for (std::size_t r = c + 1; r < n; ++r) {
      const double f = A[r][c] / A[c][c];
      for (std::size_t k = c; k < n; ++k) A[r][k] -= f * A[c][k];
      y[r] -= f * y[c];
    }
  }
  std::vector<double> x(n);
  for (std::size_t c = n; c-- > 0;) {
    double s = y[c];
    for (std::size_t k = c + 1; k < n; ++k) s -= A[c][k] * x[k];
    x[c] = s / A[c][c];
  }
  return x;
}
}  // namespace

TEST(WetDem, TheDampersNetworkSolveEqualsADenseBackwardEulerSolve) {
  // A hexagonal cluster of seven wet APIs (5.547 wt % film) in contact, one more on top, so that the
  // middle one holds 7 bridges; random velocities, spins and other forces; one bridge-force evaluation at
  // a bulk step of 4.3e-5 s (16 x the reference), where c_n dt / m* reaches ~1.6 at the minimum gap.
  // Independently, the same dampers (bridge.hpp's c_n, c_t at each bridge's gap, the lever arms r + S/2)
  // go into the dense backward-Euler system M u + dt sum_b B_b^T C_b B_b u = M v*, v* = v + dt (F + F_cap)
  // / m, solved by Gaussian elimination: each bridge's viscous force -C_b B_b u must equal the network
  // solve's to its tolerance (within 10 x of 1e-6 and of the default 1e-4). The pair loads' form is printed beside it: it is not
  // this solve (its per-particle limit and its loads differ) and the test tells the two apart.
  SceneConfig c = wet_scene(0);
  c.liquid->viscous_capillary_number = 0;  // dampers at every speed
  const double R = 2e-3, d = 2 * R - 5e-7;   // touching, 0.5 um overlap
  add(c, "api", {0, 0, 0}, {}, 3.351032164e-07, 0.05547);
  for (int k = 0; k < 6; ++k) add(c, "api", {d * std::cos(k * M_PI / 3), d * std::sin(k * M_PI / 3), 0}, {}, 3.351032164e-07, 0.05547);
  add(c, "api", {0, 0, d}, {}, 3.351032164e-07, 0.05547);
  auto evaluate = [&](const std::string& solve, System& s, double tol = 1e-6) {
    c.liquid->viscous_solve = solve;
    c.liquid->network_tolerance = tol;
    s = make(c);
    s.step();  // the transfer forms the bridges of the contacts
    random_motion(s, 11);
    const std::vector<Vec3> f0 = s.p.f, t0 = s.p.t;
    s.wet.bridge_forces(s.p, 4.3e-5, [](std::size_t, int, double, granulate::dem::WallFooting&) { return false; });
    return std::make_pair(f0, t0);
  };
  System s, pair, loose;
  const auto [f0, t0] = evaluate("network", s);
  evaluate("pair", pair);
  evaluate("network", loose, 1e-4);  // liquid.network_tolerance's default
  const double dt = 4.3e-5;
  const std::size_t n = s.p.size(), nb = s.wet.bridges.size();
  ASSERT_EQ(nb, 13u);  // 6 spokes, 6 rim, 1 on top
  // The dense system.
  std::vector<std::vector<double>> A(6 * n, std::vector<double>(6 * n, 0.0));
  std::vector<double> y(6 * n, 0.0);
  struct Geo { Vec3 nrm, ai, aj; double cn, ct; };
  std::vector<Geo> geo;
  std::vector<Vec3> fcap(n);
  for (const auto& b : s.wet.bridges) {
    const std::size_t i = std::size_t(b.i), j = std::size_t(b.j);
    const Vec3 dx = s.p.x[i] - s.p.x[j];
    const double dist = norm(dx), S = dist - s.p.r[i] - s.p.r[j], Rs = s.p.r[i] * s.p.r[j] / (s.p.r[i] + s.p.r[j]);
    const Vec3 nrm = dx / dist;
    geo.push_back({nrm, nrm * -(s.p.r[i] + 0.5 * S), nrm * (s.p.r[j] + 0.5 * S), bridge::normal_damping(b.mu, Rs, S),
                   bridge::tangential_damping(b.mu, Rs, S)});
    fcap[i] -= nrm * b.fcap;
    fcap[j] += nrm * b.fcap;
  }
  for (std::size_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) {
      const double I = 1.0 / s.p.inv_I[i];
      A[6 * i + a][6 * i + a] += s.p.m[i];
      A[6 * i + 3 + a][6 * i + 3 + a] += I;
      y[6 * i + a] = s.p.m[i] * s.p.v[i][a] + dt * (f0[i][a] + fcap[i][a]);
      y[6 * i + 3 + a] = I * s.p.w[i][a] + dt * t0[i][a];
    }
  // B_b: r = v_i + w_i x a_i - v_j - w_j x a_j as 3 x 12 (w x a = -[a]x w).
  auto skew = [](const Vec3& a) { return std::array<std::array<double, 3>, 3>{{{0, -a.z, a.y}, {a.z, 0, -a.x}, {-a.y, a.x, 0}}}; };
  for (std::size_t q = 0; q < nb; ++q) {
    const Geo& g = geo[q];
    const std::size_t col[2] = {std::size_t(s.wet.bridges[q].i), std::size_t(s.wet.bridges[q].j)};
    double B[3][12] = {};
    const auto si = skew(g.ai), sj = skew(g.aj);
    for (int r = 0; r < 3; ++r) {
      B[r][r] = 1;
      B[r][6 + r] = -1;
      for (int k = 0; k < 3; ++k) {
        B[r][3 + k] = -si[r][k];
        B[r][9 + k] = sj[r][k];
      }
    }
    double C[3][3];
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) C[r][k] = (r == k ? g.ct : 0.0) + (g.cn - g.ct) * g.nrm[r] * g.nrm[k];
    for (int a = 0; a < 12; ++a)
      for (int b2 = 0; b2 < 12; ++b2) {
        double v = 0;
        for (int r = 0; r < 3; ++r)
          for (int k = 0; k < 3; ++k) v += B[r][a] * C[r][k] * B[k][b2];
        A[6 * col[a / 6] + a % 6][6 * col[b2 / 6] + b2 % 6] += dt * v;
      }
  }
  const std::vector<double> x = dense_solve(A, y);
  double worst = 0, scale = 0, pair_worst = 0, loose_worst = 0;
  for (std::size_t q = 0; q < nb; ++q) {
    const Geo& g = geo[q];
    const std::size_t i = std::size_t(s.wet.bridges[q].i), j = std::size_t(s.wet.bridges[q].j);
    const Vec3 ui{x[6 * i], x[6 * i + 1], x[6 * i + 2]}, wi{x[6 * i + 3], x[6 * i + 4], x[6 * i + 5]};
    const Vec3 uj{x[6 * j], x[6 * j + 1], x[6 * j + 2]}, wj{x[6 * j + 3], x[6 * j + 4], x[6 * j + 5]};
    const Vec3 r = ui + cross(wi, g.ai) - uj - cross(wj, g.aj);
    const double rn = dot(r, g.nrm);
    const Vec3 visc = g.nrm * (-g.cn * rn) + (r - g.nrm * rn) * -g.ct;
    const Vec3 got = s.wet.bridges[q].fi + g.nrm * s.wet.bridges[q].fcap;  // less the capillary force
    const Vec3 got_pair = pair.wet.bridges[q].fi + g.nrm * pair.wet.bridges[q].fcap;
    const Vec3 got_loose = loose.wet.bridges[q].fi + g.nrm * loose.wet.bridges[q].fcap;
    worst = std::max(worst, norm(got - visc));
    loose_worst = std::max(loose_worst, norm(got_loose - visc));
    pair_worst = std::max(pair_worst, norm(got_pair - visc));
    scale = std::max(scale, norm(visc));
  }
  double L = 0;
  for (const Geo& g : geo) L = std::max(L, g.cn * dt / (0.5 * s.p.m[0]));
  std::printf("measured: 13 bridges, largest c_n dt / m* %.2f, largest viscous force %.3e N; network solve off the dense solve by %.2e of it "
              "(%lld iterations) at tolerance 1e-6, by %.2e (%lld iterations) at 1e-4, the pair loads' form by %.2e\n",
              L, scale, worst / scale, s.wet.network_iterations, loose_worst / scale, loose.wet.network_iterations, pair_worst / scale);
  EXPECT_GT(L, 1.0);
  // The force's error follows the residual's tolerance (the preconditioned residual bounds the error in
  // the energy norm up to the preconditioned matrix's condition number, ~ 1 + c_n dt / m* here): within
  // 10 x the tolerance of the largest force at each.
  EXPECT_LT(worst, 1e-5 * scale);
  EXPECT_LT(loose_worst, 1e-3 * scale);
  EXPECT_LT(loose.wet.network_iterations, s.wet.network_iterations);
  EXPECT_GT(pair_worst, 0.05 * scale);
}

TEST(Multirate, ABulkStepBeyondTheBulksStableStepIsRefusedByName) {
  // 64 x 2.70734e-6 s = 1.7e-4 s > 0.4 x the API's Rayleigh time 2.68e-4 s.
  SceneConfig c = wet_scene(0);
  add(c, "api", {0, 0, 0});
  c.simulation.timestep = 2.70734e-6;
  c.simulation.bulk_steps = 64;
  c.simulation.timestep_policy = "refuse";
  SetupReport rep;
  try {
    build_system(c, rep);
    FAIL() << "accepted";
  } catch (const granulate::cfg::ConfigError& e) {
    const std::string m = e.what();
    std::printf("measured: refused: %s\n", m.substr(m.find("simulation.bulk_steps")).c_str());
    EXPECT_NE(m.find("simulation.bulk_steps"), std::string::npos);
    EXPECT_NE(m.find("64"), std::string::npos);
  }
  c.simulation.bulk_steps = 16;  // 4.3e-5 s = 0.16 x: accepted
  EXPECT_NO_THROW(build_system(c, rep));
}

TEST(WetDem, TheIncidenceKeptInStepEqualsARebuild) {
  // The transfer keeps the bridge incidence in step with ruptures (incidence_drop) and the next force
  // pass takes the bridges formed since (incidence_append), instead of rebuilding it from the bridges
  // twice a step. Over random ruptures and formations, pair and wall bridges, both must give exactly the
  // arrays (offsets, entries, partners) and the per-particle bridge counts of a rebuild, with the rows
  // split over two threads (the updates run in parallel above kMinParallel particles), with one, and
  // asking for two inside a parallel region that gives one (nesting off).
  constexpr std::size_t n = 2000;
  const int threads_before = omp_get_max_threads(), levels_before = omp_get_max_active_levels();
  omp_set_max_active_levels(1);
  for (const int mode : {2, 1, 3}) {
    const int threads = mode == 1 ? 1 : 2;
    omp_set_num_threads(threads);
    auto body = [&] {
    WetModel w;
    for (std::size_t k = 0; k < n; ++k) w.L.add(1e-6, 0, 0);
    std::mt19937_64 rng(7);
    auto random_bridge = [&] {
      Bridge b;
      b.i = int(rng() % n);
      b.j = rng() % 5 == 0 ? -1 - int(rng() % 3) : int(rng() % n);
      if (b.j == b.i) b.j = (b.i + 1) % int(n);
      if (b.j >= 0 && b.j < b.i) std::swap(b.i, b.j);
      return b;
    };
    for (int q = 0; q < 3000; ++q) w.bridges.push_back(random_bridge());
    w.build_incidence(n);
    auto expect_as_rebuilt = [&](const char* after, int round) {
      WetModel fresh = w;
      fresh.build_incidence(n);
      EXPECT_EQ(w.inc_offset, fresh.inc_offset) << after << ", round " << round;
      EXPECT_EQ(w.incidence, fresh.incidence) << after << ", round " << round;
      EXPECT_EQ(w.inc_partner, fresh.inc_partner) << after << ", round " << round;
      EXPECT_EQ(w.L.bridges, fresh.L.bridges) << after << ", round " << round;
    };
    long long dropped = 0, appended = 0;
    for (int round = 0; round < 60; ++round) {
      // Ruptures: the compaction keeps the order; to[q] is each bridge's new index (-1: gone).
      std::vector<int> to(w.bridges.size());
      std::size_t k = 0;
      for (std::size_t q = 0; q < w.bridges.size(); ++q) {
        if (rng() % 10 == 0) {
          to[q] = -1;
          ++dropped;
          continue;
        }
        to[q] = int(k);
        w.bridges[k++] = w.bridges[q];
      }
      w.bridges.resize(k);
      w.incidence_drop(to);
      expect_as_rebuilt("ruptures", round);
      // Formations: appended, taken at the next force pass.
      const int add = int(rng() % 400);
      for (int a = 0; a < add; ++a) w.bridges.push_back(random_bridge());
      appended += add;
      w.incidence_append();
      expect_as_rebuilt("formations", round);
    }
    std::printf("measured: %d thread(s)%s: %lld bridges dropped and %lld appended over 60 rounds, %zu now\n", threads,
                mode == 3 ? " asked for, 1 given" : "", dropped, appended, w.bridges.size());
    EXPECT_GT(dropped, 5000);
    EXPECT_GT(appended, 5000);
    };
    if (mode == 3) {
#pragma omp parallel num_threads(2)
      {
#pragma omp single
        body();
      }
    } else {
      body();
    }
  }
  omp_set_max_active_levels(levels_before);
  omp_set_num_threads(threads_before);
}

TEST(WetDem, ATeamSmallerThanAskedForGivesTheSameBits) {
  // The runtime may give a parallel region fewer threads than omp_get_max_threads() says (OMP_DYNAMIC,
  // OMP_THREAD_LIMIT below OMP_NUM_THREADS, or a caller's own parallel region): the list build, the
  // transfer's contact pass and the incidence updates split their work by the team they get. Here the
  // steps run inside a parallel region of 2 with nesting off, so each inner region asks for 2 and gets
  // 1 (before, the list build left half its blocks unfilled: OMP_NUM_THREADS=4 OMP_THREAD_LIMIT=2 crashed
  // `granulate run` with a segmentation fault). The run must equal the plain 1-thread run bit for bit.
  const SceneConfig c = mini_wet_granulator();
  const int saved = omp_get_max_threads(), saved_levels = omp_get_max_active_levels();
  omp_set_num_threads(1);
  System a = make(c);
  a.advance_to(0.015);
  omp_set_num_threads(2);
  omp_set_max_active_levels(1);
  System b = make(c);
  int asked = 0, got = 0;
#pragma omp parallel num_threads(2)
  {
#pragma omp single
    {
      asked = omp_get_max_threads();
#pragma omp parallel num_threads(asked)
      {
#pragma omp single
        got = omp_get_num_threads();
      }
      b.advance_to(0.015);
    }
  }
  omp_set_max_active_levels(saved_levels);
  omp_set_num_threads(saved);
  std::printf("measured: inner regions asked for %d threads and got %d; %zu elements, %lld absorbed, %lld bridges formed\n", asked, got,
              a.p.size(), a.wet.absorbed, a.wet.bridges_formed);
  ASSERT_EQ(asked, 2);
  ASSERT_EQ(got, 1);
  EXPECT_GT(a.wet.absorbed, 0);
  EXPECT_GT(a.wet.bridges_formed, 0);
  expect_identical(a, b);
}

namespace {
/// A 12 x 12 x 6 lattice of 2 mm APIs, 1 % overlap, each with a water film of 1 % of its volume, random
/// velocities up to 0.5 m/s, no gravity: hundreds of bridges rupturing and forming at most steps.
SceneConfig film_lattice() {
  SceneConfig c = wet_scene(0);
  const double r = 2e-3, film = 1000 * 0.01 * 4.0 / 3.0 * M_PI * r * r * r;
  std::uint64_t seed = 12345;
  auto uniform = [&] {  // deterministic, in [-1, 1)
    seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
    return double(seed >> 11) / double(1ULL << 52) - 1.0;
  };
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j)
      for (int k = 0; k < 6; ++k)
        add(c, "api", Vec3{double(i), double(j), double(k)} * (1.98 * r), Vec3{uniform(), uniform(), uniform()} * 0.5, film);
  return c;
}
}  // namespace

TEST(WetDem, AFilmBedWithHundredsOfBridgesGivesTheSameBitsOnOneTwoAndThreeThreads) {
  // With 512 bridges or more the rupture compaction runs in parallel blocks (survivors copied into a spare
  // array, the liquid given back serially in bridge order afterwards) and the transfer scans the contact
  // pass' touching pairs instead of every listed pair: 1, 2 and 3 threads must still give the same bits,
  // with bridges rupturing and forming at most steps (film_lattice, 20 ms).
  const SceneConfig c = film_lattice();
  auto run = [&](int threads, long long& most) {
    omp_set_num_threads(threads);
    System s = make(c);
    most = 0;
    for (int k = 1; k <= 10; ++k) {
      s.advance_to(0.002 * k);
      most = std::max(most, (long long)s.wet.bridges.size());
    }
    return s;
  };
  const int saved = omp_get_max_threads();
  long long most1 = 0, most2 = 0, most3 = 0;
  const System a = run(1, most1);
  const System b = run(2, most2);
  const System d = run(3, most3);
  omp_set_num_threads(saved);
  std::printf("measured: film lattice at 20 ms: %lld bridges at most, %lld formed, %lld ruptured, %zu now, %zu steps\n", most1,
              a.wet.bridges_formed, a.wet.bridges_ruptured, a.wet.live_bridges(), std::size_t(a.step_count));
  EXPECT_GE(most1, 512);  // the parallel paths were taken
  EXPECT_GT(a.wet.bridges_ruptured, 100);
  EXPECT_EQ(most1, most2);
  EXPECT_EQ(most1, most3);
  EXPECT_EQ(a.wet.bridges_ruptured, b.wet.bridges_ruptured);
  EXPECT_EQ(a.wet.bridges_ruptured, d.wet.bridges_ruptured);
  for (const System* o : {&b, &d}) {
    expect_identical(a, *o);
    EXPECT_TRUE(same_bits(a.p.w, o->p.w));
    EXPECT_TRUE(same_bits(a.wet.L.bridged, o->wet.L.bridged));
  }
}

TEST(WetDem, SortingTheBridgesKeepsThreadAndResumeIdentityAndThePhysics) {
  // neighbor.bridge_sort_interval: the bridges are put in their members' order every 5 steps (the default
  // is 100; the particles are never reordered here, so only these sorts act). Bit-identity across thread
  // counts and through a checkpoint holds, and the physics are those of the run that keeps the bridges in
  // the order they formed: the same ruptures and formations, and every particle where that run has it up
  // to the round-off of the changed summation order (a particle's bridges are summed in bridge order).
  SceneConfig c = film_lattice();
  c.neighbor.sort_interval = 0;
  c.neighbor.bridge_sort_interval = 5;
  System a, b, r;
  run_threads_and_resume(c, "wet-bridges-sorted.ck", a, b, r);
  std::printf("measured: film lattice, bridge_sort_interval 5, at 0.02 s: %lld sorts, %zu bridges, %lld formed, %lld ruptured, %lld steps\n",
              a.wet.bridge_sorts, a.wet.bridges.size(), a.wet.bridges_formed, a.wet.bridges_ruptured, a.step_count);
  EXPECT_GT(a.wet.bridge_sorts, 50);
  EXPECT_GT(a.wet.bridges_ruptured, 100);
  EXPECT_GE(a.wet.bridges.size(), 512u);  // (the parallel passes)
  expect_identical(a, b);
  expect_identical(a, r);
  EXPECT_TRUE(same_bits(a.p.w, b.p.w));
  EXPECT_TRUE(same_bits(a.p.w, r.p.w));
  EXPECT_TRUE(same_bits(a.wet.L.bridged, r.wet.L.bridged));

  // Against the run that never sorts, over the same 0.02 s (slots never move: particle k is particle k).
  SceneConfig c0 = c;
  c0.neighbor.bridge_sort_interval = 0;
  System s = make(c), u = make(c0);
  s.advance_to(0.02);
  u.advance_to(0.02);
  ASSERT_GT(s.wet.bridge_sorts, 50);
  ASSERT_EQ(u.wet.bridge_sorts, 0);
  ASSERT_EQ(s.p.size(), u.p.size());
  double dx = 0, dv = 0, vmax = 0;
  for (std::size_t k = 0; k < s.p.size(); ++k) {
    ASSERT_EQ(s.p.id[k], u.p.id[k]);
    dx = std::max(dx, norm(s.p.x[k] - u.p.x[k]));
    dv = std::max(dv, norm(s.p.v[k] - u.p.v[k]));
    vmax = std::max(vmax, norm(u.p.v[k]));
  }
  std::printf("measured: sorted against unsorted at 0.02 s: largest position difference %.3e m, velocity %.3e m/s (largest speed %.3f m/s); bridges %zu and %zu, ruptured %lld and %lld\n",
              dx, dv, vmax, s.wet.live_bridges(), u.wet.live_bridges(), s.wet.bridges_ruptured, u.wet.bridges_ruptured);
  // The same discrete history, and continuous state equal to round-off grown over the run: positions
  // within 1e-9 of a radius (2e-12 m), velocities within 1e-9 of the largest speed.
  EXPECT_LT(dx, 2e-12);
  EXPECT_LT(dv, 1e-9 * vmax);
  EXPECT_EQ(s.wet.live_bridges(), u.wet.live_bridges());  // (the arrays hold different dead slots)
  EXPECT_EQ(s.wet.bridges_formed, u.wet.bridges_formed);
  EXPECT_EQ(s.wet.bridges_ruptured, u.wet.bridges_ruptured);
}

TEST(WetDem, RupturedBridgesLeftAsDeadSlotsGiveTheBitsOfTheCompactedArray) {
  // A ruptured bridge's slot stays in place (its liquid returned, no force, no incidence partner) until
  // the next compaction, which runs once the dead slots reach 1/16 of the array or at the sorts: every sum
  // then meets the same terms in the same order plus exact zeros, so the run gives the bits of the one
  // that compacts at every rupture (dead_slots false, the form before). Film lattice, 20 ms, 2 threads,
  // the default sorts every 100 steps.
  const SceneConfig c = film_lattice();
  const int saved = omp_get_max_threads();
  omp_set_num_threads(2);
  System a = make(c), b = make(c);
  b.wet.dead_slots = false;
  std::size_t most_dead = 0;
  for (int k = 1; k <= 40; ++k) {
    a.advance_to(0.0005 * k);
    b.advance_to(0.0005 * k);
    most_dead = std::max(most_dead, a.wet.bridges.size() - a.wet.live_bridges());
    ASSERT_EQ(b.wet.bridges.size(), b.wet.live_bridges());
    ASSERT_EQ(a.wet.live_bridges(), b.wet.bridges.size()) << "at " << 0.0005 * k << " s";
    ASSERT_EQ(a.wet.L.bridges, b.wet.L.bridges) << "at " << 0.0005 * k << " s";  // (each particle's count)
  }
  omp_set_num_threads(saved);
  std::printf("measured: film lattice at 20 ms: %zu live bridges, %zu slots, at most %zu dead slots; %lld ruptured\n", a.wet.live_bridges(),
              a.wet.bridges.size(), most_dead, a.wet.bridges_ruptured);
  EXPECT_GT(most_dead, 5u);  // (the dead slots were there)
  EXPECT_GT(a.wet.bridges_ruptured, 100);
  EXPECT_EQ(a.wet.bridges_ruptured, b.wet.bridges_ruptured);
  EXPECT_EQ(a.wet.bridges_formed, b.wet.bridges_formed);
  ASSERT_EQ(a.p.size(), b.p.size());
  EXPECT_TRUE(same_bits(a.p.x, b.p.x));
  EXPECT_TRUE(same_bits(a.p.v, b.p.v));
  EXPECT_TRUE(same_bits(a.wet.L.ew, b.wet.L.ew));
  EXPECT_TRUE(same_bits(a.wet.L.eb, b.wet.L.eb));
  EXPECT_TRUE(same_bits(a.p.w, b.p.w));
  EXPECT_TRUE(same_bits(a.wet.L.bridged, b.wet.L.bridged));
  EXPECT_EQ(a.wet.L.bridges, b.wet.L.bridges);
  const WetDiagnostics da = a.wet_diagnostics(0.01, 0.01, a.wet_balance(), CollisionTally{}),
                       db = b.wet_diagnostics(0.01, 0.01, b.wet_balance(), CollisionTally{});
  EXPECT_EQ(da.bridges_per_api, db.bridges_per_api);
  EXPECT_EQ(da.capillary_number, db.capillary_number);
  EXPECT_EQ(da.bridge_force_per_api, db.bridge_force_per_api);
}
