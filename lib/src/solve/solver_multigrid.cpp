// Multigrid-preconditioned conjugate gradient over a nested mesh hierarchy.
//
// The fairness-only systems of subdivision modelling (interpolate: min |L x|^2
// with the cage vertices pinned) are bi-Laplacians: their condition number grows
// like h^-4, so Jacobi-preconditioned CG needs thousands of iterations and a
// direct factorization spends seconds on the fill-reducing ordering alone. The
// refinement already gives what geometric multigrid needs: the prolongation P_l
// from each level to the next is the scheme's own refinement matrix. Coarse
// operators are Galerkin products A_{l+1} = P_l^T A_l P_l (so no rediscretisation
// and no scaling to guess), smoothing is Gauss-Seidel (forward before the coarse
// correction, backward after: a symmetric V-cycle, hence a valid preconditioner),
// and the coarsest level is factored with CHOLMOD. Pinned vertices carry no
// unknown on any level: a coarse vertex whose image on the next level is pinned
// is dropped from the coarse space, so every correction vanishes at the pins.
//
// Everything runs in a fixed order (row-parallel loops only where rows are
// independent), so the iterates are bit-identical for any thread count.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "core/parallel.hpp"
#include "core/timing.hpp"
#include "fairmesh/core/error.hpp"
#include "solve/solver_internal.hpp"

