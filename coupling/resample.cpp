#include "granulate/coupling/resample.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

namespace granulate::coupling {

ResamplePlan resample_bed(const std::vector<double>& current, const std::vector<double>& pivots, const std::vector<double>& N,
                          double carried, const std::vector<double>* order_key) {
  if (order_key && order_key->size() != current.size())
    throw std::invalid_argument("resample: " + std::to_string(order_key->size()) + " order keys for " + std::to_string(current.size()) + " granules");
  if (pivots.size() != N.size() || pivots.empty())
    throw std::invalid_argument("resample: " + std::to_string(N.size()) + " class numbers for " + std::to_string(pivots.size()) + " classes");
  double total_n = 0, total_v = 0, v_min = INFINITY;
  for (std::size_t k = 0; k < N.size(); ++k) {
    if (!(N[k] >= 0) || !std::isfinite(N[k]) || !(pivots[k] > 0))
      throw std::invalid_argument("resample: class " + std::to_string(k) + " has a negative or non-finite number or pivot");
    total_n += N[k];
    total_v += N[k] * pivots[k];
    v_min = std::min(v_min, pivots[k]);
  }
  if (!(total_v > 0)) throw std::invalid_argument("resample: the PBM state holds no volume");
  // 1. What to place.
  double V = carried;
  for (double v : current) V += v;
  if (!(V > 0) || !std::isfinite(V)) throw std::invalid_argument("resample: the bed holds no volume");
  // 2. Scaled numbers, rounded to whole granules.
  const double s = V / total_v;
  const std::size_t n = N.size();
  std::vector<long long> count(n);
  std::vector<double> rem(n);
  double left = V;
  for (std::size_t k = 0; k < n; ++k) {
    const double x = s * N[k];
    count[k] = (long long)std::floor(x);
    rem[k] = x - double(count[k]);
    left -= double(count[k]) * pivots[k];
  }
  while (left >= 0.5 * v_min) {
    std::size_t best = n;
    for (std::size_t k = 0; k < n; ++k)
      if (pivots[k] <= 2 * left && (best == n || rem[k] > rem[best])) best = k;
    if (best == n) break;  // (cannot happen: the smallest class fits while left >= v_min / 2)
    ++count[best];
    rem[best] -= 1;
    left -= pivots[best];
  }
  std::vector<double> target;
  for (std::size_t k = 0; k < n; ++k) target.insert(target.end(), std::size_t(count[k]), pivots[k]);  // ascending pivots
  std::sort(target.begin(), target.end());
  // 3. Who is kept, in the bed's size order (ties by index).
  ResamplePlan plan;
  const std::size_t P = current.size(), M = target.size();
  std::vector<std::size_t> order(P);
  std::iota(order.begin(), order.end(), 0);
  const std::vector<double>& key = order_key ? *order_key : current;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return key[a] < key[b]; });
  std::vector<char> kept(P, 1);
  if (M < P) {
    // Remove P - M evenly spaced in size order: the r-th removed is at rank floor((r + 1/2) P / (P - M)).
    const std::size_t R = P - M;
    for (std::size_t r = 0; r < R; ++r) kept[order[std::min(P - 1, std::size_t((double(r) + 0.5) * double(P) / double(R)))]] = 0;
  }
  // 4. Targets by rank: the kept granules (in size order) take targets evenly spread over the sorted list;
  // with more targets than granules, the ones between are new granules.
  std::vector<std::size_t> kept_order;
  for (std::size_t i : order)
    if (kept[i]) kept_order.push_back(i);
  const std::size_t K = kept_order.size();
  std::vector<char> used(M, 0);
  std::vector<double> new_volume(P, 0.0);
  for (std::size_t r = 0; r < K && r < M; ++r) {
    const std::size_t t = M > K ? std::size_t((double(r) + 0.5) * double(M) / double(K)) : r;
    new_volume[kept_order[r]] = target[std::min(M - 1, t)];
    used[std::min(M - 1, t)] = 1;
  }
  for (std::size_t i = 0; i < P; ++i) {
    if (!kept[i]) {
      plan.removed.push_back(i);
      continue;
    }
    plan.keep.push_back(i);
    plan.volume.push_back(new_volume[i]);
    plan.placed += new_volume[i];
  }
  for (std::size_t t = 0; t < M; ++t)
    if (!used[t]) {
      plan.added.push_back(target[t]);
      plan.placed += target[t];
    }
  plan.residual = V - plan.placed;
  return plan;
}

LiquidSplit split_liquid(double l, const std::vector<double>& y) { return pbm::pivot_split(l, y); }

std::vector<double> assign_liquid(const std::vector<double>& current, const std::vector<double>& number, const std::vector<double>& y) {
  if (number.size() != y.size()) throw std::invalid_argument("assign_liquid: numbers and pivots of different lengths");
  const std::size_t m = current.size();
  std::vector<double> out(m, 0.0);
  double total = 0;
  for (double v : number) total += std::max(0.0, v);
  if (m == 0 || !(total > 0)) return out;
  std::vector<std::size_t> order(m);
  for (std::size_t j = 0; j < m; ++j) order[j] = j;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return current[a] > current[b]; });
  std::size_t k = y.size();  // walking the pivots from the top
  double cum = 0;
  for (std::size_t j = 0; j < m; ++j) {
    const double q = (double(j) + 0.5) / double(m) * total;
    while (k > 0 && cum < q) cum += std::max(0.0, number[--k]);
    out[order[j]] = y[k];
  }
  return out;
}

}  // namespace granulate::coupling
