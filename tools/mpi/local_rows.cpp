// A rank's rows of the least-squares system (local_rows.hpp).

#include "local_rows.hpp"

#include <algorithm>
#include <map>

#include "fairmesh/solve/laplacian.hpp"

namespace fairmesh::mpi {

namespace {

/// Per owned vertex: on a boundary edge (one face), on a non-manifold edge
/// (three or more), used by a face. Exact for owned vertices: every face of
/// their edges is in the submesh.
struct VertexClass {
  std::vector<char> boundary, nonmanifold, used;
};

VertexClass classify(const LocalMesh& m) {
  const auto nl = m.global.size();
  VertexClass c{std::vector<char>(nl, 0), std::vector<char>(nl, 0), std::vector<char>(nl, 0)};
  std::map<std::pair<int, int>, int> edge_faces;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      c.used[static_cast<std::size_t>(m.F(f, k))] = 1;
      const int a = m.F(f, k), b = m.F(f, (k + 1) % 3);
      if (a < m.owned() || b < m.owned()) ++edge_faces[{std::min(a, b), std::max(a, b)}];
    }
  for (const auto& [e, count] : edge_faces) {
    if (count == 2) continue;
    auto& mark = count == 1 ? c.boundary : c.nonmanifold;
    mark[static_cast<std::size_t>(e.first)] = mark[static_cast<std::size_t>(e.second)] = 1;
  }
  return c;
}

std::array<double, 3> scaled(const LocalMesh& m, const std::vector<std::pair<int, double>>& terms) {
  std::array<double, 3> t{0, 0, 0};
  for (const auto& [v, a] : terms)
    for (int k = 0; k < 3; ++k) t[static_cast<std::size_t>(k)] += a * m.V(v, k);
  return t;
}

/// Local terms to distributed columns.
std::vector<std::pair<int, double>> to_global(const LocalMesh& m,
                                              std::vector<std::pair<int, double>> terms) {
  for (auto& [v, a] : terms) v = m.global[static_cast<std::size_t>(v)];
  return terms;
}

/// State shared by the row builders of one rank.
struct Builder {
  const LocalMesh& m;
  const ProblemSettings& o;
  VertexClass cls;
  SparseMatrix L;                       ///< local Laplacian (rows of ghosts unused)
  std::vector<std::vector<int>> curve;  ///< denoise: curve-row neighbours of crease vertices
  std::vector<char> pinned;
  LocalRows out;

