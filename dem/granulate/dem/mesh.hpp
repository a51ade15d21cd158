#pragma once
// Triangle meshes: STL input/output (ASCII and binary), welded topology (shared vertices and edges, used to
// count a contact on a shared edge or vertex once), and the closest-point query that classifies a contact
// as face, edge or vertex.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "granulate/vec3.hpp"

namespace granulate::dem {

struct TriMesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> triangles;  // vertex indices, counter-clockwise seen from the outside
  // Topology, filled by build_topology(): edge e of triangle t joins vertices (k, k+1 mod 3).
  std::vector<std::array<int, 3>> tri_edges;  // unique undirected edge ids
  std::vector<int> edge_tri_count;    // triangles sharing each edge
  std::vector<int> vertex_tri_count;  // triangles sharing each vertex
  int edge_count = 0;

  std::size_t size() const { return triangles.size(); }
  /// Welds vertices closer than tol (relative to the mesh size) and numbers the undirected edges.
  void build_topology(double rel_tol = 1e-9);
  void append(const TriMesh& other);
  Vec3 bbox_min() const;
  Vec3 bbox_max() const;
};

/// Reads ASCII or binary STL (detected from the content, not the name). Throws std::runtime_error with the
/// file name and what is wrong.
TriMesh read_stl(const std::string& path);
void write_stl_binary(const std::string& path, const TriMesh& m, const std::string& solid_name = "granulate");

/// Which feature of a triangle the closest point lies on.
enum class Feature : std::uint8_t { Face = 0, Edge = 1, Vertex = 2 };

struct ClosestPoint {
  Vec3 point;
  Feature feature;
  int index;  // Face: 0; Edge: local edge 0..2 (v_k -> v_k+1); Vertex: local vertex 0..2
};

/// Closest point on triangle (a, b, c) to p, with the Voronoi region it falls in (Ericson, Real-Time
/// Collision Detection, §5.1.5).
ClosestPoint closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

}  // namespace granulate::dem
