#pragma once
// Improving the triangles of a simplified mesh (METHOD.md §3, application 2):
// the connectivity is kept, the vertex positions come from ONE global solve
//
//   min  sum_i |L_u(x)_i - delta_i|^2  +  sum_i mu^2 |x_i - v_i|^2  (+ barycenter rows)
//
// with L_u the uniform Laplacian (it pulls every vertex to its one-ring centroid,
// which makes triangles regular) and delta the shape-keeping Laplacian targets
// of the input (Nealen et al. 2006: its cotangent Laplacian, whose tangential part
// vanishes). Curve vertices (mesh boundaries, sharp creases, attribute seams) get
// one-dimensional rows along their curve and slide only along it; curve end
// points and corners are pinned. The result is projected back onto a reference
// surface (the original dense mesh, or the input itself), curve vertices onto
// the input's curve polylines, so the approximation error does not grow.
// Faces that would flip or degenerate are repaired by raising the positional
// weights of their vertices and re-solving with the same symbolic factorization
// (Optimizer::update_weights), and finally by restoring their input positions.
//
// Two levels: improve(V, F, ...) on positions + triangles, and improve(Mesh&, ...)
// on a scene mesh (welded primitives; UVs, colors, morph-target displacements
// re-evaluated where vertices moved, respecting seams; normals and tangents
// interpolated the same way and renormalised).

#include <array>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "fairmesh/core/mesh.hpp"
#include "fairmesh/core/progress.hpp"
#include "fairmesh/scene/scene.hpp"
#include "fairmesh/solve/solver.hpp"

namespace fairmesh {

class ClosestPointTree;

/// A surface improve() projects onto and measures its error against: typically
/// the original dense mesh before simplification. Built once (an AABB tree over
/// its triangles) and reusable by any number of improve() calls, also
/// concurrently.
class ReferenceSurface {
 public:
  /// V: #V by 3 positions, F: #F by 3 triangles. Throws InvalidArgument when F
  /// is empty, an index is out of range or a position is not finite.
  ReferenceSurface(Positions V, Triangles F);
  [[nodiscard]] const Positions& positions() const { return V_; }
  [[nodiscard]] const Triangles& triangles() const { return F_; }
  [[nodiscard]] const ClosestPointTree& tree() const { return *tree_; }
  /// Bounding-box diagonal of the used vertices.
  [[nodiscard]] double diagonal() const { return diagonal_; }

