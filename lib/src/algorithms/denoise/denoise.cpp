#include "fairmesh/algorithms/denoise.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numeric>
#include <optional>
#include <string>
#include <unordered_map>

#include "fairmesh/core/error.hpp"
#include "fairmesh/scene/weld.hpp"
#include "geometry/features_internal.hpp"
#include "geometry/mesh_topology.hpp"
#include "core/parallel.hpp"

namespace fairmesh {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

void validate(const Positions& V, const Triangles& F, const DenoiseOptions& o) {
  if (V.rows() == 0 || F.rows() == 0)
    throw InvalidArgument("denoise: empty mesh (" + std::to_string(V.rows()) + " vertices, " +
                          std::to_string(F.rows()) + " triangles)");
  auto finite_positive = [](double x) { return std::isfinite(x) && x > 0.0; };
  auto finite_nonneg = [](double x) { return std::isfinite(x) && x >= 0.0; };
  if (!(o.strength >= 0.0 && o.strength <= 1.0))
    throw InvalidArgument("denoise: strength must be in [0, 1]");
  if (o.lambda && !finite_positive(*o.lambda))
    throw InvalidArgument("denoise: lambda must be positive");
  if (o.mu && !finite_nonneg(*o.mu)) throw InvalidArgument("denoise: mu must be >= 0");
  if (!finite_nonneg(o.crease_edge_weight))
    throw InvalidArgument("denoise: crease_edge_weight must be >= 0");
  if (!finite_nonneg(o.boundary_weight))
    throw InvalidArgument("denoise: boundary_weight must be >= 0");
  if (o.normal_guided_iterations < 0)
    throw InvalidArgument("denoise: normal_guided_iterations must be >= 0");
  if (!finite_positive(o.normal_guided_lambda))
    throw InvalidArgument("denoise: normal_guided_lambda must be positive");
  if (!V.allFinite()) throw InvalidArgument("denoise: positions contain NaN or Inf");
  const auto n = V.rows();
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (F(f, k) < 0 || F(f, k) >= n)
        throw InvalidArgument("denoise: face " + std::to_string(f) + " references vertex " +
                              std::to_string(F(f, k)) + " (mesh has " + std::to_string(n) +
                              " vertices)");
}

double signed_volume(const Positions& V, const Triangles& F) {
  // Relative to the centroid: less cancellation for meshes far from the origin.
  const Eigen::RowVector3d c =
      V.rows() ? Eigen::RowVector3d(V.colwise().mean()) : Eigen::RowVector3d::Zero();
  double v = 0.0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    v += (V.row(F(f, 0)) - c).dot((V.row(F(f, 1)) - c).cross(V.row(F(f, 2)) - c));
  return v / 6.0;
}

/// Offsets the movable vertices of a closed mesh along their area-weighted
/// normals by one common distance t so that the enclosed volume equals
/// `target` (Newton steps on V(t) ~ V + A t, at most 6). Returns t.
double restore_volume(Positions& X, const Triangles& F, const std::vector<char>& movable,
                      double target) {
  double total = 0.0;
  for (int step = 0; step < 6; ++step) {
    Positions N = Positions::Zero(X.rows(), 3);
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      const Eigen::RowVector3d n =
          (X.row(F(f, 1)) - X.row(F(f, 0))).cross(X.row(F(f, 2)) - X.row(F(f, 0)));
      for (int k = 0; k < 3; ++k) N.row(F(f, k)) += n;
    }
    // dV/dt of moving vertex i by t * n_i (n_i unit) is sum over its faces of
    // area/3 * (n_i . n_f): use |N_i| / 6 (N_i = sum of doubled-area normals).
    double rate = 0.0;
    for (Eigen::Index i = 0; i < X.rows(); ++i)
      if (movable[static_cast<std::size_t>(i)]) rate += N.row(i).norm() / 6.0;
    const double v = signed_volume(X, F);
    if (!(rate > 0.0) || !std::isfinite(v) || std::abs(target - v) <= 1e-12 * std::abs(target))
      break;
    const double t = (target - v) / rate;
    if (!std::isfinite(t) || t == 0.0) break;
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      const double len = N.row(i).norm();
      if (movable[static_cast<std::size_t>(i)] && len > 0.0) X.row(i) += (t / len) * N.row(i);
    }
    total += t;
  }
  return total;
}

/// lambda = adaptive_lambda_scale * s / sigma at the default strength
/// (DenoiseOptions::adaptive_lambda; the idealised derivation gives 1/sqrt(18)).
constexpr double adaptive_lambda_scale = 0.5;

