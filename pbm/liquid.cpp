#include "granulate/pbm/liquid.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace granulate::pbm {

Network2D::Network2D(Grid g, LiquidGrid l, std::vector<Compartment> comps, std::vector<std::vector<double>> exchange,
                     std::vector<double> class_scale, AggregationMethod method)
    : g_(std::move(g)),
      l_(std::move(l)),
      comps_(std::move(comps)),
      exchange_(std::move(exchange)),
      class_scale_(std::move(class_scale)),
      agg_(g_, l_, method) {
  const std::size_t n = g_.size(), m = l_.size();
  if (comps_.empty()) throw std::invalid_argument("a population balance needs at least one compartment");
  validate_exchange(exchange_, comps_.size(), class_scale_, n);
  for (const auto& c : comps_) {
    if (!(c.spray_rate >= 0)) throw std::invalid_argument("spray rate must be >= 0");
    if (!(c.porosity >= 0 && c.porosity < 1 && c.porosity_min >= 0 && c.porosity_min <= c.porosity && c.consolidation_rate >= 0))
      throw std::invalid_argument("porosity must satisfy 0 <= porosity_min <= porosity < 1 and consolidation_rate >= 0");
  }
  vol_scratch_.resize(comps_.size());
  drop_.resize(comps_.size());
  for (std::size_t c = 0; c < comps_.size(); ++c) {
    const double vd = comps_[c].spray_droplet;
    if (!(vd >= 0) || !std::isfinite(vd)) throw std::invalid_argument("spray droplet volume must be >= 0");
    if (vd == 0) continue;
    // Where a granule on liquid pivot k lands when a droplet hits it: y_k + v_d between two pivots (the
    // fixed-pivot split keeps its number and liquid), or beyond the last one (it stays there and the rest
    // of the droplet overflows).
    drop_[c].resize(m);
    for (std::size_t k = 0; k < m; ++k) {
      DropTarget& t = drop_[c][k];
      const double y = l_.y[k] + vd;
      const PivotSplit sp = pivot_split(y, l_.y);
      t.lo = sp.lo;
      t.a = sp.a;
      t.over = std::max(0.0, y - l_.y[m - 1]);
    }
  }
  beta_.resize(comps_.size());
  weight_.resize(comps_.size());
  weighted_.resize(n * m);
  share_.assign(comps_.size(), 0);
  beta_eff_.resize(n * n);
  share_scratch_.resize(n);
  for (std::size_t c = 0; c < comps_.size(); ++c)
    if (comps_[c].kernel) set_kernel(c, *comps_[c].kernel);
  surface_.resize(n);
  for (std::size_t i = 0; i < n; ++i) surface_[i] = std::pow(g_.x[i], 2.0 / 3.0);
  break_.resize(comps_.size());
  for (std::size_t c = 0; c < comps_.size(); ++c) {
    const auto& br = comps_[c].breakage;
    if (!br) continue;
    break_[c].assign(n * m * n, BreakTarget{});
    for (std::size_t k = 0; k < n; ++k)
      for (std::size_t ll = 0; ll < m; ++ll)
        for (std::size_t i = 0; i <= k; ++i) {
          BreakTarget& t = break_[c][(k * m + ll) * n + i];
          t.number = br->fragments(i, k);
          if (t.number <= 0) continue;
          const double yd = l_.y[ll] * br->volume_share(i, k) / t.number;  // <= y_l: fragments are smaller
          const PivotSplit sp = pivot_split(yd, l_.y);
          t.lo = sp.lo;
          t.a = sp.a;
        }
  }
}

void Network2D::set_kernel(std::size_t c, const Kernel& k) {
  if (c >= comps_.size()) throw std::invalid_argument("set_kernel: no such compartment");
  const std::size_t n = g_.size();
  comps_[c].kernel = k;
  beta_[c].resize(n * n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) beta_[c][i * n + j] = k(i, j, g_.x[i], g_.x[j]);
}

void Network2D::set_aggregation_weight(std::size_t c, std::vector<double> w) {
  if (c >= comps_.size()) throw std::invalid_argument("set_aggregation_weight: no such compartment");
  if (!w.empty() && w.size() != l_.size())
    throw std::invalid_argument("aggregation weight: " + std::to_string(w.size()) + " values for " + std::to_string(l_.size()) + " liquid classes");
  for (double x : w)
    if (!(x >= 0 && x <= 1)) throw std::invalid_argument("aggregation weight: values must lie in [0, 1]");
  weight_[c] = std::move(w);
}

const double* Network2D::aggregation_numbers(std::size_t c, const double* Nc) const {
  const std::vector<double>& w = weight_[c];
  if (w.empty()) return Nc;
  const std::size_t m = l_.size(), per = g_.size() * m;
  for (std::size_t p = 0; p < per; ++p) weighted_[p] = w[p % m] * Nc[p];
  return weighted_.data();
}

