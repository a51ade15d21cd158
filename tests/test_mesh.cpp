// Triangle-mesh walls: STL round trip, face / edge / vertex contact equal to the analytic plane, line and
// point, no double counting on shared edges and vertices, and a rotating mesh that carries a particle.
#include <gtest/gtest.h>

#include "tmpdir.hpp"

#include <filesystem>
#include <fstream>
#include <random>

#include "granulate/dem/granulator.hpp"
#include "granulate/dem/mesh.hpp"
#include "helpers.hpp"

using namespace granulate;
using namespace granulate::dem;
using namespace granulate::dem::test;

namespace {

/// Flat square [-L, L]^2 at z = 0 split into a fan of 8 triangles around the centre plus edge midpoints,
/// so that it has interior edges and an interior vertex of valence 8 at the origin.
TriMesh flat_fan(double L) {
  TriMesh m;
  m.vertices.push_back({0, 0, 0});
  const Vec3 ring[8] = {{L, 0, 0}, {L, L, 0}, {0, L, 0}, {-L, L, 0}, {-L, 0, 0}, {-L, -L, 0}, {0, -L, 0}, {L, -L, 0}};
  for (const auto& v : ring) m.vertices.push_back(v);
  for (int k = 0; k < 8; ++k) m.triangles.push_back({0, 1 + k, 1 + (k + 1) % 8});
  return m;
}

/// Roof: two faces meeting at a ridge along the x axis (z = h at y = 0, falling to z = 0 at |y| = W).
TriMesh roof(double L, double W, double h) {
  TriMesh m;
  m.vertices = {{-L, 0, h}, {L, 0, h}, {L, W, 0}, {-L, W, 0}, {L, -W, 0}, {-L, -W, 0}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}, {1, 0, 5}, {1, 5, 4}};
  return m;
}

/// Square pyramid with apex at (0, 0, h).
TriMesh pyramid(double L, double h) {
  TriMesh m;
  m.vertices = {{0, 0, h}, {L, L, 0}, {-L, L, 0}, {-L, -L, 0}, {L, -L, 0}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}, {0, 3, 4}, {0, 4, 1}};
  return m;
}

/// Static force on a resting sphere (no gravity, no velocity) from a single mesh wall.
Vec3 mesh_force(const TriMesh& mesh, const Vec3& x, double r) {
  SceneConfig c = basic_scene(0.9, 0.3);
  add_particle(c, x, {0, 0, 0}, {}, r);
  SetupReport rep;
  System s = build_system(c, rep);
  MeshWall w;
  w.name = "m";
  w.mesh = mesh;
  w.material = s.material_index("steel");
  s.meshes.push_back(w);
  s.meshes.back().prepare(r);
  s.dt = 1e-7;
  s.initialize();
  return s.p.f[0];
}

double hertz_wall_force(double delta, double r) {
  const auto pp = make_pair_params(1e8, 0.3, 7.9e10, 0.3, 0.9, 0.3, 0);
  return 4.0 / 3.0 * pp.E_star * std::sqrt(r) * std::pow(delta, 1.5);
}

}  // namespace

TEST(Mesh, StlRoundTripAsciiAndBinary) {
  const TriMesh m = make_impeller_mesh(ImpellerConfig{});
  const std::string dir = granulate::test::temp_dir();
  write_stl_binary(dir + "/imp.stl", m);
  TriMesh b = read_stl(dir + "/imp.stl");
  b.build_topology();
  EXPECT_EQ(b.triangles.size(), m.triangles.size());
  EXPECT_EQ(b.vertices.size(), m.vertices.size());
  std::ofstream a(dir + "/tri.stl");
  a << "solid t\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 1 0\n endloop\nendfacet\nendsolid t\n";
  a.close();
  const TriMesh t = read_stl(dir + "/tri.stl");
  ASSERT_EQ(t.triangles.size(), 1u);
  EXPECT_EQ(t.vertices[1].x, 1.0);
  std::ofstream bad(dir + "/bad.stl");
  bad << "not an stl";
  bad.close();
  EXPECT_THROW(read_stl(dir + "/bad.stl"), std::runtime_error);
}

