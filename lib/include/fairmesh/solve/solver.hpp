#pragma once
// The global solve (METHOD.md §2): stack every row of a Problem into A X = b,
// form the normal equations (A^T A) X = A^T b directly (2-ring sparsity, no dense
// intermediates, thread-parallel), factor once, and solve for any number of
// right-hand sides (x, y, z; morph targets; animation frames; meshes with the same
// connectivity).
//
//   Optimizer opt(problem, {.backend = SolverBackend::cholmod});
//   opt.precompute();                       // assembly, ordering, factorization
//   Positions X = opt.solve({.reference = V}).positions;
//   Positions Y = opt.solve({.reference = V_morphed}).positions;  // no refactoring
//
// or in one call: Positions X = optimize(problem, {.reference = V}).positions;

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fairmesh/core/progress.hpp"
#include "fairmesh/solve/constraints.hpp"

namespace fairmesh {

enum class SolverBackend {
  /// cholmod for systems up to `auto_direct_limit` unknowns or when the system is
  /// poorly conditioned (few constraints), conjugate_gradient otherwise.
  automatic,
  /// CHOLMOD sparse Cholesky (supernodal with BLAS when it pays), METIS ordering.
  cholmod,
  /// Eigen's simplicial LDL^T with AMD ordering (no BLAS; fallback).
  eigen_ldlt,
  /// Jacobi-preconditioned conjugate gradient on the assembled system, started
  /// from the reference positions. For very large, well-conditioned systems.
  conjugate_gradient,
  /// Conjugate gradient preconditioned by a multigrid V-cycle over a nested mesh
  /// hierarchy (SolverOptions::hierarchy, e.g. subdivision levels): Galerkin
  /// coarse operators P^T M P, Gauss-Seidel smoothing, CHOLMOD on the coarsest
  /// level. Converges in a few tens of iterations whatever the conditioning
  /// (fairness-only systems such as subdivision interpolation). Needs a hierarchy.
  multigrid,
};

/// Fill-reducing ordering for the direct backends.
enum class Ordering {
  metis,      ///< nested dissection (best for surface meshes beyond ~10k vertices)
  amd,        ///< approximate minimum degree (fast analysis, more fill)
  automatic,  ///< CHOLMOD's own choice (tries AMD, then METIS if the fill is high)
};

/// Nested levels of a mesh for SolverBackend::multigrid, coarsest first. The
/// last level's vertices are the Problem's vertices.
struct MultigridHierarchy {
  /// prolongation[l]: #V_{l+1} by #V_l, vertex values of level l interpolated
  /// to level l + 1 (for subdivision: the scheme's refinement weights).
  std::vector<SparseMatrix> prolongation;
  /// vertex_child[l][v]: the vertex of level l + 1 that vertex v of level l
  /// becomes (a pin there also fixes v in the coarse correction).
  std::vector<std::vector<std::uint32_t>> vertex_child;
};

struct SolverOptions {
  SolverBackend backend = SolverBackend::automatic;
  Ordering ordering = Ordering::metis;
  /// Worker threads for assembly, right-hand sides and BLAS (0 = all cores).
  /// Results are bit-identical for any value.
  int threads = 0;
  /// automatic: largest number of unknowns always solved directly.
  int auto_direct_limit = 200000;
  /// A nested hierarchy of the problem's mesh (required by multigrid). With it,
  /// automatic picks multigrid from `auto_multigrid_min` unknowns on.
  std::shared_ptr<const MultigridHierarchy> hierarchy;
  int auto_multigrid_min = 20000;
  /// automatic, with a hierarchy: largest share of unknowns with a coupling
  /// |m_ij| / sqrt(m_ii m_jj) above 0.5 for which multigrid is tried; beyond it
  /// (and up to `auto_direct_limit` unknowns) CHOLMOD solves directly. Point
  /// Gauss-Seidel does not smooth such strongly coupled pairs: level-3
  /// displacement systems of QEM-simplified 5k cages (shares: fandisk 0.37,
  /// bunny 0.48, armadillo 0.45) gave way to CHOLMOD after 5-12 iterations; the
  /// quad sphere's (0.13) and every position-operator system (0) converge in
  /// 11-18.
  double auto_multigrid_max_strong = 0.25;
  /// With a hierarchy and Ordering::metis, CHOLMOD's fill-reducing ordering is
  /// a nested dissection of the next coarser level carried to the fine
  /// unknowns (then ordered by CAMD within each part) instead of METIS on the
  /// fine system: about the same fill (fandisk level 3: +2 % factor entries)
  /// for a fifth of the analysis time. From 20000 unknowns on.
  bool hierarchy_ordering = true;
  /// conjugate_gradient, multigrid: relative residual |A^T A x - A^T b| / |A^T b| to reach.
  double cg_tolerance = 1e-10;
  /// conjugate_gradient, multigrid: iteration limit (not converging is reported, not thrown).
  int cg_max_iterations = 20000;
  /// Compute and report the energy of each term before and after the solve
  /// (one extra pass over A per solve).
  bool compute_energies = true;
};

/// Energy of each term of E(X) (see constraints.hpp), summed over x, y, z.
struct Energies {
  double laplacian = 0, vertex = 0, face = 0, edge = 0, ring = 0, rows = 0, anchor = 0;
  [[nodiscard]] double total() const {
    return laplacian + vertex + face + edge + ring + rows + anchor;
  }
};

struct PrecomputeReport {
  SolverBackend backend = SolverBackend::cholmod;  ///< the backend actually used
  int unknowns = 0;                                ///< free vertices (#V minus pins)
  std::size_t rows = 0;                            ///< rows of A (per coordinate)
  std::size_t nnz_a = 0;                           ///< non-zeros of A
  std::size_t nnz_system = 0;                      ///< non-zeros of A^T A (both triangles)
  std::size_t nnz_factor = 0;         ///< non-zeros of the Cholesky factor (direct backends)
  double factor_flops = 0;            ///< floating-point operations of the factorization
  bool supernodal = false;            ///< CHOLMOD chose the supernodal method
  std::size_t peak_memory_bytes = 0;  ///< estimate: system + factor (+ CHOLMOD workspace)
  int components = 0;                 ///< connected components of the unknowns
  int anchored_components = 0;        ///< components given weak anchors (FreeComponents::anchor)
  double assembly_seconds = 0, analysis_seconds = 0, factorization_seconds = 0;
  std::vector<std::string> warnings;
};

struct SolveResult {
  Positions positions;  ///< #V by 3 (pins at their targets)
  /// |A^T A X - A^T b| / |A^T b| (max over x, y, z; 0 when A^T b = 0).
  double residual = 0;
  int iterations = 0;      ///< conjugate gradient iterations (0 for direct)
  bool converged = true;   ///< false if conjugate gradient stopped at the limit
  Energies energy_before;  ///< at the reference positions
  Energies energy_after;   ///< at the solution
  double rhs_seconds = 0, solve_seconds = 0;
  std::vector<std::string> warnings;
};

/// Factor once, solve many.
class Optimizer {
 public:
  /// Validates the problem (indices, weights, sizes); throws InvalidArgument.
  explicit Optimizer(Problem problem, SolverOptions options = {});
  ~Optimizer();
  Optimizer(Optimizer&&) noexcept;
  Optimizer& operator=(Optimizer&&) noexcept;
  Optimizer(const Optimizer&) = delete;
  Optimizer& operator=(const Optimizer&) = delete;

