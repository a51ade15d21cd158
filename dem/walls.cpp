#include "granulate/dem/walls.hpp"

#include "granulate/errors.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace granulate::dem {

void MeshWall::prepare(double r_max) {
  // The cell grid is sized from r_max: a non-finite one (a material property beyond the floating-point
  // range upstream) would give a garbage grid size, so it is refused here, where the grid is made.
  if (!std::isfinite(r_max) || !(r_max > 0))
    throw InputError("mesh wall '" + name + "': the reach of particles and wall bridges, " + std::to_string(r_max) +
                     " m, is not a finite positive length (a material property beyond the floating-point range?)");
  reach_ = r_max;
  mesh.build_topology();
  if (mesh.triangles.empty()) throw std::runtime_error("mesh wall '" + name + "' has no triangles");
  // A triangle is registered in every cell its bounding box, grown by r_max, touches; a particle then only
  // tests the triangles of its own cell.
  const Vec3 lo = mesh.bbox_min(), hi = mesh.bbox_max();
  // The grid lists, in each cell, every triangle within pad of some point of it: pad covers the
  // particles' reach and the candidates' skin (contacts_cached), with 1 % to spare for round-off.
  const double skin = std::isfinite(candidate_skin) && candidate_skin > 0 ? candidate_skin : 0.0;
  const double margin = skin > 0 && std::isfinite(candidate_margin) && candidate_margin > 0 ? candidate_margin : 0.0;
  const double pad = (r_max + skin + margin) * 1.01;
  pad_ = pad;
  ++gen_;
  lo_ = lo - Vec3{pad, pad, pad};
  const Vec3 ext = hi - lo + Vec3{2 * pad, 2 * pad, 2 * pad};
  cell_ = std::max(2.0 * r_max, 1e-9);
  // Keep the grid to a sane size for huge meshes relative to the particles.
  while ((ext.x / cell_ + 1) * (ext.y / cell_ + 1) * (ext.z / cell_ + 1) > 4e6) cell_ *= 1.5;
  nx_ = static_cast<int>(ext.x / cell_) + 1;
  ny_ = static_cast<int>(ext.y / cell_) + 1;
  nz_ = static_cast<int>(ext.z / cell_) + 1;
  std::vector<std::vector<int>> bins(static_cast<std::size_t>(nx_) * ny_ * nz_);
  tri_n_.resize(mesh.triangles.size());
  tri_off_.resize(mesh.triangles.size());
  const double half_diag = 0.5 * std::sqrt(3.0) * cell_;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tr = mesh.triangles[t];
    tri_n_[t] = normalized(cross(mesh.vertices[tr[1]] - mesh.vertices[tr[0]], mesh.vertices[tr[2]] - mesh.vertices[tr[0]]));
    tri_off_[t] = dot(tri_n_[t], mesh.vertices[tr[0]]);
  }
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    Vec3 a{1e300, 1e300, 1e300}, b{-1e300, -1e300, -1e300};
    for (int k = 0; k < 3; ++k) {
      const Vec3& v = mesh.vertices[mesh.triangles[t][k]];
      a = {std::min(a.x, v.x), std::min(a.y, v.y), std::min(a.z, v.z)};
      b = {std::max(b.x, v.x), std::max(b.y, v.y), std::max(b.z, v.z)};
    }
    const int i0 = std::max(0, int((a.x - pad - lo_.x) / cell_)), i1 = std::min(nx_ - 1, int((b.x + pad - lo_.x) / cell_));
    const int j0 = std::max(0, int((a.y - pad - lo_.y) / cell_)), j1 = std::min(ny_ - 1, int((b.y + pad - lo_.y) / cell_));
    const int k0 = std::max(0, int((a.z - pad - lo_.z) / cell_)), k1 = std::min(nz_ - 1, int((b.z + pad - lo_.z) / cell_));
    for (int k = k0; k <= k1; ++k)
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          // Skip cells whose every point is farther than r_max from the triangle: no point of the cell is
          // farther than half_diag from its centre, so a centre farther than half_diag + pad from the
          // triangle keeps the whole cell beyond pad > r_max. The plane test rejects most cells cheaply; the
          // exact distance then drops the cells that only the triangle's bounding box reaches. That matters
          // for fans: the bowl's floor and lid are wedges from the centre, coplanar, each with a bounding box
          // over a quadrant, so the plane test alone listed ~10-20 wedges in a floor cell where 2-4 are near.
          // Dropping triangles that cannot touch leaves each cell's remaining order, hence the contacts and
          // their order, unchanged.
          const Vec3 centre = lo_ + Vec3{(i + 0.5) * cell_, (j + 0.5) * cell_, (k + 0.5) * cell_};
          if (std::fabs(dot(tri_n_[t], centre) - tri_off_[t]) > half_diag + pad) continue;
          const auto& tr = mesh.triangles[t];
          const ClosestPoint cp = closest_point_on_triangle(centre, mesh.vertices[tr[0]], mesh.vertices[tr[1]], mesh.vertices[tr[2]]);
          if (norm2(centre - cp.point) > (half_diag + pad) * (half_diag + pad)) continue;
          bins[(static_cast<std::size_t>(k) * ny_ + j) * nx_ + i].push_back(static_cast<int>(t));
        }
  }
  cell_start_.assign(bins.size() + 1, 0);
  cell_tris_.clear();
  for (std::size_t c = 0; c < bins.size(); ++c) {
    cell_start_[c] = static_cast<int>(cell_tris_.size());
    cell_tris_.insert(cell_tris_.end(), bins[c].begin(), bins[c].end());
  }
  cell_start_[bins.size()] = static_cast<int>(cell_tris_.size());
  axis = normalized(axis);
  set_time(0);
}

