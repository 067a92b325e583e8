#pragma once
// Subdivision refinement through OpenSubdiv (Far API): a polygonal cage is refined
// uniformly K times and every fine vertex is returned as a fixed linear
// combination of the cage vertices, fine = S * cage (S from Far::StencilTableFactory).
// S, the fine connectivity, the origin of every fine vertex (cage vertex, edge or
// face) and the fine edges lying on cage crease edges are what the global
// least-squares modes (interpolate / approximate) and cage fitting build on
// (METHOD.md §3.3). OpenSubdiv is a private dependency: nothing of it leaks here.
//
// Vocabulary: the cage is level 0, the fine mesh is level K. "Refined" positions
// are the level-K control points of the subdivision surface; "limit" positions are
// the points of the limit surface at the fine vertices (what a renderer converges
// to). Both are linear in the cage.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "fairmesh/core/mesh.hpp"
#include "fairmesh/core/progress.hpp"
#include "fairmesh/scene/scene.hpp"  // infinitely_sharp

namespace fairmesh {

/// Subdivision schemes (OpenSubdiv's Sdc::SchemeType).
enum class SubdivisionScheme {
  loop,      ///< Loop: triangles only, 1 -> 4 triangle split, approximating.
  catmark,   ///< Catmull-Clark: any polygons, every face -> quads, approximating.
  bilinear,  ///< Bilinear: the Catmull-Clark split with linear (midpoint) weights.
};

/// How boundary edges and corners are treated (Sdc::Options::VtxBoundaryInterpolation).
enum class BoundaryInterpolation {
  none,             ///< no boundary interpolation: the limit surface shrinks away from
                    ///< open boundaries (OpenSubdiv's own default).
  edge_only,        ///< boundary edges are sharp creases, corners stay smooth.
  edge_and_corner,  ///< boundary edges are sharp creases and valence-2 boundary
                    ///< vertices are sharp corners (interpolated). fairmesh's default.
};

/// Face-varying (UV) interpolation (Sdc::Options::FVarLinearInterpolation), from
/// smoothest to most linear.
enum class FVarInterpolation {
  none,           ///< smooth everywhere, even along UV seams ("edge only").
  corners_only,   ///< linear at UV corners only.
  corners_plus1,  ///< corners plus vertices joining more than two UV regions
                  ///< ("edge and corner"); the USD default and fairmesh's default.
  corners_plus2,  ///< corners_plus1 plus propagation to adjacent corners.
  boundaries,     ///< linear along all UV seams and boundaries ("always sharp").
  all,            ///< bilinear everywhere: UVs follow the faces' bilinear parametrisation.
};

/// How semi-sharp crease values decay per level (Sdc::Options::CreasingMethod).
enum class CreaseMethod {
  uniform,  ///< sharpness - 1 per level (RenderMan / Catmark rule).
  chaikin,  ///< Chaikin smoothing of sharpness along crease chains.
};

/// Catmull-Clark weights next to triangles (Sdc::Options::TriangleSubdivision).
enum class TriangleSubdivision {
  catmark,  ///< the standard Catmull-Clark face rule.
  smooth,   ///< the "smooth triangle" rule (rounder surfaces around triangles).
};

/// How fine quads (and level-0 n-gons) are split into triangles.
enum class QuadSplit {
  fixed_diagonal,     ///< corner 0 to corner 2 of every quad; for Catmull-Clark children
                      ///< this joins the corner-side vertex to the parent's face point,
                      ///< the same pattern everywhere (positions play no part).
  shortest_diagonal,  ///< the shorter diagonal in the output positions.
};

/// A semi-sharp or sharp edge crease between two cage vertices (the cage must have
/// that edge). Sharpness 0 is smooth, 0 < s < 10 semi-sharp (roughly: sharp for s
/// levels, then smooth), >= 10 (`infinitely_sharp`) an exact crease.
struct CreaseEdge {
  std::uint32_t v0 = 0;
  std::uint32_t v1 = 0;
  double sharpness = infinitely_sharp;
};

/// A sharp vertex (corner) of the cage; same sharpness scale as CreaseEdge.
struct CreaseCorner {
  std::uint32_t vertex = 0;
  double sharpness = infinitely_sharp;
};

/// A face-varying channel (UVs, colours, ...): values shared between face corners
/// through per-corner indices, so seams are expressed by corners of one vertex
/// pointing at different values.
struct FaceVaryingChannel {
  std::string name;        ///< e.g. "TEXCOORD_0" (informational, used in messages)
  Eigen::MatrixXd values;  ///< #values by d (d = 2 for UVs)
  /// One index into `values` per face corner, in the order of Cage::face_indices.
  std::vector<std::uint32_t> indices;
};

/// A polygonal control mesh, independent of any file format. Faces are listed by
/// their corner counts and concatenated corner indices (triangles, quads, n-gons,
/// mixed), counter-clockwise seen from outside.
struct Cage {
  std::string name;                              ///< used in error messages
  Positions positions;                           ///< #V by 3
  std::vector<std::uint32_t> face_sizes;         ///< #F corner counts (each >= 3)
  std::vector<std::uint32_t> face_indices;       ///< sum(face_sizes) vertex indices
  std::vector<CreaseEdge> creases;               ///< optional edge sharpness
  std::vector<CreaseCorner> corners;             ///< optional vertex sharpness
  std::vector<FaceVaryingChannel> face_varying;  ///< optional UV / colour channels

