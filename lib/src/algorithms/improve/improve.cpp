#include "fairmesh/algorithms/improve.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <string>

#include "algorithms/improve/improve_internal.hpp"
#include "algorithms/improve/improve_steps.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/solve/laplacian.hpp"

namespace fairmesh {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

constexpr double deg = M_PI / 180.0;

// Smallest angle of a triangle, radians (0 for degenerate ones).
double min_angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d p[3] = {a, b, c};
  double best = M_PI;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d u = p[(k + 1) % 3] - p[k], v = p[(k + 2) % 3] - p[k];
    const double lu = u.norm(), lv = v.norm();
    if (!(lu > 0) || !(lv > 0)) return 0.0;
    best = std::min(best, std::atan2(u.cross(v).norm(), u.dot(v)));
  }
  return best;
}

// Radius ratio 2 r_in / r_circ of a triangle: 1 equilateral, 0 degenerate.
double radius_ratio(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const double la = (b - c).norm(), lb = (c - a).norm(), lc = (a - b).norm();
  const double area2 = (b - a).cross(c - a).norm();  // twice the area
  const double denominator = (la + lb + lc) * la * lb * lc;
  return denominator > 0 ? 4.0 * area2 * area2 / denominator : 0.0;
}

Eigen::Vector3d face_normal(const Positions& V, const Triangles& F, Eigen::Index f) {
  const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
  return (b - a).cross(c - a);
}

// Closest point on segment [a, b] to p.
Eigen::Vector3d closest_on_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                   const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double l2 = d.squaredNorm();
  if (!(l2 > 0)) return a;
  const double t = std::clamp((p - a).dot(d) / l2, 0.0, 1.0);
  return a + t * d;
}

}  // namespace