TEST(Mesh, ImpellerMeshIsClosed) {
  // Every edge of the generated blades is shared by exactly two triangles (watertight prisms); the hub is
  // open at the floor only.
  const TriMesh m = make_impeller_mesh(ImpellerConfig{});
  int boundary = 0;
  for (int c : m.edge_tri_count) {
    EXPECT_LE(c, 2);
    boundary += (c == 1);
  }
  EXPECT_EQ(boundary, ImpellerConfig{}.hub_segments);  // the hub's bottom rim
}

TEST(Mesh, FaceEdgeAndVertexOfAFlatMeshFeelThePlaneForce) {
  const double r = 1e-3, delta = 2e-6;
  const TriMesh m = flat_fan(0.01);
  const double F = hertz_wall_force(delta, r);
  // Over a face interior, over an interior edge (the x axis), over the valence-8 vertex at the origin.
  for (const Vec3 xy : {Vec3{0.003, 0.001, 0}, Vec3{0.004, 0, 0}, Vec3{0, 0, 0}}) {
    const Vec3 f = mesh_force(m, xy + Vec3{0, 0, r - delta}, r);
    EXPECT_NEAR(f.z, F, 1e-9 * F) << xy.x << "," << xy.y;
    EXPECT_NEAR(f.x, 0, 1e-9 * F);
    EXPECT_NEAR(f.y, 0, 1e-9 * F);
  }
}

TEST(Mesh, LargeSphereOnSmallTrianglesFeelsOnlyThePlane) {
  // Triangles much smaller than the sphere: neighbouring triangles' edges lie within the radius but must
  // not add contacts.
  const double r = 1e-3, delta = 1e-5;
  const TriMesh m = flat_fan(2e-4);
  const Vec3 f = mesh_force(m, {3e-5, 1e-5, r - delta}, r);
  EXPECT_NEAR(f.z, hertz_wall_force(delta, r), 1e-9 * f.z);
}

TEST(Mesh, ConvexEdgeActsAsALine) {
  // Sphere above the ridge line of a roof: one contact with the line, force along the line's normal.
  const double r = 1e-3, h = 2e-3, delta = 3e-6;
  const TriMesh m = roof(0.01, 0.01, h);
  const Vec3 dir = normalized(Vec3{0, 0.1, 1});  // 5.7 deg off vertical: inside the ridge normal cone (faces tilt 11.3 deg)
  const Vec3 x = Vec3{0.001, 0, h} + dir * (r - delta);
  const Vec3 f = mesh_force(m, x, r);
  const double F = hertz_wall_force(delta, r);
  EXPECT_NEAR(norm(f), F, 1e-9 * F);
  EXPECT_NEAR(dot(normalized(f), dir), 1.0, 1e-12);
}

TEST(Mesh, ConvexVertexActsAsAPoint) {
  const double r = 1e-3, h = 1e-3, delta = 3e-6;
  const TriMesh m = pyramid(0.002, h);
  const Vec3 dir = normalized(Vec3{0.1, -0.15, 1});
  const Vec3 f = mesh_force(m, Vec3{0, 0, h} + dir * (r - delta), r);
  const double F = hertz_wall_force(delta, r);
  EXPECT_NEAR(norm(f), F, 1e-9 * F);
  EXPECT_NEAR(dot(normalized(f), dir), 1.0, 1e-12);
}

TEST(Mesh, MeshFloorGivesTheSameTrajectoryAsAnalyticPlane) {
  // A bouncing, rolling sphere on a mesh floor and on the analytic plane: identical to round-off, with
  // the sphere crossing shared edges of the mesh.
  auto run = [](bool mesh) {
    SceneConfig c = basic_scene(0.575, 0.3, 0.01);
    c.simulation.gravity = {0, 0, -9.81};
    add_particle(c, {-0.004, -0.001, 0.003}, {0.2, 0.05, -0.1}, {1, 2, 3});
    if (!mesh) add_floor(c);
    SetupReport rep;
    System s = build_system(c, rep);
    if (mesh) {
      MeshWall w;
      w.name = "floor";
      w.mesh = flat_fan(0.01);
      w.material = s.material_index("steel");
      s.meshes.push_back(w);
      s.meshes.back().prepare(1e-3);
    }
    s.dt = 0.05 * s.min_rayleigh_time();
    s.initialize();
    s.advance_to(0.05);
    return s.p;
  };
  const Particles a = run(false), b = run(true);
  EXPECT_NEAR(a.x[0].x, b.x[0].x, 1e-12);
  EXPECT_NEAR(a.x[0].y, b.x[0].y, 1e-12);
  EXPECT_NEAR(a.x[0].z, b.x[0].z, 1e-12);
  EXPECT_NEAR(a.w[0].z, b.w[0].z, 1e-9);
  EXPECT_GT(a.x[0].x, 0.002);  // it crossed the fan's centre, over shared edges and the valence-8 vertex
}

