#pragma once
// Walls: infinite planes, infinite cylinders and triangle meshes with an optional prescribed rotation.
// Contact detection against a wall returns candidates (normal, overlap, contact point, wall velocity there);
// the force itself is the same contact law as between particles, with R* = R and m* = m.
#include <cstdint>
#include <new>
#include <string>
#include <vector>

#include "granulate/dem/mesh.hpp"
#include "granulate/vec3.hpp"

namespace granulate::dem {

/// One particle-wall contact candidate.
struct WallContact {
  int wall = -1;            // global wall index
  std::int64_t feature = 0; // mesh: (kind << 40) | feature id; analytic walls: 0
  Vec3 normal;              // unit, from the wall towards the particle centre
  double delta = 0;         // overlap, m (> 0)
  Vec3 point;               // contact point on the wall surface
  Vec3 wall_velocity;       // velocity of the wall material at the contact point
};

/// Fixed-capacity list of candidates for one particle (no allocation in the hot loop).
/// The storage is left uninitialised: the list is created once per particle per step, and zeroing 16
/// entries there cost more than all wall tests together (measured: bench/dem-dry.sh).
struct WallContactList {
  static constexpr int kCapacity = 16;
  union {
    WallContact items[kCapacity];
  };
  int n = 0;
  bool overflow = false;
  WallContactList() {}
  void push(const WallContact& c) {
    if (n < kCapacity) new (&items[n++]) WallContact(c);
    else overflow = true;
  }
};

struct PlaneWall {
  Vec3 point, normal;  // normal unit, towards the particles
  int material = 0;
  void contacts(int wall, const Vec3& x, double r, WallContactList& out) const {
    const double d = dot(x - point, normal);
    if (d < r) out.push({wall, 0, normal, r - d, x - normal * d, Vec3{}});
  }
};

struct CylinderWall {
  Vec3 axis_point, axis;  // axis unit
  double radius = 0;
  bool inside = true;
  int material = 0;
  void contacts(int wall, const Vec3& x, double r, WallContactList& out) const {
    const Vec3 rel = x - axis_point;
    const Vec3 radial = rel - axis * dot(rel, axis);
    const double rho2 = norm2(radial);
    // Most particles are well inside (or outside) the wall: rejected on the squared distance, without the
    // square root and the division below. The margin (1e-9 relative) keeps every sphere the exact test
    // would find: only spheres at least that much clear of it are rejected here.
    const double clear = inside ? (radius - r) * (1 - 1e-9) : (radius + r) * (1 + 1e-9);
    if (inside ? (clear > 0 && rho2 < clear * clear) : rho2 > clear * clear) return;
    const double rho = std::sqrt(rho2);
    if (rho == 0) return;  // on the axis: no defined normal (and far from the wall for any sane radius)
    const Vec3 u = radial / rho;
    if (inside) {
      const double gap = radius - rho;  // distance from centre to wall
      if (gap < r) out.push({wall, 0, -u, r - gap, x + u * gap, Vec3{}});
    } else {
      const double gap = rho - radius;
      if (gap < r) out.push({wall, 0, u, r - gap, x - u * gap, Vec3{}});
    }
  }
};

/// One particle's nearby triangles of one mesh, kept between steps (System keeps one per particle and
/// mesh; MeshWall::contacts_cached). They are every triangle within r + skin of the body-frame position
/// `ref`, in ascending index, r the radius at the refresh; `clear` is the distance from ref of the
/// nearest triangle not held (>= r + skin). While |p - ref| + r <= clear (in the mesh's body frame, so a
/// turning mesh counts), every triangle the particle can touch is among them, and the contacts found from
/// them are the ones, in the same order, that a scan of the whole cell finds.
struct MeshCandidates {
  static constexpr int kMax = 12;
  static constexpr int kOverflow = kMax + 1;  // more than kMax near: scan the cell at every step
  Vec3 ref;                 // body frame, m
  double clear = 0;         // distance from ref of the nearest triangle not held, m
  std::int64_t id = -1;     // the particle the entry was made for; -1: none
  std::uint32_t gen = 0;    // MeshWall::generation() it was made under
  std::int32_t n = 0;       // triangles held, or kOverflow
  std::int32_t tri[kMax];
};

/// A mesh's pose at one time: its angle about the axis (rad), its cosine and sine, and its angular speed
/// (rad/s). MeshWall::pose_at(t) gives the pose set_time(t) sets, to the bit; a query given a pose reads
/// nothing of the mesh's current one (the droplets' sub-cycle queries sub-steps ahead of it in parallel).
struct MeshPose {
  double angle = 0, omega = 0, c = 1, s = 0;
};

/// Triangle mesh wall with a uniform broad-phase grid built in the mesh's own (body) frame, so a rotating
/// mesh never needs its grid rebuilt: particle positions are rotated into the body frame instead.
class MeshWall {
 public:
  std::string name;
  TriMesh mesh;  // body frame (= lab frame at angle 0)
  int material = 0;
  bool rotating = false;
  Vec3 axis_point{0, 0, 0}, axis{0, 0, 1};
  double omega = 0;       // rad/s
  double start_time = 0;  // s
  // Speed changes (a coupled run's process schedule): from `speed_since` (s) the mesh turns at omega from
  // the angle `speed_angle0` (rad) it had then, so the angle stays continuous. Before any change:
  // speed_since = start_time, speed_angle0 = 0.
  double speed_since = -1, speed_angle0 = 0;
  /// Changes the rotation speed to `new_omega` (rad/s) at time t, the angle continuous.
  void set_speed(double new_omega, double t);