namespace fairmesh::detail {

namespace {

using Clock = std::chrono::steady_clock;

// n by k blocks of vectors, row-major (the k right-hand sides of a row together).
using Block = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Y = A X for compressed storage given by its arrays (row-major, or a symmetric
// column-major matrix, whose column j is its row j). K > 0: the number of
// right-hand sides known at compile time (the common x, y, z case).
template <int K>
void spmm(Eigen::Index n, const int* outer, const int* inner, const double* val, const Block& X,
          Block& Y, int threads) {
  const Eigen::Index k = K > 0 ? K : X.cols();
  Y.resize(n, k);
  const double* x = X.data();
  double* y = Y.data();
#pragma omp parallel for schedule(static) num_threads(threads) if (n > parallel_threshold)
  for (Eigen::Index j = 0; j < n; ++j) {
    double acc[K > 0 ? K : 8];
    for (Eigen::Index c0 = 0; c0 < k; c0 += 8) {
      const Eigen::Index w = K > 0 ? K : std::min<Eigen::Index>(8, k - c0);
      for (Eigen::Index c = 0; c < w; ++c) acc[c] = 0.0;
      for (int p = outer[j]; p < outer[j + 1]; ++p) {
        const double a = val[p];
        const double* xi = x + static_cast<Eigen::Index>(inner[p]) * k + c0;
        for (Eigen::Index c = 0; c < w; ++c) acc[c] += a * xi[c];
      }
      for (Eigen::Index c = 0; c < w; ++c) y[j * k + c0 + c] = acc[c];
    }
  }
}

template <class Matrix>
void multiply_any(const Matrix& A, const Block& X, Block& Y, int threads) {
  if (X.cols() == 3)
    spmm<3>(A.outerSize(), A.outerIndexPtr(), A.innerIndexPtr(), A.valuePtr(), X, Y, threads);
  else
    spmm<0>(A.outerSize(), A.outerIndexPtr(), A.innerIndexPtr(), A.valuePtr(), X, Y, threads);
}
void multiply(const SymmetricMatrix& A, const Block& X, Block& Y, int threads) {
  multiply_any(A, X, Y, threads);
}
// Y = R X for a row-major sparse R (prolongation P or restriction P^T).
void apply(const SparseMatrix& R, const Block& X, Block& Y, int threads) {
  multiply_any(R, X, Y, threads);
}

// One Gauss-Seidel sweep on A x = b in place, rows in increasing (forward) or
// decreasing order; K as in spmm (k <= 8 when K = 0).
template <int K>
void gauss_seidel_sweep(const SymmetricMatrix& A, const std::vector<double>& inv_diag,
                        const Block& b, Block& x, bool forward) {
  const Eigen::Index n = A.rows(), k = K > 0 ? K : b.cols();
  const int* outer = A.outerIndexPtr();
  const int* inner = A.innerIndexPtr();
  const double* val = A.valuePtr();
  const double* bd = b.data();
  double* xd = x.data();
  double s[K > 0 ? K : 8];
  for (Eigen::Index step = 0; step < n; ++step) {
    const Eigen::Index j = forward ? step : n - 1 - step;
    for (Eigen::Index c = 0; c < k; ++c) s[c] = bd[j * k + c];
    for (int p = outer[j]; p < outer[j + 1]; ++p) {
      const double a = val[p];
      const double* xi = xd + static_cast<Eigen::Index>(inner[p]) * k;
      for (Eigen::Index c = 0; c < k; ++c) s[c] -= a * xi[c];
    }
    // the loop above also took the diagonal term a_jj x_j away: add it back
    const double d = inv_diag[static_cast<std::size_t>(j)];
    double* xj = xd + j * k;
    for (Eigen::Index c = 0; c < k; ++c) xj[c] += s[c] * d;
  }
}

// C = A B for compressed row-major operands given by their arrays (a symmetric
// column-major matrix passes as its own transpose). Rows in parallel, each with
// a dense accumulator; columns sorted per row; the result is the same for any
// thread count.
struct Csr {
  Eigen::Index rows = 0, cols = 0;
  std::vector<int> outer, inner;
  std::vector<double> val;
};
struct CsrView {
  Eigen::Index rows, cols;
  const int *outer, *inner;
  const double* val;
};
template <class M>
CsrView view(const M& m) {
  return {m.rows(), m.cols(), m.outerIndexPtr(), m.innerIndexPtr(), m.valuePtr()};
}
CsrView view(const Csr& m) {
  return {m.rows, m.cols, m.outer.data(), m.inner.data(), m.val.data()};
}
Csr multiply_sparse(const CsrView& A, const CsrView& B, int threads) {
  const Eigen::Index rows = A.rows, cols = B.cols;
  const int* a_outer = A.outer;
  const int* a_inner = A.inner;
  const double* a_val = A.val;
  const int* b_outer = B.outer;
  const int* b_inner = B.inner;
  const double* b_val = B.val;
  const std::ptrdiff_t chunk = 2048;
  const std::ptrdiff_t chunks = (rows + chunk - 1) / chunk;
  std::vector<std::vector<int>> c_inner(static_cast<std::size_t>(chunks));
  std::vector<std::vector<double>> c_val(static_cast<std::size_t>(chunks));
  std::vector<int> row_nnz(static_cast<std::size_t>(rows), 0);
#pragma omp parallel num_threads(threads) if (rows > parallel_threshold)
  {
    std::vector<double> acc(static_cast<std::size_t>(cols), 0.0);
    std::vector<int> mark(static_cast<std::size_t>(cols), -1);
    std::vector<int> list;
#pragma omp for schedule(static)
    for (std::ptrdiff_t ch = 0; ch < chunks; ++ch) {
      auto& ci = c_inner[static_cast<std::size_t>(ch)];
      auto& cv = c_val[static_cast<std::size_t>(ch)];
      const std::ptrdiff_t end = std::min<std::ptrdiff_t>(rows, (ch + 1) * chunk);
      for (std::ptrdiff_t i = ch * chunk; i < end; ++i) {
        list.clear();
        for (int p = a_outer[i]; p < a_outer[i + 1]; ++p) {
          const double a = a_val[p];
          const int j = a_inner[p];
          for (int q = b_outer[j]; q < b_outer[j + 1]; ++q) {
            const int c = b_inner[q];
            if (mark[static_cast<std::size_t>(c)] != static_cast<int>(i)) {
              mark[static_cast<std::size_t>(c)] = static_cast<int>(i);
              acc[static_cast<std::size_t>(c)] = 0.0;
              list.push_back(c);
            }
            acc[static_cast<std::size_t>(c)] += a * b_val[q];
          }
        }
        std::sort(list.begin(), list.end());
        for (int c : list) {
          ci.push_back(c);
          cv.push_back(acc[static_cast<std::size_t>(c)]);
        }
        row_nnz[static_cast<std::size_t>(i)] = static_cast<int>(list.size());
      }
    }
  }
  Csr C;
  C.rows = rows;
  C.cols = cols;
  C.outer.resize(static_cast<std::size_t>(rows) + 1);
  C.outer[0] = 0;
  for (Eigen::Index i = 0; i < rows; ++i)
    C.outer[static_cast<std::size_t>(i) + 1] =
        C.outer[static_cast<std::size_t>(i)] + row_nnz[static_cast<std::size_t>(i)];
  C.inner.reserve(static_cast<std::size_t>(C.outer.back()));
  C.val.reserve(static_cast<std::size_t>(C.outer.back()));
  for (std::ptrdiff_t ch = 0; ch < chunks; ++ch) {
    const auto& ci = c_inner[static_cast<std::size_t>(ch)];
    const auto& cv = c_val[static_cast<std::size_t>(ch)];
    C.inner.insert(C.inner.end(), ci.begin(), ci.end());
    C.val.insert(C.val.end(), cv.begin(), cv.end());
  }
  return C;
}

// The Galerkin operator P^T A P of a symmetric A (both triangles stored).
SymmetricMatrix galerkin(const SymmetricMatrix& A, const SparseMatrix& P, const SparseMatrix& PT,
                         int threads) {
  const Csr AP = multiply_sparse(view(A), view(P), threads);
  const Csr G = multiply_sparse(view(PT), view(AP), threads);
  // symmetric up to rounding: the row-major arrays serve as the column-major ones
  SymmetricMatrix out(G.rows, G.cols);
  out.resizeNonZeros(static_cast<Eigen::Index>(G.val.size()));
  std::copy(G.outer.begin(), G.outer.end(), out.outerIndexPtr());
  std::copy(G.inner.begin(), G.inner.end(), out.innerIndexPtr());
  std::copy(G.val.begin(), G.val.end(), out.valuePtr());
  return out;
}

// Per column c: sum_i u(i, c) v(i, c), over fixed chunks added in order.
std::vector<double> column_dots(const Block& u, const Block& v, int threads) {
  const Eigen::Index n = u.rows(), k = u.cols();
  const std::ptrdiff_t chunks = (n + reduction_chunk - 1) / reduction_chunk;
  std::vector<double> part(static_cast<std::size_t>(chunks * k), 0.0);
  const double* ud = u.data();
  const double* vd = v.data();
#pragma omp parallel for schedule(static) num_threads(threads) if (n > parallel_threshold)
  for (std::ptrdiff_t ch = 0; ch < chunks; ++ch) {
    const std::ptrdiff_t end = std::min<std::ptrdiff_t>(n, (ch + 1) * reduction_chunk);
    double* acc = part.data() + ch * k;
    for (std::ptrdiff_t i = ch * reduction_chunk * k; i < end * k; i += k)
      for (Eigen::Index c = 0; c < k; ++c) acc[c] += ud[i + c] * vd[i + c];
  }
  std::vector<double> out(static_cast<std::size_t>(k), 0.0);
  for (std::ptrdiff_t ch = 0; ch < chunks; ++ch)
    for (Eigen::Index c = 0; c < k; ++c)
      out[static_cast<std::size_t>(c)] += part[static_cast<std::size_t>(ch * k + c)];
  return out;
}

// A breadth-first order of the graph of A (new index -> old index), started
// from a vertex of smallest degree in each component. The refinement numbers
// vertices by kind (face points, edge points, vertex points), so neighbours are
// far apart in memory; in breadth-first order they are mostly close, and every
// pass over the matrix (products, Gauss-Seidel) gathers from cache.
std::vector<int> bfs_order(const SymmetricMatrix& A) {
  const auto n = static_cast<std::size_t>(A.rows());
  const int* outer = A.outerIndexPtr();
  const int* inner = A.innerIndexPtr();
  std::vector<int> order;
  order.reserve(n);
  std::vector<char> seen(n, 0);
  std::vector<int> by_degree(n);
  for (std::size_t i = 0; i < n; ++i) by_degree[i] = static_cast<int>(i);
  std::stable_sort(by_degree.begin(), by_degree.end(),
                   [&](int x, int y) { return outer[x + 1] - outer[x] < outer[y + 1] - outer[y]; });
  for (int start : by_degree) {
    if (seen[static_cast<std::size_t>(start)]) continue;
    seen[static_cast<std::size_t>(start)] = 1;
    std::size_t head = order.size();
    order.push_back(start);
    while (head < order.size()) {
      const int v = order[head++];
      for (int p = outer[v]; p < outer[v + 1]; ++p) {
        const int w = inner[p];
        if (!seen[static_cast<std::size_t>(w)]) {
          seen[static_cast<std::size_t>(w)] = 1;
          order.push_back(w);
        }
      }
    }
  }
  return order;
}

std::vector<int> inverse(const std::vector<int>& perm) {
  std::vector<int> inv(perm.size());
  for (std::size_t i = 0; i < perm.size(); ++i)
    inv[static_cast<std::size_t>(perm[i])] = static_cast<int>(i);
  return inv;
}

// B(i, j) = A(row_of[i], col_old -> col_new[col_old]) for compressed storage
// (rows = outer dimension); row_of empty: rows kept; col_new empty: columns kept.
template <class Matrix>
Matrix permute(const Matrix& A, const std::vector<int>& row_of, const std::vector<int>& col_new,
               int threads) {
  const Eigen::Index n = A.outerSize();
  const int* outer = A.outerIndexPtr();
  const int* inner = A.innerIndexPtr();
  const double* val = A.valuePtr();
  Matrix B(A.rows(), A.cols());
  B.resizeNonZeros(A.nonZeros());
  int* bo = B.outerIndexPtr();
  int* bi = B.innerIndexPtr();
  double* bv = B.valuePtr();
  bo[0] = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const int o = row_of.empty() ? static_cast<int>(i) : row_of[static_cast<std::size_t>(i)];
    bo[i + 1] = bo[i] + (outer[o + 1] - outer[o]);
  }
#pragma omp parallel num_threads(threads) if (n > parallel_threshold)
  {
    std::vector<std::pair<int, double>> row;
#pragma omp for schedule(static)
    for (Eigen::Index i = 0; i < n; ++i) {
      const int o = row_of.empty() ? static_cast<int>(i) : row_of[static_cast<std::size_t>(i)];
      row.clear();
      for (int p = outer[o]; p < outer[o + 1]; ++p)
        row.emplace_back(col_new.empty() ? inner[p] : col_new[static_cast<std::size_t>(inner[p])],
                         val[p]);
      if (!col_new.empty())
        std::sort(row.begin(), row.end(),
                  [](const auto& x, const auto& y) { return x.first < y.first; });
      int q = bo[i];
      for (const auto& [c, v] : row) {
        bi[q] = c;
        bv[q] = v;
        ++q;
      }
    }
  }
  return B;
}

// Predicted iteration count above which the V-cycle gives way to CHOLMOD, the
// iterations after which the prediction is made, and the window of the recent
// rate. The average rate from the start is optimistic (the first iterations
// remove the errors the V-cycle handles well; fandisk's level-3 displacement
// system, predicted 63 iterations from the average after 8, needs over 2000),
// so the slower of it and the rate over the last iterations decides.
constexpr double max_multigrid_iterations = 60;
constexpr int min_iterations_to_predict = 5;
constexpr int recent_iterations = 3;

struct Level {
  SymmetricMatrix A_own;  // this level's operator, renumbered (Galerkin below the finest)
  const SymmetricMatrix* A = nullptr;
  std::vector<double> inv_diag;
  SparseMatrix P, PT;  // to the next coarser level: #this by #coarser, and its transpose
  Block r, t;          // V-cycle work vectors
};

class MultigridBackend final : public Backend {
 public:
  MultigridBackend(const SolverOptions& options, std::vector<SparseMatrix> prolongations,
                   ConstraintSets direct_constraints)
      : options_(options),
        prolongations_(std::move(prolongations)),
        direct_constraints_(std::move(direct_constraints)) {}