TEST(Mesh, RotatingPlateCarriesRestingParticleAtSurfaceVelocity) {
  // A horizontal square plate rotating at 60 rpm about z; a sphere resting 4 mm off the axis is dragged by
  // friction until it moves with the plate: |v| = omega * rho within 1 %. Rolling resistance is needed:
  // without it a ball rolls on a turntable in circles at 2/7 of the turntable's rate instead of co-rotating.
  SceneConfig c = basic_scene(0.3, 0.8, 0.1);
  c.materials[0].shear_modulus = 1e6;  // soft (as the API of table 2.4): a 10x longer stable step
  c.simulation.gravity = {0, 0, -9.81};
  const double r = 1e-3;
  add_particle(c, {0.004, 0, r - 1e-5}, {0, 0, 0});
  SetupReport rep;
  System s = build_system(c, rep);
  MeshWall w;
  w.name = "plate";
  w.mesh = flat_fan(0.01);
  w.material = s.material_index("steel");
  w.rotating = true;
  w.omega = 2 * M_PI;  // 60 rpm
  w.start_time = 0.002;
  s.meshes.push_back(w);
  s.meshes.back().prepare(r);
  s.dt = 0.05 * s.min_rayleigh_time();
  s.initialize();
  // The drive's work on the particle (integral of impeller_power) must at least supply the kinetic energy
  // the particle gains; the rest is dissipated by friction while it slips.
  double work = 0;
  while (s.time < 0.3) {
    s.step();
    work += s.diagnostics().impeller_power * s.dt;
  }
  const Diagnostics d = s.diagnostics();
  EXPECT_GE(work, d.kinetic_energy + d.rotational_energy);
  EXPECT_GT(d.kinetic_energy, 0);
  const Vec3 x = s.p.x[0], v = s.p.v[0];
  const double rho = std::hypot(x.x, x.y);
  const Vec3 vwall = cross(Vec3{0, 0, 2 * M_PI}, Vec3{x.x, x.y, 0});
  EXPECT_NEAR(norm(v - vwall), 0.0, 0.01 * 2 * M_PI * rho);
  EXPECT_NEAR(rho, 0.004, 2e-4);  // friction holds it (centripetal a = 0.16 m/s^2 << mu g)
}

TEST(Mesh, ASpeedChangeKeepsTheAngleContinuousAndTurnsAtTheNewRate) {
  // A coupled run's process schedule changes the impeller speed mid-run (MeshWall::set_speed): the angle is
  // continuous at the change and grows at the new rate from there; a change before the start only sets the
  // speed. Angles are exact products of rates and times, compared to 1e-12 rad.
  MeshWall w;
  w.mesh = flat_fan(0.01);
  w.rotating = true;
  w.omega = 2 * M_PI;  // 60 rpm
  w.start_time = 0.1;
  w.prepare(1e-3);
  w.set_speed(4 * M_PI, 0.05);  // before the start: the speed only
  w.set_time(0.3);
  EXPECT_NEAR(w.angle(), 4 * M_PI * 0.2, 1e-12);
  w.set_speed(M_PI, 0.3);  // 30 rpm from 0.3 s
  EXPECT_NEAR(w.angle(), 4 * M_PI * 0.2, 1e-12);
  w.set_time(0.5);
  EXPECT_NEAR(w.angle(), 4 * M_PI * 0.2 + M_PI * 0.2, 1e-12);
  EXPECT_NEAR(w.angular_velocity().z, M_PI, 1e-15);
  w.set_speed(3 * M_PI, 0.5);
  w.set_time(0.6);
  EXPECT_NEAR(w.angle(), 4 * M_PI * 0.2 + M_PI * 0.2 + 3 * M_PI * 0.1, 1e-12);
}

