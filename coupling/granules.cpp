#include "granulate/coupling/granules.hpp"

#include <numeric>

namespace granulate::coupling {

std::vector<int> bridge_components(std::size_t n, const std::vector<BridgeLink>& links, double persistence) {
  // Union-find with path halving; the root of a set is always its smallest member, so the labels do not
  // depend on the order of the links.
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[std::size_t(x)] != x) {
      parent[std::size_t(x)] = parent[std::size_t(parent[std::size_t(x)])];
      x = parent[std::size_t(x)];
    }
    return x;
  };
  for (const BridgeLink& l : links) {
    if (l.i < 0 || l.j < 0 || std::size_t(l.i) >= n || std::size_t(l.j) >= n || !(l.age >= persistence)) continue;
    const int a = find(l.i), b = find(l.j);
    if (a == b) continue;
    if (a < b) parent[std::size_t(b)] = a;
    else parent[std::size_t(a)] = b;
  }
  std::vector<int> label(n);
  for (std::size_t k = 0; k < n; ++k) label[k] = find(int(k));
  return label;
}

}  // namespace granulate::coupling
