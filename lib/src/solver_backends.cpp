// Linear-algebra backends: CHOLMOD, Eigen's simplicial LDL^T, and a
// Jacobi-preconditioned block conjugate gradient.

#include <cholmod.h>
#include <dlfcn.h>

#include <Eigen/SparseCholesky>
#include <chrono>
#include <cmath>
#include <string>

#include "fairmesh/error.hpp"
#include "parallel.hpp"
#include "solver_internal.hpp"

namespace fairmesh::detail {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Sets the BLAS thread count for a scope and restores the previous one.
class BlasThreadsGuard {
 public:
  explicit BlasThreadsGuard(int threads) : previous_(blas_threads()) {
    if (previous_ > 0) set_blas_threads(threads);
  }
  ~BlasThreadsGuard() {
    if (previous_ > 0) set_blas_threads(previous_);
  }
  BlasThreadsGuard(const BlasThreadsGuard&) = delete;
  BlasThreadsGuard& operator=(const BlasThreadsGuard&) = delete;

 private:
  int previous_;
};

// ------------------------------------------------------------------ CHOLMOD
class CholmodBackend final : public Backend {
 public:
  explicit CholmodBackend(const SolverOptions& options) : options_(options) {
    cholmod_start(&common_);
    common_.print = 0;  // errors become exceptions, not stderr noise
    common_.error_handler = nullptr;
    common_.supernodal = CHOLMOD_AUTO;
    switch (options.ordering) {
      case Ordering::metis:
        common_.nmethods = 1;
        common_.method[0].ordering = CHOLMOD_METIS;
        break;
      case Ordering::amd:
        common_.nmethods = 1;
        common_.method[0].ordering = CHOLMOD_AMD;
        break;
      case Ordering::automatic:
        common_.nmethods = 0;
        break;
    }
    common_.postorder = 1;
  }
  ~CholmodBackend() override {
    if (factor_) cholmod_free_factor(&factor_, &common_);
    cholmod_finish(&common_);
  }
  CholmodBackend(const CholmodBackend&) = delete;
  CholmodBackend& operator=(const CholmodBackend&) = delete;

  void factor(const SymmetricMatrix& M, const Progress& progress) override {
    cholmod_sparse A = view(M);
    auto t0 = Clock::now();
    if (factor_) cholmod_free_factor(&factor_, &common_);
    progress.report("analysis", 0.0);
    factor_ = cholmod_analyze(&A, &common_);
    check("symbolic analysis");
    stats_.analysis_seconds = seconds_since(t0);
    progress.report("analysis", 1.0);
    progress.check();
    numeric(A, progress);
  }

  void refactor(const SymmetricMatrix& M, const Progress& progress) override {
    if (!factor_) return factor(M, progress);
    cholmod_sparse A = view(M);
    numeric(A, progress);
  }

  BackendSolve solve(const Eigen::MatrixXd& B, Eigen::MatrixXd& X, const Progress&) override {
    cholmod_dense b{};
    b.nrow = static_cast<std::size_t>(B.rows());
    b.ncol = static_cast<std::size_t>(B.cols());
    b.nzmax = b.nrow * b.ncol;
    b.d = b.nrow;
    b.x = const_cast<double*>(B.data());
    b.z = nullptr;
    b.xtype = CHOLMOD_REAL;
    b.dtype = CHOLMOD_DOUBLE;
    cholmod_dense* x = cholmod_solve(CHOLMOD_A, factor_, &b, &common_);
    if (!x) check("solve");
    X.resize(B.rows(), B.cols());
    const double* xs = static_cast<const double*>(x->x);
    for (Eigen::Index c = 0; c < B.cols(); ++c)
      for (Eigen::Index r = 0; r < B.rows(); ++r)
        X(r, c) = xs[static_cast<std::size_t>(c) * x->d + static_cast<std::size_t>(r)];
    cholmod_free_dense(&x, &common_);
    return {};
  }

