#pragma once
// Scale-down calculator of thesis section 2.2 (`granulate scale CONFIG`): from a production granulator to
// the DEM-sized one, keeping
//  - the Froude number Fr = D N^2 / g:              N2 = N1 sqrt(L1 / L2)                    (thesis eq. 4)
//  - the dimensionless spray flux psi_a = 3 V' / (2 A' d_d), with the droplet size unchanged and the area
//    flux A' scaling as L^2:                          rate2 = multiplier x rate1 (L2 / L1)^2   (eq. 3)
//  - the fill fraction (fill level / impeller length): h2 = h1 L2 / L1
//  - the liquid-to-solid ratio:                       t2 = (rate1 t1 / m1) m2 / rate2
// with L the impeller length. The scaled batch is the bed the fill level gives in the target bowl,
// m2 = pi R^2 h2 phi rho_mix (phi the packing fraction of the model spheres, rho_mix the mass-weighted
// density of API and binder), and particle counts are masses over the mass of one model sphere.
#include <string>
#include <vector>

#include "granulate/config.hpp"

namespace granulate::dem {

struct ScaleSystemConfig {
  double volume = 10e-3;            // m^3
  double impeller_length = 0.110;   // m
  double fill_level = 0.05283;      // m
  double batch_mass = 1.664;        // kg, API + binder
  double rpm = 306;
  double spray_rate = 400;          // g/min
  double addition_time = 180;       // s
  template <class V>
  void describe(V& v) {
    using cfg::Spec;
    v.num("volume", volume, Spec("Granulator volume").unit("m^3").gt(0));
    v.num("impeller_length", impeller_length, Spec("Impeller length (blade tip radius)").unit("m").gt(0));
    v.num("fill_level", fill_level, Spec("Height of the powder bed").unit("m").gt(0));
    v.num("batch_mass", batch_mass, Spec("Mass of API and binder").unit("kg").gt(0));
    v.num("rpm", rpm, Spec("Impeller speed").unit("1/min").gt(0));
    v.num("spray_rate", spray_rate, Spec("Liquid addition rate").unit("g/min").gt(0));
    v.num("addition_time", addition_time, Spec("Liquid addition time").unit("s").gt(0));
  }
};

struct ScaleTargetConfig {
  double volume = 1e-3;             // m^3
  double impeller_length = 0.05256; // m
  double bowl_radius = 0.062;       // m
  template <class V>
  void describe(V& v) {
    using cfg::Spec;
    v.num("volume", volume, Spec("Target granulator volume").unit("m^3").gt(0));
    v.num("impeller_length", impeller_length, Spec("Impeller length of the target granulator (its geometry)").unit("m").gt(0));
    v.num("bowl_radius", bowl_radius, Spec("Inner bowl radius of the target granulator").unit("m").gt(0));
  }
};

struct ScaleConfig {
  ScaleSystemConfig original;
  ScaleTargetConfig target;
  double binder_fraction = 0.04;    // binder mass / batch mass (DBA; WBA carries the same binder in the spray)
  double particle_radius = 0.002;   // m, API and binder alike
  double api_density = 1557, binder_density = 1210;  // kg/m^3 (table 2.4)
  double packing_fraction = 0.6;
  double rate_multiplier = 3;
  template <class V>
  void describe(V& v) {
    using cfg::Spec;
    v.section("original", original, Spec("The production granulator (defaults: thesis tables 2.1-2.2, 10 L)"));
    v.section("target", target, Spec("The scaled-down granulator (defaults: the 1 L bowl of SPEC §6)"));
    v.num("binder_fraction", binder_fraction, Spec("Binder mass fraction of the batch").ge(0).lt(1));
    v.num("particle_radius", particle_radius, Spec("Radius of the model API and binder spheres").unit("m").gt(0));
    v.num("api_density", api_density, Spec("API particle density").unit("kg/m^3").gt(0));
    v.num("binder_density", binder_density, Spec("Binder particle density").unit("kg/m^3").gt(0));
    v.num("packing_fraction", packing_fraction, Spec("Solid fraction of the model bed").gt(0).lt(1));
    v.num("rate_multiplier", rate_multiplier, Spec("Spray rate multiplier at constant liquid-to-solid ratio (the thesis used 3 to shorten the run)").gt(0));
  }
};

struct ScaleRow {
  std::string name, unit;
  double original, scaled;
};

/// The rows of thesis table 2.2, computed.
std::vector<ScaleRow> scale_down(const ScaleConfig& c);
/// `granulate scale CONFIG` (CONFIG may be "-" for the defaults): prints the table; exit code 0 or 2.
int run_scale(const std::string& config_path);

}  // namespace granulate::dem
