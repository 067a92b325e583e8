// Linear-algebra backends: CHOLMOD, Eigen's simplicial LDL^T, and a
// Jacobi-preconditioned block conjugate gradient.

#include <cholmod.h>
#include <dlfcn.h>

#include <Eigen/SparseCholesky>
#include <chrono>
#include <cmath>
#include <mutex>
#include <string>
#include <vector>

#include "core/counted_override.hpp"
#include "core/parallel.hpp"
#include "core/timing.hpp"
#include "fairmesh/core/error.hpp"
#include "solve/solver_internal.hpp"

namespace fairmesh::detail {

namespace {

using Clock = std::chrono::steady_clock;

// Runs BLAS single-threaded while any factorization of this process is in
// flight, and restores the host's setting when the last one ends (OpenBLAS's
// setter is not safe to call while BLAS runs, and factorizations may run
// concurrently). One BLAS thread keeps results bit-identical for any thread count.
struct BlasSingleThreaded {
  using Saved = int;  // the host's BLAS thread count
  static int apply() {
    const int n = blas_threads();
    if (n > 1) set_blas_threads(1);
    return n;
  }
  static void restore(int n) {
    if (n > 1) set_blas_threads(n);
  }
};
using BlasThreadsGuard = CountedOverride<BlasSingleThreaded>;

// ------------------------------------------------------------------ CHOLMOD
class CholmodBackend final : public Backend {
 public:
  CholmodBackend(const SolverOptions& options, ConstraintSets constraints)
      : options_(options), constraints_(std::move(constraints)) {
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
    {
      // METIS (through GKlib) keeps its random number generator in global state:
      // concurrent orderings (meshes solved in parallel by a pipeline) race on it
      // and may yield different permutations, hence results differing in the
      // last bits between runs. One analysis at a time keeps every solve
      // deterministic; the factorization itself runs concurrently.
      static std::mutex analysis_mutex;
      std::lock_guard lock(analysis_mutex);
      std::vector<int> perm;
      if (options_.ordering == Ordering::metis) {
        const std::vector<int> constraints = constraints_ ? constraints_() : std::vector<int>{};
        if (constraints.size() == static_cast<std::size_t>(M.rows())) {
          perm.resize(constraints.size());
          if (!cholmod_camd(&A, nullptr, 0, const_cast<int*>(constraints.data()), perm.data(),
                            &common_))
            perm.clear();
        }
        if (perm.empty()) perm = metis_ordering(M);
      }
      if (!perm.empty()) {
        common_.method[0].ordering = CHOLMOD_GIVEN;
        factor_ = cholmod_analyze_p(&A, perm.data(), nullptr, 0, &common_);
        common_.method[0].ordering = CHOLMOD_METIS;
      } else {
        factor_ = cholmod_analyze(&A, &common_);
      }
    }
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
    cholmod_dense* x = nullptr;
    {
      const BlasThreadsGuard blas;  // supernodal solves run on BLAS too
      x = cholmod_solve(CHOLMOD_A, factor_, &b, &common_);
    }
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
    const BlasThreadsGuard blas;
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
      throw SolverError(
          std::string("CHOLMOD ran out of memory during ") + what +
          " (the conjugate_gradient backend needs far less memory on very large meshes)");
    if (common_.status < 0)
      throw SolverError(std::string("CHOLMOD failed during ") + what + " (status " +
                        std::to_string(common_.status) + ")");
  }

