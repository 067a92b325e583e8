#pragma once
// Geometric modelling with subdivision connectivity (METHOD.md §3.3): the cage is
// refined K times for its connectivity only (subdivision.hpp), then the fine
// positions come from ONE global least-squares solve of the fairness energy
// E(X) = sum_i w_i^2 |L_i (X - R)|^2 (FairnessOperator::displacement, the default:
// L the cotangent Laplacian of the fine mesh, w_i^2 = 1 / (cage area per fine
// vertex), R the reference (limit) surface: a thin-plate displacement of the
// limit surface) or E(X) = sum_i |L_i X|^2 (FairnessOperator::position, the
// uniform umbrella of least-squares meshes, Sorkine & Cohen-Or 2004):
//
//   interpolate:  min E(X)   with the cage vertices' fine images pinned to the
//                 cage positions: a fair surface through the control points;
//   approximate:  min E(X) + lambda^2 sum_f |mean_{v in f} x_v - b_f|^2
//                 (+ optional soft rows): the fine vertices inside each cage face
//                 f (Catmull-Clark level 1: its face point) keep that face's
//                 barycenter b_f; the surface passes near, not through, the
//                 control points.
//
// Feature lines (cage edges at least `feature_sharpness` sharp, and the boundary)
// are solved first, as curves, and then held fixed in the surface solve, so
// creases stay creases and the surface is faired between them:
//   interpolate:  each feature line is the fair curve (least second differences
//                 along the line) through the cage vertices on it; corners (sharp
//                 cage vertices, ends and junctions of lines) are pinned;
//   approximate:  the feature lines are OpenSubdiv's crease curves (cubic
//                 B-splines of the crease polygon), i.e. the reference positions.
// Everything is linear in the cage: FairSubdivisionSolver factors both systems
// once and re-solves for moved cages.

#include <memory>
#include <string>
#include <vector>

#include "fairmesh/algorithms/subdivision.hpp"
#include "fairmesh/solve/laplacian.hpp"
#include "fairmesh/solve/solver.hpp"

namespace fairmesh {

/// What the surface solve makes fair.
enum class FairnessOperator {
  /// The displacement from the reference surface r (the limit surface by
  /// default): min sum_i |L_i (x - r)|^2 / A_i with L the signed cotangent
  /// Laplace-Beltrami operator of the level-K refined mesh (S * cage, rows
  /// normalised) and A_i the cage area per fine vertex (each cage face's area
  /// spread evenly over its fine faces, normalised to mean 1): a thin-plate
  /// displacement field on the reference surface, which is the fairest surface
  /// of the connectivity. `weights` is not used.
  displacement,
  /// The positions themselves: min sum_i |L_i x|^2 with `weights` and unit row
  /// weights (least-squares meshes on the fine connectivity). With uniform
  /// weights it is anisotropic on Catmull-Clark meshes (4 edge neighbours, no
  /// diagonals) and blind to the cage's face sizes.
  position,
};

enum class FairSubdivisionMode {
  interpolate,  ///< pass through the cage vertices (pins or strong soft rows)
  approximate,  ///< keep the cage faces' barycenters
};

struct FairSubdivisionOptions {
  FairSubdivisionMode mode = FairSubdivisionMode::interpolate;
  /// What the surface solve makes fair (docs/subdivision.md, "Fairness").
  FairnessOperator fairness = FairnessOperator::displacement;
  /// Fairness operator of FairnessOperator::position. uniform: umbrella over the fine mesh's own
  /// edges (4 neighbours on Catmull-Clark quads). Other schemes are built on the triangulated fine
  /// mesh with the reference positions as geometry.
  LaplacianWeights weights = LaplacianWeights::uniform;
  /// interpolate: pin the cage vertices' images exactly (hard constraints). False:
  /// soft rows of weight control_weight instead.
  bool hard_pins = true;
  /// Weight mu of soft control-vertex rows |x_c - cage_c| (interpolate with
  /// hard_pins = false; approximate: extra pull towards the cage vertices, 0 = none).
  double control_weight = 0.0;
  /// approximate: weight lambda of the cage face barycenter rows.
  double barycenter_weight = 1.0;
  /// Weight of soft rows pulling every fine vertex towards the reference positions
  /// (OpenSubdiv's limit or refined surface): 0 = pure fairness.
  double reference_weight = 0.0;
  /// Reference = the limit positions when the refinement has them, else refined.
  bool limit_reference = true;
  /// Cage edges with at least this sharpness are feature lines (curve rows).
  double feature_sharpness = infinitely_sharp;
  /// Boundary edges are feature lines too (otherwise boundary vertices keep
  /// their one-sided surface rows and the boundary shrinks inwards).
  bool boundary_features = true;
  /// A boundary cage vertex where the boundary turns by more than this
  /// (degrees, the angle between its two boundary edges' directions) is a corner
  /// of the boundary curve: the curves on either side are faired separately, so
  /// a square's sides stay straight instead of bulging into a round blob through
  /// its corners. 180 = only OpenSubdiv's sharp vertices are corners.
  double boundary_corner_angle = 60.0;
  SolverOptions solver;
};

struct FairSubdivisionResult {
  Positions positions;  ///< #fine by 3
  /// Distance of the cage vertices' images from the cage vertices (max / RMS):
  /// 0 for interpolate with hard pins.
  double max_control_error = 0, rms_control_error = 0;
  /// Distance of the fine vertices from the reference (OpenSubdiv) positions (max / RMS).
  double max_reference_distance = 0, rms_reference_distance = 0;
  std::size_t feature_vertices = 0;  ///< fine vertices on feature lines (held in the surface solve)
  std::size_t feature_corners = 0;   ///< feature vertices without a curve row (corners, ends)
  PrecomputeReport precompute;
  double residual = 0;  ///< relative normal-equation residual of the solve
  int iterations = 0;   ///< iterations of the surface solve (0 for a direct solve)
  double solve_seconds = 0;
  std::vector<std::string> warnings;
};

/// Builds the least-squares problem once (operator, constraint structure,
/// factorization) and solves it for any cage positions of the same cage.
class FairSubdivisionSolver {
 public:
  /// `refinement` must come from subdivide(cage, ...). Throws InvalidArgument for
  /// inconsistent inputs or options.
  FairSubdivisionSolver(const Cage& cage, const SubdivisionResult& refinement,
                        const FairSubdivisionOptions& options = {});
  ~FairSubdivisionSolver();
  FairSubdivisionSolver(FairSubdivisionSolver&&) noexcept;
  FairSubdivisionSolver& operator=(FairSubdivisionSolver&&) noexcept;

  /// Assembly and factorization of the surface system (and of the feature
  /// curves' system); called by solve() when needed. Returns the surface report.
  const PrecomputeReport& precompute(const Progress& progress = {});
  /// Fine positions for cage positions `cage_positions` (#cage by 3).
  FairSubdivisionResult solve(const Positions& cage_positions, const Progress& progress = {});
  /// The assembled surface problem (for inspection and tests).
  [[nodiscard]] const Problem& problem() const;
  /// Fine vertices on feature lines (pinned in the surface problem).
  [[nodiscard]] const std::vector<std::uint32_t>& feature_vertices() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One-shot: FairSubdivisionSolver(cage, refinement, options).solve(cage.positions).
FairSubdivisionResult fair_subdivision(const Cage& cage, const SubdivisionResult& refinement,
                                       const FairSubdivisionOptions& options = {},
                                       const Progress& progress = {});

}  // namespace fairmesh