namespace {

/// Fan of n triangles around the origin in the plane z = 0: its centre vertex is shared by all n.
TriMesh flat_fan_n(double L, int n) {
  TriMesh m;
  m.vertices.push_back({0, 0, 0});
  for (int k = 0; k < n; ++k) m.vertices.push_back({L * std::cos(2 * M_PI * k / n), L * std::sin(2 * M_PI * k / n), 0});
  for (int k = 0; k < n; ++k) m.triangles.push_back({0, 1 + k, 1 + (k + 1) % n});
  return m;
}

/// Compares every field of two wall contact lists exactly (the cached query must not change a bit).
void expect_same_contacts(const WallContactList& a, const WallContactList& b, const std::string& where) {
  ASSERT_EQ(a.n, b.n) << where;
  EXPECT_EQ(a.overflow, b.overflow) << where;
  for (int c = 0; c < a.n; ++c) {
    const WallContact &x = a.items[c], &y = b.items[c];
    EXPECT_EQ(x.wall, y.wall) << where;
    EXPECT_EQ(x.feature, y.feature) << where;
    EXPECT_EQ(x.delta, y.delta) << where;
    for (const auto& [u, v] : {std::pair{x.point, y.point}, std::pair{x.normal, y.normal}, std::pair{x.wall_velocity, y.wall_velocity}}) {
      EXPECT_EQ(u.x, v.x) << where;
      EXPECT_EQ(u.y, v.y) << where;
      EXPECT_EQ(u.z, v.z) << where;
    }
  }
}

/// Random walks of spheres near a mesh: contacts_cached must give exactly what the cell scan gives, at
/// every step, through moves within and beyond the skin, radius growth, a new particle in a slot, and a
/// re-prepared grid. Returns the number of candidate refreshes per query (the cache must be reused); counts
/// the queries that took the overflow path (more than MeshCandidates::kMax triangles near) in `overflows`.
double walk_and_compare(MeshWall& w, double r0, double box, double step_len, int steps, long& overflows) {
  overflows = 0;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  constexpr int kParticles = 64;
  std::vector<Vec3> x(kParticles);
  std::vector<double> r(kParticles, r0);
  std::vector<std::int64_t> id(kParticles);
  std::vector<MeshCandidates> cand(kParticles);
  for (int k = 0; k < kParticles; ++k) {
    x[k] = {box * u(rng), box * u(rng), w.mesh.bbox_min().z + (w.mesh.bbox_max().z - w.mesh.bbox_min().z + 2 * r0) * 0.5 * (1 + u(rng)) - r0};
    id[k] = k;
  }
  long refreshes = 0, queries = 0, touching = 0;
  for (int s = 0; s < steps; ++s) {
    w.set_time(1e-4 * s);
    if (s == steps / 2) w.prepare(r0 * 1.5);  // a re-grid (particles grown): every entry is stale
    for (int k = 0; k < kParticles; ++k) {
      x[k] += Vec3{u(rng), u(rng), u(rng)} * step_len;
      if (s % 97 == 13 && k % 5 == 0) x[k] += Vec3{u(rng), u(rng), u(rng)} * (10 * step_len);  // a jump
      if (s % 50 == 7 && k % 7 == 0) r[k] = std::min(r[k] * 1.02, r0 * 1.5);  // growth
      if (s % 211 == 5 && k % 9 == 0) id[k] += 1000;  // another particle in this slot
      WallContactList a, b;
      w.contacts(0, x[k], r[k], a);
      const Vec3 before = cand[k].ref;
      const std::int64_t id_before = cand[k].id;
      w.contacts_cached(0, x[k], r[k], id[k], cand[k], b);
      if (!(cand[k].ref == before) || cand[k].id != id_before) ++refreshes;
      ++queries;
      touching += a.n > 0;
      overflows += cand[k].n == MeshCandidates::kOverflow;
      expect_same_contacts(a, b, "step " + std::to_string(s) + ", particle " + std::to_string(k));
      if (::testing::Test::HasFailure()) return 0;
    }
  }
  EXPECT_GT(touching, queries / 20) << "the walk must touch the mesh often enough to test anything";
  return double(refreshes) / double(queries);
}

}  // namespace

