#pragma once
// Compartment membership as pure functions of one granule's state and its previous compartment, with a
// hysteresis band, so that a granule rattling on a boundary does not count as exchange (docs/coupling.md).
// Two compartments: 0 (the bulk / low viscosity) and 1 (the zone / high viscosity); or N layers (of height
// or of viscosity), 0 the lowest.
#include <algorithm>
#include <cmath>
#include <limits>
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

/// Layer of `value` among n ascending cuts (layer k: cut[k-1] <= value < cut[k]; 0 below the first cut, n
/// above the last), each boundary with a band [lo[k], hi[k]) around it (lo[k] <= cut[k] <= hi[k]): a value
/// that stays within the bands of its previous layer's boundaries keeps that layer. A first evaluation
/// (previous < 0) takes the layer of the cuts themselves. With one cut and lo = cut - band, hi = cut + band
/// it is `banded`.
inline int layered(double value, const double* cut, const double* lo, const double* hi, int n, int previous) {
  if (previous >= 0 && previous <= n) {
    const bool above_floor = previous == 0 || value >= lo[previous - 1];
    const bool below_ceiling = previous == n || value < hi[previous];
    if (above_floor && below_ceiling) return previous;
  }
  int k = 0;
  while (k < n && value >= cut[k]) ++k;
  return k;
}

/// A spray nozzle's cone: a disc of radius `radius` at `apex` facing the unit `axis`, widened by the half
/// angle with the distance along the axis.
struct SprayCone {
  Vec3 apex, axis;
  double radius = 0, half_angle = 0;  // m, rad
};

/// How deep x lies inside the cone (m; negative outside): the cone's radius at x's distance along the axis
/// less x's distance from the axis, and no more than that distance (a point behind the nozzle is outside).
inline double cone_depth(const Vec3& x, const SprayCone& c) {
  const Vec3 d = x - c.apex;
  const double along = dot(d, c.axis);
  const double off = norm(d - c.axis * along);
  return std::min(along, c.radius + along * std::tan(c.half_angle) - off);
}

/// Static mode, spray footprint: 1 inside a nozzle's cone (the deepest of several) and above z_cut (the
/// upper part of the bed); the band is a shell of half-width `band` (m) around that region's surface.
inline int zone_by_spray(const Vec3& x, const std::vector<SprayCone>& cones, double z_cut, double band, int previous) {
  double inside = -std::numeric_limits<double>::infinity();
  for (const SprayCone& c : cones) inside = std::max(inside, cone_depth(x, c));
  return banded(std::min(inside, x.z - z_cut), 0.0, band, previous);
}

/// Height below which a fraction q of the given heights lie (q in [0, 1]; nearest rank of the sorted
/// heights; 0 for none). The bed height of the static mode is height_quantile(z of the granules, 0.99).
double height_quantile(std::vector<double> z, double q);

}  // namespace granulate::coupling
