#pragma once
// Private: the linear-algebra backends behind fairmesh::Optimizer. Each factors
// (or prepares) the symmetric positive definite normal matrix M = A_F^T A_F once
// and solves M X = B for k right-hand sides.

#include <Eigen/SparseCore>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "fairmesh/core/progress.hpp"
#include "fairmesh/solve/solver.hpp"

namespace fairmesh::detail {

/// Both triangles stored, column-major (equal to its CSR since symmetric).
using SymmetricMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

struct BackendStats {
  std::size_t nnz_factor = 0;
  double flops = 0;
  bool supernodal = false;
  std::size_t memory_bytes = 0;
  double analysis_seconds = 0;
  double factorization_seconds = 0;
};

struct BackendSolve {
  int iterations = 0;
  bool converged = true;
  std::string warning;  ///< passed on to SolveResult::warnings when not empty
};

class Backend {
 public:
  virtual ~Backend() = default;
  /// Symbolic analysis + numeric factorization of M (kept by reference: M must
  /// outlive the backend and keep its pattern).
  virtual void factor(const SymmetricMatrix& M, const Progress& progress) = 0;
  /// Numeric refactorization after M's values changed (same pattern).
  virtual void refactor(const SymmetricMatrix& M, const Progress& progress) = 0;
  /// Solves M X = B; B and X are n by k column-major (X holds the initial guess
  /// for iterative backends on entry).
  virtual BackendSolve solve(const Eigen::MatrixXd& B, Eigen::MatrixXd& X,
                             const Progress& progress) = 0;
  [[nodiscard]] virtual bool direct() const = 0;
  [[nodiscard]] const BackendStats& stats() const { return stats_; }

 protected:
  BackendStats stats_;
};

/// Computes CAMD constraint sets for the unknowns (one set per unknown, see
/// refinement_constraints; empty: none). Called during the symbolic analysis,
/// under the lock that keeps METIS calls one at a time.
using ConstraintSets = std::function<std::vector<int>()>;

/// `constraints`, when set and not empty, replace METIS on M as the ordering.
std::unique_ptr<Backend> make_cholmod_backend(const SolverOptions& options,
                                              ConstraintSets constraints = {});
std::unique_ptr<Backend> make_eigen_ldlt_backend(const SolverOptions& options);
/// A_F (CSR over the rows, -1 for a pinned column) and A_F^T (CSR over the
/// unknowns), for products with M = A_F^T A_F without forming it. The vectors
/// are the Optimizer's and must outlive the operator.
struct NormalOperator {
  std::ptrdiff_t unknowns = 0;
  const std::vector<std::size_t>* a_outer = nullptr;
  const std::vector<int>* a_free = nullptr;
  const std::vector<double>* a_val = nullptr;
  const std::vector<std::size_t>* at_outer = nullptr;
  const std::vector<int>* at_row = nullptr;
  const std::vector<double>* at_val = nullptr;
};
/// Y = A_F^T (A_F X) (parallel over the rows, then over the unknowns; deterministic).
void normal_multiply(const NormalOperator& A, const Eigen::MatrixXd& X, Eigen::MatrixXd& Y,
                     int threads);
/// The diagonal of A_F^T A_F (entries of one row in the same column summed first).
std::vector<double> normal_diagonal(const NormalOperator& A);

/// With `matrix_free` set, the CG runs on A_F^T (A_F p) and ignores M's values
/// (factor() and refactor() may get an empty M).
std::unique_ptr<Backend> make_cg_backend(const SolverOptions& options,
                                         const NormalOperator* matrix_free = nullptr);
/// Multigrid-preconditioned CG; prolongations in unknown space, finest first
/// (prolongations[0] is #unknowns by #unknowns of the next coarser level).
/// direct_constraints: the ordering of the CHOLMOD fallback, in the
/// numbering of the unknowns given to factor() (may be unset).
std::unique_ptr<Backend> make_multigrid_backend(const SolverOptions& options,
                                                std::vector<SparseMatrix> prolongations,
                                                ConstraintSets direct_constraints = {});
/// The hierarchy's prolongations restricted to unknowns (free_of: vertex ->
/// unknown or -1 for pinned, on the finest level), finest first; a coarse vertex
/// is dropped when its image on the next level is pinned. Stops early when a
/// level would not shrink the problem. Throws InvalidArgument on inconsistent sizes.
std::vector<SparseMatrix> reduce_hierarchy(const MultigridHierarchy& hierarchy,
                                           const std::vector<int>& free_of);

/// METIS nested dissection of M's graph (new -> old); empty when METIS fails.
std::vector<int> metis_ordering(const SymmetricMatrix& M);
/// The unknowns of each row of the least-squares system A (CSR: row r's
/// entries are outer[r] .. outer[r + 1]; unknown -1 for a pinned vertex).
struct RowPattern {
  const std::vector<std::size_t>& outer;
  const std::vector<int>& unknown;
};

/// CAMD constraint sets for the unknowns of a refined mesh (one per unknown;
/// sets are eliminated in increasing order): a nested dissection computed on
/// the next coarser level and carried to the fine unknowns. P: #fine by
/// #coarse vertices (refinement weights), free_of: fine vertex -> unknown or
/// -1, rows: the system's rows (for couplings the coarse mesh does not have).
/// Empty when there is nothing to order.
std::vector<int> refinement_constraints(const SparseMatrix& P, const std::vector<int>& free_of,
                                        const RowPattern& rows);

/// Y = M X for a symmetric matrix with both triangles stored (parallel,
/// deterministic).
void symmetric_multiply(const SymmetricMatrix& M, const Eigen::MatrixXd& X, Eigen::MatrixXd& Y,
                        int threads);

/// Sets the BLAS thread count when the BLAS in use is OpenBLAS (looked up at run
/// time); returns false when it is not.
bool set_blas_threads(int threads);
/// The BLAS thread count when the BLAS is OpenBLAS, 0 otherwise.
int blas_threads();

}  // namespace fairmesh::detail
