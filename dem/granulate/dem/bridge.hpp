#pragma once
// Liquid bridge between two wet particles, or a particle and a wall (SPEC §4): volume, capillary force,
// rupture distance and the viscous forces. Pure functions, SI units; forces are magnitudes (the caller
// gives them their direction: capillary attractive along the normal, viscous opposing the relative
// velocity).
#include <algorithm>
#include <cmath>

namespace granulate::dem::bridge {

constexpr double kMinGap = 1e-6;          // S_min, m: surface roughness; gaps are clamped below at it

/// Reduced radius r_i r_j / (r_i + r_j), m.
inline double reduced_radius(double ri, double rj) { return ri * rj / (ri + rj); }

/// Share of particle i's external liquid volume L_i (m^3) that goes into a bridge with a particle of
/// radius r_j (Shi & McCarthy 2008, eqs 12-14): V_i = (L_i / 2)(1 - sqrt(1 - r_j^2 / (r_i + r_j)^2)). Equal
/// spheres give 0.067 L_i; a wall (r_j -> infinity) gives L_i / 2.
inline double volume_share(double Li, double ri, double rj) {
  const double q = rj / (ri + rj);
  return 0.5 * Li * (1 - std::sqrt(std::max(0.0, 1 - q * q)));
}
inline double wall_volume_share(double Li) { return 0.5 * Li; }

/// Rupture distance (Lian, Thornton & Adams 1993): S_c = (1 + theta / 2) V^(1/3), theta in rad.
inline double rupture_distance(double V, double theta) { return (1 + 0.5 * theta) * std::cbrt(V); }

/// Capillary force between two spheres (Rabinovich et al. 2005; SPEC §4 restores the "-1" lost from the
/// thesis' eq. 9): F = 4 pi r gamma cos(theta) [1 - 1 / sqrt(1 + V / (pi r S^2))], r the reduced radius.
/// At contact (S -> S_min) it tends to the well-known 4 pi r gamma cos(theta); it falls with S.
/// (The _cos forms take cos(theta): the bridge loop computes it once, not per bridge and step.)
inline double capillary_pp_cos(double ri, double rj, double gamma, double cos_theta, double V, double S) {
  const double r = reduced_radius(ri, rj), s = std::max(S, kMinGap);
  return 4 * M_PI * r * gamma * cos_theta * (1 - 1 / std::sqrt(1 + V / (M_PI * r * s * s)));
}
inline double capillary_pp(double ri, double rj, double gamma, double theta, double V, double S) {
  return capillary_pp_cos(ri, rj, gamma, std::cos(theta), V, S);
}

/// Capillary force sphere-wall, the thesis' eq. 11 read dimensionally: F = 4 pi r gamma cos(theta) /
/// (1 + S sqrt(pi r / V)).
inline double capillary_pw_cos(double r, double gamma, double cos_theta, double V, double S) {
  const double s = std::max(S, kMinGap);
  return 4 * M_PI * r * gamma * cos_theta / (1 + s * std::sqrt(M_PI * r / V));
}
inline double capillary_pw(double r, double gamma, double theta, double V, double S) { return capillary_pw_cos(r, gamma, std::cos(theta), V, S); }

/// The Rabinovich sphere-plane form, offered as an option: 4 pi r gamma cos(theta) [1 - 1 / sqrt(1 + 2V /
/// (pi r S^2))].
inline double capillary_pw_rabinovich_cos(double r, double gamma, double cos_theta, double V, double S) {
  const double s = std::max(S, kMinGap);
  return 4 * M_PI * r * gamma * cos_theta * (1 - 1 / std::sqrt(1 + 2 * V / (M_PI * r * s * s)));
}
inline double capillary_pw_rabinovich(double r, double gamma, double theta, double V, double S) {
  return capillary_pw_rabinovich_cos(r, gamma, std::cos(theta), V, S);
}

/// Capillary number Ca = mu U / gamma, U the relative speed.
inline double capillary_number(double mu, double U, double gamma) { return mu * U / gamma; }

/// Damping coefficients of the viscous forces (force per relative speed, kg/s), R* the reduced radius (the
/// radius for a wall), gaps clamped below at S_min: Reynolds' normal lubrication 6 pi mu R*^2 / S, and
/// Goldman, Cox & Brenner's (1967) tangential (8/15 ln(R*/S) + 0.9588) 6 pi mu R* (clamped at 0 where the
/// log form would turn negative, S > 6 R*). At the reference systems' worst case they are stiffer than an
/// explicit step allows (c dt > m*); the wet model applies them implicitly (wet::implicit_damping).
inline double normal_damping(double mu, double Rs, double S) { return 6 * M_PI * mu * Rs * Rs / std::max(S, kMinGap); }
inline double tangential_damping(double mu, double Rs, double S) {
  const double s = std::max(S, kMinGap);
  return std::max(0.0, (8.0 / 15.0 * std::log(Rs / s) + 0.9588) * 6 * M_PI * mu * Rs);
}

}  // namespace granulate::dem::bridge
