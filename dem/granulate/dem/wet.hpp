#pragma once
// The wet model (SPEC §3-5), a component of the engine with a narrow interface: its state (element kinds,
// the liquid each particle carries, the liquid bridges, the spray nozzles, the water / binder balances) and
// the three things a step asks of it: bridge forces after the contact forces, liquid transfer after the
// step (which names the particles to remove), and spray insertion. It sees the engine only through what
// those calls pass: the particle arrays, the pair list of the contact pass, the wall contact slots, the
// contacts that began in the step and two wall queries. Every physical term is a pure function of
// wet_terms.hpp, bridge.hpp and binder_solution.hpp; wet.cpp gathers their inputs and applies them.
//
// Masses, all in kg. Liquid is tracked as water and dissolved binder separately, so the concentration of
// any liquid is c = binder / (water + binder) (the convention of binder_solution.hpp).
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "granulate/dem/particles.hpp"
#include "granulate/dem/wet_terms.hpp"
#include "granulate/vec3.hpp"

namespace granulate::dem {

class PairList;
struct WallHistory;
struct ContactEvent;

/// The contact pass' touching pairs (System::compute_forces, single-rate steps): per part, the list indices
/// of the pairs in contact, in ascending (i, j) within the part, the parts' first particles ascending.
/// Exactly the pairs with list.active set at that point, so the liquid transfer can scan them instead of
/// every listed pair.
struct TouchingPairs {
  const std::vector<std::vector<int>>* parts = nullptr;
  const std::vector<int>* count = nullptr;          // valid entries of each part
  const std::vector<std::size_t>* first = nullptr;  // each part's first particle slot
  std::size_t n_parts = 0;
};

enum class Kind : std::uint8_t { Solid = 0, Api = 1, Binder = 2, Droplet = 3 };

struct WetMaterial {
  Kind kind = Kind::Solid;
  double porosity = 0, max_retention = 0, washburn = 0;  // API (table 2.4)
  double density = 0;                                     // kg/m^3 of the solid (or of the droplet liquid)
  // Binder and droplets shrink; below this radius their Rayleigh time would make the time step unstable,
  // so a droplet is then absorbed whole and a binder crumb dissolves whole (set after the time step).
  double min_radius = 0;  // m
};

struct LiquidParams {
  double density = 1000;         // kg/m^3
  double theta = 1.0487;         // contact angle, rad
  double c_sat = 0.12;           // solubility
  double k_diss = 3.2667;        // dissolution rate constant, 1/s (binder::dissolution_rate_constant)
  double ca_switch = 1e-3;       // capillary number above which viscous forces act
  bool viscous = true;
  // The dampers' exact step under the step's other forces (wet_terms.hpp bridge_force: docs/wet.md); false
  // gives the form before, backward Euler on the half-step velocity alone (kept for the test that tells
  // the two apart, not a configuration key).
  bool viscous_predicted = true;
  // liquid.viscous_solve: the dampers of the whole bridged network solved together by backward Euler
  // (WetModel::damper_network, docs/wet.md "The dampers' network solve") instead of each on its own pair's
  // load with the per-particle limit (false). setup.cpp sets it from the key (auto: where bulk_steps > 1).
  bool network_dampers = false;
  double network_tol = 1e-4;     // liquid.network_tolerance: the solve's relative residual (preconditioned norm)
  bool wall_rabinovich = false;  // particle-wall capillary: thesis eq. 11 (false) or Rabinovich
  bool wall_bridges = true;      // particle-wall bridges form (off: pairs only)
  double high_viscosity = 0.02;  // Pa s, diagnostics threshold
};

/// A liquid bridge between particles i and j, or particle i and wall -1 - j (j < 0). It holds the liquid
/// each side gave at formation and returns it to each side on rupture.
struct Bridge {
  int i = 0, j = 0;
  double wi = 0, bi = 0, wj = 0, bj = 0;  // water and binder given by i and j, kg
  double mu = 0, gamma = 0;               // viscosity and surface tension of the bridge liquid
  double rupture = 0;                     // rupture distance S_c, m
  double formed_at = 0;                   // simulated time the bridge formed, s (DEM granules: its age)
  // Last evaluation (diagnostics and the force gather):
  Vec3 fi, ti, tj;                        // force on i, torques on i and j
  double fcap = 0, ca = 0, gap = 0;
  // 0: acts; 1: separated beyond S_c at the last evaluation (ruptured by the next transfer); kDead: a
  // ruptured bridge's slot, its liquid returned, left in place until the next compaction (WetModel).
  std::uint8_t broken = 0;
  double volume(double rho) const { return (wi + bi + wj + bj) / rho; }
};

/// Bridge::broken of a dead slot: a bridge that ruptured, left in place (WetModel::rupture_broken) until the
/// bridges are next compacted or sorted. It holds no liquid and no force, has no incidence partner and
/// adds +0 to every sum: readers of WetModel::bridges skip it (live_bridges counts the others).
inline constexpr std::uint8_t kDead = 2;

/// Liquid carried by each particle, parallel to Particles (same slots, compacted with them).
struct LiquidState {
  std::vector<double> ew, eb;    // external liquid: water, dissolved binder (droplet: its whole liquid)
  std::vector<double> iw, ib;    // internal (pore) liquid of an API
  std::vector<double> solid;     // API: dry mass; binder: powder left; droplet: 0
  std::vector<double> bridged;   // liquid this particle has given to its current bridges (water + binder)
  std::vector<int> bridges;      // number of bridges
  /// Calls fn(FieldInfo, array) for every per-particle array, in checkpoint order (particles.hpp). The
  /// snapshot writes derived quantities of these (docs/output.md), so none is written as it is.
  template <class Fn>
  void fields(Fn&& fn) {
    fn(FieldInfo{nullptr, "kg"}, ew);
    fn(FieldInfo{nullptr, "kg"}, eb);
    fn(FieldInfo{nullptr, "kg"}, iw);
    fn(FieldInfo{nullptr, "kg"}, ib);
    fn(FieldInfo{nullptr, "kg"}, solid);
    fn(FieldInfo{nullptr, "kg"}, bridged);
    fn(FieldInfo{nullptr, "-"}, bridges);
  }
  template <class Fn>
  void fields(Fn&& fn) const {
    const_cast<LiquidState*>(this)->fields([&](const FieldInfo& info, auto& a) { fn(info, std::as_const(a)); });
  }
  std::size_t size() const { return ew.size(); }
  bool consistent() const {
    bool ok = true;
    fields([&](const FieldInfo&, const auto& a) { ok = ok && a.size() == size(); });
    return ok;
  }
  void add(double solid_mass, double water, double binder) {
    const std::size_t k = size();
    fields([&](const FieldInfo&, auto& a) { a.resize(k + 1); });
    ew[k] = water; eb[k] = binder; solid[k] = solid_mass;
  }
  /// A bridge's liquid back to the side(s) that gave it (rupture, or a member leaving).
  void take_back(const Bridge& b) {
    ew[b.i] += b.wi; eb[b.i] += b.bi; bridged[b.i] -= b.wi + b.bi;
    if (b.j >= 0) { ew[b.j] += b.wj; eb[b.j] += b.bj; bridged[b.j] -= b.wj + b.bj; }
  }
  /// Slot k takes the liquid of slot order[k] (as Particles::permute).
  void permute(const std::vector<std::size_t>& order) {
    fields([&](const FieldInfo&, auto& a) { permute_blocks(a, order, 1); });
  }
  /// Keeps the particles with keep[i] != 0, in order (as Particles::compact).
  void compact(const std::vector<char>& keep) {
    fields([&](const FieldInfo&, auto& a) { compact_array(a, keep); });
  }
};

/// One nozzle: exact mass rate, droplets placed without overlap (what cannot be placed now is owed).
struct Nozzle {
  int material = 0;
  Vec3 position, direction;
  double half_angle = 0, spray_radius = 0, speed = 0;
  double rate = 0;                 // kg/s
  double start = 0, stop = 0, concentration = 0;
  double droplet_mass = 0, droplet_radius = 0;
  double inserted_mass = 0;        // kg so far
  double insert_interval = 2e-4, next_insert = 0;  // s: droplets are placed in batches
  long long inserted = 0, deferred = 0;
  std::mt19937_64 rng;
};

/// Totals of the water and binder balances (SPEC §5), kg.
struct WetBalance {
  double water_sprayed = 0, binder_sprayed = 0, binder_initial = 0;
  double water_coupled = 0, binder_coupled = 0;  // net set into the bed by a coupled PBM (docs/coupling.md)
  double water_external = 0, water_internal = 0, water_bridges = 0, water_droplets = 0, water_lost = 0;
  double binder_powder = 0, binder_external = 0, binder_internal = 0, binder_bridges = 0, binder_droplets = 0, binder_lost = 0;
  double water_error = 0, binder_error = 0;  // relative closure errors
};

/// The data behind the thesis' figures 3.1-3.14 (SPEC §7), at one output. Viscosity classes: an API is
/// "high" when the viscosity of its external liquid is >= the threshold, "low" when it is wet below it,
/// and "dry" without external liquid (docs/output.md defines every field).
struct WetDiagnostics {
  static constexpr int kBins = 10;  // profile bins (height, radius) and velocity field bins per axis
  double frac_high = 0, frac_low = 0, frac_dry = 0;
  double mu_high = 0, mu_low = 0, mu_all = 0;              // mean viscosity of the class's APIs, Pa s
  double liquid_external = 0, liquid_internal = 0, liquid_droplets = 0, liquid_bridges = 0;  // / sprayed
  double undissolved_binder = 0;                           // powder left / powder at the start
  double speed_high = 0, speed_low = 0, speed_dry = 0;     // mean speed of each class, m/s
  double capillary_number = 0, capillary_number_max = 0;   // mean and max over bridges
  double bridge_force_per_api = 0;                         // sum of |bridge force| over API bridges / APIs, N
  double bridges_per_api = 0;
  double collisions_high = 0, collisions_low = 0, collisions_dry = 0;  // new API-API contacts per second
  std::vector<double> mu_height, mu_radius;                // mean viscosity of wet APIs per bin
  std::vector<double> velocity_field;                      // (radius bin, height bin, [v_r, v_theta, v_z])
  double bin_height = 0, bin_radius = 0;                   // extent of the bins, m
};

/// New API-API contacts (System::contact_events) since `since`, counted once per member in that member's
/// viscosity class at the end of the step (0 high, 1 low, 2 dry): the collision frequencies of the wet
/// time series. Kept by the run (and its checkpoint), not by the engine.
struct CollisionTally {
  long long api[3] = {0, 0, 0};
  double since = 0;  // s, start of the counting interval
};

/// Per-term wall-clock seconds of the wet model (the benchmark's breakdown).
struct WetTimers {
  double bridges = 0, transfer = 0, spray = 0;
};

/// Where a particle's bridge to a wall stands on it: the deepest feature of that wall within reach.
struct WallFooting {
  double gap = 0;       // surface gap, m (< 0: overlap)
  Vec3 normal;          // unit, from the wall towards the particle
  Vec3 point, velocity; // the wall point and its velocity, m/s
};
/// The engine's wall queries the wet model uses (System provides them): the footing of particle i's bridge
/// on wall `wall` within `reach` of its surface (false: none within reach), and whether a sphere (x, r)
/// touches any wall (spray placement). Called per wall bridge and per droplet placed, never per contact.
using WallFootingQuery = std::function<bool(std::size_t i, int wall, double reach, WallFooting& out)>;
using WallTouchQuery = std::function<bool(const Vec3& x, double r)>;

struct WetModel {
  bool enabled = false;
  LiquidParams liq;
  std::vector<WetMaterial> mat;  // per material index
  LiquidState L;
  std::vector<Bridge> bridges;
  std::vector<int> inc_offset, incidence;  // bridges of each particle, ascending bridge index
  std::vector<int> inc_partner;            // beside incidence: the bridge's other member (a wall: -1 - wall; a dead slot: kDeadPartner)
  static constexpr int kDeadPartner = std::numeric_limits<int>::min();
  bool incidence_stale = true;
  // Ruptured bridges left in place as dead slots until a compaction (rupture_broken); false compacts at
  // every rupture, the form before (kept for the test that compares the two, not a configuration key).
  bool dead_slots = true;
  std::vector<Nozzle> nozzles;
  // Liquid and binder that left with particles removed from the domain, and binder fully dissolved
  // particles: accounted so the balances close.
  double water_lost = 0, binder_lost = 0, binder_initial = 0, water_initial = 0, powder_initial = 0;
  // Net water and binder a coupled population balance set into the bed (PBM -> DEM updates, kg; may be < 0).
  double water_coupled = 0, binder_coupled = 0;
  long long absorbed = 0, bounced = 0, dissolved_particles = 0, bridges_formed = 0, bridges_ruptured = 0, implicit_limited = 0,
            damper_scaled = 0;  // particle-steps whose bridges' dampers were scaled (wet::damper_limit)
  long long bridge_sorts = 0;  // sorts that moved a bridge (sort_bridges; not checkpointed: a log figure)
  // The network solve's work in this process (liq.network_dampers; not checkpointed: a log figure):
  // solves, conjugate-gradient iterations in all, the most in one solve, solves stopped unconverged.
  long long network_solves = 0, network_iterations = 0, network_max_iterations = 0, network_unconverged = 0;
  WetTimers timers;
  Kind kind(int material) const { return mat[std::size_t(material)].kind; }
  /// Viscosity class of particle i (SPEC §7): 0 high (external liquid at or above liq.high_viscosity),
  /// 1 low (wet, below it), 2 dry (no external liquid).
  int viscosity_class(std::size_t i) const;