  void factor(const SymmetricMatrix& M, const Progress& progress) override { setup(M, progress); }
  void refactor(const SymmetricMatrix& M, const Progress& progress) override { setup(M, progress); }

  BackendSolve solve(const Eigen::MatrixXd& B, Eigen::MatrixXd& X,
                     const Progress& progress) override {
    const int threads = resolve_threads(options_.threads);
    const Eigen::Index n = B.rows(), k = B.cols();
    const auto ks = static_cast<std::size_t>(k);
    const SymmetricMatrix& A = *levels_[0].A;
    Block b(n, k), x(n, k), r, z, p, q;
    const bool warm = X.rows() == n && X.cols() == k;
    for (Eigen::Index i = 0; i < n; ++i) {
      const auto o = static_cast<Eigen::Index>(perm_[static_cast<std::size_t>(i)]);
      for (Eigen::Index c = 0; c < k; ++c) {
        b(i, c) = B(o, c);
        x(i, c) = warm ? X(o, c) : 0.0;
      }
    }
    multiply(A, x, q, threads);
    r = b - q;
    const std::vector<double> bb = column_dots(b, b, threads);
    std::vector<double> bnorm(ks), rz(ks, 0.0), rr = column_dots(r, r, threads), alpha(ks, 0.0),
                                                beta(ks, 0.0);
    std::vector<char> done(ks, 0);
    auto converged = [&](std::size_t c) {
      const double rn = std::sqrt(rr[c]);
      return bnorm[c] == 0.0 ? rn == 0.0 : rn <= options_.cg_tolerance * bnorm[c];
    };
    int active = 0;
    for (std::size_t c = 0; c < ks; ++c) {
      bnorm[c] = std::sqrt(bb[c]);
      done[c] = converged(c) ? 1 : 0;
      active += done[c] ? 0 : 1;
    }
    BackendSolve result;
    if (active > 0 && direct_) return solve_direct(b, X, progress, 0, "");
    if (active > 0) {
      vcycle(0, r, z, threads);
      p = z;
      rz = column_dots(r, z, threads);
    }
    double start = 0.0;  // relative residual at the start
    for (std::size_t c = 0; c < ks; ++c)
      if (!done[c]) start = std::max(start, std::sqrt(rr[c]) / (bnorm[c] > 0 ? bnorm[c] : 1.0));
    const double log_target = std::log(std::max(options_.cg_tolerance, 1e-300));
    const bool par = n > parallel_threshold;
    std::vector<double> history{start};  // worst relative residual per iteration
    int it = 0;
    while (active > 0 && it < options_.cg_max_iterations) {
      ++it;
      multiply(A, p, q, threads);
      const std::vector<double> pq = column_dots(p, q, threads);
      for (std::size_t c = 0; c < ks; ++c) {
        alpha[c] = 0.0;
        if (done[c]) continue;
        if (!(pq[c] > 0.0)) {  // breakdown: the direction carries no energy
          done[c] = 1;
          --active;
          continue;
        }
        alpha[c] = rz[c] / pq[c];
      }
      {
        double* xd = x.data();
        double* rd = r.data();
        const double* pd = p.data();
        const double* qd = q.data();
#pragma omp parallel for schedule(static) num_threads(threads) if (par)
        for (Eigen::Index i = 0; i < n * k; i += k)
          for (Eigen::Index c = 0; c < k; ++c) {
            xd[i + c] += alpha[static_cast<std::size_t>(c)] * pd[i + c];
            rd[i + c] -= alpha[static_cast<std::size_t>(c)] * qd[i + c];
          }
      }
      const std::vector<double> rr_new = column_dots(r, r, threads);
      double worst = 0.0;
      for (std::size_t c = 0; c < ks; ++c) {
        if (done[c]) continue;
        rr[c] = rr_new[c];
        if (converged(c)) {
          done[c] = 1;
          --active;
        }
        worst = std::max(worst, std::sqrt(rr[c]) / (bnorm[c] > 0 ? bnorm[c] : 1.0));
      }
      if (active == 0) break;
      // A point smoother cannot damp the errors of strongly anisotropic
      // operators (e.g. cotangent weights on long thin triangles), and the
      // V-cycle then converges slowly: when the rate so far (the slower of the
      // average and the last recent_iterations' rate) predicts more than
      // max_multigrid_iterations, factor the system directly instead.
      history.push_back(worst);
      if (it >= min_iterations_to_predict && worst > 0.0 && start > 0.0) {
        const double recent = history[static_cast<std::size_t>(it - recent_iterations)];
        const double rate =
            std::max(std::pow(worst / start, 1.0 / it),
                     recent > 0.0 ? std::pow(worst / recent, 1.0 / recent_iterations) : 0.0);
        const double predicted =
            rate < 1.0 ? it + std::log(options_.cg_tolerance / worst) / std::log(rate) : 1e300;
        if (predicted > max_multigrid_iterations)
          return solve_direct(b, X, progress, it,
                              "multigrid converged slowly (" + std::to_string(it) +
                                  " iterations, about " +
                                  std::to_string(static_cast<long long>(std::min(predicted, 1e9))) +
                                  " needed): solved with CHOLMOD instead");
      }
      vcycle(0, r, z, threads);
      const std::vector<double> rz_new = column_dots(r, z, threads);
      for (std::size_t c = 0; c < ks; ++c) {
        beta[c] = 0.0;
        if (done[c]) continue;
        beta[c] = rz_new[c] / rz[c];
        rz[c] = rz_new[c];
      }
      {
        double* pd = p.data();
        const double* zd = z.data();
#pragma omp parallel for schedule(static) num_threads(threads) if (par)
        for (Eigen::Index i = 0; i < n * k; i += k)
          for (Eigen::Index c = 0; c < k; ++c)
            pd[i + c] = zd[i + c] + beta[static_cast<std::size_t>(c)] * pd[i + c];
      }
      progress.check();
      if (worst > 0.0)
        progress.report("multigrid", std::clamp(std::log(worst) / log_target, 0.0, 1.0));
    }
    X.resize(n, k);
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index c = 0; c < k; ++c) X(perm_[static_cast<std::size_t>(i)], c) = x(i, c);
    result.iterations = it;
    result.converged = true;
    for (std::size_t c = 0; c < ks; ++c)
      if (!converged(c)) result.converged = false;
    return result;
  }

