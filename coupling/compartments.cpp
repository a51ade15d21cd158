#include "granulate/coupling/compartments.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace granulate::coupling {

double height_quantile(std::vector<double> z, double q) {
  if (z.empty()) return 0;
  const std::size_t k = std::min(z.size() - 1, std::size_t(std::ceil(q * double(z.size()))) - (q > 0 ? 1 : 0));
  std::nth_element(z.begin(), z.begin() + std::ptrdiff_t(k), z.end());
  return z[k];
}

}  // namespace granulate::coupling