TEST(Mesh, CachedCandidatesGiveTheCellScansContactsOnAFan) {
  // A fan of 16 triangles (its centre vertex shared by more than MeshCandidates::kMax): face, edge and
  // vertex contacts, and the overflow path at the centre.
  const double r = 1e-3;
  MeshWall w;
  w.name = "fan";
  w.mesh = flat_fan_n(0.01, 16);
  w.candidate_skin = 2.5e-4;
  w.prepare(r);
  long overflows = 0;
  const double per_query = walk_and_compare(w, r, 0.006, 6e-5, 600, overflows);
  std::printf("fan: %.3f candidate refreshes per query, %ld queries by the overflow path\n", per_query, overflows);
  EXPECT_GT(overflows, 0);
  EXPECT_LT(per_query, 0.25);
}

TEST(Mesh, CachedCandidatesGiveTheCellScansContactsOnATurningImpeller) {
  // The generated impeller turning at 443 rpm: the body-frame motion (rotation) refreshes entries too.
  const double r = 2e-3;
  ImpellerConfig im;
  MeshWall w;
  w.name = "impeller";
  w.mesh = make_impeller_mesh(im);
  w.rotating = true;
  w.omega = 443 * 2 * M_PI / 60;
  w.start_time = 0;
  w.candidate_skin = 5e-4;
  w.prepare(r);
  long overflows = 0;
  const double per_query = walk_and_compare(w, r, 0.05, 5e-5, 400, overflows);
  std::printf("impeller: %.3f candidate refreshes per query\n", per_query);
  EXPECT_LT(per_query, 0.5);
}

TEST(Walls, TheCylindersSquaredDistanceRejectionKeepsEveryContact) {
  // CylinderWall::contacts rejects spheres clear of the wall on the squared axis distance, before the
  // square root. Against the exact test written out here (gap = R - rho inside, rho - R outside; a
  // contact where gap < r), over spheres placed at gaps within a few ulps of touching as well as far off,
  // every contact is found and none is added, with the same overlap.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> uni(0, 1);
  long long found = 0, grazing = 0;
  for (const bool inside : {true, false}) {
    CylinderWall cyl;
    cyl.axis_point = {0.01, -0.02, 0};
    cyl.axis = {0, 0, 1};
    cyl.radius = 0.062;
    cyl.inside = inside;
    for (int t = 0; t < 20000; ++t) {
      const double r = 0.001 + 0.002 * uni(rng), phi = 2 * M_PI * uni(rng);
      // A quarter at gaps within 1e-12 relative of touching, the rest anywhere within 3 r of the wall.
      const bool graze = t % 4 == 0;
      const double gap = graze ? r * (1 + 1e-12 * (2 * uni(rng) - 1)) : r * (6 * uni(rng) - 3);
      const double rho = inside ? cyl.radius - gap : cyl.radius + gap;
      const Vec3 x = cyl.axis_point + Vec3{rho * std::cos(phi), rho * std::sin(phi), 0.03 * uni(rng)};
      WallContactList wl;
      cyl.contacts(0, x, r, wl);
      const Vec3 rel = x - cyl.axis_point;
      const double rho_x = std::sqrt(rel.x * rel.x + rel.y * rel.y);
      const double g = inside ? cyl.radius - rho_x : rho_x - cyl.radius;
      const bool exact = rho_x > 0 && g < r;
      ASSERT_EQ(wl.n, exact ? 1 : 0) << "inside " << inside << ", sphere " << t << ", gap - r = " << g - r;
      if (exact) {
        EXPECT_EQ(wl.items[0].delta, r - g);
        ++found;
        grazing += graze;
      }
    }
  }
  std::printf("measured: %lld contacts found, %lld of them grazing (gap within 1e-12 r of r)\n", found, grazing);
  EXPECT_GT(grazing, 1000);
}
