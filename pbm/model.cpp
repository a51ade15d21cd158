#include "granulate/pbm/model.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace granulate::pbm {

std::vector<double> exponential_classes(const Grid& g, double N0, double v0) {
  std::vector<double> N(g.size());
  for (std::size_t i = 0; i < g.size(); ++i) N[i] = N0 * (std::exp(-g.edge[i] / v0) - std::exp(-g.edge[i + 1] / v0));
  return N;
}

Network::Network(Grid g, std::vector<Compartment> comps, std::vector<std::vector<double>> exchange, std::vector<double> class_scale)
    : grid_(std::move(g)), comps_(std::move(comps)), exchange_(std::move(exchange)), class_scale_(std::move(class_scale)),
      scratch_(2 * grid_.size()) {
  const std::size_t nc = comps_.size();
  if (nc == 0) throw std::invalid_argument("a population balance needs at least one compartment");
  if (!exchange_.empty()) {
    if (exchange_.size() != nc) throw std::invalid_argument("exchange matrix: one row per compartment expected");
    for (std::size_t a = 0; a < nc; ++a) {
      if (exchange_[a].size() != nc) throw std::invalid_argument("exchange matrix: one column per compartment expected");
      for (std::size_t b = 0; b < nc; ++b)
        if (a != b && !(exchange_[a][b] >= 0)) throw std::invalid_argument("exchange matrix: rates must be >= 0");
    }
  }
  if (!class_scale_.empty() && class_scale_.size() != grid_.size())
    throw std::invalid_argument("exchange class scale: one factor per size class expected");
}

Network::Network(Grid g, std::optional<Aggregation> agg, std::optional<Breakage> brk)
    : Network(std::move(g), std::vector<Compartment>{Compartment{std::move(agg), std::move(brk)}}) {}

double Network::rhs(const double* N, double* dndt, double* lost) const {
  const std::size_t n = grid_.size(), nc = comps_.size();
  std::fill(dndt, dndt + n * nc, 0.0);
  double total = 0;
  for (std::size_t c = 0; c < nc; ++c) {
    double l = 0;
    if (comps_[c].agg) l += comps_[c].agg->add_rhs(N + c * n, dndt + c * n, scratch_.data());
    if (comps_[c].brk) comps_[c].brk->add_rhs(N + c * n, dndt + c * n);
    if (lost) lost[c] = l;
    total += l;
  }
  for (std::size_t a = 0; a < exchange_.size(); ++a)
    for (std::size_t b = 0; b < nc; ++b) {
      const double rate = exchange_[a][b];
      if (a == b || rate == 0) continue;
      for (std::size_t i = 0; i < n; ++i) {
        const double f = rate * (class_scale_.empty() ? 1.0 : class_scale_[i]) * N[a * n + i];
        dndt[a * n + i] -= f;
        dndt[b * n + i] += f;
      }
    }
  return total;
}

namespace {
void accumulate(CvodeStats& a, const CvodeStats& b) {
  a.steps += b.steps;
  a.rhs_evals += b.rhs_evals;
  a.jac_evals += b.jac_evals;
  a.lin_iters += b.lin_iters;
  a.err_test_fails += b.err_test_fails;
  a.nonlin_fails += b.nonlin_fails;
  a.roots_found += b.roots_found;
}
}  // namespace