  [[nodiscard]] bool direct() const override {
    return false;
  }

 private:
  // The fallback: CHOLMOD on the (renumbered) finest level, kept for later solves.
  BackendSolve solve_direct(const Block& b, Eigen::MatrixXd& X, const Progress& progress,
                            int iterations, const std::string& warning) {
    if (!direct_) {
      // ordered as the Optimizer orders it, in this level's numbering
      ConstraintSets constraints;
      if (direct_constraints_)
        constraints = [given = direct_constraints_, perm = perm_] {
          const std::vector<int> sets = given();
          if (sets.size() != perm.size()) return std::vector<int>{};
          std::vector<int> out(sets.size());
          for (std::size_t i = 0; i < perm.size(); ++i)
            out[i] = sets[static_cast<std::size_t>(perm[i])];
          return out;
        };
      direct_ = make_cholmod_backend(options_, std::move(constraints));
      direct_->factor(*levels_[0].A, progress);
      const BackendStats& ds = direct_->stats();
      stats_.analysis_seconds += ds.analysis_seconds;
      stats_.factorization_seconds += ds.factorization_seconds;
      stats_.nnz_factor = ds.nnz_factor;
      stats_.flops = ds.flops;
      stats_.memory_bytes += ds.memory_bytes;
    }
    const Eigen::MatrixXd bp = b;
    Eigen::MatrixXd xp;
    direct_->solve(bp, xp, progress);
    // one step of iterative refinement, as the Optimizer does for direct backends
    Eigen::MatrixXd Ax;
    symmetric_multiply(*levels_[0].A, xp, Ax, resolve_threads(options_.threads));
    const Eigen::MatrixXd res = bp - Ax;
    Eigen::MatrixXd d;
    direct_->solve(res, d, progress);
    xp += d;
    const Eigen::Index n = bp.rows(), k = bp.cols();
    X.resize(n, k);
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index c = 0; c < k; ++c) X(perm_[static_cast<std::size_t>(i)], c) = xp(i, c);
    BackendSolve out;
    out.iterations = iterations;
    out.warning = warning.empty() ? std::string(
                                        "multigrid: solved with CHOLMOD (an earlier solve "
                                        "converged slowly)")
                                  : warning;
    return out;
  }

