#pragma once
// The terms the wet model applies in a step (SPEC §3-5), each a pure function of the quantities it needs:
// the implicit viscous damper of a bridge, the bridge force, absorption of a droplet, bridge formation
// between two particles and with a wall, the room an API has for liquid (retention limit) and in its pores
// (Washburn), and dissolution of a binder crumb. WetModel (wet.hpp, wet.cpp) gathers their inputs from the
// particle state and applies their results; tests/test_wet_physics.cpp checks each against hand values and
// conservation. Masses in kg, lengths in m, SI throughout.
//
// Liquid is carried as water w and dissolved binder b (concentration c = b / (w + b), binder_solution.hpp).
#include <algorithm>
#include <cmath>

#include "granulate/dem/binder_solution.hpp"
#include "granulate/dem/bridge.hpp"
#include "granulate/vec3.hpp"

namespace granulate::dem::wet {

/// Concentration b / (w + b) of a liquid, 0 for no liquid.
inline double concentration(double w, double b) { return w + b > 0 ? b / (w + b) : 0.0; }

/// Radius of a sphere of this mass and density (shrinking droplets and binder), m.
inline double sphere_radius(double mass, double density) { return std::cbrt(3 * mass / (4 * M_PI * density)); }

/// The damper's step factors (docs/wet.md "The damper's step"). Over a step dt, a linear damper c on a
/// mass m moving under other forces F that hold during the step obeys m dv/dt = F - c v, exactly:
/// v' = v e^{-D} + (F / c)(1 - e^{-D}), D = c dt / m (the load). As the force of an explicit kick, v' = v + dt
/// (F + F_d) / m, that is F_d = -c (phi(D) v + psi(D) dt F / m) with
///   phi(D) = (1 - e^{-D}) / D      (the decay of the velocity the particle has),
///   psi(D) = (1 - phi(D)) / D      (the share of the step's kick the damper takes back).
/// Both fall from 1 and 1/2 at D = 0 to 1/D and 1/D at D >> 1, so the damper never reverses a velocity and
/// stays stable for any c and dt (several bridges on one particle: damper_limit, WetModel::bridge_forces).
/// Backward Euler on the velocity now (1 / (1 + D), no kick: the form before 2026-12-21) let a particle
/// pushed steadily through bridge liquid move (1 + D) times too fast, and a viscous bridged impact overlapped
/// 10.9 % too deep at the reference step, against 6.95 % with these (docs/wet.md "The damper's step").
/// Below D = 0.1 (the tangential dampers, and the normal ones of thin liquids, wide gaps or small steps)
/// both come from their series phi = sum_k (-D)^k / (k + 1)!, psi = sum_k (-D)^k / (k + 2)!: 5 terms below
/// D = 1e-3 (the rest below D^5 / 6! < 2e-18), 12 below 0.1 (D^12 / 13! < 2e-22); above, from exp (psi's
/// 1 - phi >= 0.048 there: no digits lost). This runs for both dampers of every viscous bridge at every step.
struct DamperFactors {
  double decay, kick;  // phi(D), psi(D)
};
inline DamperFactors damper_factors(double D) {
  if (D < 1e-3)
    return {1 - D * (1.0 / 2 - D * (1.0 / 6 - D * (1.0 / 24 - D * (1.0 / 120)))),
            1.0 / 2 - D * (1.0 / 6 - D * (1.0 / 24 - D * (1.0 / 120 - D * (1.0 / 720))))};
  if (D < 0.1) {
    // sum_{k<12} c_k x^k, x = -D, by Estrin's scheme (pairs, then x^2, x^4, x^8: a dependency chain of ~6
    // operations instead of Horner's 12; on the wet film the two, and expm1, measured alike:
    // docs/performance.md "The damper's step: cost").
    const double x = -D, x2 = x * x, x4 = x2 * x2, x8 = x4 * x4;
    auto estrin = [&](const double* a) {
      const double q0 = (a[0] + a[1] * x) + (a[2] + a[3] * x) * x2, q1 = (a[4] + a[5] * x) + (a[6] + a[7] * x) * x2,
                   q2 = (a[8] + a[9] * x) + (a[10] + a[11] * x) * x2;
      return q0 + q1 * x4 + q2 * x8;
    };
    // 1 / (k + 1)!, k = 0..12: phi takes c[0..11], psi c[1..12].
    static constexpr double c[13] = {1.0, 0.5, 0.16666666666666666, 0.041666666666666664,
                                     0.008333333333333333, 0.001388888888888889, 0.0001984126984126984, 2.48015873015873e-05,
                                     2.7557319223985893e-06, 2.755731922398589e-07, 2.505210838544172e-08, 2.08767569878681e-09,
                                     1.6059043836821613e-10};
    return {estrin(c), estrin(c + 1)};
  }
  const double inv = 1 / D, phi = (1 - std::exp(-D)) * inv;
  return {phi, (1 - phi) * inv};
}
inline double damper_decay(double D) { return damper_factors(D).decay; }
inline double damper_kick(double D) { return damper_factors(D).kick; }

/// Effective coefficient of a linear damper c (kg/s) on the reduced mass m* (kg) over a step dt, for a
/// velocity v that no other force changes: c phi(c dt / m*), so that the explicit step gives the exact
/// decay v' = v e^{-c dt / m*}. Stable for any c, equal to c where the explicit step is accurate
/// (c dt << m*), and bounded by m* / dt where the damper is stiff.
inline double implicit_damping(double c, double reduced_mass, double dt) { return c * damper_decay(c * dt / reduced_mass); }

/// Force of one bridge on its first member, from the geometry of the last evaluation (SPEC §4).
struct BridgeForce {
  Vec3 normal, tangential;  // N: capillary + normal viscous along the normal, tangential viscous
  double ca = 0;            // capillary number of the relative motion
  bool viscous = false;     // the viscous forces acted (ca >= the switch)
  bool stiff = false;       // c dt > m* for the normal or tangential damper (the implicit form mattered)
};

/// Capillary force fcap (N, attractive) plus the viscous forces of bridge liquid (mu, gamma) between two
/// surfaces at gap S, with unit normal n from the partner to the first member and relative velocity vrel
/// of the first member's surface point (m/s). Rs: reduced radius (the radius for a wall); ms: reduced mass
/// (the mass for a wall). The viscous forces (Reynolds lubrication normally, Goldman-Cox-Brenner
/// tangentially, bridge.hpp) act when Ca = mu |vrel| / gamma >= ca_switch (the thesis' switch) and
/// `viscous`; both dampers are implicit (implicit_damping), the tangential one on 2/7 m*, the reduced
/// mass of solid spheres rolling at the contact.
/// The viscous dampers of one bridge (kg/s): normal lubrication and tangential (bridge.hpp) where the
/// bridge is viscous (`viscous` and Ca >= ca_switch), 0 otherwise; and its capillary number.
struct BridgeDampers {
  double cn = 0, ct = 0, ca = 0;
  bool active = false;
};
inline BridgeDampers bridge_dampers(const Vec3& vrel, double S, double mu, double gamma, double Rs, bool viscous, double ca_switch) {
  BridgeDampers d;
  d.ca = bridge::capillary_number(mu, norm(vrel), gamma);
  if (viscous && d.ca >= ca_switch) {
    d.cn = bridge::normal_damping(mu, Rs, S);
    d.ct = bridge::tangential_damping(mu, Rs, S);
    d.active = true;
  }
  return d;
}

/// Whether a bridge's dampers are stiffer than an explicit step allows on its reduced mass m* (c_n dt > m*,
/// or c_t dt > 2/7 m*): where the implicit form matters (counted as viscous_implicit_limited).
inline bool dampers_stiff(const BridgeDampers& d, double ms, double dt) { return d.cn * dt > ms || d.ct * dt > 2.0 / 7.0 * ms; }

/// The bridge force with the dampers' factors given: fn, ft of the normal and tangential loads D (for a pair
/// D = c dt / m*, tangentially on 2/7 m*), each damper's force scaled by sn, st in (0, 1]. vrel: the
/// relative velocity of the surface points now; kick: the change the step's other forces (contacts, walls,
/// gravity, capillary forces; WetModel::bridge_forces) give it over the kick dt. Each damper acts as
/// -s c (phi(D) v + psi(D) kick) (damper_factors): unscaled, the exact step of the pair's damper under
/// constant other forces. A particle with k bridges feels k such dampers at once; on their pair loads alone
/// they act like one Jacobi step and overshoot (unstable for k a phi(a) > 2, a = c dt / m*), which the
/// scales of WetModel::bridge_forces prevent (damper_limit; WetTerms.ManyBridgesAtALargeStepStayStableWithTheLimitedPairLoads).
inline BridgeForce bridge_force_factors(const Vec3& n, const Vec3& vrel, const Vec3& kick, double fcap, const BridgeDampers& d,
                                        const DamperFactors& fn, const DamperFactors& ft, double sn, double st) {
  BridgeForce out;
  out.normal = n * -fcap;
  out.ca = d.ca;
  if (d.active) {
    const double vn = dot(vrel, n), kn = dot(kick, n);
    const Vec3 vt = vrel - n * vn, kt = kick - n * kn;
    out.normal -= n * (sn * d.cn * (fn.decay * vn + fn.kick * kn));
    out.tangential = (vt * ft.decay + kt * ft.kick) * -(st * d.ct);
    out.viscous = true;
  }
  return out;
}
/// The same from the loads themselves, unscaled.
inline BridgeForce bridge_force(const Vec3& n, const Vec3& vrel, const Vec3& kick, double fcap, const BridgeDampers& d,
                                double load_n, double load_t) {
  return bridge_force_factors(n, vrel, kick, fcap, d, damper_factors(load_n), damper_factors(load_t), 1.0, 1.0);
}

/// The scale of a particle's dampers where its bridges, each on its own pair's load, would take more than
/// its whole velocity in one step. fraction: the share of the particle's velocity its bridges' decay terms
/// remove when every partner is held and every relative velocity is its own, sum_b c_b phi(L_b) dt / m (the
/// tangential ones over 2/7 m); above 1 the dampers act together like an over-relaxed Jacobi step (the
/// Jacobi instability, k a phi(a) > 2), so each is scaled by 1 / fraction: the particle stops at worst,
/// never reverses. The kick terms stay below the decay terms (psi <= phi), so they are bounded too. At or
/// below 1 (every bridge of the reference systems at the reference step) the pair loads act unscaled: the
/// summed loads before 2026-12-21 took c_b phi(L_i + L_j), which damped a bridged pair moving with its
/// neighbours as if they were held, and left the mean viscous bridge force of a wet bed 15 % low at the
/// reference step (docs/wet.md "The dampers' loads").
inline double damper_limit(double fraction) { return fraction > 1 ? 1 / fraction : 1.0; }

/// The form before 2026-12-21 (kept for the test that compares the two, WetDem.AViscousBridgeStretched...):
/// backward Euler's 1 / (1 + load) on the velocity now, without the step's kick. Stable, but a particle
/// pushed steadily through its bridges' liquid moved (1 + load) times too fast.
inline BridgeForce bridge_force_half_step(const Vec3& n, const Vec3& vrel, double fcap, const BridgeDampers& d, double load_n,
                                          double load_t) {
  BridgeForce out;
  out.normal = n * -fcap;
  out.ca = d.ca;
  if (d.active) {
    const double vn = dot(vrel, n);
    const Vec3 vt = vrel - n * vn;
    out.normal -= n * (d.cn / (1 + load_n) * vn);
    out.tangential = vt * -(d.ct / (1 + load_t));
    out.viscous = true;
  }
  return out;
}

/// One isolated bridge (its partner carries no other bridge), no other force on the pair in the step.
inline BridgeForce bridge_force(const Vec3& n, const Vec3& vrel, double S, double fcap, double mu, double gamma, double Rs,
                                double ms, double dt, bool viscous, double ca_switch) {
  const BridgeDampers d = bridge_dampers(vrel, S, mu, gamma, Rs, viscous, ca_switch);
  const double mt = 2.0 / 7.0 * ms;
  BridgeForce out = bridge_force(n, vrel, Vec3{}, fcap, d, d.cn * dt / ms, d.ct * dt / mt);
  out.stiff = dampers_stiff(d, ms, dt);
  return out;
}

/// Liquid an API can still take before its retention limit (SPEC §3): max_retention (kg liquid per kg of
/// dry solid) x solid, less what it holds (external, internal and given to its bridges). May be < 0.
inline double retention_room(double max_retention, double solid, double held) { return max_retention * solid - held; }

/// Liquid the pores of an API of radius r and porosity can still take (kg): porosity x its volume x the
/// liquid density, less the internal liquid. May be < 0.
inline double pore_room(double porosity, double r, double liquid_density, double internal) {
  return porosity * 4.0 / 3.0 * M_PI * r * r * r * liquid_density - internal;
}

/// A particle's liquid brought to `target` kg (external + internal) by a coupled population balance
/// (docs/coupling.md, "PBM -> DEM"). Only the surface liquid changes while it can: liquid the particle
/// gains arrives on its surface at concentration `c_new` (sprayed liquid, or liquid the PBM's
/// redistribution brought: it has not penetrated), liquid it loses leaves the surface (in its water /
/// binder proportions) and the pores only once the surface is empty. The pore liquid, bound by the DEM's
/// penetration, is thus kept: an update that moves liquid between granules moves none out of the pores
/// (losing every part in proportion and gaining on the surface drained them, measured: after the spray
/// of bench/coupling.sh's reference, from 19 % to 4 % of the bed's liquid in 28 updates). Pore liquid
/// beyond `pore_capacity` (kg) moves to the surface. Water and binder are returned separately so that the
/// caller books the change exactly.
struct LiquidSet {
  double ew = 0, eb = 0, iw = 0, ib = 0;
};
inline LiquidSet set_liquid(const LiquidSet& now, double target, double c_new, double pore_capacity) {
  LiquidSet out;
  target = std::max(0.0, target);
  const double held = now.ew + now.eb + now.iw + now.ib;
  if (held > 0 && target <= held) {
    const double surface = now.ew + now.eb, pores = now.iw + now.ib;
    if (target >= pores) {  // the surface gives what is lost
      const double f = surface > 0 ? (target - pores) / surface : 0.0;
      out = {now.ew * f, now.eb * f, now.iw, now.ib};
    } else {  // the surface is emptied, the pores give the rest
      const double f = target / pores;
      out = {0, 0, now.iw * f, now.ib * f};
    }
  } else {
    const double add = target - std::max(0.0, held);
    out = now;
    out.ew += add * (1 - c_new);
    out.eb += add * c_new;
  }
  const double internal = out.iw + out.ib;
  if (internal > pore_capacity && internal > 0) {
    const double move = (internal - std::max(0.0, pore_capacity)) / internal;  // fraction of the pore liquid
    out.ew += out.iw * move; out.eb += out.ib * move;
    out.iw -= out.iw * move; out.ib -= out.ib * move;
  }
  return out;
}

/// What an API with `room` takes of a droplet of water w and binder b (SPEC §3).
struct Absorption {
  double mass = 0;            // taken, kg (0: the droplet bounces)
  double water = 0, binder = 0;
  bool whole = false;         // the droplet is gone
};

/// Absorption up to the retention limit, in the droplet's proportions. What would be left must stay a
/// droplet of at least min_radius (the time step's limit); otherwise the API takes all of it, a little
/// above its limit. A saturated API (room <= 0) or an empty droplet takes nothing: the droplet bounces.
inline Absorption absorb(double room, double w, double b, double min_radius, double liquid_density) {
  Absorption a;
  const double md = w + b;
  if (room <= 0 || md <= 0) return a;
  a.mass = std::min(room, md);
  if (sphere_radius(md - a.mass, liquid_density) < min_radius) a.mass = md;
  const double f = a.mass / md;
  a.water = w * f;
  a.binder = b * f;
  a.whole = f >= 1 - 1e-12;
  return a;
}

/// The liquid a new bridge holds and its properties.
struct BridgeLiquid {
  double wi = 0, bi = 0, wj = 0, bj = 0;  // water and binder given by each side, kg
  double mu = 0, gamma = 0;               // viscosity (Pa s) and surface tension (N/m) of the bridge liquid
  double rupture = 0;                     // rupture distance S_c, m
};

/// A bridge between two wet particles a and c with external liquid (wa, ba) and (wc, bc) (SPEC §4): each
/// side gives its Shi & McCarthy share of its liquid (bridge::volume_share, in its own proportions), and the
/// bridge liquid's viscosity and surface tension are the volume-weighted means of the two sides'.
inline BridgeLiquid pair_bridge(double wa, double ba, double ra, double wc, double bc, double rc, double liquid_density,
                                double theta) {
  BridgeLiquid out;
  const double La = wa + ba, Lc = wc + bc;
  const double sa = bridge::volume_share(La, ra, rc) / La, sc = bridge::volume_share(Lc, rc, ra) / Lc;
  out.wi = wa * sa; out.bi = ba * sa;
  out.wj = wc * sc; out.bj = bc * sc;
  const double va = out.wi + out.bi, vc = out.wj + out.bj, ca = concentration(wa, ba), cc = concentration(wc, bc);
  out.mu = (va * binder::viscosity(ca) + vc * binder::viscosity(cc)) / (va + vc);
  out.gamma = (va * binder::surface_tension(ca) + vc * binder::surface_tension(cc)) / (va + vc);
  out.rupture = bridge::rupture_distance((out.wi + out.bi + out.wj + out.bj) / liquid_density, theta);
  return out;
}

/// A bridge between a wet particle with external liquid (w, b) and a wall: half of its liquid
/// (bridge::wall_volume_share), with that liquid's viscosity and surface tension.
inline BridgeLiquid wall_bridge(double w, double b, double liquid_density, double theta) {
  BridgeLiquid out;
  const double L = w + b, share = bridge::wall_volume_share(L) / L;
  out.wi = w * share;
  out.bi = b * share;
  const double c = concentration(w, b);
  out.mu = binder::viscosity(c);
  out.gamma = binder::surface_tension(c);
  out.rupture = bridge::rupture_distance((out.wi + out.bi + out.wj + out.bj) / liquid_density, theta);
  return out;
}

/// Binder (kg) that a liquid of water w and binder b dissolves in dt from a crumb of `powder` kg
/// (binder::dissolved_mass: first-order approach to the solubility c_sat); a crumb that would be left
/// below min_radius (its material's density) dissolves whole, slightly past saturation.
inline double dissolution(double w, double b, double c_sat, double k, double dt, double powder, double powder_density,
                          double min_radius) {
  double gain = binder::dissolved_mass(w, b, c_sat, k, dt, powder);
  if (gain <= 0) return 0;
  if (sphere_radius(powder - gain, powder_density) < min_radius) gain = powder;
  return gain;
}

}  // namespace granulate::dem::wet
