#pragma once
// Subdivision cages from the scene model and refined meshes back into it.
//
// A glTF or OBJ mesh stores a vertex once per distinct attribute combination, so
// positions are duplicated along UV and normal seams and between primitives.
// cage_from_mesh() welds bit-identical positions into one cage vertex (otherwise
// the subdivision surface would tear open at every seam) and turns TEXCOORD_n and
// COLOR_n into face-varying channels, so seams stay seams in the refined UVs.
// refined_mesh() splits the fine mesh back into the source's primitives.
//
// Creases: glTF mesh.extras may carry
//   "fairmesh_creases": {
//     "edges":   [[a, b, sharpness], ...],
//     "corners": [[v, sharpness], ...],
//     "primitive": 0
//   }
// (or an array of such objects, one per primitive). a, b, v are indices into the
// POSITION accessor of that primitive ("primitive" defaults to 0); all copies of a
// position are the same cage vertex, so any copy may be named. Sharpness follows
// OpenSubdiv: 0 smooth, 0..10 semi-sharp, >= 10 infinitely sharp; it may be given
// as the string "inf". Edges must be edges of the welded cage.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fairmesh/algorithms/fair_subdivision.hpp"
#include "fairmesh/algorithms/subdivision.hpp"
#include "fairmesh/scene/scene.hpp"

