#pragma once
// The liquid a granule gained over a PBM-only stretch, brought onto it as it arrived (docs/coupling.md,
// "PBM -> DEM"). Between two windows the PBM sprays and redistributes liquid for T seconds of process time
// that the DEM did not run; the bed update then has to do in one go what the pores did meanwhile. Setting
// the granule's liquid to its end value and letting the surface penetrate for all of T puts every drop on
// the surface from the stretch's start: a granule whose pores were empty takes sqrt(K T) by Washburn's law
// although its liquid came over T, and the pores' share of the bed's liquid grew with the stretch
// (bench/coupling.sh, docs/performance.md "Coupling", measurement 5: 0.27 in the references at the
// spray's end, 0.45-0.53 for windows 0.25-0.75 s apart). Here the liquid arrives in steps of at most
// `max_step`: the granule goes linearly from m0 to m1 (kg), and after each step its surface penetrates
// for that step. For a constant arrival rate q onto an empty granule this converges, at first order in
// the step, to the exact uptake w(T) = sqrt(K T - K^2 / (4 q^2)) for T > K / (2 q^2) (arrival-limited to
// w = K / (2 q) first, Washburn-limited after; `Arrival.*` tests it).
#include <algorithm>
#include <cmath>

namespace granulate::coupling {

/// `set(m)`: brings the granule's own liquid to m kg (wet::set_liquid's rules: gains on the surface,
/// losses from the surface first); `penetrate(dt)`: the Washburn uptake over dt, returns the kg moved.
/// T <= 0: one set to m1, no penetration. Returns the kg moved into the pores. Ends at m1 exactly.
template <class Set, class Penetrate>
double arrive_and_penetrate(double m0, double m1, double T, double max_step, Set&& set, Penetrate&& penetrate) {
  if (!(T > 0)) {
    set(m1);
    return 0.0;
  }
  const long steps = max_step > 0 ? std::max(1L, long(std::ceil(T / max_step))) : 1L;
  const double h = T / double(steps);
  double moved = 0;
  for (long k = 1; k <= steps; ++k) {
    set(k == steps ? m1 : m0 + (m1 - m0) * double(k) / double(steps));
    moved += penetrate(h);
  }
  return moved;
}

}  // namespace granulate::coupling
