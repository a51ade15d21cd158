#pragma once
// Properties of the binder solution (HPC EXF in water, 25 °C) and the liquid transfer kinetics of SPEC §5:
// viscosity, surface tension, Washburn penetration and binder dissolution. Pure functions, SI units.
//
// Concentration convention, used everywhere in Granulate: c = binder mass / solution mass (kg/kg), so the
// WBA spray is c = 0.05547 and the DBA spray (water) c = 0.
#include <algorithm>
#include <cmath>

namespace granulate::dem::binder {

/// Validity range of the regressions: pure water up to the solubility limit.
constexpr double kMaxConcentration = 0.12;  // kg/kg, the solubility of HPC EXF (table 2.4)
constexpr double kWaterViscosity = 8.9e-4;  // Pa s at 25 °C
constexpr double kWaterSurfaceTension = 0.0741;  // N/m (table 2.4, DBA droplet)

/// Viscosity, Pa s: ln mu quadratic in c through SPEC §5's three anchors, mu(0) = 8.9e-4, mu(0.05547) = 0.05,
/// mu(0.12) = 0.59 (the thesis fitted published data but printed no regression; these anchors are
/// SPEC's). Increasing on [0, 0.12] (the slope b + 2 d c stays > 0 up to c = 0.154). c is clamped to the
/// validity range [0, 0.12]: the dissolution kinetics never exceed the solubility.
inline double viscosity(double c) {
  // Coefficients solved from the anchors: a = ln(8.9e-4); b c1 + d c1^2 = ln(0.05/8.9e-4) at c1 = 0.05547;
  // b c2 + d c2^2 = ln(0.59/8.9e-4) at c2 = 0.12.
  constexpr double c1 = 0.05547, c2 = 0.12;
  static const double a = std::log(kWaterViscosity);
  static const double r1 = std::log(0.05) - a, r2 = std::log(0.59) - a;
  static const double d = (r2 / c2 - r1 / c1) / (c2 - c1);
  static const double b = r1 / c1 - d * c1;
  c = std::clamp(c, 0.0, kMaxConcentration);
  return std::exp(a + b * c + d * c * c);
}

/// Surface tension, N/m: gamma = gamma_inf + (gamma_0 - gamma_inf) exp(-c / c0), which falls quickly and
/// levels off (HPC is surface active), through gamma(0) = 0.0741 and gamma(0.05547) = 0.0410319 (table
/// 2.4). The decay concentration c0 = 0.005 (0.5 wt %) is our assumption: published HPC isotherms reach
/// their plateau below ~1 wt %. gamma_inf follows from the second anchor. Validity [0, 0.12].
inline double surface_tension(double c) {
  constexpr double c0 = 0.005, c1 = 0.05547, g1 = 0.0410319;
  static const double e1 = std::exp(-c1 / c0);
  static const double g_inf = (g1 - kWaterSurfaceTension * e1) / (1 - e1);
  c = std::clamp(c, 0.0, kMaxConcentration);
  return g_inf + (kWaterSurfaceTension - g_inf) * std::exp(-c / c0);
}

/// Washburn penetration (SPEC §5, thesis eq. 20): w^2 = K t with K = c_w rho^2 gamma cos(theta) / (2 mu),
/// w the internal liquid mass (kg), c_w the geometric constant (m^5, 3.65e-17 in table 2.4). Returns K in
/// kg^2/s.
inline double washburn_rate_constant(double c_w, double rho_liquid, double gamma, double theta, double mu) {
  return c_w * rho_liquid * rho_liquid * gamma * std::cos(theta) / (2 * mu);
}

/// Internal liquid mass gained over dt from w, by the exact integral of dw/dt = K / (2 w):
/// sqrt(w^2 + K dt) - w, limited by the external liquid available and the room left in the pores. Exact
/// for any dt (no stiffness at w = 0, where the rate is infinite).
inline double washburn_uptake(double w, double K, double dt, double external, double pore_room) {
  const double dw = std::sqrt(w * w + K * dt) - w;
  return std::max(0.0, std::min({dw, external, pore_room}));
}

/// Dissolution (SPEC §5): a solution of water mass m_w in contact with binder powder takes up binder at
/// dm_b/dt = k (c_sat - c) (m_w + m_b), c = m_b / (m_w + m_b). In c this is dc/dt = k (c_sat - c)(1 - c),
/// whose exact solution gives (1 - c)/(c_sat - c) growing as exp((1 - c_sat) k t). Reaching 95 % of
/// saturation from c = 0 in one second fixes k = ln(0.886 / (0.006 c_sat)) / (1 - c_sat) = 3.267 1/s for
/// c_sat = 0.12 (the thesis' "fast process").
inline double dissolution_rate_constant(double c_sat, double fraction = 0.95, double seconds = 1.0) {
  const double c = fraction * c_sat;
  return std::log((1 - c) / (c_sat - c) * c_sat) / ((1 - c_sat) * seconds);
}

/// Concentration after dt of contact, from c, by the exact solution above (c >= c_sat: unchanged, a
/// saturated liquid takes nothing and nothing precipitates).
inline double dissolved_concentration(double c, double c_sat, double k, double dt) {
  if (c >= c_sat) return c;
  const double R = (1 - c) / (c_sat - c) * std::exp((1 - c_sat) * k * dt);
  return (R * c_sat - 1) / (R - 1);
}

/// Binder mass taken up over dt by a liquid of water mass m_w and binder mass m_b, limited by the binder
/// powder available (kg).
inline double dissolved_mass(double m_w, double m_b, double c_sat, double k, double dt, double available) {
  if (!(m_w > 0) || !(available > 0)) return 0;
  const double c = m_b / (m_w + m_b);
  const double c1 = dissolved_concentration(c, c_sat, k, dt);
  const double gain = m_w * c1 / (1 - c1) - m_b;  // m_b' = m_w c' / (1 - c')
  return std::clamp(gain, 0.0, available);
}

}  // namespace granulate::dem::binder
