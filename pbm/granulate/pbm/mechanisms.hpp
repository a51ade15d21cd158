#pragma once
// Sectional discretisations on a 1-D volume grid. Each precomputes its pair tables once, so a right-hand
// side evaluation is O(N^2) (aggregation) or O(N^2) (breakage) with no allocation.
#include <vector>

#include "granulate/pbm/grid.hpp"
#include "granulate/pbm/kernels.hpp"

namespace granulate::pbm {

enum class AggregationMethod { CellAverage, FixedPivot };

/// Aggregation: cell average technique (Kumar, Peglow, Warnecke, Heinrich, Tsotsas 2006) or fixed pivot
/// (Kumar & Ramkrishna 1996). Both conserve number and volume for every birth that stays on the grid; a
/// pair whose combined volume lies beyond the last edge leaves the grid and its volume is returned as a
/// loss rate.
class Aggregation {
 public:
  Aggregation(const Grid& g, const Kernel& k, AggregationMethod m);
  /// Adds dN/dt (N: number per class) to dndt, scratch of size 2n; returns the volume loss rate.
  double add_rhs(const double* N, double* dndt, double* scratch) const;
  void set_kernel(const Kernel& k);

 private:
  std::vector<double> x_;  // pivots (a copy: the aggregation does not depend on the grid object living on)
  AggregationMethod method_;
  std::size_t n_;
  std::vector<double> beta_;  // n*n, row j, column k <= j
  std::vector<long> target_;  // CA: class of x_j + x_k; FP: lower pivot index; n = off grid
  std::vector<double> frac_;  // FP: share of the lower pivot
};

/// Breakage with selection S(x) = S0 x^alpha and a binary daughter distribution, discretised by the fixed
/// pivot technique (number and volume conserving). Daughters: `uniform` b(v|x) = 2/x, or `parabolic`
/// b(v|x) = 12 v (x - v) / x^3 (Diemer & Olson family, fragments near x/2).
enum class Daughter { Uniform, Parabolic };
class Breakage {
 public:
  Breakage(const Grid& g, double S0, double alpha, Daughter d);
  void add_rhs(const double* N, double* dndt) const;
  /// For the solid x liquid grid: selection rate of class k, fragments of one class-k parent assigned to
  /// pivot i, and the share of the parent's volume they carry (sum over i = 1; the liquid follows it).
  double selection(std::size_t k) const { return S_[k]; }
  double fragments(std::size_t i, std::size_t k) const { return nik_[i * n_ + k]; }
  double volume_share(std::size_t i, std::size_t k) const { return lik_[i * n_ + k]; }

 private:
  std::size_t n_;
  std::vector<double> S_;    // selection rate of each class, 1/s
  std::vector<double> nik_;  // n*n: fragments of class k assigned to pivot i (i <= k)
  std::vector<double> lik_;  // n*n: share of the parent's volume carried by them
};

/// Exchange between compartments: E[a][b] (1/s) moves particles from a to b, scaled per solid class by
/// class_scale (empty = 1). The state holds `per` entries per compartment; entry p belongs to solid class
/// p / stride. Each flux is subtracted and added as the same number, so every moment is kept exactly.
void add_exchange(const std::vector<std::vector<double>>& E, const std::vector<double>& class_scale, std::size_t per,
                  std::size_t stride, const double* N, double* dndt);
/// Throws std::invalid_argument unless E is empty or nc x nc with rates >= 0 off the diagonal, and
/// class_scale is empty or holds one factor per solid class (n).
void validate_exchange(const std::vector<std::vector<double>>& E, std::size_t nc, const std::vector<double>& class_scale,
                       std::size_t n);

}  // namespace granulate::pbm
