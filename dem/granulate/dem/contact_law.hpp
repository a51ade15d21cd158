#pragma once
// Contact physics as pure functions of plain numbers (SPEC §2). No bookkeeping here: the engine gathers
// geometry and velocities, calls these, and scatters the result. Every formula is unit-tested against its
// closed form in tests/test_contact_law.cpp.
#include <cmath>

#include "granulate/vec3.hpp"

namespace granulate::dem {

// ---- material mixing (Hertz–Mindlin, e.g. Di Renzo & Di Maio 2004) -------------------------------------
inline double youngs_modulus(double G, double nu) { return 2.0 * G * (1.0 + nu); }
/// 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2
inline double effective_youngs(double E1, double nu1, double E2, double nu2) {
  return 1.0 / ((1 - nu1 * nu1) / E1 + (1 - nu2 * nu2) / E2);
}
/// 1/G* = 2(2-nu1)(1+nu1)/E1 + 2(2-nu2)(1+nu2)/E2
inline double effective_shear(double E1, double nu1, double E2, double nu2) {
  return 1.0 / (2 * (2 - nu1) * (1 + nu1) / E1 + 2 * (2 - nu2) * (1 + nu2) / E2);
}
/// beta = ln e / sqrt(ln^2 e + pi^2)  (negative for e < 1, zero for e = 1)
inline double damping_beta(double e) {
  const double l = std::log(e);
  return l / std::sqrt(l * l + M_PI * M_PI);
}
/// Damping ratio of the linear spring-dashpot, zeta = -ln e / sqrt(pi^2 + ln^2 e) (excerpt eq. 7).
inline double damping_ratio(double e) { return -damping_beta(e); }

/// Rayleigh time T_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766)  (SPEC §2).
inline double rayleigh_time(double R, double rho, double G, double nu) {
  return M_PI * R * std::sqrt(rho / G) / (0.1631 * nu + 0.8766);
}

/// Coefficients of one material pair, derived once per run ("coeffs to local").
struct PairParams {
  double E_star = 0, G_star = 0;  // Pa
  double beta = 0;                // Hertz damping factor (<= 0)
  double zeta = 0;                // linear model damping ratio (>= 0)
  double mu_s = 0, mu_r = 0;      // friction coefficients
  double kn_lin = 0, kt_lin = 0;  // linear model springs, N/m
};

inline PairParams make_pair_params(double G1, double nu1, double G2, double nu2, double e, double mu_s, double mu_r,
                                   double kn_lin = 0, double kt_ratio = 2.0 / 7.0) {
  PairParams p;
  const double E1 = youngs_modulus(G1, nu1), E2 = youngs_modulus(G2, nu2);
  p.E_star = effective_youngs(E1, nu1, E2, nu2);
  p.G_star = effective_shear(E1, nu1, E2, nu2);
  p.beta = damping_beta(e);
  p.zeta = damping_ratio(e);
  p.mu_s = mu_s;
  p.mu_r = mu_r;
  p.kn_lin = kn_lin;
  p.kt_lin = kt_ratio * kn_lin;
  return p;
}

// ---- normal and tangential laws --------------------------------------------------------------------------
constexpr double kSqrt5_6 = 0.91287092917527685576;  // sqrt(5/6)

/// Normal and tangential stiffness and damping of a contact at overlap delta.
struct ContactCoefficients {
  double fn_elastic;  // elastic normal force magnitude, N
  double cn;          // normal damping coefficient, N s/m (force = -cn v_n)
  double kt;          // tangential stiffness, N/m
  double ct;          // tangential damping coefficient, N s/m
};

/// Hertz–Mindlin no-slip (SPEC §2): F = 4/3 E* sqrt(R*) delta^{3/2}, S_n = 2E* sqrt(R* delta),
/// S_t = 8 G* sqrt(R* delta), damping -2 sqrt(5/6) beta sqrt(S m*) v.
struct HertzMindlin {
  static ContactCoefficients coefficients(const PairParams& p, double delta, double R_eff, double m_eff) {
    const double a = std::sqrt(R_eff * delta);  // contact radius
    const double Sn = 2.0 * p.E_star * a;
    const double St = 8.0 * p.G_star * a;
    ContactCoefficients c;
    c.fn_elastic = (4.0 / 3.0) * p.E_star * a * delta;
    c.cn = -2.0 * kSqrt5_6 * p.beta * std::sqrt(Sn * m_eff);
    c.kt = St;
    c.ct = -2.0 * kSqrt5_6 * p.beta * std::sqrt(St * m_eff);
    return c;
  }
};

/// Linear spring-dashpot (the textbook check; excerpt eqs 5-7 with SPEC's corrections):
/// F_n = k_n delta - 2 zeta sqrt(m* k_n) v_n, F_t = -k_t xi - 2 zeta sqrt(m* k_t) v_t.
struct LinearSpringDashpot {
  static ContactCoefficients coefficients(const PairParams& p, double delta, double /*R_eff*/, double m_eff) {
    ContactCoefficients c;
    c.fn_elastic = p.kn_lin * delta;
    c.cn = 2.0 * p.zeta * std::sqrt(m_eff * p.kn_lin);
    c.kt = p.kt_lin;
    c.ct = 2.0 * p.zeta * std::sqrt(m_eff * p.kt_lin);
    return c;
  }
};

/// Result of one contact evaluation: force on body i (body j gets the opposite), and the normal force
/// magnitude used for friction limits and rolling resistance.
struct ContactForce {
  Vec3 force;
  double fn;          // signed normal force along n (positive = repulsive), damping included
  double fn_elastic;  // elastic part (>= 0): the load of the Coulomb and rolling limits
  bool sliding;
};

/// Full contact: n is the unit normal pointing from j to i, delta > 0 the overlap, vrel the velocity of i
/// relative to j at the contact point, xi the tangential spring (updated in place: rotated into the current
/// tangent plane, incremented by v_t dt, and rescaled to the Coulomb limit when sliding).
template <class Law>
inline ContactForce contact_force(const PairParams& p, const Vec3& n, double delta, const Vec3& vrel, double R_eff,
                                  double m_eff, double dt, Vec3& xi) {
  const ContactCoefficients c = Law::coefficients(p, delta, R_eff, m_eff);
  const double vn = dot(vrel, n);
  const double fn = c.fn_elastic - c.cn * vn;
  const Vec3 vt = vrel - n * vn;

  // Keep the spring in the contact plane as the plane turns, preserving its length (SPEC §2).
  const double xi_len2 = norm2(xi);
  if (xi_len2 > 0) {
    Vec3 proj = xi - n * dot(xi, n);
    const double pl2 = norm2(proj);
    xi = pl2 > 0 ? proj * std::sqrt(xi_len2 / pl2) : Vec3{};
  }
  xi += vt * dt;
  Vec3 ft = xi * (-c.kt) - vt * c.ct;
  // Coulomb limit on the elastic normal force. It is never negative (the total force turns tensile at the
  // end of a damped impact), and its impulse over an impact equals the total normal impulse, because the
  // damping force c(delta) d(delta)/dt integrates to zero from delta = 0 back to delta = 0. A sliding
  // impact therefore gives exactly dv_t = mu (1 + e) v_n (tests/test_friction.cpp).
  const double ft_max = p.mu_s * c.fn_elastic;
  const double ft2 = norm2(ft);
  bool sliding = false;
  if (ft2 > ft_max * ft_max) {
    sliding = true;
    const double ftm = std::sqrt(ft2);
    ft *= ft_max / ftm;
    // The stored spring alone carries the capped force. Keeping the damping part in it instead (as some
    // codes do) lets the spring point along the slip when damping exceeds the cap early in a contact, and
    // the friction force then flips sign as the stiffness grows.
    xi = ft * (-1.0 / c.kt);
  }
  return {n * fn + ft, fn, c.fn_elastic, sliding};
}

/// Rolling resistance torque on i (EDEM type A, SPEC §2): -mu_r F_n R_i w_rel/|w_rel| (F_n the elastic
/// normal force, as for the Coulomb limit), where w_rel =
/// w_i - w_j. Returns the torque magnitude M (torque on i = -M R_i w_hat, on j = +M R_j w_hat) capped so that
/// one step of it cannot reverse the relative rotation: the change of w_rel in one step is
/// dt M (R_i/I_i + R_j/I_j) <= |w_rel|.
inline double rolling_moment(double mu_r, double fn_abs, double w_rel_norm, double dt, double Ri_over_Ii,
                             double Rj_over_Ij) {
  const double M = mu_r * fn_abs;
  const double cap = w_rel_norm / (dt * (Ri_over_Ii + Rj_over_Ij));
  return M < cap ? M : cap;
}

// ---- analytic reference values (used by tests and the time-step check) ----------------------------------
/// Maximum overlap of an elastic Hertz impact at speed v: delta_max = (15 m* v^2 / (16 E* sqrt R*))^{2/5}.
inline double hertz_max_overlap(double E_star, double R_eff, double m_eff, double v) {
  return std::pow(15.0 * m_eff * v * v / (16.0 * E_star * std::sqrt(R_eff)), 0.4);
}
/// Duration of an elastic Hertz impact: t_c = 2 I delta_max / v with I = int_0^1 (1 - x^{5/2})^{-1/2} dx
/// = sqrt(pi) Gamma(7/5) / Gamma(9/10) = 1.4716376 (Johnson, Contact Mechanics, §11.4).
inline double hertz_contact_time(double E_star, double R_eff, double m_eff, double v) {
  return 2.0 * 1.471637592162353 * hertz_max_overlap(E_star, R_eff, m_eff, v) / v;
}
/// Peak force of an elastic Hertz impact: F = 4/3 E* sqrt(R*) delta_max^{3/2}.
inline double hertz_peak_force(double E_star, double R_eff, double m_eff, double v) {
  return (4.0 / 3.0) * E_star * std::sqrt(R_eff) * std::pow(hertz_max_overlap(E_star, R_eff, m_eff, v), 1.5);
}

}  // namespace granulate::dem
