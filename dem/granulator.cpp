#include "granulate/dem/granulator.hpp"

#include <cmath>

namespace granulate::dem {

namespace {
int add_vertex(TriMesh& m, const Vec3& v) {
  m.vertices.push_back(v);
  return int(m.vertices.size()) - 1;
}
void add_quad(TriMesh& m, int a, int b, int c, int d) {  // a-b-c-d counter-clockwise seen from the outside
  m.triangles.push_back({a, b, c});
  m.triangles.push_back({a, c, d});
}
/// Disc of radius R at height z, triangulated as a fan; `up` selects the side its normal faces.
void add_disc(TriMesh& m, double R, double z, int seg, bool up) {
  const int c = add_vertex(m, {0, 0, z});
  std::vector<int> ring(seg);
  for (int k = 0; k < seg; ++k) {
    const double a = 2 * M_PI * k / seg;
    ring[k] = add_vertex(m, {R * std::cos(a), R * std::sin(a), z});
  }
  for (int k = 0; k < seg; ++k) {
    const int a = ring[k], b = ring[(k + 1) % seg];
    if (up) m.triangles.push_back({c, a, b});
    else m.triangles.push_back({c, b, a});
  }
}
/// Cylinder side of radius R between z0 and z1; `inward` selects the side its normal faces.
void add_tube(TriMesh& m, double R, double z0, double z1, int seg, bool inward) {
  std::vector<int> lo(seg), hi(seg);
  for (int k = 0; k < seg; ++k) {
    const double a = 2 * M_PI * k / seg;
    lo[k] = add_vertex(m, {R * std::cos(a), R * std::sin(a), z0});
    hi[k] = add_vertex(m, {R * std::cos(a), R * std::sin(a), z1});
  }
  for (int k = 0; k < seg; ++k) {
    const int n = (k + 1) % seg;
    if (inward) add_quad(m, lo[k], hi[k], hi[n], lo[n]);
    else add_quad(m, lo[k], lo[n], hi[n], hi[k]);
  }
}
}  // namespace

TriMesh make_bowl_mesh(const GranulatorConfig& g) {
  TriMesh m;
  add_disc(m, g.bowl_radius, 0.0, g.bowl_segments, true);
  add_tube(m, g.bowl_radius, 0.0, g.bowl_height, g.bowl_segments, true);
  if (g.lid) add_disc(m, g.bowl_radius, g.bowl_height, g.bowl_segments, false);
  m.build_topology();
  return m;
}

TriMesh make_impeller_mesh(const ImpellerConfig& im) {
  TriMesh m;
  // Hub: side and top cap (the floor closes it from below).
  add_tube(m, im.hub_radius, 0.0, im.hub_height, im.hub_segments, false);
  add_disc(m, im.hub_radius, im.hub_height, im.hub_segments, true);
  const double pitch = im.pitch * M_PI / 180.0;
  const double setback = im.blade_height / std::tan(pitch);
  const double z0 = im.clearance, z1 = im.clearance + im.blade_height;
  const double u0 = 0.9 * im.hub_radius, u1 = im.tip_radius;  // blade root sits inside the hub
  for (int b = 0; b < im.blades; ++b) {
    const double phi = 2 * M_PI * b / im.blades;
    const Vec3 er{std::cos(phi), std::sin(phi), 0}, et{-std::sin(phi), std::cos(phi), 0};
    // Cross-section (s along the direction of rotation, z): leading bottom edge at s = +t/2.
    const double t = im.blade_thickness;
    const double s[4] = {-0.5 * t, 0.5 * t, 0.5 * t - setback, -0.5 * t - setback};
    const double z[4] = {z0, z0, z1, z1};
    int v[2][4];
    for (int e = 0; e < 2; ++e)
      for (int k = 0; k < 4; ++k) v[e][k] = add_vertex(m, er * (e == 0 ? u0 : u1) + et * s[k] + Vec3{0, 0, z[k]});
    // Sides of the prism, then the two end caps.
    for (int k = 0; k < 4; ++k) add_quad(m, v[0][k], v[0][(k + 1) % 4], v[1][(k + 1) % 4], v[1][k]);
    add_quad(m, v[0][0], v[0][3], v[0][2], v[0][1]);
    add_quad(m, v[1][0], v[1][1], v[1][2], v[1][3]);
  }
  m.build_topology();
  return m;
}

}  // namespace granulate::dem
