// improve() on positions and triangles: the options check, the reference
// surface and the order of the steps (improve_steps.hpp).

#include "fairmesh/algorithms/improve.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <utility>

#include "algorithms/improve/improve_steps.hpp"
#include "fairmesh/algorithms/guard.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/closest_point.hpp"

namespace fairmesh {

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

namespace improve_steps {

ImproveState::ImproveState(const Positions& V, const Triangles& F, const ImproveOptions& options,
                           const ReferenceSurface* reference, const Progress& progress,
                           ImproveReport& report, Classification features, Operator op)
    : V(V),
      F(F),
      options(options),
      reference(reference),
      progress(progress),
      report(report),
      n(static_cast<int>(V.rows())),
      features(std::move(features)),
      op(std::move(op)),
      optimizer(this->op.problem, options.solver),
      inner(progress),
      checks(V, F, this->features.face_normals, options) {
  report.solver = optimizer.precompute(inner);
  targets.reference = V;
  targets.laplacian_targets = this->op.delta;
  // the projection surface: the reference, or the input itself
  surface = reference;
  if (options.projection != Projection::none && !surface) {
    own_surface = std::make_unique<ReferenceSurface>(V, F);
    surface = own_surface.get();
  }
  for (int i = 0; i < n; ++i)
    if (this->features.kind[static_cast<std::size_t>(i)] == VertexKind::free) free_ids.push_back(i);
  if (surface) error = std::make_unique<ErrorMeasure>(*surface, F, n, options.solver.threads);
}

namespace {

void check_arguments(const Positions& V, const Triangles& F,
                     const ImproveConstraints& constraints) {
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
}

}  // namespace

}  // namespace improve_steps

namespace {

// The fold guard (guard.hpp) after repair and polish: a safety net, normally
// idle (the repair rounds restore the vertices of flipped faces).
void final_guard(const Positions& V, const Triangles& F, const ImproveOptions& options,
                 ImproveResult& result) {
  GuardOptions g;
  g.max_normal_change = options.max_normal_change;
  const GuardReport gr = guard_positions(V, result.V, F, g);
  ImproveReport& report = result.report;
  report.folds_unguarded = gr.folded_before;
  report.folds = gr.folded_after;
  report.guard_limited = gr.limited;
  if (gr.limited)
    report.warnings.push_back("fold guard: " + std::to_string(gr.limited) +
                              " vertices blended back toward their input positions (" +
                              std::to_string(gr.folded_before) + " triangles turned over)");
}

}  // namespace

ImproveResult improve(const Positions& V, const Triangles& F, const ImproveOptions& options,
                      const ImproveConstraints& constraints, const ReferenceSurface* reference,
                      const Progress& progress) {
  using namespace improve_steps;
  validate(options);
  const auto t0 = Clock::now();
  check_arguments(V, F, constraints);
  ImproveResult result;
  ImproveReport& report = result.report;
  report.vertices = static_cast<std::size_t>(V.rows());
  report.faces = static_cast<std::size_t>(F.rows());
  result.V = V;
  if (V.rows() == 0 || F.rows() == 0) return result;

  Classification features = classify(V, F, options, constraints, reference);
  report.crease_edges = features.crease_edges;
  report.pinned = features.pinned;
  report.curve_vertices = features.curve_vertices;
  progress.report("improve: setup", 0.0);
  Operator op = build_operator(V, F, options, features);
  if (op.problem.vertices.empty()) {
    report.warnings.push_back("every vertex is pinned: nothing to improve");
    report.total_seconds = seconds_since(t0);
    return result;
  }

  ImproveState s(V, F, options, reference, progress, report, std::move(features), std::move(op));
  progress.report("improve: solve", 0.0);
  s.X = s.solve_and_project();
  progress.check();
  s.start_error_control();
  s.bad = s.checks.bad_faces(s.X);
  report.bad_faces_initial = s.bad.size();
  s.repair();
  s.restore();
  s.polish();
  s.finish();
  result.V = std::move(s.X);
  final_guard(V, F, options, result);
  report.total_seconds = seconds_since(t0);
  progress.report("improve", 1.0);
  return result;
}

}  // namespace fairmesh