/// Method-of-moments estimate of the noise along the normals and of the
/// noise-free surface's umbrella length (DenoiseReport::noise_sigma,
/// signal_umbrella). With h_i = n_i . (x_i - mean of the d_i neighbours) and
/// white noise of variance sigma^2 along the normals, E[h_i^2] = s^2 + sigma^2
/// (1 + 1/d_i) and, for an edge ij with its two opposite vertices,
/// E[h_i h_j] = s^2 + sigma^2 (2 / (d_i d_j) - 1/d_i - 1/d_j) when the surface's
/// umbrellas vary slowly. Interior vertices and edges only.
std::pair<double, double> estimate_noise(const Positions& V, const Triangles& F,
                                         const detail::Topology& topo,
                                         const std::vector<char>& on_boundary) {
  const auto n = static_cast<std::size_t>(V.rows());
  Positions N = Positions::Zero(V.rows(), 3), S = Positions::Zero(V.rows(), 3);
  std::vector<int> deg(n, 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::RowVector3d fn =
        (V.row(F(f, 1)) - V.row(F(f, 0))).cross(V.row(F(f, 2)) - V.row(F(f, 0)));
    for (int k = 0; k < 3; ++k) N.row(F(f, k)) += fn;
  }
  // Normals over the two-ring (own faces + the neighbours' faces): with one-ring
  // normals, tangential noise projected onto the noisy normals of neighbouring
  // vertices is correlated and inflates s (by 2x at isotropic noise of 0.4
  // edge lengths).
  Positions N2 = N;
  for (const auto& e : topo.edges) {
    S.row(e[0]) += V.row(e[1]);
    S.row(e[1]) += V.row(e[0]);
    N2.row(e[0]) += N.row(e[1]);
    N2.row(e[1]) += N.row(e[0]);
    ++deg[static_cast<std::size_t>(e[0])];
    ++deg[static_cast<std::size_t>(e[1])];
  }
  N = std::move(N2);
  std::vector<double> h(n, 0.0);
  std::vector<char> ok(n, 0);
  double m0 = 0, a0 = 0;
  std::size_t c0 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double len = N.row(static_cast<Eigen::Index>(i)).norm();
    if (on_boundary[i] || deg[i] < 3 || !(len > 0.0)) continue;
    const auto r = static_cast<Eigen::Index>(i);
    h[i] = N.row(r).dot(V.row(r) - S.row(r) / deg[i]) / len;
    ok[i] = 1;
    m0 += h[i] * h[i];
    a0 += 1.0 + 1.0 / deg[i];
    ++c0;
  }
  double m1 = 0, a1 = 0;
  std::size_t c1 = 0;
  for (const auto& e : topo.edges) {
    const auto a = static_cast<std::size_t>(e[0]), b = static_cast<std::size_t>(e[1]);
    if (!ok[a] || !ok[b]) continue;
    m1 += h[a] * h[b];
    a1 += 2.0 / (deg[a] * deg[b]) - 1.0 / deg[a] - 1.0 / deg[b];
    ++c1;
  }
  if (c0 == 0 || c1 == 0) return {0.0, 0.0};
  m0 /= static_cast<double>(c0);
  a0 /= static_cast<double>(c0);
  m1 /= static_cast<double>(c1);
  a1 /= static_cast<double>(c1);
  const double sigma2 = std::max(0.0, (m0 - m1) / (a0 - a1));
  const double s2 = std::max(0.0, m0 - a0 * sigma2);
  return {std::sqrt(sigma2), std::sqrt(s2)};
}

/// Replaces the Laplacian rows of `curve_rows` vertices by uniform curve rows
/// over the given neighbours (1 on the diagonal, -1/k off it).
SparseMatrix with_curve_rows(const SparseMatrix& L, const std::vector<std::vector<int>>& curve) {
  const int n = static_cast<int>(L.rows());
  std::vector<int> outer(static_cast<std::size_t>(n) + 1, 0);
  for (int i = 0; i < n; ++i) {
    const auto& c = curve[static_cast<std::size_t>(i)];
    outer[static_cast<std::size_t>(i) + 1] =
        outer[static_cast<std::size_t>(i)] +
        (c.empty() ? static_cast<int>(L.outerIndexPtr()[i + 1] - L.outerIndexPtr()[i])
                   : static_cast<int>(c.size()) + 1);
  }
  SparseMatrix R(n, n);
  R.resizeNonZeros(outer.back());
  std::copy(outer.begin(), outer.end(), R.outerIndexPtr());
  for (int i = 0; i < n; ++i) {
    int pos = outer[static_cast<std::size_t>(i)];
    const auto& c = curve[static_cast<std::size_t>(i)];
    if (c.empty()) {
      for (int k = L.outerIndexPtr()[i]; k < L.outerIndexPtr()[i + 1]; ++k) {
        R.innerIndexPtr()[pos] = L.innerIndexPtr()[k];
        R.valuePtr()[pos++] = L.valuePtr()[k];
      }
      continue;
    }
    std::vector<int> cols = c;
    cols.push_back(i);
    std::sort(cols.begin(), cols.end());
    for (int j : cols) {
      R.innerIndexPtr()[pos] = j;
      R.valuePtr()[pos++] = j == i ? 1.0 : -1.0 / static_cast<double>(c.size());
    }
  }
  return R;
}

}  // namespace

double lambda_for_strength(double strength) {
  if (!(strength >= 0.0 && strength <= 1.0))
    throw InvalidArgument("denoise: strength must be in [0, 1]");
  return std::pow(10.0, -1.3 * strength);
}