  SolverOptions options_;
  ConstraintSets constraints_;  // CAMD constraint sets replacing METIS on M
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
  void refactor(const SymmetricMatrix& M, const Progress& progress) override {
    numeric(M, progress);
  }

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
      throw SolverError(
          "the system is not positive definite (pivot " + std::to_string(bad) +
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
// Jacobi-preconditioned CG on k right-hand sides at once (one pass over M per
// iteration for all of them). Vectors are stored interleaved (n by k, row-major)
// for locality; every reduction goes over fixed chunks of rows in a fixed order,
// so the iterates are bit-identical for any thread count. Three parallel passes
// per iteration: M p with p.q, the x/r/z update with r.z and r.r, and p = z + beta p.
// The state of one conjugate-gradient solve: the interleaved vectors (n by k,
// row-major) and the per-chunk partial sums, part[(chunk*k + c)*2 + slot].
struct CgWork {
  CgWork(const SymmetricMatrix& M, const NormalOperator* A, const std::vector<double>& inv_diag,
         std::ptrdiff_t rows, int columns, int thread_count)
      : op(A),
        n(rows),
        k(columns),
        threads(thread_count),
        chunks((rows + reduction_chunk - 1) / reduction_chunk),
        par(rows > parallel_threshold),
        outer(M.outerIndexPtr()),
        inner(M.innerIndexPtr()),
        val(M.valuePtr()),
        inv_diag(inv_diag) {
    const auto sz = static_cast<std::size_t>(n) * static_cast<std::size_t>(k);
    x.resize(sz);
    r.resize(sz);
    z.resize(sz);
    p.resize(sz);
    q.resize(sz);
    if (op) t.resize((op->a_outer->size() - 1) * static_cast<std::size_t>(k));
    part.resize(static_cast<std::size_t>(chunks * k * 2));
  }

  /// The sum over chunks, in chunk order, of part slot `slot` of column c.
  [[nodiscard]] double total(int c, int slot) const {
    double s = 0.0;
    for (std::ptrdiff_t ch = 0; ch < chunks; ++ch)
      s += part[static_cast<std::size_t>((ch * k + c) * 2 + slot)];
    return s;
  }

  /// t = A_F v (matrix-free only).
  void multiply_rows(const std::vector<double>& v) {
    const auto m = static_cast<std::ptrdiff_t>(op->a_outer->size() - 1);
    const std::size_t* a_outer = op->a_outer->data();
    const int* a_free = op->a_free->data();
    const double* a_val = op->a_val->data();
    const int cols = k;
#pragma omp parallel for schedule(static) num_threads(threads) if (par)
    for (std::ptrdiff_t r = 0; r < m; ++r) {
      double* tr = t.data() + r * cols;
      for (int c = 0; c < cols; ++c) tr[c] = 0.0;
      for (std::size_t e = a_outer[r]; e < a_outer[r + 1]; ++e) {
        if (a_free[e] < 0) continue;
        const double a = a_val[e];
        const double* vc = v.data() + static_cast<std::ptrdiff_t>(a_free[e]) * cols;
        for (int c = 0; c < cols; ++c) tr[c] += a * vc[c];
      }
    }
  }

  /// q = M v (or A_F^T (A_F v)), and part slot 0 = v.q per chunk.
  void multiply(const std::vector<double>& v) {
    const std::ptrdiff_t rows = n, nchunks = chunks;
    const int cols = k;
    if (op) multiply_rows(v);
#pragma omp parallel for schedule(static) num_threads(threads) if (par)
    for (std::ptrdiff_t ch = 0; ch < nchunks; ++ch) {
      const std::ptrdiff_t begin = ch * reduction_chunk,
                           end = std::min(rows, (ch + 1) * reduction_chunk);
      for (std::ptrdiff_t j = begin; j < end; ++j) {
        double* qj = q.data() + j * cols;
        for (int c = 0; c < cols; ++c) qj[c] = 0.0;
        if (op) {
          const std::size_t* at_outer = op->at_outer->data();
          for (std::size_t e = at_outer[j]; e < at_outer[j + 1]; ++e) {
            const double a = (*op->at_val)[e];
            const double* tc = t.data() + static_cast<std::ptrdiff_t>((*op->at_row)[e]) * cols;
            for (int c = 0; c < cols; ++c) qj[c] += a * tc[c];
          }
          continue;
        }
        for (int e = outer[j]; e < outer[j + 1]; ++e) {
          const double a = val[e];
          const double* vc = v.data() + static_cast<std::ptrdiff_t>(inner[e]) * cols;
          for (int c = 0; c < cols; ++c) qj[c] += a * vc[c];
        }
      }
      for (int c = 0; c < cols; ++c) {
        double acc = 0.0;
        for (std::ptrdiff_t j = begin; j < end; ++j)
          acc +=
              v[static_cast<std::size_t>(j * cols + c)] * q[static_cast<std::size_t>(j * cols + c)];
        part[static_cast<std::size_t>((ch * cols + c) * 2)] = acc;
      }
    }
  }

  /// After multiply(x): r = b - M x; z = D^-1 r; p = z; part slot 0 = r.z, slot 1 = b.b.
  void start(const Eigen::MatrixXd& B) {
    const std::ptrdiff_t rows = n, nchunks = chunks;
    const int cols = k;
#pragma omp parallel for schedule(static) num_threads(threads) if (par)
    for (std::ptrdiff_t ch = 0; ch < nchunks; ++ch) {
      const std::ptrdiff_t end = std::min(rows, (ch + 1) * reduction_chunk);
      for (int c = 0; c < cols; ++c) {
        double s_rz = 0.0, s_bb = 0.0;
        for (std::ptrdiff_t j = ch * reduction_chunk; j < end; ++j) {
          const auto idx = static_cast<std::size_t>(j * cols + c);
          const double bj = B(j, c);
          r[idx] = bj - q[idx];
          z[idx] = inv_diag[static_cast<std::size_t>(j)] * r[idx];
          p[idx] = z[idx];
          s_rz += r[idx] * z[idx];
          s_bb += bj * bj;
        }
        part[static_cast<std::size_t>((ch * cols + c) * 2)] = s_rz;
        part[static_cast<std::size_t>((ch * cols + c) * 2 + 1)] = s_bb;
      }
    }
  }

  /// r.r of column c, summed in row order.
  [[nodiscard]] double residual_squared(int c) const {
    double s = 0.0;
    for (std::ptrdiff_t j = 0; j < n; ++j)
      s += r[static_cast<std::size_t>(j * k + c)] * r[static_cast<std::size_t>(j * k + c)];
    return s;
  }

  /// x += alpha p, r -= alpha q, z = D^-1 r (columns with alpha != 0); part slot 0 =
  /// r.z, slot 1 = r.r.
  void step(const std::vector<double>& alpha) {
    const std::ptrdiff_t rows = n, nchunks = chunks;
    const int cols = k;
#pragma omp parallel for schedule(static) num_threads(threads) if (par)
    for (std::ptrdiff_t ch = 0; ch < nchunks; ++ch) {
      const std::ptrdiff_t end = std::min(rows, (ch + 1) * reduction_chunk);
      for (int c = 0; c < cols; ++c) {
        const double a = alpha[static_cast<std::size_t>(c)];
        double s_rz = 0.0, s_rr = 0.0;
        if (a != 0.0) {
          for (std::ptrdiff_t j = ch * reduction_chunk; j < end; ++j) {
            const auto idx = static_cast<std::size_t>(j * cols + c);
            x[idx] += a * p[idx];
            r[idx] -= a * q[idx];
            z[idx] = inv_diag[static_cast<std::size_t>(j)] * r[idx];
            s_rz += r[idx] * z[idx];
            s_rr += r[idx] * r[idx];
          }
        }
        part[static_cast<std::size_t>((ch * cols + c) * 2)] = s_rz;
        part[static_cast<std::size_t>((ch * cols + c) * 2 + 1)] = s_rr;
      }
    }
  }

  /// p = z + beta p for the columns not done.
  void new_directions(const std::vector<double>& beta, const std::vector<char>& done) {
    const std::ptrdiff_t rows = n;
    const int cols = k;
#pragma omp parallel for schedule(static) num_threads(threads) if (par)
    for (std::ptrdiff_t j = 0; j < rows; ++j)
      for (int c = 0; c < cols; ++c) {
        if (done[static_cast<std::size_t>(c)]) continue;
        const auto idx = static_cast<std::size_t>(j * cols + c);
        p[idx] = z[idx] + beta[static_cast<std::size_t>(c)] * p[idx];
      }
  }

  const NormalOperator* op;  // matrix-free: M = A_F^T A_F never formed
  const std::ptrdiff_t n;
  const int k;
  const int threads;
  const std::ptrdiff_t chunks;
  const bool par;
  const int* outer;
  const int* inner;
  const double* val;
  const std::vector<double>& inv_diag;
  std::vector<double> x, r, z, p, q, t, part;  // t: A_F v, matrix-free only
};

class CgBackend final : public Backend {
 public:
  CgBackend(const SolverOptions& options, const NormalOperator* matrix_free) : options_(options) {
    if (matrix_free) op_ = *matrix_free;
  }

  void factor(const SymmetricMatrix& M, const Progress& progress) override {
    refactor(M, progress);
  }
  void refactor(const SymmetricMatrix& M, const Progress&) override {
    M_ = &M;
    const bool free = op_.a_outer != nullptr;
    const std::vector<double> diag = free ? normal_diagonal(op_) : std::vector<double>{};
    const Eigen::Index n = free ? op_.unknowns : M.rows();
    inv_diag_.resize(static_cast<std::size_t>(n));
    for (Eigen::Index j = 0; j < n; ++j) {
      const double d = free ? diag[static_cast<std::size_t>(j)] : M.coeff(j, j);
      if (!(d > 0.0))
        throw SolverError("the system has a zero diagonal at unknown " + std::to_string(j) +
                          ": a vertex is not constrained");
      inv_diag_[static_cast<std::size_t>(j)] = 1.0 / d;
    }
    stats_.memory_bytes = static_cast<std::size_t>(n) * sizeof(double) * 14;
    if (free) stats_.memory_bytes += (op_.a_outer->size() - 1) * 3 * sizeof(double);
  }

  BackendSolve solve(const Eigen::MatrixXd& B, Eigen::MatrixXd& X,
                     const Progress& progress) override {
    const int threads = resolve_threads(options_.threads);
    const std::ptrdiff_t n = B.rows();
    const int k = static_cast<int>(B.cols());
    CgWork w(*M_, op_.a_outer ? &op_ : nullptr, inv_diag_, n, k, threads);
    const bool warm = X.rows() == B.rows() && X.cols() == B.cols();
    for (std::ptrdiff_t i = 0; i < n; ++i)
      for (int c = 0; c < k; ++c) w.x[static_cast<std::size_t>(i * k + c)] = warm ? X(i, c) : 0.0;

    // r = b - M x; z = D^-1 r; p = z
    w.multiply(w.x);
    std::vector<double> bnorm(static_cast<std::size_t>(k), 0.0),
        rz(static_cast<std::size_t>(k), 0.0), rr(static_cast<std::size_t>(k), 0.0),
        alpha(static_cast<std::size_t>(k), 0.0), beta(static_cast<std::size_t>(k), 0.0);
    w.start(B);
    for (int c = 0; c < k; ++c) {
      rz[static_cast<std::size_t>(c)] = w.total(c, 0);
      bnorm[static_cast<std::size_t>(c)] = std::sqrt(w.total(c, 1));
    }
    // initial residual norms
    std::vector<char> done(static_cast<std::size_t>(k), 0);
    for (int c = 0; c < k; ++c) rr[static_cast<std::size_t>(c)] = w.residual_squared(c);
    auto converged = [&](int c) {
      const double rn = std::sqrt(rr[static_cast<std::size_t>(c)]);
      const double bn = bnorm[static_cast<std::size_t>(c)];
      return bn == 0.0 ? rn == 0.0 : rn <= options_.cg_tolerance * bn;
    };
    int active = 0;
    for (int c = 0; c < k; ++c) active += !(done[static_cast<std::size_t>(c)] = converged(c));

    const double log_target = std::log(std::max(options_.cg_tolerance, 1e-300));
    int it = 0;
    while (active > 0 && it < options_.cg_max_iterations) {
      ++it;
      w.multiply(w.p);
      for (int c = 0; c < k; ++c) {
        const auto cs = static_cast<std::size_t>(c);
        const double pq = w.total(c, 0);
        if (done[cs] || !(pq > 0.0)) {
          if (!done[cs]) {  // breakdown: the direction carries no energy
            done[cs] = 1;
            --active;
          }
          alpha[cs] = 0.0;
        } else {
          alpha[cs] = rz[cs] / pq;
        }
      }
      w.step(alpha);
      double worst = 0.0;
      for (int c = 0; c < k; ++c) {
        const auto cs = static_cast<std::size_t>(c);
        beta[cs] = 0.0;
        if (done[cs]) continue;
        const double rz_new = w.total(c, 0);
        rr[cs] = w.total(c, 1);
        if (converged(c)) {
          done[cs] = 1;
          --active;
          alpha[cs] = 0.0;
          continue;
        }
        beta[cs] = rz_new / rz[cs];
        rz[cs] = rz_new;
        const double bn = bnorm[cs] > 0 ? bnorm[cs] : 1.0;
        worst = std::max(worst, std::sqrt(rr[cs]) / bn);
      }
      if (active == 0) break;
      w.new_directions(beta, done);
      if (it % 8 == 0) {
        progress.check();
        if (worst > 0.0)
          progress.report("conjugate gradient", std::clamp(std::log(worst) / log_target, 0.0, 1.0));
      }
    }
    X.resize(n, k);
    for (std::ptrdiff_t i = 0; i < n; ++i)
      for (int c = 0; c < k; ++c) X(i, c) = w.x[static_cast<std::size_t>(i * k + c)];
    BackendSolve result;
    result.iterations = it;
    result.converged = active == 0;
    for (int c = 0; c < k; ++c)
      if (!converged(c)) result.converged = false;
    return result;
  }
  [[nodiscard]] bool direct() const override { return false; }

 private:
  SolverOptions options_;
  const SymmetricMatrix* M_ = nullptr;
  NormalOperator op_;  // set: matrix-free
  std::vector<double> inv_diag_;
};

}  // namespace

void symmetric_multiply(const SymmetricMatrix& M, const Eigen::MatrixXd& X, Eigen::MatrixXd& Y,
                        int threads) {
  const Eigen::Index n = M.rows(), k = X.cols();
  Y.resize(n, k);
  const int* outer = M.outerIndexPtr();
  const int* inner = M.innerIndexPtr();
  const double* val = M.valuePtr();
  // Column j of a symmetric matrix equals row j: y_j = sum_i M_ij x_i.
#pragma omp parallel for schedule(static) num_threads(threads) if (n > parallel_threshold)
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index c = 0; c < k; ++c) {
      double s = 0.0;
      const double* x = X.col(c).data();
      for (int p = outer[j]; p < outer[j + 1]; ++p) s += val[p] * x[inner[p]];
      Y(j, c) = s;
    }
  }
}

void normal_multiply(const NormalOperator& A, const Eigen::MatrixXd& X, Eigen::MatrixXd& Y,
                     int threads) {
  const auto m = static_cast<Eigen::Index>(A.a_outer->size() - 1);
  const Eigen::Index k = X.cols();
  Eigen::MatrixXd T(m, k);
#pragma omp parallel for schedule(static) num_threads(threads) if (m > parallel_threshold)
  for (Eigen::Index r = 0; r < m; ++r)
    for (Eigen::Index c = 0; c < k; ++c) {
      double s = 0.0;
      for (std::size_t e = (*A.a_outer)[static_cast<std::size_t>(r)];
           e < (*A.a_outer)[static_cast<std::size_t>(r) + 1]; ++e)
        if ((*A.a_free)[e] >= 0) s += (*A.a_val)[e] * X((*A.a_free)[e], c);
      T(r, c) = s;
    }
  const Eigen::Index n = A.unknowns;
  Y.resize(n, k);
#pragma omp parallel for schedule(static) num_threads(threads) if (n > parallel_threshold)
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index c = 0; c < k; ++c) {
      double s = 0.0;
      for (std::size_t e = (*A.at_outer)[static_cast<std::size_t>(j)];
           e < (*A.at_outer)[static_cast<std::size_t>(j) + 1]; ++e)
        s += (*A.at_val)[e] * T((*A.at_row)[e], c);
      Y(j, c) = s;
    }
}

std::vector<double> normal_diagonal(const NormalOperator& A) {
  std::vector<double> d(static_cast<std::size_t>(A.unknowns), 0.0);
  for (std::size_t j = 0; j < d.size(); ++j) {
    // A_F^T is in row order: entries of one row in this column are adjacent
    const std::size_t end = (*A.at_outer)[j + 1];
    for (std::size_t e = (*A.at_outer)[j]; e < end;) {
      double a = 0.0;
      const int row = (*A.at_row)[e];
      for (; e < end && (*A.at_row)[e] == row; ++e) a += (*A.at_val)[e];
      d[j] += a * a;
    }
  }
  return d;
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

std::unique_ptr<Backend> make_cholmod_backend(const SolverOptions& o, ConstraintSets constraints) {
  return std::make_unique<CholmodBackend>(o, std::move(constraints));
}
std::unique_ptr<Backend> make_eigen_ldlt_backend(const SolverOptions& o) {
  return std::make_unique<EigenLdltBackend>(o);
}
std::unique_ptr<Backend> make_cg_backend(const SolverOptions& o,
                                         const NormalOperator* matrix_free) {
  return std::make_unique<CgBackend>(o, matrix_free);
}

}  // namespace fairmesh::detail