MeshPose MeshWall::pose_at(double t) const {
  if (!rotating) return pose_;  // (a fixed mesh keeps the identity pose)
  const double since = speed_since >= start_time ? speed_since : start_time;
  const double run = t > since ? t - since : 0.0;
  MeshPose ps;
  ps.angle = (speed_since >= start_time ? speed_angle0 : 0.0) + omega * run;
  ps.omega = t > start_time ? omega : 0.0;
  ps.c = std::cos(ps.angle);
  ps.s = std::sin(ps.angle);
  return ps;
}

void MeshWall::set_speed(double new_omega, double t) {
  if (t > start_time) {
    set_time(t);
    speed_angle0 = pose_.angle;
    speed_since = t;
  }
  omega = new_omega;
  set_time(t);
}

std::vector<Vec3> MeshWall::lab_vertices() const {
  std::vector<Vec3> out(mesh.vertices.size());
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = to_lab(mesh.vertices[i]);
  return out;
}

long MeshWall::cell_of(const Vec3& p) const {
  const double fx = std::floor((p.x - lo_.x) / cell_), fy = std::floor((p.y - lo_.y) / cell_), fz = std::floor((p.z - lo_.z) / cell_);
  // Compared as doubles: a position far outside (or not finite) must not overflow the int conversion.
  if (!(fx >= 0 && fy >= 0 && fz >= 0 && fx < nx_ && fy < ny_ && fz < nz_)) return -1;
  return (long(fz) * ny_ + long(fy)) * nx_ + long(fx);
}

void MeshWall::scan_cell(int wall, const Vec3& p, double r, WallContactList& out, const MeshPose& ps) const {
  const long c = cell_of(p);
  if (c < 0) return;
  narrow_phase(wall, p, r, cell_tris_.data() + cell_start_[c], cell_start_[c + 1] - cell_start_[c], out, ps);
}

void MeshWall::contacts(int wall, const Vec3& x, double r, WallContactList& out) const { scan_cell(wall, to_body(x), r, out, pose_); }

bool MeshWall::contacts_cached(int wall, const Vec3& x, double r, std::int64_t id, MeshCandidates& e, WallContactList& out,
                               const MeshPose& ps) const {
  const double skin = candidate_skin;
  // The refresh radius r + skin must stay inside what the grid lists (pad_); otherwise, or with the cache
  // off, scan the cell.
  if (!(skin > 0) || !(r + skin < pad_ * (1 - 1e-9))) {
    scan_cell(wall, to_body(x, ps), r, out, ps);
    return false;
  }
  const Vec3 p = to_body(x, ps);
  bool valid = e.id == id && e.gen == gen_;
  if (valid) {
    // Every triangle the sphere can touch is held while |p - ref| + r <= clear (the distance from ref of
    // the nearest triangle not held), with a margin for the round-off of the distances.
    const double room = e.clear * (1 - 1e-9) - r;
    valid = room > 0 && norm2(p - e.ref) <= room * room;
  }
  if (!valid) {
    e.id = id;
    e.gen = gen_;
    e.ref = p;
    e.n = 0;
    // Held: every triangle within R = r + skin of p, in ascending index. clear: the distance of the
    // nearest triangle not held. A triangle the cell does not list is farther than pad_ from every point
    // of the cell (prepare), so clear starts there (less a margin for round-off); one it lists but does
    // not hold lowers it to its own distance (>= R). Far from the mesh clear stays near pad_, and the
    // entry lasts until the particle has moved pad_ - r (candidate_margin more than the skin).
    const double R = (r + skin) * (1 + 1e-9), R2 = R * R;
    const double pad_in = pad_ * (1 - 1e-9);
    double clear2 = pad_in * pad_in;
    const long c = cell_of(p);
    if (c >= 0) {
      for (int q = cell_start_[c]; q < cell_start_[c + 1]; ++q) {
        const int t = cell_tris_[q];
        const double dn = dot(tri_n_[t], p) - tri_off_[t];
        if (dn * dn >= clear2) continue;  // its plane, hence the triangle, is beyond clear >= R: not held
        const auto& tri = mesh.triangles[t];
        const ClosestPoint cp = closest_point_on_triangle(p, mesh.vertices[tri[0]], mesh.vertices[tri[1]], mesh.vertices[tri[2]]);
        const double d2 = norm2(p - cp.point);
        if (d2 >= R2) {
          clear2 = std::min(clear2, d2);
          continue;
        }
        if (e.n == MeshCandidates::kMax) {
          // Too many near: the cell is scanned at every step until the particle has moved a skin away
          // (the triangles not yet seen are not in clear).
          e.n = MeshCandidates::kOverflow;
          clear2 = R2;
          break;
        }
        e.tri[e.n++] = t;
      }
    }
    e.clear = std::sqrt(clear2);
  }
  if (e.n == MeshCandidates::kOverflow) scan_cell(wall, p, r, out, ps);
  else if (e.n > 0) narrow_phase(wall, p, r, e.tri, e.n, out, ps);
  return !valid;
}

