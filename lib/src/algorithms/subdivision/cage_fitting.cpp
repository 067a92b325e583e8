// Cage fitting: closest-point targets alternated with one factored
// least-squares solve in the cage positions.

#include "fairmesh/algorithms/cage_fitting.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <optional>
#include <utility>

#include "algorithms/subdivision/cage_fitting_internal.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/solve/laplacian.hpp"

namespace fairmesh {

namespace {

// The first row of X with a non-finite coordinate, or -1.
Eigen::Index first_non_finite(const Positions& X) {
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    if (!X.row(i).allFinite()) return i;
  return -1;
}

// Undirected cage edges used by more than two faces (OpenSubdiv keeps them as
// infinitely sharp creases; the fitted surface is not smooth across them).
std::size_t nonmanifold_edges(const Cage& cage) {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> e;
  e.reserve(cage.face_indices.size());
  std::size_t c = 0;
  for (std::uint32_t n : cage.face_sizes) {
    for (std::uint32_t k = 0; k < n; ++k) {
      const std::uint32_t a = cage.face_indices[c + k], b = cage.face_indices[c + (k + 1) % n];
      e.emplace_back(std::min(a, b), std::max(a, b));
    }
    c += n;
  }
  std::sort(e.begin(), e.end());
  std::size_t count = 0;
  for (std::size_t i = 0; i < e.size();) {
    std::size_t j = i;
    while (j < e.size() && e[j] == e[i]) ++j;
    if (j - i > 2) ++count;
    i = j;
  }
  return count;
}

}  // namespace

double detail::target_area(const Positions& V, const Triangles& F) {
  double area = 0.0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  return area;
}

CageFitResult fit_cage(const Cage& cage, const SubdivisionResult& r, const Positions& V,
                       const Triangles& F, const CageFitOptions& options,
                       const Progress& progress) {
  return fit_cage(cage, r, r, V, F, options, progress);
}

detail::TargetSamples detail::target_samples(const Positions& V, const Triangles& F,
                                             std::size_t max_samples) {
  std::vector<double> vertex_area(static_cast<std::size_t>(V.rows()), 0.0);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const double third = (b - a).cross(c - a).norm() / 6.0;
    for (int k = 0; k < 3; ++k) vertex_area[static_cast<std::size_t>(F(f, k))] += third;
  }
  std::vector<Eigen::Index> used;
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (vertex_area[static_cast<std::size_t>(i)] > 0.0) used.push_back(i);
  const std::size_t stride = max_samples > 0 && used.size() > max_samples
                                 ? (used.size() + max_samples - 1) / max_samples
                                 : 1;
  TargetSamples out;
  Positions& samples = out.points;
  samples.resize((static_cast<Eigen::Index>(used.size()) + static_cast<Eigen::Index>(stride) - 1) /
                     static_cast<Eigen::Index>(stride),
                 3);
  Eigen::VectorXd& sample_weight = out.weights;
  sample_weight.resize(samples.rows());
  for (Eigen::Index j = 0; j < samples.rows(); ++j) {
    const Eigen::Index vi = used[static_cast<std::size_t>(j) * stride];
    samples.row(j) = V.row(vi);
    sample_weight[j] = vertex_area[static_cast<std::size_t>(vi)];
  }
  sample_weight /= sample_weight.sum();
  return out;
}

