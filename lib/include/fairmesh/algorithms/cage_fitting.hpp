#pragma once
// Cage fitting (METHOD.md §3.3, extension): the refined or limit positions are a
// linear map of the cage, fine = S P (subdivision.hpp), so fitting a cage P to a
// dense target surface is a sparse least-squares problem in the cage positions,
//
//   min_P  u sum_i |(S P)_i - t_i|^2                          (fit -> target)
//        + v sum_j w_j |sum_k b_jk (S P)_{c_jk} - s_j|^2      (target -> fit)
//        + alpha^2 sum_c |L_c P - delta_c|^2,
//
// alternated with closest-point updates: t_i is the point of the target surface
// nearest to fine vertex i; for each target sample s_j (a target vertex), c_j and
// b_j are the corners and barycentric weights of the point of the current fine
// triangle surface nearest to s_j, so that row is linear in P as well. The second
// term pulls the surface out to target parts it does not reach (thin limbs, ears);
// without it (`two_sided = false`) only the fit -> target distance is minimised.
// w_j is the sample's share of the target area (vertex areas, summing to 1) times
// #fine, so both directions are area-mean squared distances times #fine;
// u = 1 / (1 + beta), v = beta / (1 + beta) with beta = `target_weight` keep the
// total data weight at one per fine vertex (what `smoothness` is measured
// against). L is the cage's uniform Laplacian; delta = 0 (a smooth cage) or the
// initial cage's own Laplacian (keep the cage's shape, `keep_cage_shape`).
// One-sided, the system matrix depends only on S and L: it is factored once and
// every iteration is one right-hand side; two-sided, the target -> fit rows change
// with the correspondences and the (#cage-sized) system is refactored per step.
//
// Monotone: the energy above divided by #fine (CageFitResult::objective, squared
// length units) never increases from one step to the next when max_distance is
// infinite: each solve minimises it for fixed correspondences, each closest-point
// update minimises it for a fixed cage. The RMS distances of either direction are
// reported per step but are not each guaranteed to decrease.

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "fairmesh/core/progress.hpp"
#include "fairmesh/solve/solver.hpp"
#include "fairmesh/algorithms/subdivision.hpp"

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
  /// Target samples farther than that from the fitted surface get no row in that
  /// iteration. Infinity: every row is pulled.
  double max_distance = std::numeric_limits<double>::infinity();
  /// Also pull the surface towards the target samples (target -> fit rows), so
  /// that it reaches target parts it does not cover. false: fit -> target only
  /// (one factorization). Both directions are measured and reported either way.
  /// Turn it off when the target has parts the cage should not model (or bound
  /// them with max_distance).
  bool two_sided = true;
  /// beta: weight of the target -> fit term against the fit -> target term (> 0;
  /// each is an area-mean squared distance; 1: equal). Two-sided only.
  double target_weight = 1.0;
  /// Target samples: the target vertices that have faces, every k-th of them
  /// when there are more than this (0: all), weighted by their vertex areas.
  std::size_t max_target_samples = 100000;
  SolverOptions solver;
};

struct CageFitResult {
  Positions cage_positions;  ///< #cage by 3
  Positions fine_positions;  ///< #fine by 3 (S or limit_S times the cage)
  int iterations = 0;        ///< solves done
  bool converged = false;    ///< the movement fell below the tolerance
  /// fit -> target: RMS / max distance of the fine vertices to the target, before
  /// the first solve (index 0) and after every iteration; absolute units.
  std::vector<double> rms_distance, max_distance;
  /// target -> fit: distance of the target samples to the fitted triangle surface
  /// (the level-K triangles, or those of the `surface` refinement): area-weighted
  /// RMS, and the max over the samples (the one-sided Hausdorff distance at the
  /// samples), per step like rms_distance; absolute. Measured in both modes.
  std::vector<double> target_rms_distance, target_max_distance;
  /// The minimised energy divided by #fine (see the top of this file), per step;
  /// squared length units. Never increases when max_distance is infinite.
  std::vector<double> objective;
  std::size_t ignored_rows = 0;    ///< data rows beyond max_distance in the last measurement
  std::size_t target_samples = 0;  ///< target samples measured (and pulled)
  std::size_t ignored_target_samples = 0;  ///< samples beyond max_distance, last measurement
  bool two_sided = false;                  ///< the target -> fit rows were used
  /// Seconds spent building the fine-surface trees, in closest-point queries (both
  /// directions) and in assembly, factorization and solves, summed over the steps.
  double tree_seconds = 0, query_seconds = 0, solve_seconds = 0;
  PrecomputeReport precompute;  ///< of the last factorization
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

/// The same, with the target -> fit direction (rows and distances) measured
/// against the triangles of `surface`, another subdivide() of the same cage
/// (typically the same options one or two levels deeper), through its limit
/// points when fitting the limit. The level-K triangles cut chords under the
/// curved limit surface (sagitta ~ edge^2 x curvature / 8, a quarter per extra
/// level); on a coarse fine level that bias would pull the fitted surface outwards.
/// Pass `refinement` itself to measure against the level-K triangles.
CageFitResult fit_cage(const Cage& cage, const SubdivisionResult& refinement,
                       const SubdivisionResult& surface, const Positions& V, const Triangles& F,
                       const CageFitOptions& options = {}, const Progress& progress = {});

}  // namespace fairmesh
