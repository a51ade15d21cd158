#pragma once
// Configuration of a DEM scene: one plain struct per component, each listing its keys once in describe()
// (read, written back by `granulate check`, and documented in docs/config.md from the same list).
// SI units throughout: m, kg, s, Pa, rad unless a key says otherwise.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "granulate/config.hpp"
#include "granulate/box.hpp"
#include "granulate/coupling/config.hpp"
#include "granulate/vec3.hpp"

namespace granulate::dem {

using cfg::AutoNumber;
using cfg::Spec;

struct RadiusDistribution {
  std::string kind = "uniform";
  double min = 0.0015, max = 0.0025;  // m
  double median = 0.002, sigma = 0.1;  // lognormal: median radius (m), standard deviation of ln r
  template <class V>
  void describe(V& v) {
    v.choice("kind", kind, {"uniform", "lognormal"}, Spec("Radius distribution: uniform in [min, max] or lognormal truncated to [min, max]."));
    v.num("min", min, Spec("Smallest radius").unit("m").gt(0));
    v.num("max", max, Spec("Largest radius").unit("m").gt(0));
    v.num("median", median, Spec("Lognormal median radius").unit("m").gt(0));
    v.num("sigma", sigma, Spec("Lognormal standard deviation of ln r").ge(0));
  }
};

struct MaterialConfig {
  std::string name;
  std::string kind = "solid";
  double density = 1557;        // kg/m^3 (MCC, table 2.4)
  double shear_modulus = 1e6;   // Pa
  std::optional<double> youngs_modulus;  // Pa, alternative to shear_modulus (converted at load)
  bool rigid = false;
  double poisson_ratio = 0.3;
  double radius = 0.002;        // m
  std::optional<RadiusDistribution> radius_distribution;
  double porosity = 0.1;                 // api (table 2.4)
  double max_liquid_retention = 0.45;    // api, kg liquid / kg dry solid (table 2.4)
  double washburn_constant = 3.65e-17;   // api, m^5 (table 2.4, SPEC §5)
  template <class V>
  void describe(V& v) {
    v.text("name", name, Spec("Material name, referenced by particles, walls and pair overrides").required());
    v.choice("kind", kind, {"solid", "api", "binder", "droplet"},
             Spec("Element kind (SPEC §3): `solid` (dry, no liquid), `api` (porous, absorbs and forms bridges), `binder` (powder that dissolves), `droplet` (spray liquid; `density` is the liquid's)"));
    v.num("density", density, Spec("Solid density (at most 1e6: every real material is below 2.3e4; masses derived from it must stay finite)").unit("kg/m^3").gt(0));
    v.num("shear_modulus", shear_modulus, Spec("Shear modulus G; Young's modulus is E = 2G(1+nu)").unit("Pa").gt(0));
    v.opt_num("youngs_modulus", youngs_modulus,
              Spec("Young's modulus E instead of shear_modulus (give one of the two): G = E / (2 (1 + nu)); the resolved configuration shows G").unit("Pa").gt(0));
    v.flag("rigid", rigid, Spec("Walls only: infinitely stiff in contact (the pair's effective moduli are the particle's alone), instead of a huge modulus"));
    v.num("poisson_ratio", poisson_ratio, Spec("Poisson ratio nu").ge(0).lt(0.5));
    v.num("radius", radius, Spec("Particle radius used when no distribution is given").unit("m").gt(0));
    v.optional_section("radius_distribution", radius_distribution, Spec("Size distribution for inserted particles; overrides `radius`"));
    v.num("porosity", porosity, Spec("API: pore fraction of the particle volume (internal liquid room)").ge(0).lt(1));
    v.num("max_liquid_retention", max_liquid_retention, Spec("API: most liquid (external + internal) per dry mass; a saturated API bounces droplets").unit("kg/kg").ge(0));
    v.num("washburn_constant", washburn_constant, Spec("API: geometric constant c of the Washburn uptake w^2 = c rho^2 gamma cos(theta) t / (2 mu)").unit("m^5").ge(0));
  }
};

struct PairCoefficients {
  double restitution = 0.575;      // table 2.4
  double sliding_friction = 0.176; // table 2.4
  double rolling_friction = 0.01;  // table 2.4
  template <class V>
  void describe(V& v) {
    v.num("restitution", restitution, Spec("Coefficient of restitution e").gt(0).le(1));
    v.num("sliding_friction", sliding_friction, Spec("Coulomb sliding friction coefficient mu_s").ge(0));
    v.num("rolling_friction", rolling_friction, Spec("Rolling friction coefficient mu_r (EDEM type A, constant directional torque)").ge(0));
  }
};

struct PairOverride {
  std::vector<std::string> materials;
  std::optional<double> restitution, sliding_friction, rolling_friction;
  template <class V>
  void describe(V& v) {
    v.str_list("materials", materials, Spec("The two material names of the pair, e.g. [api, steel]").required());
    v.opt_num("restitution", restitution, Spec("Restitution of this pair; inherits `interactions.default`").gt(0).le(1));
    v.opt_num("sliding_friction", sliding_friction, Spec("Sliding friction of this pair").ge(0));
    v.opt_num("rolling_friction", rolling_friction, Spec("Rolling friction of this pair").ge(0));
  }
};

struct InteractionsConfig {
  PairCoefficients defaults;
  std::vector<PairOverride> pairs;
  template <class V>
  void describe(V& v) {
    v.section("default", defaults, Spec("Coefficients of every material pair without an override (walls included)"));
    v.list("pairs", pairs, Spec("Per-pair overrides"));
  }
};

struct ContactConfig {
  std::string normal_model = "hertz";
  double linear_stiffness = 1e4;       // N/m
  double tangential_stiffness_ratio = 2.0 / 7.0;
  template <class V>
  void describe(V& v) {
    v.choice("normal_model", normal_model, {"hertz", "linear"},
             Spec("Contact law: Hertz-Mindlin no-slip with restitution-derived damping (SPEC §2), or linear spring-dashpot"));
    v.num("linear_stiffness", linear_stiffness, Spec("Normal spring constant of the linear model").unit("N/m").gt(0));
    v.num("tangential_stiffness_ratio", tangential_stiffness_ratio, Spec("k_t / k_n of the linear model").gt(0));
  }
};

struct NeighborConfig {
  double skin = 0.0006;  // m
  long long sort_interval = 1000;  // steps
  long long bridge_sort_interval = 100;  // steps
  template <class V>
  void describe(V& v) {
    v.num("skin", skin, Spec("Verlet-list skin; the list is rebuilt when a particle has moved skin/2").unit("m").gt(0));
    v.integer("sort_interval", sort_interval, Spec("Steps between reorderings of the particles' slots along a space-filling curve, at every step number divisible by it (memory locality, and each thread's particles in one region: docs/performance.md \"Particle order\"); 0 = never. Scenes under 512 particles are never reordered").ge(0));
    v.integer("bridge_sort_interval", bridge_sort_interval, Spec("Steps (bulk steps where simulation.bulk_steps > 1) between sorts of the liquid bridges into their members' order, at every step number divisible by it: bridges formed since the last sort sit last, away from their members, and at 2 threads the bridge passes then read them from the other core (docs/performance.md \"Bridges in their members' order\"); 0 = only when the particles are reordered (sort_interval), the order before 2026-12-21's seventh session").ge(0));
  }
};

struct SimulationConfig {
  double end_time = 1.0;
  AutoNumber timestep;  // auto
  double timestep_fraction = 0.25;
  double stable_fraction = 0.4;
  std::string timestep_policy = "warn";
  Vec3 gravity{0, 0, -9.81};
  int threads = 0;
  long long seed = 1;
  long long max_steps = 2000000000LL;
  long long bulk_steps = 1;
  bool droplet_bulk_step = false;
  template <class V>
  void describe(V& v) {
    v.num("end_time", end_time, Spec("Simulated time at which the run ends (not part of the configuration hash: a finished run can be extended with --resume DIR --end-time T)").unit("s").gt(0));
    v.integer("max_steps", max_steps, Spec("Most time steps a run may take (end_time / timestep); a step giving more is refused").ge(1));
    v.auto_num("timestep", timestep, Spec("Time step; `auto` = timestep_fraction x smallest Rayleigh time of the materials present").unit("s").gt(0));
    v.integer("bulk_steps", bulk_steps, Spec("Multi-rate stepping: every particle but the droplets steps bulk_steps x timestep, the droplets sub-cycle at timestep inside it (docs/performance.md \"Multi-rate stepping\"); 1 = every particle at timestep (the reference scheme)").ge(1).le(64));
    v.flag("droplet_bulk_step", droplet_bulk_step, Spec("With bulk_steps > 1: a droplet whose walls are all out of its reach over the bulk step takes it as one sub-step (its contacts with APIs and binder, G = 1 MPa, are stable there; only the steel walls need timestep: docs/performance.md \"Droplets at the bulk step\"); false: every droplet sub-cycles"));
    v.num("timestep_fraction", timestep_fraction, Spec("Fraction of the smallest Rayleigh time used by `timestep: auto`").gt(0).le(1));
    v.num("stable_fraction", stable_fraction, Spec("A time step above this fraction of the smallest Rayleigh time counts as unstable").gt(0).le(1));
    v.choice("timestep_policy", timestep_policy, {"warn", "refuse"}, Spec("What to do when the time step exceeds the stable step"));
    v.vec3("gravity", gravity, Spec("Gravitational acceleration").unit("m/s^2"));
    v.integer("threads", threads, Spec("OpenMP threads; 0 = all cores").ge(0));
    v.integer("seed", seed, Spec("Seed of every random choice (insertion)").ge(0));
  }
};

struct RotationConfig {
  Vec3 axis_point{0, 0, 0};
  Vec3 axis_direction{0, 0, 1};
  double rpm = 0;
  double start_time = 0;
  template <class V>
  void describe(V& v) {
    v.vec3("axis_point", axis_point, Spec("A point on the rotation axis").unit("m"));
    v.vec3("axis_direction", axis_direction, Spec("Rotation axis direction (right-handed, normalised on load)"));
    v.num("rpm", rpm, Spec("Rotation speed").unit("1/min"));
    v.num("start_time", start_time, Spec("The mesh is at rest before this time").unit("s").ge(0));
  }
};

struct PlaneWallConfig {
  Vec3 point{0, 0, 0};
  Vec3 normal{0, 0, 1};
  template <class V>
  void describe(V& v) {
    v.vec3("point", point, Spec("A point on the plane").unit("m"));
    v.vec3("normal", normal, Spec("Normal pointing to the side where particles live"));
  }
};

struct CylinderWallConfig {
  Vec3 axis_point{0, 0, 0};
  Vec3 axis_direction{0, 0, 1};
  double radius = 0.062;
  bool inside = true;
  template <class V>
  void describe(V& v) {
    v.vec3("axis_point", axis_point, Spec("A point on the cylinder axis").unit("m"));
    v.vec3("axis_direction", axis_direction, Spec("Axis direction"));
    v.num("radius", radius, Spec("Cylinder radius").unit("m").gt(0));
    v.flag("inside", inside, Spec("Particles are inside the cylinder (a bowl) rather than outside (a shaft)"));
  }
};

struct MeshWallConfig {
  std::string file;
  double scale = 1.0;
  Vec3 translate{0, 0, 0};
  std::optional<RotationConfig> rotation;
  template <class V>
  void describe(V& v) {
    v.text("file", file, Spec("STL file (ASCII or binary), path relative to the configuration file").required());
    v.num("scale", scale, Spec("Factor applied to the STL coordinates (e.g. 0.001 for mm)").gt(0));
    v.vec3("translate", translate, Spec("Offset added after scaling").unit("m"));
    v.optional_section("rotation", rotation, Spec("Prescribed rotation of the mesh"));
  }
};

struct WallConfig {
  std::string name;
  std::string material = "steel";
  std::optional<PlaneWallConfig> plane;
  std::optional<CylinderWallConfig> cylinder;
  std::optional<MeshWallConfig> mesh;
  template <class V>
  void describe(V& v) {
    v.text("name", name, Spec("Wall name (used in output)"));
    v.text("material", material, Spec("Wall material; `steel` (G = 7.9e10 Pa, nu = 0.3, SPEC §2) is built in"));
    v.optional_section("plane", plane, Spec("Infinite plane (give exactly one of plane / cylinder / mesh)"));
    v.optional_section("cylinder", cylinder, Spec("Infinite cylinder"));
    v.optional_section("mesh", mesh, Spec("Triangle mesh from an STL file"));
  }
};

struct ImpellerConfig {
  int blades = 3;
  double tip_radius = 0.05256;
  double blade_height = 0.012;
  double blade_thickness = 0.004;
  double pitch = 45;  // degrees
  double clearance = 0.008;
  double hub_radius = 0.012;
  double hub_height = 0.026;
  double rpm = 443;
  double start_time = 0.2;
  int hub_segments = 24;
  template <class V>
  void describe(V& v) {
    v.integer("blades", blades, Spec("Number of blades").ge(1).le(12));
    v.num("tip_radius", tip_radius, Spec("Blade tip radius").unit("m").gt(0));
    v.num("blade_height", blade_height, Spec("Vertical extent of a blade").unit("m").gt(0));
    v.num("blade_thickness", blade_thickness, Spec("Horizontal thickness of a blade").unit("m").gt(0));
    v.num("pitch", pitch, Spec("Angle between blade face and floor (90 = vertical blade)").unit("deg").gt(0).le(90));
    v.num("clearance", clearance, Spec("Gap between floor and blade bottom").unit("m").ge(0));
    v.num("hub_radius", hub_radius, Spec("Hub radius").unit("m").gt(0));
    v.num("hub_height", hub_height, Spec("Height of the hub top above the floor").unit("m").gt(0));
    v.num("rpm", rpm, Spec("Impeller speed (443 rpm: SPEC §6, constant Froude number from 306 rpm)").unit("1/min"));
    v.num("start_time", start_time, Spec("Impeller starts turning at this time (after settling)").unit("s").ge(0));
    v.integer("hub_segments", hub_segments, Spec("Facets around the hub").ge(6).le(256));
  }
};

struct GranulatorConfig {
  double bowl_radius = 0.062;
  double bowl_height = 0.083;
  bool lid = true;
  std::string bowl_contact = "analytic";
  int bowl_segments = 72;
  std::string material = "steel";
  bool export_stl = true;
  ImpellerConfig impeller;
  template <class V>
  void describe(V& v) {
    v.num("bowl_radius", bowl_radius, Spec("Inner radius of the cylindrical bowl (SPEC §6 default, 1.0 L with the height)").unit("m").gt(0));
    v.num("bowl_height", bowl_height, Spec("Bowl height; the lid sits at this height").unit("m").gt(0));
    v.flag("lid", lid, Spec("Close the bowl with a lid at its rim (SPEC §6)"));
    v.choice("bowl_contact", bowl_contact, {"analytic", "mesh"},
             Spec("Bowl contact: exact analytic cylinder/planes (fast) or the generated triangle mesh"));
    v.integer("bowl_segments", bowl_segments, Spec("Facets around the bowl mesh (export, and contact when bowl_contact = mesh)").ge(12).le(1024));
    v.text("material", material, Spec("Material of bowl, lid and impeller"));
    v.flag("export_stl", export_stl, Spec("Write bowl.stl and impeller.stl into the output folder"));
    v.section("impeller", impeller, Spec("Three-blade pitched impeller"));
  }
};

using granulate::BoxRegion;

struct CylinderRegion {
  Vec3 center{0, 0, 0};  // axis along z through center, z from z_min to z_max
  double radius = 0.06, z_min = 0.0, z_max = 0.08;
  template <class V>
  void describe(V& v) {
    v.vec3("center", center, Spec("Point on the (vertical) axis; only x and y are used").unit("m"));
    v.num("radius", radius, Spec("Radius").unit("m").gt(0));
    v.num("z_min", z_min, Spec("Bottom").unit("m"));
    v.num("z_max", z_max, Spec("Top").unit("m"));
  }
};

struct RegionConfig {
  std::optional<BoxRegion> box;
  std::optional<CylinderRegion> cylinder;
  template <class V>
  void describe(V& v) {
    v.optional_section("box", box, Spec("Axis-aligned box (give exactly one of box / cylinder)"));
    v.optional_section("cylinder", cylinder, Spec("Vertical cylinder"));
  }
};

struct InsertConfig {
  std::string material;
  long long count = 0;
  RegionConfig region;
  Vec3 velocity{0, 0, 0};
  long long max_attempts = 200;
  template <class V>
  void describe(V& v) {
    v.text("material", material, Spec("Material of the inserted particles").required());
    v.integer("count", count, Spec("Number of particles").ge(0));
    v.section("region", region, Spec("Where the particles are placed (whole sphere inside, no overlap with particles or walls)"));
    v.vec3("velocity", velocity, Spec("Initial velocity").unit("m/s"));
    v.integer("max_attempts", max_attempts, Spec("Random tries per particle (x count in total) before giving up").ge(1));
  }
};

struct ExplicitParticle {
  std::string material;
  Vec3 position, velocity, angular_velocity;
  std::optional<double> radius;
  double liquid = 0;         // kg, api: external liquid at the start
  double concentration = 0;  // binder mass fraction of that liquid (or of a droplet)
  template <class V>
  void describe(V& v) {
    v.text("material", material, Spec("Material name").required());
    v.vec3("position", position, Spec("Centre").unit("m"));
    v.vec3("velocity", velocity, Spec("Velocity").unit("m/s"));
    v.vec3("angular_velocity", angular_velocity, Spec("Angular velocity").unit("rad/s"));
    v.opt_num("radius", radius, Spec("Radius; default the material's radius").unit("m").gt(0));
    v.num("liquid", liquid, Spec("API: external liquid mass at the start (verification scenes)").unit("kg").ge(0));
    v.num("concentration", concentration, Spec("Binder mass fraction of that liquid, or of an explicit droplet").ge(0).le(0.12));
  }
};

/// Particles read from a file (docs/particle-files.md): a bed settled elsewhere.
struct ParticleFileConfig {
  std::string file;
  std::string format = "auto";
  std::vector<std::string> types;  // LIGGGHTS atom type t -> types[t - 1]
  std::string material;            // CSV without a material column
  double liquid = 0;               // kg of external liquid on each API of the file at the start (a uniform film)
  double concentration = 0;        // binder mass fraction of that liquid
  template <class V>
  void describe(V& v) {
    v.text("file", file,
           Spec("Particle file, relative to this configuration: a CSV table, `run.h5@TIME` (the snapshot at TIME s of an earlier run; "
                "`run.h5` alone: its last snapshot), or a LIGGGHTS/LAMMPS `write_dump custom` text dump (`DUMP@STEP` for one timestep; "
                "alone: the last one)").required());
    v.choice("format", format, {"auto", "csv", "run", "liggghts"},
             Spec("File format (docs/particle-files.md); `auto`: `.csv` is csv, `.h5` is run, anything else a LIGGGHTS dump."));
    v.str_list("types", types, Spec("LIGGGHTS dumps: the material of atom type 1, 2, ... in order (required for that format)"));
    v.text("material", material, Spec("CSV files without a `material` column: the material of every particle"));
    v.num("liquid", liquid, Spec("External liquid mass on each API particle of the file at the start (a uniform film; needs a `liquid` section)").unit("kg").ge(0));
    v.num("concentration", concentration, Spec("Binder mass fraction of that liquid").ge(0).le(0.12));
  }
};

struct ParticlesConfig {
  std::vector<ExplicitParticle> explicit_;
  std::vector<ParticleFileConfig> from_file;
  std::vector<InsertConfig> insert;
  template <class V>
  void describe(V& v) {
    v.list("explicit", explicit_, Spec("Particles given one by one (verification scenes)"));
    v.list("from_file", from_file, Spec("Particles read from files (CSV, a snapshot of an earlier run.h5, a LIGGGHTS dump), placed as given"));
    v.list("insert", insert, Spec("Random non-overlapping insertion, one entry per material and region"));
  }
};

/// Liquid physics (SPEC §3-5): present = the scene is wet.
struct LiquidConfig {
  double density = 1000;             // kg/m^3, of the solution (table 2.4 droplet density)
  double contact_angle = 1.0487;     // rad (table 2.4)
  double solubility = 0.12;          // kg binder / kg solution (table 2.4)
  double dissolution_time = 1.0;     // s to reach dissolution_fraction of saturation from pure water
  double dissolution_fraction = 0.95;
  double viscous_capillary_number = 1e-3;
  bool viscous_forces = true;
  bool wall_bridges = true;
  std::string wall_capillary = "thesis";
  std::string viscous_solve = "auto";
  double network_tolerance = 1e-4;   // relative residual of the dampers' network solve (docs/wet.md)
  double high_viscosity = 0.02;      // Pa s, class threshold of the diagnostics (SPEC §7)
  template <class V>
  void describe(V& v) {
    v.num("density", density, Spec("Density of the liquid (water and binder solution alike; at most 1e6)").unit("kg/m^3").gt(0));
    v.num("contact_angle", contact_angle, Spec("Contact angle of the liquid on the particles").unit("rad").ge(0).lt(1.5707963));
    v.num("solubility", solubility, Spec("Binder solubility c_sat (binder mass / solution mass; the regressions hold up to 0.12)").gt(0).le(0.12));
    v.num("dissolution_time", dissolution_time, Spec("Contact time in which pure water reaches `dissolution_fraction` of saturation (sets the rate k)").unit("s").gt(0));
    v.num("dissolution_fraction", dissolution_fraction, Spec("Fraction of saturation reached in dissolution_time").gt(0).lt(1));
    v.num("viscous_capillary_number", viscous_capillary_number, Spec("Capillary number above which the lubrication and Goldman viscous forces act").ge(0));
    v.flag("viscous_forces", viscous_forces, Spec("Include the viscous bridge forces above the capillary-number switch"));
    v.flag("wall_bridges", wall_bridges, Spec("Wet particles form liquid bridges with the walls (off: particle pairs only, as LIGGGHTS' capillary models)"));
    v.choice("wall_capillary", wall_capillary, {"thesis", "rabinovich"}, Spec("Particle-wall capillary force: thesis eq. 11, or the Rabinovich sphere-plane form"));
    v.choice("viscous_solve", viscous_solve, {"auto", "pair", "network"}, Spec("The viscous dampers' step: each on its own pair's load, limited per particle (pair), or all bridges' dampers solved together by backward Euler (network; docs/wet.md \"The dampers' network solve\"); auto: network where simulation.bulk_steps > 1, pair at the reference step"));
    v.num("network_tolerance", network_tolerance, Spec("Relative residual at which the dampers' network solve stops (preconditioned norm, against the undamped step's viscous impulse; docs/wet.md \"The dampers' network solve\", docs/performance.md \"The network solve's tolerance\"); 1e-6 is the tolerance before 2026-12-21's sixth session").gt(0).le(0.1));
    v.num("high_viscosity", high_viscosity, Spec("Viscosity separating the high and low viscosity classes of the diagnostics").unit("Pa s").gt(0));
  }
};

struct NozzleConfig {
  std::string material;              // a droplet material
  Vec3 position{0.02, 0, 0.07};
  Vec3 direction{0, 0, -1};
  double cone_angle = 20;            // deg, full angle
  double spray_radius = 0.004;       // m, disc the droplets start from
  double speed = 2.0;                // m/s
  double mass_rate = 274.02;         // g/min
  double start_time = 2, stop_time = 44;
  double concentration = 0;          // binder mass / solution mass
  double insert_interval = 2e-4;     // s
  template <class V>
  void describe(V& v) {
    v.text("material", material, Spec("Droplet material (kind: droplet); its radius is the droplet radius").required());
    v.vec3("position", position, Spec("Nozzle centre").unit("m"));
    v.vec3("direction", direction, Spec("Spray direction (normalised on load)"));
    v.num("cone_angle", cone_angle, Spec("Full opening angle of the spray cone").unit("deg").ge(0).lt(180));
    v.num("spray_radius", spray_radius, Spec("Radius of the disc (normal to the direction) the droplets start from").unit("m").ge(0));
    v.num("speed", speed, Spec("Droplet speed at the nozzle").unit("m/s").ge(0));
    v.num("mass_rate", mass_rate, Spec("Liquid mass rate (water + dissolved binder); table 2.2: 274.02 g/min").unit("g/min").gt(0));
    v.num("start_time", start_time, Spec("Spraying starts").unit("s").ge(0));
    v.num("stop_time", stop_time, Spec("Spraying stops").unit("s").ge(0));
    v.num("concentration", concentration, Spec("Binder mass fraction of the sprayed liquid (WBA 0.05547, DBA 0)").ge(0).le(0.12));
    v.num("insert_interval", insert_interval, Spec("Droplets owed are inserted together at this interval (each insertion rebuilds the pair list); the inserted mass is within one droplet of rate x time at every insertion").unit("s").gt(0));
  }
};

struct OutputConfig {
  double interval = 0.01;
  std::optional<double> snapshot_interval;  // s; default: interval
  double checkpoint_interval = 0;
  bool snapshots = true;
  bool contacts = false;
  double progress_interval = 2.0;
  double snapshot_dt() const { return snapshot_interval ? *snapshot_interval : interval; }
  template <class V>
  void describe(V& v) {
    v.num("interval", interval, Spec("Simulated time between time-series rows (and between snapshots unless `snapshot_interval` is given)").unit("s").gt(0));
    v.opt_num("snapshot_interval", snapshot_interval, Spec("Simulated time between particle snapshots; default `interval`").unit("s").gt(0));
    v.num("checkpoint_interval", checkpoint_interval, Spec("Simulated time between checkpoints; 0 = only at the end and on SIGINT/SIGTERM").unit("s").ge(0));
    v.flag("snapshots", snapshots, Spec("Write particle snapshots (the time series is always written)"));
    v.flag("contacts", contacts, Spec("With every snapshot, write its contacts: particle pairs and particle-wall contacts with overlap, normal and contact force (docs/output.md)"));
    v.num("progress_interval", progress_interval, Spec("Wall-clock seconds between progress lines").unit("s").gt(0));
  }
};

struct SafetyConfig {
  double max_speed = 50;
  double max_overlap_ratio = 0.5;
  std::optional<BoxRegion> domain;
  template <class V>
  void describe(V& v) {
    v.num("max_speed", max_speed, Spec("A particle faster than this stops the run (runaway energy); not part of the configuration hash: a stopped run resumes with it changed").unit("m/s").gt(0).le(3e8));
    v.num("max_overlap_ratio", max_overlap_ratio, Spec("An overlap above this fraction of the smaller radius stops the run; not part of the configuration hash: a stopped run resumes from its last checkpoint with it changed").gt(0).le(2));
    v.optional_section("domain", domain, Spec("Particles leaving this box are removed and counted; default: the granulator's bowl plus 10 mm, none without a granulator"));
  }
};

struct SceneConfig {
  SimulationConfig simulation;
  std::vector<MaterialConfig> materials;
  InteractionsConfig interactions;
  ContactConfig contact;
  NeighborConfig neighbor;
  std::optional<GranulatorConfig> granulator;
  std::vector<WallConfig> walls;
  ParticlesConfig particles;
  std::optional<LiquidConfig> liquid;
  std::vector<NozzleConfig> nozzles;
  OutputConfig output;
  SafetyConfig safety;
  std::optional<coupling::CouplingConfig> coupling;
  std::string base_dir = ".";  // folder of the configuration file (relative paths), not a key
  std::string source_file;     // the configuration file itself, for messages, not a key
  std::shared_ptr<cfg::Locations> locations = std::make_shared<cfg::Locations>();  // line of every key read
  int line_of(const std::string& path) const { return locations ? locations->line(path) : 0; }
  template <class V>
  void describe(V& v) {
    v.section("simulation", simulation, Spec("Time integration"));
    v.list("materials", materials, Spec("Particle and wall materials").required());
    v.section("interactions", interactions, Spec("Pair coefficients"));
    v.section("contact", contact, Spec("Contact law"));
    v.section("neighbor", neighbor, Spec("Neighbour search"));
    v.optional_section("granulator", granulator, Spec("Built-in parametric high-shear granulator (bowl, lid, impeller)"));
    v.list("walls", walls, Spec("Additional walls"));
    v.section("particles", particles, Spec("Initial particles"));
    v.optional_section("liquid", liquid, Spec("Liquid physics: spray absorption, liquid bridges, penetration, dissolution (SPEC §3-5); present = wet scene"));
    v.list("nozzles", nozzles, Spec("Spray nozzles (need a `liquid` section)"));
    v.section("output", output, Spec("Output and checkpoints"));
    v.section("safety", safety, Spec("Instability detection and domain"));
    v.optional_section("coupling", coupling,
                       Spec("DEM statistics for a population balance per compartment and window, written to kernels.h5 (docs/coupling.md)"));
  }
};

/// Loads and validates a scene file. Throws cfg::ConfigError listing every problem with its line.
SceneConfig load_scene(const std::string& file);
/// Semantic checks (names resolve, exactly one wall kind, ...). Throws cfg::ConfigError.
void validate_scene(const SceneConfig& c, cfg::Diagnostics& diag);

/// The built-in wall material of SPEC §2.
MaterialConfig steel_material();

}  // namespace granulate::dem
