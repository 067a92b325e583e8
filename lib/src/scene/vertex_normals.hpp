#pragma once
// NORMAL streams rebuilt from the faces (private), the library's one place for it:
// - with a hard-edge angle (the mesh-level simplify and improve when
//   SimplifyOptions/ImproveOptions::normals asks for it): flat-shading detection, taking the
//   normal streams out of a primitive before its seams are analysed, rebuilding them afterwards;
// - per smoothing group of the input normals (denoise and fit, whose connectivity stays):
//   normal_groups() + rebuild_normals_per_group().
// Subdivision's limit normals are evaluated by OpenSubdiv, not rebuilt here.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "fairmesh/scene/scene.hpp"
#include "fairmesh/scene/weld.hpp"

namespace fairmesh::detail {

/// Every triangle of every triangulated surface primitive with NORMAL has the
/// same normal at its three corners (within 1 degree; rebuild_normals() shares
/// a vertex between faces within 0.5 degrees), on the side of its
/// geometric normal: a flat-shaded export. False when no primitive has normals.
bool flat_shaded(const Mesh& mesh);

/// The normal streams taken out of the primitives of a mesh.
struct TakenNormals {
  /// Per primitive: the NORMAL stream's header (values cleared), if it had one.
  std::vector<std::optional<AttributeStream>> header;
  /// Per primitive, per morph target: it had NORMAL deltas.
  std::vector<std::vector<bool>> target_had_normal;
  bool tangents_dropped = false;  ///< some primitive had TANGENT (removed too)
};

/// Removes NORMAL and TANGENT (base and morph targets) from the primitives
/// with process[p] set.
TakenNormals take_normals(Mesh& mesh, const std::vector<bool>& process);

/// Rebuilds NORMAL of a triangle primitive from its faces: around every vertex
/// the faces are grouped across edges whose two faces' normals differ by at
/// most angle_deg (at least 0.5 degrees, so coplanar faces share normals);
/// every group after the first gets a copy of the vertex (all streams). Morph
/// targets that had NORMAL deltas get the displaced surface's normals minus
/// the base's.
void rebuild_normals(Primitive& prim, const AttributeStream& header, double angle_deg,
                     const std::vector<bool>& target_had_normal);

/// The normals decision of a mesh-level stage (simplify, improve): with
/// `handling` recompute, or automatic on flat-shaded input, the normals of the
/// primitives the stage processes (surface primitives in `welded`) are taken
/// out into `taken` and the hard-edge angle to rebuild them with is returned
/// (`angle` for recompute, 0 = flat for automatic); nullopt: keep them.
std::optional<double> take_normals_for(Mesh& mesh, const WeldedMesh& welded,
                                       NormalHandling handling, double angle, TakenNormals& taken);

/// rebuild_normals() for every primitive that take_normals() took a NORMAL from.
void rebuild_normals(Mesh& mesh, const TakenNormals& taken, double angle_deg);

/// Smoothing groups of the input NORMALs: corners that share a welded vertex and had the same
/// input normal form one group (across primitives), so smooth seams (UV seams, primitive
/// borders) stay smooth and the input's hard edges stay hard. group[p][v] is -1 where
/// primitive p has no usable NORMAL or the vertex no welded vertex.
struct NormalGroups {
  std::vector<std::vector<int>> group;
  std::size_t count = 0;
};

/// vertex_id(p, v): the welded vertex of vertex v of primitive p, < 0 for none.
using VertexId = std::function<std::int64_t(std::size_t, std::size_t)>;
NormalGroups normal_groups(const Mesh& mesh, const VertexId& vertex_id);
NormalGroups normal_groups(const Mesh& mesh, const WeldedMesh& welded);

/// NORMAL (and TANGENT, rotated with it; handedness kept) of the base and of the morph targets
/// rebuilt from the current positions, area-weighted per group (normal_groups() of the input
/// normals, taken before this call). A degenerate group keeps its input normal. Returns the
/// number of morph targets whose normals were updated.
int rebuild_normals_per_group(Mesh& mesh, const NormalGroups& groups);

}  // namespace fairmesh::detail
