#pragma once
// The DEM engine: particle state, walls, pair list and the time step. Contact detection (PairList,
// wall queries), force evaluation (compute_forces) and integration (kick/drift) are separate passes over
// flat arrays, so that a domain decomposition or a GPU backend can replace one pass without touching the
// physics in contact_law.hpp.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "granulate/dem/contact_law.hpp"
#include "granulate/dem/pair_table.hpp"
#include "granulate/dem/neighbor.hpp"
#include "granulate/dem/particles.hpp"
#include "granulate/dem/walls.hpp"
#include "granulate/dem/wet.hpp"

namespace granulate::dem {

struct Material {
  std::string name;
  double density = 0, G = 0, nu = 0;
  bool is_wall = false;
};

enum class NormalModel { Hertz, Linear };

/// Thrown when the simulation becomes unstable; the message says what, where and when.
class InstabilityError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Wall-clock seconds spent in each phase (for the benchmark's time split).
struct Timers {
  double pairs = 0, walls_gather = 0, neighbor = 0, integrate = 0, output = 0;
  double droplets = 0;  // the multi-rate sub-cycle (System::substeps > 1): droplet kicks, drifts and forces
};

/// Per-particle tangential history of wall contacts: up to kSlots per particle.
struct WallHistory {
  static constexpr int kSlots = 8;
  std::vector<int> wall;             // -1 = free slot
  std::vector<std::int64_t> feature;
  std::vector<Vec3> xi;
  std::vector<Vec3> force;     // contact force on the particle at the last evaluation (diagnostics)
  std::vector<double> torque;  // torque of that force on a mesh about the mesh's axis, N m (diagnostics)
  /// n particles, every slot free.
  void resize(std::size_t n) {
    torque.clear(); wall.clear(); feature.clear(); xi.clear(); force.clear();
    resize_keep(n);
  }
  /// Grows to n particles keeping the slots of the existing ones (particles appended by insertion).
  void resize_keep(std::size_t n) {
    torque.resize(n * kSlots, 0.0);
    wall.resize(n * kSlots, -1);
    feature.resize(n * kSlots, 0);
    xi.resize(n * kSlots, Vec3{});
    force.resize(n * kSlots, Vec3{});
  }
  /// Particle slot k takes the contact slots of particle order[k] (Particles::permute).
  void permute(const std::vector<std::size_t>& order) {
    permute_blocks(wall, order, kSlots);
    permute_blocks(feature, order, kSlots);
    permute_blocks(xi, order, kSlots);
    permute_blocks(force, order, kSlots);
    permute_blocks(torque, order, kSlots);
  }
  /// Moves particle i's slots to map[i] (map from Particles::compact; -1 = removed) and shrinks to n.
  void compact(const std::vector<int>& map, std::size_t n) {
    for (std::size_t i = 0; i < map.size(); ++i) {
      if (map[i] < 0 || std::size_t(map[i]) == i) continue;
      for (int s = 0; s < kSlots; ++s) {
        const std::size_t from = i * kSlots + s, to = std::size_t(map[i]) * kSlots + s;
        wall[to] = wall[from];
        feature[to] = feature[from];
        xi[to] = xi[from];
        force[to] = force[from];
        torque[to] = torque[from];
      }
    }
    wall.resize(n * kSlots);
    feature.resize(n * kSlots);
    xi.resize(n * kSlots);
    force.resize(n * kSlots);
    torque.resize(n * kSlots);
  }
};

struct Diagnostics {
  double time = 0;
  long long step = 0;
  double kinetic_energy = 0, rotational_energy = 0, mean_speed = 0, max_speed = 0;
  long long particles = 0, pp_contacts = 0, pw_contacts = 0, removed = 0;
  double max_overlap_ratio = 0;
  double impeller_torque = 0;  // N m, on the rotating meshes about their axes (resisting the rotation: < 0)
  double impeller_power = 0;   // W, drive power needed against the particles
};

/// A particle-particle contact that began in the last step (its pair was not in contact at the force
/// evaluation before). Slots are valid after the step: if the wet model removed particles in that step,
/// they are renumbered, and -1 for a removed particle.
struct ContactEvent {
  int i = 0, j = 0;                 // slots, i < j at the time of the contact
  std::int64_t id_i = 0, id_j = 0;  // permanent ids
  double approach_speed = 0;        // m/s: -(v_rel . n) at the first evaluation in contact, n from j to i (> 0 approaching)
};

/// The contacts of one force evaluation, for output (`output.contacts`): solid contact forces only (the
/// liquid bridge forces of wet scenes are not in them). Particle pairs: ids (i, j), overlap, unit normal
/// from j towards i, and the force on i (j receives its opposite). Particle-wall contacts: particle id,
/// global wall index (planes, cylinders, meshes), overlap, unit normal from the wall towards the particle,
/// contact point on the wall, and the force on the particle.
struct ContactRecord {
  double time = 0;
  long long step = -1;  // -1: nothing captured
  std::vector<std::int64_t> pp_id;  // 2 per contact
  std::vector<double> pp_overlap;
  std::vector<Vec3> pp_normal, pp_force;
  std::vector<std::int64_t> pw_id;
  std::vector<int> pw_wall;
  std::vector<double> pw_overlap;
  std::vector<Vec3> pw_normal, pw_point, pw_force;
  std::size_t pairs() const { return pp_overlap.size(); }
  std::size_t walls() const { return pw_overlap.size(); }
};

/// A change made to some particles from outside the engine (a population balance's state, a test),
/// applied between steps by System::apply. Optional arrays are empty (unchanged) or one value per index.
struct ParticleUpdate {
  std::vector<std::size_t> index;  // slots
  std::vector<double> radius;      // m, > 0, one per index
  std::vector<double> solid_mass;  // kg, > 0; empty: the material's density x the new volume
  // Wet scenes, API particles only: liquid on the surface and in the pores (kg, >= 0); empty: unchanged.
  std::vector<double> external_water, external_binder, internal_water, internal_binder;
};

class System {
 public:
  // ---- set-up -----------------------------------------------------------------------------------------
  std::vector<Material> materials;
  PairTable pairs;  // contact coefficients of every material pair
  NormalModel model = NormalModel::Hertz;
  std::vector<PlaneWall> planes;
  std::vector<CylinderWall> cylinders;
  std::vector<MeshWall> meshes;
  Particles p;
  Vec3 gravity{0, 0, -9.81};
  double dt = 1e-6;  // the step of every particle; with substeps > 1 the bulk step
  /// Multi-rate stepping (docs/performance.md "Multi-rate stepping"): with substeps = N > 1 every particle
  /// but the droplets steps dt, and the droplets sub-cycle N steps of dt / N inside it, against the bulk
  /// moving on its drift, the walls at each sub-step's time. The reaction of a droplet's contacts reaches
  /// its partners as an impulse after each sub-step (momentum exact), and a droplet that
  /// touches an API that can take it stops there, to be absorbed at the step's end as at the reference
  /// step. 1: every particle at dt (the reference scheme).
  int substeps = 1;
  /// simulation.droplet_bulk_step: a droplet whose walls are all out of reach over the bulk step
  /// (droplet_walls_out_of_reach) takes one sub-step of dt instead of N of dt / N.
  bool droplet_bulk_step = false;
  double skin = 5e-4;
  /// Steps between reorderings of the slots along a space-filling curve (reorder_particles); 0 = never.
  long long sort_interval = 0;
  /// Steps between sorts of the liquid bridges into their members' order (WetModel::sort_bridges); 0 =
  /// only with the particles' reordering.
  long long bridge_sort_interval = 0;
  double max_speed = 50, max_overlap_ratio = 0.5;
  bool has_domain = false;
  double bowl_height = 0, bowl_radius = 0;  // the granulator's, when built in (diagnostic bins)
  Vec3 domain_lo, domain_hi;

  // ---- state ------------------------------------------------------------------------------------------
  double time = 0;
  long long step_count = 0;
  long long removed = 0;
  std::int64_t next_id = 0;
  PairList list;
  WallHistory wall_hist;
  Timers timers;
  WetModel wet;  // liquid, bridges, spray (enabled by a `liquid` section)
  /// When set (by the window runner for an observer that asks, or by a wet scene, which counts bounces),
  /// every step fills `contact_events` with the contacts that began in it, ordered by (i, j) whatever the
  /// thread count; costs nothing when not set.
  bool record_contact_events = false;
  std::vector<ContactEvent> contact_events;
  /// Set before a step (or initialize()) to keep that force evaluation's contacts in `contacts`; costs one
  /// pass over the pair list then, nothing otherwise. Cleared by the capture.
  bool capture_contacts = false;
  ContactRecord contacts;

  PairParams pair(int a, int b) const { return pairs.get(a, b); }
  int wall_count() const { return int(planes.size() + cylinders.size() + meshes.size()); }
  /// Features of wall `wall` (global order: planes, cylinders, meshes) within r of x.
  void wall_contacts(int wall, const Vec3& x, double r, WallContactList& wl) const;
  /// True when a sphere (x, r) touches any wall surface (insertion, spray). Only contact with surfaces is
  /// detected: a region must not reach inside a closed mesh.
  bool touches_wall(const Vec3& x, double r) const;
  int material_index(const std::string& name) const;

  /// Call once after particles and walls are set: builds the list and evaluates the initial forces.
  void initialize();
  /// Throws InstabilityError when a particle's radius, mass or inertia is not finite and positive.
  void check_finite_properties() const;
  /// Advances one time step (velocity Verlet: kick, drift, forces, kick).
  void step();
  /// Advances until time >= t_end (at most the steps needed).
  void advance_to(double t_end);
  Diagnostics diagnostics() const;
  /// Reorderings of the slots so far (neighbor.sort_interval; reorder_particles).
  long long reorders() const { return reorders_; }
  /// Mesh queries (particle and mesh, per step) left out so far because the particle could not reach the
  /// mesh (WallSkip).
  long long wall_queries_skipped() const { return wall_queries_skipped_; }
  /// Droplet bulk steps in this process taken as one sub-step (droplet_bulk_step) and sub-cycled.
  long long droplet_steps_coarse = 0, droplet_steps_fine = 0;
  /// List builds in this process called inside the droplets' sub-cycle (a droplet strayed past the skin).
  long long droplet_stray_builds = 0;
  /// Bulk steps in this process whose droplets' sub-cycle ran in groups (verify.droplet_groups), and those
  /// it handed back to the serial sub-cycle (a stray or a wall list's overflow).
  long long droplet_group_steps = 0, droplet_group_fallbacks = 0;
  long long droplet_groups_undone = 0;  // groups that had taken their whole sub-cycle in a step handed back (rolled back)
  /// Switches for verification only: each takes a shortcut that must not change a bit (tests compare runs
  /// with it on and off). wall_skip: leave out the mesh queries of particles that cannot reach the mesh;
  /// direct_sums: add the pair results into the particles' sums in the pair pass (single rate), instead
  /// of gathering them per particle afterwards.
  struct Verify {
    bool wall_skip = true;
    bool direct_sums = true;
    /// The droplets' sub-cycle in independent groups where the team has more than one thread (the same
    /// bits as serially); droplet_groups_always: also on one thread and in small scenes (tests).
    bool droplet_groups = true;
    bool droplet_groups_always = false;
  } verify;
  /// Total contact force exerted by the particles on each wall (global wall order: planes, cylinders, meshes).
  std::vector<Vec3> wall_forces() const;
  /// Particles whose wall contacts exceeded the history slots (their extra contacts restart their spring).
  long long wall_slot_overflows() const { return slot_overflows_; }
  /// Smallest Rayleigh time over the particle materials present (SPEC §2).
  double min_rayleigh_time() const;
  /// True after initialize() (or after a checkpoint restore).
  bool initialized() const { return initialized_; }
  void mark_initialized() { initialized_ = true; }
  /// Rebuilds internal structures after external changes to particle arrays (restore, insertion).
  void resize_wall_history() { wall_hist.resize(p.size()); }
  /// Water and binder balances of the wet model (SPEC §5), computed now.
  WetBalance wet_balance() const;
  /// SPEC §7 diagnostics now, with b = wet_balance() of this state and the collisions counted since
  /// c.since. bin_height and bin_radius: extent of the profile bins (the bowl), 0 = from the particles.
  WetDiagnostics wet_diagnostics(double bin_height, double bin_radius, const WetBalance& b, const CollisionTally& c) const;
  /// Adds this step's API-API contact events to t (call after each step; needs record_contact_events or a
  /// wet scene).
  void tally_api_collisions(CollisionTally& t) const;
  /// Applies u: radii, masses, inertias and liquid of the listed particles. The pair list is rebuilt
  /// before a grown particle can miss a contact (PairList::max_growth), the cell grid then follows the
  /// largest radius, and mesh walls re-grid when a particle outgrows their reach. Binder and droplet
  /// particles (whose radius follows their mass) cannot be updated. Throws std::invalid_argument naming
  /// the entry for a bad update, before changing anything.
  void apply(const ParticleUpdate& u);
  double wall_reach_margin = 0;  // m: how far beyond a particle's radius wall contacts and bridges reach (setup)
  /// Removes the particles with keep[i] == 0 (a wet model's bridges and liquid first, wet.hpp): particles,
  /// liquid, pair list, wall history and this step's contact events are compacted with one map; the pair
  /// list is rebuilt at the next step.
  void remove_particles(const std::vector<char>& keep);
  /// Adds a particle of `material` (an index) at rest-free state x, v (a split granule of the coupling):
  /// its mass from the material's density, a wet API dry; the pair list is rebuilt at the next step.
  /// Returns its slot. The caller makes sure it overlaps nothing.
  std::size_t add_particle(int material, double radius, const Vec3& x, const Vec3& v);

  /// Re-grids the mesh walls a particle has outgrown (after apply, add_particle, a restored checkpoint).
  void fit_meshes_to_radii();

 private:
  template <class Law>
  void compute_forces();
  void compute_forces_dispatch();
  void set_wall_time(double t);
  /// Removes the particles outside the domain (checked: the caller found one, skip the parallel search).
  void remove_outside(bool checked = false);
  bool outside_domain(const Vec3& x) const {
    return x.x < domain_lo.x || x.y < domain_lo.y || x.z < domain_lo.z || x.x > domain_hi.x || x.y > domain_hi.y || x.z > domain_hi.z;
  }
  void check_state();
  void capture_contacts_now();
  // The wet model's calls in a step (WetModel, wet.hpp): bridge forces after the contact passes; liquid
  // transfer after the step, the removal of what it absorbed or dissolved, and spray insertion.
  void wet_forces();
  void wet_transfer();
  /// WallFootingQuery for the wet model: the deepest feature of wall `wall` within `reach` of particle i.
  bool wall_footing(std::size_t i, int wall, double reach, WallFooting& out) const;
  bool force_rebuild_ = false;
  // ---- multi-rate (substeps > 1) ----
  void step_multirate();
  void prepare_fast();
  /// The second half kick (skip[i] != 0: not particle i), safety checks, contact capture, liquid transfer.
  void finish_step(const std::uint8_t* skip);
  /// With substeps > 1 in a wet scene, the droplet flags of the current list (no_pair_); else nullptr.
  const std::uint8_t* fast_flags() const;
  /// Throws InstabilityError naming particle i's runaway or non-finite state.
  [[noreturn]] void report_bad(std::size_t i) const;
  template <class Law>
  void droplet_pass(double h, bool commit);
  void droplet_pass_dispatch(double h, bool commit);
  /// Walls of particle k over a step h: adds their forces to F, T, updates its wall slots (shared by the
  /// gather and the droplets' sub-cycle).
  struct WallTally {
    long long pw = 0, slot_over = 0, skipped = 0;
    double max_ov = 0;
    bool overflow = false;
    void merge(const WallTally& o) {
      pw += o.pw;
      slot_over += o.slot_over;
      skipped += o.skipped;
      max_ov = std::max(max_ov, o.max_ov);
      overflow = overflow || o.overflow;
    }
  };
  /// skip: how the mesh queries use the skip records below: kWallsQuery (every mesh queried, records
  /// untouched: the droplets' sub-cycle), kWallsFresh (queried, records made: the first pass after a list
  /// build), kWallsSkip (a mesh the particle's record says it cannot reach is not queried).
  enum WallsSkip { kWallsQuery, kWallsFresh, kWallsSkip };
  /// poses: one per mesh, the meshes' poses to query at (nullptr: their current ones; kWallsQuery only).
  template <class Law>
  void particle_walls(std::size_t k, double h, Vec3& F, Vec3& T, int& contacts, WallTally& wt, WallsSkip skip,
                      const MeshPose* poses = nullptr);
  /// Droplet k's forces at sub-step sub (droplet_pass, droplet_group_cycle; system.cpp).
  template <class Law>
  void droplet_one(std::size_t k, double h, bool commit, int sub, int anchor, const MeshPose* poses, std::vector<ContactEvent>& events,
                   std::vector<std::size_t>& touched, WallTally& wt, double& max_ov);
  // The droplets' sub-cycle in independent groups (docs/performance.md "The droplets' sub-cycle in
  // groups"): droplets that share no listed partner cannot act on each other within a bulk step, so each
  // group of droplets linked through shared partners runs its N sub-steps on its own, on any thread, with
  // the meshes' poses of each sub-step given (poses_); the same bits as the serial sub-cycle, which takes
  // the step instead (after a roll-back) when a droplet strays past the skin or a wall list overflows.
  struct DropletBook {  // one per thread
    std::vector<ContactEvent> events;
    std::vector<std::uint64_t> keys;  // per event: sub-step << 32 | droplet slot (the serial order)
    std::vector<std::size_t> touched, fine;
    WallTally wt, wt_last;  // the sub-steps before the last, the last
    double max_ov = 0;
    long long coarse = 0, fine_steps = 0, done = 0;
    // The roll-back: what its groups change, saved as each group begins (its droplets' state and wall
    // slots, their pairs' entries; the partners' accumulators and flags are zero before the sub-cycle).
    struct Saved {
      std::size_t k;
      Vec3 x, v, w, f, t;
      double kick;
      int contacts;
      int slots;  // its wall slots in use (a prefix; the free ones past it are clear, WallHistory), saved below
    };
    std::vector<Saved> sp;
    std::vector<int> hw;
    std::vector<std::int64_t> hf;
    std::vector<Vec3> hx, hfc;
    std::vector<double> htq;
    std::vector<int> q;
    std::vector<Vec3> xi;
    std::vector<std::uint8_t> act;
    std::vector<PairList::PairResult> res;
    void clear();
  };
  template <class Law>
  bool droplet_cycle_groups(double t0);
  template <class Law>
  bool droplet_group_cycle(std::size_t g, DropletBook& b);
  /// Droplet k's sub-step 1: its mode (coarse_), its leading half kick and its drift (h: the sub-step).
  void droplet_open(std::size_t k, double h);
  /// Droplet k's trailing half kick at sub-step sub (a coarse one's at the last only), its width kept.
  void droplet_close(std::size_t k, int sub, double h);
  /// A sub-stepped droplet's leading half kick and drift at sub-steps 2 .. N (not a frozen one).
  void droplet_substep(std::size_t k, double h);
  /// The pushed partners [b, e): their extra velocity's drift over h; this sub-step's reaction impulses
  /// into that velocity (the accumulators cleared).
  void partners_drift(const std::size_t* b, const std::size_t* e, double h);
  void partners_react(const std::size_t* b, const std::size_t* e);
  /// The other member of listed pair code >> 1 seen from the member whose incidence entry is code.
  std::size_t pair_partner(int code) const {
    return std::size_t(code & 1 ? pair_first_[std::size_t(code >> 1)] : list.j[std::size_t(code >> 1)]);
  }
  void droplet_groups();
  void save_group(std::size_t g, DropletBook& b);
  void restore_droplets();
  long long group_builds_ = -1;
  std::size_t group_nf_ = 0;
  std::vector<DropletBook> books_;
  std::vector<MeshPose> poses_;                    // per sub-step (0..N) and mesh
  std::vector<int> group_off_;                     // group g's droplets: group_k_[group_off_[g] .. group_off_[g + 1])
  std::vector<double> group_w_;                    // cumulative estimated work of the groups (droplet_cycle_groups)
  std::vector<std::size_t> group_k_;
  std::vector<int> uf_, owner_, gcount_;           // scratch of droplet_groups (owner_: per slot, -1 between calls)
  std::vector<std::pair<std::uint64_t, std::size_t>> ev_order_;  // the groups' events: (key, position in ev_all_)
  std::vector<ContactEvent> ev_all_;
  std::vector<std::size_t> fast_;           // droplet slots, ascending (sub-cycled)
  std::vector<std::uint8_t> frozen_;        // per slot: a droplet that met an API that absorbs it, this bulk step
  std::vector<std::uint8_t> coarse_;        // per slot: a droplet taking the bulk step as one sub-step (droplet_bulk_step)
  std::vector<std::size_t> fine_;           // this bulk step's droplets on the sub-step (not coarse, not frozen at sub-step 1), ascending
  /// Each listed pair's first member (list.j holds the second), for the droplets' partners: made from the
  /// list's offsets when the list was built again (first_builds_), instead of a search per entry and sub-step.
  std::vector<int> pair_first_;
  long long first_builds_ = -1;
  void refresh_pair_first();
  /// Whether droplet k, drifting from its position with velocity v (after the step's leading half kick),
  /// cannot reach a wall over the bulk step: no wall history, and no plane, cylinder or mesh (a query of
  /// its cell, the mesh's turn over the step included) within its reach.
  bool droplet_walls_out_of_reach(std::size_t k, const Vec3& v) const;
  std::vector<Vec3> imp_f_, imp_t_;         // a sub-step's reaction impulses of the droplets' contacts on bulk partners, N s, N m s
  std::vector<Vec3> fdx_, fdv_, fdw_;       // what those impulses added to a partner's position and velocities so far in this step
  std::vector<std::uint8_t> imp_flag_;      // per slot: listed in imp_touched_
  std::vector<std::size_t> imp_touched_;
  std::vector<ContactEvent> fast_events_;   // droplet contacts that began in this bulk step
  int anchor_sub_ = 0;                      // sub-step at which the bulk positions were last advanced
  int sub_ = 0;                             // current sub-step (1..N)
  double fast_max_ov_ = 0;
  long long fast_pw_ = 0;
  std::vector<std::vector<ContactEvent>> event_buffers_;  // one per thread, concatenated in thread order
  std::vector<std::vector<int>> touching_;                // one per thread: the pair pass' contacts (list index)
  std::vector<int> touching_n_;                           // valid entries of each touching_ part
  std::vector<std::size_t> touching_first_;               // each part's first particle
  std::size_t touching_parts_ = 0;                        // parts of the last single-rate contact pass; 0: none
  // The single-rate pass' pairs that cross from one thread's block of particles into a later one: per
  // thread, its own such pairs (out) and those of earlier blocks that reach into it (in), ascending; made
  // again after each list build (compute_forces, pass 2).
  std::vector<std::vector<int>> cross_out_, cross_in_;
  long long cross_builds_ = -1;
  int cross_nt_ = 0;
  std::size_t cross_n_ = 0;
  /// Per particle and mesh (index k * meshes.size() + w), the mesh triangles near it (contacts_cached).
  /// A cache: results never depend on it, so it is neither checkpointed nor kept in order on compaction
  /// (each entry names its particle's id and is refreshed when that does not match).
  std::vector<MeshCandidates> wall_cand_;
  void size_wall_cache();
  /// Per particle and mesh (k * meshes.size() + w), made at the first force pass after each list build and
  /// renewed when the particle's candidates are refreshed (particle_walls): the mesh cannot touch particle k while its radius stays <= r and the mesh
  /// has turned by at most `turn` (rad) from wall_skip_angle_[w]. The list's rebuild rule bounds the lab
  /// move (|x - x_ref| <= skin/2), so a particle with no triangle near needs no query at all until the
  /// next build (a fixed mesh) or until the mesh has turned so far; results never depend on it (the
  /// queries it saves find nothing). docs/performance.md "Pair sums in the pair pass; mesh queries left out".
  struct WallSkip {
    double turn = -1;  // < 0: query at every step
    double r = 0;
  };
  std::vector<WallSkip> wall_skip_;
  std::vector<double> wall_skip_angle_;        // per mesh: its angle at the last records' pass
  std::vector<std::uint32_t> wall_skip_gen_;   // per mesh: its generation() then
  bool wall_skip_fresh_ = true;                // set by build_list: the next force pass makes the records
  long long wall_queries_skipped_ = 0;
  /// At a step number divisible by sort_interval (and 512 particles or more): the slots in Morton order
  /// of cells one diameter wide, every per-particle array, the pair and wall histories, the bridges and the
  /// candidate cache with them. Depends only on the state and the step number: the same for any thread
  /// count and through a checkpoint.
  void reorder_particles();
  long long reorders_ = 0;
  std::vector<std::uint8_t> no_pair_;  // particles whose mutual pairs are not listed (droplets)
  void build_list();
  bool initialized_ = false;
  double last_max_overlap_ = 0;
  long long last_pp_ = 0, last_pw_ = 0;
  long long slot_overflows_ = 0;
};

}  // namespace granulate::dem
