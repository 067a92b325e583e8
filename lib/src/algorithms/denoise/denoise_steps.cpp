// The steps of the low-level denoise() (denoise_steps.hpp).

#include "algorithms/denoise/denoise_steps.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/parallel.hpp"
#include "core/timing.hpp"
#include "fairmesh/algorithms/guard.hpp"
#include "fairmesh/core/error.hpp"
#include "geometry/features_internal.hpp"

namespace fairmesh::detail {

namespace {

using Clock = std::chrono::steady_clock;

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

double signed_volume(const Positions& V, const Triangles& F) {
  // Relative to the centroid: less cancellation for meshes far from the origin.
  const Eigen::RowVector3d c =
      V.rows() ? Eigen::RowVector3d(V.colwise().mean()) : Eigen::RowVector3d::Zero();
  double v = 0.0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    v += (V.row(F(f, 0)) - c).dot((V.row(F(f, 1)) - c).cross(V.row(F(f, 2)) - c));
  return v / 6.0;
}

/// Method-of-moments estimate of the noise along the normals and of the
/// noise-free surface's umbrella length (DenoiseReport::noise_sigma,
/// signal_umbrella). With h_i = n_i . (x_i - mean of the d_i neighbours) and
/// white noise of variance sigma^2 along the normals, E[h_i^2] = s^2 + sigma^2
/// (1 + 1/d_i) and, for an edge ij with its two opposite vertices,
/// E[h_i h_j] = s^2 + sigma^2 (2 / (d_i d_j) - 1/d_i - 1/d_j) when the surface's
/// umbrellas vary slowly. Interior vertices and edges only.
NoiseEstimate estimate_noise(const Positions& V, const Triangles& F, const Topology& topo,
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

namespace {

/// Median of v (reordered in place); 0 for an empty v.
double median_of(std::vector<double>& v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

/// Signed bending residual of interior edge e (two faces): the distance of one
/// opposite vertex from the plane of the other face (the face with the larger
/// height over the edge, so the extrapolation is well conditioned), divided by
/// sqrt(1 + a^2 + b^2 + c^2), (a, b, c) the barycentric coordinates of the
/// vertex's projection in that face: white noise of sigma along the normals
/// gives residuals of standard deviation sigma. nullopt for degenerate faces.
std::optional<double> bending_residual(const Positions& V, const Triangles& F, const Topology& topo,
                                       std::size_t e) {
  const auto& ed = topo.edges[e];
  const int f0 = topo.edge_faces[static_cast<std::size_t>(topo.edge_face_begin[e])];
  const int f1 = topo.edge_faces[static_cast<std::size_t>(topo.edge_face_begin[e]) + 1];
  auto opposite = [&](int f) {
    for (int k = 0; k < 3; ++k)
      if (F(f, k) != ed[0] && F(f, k) != ed[1]) return F(f, k);
    return -1;
  };
  int k = opposite(f0), l = opposite(f1);
  if (k < 0 || l < 0 || k == l) return std::nullopt;
  const Eigen::RowVector3d xi = V.row(ed[0]), xj = V.row(ed[1]);
  const Eigen::RowVector3d u = xj - xi;
  const double len2 = u.squaredNorm();
  if (!(len2 > 0.0)) return std::nullopt;
  auto height = [&](int v) { return (V.row(v) - xi - u * ((V.row(v) - xi).dot(u) / len2)).norm(); };
  if (height(l) > height(k)) std::swap(k, l);
  const Eigen::RowVector3d xk = V.row(k), xl = V.row(l);
  const Eigen::RowVector3d nrm = u.cross(xk - xi);
  const double area2 = nrm.norm();
  if (!(area2 > 1e-12 * len2)) return std::nullopt;
  const Eigen::RowVector3d n = nrm / area2;
  const Eigen::RowVector3d p = xl - n * n.dot(xl - xi);  // projection of l
  // barycentric coordinates of p in (i, j, k)
  const double c = n.dot(u.cross(p - xi)) / area2;
  const double b = n.dot((p - xi).cross(xk - xi)) / area2;
  const double a = 1.0 - b - c;
  return n.dot(xl - xi) / std::sqrt(1.0 + a * a + b * b + c * c);
}

}  // namespace

/// Robust noise estimate from the bending residuals of the interior edges
/// (bending_residual): a clean surface has residual 0 on flat regions (and
/// coplanar triangle pairs of strips and fans) and one sign per convex or
/// concave region, creases give outliers, noise a symmetric spread of sigma.
/// Start: the smaller of the 25th percentile of |r| / 0.3186 (the half-normal's
/// quantile; robust to up to 75 % crease edges) and 1.4826 times the median
/// absolute deviation around the median (0 on uniformly curved meshes); then
/// three rounds of the MAD over the residuals within 3 sigma of their median.
double estimate_noise_robust(const Positions& V, const Triangles& F, const Topology& topo) {
  std::vector<double> r;
  r.reserve(topo.edges.size());
  for (std::size_t e = 0; e < topo.edges.size(); ++e)
    if (topo.edge_face_count(static_cast<int>(e)) == 2)
      if (const auto x = bending_residual(V, F, topo, e)) r.push_back(*x);
  if (r.size() < 4) return 0.0;
  std::vector<double> w(r.size());
  for (std::size_t i = 0; i < r.size(); ++i) w[i] = std::abs(r[i]);
  const auto q = w.begin() + static_cast<std::ptrdiff_t>(w.size() / 4);
  std::nth_element(w.begin(), q, w.end());
  const double quartile = *q / 0.3186;
  w = r;
  double m = median_of(w);
  for (std::size_t i = 0; i < r.size(); ++i) w[i] = std::abs(r[i] - m);
  double sigma = std::min(quartile, 1.4826 * median_of(w));
  for (int round = 0; round < 3 && sigma > 0.0; ++round) {
    std::vector<double> kept;
    for (double x : r)
      if (std::abs(x - m) <= 3.0 * sigma) kept.push_back(x);
    if (kept.size() < 4) break;
    w = kept;
    m = median_of(w);
    for (std::size_t i = 0; i < kept.size(); ++i) w[i] = std::abs(kept[i] - m);
    sigma = 1.4826 * median_of(w);
  }
  return sigma;
}

DenoiseState::DenoiseState(const Positions& V_, const Triangles& F_, const DenoiseOptions& o_,
                           const DenoiseConstraints& c_, const Progress& progress_,
                           const std::vector<Positions>& shapes_)
    : V(V_),
      F(F_),
      o(o_),
      constraints(c_),
      progress(progress_),
      shapes(shapes_),
      t_total(Clock::now()) {
  DenoiseReport& rep = out.report;
  n = static_cast<int>(V.rows());
  rep.vertices = n;
  rep.faces = static_cast<int>(F.rows());
  rep.lambda = o.lambda ? *o.lambda : lambda_for_strength(o.strength);
  rep.mu = o.mu ? *o.mu : 1.0;
  out.positions = V;
  out.shapes = shapes;
}

void check_shapes(const Positions& V, const std::vector<Positions>& shapes) {
  for (std::size_t s = 0; s < shapes.size(); ++s)
    if (shapes[s].rows() != V.rows() || !shapes[s].allFinite())
      throw InvalidArgument(
          "denoise: shape " + std::to_string(s) + " has " + std::to_string(shapes[s].rows()) +
          " rows or non-finite values (expected " + std::to_string(V.rows()) + ")");
}

// Adjacency, boundary vertices (edges of one face, and the vertices of
// non-manifold edges), used vertices, closedness and the input's volume.
void analyse_topology(DenoiseState& s) {
  const Positions& V = s.V;
  const Triangles& F = s.F;
  const int n = s.n;
  DenoiseReport& rep = s.out.report;
  auto t0 = Clock::now();
  s.progress.report("denoise: topology", 0.0);
  s.topo = build_topology(n, F);
  const Topology& topo = s.topo;
  s.on_boundary.assign(static_cast<std::size_t>(n), 0);
  s.used.assign(static_cast<std::size_t>(n), 0);
  std::size_t nonmanifold_edges = 0, boundary_edges = 0;
  for (std::size_t e = 0; e < topo.edges.size(); ++e) {
    const int c = topo.edge_face_count(static_cast<int>(e));
    if (c == 2) continue;
    (c == 1 ? boundary_edges : nonmanifold_edges)++;
    s.on_boundary[static_cast<std::size_t>(topo.edges[e][0])] = 1;
    s.on_boundary[static_cast<std::size_t>(topo.edges[e][1])] = 1;
  }
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) s.used[static_cast<std::size_t>(F(f, k))] = 1;
  rep.boundary_vertices =
      static_cast<std::size_t>(std::count(s.on_boundary.begin(), s.on_boundary.end(), 1));
  rep.closed = boundary_edges == 0 && nonmanifold_edges == 0;
  if (nonmanifold_edges)
    rep.warnings.push_back(std::to_string(nonmanifold_edges) +
                           " non-manifold edges: their vertices are handled as boundary vertices");
  rep.mean_edge_length = mean_edge_length(V, topo);
  if (rep.closed) rep.volume_before = signed_volume(V, F);
  rep.seconds.topology = seconds_since(t0);
  s.progress.check();
}

// Detected (FeatureMode::automatic) and user-given creases and corners, then
// the noise estimate and lambda (choose_lambda).
void find_features(DenoiseState& s) {
  const DenoiseOptions& o = s.o;
  const int n = s.n;
  DenoiseReport& rep = s.out.report;
  Features& feat = s.feat;
  auto t0 = Clock::now();
  s.progress.report("denoise: features", 0.0);
  if (o.features == FeatureMode::automatic) {
    feat = detect_features(s.V, s.F, s.topo, o.feature_detection);
  }
  const DenoiseConstraints& c = s.constraints;
  if (!c.crease_edges.empty() || !c.corners.empty()) {
    Features user = make_features(n, c.crease_edges, c.corners);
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
  choose_lambda(s);
  rep.crease_edges = feat.crease_edges.size();
  rep.crease_vertices = feat.crease_vertices.size();
  rep.corners = feat.corners.size();
  rep.seconds.features = seconds_since(t0);
  s.progress.check();
}

// The noise estimate, and lambda from it (DenoiseOptions::adaptive_lambda)
// when no lambda is given and the mesh has no creases.
void choose_lambda(DenoiseState& s) {
  const DenoiseOptions& o = s.o;
  DenoiseReport& rep = s.out.report;
  const auto [sigma, signal] = estimate_noise(s.V, s.F, s.topo, s.on_boundary);
  rep.noise_sigma = sigma;
  rep.signal_umbrella = signal;
  rep.noise_sigma_robust = estimate_noise_robust(s.V, s.F, s.topo);
  if (o.adaptive_lambda && !o.lambda && s.feat.crease_edges.empty()) {
    // lambda proportional to the signal-to-noise ratio, the Wiener filter's
    // form under white curvature (DenoiseOptions::adaptive_lambda)
    const double wiener = sigma > 0.0 ? adaptive_lambda_scale * signal / sigma : 1.0;
    rep.lambda = std::clamp(wiener * std::pow(10.0, -1.3 * (o.strength - 0.7)), 0.02, 1.0);
    rep.lambda_adaptive = true;
    // Meshes that the automatic backend solves by conjugate gradient: lambda
    // is not lowered below the strength mapping, which keeps enough weight on
    // the face rows for CG (below lambda ~0.1 the backend switches to a
    // direct factorization: 12 s instead of 2.6 s on the Stanford dragon).
    if (o.solver.backend == SolverBackend::automatic && s.n > o.solver.auto_direct_limit)
      rep.lambda = std::max(rep.lambda, lambda_for_strength(o.strength));
  }
}

// Corner, crease and user-corner flags, and the curve-row neighbours of the
// vertices a crease passes through (two crease edges; not corners, not on the
// boundary).
void classify_vertices(DenoiseState& s) {
  const int n = s.n;
  const Features& feat = s.feat;
  s.is_corner.assign(static_cast<std::size_t>(n), 0);
  s.is_crease.assign(static_cast<std::size_t>(n), 0);
  for (int v : feat.corners) s.is_corner[static_cast<std::size_t>(v)] = 1;
  s.user_corner.assign(static_cast<std::size_t>(n), 0);
  for (int v : s.constraints.corners) s.user_corner[static_cast<std::size_t>(v)] = 1;
  for (int v : feat.crease_vertices) s.is_crease[static_cast<std::size_t>(v)] = 1;
  s.curve.assign(static_cast<std::size_t>(n), {});
  for (const auto& e : feat.crease_edges) {
    s.curve[static_cast<std::size_t>(e[0])].push_back(e[1]);
    s.curve[static_cast<std::size_t>(e[1])].push_back(e[0]);
  }
  for (int v = 0; v < n; ++v) {
    auto& c = s.curve[static_cast<std::size_t>(v)];
    // curve rows only where the crease passes through (two crease edges)
    if (c.size() != 2 || s.is_corner[static_cast<std::size_t>(v)] ||
        s.on_boundary[static_cast<std::size_t>(v)])
      c.clear();
  }
}

Problem build_problem(DenoiseState& s) {
  const DenoiseOptions& o = s.o;
  const int n = s.n;
  DenoiseReport& rep = s.out.report;
  Problem p;
  p.vertex_count = n;
  p.free_components = FreeComponents::anchor;
  {
    LaplacianOptions lo;
    lo.weights = o.weights;
    lo.boundary = o.boundary == BoundaryMode::smooth ? BoundaryRows::curve : BoundaryRows::one_ring;
    LaplacianStats ls;
    SparseMatrix L = laplacian(s.V, s.F, lo, &ls);
    if (ls.uniform_fallback_rows)
      rep.warnings.push_back(std::to_string(ls.uniform_fallback_rows) +
                             " Laplacian rows fell back to uniform weights (degenerate triangles)");
    p.laplacian = s.feat.crease_edges.empty() ? std::move(L) : with_curve_rows(L, s.curve);
  }
  add_face_constraints(p, s.F, rep.lambda);
  for (int v = 0; v < n; ++v) {
    const auto i = static_cast<std::size_t>(v);
    const bool pin = !s.used[i] || (s.on_boundary[i] && o.boundary == BoundaryMode::fixed) ||
                     (s.is_corner[i] && (o.pin_corners || s.user_corner[i]));
    if (pin) {
      p.pinned.push_back(v);
      continue;
    }
    if (s.is_corner[i])
      p.vertices.push_back({v, 10.0 * rep.mu});
    else if (s.is_crease[i] && !s.on_boundary[i] && rep.mu > 0)
      p.vertices.push_back({v, rep.mu});
    else if (s.on_boundary[i] && o.boundary == BoundaryMode::smooth && o.boundary_weight > 0)
      p.vertices.push_back({v, o.boundary_weight});
  }
  if (o.crease_edge_weight > 0)
    for (const auto& e : s.feat.crease_edges) p.edges.push_back({e, o.crease_edge_weight});
  rep.pinned_vertices = p.pinned.size();
  s.pass1_pins = p.pinned;
  return p;
}

// Pass 1: the problem (classify_vertices, build_problem), factored once and
// solved for the base and every shape.
void solve_pass1(DenoiseState& s) {
  const Progress& progress = s.progress;
  DenoiseReport& rep = s.out.report;
  auto t0 = Clock::now();
  progress.report("denoise: assembly", 0.0);
  classify_vertices(s);
  Problem p = build_problem(s);

  std::vector<Targets> targets;
  targets.push_back({.reference = s.V});
  for (const auto& shape : s.shapes) targets.push_back({.reference = shape});
  Optimizer opt(std::move(p), s.o.solver);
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
  s.X.reserve(solved.size());
  for (auto& r : solved) s.X.push_back(std::move(r.positions));
  progress.check();
}

namespace {

// Filtered face normals of each shape (the base's come from feature detection
// when it filtered with the same iterations).
std::vector<Positions> guided_normals(const DenoiseState& s) {
  const DenoiseOptions& o = s.o;
  std::vector<Positions> normals(s.X.size());
  for (std::size_t k = 0; k < s.X.size(); ++k) {
    if (k == 0 && s.feat.filtered_normals.rows() == s.F.rows() &&
        s.feat.filter_iterations == o.feature_detection.normal_filter.iterations)
      normals[k] = s.feat.filtered_normals;
    else
      normals[k] = filter_face_normals(k == 0 ? s.V : s.shapes[k - 1], s.F,
                                       o.feature_detection.normal_filter);
  }
  return normals;
}

// Pass 2's problem: three edge rows per face (targets: the edges projected
// onto the filtered normal's plane), a face barycenter row of weight
// normal_guided_lambda, pass 1's pins, and crease vertices held near their
// pass-1 positions so the normal targets sharpen creases without sliding them.
Problem build_guided_problem(const DenoiseState& s) {
  const Triangles& F = s.F;
  const int n = s.n;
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
    r.weight = s.o.normal_guided_lambda;
    for (int k = 0; k < 3; ++k) r.terms.push_back({F(static_cast<Eigen::Index>(f), k), 1.0});
    q.rows.push_back(std::move(r));
  }
  // The same pins as pass 1 (unused vertices, fixed boundaries, corners), and
  // crease vertices held near their pass-1 positions so the normal targets
  // sharpen creases without sliding them.
  q.pinned = s.pass1_pins;
  for (int v = 0; v < n; ++v) {
    const auto i = static_cast<std::size_t>(v);
    if (s.is_crease[i] && !s.is_corner[i] && !s.on_boundary[i] && s.out.report.mu > 0)
      q.vertices.push_back({v, s.out.report.mu});
  }
  return q;
}

// The targets of pass 2 that do not change between re-solves: the face
// barycenter rows (each shape's input barycenters, times 3) and the pins.
std::vector<Targets> guided_targets(const DenoiseState& s, const Problem& qp) {
  const Triangles& F = s.F;
  const auto nf = static_cast<std::size_t>(F.rows());
  std::vector<Targets> t2(s.X.size());
  for (std::size_t k = 0; k < s.X.size(); ++k) {
    const Positions& src = k == 0 ? s.V : s.shapes[k - 1];
    t2[k].row_targets.resize(static_cast<Eigen::Index>(4 * nf), 3);
    for (std::size_t f = 0; f < nf; ++f)
      t2[k].row_targets.row(static_cast<Eigen::Index>(3 * nf + f)) =
          src.row(F(static_cast<Eigen::Index>(f), 0)) +
          src.row(F(static_cast<Eigen::Index>(f), 1)) + src.row(F(static_cast<Eigen::Index>(f), 2));
    t2[k].pin_targets.resize(static_cast<Eigen::Index>(qp.pinned.size()), 3);
    for (std::size_t j = 0; j < qp.pinned.size(); ++j)
      t2[k].pin_targets.row(static_cast<Eigen::Index>(j)) = src.row(qp.pinned[j]);
  }
  return t2;
}

}  // namespace

// Pass 2 (NormalGuidedMode; automatic: when creases were found): factored
// once, re-solved normal_guided_iterations times with the edge targets from the
// current positions.
void normal_guided_pass(DenoiseState& s) {
  const DenoiseOptions& o = s.o;
  const Progress& progress = s.progress;
  const Triangles& F = s.F;
  DenoiseReport& rep = s.out.report;
  std::vector<Positions>& X = s.X;
  const bool guided =
      o.normal_guided == NormalGuidedMode::on ||
      (o.normal_guided == NormalGuidedMode::automatic && !s.feat.crease_edges.empty());
  if (!(guided && o.normal_guided_iterations > 0)) return;
  rep.normal_guided = true;
  const auto t0 = Clock::now();
  progress.report("denoise: normal-guided pass", 0.0);
  const std::vector<Positions> normals = guided_normals(s);
  rep.seconds.features += seconds_since(t0);
  const auto t_asm = Clock::now();
  Optimizer opt2(build_guided_problem(s), o.solver);
  rep.normal_guided_solver = opt2.precompute(progress);
  const auto& pr = rep.normal_guided_solver;
  rep.seconds.factorization += pr.analysis_seconds + pr.factorization_seconds;
  rep.seconds.assembly += seconds_since(t_asm) - pr.analysis_seconds - pr.factorization_seconds;
  const auto t_iter = Clock::now();
  const Problem& qp = opt2.problem();
  const auto nf = static_cast<std::size_t>(F.rows());
  std::vector<Targets> t2 = guided_targets(s, qp);
  const std::vector<Positions> X1 = X;  // pass-1 results
  for (int it = 0; it < o.normal_guided_iterations; ++it) {
    for (std::size_t k = 0; k < X.size(); ++k) {
      const Positions& N = normals[k];
      Positions& T = t2[k].row_targets;
      const Positions& Xs = X[k];
#pragma omp parallel for schedule( \
    static) if (nf > static_cast <std::size_t>(detail::parallel_threshold))
      for (std::ptrdiff_t f = 0; f < static_cast<std::ptrdiff_t>(nf); ++f) {
        const Eigen::RowVector3d nrm = N.row(f);
        for (int j = 0; j < 3; ++j) {
          const Eigen::RowVector3d d = Xs.row(F(f, j)) - Xs.row(F(f, (j + 1) % 3));
          T.row(3 * f + j) = d - nrm * nrm.dot(d);
        }
      }
      t2[k].reference = Xs;  // warm start
      t2[k].vertex_targets.resize(static_cast<Eigen::Index>(qp.vertices.size()), 3);
      for (std::size_t j = 0; j < qp.vertices.size(); ++j)
        t2[k].vertex_targets.row(static_cast<Eigen::Index>(j)) = X1[k].row(qp.vertices[j].vertex);
    }
    std::vector<SolveResult> r2 = opt2.solve(t2, progress);
    for (std::size_t k = 0; k < X.size(); ++k) {
      X[k] = std::move(r2[k].positions);
      for (const auto& w : r2[k].warnings) rep.warnings.push_back("normal-guided pass: " + w);
    }
    rep.normal_guided_cg_iterations += r2.empty() ? 0 : r2[0].iterations;
    progress.report("denoise: normal-guided pass",
                    static_cast<double>(it + 1) / o.normal_guided_iterations);
    progress.check();
  }
  rep.seconds.normal_guided = seconds_since(t_iter);
}

namespace {

std::string fixed(double x, int digits = 3) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, x);
  return buf;
}

}  // namespace

