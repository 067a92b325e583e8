#pragma once
// Cage fitting (METHOD.md §3.3, extension): the refined or limit positions are a
// linear map of the cage, fine = S P (subdivision.hpp), so fitting a cage P to a
// dense target surface is a sparse least-squares problem in the cage positions,
//
//   min_P  sum_i |(S P)_i - t_i|^2  +  alpha^2 sum_c |L_c P - delta_c|^2,
//
// alternated with closest-point updates of the targets t_i (the point of the
// target surface nearest to fine vertex i). L is the cage's uniform Laplacian;
// delta = 0 (a smooth cage) or the initial cage's own Laplacian (keep the cage's
// shape, `keep_cage_shape`). The system matrix depends only on S and L, so it is
// factored once and every iteration is one right-hand side.

#include <limits>
#include <string>
#include <vector>

#include "fairmesh/progress.hpp"
#include "fairmesh/solver.hpp"
#include "fairmesh/subdivision.hpp"

namespace fairmesh {

struct CageFitOptions {
  /// Closest-point / solve alternations (at most).
  int iterations = 20;
  /// alpha: weight of the cage Laplacian rows against the data rows
  /// (dimensionless; each data row is one fine vertex, each Laplacian row one
  /// cage vertex). Larger: smoother cage, looser fit. Must be > 0: S alone can
  /// be rank deficient (Catmull-Clark maps a cube's checkerboard mode to zero).
  double smoothness = 0.05;
  /// delta = L P0 instead of 0: the regulariser keeps the initial cage's
  /// shape rather than pulling it smooth.
  bool keep_cage_shape = false;
  /// Fit the limit surface (needs SubdivisionOptions::compute_limit) or, when
  /// false or unavailable, the refined positions.
  bool fit_limit = true;
  /// Stop when the RMS movement of the cage in one iteration falls below this
  /// fraction of the target's bounding-box diagonal.
  double tolerance = 1e-7;
  /// Data rows whose closest target point is farther than this fraction of the
  /// target's bounding-box diagonal are not pulled towards it in that iteration
  /// (outliers, parts the target does not have): they are held where they are.
  /// Infinity: every row is pulled.
  double max_distance = std::numeric_limits<double>::infinity();
  SolverOptions solver;
};

struct CageFitResult {
  Positions cage_positions;  ///< #cage by 3
  Positions fine_positions;  ///< #fine by 3 (S or limit_S times the cage)
  int iterations = 0;        ///< solves done
  bool converged = false;    ///< the movement fell below the tolerance
  /// RMS / max distance of the fine vertices to the target, before the first
  /// solve (index 0) and after every iteration; absolute units.
  std::vector<double> rms_distance, max_distance;
  std::size_t ignored_rows = 0;  ///< data rows beyond max_distance in the last measurement
  PrecomputeReport precompute;
  std::vector<std::string> warnings;
};

/// Fits the cage to the target triangle surface (V: #V by 3, F: #F by 3),
/// starting from cage.positions. `refinement` must come from subdivide(cage, ...).
/// Throws InvalidArgument for inconsistent inputs (no or zero-area target
/// triangles, non-finite coordinates, face indices out of range), Cancelled
/// through `progress`. A cage edge with more than two faces adds a warning.
CageFitResult fit_cage(const Cage& cage, const SubdivisionResult& refinement, const Positions& V,
                       const Triangles& F, const CageFitOptions& options = {},
                       const Progress& progress = {});

}  // namespace fairmesh
