#pragma once
// Options shared by `fairmesh simplify --improve` and `fairmesh improve`
// (header-only; CLI11 is only included by the commands).

#include <CLI/CLI.hpp>
#include <optional>
#include <string>

#include "fairmesh/core/error.hpp"
#include "fairmesh/pipeline/pipeline.hpp"

namespace fairmesh::cli {

/// The improve stage's options as CLI flags (unset flags keep the stage defaults).
struct ImproveArgs {
  std::optional<double> fidelity, curve_fidelity, barycenter, density, feature_angle,
      max_error_growth, max_deviation;
  std::optional<long long> repair_rounds;
  std::optional<std::string> normals;
  std::optional<double> normal_angle, polish_angle, polish_ratio;
  std::string shape, projection;
  bool no_slide = false, no_polish = false;

  void add_to(CLI::App* sub) {
    sub->add_option("--fidelity", fidelity,
                    "Weight pulling vertices to their input positions (default 0.1)");
    sub->add_option("--curve-fidelity", curve_fidelity,
                    "The same on creases, seams and borders (default 0.1)");
    sub->add_option("--barycenter", barycenter, "Weight of face barycenter rows (default 0)");
    sub->add_option("--density", density,
                    "Share of the input's vertex density kept, 0..1 (default 1)");
    sub->add_option("--feature-angle", feature_angle,
                    "Crease angle in degrees, 0 = no creases (default 45)");
    sub->add_option(
        "--max-error-growth", max_error_growth,
        "Allowed growth of the distance to the reference (default 1 = none; 0 = unbounded)");
    sub->add_option("--max-deviation", max_deviation,
                    "Without a reference: allowed distance to the input, relative to its diagonal "
                    "(default 0.001; 0 = unbounded)");
    sub->add_option("--repair-rounds", repair_rounds,
                    "Re-solve rounds at flips and error violations (default 12)");
    sub->add_option("--shape", shape,
                    "Laplacian targets: uniform_normal (default), cotangent, zero");
    sub->add_option("--projection", projection, "none, project (default), project_and_resolve");
    sub->add_flag("--no-slide", no_slide,
                  "Pin crease, seam and border vertices instead of sliding them");
    sub->add_option("--normals", normals,
                    "NORMAL streams: keep (normal seams constrain the stage), recompute (rebuilt "
                    "from the new faces, hard edges above --normal-angle, TANGENT dropped), auto "
                    "(default: recompute flat-shaded input as flat, keep otherwise)")
        ->check(CLI::IsMember({"auto", "keep", "recompute"}));
    sub->add_flag("--no-polish", no_polish,
                  "The global solve's positions only: no local polish of the worst triangles");
    sub->add_option("--polish-angle", polish_angle,
                    "Polish triangles with a smallest angle under this, degrees (default 30)");
    sub->add_option("--polish-ratio", polish_ratio,
                    "Polish triangles with a radius ratio under this, 0..1 (default 0.9)");
    sub->add_option("--normal-angle", normal_angle,
                    "With --normals recompute: edges whose faces differ by more than this get "
                    "separate normals, degrees (default 30; 0 = flat, 180 = smooth)");
  }
  StageOptions options(std::optional<bool> lock_border) const {
    StageOptions o;
    if (fidelity) o["fidelity"] = *fidelity;
    if (curve_fidelity) o["curve_fidelity"] = *curve_fidelity;
    if (barycenter) o["barycenter"] = *barycenter;
    if (density) o["density"] = *density;
    if (feature_angle) o["feature_angle"] = *feature_angle;
    if (max_error_growth) o["max_error_growth"] = *max_error_growth;
    if (max_deviation) o["max_deviation"] = *max_deviation;
    if (repair_rounds) o["repair_rounds"] = *repair_rounds;
    if (!shape.empty()) o["shape"] = shape;
    if (!projection.empty()) o["projection"] = projection;
    if (no_slide) o["slide_curves"] = false;
    if (normals) o["normals"] = *normals;
    if (normal_angle) o["normal_angle"] = *normal_angle;
    if (no_polish) o["polish"] = false;
    if (polish_angle) o["polish_angle"] = *polish_angle;
    if (polish_ratio) o["polish_ratio"] = *polish_ratio;
    if (lock_border) o["lock_border"] = *lock_border;
    return o;
  }
};

inline std::optional<bool> lock_choice(bool lock, bool no_lock) {
  if (lock && no_lock) throw InvalidArgument("give --lock-border or --no-lock-border, not both");
  if (lock) return true;
  if (no_lock) return false;
  return std::nullopt;
}

}  // namespace fairmesh::cli
