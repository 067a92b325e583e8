// simplify_held(): the distance simplify() holds (SimplifyOptions::max_distance
// for the ratio and faces targets, max_error for the error target), measured on
// the finished result and held by a search over the face count.
//
// The first attempt is the plain simplification. When it is measured further
// from the input than the bound, or folds faces, the face count is searched
// between what it reached (too far) and the input's (distance 0): each attempt
// is a complete simplification stopped at a face count (SimplifyState::
// face_floor), measured against the same input surface (built once). The next
// count comes from a power law of the distance over the face count through the
// two bracketing attempts (QEM's distance falls about as 1 / faces on smooth
// surfaces), kept inside the bracket; folds or a distance that does not fall
// bisect it (in log scale). The smallest face count measured within the bound
// wins; when none is found in the attempts, the input is kept as it is.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <utility>

#include "algorithms/simplify/simplify_steps.hpp"

namespace fairmesh::detail {

namespace {

/// Complete simplifications at most, the first and a last one at the input's
/// face count included.
constexpr int max_attempts = 8;
/// The search stops once the bracket is this narrow (relative to its upper end).
constexpr double bracket_tolerance = 0.1;
/// The interpolation aims this far under the bound (the distance is noisy).
constexpr double aim_under = 0.85;
/// Furthest first step from the first result toward the input (share of the
/// bracket in log scale): without a measured upper end the power law is a
/// guess, and CAD distances fall steeply (measured on 2CylinderEngine at 10 %:
/// the smallest count within 1 % lies at 0.34-0.43 of the bracket).
constexpr double first_step = 0.4;

struct Measured {
  std::size_t faces = 0;  ///< requested (bad side) or reached (good side)
  double distance = -1;   ///< relative; -1 = not measured (the input itself: 0)
  bool folds = false;
};

bool holds(const SimplifyReport& r, double bound) {
  return r.hausdorff_relative <= bound && r.folds <= 0;
}

// The next face count strictly inside (lo, hi): the power law d = C n^-p
// through both ends (p = 1 and at most first_step when hi is the unmeasured
// input), aimed under the bound, kept away from the ends by 15 % of the
// bracket in log scale.
std::size_t next_faces(const Measured& lo, const Measured& hi, double bound) {
  const double l = std::max<double>(1.0, static_cast<double>(lo.faces));
  const double h = static_cast<double>(hi.faces);
  const double span = std::log(h / l);
  double t = 0.5;  // position in the bracket, log scale
  if (!lo.folds && lo.distance > bound) {
    double p = 1.0;
    if (hi.distance > 0 && hi.distance < lo.distance)
      p = std::log(lo.distance / hi.distance) / span;
    if (std::isfinite(p) && p > 0) t = std::log(lo.distance / (aim_under * bound)) / p / span;
  }
  t = std::clamp(std::isfinite(t) ? t : 0.5, 0.15, hi.distance > 0 ? 0.85 : first_step);
  const auto n = static_cast<std::size_t>(std::llround(l * std::exp(t * span)));
  return std::clamp<std::size_t>(n, lo.faces + 1, hi.faces > 0 ? hi.faces - 1 : 0);
}

std::string percent(double relative) {
  char buf[32];
  // rounding of a mesh kept as it is (1e-16) reads as 0
  std::snprintf(buf, sizeof buf, "%.3g %%", relative < 1e-9 ? 0.0 : 100.0 * relative);
  return buf;
}

// The one warning of a ratio or faces target the cap stopped short.
std::string cap_warning(const SimplifyReport& kept, const SimplifyReport& first, double cap) {
  std::string w = "stopped at " + std::to_string(kept.output_faces) + " faces instead of " +
                  std::to_string(kept.target_faces) + ": the distance cap of " + percent(cap) +
                  " of the diagonal (measured " + percent(std::max(0.0, kept.hausdorff_relative)) +
                  "; " + std::to_string(first.output_faces) + " faces measured " +
                  percent(first.hausdorff_relative);
  if (first.folds > 0)
    w += " with " + std::to_string(first.folds) + (first.folds == 1 ? " face" : " faces") +
         " turned over";
  return w + ")";
}

// Forwards an attempt's progress under one phase name.
Progress attempt_progress(const Progress& progress, int attempt) {
  Progress p;
  p.cancel = progress.cancel;
  if (progress.on_progress) {
    const std::string phase =
        "simplify: holding the distance (attempt " + std::to_string(attempt) + ")";
    p.on_progress = [&progress, phase](std::string_view, double fraction) {
      progress.report(phase, fraction);
    };
  }
  return p;
}

}  // namespace

SimplifyResult simplify_held(const Positions& V, const Triangles& F, const SimplifyOptions& options,
                             const SimplifyConstraints& constraints, const Progress& progress,
                             Decimator decimator) {
  const bool error_target = options.target == SimplifyTarget::error;
  const double bound = error_target ? options.max_error : options.max_distance;
  const bool hold = error_target || options.max_distance > 0;
  if (!hold) {
    SimplifyResult r =
        simplify_attempt(V, F, options, constraints, progress, 0, false, nullptr, decimator);
    check_target(r.report, options, r.report.target_faces);
    return r;
  }
  // the input surface every attempt is measured against, centred like the steps' V
  Positions centred = V.rowwise() - far_center(V);
  Triangles proper(F.rows(), 3);
  Eigen::Index rows = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (F(f, 0) != F(f, 1) && F(f, 1) != F(f, 2) && F(f, 0) != F(f, 2))
      proper.row(rows++) = F.row(f);
  proper.conservativeResize(rows, 3);
  std::optional<InputSurface> surface;
  if (rows > 0) surface.emplace(std::move(centred), std::move(proper));
  const InputSurface* in = surface ? &*surface : nullptr;

  SimplifyResult first =
      simplify_attempt(V, F, options, constraints, progress, 0, true, in, decimator);
  if (first.report.hausdorff_relative < 0 || holds(first.report, bound)) {
    check_target(first.report, options, first.report.target_faces);
    return first;
  }
  Measured lo{first.report.output_faces, first.report.hausdorff_relative, first.report.folds > 0};
  Measured hi{static_cast<std::size_t>(F.rows()), 0.0, false};  // the input: within any bound
  std::optional<SimplifyResult> best;
  int attempts = 1;
  double seconds = first.report.seconds;  // every attempt's decimation
  while (attempts < max_attempts - 1 && hi.faces > lo.faces + 1 &&
         static_cast<double>(hi.faces - lo.faces) > bracket_tolerance * hi.faces) {
    const std::size_t n = next_faces(lo, hi, bound);
    ++attempts;
    SimplifyResult r = simplify_attempt(
        V, F, options, constraints, attempt_progress(progress, attempts), n, true, in, decimator);
    const SimplifyReport& rr = r.report;
    seconds += rr.seconds;
    if (holds(rr, bound)) {
      hi = {std::min(n, rr.output_faces), rr.hausdorff_relative, false};
      if (!best || rr.output_faces <= best->report.output_faces) best = std::move(r);
    } else {
      lo = {std::max(n, lo.faces), rr.hausdorff_relative, rr.folds > 0};
    }
  }
  if (!best) {  // nothing measured within the bound: the input as it is
    ++attempts;
    best = simplify_attempt(V, F, options, constraints, attempt_progress(progress, attempts),
                            static_cast<std::size_t>(F.rows()), true, in, decimator);
    seconds += best->report.seconds;
  }
  SimplifyResult result = std::move(*best);
  SimplifyReport& report = result.report;
  report.attempts = static_cast<std::size_t>(attempts);
  report.distance_limited = true;
  report.seconds = seconds;
  if (!error_target && report.output_faces > report.target_faces) {
    report.target_reached = false;
    report.warnings.push_back(cap_warning(report, first.report, bound));
  }
  check_target(report, options, report.target_faces);
  return result;
}

}  // namespace fairmesh::detail