namespace {

using Clock = std::chrono::steady_clock;
using ColMatrix = Eigen::SparseMatrix<double>;

double seconds(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The options, the refinement and the target, checked before anything is built.
void check_fit_inputs(const std::string& who, const Cage& cage, const SubdivisionResult& r,
                      const SubdivisionResult& surface, const Positions& V, const Triangles& F,
                      const CageFitOptions& options) {
  const auto ncage = static_cast<Eigen::Index>(cage.vertex_count());
  if (r.S.cols() != ncage || r.cage_edges.empty())
    throw InvalidArgument(who + ": the refinement does not belong to this cage");
  if (surface.S.cols() != ncage || surface.cage_edges.size() != r.cage_edges.size())
    throw InvalidArgument(who + ": the surface refinement does not belong to this cage");
  if (options.iterations < 1)
    throw InvalidArgument(who + ": cage fitting needs at least one iteration");
  // The refined surface does not see every cage mode (Catmull-Clark maps the
  // checkerboard of a cube to zero), so the regulariser is what makes the
  // problem well posed.
  if (!std::isfinite(options.smoothness) || options.smoothness <= 0.0)
    throw InvalidArgument(who + ": cage fitting smoothness must be finite and > 0");
  if (!(options.tolerance >= 0.0))
    throw InvalidArgument(who + ": cage fitting tolerance must be >= 0");
  if (!std::isfinite(options.target_weight) || options.target_weight <= 0.0)
    throw InvalidArgument(who + ": cage fitting target weight must be finite and > 0");
  if (!(options.max_distance > 0.0))
    throw InvalidArgument(who + ": cage fitting max distance must be > 0");
  if (V.rows() == 0 || F.rows() == 0)
    throw InvalidArgument(who + ": the fitting target has no triangles");
  if (const Eigen::Index i = first_non_finite(V); i >= 0)
    throw InvalidArgument(who + ": fitting target vertex " + std::to_string(i) +
                          " has a non-finite coordinate");
  if (F.minCoeff() < 0 || F.maxCoeff() >= V.rows())
    throw InvalidArgument(who + ": a fitting target face refers to a vertex outside 0.." +
                          std::to_string(V.rows() - 1));
  if (detail::target_area(V, F) <= 0.0)
    throw InvalidArgument(who + ": the fitting target has zero area (degenerate triangles only)");
  if (const Eigen::Index i = first_non_finite(cage.positions); i >= 0)
    throw InvalidArgument(who + ": cage vertex " + std::to_string(i) +
                          " has a non-finite coordinate");
}

// The surface refinement's triangles as a #T by 3 matrix over the rows of MS.
Triangles surface_triangles(const std::string& who, const SubdivisionResult& surface,
                            const SparseMatrix& MS) {
  if (surface.triangles.empty() || surface.triangles.size() % 3 != 0 ||
      *std::max_element(surface.triangles.begin(), surface.triangles.end()) >= MS.rows())
    throw InvalidArgument(who + ": the surface refinement has no triangles over its vertices");
  Triangles FT(static_cast<Eigen::Index>(surface.triangles.size() / 3), 3);
  for (Eigen::Index i = 0; i < FT.rows(); ++i)
    for (int k = 0; k < 3; ++k)
      FT(i, k) = static_cast<int>(surface.triangles[static_cast<std::size_t>(3 * i + k)]);
  return FT;
}

// The one-sided least-squares problem: the Laplacian regulariser (weight
// smoothness) and, one-sided only, one row of M per fine vertex with weight sqrt(u).
Problem fit_problem(const SubdivisionResult& r, const SparseMatrix& M, Eigen::Index ncage,
                    const CageFitOptions& options, double u) {
  std::vector<std::array<int, 2>> edges(r.cage_edges.size());
  for (std::size_t e = 0; e < r.cage_edges.size(); ++e)
    edges[e] = {static_cast<int>(r.cage_edges[e][0]), static_cast<int>(r.cage_edges[e][1])};
  Problem p;
  p.vertex_count = static_cast<int>(ncage);
  p.laplacian = uniform_laplacian(static_cast<int>(ncage), edges);
  p.laplacian_weights = Eigen::VectorXd::Constant(ncage, options.smoothness);
  p.rows.resize(options.two_sided ? 0 : static_cast<std::size_t>(M.rows()));
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(p.rows.size()); ++i) {
    auto& row = p.rows[static_cast<std::size_t>(i)];
    row.weight = std::sqrt(u);
    for (SparseMatrix::InnerIterator it(M, i); it; ++it)
      row.terms.emplace_back(static_cast<int>(it.col()), it.value());
  }
  return p;
}

// What the iterations of fit_cage share: the operators, the target and the
// current cage with its correspondences in both directions.
struct FitState {
  FitState(const CageFitOptions& o, const SparseMatrix& fitted, const SparseMatrix& surface)
      : options(o), M(fitted), MS(surface) {}

