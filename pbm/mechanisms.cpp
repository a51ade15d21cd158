#include "granulate/pbm/mechanisms.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace granulate::pbm {

Aggregation::Aggregation(const Grid& g, const Kernel& k, AggregationMethod m) : x_(g.x), method_(m), n_(g.size()) {
  target_.assign(n_ * n_, long(n_));
  frac_.assign(n_ * n_, 0.0);
  for (std::size_t j = 0; j < n_; ++j)
    for (std::size_t q = 0; q <= j; ++q) {
      const double v = g.x[j] + g.x[q];
      if (method_ == AggregationMethod::CellAverage) {
        // v > x_j, so the cell is >= j; the clamp keeps every index in [j, n] whatever the round-off.
        target_[j * n_ + q] = std::clamp(g.locate(v), long(j), long(n_));
      } else {
        // Lower pivot l with x_l <= v < x_{l+1}; share a of pivot l keeps number and volume.
        long l = std::clamp(g.locate(v), long(j), long(n_));
        if (l >= long(n_)) { target_[j * n_ + q] = long(n_); continue; }
        if (v < g.x[l]) --l;
        if (l + 1 >= long(n_)) {  // between the last pivot and the last edge: keep volume on the last pivot
          target_[j * n_ + q] = long(n_) - 1;
          frac_[j * n_ + q] = v / g.x[n_ - 1];
          continue;
        }
        target_[j * n_ + q] = l;
        frac_[j * n_ + q] = (g.x[l + 1] - v) / (g.x[l + 1] - g.x[l]);
      }
    }
  set_kernel(k);
}

void Aggregation::set_kernel(const Kernel& k) {
  beta_.assign(n_ * n_, 0.0);
  for (std::size_t j = 0; j < n_; ++j)
    for (std::size_t q = 0; q <= j; ++q) beta_[j * n_ + q] = k(j, q, x_[j], x_[q]);
}

double Aggregation::add_rhs(const double* N, double* dndt, double* scratch) const {
  const std::vector<double>& x = x_;
  double lost = 0;
  if (method_ == AggregationMethod::FixedPivot) {
    for (std::size_t j = 0; j < n_; ++j) {
      if (N[j] == 0) continue;
      for (std::size_t q = 0; q <= j; ++q) {
        const double w = (j == q ? 0.5 : 1.0) * beta_[j * n_ + q] * N[j] * N[q];  // events per time
        dndt[j] -= w;
        dndt[q] -= w;
        const long t = target_[j * n_ + q];
        if (t >= long(n_)) { lost += w * (x[j] + x[q]); continue; }
        const double a = frac_[j * n_ + q];
        if (std::size_t(t) + 1 >= n_) { dndt[t] += w * a; continue; }  // a = v / x_last here
        dndt[t] += w * a;
        dndt[t + 1] += w * (1 - a);
      }
    }
    return lost;
  }
  // Cell average: collect births B_i and their volume V_i per cell, then place them on the two pivots
  // around the average volume V_i / B_i.
  double* B = scratch;
  double* V = scratch + n_;
  for (std::size_t i = 0; i < n_; ++i) B[i] = V[i] = 0;
  for (std::size_t j = 0; j < n_; ++j) {
    if (N[j] == 0) continue;
    for (std::size_t q = 0; q <= j; ++q) {
      const double w = (j == q ? 0.5 : 1.0) * beta_[j * n_ + q] * N[j] * N[q];
      dndt[j] -= w;
      dndt[q] -= w;
      const long t = target_[j * n_ + q];
      const double v = x[j] + x[q];
      if (t >= long(n_)) { lost += w * v; continue; }
      B[t] += w;
      V[t] += w * v;
    }
  }
  for (std::size_t i = 0; i < n_; ++i) {
    if (B[i] <= 0) continue;
    const double vb = V[i] / B[i];
    if (vb >= x[i]) {
      if (i + 1 < n_) {
        const double a = (x[i + 1] - vb) / (x[i + 1] - x[i]);
        dndt[i] += a * B[i];
        dndt[i + 1] += (1 - a) * B[i];
      } else {
        dndt[i] += V[i] / x[i];  // last class: keep the volume (number slightly off), documented
      }
    } else {
      if (i > 0) {
        const double a = (vb - x[i - 1]) / (x[i] - x[i - 1]);
        dndt[i] += a * B[i];
        dndt[i - 1] += (1 - a) * B[i];
      } else {
        dndt[0] += V[0] / x[0];
      }
    }
  }
  return lost;
}

namespace {
/// Integral over [a, b] of w(v) b(v|x) where w is linear, w(v) = (v - c) / d.
double lin_moment(Daughter d, double a, double b, double c, double dd, double x) {
  if (b <= a) return 0;
  if (d == Daughter::Uniform) {
    // b(v|x) = 2 / x
    return (2.0 / x) * ((b - c) * (b - c) - (a - c) * (a - c)) / (2 * dd);
  }
  // b(v|x) = 12 v (x - v) / x^3; integrate (v - c)/dd * b numerically-exactly with the antiderivative.
  auto F = [&](double v) {
    // int (v - c) v (x - v) dv = x v^3/3 - v^4/4 - c x v^2/2 + c v^3/3
    return x * v * v * v / 3 - v * v * v * v / 4 - c * x * v * v / 2 + c * v * v * v / 3;
  };
  return 12.0 / (x * x * x) * (F(b) - F(a)) / dd;
}
}  // namespace

