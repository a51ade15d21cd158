#include "granulate/pbm/model.hpp"

#include <algorithm>
#include <cmath>

namespace granulate::pbm {

std::vector<double> exponential_classes(const Grid& g, double N0, double v0) {
  std::vector<double> N(g.size());
  for (std::size_t i = 0; i < g.size(); ++i) N[i] = N0 * (std::exp(-g.edge[i] / v0) - std::exp(-g.edge[i + 1] / v0));
  return N;
}

Compartment1D::Compartment1D(Grid g, std::optional<Aggregation> agg, std::optional<Breakage> brk)
    : grid_(std::move(g)), agg_(std::move(agg)), brk_(std::move(brk)), scratch_(2 * grid_.size()) {}

double Compartment1D::rhs(const std::vector<double>& N, std::vector<double>& dndt) const {
  std::fill(dndt.begin(), dndt.end(), 0.0);
  double lost = 0;
  if (agg_) lost += agg_->add_rhs(N.data(), dndt.data(), scratch_.data());
  if (brk_) brk_->add_rhs(N.data(), dndt.data());
  return lost;
}

Solution integrate(const Compartment1D& c, const std::vector<double>& N0, const std::vector<double>& times, const SolverOptions& opt) {
  const std::size_t n = c.grid().size();
  double Nref = 0, Vref = 0;
  for (std::size_t i = 0; i < n; ++i) {
    Nref += N0[i];
    Vref += N0[i] * c.grid().x[i];
  }
  if (!(Nref > 0)) throw CvodeError("initial distribution is empty");
  // State: y_i = N_i / Nref, y_n = lost volume / Vref.
  std::vector<double> Nw(n), dn(n);
  auto f = [&](double, const double* y, double* yd) {
    for (std::size_t i = 0; i < n; ++i) Nw[i] = y[i] * Nref;
    const double lost = c.rhs(Nw, dn);
    for (std::size_t i = 0; i < n; ++i) yd[i] = dn[i] / Nref;
    yd[n] = lost / Vref;
  };
  Cvode cv(n + 1, f, opt.linear);
  std::vector<double> y(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) y[i] = N0[i] / Nref;
  const double t0 = times.empty() ? 0.0 : std::min(0.0, times.front());
  cv.init(t0, y);
  cv.tolerances(opt.rtol, std::vector<double>(n + 1, opt.atol_scale));
  cv.nonnegative();
  cv.set_max_steps(opt.max_steps);
  Solution s;
  for (double t : times) {
    if (t > t0) cv.advance(t, y);
    s.times.push_back(t);
    std::vector<double> N(n);
    for (std::size_t i = 0; i < n; ++i) N[i] = y[i] * Nref;
    s.N.push_back(std::move(N));
    s.lost_volume.push_back(y[n] * Vref);
  }
  s.stats = cv.stats();
  return s;
}

}  // namespace granulate::pbm