/// The noise level of the distance budget: the robust estimate, raised toward
/// the method-of-moments one by at most 4x. The robust estimate is about 0 on
/// clean meshes but low on noisy sliver tessellations (0.06 edge lengths at
/// noise of 0.2 and 0.4 on CAD fans: a noisy sliver's plane is itself noise);
/// the moments' is right on noisy meshes but reads creases and curvature of
/// clean ones as noise.
double budget_sigma(const DenoiseReport& rep) {
  return std::max(rep.noise_sigma_robust, std::min(rep.noise_sigma, 4.0 * rep.noise_sigma_robust));
}

/// Limits the tangential part of every moved vertex's displacement to the
/// noise level: free vertices keep the component along their normal
/// (area-weighted, of the solved positions), crease vertices with a curve row
/// the component across their crease (the solved crease's direction), plus at
/// most tangential_limit times budget_sigma of the rest; corners, pinned and boundary vertices keep
/// theirs. Noise along the normals needs no tangential
/// motion; the uniform Laplacian's tangential slide on irregular meshes is
/// error (vertices drift from their true places, textures swim).
void remove_tangential_drift(DenoiseState& s) {
  const Triangles& F = s.F;
  const DenoiseReport& rep = s.out.report;
  // tangential motion up to tangential_limit noise levels (budget_sigma)
  // stays (DenoiseOptions::tangential_limit); beyond it, it is drift
  const double keep =
      s.o.tangential_limit *
      std::max(rep.noise_sigma_robust, std::min(rep.noise_sigma, 4.0 * rep.noise_sigma_robust));
  auto limit = [keep](const Eigen::RowVector3d& t) -> Eigen::RowVector3d {
    const double len = t.norm();
    return len > keep ? Eigen::RowVector3d(t * (keep / len)) : t;
  };
  auto project = [&](const Positions& V0, Positions& X) {
    Positions N = Positions::Zero(X.rows(), 3);
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      const Eigen::RowVector3d n =
          (X.row(F(f, 1)) - X.row(F(f, 0))).cross(X.row(F(f, 2)) - X.row(F(f, 0)));
      for (int k = 0; k < 3; ++k) N.row(F(f, k)) += n;
    }
    for (int v = 0; v < s.n; ++v) {
      const auto i = static_cast<std::size_t>(v);
      if (s.is_corner[i] || s.on_boundary[i] || !s.used[i]) continue;
      const Eigen::RowVector3d d = X.row(v) - V0.row(v);
      const auto& c = s.curve[i];
      if (s.is_crease[i]) {
        if (c.size() != 2) continue;
        Eigen::RowVector3d t = X.row(c[0]) - X.row(c[1]);
        if (!(t.norm() > 0.0)) continue;
        t.normalize();
        X.row(v) = V0.row(v) + d - t * t.dot(d) + limit(t * t.dot(d));
        continue;
      }
      const double len = N.row(v).norm();
      if (!(len > 0.0)) continue;
      const Eigen::RowVector3d n = N.row(v) / len;
      X.row(v) = V0.row(v) + n * n.dot(d) + limit(d - n * n.dot(d));
    }
  };
  project(s.V, s.out.positions);
  for (std::size_t k = 0; k < s.out.shapes.size(); ++k) project(s.shapes[k], s.out.shapes[k]);
}

