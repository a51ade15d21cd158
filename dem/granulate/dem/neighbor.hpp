#pragma once
// Verlet pair list with a skin, built from a cell grid (cell = largest diameter + skin, correct for any
// radius distribution). Half list: each pair (i, j), i < j, once, partners of i sorted ascending.
// Per-pair tangential history lives here and is carried across rebuilds by matching (i, j).
#include <cstdint>
#include <vector>

#include "granulate/vec3.hpp"

namespace granulate::dem {

/// Below this many particles the passes run on one thread: thread start-up and barriers would cost more
/// than the work (verification scenes have one to ten particles). Results do not depend on it.
inline constexpr std::size_t kMinParallel = 512;

class PairList {
 public:
  // CSR: partners of i are j[offset[i] .. offset[i+1]).
  std::vector<int> offset, j;
  std::vector<Vec3> xi;  // tangential spring of each pair (zero when not in contact)
  // Per-step results of the pair loop, gathered per particle in a fixed order (see incidence): force on
  // the first member, torques on both. One record per pair, so that the gather's read of a pair's force
  // and torque is one or two cache lines, not three arrays' worth.
  struct PairResult {
    Vec3 f_i, t_i, t_j;
  };
  std::vector<PairResult> res;
  std::vector<std::uint8_t> active;  // in contact at the last evaluation: 1, or 2 if the contact began then
  // incidence[inc_offset[k] .. inc_offset[k+1]) lists pair indices touching particle k, encoded
  // (p << 1) | (k is the second member), ordered by partner index: sums are then independent of the
  // thread count and of when the list was rebuilt.
  std::vector<int> inc_offset, incidence;
  std::vector<Vec3> x_ref;  // positions at the last build
  std::vector<double> r_ref;  // radii at the last build
  double max_growth = 0;      // largest radius growth over r_ref since the last build (System::apply), m
  double skin = 0;
  long long builds = 0;

  std::size_t pairs() const { return j.size(); }
  /// Pair q is not in contact (any more): its spring restarts at the next contact. Tests before writing:
  /// most listed pairs are not in contact, and rewriting their zeros every step costs memory bandwidth.
  void end_contact(int q) {
    if (active[q]) {
      active[q] = 0;
      xi[q] = Vec3{};
    }
  }
  /// Rebuilds from positions and radii; history of pairs present before is kept (also when particles were
  /// appended since the last build). Pairs of two particles with no_pair[i] != 0 are not listed (droplets
  /// pass through each other).
  void build(const std::vector<Vec3>& x, const std::vector<double>& r, double skin_, const std::uint8_t* no_pair = nullptr);
  /// True when some particle's displacement plus the largest radius growth since the last build exceeds
  /// skin/2: a pair that was not listed (farther apart than r_i + r_j + skin) cannot have come into contact
  /// before that.
  bool needs_rebuild(const std::vector<Vec3>& x) const;
  /// How far a particle may move from x_ref before the list must be rebuilt: skin/2 less the largest radius
  /// growth (m; <= 0: rebuild now). The rule of needs_rebuild, also applied by System::step's drift.
  double rebuild_room() const { return 0.5 * skin - max_growth; }
  /// Renumbers after particle removal or a permutation of the slots (map old -> new, -1 removed); the
  /// list must be rebuilt afterwards.
  void remap(const std::vector<int>& map);
  /// History of every pair in contact (or holding a spring): (i, j, xi, in contact) for checkpoints, and
  /// its restoration. Carrying "in contact" matters for contact events: a contact whose spring is zero
  /// (frictionless, head-on) must not count as beginning again at every rebuild.
  struct HistoryEntry {
    std::int32_t i = 0, j = 0;
    Vec3 xi;
    std::int32_t in_contact = 0, reserved = 0;  // explicit: no padding bytes in a checkpoint
  };
  std::vector<HistoryEntry> history() const;
  void set_history(const std::vector<HistoryEntry>& h);

 private:
  void carry_history(const std::vector<int>& old_offset, const std::vector<int>& old_j, const std::vector<Vec3>& old_xi,
                     const std::vector<std::uint8_t>& old_active);
  void build_incidence(std::size_t n);
  // Build scratch, kept to avoid allocating per build: cell of each particle, cell starts, particles in
  // cell order with their positions and radii, per-thread partner runs.
  std::vector<int> cid_, start_, fill_, sorted_;
  std::vector<int> old_offset_, old_j_;
  std::vector<Vec3> old_xi_;
  std::vector<std::uint8_t> old_active_;
  std::vector<Vec3> xs_;
  std::vector<double> rs_;
  std::vector<std::vector<int>> part_j_, part_count_;
  std::vector<std::size_t> part_base_;      // first pair of each thread's block in j
  std::vector<std::vector<int>> inc_count_;  // per thread: second-member counts, then fill positions
  std::vector<HistoryEntry> pending_;  // history waiting for the next build (after remap / restore)
  bool has_pending_ = false;
};

}  // namespace granulate::dem
