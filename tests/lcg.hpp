#pragma once
// A deterministic uniform generator for the tests that sweep a kernel's inputs (the same sequence on every
// machine and run, unlike std::uniform_real_distribution, whose algorithm the standard leaves open).
#include <cstdint>

#include "granulate/vec3.hpp"

namespace granulate::test {

struct Lcg {
  std::uint64_t state;
  /// Uniform in [0, 1) (Knuth's MMIX LCG, the top 53 bits).
  double operator()() {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return double(state >> 11) / double(1ULL << 53);
  }
  /// Each component uniform in [-s, s).
  Vec3 vec(double s) {
    const double x = (2 * (*this)() - 1) * s, y = (2 * (*this)() - 1) * s, z = (2 * (*this)() - 1) * s;
    return {x, y, z};
  }
};

}  // namespace granulate::test
