#include "granulate/dem/config.hpp"
#include "granulate/dem/particle_file.hpp"

#include <algorithm>
#include <cmath>
#include <cctype>
#include <filesystem>
#include <set>

namespace granulate::dem {

MaterialConfig steel_material() {
  MaterialConfig m;
  m.name = "steel";
  m.density = 7800;
  m.shear_modulus = 7.9e10;
  m.poisson_ratio = 0.3;
  m.radius = 1;  // unused for walls
  return m;
}

namespace {
// Densities above this make derived masses (4/3 pi r^3 rho, liquid per mass) overflow long before any real
// material (osmium: 2.26e4 kg/m^3) is reached.
constexpr double kMaxDensity = 1e6;
const char* kDensityBound = "a density of at most 1e6 kg/m^3 (masses derived from it must stay finite)";
}  // namespace

void validate_scene(const SceneConfig& c, cfg::Diagnostics& d) {
  if (c.liquid && c.liquid->density > kMaxDensity) d.error("liquid.density", cfg::format_number(c.liquid->density), kDensityBound);
  std::set<std::string> names;
  for (std::size_t i = 0; i < c.materials.size(); ++i) {
    const auto& m = c.materials[i];
    const std::string p = "materials[" + std::to_string(i) + "]";
    if (!names.insert(m.name).second) d.error(p + ".name", m.name, "a material name not used before");
    if (m.density > kMaxDensity) d.error(p + ".density", cfg::format_number(m.density), kDensityBound);
    if (m.youngs_modulus && d.locations().has(p + ".shear_modulus"))
      d.error(p + ".youngs_modulus", cfg::format_number(*m.youngs_modulus), "either youngs_modulus or shear_modulus, not both");
    if (m.radius_distribution) {
      const auto& rd = *m.radius_distribution;
      if (rd.max < rd.min) d.error(p + ".radius_distribution.max", cfg::format_number(rd.max), "max >= min");
      if (rd.kind == "lognormal" && (rd.median < rd.min || rd.median > rd.max))
        d.error(p + ".radius_distribution.median", cfg::format_number(rd.median), "a median within [min, max]");
    }
  }
  for (std::size_t k = 0; k < c.particles.from_file.size(); ++k)
    if (c.particles.from_file[k].liquid > 0 && !c.liquid)
      d.error("particles.from_file[" + std::to_string(k) + "].liquid", cfg::format_number(c.particles.from_file[k].liquid),
              "0 without a `liquid` section (a liquid film needs the liquid's properties)");
  names.insert("steel");
  auto known = [&](const std::string& path, const std::string& name) {
    if (!names.count(name)) {
      std::string all;
      for (const auto& n : names) all += (all.empty() ? "" : ", ") + n;
      d.error(path, name, "a defined material name (one of: " + all + ")");
    }
  };
  for (std::size_t i = 0; i < c.interactions.pairs.size(); ++i) {
    const auto& p = c.interactions.pairs[i];
    const std::string path = "interactions.pairs[" + std::to_string(i) + "].materials";
    if (p.materials.size() != 2) d.error(path, std::to_string(p.materials.size()) + " names", "exactly two material names");
    for (const auto& n : p.materials) known(path, n);
  }
  if (c.granulator) {
    known("granulator.material", c.granulator->material);
    const auto& g = *c.granulator;
    const auto& im = g.impeller;
    if (im.tip_radius >= g.bowl_radius) d.error("granulator.impeller.tip_radius", cfg::format_number(im.tip_radius), "a tip radius smaller than bowl_radius");
    if (im.hub_radius >= im.tip_radius) d.error("granulator.impeller.hub_radius", cfg::format_number(im.hub_radius), "a hub radius smaller than tip_radius");
    if (im.clearance + im.blade_height >= g.bowl_height)
      d.error("granulator.impeller.blade_height", cfg::format_number(im.blade_height), "clearance + blade_height below bowl_height");
    if (im.hub_height >= g.bowl_height) d.error("granulator.impeller.hub_height", cfg::format_number(im.hub_height), "a hub below the lid");
  }
  for (std::size_t i = 0; i < c.walls.size(); ++i) {
    const auto& w = c.walls[i];
    const std::string p = "walls[" + std::to_string(i) + "]";
    known(p + ".material", w.material);
    const int kinds = (w.plane ? 1 : 0) + (w.cylinder ? 1 : 0) + (w.mesh ? 1 : 0);
    if (kinds != 1) d.error(p, std::to_string(kinds) + " wall kinds", "exactly one of plane, cylinder, mesh");
    if (w.plane && norm(w.plane->normal) == 0) d.error(p + ".plane.normal", "[0, 0, 0]", "a non-zero normal");
    if (w.cylinder && norm(w.cylinder->axis_direction) == 0) d.error(p + ".cylinder.axis_direction", "[0, 0, 0]", "a non-zero direction");
    if (w.mesh && w.mesh->rotation && norm(w.mesh->rotation->axis_direction) == 0)
      d.error(p + ".mesh.rotation.axis_direction", "[0, 0, 0]", "a non-zero direction");
    if (w.mesh) {
      namespace fs = std::filesystem;
      fs::path f = w.mesh->file;
      if (f.is_relative()) f = fs::path(c.base_dir) / f;
      if (!fs::exists(f)) d.error(p + ".mesh.file", w.mesh->file, "an existing STL file (looked for " + f.string() + ")");
    }
  }
  auto not_rigid = [&](const std::string& path, const std::string& name) {
    for (const auto& m : c.materials)
      if (m.name == name && m.rigid) d.error(path, name, "a material that is not `rigid` (rigid materials are for walls only)");
  };
  for (std::size_t i = 0; i < c.particles.explicit_.size(); ++i) {
    known("particles.explicit[" + std::to_string(i) + "].material", c.particles.explicit_[i].material);
    not_rigid("particles.explicit[" + std::to_string(i) + "].material", c.particles.explicit_[i].material);
  }
  for (std::size_t i = 0; i < c.particles.from_file.size(); ++i) {
    const auto& pf = c.particles.from_file[i];
    const std::string p = "particles.from_file[" + std::to_string(i) + "]";
    if (!pf.material.empty()) {
      known(p + ".material", pf.material);
      not_rigid(p + ".material", pf.material);
    }
    for (std::size_t t = 0; t < pf.types.size(); ++t) {
      known(p + ".types[" + std::to_string(t) + "]", pf.types[t]);
      not_rigid(p + ".types[" + std::to_string(t) + "]", pf.types[t]);
    }
    const std::string format = particle_file_format(pf, c.base_dir);
    if (format == "liggghts" && pf.types.empty())
      d.error(p + ".types", "[]", "the material of each LIGGGHTS atom type, e.g. types: [api, binder] for types 1 and 2");
    if (format != "liggghts" && !pf.types.empty()) d.error(p + ".types", "", "no `types` (they map LIGGGHTS atom types; this file is " + format + ")");
    if (format != "csv" && !pf.material.empty()) d.error(p + ".material", pf.material, "no `material` (it is for CSV files; this file is " + format + ")");
    namespace fs = std::filesystem;
    const fs::path f = resolve_particle_file(pf, c.base_dir).path;
    if (!fs::is_regular_file(f)) d.error(p + ".file", pf.file, "an existing file (looked for " + f.string() + ")");
  }
  if (c.coupling) {
    const auto& cp = *c.coupling;
    auto ascending = [](const std::vector<double>& x) {
      for (std::size_t k = 1; k < x.size(); ++k)
        if (!(x[k] > x[k - 1])) return false;
      return true;
    };
    auto list_text = [](const std::vector<double>& x) {
      std::string t = "[";
      for (std::size_t k = 0; k < x.size(); ++k) t += (k ? ", " : "") + cfg::format_number(x[k]);
      return t + "]";
    };
    constexpr std::size_t kMaxCompartments = 8;
    auto compartments = [&](const std::string& p, const coupling::CompartmentConfig& cc) {
      const auto& z = cc.zone;
      const bool dynamic = cc.mode == "dynamic";
      if (dynamic && !c.liquid)
        d.error(p + ".mode", "dynamic", "a wet scene (a `liquid` section) for compartments by viscosity; or mode: static");
      if (z.box) {
        const auto& b = *z.box;
        if (!(b.max.x > b.min.x && b.max.y > b.min.y && b.max.z > b.min.z)) d.error(p + ".zone.box.max", "", "max > min in every coordinate");
      }
      const int kinds = int(!z.cuts.empty()) + int(z.spray) + int(bool(z.box)) + int(bool(z.cylinder));
      if (kinds > 1) d.error(p + ".zone", std::to_string(kinds) + " zone kinds", "at most one of cuts, spray, box and cylinder");
      if (const auto& cz = z.cylinder) {
        if (!(cz->r_max > cz->r_min)) d.error(p + ".zone.cylinder.r_max", cfg::format_number(cz->r_max), "r_max > r_min");
        if (!(cz->z_max > cz->z_min)) d.error(p + ".zone.cylinder.z_max", cfg::format_number(cz->z_max), "z_max > z_min");
      }
      if (!z.cuts.empty()) {
        if (!ascending(z.cuts) || !(z.cuts.front() > 0) || !(z.cuts.back() < 1))
          d.error(p + ".zone.cuts", list_text(z.cuts), "ascending fractions of the bed height, each in (0, 1)");
        if (z.cuts.size() + 1 > kMaxCompartments) d.error(p + ".zone.cuts", list_text(z.cuts), "at most 7 cuts (8 compartments)");
        if (z.upper_fraction) d.error(p + ".zone.upper_fraction", cfg::format_number(*z.upper_fraction), "no upper_fraction with cuts (the cuts are the layers)");
      }
      if (z.spray && c.nozzles.empty()) d.error(p + ".zone.spray", "true", "a scene with a spray nozzle (`nozzles`)");
      if (dynamic && (kinds > 0 || z.upper_fraction)) d.error(p + ".zone", "", "no zone keys in the dynamic mode (compartments follow the viscosity)");
      if (!cc.viscosities.empty()) {
        if (!dynamic) d.error(p + ".viscosities", list_text(cc.viscosities), "mode: dynamic (viscosity thresholds)");
        if (cc.viscosity) d.error(p + ".viscosity", cfg::format_number(*cc.viscosity), "either viscosity (two compartments) or viscosities (N)");
        if (!ascending(cc.viscosities) || !(cc.viscosities.front() > 0))
          d.error(p + ".viscosities", list_text(cc.viscosities), "ascending positive viscosities");
        if (cc.viscosities.size() + 1 > kMaxCompartments) d.error(p + ".viscosities", list_text(cc.viscosities), "at most 7 thresholds (8 compartments)");
      }
      if (cc.viscosity && !dynamic) d.error(p + ".viscosity", cfg::format_number(*cc.viscosity), "mode: dynamic (a viscosity threshold)");
    };
    compartments("coupling.compartments", cp.compartments);
    for (std::size_t k = 0; k < cp.compare.size(); ++k) {
      const std::string p = "coupling.compare[" + std::to_string(k) + "]";
      const auto& nc = cp.compare[k];
      compartments(p, nc);
      const bool ok = !nc.name.empty() && std::all_of(nc.name.begin(), nc.name.end(), [](char ch) {
        return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-';
      });
      if (!ok) d.error(p + ".name", nc.name, "a name of letters, digits, _ and -");
      for (std::size_t q = 0; q < k; ++q)
        if (cp.compare[q].name == nc.name) d.error(p + ".name", nc.name, "a name not used by another entry of coupling.compare");
    }
    if (cp.window.max_relative_error > 0 && cp.window.max_length < cp.window.length)
      d.error("coupling.window.max_length", cfg::format_number(cp.window.max_length), "max_length >= length");
  }
  for (std::size_t i = 0; i < c.particles.insert.size(); ++i) {
    const auto& ins = c.particles.insert[i];
    const std::string p = "particles.insert[" + std::to_string(i) + "]";
    known(p + ".material", ins.material);
    not_rigid(p + ".material", ins.material);
    const int kinds = (ins.region.box ? 1 : 0) + (ins.region.cylinder ? 1 : 0);
    if (kinds != 1) d.error(p + ".region", std::to_string(kinds) + " region kinds", "exactly one of box, cylinder");
    if (ins.region.box) {
      const auto& b = *ins.region.box;
      if (!(b.max.x > b.min.x && b.max.y > b.min.y && b.max.z > b.min.z)) d.error(p + ".region.box.max", "", "max > min in every coordinate");
    }
    if (ins.region.cylinder && !(ins.region.cylinder->z_max > ins.region.cylinder->z_min))
      d.error(p + ".region.cylinder.z_max", cfg::format_number(ins.region.cylinder->z_max), "z_max > z_min");
  }
  if (c.particles.explicit_.empty() && c.particles.insert.empty() && c.particles.from_file.empty())
    d.error("particles", "", "at least one explicit, inserted or file particle");
  auto kind_of = [&](const std::string& name) -> std::string {
    for (const auto& m : c.materials)
      if (m.name == name) return m.kind;
    return "solid";
  };
  const bool wet_kinds = std::any_of(c.materials.begin(), c.materials.end(), [](const MaterialConfig& m) { return m.kind != "solid"; });
  if (wet_kinds && !c.liquid) d.error("materials", "", "a `liquid` section when a material is of kind api, binder or droplet");
  for (std::size_t i = 0; i < c.nozzles.size(); ++i) {
    const auto& nz = c.nozzles[i];
    const std::string p = "nozzles[" + std::to_string(i) + "]";
    known(p + ".material", nz.material);
    if (names.count(nz.material) && kind_of(nz.material) != "droplet") d.error(p + ".material", nz.material, "a material of kind droplet");
    if (!c.liquid) d.error(p, "", "a `liquid` section (nozzles spray liquid)");
    if (!(nz.stop_time > nz.start_time)) d.error(p + ".stop_time", cfg::format_number(nz.stop_time), "a stop_time after start_time");
    if (norm(nz.direction) == 0) d.error(p + ".direction", "[0, 0, 0]", "a non-zero direction");
  }
  for (std::size_t i = 0; i < c.materials.size(); ++i)
    if (c.liquid && c.materials[i].kind == "droplet" && std::fabs(c.materials[i].density - c.liquid->density) > 1e-9 * c.liquid->density)
      d.error("materials[" + std::to_string(i) + "].density", cfg::format_number(c.materials[i].density),
              "the liquid density " + cfg::format_number(c.liquid->density) + " kg/m^3 (a droplet is liquid)");
  for (std::size_t i = 0; i < c.materials.size(); ++i)
    if (c.materials[i].kind == "droplet" && c.materials[i].radius_distribution)
      d.error("materials[" + std::to_string(i) + "].radius_distribution", "", "droplets of one radius (the material's `radius`)");
  if (c.safety.domain) {
    const auto& b = *c.safety.domain;
    if (!(b.max.x > b.min.x && b.max.y > b.min.y && b.max.z > b.min.z)) d.error("safety.domain.max", "", "max > min in every coordinate");
  }
  if (c.simulation.timestep && *c.simulation.timestep >= c.simulation.end_time)
    d.error("simulation.timestep", cfg::format_number(*c.simulation.timestep), "a time step smaller than end_time");
}

SceneConfig load_scene(const std::string& file) {
  auto loc = std::make_shared<cfg::Locations>();
  cfg::Diagnostics diag(file, loc);
  SceneConfig c = cfg::load_file<SceneConfig>(file, diag);
  c.base_dir = std::filesystem::path(file).parent_path().string();
  if (c.base_dir.empty()) c.base_dir = ".";
  c.source_file = file;
  c.locations = loc;
  diag.throw_if_errors();
  validate_scene(c, diag);
  diag.throw_if_errors();
  for (auto& m : c.materials)  // one modulus from here on: G (the resolved configuration shows it)
    if (m.youngs_modulus) {
      m.shear_modulus = *m.youngs_modulus / (2 * (1 + m.poisson_ratio));
      m.youngs_modulus.reset();
    }
  return c;
}

}  // namespace granulate::dem
