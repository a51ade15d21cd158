#pragma once
// One well-mixed compartment, 1-D (solid volume): aggregation and breakage on a geometric grid, integrated
// with CVODE. The state is the number per class scaled by a reference number (so that absolute
// tolerances are meaningful), plus the volume that has left the top of the grid.
#include <algorithm>
#include <cmath>
#include <functional>
#include <initializer_list>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "granulate/pbm/cvode.hpp"
#include "granulate/pbm/mechanisms.hpp"

namespace granulate::pbm {

struct Moments {
  double m0 = 0, m1 = 0, m2 = 0;
};
inline Moments moments(const Grid& g, const std::vector<double>& N) {
  Moments m;
  for (std::size_t i = 0; i < g.size(); ++i) {
    m.m0 += N[i];
    m.m1 += N[i] * g.x[i];
    m.m2 += N[i] * g.x[i] * g.x[i];
  }
  return m;
}

/// Volume-based percentile diameters (equivalent spheres) of a class distribution, p in (0, 1): linear in
/// log(diameter) across the class where the cumulative volume passes p; 0 for an empty distribution.
double percentile_diameter(const Grid& g, const double* N, double p);

/// Numbers per class of an exponential number density n(v) = (N0/v0) exp(-v/v0), integrated exactly over
/// each class (the standard initial condition of the analytic aggregation and breakage solutions).
std::vector<double> exponential_classes(const Grid& g, double N0, double v0);
/// The same density with number and volume conserved: each cell's exact number and volume integrals are
/// placed on the two pivots around the cell's mean volume (the cell average rule), so M0 and M1 of the
/// classes equal the exact integrals over the grid; only the first half-cell below x_0 and the last above
/// x_{n-1} keep their volume on that pivot instead. The default of `granulate pbm`.
std::vector<double> exponential_classes_conserving(const Grid& g, double N0, double v0);

/// The output times: an explicit list, or evenly spaced up to an end time generated one at a time (a run
/// with millions of outputs never holds their list).
class OutputTimes {
 public:
  OutputTimes(std::initializer_list<double> t) : list_(t) {}
  OutputTimes(std::vector<double> t) : list_(std::move(t)) {}
  /// 0, dt, 2 dt, ..., end (the last one at end exactly).
  static OutputTimes uniform(double dt, double end) {
    OutputTimes o(std::vector<double>{});
    o.dt_ = dt;
    o.end_ = end;
    const double count = std::ceil(end / dt - 1e-9) + 1;
    if (!(dt > 0) || !(count < 1e15)) throw std::invalid_argument("output times: end / interval too large or not positive");
    o.count_ = std::size_t(count);
    return o;
  }
  std::size_t size() const { return dt_ > 0 ? count_ : list_.size(); }
  bool empty() const { return size() == 0; }
  double operator[](std::size_t k) const { return dt_ > 0 ? (k + 1 >= count_ ? end_ : std::min(double(k) * dt_, end_)) : list_[k]; }

