#pragma once
// Particle state as structure of arrays. Hot fields (touched every step by the force and integration loops)
// are contiguous per quantity; x, v, w, f, t are arrays of xyz triples so that one neighbour gather reads one
// cache line. Index i is the particle's slot (changes when particles are removed); id is permanent.
// Flat arrays keep the door open for an MPI decomposition (exchange slots) and a GPU backend (copy arrays).
//
// Every per-particle array is listed once, in fields(): adding, compacting, checkpointing, checking a
// restored state and writing snapshots all walk that list, so a new field is one line there.
#include <cstdint>
#include <utility>
#include <vector>

#include "granulate/vec3.hpp"

namespace granulate::dem {

/// How a per-particle array appears outside the engine: its snapshot dataset (nullptr: not written) and
/// unit (docs/output.md).
struct FieldInfo {
  const char* snapshot;
  const char* unit;
};

/// Block k of `width` entries <- block order[k] (order a permutation of the slots): the reordering of a
/// per-particle array (width 1) or of one holding `width` entries per particle.
template <class T>
void permute_blocks(std::vector<T>& v, const std::vector<std::size_t>& order, std::size_t width) {
  std::vector<T> out(v.size());
  for (std::size_t k = 0; k < order.size(); ++k)
    for (std::size_t s = 0; s < width; ++s) out[k * width + s] = v[order[k] * width + s];
  v.swap(out);
}

/// Keeps the entries with keep[i] != 0, in order (the compaction of every per-particle array).
template <class T>
void compact_array(std::vector<T>& v, const std::vector<char>& keep) {
  std::size_t k = 0;
  for (std::size_t i = 0; i < v.size(); ++i)
    if (keep[i]) v[k++] = v[i];
  v.resize(k);
}

struct Particles {
  // hot
  std::vector<Vec3> x, v, w;  // position (m), velocity (m/s), angular velocity (rad/s)
  std::vector<Vec3> f, t;     // force (N) and torque (N m) of the last force evaluation
  std::vector<double> r, m, inv_m, inv_I;
  std::vector<int> mat;
  // cold
  std::vector<std::int64_t> id;
  std::vector<int> contacts;  // contacts (particles + walls) at the last force evaluation
  // A droplet of a multi-rate run: the step (s) of its last trailing half kick, which its next leading half
  // kick takes, so that a droplet changing between the sub-step and the bulk step keeps momentum exact
  // (System::step_multirate); 0 before its first.
  std::vector<double> kick;

  /// Calls fn(FieldInfo, array) for every per-particle array, in checkpoint order.
  template <class Fn>
  void fields(Fn&& fn) {
    fn(FieldInfo{"position", "m"}, x);
    fn(FieldInfo{"velocity", "m/s"}, v);
    fn(FieldInfo{"angular_velocity", "rad/s"}, w);
    fn(FieldInfo{nullptr, "N"}, f);
    fn(FieldInfo{nullptr, "N m"}, t);
    fn(FieldInfo{"radius", "m"}, r);
    fn(FieldInfo{nullptr, "kg"}, m);
    fn(FieldInfo{nullptr, "1/kg"}, inv_m);
    fn(FieldInfo{nullptr, "1/(kg m^2)"}, inv_I);
    fn(FieldInfo{"material", "-"}, mat);
    fn(FieldInfo{"id", "-"}, id);
    fn(FieldInfo{"contacts", "-"}, contacts);
    fn(FieldInfo{nullptr, "s"}, kick);
  }
  template <class Fn>
  void fields(Fn&& fn) const {
    const_cast<Particles*>(this)->fields([&](const FieldInfo& info, auto& a) { fn(info, std::as_const(a)); });
  }

  std::size_t size() const { return x.size(); }
  /// True when every per-particle array has size() entries (a restored or updated state).
  bool consistent() const {
    bool ok = true;
    fields([&](const FieldInfo&, const auto& a) { ok = ok && a.size() == size(); });
    return ok;
  }
  /// pos, vel and omega by value: a caller may pass another particle's own entries (a split-off granule
  /// beside its parent takes the parent's velocity), which the resize below may free.
  void add(std::int64_t pid, int material, double radius, double density, Vec3 pos, Vec3 vel, Vec3 omega) {
    const std::size_t k = size();
    fields([&](const FieldInfo&, auto& a) { a.resize(k + 1); });  // value-initialised: forces, contacts 0
    const double vol = 4.0 / 3.0 * M_PI * radius * radius * radius;
    const double mass = density * vol;
    x[k] = pos; v[k] = vel; w[k] = omega;
    r[k] = radius; m[k] = mass; inv_m[k] = 1.0 / mass;
    inv_I[k] = 1.0 / (0.4 * mass * radius * radius);  // solid sphere, I = 2/5 m r^2
    mat[k] = material; id[k] = pid;
  }
  /// Slot k takes the particle of slot order[k] (a permutation), every array alike.
  void permute(const std::vector<std::size_t>& order) {
    fields([&](const FieldInfo&, auto& a) { permute_blocks(a, order, 1); });
  }
  /// Keeps the particles with keep[i] != 0, in order; returns the old-to-new index map (-1 = removed).
  std::vector<int> compact(const std::vector<char>& keep) {
    std::vector<int> map(size(), -1);
    int k = 0;
    for (std::size_t i = 0; i < size(); ++i)
      if (keep[i]) map[i] = k++;
    fields([&](const FieldInfo&, auto& a) { compact_array(a, keep); });
    return map;
  }
};

}  // namespace granulate::dem