  [[nodiscard]] std::size_t vertex_count() const {
    return static_cast<std::size_t>(positions.rows());
  }
  [[nodiscard]] std::size_t face_count() const { return face_sizes.size(); }
};

struct SubdivisionOptions {
  SubdivisionScheme scheme = SubdivisionScheme::catmark;
  /// Uniform refinement levels K (0..10). Each level multiplies the face count by ~4.
  int levels = 2;
  BoundaryInterpolation boundary = BoundaryInterpolation::edge_and_corner;
  FVarInterpolation face_varying = FVarInterpolation::corners_plus1;
  CreaseMethod crease_method = CreaseMethod::uniform;
  /// Catmull-Clark only (ignored by loop / bilinear).
  TriangleSubdivision triangle_subdivision = TriangleSubdivision::catmark;
  /// Also compute limit positions, limit normals, their stencil matrix and limit
  /// face-varying values.
  bool compute_limit = false;
  /// Refuse refinements whose fine level would exceed this many faces (memory guard).
  std::size_t max_fine_faces = std::size_t{1} << 26;
  QuadSplit quad_split = QuadSplit::fixed_diagonal;
};

/// Sizes of one refinement level (index 0 is the cage).
struct SubdivisionLevelCounts {
  std::size_t vertices = 0;
  std::size_t edges = 0;
  std::size_t faces = 0;
};

/// What a fine vertex was created from.
enum class FineOrigin : std::uint8_t {
  cage_vertex,  ///< the image of a cage vertex (origin_index = cage vertex)
  cage_edge,    ///< lies on a cage edge (origin_index = cage edge, see cage_edges)
  cage_face,    ///< lies inside a cage face (origin_index = cage face)
};

/// A refined face-varying channel.
struct RefinedFaceVaryingChannel {
  std::string name;
  Eigen::MatrixXd values;        ///< #fine values by d (refined)
  Eigen::MatrixXd limit_values;  ///< #fine values by d (limit; empty unless compute_limit)
  /// One index into `values` per fine face corner, parallel to SubdivisionResult::face_indices.
  std::vector<std::uint32_t> indices;
};

struct SubdivisionResult {
  // ---- fine mesh (level K)
  Positions positions;                      ///< #fine by 3 refined positions (= S * cage)
  std::vector<std::uint32_t> face_sizes;    ///< fine faces: quads (catmark, bilinear) or
                                            ///< triangles (loop); n-gons only when K = 0
  std::vector<std::uint32_t> face_indices;  ///< concatenated corners of the fine faces
  std::vector<std::uint32_t> face_parent;   ///< #fine faces: the cage face each lies in
  /// Fine faces split into triangles (options.quad_split): 3 vertex indices each.
  std::vector<std::uint32_t> triangles;
  /// For every triangle corner, the fine face corner it is (an index into
  /// face_indices), so per-corner data such as UV indices follows the triangles.
  std::vector<std::uint32_t> triangle_corners;
  /// #fine edges by 2 vertex indices.
  std::vector<std::array<std::uint32_t, 2>> edges;
  /// Per fine edge: the cage edge it lies on, or -1 when it lies inside a cage face.
  std::vector<std::int32_t> edge_cage_edge;
  /// Fine edges (indices into `edges`) lying on cage edges with sharpness > 0: the
  /// feature lines to constrain in a global solve. This includes the boundary
  /// (OpenSubdiv sharpens boundary edges in every boundary mode; see
  /// cage_edge_boundary to tell them apart).
  std::vector<std::uint32_t> crease_edges;
  /// Per fine vertex: on the mesh boundary (1) or not (0).
  std::vector<std::uint8_t> boundary_vertices;
  /// Per fine vertex: what it was created from, and the index of that cage element.
  std::vector<FineOrigin> vertex_origin;
  std::vector<std::uint32_t> vertex_origin_index;

