#pragma once
// Private: flat adjacency of a triangle list (edges, edge -> faces, face -> edges,
// vertex -> faces) built with sorting only, no halfedge structure, so it also
// holds non-manifold input.

#include <array>
#include <span>
#include <vector>

#include "fairmesh/core/mesh.hpp"

namespace fairmesh::detail {

/// The faces around every vertex as CSR, in face order; a face with a repeated
/// corner is listed once per distinct vertex.
struct VertexFaces {
  std::vector<int> begin;  ///< vertex_count + 1 offsets into `faces`
  std::vector<int> faces;

  [[nodiscard]] std::span<const int> operator[](std::size_t v) const {
    return {faces.data() + begin[v], faces.data() + begin[v + 1]};
  }
  [[nodiscard]] std::size_t vertex_count() const { return begin.empty() ? 0 : begin.size() - 1; }
};

/// Builds the vertex -> faces lists; F must reference vertices in [0, vertex_count).
VertexFaces build_vertex_faces(int vertex_count, const Triangles& F);

struct Topology {
  int vertex_count = 0;
  int face_count = 0;
  /// Unique undirected edges (a < b), sorted.
  std::vector<std::array<int, 2>> edges;
  /// Faces of edge e: edge_faces[edge_face_begin[e] .. edge_face_begin[e+1]).
  std::vector<int> edge_face_begin;
  std::vector<int> edge_faces;
  /// face_edges[3 f + k]: the edge between corners k and k+1 of face f (-1 when
  /// the two corners are the same vertex).
  std::vector<int> face_edges;
  /// Faces around vertex v: vertex_faces[vertex_face_begin[v] .. +1).
  std::vector<int> vertex_face_begin;
  std::vector<int> vertex_faces;

  [[nodiscard]] int edge_face_count(int e) const {
    return edge_face_begin[static_cast<std::size_t>(e) + 1] -
           edge_face_begin[static_cast<std::size_t>(e)];
  }
  /// Index of edge (a, b) or -1 (binary search).
  [[nodiscard]] int find_edge(int a, int b) const;
};

/// Builds the adjacency; F must reference vertices in [0, vertex_count).
/// Faces with repeated corners take part with their distinct edges.
Topology build_topology(int vertex_count, const Triangles& F);

/// Faces sharing at least one vertex with each face (the face itself
/// included), as CSR: ring[ring_begin[f] .. ring_begin[f+1]), sorted.
void face_vertex_rings(const Topology& topo, const Triangles& F, std::vector<int>& ring_begin,
                       std::vector<int>& ring);

/// Unit face normals (zero for degenerate faces), #F by 3, and areas.
void face_normals_areas(const Positions& V, const Triangles& F, Positions& N,
                        Eigen::VectorXd& area);

/// Mean length of the unique edges (0 for an empty mesh).
double mean_edge_length(const Positions& V, const Topology& topo);

}  // namespace fairmesh::detail