DenoiseResult denoise(const Positions& V, const Triangles& F, const DenoiseOptions& o,
                      const Progress& progress, const std::vector<Positions>& shapes) {
  validate(V, F, o);
  for (std::size_t s = 0; s < shapes.size(); ++s)
    if (shapes[s].rows() != V.rows() || !shapes[s].allFinite())
      throw InvalidArgument(
          "denoise: shape " + std::to_string(s) + " has " + std::to_string(shapes[s].rows()) +
          " rows or non-finite values (expected " + std::to_string(V.rows()) + ")");
  const auto t_total = Clock::now();
  DenoiseResult out;
  DenoiseReport& rep = out.report;
  const int n = static_cast<int>(V.rows());
  rep.vertices = n;
  rep.faces = static_cast<int>(F.rows());
  rep.lambda = o.lambda ? *o.lambda : lambda_for_strength(o.strength);
  rep.mu = o.mu ? *o.mu : 1.0;
  out.positions = V;
  out.shapes = shapes;

  // ---------------------------------------------------------------- topology
  auto t0 = Clock::now();
  progress.report("denoise: topology", 0.0);
  const detail::Topology topo = detail::build_topology(n, F);
  std::vector<char> on_boundary(static_cast<std::size_t>(n), 0),
      used(static_cast<std::size_t>(n), 0);
  std::size_t nonmanifold_edges = 0, boundary_edges = 0;
  for (std::size_t e = 0; e < topo.edges.size(); ++e) {
    const int c = topo.edge_face_count(static_cast<int>(e));
    if (c == 2) continue;
    (c == 1 ? boundary_edges : nonmanifold_edges)++;
    on_boundary[static_cast<std::size_t>(topo.edges[e][0])] = 1;
    on_boundary[static_cast<std::size_t>(topo.edges[e][1])] = 1;
  }
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) used[static_cast<std::size_t>(F(f, k))] = 1;
  rep.boundary_vertices =
      static_cast<std::size_t>(std::count(on_boundary.begin(), on_boundary.end(), 1));
  rep.closed = boundary_edges == 0 && nonmanifold_edges == 0;
  if (nonmanifold_edges)
    rep.warnings.push_back(std::to_string(nonmanifold_edges) +
                           " non-manifold edges: their vertices are handled as boundary vertices");
  rep.mean_edge_length = detail::mean_edge_length(V, topo);
  if (rep.closed) rep.volume_before = signed_volume(V, F);
  rep.seconds.topology = seconds_since(t0);
  progress.check();

  // ---------------------------------------------------------------- features
  t0 = Clock::now();
  progress.report("denoise: features", 0.0);
  Features feat;
  if (o.features == FeatureMode::automatic) {
    feat = detail::detect_features(V, F, topo, o.feature_detection);
  }
  if (!o.crease_edges.empty() || !o.corners.empty()) {
    Features user = make_features(n, o.crease_edges, o.corners);
    std::vector<std::array<int, 2>> edges = feat.crease_edges;
    edges.insert(edges.end(), user.crease_edges.begin(), user.crease_edges.end());
    std::vector<int> corners = feat.corners;
    corners.insert(corners.end(), user.corners.begin(), user.corners.end());
    Positions filtered = std::move(feat.filtered_normals);
    const std::size_t seeds = feat.seed_edges, removed = feat.removed_edges;
    const int chains = feat.chains;
    feat = make_features(n, edges, corners);
    feat.filtered_normals = std::move(filtered);
    feat.seed_edges = seeds;
    feat.removed_edges = removed;
    feat.chains = chains;
  }
  // Creases never run along boundaries (those are handled by the boundary mode).
  {
    const auto [sigma, signal] = estimate_noise(V, F, topo, on_boundary);
    rep.noise_sigma = sigma;
    rep.signal_umbrella = signal;
    if (o.adaptive_lambda && !o.lambda && feat.crease_edges.empty()) {
      // lambda proportional to the signal-to-noise ratio, the Wiener filter's
      // form under white curvature (DenoiseOptions::adaptive_lambda)
      const double wiener = sigma > 0.0 ? adaptive_lambda_scale * signal / sigma : 1.0;
      rep.lambda = std::clamp(wiener * std::pow(10.0, -1.3 * (o.strength - 0.7)), 0.02, 1.0);
      rep.lambda_adaptive = true;
      // Meshes that the automatic backend solves by conjugate gradient: lambda
      // is not lowered below the strength mapping, which keeps enough weight on
      // the face rows for CG (below lambda ~0.1 the backend switches to a
      // direct factorization: 12 s instead of 2.6 s on the Stanford dragon).
      if (o.solver.backend == SolverBackend::automatic && n > o.solver.auto_direct_limit)
        rep.lambda = std::max(rep.lambda, lambda_for_strength(o.strength));
    }
  }
  rep.crease_edges = feat.crease_edges.size();
  rep.crease_vertices = feat.crease_vertices.size();
  rep.corners = feat.corners.size();
  rep.seconds.features = seconds_since(t0);
  progress.check();

  // ---------------------------------------------------------------- pass 1
  t0 = Clock::now();
  progress.report("denoise: assembly", 0.0);
  std::vector<char> is_corner(static_cast<std::size_t>(n), 0),
      is_crease(static_cast<std::size_t>(n), 0);
  for (int v : feat.corners) is_corner[static_cast<std::size_t>(v)] = 1;
  std::vector<char> user_corner(static_cast<std::size_t>(n), 0);
  for (int v : o.corners) user_corner[static_cast<std::size_t>(v)] = 1;
  for (int v : feat.crease_vertices) is_crease[static_cast<std::size_t>(v)] = 1;
  std::vector<std::vector<int>> curve(static_cast<std::size_t>(n));
  for (const auto& e : feat.crease_edges) {
    curve[static_cast<std::size_t>(e[0])].push_back(e[1]);
    curve[static_cast<std::size_t>(e[1])].push_back(e[0]);
  }
  for (int v = 0; v < n; ++v) {
    auto& c = curve[static_cast<std::size_t>(v)];
    // curve rows only where the crease passes through (two crease edges)
    if (c.size() != 2 || is_corner[static_cast<std::size_t>(v)] ||
        on_boundary[static_cast<std::size_t>(v)])
      c.clear();
  }

  Problem p;
  p.vertex_count = n;
  p.free_components = FreeComponents::anchor;
  {
    LaplacianOptions lo;
    lo.weights = o.weights;
    lo.boundary = o.boundary == BoundaryMode::smooth ? BoundaryRows::curve : BoundaryRows::one_ring;
    LaplacianStats ls;
    SparseMatrix L = laplacian(V, F, lo, &ls);
    if (ls.uniform_fallback_rows)
      rep.warnings.push_back(std::to_string(ls.uniform_fallback_rows) +
                             " Laplacian rows fell back to uniform weights (degenerate triangles)");
    p.laplacian = feat.crease_edges.empty() ? std::move(L) : with_curve_rows(L, curve);
  }
  add_face_constraints(p, F, rep.lambda);
  for (int v = 0; v < n; ++v) {
    const auto i = static_cast<std::size_t>(v);
    const bool pin = !used[i] || (on_boundary[i] && o.boundary == BoundaryMode::fixed) ||
                     (is_corner[i] && (o.pin_corners || user_corner[i]));
    if (pin) {
      p.pinned.push_back(v);
      continue;
    }
    if (is_corner[i])
      p.vertices.push_back({v, 10.0 * rep.mu});
    else if (is_crease[i] && !on_boundary[i] && rep.mu > 0)
      p.vertices.push_back({v, rep.mu});
    else if (on_boundary[i] && o.boundary == BoundaryMode::smooth && o.boundary_weight > 0)
      p.vertices.push_back({v, o.boundary_weight});
  }
  if (o.crease_edge_weight > 0)
    for (const auto& e : feat.crease_edges) p.edges.push_back({e, o.crease_edge_weight});
  rep.pinned_vertices = p.pinned.size();
  const std::vector<int> pass1_pins = p.pinned;

  std::vector<Targets> targets;
  targets.push_back({.reference = V});
  for (const auto& s : shapes) targets.push_back({.reference = s});
  Optimizer opt(std::move(p), o.solver);
  rep.solver = opt.precompute(progress);
  // assembly = building the problem here + the solver's rows and A^T A
  rep.seconds.assembly +=
      seconds_since(t0) - rep.solver.analysis_seconds - rep.solver.factorization_seconds;
  rep.seconds.factorization += rep.solver.analysis_seconds + rep.solver.factorization_seconds;
  for (const auto& w : rep.solver.warnings) rep.warnings.push_back(w);
  progress.check();
  t0 = Clock::now();
  std::vector<SolveResult> solved = opt.solve(targets, progress);
  rep.seconds.solve = seconds_since(t0);
  for (const auto& r : solved) {
    rep.residual = std::max(rep.residual, r.residual);
    rep.iterations = std::max(rep.iterations, r.iterations);
    for (const auto& w : r.warnings) rep.warnings.push_back(w);
  }
  std::vector<Positions> X;
  X.reserve(solved.size());
  for (auto& r : solved) X.push_back(std::move(r.positions));
  progress.check();

  // ---------------------------------------------------------------- pass 2
  const bool guided =
      o.normal_guided == NormalGuidedMode::on ||
      (o.normal_guided == NormalGuidedMode::automatic && !feat.crease_edges.empty());
  if (guided && o.normal_guided_iterations > 0) {
    rep.normal_guided = true;
    t0 = Clock::now();
    progress.report("denoise: normal-guided pass", 0.0);
    // Filtered normals of each shape (the base's come from feature detection).
    std::vector<Positions> normals(X.size());
    for (std::size_t s = 0; s < X.size(); ++s) {
      if (s == 0 && feat.filtered_normals.rows() == F.rows() &&
          feat.filter_iterations == o.feature_detection.normal_filter.iterations)
        normals[s] = feat.filtered_normals;
      else
        normals[s] =
            filter_face_normals(s == 0 ? V : shapes[s - 1], F, o.feature_detection.normal_filter);
    }
    rep.seconds.features += seconds_since(t0);
    const auto t_asm = Clock::now();
    Problem q;
    q.vertex_count = n;
    q.free_components = FreeComponents::anchor;
    const auto nf = static_cast<std::size_t>(F.rows());
    q.rows.reserve(4 * nf);
    for (std::size_t f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) {
        LinearConstraint r;
        r.terms = {{F(static_cast<Eigen::Index>(f), k), 1.0},
                   {F(static_cast<Eigen::Index>(f), (k + 1) % 3), -1.0}};
        q.rows.push_back(std::move(r));
      }
    for (std::size_t f = 0; f < nf; ++f) {
      LinearConstraint r;
      r.weight = o.normal_guided_lambda;
      for (int k = 0; k < 3; ++k) r.terms.push_back({F(static_cast<Eigen::Index>(f), k), 1.0});
      q.rows.push_back(std::move(r));
    }
    // The same pins as pass 1 (unused vertices, fixed boundaries, corners), and
    // crease vertices held near their pass-1 positions so the normal targets
    // sharpen creases without sliding them.
    q.pinned = pass1_pins;
    for (int v = 0; v < n; ++v) {
      const auto i = static_cast<std::size_t>(v);
      if (is_crease[i] && !is_corner[i] && !on_boundary[i] && rep.mu > 0)
        q.vertices.push_back({v, rep.mu});
    }
    Optimizer opt2(std::move(q), o.solver);
    rep.normal_guided_solver = opt2.precompute(progress);
    const auto& pr = rep.normal_guided_solver;
    rep.seconds.factorization += pr.analysis_seconds + pr.factorization_seconds;
    rep.seconds.assembly += seconds_since(t_asm) - pr.analysis_seconds - pr.factorization_seconds;
    const auto t_iter = Clock::now();
    const Problem& qp = opt2.problem();
    std::vector<Targets> t2(X.size());
    for (std::size_t s = 0; s < X.size(); ++s) {
      const Positions& src = s == 0 ? V : shapes[s - 1];
      t2[s].row_targets.resize(static_cast<Eigen::Index>(4 * nf), 3);
      for (std::size_t f = 0; f < nf; ++f)
        t2[s].row_targets.row(static_cast<Eigen::Index>(3 * nf + f)) =
            src.row(F(static_cast<Eigen::Index>(f), 0)) +
            src.row(F(static_cast<Eigen::Index>(f), 1)) +
            src.row(F(static_cast<Eigen::Index>(f), 2));
      t2[s].pin_targets.resize(static_cast<Eigen::Index>(qp.pinned.size()), 3);
      for (std::size_t k = 0; k < qp.pinned.size(); ++k)
        t2[s].pin_targets.row(static_cast<Eigen::Index>(k)) = src.row(qp.pinned[k]);
    }
    const std::vector<Positions> X1 = X;  // pass-1 results
    for (int it = 0; it < o.normal_guided_iterations; ++it) {
      for (std::size_t s = 0; s < X.size(); ++s) {
        const Positions& N = normals[s];
        Positions& T = t2[s].row_targets;
        const Positions& Xs = X[s];
#pragma omp parallel for schedule( \
    static) if (nf > static_cast <std::size_t>(detail::parallel_threshold))
        for (std::ptrdiff_t f = 0; f < static_cast<std::ptrdiff_t>(nf); ++f) {
          const Eigen::RowVector3d nrm = N.row(f);
          for (int k = 0; k < 3; ++k) {
            const Eigen::RowVector3d d = Xs.row(F(f, k)) - Xs.row(F(f, (k + 1) % 3));
            T.row(3 * f + k) = d - nrm * nrm.dot(d);
          }
        }
        t2[s].reference = Xs;  // warm start
        t2[s].vertex_targets.resize(static_cast<Eigen::Index>(qp.vertices.size()), 3);
        for (std::size_t k = 0; k < qp.vertices.size(); ++k)
          t2[s].vertex_targets.row(static_cast<Eigen::Index>(k)) = X1[s].row(qp.vertices[k].vertex);
      }
      std::vector<SolveResult> r2 = opt2.solve(t2, progress);
      for (std::size_t s = 0; s < X.size(); ++s) {
        X[s] = std::move(r2[s].positions);
        for (const auto& w : r2[s].warnings) rep.warnings.push_back("normal-guided pass: " + w);
      }
      rep.normal_guided_cg_iterations += r2.empty() ? 0 : r2[0].iterations;
      progress.report("denoise: normal-guided pass",
                      static_cast<double>(it + 1) / o.normal_guided_iterations);
      progress.check();
    }
    rep.seconds.normal_guided = seconds_since(t_iter);
  }

  out.positions = std::move(X[0]);
  for (std::size_t s = 0; s < shapes.size(); ++s) out.shapes[s] = std::move(X[s + 1]);
  if (rep.closed && o.preserve_volume && rep.volume_before != 0.0) {
    std::vector<char> movable(static_cast<std::size_t>(n), 1);
    for (int v : pass1_pins) movable[static_cast<std::size_t>(v)] = 0;
    const double before = signed_volume(out.positions, F);
    rep.volume_uncorrected = before;
    rep.volume_offset = restore_volume(out.positions, F, movable, rep.volume_before);
    // Shapes (morph targets) keep their own input volumes the same way.
    for (std::size_t k = 0; k < out.shapes.size(); ++k)
      restore_volume(out.shapes[k], F, movable, signed_volume(shapes[k], F));
  }
  if (rep.closed) rep.volume_after = signed_volume(out.positions, F);
  double sum = 0.0;
  for (int v = 0; v < n; ++v) {
    const double d = (out.positions.row(v) - V.row(v)).norm();
    sum += d;
    rep.max_displacement = std::max(rep.max_displacement, d);
  }
  rep.mean_displacement = sum / n;
  out.features = std::move(feat);
  rep.seconds.total = seconds_since(t_total);
  return out;
}

