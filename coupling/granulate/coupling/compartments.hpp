#pragma once
// Compartment membership as pure functions of one granule's state and its previous compartment, with a
// hysteresis band, so that a granule rattling on a boundary does not count as exchange (docs/coupling.md).
// Two compartments: 0 (the bulk / low viscosity) and 1 (the zone / high viscosity).
#include <algorithm>
#include <cmath>
#include <vector>

#include "granulate/vec3.hpp"

namespace granulate::coupling {

/// A value against a threshold with a band: above thr + band it is 1, below thr - band it is 0, and in the
/// band it keeps `previous` (a first evaluation, previous < 0, takes the side of thr itself).
inline int banded(double value, double threshold, double band, int previous) {
  if (value >= threshold + band) return 1;
  if (value < threshold - band) return 0;
  if (previous >= 0) return previous;
  return value >= threshold ? 1 : 0;
}

/// Static mode, upper zone: 1 when the centre's height z is in the upper part of the bed (z >= z_cut),
/// band in m.
inline int zone_by_height(double z, double z_cut, double band, int previous) { return banded(z, z_cut, band, previous); }

/// Static mode, box zone: 1 inside the box [lo, hi]. The signed depth inside the box (the distance to the
/// nearest face, negative outside) is compared with 0, so the band is a shell of half-width `band` (m)
/// around the box surface.
inline int zone_by_box(const Vec3& x, const Vec3& lo, const Vec3& hi, double band, int previous) {
  const double depth = std::min({x.x - lo.x, hi.x - x.x, x.y - lo.y, hi.y - x.y, x.z - lo.z, hi.z - x.z});
  return banded(depth, 0.0, band, previous);
}

/// Static mode, annulus zone about the z axis: 1 inside r_min <= r <= r_max, z_min <= z <= z_max, with
/// the band a shell of half-width `band` (m) around its surface (as zone_by_box).
inline int zone_by_annulus(const Vec3& x, double r_min, double r_max, double z_min, double z_max, double band, int previous) {
  const double r = std::hypot(x.x, x.y);
  const double depth = std::min({r - r_min, r_max - r, x.z - z_min, z_max - x.z});
  return banded(depth, 0.0, band, previous);
}

/// Dynamic mode: 1 when the granule's external-liquid viscosity is at least the threshold; the band is
/// relative (hysteresis x threshold). A dry granule (viscosity 0) is always 0.
inline int zone_by_viscosity(double viscosity, double threshold, double hysteresis, int previous) {
  if (!(viscosity > 0)) return 0;
  return banded(viscosity, threshold, hysteresis * threshold, previous);
}

/// Height below which a fraction q of the given heights lie (q in [0, 1]; nearest rank of the sorted
/// heights; 0 for none). The bed height of the static mode is height_quantile(z of the granules, 0.99).
double height_quantile(std::vector<double> z, double q);

}  // namespace granulate::coupling