 private:
  Positions V_;
  Triangles F_;
  std::shared_ptr<const ClosestPointTree> tree_;
  double diagonal_ = 0;
};

/// Right-hand side of the uniform Laplacian rows (what keeps the shape).
enum class ShapeTargets {
  /// delta = the input's cotangent Laplacian (row-normalised, clamped), Nealen
  /// et al. 2006: it has (almost) no tangential part, so triangles regularise
  /// while the curvature normal is kept.
  cotangent,
  /// delta = the normal component of the input's uniform Laplacian (normals
  /// area weighted): the same idea without cotangents.
  uniform_normal,
  /// delta = 0: plain least-squares fairing held by the fidelity rows only
  /// (shrinks; for comparison).
  zero,
};

/// Where the solved vertices are projected afterwards.
enum class Projection {
  none,     ///< keep the solve's positions
  project,  ///< closest points on the reference (or the input when there is none)
  /// project, then solve again with the projected points as positional targets
  /// (same factorization) and project once more
  project_and_resolve,
};

struct ImproveOptions {
  /// Laplacian targets. uniform_normal (the default, also of the `improve`
  /// stage) kept volume and triangle quality best on the test fixtures.
  ShapeTargets shape = ShapeTargets::uniform_normal;
  /// mu: weight of the positional rows pulling every moving vertex toward its
  /// input position (dimensionless, relative to the Laplacian rows). Smaller:
  /// more regular triangles, more tangential sliding. > 0 (or barycenter > 0).
  double fidelity = 0.1;
  /// How much of the input's vertex density the fairness rows keep, in [0, 1]:
  /// 0 is the uniform Laplacian (equal edge lengths everywhere); 1 weights
  /// w_ij = 1 / (h_i + h_j) with h a smoothed local edge length of the input,
  /// so vertices stay denser where the simplifier kept more of them (curved
  /// regions), which keeps the approximation error low while triangle shapes
  /// still regularise.
  double density = 1.0;
  /// Smoothing passes applied to the local edge length h (more: smoother density).
  int density_smoothing = 2;
  /// lambda: weight of face barycenter rows (0 = none).
  double barycenter = 0.0;
  /// mu of the curve vertices (boundaries, creases, seams), which slide along
  /// their curve.
  double curve_fidelity = 0.1;
  /// Creases: edges whose faces' normals differ by more than this (degrees)
  /// are sharp features (0 = no crease detection). With a reference, only
  /// where the reference is sharp too: its mean normals a tenth of the way
  /// into the edge's two faces must differ by as much (smooth bends of a
  /// coarse mesh of an organic surface are not creases).
  double feature_angle = 45.0;
  /// Connected crease chains with fewer edges than this are ignored (sharp
  /// dihedral angles of a coarse mesh of a bumpy surface are not features).
  int min_crease_edges = 4;
  /// A curve vertex where its curve turns by more than this (degrees) is a
  /// corner and stays pinned.
  double corner_angle = 30.0;
  /// Pin boundary vertices (and, at the mesh level, primitive boundaries).
  /// Off: they slide along the boundary curve.
  bool lock_border = true;
  /// Curve vertices slide along their curve; off: they are pinned.
  bool slide_curves = true;
  Projection projection = Projection::project;
  /// Error control (needs a projection). With a reference, the largest
  /// two-sided distance between the result and the reference may not exceed
  /// max_error_growth times the same distance of the input (0 = no control).
  /// Both are sampled at the vertices of both surfaces and on an even
  /// barycentric grid (edge midpoints included) plus the centroid of every face
  /// of both, spaced at most the reference's mean edge length; the faces whose
  /// samples come within half of the bound are sampled again 4x finer, so the
  /// peaks of distances much smaller than an edge are found. Without a reference, the distance to
  /// the input surface may not exceed max_deviation times its bounding-box diagonal (0 = no
  /// control). Where a sample exceeds the bound, the positional weights of the vertices next to it
  /// are raised (see repair_rounds); vertices still next to a violation after the last round are
  /// restored to the input.
  double max_error_growth = 1.0;
  double max_deviation = 0.001;
  /// Repair rounds: the positional weights of the vertices of flipped or
  /// degenerate faces and of those next to samples beyond the error bound are
  /// multiplied by repair_factor and the system re-solved (numeric refactoring
  /// only), for at most repair_rounds rounds. Vertices of faces still flipped
  /// or degenerate after that are restored to their input positions.
  int repair_rounds = 12;
  double repair_factor = 2.0;
  /// A face is flipped when its normal turns by more than this (degrees) from
  /// the input face's normal.
  double max_normal_change = 90.0;
  /// Polish after the global solve (needs a projection): every free or curve
  /// vertex of a triangle whose smallest angle is under polish_angle or whose
  /// radius ratio is under polish_ratio moves on its own, on the surface or
  /// along its curve, to raise its ring's quality (per triangle: its radius
  /// ratio rr, minus 0.1 / rr, minus polish_weight times the radians by which
  /// its smallest angle falls short of polish_angle), within the error bound
  /// and without flipping a face; polish_sweeps passes over the mesh. Off: the
  /// result of the global solve alone.
  bool polish = true;
  double polish_angle = 30.0;  ///< degrees, (0, 60)
  double polish_ratio = 0.9;   ///< [0, 1]
  double polish_weight = 0.5;  ///< >= 0
  int polish_sweeps = 3;       ///< >= 0
  /// A face is degenerate when its smallest angle falls below this (degrees) while
  /// the input face's did not.
  double min_angle = 0.5;
  /// NORMAL streams of the mesh-level improve() (see NormalHandling): keep =
  /// normals are re-evaluated from the input surface where vertices moved, and
  /// a normal discontinuity is a seam (its vertices slide along it);
  /// recompute = normals are rebuilt from the moved faces (hard edges above
  /// normal_angle); automatic = recompute flat-shaded input (where every edge
  /// is a normal seam and nothing could move freely) as flat.
  NormalHandling normals = NormalHandling::automatic;
  /// normals = recompute: hard-edge angle between face normals (degrees,
  /// [0, 180]; 0 = flat shading).
  double normal_angle = 30.0;
  /// Solver settings of the global solve.
  SolverOptions solver{};
};

/// Extra constraints of the low-level improve().
struct ImproveConstraints {
  /// Vertices that must not move (#V, or empty).
  std::vector<bool> pinned;
  /// Additional curve edges (vertex pairs that are edges of F): attribute
  /// seams, material borders, user creases. Their vertices slide along them.
  std::vector<std::array<int, 2>> curve_edges;
};

struct ImproveReport {
  /// The mesh-level improve() rebuilt the normals (NormalHandling).
  bool normals_recomputed = false;
  std::size_t vertices = 0, faces = 0;
  std::size_t pinned = 0;          ///< vertices that could not move (borders, corners, user pins)
  std::size_t curve_vertices = 0;  ///< vertices sliding along a curve
  std::size_t crease_edges = 0;    ///< detected by feature_angle
  /// Faces flipped or degenerate right after the solve and projection, and the
  /// repair rounds needed; `restored_vertices` were finally set back to the input.
  std::size_t bad_faces_initial = 0;
  int repair_rounds = 0;
  std::size_t restored_vertices = 0;
  /// Vertices the angle polish moved, and those of them set back for the error
  /// bound or a flipped face.
  std::size_t polished_vertices = 0, polish_undone = 0;
  int polish_rounds = 0;            ///< error measurements after the polish sweeps
  std::size_t bad_faces_final = 0;  ///< always 0 unless the input itself had flips
  /// The final fold guard (guard.hpp, after repair and polish): triangles
  /// turned over against the input before it and after it (0), and the
  /// vertices it blended back toward their input positions (normally 0: the
  /// repair rounds already restore the vertices of flipped faces).
  std::size_t folds_unguarded = 0, folds = 0, guard_limited = 0;
  /// Vertex displacement from the input (absolute): mean and maximum.
  double displacement_mean = 0, displacement_max = 0;
  /// Distance of the moved vertices to the projection surface after the last
  /// projection (absolute; 0 without projection).
  double projection_distance_max = 0;
  /// Error control: the bound used (absolute; 0 when off), the input's and the
  /// result's largest sampled two-sided distance to the reference (absolute),
  /// the rounds run and the vertices whose weights were raised.
  double error_bound = 0, input_error = 0, output_error = 0;
  int error_rounds = 0;
  std::size_t stiffened_vertices = 0;
  /// Residual of the last solve (see SolveResult::residual).
  double residual = 0;
  PrecomputeReport solver;
  double solve_seconds = 0, projection_seconds = 0, polish_seconds = 0, total_seconds = 0;
  std::vector<std::string> warnings;
};

struct ImproveResult {
  Positions V;  ///< #V by 3, the improved positions
  ImproveReport report;
};

/// Improves positions V (#V by 3) of triangles F (#F by 3). `reference`, if
/// given, is the surface to project onto and to bound the error against (e.g.
/// the original dense mesh); without it the input surface (V, F) is used.
/// Throws InvalidArgument for bad options or sizes, ProcessingError/SolverError
/// when the solve fails.
ImproveResult improve(const Positions& V, const Triangles& F, const ImproveOptions& options = {},
                      const ImproveConstraints& constraints = {},
                      const ReferenceSurface* reference = nullptr, const Progress& progress = {});

/// Mesh-level improve: welds the triangle primitives, improves the positions
/// (attribute seams and, with lock_border, primitive boundaries are curves /
/// pins), writes them back, re-evaluates TEXCOORD_n, COLOR_n and morph-target
/// displacements at the new surface positions (barycentric interpolation on the
/// input triangle under the vertex, on the vertex's own side of every seam) and
/// does the same for NORMAL and TANGENT (renormalised; the authored shading is
/// kept, not recomputed from the new faces). `reference` (e.g. the mesh before
/// simplification) is the surface to project onto. Throws as above.
ImproveReport improve(Mesh& mesh, const ImproveOptions& options = {},
                      const Mesh* reference = nullptr, const Progress& progress = {});

/// Checks the options; throws InvalidArgument naming the bad field.
void validate(const ImproveOptions& options);

}  // namespace fairmesh