namespace {

/// Triangles of a primitive as primitive-local corner triples in the
/// primitive's winding (polygons fan-triangulated).
template <class Fn>
void for_each_triangle(const Primitive& prim, Fn&& fn) {
  const auto& idx = prim.indices;
  if (prim.face_sizes.empty()) {
    for (std::size_t t = 0; t + 2 < idx.size(); t += 3) fn(idx[t], idx[t + 1], idx[t + 2]);
    return;
  }
  std::size_t at = 0;
  for (std::uint32_t n : prim.face_sizes) {
    for (std::uint32_t k = 1; k + 1 < n; ++k) fn(idx[at], idx[at + k], idx[at + k + 1]);
    at += n;
  }
}

Eigen::Vector3d stream_vec3(const AttributeStream& s, std::size_t v) {
  return {s.at(v, 0), s.at(v, 1), s.at(v, 2)};
}

/// Smoothing groups of the input NORMALs: corners that share a welded vertex
/// and had the same input normal form one group (across primitives), so smooth
/// seams (UV seams, primitive borders) stay smooth and the input's hard edges
/// stay hard. group[p][v] is -1 where primitive p has no usable NORMAL.
struct NormalGroups {
  std::vector<std::vector<int>> group;
  std::size_t count = 0;
};

NormalGroups normal_groups(const Mesh& mesh, const WeldedMesh& welded) {
  NormalGroups out;
  out.group.resize(mesh.primitives.size());
  // welded vertex -> list of (group id, representative input normal)
  std::unordered_map<int, std::vector<std::pair<int, Eigen::Vector3d>>> by_vertex;
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    const Primitive& prim = mesh.primitives[p];
    const AttributeStream* nrm = prim.find("NORMAL");
    if (!nrm || nrm->components != 3 || p >= welded.vertex_map.size() ||
        nrm->count() < prim.vertex_count())
      continue;
    const auto& map = welded.vertex_map[p];
    out.group[p].assign(prim.vertex_count(), -1);
    for (std::size_t v = 0; v < prim.vertex_count() && v < map.size(); ++v) {
      if (map[v] < 0) continue;
      const Eigen::Vector3d n0 = stream_vec3(*nrm, v);
      auto& list = by_vertex[map[v]];
      int g = -1;
      for (const auto& [id, rep] : list)
        if ((rep - n0).squaredNorm() <= 1e-10 * std::max(1.0, rep.squaredNorm())) {
          g = id;
          break;
        }
      if (g < 0) {
        g = static_cast<int>(out.count++);
        list.emplace_back(g, n0);
      }
      out.group[p][v] = g;
    }
  }
  return out;
}

