#include "granulate/dem/setup.hpp"
#include "granulate/dem/particle_file.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <sstream>
#include <unordered_map>

#include "granulate/dem/binder_solution.hpp"
#include "granulate/dem/bridge.hpp"
#include "granulate/dem/granulator.hpp"
#include "granulate/dem/random.hpp"

namespace granulate::dem {

namespace {

double sample_radius(const MaterialConfig& m, std::mt19937_64& g) {
  if (!m.radius_distribution) return m.radius;
  const auto& d = *m.radius_distribution;
  if (d.kind == "uniform") return d.min + (d.max - d.min) * uniform01(g);
  for (int tries = 0; tries < 1000; ++tries) {  // truncated lognormal by rejection
    const double r = d.median * std::exp(d.sigma * normal01(g));
    if (r >= d.min && r <= d.max) return r;
  }
  return d.median;
}

double max_radius(const MaterialConfig& m) { return m.radius_distribution ? m.radius_distribution->max : m.radius; }

/// Hash grid of placed spheres for the overlap test during insertion.
class PlacementGrid {
 public:
  explicit PlacementGrid(double cell) : cell_(cell) {}
  void add(const Vec3& x, double r) {
    pts_.push_back({x, r});
    grid_[key(x)].push_back(int(pts_.size()) - 1);
  }
  bool overlaps(const Vec3& x, double r) const {
    const auto c = coords(x);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          auto it = grid_.find(pack(c[0] + dx, c[1] + dy, c[2] + dz));
          if (it == grid_.end()) continue;
          for (int q : it->second) {
            const double s = r + pts_[q].second;
            if (norm2(x - pts_[q].first) < s * s) return true;
          }
        }
    return false;
  }

 private:
  std::array<long long, 3> coords(const Vec3& x) const {
    // Clamped before the cast: a region far beyond any granulator (1e28 m, from a typo) must not turn into
    // an out-of-range double-to-integer conversion (undefined). The key keeps 21 bits per axis anyway, and
    // the overlap test compares real distances, so clamped cells only share buckets.
    auto cell = [&](double v) { return (long long)std::clamp(std::floor(v / cell_), -0x1p52, 0x1p52); };
    return {cell(x.x), cell(x.y), cell(x.z)};
  }
  static long long pack(long long a, long long b, long long c) { return (a & 0x1FFFFF) | ((b & 0x1FFFFF) << 21) | ((c & 0x1FFFFF) << 42); }
  long long key(const Vec3& x) const {
    auto c = coords(x);
    return pack(c[0], c[1], c[2]);
  }
  double cell_;
  std::vector<std::pair<Vec3, double>> pts_;
  std::unordered_map<long long, std::vector<int>> grid_;
};

}  // namespace

std::vector<NamedMesh> granulator_meshes(const GranulatorConfig& g) {
  return {{"bowl", make_bowl_mesh(g)}, {"impeller", make_impeller_mesh(g.impeller)}};
}

void check_step_budget(const SceneConfig& c, double dt) {
  // A step that cannot advance the clock at end_time (t + dt == t), or one that needs more steps than
  // simulation.max_steps, would run for ever: refused before any work.
  const double T = c.simulation.end_time, steps = T / dt;
  if (!(T + dt > T) || !(steps <= double(c.simulation.max_steps)))
    throw cfg::ConfigError({cfg::Issue{c.source_file, c.line_of("simulation.timestep"), "simulation.timestep", cfg::format_number(dt),
                                       "a step that reaches end_time = " + cfg::format_number(T) + " s in at most simulation.max_steps = " +
                                           std::to_string(c.simulation.max_steps) + " steps (this one needs " + cfg::format_number(steps) +
                                           "; raise simulation.max_steps to allow more)"}});
}