  // ---- the step's calls (System::step) -------------------------------------------------------------
  /// Adds the force and torque of every bridge to p.f, p.t (summed per particle in ascending bridge order:
  /// independent of the thread count) and marks bridges stretched beyond their rupture distance.
  void bridge_forces(Particles& p, double dt, const WallFootingQuery& footing);
  /// Liquid transfer after the step, serially in pair-list order: ruptured bridges return their liquid,
  /// contacts absorb droplets, dissolve binder and form bridges, wet API touching walls form wall bridges,
  /// pores take up liquid, masses and radii follow. `list` and `walls` are the contact pass's; `began` the
  /// contacts that began in this step (bounces are counted from them). A particle that disappears (droplet
  /// absorbed whole, binder dissolved) takes its contact forces out of its partners' forces. Returns the
  /// particles to keep (keep[i] = 0: remove them with remove_particles) or an empty vector when all stay.
  /// `touching`, where given, names the contacts of `list` (the pairs with list.active set) so that they
  /// need not be searched among all listed pairs.
  const std::vector<char>& transfer(Particles& p, const PairList& list, const WallHistory& walls,
                                    const std::vector<ContactEvent>& began, double time, double dt,
                                    const TouchingPairs* touching = nullptr);
  /// Before particles with keep[i] == 0 are compacted away: their bridges rupture (the partner gets its
  /// liquid back, what they gave goes with them) and the liquid they carry is counted as lost.
  void release_removed(Particles& p, const std::vector<char>& keep);
  /// Ruptures every bridge with a member marked keep[i] == 0, each side taking back what it gave (the
  /// coupling, before it merges particles whose liquid goes to another).
  void rupture_bridges_of(Particles& p, const std::vector<char>& keep);
  /// After Particles::compact(keep) returned `map` (old slot to new, -1 removed): the liquid state and the
  /// bridges follow.
  void compact(const std::vector<char>& keep, const std::vector<int>& map);
  /// The particles' slots were permuted (slot k holds the particle of slot order[k]; map = its inverse):
  /// the liquid follows, and each pair bridge is renumbered with i < j again (its sides swapped with it).
  void permute(const std::vector<std::size_t>& order, const std::vector<int>& map);
  /// Puts the bridges in the order of their members (by i, then j; a wall bridge, j < 0, first), the order
  /// permute gives; those formed since then sit last. Sorts the tail and merges: the bridges passes then
  /// stream through the bridges of each thread's block of particles (docs/performance.md "Bridges in their
  /// members' order"). The key (i, j) is unique, so the order is a function of the bridges alone.
  void sort_bridges();
  /// The bridges that act or may act: every slot but the dead (kDead).
  std::size_t live_bridges() const;
  /// Removes the dead slots (order kept; the incidence is rebuilt).
  void drop_dead();
  /// Inserts the droplets the nozzles owe at `time` into p (ids from next_id, at rest forces = weight);
  /// returns true when any was inserted (the caller grows its per-particle structures and rebuilds pairs).
  bool spray(Particles& p, std::int64_t& next_id, const Vec3& gravity, double time, const WallTouchQuery& touches_wall);
  /// Recomputes mass, inertia and (droplet, binder) radius of particle i from its liquid state.
  void update_mass(Particles& p, std::size_t i) const;
  /// Water and binder balances (SPEC §5) of the state p.
  WetBalance balance(const Particles& p) const;
  /// Washburn penetration of particle i's surface liquid into its pores over dt (SPEC §3; exact for any dt,
  /// limited by the surface liquid and the pores' room): the step's term, and a coupled run's advance of
  /// the bed's liquid over process time. Returns the mass moved (kg). Touches particle i only.
  double penetrate(const Particles& p, std::size_t i, double dt);
  /// Switches every nozzle on (from `time`, at its rate, with no mass owed from before) or off (at `time`):
  /// a coupled run's process schedule (spray while the process sprays). Rate-exact either way.
  void set_spraying(bool on, double time);
  /// Brings the liquid of particle i to `mass` kg (external + internal, bridges untouched) by
  /// wet::set_liquid, a dry particle taking it at concentration c_new; the change is booked in
  /// water_coupled / binder_coupled so the balances stay exact.
  void set_liquid(Particles& p, std::size_t i, double mass, double c_new);
  /// The absorption of droplet c by API a now (wet::absorb up to a's retention limit; mass 0: a is
  /// saturated and c bounces). The transfer's rule, and the multi-rate sub-cycle's test of first contact.
  wet::Absorption absorption(const Particles& p, std::size_t a, std::size_t c) const {
    const double held = L.ew[a] + L.eb[a] + L.iw[a] + L.ib[a] + L.bridged[a];
    return wet::absorb(wet::retention_room(mat[std::size_t(p.mat[a])].max_retention, L.solid[a], held), L.ew[c], L.eb[c],
                       mat[std::size_t(p.mat[c])].min_radius, liq.density);
  }
  /// Rebuilds the bridge incidence of n particles (and L.bridges).
  void build_incidence(std::size_t n);
  /// The incidence after the bridges were compacted, bridge q now at to[q] (-1: gone; order kept): the
  /// same as build_incidence would give, from the incidence alone (no pass over the bridges). Both
  /// updates run over blocks of rows in parallel (above kMinParallel particles).
  void incidence_drop(const std::vector<int>& to);
  /// The incidence after bridges were appended beyond those it holds (their entries go last in each
  /// member's row: ascending bridge order kept), as build_incidence would give.
  void incidence_append();

