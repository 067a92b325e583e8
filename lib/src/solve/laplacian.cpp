#include "fairmesh/solve/laplacian.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "fairmesh/core/error.hpp"
#include "core/parallel.hpp"

namespace fairmesh {

namespace {

struct Entry {
  int col;
  int faces;      // number of triangles contributing (1 per face containing the edge)
  double weight;  // accumulated scheme-specific weight
};

void check_faces(int n, const Triangles& F) {
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (F(f, k) < 0 || F(f, k) >= n)
        throw InvalidArgument("laplacian: face " + std::to_string(f) + " references vertex " +
                              std::to_string(F(f, k)) + " (mesh has " + std::to_string(n) +
                              " vertices)");
}

// Per-corner geometry of a triangle: cotangent and tan(theta/2) at each corner,
// plus edge lengths; `degenerate` when its area is negligible.
struct Corner {
  double cot[3];
  double half_tan[3];
  double len[3];  // len[k] = |p_{k+1} - p_k|
  bool degenerate;
  int clamped;
};

Corner corner_geometry(const Positions& V, int a, int b, int c, double clamp) {
  const Eigen::Vector3d p[3] = {V.row(a).transpose(), V.row(b).transpose(), V.row(c).transpose()};
  Corner g{};
  double longest2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double l2 = (p[(k + 1) % 3] - p[k]).squaredNorm();
    g.len[k] = std::sqrt(l2);
    longest2 = std::max(longest2, l2);
  }
  const double twice_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
  g.degenerate = !(twice_area > 1e-12 * longest2) || !std::isfinite(twice_area);
  if (g.degenerate) return g;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d u = p[(k + 1) % 3] - p[k];
    const Eigen::Vector3d v = p[(k + 2) % 3] - p[k];
    const double d = u.dot(v);
    double cot = d / twice_area;  // |u x v| is twice the area for every corner
    if (cot > clamp) {
      cot = clamp;
      ++g.clamped;
    } else if (cot < -clamp) {
      cot = -clamp;
      ++g.clamped;
    }
    g.cot[k] = cot;
    const double denom = u.norm() * v.norm() + d;  // tan(theta/2) = |u x v| / (|u||v| + u.v)
    g.half_tan[k] = denom > 1e-300 ? twice_area / denom : clamp;
  }
  return g;
}

}  // namespace

