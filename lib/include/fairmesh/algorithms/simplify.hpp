#pragma once
// Simplification by quadric-error halfedge collapse (Garland & Heckbert 1997) on
// OpenMesh's Decimater, attribute aware: a mesh made of glTF primitives with UV,
// normal and material seams keeps every seam, every surviving vertex keeps its own
// attribute values (halfedge collapse never moves or blends a vertex), and morph
// targets keep the displacements of the surviving vertices.
//
// Two levels:
//   - simplify(Mesh&, ...): welds the primitives, decimates, and rebuilds every
//     primitive's vertex streams from the surviving original vertices.
//   - simplify(V, F, ...): positions + triangles with optional per-corner
//     attribute ids ("wedges") and vertex locks; returns the kept vertices and the
//     new faces, each corner tagged with its wedge.
//
// Seams. Two corners of the same vertex belong to the same wedge when they carry
// the same attribute values (same primitive, same UVs, normals, ...). An edge
// whose two faces disagree on the wedge of either end is a seam edge; mesh
// boundary edges are treated the same way when borders are not locked. A vertex
// on exactly one seam curve (two seam edges) may collapse only along that curve,
// so it never merges across it; seam end points and junctions are locked.

#include <cstddef>
#include <string>
#include <vector>

#include "fairmesh/core/mesh.hpp"
#include "fairmesh/core/progress.hpp"
#include "fairmesh/scene/scene.hpp"

