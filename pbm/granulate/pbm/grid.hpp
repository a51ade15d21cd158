#pragma once
// Geometric grid over granule solid volume: class i spans [edge[i], edge[i+1]) with pivot x[i] at the
// geometric mean of its edges, edge[i+1] = ratio * edge[i].
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <stdexcept>
#include <vector>

namespace granulate::pbm {

/// The fixed-pivot split of a liquid volume l over ascending pivots y: a share `a` of the number on pivot
/// `lo`, 1 - a on lo + 1, so that number and liquid are both conserved. At or below the first pivot all on
/// it; at or beyond the last, all on the last (the excess is the caller's to report).
struct PivotSplit {
  std::size_t lo = 0;
  double a = 1;
};
inline PivotSplit pivot_split(double l, const std::vector<double>& y) {
  PivotSplit out;
  if (y.empty() || !(l > y.front())) return out;
  if (l >= y.back()) {
    out.lo = y.size() - 1;
    return out;
  }
  const auto it = std::upper_bound(y.begin(), y.end(), l);  // y[lo] <= l < y[lo + 1]
  out.lo = std::size_t(it - y.begin()) - 1;
  out.a = (y[out.lo + 1] - l) / (y[out.lo + 1] - y[out.lo]);
  return out;
}

struct Grid {
  std::vector<double> x;     // pivots, m^3
  std::vector<double> edge;  // size() + 1 edges, m^3

  std::size_t size() const { return x.size(); }
  /// n classes from v_min (lower edge of class 0) with edge ratio r > 1.
  static Grid geometric(double v_min, double ratio, std::size_t n) {
    if (!(v_min > 0) || !(ratio > 1) || n < 2) throw std::invalid_argument("grid needs v_min > 0, ratio > 1 and >= 2 classes");
    Grid g;
    g.edge.resize(n + 1);
    g.x.resize(n);
    for (std::size_t i = 0; i <= n; ++i) g.edge[i] = v_min * std::pow(ratio, double(i));
    // Pivot = geometric mean of the edges, as edge * sqrt(ratio): the product edge[i] * edge[i+1] would
    // underflow (or overflow) for edges beyond ~1e-154 (1e154) and give a zero (infinite) pivot.
    const double half = std::sqrt(ratio);
    for (std::size_t i = 0; i < n; ++i) g.x[i] = g.edge[i] * half;
    if (!(g.edge.front() >= std::numeric_limits<double>::min()) || !std::isfinite(g.edge.back()))
      throw std::invalid_argument("grid edges leave the floating-point range (" + std::to_string(g.edge.front()) + " .. " +
                                  std::to_string(g.edge.back()) + ")");
    for (std::size_t i = 0; i < n; ++i)
      if (!(g.x[i] > g.edge[i] && g.x[i] < g.edge[i + 1])) throw std::invalid_argument("grid ratio too close to 1 to separate its edges and pivots");
    return g;
  }
  /// n classes spanning [v_lo, v_hi] exactly.
  static Grid spanning(double v_lo, double v_hi, std::size_t n) {
    if (!(v_hi > v_lo)) throw std::invalid_argument("grid needs v_hi > v_lo");
    return geometric(v_lo, std::pow(v_hi / v_lo, 1.0 / double(n)), n);
  }
  /// Class whose interval holds v, or -1 below the grid, or size() above it.
  long locate(double v) const {
    if (!(v >= edge.front())) return -1;  // below the grid, or NaN
    if (v >= edge.back()) return long(size());
    // Geometric grid: direct index, corrected for round-off.
    const double r = edge[1] / edge[0];
    long i = long(std::floor(std::log(v / edge[0]) / std::log(r)));
    i = std::max(0L, std::min(i, long(size()) - 1));
    while (i > 0 && v < edge[i]) --i;
    while (i + 1 < long(size()) && v >= edge[i + 1]) ++i;
    return i;
  }
};

/// Liquid volume per granule, the second coordinate of the 2-D model: class 0 is dry (pivot y = 0, cell
/// [0, l_min)), then geometric cells [l_min r^(k-1), l_min r^k) with pivots at the geometric mean.
struct LiquidGrid {
  std::vector<double> y;     // pivots, m^3
  std::vector<double> edge;  // size() + 1 edges: 0, l_min, l_min r, ...
  std::size_t size() const { return y.size(); }
  static LiquidGrid make(double l_min, double ratio, std::size_t n) {
    if (!(l_min > 0) || !(ratio > 1) || n < 2) throw std::invalid_argument("liquid grid needs l_min > 0, ratio > 1 and >= 2 classes");
    LiquidGrid l;
    l.edge.resize(n + 1);
    l.y.resize(n);
    l.edge[0] = 0;
    for (std::size_t k = 1; k <= n; ++k) l.edge[k] = l_min * std::pow(ratio, double(k - 1));
    l.y[0] = 0;
    for (std::size_t k = 1; k < n; ++k) l.y[k] = std::sqrt(l.edge[k] * l.edge[k + 1]);
    return l;
  }
};

}  // namespace granulate::pbm
