#include "granulate/dem/mesh.hpp"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

namespace granulate::dem {

Vec3 TriMesh::bbox_min() const {
  Vec3 lo{1e300, 1e300, 1e300};
  for (const auto& v : vertices) lo = {std::min(lo.x, v.x), std::min(lo.y, v.y), std::min(lo.z, v.z)};
  return lo;
}
Vec3 TriMesh::bbox_max() const {
  Vec3 hi{-1e300, -1e300, -1e300};
  for (const auto& v : vertices) hi = {std::max(hi.x, v.x), std::max(hi.y, v.y), std::max(hi.z, v.z)};
  return hi;
}

void TriMesh::append(const TriMesh& o) {
  const int off = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), o.vertices.begin(), o.vertices.end());
  for (auto t : o.triangles) triangles.push_back({t[0] + off, t[1] + off, t[2] + off});
  tri_edges.clear();
  edge_tri_count.clear();
  vertex_tri_count.clear();
  edge_count = 0;
}

void TriMesh::build_topology(double rel_tol) {
  // Weld: quantise coordinates on a grid of size tol and merge vertices falling in the same cell.
  const Vec3 lo = bbox_min(), hi = bbox_max();
  const double L = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z, 1e-12});
  const double tol = rel_tol * L;
  std::map<std::array<long long, 3>, int> cell;
  std::vector<int> remap(vertices.size());
  std::vector<Vec3> welded;
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    const Vec3& v = vertices[i];
    std::array<long long, 3> key{std::llround((v.x - lo.x) / tol), std::llround((v.y - lo.y) / tol),
                                 std::llround((v.z - lo.z) / tol)};
    auto [it, inserted] = cell.emplace(key, static_cast<int>(welded.size()));
    if (inserted) welded.push_back(v);
    remap[i] = it->second;
  }
  vertices = std::move(welded);
  std::vector<std::array<int, 3>> kept;
  for (auto& t : triangles) {
    for (int& k : t) k = remap[k];
    if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) kept.push_back(t);  // drop degenerate triangles
  }
  triangles = std::move(kept);
  std::map<std::pair<int, int>, int> edges;
  tri_edges.assign(triangles.size(), {0, 0, 0});
  for (std::size_t t = 0; t < triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      int a = triangles[t][k], b = triangles[t][(k + 1) % 3];
      if (a > b) std::swap(a, b);
      auto [it, inserted] = edges.emplace(std::make_pair(a, b), static_cast<int>(edges.size()));
      tri_edges[t][k] = it->second;
    }
  edge_count = static_cast<int>(edges.size());
  edge_tri_count.assign(edge_count, 0);
  vertex_tri_count.assign(vertices.size(), 0);
  for (std::size_t t = 0; t < triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      ++edge_tri_count[tri_edges[t][k]];
      ++vertex_tri_count[triangles[t][k]];
    }
}

static TriMesh read_stl_ascii(const std::string& path, const std::string& text) {
  TriMesh m;
  std::istringstream in(text);
  std::string tok;
  int line_vertices = 0;
  while (in >> tok) {
    if (tok == "vertex") {
      Vec3 v;
      if (!(in >> v.x >> v.y >> v.z)) throw std::runtime_error(path + ": malformed ASCII STL (bad vertex coordinates)");
      m.vertices.push_back(v);
      if (++line_vertices == 3) {
        const int n = static_cast<int>(m.vertices.size());
        m.triangles.push_back({n - 3, n - 2, n - 1});
        line_vertices = 0;
      }
    } else if (tok == "endloop" && line_vertices != 0) {
      throw std::runtime_error(path + ": malformed ASCII STL (a facet without exactly 3 vertices)");
    }
  }
  return m;
}

TriMesh read_stl(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open STL file");
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  TriMesh m;
  bool binary = false;
  if (data.size() >= 84) {
    std::uint32_t n = 0;
    std::memcpy(&n, data.data() + 80, 4);
    binary = (84 + 50ull * n == data.size());
  }
  if (binary) {
    std::uint32_t n = 0;
    std::memcpy(&n, data.data() + 80, 4);
    for (std::uint32_t t = 0; t < n; ++t) {
      const char* rec = data.data() + 84 + 50ull * t + 12;  // skip the normal
      for (int k = 0; k < 3; ++k) {
        float c[3];
        std::memcpy(c, rec + 12 * k, 12);
        m.vertices.push_back({c[0], c[1], c[2]});
      }
      const int b = static_cast<int>(m.vertices.size());
      m.triangles.push_back({b - 3, b - 2, b - 1});
    }
  } else {
    if (data.compare(0, 5, "solid") != 0)
      throw std::runtime_error(path + ": not an STL file (neither binary with a consistent triangle count nor ASCII 'solid')");
    m = read_stl_ascii(path, data);
  }
  if (m.triangles.empty()) throw std::runtime_error(path + ": STL file holds no triangles");
  return m;
}

void write_stl_binary(const std::string& path, const TriMesh& m, const std::string& solid_name) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error(path + ": cannot write STL file");
  char header[80] = {};
  std::snprintf(header, sizeof header, "granulate %s", solid_name.c_str());
  out.write(header, 80);
  const std::uint32_t n = static_cast<std::uint32_t>(m.triangles.size());
  out.write(reinterpret_cast<const char*>(&n), 4);
  for (const auto& t : m.triangles) {
    const Vec3 &a = m.vertices[t[0]], &b = m.vertices[t[1]], &c = m.vertices[t[2]];
    const Vec3 nrm = normalized(cross(b - a, c - a));
    float rec[12] = {float(nrm.x), float(nrm.y), float(nrm.z), float(a.x), float(a.y), float(a.z),
                     float(b.x),   float(b.y),   float(b.z),   float(c.x), float(c.y), float(c.z)};
    out.write(reinterpret_cast<const char*>(rec), sizeof rec);
    const std::uint16_t attr = 0;
    out.write(reinterpret_cast<const char*>(&attr), 2);
  }
  if (!out) throw std::runtime_error(path + ": error while writing STL file");
}

ClosestPoint closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return {a, Feature::Vertex, 0};
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return {b, Feature::Vertex, 1};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {a + ab * v, Feature::Edge, 0};  // edge a-b
  }
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return {c, Feature::Vertex, 2};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {a + ac * w, Feature::Edge, 2};  // edge c-a
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {b + (c - b) * w, Feature::Edge, 1};  // edge b-c
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return {a + ab * v + ac * w, Feature::Face, 0};
}

}  // namespace granulate::dem
