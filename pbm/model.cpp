#include "granulate/pbm/model.hpp"

#include "granulate/pbm/integrate.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace granulate::pbm {

double percentile_diameter(const Grid& g, const double* N, double p) {
  double total = 0;
  for (std::size_t i = 0; i < g.size(); ++i) total += N[i] * g.x[i];
  if (!(total > 0)) return 0;
  auto diam = [](double v) { return std::cbrt(6 * v / M_PI); };
  double cum = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    const double f = N[i] * g.x[i] / total;
    if (cum + f >= p && f > 0) {
      // Linear in log(diameter) across the class.
      const double w = (p - cum) / f;
      return std::exp(std::log(diam(g.edge[i])) + w * (std::log(diam(g.edge[i + 1])) - std::log(diam(g.edge[i]))));
    }
    cum += f;
  }
  return diam(g.edge.back());
}

std::vector<double> exponential_classes(const Grid& g, double N0, double v0) {
  std::vector<double> N(g.size());
  for (std::size_t i = 0; i < g.size(); ++i) N[i] = N0 * (std::exp(-g.edge[i] / v0) - std::exp(-g.edge[i + 1] / v0));
  return N;
}

std::vector<double> exponential_classes_conserving(const Grid& g, double N0, double v0) {
  const std::size_t n = g.size();
  std::vector<double> N(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    // Exact cell integrals on [a, b) in units of v0, written with expm1 so that narrow cells far below v0
    // keep their digits: number N0 e^{-u}(1 - e^{-d}), volume N0 v0 e^{-u}((u + 1)(1 - e^{-d}) - d e^{-d}).
    const double u = g.edge[i] / v0, d = (g.edge[i + 1] - g.edge[i]) / v0;
    const double one_minus = -std::expm1(-d);
    const double num = N0 * std::exp(-u) * one_minus;
    const double vol = N0 * v0 * std::exp(-u) * ((u + 1) * one_minus - d * std::exp(-d));
    if (!(num > 0) || !(vol > 0)) continue;
    const double avg = vol / num;  // inside [a, b): between the two pivots around it
    if (avg >= g.x[i] && i + 1 < n) {
      const double a = (g.x[i + 1] - avg) / (g.x[i + 1] - g.x[i]);
      N[i] += a * num;
      N[i + 1] += (1 - a) * num;
    } else if (avg < g.x[i] && i > 0) {
      const double a = (avg - g.x[i - 1]) / (g.x[i] - g.x[i - 1]);
      N[i] += a * num;
      N[i - 1] += (1 - a) * num;
    } else {
      N[i] += vol / g.x[i];  // below the first or above the last pivot: keep the volume
    }
  }
  return N;
}

Network::Network(Grid g, std::vector<Compartment> comps, std::vector<std::vector<double>> exchange, std::vector<double> class_scale)
    : grid_(std::move(g)), comps_(std::move(comps)), exchange_(std::move(exchange)), class_scale_(std::move(class_scale)),
      scratch_(2 * grid_.size()) {
  const std::size_t nc = comps_.size();
  if (nc == 0) throw std::invalid_argument("a population balance needs at least one compartment");
  validate_exchange(exchange_, nc, class_scale_, grid_.size());
}

void Network::apply(const KernelUpdate& u) {
  if (!u.spray_rates.empty()) throw std::invalid_argument("kernel update: a spray rate needs a liquid grid (2-D model)");
  if (u.exchange) validate_exchange(*u.exchange, comps_.size(), class_scale_, grid_.size());
  for (const auto& [c, k] : u.kernels) set_kernel(c, k);
  if (u.exchange) exchange_ = *u.exchange;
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
  add_exchange(exchange_, class_scale_, n, 1, N, dndt);
  return total;
}

Solution integrate(const Network& c, const std::vector<double>& N0, const OutputTimes& times, const SolverOptions& opt,
                   const Triggers& trig) {
  return integrate_model(c, N0, times, opt, trig);
}

}  // namespace granulate::pbm
