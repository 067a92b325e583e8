// improve(), repair: flipped and degenerate faces, the error bound, the rounds
// of raising positional weights and solving again, and the last-resort restore
// of input positions.

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "algorithms/improve/improve_steps.hpp"

namespace fairmesh::improve_steps {

FaceChecks::FaceChecks(const Positions& V, const Triangles& F,
                       const std::vector<Eigen::Vector3d>& normals, const ImproveOptions& options)
    : F(F),
      input_normals(normals),
      cos_flip(std::cos(options.max_normal_change * deg)),
      min_angle_rad(options.min_angle * deg),
      input_min_angle(static_cast<std::size_t>(F.rows())) {
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    input_min_angle[static_cast<std::size_t>(f)] =
        triangle_min_angle_rad(V.row(F(f, 0)), V.row(F(f, 1)), V.row(F(f, 2)));
}

std::vector<int> FaceChecks::bad_faces(const Positions& P) const {
  std::vector<int> bad;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const auto u = static_cast<std::size_t>(f);
    const Eigen::Vector3d& n0 = input_normals[u];
    if (!(n0.norm() > 0)) continue;  // the input face has no orientation
    const Eigen::Vector3d n1 = face_normal(P, F, f);
    const double l = n0.norm() * n1.norm();
    const double a = triangle_min_angle_rad(P.row(F(f, 0)), P.row(F(f, 1)), P.row(F(f, 2)));
    const bool flipped = !(l > 0) || n0.dot(n1) <= cos_flip * l;
    const bool degenerate = a < min_angle_rad && a < input_min_angle[u];
    if (flipped || degenerate) bad.push_back(static_cast<int>(f));
  }
  return bad;
}

void ImproveState::start_error_control() {
  control = surface && options.projection != Projection::none &&
            (reference ? options.max_error_growth > 0 : options.max_deviation > 0);
  if (!control) return;
  progress.report("improve: error control", 0.0);
  if (reference) {
    report.input_error = measure(V, 0, nullptr);
    // a floor for inputs that lie exactly on the reference
    report.error_bound =
        std::max(options.max_error_growth * report.input_error, 1e-6 * surface->diagonal());
  } else {
    report.error_bound = options.max_deviation * surface->diagonal();
  }
}

// Repair rounds: raise the positional weights next to flipped or degenerate
// faces and next to samples beyond the error bound, re-solve.
void ImproveState::repair() {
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
    // one phase per round (each re-solves and projects again)
    progress.report("improve: repair round " + std::to_string(round + 1) + "/" +
                        std::to_string(options.repair_rounds),
                    0.0);
    X = solve_and_project();
    bad = checks.bad_faces(X);
    progress.check();
  }
  for (int i = 0; i < n; ++i)
    if (stiff[static_cast<std::size_t>(i)] &&
        features.kind[static_cast<std::size_t>(i)] != VertexKind::pinned)
      ++report.stiffened_vertices;
}

// Sets the marked vertices that moved back to the input; true when any did.
bool ImproveState::restore_marked(const std::vector<bool>& mark) {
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
}

// Last resort: restore the vertices still next to an error violation or a
// bad face to their input positions (each pass restores at least one more
// vertex, and a face whose corners are all restored is the input face).
// A violation blamed on vertices that are restored already (a reference
// sample whose nearest face is now a restored one while the face that covered
// it in the input moved away) grows the restored region by one ring around
// it per pass: with every vertex restored the mesh is the input, which is
// within the bound, so the loop ends within the bound.
void ImproveState::restore() {
  restored.assign(static_cast<std::size_t>(n), false);
  std::vector<bool> region(static_cast<std::size_t>(n), false);  // grows around violations
  for (;;) {
    std::vector<bool> mark(static_cast<std::size_t>(n), false);
    if (control) report.output_error = measure(X, report.error_bound, &mark, true);
    for (int f : bad)
      for (int k = 0; k < 3; ++k) mark[static_cast<std::size_t>(F(f, k))] = true;
    bool changed = restore_marked(mark);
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
        changed = restore_marked(mark);
      }
    }
    if (!changed) break;  // nothing left to restore (the input itself is like that)
    bad = checks.bad_faces(X);
  }
}

void ImproveState::finish() {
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
}

}  // namespace fairmesh::improve_steps