Solution integrate(const Network& c, const std::vector<double>& N0, const std::vector<double>& times, const SolverOptions& opt,
                   const Triggers& trig) {
  const std::size_t n = c.grid().size(), nc = c.compartments(), ns = n * nc;
  if (N0.size() != ns) throw CvodeError("initial state: " + std::to_string(ns) + " values expected, got " + std::to_string(N0.size()));
  double Nref = 0, Vref = 0;
  for (std::size_t q = 0; q < ns; ++q) {
    if (!(N0[q] >= 0)) throw CvodeError("initial state: negative or non-finite number in class " + std::to_string(q % n));
    Nref += N0[q];
    Vref += N0[q] * c.grid().x[q % n];
  }
  if (!(Nref > 0)) throw CvodeError("initial distribution is empty");
  // State: y_q = N_q / Nref, y_ns = lost volume / Vref.
  std::vector<double> Nw(ns), dn(ns);
  auto f = [&](double, const double* y, double* yd) {
    for (std::size_t q = 0; q < ns; ++q) Nw[q] = y[q] * Nref;
    const double lost = c.rhs(Nw.data(), dn.data(), nullptr);
    for (std::size_t q = 0; q < ns; ++q) yd[q] = dn[q] / Nref;
    yd[ns] = lost / Vref;
  };
  const LinearSolver ls = opt.linear ? *opt.linear : (ns + 1 <= 200 ? LinearSolver::Dense : LinearSolver::Spgmr);
  Cvode cv(ns + 1, f, ls);
  std::vector<double> y(ns + 1, 0.0);
  for (std::size_t q = 0; q < ns; ++q) y[q] = N0[q] / Nref;
  const double t0 = times.empty() ? 0.0 : std::min(0.0, times.front());
  cv.init(t0, y);
  cv.tolerances(opt.rtol, std::vector<double>(ns + 1, opt.atol_scale));
  cv.nonnegative();
  cv.set_max_steps(opt.max_steps);
  // Triggers as root functions of the scaled state against a reference state.
  std::vector<double> yref = y;
  auto mean_size = [&](const double* s) {
    double m0 = 0, m1 = 0;
    for (std::size_t q = 0; q < ns; ++q) {
      m0 += s[q];
      m1 += s[q] * c.grid().x[q % n];
    }
    return m0 > 0 ? m1 / m0 : 0.0;
  };
  double ref_mean = mean_size(yref.data()), ref_total = 0;
  for (std::size_t q = 0; q < ns; ++q) ref_total += yref[q];
  if (trig.active()) {
    cv.set_roots(2, [&](double, const double* s, double* g) {
      g[0] = trig.mean_size_change > 0 ? std::fabs(mean_size(s) / ref_mean - 1) - trig.mean_size_change : -1.0;
      double worst = 0;
      if (trig.class_number_change > 0)
        for (std::size_t q = 0; q < ns; ++q) worst = std::max(worst, std::fabs(s[q] - yref[q]) / (yref[q] + 1e-6 * ref_total));
      g[1] = trig.class_number_change > 0 ? worst - trig.class_number_change : -1.0;
    });
  }
  Solution sol;
  double t = t0;
  for (double tout : times) {
    while (tout > t) {
      t = cv.advance(tout, y);
      if (cv.root_found()) {
        sol.trigger_times.push_back(t);
        // The state at a root is interpolated and may hold round-off negatives (|y| ~ atol); the restart
        // must satisfy the constraints, so those are set to zero. Anything larger is an error.
        for (std::size_t q = 0; q <= ns; ++q) {
          if (y[q] < -100 * opt.atol_scale)
            throw CvodeError("state component " + std::to_string(q) + " = " + std::to_string(y[q] * Nref) + " < 0 at t = " + std::to_string(t));
          if (y[q] < 0) y[q] = 0;
        }
        accumulate(sol.stats, cv.stats());  // CVodeReInit restarts the counters
        yref = y;  // a caller would refresh kernels here; standalone: re-arm and restart cleanly
        ref_mean = mean_size(yref.data());
        ref_total = 0;
        for (std::size_t q = 0; q < ns; ++q) ref_total += yref[q];
        cv.init(t, y);
      }
    }
    sol.times.push_back(tout);
    std::vector<double> N(ns);
    for (std::size_t q = 0; q < ns; ++q) N[q] = y[q] * Nref;
    sol.N.push_back(std::move(N));
    sol.lost_volume.push_back(y[ns] * Vref);
  }
  accumulate(sol.stats, cv.stats());
  return sol;
}

}  // namespace granulate::pbm
