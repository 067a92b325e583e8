// The Optimizer: stacks a Problem into A (CSR), eliminates hard pins, checks
// that every component is constrained, assembles M = A_F^T A_F directly
// (column-parallel, deterministic), and hands M to a backend.

#include "fairmesh/solve/solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <numeric>
#include <string>

#include "core/parallel.hpp"
#include "core/timing.hpp"
#include "fairmesh/core/error.hpp"
#include "solve/solver_internal.hpp"

namespace fairmesh {

namespace {

// From this many unknowns on, a problem with a refinement hierarchy is ordered
// on its next coarser level.
constexpr int refinement_ordering_min = 20000;

using Clock = std::chrono::steady_clock;
using detail::seconds_since;

enum Term { t_laplacian, t_vertex, t_face, t_edge, t_ring, t_rows, t_anchor, t_count };

bool valid_weight(double w) {
  return std::isfinite(w) && w >= 0.0;
}

void validate(const Problem& p) {
  const int n = p.vertex_count;
  if (n < 0) throw InvalidArgument("problem: negative vertex count");
  const bool has_l = p.laplacian.rows() != 0 || p.laplacian.cols() != 0;
  if (has_l && (p.laplacian.rows() != n || p.laplacian.cols() != n))
    throw InvalidArgument("problem: the Laplacian is " + std::to_string(p.laplacian.rows()) +
                          " by " + std::to_string(p.laplacian.cols()) + " for " +
                          std::to_string(n) + " vertices");
  if (p.laplacian_weights.size() != 0 && p.laplacian_weights.size() != n)
    throw InvalidArgument("problem: " + std::to_string(p.laplacian_weights.size()) +
                          " Laplacian weights for " + std::to_string(n) + " vertices");
  for (Eigen::Index i = 0; i < p.laplacian_weights.size(); ++i)
    if (!valid_weight(p.laplacian_weights(i)))
      throw InvalidArgument("problem: Laplacian weight " + std::to_string(i) +
                            " is negative or not finite");
  if (has_l) {
    const double* v = p.laplacian.valuePtr();
    for (Eigen::Index k = 0; k < p.laplacian.nonZeros(); ++k)
      if (!std::isfinite(v[k]))
        throw InvalidArgument("problem: the Laplacian has a non-finite entry");
  }
  auto check_vertex = [n](int v, const char* what, std::size_t k) {
    if (v < 0 || v >= n)
      throw InvalidArgument(std::string("problem: ") + what + " " + std::to_string(k) +
                            " references vertex " + std::to_string(v) + " (problem has " +
                            std::to_string(n) + " vertices)");
  };
  auto check_weight = [](double w, const char* what, std::size_t k) {
    if (!valid_weight(w))
      throw InvalidArgument(std::string("problem: ") + what + " " + std::to_string(k) +
                            " has a negative or non-finite weight");
  };
  for (std::size_t k = 0; k < p.vertices.size(); ++k) {
    check_vertex(p.vertices[k].vertex, "vertex constraint", k);
    check_weight(p.vertices[k].weight, "vertex constraint", k);
  }
  for (std::size_t k = 0; k < p.faces.size(); ++k) {
    for (int v : p.faces[k].vertices) check_vertex(v, "face constraint", k);
    check_weight(p.faces[k].weight, "face constraint", k);
  }
  for (std::size_t k = 0; k < p.edges.size(); ++k) {
    for (int v : p.edges[k].vertices) check_vertex(v, "edge constraint", k);
    check_weight(p.edges[k].weight, "edge constraint", k);
  }
  if (!p.rings.empty() && !has_l)
    throw InvalidArgument(
        "problem: one-ring constraints need a Laplacian (it defines the one-rings)");
  for (std::size_t k = 0; k < p.rings.size(); ++k) {
    check_vertex(p.rings[k].vertex, "ring constraint", k);
    check_weight(p.rings[k].weight, "ring constraint", k);
  }
  for (std::size_t k = 0; k < p.rows.size(); ++k) {
    check_weight(p.rows[k].weight, "linear constraint", k);
    if (!p.rows[k].target.allFinite())
      throw InvalidArgument("problem: linear constraint " + std::to_string(k) +
                            " has a non-finite target");
    for (const auto& [v, a] : p.rows[k].terms) {
      check_vertex(v, "linear constraint", k);
      if (!std::isfinite(a))
        throw InvalidArgument("problem: linear constraint " + std::to_string(k) +
                              " has a non-finite coefficient");
    }
  }
  std::vector<char> seen(static_cast<std::size_t>(n), 0);
  for (std::size_t k = 0; k < p.pinned.size(); ++k) {
    check_vertex(p.pinned[k], "pin", k);
    if (seen[static_cast<std::size_t>(p.pinned[k])]++)
      throw InvalidArgument("problem: vertex " + std::to_string(p.pinned[k]) + " is pinned twice");
  }
  if (!(p.anchor_weight > 0.0) || !std::isfinite(p.anchor_weight))
    throw InvalidArgument("problem: anchor_weight must be positive");
}

/// Union-find with path halving.
struct DisjointSets {
  std::vector<int> parent;
  explicit DisjointSets(int n) : parent(static_cast<std::size_t>(n)) {
    std::iota(parent.begin(), parent.end(), 0);
  }
  int find(int x) {
    while (parent[static_cast<std::size_t>(x)] != x) {
      auto& p = parent[static_cast<std::size_t>(x)];
      p = parent[static_cast<std::size_t>(p)];
      x = p;
    }
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  }
};

}  // namespace

struct Optimizer::Impl {
  Problem problem;
  SolverOptions options;
  int threads = 1;

