// The low-level denoise(): its options check and the order of its steps
// (denoise_steps.hpp), lambda_for_strength and the enums' names. The
// Mesh-level denoise() is in denoise_mesh.cpp.

#include "fairmesh/algorithms/denoise.hpp"

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "algorithms/denoise/denoise_steps.hpp"
#include "fairmesh/core/error.hpp"

namespace fairmesh {

namespace {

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
  if (!(o.noise_budget >= 0.0 && std::isfinite(o.noise_budget)))
    throw InvalidArgument("denoise: noise_budget must be >= 0");
  if (!(o.max_move >= 0.0 && std::isfinite(o.max_move)))
    throw InvalidArgument("denoise: max_move must be >= 0");
  if (!(o.tangential_limit >= 0.0 && std::isfinite(o.tangential_limit)))
    throw InvalidArgument("denoise: tangential_limit must be >= 0");
  if (!V.allFinite()) throw InvalidArgument("denoise: positions contain NaN or Inf");
  const auto n = V.rows();
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (F(f, k) < 0 || F(f, k) >= n)
        throw InvalidArgument("denoise: face " + std::to_string(f) + " references vertex " +
                              std::to_string(F(f, k)) + " (mesh has " + std::to_string(n) +
                              " vertices)");
}

}  // namespace

double lambda_for_strength(double strength) {
  if (!(strength >= 0.0 && strength <= 1.0))
    throw InvalidArgument("denoise: strength must be in [0, 1]");
  return std::pow(10.0, -1.3 * strength);
}

// The steps and their state: denoise_steps.hpp.
DenoiseResult denoise(const Positions& V, const Triangles& F, const DenoiseOptions& o,
                      const DenoiseConstraints& constraints, const Progress& progress,
                      const std::vector<Positions>& shapes) {
  validate(V, F, o);
  detail::check_shapes(V, shapes);
  detail::DenoiseState s(V, F, o, constraints, progress, shapes);
  detail::analyse_topology(s);
  detail::find_features(s);
  detail::solve_pass1(s);
  detail::normal_guided_pass(s);
  detail::write_back(s);
  return std::move(s.out);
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