/// Area-weighted normal sums per group; `position(p, v)` gives the position of
/// vertex v of primitive p.
template <class PositionFn>
std::vector<Eigen::Vector3d> group_normal_sums(const Mesh& mesh, const NormalGroups& groups,
                                               PositionFn&& position) {
  std::vector<Eigen::Vector3d> sum(groups.count, Eigen::Vector3d::Zero());
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    const auto& group = groups.group[p];
    if (group.empty()) continue;
    const Primitive& prim = mesh.primitives[p];
    for_each_triangle(prim, [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
      if (a >= group.size() || b >= group.size() || c >= group.size()) return;
      const Eigen::Vector3d pa = position(p, a), pb = position(p, b), pc = position(p, c);
      const Eigen::Vector3d n = (pb - pa).cross(pc - pa);  // twice the area
      for (std::uint32_t v : {a, b, c})
        if (group[v] >= 0) sum[static_cast<std::size_t>(group[v])] += n;
    });
  }
  return sum;
}

/// Unit normal of a group sum, or nullopt when it is degenerate.
std::optional<Eigen::Vector3d> unit(const Eigen::Vector3d& s) {
  const double len = s.norm();
  if (!(len > 0.0) || !std::isfinite(len)) return std::nullopt;
  return Eigen::Vector3d(s / len);
}