  void setup(const SymmetricMatrix& M, const Progress& progress) {
    const auto t0 = Clock::now();
    const int threads = resolve_threads(options_.threads);
    // Every level is renumbered breadth-first (see bfs_order); the solve
    // permutes the right-hand sides in and the solution out.
    levels_.clear();
    levels_.resize(prolongations_.size() + 1);
    perm_ = bfs_order(M);
    std::vector<int> inv = inverse(perm_);
    levels_[0].A_own = permute(M, perm_, inv, threads);
    levels_[0].A = &levels_[0].A_own;
    std::vector<int> row_of = perm_;  // the current level's new -> old
    std::size_t bytes = static_cast<std::size_t>(M.nonZeros()) * (sizeof(double) + sizeof(int));
    for (std::size_t l = 0; l + 1 < levels_.size(); ++l) {
      progress.check();
      Level& f = levels_[l];
      Level& c = levels_[l + 1];
      if (prolongations_[l].rows() != f.A->rows())
        throw SolverError("multigrid: level " + std::to_string(l) + " has " +
                          std::to_string(f.A->rows()) + " unknowns but its prolongation " +
                          std::to_string(prolongations_[l].rows()) + " rows");
      // rows in this level's order, columns (the coarse level) as given
      const SparseMatrix P = permute(prolongations_[l], row_of, {}, threads);
      const SparseMatrix PT = P.transpose();
      const SymmetricMatrix G = galerkin(*f.A, P, PT, threads);
      const std::vector<int> coarse_perm = bfs_order(G);
      const std::vector<int> coarse_inv = inverse(coarse_perm);
      c.A_own = permute(G, coarse_perm, coarse_inv, threads);
      c.A = &c.A_own;
      f.P = permute(P, {}, coarse_inv, threads);
      f.PT = f.P.transpose();
      row_of = coarse_perm;
      bytes += static_cast<std::size_t>(c.A_own.nonZeros() + f.P.nonZeros() * 2) *
               (sizeof(double) + sizeof(int));
    }
    for (std::size_t l = 0; l < levels_.size(); ++l) {
      Level& v = levels_[l];
      const Eigen::Index n = v.A->rows();
      v.inv_diag.assign(static_cast<std::size_t>(n), 0.0);
      for (Eigen::Index j = 0; j < n; ++j) {
        const double d = v.A->coeff(j, j);
        if (!(d > 0.0))
          throw SolverError("the system has a zero diagonal at unknown " + std::to_string(j) +
                            " of multigrid level " + std::to_string(l) +
                            ": a vertex is not constrained");
        v.inv_diag[static_cast<std::size_t>(j)] = 1.0 / d;
      }
    }
    const double galerkin_seconds = seconds_since(t0);
    direct_.reset();
    coarse_ = make_cholmod_backend(options_);
    coarse_->factor(*levels_.back().A, progress);
    const BackendStats& cs = coarse_->stats();
    stats_ = cs;
    stats_.analysis_seconds = galerkin_seconds + cs.analysis_seconds;
    stats_.memory_bytes =
        bytes + cs.memory_bytes + static_cast<std::size_t>(M.rows()) * sizeof(double) * 3 * 10;
  }