  // ---- the cage as OpenSubdiv sees it
  /// #cage edges by 2 vertex indices (OpenSubdiv's level-0 edge numbering).
  std::vector<std::array<std::uint32_t, 2>> cage_edges;
  /// Per cage edge: its sharpness as OpenSubdiv applies it (0 smooth, >= 10
  /// infinitely sharp; boundary edges are always infinitely sharp).
  std::vector<double> cage_edge_sharpness;
  /// Per cage edge: 1 if it is a boundary edge (one incident face).
  std::vector<std::uint8_t> cage_edge_boundary;
  /// Per cage vertex: its sharpness as OpenSubdiv applies it (explicit corners;
  /// with edge_and_corner also the boundary vertices of a single face).
  std::vector<double> cage_vertex_sharpness;
  /// control_vertices[i]: the fine vertex that is the image of cage vertex i.
  std::vector<std::uint32_t> control_vertices;

  // ---- linear maps
  /// #fine by #cage, rows sum to 1: positions = S * cage.positions. Every other
  /// vertex-interpolated quantity (morph deltas, skin weights, ...) refines the same way.
  SparseMatrix S;
  /// Limit surface at the fine vertices (compute_limit): #fine by 3 positions,
  /// #fine by 3 unit normals, and the #fine by #cage map limit_positions = limit_S * cage.
  Positions limit_positions;
  Positions limit_normals;
  SparseMatrix limit_S;
  /// The refinement one level at a time, for solvers that work on the hierarchy
  /// (SolverBackend::multigrid): level_refinement[l] is #V_{l+1} by #V_l (level 0
  /// = the cage, so S = level_refinement[K-1] * ... * level_refinement[0]), and
  /// level_vertex_child[l][v] is the level-(l+1) vertex that vertex v of level l
  /// becomes. K entries each (none for K = 0).
  std::vector<SparseMatrix> level_refinement;
  std::vector<std::vector<std::uint32_t>> level_vertex_child;

  // ---- attributes and bookkeeping
  std::vector<RefinedFaceVaryingChannel> face_varying;  ///< one per cage channel
  std::vector<SubdivisionLevelCounts> levels;           ///< K + 1 entries
  std::vector<std::string> warnings;
};

/// Refines `cage` with OpenSubdiv. Throws InvalidArgument for bad options or a cage
/// that breaks a precondition (index out of range, face with < 3 corners or a
/// repeated corner, crease on a missing edge, non-triangle face with loop, NaN
/// positions, too many fine faces), ProcessingError when OpenSubdiv rejects the
/// topology, Cancelled through `progress`.
SubdivisionResult subdivide(const Cage& cage, const SubdivisionOptions& options = {},
                            const Progress& progress = {});

/// Splits polygons into triangles: quads by `rule` (shortest_diagonal measures in
/// `positions`, #V by 3), n-gons as fans from corner 0. Returns 3 vertex indices per
/// triangle; `corners`, when given, receives the face-corner index of every triangle
/// corner.
std::vector<std::uint32_t> triangulate_faces(const std::vector<std::uint32_t>& face_sizes,
                                             const std::vector<std::uint32_t>& face_indices,
                                             const Positions& positions, QuadSplit rule,
                                             std::vector<std::uint32_t>* corners = nullptr);

/// Parses scheme / boundary / face-varying names as used on the command line
/// ("loop", "catmark" or "catmull-clark", "bilinear"; "none", "edge-only",
/// "edge-and-corner"; "none", "corners-only", "corners-plus1", "corners-plus2",
/// "boundaries", "all"). Throws InvalidArgument naming the accepted values.
SubdivisionScheme parse_subdivision_scheme(const std::string& name);
BoundaryInterpolation parse_boundary_interpolation(const std::string& name);
FVarInterpolation parse_fvar_interpolation(const std::string& name);

}  // namespace fairmesh