void guard_result(DenoiseState& s) {
  const DenoiseOptions& o = s.o;
  DenoiseResult& out = s.out;
  DenoiseReport& rep = out.report;
  GuardOptions g;
  g.folds = o.fold_guard;
  rep.budget = o.noise_budget > 0.0 || o.max_move > 0.0;
  rep.budget_sigma = budget_sigma(rep);
  const double noise_bound = o.noise_budget > 0.0 ? o.noise_budget * rep.budget_sigma : INFINITY;
  // max_move: a millionth inside, so that the rounding of float32 outputs
  // (glTF) still measures within it
  const double diagonal_bound =
      o.max_move > 0.0 && s.V.rows() > 0
          ? (1.0 - 1e-6) * o.max_move * (s.V.colwise().maxCoeff() - s.V.colwise().minCoeff()).norm()
          : INFINITY;
  rep.diagonal_budget = diagonal_bound < noise_bound;
  if (rep.budget) {
    rep.displacement_budget = std::min(noise_bound, diagonal_bound);
    g.max_displacement = rep.displacement_budget;
  }
  std::vector<std::pair<const Positions*, Positions*>> shapes;
  for (std::size_t k = 0; k < out.shapes.size(); ++k)
    shapes.emplace_back(&s.shapes[k], &out.shapes[k]);
  const GuardReport gr = guard_positions(s.V, out.positions, s.F, g, shapes);
  rep.folds_unguarded = gr.folded_before;
  rep.folds = gr.folded_after;
  rep.budget_limited = gr.budget_limited;
  rep.fold_limited = gr.fold_limited;
  rep.limited_vertices = gr.limited;
  rep.max_displacement_unguarded = gr.max_displacement_before;
  if (gr.limited == 0) return;
  const double e = rep.mean_edge_length > 0 ? rep.mean_edge_length : 1.0;
  std::string w = "do-no-harm guard limited " + std::to_string(gr.limited) + " of " +
                  std::to_string(s.n) + " vertices (largest move " +
                  fixed(gr.max_displacement_after / e) + " instead of " +
                  fixed(gr.max_displacement_before / e) + " mean edge lengths)";
  if (gr.budget_limited && rep.diagonal_budget)
    w += "; distance budget max_move " + fixed(100.0 * o.max_move) +
         " % of the diagonal = " + fixed(rep.displacement_budget / e) + " mean edge lengths (" +
         fixed(o.noise_budget) + " x estimated noise " + fixed(budget_sigma(rep) / e) +
         " would allow " + fixed(o.noise_budget * budget_sigma(rep) / e) +
         "): " + std::to_string(gr.budget_limited) + " vertices";
  else if (gr.budget_limited)
    w += "; distance budget " + fixed(o.noise_budget) + " x estimated noise " +
         fixed(budget_sigma(rep) / e) + " = " + fixed(rep.displacement_budget / e) +
         " mean edge lengths: " + std::to_string(gr.budget_limited) + " vertices" +
         (budget_sigma(rep) <= 1e-9 * e ? " (the input looks noise-free)" : "");
  if (gr.fold_limited)
    w += "; fold guard: " + std::to_string(gr.fold_limited) + " vertices, the solve folded " +
         std::to_string(gr.folded_before) + " triangles";
  rep.warnings.push_back(std::move(w));
}