 private:
  std::vector<double> list_;
  double dt_ = 0, end_ = 0;
  std::size_t count_ = 0;
};

/// Where an integration can restart from exactly (integrate_model's `on_restart` and `resume`): the scaled
/// state at a (re)start point, the scaling, the output being worked towards and what came before. Resuming
/// from it continues bit for bit as the run that wrote it (a coupled run's checkpoint, docs/coupling.md).
struct RestartState {
  double t = 0;
  std::vector<double> y;           // numbers / Nref, then extras / their scales
  double Nref = 0, Vref = 0;       // the scaling of the first start
  std::size_t output_index = 0;    // index in the output times of the next output
  std::size_t outputs_done = 0;    // outputs produced before this point
  std::vector<double> trigger_times;
  std::vector<std::string> trigger_reasons;
  long stats[7] = {0, 0, 0, 0, 0, 0, 0};  // CvodeStats so far, in its field order
};

struct SolverOptions {
  double rtol = 1e-6;
  double atol_scale = 1e-10;  // absolute tolerance relative to the reference number
  std::optional<LinearSolver> linear;  // default: dense up to 200 unknowns, matrix-free SPGMR above
  long max_steps = 100000;
  std::optional<bool> preconditioner;  // compartment-block Jacobi for SPGMR; default: with >= 2 compartments
  std::function<bool()> should_stop;    // checked in every RHS and preconditioner setup (a signal: stop at once)
  bool keep_history = true;             // false: Solution holds only the latest output (a streaming writer)
  /// Called at the start and after every trigger's update, at the point a restart would continue from.
  std::function<void(const RestartState&)> on_restart;
  /// Continue from this point instead of N0 at the first output time.
  const RestartState* resume = nullptr;
};

/// Conditions that stop the integration so the caller can refresh the kernels (the coupling asks for a new
/// DEM window there). Each is a relative change since the last trigger; 0 switches it off. Found exactly by
/// CVODE root finding.
struct Triggers {
  double mean_size_change = 0;    // |v_mean / v_mean,ref - 1| over all compartments (v_mean = M1 / M0)
  double class_number_change = 0;  // max over classes and compartments of |N - N_ref| / (N_ref + 1e-6 N_tot,ref)
  double liquid_content_change = 0;  // max over compartments of |L_c - L_c,ref| / L_c,ref (from dry: relative to the compartment's solid volume)
  double interval = 0;            // s since the last firing (fixed-interval coupling)
  std::vector<double> events;     // process event times (s, ascending): a root at each (spray on / off)
  double d50_change = 0;          // |d50 / d50_ref - 1| of the whole bed (all compartments; percentile_diameter)
  double population_change = 0;   // max over compartments of |P_c - P_c,ref| / P_c,ref (P: the compartment's number; an
                                  // empty reference compartment relative to the whole population)
  bool active() const {
    return mean_size_change > 0 || class_number_change > 0 || liquid_content_change > 0 || interval > 0 || !events.empty() ||
           d50_change > 0 || population_change > 0;
  }
};

/// N well-mixed compartments on one 1-D grid, each with its own aggregation (kernel) and breakage, linked
/// by exchange rates: exchange[a][b] (1/s) moves particles of every class from a to b, optionally scaled
/// per class. Every exchange flux is subtracted from a and added to b as the same number, so exchange
/// conserves every moment to round-off.
class Network {
 public:
  struct Compartment {
    std::optional<Aggregation> agg;
    std::optional<Breakage> brk;
  };
  Network(Grid g, std::vector<Compartment> comps, std::vector<std::vector<double>> exchange = {},
          std::vector<double> class_scale = {});
  /// One compartment, no exchange.
  Network(Grid g, std::optional<Aggregation> agg, std::optional<Breakage> brk);
  const Grid& grid() const { return grid_; }
  std::size_t compartments() const { return comps_.size(); }
  /// Replaces the aggregation kernel of compartment c (e.g. from a new DEM window); the caller re-initialises
  /// the integrator (integrate_model does so after its trigger hook). Throws if c has no aggregation.
  void set_kernel(std::size_t c, const Kernel& k) {
    if (c >= comps_.size() || !comps_[c].agg) throw std::invalid_argument("set_kernel: compartment without aggregation");
    comps_[c].agg->set_kernel(k);
  }
  /// Applies a trigger's update (kernels, exchange); a spray rate is refused (no liquid coordinate).
  void apply(const KernelUpdate& u);
  /// dN/dt for N (compartment-major, nc x n); writes the volume loss rate of each compartment into lost
  /// (may be null); returns the total loss rate.
  double rhs(const double* N, double* dndt, double* lost) const;
  /// Single-compartment convenience form.
  double rhs(const std::vector<double>& N, std::vector<double>& dndt) const { return rhs(N.data(), dndt.data(), nullptr); }

  // Model interface of integrate_model(): states, one extra integrated rate (the lost volume), the solid
  // volume carried by each state, and the right-hand side.
  std::size_t state_size() const { return grid_.size() * comps_.size(); }
  std::size_t extra_size() const { return 1; }
  double solid_volume(std::size_t q) const { return grid_.x[q % grid_.size()]; }
  double liquid_volume(std::size_t) const { return 0; }
  std::size_t solid_class(std::size_t q) const { return q % grid_.size(); }
  std::size_t compartment_of(std::size_t q) const { return q / grid_.size(); }
  double extra_initial(std::size_t) const { return 0; }
  double extra_scale(std::size_t, double v_ref) const { return v_ref; }
  void model_rhs(const double* N, double* dndt, const double*, double* extra) const { extra[0] = rhs(N, dndt, nullptr); }

 private:
  Grid grid_;
  std::vector<Compartment> comps_;
  std::vector<std::vector<double>> exchange_;
  std::vector<double> class_scale_;
  mutable std::vector<double> scratch_;
};
using Compartment1D = Network;

/// Integrates from N0 (numbers per class, compartment-major) over the given output times.
struct Solution {
  std::size_t first = 0;  // index of times[0] among all outputs (> 0 when keep_history is off)
  bool interrupted = false;  // stopped by SolverOptions::should_stop
  std::vector<double> times;
  std::vector<std::vector<double>> N;  // at each output time, nc x n
  std::vector<std::vector<double>> extras;  // every extra integrated quantity of the model, at each output time
  /// Volume that has left the grid by output t (the first extra of every model).
  double lost_volume(std::size_t t) const { return extras[t].empty() ? 0.0 : extras[t][0]; }
  std::vector<double> trigger_times;   // times at which a trigger fired
  std::vector<std::string> trigger_reasons;  // which one, at each (trigger_name)
  CvodeStats stats;
};
Solution integrate(const Network& c, const std::vector<double>& N0, const OutputTimes& times, const SolverOptions& opt,
                   const Triggers& triggers = {});

/// A solver failure part-way: the message of the failing CVODE call, and every output reached before it.
class IntegrationFailure : public CvodeError {
 public:
  IntegrationFailure(const std::string& what, Solution partial) : CvodeError(what), partial_(std::move(partial)) {}
  const Solution& partial() const { return partial_; }

 private:
  Solution partial_;
};

}  // namespace granulate::pbm