  const CageFitOptions& options;
  const SparseMatrix& M;   // cage -> fitted fine vertices
  const SparseMatrix& MS;  // cage -> the surface refinement's vertices
  Triangles FT;            // the surface refinement's triangles
  detail::TargetSamples samples;
  Eigen::Index nfine = 0;
  // u, v: weights (squared) of the fit -> target and target -> fit rows
  double u = 1.0, v = 0.0;
  SparseMatrix L;
  Positions delta;  // L times the input cage (keep_cage_shape)
  const ClosestPointTree* tree = nullptr;
  double reach = 0.0;
  ClosestPointQueryOptions qo;

  Positions P, fine, dense_fit;      // the cage, M P and MS P
  Positions targets;                 // per fine vertex: its target of the next solve
  std::vector<ClosestPoint> on_fit;  // per target sample: its closest point on the fit
  std::vector<std::array<int, 3>> on_fit_corners;
};

// Both directions at the current P: the targets of the next solve, the
// distances and the objective (the energy with these optimal correspondences).
void measure(FitState& s, CageFitResult& res) {
  auto t0 = Clock::now();
  const ClosestPointTree fine_tree(s.dense_fit, s.FT);
  res.tree_seconds += seconds(t0);
  t0 = Clock::now();
  const std::vector<ClosestPoint> cp = s.tree->closest_batch(s.fine, s.qo);
  s.on_fit = fine_tree.closest_batch(s.samples.points, s.qo);
  res.query_seconds += seconds(t0);
  double sq = 0, mx = 0, used_sq = 0;
  res.ignored_rows = 0;
  for (Eigen::Index i = 0; i < s.nfine; ++i) {
    const ClosestPoint& c = cp[static_cast<std::size_t>(i)];
    const double d = c.distance();
    sq += d * d;
    mx = std::max(mx, d);
    if (c.found() && d <= s.reach) {
      s.targets.row(i) = c.point.transpose();
      used_sq += d * d;
    } else {
      s.targets.row(i) = s.fine.row(i);  // held where it is this iteration
      ++res.ignored_rows;
    }
  }
  res.rms_distance.push_back(std::sqrt(sq / static_cast<double>(s.nfine)));
  res.max_distance.push_back(mx);
  double tsq = 0, tmx = 0, tused_sq = 0;
  res.ignored_target_samples = 0;
  s.on_fit_corners.resize(s.on_fit.size());
  for (std::size_t j = 0; j < s.on_fit.size(); ++j) {
    const double d2 = s.on_fit[j].squared_distance;
    const double w = s.samples.weights[static_cast<Eigen::Index>(j)];
    tsq += w * d2;
    tmx = std::max(tmx, std::sqrt(d2));
    s.on_fit_corners[j] = fine_tree.face_vertices(s.on_fit[j].face);
    if (s.on_fit[j].found() && std::sqrt(d2) <= s.reach)
      tused_sq += w * d2;
    else
      ++res.ignored_target_samples;
  }
  res.target_rms_distance.push_back(std::sqrt(tsq));
  res.target_max_distance.push_back(tmx);
  Positions lap = s.L * s.P;
  if (s.options.keep_cage_shape) lap -= s.delta;
  const double reg = s.options.smoothness * s.options.smoothness * lap.squaredNorm();
  res.objective.push_back(s.u * used_sq / static_cast<double>(s.nfine) + s.v * tused_sq +
                          reg / static_cast<double>(s.nfine));
}

// two-sided: the step-independent part of the normal equations,
// u M^T M + alpha^2 L^T L (column-major copies for the sparse products)
struct TwoSidedSystem {
  double alpha2 = 0.0;
  ColMatrix Mc, MSc, Lc, fixed_normal;
};

TwoSidedSystem two_sided_system(const FitState& s) {
  TwoSidedSystem t;
  t.alpha2 = s.options.smoothness * s.options.smoothness;
  t.Mc = s.M;
  t.MSc = s.MS;
  t.Lc = s.L;
  t.fixed_normal =
      s.u * ColMatrix(t.Mc.transpose() * t.Mc) + t.alpha2 * ColMatrix(t.Lc.transpose() * t.Lc);
  return t;
}

// One two-sided step: the new cage positions.
Positions two_sided_step(const std::string& who, const FitState& s, const TwoSidedSystem& t,
                         CageFitResult& res, const Progress& progress) {
  // the target -> fit rows of this step: sample j's closest surface point
  // sum_k b_k (MS P)_{c_k}, pulled to s_j with weight v #fine w_j. Their normal
  // equations go through the surface vertices, MS^T (B^T W B) MS and
  // MS^T (B^T W s), so the #cage-sized system is assembled from sparse
  // products and factored directly.
  std::vector<Eigen::Triplet<double>> gram;
  gram.reserve(9 * s.on_fit.size());
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(s.MS.rows(), 3);
  for (std::size_t j = 0; j < s.on_fit.size(); ++j) {
    if (!s.on_fit[j].found() || s.on_fit[j].distance() > s.reach) continue;
    const double w =
        s.v * static_cast<double>(s.nfine) * s.samples.weights[static_cast<Eigen::Index>(j)];
    const auto& c = s.on_fit_corners[j];
    const Eigen::Vector3d& b = s.on_fit[j].barycentric;
    for (int x = 0; x < 3; ++x) {
      h.row(c[static_cast<std::size_t>(x)]) +=
          w * b[x] * s.samples.points.row(static_cast<Eigen::Index>(j));
      for (int y = 0; y < 3; ++y)
        gram.emplace_back(c[static_cast<std::size_t>(x)], c[static_cast<std::size_t>(y)],
                          w * b[x] * b[y]);
    }
  }
  ColMatrix G(s.MS.rows(), s.MS.rows());
  G.setFromTriplets(gram.begin(), gram.end());
  const ColMatrix N = t.fixed_normal + ColMatrix(t.MSc.transpose() * G * t.MSc);
  Eigen::MatrixXd rhs = s.u * (t.Mc.transpose() * s.targets) + t.MSc.transpose() * h;
  if (s.options.keep_cage_shape) rhs += t.alpha2 * (t.Lc.transpose() * s.delta);
  // CHOLMOD whatever SolverOptions::backend says (supernodal with BLAS when it pays:
  // larger cages give dense-ish factors); a new symbolic analysis per step, the
  // pattern changes
  SolverOptions direct = s.options.solver;
  direct.backend = SolverBackend::cholmod;
  Eigen::MatrixXd X = s.P;
  const PrecomputeReport step = solve_normal_equations(N, rhs, X, direct, progress);
  if (!X.allFinite())
    throw SolverError(who + ": the two-sided fitting solve gave non-finite positions");
  res.precompute.backend = step.backend;
  res.precompute.nnz_factor = step.nnz_factor;
  res.precompute.supernodal = step.supernodal;
  res.precompute.unknowns = static_cast<int>(s.P.rows());
  res.precompute.rows = static_cast<std::size_t>(s.nfine) + gram.size() / 9;
  res.precompute.nnz_system = static_cast<std::size_t>(N.nonZeros());
  return X;
}

}  // namespace

