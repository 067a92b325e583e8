#pragma once
// The command line of fairmesh-mpi:
//
//   mpirun -np N fairmesh-mpi denoise IN OUT [denoise stage options] [solver flags]
//   mpirun -np N fairmesh-mpi fair IN OUT [fair options] [solver flags]
//
// The denoise flags are derived from the denoise stage's OptionSpecs (the same
// option table as `fairmesh denoise`: --name-with-dashes VALUE, booleans as
// --name / --no-name), with its defaults. The distributed path reproduces the
// stage's global solve (and its adaptive lambda); the steps after it
// (normal-guided pass, volume correction, normal displacement, distance budget,
// fold guard) are not distributed, so fairmesh-mpi defaults them to off and
// refuses a value that turns one on (docs/scale-out.md).

#include <string>
#include <vector>

#include "fairmesh/geometry/features.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "fairmesh/solve/constraints.hpp"
#include "fairmesh/solve/laplacian.hpp"

namespace fairmesh::mpi {

enum class Verb { denoise, fair };

/// What defines the least-squares problem (the rows of A): METHOD.md §2.
struct ProblemSettings {
  Verb verb = Verb::denoise;
  LaplacianWeights weights = LaplacianWeights::uniform;
  BoundaryMode boundary = BoundaryMode::fixed;
  /// BoundaryMode::smooth: positional weight of boundary vertices.
  double boundary_weight = 1.0;
  /// Face barycenter weight (denoise: from --lambda or --strength; replaced by
  /// the adaptive lambda when that applies).
  double lambda = 0.5;
  /// denoise: --strength, and whether --lambda was given.
  double strength = 0.7;
  bool lambda_given = false;
  /// denoise: lambda from the distributed noise estimate on meshes without
  /// creases (DenoiseOptions::adaptive_lambda; noise_estimate.hpp).
  bool adaptive_lambda = false;
  /// denoise: positional weight of crease vertices (corners 10 mu unless
  /// pinned); fair: positional weight of every vertex (0 = none).
  double mu = 1.0;
  /// denoise: edge-midpoint weight along crease edges.
  double crease_edge_weight = 1.0;
  /// fair: one-ring barycenter weight rho of every vertex (0 = none).
  double ring_weight = 0.0;
  /// denoise: detected corners are pinned (else a positional row of 10 mu).
  bool pin_corners = true;
  /// denoise: automatic crease/corner detection.
  bool detect_features = true;
  FeatureOptions feature_detection;
};

enum class Preconditioner { jacobi, gamg };

/// How the distributed system is solved (defines only the accuracy).
struct SolveSettings {
  Preconditioner pc = Preconditioner::jacobi;
  /// Matrix-free normal operator (MATSHELL over A) instead of assembling
  /// A^T A: less memory, two products with A per iteration; Jacobi only.
  bool matrix_free = false;
  /// CG stops at ||r|| <= rtol ||r0|| (unpreconditioned residual of the
  /// displacement system, r0 = the residual of the input positions).
  double rtol = 1e-10;
  int max_iterations = 20000;
  /// Benchmarks: run exactly this many CG iterations per coordinate (0 = to rtol).
  int fixed_iterations = 0;
  /// MatPartitioning type: "ptscotch" (default when PETSc has it), "current"
  /// (contiguous blocks of the input order) or any PETSc partitioner name.
  std::string partitioner = "auto";
};

struct Command {
  ProblemSettings problem;
  SolveSettings solve;
  std::string input, output;
  /// Optional JSON report (rank 0): sizes, ghosts, iterations, timings, memory.
  std::string report;
  /// IN = "grid:ROWSxCOLS": a generated grid of that many vertices.
  int grid_rows = 0, grid_cols = 0;
  bool quiet = false;
  /// Binary PLY: rank 0 reads the whole file (read_scene) instead of every rank
  /// reading its byte range (ply_ranges.hpp).
  bool root_read = false;
};

/// Parses argv (without the program name). Throws InvalidArgument naming the
/// flag for anything wrong. IN may be "grid:ROWSxCOLS" (a generated noisy
/// height field, for the benchmarks) and OUT "-" (nothing written).
Command parse_command(const std::vector<std::string>& args);

/// The --help text (derived from the stage's option specs).
std::string usage();

}  // namespace fairmesh::mpi
