#pragma once
// Two internal coordinates: granule solid volume x (geometric grid) and liquid volume y (class 0 = dry,
// y = 0; then a geometric grid), as in the Ramachandran group's granulation PBMs. Aggregation by the cell
// average or fixed pivot technique in both coordinates (Aggregation2D, factorised to O(n_x^2 n_y)), which
// conserves number, solid and liquid volume; spray adds liquid by an upwind flux along y that adds exactly
// the sprayed volume.
#include <optional>
#include <vector>

#include "granulate/pbm/aggregation2d.hpp"
#include "granulate/pbm/grid.hpp"
#include "granulate/pbm/kernels.hpp"
#include "granulate/pbm/mechanisms.hpp"

namespace granulate::pbm {

/// The liquid-carrying share of each solid class in one compartment's numbers Nc (classes x liquid classes,
/// row-major): the numbers above the dry liquid class over all of the class's, in [0, 1], 0 for an empty
/// class. Written to g (classes entries). Network2D's aggregation share (set_aggregation_share) is this.
void liquid_carrying_shares(const double* Nc, std::size_t classes, std::size_t liquid_classes, double* g);

/// N compartments on an (x, y) grid. State index ((c n_x + i) n_y + k). Extras, in this order: solid volume
/// leaving the x grid, liquid leaving with it, liquid overflowing the top y class, liquid sprayed, then the
/// porosity of each compartment.
class Network2D {
 public:
  struct Compartment {
    std::optional<Kernel> kernel;  // aggregation kernel on solid classes (none: no aggregation)
    double spray_rate = 0;         // liquid volume per second sprayed into this compartment, m^3/s
    // Spray in whole droplets of this volume (m^3): a granule of solid class i is hit at Q x_i^(2/3) /
    // (sum(x^(2/3) N) v_d) per second and its liquid rises by v_d (split onto the two liquid pivots around
    // the new content, number and liquid conserved). 0: a continuous upwind drift along y.
    double spray_droplet = 0;
    // Consolidation: one intragranular porosity per compartment, d(eps)/dt = -rate (eps - eps_min), mixed
    // between compartments by the solid volume that the exchange carries.
    double porosity = 0.3, porosity_min = 0.3, consolidation_rate = 0;
    // Breakage: fixed pivot in x as in 1-D; each fragment carries liquid in proportion to its solid
    // volume, placed on the liquid pivots by the fixed pivot split (number, solid and liquid conserved).
    std::optional<Breakage> breakage;
  };
  Network2D(Grid g, LiquidGrid l, std::vector<Compartment> comps, std::vector<std::vector<double>> exchange = {},
            std::vector<double> class_scale = {}, AggregationMethod method = AggregationMethod::CellAverage);

