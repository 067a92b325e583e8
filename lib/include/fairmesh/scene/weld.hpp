#pragma once
// Welding: a Mesh's triangle primitives become one TriMesh whose vertices are the
// distinct positions, so processing never opens cracks along UV, normal or
// material seams or along primitive borders. The maps kept here let results flow
// back into every primitive's attribute streams.

#include <cstdint>
#include <vector>

#include "fairmesh/core/mesh.hpp"
#include "fairmesh/scene/scene.hpp"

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
  std::uint32_t face = 0;       ///< face (triangle or polygon) index within that primitive
  /// Triangle of that face's fan triangulation: corners (0, fan+1, fan+2) of the
  /// face; 0 for triangles.
  std::uint32_t fan = 0;
  /// The primitive-local vertex index of each corner, in the welded face's order.
  std::uint32_t corner[3] = {0, 0, 0};
  /// The welded face lists the corners in reverse order: its orientation was
  /// flipped so that OpenMesh could attach it to an inconsistently oriented
  /// neighbour.
  bool flipped = false;
};

struct WeldStats {
  /// Sum of the vertex counts of the processed primitives.
  std::size_t input_vertices = 0;
  /// Faces (triangles or polygons) of the processed primitives.
  std::size_t input_faces = 0;
  /// Faces with more than 3 corners, fan-triangulated.
  std::size_t triangulated_polygons = 0;
  /// Distinct positions (before non-manifold splits).
  std::size_t welded_vertices = 0;
  /// Triangles with repeated welded corners (dropped).
  std::size_t degenerate_faces = 0;
  /// Triangles with the same three welded corners as an earlier one, in either
  /// orientation (dropped).
  std::size_t duplicate_faces = 0;
  /// Triangles added with reversed orientation (see FaceSource::flipped).
  std::size_t flipped_faces = 0;
  /// Vertices duplicated so OpenMesh could hold the mesh.
  std::size_t nonmanifold_splits = 0;
  /// Welded vertices used by no face (kept).
  std::size_t isolated_vertices = 0;
};

struct WeldedMesh {
  /// Vertices 0..welded_vertices-1 are the distinct positions in order of first
  /// appearance (primitive by primitive, vertex by vertex); split copies follow.
  TriMesh mesh;
  /// vertex_map[p][v]: TriMesh vertex index of vertex v of primitive p (never a
  /// split copy), or -1 for every vertex of primitives that are not processed
  /// (points, lines, primitives without POSITION).
  std::vector<std::vector<int>> vertex_map;
  /// One entry per TriMesh face (TriMesh face i <-> faces[i]).
  std::vector<FaceSource> faces;
  /// For vertices created by non-manifold splitting: the vertex they were split
  /// from (parent[v] == v for ordinary vertices). Split copies start at the same
  /// position; unweld_positions() averages them so they stay coincident.
  std::vector<int> parent;
  /// The options the mesh was welded with.
  WeldOptions options;
  /// Only with a tolerance: the welded positions before processing, so that
  /// unweld_positions() moves merged vertices by their welded vertex's
  /// displacement instead of snapping them together. #V by 3, row-major.
  std::vector<double> rest_positions;
  WeldStats stats;
};

/// Welds all triangle primitives of `mesh` (polygons are fan-triangulated) into
/// one TriMesh. Degenerate and duplicate triangles are dropped and counted;
/// non-manifold configurations (an edge with more than two faces, vertices where
/// several fans meet, inconsistent orientation) are kept by flipping a face or
/// duplicating vertices (see WeldedMesh::parent), so no face is lost otherwise.
/// OpenMesh's error stream is muted while faces are added (not thread-safe with
/// other OpenMesh users that log at the same time).
/// Throws InputError for NaN/Inf positions or out-of-range indices, and
/// InvalidArgument for a negative or too small tolerance.
WeldedMesh weld(const Mesh& mesh, const WeldOptions& options = {});

/// Writes the welded mesh's (possibly moved) positions back into every processed
/// primitive's POSITION stream: every vertex gets the average position of its
/// welded vertex and that vertex's split copies (so seams and non-manifold splits
/// stay coincident). With a weld tolerance, vertices move by their welded
/// vertex's displacement instead. Connectivity must be unchanged; throws
/// InvalidArgument if `mesh` does not match `welded`.
void unweld_positions(const WeldedMesh& welded, Mesh& mesh);

}  // namespace fairmesh
