#include "granulate/pbm/liquid.hpp"

#include <cmath>
#include <stdexcept>

namespace granulate::pbm {

LiquidGrid LiquidGrid::make(double l_min, double ratio, std::size_t n) {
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

Network2D::Network2D(Grid g, LiquidGrid l, std::vector<Compartment> comps, std::vector<std::vector<double>> exchange,
                     std::vector<double> class_scale)
    : g_(std::move(g)), l_(std::move(l)), comps_(std::move(comps)), exchange_(std::move(exchange)), class_scale_(std::move(class_scale)) {
  const std::size_t n = g_.size(), m = l_.size();
  if (comps_.empty()) throw std::invalid_argument("a population balance needs at least one compartment");
  validate_exchange(exchange_, comps_.size(), class_scale_, n);
  for (const auto& c : comps_) {
    if (!(c.spray_rate >= 0)) throw std::invalid_argument("spray rate must be >= 0");
    if (!(c.porosity >= 0 && c.porosity < 1 && c.porosity_min >= 0 && c.porosity_min <= c.porosity && c.consolidation_rate >= 0))
      throw std::invalid_argument("porosity must satisfy 0 <= porosity_min <= porosity < 1 and consolidation_rate >= 0");
  }
  vol_scratch_.resize(comps_.size());
  s_lo_.assign(n * n, long(n));
  s_a_.assign(n * n, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      const double v = g_.x[i] + g_.x[j];
      long lo = g_.locate(v);
      if (lo >= long(n)) continue;  // off the grid
      if (v < g_.x[lo]) --lo;
      // Beyond the last pivot the aggregate leaves the grid (counted with its liquid): a volume-keeping
      // weight there, as in 1-D, would not keep the liquid volume too.
      if (lo + 1 >= long(n)) continue;
      s_lo_[i * n + j] = lo;
      s_a_[i * n + j] = (g_.x[lo + 1] - v) / (g_.x[lo + 1] - g_.x[lo]);
    }
  l_lo_.assign(m * m, long(m) - 1);
  l_a_.assign(m * m, 1.0);
  for (std::size_t k = 0; k < m; ++k)
    for (std::size_t q = 0; q < m; ++q) {
      const double y = l_.y[k] + l_.y[q];
      std::size_t lo = 0;
      while (lo + 1 < m && l_.y[lo + 1] <= y) ++lo;
      if (lo + 1 >= m) continue;  // at or beyond the top pivot: top class, excess counted as overflow
      l_lo_[k * m + q] = long(lo);
      l_a_[k * m + q] = (l_.y[lo + 1] - y) / (l_.y[lo + 1] - l_.y[lo]);
    }
  beta_.resize(comps_.size());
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
          std::size_t lo = 0;
          while (lo + 1 < m && l_.y[lo + 1] <= yd) ++lo;
          t.lo = lo;
          t.a = lo + 1 < m ? (l_.y[lo + 1] - yd) / (l_.y[lo + 1] - l_.y[lo]) : 1.0;
        }
  }
}

bool Network2D::split(std::size_t i, std::size_t j, std::size_t k, std::size_t kk, std::size_t t[4], double w[4]) const {
  const std::size_t n = g_.size(), m = l_.size();
  const long slo = s_lo_[i * n + j];
  if (slo >= long(n)) return false;
  const double as = s_a_[i * n + j];
  const long llo = l_lo_[k * m + kk];
  const double al = l_a_[k * m + kk];
  const bool s_two = std::size_t(slo) + 1 < n, l_two = std::size_t(llo) + 1 < m;
  t[0] = std::size_t(slo) * m + std::size_t(llo);
  t[1] = t[0] + 1;
  t[2] = t[0] + m;
  t[3] = t[0] + m + 1;
  w[0] = as * (l_two ? al : 1.0);
  w[1] = l_two ? as * (1 - al) : 0.0;
  w[2] = s_two ? (1 - as) * (l_two ? al : 1.0) : 0.0;
  w[3] = s_two && l_two ? (1 - as) * (1 - al) : 0.0;
  return true;
}

void Network2D::set_kernel(std::size_t c, const Kernel& k) {
  if (c >= comps_.size()) throw std::invalid_argument("set_kernel: no such compartment");
  const std::size_t n = g_.size();
  comps_[c].kernel = k;
  beta_[c].resize(n * n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) beta_[c][i * n + j] = k(i, j, g_.x[i], g_.x[j]);
}

void Network2D::model_rhs(const double* N, double* dndt, const double* extras, double* extra) const {
  const std::size_t n = g_.size(), m = l_.size(), per = n * m, nc = comps_.size();
  std::fill(dndt, dndt + per * nc, 0.0);
  double lost_s = 0, lost_l = 0, overflow = 0, sprayed = 0;
  const double ytop = l_.y[m - 1];
  for (std::size_t c = 0; c < nc; ++c) {
    const double* Nc = N + c * per;
    double* dc = dndt + c * per;
    // Aggregation over unordered pairs of (x, y) classes: O((n m)^2) per compartment.
    if (comps_[c].kernel) {
      const double* beta = beta_[c].data();
      for (std::size_t p = 0; p < per; ++p) {
        if (Nc[p] == 0) continue;
        const std::size_t i = p / m, k = p % m;
        for (std::size_t q = 0; q <= p; ++q) {
          if (Nc[q] == 0) continue;
          const std::size_t j = q / m, kk = q % m;
          const double w = (p == q ? 0.5 : 1.0) * beta[i * n + j] * Nc[p] * Nc[q];
          if (w == 0) continue;
          dc[p] -= w;
          dc[q] -= w;
          std::size_t t[4];
          double share[4];
          if (!split(i, j, k, kk, t, share)) {  // off the solid grid: counted, with its liquid
            lost_s += w * (g_.x[i] + g_.x[j]);
            lost_l += w * (l_.y[k] + l_.y[kk]);
            continue;
          }
          if (l_lo_[k * m + kk] == long(m) - 1) overflow += w * (l_.y[k] + l_.y[kk] - ytop);
          for (int z = 0; z < 4; ++z)
            if (share[z] != 0) dc[t[z]] += w * share[z];
        }
      }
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
    const double* beta = beta_[c].data();
    for (std::size_t p = 0; p < per; ++p)
      for (std::size_t q = 0; q <= p; ++q) {
        const std::size_t i = p / m, k = p % m, j = q / m, kk = q % m;
        const double b = beta[i * n + j];
        if (b == 0 || (Nc[p] == 0 && Nc[q] == 0)) continue;
        // w = f b N_p N_q: derivatives with respect to N_p and N_q.
        double dwp, dwq;
        if (p == q) { dwp = b * Nc[p]; dwq = 0; }
        else { dwp = b * Nc[q]; dwq = b * Nc[p]; }
        // Losses from p and q.
        add(p, p, -dwp); add(q, p, -dwp);
        if (p != q) { add(p, q, -dwq); add(q, q, -dwq); }
        std::size_t t[4];
        double w[4];
        if (!split(i, j, k, kk, t, w)) continue;
        for (int z = 0; z < 4; ++z) {
          if (w[z] == 0) continue;
          add(t[z], p, w[z] * dwp);
          if (p != q) add(t[z], q, w[z] * dwq);
        }
      }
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
    if (W > 0)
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