  static void gauss_seidel(const Level& v, const Block& b, Block& x, bool forward) {
    if (b.cols() == 3)
      gauss_seidel_sweep<3>(*v.A, v.inv_diag, b, x, forward);
    else
      gauss_seidel_sweep<0>(*v.A, v.inv_diag, b, x, forward);
  }

  // z = V-cycle approximation of A_l^-1 r (zero initial guess).
  void vcycle(std::size_t l, const Block& r, Block& z, int threads) {
    Level& v = levels_[l];
    const Eigen::Index k = r.cols();
    if (l + 1 == levels_.size()) {
      const Eigen::MatrixXd rc = r;
      Eigen::MatrixXd zc;
      coarse_->solve(rc, zc, {});
      z = zc;
      return;
    }
    if (k > 8) {  // the sweeps keep k sums on the stack
      z.resize(r.rows(), k);
      for (Eigen::Index c0 = 0; c0 < k; c0 += 8) {
        const Eigen::Index w = std::min<Eigen::Index>(8, k - c0);
        Block zc;
        vcycle(l, r.middleCols(c0, w), zc, threads);
        z.middleCols(c0, w) = zc;
      }
      return;
    }
    z.setZero(r.rows(), k);
    gauss_seidel(v, r, z, true);
    multiply(*v.A, z, v.t, threads);
    v.r = r - v.t;
    Block rc, ec;
    apply(v.PT, v.r, rc, threads);
    vcycle(l + 1, rc, ec, threads);
    apply(v.P, ec, v.t, threads);
    z += v.t;
    gauss_seidel(v, r, z, false);
  }

