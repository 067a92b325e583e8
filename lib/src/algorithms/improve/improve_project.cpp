// improve(), step 3: the global solve and the projection of its result, free
// vertices onto the surface and curve vertices onto the input's curve polylines.

#include <algorithm>
#include <limits>
#include <utility>

#include "algorithms/improve/improve_steps.hpp"

namespace fairmesh::improve_steps {

Eigen::Vector3d onto_curve(const Positions& V, const std::vector<std::vector<int>>& curve, int i,
                           const Eigen::Vector3d& p) {
  Eigen::Vector3d best = p;
  double best_d2 = std::numeric_limits<double>::infinity();
  std::vector<int> frontier{i}, seen{i};
  for (int depth = 0; depth < 4 && !frontier.empty(); ++depth) {
    std::vector<int> next;
    for (int a : frontier)
      for (int b : curve[static_cast<std::size_t>(a)]) {
        const Eigen::Vector3d q = closest_on_segment(p, V.row(a).transpose(), V.row(b).transpose());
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
}

void ImproveState::project(Positions& Y) {
  const auto tp = Clock::now();
  double worst = 0;
  Positions P(static_cast<Eigen::Index>(free_ids.size()), 3);
  for (std::size_t k = 0; k < free_ids.size(); ++k)
    P.row(static_cast<Eigen::Index>(k)) = Y.row(free_ids[k]);
  const auto hits = surface->tree().closest_batch(P, {.threads = options.solver.threads});
  for (std::size_t k = 0; k < free_ids.size(); ++k)
    if (hits[k].found()) {
      Y.row(free_ids[k]) = hits[k].point.transpose();
      worst = std::max(worst, hits[k].distance());
    }
  // Curve vertices: onto the input's curve polylines near their input position.
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (features.kind[u] != VertexKind::curve) continue;
    const Eigen::Vector3d p = Y.row(i).transpose();
    const Eigen::Vector3d best = onto_curve(V, features.curve, i, p);
    Y.row(i) = best.transpose();
    worst = std::max(worst, (best - p).norm());
  }
  report.projection_seconds += seconds_since(tp);
  report.projection_distance_max = worst;
}

Positions ImproveState::solve() {
  SolveResult s = optimizer.solve(targets, inner);
  report.residual = s.residual;
  report.solve_seconds += s.solve_seconds + s.rhs_seconds;
  for (auto& w : s.warnings) report.warnings.push_back(std::move(w));
  return std::move(s.positions);
}

Positions ImproveState::solve_and_project() {
  Positions Y = solve();
  if (options.projection == Projection::none) return Y;
  progress.report("improve: projection", 0.0);
  project(Y);
  if (options.projection == Projection::project_and_resolve) {
    const std::vector<int>& constrained = op.constrained;
    Positions T(static_cast<Eigen::Index>(constrained.size()), 3);
    for (std::size_t k = 0; k < constrained.size(); ++k)
      T.row(static_cast<Eigen::Index>(k)) = Y.row(constrained[k]);
    targets.vertex_targets = T;
    Y = solve();
    targets.vertex_targets.resize(0, 3);
    project(Y);
  }
  return Y;
}

std::size_t ImproveState::raise_weights(const std::vector<bool>& raise) {
  std::size_t count = 0;
  for (auto& c : op.problem.vertices)
    if (raise[static_cast<std::size_t>(c.vertex)]) {
      c.weight *= options.repair_factor;
      ++count;
    }
  if (count) optimizer.update_weights(op.problem, inner);
  return count;
}

double ImproveState::measure(const Positions& P, double bound, std::vector<bool>* mark,
                             bool all_corners, bool exact) {
  const auto tp = Clock::now();
  const double worst = error->measure(P, bound, mark, all_corners, exact);
  report.projection_seconds += seconds_since(tp);
  return worst;
}

}  // namespace fairmesh::improve_steps