/// A tangent rotated by the rotation taking normal n0 to n1, re-orthogonalised
/// against n1 and normalised; nullopt when it degenerates.
std::optional<Eigen::Vector3d> rotate_tangent(Eigen::Vector3d t, const Eigen::Vector3d& n0,
                                              const Eigen::Vector3d& n1) {
  if (n0.norm() > 0.0) t = Eigen::Quaterniond::FromTwoVectors(n0.normalized(), n1) * t;
  t -= n1 * n1.dot(t);
  if (!(t.norm() > 1e-12)) return std::nullopt;
  return Eigen::Vector3d(t.normalized());
}

/// Recomputes NORMAL (and adjusts TANGENT) of every processed primitive from
/// its current positions, per smoothing group (normal_groups, computed from the
/// input normals before this call).
void rebuild_normals(Mesh& mesh, const NormalGroups& groups) {
  if (groups.count == 0) return;
  const std::vector<Eigen::Vector3d> sum =
      group_normal_sums(mesh, groups, [&](std::size_t p, std::uint32_t v) {
        return stream_vec3(*mesh.primitives[p].find("POSITION"), v);
      });
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    if (groups.group[p].empty()) continue;
    Primitive& prim = mesh.primitives[p];
    AttributeStream* nrm = prim.find("NORMAL");
    AttributeStream* tan = prim.find("TANGENT");
    if (tan && (tan->components < 3 || tan->count() != nrm->count())) tan = nullptr;
    for (std::size_t v = 0; v < groups.group[p].size(); ++v) {
      if (groups.group[p][v] < 0) continue;
      const auto n1 = unit(sum[static_cast<std::size_t>(groups.group[p][v])]);
      if (!n1) continue;  // keep the input normal
      const Eigen::Vector3d n0 = stream_vec3(*nrm, v);
      for (int k = 0; k < 3; ++k) nrm->values[3 * v + static_cast<std::size_t>(k)] = (*n1)[k];
      if (!tan) continue;
      // handedness w untouched
      const auto tc = static_cast<std::size_t>(tan->components);
      if (const auto t = rotate_tangent(stream_vec3(*tan, v), n0, *n1))
        for (int k = 0; k < 3; ++k) tan->values[tc * v + static_cast<std::size_t>(k)] = (*t)[k];
    }
  }
}

