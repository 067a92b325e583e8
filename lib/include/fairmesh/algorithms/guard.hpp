#pragma once
// The "do no harm" guard of the same-connectivity stages (denoise, improve):
// given a stage's input positions V and its solved positions X on the same
// triangles, it blends every vertex between the two,
//
//   x_v = v_v + t_v (x_v - v_v),   t_v in [0, 1],
//
// so that (1) no vertex moves further than a displacement budget (t_v =
// min(1, budget / |x_v - v_v|)) and (2) no triangle turns over relative to the
// input: while a face is folded (its normal turned by more than
// max_normal_change from the input face's, or collapsed), the t of its three
// vertices is halved; after max_halvings it is set to 0 (the input position),
// so the loop terminates with no folded face left. Faces already degenerate in
// the input are not checked (they have no orientation to keep), nor (with
// exempt_input_folds) faces already folded in the input: those whose normal
// points against the summed normals of the faces around their corners (noise
// that turned a triangle over; a denoiser turning it back is no harm).

#include <cstddef>
#include <limits>
#include <utility>
#include <vector>

#include "fairmesh/core/mesh.hpp"

namespace fairmesh {

struct GuardOptions {
  /// Largest displacement of a vertex (absolute, mesh units); infinity = no
  /// budget, 0 = every vertex stays at its input position.
  double max_displacement = std::numeric_limits<double>::infinity();
  /// Per-vertex budgets (#V, absolute), used instead of max_displacement when
  /// not empty.
  std::vector<double> vertex_budget;
  /// Fold guard on/off.
  bool folds = true;
  /// A face is folded when its normal turns by more than this (degrees, (0,
  /// 180]) from the input face's normal (90: turned over).
  double max_normal_change = 90.0;
  /// A face is degenerate when 2 * area <= degenerate_tolerance * (longest
  /// edge)^2 (as QualityOptions::degenerate_tolerance).
  double degenerate_tolerance = 1e-12;
  /// Faces folded in the input (against their neighbourhood) are not checked.
  bool exempt_input_folds = true;
  /// Halvings of a vertex's t before it is set back to 0 (the input).
  int max_halvings = 30;
};

struct GuardReport {
  std::size_t input_folds = 0;    ///< faces exempt as folded in the input
  std::size_t folded_before = 0;  ///< faces folded or collapsed by the unguarded positions
  std::size_t folded_after = 0;   ///< the same after the guard (0)
  /// Vertices pulled back by the budget, by the fold guard (either: limited).
  std::size_t budget_limited = 0, fold_limited = 0, limited = 0;
  std::size_t restored =
      0;           ///< vertices set back to their input positions (t = 0) by the fold guard
  int rounds = 0;  ///< fold guard rounds
  double max_displacement_before = 0, max_displacement_after = 0;  ///< absolute
  /// Per-vertex blend factors (#V).
  std::vector<double> t;
};

/// Faces of F whose orientation changed from V to X (see GuardOptions); faces
/// degenerate in V are skipped.
std::vector<int> folded_faces(const Positions& V, const Positions& X, const Triangles& F,
                              const GuardOptions& options = {});

/// Guards X (#V by 3, the solved positions of V's vertices on triangles F) in
/// place, and applies the same blend factors to every shape pair (input,
/// solved) in `shapes` (e.g. morph targets; not checked for folds). Throws
/// InvalidArgument for mismatched sizes or bad options.
GuardReport guard_positions(
    const Positions& V, Positions& X, const Triangles& F, const GuardOptions& options = {},
    const std::vector<std::pair<const Positions*, Positions*>>& shapes = {});

}  // namespace fairmesh