  // A in CSR over all vertex columns; rows grouped by term.
  std::vector<std::size_t> a_outer;
  std::vector<int> a_col;   // vertex index
  std::vector<int> a_free;  // free index of the column, or -1 for a pinned vertex
  std::vector<double> a_val;
  std::size_t term_begin[t_count + 1] = {};
  std::vector<int> lap_row_vertex;  // vertex of each Laplacian row
  std::vector<int> anchor_vertices;

  std::vector<int> free_of;    // vertex -> free index or -1
  std::vector<int> vertex_of;  // free index -> vertex
  std::vector<int> pin_slot;   // vertex -> index into problem.pinned, or -1

  // A_F^T in CSR: for each free column, (row, value) in row order.
  std::vector<std::size_t> at_outer;
  std::vector<int> at_row;
  std::vector<double> at_val;

  detail::SymmetricMatrix M;  ///< empty (never formed) when matrix_free
  bool matrix_free = false;   ///< conjugate gradient on A_F^T (A_F p)
  std::unique_ptr<detail::Backend> backend;
  PrecomputeReport report;
  bool ready = false;

  void build_rows();
  void check_components();
  void build_transpose();
  void assemble_normal_matrix();
  [[nodiscard]] detail::NormalOperator normal_operator() const {
    return {static_cast<std::ptrdiff_t>(vertex_of.size()),
            &a_outer,
            &a_free,
            &a_val,
            &at_outer,
            &at_row,
            &at_val};
  }
  /// Y = M X, through A_F and its transpose when M is not formed.
  void multiply_normal(const Eigen::MatrixXd& X, Eigen::MatrixXd& Y) const {
    if (matrix_free)
      detail::normal_multiply(normal_operator(), X, Y, threads);
    else
      detail::symmetric_multiply(M, X, Y, threads);
  }
  void compute_rhs(const Targets& t, Eigen::MatrixXd& b_rows, Positions& pins) const;
  Energies energies(const Eigen::MatrixXd& b_rows, const Positions& X) const;
};

namespace {
// Share of the unknowns j of M with a coupling |m_ij| / sqrt(m_ii m_jj) above
// 0.5 to some other unknown i.
double strong_coupling_share(const detail::SymmetricMatrix& M) {
  const Eigen::Index n = M.rows();
  if (n == 0) return 0.0;
  Eigen::VectorXd d(n);
  for (Eigen::Index j = 0; j < n; ++j) d(j) = M.coeff(j, j);
  std::size_t strong = 0;
  for (Eigen::Index j = 0; j < n; ++j) {
    bool s = false;
    for (detail::SymmetricMatrix::InnerIterator it(M, j); it && !s; ++it)
      s = it.row() != j && it.value() * it.value() > 0.25 * d(j) * d(it.row());
    strong += s ? 1 : 0;
  }
  return static_cast<double>(strong) / static_cast<double>(n);
}

std::size_t expected_rows(const Problem& p) {
  return static_cast<std::size_t>(p.vertex_count) + p.vertices.size() + p.faces.size() +
         p.edges.size() + p.rings.size() + p.rows.size();
}
}  // namespace

void Optimizer::Impl::build_rows() {
  const Problem& p = problem;
  const int n = p.vertex_count;
  a_outer.clear();
  a_col.clear();
  a_val.clear();
  lap_row_vertex.clear();
  a_outer.reserve(expected_rows(p) + 1);
  a_outer.push_back(0);
  auto end_row = [&] { a_outer.push_back(a_col.size()); };
  const bool has_l = p.laplacian.rows() == n && n > 0 && p.laplacian.nonZeros() > 0;
  std::size_t nnz_guess = (has_l ? static_cast<std::size_t>(p.laplacian.nonZeros()) : 0) +
                          p.vertices.size() + 3 * p.faces.size() + 2 * p.edges.size();
  a_col.reserve(nnz_guess);
  a_val.reserve(nnz_guess);

  term_begin[t_laplacian] = 0;
  if (has_l) {
    const int* outer = p.laplacian.outerIndexPtr();
    const int* inner = p.laplacian.innerIndexPtr();
    const double* val = p.laplacian.valuePtr();
    const bool weighted = p.laplacian_weights.size() == n;
    lap_row_vertex.reserve(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      const double w = weighted ? p.laplacian_weights(i) : 1.0;
      if (w == 0.0 || outer[i] == outer[i + 1]) continue;
      for (int k = outer[i]; k < outer[i + 1]; ++k) {
        if (val[k] == 0.0) continue;
        a_col.push_back(inner[k]);
        a_val.push_back(w * val[k]);
      }
      lap_row_vertex.push_back(i);
      end_row();
    }
  }
  term_begin[t_vertex] = a_outer.size() - 1;
  for (const auto& c : p.vertices) {
    a_col.push_back(c.vertex);
    a_val.push_back(c.weight);
    end_row();
  }
  term_begin[t_face] = a_outer.size() - 1;
  for (const auto& c : p.faces) {
    for (int v : c.vertices) {
      a_col.push_back(v);
      a_val.push_back(c.weight);
    }
    end_row();
  }
  term_begin[t_edge] = a_outer.size() - 1;
  for (const auto& c : p.edges) {
    for (int v : c.vertices) {
      a_col.push_back(v);
      a_val.push_back(0.5 * c.weight);
    }
    end_row();
  }
  term_begin[t_ring] = a_outer.size() - 1;
  if (!p.rings.empty()) {
    const int* outer = p.laplacian.outerIndexPtr();
    const int* inner = p.laplacian.innerIndexPtr();
    for (const auto& c : p.rings) {
      int d = 0;
      for (int k = outer[c.vertex]; k < outer[c.vertex + 1]; ++k) d += inner[k] != c.vertex;
      for (int k = outer[c.vertex]; k < outer[c.vertex + 1]; ++k) {
        if (inner[k] == c.vertex) continue;
        a_col.push_back(inner[k]);
        a_val.push_back(c.weight / d);
      }
      end_row();
    }
  }
  term_begin[t_rows] = a_outer.size() - 1;
  for (const auto& c : p.rows) {
    for (const auto& [v, a] : c.terms) {
      a_col.push_back(v);
      a_val.push_back(c.weight * a);
    }
    end_row();
  }
  term_begin[t_anchor] = a_outer.size() - 1;
  for (int v : anchor_vertices) {
    a_col.push_back(v);
    a_val.push_back(p.anchor_weight);
    end_row();
  }
  term_begin[t_count] = a_outer.size() - 1;

  a_free.resize(a_col.size());
  for (std::size_t k = 0; k < a_col.size(); ++k)
    a_free[k] = free_of[static_cast<std::size_t>(a_col[k])];
}

void Optimizer::Impl::check_components() {
  const int nf = static_cast<int>(vertex_of.size());
  DisjointSets sets(nf);
  const std::size_t m = a_outer.size() - 1;
  for (std::size_t r = 0; r < m; ++r) {
    int first = -1;
    for (std::size_t k = a_outer[r]; k < a_outer[r + 1]; ++k) {
      const int f = a_free[k];
      if (f < 0) continue;
      if (first < 0)
        first = f;
      else
        sets.unite(first, f);
    }
  }
  std::vector<char> anchored(static_cast<std::size_t>(nf), 0);
  for (std::size_t r = 0; r < m; ++r) {
    double sum = 0.0, abs_sum = 0.0;
    int any = -1;
    for (std::size_t k = a_outer[r]; k < a_outer[r + 1]; ++k) {
      if (a_free[k] < 0) continue;
      sum += a_val[k];
      abs_sum += std::abs(a_val[k]);
      any = a_free[k];
    }
    if (any >= 0 && std::abs(sum) > 1e-10 * abs_sum)
      anchored[static_cast<std::size_t>(sets.find(any))] = 1;
  }
  int components = 0;
  std::vector<int> free_roots;
  std::vector<int> size(static_cast<std::size_t>(nf), 0);
  for (int f = 0; f < nf; ++f) {
    const int r = sets.find(f);
    ++size[static_cast<std::size_t>(r)];
    if (r == f) {
      ++components;
      if (!anchored[static_cast<std::size_t>(f)]) free_roots.push_back(f);
    }
  }
  report.components = components;
  if (free_roots.empty()) return;
  if (problem.free_components == FreeComponents::error) {
    const int r = free_roots.front();
    throw ProcessingError(
        std::to_string(free_roots.size()) + " of " + std::to_string(components) +
        " connected components carry no constraint (e.g. the component of vertex " +
        std::to_string(vertex_of[static_cast<std::size_t>(r)]) + ", " +
        std::to_string(size[static_cast<std::size_t>(r)]) +
        " vertices): the solution is not unique; add constraints or allow weak anchors");
  }
  std::vector<char> is_free_root(static_cast<std::size_t>(nf), 0);
  for (int r : free_roots) is_free_root[static_cast<std::size_t>(r)] = 1;
  anchor_vertices.clear();
  for (int f = 0; f < nf; ++f)
    if (is_free_root[static_cast<std::size_t>(sets.find(f))])
      anchor_vertices.push_back(vertex_of[static_cast<std::size_t>(f)]);
  report.anchored_components = static_cast<int>(free_roots.size());
  report.warnings.push_back(std::to_string(free_roots.size()) + " unconstrained component(s) (" +
                            std::to_string(anchor_vertices.size()) +
                            " vertices) anchored weakly to the reference");
  build_rows();  // append the anchor rows
}

void Optimizer::Impl::build_transpose() {
  const std::size_t nf = vertex_of.size();
  const std::size_t m = a_outer.size() - 1;
  at_outer.assign(nf + 1, 0);
  for (int f : a_free)
    if (f >= 0) ++at_outer[static_cast<std::size_t>(f) + 1];
  std::partial_sum(at_outer.begin(), at_outer.end(), at_outer.begin());
  at_row.resize(at_outer.back());
  at_val.resize(at_outer.back());
  std::vector<std::size_t> fill(at_outer.begin(), at_outer.end() - 1);
  for (std::size_t r = 0; r < m; ++r)
    for (std::size_t k = a_outer[r]; k < a_outer[r + 1]; ++k) {
      const int f = a_free[k];
      if (f < 0) continue;
      const std::size_t pos = fill[static_cast<std::size_t>(f)]++;
      at_row[pos] = static_cast<int>(r);
      at_val[pos] = a_val[k];
    }
}

void Optimizer::Impl::assemble_normal_matrix() {
  // Two passes over the columns of M = A_F^T A_F (Gustavson's row-by-row
  // product, by columns since M is symmetric): the first counts each column's
  // entries, the second writes the sorted entries straight into M's arrays at
  // their final offsets. No triplets, no intermediate per-thread buffers, no
  // copies. Each column depends only on A, so the result is independent of the
  // thread count and of the partition.
  const int nf = static_cast<int>(vertex_of.size());
  const int blocks = nf > detail::parallel_threshold ? threads : 1;
  M = detail::SymmetricMatrix(nf, nf);
  int* outer = M.outerIndexPtr();
  outer[0] = 0;
  std::size_t nnz = 0;
  {
    std::vector<int> count(static_cast<std::size_t>(nf), 0);
#pragma omp parallel num_threads(blocks)
    {
      std::vector<int> mark(static_cast<std::size_t>(nf), -1);
#pragma omp for schedule(static, 2048)
      for (int j = 0; j < nf; ++j) {
        int c_j = 0;
        for (std::size_t q = at_outer[static_cast<std::size_t>(j)];
             q < at_outer[static_cast<std::size_t>(j) + 1]; ++q) {
          const auto r = static_cast<std::size_t>(at_row[q]);
          for (std::size_t k = a_outer[r]; k < a_outer[r + 1]; ++k) {
            const int c = a_free[k];
            if (c >= 0 && mark[static_cast<std::size_t>(c)] != j) {
              mark[static_cast<std::size_t>(c)] = j;
              ++c_j;
            }
          }
        }
        count[static_cast<std::size_t>(j)] = c_j;
      }
    }
    for (int j = 0; j < nf; ++j) {
      nnz += static_cast<std::size_t>(count[static_cast<std::size_t>(j)]);
      if (nnz > static_cast<std::size_t>(std::numeric_limits<int>::max()))
        throw SolverError("the system has more than 2^31 non-zeros");
      outer[j + 1] = static_cast<int>(nnz);
    }
  }
  M.resizeNonZeros(static_cast<Eigen::Index>(nnz));
  int* inner = M.innerIndexPtr();
  double* value = M.valuePtr();
#pragma omp parallel num_threads(blocks)
  {
    std::vector<int> mark(static_cast<std::size_t>(nf), -1);
    std::vector<double> acc(static_cast<std::size_t>(nf));
#pragma omp for schedule(static, 2048)
    for (int j = 0; j < nf; ++j) {
      int* rows = inner + outer[j];
      int used = 0;
      for (std::size_t q = at_outer[static_cast<std::size_t>(j)];
           q < at_outer[static_cast<std::size_t>(j) + 1]; ++q) {
        const auto r = static_cast<std::size_t>(at_row[q]);
        const double arj = at_val[q];
        for (std::size_t k = a_outer[r]; k < a_outer[r + 1]; ++k) {
          const int c = a_free[k];
          if (c < 0) continue;
          if (mark[static_cast<std::size_t>(c)] != j) {
            mark[static_cast<std::size_t>(c)] = j;
            acc[static_cast<std::size_t>(c)] = 0.0;
            rows[used++] = c;
          }
          acc[static_cast<std::size_t>(c)] += arj * a_val[k];
        }
      }
      std::sort(rows, rows + used);
      double* vals = value + outer[j];
      for (int e = 0; e < used; ++e) vals[e] = acc[static_cast<std::size_t>(rows[e])];
    }
  }
}

void Optimizer::Impl::compute_rhs(const Targets& t, Eigen::MatrixXd& b, Positions& pins) const {
  const Problem& p = problem;
  const int n = p.vertex_count;
  const Positions& R = t.reference;
  if (R.rows() != n)
    throw InvalidArgument("targets: reference has " + std::to_string(R.rows()) + " rows for " +
                          std::to_string(n) + " vertices");
  if (!R.allFinite()) throw InvalidArgument("targets: the reference positions contain NaN or Inf");
  auto check_rows = [](const Positions& P, std::size_t expect, const char* what) {
    if (P.rows() != 0 && static_cast<std::size_t>(P.rows()) != expect)
      throw InvalidArgument(std::string("targets: ") + what + " has " + std::to_string(P.rows()) +
                            " rows, expected " + std::to_string(expect));
    if (!P.allFinite())
      throw InvalidArgument(std::string("targets: ") + what + " contains NaN or Inf");
  };
  check_rows(t.vertex_targets, p.vertices.size(), "vertex_targets");
  check_rows(t.pin_targets, p.pinned.size(), "pin_targets");
  check_rows(t.laplacian_targets, static_cast<std::size_t>(n), "laplacian_targets");
  check_rows(t.row_targets, p.rows.size(), "row_targets");

  const std::size_t m = a_outer.size() - 1;
  b.setZero(static_cast<Eigen::Index>(m), 3);
  const bool weighted = p.laplacian_weights.size() == n;
  if (t.laplacian_targets.rows() == n)
    for (std::size_t r = 0; r < lap_row_vertex.size(); ++r) {
      const int i = lap_row_vertex[r];
      const double w = weighted ? p.laplacian_weights(i) : 1.0;
      b.row(static_cast<Eigen::Index>(r)) = w * t.laplacian_targets.row(i);
    }
  for (std::size_t k = 0; k < p.vertices.size(); ++k) {
    const auto& c = p.vertices[k];
    const auto row = static_cast<Eigen::Index>(term_begin[t_vertex] + k);
    b.row(row) =
        c.weight * (t.vertex_targets.rows()
                        ? Eigen::RowVector3d(t.vertex_targets.row(static_cast<Eigen::Index>(k)))
                        : Eigen::RowVector3d(R.row(c.vertex)));
  }
  for (std::size_t k = 0; k < p.faces.size(); ++k) {
    const auto& c = p.faces[k];
    b.row(static_cast<Eigen::Index>(term_begin[t_face] + k)) =
        c.weight * (R.row(c.vertices[0]) + R.row(c.vertices[1]) + R.row(c.vertices[2]));
  }
  for (std::size_t k = 0; k < p.edges.size(); ++k) {
    const auto& c = p.edges[k];
    b.row(static_cast<Eigen::Index>(term_begin[t_edge] + k)) =
        0.5 * c.weight * (R.row(c.vertices[0]) + R.row(c.vertices[1]));
  }
  for (std::size_t k = 0; k < p.rings.size(); ++k) {
    const std::size_t r = term_begin[t_ring] + k;
    Eigen::RowVector3d s = Eigen::RowVector3d::Zero();
    for (std::size_t q = a_outer[r]; q < a_outer[r + 1]; ++q) s += a_val[q] * R.row(a_col[q]);
    b.row(static_cast<Eigen::Index>(r)) = s;
  }
  for (std::size_t k = 0; k < p.rows.size(); ++k) {
    const auto& c = p.rows[k];
    Eigen::RowVector3d target =
        t.row_targets.rows() ? Eigen::RowVector3d(t.row_targets.row(static_cast<Eigen::Index>(k)))
                             : c.target;
    if (c.relative)
      for (const auto& [v, a] : c.terms) target += a * R.row(v);
    b.row(static_cast<Eigen::Index>(term_begin[t_rows] + k)) = c.weight * target;
  }
  for (std::size_t k = 0; k < anchor_vertices.size(); ++k)
    b.row(static_cast<Eigen::Index>(term_begin[t_anchor] + k)) =
        p.anchor_weight * R.row(anchor_vertices[k]);

  pins.resize(static_cast<Eigen::Index>(p.pinned.size()), 3);
  for (std::size_t k = 0; k < p.pinned.size(); ++k)
    pins.row(static_cast<Eigen::Index>(k)) =
        t.pin_targets.rows() ? Eigen::RowVector3d(t.pin_targets.row(static_cast<Eigen::Index>(k)))
                             : Eigen::RowVector3d(R.row(p.pinned[k]));
}

Energies Optimizer::Impl::energies(const Eigen::MatrixXd& b, const Positions& X) const {
  double e[t_count] = {};
  for (int term = 0; term < t_count; ++term) {
    const auto r0 = static_cast<std::ptrdiff_t>(term_begin[term]);
    const auto r1 = static_cast<std::ptrdiff_t>(term_begin[term + 1]);
    e[term] = detail::deterministic_sum(r1 - r0, threads, [&](std::ptrdiff_t i) {
      const auto r = static_cast<std::size_t>(r0 + i);
      Eigen::RowVector3d s = -b.row(static_cast<Eigen::Index>(r));
      for (std::size_t k = a_outer[r]; k < a_outer[r + 1]; ++k) s += a_val[k] * X.row(a_col[k]);
      return s.squaredNorm();
    });
  }
  return {e[t_laplacian], e[t_vertex], e[t_face], e[t_edge], e[t_ring], e[t_rows], e[t_anchor]};
}

// ------------------------------------------------------------------ Optimizer

Optimizer::Optimizer(Problem problem, SolverOptions options) : impl_(std::make_unique<Impl>()) {
  validate(problem);
  if (options.cg_tolerance <= 0 || !std::isfinite(options.cg_tolerance))
    throw InvalidArgument("solver: cg_tolerance must be positive");
  if (!(options.auto_multigrid_max_strong >= 0.0) ||
      !std::isfinite(options.auto_multigrid_max_strong))
    throw InvalidArgument("solver: auto_multigrid_max_strong must be a finite share >= 0");
  if (options.cg_max_iterations < 1)
    throw InvalidArgument("solver: cg_max_iterations must be at least 1");
  if (options.threads < 0)
    throw InvalidArgument("solver: threads must be 0 (all cores) or positive");
  impl_->problem = std::move(problem);
  impl_->options = options;
  impl_->threads = detail::resolve_threads(options.threads);
}

Optimizer::~Optimizer() = default;
Optimizer::Optimizer(Optimizer&&) noexcept = default;
Optimizer& Optimizer::operator=(Optimizer&&) noexcept = default;

bool Optimizer::precomputed() const {
  return impl_->ready;
}
const PrecomputeReport& Optimizer::precompute_report() const {
  return impl_->report;
}
const Problem& Optimizer::problem() const {
  return impl_->problem;
}
const SolverOptions& Optimizer::options() const {
  return impl_->options;
}

const PrecomputeReport& Optimizer::precompute(const Progress& progress) {
  Impl& s = *impl_;
  s.report = {};
  s.ready = false;
  const Problem& p = s.problem;
  const int n = p.vertex_count;
  auto t0 = Clock::now();
  progress.report("assembly", 0.0);

  s.free_of.assign(static_cast<std::size_t>(n), 0);
  s.pin_slot.assign(static_cast<std::size_t>(n), -1);
  for (std::size_t k = 0; k < p.pinned.size(); ++k)
    s.pin_slot[static_cast<std::size_t>(p.pinned[k])] = static_cast<int>(k);
  s.vertex_of.clear();
  for (int v = 0; v < n; ++v) {
    if (s.pin_slot[static_cast<std::size_t>(v)] >= 0) {
      s.free_of[static_cast<std::size_t>(v)] = -1;
    } else {
      s.free_of[static_cast<std::size_t>(v)] = static_cast<int>(s.vertex_of.size());
      s.vertex_of.push_back(v);
    }
  }
  s.anchor_vertices.clear();
  s.build_rows();
  s.check_components();
  progress.check();
  s.build_transpose();
  s.report.unknowns = static_cast<int>(s.vertex_of.size());
  s.report.rows = s.a_outer.size() - 1;
  s.report.nnz_a = s.a_col.size();
  // M is assembled after the backend choice: conjugate gradient runs on
  // A_F^T (A_F p) and never forms it.
  bool assembled = false;
  auto assemble = [&s, &assembled] {
    if (!assembled) s.assemble_normal_matrix();
    assembled = true;
  };

  // Backend choice.
  SolverBackend chosen = s.options.backend;
  if (chosen == SolverBackend::automatic && s.options.hierarchy &&
      s.report.unknowns >= s.options.auto_multigrid_min) {
    chosen = SolverBackend::multigrid;
    // Point Gauss-Seidel cannot smooth the error between strongly coupled
    // unknowns (long thin triangles under signed cotangent weights): where
    // many unknowns have such a coupling, the V-cycle converges too slowly and
    // gives way to CHOLMOD after its setup and 5-12 iterations, so the direct
    // solve goes first (when it is in the direct range).
    if (s.report.unknowns <= s.options.auto_direct_limit &&
        (assemble(), strong_coupling_share(s.M)) > s.options.auto_multigrid_max_strong)
      chosen = SolverBackend::cholmod;
  }
  if (chosen == SolverBackend::automatic) {
    chosen = SolverBackend::cholmod;
    if (s.report.unknowns > s.options.auto_direct_limit) {
      // Well conditioned when (almost) every unknown carries a constraint row
      // comparable to its fairness rows: then CG converges in tens of iterations.
      const std::size_t nf = s.vertex_of.size();
      std::vector<double> lap(nf, 0.0), con(nf, 0.0);
      const std::size_t lap_end = s.term_begin[t_vertex];
      for (std::size_t j = 0; j < nf; ++j)
        for (std::size_t q = s.at_outer[j]; q < s.at_outer[j + 1]; ++q)
          (static_cast<std::size_t>(s.at_row[q]) < lap_end ? lap[j] : con[j]) +=
              s.at_val[q] * s.at_val[q];
      std::size_t good = 0;
      for (std::size_t j = 0; j < nf; ++j) good += con[j] >= 0.05 * lap[j];
      if (static_cast<double>(good) >= 0.99 * static_cast<double>(nf))
        chosen = SolverBackend::conjugate_gradient;
    }
  }
  // With a refinement hierarchy, CHOLMOD's ordering is computed on the next
  // coarser level (SolverOptions::hierarchy_ordering, refinement_constraints):
  // METIS on the fine bi-Laplacian's 2-ring graph is most of the analysis.
  auto hierarchy_ordering = [&s]() -> detail::ConstraintSets {
    const SolverOptions& o = s.options;
    if (o.ordering != Ordering::metis || !o.hierarchy_ordering || !o.hierarchy ||
        o.hierarchy->prolongation.empty() || s.report.unknowns < refinement_ordering_min)
      return {};
    return [h = o.hierarchy, free_of = s.free_of, outer = &s.a_outer, unknown = &s.a_free] {
      return detail::refinement_constraints(h->prolongation.back(), free_of, {*outer, *unknown});
    };
  };
  s.matrix_free = chosen == SolverBackend::conjugate_gradient;
  if (s.matrix_free)
    s.M = detail::SymmetricMatrix(s.report.unknowns, s.report.unknowns);
  else
    assemble();
  s.report.nnz_system = static_cast<std::size_t>(s.M.nonZeros());
  s.report.assembly_seconds = seconds_since(t0);
  progress.report("assembly", 1.0);
  progress.check();
  const detail::NormalOperator op = s.normal_operator();
  switch (chosen) {
    case SolverBackend::eigen_ldlt:
      s.backend = detail::make_eigen_ldlt_backend(s.options);
      break;
    case SolverBackend::conjugate_gradient:
      s.backend = detail::make_cg_backend(s.options, &op);
      break;
    case SolverBackend::multigrid:
      if (!s.options.hierarchy)
        throw InvalidArgument(
            "the multigrid solver needs a mesh hierarchy (SolverOptions::hierarchy)");
      s.backend = detail::make_multigrid_backend(
          s.options, detail::reduce_hierarchy(*s.options.hierarchy, s.free_of),
          hierarchy_ordering());
      break;
    default:
      chosen = SolverBackend::cholmod;
      s.backend = detail::make_cholmod_backend(s.options, hierarchy_ordering());
      break;
  }
  s.report.backend = chosen;
  if (s.report.unknowns > 0) s.backend->factor(s.M, progress);
  const auto& st = s.backend->stats();
  s.report.analysis_seconds = st.analysis_seconds;
  s.report.factorization_seconds = st.factorization_seconds;
  s.report.nnz_factor = st.nnz_factor;
  s.report.factor_flops = st.flops;
  s.report.supernodal = st.supernodal;
  const std::size_t system_bytes =
      static_cast<std::size_t>(s.M.nonZeros()) * (sizeof(double) + sizeof(int)) +
      s.a_col.size() * (2 * sizeof(double) + 3 * sizeof(int));
  s.report.peak_memory_bytes = system_bytes + st.memory_bytes;
  s.ready = true;
  return s.report;
}

const PrecomputeReport& Optimizer::update_weights(const Problem& problem,
                                                  const Progress& progress) {
  Impl& s = *impl_;
  validate(problem);
  const Problem& old = s.problem;
  auto same = [&] {
    if (problem.vertex_count != old.vertex_count ||
        problem.vertices.size() != old.vertices.size() ||
        problem.faces.size() != old.faces.size() || problem.edges.size() != old.edges.size() ||
        problem.rings.size() != old.rings.size() || problem.rows.size() != old.rows.size() ||
        problem.pinned != old.pinned)
      return false;
    for (std::size_t k = 0; k < problem.vertices.size(); ++k)
      if (problem.vertices[k].vertex != old.vertices[k].vertex) return false;
    for (std::size_t k = 0; k < problem.faces.size(); ++k)
      if (problem.faces[k].vertices != old.faces[k].vertices) return false;
    for (std::size_t k = 0; k < problem.edges.size(); ++k)
      if (problem.edges[k].vertices != old.edges[k].vertices) return false;
    return true;
  };
  if (!same())
    throw InvalidArgument(
        "update_weights: the constraint structure differs; build a new Optimizer");
  const bool had_factor = s.ready && s.backend;
  detail::SymmetricMatrix previous = s.M;
  s.problem = problem;
  if (!had_factor) return precompute(progress);
  // Rebuild A and M with the new weights; reuse the symbolic analysis when the
  // pattern of M is unchanged (zero weights can drop entries).
  auto t0 = Clock::now();
  s.anchor_vertices.clear();
  s.report.warnings.clear();
  s.build_rows();
  s.check_components();
  s.build_transpose();
  if (!s.matrix_free) s.assemble_normal_matrix();
  s.report.assembly_seconds = seconds_since(t0);
  s.report.nnz_a = s.a_col.size();
  s.report.rows = s.a_outer.size() - 1;
  s.report.nnz_system = static_cast<std::size_t>(s.M.nonZeros());
  const bool same_pattern =
      previous.nonZeros() == s.M.nonZeros() &&
      std::equal(previous.outerIndexPtr(), previous.outerIndexPtr() + previous.outerSize() + 1,
                 s.M.outerIndexPtr()) &&
      std::equal(previous.innerIndexPtr(), previous.innerIndexPtr() + previous.nonZeros(),
                 s.M.innerIndexPtr());
  if (s.report.unknowns > 0) {
    if (same_pattern)
      s.backend->refactor(s.M, progress);
    else
      s.backend->factor(s.M, progress);
  }
  const auto& st = s.backend->stats();
  s.report.analysis_seconds = same_pattern ? 0.0 : st.analysis_seconds;
  s.report.factorization_seconds = st.factorization_seconds;
  s.report.nnz_factor = st.nnz_factor;
  s.report.factor_flops = st.flops;
  return s.report;
}

std::vector<SolveResult> Optimizer::solve(const std::vector<Targets>& targets,
                                          const Progress& progress) {
  Impl& s = *impl_;
  if (!s.ready) precompute(progress);
  const auto t_rhs = Clock::now();
  const std::size_t sets = targets.size();
  const int n = s.problem.vertex_count;
  const auto nf = static_cast<Eigen::Index>(s.vertex_of.size());
  std::vector<Eigen::MatrixXd> b(sets);
  std::vector<Positions> pins(sets);
  Eigen::MatrixXd B(nf, static_cast<Eigen::Index>(3 * sets)),
      X0(nf, static_cast<Eigen::Index>(3 * sets));
  for (std::size_t t = 0; t < sets; ++t) {
    s.compute_rhs(targets[t], b[t], pins[t]);
    // b' = b - A_P x_P, then B = A_F^T b'
    // (a copy only when there are pins to move to the right-hand side)
    const Eigen::MatrixXd& bt = b[t];
    Eigen::MatrixXd pinned_b;
    if (!s.problem.pinned.empty()) pinned_b = bt;
    Eigen::MatrixXd& bp = s.problem.pinned.empty() ? b[t] : pinned_b;
    if (!s.problem.pinned.empty()) {
      const std::size_t m = s.a_outer.size() - 1;
      for (std::size_t r = 0; r < m; ++r)
        for (std::size_t k = s.a_outer[r]; k < s.a_outer[r + 1]; ++k)
          if (s.a_free[k] < 0)
            bp.row(static_cast<Eigen::Index>(r)) -=
                s.a_val[k] * pins[t].row(s.pin_slot[static_cast<std::size_t>(s.a_col[k])]);
    }
    const auto col0 = static_cast<Eigen::Index>(3 * t);
#pragma omp parallel for schedule(static) \
    num_threads(s.threads) if (nf > detail::parallel_threshold)
    for (Eigen::Index j = 0; j < nf; ++j) {
      double acc[3] = {0, 0, 0};
      for (std::size_t q = s.at_outer[static_cast<std::size_t>(j)];
           q < s.at_outer[static_cast<std::size_t>(j) + 1]; ++q) {
        const double a = s.at_val[q];
        const Eigen::Index r = s.at_row[q];
        acc[0] += a * bp(r, 0);
        acc[1] += a * bp(r, 1);
        acc[2] += a * bp(r, 2);
      }
      for (int c = 0; c < 3; ++c) B(j, col0 + c) = acc[c];
      const auto& ref = targets[t].reference;
      for (int c = 0; c < 3; ++c)
        X0(j, col0 + c) = ref(s.vertex_of[static_cast<std::size_t>(j)], c);
    }
  }
  const double rhs_seconds = seconds_since(t_rhs);
  progress.check();

  const auto t_solve = Clock::now();
  Eigen::MatrixXd X = X0;
  detail::BackendSolve info;
  if (nf > 0) {
    progress.report("solve", 0.0);
    info = s.backend->solve(B, X, progress);
    if (s.backend->direct()) {
      // Up to two steps of iterative refinement if rounding left a visible residual.
      for (int step = 0; step < 2; ++step) {
        Eigen::MatrixXd MX;
        s.multiply_normal(X, MX);
        Eigen::MatrixXd Rm = B - MX;
        const double rn = Rm.colwise().norm().maxCoeff();
        const double bn = std::max(B.colwise().norm().maxCoeff(), 1e-300);
        if (!(rn > 1e-13 * bn)) break;
        Eigen::MatrixXd D;
        s.backend->solve(Rm, D, progress);
        X += D;
      }
    }
    progress.report("solve", 1.0);
  }
  const double solve_seconds = seconds_since(t_solve);

  Eigen::MatrixXd MX;
  if (nf > 0) s.multiply_normal(X, MX);
  std::vector<SolveResult> results(sets);
  for (std::size_t t = 0; t < sets; ++t) {
    SolveResult& res = results[t];
    res.positions.resize(n, 3);
    for (Eigen::Index j = 0; j < nf; ++j)
      for (int c = 0; c < 3; ++c)
        res.positions(s.vertex_of[static_cast<std::size_t>(j)], c) =
            X(j, static_cast<Eigen::Index>(3 * t) + c);
    for (std::size_t k = 0; k < s.problem.pinned.size(); ++k)
      res.positions.row(s.problem.pinned[k]) = pins[t].row(static_cast<Eigen::Index>(k));
    double residual = 0.0;
    for (int c = 0; c < 3 && nf > 0; ++c) {
      const auto col = static_cast<Eigen::Index>(3 * t) + c;
      const double bn = B.col(col).norm();
      const double rn = (MX.col(col) - B.col(col)).norm();
      residual = std::max(residual, bn > 0 ? rn / bn : rn);
    }
    res.residual = residual;
    res.iterations = info.iterations;
    res.converged = info.converged;
    if (!info.warning.empty()) res.warnings.push_back(info.warning);
    if (!info.converged)
      res.warnings.push_back("conjugate gradient stopped after " + std::to_string(info.iterations) +
                             " iterations at relative residual " + std::to_string(residual));
    if (s.options.compute_energies) {
      res.energy_before = s.energies(b[t], targets[t].reference);
      res.energy_after = s.energies(b[t], res.positions);
    }
    res.rhs_seconds = rhs_seconds / static_cast<double>(sets);
    res.solve_seconds = solve_seconds / static_cast<double>(sets);
  }
  return results;
}

SolveResult Optimizer::solve(const Targets& targets, const Progress& progress) {
  std::vector<Targets> one;
  one.push_back(targets);
  return std::move(solve(one, progress).front());
}

SolveResult optimize(const Problem& problem, const Targets& targets, const SolverOptions& options,
                     const Progress& progress) {
  Optimizer opt(problem, options);
  opt.precompute(progress);
  return opt.solve(targets, progress);
}

PrecomputeReport solve_normal_equations(const Eigen::SparseMatrix<double>& M,
                                        const Eigen::MatrixXd& B, Eigen::MatrixXd& X,
                                        const SolverOptions& options, const Progress& progress) {
  if (M.rows() != M.cols() || B.rows() != M.rows() || X.rows() != M.rows() || X.cols() != B.cols())
    throw InvalidArgument("normal equations: M is " + std::to_string(M.rows()) + " by " +
                          std::to_string(M.cols()) + ", B " + std::to_string(B.rows()) + " by " +
                          std::to_string(B.cols()) + ", X " + std::to_string(X.rows()) + " by " +
                          std::to_string(X.cols()));
  std::unique_ptr<detail::Backend> backend;
  PrecomputeReport report;
  switch (options.backend) {
    case SolverBackend::automatic:
    case SolverBackend::cholmod:
      backend = detail::make_cholmod_backend(options);
      report.backend = SolverBackend::cholmod;
      break;
    case SolverBackend::eigen_ldlt:
      backend = detail::make_eigen_ldlt_backend(options);
      report.backend = SolverBackend::eigen_ldlt;
      break;
    case SolverBackend::conjugate_gradient:
      backend = detail::make_cg_backend(options);
      report.backend = SolverBackend::conjugate_gradient;
      break;
    case SolverBackend::multigrid:
      throw InvalidArgument(
          "normal equations: the multigrid backend needs a mesh hierarchy (use an Optimizer)");
  }
  backend->factor(M, progress);
  const detail::BackendSolve s = backend->solve(B, X, progress);
  report.unknowns = static_cast<int>(M.rows());
  report.nnz_system = static_cast<std::size_t>(M.nonZeros());
  report.nnz_factor = backend->stats().nnz_factor;
  report.factor_flops = backend->stats().flops;
  report.supernodal = backend->stats().supernodal;
  report.peak_memory_bytes = backend->stats().memory_bytes;
  report.analysis_seconds = backend->stats().analysis_seconds;
  report.factorization_seconds = backend->stats().factorization_seconds;
  if (!s.warning.empty()) report.warnings.push_back(s.warning);
  return report;
}

const char* to_string(SolverBackend backend) {
  switch (backend) {
    case SolverBackend::automatic:
      return "automatic";
    case SolverBackend::cholmod:
      return "cholmod";
    case SolverBackend::eigen_ldlt:
      return "eigen_ldlt";
    case SolverBackend::conjugate_gradient:
      return "conjugate_gradient";
    case SolverBackend::multigrid:
      return "multigrid";
  }
  return "unknown";
}

}  // namespace fairmesh