/// Morph targets with POSITION and NORMAL displacements: the target's normals
/// are recomputed from its displaced (denoised) positions, base POSITION +
/// target POSITION, with the base's smoothing groups, and stored as deltas to
/// the new base normals; TANGENT deltas are rotated like the base tangents
/// (the target's input tangent, base + delta, rotated by its normal change).
/// `base_in` holds the input NORMAL and TANGENT values of each primitive.
/// Targets without POSITION displacements (normal-only morphs) and targets
/// without NORMAL deltas are left as they are. Returns the number of targets
/// whose normals were updated.
int rebuild_target_normals(Mesh& mesh, const NormalGroups& groups,
                           const std::vector<std::array<std::vector<double>, 2>>& base_in) {
  if (groups.count == 0) return 0;
  std::size_t target_count = 0;
  for (const Primitive& prim : mesh.primitives)
    target_count = std::max(target_count, prim.targets.size());
  auto usable = [&](const Primitive& prim, std::size_t t, const char* name) {
    const AttributeStream* s = t < prim.targets.size() ? prim.targets[t].find(name) : nullptr;
    return s && s->components == 3 && s->count() >= prim.vertex_count() ? s : nullptr;
  };
  int updated = 0;
  for (std::size_t t = 0; t < target_count; ++t) {
    bool moves = false, has_normals = false;
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      if (groups.group[p].empty()) continue;
      moves = moves || usable(mesh.primitives[p], t, "POSITION");
      has_normals = has_normals || usable(mesh.primitives[p], t, "NORMAL");
    }
    if (!moves || !has_normals) continue;
    const std::vector<Eigen::Vector3d> sum =
        group_normal_sums(mesh, groups, [&](std::size_t p, std::uint32_t v) {
          const Primitive& prim = mesh.primitives[p];
          Eigen::Vector3d x = stream_vec3(*prim.find("POSITION"), v);
          if (const AttributeStream* d = usable(prim, t, "POSITION")) x += stream_vec3(*d, v);
          return x;
        });
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      if (groups.group[p].empty()) continue;
      Primitive& prim = mesh.primitives[p];
      AttributeStream* dn = prim.targets.size() > t ? prim.targets[t].find("NORMAL") : nullptr;
      if (!dn || !usable(prim, t, "NORMAL")) continue;
      AttributeStream* dt = prim.targets[t].find("TANGENT");
      const AttributeStream* nrm = prim.find("NORMAL");
      const AttributeStream* tan = prim.find("TANGENT");
      const auto& [n_in, t_in] = base_in[p];
      const bool tangents = dt && usable(prim, t, "TANGENT") && tan && tan->components >= 3 &&
                            tan->count() == nrm->count() && t_in.size() == tan->values.size();
      const auto tc = tangents ? static_cast<std::size_t>(tan->components) : 0;
      for (std::size_t v = 0; v < groups.group[p].size(); ++v) {
        if (groups.group[p][v] < 0) continue;
        const auto n1 = unit(sum[static_cast<std::size_t>(groups.group[p][v])]);
        if (!n1) continue;  // keep the input delta
        const Eigen::Vector3d base = stream_vec3(*nrm, v);
        const Eigen::Vector3d n0 =
            Eigen::Vector3d(n_in[3 * v], n_in[3 * v + 1], n_in[3 * v + 2]) + stream_vec3(*dn, v);
        for (int k = 0; k < 3; ++k)
          dn->values[3 * v + static_cast<std::size_t>(k)] = (*n1)[k] - base[k];
        if (!tangents) continue;
        const Eigen::Vector3d t0 =
            Eigen::Vector3d(t_in[tc * v], t_in[tc * v + 1], t_in[tc * v + 2]) + stream_vec3(*dt, v);
        if (const auto t1 = rotate_tangent(t0, n0, *n1)) {
          const Eigen::Vector3d tb = stream_vec3(*tan, v);
          for (int k = 0; k < 3; ++k)
            dt->values[3 * v + static_cast<std::size_t>(k)] = (*t1)[k] - tb[k];
        }
      }
    }
    ++updated;
  }
  return updated;
}

}  // namespace

