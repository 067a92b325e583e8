#pragma once
// Attribute "wedges" of a welded mesh (private, shared by the mesh-level
// simplify and improve): for every corner of every welded face, which
// primitive vertex supplies its attributes. Two corners of one welded vertex
// are on the same side of every seam exactly when they have the same wedge.
//
// Vertices of a primitive that carry bit-identical data (position, every
// attribute, every morph target) are one wedge: exporters that duplicate
// vertices (non-indexed primitives) do not create false seams.

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "fairmesh/core/mesh.hpp"
#include "fairmesh/scene/scene.hpp"
#include "fairmesh/scene/weld.hpp"
#include "scene/vertex_normals.hpp"

namespace fairmesh::detail {

struct WedgeMap {
  /// canonical[p][v]: the first vertex of primitive p with the same data as v.
  std::vector<std::vector<int>> canonical;
  /// Global wedge id = offset[p] + canonical vertex of p.
  std::vector<int> offset;
  /// Per welded face, per TriMesh corner (in fv_range order): wedge id.
  Triangles corner_wedges;
  /// Per welded face, per TriMesh corner: the primitive-local vertex (canonical).
  Triangles corner_local;
  /// Per welded face: the source face's winding is reversed in the TriMesh.
  std::vector<bool> flipped;
  /// Per welded face: its primitive.
  std::vector<int> face_primitive;

  /// (primitive, local vertex) of a wedge id.
  [[nodiscard]] std::pair<int, int> decode(int wedge) const;
};

WedgeMap build_wedges(const Mesh& mesh, const WeldedMesh& welded);

/// Interior edges of the welded mesh whose two faces disagree on the wedge of
/// either end point (UV/normal/color seams and primitive borders), as vertex
/// pairs (a < b).
std::vector<std::array<int, 2>> seam_edges(const WeldedMesh& welded, const WedgeMap& wedges);

/// Vertices on an edge between faces of different primitives.
std::vector<bool> primitive_border_vertices(const WeldedMesh& welded, const WedgeMap& wedges);

/// Vertices created by non-manifold splitting and the vertices they were split
/// from (they must move together or not at all).
std::vector<bool> split_vertices(const WeldedMesh& welded);

/// The shared prologue of the stages that change connectivity or slide vertices along seams
/// (simplify, improve): the welded mesh, its normals taken out where they are to be rebuilt
/// (take_normals_for(), before the wedges, so that normal discontinuities are no seams), the
/// wedges, the welded positions and faces, and the vertices that must stay where they are.
struct SeamedMesh {
  WeldedMesh welded;
  TakenNormals taken;
  std::optional<double> normal_angle;  ///< take_normals_for(): the angle to rebuild with
  WedgeMap wedges;
  Positions V;
  Triangles F;
  /// split_vertices(), and primitive_border_vertices() when the borders are locked
  std::vector<bool> held;
};

/// Welds `mesh` and fills a SeamedMesh; nullopt (and `mesh` unchanged) when it has no
/// triangles.
std::optional<SeamedMesh> seamed_mesh(Mesh& mesh, NormalHandling normals, double normal_angle,
                                      bool lock_border);

}  // namespace fairmesh::detail