double MeshWall::skip_allowance(const MeshCandidates& e, const Vec3& x, double r, double lab_room) const {
  if (e.n != 0 || e.gen != gen_ || !(candidate_skin > 0)) return -1;
  const double slack = e.clear * (1 - 1e-9) - r - std::sqrt(norm2(to_body(x) - e.ref)) - lab_room;
  if (!(slack > 0)) return -1;
  if (!rotating) return std::numeric_limits<double>::infinity();
  const Vec3 d = x - axis_point;
  const double rho = std::sqrt(norm2(d - axis * dot(axis, d)));
  return rho > 0 ? slack / rho : std::numeric_limits<double>::infinity();
}

void MeshWall::narrow_phase(int wall, const Vec3& p, double r, const int* tris, int count, WallContactList& out, const MeshPose& ps) const {
  // Narrow phase: closest feature of every nearby triangle.
  struct Hit {
    std::int64_t key;
    Vec3 cp;
    double d2;
  };
  constexpr int kMaxHits = 64;
  union HitStore {  // uninitialised on purpose: zeroing 64 entries per call cost more than the tests
    Hit h[kMaxHits];
    HitStore() {}
  } store;
  Hit* hits = store.h;
  int nh = 0;
  const double r2 = r * r;
  for (int q = 0; q < count; ++q) {
    const int t = tris[q];
    const double dn = dot(tri_n_[t], p) - tri_off_[t];
    if (dn * dn >= r2) continue;  // farther than r from the triangle's plane
    const auto& tri = mesh.triangles[t];
    const ClosestPoint cp = closest_point_on_triangle(p, mesh.vertices[tri[0]], mesh.vertices[tri[1]], mesh.vertices[tri[2]]);
    const double d2 = norm2(p - cp.point);
    if (d2 >= r2) continue;
    std::int64_t id = 0;
    switch (cp.feature) {
      case Feature::Face: id = t; break;
      case Feature::Edge: id = mesh.tri_edges[t][cp.index]; break;
      case Feature::Vertex: id = tri[cp.index]; break;
    }
    const std::int64_t key = (static_cast<std::int64_t>(cp.feature) << 40) | id;
    if (nh < kMaxHits) hits[nh++] = {key, cp.point, d2};
    else out.overflow = true;
  }
  // A contact on an edge or vertex is genuine only if every triangle sharing that feature sees its closest
  // point on it (each such triangle is within range whenever the feature is). Otherwise a neighbouring face
  // or edge is closer and carries the contact. Duplicates of one feature are reported once.
  for (int a = 0; a < nh; ++a) {
    const std::int64_t key = hits[a].key;
    bool first = true;
    int same = 0;
    for (int b = 0; b < nh; ++b)
      if (hits[b].key == key) {
        if (b < a) first = false;
        ++same;
      }
    if (!first) continue;
    const auto kind = static_cast<Feature>(key >> 40);
    const int id = static_cast<int>(key & ((std::int64_t(1) << 40) - 1));
    if (kind == Feature::Edge && same != mesh.edge_tri_count[id]) continue;
    if (kind == Feature::Vertex && same != mesh.vertex_tri_count[id]) continue;
    const double d = std::sqrt(hits[a].d2);
    if (d <= 0) continue;  // centre on the surface: normal undefined (overlap of a full radius, caught as unstable)
    const Vec3 nb = (p - hits[a].cp) / d;
    WallContact wc;
    wc.wall = wall;
    wc.feature = key;
    wc.delta = r - d;
    wc.point = to_lab(hits[a].cp, ps);
    wc.normal = rotating ? rot(nb, ps.c, ps.s) : nb;
    wc.wall_velocity = rotating ? cross(axis * ps.omega, wc.point - axis_point) : Vec3{};
    out.push(wc);
  }
}

}  // namespace granulate::dem
