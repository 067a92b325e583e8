// improve(), step 2: the operator of the global solve. Uniform (density
// weighted) rows for free vertices, curve rows for curve vertices, their
// shape-keeping targets, and positional rows for every moving vertex.

#include <cmath>
#include <utility>

#include "algorithms/improve/improve_steps.hpp"
#include "fairmesh/solve/laplacian.hpp"

namespace fairmesh::improve_steps {

namespace {

// Fairness weights of the free vertices' rows: uniform (density 0), or
// w_ij = (size_i + size_j)^-density with a smoothed local edge length `size`, so
// that the equilibrium keeps the input's vertex density (denser where the
// simplifier kept more vertices, i.e. where the surface bends) while the
// triangle shapes still regularise. local_sizes() is `size` (all 0 with density 0).
std::vector<double> local_sizes(const Positions& V, const ImproveOptions& options,
                                const Classification& features) {
  const int n = static_cast<int>(V.rows());
  std::vector<double> size(static_cast<std::size_t>(n), 0.0);
  if (options.density > 0) {
    std::vector<int> cnt(static_cast<std::size_t>(n), 0);
    for (const auto& e : features.topo.edges) {
      const double l = (V.row(e.v[0]) - V.row(e.v[1])).norm();
      for (int v : e.v) {
        size[static_cast<std::size_t>(v)] += l;
        ++cnt[static_cast<std::size_t>(v)];
      }
    }
    for (int i = 0; i < n; ++i)
      if (cnt[static_cast<std::size_t>(i)])
        size[static_cast<std::size_t>(i)] /= cnt[static_cast<std::size_t>(i)];
    for (int it = 0; it < options.density_smoothing; ++it) {
      std::vector<double> next(size);
      for (int i = 0; i < n; ++i) {
        const auto& r = features.ring[static_cast<std::size_t>(i)];
        if (r.empty()) continue;
        double sum = 0;
        for (int j : r) sum += size[static_cast<std::size_t>(j)];
        next[static_cast<std::size_t>(i)] =
            0.5 * size[static_cast<std::size_t>(i)] + 0.5 * sum / static_cast<double>(r.size());
      }
      size = std::move(next);
    }
  }
  return size;
}

// The normalised fairness weights w of vertex i's ring (Classification::ring order).
struct RingWeights {
  const std::vector<std::vector<int>>& ring;
  const std::vector<double>& size;
  double density;

  void operator()(int i, std::vector<double>& w) const {
    const auto& r = ring[static_cast<std::size_t>(i)];
    w.assign(r.size(), 1.0);
    if (density > 0)
      for (std::size_t k = 0; k < r.size(); ++k) {
        const double h = size[static_cast<std::size_t>(i)] + size[static_cast<std::size_t>(r[k])];
        w[k] = h > 0 ? std::pow(h, -density) : 1.0;
      }
    double sum = 0;
    for (double x : w) sum += x;
    for (double& x : w) x /= sum;
  }
};

// The free vertices' targets of options.shape (empty for ShapeTargets::zero).
Positions shape_targets(const Positions& V, const Triangles& F, const ImproveOptions& options,
                        const Classification& features, const RingWeights& ring_weights) {
  const int n = static_cast<int>(V.rows());
  Positions shape_delta;
  if (options.shape == ShapeTargets::cotangent) {
    const SparseMatrix Lc = laplacian(V, F, {.weights = LaplacianWeights::cotangent});
    shape_delta = Lc * V;
  } else if (options.shape == ShapeTargets::uniform_normal) {
    Positions N = Positions::Zero(n, 3);
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int k = 0; k < 3; ++k)
        N.row(F(f, k)) += features.face_normals[static_cast<std::size_t>(f)].transpose();
    shape_delta = Positions::Zero(n, 3);
    std::vector<double> w;
    for (int i = 0; i < n; ++i) {
      const double l = N.row(i).norm();
      const auto& r = features.ring[static_cast<std::size_t>(i)];
      if (!(l > 0) || r.empty()) continue;
      ring_weights(i, w);
      Eigen::RowVector3d d = V.row(i);
      for (std::size_t k = 0; k < r.size(); ++k) d -= w[k] * V.row(r[k]);
      const Eigen::RowVector3d nn = N.row(i) / l;
      shape_delta.row(i) = d.dot(nn) * nn;
    }
  }
  return shape_delta;
}

// The fairness rows (triplets of the #V by #V operator) and their weights and
// targets: free vertices their weighted ring, curve vertices their two curve
// neighbours with the input curve's bend as target, pinned vertices a
// zero-weight row (kept for the structure).
void fairness_rows(const Positions& V, const Classification& features,
                   const RingWeights& ring_weights, const Positions& shape_delta,
                   std::vector<Eigen::Triplet<double>>& trip, Eigen::VectorXd& row_weight,
                   Positions& delta) {
  const int n = static_cast<int>(V.rows());
  trip.reserve(static_cast<std::size_t>(7 * n));
  row_weight = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (features.kind[u] == VertexKind::pinned) {
      trip.emplace_back(i, i, 1.0);  // a row is needed for the structure; its weight is 0
      continue;
    }
    row_weight(i) = 1.0;
    trip.emplace_back(i, i, 1.0);
    if (features.kind[u] == VertexKind::free) {
      std::vector<double> w;
      ring_weights(i, w);
      for (std::size_t k = 0; k < features.ring[u].size(); ++k)
        trip.emplace_back(i, features.ring[u][k], -w[k]);
      if (shape_delta.rows()) delta.row(i) = shape_delta.row(i);
    } else {
      const int a = features.curve[u][0], b = features.curve[u][1];
      trip.emplace_back(i, a, -0.5);
      trip.emplace_back(i, b, -0.5);
      // Keep the curve's bend, not its (irregular) spacing: the part of the
      // input's curve Laplacian across the chord.
      const Eigen::RowVector3d l = V.row(i) - 0.5 * (V.row(a) + V.row(b));
      Eigen::RowVector3d t = V.row(b) - V.row(a);
      const double tl = t.norm();
      delta.row(i) = tl > 0 ? Eigen::RowVector3d(l - l.dot(t / tl) * (t / tl)) : l;
    }
  }
}

}  // namespace

Operator build_operator(const Positions& V, const Triangles& F, const ImproveOptions& options,
                        const Classification& features) {
  const int n = static_cast<int>(V.rows());
  Operator out;
  out.delta = Positions::Zero(n, 3);
  const std::vector<double> size = local_sizes(V, options, features);
  const RingWeights ring_weights{features.ring, size, options.density};
  const Positions shape_delta = shape_targets(V, F, options, features, ring_weights);
  std::vector<Eigen::Triplet<double>> trip;
  Eigen::VectorXd row_weight;
  fairness_rows(V, features, ring_weights, shape_delta, trip, row_weight, out.delta);
  Problem& problem = out.problem;
  problem.vertex_count = n;
  problem.laplacian.resize(n, n);
  problem.laplacian.setFromTriplets(trip.begin(), trip.end());
  problem.laplacian_weights = row_weight;
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (features.kind[u] == VertexKind::pinned) {
      problem.pinned.push_back(i);
    } else {
      const double mu =
          features.kind[u] == VertexKind::curve ? options.curve_fidelity : options.fidelity;
      problem.vertices.push_back({.vertex = i, .weight = mu});
      out.constrained.push_back(i);
    }
  }
  if (options.barycenter > 0) add_face_constraints(problem, F, options.barycenter);
  problem.free_components = FreeComponents::anchor;
  return out;
}

}  // namespace fairmesh::improve_steps