// The solved positions into the result; closed meshes get their volume back
// (preserve_volume: a common offset along the normals of the non-pinned
// vertices, each shape to its own input volume); the displacement measures.
void write_back(DenoiseState& s) {
  const Positions& V = s.V;
  const Triangles& F = s.F;
  const int n = s.n;
  DenoiseResult& out = s.out;
  DenoiseReport& rep = out.report;
  out.positions = std::move(s.X[0]);
  for (std::size_t k = 0; k < s.shapes.size(); ++k) out.shapes[k] = std::move(s.X[k + 1]);
  if (rep.closed && s.o.preserve_volume && rep.volume_before != 0.0) {
    std::vector<char> movable(static_cast<std::size_t>(n), 1);
    for (int v : s.pass1_pins) movable[static_cast<std::size_t>(v)] = 0;
    const double before = signed_volume(out.positions, F);
    rep.volume_uncorrected = before;
    rep.volume_offset = restore_volume(out.positions, F, movable, rep.volume_before);
    // Shapes (morph targets) keep their own input volumes the same way.
    for (std::size_t k = 0; k < out.shapes.size(); ++k)
      restore_volume(out.shapes[k], F, movable, signed_volume(s.shapes[k], F));
  }
  if (s.o.normal_displacement) remove_tangential_drift(s);
  guard_result(s);
  if (rep.closed) rep.volume_after = signed_volume(out.positions, F);
  double sum = 0.0;
  for (int v = 0; v < n; ++v) {
    const double d = (out.positions.row(v) - V.row(v)).norm();
    sum += d;
    rep.max_displacement = std::max(rep.max_displacement, d);
  }
  rep.mean_displacement = sum / n;
  out.features = std::move(s.feat);
  rep.seconds.total = seconds_since(s.t_total);
}

}  // namespace fairmesh::detail