CageFitResult fit_cage(const Cage& cage, const SubdivisionResult& r,
                       const SubdivisionResult& surface, const Positions& V, const Triangles& F,
                       const CageFitOptions& options, const Progress& progress) {
  const std::string who = cage.name.empty() ? std::string("cage") : "cage '" + cage.name + "'";
  const auto ncage = static_cast<Eigen::Index>(cage.vertex_count());
  check_fit_inputs(who, cage, r, surface, V, F, options);

  CageFitResult res;
  if (const std::size_t nm = nonmanifold_edges(cage); nm > 0)
    res.warnings.push_back(who + ": " + std::to_string(nm) +
                           " non-manifold edge(s) (more than two faces): the fitted surface "
                           "keeps them as sharp creases");
  const bool limit = options.fit_limit && r.limit_S.rows() == r.S.rows();
  if (options.fit_limit && !limit)
    res.warnings.push_back(who + ": no limit stencils; fitting the refined positions");
  // the triangle surface the target samples are measured against and pulled to
  const bool surface_limit = limit && surface.limit_S.rows() == surface.S.rows();
  if (limit && !surface_limit)
    res.warnings.push_back(who +
                           ": no limit stencils in the surface refinement; the target "
                           "samples are measured against its refined positions");
  FitState s(options, limit ? r.limit_S : r.S, surface_limit ? surface.limit_S : surface.S);
  s.nfine = s.M.rows();
  s.FT = surface_triangles(who, surface, s.MS);

  const bool two_sided = options.two_sided;
  res.two_sided = two_sided;
  const double beta = options.target_weight;
  s.u = two_sided ? 1.0 / (1.0 + beta) : 1.0;
  s.v = two_sided ? beta / (1.0 + beta) : 0.0;
  s.samples = detail::target_samples(V, F, options.max_target_samples);
  res.target_samples = static_cast<std::size_t>(s.samples.points.rows());

  const Problem p = fit_problem(r, s.M, ncage, options, s.u);
  if (options.keep_cage_shape) s.delta = Positions(p.laplacian * cage.positions);
  s.L = p.laplacian;
  // one-sided: the system never changes, one factorization (the Optimizer,
  // SolverOptions honoured); two-sided: a new system per step, see two_sided_step
  std::optional<Optimizer> fixed;
  if (!two_sided) fixed.emplace(p, options.solver);
  TwoSidedSystem sys;
  if (two_sided) sys = two_sided_system(s);

  progress.report("fit cage: closest-point tree", 0.0);
  const ClosestPointTree tree(V, F);
  const double diag = tree.bounds().diagonal().norm();
  s.tree = &tree;
  s.reach = std::isfinite(options.max_distance) ? options.max_distance * diag
                                                : std::numeric_limits<double>::infinity();
  s.qo.threads = options.solver.threads;

  s.P = cage.positions;
  s.fine = s.M * s.P;
  s.dense_fit = s.MS * s.P;
  s.targets.resize(s.nfine, 3);
  measure(s, res);
  if (fixed) {
    const auto t0 = Clock::now();
    res.precompute = fixed->precompute(progress);
    res.solve_seconds += seconds(t0);
  }
  for (int it = 0; it < options.iterations; ++it) {
    progress.check();
    progress.report("fit cage", static_cast<double>(it) / options.iterations);
    const auto t0 = Clock::now();
    Positions next;
    if (fixed) {
      Targets t;
      t.reference = s.P;
      t.row_targets = s.targets;
      if (options.keep_cage_shape) t.laplacian_targets = s.delta;
      next = fixed->solve(t, progress).positions;
    } else {
      next = two_sided_step(who, s, sys, res, progress);
    }
    res.solve_seconds += seconds(t0);
    const double move = std::sqrt((next - s.P).squaredNorm() / static_cast<double>(ncage));
    s.P = std::move(next);
    s.fine = s.M * s.P;
    s.dense_fit = s.MS * s.P;
    ++res.iterations;
    measure(s, res);
    if (move <= options.tolerance * diag) {
      res.converged = true;
      break;
    }
  }
  res.cage_positions = std::move(s.P);
  res.fine_positions = std::move(s.fine);
  return res;
}

}  // namespace fairmesh