namespace fairmesh {

struct CageOptions {
  /// Merge bit-identical positions (across all surface primitives of the mesh)
  /// into one cage vertex. Off: every primitive vertex is its own cage vertex.
  bool weld = true;
  /// Carry TEXCOORD_n and COLOR_n as face-varying channels.
  bool face_varying = true;
};

/// A cage built from a Mesh plus the maps back to the source primitives.
struct MeshCage {
  Cage cage;
  /// Per cage face: the source primitive (index into Mesh::primitives) and the
  /// face index inside it.
  std::vector<std::uint32_t> face_primitive;
  std::vector<std::uint32_t> face_source;
  /// Per cage face corner (parallel to cage.face_indices): the primitive-local vertex.
  std::vector<std::uint32_t> corner_vertex;
  /// vertex_map[p][v]: cage vertex of vertex v of primitive p; -1 when the
  /// primitive is not a surface (points, lines) or the vertex is unused.
  std::vector<std::vector<std::int64_t>> vertex_map;
  /// Per cage vertex: one (primitive, local vertex) it came from, where its
  /// vertex-interpolated data (skin weights, morph deltas) is read.
  std::vector<std::uint32_t> vertex_primitive;
  std::vector<std::uint32_t> vertex_source;
  /// Per face-varying channel: the primitives that carry that attribute.
  std::vector<std::vector<std::uint8_t>> channel_present;
  /// Faces left out because welding made them degenerate (a repeated corner).
  std::size_t degenerate_faces = 0;
  std::vector<std::string> warnings;
};

/// Builds the cage of all surface primitives of `mesh`. Throws InputError naming
/// the mesh and primitive for missing or non-3D POSITION, out-of-range indices,
/// NaN/Inf positions, or a mesh without surface faces.
MeshCage cage_from_mesh(const Mesh& mesh, const CageOptions& options = {});

/// Convenience: the cage of a single primitive (same rules as cage_from_mesh).
Cage cage_from_primitive(const Primitive& primitive, const CageOptions& options = {},
                         const std::string& name = {});

/// The crease tags read with `mesh` (Mesh::creases: OBJ `t crease` / `t corner` tags or
/// the glTF mesh.extras "fairmesh_creases" of the mesh, decoded by read_scene()). Throws the
/// InputError io recorded for malformed tags (Mesh::creases_error: naming the file, mesh and
/// problem), so that a file with bad tags fails where they are used, not when it is read.
const CreaseTags& mesh_crease_tags(const Mesh& mesh);

/// Adds the tags to mc.cage (mapped through mc.vertex_map). Throws InputError
/// naming `where` for indices that do not exist or edges the cage does not have.
void apply_crease_tags(MeshCage& mc, const CreaseTags& tags, const std::string& where);

/// The input's hard edges as infinitely sharp creases of mc.cage: the cage edges
/// of two faces whose NORMALs at a shared end differ (split normals: flat
/// shading, hard edges, smoothing-group borders) and whose faces meet at more
/// than `angle_deg` degrees (so a flat-shaded sphere's or cylinder's facets
/// still round off, a box's edges stay sharp). Tagged edges keep their
/// sharpness. Returns the number of creases added; 0 for angle_deg >= 180.
std::size_t add_hard_edge_creases(MeshCage& mc, const Mesh& mesh, double angle_deg);

/// Which positions and normals go into the refined mesh.
struct RefinedMeshOptions {
  /// Use the limit positions, normals and face-varying values (needs
  /// SubdivisionOptions::compute_limit). Ignored when `positions` is given.
  bool limit = false;
  /// Custom fine positions (#fine by 3), e.g. from a global least-squares solve;
  /// null: refined or limit positions. Normals are then recomputed from them.
  const Positions* positions = nullptr;
  /// The #fine by #cage map that vertex data (skin weights, morph deltas) follows;
  /// null: S (or limit_S when `limit`).
  const SparseMatrix* vertex_map = nullptr;
  /// Write triangles (glTF needs them); false keeps the fine quads as polygon
  /// faces (face_sizes), for OBJ / PLY / OFF.
  bool triangulate = true;
  /// Infinitely sharp crease edges split the normals (hard shading along them).
  bool split_normals_at_creases = true;
};

/// Replaces the surface primitives of `source` by the refined ones (same order,
/// material, mode triangles or polygons). Per output primitive: POSITION, NORMAL
/// (recomputed, or the exact limit normals), the face-varying channels that
/// primitive had (TEXCOORD_n, COLOR_n), JOINTS_n / WEIGHTS_n refined through the
/// vertex map (largest weights kept, renormalised), morph-target POSITION and
/// NORMAL deltas refined through the vertex map. TANGENT and other attributes
/// cannot be refined meaningfully and are dropped (listed in `warnings`).
/// Non-surface primitives are kept as they are.
Mesh refined_mesh(const Mesh& source, const MeshCage& mc, const SubdivisionResult& result,
                  const RefinedMeshOptions& options, std::vector<std::string>* warnings = nullptr);

// ---------------------------------------------------------------- one call per mesh

/// Where the fine positions come from.
enum class SubdivisionPositions {
  limit,        ///< OpenSubdiv's limit surface at the fine vertices (exact limit normals)
  refined,      ///< OpenSubdiv's level-K control points
  interpolate,  ///< global least-squares solve through the cage vertices (fair_subdivision.hpp)
  approximate,  ///< global least-squares solve keeping the cage face barycenters
};

struct SubdivideMeshOptions {
  /// Scheme; empty: Loop when every cage face is a triangle, Catmull-Clark otherwise.
  std::optional<SubdivisionScheme> scheme;
  /// Levels, boundary, face-varying and crease rules (its `scheme` is replaced by
  /// the one above; compute_limit is set when `positions` is limit).
  SubdivisionOptions refinement;
  SubdivisionPositions positions = SubdivisionPositions::limit;
  /// interpolate / approximate (its `mode` follows `positions`).
  FairSubdivisionOptions fair;
  CageOptions cage;
  /// Creases keyed on primitive-local POSITION indices (e.g. from glTF extras).
  CreaseTags creases;
  /// Edges where the input's normals are split and the faces meet at more than
  /// this angle (degrees) become infinitely sharp creases (add_hard_edge_creases;
  /// 180: none). A hard edge is the asset's own statement that the edge is sharp:
  /// without it a flat-shaded box subdivides into a ball (interpolate: 48 %
  /// larger than the box). 30 degrees is Blender's auto-smooth default.
  double hard_edge_angle = 30.0;
  /// Output triangles (glTF) or keep the fine polygons (mesh files).
  bool triangulate = true;
};

struct SubdivideMeshReport {
  SubdivisionScheme scheme = SubdivisionScheme::catmark;
  std::size_t cage_vertices = 0, cage_faces = 0, fine_vertices = 0, fine_faces = 0;
  std::size_t output_vertices = 0;    ///< after splitting at UV / normal seams
  std::size_t crease_edges = 0;       ///< cage edges with sharpness > 0 (without the boundary)
  std::size_t hard_edge_creases = 0;  ///< of them, added from the input's hard edges
  /// Bounding-box diagonal of the output over the cage's, minus 1 (a warning above 5 %).
  double diagonal_growth = 0.0;
  std::vector<SubdivisionLevelCounts> levels;
  /// interpolate / approximate only
  std::optional<FairSubdivisionResult> fair;
  double refine_seconds = 0, solve_seconds = 0, rebuild_seconds = 0;
  std::vector<std::string> warnings;
};

/// Subdivides every surface primitive of `mesh` as one welded cage and replaces
/// them with the refined primitives (refined_mesh()). Throws like
/// cage_from_mesh / subdivide / fair_subdivision.
SubdivideMeshReport subdivide_mesh(Mesh& mesh, const SubdivideMeshOptions& options = {},
                                   const Progress& progress = {});

/// Parses "limit", "refined", "interpolate", "approximate"; throws InvalidArgument.
SubdivisionPositions parse_subdivision_positions(const std::string& name);

}  // namespace fairmesh