System build_system(const SceneConfig& c, SetupReport& rep) {
  System s;
  // ---- materials and pair table ----------------------------------------------------------------------
  std::vector<MaterialConfig> mats = c.materials;
  if (std::none_of(mats.begin(), mats.end(), [](const MaterialConfig& m) { return m.name == "steel"; }))
    mats.push_back(steel_material());
  for (const auto& m : mats) s.materials.push_back({m.name, m.density, m.shear_modulus, m.poisson_ratio, false});
  const std::size_t nm = mats.size();
  s.model = c.contact.normal_model == "linear" ? NormalModel::Linear : NormalModel::Hertz;
  {
    std::unordered_map<std::string, int> index;
    for (std::size_t a = 0; a < nm; ++a) index.emplace(mats[a].name, int(a));
    std::vector<double> G(nm), nu(nm);
    for (std::size_t a = 0; a < nm; ++a) {
      G[a] = mats[a].rigid ? std::numeric_limits<double>::infinity() : mats[a].shear_modulus;  // 1/E = 0: rigid
      nu[a] = mats[a].poisson_ratio;
    }
    const auto& d = c.interactions.defaults;
    const PairCoeffs def{d.restitution, d.sliding_friction, d.rolling_friction};
    std::vector<PairTable::Override> over;
    std::unordered_map<std::uint64_t, std::size_t> seen;  // an override of the same pair refines the earlier one
    for (const auto& o : c.interactions.pairs) {
      if (o.materials.size() != 2 || !index.count(o.materials[0]) || !index.count(o.materials[1])) continue;
      const int a = index[o.materials[0]], b = index[o.materials[1]];
      auto [it, fresh] = seen.emplace(PairTable::key(a, b), over.size());
      if (fresh) over.push_back({a, b, def});
      PairCoeffs& pc = over[it->second].c;
      if (o.restitution) pc.restitution = *o.restitution;
      if (o.sliding_friction) pc.sliding_friction = *o.sliding_friction;
      if (o.rolling_friction) pc.rolling_friction = *o.rolling_friction;
    }
    s.pairs.build(std::move(G), std::move(nu), def, over, c.contact.linear_stiffness, c.contact.tangential_stiffness_ratio);
  }

  // Explicit particles first, then those of each from_file entry, in that order (ids follow it).
  std::vector<ExplicitParticle> given = c.particles.explicit_;
  for (std::size_t k = 0; k < c.particles.from_file.size(); ++k) {
    FileParticles fp = read_particle_file(c, k);
    if (c.particles.from_file[k].liquid > 0)  // a uniform film (add_liquid puts it on the API particles only)
      for (auto& e : fp.particles) {
        e.liquid = c.particles.from_file[k].liquid;
        e.concentration = c.particles.from_file[k].concentration;
      }
    rep.notes.push_back(fp.note);
    for (auto& w : fp.warnings) rep.warnings.push_back(std::move(w));
    given.insert(given.end(), std::make_move_iterator(fp.particles.begin()), std::make_move_iterator(fp.particles.end()));
  }
  double rmax = 0;
  for (const auto& e : given)
    rmax = std::max(rmax, e.radius ? *e.radius : mats[s.material_index(e.material)].radius);
  for (const auto& ins : c.particles.insert) rmax = std::max(rmax, max_radius(mats[s.material_index(ins.material)]));

  // ---- walls -----------------------------------------------------------------------------------------
  if (c.granulator) {
    const auto& g = *c.granulator;
    const int wm = s.material_index(g.material);
    s.materials[wm].is_wall = true;
    if (g.bowl_contact == "analytic") {
      s.planes.push_back({{0, 0, 0}, {0, 0, 1}, wm});
      if (g.lid) s.planes.push_back({{0, 0, g.bowl_height}, {0, 0, -1}, wm});
      s.cylinders.push_back({{0, 0, 0}, {0, 0, 1}, g.bowl_radius, true, wm});
    } else {
      MeshWall bowl;
      bowl.name = "bowl";
      bowl.mesh = make_bowl_mesh(g);
      bowl.material = wm;
      s.meshes.push_back(std::move(bowl));
    }
    MeshWall imp;
    imp.name = "impeller";
    imp.mesh = make_impeller_mesh(g.impeller);
    imp.material = wm;
    imp.rotating = true;
    imp.axis = {0, 0, 1};
    imp.omega = g.impeller.rpm * 2 * M_PI / 60.0;
    imp.start_time = g.impeller.start_time;
    s.meshes.push_back(std::move(imp));
    s.bowl_height = g.bowl_height;
    s.bowl_radius = g.bowl_radius;
    s.has_domain = true;
    s.domain_lo = {-g.bowl_radius - 0.01, -g.bowl_radius - 0.01, -0.01};
    s.domain_hi = {g.bowl_radius + 0.01, g.bowl_radius + 0.01, g.bowl_height + 0.01};
  }
  for (std::size_t i = 0; i < c.walls.size(); ++i) {
    const auto& w = c.walls[i];
    const int wm = s.material_index(w.material);
    s.materials[wm].is_wall = true;
    if (w.plane) s.planes.push_back({w.plane->point, normalized(w.plane->normal), wm});
    if (w.cylinder) s.cylinders.push_back({w.cylinder->axis_point, normalized(w.cylinder->axis_direction), w.cylinder->radius, w.cylinder->inside, wm});
    if (w.mesh) {
      namespace fs = std::filesystem;
      fs::path f = w.mesh->file;
      if (f.is_relative()) f = fs::path(c.base_dir) / f;
      MeshWall mw;
      mw.name = w.name.empty() ? "mesh" + std::to_string(i) : w.name;
      mw.mesh = read_stl(f.string());
      for (auto& v : mw.mesh.vertices) v = v * w.mesh->scale + w.mesh->translate;
      mw.material = wm;
      if (w.mesh->rotation) {
        mw.rotating = true;
        mw.axis_point = w.mesh->rotation->axis_point;
        mw.axis = normalized(w.mesh->rotation->axis_direction);
        mw.omega = w.mesh->rotation->rpm * 2 * M_PI / 60.0;
        mw.start_time = w.mesh->rotation->start_time;
      }
      s.meshes.push_back(std::move(mw));
    }
  }
  // ---- wet model: kinds, liquid parameters ------------------------------------------------------------
  auto kind_of = [](const std::string& k) {
    return k == "api" ? Kind::Api : k == "binder" ? Kind::Binder : k == "droplet" ? Kind::Droplet : Kind::Solid;
  };
  double reach = 0;  // farthest a wall bridge can reach (its rupture distance), m
  for (const auto& m : mats) {
    WetMaterial w;
    w.kind = kind_of(m.kind);
    w.density = m.density;
    if (w.kind == Kind::Api) {
      w.porosity = m.porosity;
      w.max_retention = m.max_liquid_retention;
      w.washburn = m.washburn_constant;
    }
    s.wet.mat.push_back(w);
  }
  if (c.liquid) {
    const auto& lc = *c.liquid;
    s.wet.enabled = true;
    LiquidParams& lq = s.wet.liq;
    lq.density = lc.density;
    lq.theta = lc.contact_angle;
    lq.c_sat = lc.solubility;
    lq.k_diss = binder::dissolution_rate_constant(lc.solubility, lc.dissolution_fraction, lc.dissolution_time);
    lq.ca_switch = lc.viscous_capillary_number;
    lq.viscous = lc.viscous_forces;
    lq.wall_rabinovich = lc.wall_capillary == "rabinovich";
    // (auto: the network where the bulk steps beyond the reference step, docs/wet.md "The dampers' network
    // solve"; the reference step keeps the pair loads, bit-identical to the code before the key)
    lq.network_dampers = lc.viscous_solve == "network" || (lc.viscous_solve == "auto" && c.simulation.bulk_steps > 1);
    lq.network_tol = lc.network_tolerance;
    lq.wall_bridges = lc.wall_bridges;
    lq.high_viscosity = lc.high_viscosity;
    for (const auto& m : mats)
      if (m.kind == "api") {
        const double rm = max_radius(m), mass = m.density * 4.0 / 3.0 * M_PI * rm * rm * rm;
        reach = std::max(reach, bridge::rupture_distance(0.5 * m.max_liquid_retention * mass / lc.density, lc.contact_angle));
      }
  }
  s.wall_reach_margin = reach;
  for (auto& m : s.meshes) {
    // Each particle keeps the triangles within its radius + one neighbour skin (MeshWall::contacts_cached).
    m.candidate_skin = c.neighbor.skin;
    // The grid lists one particle diameter farther, so that a particle that far from the mesh needs no
    // query for a while (System::compute_forces, WallSkip;
    // docs/performance.md "Pair sums in the pair pass; mesh queries left out").
    m.candidate_margin = 2 * rmax;
    m.prepare(std::max(rmax + reach, 1e-6));
  }
  if (c.safety.domain) {
    s.has_domain = true;
    s.domain_lo = c.safety.domain->min;
    s.domain_hi = c.safety.domain->max;
  }

  // ---- particles -------------------------------------------------------------------------------------
  PlacementGrid grid(std::max(2 * rmax, 1e-6));
  // Liquid state of the particle just added: a droplet is its liquid; an API may start with external
  // liquid of a given concentration (explicit particles), and its dynamics then use solid + liquid mass.
  auto add_liquid = [&s](int mi, double liquid, double conc) {
    if (!s.wet.enabled) return;
    const double m0 = s.p.m.back();
    const Kind k = s.wet.kind(mi);
    if (k == Kind::Droplet) s.wet.L.add(0, m0 * (1 - conc), m0 * conc);
    else if (k == Kind::Api) s.wet.L.add(m0, liquid * (1 - conc), liquid * conc);
    else s.wet.L.add(m0, 0, 0);
    if (k == Kind::Api && liquid > 0) s.wet.update_mass(s.p, s.p.size() - 1);
  };
  for (const auto& e : given) {
    const int mi = s.material_index(e.material);
    const double r = e.radius ? *e.radius : mats[mi].radius;
    s.p.add(s.next_id++, mi, r, mats[mi].density, e.position, e.velocity, e.angular_velocity);
    grid.add(e.position, r);
    add_liquid(mi, e.liquid, e.concentration);
  }
  std::mt19937_64 rng(static_cast<std::uint64_t>(c.simulation.seed));
  for (std::size_t k = 0; k < c.particles.insert.size(); ++k) {
    const auto& ins = c.particles.insert[k];
    const int mi = s.material_index(ins.material);
    long long placed = 0, attempts = 0;
    const long long budget = ins.max_attempts * std::max<long long>(ins.count, 1);
    while (placed < ins.count && attempts < budget) {
      ++attempts;
      const double r = sample_radius(mats[mi], rng);
      Vec3 x;
      if (ins.region.box) {
        const auto& b = *ins.region.box;
        x = {b.min.x + r + (b.max.x - b.min.x - 2 * r) * uniform01(rng), b.min.y + r + (b.max.y - b.min.y - 2 * r) * uniform01(rng),
             b.min.z + r + (b.max.z - b.min.z - 2 * r) * uniform01(rng)};
      } else {
        const auto& cy = *ins.region.cylinder;
        const double R = cy.radius - r;
        if (R <= 0) break;
        const double rho = R * std::sqrt(uniform01(rng)), phi = 2 * M_PI * uniform01(rng);
        x = {cy.center.x + rho * std::cos(phi), cy.center.y + rho * std::sin(phi), cy.z_min + r + (cy.z_max - cy.z_min - 2 * r) * uniform01(rng)};
      }
      if (grid.overlaps(x, r) || s.touches_wall(x, r)) continue;
      grid.add(x, r);
      s.p.add(s.next_id++, mi, r, mats[mi].density, x, ins.velocity, {});
      add_liquid(mi, 0, 0);
      ++placed;
    }
    if (placed < ins.count) {
      std::ostringstream os;
      os << "an insertion region that can hold " << ins.count << " particles without overlap (placed only " << placed
         << " after " << attempts << " random tries; enlarge the region or raise max_attempts)";
      throw cfg::ConfigError({cfg::Issue{c.source_file, c.line_of("particles.insert[" + std::to_string(k) + "].count"), "particles.insert[" + std::to_string(k) + "].count", std::to_string(ins.count), os.str()}});
    }
  }
  s.resize_wall_history();
  if (s.wet.enabled) {
    for (std::size_t i = 0; i < s.p.size(); ++i) {
      s.wet.water_initial += s.wet.L.ew[i] + s.wet.L.iw[i];
      const double powder = s.wet.kind(s.p.mat[i]) == Kind::Binder ? s.wet.L.solid[i] : 0.0;
      s.wet.binder_initial += s.wet.L.eb[i] + s.wet.L.ib[i] + powder;
      s.wet.powder_initial += powder;
    }
    for (std::size_t k = 0; k < c.nozzles.size(); ++k) {
      const auto& nc = c.nozzles[k];
      Nozzle nz;
      nz.material = s.material_index(nc.material);
      nz.position = nc.position;
      nz.direction = normalized(nc.direction);
      nz.half_angle = 0.5 * nc.cone_angle * M_PI / 180;
      nz.spray_radius = nc.spray_radius;
      nz.speed = nc.speed;
      nz.rate = nc.mass_rate / 1000 / 60;
      nz.start = nc.start_time;
      nz.stop = nc.stop_time;
      nz.concentration = nc.concentration;
      nz.insert_interval = nc.insert_interval;
      nz.next_insert = nc.start_time;
      nz.droplet_radius = mats[nz.material].radius;
      nz.droplet_mass = c.liquid->density * 4.0 / 3.0 * M_PI * std::pow(nz.droplet_radius, 3);
      nz.rng.seed(static_cast<std::uint64_t>(c.simulation.seed) ^ (0x9E3779B97F4A7C15ull * (k + 1)));
      s.wet.nozzles.push_back(nz);
    }
  }

  // ---- time step -------------------------------------------------------------------------------------
  s.gravity = c.simulation.gravity;
  s.skin = c.neighbor.skin;
  s.sort_interval = c.neighbor.sort_interval;
  s.bridge_sort_interval = c.neighbor.bridge_sort_interval;
  s.max_speed = c.safety.max_speed;
  s.max_overlap_ratio = c.safety.max_overlap_ratio;
  rep.rayleigh_time = s.min_rayleigh_time();
  for (const Nozzle& nz : s.wet.nozzles) {  // droplets arrive later; their Rayleigh time counts from the start
    const Material& m = s.materials[nz.material];
    rep.rayleigh_time = std::min(rep.rayleigh_time, rayleigh_time(nz.droplet_radius, m.density, m.G, m.nu));
  }
  rep.stable_dt = c.simulation.stable_fraction * rep.rayleigh_time;
  s.dt = c.simulation.timestep ? *c.simulation.timestep : c.simulation.timestep_fraction * rep.rayleigh_time;
  if (s.model == NormalModel::Linear) {
    // Linear law: the stable step is set by the spring period, pi sqrt(m*/k), not by the Rayleigh time.
    double mmin = 1e300;
    for (std::size_t i = 0; i < s.p.size(); ++i) mmin = std::min(mmin, s.p.m[i]);
    rep.stable_dt = c.simulation.stable_fraction * M_PI * std::sqrt(0.5 * mmin / c.contact.linear_stiffness);
    if (!c.simulation.timestep) s.dt = c.simulation.timestep_fraction / c.simulation.stable_fraction * rep.stable_dt;
  }
  // Multi-rate stepping: the step above is the droplets' (sub-)step; the bulk steps bulk_steps times it.
  const double fine_dt = s.dt;
  s.substeps = int(c.simulation.bulk_steps);
  s.droplet_bulk_step = c.simulation.droplet_bulk_step;
  s.dt = fine_dt * double(s.substeps);
  rep.dt = s.dt;
  check_step_budget(c, s.dt);
  // Shrinking elements (binder, droplets): the Rayleigh time is proportional to the radius, so the step
  // stays stable down to r_min = dt / (stable_fraction x T_R(1 m)).
  for (std::size_t m = 0; m < s.wet.mat.size() && s.wet.enabled; ++m) {
    WetMaterial& w = s.wet.mat[m];
    if (w.kind != Kind::Binder && w.kind != Kind::Droplet) continue;
    const Material& mm = s.materials[m];
    // (droplets step the sub-step; binder crumbs, in the bulk, the bulk step)
    w.min_radius = (w.kind == Kind::Droplet ? fine_dt : s.dt) / (c.simulation.stable_fraction * rayleigh_time(1.0, mm.density, mm.G, mm.nu));
  }
  std::ostringstream os;
  os << "time step " << fine_dt << " s = " << fine_dt / rep.rayleigh_time << " x the smallest Rayleigh time (" << rep.rayleigh_time
     << " s); stable step " << rep.stable_dt << " s";
  rep.notes.push_back(os.str());
  // With bulk_steps > 1 the step to check is the bulk's against the bulk's own materials (droplets sub-cycle).
  double checked_dt = fine_dt, checked_stable = rep.stable_dt, checked_tr = rep.rayleigh_time;
  if (s.substeps > 1 && s.model == NormalModel::Hertz) {
    double tr = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < s.p.size(); ++i) {
      const int m = s.p.mat[i];
      if (s.wet.enabled && s.wet.kind(m) == Kind::Droplet) continue;
      tr = std::min(tr, rayleigh_time(s.p.r[i], s.materials[m].density, s.materials[m].G, s.materials[m].nu));
    }
    if (std::isfinite(tr)) {
      checked_dt = s.dt;
      checked_tr = tr;
      checked_stable = c.simulation.stable_fraction * tr;
      std::ostringstream m;
      m << "multi-rate: bulk step " << s.dt << " s = " << s.substeps << " x " << fine_dt << " s = " << s.dt / tr
        << " x the bulk's smallest Rayleigh time (" << tr << " s); droplets sub-cycle at " << fine_dt << " s";
      rep.notes.push_back(m.str());
    }
  } else if (s.substeps > 1) {
    checked_dt = s.dt;
    checked_stable = rep.stable_dt;
  }
  if (checked_dt > checked_stable) {
    const bool bulk = checked_dt != fine_dt;  // the bulk step failed: bulk_steps is the key to name
    const char* key = bulk ? "simulation.bulk_steps" : "simulation.timestep";
    std::ostringstream w;
    w << "the " << (bulk ? "bulk" : "time") << " step " << checked_dt << " s exceeds the stable step " << checked_stable
      << " s (simulation.stable_fraction = " << c.simulation.stable_fraction << " of the smallest Rayleigh time " << checked_tr << " s)";
    if (c.simulation.timestep_policy == "refuse")
      throw cfg::ConfigError({cfg::Issue{c.source_file, c.line_of(key), key, bulk ? std::to_string(s.substeps) : cfg::format_number(fine_dt),
                                         "a step at most the stable step " + cfg::format_number(checked_stable) + " s (timestep_policy = refuse)"}});
    rep.warnings.push_back(w.str());
  }
  return s;
}

}  // namespace granulate::dem