  SolverOptions options_;
  std::vector<SparseMatrix> prolongations_;
  ConstraintSets direct_constraints_;  // the fallback's ordering
  std::vector<Level> levels_;
  std::vector<int> perm_;  // finest level: new -> old unknown
  std::unique_ptr<Backend> coarse_;
  std::unique_ptr<Backend> direct_;  // set once multigrid converged too slowly
};

}  // namespace

std::vector<SparseMatrix> reduce_hierarchy(const MultigridHierarchy& h,
                                           const std::vector<int>& free_of) {
  const std::size_t L = h.prolongation.size();
  if (h.vertex_child.size() != L)
    throw InvalidArgument("multigrid hierarchy: " + std::to_string(L) + " prolongations but " +
                          std::to_string(h.vertex_child.size()) + " vertex-child maps");
  if (L == 0) throw InvalidArgument("multigrid hierarchy: no levels");
  for (std::size_t l = 0; l < L; ++l) {
    const auto rows = static_cast<std::size_t>(h.prolongation[l].rows());
    const std::size_t expected =
        l + 1 < L ? static_cast<std::size_t>(h.prolongation[l + 1].cols()) : free_of.size();
    if (rows != expected)
      throw InvalidArgument("multigrid hierarchy: prolongation " + std::to_string(l) + " has " +
                            std::to_string(rows) + " rows, its next level " +
                            std::to_string(expected) + " vertices");
    if (h.vertex_child[l].size() != static_cast<std::size_t>(h.prolongation[l].cols()))
      throw InvalidArgument("multigrid hierarchy: vertex-child map " + std::to_string(l) +
                            " does not match its prolongation's columns");
    for (std::uint32_t c : h.vertex_child[l])
      if (c >= rows)
        throw InvalidArgument("multigrid hierarchy: vertex-child map " + std::to_string(l) +
                              " points past its next level");
  }
  std::vector<SparseMatrix> out;
  std::vector<int> fine = free_of;
  int fine_count = 0;
  for (int f : fine) fine_count += f >= 0 ? 1 : 0;
  for (std::size_t step = 0; step < L; ++step) {
    const std::size_t l = L - 1 - step;
    const SparseMatrix& R = h.prolongation[l];
    std::vector<int> coarse(h.vertex_child[l].size(), -1);
    int count = 0;
    for (std::size_t v = 0; v < coarse.size(); ++v)
      if (fine[h.vertex_child[l][v]] >= 0) coarse[v] = count++;
    // A level must shrink the problem; nothing left to correct ends the hierarchy.
    if (count == 0 || count >= fine_count) break;
    std::vector<Eigen::Triplet<double>> t;
    t.reserve(static_cast<std::size_t>(R.nonZeros()));
    for (Eigen::Index i = 0; i < R.rows(); ++i) {
      const int fi = fine[static_cast<std::size_t>(i)];
      if (fi < 0) continue;
      for (SparseMatrix::InnerIterator it(R, i); it; ++it) {
        const int cj = coarse[static_cast<std::size_t>(it.col())];
        if (cj >= 0 && it.value() != 0.0) t.emplace_back(fi, cj, it.value());
      }
    }
    SparseMatrix P(fine_count, count);
    P.setFromTriplets(t.begin(), t.end());
    out.push_back(std::move(P));
    fine = std::move(coarse);
    fine_count = count;
  }
  return out;
}

std::unique_ptr<Backend> make_multigrid_backend(const SolverOptions& options,
                                                std::vector<SparseMatrix> prolongations,
                                                ConstraintSets direct_constraints) {
  return std::make_unique<MultigridBackend>(options, std::move(prolongations),
                                            std::move(direct_constraints));
}

}  // namespace fairmesh::detail
