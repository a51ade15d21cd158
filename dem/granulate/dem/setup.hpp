#pragma once
// Turns a validated SceneConfig into a ready System: material and pair tables, walls (with the built-in
// granulator), explicit and randomly inserted particles, the time step, the removal domain.
#include <string>
#include <vector>

#include "granulate/dem/config.hpp"
#include "granulate/dem/system.hpp"

namespace granulate::dem {

struct SetupReport {
  double dt = 0;
  double rayleigh_time = 0;  // smallest Rayleigh time of the particles present, s
  double stable_dt = 0;      // stable_fraction x rayleigh_time
  std::vector<std::string> warnings;
  std::vector<std::string> notes;
};

/// Builds the system. Throws cfg::ConfigError for problems only visible now (an unsafe time step under
/// timestep_policy = refuse, an insertion region too full), std::runtime_error for unreadable meshes.
System build_system(const SceneConfig& c, SetupReport& report);

/// Refuses (cfg::ConfigError) a step dt that cannot reach c.simulation.end_time: one that no longer
/// advances the clock there, or more steps than simulation.max_steps. build_system checks it; a resumed
/// run whose end time is known only from its checkpoint (--end-time +W) checks it again.
void check_step_budget(const SceneConfig& c, double dt);

/// The impeller and bowl meshes of the built-in granulator, for export.
struct NamedMesh {
  std::string name;
  TriMesh mesh;
};
std::vector<NamedMesh> granulator_meshes(const GranulatorConfig& g);

}  // namespace granulate::dem