  [[nodiscard]] bool direct() const override { return true; }

 private:
  static cholmod_sparse view(const SymmetricMatrix& M) {
    cholmod_sparse A{};
    A.nrow = static_cast<std::size_t>(M.rows());
    A.ncol = static_cast<std::size_t>(M.cols());
    A.nzmax = static_cast<std::size_t>(M.nonZeros());
    A.p = const_cast<int*>(M.outerIndexPtr());
    A.i = const_cast<int*>(M.innerIndexPtr());
    A.x = const_cast<double*>(M.valuePtr());
    A.nz = nullptr;
    A.z = nullptr;
    A.stype = -1;  // use the lower triangle only
    A.itype = CHOLMOD_INT;
    A.xtype = CHOLMOD_REAL;
    A.dtype = CHOLMOD_DOUBLE;
    A.sorted = 1;
    A.packed = 1;
    return A;
  }

  void numeric(cholmod_sparse& A, const Progress& progress) {
    auto t0 = Clock::now();
    progress.report("factorization", 0.0);
    // BLAS runs single-threaded during the factorization: OpenBLAS rounds
    // differently for different thread counts (results must not depend on
    // SolverOptions::threads), concurrent factorizations from pipeline threads
    // must not oversubscribe, and on 2 cores a second BLAS thread measured no
    // gain (tools/bench/bench_solver). The host's setting is restored afterwards.
    const BlasThreadsGuard blas(1);
    cholmod_factorize(&A, factor_, &common_);
    check("factorization");
    if (common_.status == CHOLMOD_NOT_POSDEF)
      throw SolverError(
          "the system is not positive definite (column " + std::to_string(factor_->minor) +
          "): a part of the mesh is not constrained, or the constraints are degenerate");
    stats_.factorization_seconds = seconds_since(t0);
    stats_.supernodal = factor_->is_super != 0;
    stats_.nnz_factor = static_cast<std::size_t>(common_.lnz);
    stats_.flops = common_.fl;
    stats_.memory_bytes = common_.memory_usage;
    progress.report("factorization", 1.0);
  }

  void check(const char* what) {
    if (common_.status == CHOLMOD_OUT_OF_MEMORY)
      throw SolverError(std::string("CHOLMOD ran out of memory during ") + what +
                        " (try --solver cg for very large meshes)");
    if (common_.status < 0)
      throw SolverError(std::string("CHOLMOD failed during ") + what + " (status " +
                        std::to_string(common_.status) + ")");
  }

  SolverOptions options_;
  cholmod_common common_{};
  cholmod_factor* factor_ = nullptr;
};

// ------------------------------------------------------------------ Eigen LDL^T
class EigenLdltBackend final : public Backend {
 public:
  explicit EigenLdltBackend(const SolverOptions&) {}

  void factor(const SymmetricMatrix& M, const Progress& progress) override {
    auto t0 = Clock::now();
    progress.report("analysis", 0.0);
    ldlt_.analyzePattern(M);
    stats_.analysis_seconds = seconds_since(t0);
    progress.check();
    numeric(M, progress);
  }
  void refactor(const SymmetricMatrix& M, const Progress& progress) override { numeric(M, progress); }

  BackendSolve solve(const Eigen::MatrixXd& B, Eigen::MatrixXd& X, const Progress&) override {
    X = ldlt_.solve(B);
    if (ldlt_.info() != Eigen::Success) throw SolverError("Eigen LDL^T solve failed");
    return {};
  }
  [[nodiscard]] bool direct() const override { return true; }

