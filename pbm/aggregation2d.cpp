#include "granulate/pbm/aggregation2d.hpp"

#include <algorithm>

namespace granulate::pbm {

Aggregation2D::Aggregation2D(const Grid& g, const LiquidGrid& l, AggregationMethod m)
    : method_(m), n_(g.size()), m_(l.size()), x_(g.x), y_(l.y), yedge_(l.edge) {
  const std::size_t n = n_, M = m_;
  // Solid targets. Both methods: an aggregate at or beyond the last pivot leaves the grid (with its
  // liquid), since a volume-keeping weight on the last pivot would not also keep the liquid.
  cell_.assign(n * n, kOff);
  fs_lo_.assign(n * n, kOff);
  fs_a_.assign(n * n, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      const double v = x_[i] + x_[j];
      if (v >= x_[n - 1]) continue;
      long c = g.locate(v);  // v > x_0 > edge_0, and v < x_last < last edge: 0 <= c < n
      cell_[i * n + j] = c;
      if (v < x_[c]) --c;
      fs_lo_[i * n + j] = c;
      fs_a_[i * n + j] = (x_[c + 1] - v) / (x_[c + 1] - x_[c]);
    }
  // Fixed pivot liquid split (the Jacobian uses it for both methods).
  fl_lo_.assign(M * M, unsigned(M));
  fl_a_.assign(M * M, 1.0);
  for (std::size_t k = 0; k < M; ++k)
    for (std::size_t q = 0; q < M; ++q) {
      const double y = y_[k] + y_[q];
      if (y >= y_[M - 1]) continue;  // top class, excess liquid counted as overflow
      std::size_t lo = 0;
      while (y_[lo + 1] <= y) ++lo;
      fl_lo_[k * M + q] = unsigned(lo);
      fl_a_[k * M + q] = (y_[lo + 1] - y) / (y_[lo + 1] - y_[lo]);
    }
  // Segments: for each k, the partners l < k grouped into runs with the same liquid target (the target is
  // non-decreasing in l because y_k + y_l is).
  seg_begin_.assign(M + 1, 0);
  diag_.resize(M);
  for (std::size_t k = 0; k < M; ++k) {
    seg_begin_[k] = seg_.size();
    for (std::size_t q = 0; q < k; ++q) {
      const unsigned t = liquid_target(y_[k] + y_[q]);
      if (!seg_.empty() && seg_.size() > seg_begin_[k] && seg_.back().target == t) {
        seg_.back().end = unsigned(q + 1);
      } else {
        seg_.push_back(Segment{unsigned(q), unsigned(q + 1), t});
      }
    }
    diag_[k] = liquid_target(2 * y_[k]);
  }
  seg_begin_[M] = seg_.size();
  P_.resize(n * (M + 1));
  PY_.resize(n * (M + 1));
  R_.resize(n);
  RY_.resize(n);
  num_.resize(M + 1);
  liq_.resize(M + 1);
  B_.resize(n * M + n);  // cells, then the top liquid class per solid cell (index n M + s)
  X_.resize(n * M + n);
  Y_.resize(n * M + n);
}

unsigned Aggregation2D::liquid_target(double y) const {
  const std::size_t M = m_;
  if (y >= y_[M - 1]) return unsigned(M);
  std::size_t t = 0;
  if (method_ == AggregationMethod::CellAverage) {
    while (yedge_[t + 1] <= y) ++t;  // cell [edge_t, edge_t+1)
  } else {
    while (y_[t + 1] <= y) ++t;  // pivots y_t <= y < y_t+1
  }
  return unsigned(t);
}

void Aggregation2D::liquid_part(const double* a, const double* Pb, const double* PYb, double* num, double* liq) const {
  for (std::size_t k = 1; k < m_; ++k) {
    const double ak = a[k];
    if (ak == 0) continue;
    for (std::size_t s = seg_begin_[k]; s < seg_begin_[k + 1]; ++s) {
      const Segment& g = seg_[s];
      const double nb = Pb[g.end] - Pb[g.begin];
      if (nb == 0) continue;
      const double yb = PYb[g.end] - PYb[g.begin];
      num[g.target] += ak * nb;
      liq[g.target] += ak * (y_[k] * nb + yb);
    }
  }
}

void Aggregation2D::place(std::size_t i, std::size_t j, double w, const double* num, const double* liq, double* dndt, Losses& loss) const {
  const std::size_t n = n_, M = m_;
  const double ytop = y_[M - 1];
  loss.overflow += w * (liq[M] - ytop * num[M]);
  if (method_ == AggregationMethod::CellAverage) {
    const std::size_t s = std::size_t(cell_[i * n + j]);
    const double v = x_[i] + x_[j];
    for (std::size_t t = 0; t < M; ++t) {
      if (num[t] == 0) continue;
      B_[s * M + t] += w * num[t];
      X_[s * M + t] += w * v * num[t];
      Y_[s * M + t] += w * liq[t];
    }
    if (num[M] != 0) {
      B_[n * M + s] += w * num[M];
      X_[n * M + s] += w * v * num[M];
    }
    return;
  }
  const std::size_t lo = std::size_t(fs_lo_[i * n + j]);
  const double a = w * fs_a_[i * n + j], b = w - a;
  double* d0 = dndt + lo * M;
  double* d1 = d0 + M;
  for (std::size_t t = 0; t < M; ++t) {
    if (num[t] == 0) continue;
    // Share of the lower liquid pivot, summed over the aggregates: (y_t+1 num - liq) / (y_t+1 - y_t).
    const double lower = (y_[t + 1] * num[t] - liq[t]) / (y_[t + 1] - y_[t]), upper = num[t] - lower;
    d0[t] += a * lower;
    d0[t + 1] += a * upper;
    d1[t] += b * lower;
    d1[t + 1] += b * upper;
  }
  d0[M - 1] += a * num[M];
  d1[M - 1] += b * num[M];
}

void Aggregation2D::clear_cells() const {
  if (method_ != AggregationMethod::CellAverage) return;
  std::fill(B_.begin(), B_.end(), 0.0);
  std::fill(X_.begin(), X_.end(), 0.0);
  std::fill(Y_.begin(), Y_.end(), 0.0);
}

void Aggregation2D::place_cells(double* dndt) const {
  const std::size_t n = n_, M = m_;
  // Lower pivot and its share for an average u in cell c of pivots p[]: the two pivots around u.
  auto around = [](const std::vector<double>& p, std::size_t c, double u, std::size_t& lo, double& a) {
    if (u >= p[c]) {
      if (c + 1 >= p.size()) { lo = c; a = 1; return; }  // not reached: births stay below the last pivot
      lo = c;
    } else {
      if (c == 0) { lo = 0; a = 1; return; }  // not reached: the first pivot is the lowest possible value
      lo = c - 1;
    }
    a = (p[lo + 1] - u) / (p[lo + 1] - p[lo]);
  };
  for (std::size_t s = 0; s < n; ++s) {
    for (std::size_t t = 0; t < M; ++t) {
      const double B = B_[s * M + t];
      if (B == 0) continue;
      std::size_t si, li;
      double sa, la;
      around(x_, s, X_[s * M + t] / B, si, sa);
      around(y_, t, Y_[s * M + t] / B, li, la);
      double* d0 = dndt + si * M + li;
      d0[0] += B * sa * la;
      if (la < 1) d0[1] += B * sa * (1 - la);
      if (sa < 1) {
        d0[M] += B * (1 - sa) * la;
        if (la < 1) d0[M + 1] += B * (1 - sa) * (1 - la);
      }
    }
    const double B = B_[n * M + s];  // top liquid class: a 1-D cell average in the solid coordinate
    if (B == 0) continue;
    std::size_t si;
    double sa;
    around(x_, s, X_[n * M + s] / B, si, sa);
    dndt[si * M + M - 1] += B * sa;
    if (sa < 1) dndt[(si + 1) * M + M - 1] += B * (1 - sa);
  }
}

void Aggregation2D::add_rhs(const double* beta, const double* N, double* dndt, Losses& loss) const {
  const std::size_t n = n_, M = m_;
  for (std::size_t i = 0; i < n; ++i) {
    const double* row = N + i * M;
    double* P = P_.data() + i * (M + 1);
    double* PY = PY_.data() + i * (M + 1);
    P[0] = PY[0] = 0;
    for (std::size_t k = 0; k < M; ++k) {
      P[k + 1] = P[k] + row[k];
      PY[k + 1] = PY[k] + y_[k] * row[k];
    }
    R_[i] = P[M];
    RY_[i] = PY[M];
  }
  // Deaths: every cell (i, k) meets all of solid class j at beta_ij, whatever their liquid.
  for (std::size_t i = 0; i < n; ++i) {
    double rate = 0;
    for (std::size_t j = 0; j < n; ++j) rate += beta[i * n + j] * R_[j];
    if (rate == 0) continue;
    for (std::size_t k = 0; k < M; ++k) dndt[i * M + k] -= rate * N[i * M + k];
  }
  clear_cells();
  double* num = num_.data();
  double* liq = liq_.data();
  for (std::size_t i = 0; i < n; ++i) {
    if (R_[i] == 0) continue;
    for (std::size_t j = 0; j <= i; ++j) {
      const double w = (i == j ? 0.5 : 1.0) * beta[i * n + j];
      if (w == 0 || R_[j] == 0) continue;
      if (cell_[i * n + j] == kOff) {  // leaves the grid: only the totals matter
        loss.solid += w * (x_[i] + x_[j]) * R_[i] * R_[j];
        loss.liquid += w * (R_[i] * RY_[j] + RY_[i] * R_[j]);
        continue;
      }
      std::fill(num, num + M + 1, 0.0);
      std::fill(liq, liq + M + 1, 0.0);
      const double* a = N + i * M;
      const double* b = N + j * M;
      // Ordered liquid pairs: (k from i, l < k from j), (k from j, l < k from i), and k = l.
      liquid_part(a, P_.data() + j * (M + 1), PY_.data() + j * (M + 1), num, liq);
      liquid_part(b, P_.data() + i * (M + 1), PY_.data() + i * (M + 1), num, liq);
      for (std::size_t k = 0; k < M; ++k) {
        const double ab = a[k] * b[k];
        if (ab == 0) continue;
        num[diag_[k]] += ab;
        liq[diag_[k]] += 2 * y_[k] * ab;
      }
      place(i, j, w, num, liq, dndt, loss);
    }
  }
  if (method_ == AggregationMethod::CellAverage) place_cells(dndt);
}

bool Aggregation2D::split(std::size_t i, std::size_t j, std::size_t k, std::size_t l, std::size_t t[4], double w[4]) const {
  const std::size_t n = n_, M = m_;
  const long slo = fs_lo_[i * n + j];
  if (slo == kOff) return false;
  const double as = fs_a_[i * n + j];
  const unsigned llo = fl_lo_[k * M + l];
  const bool top = llo == M;
  const double al = top ? 1.0 : fl_a_[k * M + l];
  t[0] = std::size_t(slo) * M + (top ? M - 1 : llo);
  t[1] = t[0] + 1;
  t[2] = t[0] + M;
  t[3] = t[0] + M + 1;
  w[0] = as * al;
  w[1] = top ? 0.0 : as * (1 - al);
  w[2] = (1 - as) * al;
  w[3] = top ? 0.0 : (1 - as) * (1 - al);
  return true;
}

void Aggregation2D::add_rhs_pairwise(const double* beta, const double* N, double* dndt, Losses& loss) const {
  const std::size_t n = n_, M = m_, per = n * M;
  const double ytop = y_[M - 1];
  clear_cells();
  for (std::size_t p = 0; p < per; ++p) {
    if (N[p] == 0) continue;
    const std::size_t i = p / M, k = p % M;
    for (std::size_t q = 0; q <= p; ++q) {
      if (N[q] == 0) continue;
      const std::size_t j = q / M, l = q % M;
      const double w = (p == q ? 0.5 : 1.0) * beta[i * n + j] * N[p] * N[q];
      if (w == 0) continue;
      dndt[p] -= w;
      dndt[q] -= w;
      const double v = x_[i] + x_[j], y = y_[k] + y_[l];
      if (v >= x_[n - 1]) {
        loss.solid += w * v;
        loss.liquid += w * y;
        continue;
      }
      if (y >= ytop) loss.overflow += w * (y - ytop);
      if (method_ == AggregationMethod::CellAverage) {
        const std::size_t s = std::size_t(cell_[i * n + j]);
        const unsigned t = liquid_target(y);
        const std::size_t c = t == M ? n * M + s : s * M + t;
        B_[c] += w;
        X_[c] += w * v;
        Y_[c] += w * std::min(y, ytop);
        continue;
      }
      std::size_t tt[4];
      double sh[4];
      split(i, j, k, l, tt, sh);
      for (int z = 0; z < 4; ++z)
        if (sh[z] != 0) dndt[tt[z]] += w * sh[z];
    }
  }
  if (method_ == AggregationMethod::CellAverage) place_cells(dndt);
}

void Aggregation2D::add_jacobian(const double* beta, const double* N, double* J) const {
  const std::size_t n = n_, M = m_, per = n * M;
  auto add = [&](std::size_t row, std::size_t col, double v) { J[row * per + col] += v; };
  for (std::size_t p = 0; p < per; ++p)
    for (std::size_t q = 0; q <= p; ++q) {
      const std::size_t i = p / M, k = p % M, j = q / M, l = q % M;
      const double b = beta[i * n + j];
      if (b == 0 || (N[p] == 0 && N[q] == 0)) continue;
      // w = f b N_p N_q: derivatives with respect to N_p and N_q.
      double dwp, dwq;
      if (p == q) { dwp = b * N[p]; dwq = 0; }
      else { dwp = b * N[q]; dwq = b * N[p]; }
      add(p, p, -dwp);
      add(q, p, -dwp);
      if (p != q) { add(p, q, -dwq); add(q, q, -dwq); }
      std::size_t t[4];
      double w[4];
      if (!split(i, j, k, l, t, w)) continue;
      for (int z = 0; z < 4; ++z) {
        if (w[z] == 0) continue;
        add(t[z], p, w[z] * dwp);
        if (p != q) add(t[z], q, w[z] * dwq);
      }
    }
}

}  // namespace granulate::pbm
