#pragma once
// Aggregation on the solid x liquid grid, factorised so that a right-hand side costs O(n_x^2 n_y) instead of
// the O((n_x n_y)^2) of a sum over all pairs of cells.
//
// Why it factorises: an aggregate of cells (i, k) and (j, l) has solid volume x_i + x_j and liquid volume
// y_k + y_l, and the kernel depends on the solid classes only. For a fixed solid pair, take k >= l: as l
// runs over 0..k-1 the liquid sum y_k + y_l grows monotonically, so the partners fall into a few contiguous
// runs ("segments") that all land in the same liquid cell (cell average) or between the same two liquid
// pivots (fixed pivot). What a segment contributes is linear in the partners' numbers and liquid volumes,
// so it is a difference of two prefix sums of the partner row. A solid pair then costs O(n_y) and the whole
// right-hand side O(n_x^2 n_y) (plus O(n_x n_y) for the prefix sums).
//
// Discretisations (both conserve number, solid volume and liquid volume of every birth on the grid):
// - cell average (Kumar, Peglow, Warnecke, Heinrich 2008, the 2-D form of Kumar et al. 2006): births are
//   collected per cell with their solid and liquid volume, then placed on the four pivots around the
//   cell's average (x, y) with bilinear weights;
// - fixed pivot (Kumar & Ramkrishna 1996 in each coordinate): each aggregate is split over the four pivots
//   around it by the tensor product of the 1-D shares.
// Edges of the grid, the same for both: an aggregate whose solid volume exceeds the last solid pivot leaves
// the grid with its liquid (counted); one whose liquid exceeds the top liquid pivot goes to the top liquid
// class and the excess liquid is counted as overflow.
#include <cstddef>
#include <vector>

#include "granulate/pbm/grid.hpp"
#include "granulate/pbm/mechanisms.hpp"

namespace granulate::pbm {

class Aggregation2D {
 public:
  Aggregation2D(const Grid& g, const LiquidGrid& l, AggregationMethod m);
  AggregationMethod method() const { return method_; }

  struct Losses {
    double solid = 0, liquid = 0;  // volume rates leaving the solid grid, m^3/s
    double overflow = 0;           // liquid rate above the top liquid pivot, m^3/s
  };
  /// Adds the aggregation dN/dt of one compartment (numbers N, index i n_y + k) with kernel beta (n_x x n_x,
  /// row-major) to dndt and the edge losses to `loss`. No allocation; not reentrant (uses member scratch).
  void add_rhs(const double* beta, const double* N, double* dndt, Losses& loss) const;
  /// The same by the sum over all pairs of cells, O((n_x n_y)^2): the reference the factorised form is
  /// tested against (and the cost it avoids, for the benchmark).
  void add_rhs_pairwise(const double* beta, const double* N, double* dndt, Losses& loss) const;
  /// Adds d(aggregation)/dN to the row-major block J (n_x n_y square). Exact for the fixed pivot technique;
  /// for the cell average technique it is the fixed pivot Jacobian, a close approximation that serves the
  /// preconditioner (it changes the linear iterations, never the answer).
  void add_jacobian(const double* beta, const double* N, double* J) const;

 private:
  static constexpr long kOff = -1;  // solid target meaning "leaves the grid"
  struct Segment {
    unsigned begin, end;  // partner liquid classes l in [begin, end)
    unsigned target;      // liquid cell (CA) or lower liquid pivot (FP); n_y = top class with overflow
  };
  /// Liquid target of an aggregate with liquid volume y under this method: cell (CA) or lower pivot (FP);
  /// n_y when y reaches the top pivot.
  unsigned liquid_target(double y) const;
  /// Adds to num/liq (size n_y + 1, by liquid target) the number and liquid volume of the aggregates of row
  /// a with the strictly smaller liquid classes of row b, from b's prefix sums Pb (number) and PYb (liquid).
  void liquid_part(const double* a, const double* Pb, const double* PYb, double* num, double* liq) const;
  /// Births of the solid pair (i, j) at rate w per unit of num/liq: placed (FP) or collected per cell (CA).
  void place(std::size_t i, std::size_t j, double w, const double* num, const double* liq, double* dndt, Losses& loss) const;
  /// CA: empties the per-cell birth accumulators (FP: nothing).
  void clear_cells() const;
  /// CA: places the births collected per cell on the four pivots around each cell's average.
  void place_cells(double* dndt) const;
  /// Fixed pivot tensor split of the aggregate of cells (i, k) and (j, l); false when it leaves the grid.
  bool split(std::size_t i, std::size_t j, std::size_t k, std::size_t l, std::size_t t[4], double w[4]) const;

  AggregationMethod method_;
  std::size_t n_, m_;
  std::vector<double> x_, y_, yedge_;   // solid pivots, liquid pivots, liquid edges
  std::vector<long> cell_;              // n x n: solid cell of x_i + x_j (CA); kOff = off the grid
  std::vector<long> fs_lo_;             // n x n: lower solid pivot (FP); kOff = off the grid
  std::vector<double> fs_a_;            // its share
  std::vector<unsigned> fl_lo_;         // m x m: lower liquid pivot (FP); m = top class
  std::vector<double> fl_a_;            // its share
  std::vector<Segment> seg_;            // segments of every k = 0..n_y-1, in order
  std::vector<std::size_t> seg_begin_;  // n_y + 1 offsets into seg_
  std::vector<unsigned> diag_;          // liquid target of (k, k)
  // Scratch, per right-hand side: prefix sums of every solid row (number, liquid), row totals, per-pair
  // liquid targets, cell-average accumulators (births, solid and liquid volume) per cell plus a top row.
  mutable std::vector<double> P_, PY_, R_, RY_, num_, liq_, B_, X_, Y_;
};

}  // namespace granulate::pbm