void Network2D::set_aggregation_share(std::size_t c, bool on) {
  if (c >= comps_.size()) throw std::invalid_argument("set_aggregation_share: no such compartment");
  share_[c] = on ? 1 : 0;
}

void liquid_carrying_shares(const double* Nc, std::size_t classes, std::size_t liquid_classes, double* g) {
  for (std::size_t i = 0; i < classes; ++i) {
    double all = 0, wet = 0;
    for (std::size_t k = 0; k < liquid_classes; ++k) {
      all += Nc[i * liquid_classes + k];
      if (k > 0) wet += Nc[i * liquid_classes + k];
    }
    g[i] = all > 0 ? std::clamp(wet / all, 0.0, 1.0) : 0.0;
  }
}

const double* Network2D::effective_kernel(std::size_t c, const double* Nc) const {
  if (!share_[c]) return beta_[c].data();
  const std::size_t n = g_.size();
  double* g = share_scratch_.data();
  liquid_carrying_shares(Nc, n, l_.size(), g);
  const double* b = beta_[c].data();
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) beta_eff_[i * n + j] = b[i * n + j] * g[i] * g[j];
  return beta_eff_.data();
}

void Network2D::apply(const KernelUpdate& u) {
  if (u.exchange) validate_exchange(*u.exchange, comps_.size(), class_scale_, g_.size());
  for (const auto& [c, r] : u.spray_rates)
    if (c >= comps_.size() || !(r >= 0) || !std::isfinite(r)) throw std::invalid_argument("kernel update: bad spray rate or compartment");
  for (const auto& [c, k] : u.kernels) set_kernel(c, k);
  if (u.exchange) exchange_ = *u.exchange;
  for (const auto& [c, r] : u.spray_rates) comps_[c].spray_rate = r;
}

void Network2D::aggregation_pairwise(std::size_t c, const double* N, double* dndt, Aggregation2D::Losses& loss) const {
  if (comps_.at(c).kernel) agg_.add_rhs_pairwise(effective_kernel(c, N), aggregation_numbers(c, N), dndt, loss);
}

void Network2D::model_rhs(const double* N, double* dndt, const double* extras, double* extra) const {
  const std::size_t n = g_.size(), m = l_.size(), per = n * m, nc = comps_.size();
  std::fill(dndt, dndt + per * nc, 0.0);
  double lost_s = 0, lost_l = 0, overflow = 0, sprayed = 0;
  for (std::size_t c = 0; c < nc; ++c) {
    const double* Nc = N + c * per;
    double* dc = dndt + c * per;
    if (comps_[c].kernel) {
      Aggregation2D::Losses loss;
      agg_.add_rhs(effective_kernel(c, Nc), aggregation_numbers(c, Nc), dc, loss);
      lost_s += loss.solid;
      lost_l += loss.liquid;
      overflow += loss.overflow;
    }
    // Breakage: a parent (k, l) breaks at S_k; its fragments on solid pivot i number n_ik and carry the
    // liquid share L_ik y_l, i.e. y_l L_ik / n_ik each, split between the two liquid pivots around it
    // (targets precomputed in break_).
    if (const auto& br = comps_[c].breakage) {
      const BreakTarget* bt = break_[c].data();
      for (std::size_t k = 0; k < n; ++k) {
        const double S = br->selection(k);
        if (S == 0) continue;
        for (std::size_t ll = 0; ll < m; ++ll) {
          const double rate = S * Nc[k * m + ll];
          if (rate == 0) continue;
          dc[k * m + ll] -= rate;
          for (std::size_t i = 0; i <= k; ++i) {
            const BreakTarget& t = bt[(k * m + ll) * n + i];
            if (t.number <= 0) continue;
            dc[i * m + t.lo] += rate * t.number * t.a;
            if (t.a < 1) dc[i * m + t.lo + 1] += rate * t.number * (1 - t.a);
          }
        }
      }
    }
    // Spray: each granule of solid class i receives Q x_i^(2/3) / sum(x^(2/3) N) per second; upwind flux
    // along y moves it up one liquid class, which adds exactly N g liquid volume per second.
    const double Q = comps_[c].spray_rate;
    if (Q > 0) {
      sprayed += Q;
      double W = 0;
      for (std::size_t p = 0; p < per; ++p) W += surface_[p / m] * Nc[p];
      if (W <= 0) {
        overflow += Q;  // nothing to land on
      } else if (!drop_[c].empty()) {
        // Whole droplets: hits per second on this cell, each moving one granule from y_k to y_k + v_d.
        const double vd = comps_[c].spray_droplet;
        for (std::size_t p = 0; p < per; ++p) {
          if (Nc[p] == 0) continue;
          const std::size_t i = p / m, k = p % m;
          const double hits = Q * surface_[i] / (W * vd) * Nc[p];
          const DropTarget& t = drop_[c][k];
          dc[p] -= hits;
          dc[i * m + t.lo] += hits * t.a;
          if (t.a < 1) dc[i * m + t.lo + 1] += hits * (1 - t.a);
          overflow += hits * t.over;
        }
      } else {
        for (std::size_t p = 0; p < per; ++p) {
          if (Nc[p] == 0) continue;
          const std::size_t i = p / m, k = p % m;
          const double gN = Q * surface_[i] / W * Nc[p];  // liquid per second onto this class
          if (k + 1 < m) {
            const double F = gN / (l_.y[k + 1] - l_.y[k]);
            dc[p] -= F;
            dc[p + 1] += F;
          } else {
            overflow += gN;
          }
        }
      }
    }
  }
  add_exchange(exchange_, class_scale_, per, m, N, dndt);
  extra[0] = lost_s;
  extra[1] = lost_l;
  extra[2] = overflow;
  extra[3] = sprayed;
  // Consolidation and porosity mixing: the porosity of a receives the solid volume flowing in from b with
  // b's porosity, d(eps_a)/dt += sum_b E_ba V_b (eps_b - eps_a) / V_a.
  std::vector<double>& V = vol_scratch_;
  for (std::size_t c = 0; c < nc; ++c) {
    V[c] = 0;
    for (std::size_t p = 0; p < per; ++p) V[c] += N[c * per + p] * g_.x[p / m];
  }
  for (std::size_t a = 0; a < nc; ++a) {
    const double eps = extras[4 + a];
    double r = -comps_[a].consolidation_rate * (eps - comps_[a].porosity_min);
    if (V[a] > 0)
      for (std::size_t b = 0; b < exchange_.size(); ++b)
        if (b != a && exchange_[b][a] > 0) r += exchange_[b][a] * V[b] * (extras[4 + b] - eps) / V[a];
    extra[4 + a] = r;
  }
}

