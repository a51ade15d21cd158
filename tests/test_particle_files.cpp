// Particles from files (CSV, a snapshot of an earlier run, a LIGGGHTS dump) and the verification output
// (per-contact forces and overlaps, a snapshot interval apart from the time-series interval).
#include <gtest/gtest.h>

#include <H5Cpp.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "cli_helpers.hpp"
#include "granulate/dem/config.hpp"
#include "granulate/dem/particle_file.hpp"
#include "granulate/errors.hpp"

namespace fs = std::filesystem;
using namespace granulate;
using namespace granulate::dem;
using namespace granulate::test;

namespace {

/// Reads a dataset of doubles (any shape, flattened).
std::vector<double> h5_doubles(const std::string& file, const std::string& ds) {
  H5::H5File f(file, H5F_ACC_RDONLY);
  H5::DataSet d = f.openDataSet(ds);
  const hssize_t n = d.getSpace().getSimpleExtentNpoints();
  std::vector<double> v(static_cast<std::size_t>(n));
  if (n) d.read(v.data(), H5::PredType::NATIVE_DOUBLE);
  return v;
}

std::vector<std::string> snapshot_names(const std::string& file) {
  H5::H5File f(file, H5F_ACC_RDONLY);
  H5::Group g = f.openGroup("/snapshots");
  std::vector<std::string> out;
  for (hsize_t i = 0; i < g.getNumObjs(); ++i) out.push_back(g.getObjnameByIdx(i));
  std::sort(out.begin(), out.end());
  return out;
}

double snapshot_time(const std::string& file, const std::string& snap) {
  H5::H5File f(file, H5F_ACC_RDONLY);
  double t = 0;
  f.openGroup("/snapshots/" + snap).openAttribute("time").read(H5::PredType::NATIVE_DOUBLE, &t);
  return t;
}

/// The message of the InputError `f` throws ("" if it throws nothing).
template <class F>
std::string input_error(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

const std::vector<std::string> kMaterials = {"api", "binder"};

}  // namespace

TEST(ParticleFiles, CsvIsReadStrictlyWithTheLineOfEveryProblem) {
  std::istringstream good(
      "# a settled bed\n\n  x, y, z, r, material, vx, vy, vz, wx, wy, wz\n"
      "0.01, 0.02, 0.03, 0.001, api, 1, 2, 3, 4, 5, 6\n"
      "  # comment inside\n"
      "-0.01, 0, 1e-3, 2e-3, binder, 0, 0, 0, 0, 0, 0\n");
  const auto ps = parse_particle_csv(good, "bed.csv", "", kMaterials);
  ASSERT_EQ(ps.size(), 2u);
  EXPECT_EQ(ps[0].material, "api");
  EXPECT_EQ(ps[0].position.y, 0.02);
  EXPECT_EQ(*ps[0].radius, 0.001);
  EXPECT_EQ(ps[0].velocity.z, 3.0);
  EXPECT_EQ(ps[0].angular_velocity.x, 4.0);
  EXPECT_EQ(ps[1].material, "binder");
  EXPECT_EQ(ps[1].position.z, 1e-3);

  // Velocities are optional; a default material stands in for a missing column.
  std::istringstream minimal("x,y,z,radius\n0,0,0.01,0.002\n");
  const auto pm = parse_particle_csv(minimal, "m.csv", "api", kMaterials);
  ASSERT_EQ(pm.size(), 1u);
  EXPECT_EQ(pm[0].material, "api");
  EXPECT_EQ(pm[0].velocity.x, 0.0);

  auto err = [](const std::string& text, const std::string& def = "") {
    return input_error([&] {
      std::istringstream in(text);
      parse_particle_csv(in, "bed.csv", def, kMaterials);
    });
  };
  EXPECT_NE(err("x,y,z,r,material\n0,0,0,0.001,api\n0,0,1.5xyz,0.001,api\n").find("bed.csv:3: column z: '1.5xyz' is not a finite number"),
            std::string::npos);
  EXPECT_NE(err("x,y,z,r,material\n0,0,0,-0.001,api\n").find("bed.csv:2: radius -0.001"), std::string::npos);
  EXPECT_NE(err("x,y,z,r,material\n0,0,0,0.001\n").find("bed.csv:2: 4 values, expected 5"), std::string::npos);
  EXPECT_NE(err("x,y,z,r,material\n0,0,0,0.001,sand\n").find("bed.csv:2: material 'sand' is not a particle material of this scene (api, binder)"),
            std::string::npos);
  EXPECT_NE(err("x,y,z,r,colour\n").find("bed.csv:1: unknown column 'colour'"), std::string::npos);
  EXPECT_NE(err("0,0,0,0.001,api\n").find("bed.csv:1: the first line must name the columns"), std::string::npos);
  EXPECT_NE(err("x,y,z,r\n0,0,0,0.001\n").find("no `material` column"), std::string::npos);
  EXPECT_NE(err("x,y,r,material\n").find("x, y, z and r (or radius) are required"), std::string::npos);
  EXPECT_NE(err("x,y,z,r,material\n0,0,nan,0.001,api\n").find("bed.csv:2: column z: 'nan'"), std::string::npos);
  EXPECT_NE(err("x,y,z,r,material\n").find("a header but no particles"), std::string::npos);
  EXPECT_NE(err("# only a comment\n").find("no header line"), std::string::npos);
}

namespace {
// Two timesteps of a LIGGGHTS `dump custom` with the usual columns plus some it does not need (fx, mass).
const std::string kDump =
    "ITEM: TIMESTEP\n1000\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n-0.1 0.1\n-0.1 0.1\n0 0.2\n"
    "ITEM: ATOMS id type radius x y z vx vy vz fx omegax omegay omegaz mass\n"
    "1 1 0.002 0.01 0.01 0.05 0 0 -1 0 0 0 0 1e-5\n"
    "2 2 0.001 0.02 0.01 0.05 0 0 -1 0 0 0 0 1e-5\n"
    "ITEM: TIMESTEP\n2000\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS ff ff ff\n-0.1 0.1\n-0.1 0.1\n0 0.2\n"
    "ITEM: ATOMS id type radius x y z vx vy vz fx omegax omegay omegaz mass\n"
    "1 1 0.002 0.01 0.01 0.002 0.1 0.2 0.3 9 1 2 3 1e-5\n"
    "2 2 0.001 0.02 0.01 0.001 0 0 0 9 0 0 0 1e-5\n"
    "3 1 0.002 0.03 0.01 0.002 0 0 0 9 0 0 0 1e-5\n";
}  // namespace

TEST(ParticleFiles, LiggghtsDumpPicksTheTimestepAndMapsTypesToMaterials) {
  long long chosen = -1;
  {
    std::istringstream in(kDump);
    const auto ps = parse_liggghts_dump(in, "bed.dump", {"api", "binder"}, std::nullopt, chosen);
    EXPECT_EQ(chosen, 2000);  // the last timestep by default
    ASSERT_EQ(ps.size(), 3u);
    EXPECT_EQ(ps[0].material, "api");
    EXPECT_EQ(ps[1].material, "binder");
    EXPECT_EQ(*ps[1].radius, 0.001);
    EXPECT_EQ(ps[0].position.z, 0.002);
    EXPECT_EQ(ps[0].velocity.y, 0.2);           // vx vy vz
    EXPECT_EQ(ps[0].angular_velocity.z, 3.0);   // omegax omegay omegaz, past the fx column
  }
  {
    std::istringstream in(kDump);
    const auto ps = parse_liggghts_dump(in, "bed.dump", {"api", "binder"}, 1000, chosen);
    EXPECT_EQ(chosen, 1000);
    ASSERT_EQ(ps.size(), 2u);
    EXPECT_EQ(ps[0].velocity.z, -1.0);
  }
  auto err = [](const std::string& text, std::vector<std::string> types, std::optional<long long> step = std::nullopt) {
    return input_error([&] {
      std::istringstream in(text);
      long long c = 0;
      parse_liggghts_dump(in, "bed.dump", types, step, c);
    });
  };
  EXPECT_NE(err(kDump, {"api", "binder"}, 1500).find("no timestep 1500 (the file holds 1000, 2000)"), std::string::npos);
  EXPECT_NE(err(kDump, {"api"}).find("bed.dump:11: atom type '2' has no material"), std::string::npos);
  std::string junk = kDump;
  junk.replace(junk.find("0.03 0.01 0.002"), 15, "0.03 0.01 0.0x2");
  EXPECT_NE(err(junk, {"api", "binder"}).find("bed.dump:23: column z: '0.0x2' is not a finite number"), std::string::npos);
  std::string scaled = kDump;
  for (auto at = scaled.find(" x y z "); at != std::string::npos; at = scaled.find(" x y z ")) scaled.replace(at, 7, " xs ys zs ");
  EXPECT_NE(err(scaled, {"api", "binder"}).find("scaled coordinates (xs ys zs) are not read"), std::string::npos);
  EXPECT_NE(err(kDump.substr(0, kDump.rfind("3 1 0.002")), {"api", "binder"}).find("the file ends inside a block"), std::string::npos);
  EXPECT_NE(err("x,y,z\n", {"api"}).find("expected 'ITEM: TIMESTEP'"), std::string::npos);
}

namespace {
const std::string kSceneHead =
    "simulation:\n  end_time: 0.004\n  timestep: 2.0e-5\nmaterials:\n"
    "  - name: other\n    radius: 0.003\n"  // a different material order than the box scene: names map, not indices
    "  - name: grain\n    shear_modulus: 1.0e6\n    radius: 0.002\nwalls:\n"
    "  - plane: {point: [0, 0, 0], normal: [0, 0, 1]}\n  - plane: {point: [0, 0, 0], normal: [1, 0, 0]}\n"
    "  - plane: {point: [0.05, 0, 0], normal: [-1, 0, 0]}\n  - plane: {point: [0, 0, 0], normal: [0, 1, 0]}\n"
    "  - plane: {point: [0, 0.05, 0], normal: [0, -1, 0]}\n";
}  // namespace

TEST(ParticleFiles, ASnapshotOfAnEarlierRunStartsANewRunFromTheSameBed) {
  const std::string d = cli_dir("pf_snapshot");
  const std::string box = write_file(d + "/box.yaml", box_scene("0.02", 200, "0.005"));
  ASSERT_EQ(run_program({"run", box, "--out", d + "/a", "--quiet"}, d + "/a.txt"), 0) << slurp(d + "/a.txt");
  // The snapshot at t = 0.01 s (s000002) becomes the initial bed of a scene with its materials reordered.
  const std::string cfg = write_file(d + "/b.yaml", kSceneHead + "particles:\n  from_file:\n    - file: a/run.h5@0.01\noutput:\n  interval: 0.002\n");
  ASSERT_EQ(run_program({"check", cfg}, d + "/check.txt"), 0) << slurp(d + "/check.txt");
  EXPECT_NE(slurp(d + "/check.txt").find("particles.from_file[0]: 200 particles from"), std::string::npos) << slurp(d + "/check.txt");
  EXPECT_NE(slurp(d + "/check.txt").find("snapshot at t = 0.01 s"), std::string::npos);
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/b", "--quiet"}, d + "/b.txt"), 0) << slurp(d + "/b.txt");
  const std::string a = d + "/a/run.h5", b = d + "/b/run.h5";
  // Positions, velocities, spins and radii arrive bit for bit; the material is the same name.
  for (const char* f : {"position", "velocity", "angular_velocity", "radius"})
    EXPECT_EQ(h5_doubles(a, std::string("/snapshots/s000002/") + f), h5_doubles(b, std::string("/snapshots/s000000/") + f)) << f;
  const std::vector<double> mb = h5_doubles(b, "/snapshots/s000000/material");
  for (double m : mb) ASSERT_EQ(m, 1.0);  // "grain" is material 1 of scene b (0 in the box scene)
  // The new run takes off from that state: its kinetic energy at t = 0 is the earlier run's at t = 0.01 s.
  const auto ka = h5_doubles(a, "/timeseries/kinetic_energy"), kb = h5_doubles(b, "/timeseries/kinetic_energy");
  EXPECT_DOUBLE_EQ(kb.front(), ka[2]);
  std::printf("measured: %zu particles from run.h5@0.01, state bit-identical; kinetic energy %.6g J = %.6g J\n", mb.size(), kb.front(), ka[2]);

  // A time without a snapshot, a missing file, and a run file with a material the scene lacks are refused.
  write_file(d + "/c.yaml", kSceneHead + "particles:\n  from_file:\n    - file: a/run.h5@0.007\n");
  EXPECT_EQ(run_program({"check", d + "/c.yaml"}, d + "/c.txt"), 2);
  EXPECT_NE(slurp(d + "/c.txt").find("no snapshot at t = 0.007 s; the nearest is at t = 0.005 s"), std::string::npos) << slurp(d + "/c.txt");
  write_file(d + "/e.yaml", kSceneHead + "particles:\n  from_file:\n    - file: nowhere.csv\n");
  EXPECT_EQ(run_program({"run", d + "/e.yaml", "--out", d + "/e"}, d + "/e.txt"), 2);
  EXPECT_NE(slurp(d + "/e.txt").find("particles.from_file[0].file"), std::string::npos) << slurp(d + "/e.txt");
  EXPECT_NE(slurp(d + "/e.txt").find("e.yaml:18: key 'particles.from_file[0].file'"), std::string::npos) << slurp(d + "/e.txt");
  EXPECT_FALSE(fs::exists(d + "/e/run.h5"));
  std::string renamed = kSceneHead;
  renamed.replace(renamed.find("name: grain"), 11, "name: sand");
  write_file(d + "/f.yaml", renamed + "particles:\n  from_file:\n    - file: a/run.h5\n");
  EXPECT_EQ(run_program({"check", d + "/f.yaml"}, d + "/f.txt"), 2);
  EXPECT_NE(slurp(d + "/f.txt").find("material 'grain' of that run is not a particle material of this scene"), std::string::npos)
      << slurp(d + "/f.txt");
}

TEST(ParticleFiles, CsvAndLiggghtsFilesPlaceTheirParticlesAsGiven) {
  const std::string d = cli_dir("pf_formats");
  write_file(d + "/bed.csv", "x,y,z,r,material,vz\n0.01,0.01,0.01,0.002,grain,-0.5\n0.03,0.03,0.01,0.003,other,0\n");
  write_file(d + "/bed.dump", kDump);
  const std::string cfg = write_file(d + "/s.yaml", kSceneHead +
                                                        "particles:\n  from_file:\n    - file: bed.csv\n    - file: bed.dump@1000\n"
                                                        "      types: [grain, other]\noutput:\n  interval: 0.002\n");
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/r", "--quiet"}, d + "/r.txt"), 0) << slurp(d + "/r.txt");
  const std::string h5 = d + "/r/run.h5";
  const auto x = h5_doubles(h5, "/snapshots/s000000/position"), r = h5_doubles(h5, "/snapshots/s000000/radius");
  const auto v = h5_doubles(h5, "/snapshots/s000000/velocity"), m = h5_doubles(h5, "/snapshots/s000000/material");
  ASSERT_EQ(r.size(), 4u);  // file order: the CSV's two, then the dump's two of timestep 1000
  EXPECT_EQ(r, (std::vector<double>{0.002, 0.003, 0.002, 0.001}));
  EXPECT_EQ(m, (std::vector<double>{1, 0, 1, 0}));
  EXPECT_EQ(x[3 * 2 + 0], 0.01);
  EXPECT_EQ(x[3 * 3 + 2], 0.05);
  EXPECT_EQ(v[2], -0.5);
  EXPECT_EQ(v[3 * 2 + 2], -1.0);
  EXPECT_NE(slurp(d + "/r/run.log").find("LIGGGHTS dump, timestep 1000"), std::string::npos);
  // A LIGGGHTS file without `types`, and a damaged line, are refused before anything is written.
  write_file(d + "/t.yaml", kSceneHead + "particles:\n  from_file:\n    - file: bed.dump\n");
  EXPECT_EQ(run_program({"check", d + "/t.yaml"}, d + "/t.txt"), 2);
  EXPECT_NE(slurp(d + "/t.txt").find("particles.from_file[0].types"), std::string::npos) << slurp(d + "/t.txt");
  write_file(d + "/bad.csv", "x,y,z,r,material\n0.01,0.01,0.01,0.002,grain\n0.01,0.01,0.01,0.002x,grain\n");
  write_file(d + "/u.yaml", kSceneHead + "particles:\n  from_file:\n    - file: bad.csv\n");
  EXPECT_EQ(run_program({"run", d + "/u.yaml", "--out", d + "/u"}, d + "/u.txt"), 2);
  EXPECT_NE(slurp(d + "/u.txt").find("bad.csv:3: column r: '0.002x' is not a finite number"), std::string::npos) << slurp(d + "/u.txt");
  EXPECT_FALSE(fs::exists(d + "/u/run.h5"));
}

// ---- verification output -----------------------------------------------------------------------------

TEST(OutputOptions, ContactForcesOfTwoStackedSpheresAtRestAreTheirWeightsAndHertzOverlaps) {
  // Two spheres stacked on a rigid floor, released touching with zero overlap, ring down (restitution 0.575;
  // the force error left is 2e-3 at 0.05 s, 3e-6 at 0.1 s, 4e-9 at 0.15 s, measured). At rest the pair carries the top
  // sphere's weight and the floor both weights, and each overlap is Hertz's for its load:
  // delta = (3 F / (4 E* sqrt(R*)))^(2/3), E* = E / (2 (1 - nu^2)) for the pair of equal spheres, E / (1 - nu^2)
  // on the rigid floor; R* = r / 2 and r. Independent of the code's contact law, up to the ring-down left.
  const std::string d = cli_dir("out_contacts");
  const std::string cfg = write_file(d + "/s.yaml",
                                     "simulation:\n  end_time: 0.15\n  timestep: 1.0e-5\nmaterials:\n"
                                     "  - name: grain\n    shear_modulus: 1.0e6\n    poisson_ratio: 0.3\n    density: 1557\n    radius: 0.002\n"
                                     "  - name: floor_steel\n    rigid: true\n"
                                     "walls:\n  - plane: {point: [0, 0, 0], normal: [0, 0, 1]}\n    material: floor_steel\n"
                                     "particles:\n  explicit:\n    - {material: grain, position: [0, 0, 0.002]}\n"
                                     "    - {material: grain, position: [0, 0, 0.006]}\n"
                                     "output:\n  interval: 0.01\n  snapshot_interval: 0.15\n  contacts: true\n");
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/r", "--quiet"}, d + "/r.txt"), 0) << slurp(d + "/r.txt");
  const std::string h5 = d + "/r/run.h5";
  ASSERT_EQ(snapshot_names(h5), (std::vector<std::string>{"s000000", "s000001"}));
  const std::string c = "/snapshots/s000001/contact_forces/";
  const double r = 0.002, nu = 0.3, E = 2 * 1.0e6 * (1 + nu), m = 1557 * 4.0 / 3.0 * M_PI * r * r * r, g = 9.81;
  const auto pp_fn = h5_doubles(h5, c + "pp_normal_force"), pp_ov = h5_doubles(h5, c + "pp_overlap");
  const auto pp_n = h5_doubles(h5, c + "pp_normal"), pp_ft = h5_doubles(h5, c + "pp_tangential_force");
  const auto pp_id = h5_doubles(h5, c + "pp_id");
  const auto pw_fn = h5_doubles(h5, c + "pw_normal_force"), pw_ov = h5_doubles(h5, c + "pw_overlap"), pw_n = h5_doubles(h5, c + "pw_normal");
  const auto pw_id = h5_doubles(h5, c + "pw_id");
  ASSERT_EQ(pp_fn.size(), 1u);
  ASSERT_EQ(pw_fn.size(), 1u);
  EXPECT_EQ(pp_id, (std::vector<double>{0, 1}));
  EXPECT_EQ(pw_id, (std::vector<double>{0}));
  EXPECT_NEAR(pp_fn[0] / (m * g), 1.0, 1e-6);
  EXPECT_NEAR(pw_fn[0] / (2 * m * g), 1.0, 1e-6);
  EXPECT_LT(pp_ft[0], 1e-9 * m * g);
  EXPECT_NEAR(pp_n[2], -1.0, 1e-12);  // from the second particle (top) to the first (bottom)
  EXPECT_NEAR(pw_n[2], 1.0, 1e-12);   // from the floor to the particle
  const double Epp = E / (2 * (1 - nu * nu)), Epw = E / (1 - nu * nu);
  const double dpp = std::pow(3 * m * g / (4 * Epp * std::sqrt(r / 2)), 2.0 / 3.0);
  const double dpw = std::pow(3 * 2 * m * g / (4 * Epw * std::sqrt(r)), 2.0 / 3.0);
  std::printf("measured: pair force / m g = %.9f, floor force / 2 m g = %.9f, overlaps / Hertz = %.9f (pair), %.9f (floor)\n",
              pp_fn[0] / (m * g), pw_fn[0] / (2 * m * g), pp_ov[0] / dpp, pw_ov[0] / dpw);
  EXPECT_NEAR(pp_ov[0] / dpp, 1.0, 1e-6) << pp_ov[0] << " vs " << dpp;
  EXPECT_NEAR(pw_ov[0] / dpw, 1.0, 1e-6) << pw_ov[0] << " vs " << dpw;
  // The index pairs point into the snapshot's arrays, and ParaView gets the pairs as line segments.
  EXPECT_EQ(h5_doubles(h5, c + "pp_index"), (std::vector<double>{0, 1}));
  EXPECT_NE(slurp(d + "/r/run.xmf").find("TopologyType=\"Polyline\" NodesPerElement=\"2\" NumberOfElements=\"1\""), std::string::npos);
  // Snapshots without contacts (the initial state here has none in contact) still hold the group, empty.
  EXPECT_EQ(h5_doubles(h5, "/snapshots/s000000/contact_forces/pp_overlap").size(), 0u);
}

TEST(OutputOptions, SnapshotIntervalIsApartFromTheTimeSeriesAndSurvivesAResume) {
  const std::string d = cli_dir("out_intervals");
  const std::string cfg = write_file(d + "/box.yaml", box_scene("0.02", 200, "0.002", "  snapshot_interval: 0.005\n  contacts: true\n"));
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/full", "--quiet"}, d + "/full.txt"), 0) << slurp(d + "/full.txt");
  const std::string full = d + "/full/run.h5";
  EXPECT_EQ(h5_rows(full), 11u);  // t = 0, 0.002, ..., 0.02
  const auto names = snapshot_names(full);
  ASSERT_EQ(names.size(), 5u);  // t = 0, 0.005, ..., 0.02
  for (std::size_t k = 0; k < names.size(); ++k) EXPECT_NEAR(snapshot_time(full, names[k]), 0.005 * double(k), 1e-9);
  // Interrupted at 0.007 s (between a row and a snapshot) and extended: the same rows, snapshots and state.
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/part", "--quiet", "--end-time", "0.007"}, d + "/part.txt"), 0);
  EXPECT_EQ(snapshot_names(d + "/part/run.h5").size(), 2u);
  ASSERT_EQ(run_program({"run", cfg, "--resume", d + "/part", "--quiet"}, d + "/ext.txt"), 0) << slurp(d + "/ext.txt");
  const std::string part = d + "/part/run.h5";
  EXPECT_EQ(h5_doubles(part, "/timeseries/time"), h5_doubles(full, "/timeseries/time"));
  EXPECT_EQ(snapshot_names(part), names);
  for (const auto& s : names) {
    EXPECT_EQ(h5_doubles(part, "/snapshots/" + s + "/position"), h5_doubles(full, "/snapshots/" + s + "/position")) << s;
    EXPECT_EQ(h5_doubles(part, "/snapshots/" + s + "/contact_forces/pp_force"), h5_doubles(full, "/snapshots/" + s + "/contact_forces/pp_force")) << s;
  }
  EXPECT_EQ(slurp(d + "/part/run.xmf"), slurp(d + "/full/run.xmf"));
  std::printf("measured: %llu rows, %zu snapshots; resumed at 0.007 s: rows, snapshots, positions, contact forces and run.xmf identical\n",
              (unsigned long long)h5_rows(part), snapshot_names(part).size());
}
