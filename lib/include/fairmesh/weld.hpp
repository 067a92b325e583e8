#pragma once
// Welding: a Mesh's triangle primitives become one TriMesh whose vertices are the
// distinct positions, so processing never opens cracks along UV, normal or
// material seams or along primitive borders. The maps kept here let results flow
// back into every primitive's attribute streams.

#include <cstdint>
#include <vector>

#include "fairmesh/mesh.hpp"
#include "fairmesh/scene.hpp"

namespace fairmesh {

struct WeldOptions {
  /// Positions closer than this (absolute distance) are merged; 0 merges only
  /// bit-identical positions (the safe default for exported assets).
  double tolerance = 0.0;
  /// Merge vertices across the primitives of one mesh (otherwise each primitive
  /// is its own island).
  bool across_primitives = true;
};

/// Where a welded face came from.
struct FaceSource {
  std::uint32_t primitive = 0;  ///< index into Mesh::primitives
  std::uint32_t face = 0;       ///< triangle index within that primitive
  /// the primitive-local vertex index of each corner, in the welded face's order
  std::uint32_t corner[3] = {0, 0, 0};
};

struct WeldStats {
  std::size_t input_vertices = 0;      ///< sum over processed primitives
  std::size_t welded_vertices = 0;     ///< distinct positions
  std::size_t degenerate_faces = 0;    ///< faces with repeated welded corners (dropped)
  std::size_t duplicate_faces = 0;     ///< faces with the same corners as an earlier face (dropped)
  std::size_t nonmanifold_splits = 0;  ///< vertices duplicated so OpenMesh could hold the mesh
  std::size_t isolated_vertices = 0;   ///< welded vertices used by no face
};

struct WeldedMesh {
  TriMesh mesh;
  /// vertex_map[p][v]: TriMesh vertex index of vertex v of primitive p, or -1 for
  /// primitives that are not processed (points, lines).
  std::vector<std::vector<int>> vertex_map;
  /// One entry per TriMesh face.
  std::vector<FaceSource> faces;
  /// For vertices created by non-manifold splitting: the vertex they were split
  /// from (parent[v] == v for ordinary vertices). Split copies start at the same
  /// position; unweld() averages them so they stay coincident.
  std::vector<int> parent;
  WeldStats stats;
};

/// Welds all triangle primitives of `mesh`. Throws InputError for NaN/Inf
/// positions or out-of-range indices.
WeldedMesh weld(const Mesh& mesh, const WeldOptions& options = {});

/// Writes the welded mesh's (possibly moved) positions back into every processed
/// primitive's POSITION stream. Connectivity must be unchanged.
void unweld_positions(const WeldedMesh& welded, Mesh& mesh);

}  // namespace fairmesh