void Network2D::jacobian_block(std::size_t c, const double* N, double* J) const {
  const std::size_t n = g_.size(), m = l_.size(), per = n * m;
  std::fill(J, J + per * per, 0.0);
  const double* Nc = N + c * per;
  auto add = [&](std::size_t row, std::size_t col, double v) { J[row * per + col] += v; };
  if (comps_[c].kernel) {
    agg_.add_jacobian(effective_kernel(c, Nc), aggregation_numbers(c, Nc), J);
    // d/dN = d/d(wN) w: the aggregation's columns scaled by their cell's weight (J holds nothing else yet).
    if (const std::vector<double>& w = weight_[c]; !w.empty())
      for (std::size_t row = 0; row < per; ++row)
        for (std::size_t col = 0; col < per; ++col) J[row * per + col] *= w[col % m];
  }
  if (const auto& br = comps_[c].breakage) {  // linear in N: exact
    const BreakTarget* bt = break_[c].data();
    for (std::size_t k = 0; k < n; ++k)
      for (std::size_t ll = 0; ll < m; ++ll) {
        const double S = br->selection(k);
        const std::size_t col = k * m + ll;
        add(col, col, -S);
        for (std::size_t i = 0; i <= k; ++i) {
          const BreakTarget& t = bt[col * n + i];
          if (t.number <= 0) continue;
          add(i * m + t.lo, col, S * t.number * t.a);
          if (t.a < 1) add(i * m + t.lo + 1, col, S * t.number * (1 - t.a));
        }
      }
  }
  const double Q = comps_[c].spray_rate;
  if (Q > 0) {
    double W = 0;
    for (std::size_t p = 0; p < per; ++p) W += surface_[p / m] * Nc[p];
    if (W > 0 && !drop_[c].empty()) {
      for (std::size_t p = 0; p < per; ++p) {
        const std::size_t i = p / m;
        const DropTarget& t = drop_[c][p % m];
        const double d = Q * surface_[i] / (W * comps_[c].spray_droplet);
        add(p, p, -d);
        add(i * m + t.lo, p, d * t.a);
        if (t.a < 1) add(i * m + t.lo + 1, p, d * (1 - t.a));
      }
    } else if (W > 0)
      for (std::size_t p = 0; p < per; ++p) {
        const std::size_t k = p % m;
        if (k + 1 >= m) continue;
        const double d = Q * surface_[p / m] / W / (l_.y[k + 1] - l_.y[k]);
        add(p, p, -d);
        add(p + 1, p, d);
      }
  }
  if (c < exchange_.size()) {
    double out = 0;
    for (std::size_t b = 0; b < exchange_[c].size(); ++b)
      if (b != c) out += exchange_[c][b];
    for (std::size_t p = 0; p < per; ++p) add(p, p, -out * (class_scale_.empty() ? 1.0 : class_scale_[p / m]));
  }
}

}  // namespace granulate::pbm