DenoiseReport denoise(Mesh& mesh, const DenoiseOptions& options, const Progress& progress) {
  const auto t_total = Clock::now();
  const std::string where = "mesh '" + mesh.name + "'";
  DenoiseOptions o = options;
  o.crease_edges.clear();
  o.corners.clear();
  WeldedMesh welded;
  try {
    welded = weld(mesh);
  } catch (const Error& e) {
    throw InputError(where + ": " + e.what());
  }
  const Positions V = positions(welded.mesh);
  const Triangles F = triangles(welded.mesh);
  const auto nv = static_cast<std::size_t>(V.rows());
  if (F.rows() == 0) {
    DenoiseReport rep;
    rep.mesh = mesh.name;
    rep.vertices = static_cast<int>(V.rows());
    rep.warnings.push_back(where + ": no triangles, nothing to denoise");
    rep.seconds.total = seconds_since(t_total);
    return rep;
  }

  // Morph targets with POSITION displacements: welded shapes base + delta.
  std::size_t target_count = 0;
  for (const Primitive& prim : mesh.primitives)
    if (prim.is_surface()) target_count = std::max(target_count, prim.targets.size());
  std::vector<Positions> shapes;
  std::vector<std::size_t> shape_target;  // target index of each shape
  for (std::size_t t = 0; t < target_count; ++t) {
    Positions S = V;
    bool any = false;
    for (std::size_t p = 0; p < mesh.primitives.size() && p < welded.vertex_map.size(); ++p) {
      const Primitive& prim = mesh.primitives[p];
      if (t >= prim.targets.size()) continue;
      const AttributeStream* d = prim.targets[t].find("POSITION");
      if (!d || d->components != 3) continue;
      const auto& map = welded.vertex_map[p];
      for (std::size_t v = 0; v < map.size() && v < d->count(); ++v)
        if (map[v] >= 0) {
          S.row(map[v]) = V.row(map[v]) + Eigen::RowVector3d(d->at(v, 0), d->at(v, 1), d->at(v, 2));
          any = true;
        }
    }
    if (!any) continue;
    for (std::size_t w = 0; w < nv && w < welded.parent.size(); ++w)
      if (welded.parent[w] != static_cast<int>(w))
        S.row(static_cast<Eigen::Index>(w)) = S.row(welded.parent[w]);
    shapes.push_back(std::move(S));
    shape_target.push_back(t);
  }

  DenoiseResult r;
  try {
    r = denoise(V, F, o, progress, shapes);
  } catch (const Cancelled&) {
    throw;
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(where + ": " + e.what());
  } catch (const SolverError& e) {
    throw SolverError(where + ": " + e.what());
  } catch (const ProcessingError& e) {
    throw ProcessingError(where + ": " + e.what());
  }
  const auto t_attr = Clock::now();
  set_positions(welded.mesh, r.positions);
  unweld_positions(welded, mesh);
  // Morph targets: the displacement changes by (denoised shape - shape) minus
  // (denoised base - base), so a target that is the base plus a pure offset of
  // the noise keeps its offset.
  for (std::size_t s = 0; s < shapes.size(); ++s) {
    const std::size_t t = shape_target[s];
    for (std::size_t p = 0; p < mesh.primitives.size() && p < welded.vertex_map.size(); ++p) {
      Primitive& prim = mesh.primitives[p];
      if (t >= prim.targets.size()) continue;
      AttributeStream* d = prim.targets[t].find("POSITION");
      if (!d || d->components != 3) continue;
      const auto& map = welded.vertex_map[p];
      for (std::size_t v = 0; v < map.size() && v < d->count(); ++v) {
        const int w = map[v];
        if (w < 0) continue;
        const Eigen::RowVector3d change =
            (r.shapes[s].row(w) - shapes[s].row(w)) - (r.positions.row(w) - V.row(w));
        for (int k = 0; k < 3; ++k) d->values[3 * v + static_cast<std::size_t>(k)] += change[k];
      }
    }
  }
  const NormalGroups groups = normal_groups(mesh, welded);
  std::vector<std::array<std::vector<double>, 2>> base_in(mesh.primitives.size());
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p)
    for (int k = 0; k < 2; ++k)
      if (const AttributeStream* a = mesh.primitives[p].find(k == 0 ? "NORMAL" : "TANGENT"))
        base_in[p][static_cast<std::size_t>(k)] = a->values;
  rebuild_normals(mesh, groups);
  const int target_normals = rebuild_target_normals(mesh, groups, base_in);
  DenoiseReport rep = std::move(r.report);
  rep.morph_target_normals = target_normals;
  rep.mesh = mesh.name;
  rep.morph_targets = static_cast<int>(shapes.size());
  rep.seconds.attributes = seconds_since(t_attr);
  rep.seconds.total = seconds_since(t_total);
  return rep;
}

const char* to_string(BoundaryMode mode) {
  switch (mode) {
    case BoundaryMode::fixed:
      return "fixed";
    case BoundaryMode::free:
      return "free";
    case BoundaryMode::smooth:
      return "smooth";
  }
  return "unknown";
}

const char* to_string(FeatureMode mode) {
  return mode == FeatureMode::automatic ? "auto" : "off";
}

const char* to_string(NormalGuidedMode mode) {
  switch (mode) {
    case NormalGuidedMode::automatic:
      return "auto";
    case NormalGuidedMode::on:
      return "on";
    case NormalGuidedMode::off:
      return "off";
  }
  return "unknown";
}

}  // namespace fairmesh
