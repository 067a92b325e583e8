// Cage fitting: closest-point targets alternated with one factored
// least-squares solve in the cage positions.

#include "fairmesh/cage_fitting.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "cage_fitting_internal.hpp"
#include "fairmesh/closest_point.hpp"
#include "fairmesh/error.hpp"
#include "fairmesh/laplacian.hpp"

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
  const std::string who = cage.name.empty() ? std::string("cage") : "cage '" + cage.name + "'";
  const auto ncage = static_cast<Eigen::Index>(cage.vertex_count());
  if (r.S.cols() != ncage || r.cage_edges.empty())
    throw InvalidArgument(who + ": the refinement does not belong to this cage");
  if (options.iterations < 1)
    throw InvalidArgument(who + ": cage fitting needs at least one iteration");
  // The refined surface does not see every cage mode (Catmull-Clark maps the
  // checkerboard of a cube to zero), so the regulariser is what makes the
  // problem well posed.
  if (!std::isfinite(options.smoothness) || options.smoothness <= 0.0)
    throw InvalidArgument(who + ": cage fitting smoothness must be finite and > 0");
  if (!(options.tolerance >= 0.0))
    throw InvalidArgument(who + ": cage fitting tolerance must be >= 0");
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

  CageFitResult res;
  if (const std::size_t nm = nonmanifold_edges(cage); nm > 0)
    res.warnings.push_back(who + ": " + std::to_string(nm) +
                           " non-manifold edge(s) (more than two faces): the fitted surface "
                           "keeps them as sharp creases");
  const bool limit = options.fit_limit && r.limit_S.rows() == r.S.rows();
  if (options.fit_limit && !limit)
    res.warnings.push_back(who + ": no limit stencils; fitting the refined positions");
  const SparseMatrix& M = limit ? r.limit_S : r.S;
  const auto nfine = M.rows();

  std::vector<std::array<int, 2>> edges(r.cage_edges.size());
  for (std::size_t e = 0; e < r.cage_edges.size(); ++e)
    edges[e] = {static_cast<int>(r.cage_edges[e][0]), static_cast<int>(r.cage_edges[e][1])};
  Problem p;
  p.vertex_count = static_cast<int>(ncage);
  p.laplacian = uniform_laplacian(static_cast<int>(ncage), edges);
  p.laplacian_weights = Eigen::VectorXd::Constant(ncage, options.smoothness);
  p.rows.resize(static_cast<std::size_t>(nfine));
  for (Eigen::Index i = 0; i < nfine; ++i) {
    auto& row = p.rows[static_cast<std::size_t>(i)];
    for (SparseMatrix::InnerIterator it(M, i); it; ++it)
      row.terms.emplace_back(static_cast<int>(it.col()), it.value());
  }
  const Positions delta =
      options.keep_cage_shape ? Positions(p.laplacian * cage.positions) : Positions();
  Optimizer optimizer(std::move(p), options.solver);

  progress.report("fit cage: closest-point tree", 0.0);
  const ClosestPointTree tree(V, F);
  const double diag = tree.bounds().diagonal().norm();
  const double reach = std::isfinite(options.max_distance)
                           ? options.max_distance * diag
                           : std::numeric_limits<double>::infinity();
  ClosestPointQueryOptions qo;
  qo.threads = options.solver.threads;

  Positions P = cage.positions;
  Positions fine = M * P;
  Positions targets(nfine, 3);
  auto measure = [&] {
    const std::vector<ClosestPoint> cp = tree.closest_batch(fine, qo);
    double sq = 0, mx = 0;
    res.ignored_rows = 0;
    for (Eigen::Index i = 0; i < nfine; ++i) {
      const ClosestPoint& c = cp[static_cast<std::size_t>(i)];
      const double d = c.distance();
      sq += d * d;
      mx = std::max(mx, d);
      if (c.found() && d <= reach) {
        targets.row(i) = c.point.transpose();
      } else {
        targets.row(i) = fine.row(i);  // held where it is this iteration
        ++res.ignored_rows;
      }
    }
    res.rms_distance.push_back(std::sqrt(sq / static_cast<double>(nfine)));
    res.max_distance.push_back(mx);
  };
  measure();
  res.precompute = optimizer.precompute(progress);
  for (int it = 0; it < options.iterations; ++it) {
    progress.check();
    progress.report("fit cage", static_cast<double>(it) / options.iterations);
    Targets t;
    t.reference = P;
    t.row_targets = targets;
    if (options.keep_cage_shape) t.laplacian_targets = delta;
    SolveResult s = optimizer.solve(t, progress);
    const double move = std::sqrt((s.positions - P).squaredNorm() / static_cast<double>(ncage));
    P = std::move(s.positions);
    fine = M * P;
    ++res.iterations;
    measure();
    if (move <= options.tolerance * diag) {
      res.converged = true;
      break;
    }
  }
  res.cage_positions = std::move(P);
  res.fine_positions = std::move(fine);
  return res;
}

}  // namespace fairmesh