  /// Skin of the per-particle candidate triangles (contacts_cached), m; 0 turns the cache off. Set before
  /// prepare(), which sizes the grid to hold r_max + candidate_skin.
  double candidate_skin = 0;
  /// How much farther than r_max + candidate_skin the grid lists triangles, m. It costs nothing in the
  /// step's narrow phase (a particle holds only the triangles within r + skin) and lets a particle away
  /// from the mesh keep its (empty or short) candidate list until it has moved up to this much farther
  /// (contacts_cached). Set before prepare().
  double candidate_margin = 0;
  /// Builds topology and the broad-phase grid for particles of radius up to r_max.
  void prepare(double r_max);
  /// Counts prepare() calls: a candidate entry made under another grid is stale.
  std::uint32_t generation() const { return gen_; }
  /// The r_max of the last prepare(): particles (and bridges) reaching farther may miss triangles.
  double reach() const { return reach_; }
  /// Sets the pose for time t (angle and angular velocity).
  void set_time(double t) { pose_ = pose_at(t); }
  /// The pose at time t (the mesh's own pose is left as it is).
  MeshPose pose_at(double t) const;
  const MeshPose& pose() const { return pose_; }
  double angle() const { return pose_.angle; }
  Vec3 angular_velocity() const { return axis * pose_.omega; }
  /// Contacts of sphere (x, r) with the mesh; a contact on a shared edge or vertex is reported once.
  void contacts(int wall, const Vec3& x, double r, WallContactList& out) const;
  /// The same contacts, in the same order, as contacts(): tested only against the particle's candidate
  /// triangles `c`, which are refreshed from the cell grid when the particle (id) has moved (or grown)
  /// so far that a triangle not held could be in reach (|p - ref| + r > c.clear). Most particles touch no wall and have no candidates: a
  /// step then costs one rotation and one distance test, not a scan of the cell (docs/performance.md).
  /// Returns whether `c` was refreshed.
  bool contacts_cached(int wall, const Vec3& x, double r, std::int64_t id, MeshCandidates& c, WallContactList& out) const {
    return contacts_cached(wall, x, r, id, c, out, pose_);
  }
  /// The same at the pose `ps` instead of the mesh's current one.
  bool contacts_cached(int wall, const Vec3& x, double r, std::int64_t id, MeshCandidates& c, WallContactList& out, const MeshPose& ps) const;
  /// How far (|angle change|, rad) this mesh may turn from now before particle (x, r), whose candidates
  /// `c` were just checked or refreshed by contacts_cached, can reach a triangle: +inf for a mesh that does
  /// not turn, < 0 if it holds triangles or may reach one already. `lab_room` bounds how far (m) the
  /// particle may still move in the lab frame before it is looked at again. Over a body-frame move d the
  /// entry stays valid while |p - ref| + d + r <= clear; a lab move u and a turn by a move the particle's
  /// body-frame position by at most u + rho |a|, rho its distance from the axis (System::compute_forces).
  double skip_allowance(const MeshCandidates& c, const Vec3& x, double r, double lab_room) const;
  /// Current lab-frame vertex positions (for output).
  std::vector<Vec3> lab_vertices() const;
  Vec3 to_lab(const Vec3& pb) const { return to_lab(pb, pose_); }
  Vec3 to_body(const Vec3& p) const { return to_body(p, pose_); }
  Vec3 to_lab(const Vec3& pb, const MeshPose& ps) const { return rotating ? axis_point + rot(pb - axis_point, ps.c, ps.s) : pb; }
  Vec3 to_body(const Vec3& p, const MeshPose& ps) const { return rotating ? axis_point + rot(p - axis_point, ps.c, -ps.s) : p; }

 private:
  Vec3 rot(const Vec3& v, double c, double s) const {
    return v * c + cross(axis, v) * s + axis * (dot(axis, v) * (1 - c));
  }
  /// Contacts of the sphere (body-frame p, r) with the `count` triangles `tris` (ascending).
  void narrow_phase(int wall, const Vec3& p, double r, const int* tris, int count, WallContactList& out, const MeshPose& ps) const;
  /// Contacts of the sphere (body-frame p, r) with every triangle its cell lists.
  void scan_cell(int wall, const Vec3& p, double r, WallContactList& out, const MeshPose& ps) const;
  /// Index of the cell holding body-frame p, or -1 outside the grid (then no triangle is within pad_).
  long cell_of(const Vec3& p) const;
  MeshPose pose_;
  double reach_ = 0, pad_ = 0;
  std::uint32_t gen_ = 0;
  Vec3 lo_;
  double cell_ = 1;
  int nx_ = 0, ny_ = 0, nz_ = 0;
  std::vector<int> cell_start_, cell_tris_;
  std::vector<Vec3> tri_n_;      // unit normal of each triangle (body frame)
  std::vector<double> tri_off_;  // n . a
};

}  // namespace granulate::dem
