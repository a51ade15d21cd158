#pragma once
// Particle state as structure of arrays. Hot fields (touched every step by the force and integration loops)
// are contiguous per quantity; x, v, w, f, t are arrays of xyz triples so that one neighbour gather reads one
// cache line. Index i is the particle's slot (changes when particles are removed); id is permanent.
// Flat arrays keep the door open for an MPI decomposition (exchange slots) and a GPU backend (copy arrays).
#include <cstdint>
#include <vector>

#include "granulate/vec3.hpp"

namespace granulate::dem {

struct Particles {
  // hot
  std::vector<Vec3> x, v, w;  // position (m), velocity (m/s), angular velocity (rad/s)
  std::vector<Vec3> f, t;     // force (N) and torque (N m) of the last force evaluation
  std::vector<double> r, m, inv_m, inv_I;
  std::vector<int> mat;
  // cold
  std::vector<std::int64_t> id;
  std::vector<int> contacts;  // contacts (particles + walls) at the last force evaluation

  std::size_t size() const { return x.size(); }
  void add(std::int64_t pid, int material, double radius, double density, const Vec3& pos, const Vec3& vel, const Vec3& omega) {
    const double vol = 4.0 / 3.0 * M_PI * radius * radius * radius;
    const double mass = density * vol;
    x.push_back(pos); v.push_back(vel); w.push_back(omega);
    f.push_back({}); t.push_back({});
    r.push_back(radius); m.push_back(mass); inv_m.push_back(1.0 / mass);
    inv_I.push_back(1.0 / (0.4 * mass * radius * radius));  // solid sphere, I = 2/5 m r^2
    mat.push_back(material); id.push_back(pid); contacts.push_back(0);
  }
  /// Keeps the particles with keep[i] != 0, in order; returns the old-to-new index map (-1 = removed).
  std::vector<int> compact(const std::vector<char>& keep) {
    std::vector<int> map(size(), -1);
    std::size_t k = 0;
    for (std::size_t i = 0; i < size(); ++i) {
      if (!keep[i]) continue;
      map[i] = static_cast<int>(k);
      x[k] = x[i]; v[k] = v[i]; w[k] = w[i]; f[k] = f[i]; t[k] = t[i];
      r[k] = r[i]; m[k] = m[i]; inv_m[k] = inv_m[i]; inv_I[k] = inv_I[i];
      mat[k] = mat[i]; id[k] = id[i]; contacts[k] = contacts[i];
      ++k;
    }
    x.resize(k); v.resize(k); w.resize(k); f.resize(k); t.resize(k);
    r.resize(k); m.resize(k); inv_m.resize(k); inv_I.resize(k);
    mat.resize(k); id.resize(k); contacts.resize(k);
    return map;
  }
};

}  // namespace granulate::dem
