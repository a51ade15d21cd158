#include "granulate/dem/scale.hpp"

#include <cmath>
#include <cstdio>
#include <iostream>

#include "granulate/log.hpp"

namespace granulate::dem {

std::vector<ScaleRow> scale_down(const ScaleConfig& c) {
  const ScaleSystemConfig& o = c.original;
  const double L = c.target.impeller_length / o.impeller_length;  // length ratio
  const double vsphere = 4.0 / 3.0 * M_PI * std::pow(c.particle_radius, 3);
  const double m_api = vsphere * c.api_density, m_binder = vsphere * c.binder_density;
  const double fb = c.binder_fraction;
  const double rho_mix = 1 / ((1 - fb) / c.api_density + fb / c.binder_density);
  const double h2 = o.fill_level * L;
  const double m2 = M_PI * c.target.bowl_radius * c.target.bowl_radius * h2 * c.packing_fraction * rho_mix;
  const double n_api1 = std::round((1 - fb) * o.batch_mass / m_api), n_b1 = std::round(fb * o.batch_mass / m_binder);
  const double n_api2 = std::round((1 - fb) * m2 / m_api), n_b2 = std::round(fb * m2 / m_binder);
  const double rpm2 = o.rpm * std::sqrt(1 / L);
  const double rate2 = c.rate_multiplier * o.spray_rate * L * L;
  const double ls = o.spray_rate * o.addition_time / 60 / (1000 * o.batch_mass);  // kg liquid / kg solid
  const double t2 = ls * m2 * 1000 / rate2 * 60;
  return {
      {"granulator volume", "L", o.volume * 1e3, c.target.volume * 1e3},
      {"impeller length", "mm", o.impeller_length * 1e3, c.target.impeller_length * 1e3},
      {"filling level", "mm", o.fill_level * 1e3, h2 * 1e3},
      {"total mass of API and binder", "kg", o.batch_mass, m2},
      {"total number of API and binder particles", "", n_api1 + n_b1, n_api2 + n_b2},
      {"number of API particles", "", n_api1, n_api2},
      {"number of binder particles", "", n_b1, n_b2},
      {"impeller speed", "rpm", o.rpm, rpm2},
      {"liquid addition rate", "g/min", o.spray_rate, rate2},
      {"liquid addition time", "s", o.addition_time, t2},
      {"liquid-to-solid ratio", "kg/kg", ls, ls},
      {"Froude number D N^2 / g (D = 2 x impeller length)", "", 2 * o.impeller_length * std::pow(o.rpm * 2 * M_PI / 60, 2) / 9.81,
       2 * c.target.impeller_length * std::pow(rpm2 * 2 * M_PI / 60, 2) / 9.81},
  };
}

int run_scale(const std::string& config_path) {
  ScaleConfig c;
  try {
    if (config_path != "-") {
      auto loc = std::make_shared<cfg::Locations>();
      cfg::Diagnostics d(config_path, loc);
      c = cfg::load_file<ScaleConfig>(config_path, d);
      d.throw_if_errors();
    }
  } catch (const std::exception& e) {
    Log::get().error(e.what());
    return 2;
  }
  std::printf("%-50s %14s %14s  %s\n", "quantity", "original", "scaled", "unit");
  for (const ScaleRow& r : scale_down(c)) std::printf("%-50s %14.6g %14.6g  %s\n", r.name.c_str(), r.original, r.scaled, r.unit.c_str());
  std::printf("(constant Froude number, dimensionless spray flux x %g, fill fraction and liquid-to-solid ratio; thesis section 2.2)\n",
              c.rate_multiplier);
  return 0;
}

}  // namespace granulate::dem