  /// Adds a row given in local indices; its target is the same row applied to
  /// the reference positions times `target_scale` (0: a zero target).
  void row(const std::vector<std::pair<int, double>>& local, double target_scale = 1.0) {
    std::array<double, 3> t = scaled(m, local);
    for (double& x : t) x *= target_scale;
    out.add(to_global(m, local), t);
  }
  [[nodiscard]] bool on_boundary(int v) const {
    const auto i = static_cast<std::size_t>(v);
    return cls.boundary[i] || (o.verb == Verb::denoise && cls.nonmanifold[i]);
  }
  [[nodiscard]] bool flag(int v, VertexFlag f) const {
    return (m.flags[static_cast<std::size_t>(v)] & f) != 0;
  }
};

void build_laplacian(Builder& b) {
  LaplacianOptions lo;
  lo.weights = b.o.weights;
  lo.boundary = b.o.boundary == BoundaryMode::smooth ? BoundaryRows::curve : BoundaryRows::one_ring;
  LaplacianStats stats;
  b.L = laplacian(b.m.V, b.m.F, lo, &stats);
  b.curve.assign(b.m.global.size(), {});
  if (b.o.verb != Verb::denoise || !b.m.any_creases) return;
  for (const auto& e : b.m.crease_edges) {
    b.curve[static_cast<std::size_t>(e[0])].push_back(e[1]);
    b.curve[static_cast<std::size_t>(e[1])].push_back(e[0]);
  }
  for (int v = 0; v < b.m.owned(); ++v) {
    auto& c = b.curve[static_cast<std::size_t>(v)];
    if (c.size() != 2 || b.flag(v, flag_corner) || b.on_boundary(v)) c.clear();
  }
}

/// Which owned vertices are held exactly.
void choose_pins(Builder& b) {
  b.pinned.assign(static_cast<std::size_t>(b.m.owned()), 0);
  for (int v = 0; v < b.m.owned(); ++v) {
    const auto i = static_cast<std::size_t>(v);
    const bool fixed = b.o.boundary == BoundaryMode::fixed;
    bool pin = !b.cls.used[i];
    if (b.o.verb == Verb::denoise)
      pin = pin || (b.on_boundary(v) && fixed) || (b.flag(v, flag_corner) && b.o.pin_corners);
    else
      pin = pin || (b.cls.boundary[i] && fixed);
    if (!pin) continue;
    b.pinned[i] = 1;
    b.out.pinned.push_back(b.m.global[i]);
    for (int k = 0; k < 3; ++k) b.out.pin_targets.push_back(b.m.V(v, k));
  }
}

void laplacian_rows(Builder& b) {
  const SparseMatrix& L = b.L;
  for (int v = 0; v < b.m.owned(); ++v) {
    const auto i = static_cast<std::size_t>(v);
    // fair with fixed boundaries drops the pinned rows (make_problem's weight 0)
    if (b.o.verb == Verb::fair && b.pinned[i] && b.cls.used[i]) continue;
    std::vector<std::pair<int, double>> terms;
    const auto& c = b.curve[i];
    if (!c.empty()) {
      terms = {{v, 1.0}};
      for (int j : c) terms.emplace_back(j, -1.0 / static_cast<double>(c.size()));
    } else {
      for (int k = L.outerIndexPtr()[v]; k < L.outerIndexPtr()[v + 1]; ++k)
        terms.emplace_back(L.innerIndexPtr()[k], L.valuePtr()[k]);
    }
    if (terms.empty()) continue;  // isolated vertex: no row (it is pinned)
    b.row(terms, 0.0);
  }
}

void face_rows(Builder& b) {
  if (!(b.o.lambda > 0)) return;
  for (Eigen::Index f = 0; f < b.m.F.rows(); ++f) {
    const int a = b.m.F(f, 0), c = b.m.F(f, 1), d = b.m.F(f, 2);
    const int first =
        std::min({b.m.global[static_cast<std::size_t>(a)], b.m.global[static_cast<std::size_t>(c)],
                  b.m.global[static_cast<std::size_t>(d)]});
    if (first < b.m.begin || first >= b.m.end) continue;  // another rank's face
    b.row({{a, b.o.lambda}, {c, b.o.lambda}, {d, b.o.lambda}});
  }
}

void vertex_rows(Builder& b) {
  for (int v = 0; v < b.m.owned(); ++v) {
    const auto i = static_cast<std::size_t>(v);
    if (b.pinned[i]) continue;
    double w = 0.0;
    if (b.o.verb == Verb::fair) {
      w = b.o.mu;
    } else if (b.flag(v, flag_corner)) {
      w = 10.0 * b.o.mu;
    } else if (b.flag(v, flag_crease) && !b.on_boundary(v) && b.o.mu > 0) {
      w = b.o.mu;
    } else if (b.on_boundary(v) && b.o.boundary == BoundaryMode::smooth) {
      w = b.o.boundary_weight;
    }
    if (w > 0) b.row({{v, w}});
  }
}

void edge_rows(Builder& b) {
  if (b.o.verb != Verb::denoise || !(b.o.crease_edge_weight > 0)) return;
  for (const auto& e : b.m.crease_edges) {
    const int first = std::min(b.m.global[static_cast<std::size_t>(e[0])],
                               b.m.global[static_cast<std::size_t>(e[1])]);
    if (first < b.m.begin || first >= b.m.end) continue;
    const double h = 0.5 * b.o.crease_edge_weight;
    b.row({{e[0], h}, {e[1], h}});
  }
}

void ring_rows(Builder& b) {
  if (b.o.verb != Verb::fair || !(b.o.ring_weight > 0)) return;
  const SparseMatrix& L = b.L;
  for (int v = 0; v < b.m.owned(); ++v) {
    std::vector<std::pair<int, double>> terms;
    for (int k = L.outerIndexPtr()[v]; k < L.outerIndexPtr()[v + 1]; ++k)
      if (L.innerIndexPtr()[k] != v) terms.emplace_back(L.innerIndexPtr()[k], 1.0);
    if (terms.empty()) continue;
    for (auto& t : terms) t.second = b.o.ring_weight / static_cast<double>(terms.size());
    b.row(terms);
  }
}

void count(Builder& b) {
  for (int v = 0; v < b.m.owned(); ++v) {
    b.out.boundary_vertices += b.on_boundary(v) ? 1 : 0;
    b.out.crease_vertices += b.flag(v, flag_crease) ? 1 : 0;
    b.out.corners += b.flag(v, flag_corner) ? 1 : 0;
  }
}

}  // namespace

void LocalRows::add(const std::vector<std::pair<int, double>>& terms,
                    const std::array<double, 3>& t) {
  std::vector<std::pair<int, double>> sorted = terms;
  std::sort(sorted.begin(), sorted.end());
  for (std::size_t k = 0; k < sorted.size(); ++k) {
    if (k > 0 && sorted[k].first == sorted[k - 1].first) {
      values.back() += sorted[k].second;
      continue;
    }
    cols.push_back(sorted[k].first);
    values.push_back(sorted[k].second);
  }
  outer.push_back(static_cast<int>(cols.size()));
  targets.insert(targets.end(), t.begin(), t.end());
}

void LocalRows::release_rows() {
  std::vector<int>().swap(outer);
  std::vector<int>().swap(cols);
  std::vector<double>().swap(values);
  std::vector<double>().swap(targets);
}

LocalRows build_local_rows(const LocalMesh& mesh, const ProblemSettings& settings) {
  Builder b{mesh, settings, classify(mesh), {}, {}, {}, {}};
  build_laplacian(b);
  choose_pins(b);
  laplacian_rows(b);
  face_rows(b);
  vertex_rows(b);
  edge_rows(b);
  ring_rows(b);
  count(b);
  return std::move(b.out);
}

}  // namespace fairmesh::mpi