  const Grid& grid() const { return g_; }
  const LiquidGrid& liquid_grid() const { return l_; }
  AggregationMethod method() const { return agg_.method(); }
  /// Aggregation rates of compartment c by the sum over all pairs of cells (test reference; see Aggregation2D).
  void aggregation_pairwise(std::size_t c, const double* N, double* dndt, Aggregation2D::Losses& loss) const;
  std::size_t compartments() const { return comps_.size(); }
  /// Replaces (or switches on) the aggregation kernel of compartment c; see integrate_model's trigger hook.
  void set_kernel(std::size_t c, const Kernel& k);
  /// Applies a trigger's update (kernels, exchange, spray rates).
  void apply(const KernelUpdate& u);
  /// Weights the aggregation of compartment c by liquid class: the kernel between cells (i, k) and (j, l)
  /// becomes beta_ij w_k w_l (w: n_y values in [0, 1]; empty: 1 everywhere, the default). Aggregation is
  /// then the unweighted form evaluated on the weighted numbers w_k N_ik (every birth and death term is a
  /// product of the two partners' numbers), so the factorisation, the discretisation's conservation and
  /// the Jacobian (columns scaled by w) carry over. The coupling's use: w = 0 on the dry class, 1 above,
  /// so that only granules carrying liquid coalesce and the kernel is per pair of them (docs/pbm.md,
  /// "Aggregation of the granules that carry liquid").
  void set_aggregation_weight(std::size_t c, std::vector<double> w);
  /// Scales the aggregation kernel of compartment c by the liquid-carrying shares of the two solid classes
  /// (on: beta_ij g_i g_j with g_i = sum_{k>=1} N_ik / sum_k N_ik, 0 for an empty class), acting on every
  /// granule: a kernel per pair of liquid-carrying granules as a mean field over each class, so that it
  /// follows the wetting between two kernel updates. The state dependence of g is left out of the
  /// Jacobian block (a preconditioner: iterations, not the answer). docs/pbm.md, "The liquid-carrying share".
  void set_aggregation_share(std::size_t c, bool on);
  std::size_t state_size() const { return comps_.size() * g_.size() * l_.size(); }
  std::size_t extra_size() const { return 4 + comps_.size(); }
  double solid_volume(std::size_t q) const { return g_.x[(q / l_.size()) % g_.size()]; }
  double liquid_volume(std::size_t q) const { return l_.y[q % l_.size()]; }
  std::size_t solid_class(std::size_t q) const { return (q / l_.size()) % g_.size(); }
  std::size_t compartment_of(std::size_t q) const { return q / (l_.size() * g_.size()); }
  double extra_initial(std::size_t e) const { return e < 4 ? 0.0 : comps_[e - 4].porosity; }
  double extra_scale(std::size_t e, double v_ref) const { return e < 4 ? v_ref : 1.0; }
  void model_rhs(const double* N, double* dndt, const double* extras, double* extra_rates) const;
  /// Preconditioner blocks: one per compartment, of size block_size(), the Jacobian of that compartment's
  /// aggregation, spray (at fixed total surface) and exchange outflow with respect to its own numbers
  /// (row-major). Coupling between compartments and the extras is left out (block Jacobi).
  std::size_t block_size() const { return g_.size() * l_.size(); }
  void jacobian_block(std::size_t c, const double* N, double* J) const;

 private:
  Grid g_;
  LiquidGrid l_;
  std::vector<Compartment> comps_;
  std::vector<std::vector<double>> exchange_;
  std::vector<double> class_scale_;          // per solid class exchange factor (empty = 1)
  Aggregation2D agg_;
  std::vector<std::vector<double>> beta_;  // per compartment, n_x * n_x
  std::vector<std::vector<double>> weight_;  // per compartment: aggregation weight per liquid class (empty: 1)
  mutable std::vector<double> weighted_;     // scratch: w_k N_ik of one compartment
  std::vector<char> share_;                  // per compartment: kernel scaled by the classes' liquid-carrying shares
  mutable std::vector<double> beta_eff_, share_scratch_;  // scratch: that kernel (n x n), the shares (n)
  /// The numbers aggregation sees in compartment c: Nc itself, or w_k Nc in weighted_.
  const double* aggregation_numbers(std::size_t c, const double* Nc) const;
  /// beta of compartment c as aggregation uses it at its numbers Nc: beta_ itself, or scaled by the classes'
  /// liquid-carrying shares in beta_eff_.
  const double* effective_kernel(std::size_t c, const double* Nc) const;
  std::vector<double> surface_;            // x^(2/3): spray is shared in proportion to granule surface
  mutable std::vector<double> vol_scratch_;
  struct BreakTarget {
    double number = 0;  // fragments per parent on this solid pivot
    std::size_t lo = 0; // lower liquid pivot of their liquid content
    double a = 1;       // number share of the lower liquid pivot
  };
  std::vector<std::vector<BreakTarget>> break_;  // per compartment: (parent k, l) x fragment pivot i
  struct DropTarget {
    std::size_t lo = 0;  // lower liquid pivot of y_k + v_d
    double a = 1;        // number share of that pivot (the rest goes one up)
    double over = 0;     // liquid beyond the last pivot per hit (overflow), m^3
  };
  std::vector<std::vector<DropTarget>> drop_;  // per compartment with droplets: per liquid pivot k
};

}  // namespace granulate::pbm