namespace fairmesh {

/// What the decimation aims for.
enum class SimplifyTarget {
  ratio,  ///< keep SimplifyOptions::ratio of the faces
  faces,  ///< reach SimplifyOptions::faces faces
  error,  ///< collapse as long as the geometric error stays below SimplifyOptions::max_error
};

struct SimplifyOptions {
  SimplifyTarget target = SimplifyTarget::ratio;
  /// target ratio: share of the input faces to keep, 0 < ratio <= 1.
  double ratio = 0.5;
  /// target faces: number of faces to reach (>= 1; at most the input count).
  std::size_t faces = 0;
  /// target error: largest distance of a removed vertex to the simplified
  /// surface, relative to the bounding-box diagonal (> 0). Enforced per collapse
  /// on the removed original vertices (OpenMesh's ModHausdorffT); the reported
  /// two-sided Hausdorff distance is measured on surface samples and can be
  /// slightly larger.
  double max_error = 0.01;
  /// Distance cap of the ratio and faces targets, relative to the mesh's own
  /// bounding-box diagonal (0 = no cap; gltfpack's default is 0.01 too). The
  /// face count is then a target that stops at the cap: when the finished
  /// result (decimation and every post-pass) is measured further than this from
  /// the input (two-sided Hausdorff on vertices, edge midpoints, centroids and
  /// random samples) or turns faces over (SimplifyReport::folds), it is redone
  /// with more faces, searching the face count between the target and the
  /// input's for the smallest one within the cap (a few attempts). The error
  /// target holds max_error the same way (fewer collapses until the measured
  /// distance is within it and nothing is folded) and ignores this cap. Both
  /// measure whatever measure_error says, and both guard every collapse
  /// against turning a surviving face against the normal it had in the input
  /// (so folds rarely cost faces: a 52k-face scan at 10 % folded 3 faces
  /// without the guard, which made the search keep 5x the faces).
  double max_distance = 0.01;
  /// Lock mesh boundaries and the boundaries between primitives (no vertex on
  /// them is removed). Off: they are simplified like seams (collapses only along
  /// the boundary curve, with boundary-preserving quadrics).
  bool lock_border = true;
  /// Keep attribute seams (UV, normal, color, material): seam vertices collapse
  /// only along their seam. Off: seams are ignored and corners take the
  /// attributes of the surviving vertex's first wedge.
  bool preserve_seams = true;
  /// Largest change of a face normal caused by one collapse, degrees (0, 180].
  /// Guards against fold-overs (OpenMesh's ModNormalFlippingT).
  double max_normal_deviation = 60.0;
  /// Reject collapses that create a triangle whose smallest angle is below this
  /// (degrees, 0 = off) unless the worst triangle around the collapse improves.
  double min_angle = 0.0;
  /// Reject collapses that raise a vertex's valence above this (0 = off, else
  /// >= 6) or leave an interior vertex with valence 3. Prevents the large fans
  /// quadric simplification builds on flat regions, which no vertex placement
  /// can turn into good triangles (see improve.hpp).
  int max_valence = 0;
  /// Edge-flip post-pass, degrees (0 = off): an interior edge whose two faces'
  /// normals differ by at most this is flipped when the flip raises the smaller
  /// of the two faces' smallest angles (a Delaunay-like pass). Quadric
  /// simplification triangulates CAD faces with long thin triangles whose
  /// connectivity no vertex placement (improve) can fix. Edges sharper than
  /// this are never flipped (1 keeps to flat regions; up to 30 also reaches
  /// the faces of coarse cylinders and cones while a crease of a CAD model,
  /// usually above 30, stays). Borders, seams, group boundaries and flips that
  /// would lower a valence below 3, raise one above max_valence (when set), fold
  /// a face or move the surface too far (flip_tolerance, flip_error_growth) are
  /// skipped.
  double flip_angle = 0.0;
  /// How far the flips may move the surface, relative to the bounding-box
  /// diagonal: one flip moves it by the distance between the quad's diagonals,
  /// and chains of flips add up (every face carries the sum of the flips that
  /// made it), so the result stays this close to the decimated surface.
  double flip_tolerance = 1e-6;
  /// Error-driven bound of the flips (0 = off, only flip_tolerance): a flip is
  /// also done while the estimated distance of its two new faces to the input
  /// stays within this multiple of the decimation's own error. Every face's
  /// distance is estimated before flipping (from the input vertices whose
  /// closest point lies on it and from its centroid and edge midpoints) and
  /// grows by the motion of each flip that remakes it. 1 lets flips reach
  /// curved faces (cylinders, fillets) wherever the local error is below the
  /// decimation's peak, keeping the two-sided distance to the input about
  /// where the decimation left it.
  double flip_error_growth = 0.0;
  /// Crease refinement after the decimation (off by default; for CAD meshes).
  /// Quadric simplification spaces the vertices of a sharp crease by its
  /// collapse order, so a narrow strip between two creases (a chamfer, a thin
  /// face) ends up spanned by long triangles whose corners all lie on creases,
  /// which no vertex placement (improve) can repair. On: a crease edge longer
  /// than crease_aspect times the height of one of its two triangles is split
  /// at an input vertex of the input's crease chain between its ends (so every
  /// crease vertex stays an input vertex exactly on the crease), when that does
  /// not lower the pair's smallest angle and the four new faces stay within the
  /// decimation's own estimated error (see flip_error_growth); the flip pass
  /// (flip_angle, flip_error_growth; flat flips when off) runs between split
  /// rounds. Then the decimation continues back to the target face count, each
  /// collapse kept within that error estimate, with crease corners and ends
  /// locked and crease-chain vertices collapsing only along their crease and
  /// only where the merged crease edge stays within crease_aspect of the
  /// triangles beside it (crease vertices thin out where they are denser than
  /// the strips need). Seams follow the rules above (a split vertex takes, on
  /// each side of the crease, its attribute values of that side); borders are
  /// never split. Scans (no sharp crease chains) are left as they are. With
  /// the error target the splits are done and not compensated.
  bool crease_refine = false;
  /// Dihedral angle (degrees, (0, 180)) above which an input edge is a crease
  /// for crease_refine.
  double crease_angle = 45.0;
  /// crease_refine splits a crease edge longer than this times the height of
  /// an adjacent triangle over it (> 1; 2 stops at about right-angled strip
  /// triangles).
  double crease_aspect = 2.0;
  /// Weight of the boundary/seam planes added to the quadrics (Garland &
  /// Heckbert's boundary preservation), relative to the face planes.
  double seam_quadric_weight = 1.0;
  /// NORMAL streams of the mesh-level simplify() (see NormalHandling): keep =
  /// a normal discontinuity is a seam like a UV seam (collapses only along
  /// it); recompute = normals do not constrain the decimation and are rebuilt
  /// from the simplified faces; automatic = recompute flat-shaded input (where
  /// every edge is a normal seam and nothing could collapse) as flat.
  NormalHandling normals = NormalHandling::automatic;
  /// normals = recompute: dihedral angle (degrees, [0, 180]) above which the
  /// two faces of an edge get separate normals (0 = flat shading, 180 =
  /// smooth everywhere). automatic recomputes flat input as flat.
  double normal_angle = 30.0;
  /// Remeshing after the decimation (and crease_refine), iterations (0 = off,
  /// e.g. 5): the decimated mesh is remeshed toward edges of one length at the
  /// same face count (Botsch & Kobbelt's incremental remeshing: split edges
  /// longer than 4/3 of it, collapse those shorter than 4/5, flip toward
  /// valence 6 (4 on crease chains), relax every free vertex tangentially),
  /// with every vertex still an input vertex: a split inserts the unused input
  /// vertex nearest the edge's middle (on a crease, one of the input crease
  /// chain between its ends), the relaxation moves a vertex to the unused input
  /// vertex nearest its one-ring's centroid, and collapses are halfedge
  /// collapses with the rules above. Every operation keeps its new faces
  /// within the decimation's own estimated error of the input (see
  /// flip_error_growth) and folds no face beyond max_normal_deviation; seams,
  /// borders, locks and crease corners are never touched. Quadric
  /// simplification leaves CAD surfaces with long anisotropic triangles and
  /// crease vertices spaced by its collapse order, which no vertex placement
  /// (improve) can turn into well-shaped ones; this redistributes the vertices
  /// within the same error. With the error target, the face count the
  /// decimation reached is kept.
  int remesh_iterations = 0;
  /// How far the remeshing may move the surface: the multiple of the
  /// decimation's own estimated error (> 0) its faces must stay within, both
  /// ways. 1 keeps the distance where the decimation left it; more trades
  /// distance for rounder triangles where the bound binds (curved CAD faces,
  /// which quadric simplification triangulates anisotropically because that
  /// approximates them best).
  double remesh_error_growth = 1.0;
  /// Measure the two-sided Hausdorff distance of the result to the input
  /// (surface sampling; costs about as much as the decimation). The distance
  /// cap (max_distance > 0 with the ratio or faces target) and the error
  /// target measure anyway.
  bool measure_error = true;
};

struct SimplifyReport {
  std::size_t input_vertices = 0, input_faces = 0;    ///< welded counts before
  std::size_t output_vertices = 0, output_faces = 0;  ///< welded counts after
  std::size_t target_faces = 0;  ///< the face count aimed for (0 for the error target)
  bool target_reached = true;    ///< false when locks, guards or the distance cap stopped it early
  /// The distance cap (max_distance) or the error target's measured bound
  /// (max_error) made the search keep more faces than the first decimation
  /// reached.
  bool distance_limited = false;
  /// Faces of the result turned over against the input: the input's normal at
  /// the closest point of most of the face's samples (centroid and the points
  /// half way to its corners) and the normal of the input face it descends from
  /// both point against it; -1 when not measured.
  long long folds = -1;
  /// Complete simplifications run (1 without a search; see max_distance).
  std::size_t attempts = 1;
  std::size_t collapses = 0;  ///< halfedge collapses performed
  std::size_t flips = 0;      ///< edge flips of the post-pass (flip_angle)
  /// crease_refine: crease edges split, and collapses done afterwards to get back
  /// to the target (also counted in collapses), flat flips between the splits
  /// (not counted in flips).
  std::size_t crease_splits = 0, crease_collapses = 0, crease_flips = 0;
  /// remesh_iterations: splits, collapses, flips and vertex moves of the remeshing.
  std::size_t remesh_splits = 0, remesh_collapses = 0, remesh_flips = 0, remesh_moves = 0;
  /// Surface motion allowed to the flips (absolute; 0 when flip_angle is off).
  double flip_bound = 0;
  /// The decimation's own error estimated before the flips (absolute; the
  /// largest per-face estimate, see flip_error_growth; -1 when not measured).
  double decimation_error = -1;
  std::size_t locked_vertices =
      0;  ///< vertices that could not be removed (borders, seam junctions, user locks)
  std::size_t seam_edges = 0;  ///< attribute seam edges of the input
  /// Two-sided Hausdorff distance between input and result (absolute, and over
  /// the input's bounding-box diagonal); -1 when not measured.
  double hausdorff = -1, hausdorff_relative = -1;
  /// Root-mean-square two-sided surface distance (absolute, relative); -1 when not measured.
  double rms = -1, rms_relative = -1;
  double diagonal = 0;  ///< bounding-box diagonal of the input
  double seconds = 0;   ///< wall time of the decimation (without measuring)
  /// The mesh-level simplify() rebuilt the normals (SimplifyNormals), and with
  /// which hard-edge angle (degrees; 0 = flat).
  bool normals_recomputed = false;
  double normal_angle = 0;
  std::vector<std::string> warnings;
};

/// Constraints of the low-level simplify().
struct SimplifyConstraints {
  /// Attribute id of every face corner, #F by 3 (empty: no attributes, no seams).
  /// Two corners of one vertex with equal ids share attribute values. Ids need
  /// only be unique per vertex (e.g. a global index of the source vertex).
  Triangles corner_wedges;
  /// Vertices that must not be removed (#V, or empty).
  std::vector<bool> locked;
  /// Group of every face (#F, or empty), e.g. its material or primitive. Edges
  /// between faces of different groups are always treated as seams, even with
  /// preserve_seams off, so corners never take attributes across groups.
  std::vector<int> face_groups;
};

struct SimplifyResult {
  /// The kept vertices (at their input positions), #V' by 3.
  Positions V;
  /// Faces over V, #F' by 3 (the input's orientation).
  Triangles F;
  /// vertex_origin[i]: the input vertex that row i of V is.
  std::vector<int> vertex_origin;
  /// face_origin[f]: the input face that face f descends from (its material,
  /// primitive, ...).
  std::vector<int> face_origin;
  /// Attribute id of every corner of F, #F' by 3: the input corner id whose
  /// attribute values the corner carries (empty when no wedges were given).
  Triangles corner_wedges;
  SimplifyReport report;
};

/// Simplifies a triangle mesh given as positions (#V by 3) and faces (#F by 3).
/// Faces OpenMesh cannot hold (non-manifold) are kept untouched and their
/// vertices locked. Throws InvalidArgument for bad options or inconsistent
/// constraint sizes.
SimplifyResult simplify(const Positions& V, const Triangles& F, const SimplifyOptions& options = {},
                        const SimplifyConstraints& constraints = {}, const Progress& progress = {});

/// Simplifies every triangle primitive of `mesh` together (welded, so no crack
/// opens between primitives), rebuilding each primitive's vertex streams and
/// morph targets from the surviving vertices. Polygon faces are triangulated;
/// point and line primitives are left untouched. Throws InvalidArgument for bad
/// options, InputError for an unusable mesh.
SimplifyReport simplify(Mesh& mesh, const SimplifyOptions& options = {},
                        const Progress& progress = {});

/// Checks the options (ranges, target values); throws InvalidArgument naming the
/// bad field. Called by both simplify() overloads.
void validate(const SimplifyOptions& options);

}  // namespace fairmesh