  /// Assembly, ordering and factorization. Throws ProcessingError for a component
  /// without constraints (unless FreeComponents::anchor), SolverError if the
  /// factorization fails. Called by solve() when needed.
  const PrecomputeReport& precompute(const Progress& progress = {});
  [[nodiscard]] bool precomputed() const;
  [[nodiscard]] const PrecomputeReport& precompute_report() const;

  /// Solves for one set of targets (#V by 3 reference required).
  SolveResult solve(const Targets& targets, const Progress& progress = {});
  /// Solves for several target sets with one factorization (right-hand sides
  /// batched: 3 per target set).
  std::vector<SolveResult> solve(const std::vector<Targets>& targets,
                                 const Progress& progress = {});

  [[nodiscard]] const Problem& problem() const;
  [[nodiscard]] const SolverOptions& options() const;

  /// Replaces the weights of the Laplacian rows and constraints (same structure)
  /// and refactors numerically, reusing the symbolic analysis. `problem` must have
  /// the same constraint structure (same vertices, faces, edges, rows, pins).
  const PrecomputeReport& update_weights(const Problem& problem, const Progress& progress = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One-shot: Optimizer(problem, options).solve(targets).
SolveResult optimize(const Problem& problem, const Targets& targets,
                     const SolverOptions& options = {}, const Progress& progress = {});

/// Solves M X = B for an already assembled symmetric positive definite M (#unknowns by
/// #unknowns, both triangles stored) and k right-hand sides B (#unknowns by k), with the
/// Optimizer's backends: CHOLMOD for `automatic` and `cholmod`, Eigen's LDL^T, or
/// Jacobi-PCG started from X. For systems whose sparsity pattern changes from one solve to
/// the next (the two-sided cage fit's normal equations of each closest-point step), where an
/// Optimizer would rebuild its Problem every time. X is #unknowns by k on return; on entry it
/// is the initial guess of the iterative backend. Fills the factorization fields of the
/// report (backend, unknowns, nnz_system, nnz_factor, supernodal, timings). Throws
/// InvalidArgument for mismatched sizes or the multigrid backend (it needs a hierarchy) and
/// SolverError when the factorization fails; the caller checks X for finiteness (a
/// semi-definite M can give non-finite values without a failed factorization).
PrecomputeReport solve_normal_equations(const Eigen::SparseMatrix<double>& M,
                                        const Eigen::MatrixXd& B, Eigen::MatrixXd& X,
                                        const SolverOptions& options = {},
                                        const Progress& progress = {});

/// Human-readable backend name ("cholmod", "eigen_ldlt", "conjugate_gradient", "multigrid",
/// "automatic").
const char* to_string(SolverBackend backend);

}  // namespace fairmesh
