#pragma once
// Classical iterative smoothing, kept as the baselines the global optimizer is
// compared with in benchmarks and tests: explicit (umbrella) Laplacian smoothing,
// which shrinks, and Taubin's lambda|mu smoothing (Taubin 1995, "A signal
// processing approach to fair surface design"), which mostly does not.
//
// Both use uniform weights: the umbrella vector U(x_i) = (1/|N_i|) sum_j x_j - x_i
// over the one-ring neighbours N_i, applied to all vertices simultaneously
// (Jacobi) from the positions of the previous step. Results do not depend on the
// thread count.

#include <cstddef>

#include "fairmesh/core/mesh.hpp"
#include "fairmesh/core/progress.hpp"

namespace fairmesh {

/// What happens at boundary vertices.
enum class SmoothingBoundary {
  fixed,          ///< boundary vertices do not move
  along_boundary  ///< boundary vertices are smoothed with their two boundary neighbours only
};

struct LaplacianSmoothingOptions {
  /// Step factor in (0, 1]: x_i += lambda * U(x_i).
  double lambda = 0.5;
  /// Number of steps (>= 0).
  int iterations = 10;
  SmoothingBoundary boundary = SmoothingBoundary::fixed;
  /// OpenMP threads (0: OpenMP default).
  int threads = 0;
};

struct TaubinOptions {
  /// Positive (shrinking) step factor in (0, 1].
  double lambda = 0.5;
  /// Negative (inflating) step factor, mu < -lambda; -0.53 with lambda 0.5 puts
  /// the pass-band frequency k_PB = 1/lambda + 1/mu at about 0.113.
  double mu = -0.53;
  /// Number of lambda|mu pairs (each pair is two umbrella steps).
  int iterations = 10;
  SmoothingBoundary boundary = SmoothingBoundary::fixed;
  /// OpenMP threads (0: OpenMP default).
  int threads = 0;
};

struct SmoothingResult {
  int steps = 0;                    ///< umbrella steps applied
  std::size_t moving_vertices = 0;  ///< vertices allowed to move
  double max_displacement = 0.0;    ///< largest distance a vertex moved in total, absolute
  double seconds = 0.0;             ///< wall-clock time
};

/// Explicit Laplacian smoothing in place. Throws InvalidArgument for options out
/// of range; Cancelled when progress.cancel is set (mesh left at the last
/// completed step).
SmoothingResult laplacian_smooth(TriMesh& mesh, const LaplacianSmoothingOptions& options = {},
                                 const Progress& progress = {});

/// Taubin lambda|mu smoothing in place. Same exceptions.
SmoothingResult taubin_smooth(TriMesh& mesh, const TaubinOptions& options = {},
                              const Progress& progress = {});

}  // namespace fairmesh