 private:
  void numeric(const SymmetricMatrix& M, const Progress& progress) {
    auto t0 = Clock::now();
    progress.report("factorization", 0.0);
    ldlt_.factorize(M);
    if (ldlt_.info() != Eigen::Success)
      throw SolverError("Eigen LDL^T factorization failed (numerical issue)");
    const auto& D = ldlt_.vectorD();
    Eigen::Index bad = -1;
    for (Eigen::Index i = 0; i < D.size(); ++i)
      if (!(D(i) > 0.0)) {
        bad = i;
        break;
      }
    if (bad >= 0)
      throw SolverError("the system is not positive definite (pivot " + std::to_string(bad) +
                        "): a part of the mesh is not constrained, or the constraints are degenerate");
    stats_.factorization_seconds = seconds_since(t0);
    stats_.nnz_factor = static_cast<std::size_t>(ldlt_.matrixL().nestedExpression().nonZeros()) +
                        static_cast<std::size_t>(M.rows());
    stats_.memory_bytes = stats_.nnz_factor * (sizeof(double) + sizeof(int));
    progress.report("factorization", 1.0);
  }

  Eigen::SimplicialLDLT<SymmetricMatrix, Eigen::Lower, Eigen::AMDOrdering<int>> ldlt_;
};

// ------------------------------------------------------------------ conjugate gradient
class CgBackend final : public Backend {
 public:
  explicit CgBackend(const SolverOptions& options) : options_(options) {}

  void factor(const SymmetricMatrix& M, const Progress& progress) override {
    M_ = &M;
    refactor(M, progress);
  }
  void refactor(const SymmetricMatrix& M, const Progress&) override {
    M_ = &M;
    const Eigen::Index n = M.rows();
    inv_diag_.resize(n);
    for (Eigen::Index j = 0; j < n; ++j) {
      const double d = M.coeff(j, j);
      if (!(d > 0.0))
        throw SolverError("the system has a zero diagonal at unknown " + std::to_string(j) +
                          ": a vertex is not constrained");
      inv_diag_(j) = 1.0 / d;
    }
    stats_.memory_bytes = static_cast<std::size_t>(n) * sizeof(double) * 16;
  }

  BackendSolve solve(const Eigen::MatrixXd& B, Eigen::MatrixXd& X, const Progress& progress) override {
    const int threads = resolve_threads(options_.threads);
    const Eigen::Index n = B.rows(), k = B.cols();
    const auto N = static_cast<std::ptrdiff_t>(n);
    if (X.rows() != n || X.cols() != k) X = Eigen::MatrixXd::Zero(n, k);
    Eigen::MatrixXd R(n, k), Z(n, k), P(n, k), Q(n, k);
    symmetric_multiply(*M_, X, Q, threads);
    R = B - Q;
    std::vector<double> bnorm(static_cast<std::size_t>(k)), rz(static_cast<std::size_t>(k));
    std::vector<bool> done(static_cast<std::size_t>(k), false);
    for (Eigen::Index c = 0; c < k; ++c) {
      const double* b = B.col(c).data();
      bnorm[static_cast<std::size_t>(c)] = std::sqrt(deterministic_sum(N, threads, [&](std::ptrdiff_t i) { return b[i] * b[i]; }));
    }
    auto precondition = [&] {
#pragma omp parallel for schedule(static) num_threads(threads)
      for (std::ptrdiff_t i = 0; i < N; ++i)
        for (Eigen::Index c = 0; c < k; ++c) Z(i, c) = inv_diag_(i) * R(i, c);
    };
    auto dot = [&](const Eigen::MatrixXd& U, const Eigen::MatrixXd& W, Eigen::Index c) {
      const double* u = U.col(c).data();
      const double* w = W.col(c).data();
      return deterministic_sum(N, threads, [&](std::ptrdiff_t i) { return u[i] * w[i]; });
    };
    auto converged = [&](Eigen::Index c) {
      const double rn = std::sqrt(dot(R, R, c));
      const double bn = bnorm[static_cast<std::size_t>(c)];
      return bn == 0.0 ? rn == 0.0 : rn <= options_.cg_tolerance * bn;
    };
    precondition();
    P = Z;
    for (Eigen::Index c = 0; c < k; ++c) {
      rz[static_cast<std::size_t>(c)] = dot(R, Z, c);
      done[static_cast<std::size_t>(c)] = converged(c);
    }
    BackendSolve result;
    auto all_done = [&] {
      for (bool d : done)
        if (!d) return false;
      return true;
    };
    const double log_target = std::log(std::max(options_.cg_tolerance, 1e-300));
    int it = 0;
    while (!all_done() && it < options_.cg_max_iterations) {
      ++it;
      symmetric_multiply(*M_, P, Q, threads);
      double worst = 0.0;
      for (Eigen::Index c = 0; c < k; ++c) {
        const auto cs = static_cast<std::size_t>(c);
        if (done[cs]) continue;
        const double pq = dot(P, Q, c);
        if (!(pq > 0.0)) {  // exact solution reached or breakdown
          done[cs] = true;
          continue;
        }
        const double alpha = rz[cs] / pq;
        X.col(c) += alpha * P.col(c);
        R.col(c) -= alpha * Q.col(c);
      }
      precondition();
      for (Eigen::Index c = 0; c < k; ++c) {
        const auto cs = static_cast<std::size_t>(c);
        if (done[cs]) continue;
        if (converged(c)) {
          done[cs] = true;
          continue;
        }
        const double rz_new = dot(R, Z, c);
        const double beta = rz_new / rz[cs];
        rz[cs] = rz_new;
        P.col(c) = Z.col(c) + beta * P.col(c);
        const double bn = bnorm[cs] > 0 ? bnorm[cs] : 1.0;
        worst = std::max(worst, std::sqrt(dot(R, R, c)) / bn);
      }
      if (it % 8 == 0) {
        progress.check();
        if (worst > 0.0)
          progress.report("conjugate gradient",
                          std::clamp(std::log(worst) / log_target, 0.0, 1.0));
      }
    }
    result.iterations = it;
    result.converged = all_done();
    return result;
  }
  [[nodiscard]] bool direct() const override { return false; }