 private:
  std::vector<char> changed_, dead_, keep_;  // scratch of transfer (no allocation per step)
  std::vector<int> inc_fill_;               // scratch of build_incidence
  std::size_t inc_bridges_ = 0;             // bridges the incidence holds (bridges beyond: appended since)
  std::vector<int> to_;                     // scratch of the rupture compaction: old -> new bridge index
  // Bridges that bridge_forces marked broken since the last rupture_broken (-1: not counted, e.g. after a
  // checkpoint load: then rupture_broken scans). Late in the spray a step ruptures ~0.2 of ~9000 bridges:
  // with the count, most steps skip the scan (docs/performance.md "The liquid transfer late in the spray").
  long long released_ = -1;
  std::vector<Bridge> bridges2_;            // scratch of the rupture compaction (the survivors) and of sort_bridges (the merge); swapped in
  std::vector<std::vector<int>> broken_parts_;  // scratch of the rupture compaction: ruptured, per block
  std::vector<std::size_t> kept_start_;         // scratch of the rupture compaction: the blocks' starts
  /// Ruptured bridges return their liquid to each side; the survivors keep their order.
  bool rupture_broken(std::vector<char>& changed, bool incremental);
  std::vector<int> inc_offset2_, incidence2_, inc_partner2_;  // scratch of the incidence updates (swapped in)
  std::vector<int> inc_block_;                                // scratch of incidence_drop: the blocks' starts
  struct IncEntry {
    int member, code, partner;
  };
  std::vector<IncEntry> inc_new_;  // scratch of incidence_append
  // Scratch of transfer: the contacts (i, pair index) that can act this step, per thread and joined.
  std::vector<std::pair<int, int>> todo_;
  std::vector<std::vector<std::pair<int, int>>> todo_parts_;
  // Scratch of bridge_forces: each bridge's evaluation (with its pair loads and their factors).
  struct BridgeEval {
    Vec3 nrm, vrel;
    double S = 0, Rs = 0, ms = 0, fcap = 0;
    double arm_i = 0, arm_j = 0;  // the lever arms' lengths r + S/2 of the first and second member (m)
    double ln = 0, lt = 0;        // the pair's loads c dt / m* (tangentially on 2/7 m*)
    wet::DamperFactors fn{}, ft{};  // their factors phi, psi
    wet::BridgeDampers d;
    std::uint8_t live = 0;  // within reach and rupture distance: it acts
  };
  std::vector<BridgeEval> eval_;
  // Dense copies, per bridge, of what bridge_forces gathers per particle: the acting dampers (0 for a
  // bridge that does not act) with the capillary force on the first member (0 likewise), and the force and
  // torques (fi, ti, tj of Bridge); per particle, what pass 3 reads of a member, in one cache line: its
  // dampers' scales (wet::damper_limit of sum_b c_b phi(L_b) dt / m, tangentially over 2/7 of the mass) and
  // the step's kick from its other forces (velocity and spin change).
  struct DamperLoad {
    double cn, ct;  // c phi(L) of the acting dampers, normal and tangential (kg/s)
    Vec3 cap;
  };
  struct BridgeResult {
    Vec3 fi, ti, tj;
  };
  struct alignas(64) MemberLoad {
    double sn, st;  // the scales of its bridges' dampers (wet::damper_limit), normal and tangential
    Vec3 v, w;
  };
  std::vector<DamperLoad> dload_;
  std::vector<MemberLoad> mload_;
  std::vector<BridgeResult> bres_;
  // Scratch of the network solve (damper_network, dem/damper_network.cpp). Its unknowns live on the
  // "nodes", the particles with an acting damper (net_node_: their particle slots, net_slot_: a particle's
  // node or -1); per node the search direction d (read by every iteration for the partners: its own
  // array, as is the preconditioned residual z), and the rest of the conjugate-gradient state; per acting
  // bridge a 64-byte record, evaluated once an iteration by its first member (the lower node), whose
  // result its second member takes negated (exactly what it would compute from its side) where the two are
  // in one thread's block of nodes, and evaluates itself where not.
  struct Vel6 {
    Vec3 v, w;  // velocity (m/s) and spin (1/s)
  };
  // A node's state in the update pass (192 B, three cache lines); what the node pass writes (A d) and
  // reads (mass, inertia) lies in arrays of its own, so that pass does not pull in these lines.
  struct alignas(64) NetNode {
    Vel6 u, r;                           // solution, residual
    std::array<double, 6> pv{}, pw{};    // inverse diagonal blocks, translation and rotation (xx yy zz xy xz yz)
  };
  struct NetInertia {
    double m = 0, I = 0;                 // mass, moment of inertia
  };
  struct NetBridge {        // one acting bridge
    int si, sj;             // its members' nodes (sj = -1: a wall bridge)
    Vec3 n;                 // unit normal, towards the first member
    double ai, aj;          // lever arms r + S/2 of the first and second member (m)
    double cn, ct;          // dampers (kg/s)
  };
  struct NetResult {        // its dampers' force on the first member and torques on both (the second: -f)
    Vec3 f, ti, tj;
  };
  struct NetShare {         // what the second member takes of it (48 B, not 72: a third less written a pass)
    Vec3 f, tj;
  };
  std::vector<int> net_node_, net_slot_, net_bq_, net_off_, net_t_;
  std::vector<std::uint8_t> net_act_;     // per bridge, from bridge_forces' first pass: live with an active damper
  std::vector<std::size_t> net_blk_;      // damper_network's per-block counts (bridges, nodes, row entries)
  std::vector<NetNode> net_;
  std::vector<Vel6> net_d_, net_d2_;      // the search directions, two buffers (damper_network)
  std::vector<Vel6> net_z_;               // the preconditioned residuals (read for the partners: their own array)
  std::vector<Vel6> net_q_;               // A d of the iteration (the node pass), per node
  std::vector<NetInertia> net_mI_;        // per node
  std::vector<double> net_dot_, net_dot2_;  // the nodes' dot-product terms, two arrays
  std::vector<NetBridge> net_b_;          // the acting bridges, ascending bridge order (net_bq_: their indices)
  std::vector<NetShare> net_res_;         // per acting bridge: its first member's result, for the second (same block)
  std::vector<int> net_inc_;              // the nodes' rows (net_off_: row starts): 2 t + (second member)
  std::vector<Vec3> net_wall_;            // per acting bridge (written for the wall bridges): the wall's velocity at its footing
  /// The dampers of every acting bridge solved together (after pass 2 of bridge_forces, which gives the
  /// kick): leaves each bridge's viscous force and torques in bres_ (zero for a bridge that does not act).
  void damper_network(Particles& p, double dt);
  std::vector<Bridge> formed_;
  bool has_bridge(int a, int c) const;
};

}  // namespace granulate::dem
