#pragma once
// Scenes for the verification tests, built in code through the same config structs and build_system()
// that the YAML path uses.
#include <cmath>
#include <cstring>
#include <vector>

#include "granulate/dem/config.hpp"
#include "granulate/dem/setup.hpp"
#include "granulate/dem/system.hpp"

namespace granulate::dem::test {

/// A stiff glass-like test material: r = 1 mm, rho = 2500 kg/m^3, G = 1e8 Pa, nu = 0.3.
inline SceneConfig basic_scene(double e = 0.9, double mu_s = 0.0, double mu_r = 0.0) {
  SceneConfig c;
  MaterialConfig m;
  m.name = "glass";
  m.density = 2500;
  m.shear_modulus = 1e8;
  m.poisson_ratio = 0.3;
  m.radius = 1e-3;
  c.materials.push_back(m);
  MaterialConfig w = steel_material();
  c.materials.push_back(w);
  c.interactions.defaults.restitution = e;
  c.interactions.defaults.sliding_friction = mu_s;
  c.interactions.defaults.rolling_friction = mu_r;
  c.simulation.gravity = {0, 0, 0};
  c.simulation.end_time = 1;
  c.neighbor.skin = 2e-4;
  return c;
}

inline void add_particle(SceneConfig& c, const Vec3& x, const Vec3& v, const Vec3& w = {}, std::optional<double> r = {},
                         const std::string& mat = "glass") {
  ExplicitParticle p;
  p.material = mat;
  p.position = x;
  p.velocity = v;
  p.angular_velocity = w;
  p.radius = r;
  c.particles.explicit_.push_back(p);
}

inline void add_floor(SceneConfig& c, double z = 0) {
  WallConfig w;
  w.name = "floor";
  w.plane = PlaneWallConfig{{0, 0, z}, {0, 0, 1}};
  c.walls.push_back(w);
}

/// 600 glass particles (G = 1e6 Pa, e = 0.6, mu_s = 0.3, mu_r = 0.01) poured from z_min..30 mm onto a
/// floor under gravity, in a 20 mm square column: more than kMinParallel, so every pass runs threaded.
inline SceneConfig poured_bed(double z_min = 0.0015) {
  SceneConfig c = basic_scene(0.6, 0.3, 0.01);
  c.materials[0].shear_modulus = 1e6;
  c.simulation.gravity = {0, 0, -9.81};
  add_floor(c);
  InsertConfig ins;
  ins.material = "glass";
  ins.count = 600;
  ins.region.box = BoxRegion{{-0.01, -0.01, z_min}, {0.01, 0.01, 0.03}};
  c.particles.insert.push_back(ins);
  return c;
}

/// Builds the system with a time step of `fraction` x the Rayleigh time (or dt if given). The default
/// 0.02 resolves a 1 m/s impact of the test material with ~140 steps.
inline System build(SceneConfig c, std::optional<double> dt = {}, double fraction = 0.02) {
  c.simulation.timestep = dt;
  c.simulation.timestep_fraction = fraction;
  SetupReport rep;
  System s = build_system(c, rep);
  s.initialize();
  return s;
}

inline bool in_contact(const System& s, std::size_t i) { return s.p.contacts[i] > 0; }

/// Same size and the same bits (reproducibility tests: thread counts, skins, checkpoints).
template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

}  // namespace granulate::dem::test