 private:
  SolverOptions options_;
  const SymmetricMatrix* M_ = nullptr;
  Eigen::VectorXd inv_diag_;
};

}  // namespace

void symmetric_multiply(const SymmetricMatrix& M, const Eigen::MatrixXd& X, Eigen::MatrixXd& Y, int threads) {
  const Eigen::Index n = M.rows(), k = X.cols();
  Y.resize(n, k);
  const int* outer = M.outerIndexPtr();
  const int* inner = M.innerIndexPtr();
  const double* val = M.valuePtr();
  // Column j of a symmetric matrix equals row j: y_j = sum_i M_ij x_i.
#pragma omp parallel for schedule(static) num_threads(threads)
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index c = 0; c < k; ++c) {
      double s = 0.0;
      const double* x = X.col(c).data();
      for (int p = outer[j]; p < outer[j + 1]; ++p) s += val[p] * x[inner[p]];
      Y(j, c) = s;
    }
  }
}

int blas_threads() {
  using GetThreads = int (*)();
  static GetThreads fn = [] {
    void* sym = dlsym(RTLD_DEFAULT, "openblas_get_num_threads");
    return reinterpret_cast<GetThreads>(sym);
  }();
  return fn ? fn() : 0;
}

bool set_blas_threads(int threads) {
  using SetThreads = void (*)(int);
  static SetThreads fn = [] {
    void* sym = dlsym(RTLD_DEFAULT, "openblas_set_num_threads");
    return reinterpret_cast<SetThreads>(sym);
  }();
  if (!fn) return false;
  fn(threads);
  return true;
}

std::unique_ptr<Backend> make_cholmod_backend(const SolverOptions& o) { return std::make_unique<CholmodBackend>(o); }
std::unique_ptr<Backend> make_eigen_ldlt_backend(const SolverOptions& o) { return std::make_unique<EigenLdltBackend>(o); }
std::unique_ptr<Backend> make_cg_backend(const SolverOptions& o) { return std::make_unique<CgBackend>(o); }

}  // namespace fairmesh::detail
