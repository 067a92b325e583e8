#include "fairmesh/algorithms/improve.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/solve/laplacian.hpp"
#include "algorithms/improve/improve_internal.hpp"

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
  // Two-sided sampled distance between (P, F) and the surface; marks the
  // vertices next to samples farther than `bound`.
  // Reference samples: its used vertices, edge midpoints and face centroids.
  // Spacing of the samples on both sides: the reference's mean edge length.
  // Faces are sampled on even barycentric grids (edge midpoints included) plus
  // their centroids: a coarse triangle's largest distance can sit anywhere in
  // it, and so can the reference's (large flat CAD triangles).
  constexpr int max_grid = 64;  // even
  constexpr std::size_t max_mesh_samples = 4000000;
  const double sample_spacing = [&] {
    if (!surface) return 0.0;
    const auto redges = unique_edges(surface->triangles());
    double sum = 0;
    for (const auto& [a, b] : redges)
      sum += (surface->positions().row(a) - surface->positions().row(b)).norm();
    return redges.empty() ? 0.0 : sum / static_cast<double>(redges.size());
  }();
  // the even grid of a face whose longest edge is `longest`
  auto grid_for = [&](double longest, double spacing) {
    int g = spacing > 0 ? static_cast<int>(std::clamp(std::ceil(longest / spacing), 2.0,
                                                      static_cast<double>(max_grid)))
                        : 2;
    return g + g % 2;
  };
  auto grid_size = [&](const Positions& P, const Triangles& T, Eigen::Index f, double spacing) {
    double longest = 0;
    for (int k = 0; k < 3; ++k)
      longest = std::max(longest, (P.row(T(f, k)) - P.row(T(f, (k + 1) % 3))).norm());
    return grid_for(longest, spacing);
  };
  // Samples of face f on its grid g (corners excluded), with the corners each
  // depends on.
  auto face_samples = [](const Positions& P, const Triangles& T, Eigen::Index f, int g,
                         auto&& add) {
    const Eigen::RowVector3d p0 = P.row(T(f, 0)), p1 = P.row(T(f, 1)), p2 = P.row(T(f, 2));
    for (int i = 0; i <= g; ++i)
      for (int j = 0; i + j <= g; ++j) {
        const int k = g - i - j;
        if (i == g || j == g || k == g) continue;
        add((i * p0 + j * p1 + k * p2) / g,
            std::array<int, 3>{i > 0 ? T(f, 0) : -1, j > 0 ? T(f, 1) : -1, k > 0 ? T(f, 2) : -1});
      }
    if (g % 3) add((p0 + p1 + p2) / 3.0, std::array<int, 3>{T(f, 0), T(f, 1), T(f, 2)});
  };
  auto samples_per_face = [](int g) {
    return static_cast<std::size_t>((g + 1) * (g + 2) / 2 - 3 + (g % 3 ? 1 : 0));
  };
  // Reference samples: its used vertices and its faces' grids, with the
  // reference face of each (-1 for vertices) and each face's grid.
  std::vector<int> reference_grid, reference_sample_face;
  const Positions reference_samples = [&] {
    if (!surface) return Positions();
    const Positions& RV = surface->positions();
    const Triangles& RF = surface->triangles();
    std::vector<bool> used(static_cast<std::size_t>(RV.rows()), false);
    for (Eigen::Index f = 0; f < RF.rows(); ++f)
      for (int k = 0; k < 3; ++k) used[static_cast<std::size_t>(RF(f, k))] = true;
    reference_grid.assign(static_cast<std::size_t>(RF.rows()), 2);
    double spacing = sample_spacing;
    std::size_t count = 0;
    for (int attempt = 0; attempt < 8; ++attempt, spacing *= 2) {
      count = static_cast<std::size_t>(std::count(used.begin(), used.end(), true));
      for (Eigen::Index f = 0; f < RF.rows(); ++f) {
        reference_grid[static_cast<std::size_t>(f)] = grid_size(RV, RF, f, spacing);
        count += samples_per_face(reference_grid[static_cast<std::size_t>(f)]);
      }
      if (count <= max_mesh_samples) break;
    }
    Positions R(static_cast<Eigen::Index>(count), 3);
    reference_sample_face.reserve(count);
    Eigen::Index row = 0;
    for (Eigen::Index i = 0; i < RV.rows(); ++i)
      if (used[static_cast<std::size_t>(i)]) {
        R.row(row++) = RV.row(i);
        reference_sample_face.push_back(-1);
      }
    for (Eigen::Index f = 0; f < RF.rows(); ++f)
      face_samples(RV, RF, f, reference_grid[static_cast<std::size_t>(f)],
                   [&](const Eigen::RowVector3d& p, const std::array<int, 3>&) {
                     R.row(row++) = p;
                     reference_sample_face.push_back(static_cast<int>(f));
                   });
    return R;
  }();
  // all_corners: blame every corner of the face nearest to a reference sample
  // (else only the nearest corner).
  // The faces (of either side) whose samples come within half of the bound
  // (or of the worst distance found) are sampled again on a grid 4x finer:
  // distances this small vary within a face by more than the sample spacing
  // allows to ignore, so the peaks are searched where they can matter.
  constexpr int refine_factor = 4;
  // Between the rounds of the error control most of the mesh moves little, so
  // a sample whose distance is provably below half the bound is not queried
  // again: for a reference sample, the point with the same barycentrics on its
  // previous nearest face (moved) bounds its new distance from above; for a mesh
  // face on the same grid, its previous largest sampled distance plus the
  // largest displacement of its corners bounds its samples' (and likewise for a
  // vertex). Blame and refinement only look at distances from half the bound
  // up, so they are the exact measurement's; a worst distance below half the
  // bound may come out as an upper bound (`exact` measures everything).
  struct MeasureCache {
    bool valid = false;
    Positions P;                      // the positions measured last
    std::vector<int> reference_face;  // per reference sample: its nearest mesh face
    std::vector<std::array<float, 2>> reference_bary;  // and its first two barycentrics
    std::vector<double> vertex_distance;  // per vertex: distance to the reference (or a bound)
    std::vector<int> face_grid;           // per mesh face: its sampling grid at P
    std::vector<double> face_max;         // its largest sampled distance (or a bound)
  } cache;
  auto measure = [&](const Positions& P, double bound, std::vector<bool>* mark,
                     bool all_corners = false, bool exact = false) {
    const auto tp = Clock::now();
    double worst = 0;
    const double skip_below = exact ? 0.0 : 0.5 * bound;
    const bool use_cache = cache.valid && skip_below > 0;
    std::vector<double> moved;  // per vertex: displacement since the cached positions
    if (use_cache) {
      moved.resize(static_cast<std::size_t>(n));
      for (int i = 0; i < n; ++i)
        moved[static_cast<std::size_t>(i)] = (P.row(i) - cache.P.row(i)).norm();
    }
    auto hit = [&](double d, std::initializer_list<int> vs) {
      worst = std::max(worst, d);
      if (mark && d > bound)
        for (int v : vs) (*mark)[static_cast<std::size_t>(v)] = true;
    };
    const ClosestPointQueryOptions qo{.threads = options.solver.threads};
    const ClosestPointTree mesh_tree{P, F};
    const Positions& RV = surface->positions();
    const Triangles& RF = surface->triangles();
    // reference -> mesh: the corner nearest to the sample carries the blame
    auto reference_hit = [&](const ClosestPoint& c) {
      if (!c.found()) return;
      int k = 0;
      c.barycentric.maxCoeff(&k);
      if (all_corners)
        hit(c.distance(), {F(c.face, 0), F(c.face, 1), F(c.face, 2)});
      else
        hit(c.distance(), {F(c.face, k)});
    };
    std::vector<double> reference_face_max(static_cast<std::size_t>(RF.rows()), 0.0);
    {
      const auto nr = static_cast<std::size_t>(reference_samples.rows());
      if (cache.reference_face.size() != nr) {
        cache.reference_face.assign(nr, -1);
        cache.reference_bary.assign(nr, {0.0f, 0.0f});
      }
      std::vector<double> distance(nr, -1.0);  // -1: nothing found
      std::vector<Eigen::Index> query;
      query.reserve(use_cache ? nr / 8 : nr);
      for (std::size_t k = 0; k < nr; ++k) {
        const int f = cache.reference_face[k];
        if (use_cache && f >= 0) {
          const double b0 = std::max(0.0f, cache.reference_bary[k][0]);
          const double b1 = std::max(0.0f, cache.reference_bary[k][1]);
          const double b2 = std::max(0.0, 1.0 - b0 - b1), sum = b0 + b1 + b2;
          const Eigen::RowVector3d on_face =
              (b0 * P.row(F(f, 0)) + b1 * P.row(F(f, 1)) + b2 * P.row(F(f, 2))) / sum;
          const double bound_k =
              (reference_samples.row(static_cast<Eigen::Index>(k)) - on_face).norm();
          if (bound_k < skip_below) {
            distance[k] = bound_k;
            worst = std::max(worst, bound_k);
            continue;
          }
        }
        query.push_back(static_cast<Eigen::Index>(k));
      }
      Positions Q(static_cast<Eigen::Index>(query.size()), 3);
      for (std::size_t i = 0; i < query.size(); ++i)
        Q.row(static_cast<Eigen::Index>(i)) = reference_samples.row(query[i]);
      const auto to_mesh = mesh_tree.closest_batch(Q, qo);
      for (std::size_t i = 0; i < to_mesh.size(); ++i) {
        const auto k = static_cast<std::size_t>(query[i]);
        const ClosestPoint& c = to_mesh[i];
        reference_hit(c);
        if (!c.found()) continue;
        distance[k] = c.distance();
        cache.reference_face[k] = c.face;
        cache.reference_bary[k] = {static_cast<float>(c.barycentric[0]),
                                   static_cast<float>(c.barycentric[1])};
      }
      for (std::size_t k = 0; k < nr; ++k) {
        const int f = reference_sample_face[k];
        if (f >= 0 && distance[k] >= 0)
          reference_face_max[static_cast<std::size_t>(f)] =
              std::max(reference_face_max[static_cast<std::size_t>(f)], distance[k]);
      }
    }
    // mesh -> reference: the vertices and every face's grid; a grid sample
    // blames the corners it depends on
    std::vector<int> grid(static_cast<std::size_t>(F.rows()), 2);
    std::size_t count = static_cast<std::size_t>(n);
    double spacing = sample_spacing;
    for (int attempt = 0; attempt < 8; ++attempt, spacing *= 2) {
      count = static_cast<std::size_t>(n);
      for (Eigen::Index f = 0; f < F.rows(); ++f) {
        grid[static_cast<std::size_t>(f)] = grid_size(P, F, f, spacing);
        count += samples_per_face(grid[static_cast<std::size_t>(f)]);
      }
      if (count <= max_mesh_samples) break;
    }
    std::vector<double> mesh_face_max(static_cast<std::size_t>(F.rows()), 0.0);
    std::vector<double> vertex_distance(static_cast<std::size_t>(n), 0.0);
    auto mesh_to_reference = [&](const std::vector<Eigen::Index>& faces, const std::vector<int>& g,
                                 const std::vector<int>& vertices) {
      std::size_t total = vertices.size();
      for (std::size_t i = 0; i < faces.size(); ++i) total += samples_per_face(g[i]);
      Positions S(static_cast<Eigen::Index>(total), 3);
      std::vector<std::array<int, 3>> blame;  // per sample: corners (-1 = none)
      std::vector<Eigen::Index> owner;        // per sample: mesh face (-1 = a vertex)
      blame.reserve(total);
      owner.reserve(total);
      Eigen::Index row = 0;
      for (int i : vertices) {
        S.row(row++) = P.row(i);
        blame.push_back({has_face[static_cast<std::size_t>(i)] ? i : -1, -1, -1});
        owner.push_back(-1);
      }
      for (std::size_t i = 0; i < faces.size(); ++i)
        face_samples(P, F, faces[i], g[i],
                     [&](const Eigen::RowVector3d& p, const std::array<int, 3>& corners) {
                       S.row(row++) = p;
                       blame.push_back(corners);
                       owner.push_back(faces[i]);
                     });
      const auto to_ref = surface->tree().closest_batch(S, qo);
      for (std::size_t k = 0; k < to_ref.size(); ++k) {
        const auto& c = to_ref[k];
        if (!c.found() || (owner[k] < 0 && blame[k][0] < 0)) continue;
        const double d = c.distance();
        worst = std::max(worst, d);
        if (owner[k] >= 0)
          mesh_face_max[static_cast<std::size_t>(owner[k])] =
              std::max(mesh_face_max[static_cast<std::size_t>(owner[k])], d);
        else
          vertex_distance[static_cast<std::size_t>(blame[k][0])] = d;
        if (mark && d > bound)
          for (int v : blame[k])
            if (v >= 0) (*mark)[static_cast<std::size_t>(v)] = true;
      }
    };
    {
      std::vector<Eigen::Index> faces;
      std::vector<int> g, vertices;
      faces.reserve(static_cast<std::size_t>(F.rows()));
      for (Eigen::Index f = 0; f < F.rows(); ++f) {
        const auto u = static_cast<std::size_t>(f);
        if (use_cache && cache.face_grid[u] == grid[u]) {
          const double shift = std::max({moved[static_cast<std::size_t>(F(f, 0))],
                                         moved[static_cast<std::size_t>(F(f, 1))],
                                         moved[static_cast<std::size_t>(F(f, 2))]});
          if (cache.face_max[u] + shift < skip_below) {
            mesh_face_max[u] = cache.face_max[u] + shift;
            worst = std::max(worst, mesh_face_max[u]);
            continue;
          }
        }
        faces.push_back(f);
        g.push_back(grid[u]);
      }
      for (int i = 0; i < n; ++i) {
        const auto u = static_cast<std::size_t>(i);
        if (!has_face[u]) continue;
        if (use_cache && cache.vertex_distance[u] + moved[u] < skip_below) {
          vertex_distance[u] = cache.vertex_distance[u] + moved[u];
          worst = std::max(worst, vertex_distance[u]);
          continue;
        }
        vertices.push_back(i);
      }
      mesh_to_reference(faces, g, vertices);
    }
    // refinement where the coarse samples come close to the bound
    const double threshold = 0.5 * std::max(bound, worst);
    if (threshold > 0) {
      std::vector<Eigen::Index> faces;
      std::vector<int> g;
      for (Eigen::Index f = 0; f < F.rows(); ++f)
        if (mesh_face_max[static_cast<std::size_t>(f)] >= threshold) {
          faces.push_back(f);
          g.push_back(std::min(max_grid, refine_factor * grid[static_cast<std::size_t>(f)]));
        }
      mesh_to_reference(faces, g, {});
      std::vector<ClosestPoint> hits;
      Positions R(0, 3);
      std::vector<Eigen::RowVector3d> pts;
      for (Eigen::Index f = 0; f < RF.rows(); ++f)
        if (reference_face_max[static_cast<std::size_t>(f)] >= threshold)
          face_samples(
              RV, RF, f,
              std::min(max_grid, refine_factor * reference_grid[static_cast<std::size_t>(f)]),
              [&](const Eigen::RowVector3d& p, const std::array<int, 3>&) { pts.push_back(p); });
      R.resize(static_cast<Eigen::Index>(pts.size()), 3);
      for (std::size_t k = 0; k < pts.size(); ++k) R.row(static_cast<Eigen::Index>(k)) = pts[k];
      for (const auto& c : mesh_tree.closest_batch(R, qo)) reference_hit(c);
    }
    cache.P = P;
    cache.face_grid = std::move(grid);
    cache.face_max = std::move(mesh_face_max);
    cache.vertex_distance = std::move(vertex_distance);
    cache.valid = true;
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
    const bool cached =
        control && cache.valid && cache.face_max.size() == static_cast<std::size_t>(F.rows());
    auto ring_within = [&](const Positions& P, int v, const Eigen::Vector3d& p) {
      if (!control) return true;
      for (int f : vertex_faces[static_cast<std::size_t>(v)]) {
        const auto c = corners(P, f, v, p);
        if (cached) {
          double shift = 0;
          for (int k = 0; k < 3; ++k)
            shift = std::max(shift, (c[k] - before.row(F(f, k)).transpose()).norm());
          if (cache.face_max[static_cast<std::size_t>(f)] + shift < allowed) continue;
        }
        double longest = 0;
        for (int k = 0; k < 3; ++k) longest = std::max(longest, (c[k] - c[(k + 1) % 3]).norm());
        int g = grid_for(longest, sample_spacing);
        for (int pass = 0; pass < 2; ++pass, g = std::min(max_grid, refine_factor * g)) {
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