SparseMatrix laplacian(const Positions& V, const Triangles& F, const LaplacianOptions& options,
                       LaplacianStats* stats_out) {
  const int n = static_cast<int>(V.rows());
  check_faces(n, F);
  if (!(options.cotangent_clamp > 0.0))
    throw InvalidArgument("laplacian: cotangent_clamp must be positive");
  const Eigen::Index nf = F.rows();
  const LaplacianWeights scheme = options.weights;
  const bool geometric =
      scheme == LaplacianWeights::cotangent || scheme == LaplacianWeights::mean_value;

  // 1. Scatter two entries per face corner into per-row segments.
  std::vector<int> start(static_cast<std::size_t>(n) + 1, 0);
  for (Eigen::Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) start[static_cast<std::size_t>(F(f, k)) + 1] += 2;
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<Entry> entries(static_cast<std::size_t>(start.back()));
  std::vector<int> fill(start.begin(), start.end() - 1);
  LaplacianStats stats;
  for (Eigen::Index f = 0; f < nf; ++f) {
    const int idx[3] = {F(f, 0), F(f, 1), F(f, 2)};
    Corner g{};
    if (geometric) {
      g = corner_geometry(V, idx[0], idx[1], idx[2], options.cotangent_clamp);
      stats.clamped_cotangents += static_cast<std::size_t>(g.clamped);
      if (g.degenerate) stats.degenerate_corners += 3;
    }
    for (int k = 0; k < 3; ++k) {
      const int i = idx[k], j = idx[(k + 1) % 3], o = idx[(k + 2) % 3];
      double wij = 0.0, wio = 0.0;
      if (geometric && !g.degenerate) {
        if (scheme == LaplacianWeights::cotangent) {
          // edge (i,j) is opposite corner k+2, edge (i,o) opposite corner k+1
          wij = 0.5 * g.cot[(k + 2) % 3];
          wio = 0.5 * g.cot[(k + 1) % 3];
        } else {  // mean value: tan(theta_i / 2) / |e|
          const double len_ij = g.len[k], len_io = g.len[(k + 2) % 3];
          wij = len_ij > 0 ? g.half_tan[k] / len_ij : 0.0;
          wio = len_io > 0 ? g.half_tan[k] / len_io : 0.0;
        }
      }
      auto& si = fill[static_cast<std::size_t>(i)];
      entries[static_cast<std::size_t>(si++)] = {j, 1, wij};
      entries[static_cast<std::size_t>(si++)] = {o, 1, wio};
    }
  }

  // 2. Per row: sort by column, merge duplicates, compute normalised weights.
  std::vector<int> merged(static_cast<std::size_t>(n), 0);
  std::vector<std::size_t> fallback(static_cast<std::size_t>(n), 0),
      negative(static_cast<std::size_t>(n), 0);
  const bool curve = options.boundary == BoundaryRows::curve;
#pragma omp parallel for schedule(static) if (n > detail::parallel_threshold)
  for (int i = 0; i < n; ++i) {
    Entry* b = entries.data() + start[static_cast<std::size_t>(i)];
    Entry* e = entries.data() + start[static_cast<std::size_t>(i) + 1];
    std::sort(b, e, [](const Entry& x, const Entry& y) { return x.col < y.col; });
    Entry* out = b;
    for (Entry* it = b; it != e; ++it) {
      if (out != b && (out - 1)->col == it->col) {
        (out - 1)->faces += it->faces;
        (out - 1)->weight += it->weight;
      } else {
        *out++ = *it;
      }
    }
    const int m = static_cast<int>(out - b);
    bool on_boundary = false;
    for (int k = 0; k < m; ++k) on_boundary |= b[k].faces == 1;
    if (curve && on_boundary) {
      // keep only boundary-edge neighbours, uniform weights
      int kept = 0;
      for (int k = 0; k < m; ++k)
        if (b[k].faces == 1) b[kept++] = {b[k].col, 1, 1.0};
      merged[static_cast<std::size_t>(i)] = kept;
      continue;
    }
    switch (scheme) {
      case LaplacianWeights::uniform:
        for (int k = 0; k < m; ++k) b[k].weight = 1.0;
        break;
      case LaplacianWeights::inverse_distance:
        for (int k = 0; k < m; ++k) {
          const double len = (V.row(b[k].col) - V.row(i)).norm();
          b[k].weight = len > 0.0 && std::isfinite(len) ? 1.0 / len : 0.0;
        }
        break;
      case LaplacianWeights::cotangent:
        for (int k = 0; k < m; ++k) {
          if (b[k].weight < 0.0) {
            ++negative[static_cast<std::size_t>(i)];
            if (options.clamp_negative) b[k].weight = 0.0;
          }
        }
        break;
      case LaplacianWeights::mean_value:
        break;
    }
    double sum = 0.0;
    for (int k = 0; k < m; ++k) sum += b[k].weight;
    double abs_sum = 0.0;
    for (int k = 0; k < m; ++k) abs_sum += std::abs(b[k].weight);
    if (m > 0 && !(sum > 1e-12 * std::max(abs_sum, 1e-300))) {
      for (int k = 0; k < m; ++k) b[k].weight = 1.0;
      fallback[static_cast<std::size_t>(i)] = 1;
    }
    merged[static_cast<std::size_t>(i)] = m;
  }

  // 3. Write CSR: diagonal 1, off-diagonal -w_ij / sum_j w_ij, columns sorted.
  std::vector<int> outer(static_cast<std::size_t>(n) + 1, 0);
  for (int i = 0; i < n; ++i) {
    const int m = merged[static_cast<std::size_t>(i)];
    outer[static_cast<std::size_t>(i) + 1] =
        outer[static_cast<std::size_t>(i)] + (m > 0 ? m + 1 : 0);
  }
  SparseMatrix L(n, n);
  L.resizeNonZeros(outer.back());
  std::copy(outer.begin(), outer.end(), L.outerIndexPtr());
  int* inner = L.innerIndexPtr();
  double* values = L.valuePtr();
#pragma omp parallel for schedule(static) if (n > detail::parallel_threshold)
  for (int i = 0; i < n; ++i) {
    const int m = merged[static_cast<std::size_t>(i)];
    if (m == 0) continue;
    const Entry* b = entries.data() + start[static_cast<std::size_t>(i)];
    double sum = 0.0;
    for (int k = 0; k < m; ++k) sum += b[k].weight;
    int pos = outer[static_cast<std::size_t>(i)];
    bool diagonal_done = false;
    for (int k = 0; k < m; ++k) {
      if (!diagonal_done && b[k].col > i) {
        inner[pos] = i;
        values[pos++] = 1.0;
        diagonal_done = true;
      }
      inner[pos] = b[k].col;
      values[pos++] = -b[k].weight / sum;
    }
    if (!diagonal_done) {
      inner[pos] = i;
      values[pos] = 1.0;
    }
  }
  for (int i = 0; i < n; ++i) {
    stats.uniform_fallback_rows += fallback[static_cast<std::size_t>(i)];
    stats.negative_weights += negative[static_cast<std::size_t>(i)];
    if (merged[static_cast<std::size_t>(i)] == 0) ++stats.isolated_vertices;
  }
  if (stats_out) *stats_out = stats;
  return L;
}

