#pragma once
// Random numbers for insertion and spray: uniform and normal deviates from a 64-bit engine, independent of
// the standard library's distributions (whose algorithms differ between implementations), so a seed gives
// the same scene everywhere.
#include <cmath>
#include <random>

namespace granulate::dem {

/// Uniform double in [0, 1).
inline double uniform01(std::mt19937_64& g) { return double(g() >> 11) * 0x1.0p-53; }
/// Standard normal deviate (Box-Muller).
inline double normal01(std::mt19937_64& g) {
  const double u1 = 1.0 - uniform01(g), u2 = uniform01(g);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * M_PI * u2);
}

}  // namespace granulate::dem
