#pragma once
// Private helpers of the simplify/improve stages.

#include <array>
#include <cstdint>
#include <vector>

#include "fairmesh/core/mesh.hpp"

namespace fairmesh::detail {

/// An undirected edge of a triangle list with the faces using it.
struct Edge {
  std::array<int, 2> v{-1, -1};  ///< a < b
  int faces_begin = 0;           ///< first entry in MeshEdges::edge_faces
  int face_count = 0;            ///< 1: boundary, 2: interior, more: non-manifold
};

struct MeshEdges {
  int vertex_count = 0;
  std::vector<Edge> edges;      ///< sorted by (a, b)
  std::vector<int> edge_faces;  ///< faces of each edge, in face order
};

/// Edges of F (any connectivity, non-manifold allowed).
MeshEdges mesh_edges(int vertex_count, const Triangles& F);

}  // namespace fairmesh::detail