Breakage::Breakage(const Grid& g, double S0, double alpha, Daughter d) : n_(g.size()) {
  S_.resize(n_);
  for (std::size_t i = 0; i < n_; ++i) S_[i] = S0 * std::pow(g.x[i], alpha);
  nik_.assign(n_ * n_, 0.0);
  const auto& x = g.x;
  for (std::size_t k = 0; k < n_; ++k)
    for (std::size_t i = 0; i <= k; ++i) {
      double v = 0;
      // Fragments between the lower pivot and pivot i, weight rising to 1 at x_i.
      if (i == 0) v += lin_moment(d, 0.0, std::min(x[0], x[k]), 0.0, x[0], x[k]);  // v/x_0: keeps volume
      else v += lin_moment(d, x[i - 1], x[i], x[i - 1], x[i] - x[i - 1], x[k]);
      // Fragments between pivot i and the next one (below the parent), weight falling from 1.
      if (i < k) {
        const double hi = std::min(x[i + 1], x[k]);
        // (x_{i+1} - v)/(x_{i+1} - x_i) = -(v - x_{i+1}) / (x_{i+1} - x_i)
        v += -lin_moment(d, x[i], hi, x[i + 1], x[i + 1] - x[i], x[k]);
      }
      nik_[i * n_ + k] = v;
    }
  // Volume shares: int hat_i(v) v b(v|x_k) dv / x_k by Simpson's rule on each linear piece (the integrand is
  // a polynomial of degree <= 4), normalised so that the shares of each parent sum to 1 exactly.
  lik_.assign(n_ * n_, 0.0);
  auto b = [&](double v, double xk) { return d == Daughter::Uniform ? 2.0 / xk : 12.0 * v * (xk - v) / (xk * xk * xk); };
  auto simpson = [&](double a, double c, auto&& f) {
    if (c <= a) return 0.0;
    const int K = 16;
    double acc = 0;
    for (int q = 0; q <= K; ++q) acc += (q == 0 || q == K ? 1 : (q % 2 ? 4 : 2)) * f(a + (c - a) * q / K);
    return acc * (c - a) / (3 * K);
  };
  for (std::size_t k = 0; k < n_; ++k) {
    double total = 0;
    for (std::size_t i = 0; i <= k; ++i) {
      double share = 0;
      if (i == 0) share += simpson(0.0, x[0], [&](double v) { return (v / x[0]) * v * b(v, x[k]); });
      else share += simpson(x[i - 1], x[i], [&](double v) { return (v - x[i - 1]) / (x[i] - x[i - 1]) * v * b(v, x[k]); });
      if (i < k) {
        const double hi = std::min(x[i + 1], x[k]);
        share += simpson(x[i], hi, [&](double v) { return (x[i + 1] - v) / (x[i + 1] - x[i]) * v * b(v, x[k]); });
      }
      lik_[i * n_ + k] = share;
      total += share;
    }
    for (std::size_t i = 0; i <= k; ++i) lik_[i * n_ + k] /= total;
  }
}

void Breakage::add_rhs(const double* N, double* dndt) const {
  for (std::size_t i = 0; i < n_; ++i) {
    double b = 0;
    for (std::size_t k = i; k < n_; ++k) b += nik_[i * n_ + k] * S_[k] * N[k];
    dndt[i] += b - S_[i] * N[i];
  }
}

void add_exchange(const std::vector<std::vector<double>>& E, const std::vector<double>& class_scale, std::size_t per,
                  std::size_t stride, const double* N, double* dndt) {
  const std::size_t nc = E.size();
  for (std::size_t a = 0; a < nc; ++a)
    for (std::size_t b = 0; b < nc; ++b) {
      const double rate = E[a][b];
      if (a == b || rate == 0) continue;
      for (std::size_t p = 0; p < per; ++p) {
        const double f = rate * (class_scale.empty() ? 1.0 : class_scale[p / stride]) * N[a * per + p];
        dndt[a * per + p] -= f;
        dndt[b * per + p] += f;
      }
    }
}

void validate_exchange(const std::vector<std::vector<double>>& E, std::size_t nc, const std::vector<double>& class_scale,
                       std::size_t n) {
  if (!class_scale.empty() && class_scale.size() != n)
    throw std::invalid_argument("exchange class scale: one factor per size class expected");
  if (E.empty()) return;
  if (E.size() != nc) throw std::invalid_argument("exchange matrix: one row per compartment expected");
  for (std::size_t a = 0; a < nc; ++a) {
    if (E[a].size() != nc) throw std::invalid_argument("exchange matrix: one column per compartment expected");
    for (std::size_t b = 0; b < nc; ++b)
      if (a != b && !(E[a][b] >= 0)) throw std::invalid_argument("exchange matrix: rates must be >= 0");
  }
}

}  // namespace granulate::pbm