namespace detail {

MeshEdges mesh_edges(int vertex_count, const Triangles& F) {
  MeshEdges out;
  std::vector<std::pair<std::uint64_t, int>> half;  // (edge key, face)
  half.reserve(static_cast<std::size_t>(3 * F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint32_t>(F(f, k)),
                 b = static_cast<std::uint32_t>(F(f, (k + 1) % 3));
      const std::uint64_t key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
      half.emplace_back(key, static_cast<int>(f));
    }
  std::sort(half.begin(), half.end());
  for (std::size_t i = 0; i < half.size();) {
    std::size_t j = i;
    while (j < half.size() && half[j].first == half[i].first) ++j;
    Edge e;
    e.v = {static_cast<int>(half[i].first >> 32), static_cast<int>(half[i].first & 0xffffffffu)};
    e.faces_begin = static_cast<int>(out.edge_faces.size());
    for (std::size_t k = i; k < j; ++k) out.edge_faces.push_back(half[k].second);
    e.face_count = static_cast<int>(j - i);
    out.edges.push_back(e);
    i = j;
  }
  out.vertex_count = vertex_count;
  return out;
}

}  // namespace detail

ReferenceSurface::ReferenceSurface(Positions V, Triangles F) : V_(std::move(V)), F_(std::move(F)) {
  if (F_.rows() == 0) throw InvalidArgument("improve: the reference surface has no faces");
  if (F_.minCoeff() < 0 || F_.maxCoeff() >= V_.rows())
    throw InvalidArgument("improve: a reference face references a vertex out of range");
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (Eigen::Index f = 0; f < F_.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p = V_.row(F_(f, k)).transpose();
      if (!p.allFinite())
        throw InvalidArgument("improve: the reference surface has NaN or infinite positions");
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  diagonal_ = (hi - lo).norm();
  tree_ = std::make_shared<const ClosestPointTree>(V_, F_);
}

void validate(const ImproveOptions& o) {
  auto bad = [](const std::string& what) { throw InvalidArgument("improve: " + what); };
  if (!(o.fidelity >= 0 && std::isfinite(o.fidelity))) bad("fidelity must be >= 0");
  if (!(o.barycenter >= 0 && std::isfinite(o.barycenter))) bad("barycenter must be >= 0");
  if (!(o.normal_angle >= 0.0 && o.normal_angle <= 180.0))
    bad("normal_angle must be in [0, 180] degrees");
  if (!(o.fidelity > 0 || o.barycenter > 0))
    bad("fidelity or barycenter must be positive (nothing holds the shape)");
  if (!(o.density >= 0 && o.density <= 1)) bad("density must be in [0, 1]");
  if (o.density_smoothing < 0) bad("density_smoothing must be >= 0");
  if (!(o.curve_fidelity > 0 && std::isfinite(o.curve_fidelity))) bad("curve_fidelity must be > 0");
  if (!(o.feature_angle >= 0 && o.feature_angle <= 180))
    bad("feature_angle must be in [0, 180] degrees");
  if (o.repair_rounds < 0) bad("repair_rounds must be >= 0");
  if (!(o.repair_factor > 1 && std::isfinite(o.repair_factor))) bad("repair_factor must be > 1");
  if (!(o.max_normal_change > 0 && o.max_normal_change <= 180))
    bad("max_normal_change must be in (0, 180] degrees");
  if (!(o.min_angle >= 0 && o.min_angle < 60)) bad("min_angle must be in [0, 60) degrees");
  if (!(o.max_error_growth >= 0 && std::isfinite(o.max_error_growth)))
    bad("max_error_growth must be >= 0");
  if (!(o.max_deviation >= 0 && std::isfinite(o.max_deviation))) bad("max_deviation must be >= 0");
  if (!(o.polish_angle > 0 && o.polish_angle < 60)) bad("polish_angle must be in (0, 60) degrees");
  if (!(o.polish_ratio >= 0 && o.polish_ratio <= 1)) bad("polish_ratio must be in [0, 1]");
  if (!(o.polish_weight >= 0 && std::isfinite(o.polish_weight))) bad("polish_weight must be >= 0");
  if (o.polish_sweeps < 0) bad("polish_sweeps must be >= 0");
}

ImproveResult improve(const Positions& V, const Triangles& F, const ImproveOptions& options,
                      const ImproveConstraints& constraints, const ReferenceSurface* reference,
                      const Progress& progress) {
  validate(options);
  const auto t0 = Clock::now();
  const int n = static_cast<int>(V.rows());
  if (F.rows() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= n))
    throw InvalidArgument("improve: a face references a vertex out of range");
  if (!V.allFinite()) throw InvalidArgument("improve: positions contain NaN or infinity");
  if (!constraints.pinned.empty() && static_cast<int>(constraints.pinned.size()) != n)
    throw InvalidArgument("improve: pinned has " + std::to_string(constraints.pinned.size()) +
                          " entries for " + std::to_string(n) + " vertices");
  for (const auto& e : constraints.curve_edges)
    if (e[0] < 0 || e[1] < 0 || e[0] >= n || e[1] >= n || e[0] == e[1])
      throw InvalidArgument("improve: curve edge (" + std::to_string(e[0]) + ", " +
                            std::to_string(e[1]) + ") is not a valid vertex pair");

  ImproveResult result;
  ImproveReport& report = result.report;
  report.vertices = static_cast<std::size_t>(n);
  report.faces = static_cast<std::size_t>(F.rows());
  result.V = V;
  if (n == 0 || F.rows() == 0) return result;

  // --- topology: edges, boundary, creases, curve graph
  const detail::MeshEdges topo = detail::mesh_edges(n, F);
  std::vector<Eigen::Vector3d> fn(static_cast<std::size_t>(F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    fn[static_cast<std::size_t>(f)] = face_normal(V, F, f);
  std::vector<std::vector<int>> ring(static_cast<std::size_t>(n));
  std::vector<std::vector<int>> curve(static_cast<std::size_t>(n));
  std::vector<bool> on_boundary(static_cast<std::size_t>(n), false),
      has_face(static_cast<std::size_t>(n), false);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) has_face[static_cast<std::size_t>(F(f, k))] = true;
  const double cos_feature = std::cos(options.feature_angle * deg);
  std::vector<std::uint64_t> extra;
  for (const auto& e : constraints.curve_edges) {
    const auto a = static_cast<std::uint64_t>(std::min(e[0], e[1])),
               b = static_cast<std::uint64_t>(std::max(e[0], e[1]));
    extra.push_back((a << 32) | b);
  }
  std::sort(extra.begin(), extra.end());
  // A sharp coarse edge is a crease only if the reference is sharp there too,
  // right next to the edge: the mean of the reference's unit normals at three
  // points a tenth of the way into each face (a quarter, half and three quarters
  // along the edge) must differ between the two sides by more than the feature
  // angle. A coarse mesh of a smooth, bumpy surface has many sharp dihedral
  // angles (a finger or an ear spanned by a few faces); on the reference those
  // are smooth bends, whose normals so close to the edge differ little, and
  // averaging keeps the reference's own small bumps (a scan's noise) from
  // passing for one. A real crease's normals jump at the edge.
  auto reference_crease = [&](const detail::Edge& e) {
    const Eigen::Vector3d a = V.row(e.v[0]).transpose(), b = V.row(e.v[1]).transpose();
    const Positions& RV = reference->positions();
    Eigen::Vector3d nr[2];
    for (int side = 0; side < 2; ++side) {
      const int f = topo.edge_faces[static_cast<std::size_t>(e.faces_begin + side)];
      int opposite = F(f, 0);
      for (int k = 0; k < 3; ++k)
        if (F(f, k) != e.v[0] && F(f, k) != e.v[1]) opposite = F(f, k);
      const Eigen::Vector3d o = V.row(opposite).transpose();
      nr[side].setZero();
      for (const double t : {0.25, 0.5, 0.75}) {
        const Eigen::Vector3d on_edge = a + t * (b - a);
        const ClosestPoint c = reference->tree().closest(on_edge + 0.1 * (o - on_edge));
        if (!c.found()) return true;
        const auto cv = reference->tree().face_vertices(c.face);
        const Eigen::Vector3d nf =
            (RV.row(cv[1]) - RV.row(cv[0])).cross(RV.row(cv[2]) - RV.row(cv[0])).transpose();
        if (nf.norm() > 0) nr[side] += nf.normalized();
      }
    }
    const double l = nr[0].norm() * nr[1].norm();
    return !(l > 0) || nr[0].dot(nr[1]) < cos_feature * l;
  };
  std::vector<unsigned char> edge_kind;  // per edge: 0 none, 1 boundary/given curve, 2 crease
  edge_kind.reserve(topo.edges.size());
  for (const auto& e : topo.edges) {
    const auto [a, b] = e.v;
    ring[static_cast<std::size_t>(a)].push_back(b);
    ring[static_cast<std::size_t>(b)].push_back(a);
    bool is_curve = false, crease = false;
    if (e.face_count != 2) {  // boundary or non-manifold
      is_curve = true;
      if (e.face_count == 1)
        on_boundary[static_cast<std::size_t>(a)] = on_boundary[static_cast<std::size_t>(b)] = true;
    } else if (options.feature_angle > 0) {
      const Eigen::Vector3d& n0 =
          fn[static_cast<std::size_t>(topo.edge_faces[static_cast<std::size_t>(e.faces_begin)])];
      const Eigen::Vector3d& n1 = fn[static_cast<std::size_t>(
          topo.edge_faces[static_cast<std::size_t>(e.faces_begin + 1)])];
      const double l = n0.norm() * n1.norm();
      if (l > 0 && n0.dot(n1) < cos_feature * l && (!reference || reference_crease(e))) {
        is_curve = crease = true;
        ++report.crease_edges;
      }
    }
    const std::uint64_t key = (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint64_t>(b);
    if (!is_curve && std::binary_search(extra.begin(), extra.end(), key)) is_curve = true;
    edge_kind.push_back(is_curve ? (crease ? 2 : 1) : 0);
  }
  // Crease chains of fewer than min_crease_edges edges are noise (a bumpy
  // surface), not features: drop them. Chains are connected components of the
  // crease edges.
  if (options.min_crease_edges > 1 && report.crease_edges > 0) {
    std::vector<int> parent(static_cast<std::size_t>(n));
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&](int x) {
      while (parent[static_cast<std::size_t>(x)] != x)
        x = parent[static_cast<std::size_t>(x)] =
            parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
      return x;
    };
    for (std::size_t k = 0; k < topo.edges.size(); ++k)
      if (edge_kind[k] == 2)
        parent[static_cast<std::size_t>(find(topo.edges[k].v[0]))] = find(topo.edges[k].v[1]);
    std::vector<int> chain_edges(static_cast<std::size_t>(n), 0);
    for (std::size_t k = 0; k < topo.edges.size(); ++k)
      if (edge_kind[k] == 2) ++chain_edges[static_cast<std::size_t>(find(topo.edges[k].v[0]))];
    for (std::size_t k = 0; k < topo.edges.size(); ++k)
      if (edge_kind[k] == 2 && chain_edges[static_cast<std::size_t>(find(topo.edges[k].v[0]))] <
                                   options.min_crease_edges) {
        edge_kind[k] = 0;
        --report.crease_edges;
      }
  }
  for (std::size_t k = 0; k < topo.edges.size(); ++k)
    if (edge_kind[k] != 0) {
      const auto [a, b] = topo.edges[k].v;
      curve[static_cast<std::size_t>(a)].push_back(b);
      curve[static_cast<std::size_t>(b)].push_back(a);
    }

  // --- vertex classes
  enum class Kind : unsigned char { free, curve, pinned };
  std::vector<Kind> kind(static_cast<std::size_t>(n), Kind::free);
  const double cos_corner = std::cos(options.corner_angle * deg);
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const std::size_t d = curve[u].size();
    Kind k = d == 0 ? Kind::free : (d == 2 ? Kind::curve : Kind::pinned);
    if (k == Kind::curve && !options.slide_curves) k = Kind::pinned;
    if (k == Kind::curve) {
      // a corner of its curve (it turns by more than corner_angle) stays put
      const Eigen::RowVector3d e0 = V.row(i) - V.row(curve[u][0]),
                               e1 = V.row(curve[u][1]) - V.row(i);
      const double l = e0.norm() * e1.norm();
      if (!(l > 0) || e0.dot(e1) < cos_corner * l) k = Kind::pinned;
    }
    if (!has_face[u] || (!constraints.pinned.empty() && constraints.pinned[u]) ||
        (options.lock_border && on_boundary[u]))
      k = Kind::pinned;
    kind[u] = k;
    if (k == Kind::pinned && has_face[u]) ++report.pinned;
    if (k == Kind::curve) ++report.curve_vertices;
  }

  // --- operator: uniform rows for free vertices, curve rows for curve vertices
  progress.report("improve: setup", 0.0);
  Positions delta = Positions::Zero(n, 3);
  // Fairness weights of the free vertices' rows: uniform (density 0), or
  // w_ij = (size_i + size_j)^-density with a smoothed local edge length `size`, so
  // that the equilibrium keeps the input's vertex density (denser where the
  // simplifier kept more vertices, i.e. where the surface bends) while the
  // triangle shapes still regularise.
  std::vector<double> size(static_cast<std::size_t>(n), 0.0);
  if (options.density > 0) {
    std::vector<int> cnt(static_cast<std::size_t>(n), 0);
    for (const auto& e : topo.edges) {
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
        const auto& r = ring[static_cast<std::size_t>(i)];
        if (r.empty()) continue;
        double sum = 0;
        for (int j : r) sum += size[static_cast<std::size_t>(j)];
        next[static_cast<std::size_t>(i)] =
            0.5 * size[static_cast<std::size_t>(i)] + 0.5 * sum / static_cast<double>(r.size());
      }
      size = std::move(next);
    }
  }
  auto ring_weights = [&](int i, std::vector<double>& w) {
    const auto& r = ring[static_cast<std::size_t>(i)];
    w.assign(r.size(), 1.0);
    if (options.density > 0)
      for (std::size_t k = 0; k < r.size(); ++k) {
        const double h = size[static_cast<std::size_t>(i)] + size[static_cast<std::size_t>(r[k])];
        w[k] = h > 0 ? std::pow(h, -options.density) : 1.0;
      }
    double sum = 0;
    for (double x : w) sum += x;
    for (double& x : w) x /= sum;
  };
  Positions shape_delta;  // the chosen free-vertex targets
  if (options.shape == ShapeTargets::cotangent) {
    const SparseMatrix Lc = laplacian(V, F, {.weights = LaplacianWeights::cotangent});
    shape_delta = Lc * V;
  } else if (options.shape == ShapeTargets::uniform_normal) {
    Positions N = Positions::Zero(n, 3);
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int k = 0; k < 3; ++k) N.row(F(f, k)) += fn[static_cast<std::size_t>(f)].transpose();
    shape_delta = Positions::Zero(n, 3);
    std::vector<double> w;
    for (int i = 0; i < n; ++i) {
      const double l = N.row(i).norm();
      const auto& r = ring[static_cast<std::size_t>(i)];
      if (!(l > 0) || r.empty()) continue;
      ring_weights(i, w);
      Eigen::RowVector3d d = V.row(i);
      for (std::size_t k = 0; k < r.size(); ++k) d -= w[k] * V.row(r[k]);
      const Eigen::RowVector3d nn = N.row(i) / l;
      shape_delta.row(i) = d.dot(nn) * nn;
    }
  }
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<std::size_t>(7 * n));
  Eigen::VectorXd row_weight = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (kind[u] == Kind::pinned) {
      trip.emplace_back(i, i, 1.0);  // a row is needed for the structure; its weight is 0
      continue;
    }
    row_weight(i) = 1.0;
    trip.emplace_back(i, i, 1.0);
    if (kind[u] == Kind::free) {
      std::vector<double> w;
      ring_weights(i, w);
      for (std::size_t k = 0; k < ring[u].size(); ++k) trip.emplace_back(i, ring[u][k], -w[k]);
      if (shape_delta.rows()) delta.row(i) = shape_delta.row(i);
    } else {
      const int a = curve[u][0], b = curve[u][1];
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
  Problem problem;
  problem.vertex_count = n;
  problem.laplacian.resize(n, n);
  problem.laplacian.setFromTriplets(trip.begin(), trip.end());
  problem.laplacian_weights = row_weight;
  std::vector<int> constrained;  // vertex of each VertexConstraint
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (kind[u] == Kind::pinned) {
      problem.pinned.push_back(i);
    } else {
      const double mu = kind[u] == Kind::curve ? options.curve_fidelity : options.fidelity;
      problem.vertices.push_back({.vertex = i, .weight = mu});
      constrained.push_back(i);
    }
  }
  if (options.barycenter > 0) add_face_constraints(problem, F, options.barycenter);
  problem.free_components = FreeComponents::anchor;
  if (problem.vertices.empty()) {
    report.warnings.push_back("every vertex is pinned: nothing to improve");
    report.total_seconds = seconds_since(t0);
    return result;
  }

  Optimizer optimizer(problem, options.solver);
  Progress inner = progress;
  report.solver = optimizer.precompute(inner);
  Targets targets{.reference = V};
  targets.laplacian_targets = delta;

  // --- projection surface: the reference, or the input itself
  std::unique_ptr<ReferenceSurface> own_surface;
  const ReferenceSurface* surface = reference;
  if (options.projection != Projection::none && !surface) {
    own_surface = std::make_unique<ReferenceSurface>(V, F);
    surface = own_surface.get();
  }
  std::vector<int> free_ids;
  for (int i = 0; i < n; ++i)
    if (kind[static_cast<std::size_t>(i)] == Kind::free) free_ids.push_back(i);
  // The point nearest to p on the input's curve polylines around curve vertex
  // i (breadth-first over the curve graph, a few segments each way).
  auto onto_curve = [&](int i, const Eigen::Vector3d& p) {
    Eigen::Vector3d best = p;
    double best_d2 = std::numeric_limits<double>::infinity();
    std::vector<int> frontier{i}, seen{i};
    for (int depth = 0; depth < 4 && !frontier.empty(); ++depth) {
      std::vector<int> next;
      for (int a : frontier)
        for (int b : curve[static_cast<std::size_t>(a)]) {
          const Eigen::Vector3d q =
              closest_on_segment(p, V.row(a).transpose(), V.row(b).transpose());
          const double d2 = (q - p).squaredNorm();
          if (d2 < best_d2) {
            best_d2 = d2;
            best = q;
          }
          if (std::find(seen.begin(), seen.end(), b) == seen.end()) {
            seen.push_back(b);
            next.push_back(b);
          }
        }
      frontier = std::move(next);
    }
    return best;
  };
  auto project = [&](Positions& X) {
    const auto tp = Clock::now();
    double worst = 0;
    Positions P(static_cast<Eigen::Index>(free_ids.size()), 3);
    for (std::size_t k = 0; k < free_ids.size(); ++k)
      P.row(static_cast<Eigen::Index>(k)) = X.row(free_ids[k]);
    const auto hits = surface->tree().closest_batch(P, {.threads = options.solver.threads});
    for (std::size_t k = 0; k < free_ids.size(); ++k)
      if (hits[k].found()) {
        X.row(free_ids[k]) = hits[k].point.transpose();
        worst = std::max(worst, hits[k].distance());
      }
    // Curve vertices: onto the input's curve polylines near their input position.
    for (int i = 0; i < n; ++i) {
      const auto u = static_cast<std::size_t>(i);
      if (kind[u] != Kind::curve) continue;
      const Eigen::Vector3d p = X.row(i).transpose();
      const Eigen::Vector3d best = onto_curve(i, p);
      X.row(i) = best.transpose();
      worst = std::max(worst, (best - p).norm());
    }
    report.projection_seconds += seconds_since(tp);
    report.projection_distance_max = worst;
  };
  auto solve = [&]() {
    SolveResult s = optimizer.solve(targets, inner);
    report.residual = s.residual;
    report.solve_seconds += s.solve_seconds + s.rhs_seconds;
    for (auto& w : s.warnings) report.warnings.push_back(std::move(w));
    return std::move(s.positions);
  };
  auto solve_and_project = [&]() {
    Positions X = solve();
    if (options.projection == Projection::none) return X;
    project(X);
    if (options.projection == Projection::project_and_resolve) {
      Positions T(static_cast<Eigen::Index>(constrained.size()), 3);
      for (std::size_t k = 0; k < constrained.size(); ++k)
        T.row(static_cast<Eigen::Index>(k)) = X.row(constrained[k]);
      targets.vertex_targets = T;
      X = solve();
      targets.vertex_targets.resize(0, 3);
      project(X);
    }
    return X;
  };
  // The two-sided sampled distance between (P, F) and the surface
  // (improve_steps::ErrorMeasure: sample grids, refinement, cache).
  std::unique_ptr<improve_steps::ErrorMeasure> error;
  if (surface)
    error = std::make_unique<improve_steps::ErrorMeasure>(*surface, F, n, options.solver.threads);
  auto measure = [&](const Positions& P, double bound, std::vector<bool>* mark,
                     bool all_corners = false, bool exact = false) {
    const auto tp = Clock::now();
    const double worst = error->measure(P, bound, mark, all_corners, exact);
    report.projection_seconds += seconds_since(tp);
    return worst;
  };
  auto raise_weights = [&](const std::vector<bool>& raise) {
    std::size_t count = 0;
    for (auto& c : problem.vertices)
      if (raise[static_cast<std::size_t>(c.vertex)]) {
        c.weight *= options.repair_factor;
        ++count;
      }
    if (count) optimizer.update_weights(problem, inner);
    return count;
  };

  progress.report("improve: solve", 0.0);
  Positions X = solve_and_project();
  progress.check();

  // --- flips and degenerate faces
  const double cos_flip = std::cos(options.max_normal_change * deg);
  const double min_angle_rad = options.min_angle * deg;
  std::vector<double> input_min_angle(static_cast<std::size_t>(F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    input_min_angle[static_cast<std::size_t>(f)] =
        min_angle(V.row(F(f, 0)), V.row(F(f, 1)), V.row(F(f, 2)));
  auto bad_faces = [&](const Positions& P) {
    std::vector<int> bad;
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      const auto u = static_cast<std::size_t>(f);
      const Eigen::Vector3d& n0 = fn[u];
      if (!(n0.norm() > 0)) continue;  // the input face has no orientation
      const Eigen::Vector3d n1 = face_normal(P, F, f);
      const double l = n0.norm() * n1.norm();
      const double a = min_angle(P.row(F(f, 0)), P.row(F(f, 1)), P.row(F(f, 2)));
      const bool flipped = !(l > 0) || n0.dot(n1) <= cos_flip * l;
      const bool degenerate = a < min_angle_rad && a < input_min_angle[u];
      if (flipped || degenerate) bad.push_back(static_cast<int>(f));
    }
    return bad;
  };

  // --- repair rounds: raise the positional weights next to flipped or
  // degenerate faces and next to samples beyond the error bound, re-solve
  const bool control = surface && options.projection != Projection::none &&
                       (reference ? options.max_error_growth > 0 : options.max_deviation > 0);
  if (control) {
    if (reference) {
      report.input_error = measure(V, 0, nullptr);
      // a floor for inputs that lie exactly on the reference
      report.error_bound =
          std::max(options.max_error_growth * report.input_error, 1e-6 * surface->diagonal());
    } else {
      report.error_bound = options.max_deviation * surface->diagonal();
    }
  }
  std::vector<int> bad = bad_faces(X);
  report.bad_faces_initial = bad.size();
  std::vector<bool> stiff(static_cast<std::size_t>(n), false);
  for (int round = 0;; ++round) {
    std::vector<bool> mark(static_cast<std::size_t>(n), false);
    bool error_ok = true;
    if (control) {
      report.output_error = measure(X, report.error_bound, &mark);
      error_ok = !(report.output_error > report.error_bound);
      if (!error_ok) report.error_rounds = round + 1;
    }
    if ((bad.empty() && error_ok) || round == options.repair_rounds) break;
    for (int f : bad)
      for (int k = 0; k < 3; ++k) mark[static_cast<std::size_t>(F(f, k))] = true;
    if (!bad.empty()) report.repair_rounds = round + 1;
    if (raise_weights(mark) == 0) break;  // only pinned vertices involved
    for (int i = 0; i < n; ++i)
      stiff[static_cast<std::size_t>(i)] =
          stiff[static_cast<std::size_t>(i)] || mark[static_cast<std::size_t>(i)];
    progress.report("improve: repair",
                    static_cast<double>(round + 1) / (options.repair_rounds + 1));
    X = solve_and_project();
    bad = bad_faces(X);
    progress.check();
  }
  for (int i = 0; i < n; ++i)
    if (stiff[static_cast<std::size_t>(i)] && kind[static_cast<std::size_t>(i)] != Kind::pinned)
      ++report.stiffened_vertices;
  // Last resort: restore the vertices still next to an error violation or a
  // bad face to their input positions (each pass restores at least one more
  // vertex, and a face whose corners are all restored is the input face).
  // A violation blamed on vertices that are restored already (a reference
  // sample whose nearest face is now a restored one while the face that covered
  // it in the input moved away) grows the restored region by one ring around
  // it per pass: with every vertex restored the mesh is the input, which is
  // within the bound, so the loop ends within the bound.
  std::vector<bool> restored(static_cast<std::size_t>(n), false);
  std::vector<bool> region(static_cast<std::size_t>(n), false);  // grows around violations
  for (;;) {
    std::vector<bool> mark(static_cast<std::size_t>(n), false);
    if (control) report.output_error = measure(X, report.error_bound, &mark, true);
    for (int f : bad)
      for (int k = 0; k < 3; ++k) mark[static_cast<std::size_t>(F(f, k))] = true;
    auto restore_marked = [&] {
      bool changed = false;
      for (int v = 0; v < n; ++v)
        if (mark[static_cast<std::size_t>(v)] && !restored[static_cast<std::size_t>(v)] &&
            (X.row(v) - V.row(v)).squaredNorm() > 0) {
          X.row(v) = V.row(v);
          restored[static_cast<std::size_t>(v)] = true;
          ++report.restored_vertices;
          changed = true;
        }
      return changed;
    };
    bool changed = restore_marked();
    const bool violated = control && report.output_error > report.error_bound;
    if (!changed && violated) {
      for (int v = 0; v < n; ++v)
        region[static_cast<std::size_t>(v)] =
            region[static_cast<std::size_t>(v)] || mark[static_cast<std::size_t>(v)];
      // one ring around the region until something is left to restore
      while (!changed) {
        std::vector<bool> grown = region;
        for (Eigen::Index f = 0; f < F.rows(); ++f) {
          const bool touches = region[static_cast<std::size_t>(F(f, 0))] ||
                               region[static_cast<std::size_t>(F(f, 1))] ||
                               region[static_cast<std::size_t>(F(f, 2))];
          if (touches)
            for (int k = 0; k < 3; ++k) grown[static_cast<std::size_t>(F(f, k))] = true;
        }
        if (grown == region) break;  // the whole component is restored
        region = std::move(grown);
        mark = region;
        changed = restore_marked();
      }
    }
    if (!changed) break;  // nothing left to restore (the input itself is like that)
    bad = bad_faces(X);
  }
  // --- polish: the global solve evens the triangles in the mean, but a
  // stretched regular grid is its own uniform Laplacian's equilibrium and the
  // least-squares compromise leaves single bad triangles. Every vertex of a
  // triangle under polish_angle or polish_ratio then moves on its own: free
  // vertices on the surface, curve vertices along their curve, each to raise
  // its ring's quality (per triangle its radius ratio, a barrier against
  // slivers, minus polish_weight times the radians by which its smallest
  // angle falls short of polish_angle), by a pattern search whose candidates
  // are projected; no ring face may flip or
  // degenerate, and no sample of a ring face may leave the error bound. A
  // few sweeps, then the two-sided error is measured as above and moves next
  // to a violation are undone until it holds.
  if (options.polish && surface && options.projection != Projection::none &&
      options.polish_sweeps > 0) {
    const auto tp = Clock::now();
    const double polish_rad = options.polish_angle * deg;
    std::vector<std::vector<int>> vertex_faces(static_cast<std::size_t>(n));
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int k = 0; k < 3; ++k)
        vertex_faces[static_cast<std::size_t>(F(f, k))].push_back(static_cast<int>(f));
    auto corners = [&](const Positions& P, int f, int v, const Eigen::Vector3d& p) {
      std::array<Eigen::Vector3d, 3> c;
      for (int k = 0; k < 3; ++k) c[k] = F(f, k) == v ? p : Eigen::Vector3d(P.row(F(f, k)));
      return c;
    };
    // quality of v's ring with v at p; -infinity when a ring face would flip
    // or degenerate (as bad_faces() judges)
    constexpr double none = -std::numeric_limits<double>::infinity();
    // the barrier: a sliver costs more than any gain of its neighbours (without
    // it the sum trades one triangle down to RR 0 on noisy scans)
    constexpr double barrier = 0.1;
    auto ring_quality = [&](const Positions& P, int v, const Eigen::Vector3d& p) {
      double q = 0;
      for (int f : vertex_faces[static_cast<std::size_t>(v)]) {
        const auto c = corners(P, f, v, p);
        const Eigen::Vector3d n1 = (c[1] - c[0]).cross(c[2] - c[0]);
        const Eigen::Vector3d& n0 = fn[static_cast<std::size_t>(f)];
        const double l = n0.norm() * n1.norm();
        if (!(l > 0) || n0.dot(n1) <= cos_flip * l) return none;
        const double a = min_angle(c[0], c[1], c[2]);
        if (a < min_angle_rad && a < input_min_angle[static_cast<std::size_t>(f)]) return none;
        const double rr = std::max(radius_ratio(c[0], c[1], c[2]), 1e-12);
        q += rr - barrier / rr + options.polish_weight * std::min(0.0, a - polish_rad);
      }
      return q;
    };
    auto needs_polish = [&](const Positions& P, int v) {
      for (int f : vertex_faces[static_cast<std::size_t>(v)]) {
        const auto c = corners(P, f, -1, {});
        if (min_angle(c[0], c[1], c[2]) < polish_rad ||
            radius_ratio(c[0], c[1], c[2]) < options.polish_ratio)
          return true;
      }
      return false;
    };
    const Positions before = X;
    // The ring's faces with v at p stay within the bound of the surface (mesh
    // to surface, sampled as measure() samples: a face whose previous largest
    // distance plus its corners' displacement stays below the bound is within
    // it; else its grid, 4x finer where it comes within half the bound). The
    // other direction is left to the measurement after the sweeps.
    const double allowed = control ? std::max(report.error_bound, report.output_error) : 0.0;
    const bool cached = control && error->cache().valid &&
                        error->cache().face_max.size() == static_cast<std::size_t>(F.rows());
    auto ring_within = [&](const Positions& P, int v, const Eigen::Vector3d& p) {
      if (!control) return true;
      for (int f : vertex_faces[static_cast<std::size_t>(v)]) {
        const auto c = corners(P, f, v, p);
        if (cached) {
          double shift = 0;
          for (int k = 0; k < 3; ++k)
            shift = std::max(shift, (c[k] - before.row(F(f, k)).transpose()).norm());
          if (error->cache().face_max[static_cast<std::size_t>(f)] + shift < allowed) continue;
        }
        double longest = 0;
        for (int k = 0; k < 3; ++k) longest = std::max(longest, (c[k] - c[(k + 1) % 3]).norm());
        int g = improve_steps::grid_for(longest, error->sample_spacing());
        for (int pass = 0; pass < 2;
             ++pass, g = std::min(improve_steps::max_grid, improve_steps::refine_factor * g)) {
          double worst = 0;
          for (int i = 0; i <= g; ++i)
            for (int j = 0; i + j <= g; ++j) {
              const ClosestPoint h =
                  surface->tree().closest((i * c[0] + j * c[1] + (g - i - j) * c[2]) / g, allowed);
              if (!h.found()) return false;
              worst = std::max(worst, h.distance());
            }
          if (worst < 0.5 * allowed) break;
        }
      }
      return true;
    };
    std::vector<int> polished;
    std::vector<bool> is_polished(static_cast<std::size_t>(n), false);
    for (int sweep = 0; sweep < options.polish_sweeps; ++sweep) {
      progress.report("improve: polish", static_cast<double>(sweep) / options.polish_sweeps);
      progress.check();
      std::size_t moves = 0;
      for (int v = 0; v < n; ++v) {
        const auto u = static_cast<std::size_t>(v);
        const bool on_curve = kind[u] == Kind::curve;
        if ((kind[u] != Kind::free && !on_curve) || restored[u] || vertex_faces[u].empty() ||
            !needs_polish(X, v))
          continue;
        Eigen::Vector3d p = X.row(v).transpose();
        double q = ring_quality(X, v, p);
        if (q == none) continue;
        // search directions: the tangent plane, or along the curve (the chord
        // of its two curve neighbours); steps from a quarter of the ring's
        // mean edge length
        Eigen::Vector3d normal = Eigen::Vector3d::Zero();
        double length = 0;
        for (int f : vertex_faces[u]) {
          normal += face_normal(X, F, f);
          for (int k = 0; k < 3; ++k)
            if (F(f, k) != v) length += 0.5 * (X.row(F(f, k)) - X.row(v)).norm();
        }
        length /= static_cast<double>(vertex_faces[u].size());
        if (!(normal.norm() > 0) || !(length > 0)) continue;
        normal.normalize();
        Eigen::Vector3d t1 = normal.unitOrthogonal(), t2 = normal.cross(t1);
        if (on_curve) {
          t1 = X.row(curve[u][1]) - X.row(curve[u][0]);
          if (!(t1.norm() > 0)) continue;
          t1.normalize();
        }
        // candidates onto the surface (at most max_distance away) or the curve
        auto place = [&](const Eigen::Vector3d& at, double max_distance, Eigen::Vector3d& out) {
          if (on_curve) {
            out = onto_curve(v, at);
            return true;
          }
          const ClosestPoint c = surface->tree().closest(at, max_distance);
          if (c.found()) out = c.point;
          return c.found();
        };
        const Eigen::Vector3d start = p;
        const double q_start = q;
        bool moved = false;
        double step = 0.25 * length;
        for (int it = 0; it < 40 && step > 0.01 * length; ++it) {
          std::array<std::pair<double, Eigen::Vector3d>, 8> cand;
          std::size_t nc = 0;
          // candidates ranked in the tangent plane (or along the chord), then
          // projected best first: the projection moves them by O(step^2)
          for (int d = 0; d < 8; d += on_curve ? 4 : 1) {
            const double a = d * M_PI / 4;
            const Eigen::Vector3d target = p + step * (std::cos(a) * t1 + std::sin(a) * t2);
            const double cq = ring_quality(X, v, target);
            if (cq > q + 1e-9) cand[nc++] = {cq, target};
          }
          for (std::size_t k = 1; k < nc; ++k)  // best first (insertion sort, at most 8)
            for (std::size_t j = k; j > 0 && cand[j].first > cand[j - 1].first; --j)
              std::swap(cand[j], cand[j - 1]);
          bool took = false;
          for (std::size_t k = 0; k < nc && !took; ++k) {
            // p is on the surface, so its closest point is at most `step` away
            Eigen::Vector3d at;
            if (!place(cand[k].second, 1.01 * step, at)) continue;
            const double cq = ring_quality(X, v, at);
            if (cq > q + 1e-9) {
              q = cq;
              p = at;
              took = moved = true;
            }
          }
          if (!took) step *= 0.5;
        }
        if (!moved) continue;
        // the error bound for the end point, else part of the way there (the
        // start is within it); one check per vertex and try, not per step
        bool ok = ring_within(X, v, p);
        for (double t : {0.5, 0.25}) {
          if (ok) break;
          Eigen::Vector3d at;
          if (!place(start + t * (p - start), std::numeric_limits<double>::infinity(), at))
            continue;
          if (ring_quality(X, v, at) > q_start + 1e-9 && ring_within(X, v, at)) {
            p = at;
            ok = true;
          }
        }
        if (!ok) continue;
        X.row(v) = p.transpose();
        ++moves;
        if (!is_polished[u]) {
          is_polished[u] = true;
          polished.push_back(v);
        }
      }
      if (moves == 0) break;
    }
    report.polished_vertices = polished.size();
    // undo moves next to error violations and flipped or degenerate faces: the
    // blamed vertices, else their rings, else all (the state before is valid)
    std::vector<bool> undone(static_cast<std::size_t>(n), false);
    auto undo = [&](int v) {
      const auto u = static_cast<std::size_t>(v);
      if (!is_polished[u] || undone[u]) return false;
      X.row(v) = before.row(v);
      undone[u] = true;
      ++report.polish_undone;
      return true;
    };
    while (!polished.empty()) {
      ++report.polish_rounds;
      std::vector<bool> mark(static_cast<std::size_t>(n), false);
      const double e = control ? measure(X, allowed, &mark, true) : 0.0;
      const std::vector<int> now_bad = bad_faces(X);
      for (int f : now_bad)
        for (int k = 0; k < 3; ++k) mark[static_cast<std::size_t>(F(f, k))] = true;
      if (!(e > allowed) && now_bad.size() <= bad.size()) {
        if (control) report.output_error = e;
        break;
      }
      bool changed = false;
      for (int v = 0; v < n; ++v)
        if (mark[static_cast<std::size_t>(v)]) changed = undo(v) || changed;
      for (Eigen::Index f = 0; f < F.rows() && !changed; ++f)
        if (mark[static_cast<std::size_t>(F(f, 0))] || mark[static_cast<std::size_t>(F(f, 1))] ||
            mark[static_cast<std::size_t>(F(f, 2))])
          for (int k = 0; k < 3; ++k) changed = undo(F(f, k)) || changed;
      if (!changed) {
        for (int v : polished) undo(v);
        if (control) report.output_error = measure(X, allowed, nullptr, true);
        break;
      }
    }
    bad = bad_faces(X);
    report.polish_seconds = seconds_since(tp);
  }
  // below half the bound the cached measurement may report an upper bound
  if (control && report.output_error < 0.5 * report.error_bound)
    report.output_error = measure(X, report.error_bound, nullptr, false, true);
  report.bad_faces_final = bad.size();
  if (report.restored_vertices)
    report.warnings.push_back(
        std::to_string(report.restored_vertices) +
        " vertices kept at their input position (flipped or degenerate faces, error bound)");

  double sum = 0;
  for (int i = 0; i < n; ++i) {
    const double d = (X.row(i) - V.row(i)).norm();
    sum += d;
    report.displacement_max = std::max(report.displacement_max, d);
  }
  report.displacement_mean = sum / n;
  result.V = std::move(X);
  report.total_seconds = seconds_since(t0);
  progress.report("improve", 1.0);
  return result;
}

}  // namespace fairmesh