SparseMatrix laplacian(const TriMesh& mesh, const LaplacianOptions& options,
                       LaplacianStats* stats) {
  return laplacian(positions(mesh), triangles(mesh), options, stats);
}

SparseMatrix uniform_laplacian(int vertex_count, const std::vector<std::array<int, 2>>& edges) {
  std::vector<std::vector<int>> nbr(static_cast<std::size_t>(vertex_count));
  for (const auto& e : edges) {
    if (e[0] < 0 || e[1] < 0 || e[0] >= vertex_count || e[1] >= vertex_count)
      throw InvalidArgument("uniform_laplacian: edge references a vertex out of range");
    if (e[0] == e[1]) continue;
    nbr[static_cast<std::size_t>(e[0])].push_back(e[1]);
    nbr[static_cast<std::size_t>(e[1])].push_back(e[0]);
  }
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < vertex_count; ++i) {
    auto& r = nbr[static_cast<std::size_t>(i)];
    std::sort(r.begin(), r.end());
    r.erase(std::unique(r.begin(), r.end()), r.end());
    if (r.empty()) continue;
    t.emplace_back(i, i, 1.0);
    for (int j : r) t.emplace_back(i, j, -1.0 / static_cast<double>(r.size()));
  }
  SparseMatrix L(vertex_count, vertex_count);
  L.setFromTriplets(t.begin(), t.end());
  return L;
}

namespace {

// Every face side as a (smaller, larger) vertex pair, sorted, repeats kept (an
// edge of two faces appears twice); sides of repeated corners are left out.
std::vector<std::array<int, 2>> sorted_face_sides(const Triangles& F) {
  std::vector<std::array<int, 2>> e;
  e.reserve(static_cast<std::size_t>(3 * F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      int a = F(f, k), b = F(f, (k + 1) % 3);
      if (a > b) std::swap(a, b);
      if (a != b) e.push_back({a, b});
    }
  std::sort(e.begin(), e.end());
  return e;
}

}  // namespace

std::vector<std::array<int, 2>> unique_edges(const Triangles& F) {
  std::vector<std::array<int, 2>> e = sorted_face_sides(F);
  e.erase(std::unique(e.begin(), e.end()), e.end());
  return e;
}

std::vector<bool> boundary_vertex_mask(int vertex_count, const Triangles& F) {
  const std::vector<std::array<int, 2>> e = sorted_face_sides(F);
  std::vector<bool> mask(static_cast<std::size_t>(vertex_count), false);
  for (std::size_t i = 0; i < e.size();) {
    std::size_t j = i;
    while (j < e.size() && e[j] == e[i]) ++j;
    if (j - i == 1 && e[i][0] < vertex_count && e[i][1] < vertex_count && e[i][0] >= 0) {
      mask[static_cast<std::size_t>(e[i][0])] = true;
      mask[static_cast<std::size_t>(e[i][1])] = true;
    }
    i = j;
  }
  return mask;
}

}  // namespace fairmesh
