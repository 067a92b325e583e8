// The 'denoise' stage: an adapter from validated StageOptions to
// fairmesh::denoise(Mesh&) (denoise.hpp).

#include "pipeline/stages/stage_denoise.hpp"
#include "pipeline/stages_internal.hpp"

#include <string>

#include "fairmesh/core/error.hpp"

namespace fairmesh::detail {

namespace {

class DenoiseStage : public Stage {
 public:
  explicit DenoiseStage(DenoiseOptions options) : options_(std::move(options)) {}
  [[nodiscard]] std::string name() const override { return "denoise"; }

  StageReport run(Mesh& mesh, const StageContext& context) const override {
    DenoiseOptions o = options_;
    o.solver.threads = context.threads;
    const Progress none;
    const DenoiseReport r = denoise(mesh, o, context.progress ? *context.progress : none);
    StageReport out;
    out.stage = name();
    out.seconds = r.seconds.total;
    out.metric("vertices", r.vertices);
    out.metric("faces", r.faces);
    out.metric("lambda", r.lambda);
    out.note("lambda_from", r.lambda_adaptive ? "noise estimate" : "strength");
    out.metric("noise_estimate_edge_lengths",
               r.mean_edge_length > 0 ? r.noise_sigma / r.mean_edge_length : 0.0);
    out.metric("signal_umbrella_edge_lengths",
               r.mean_edge_length > 0 ? r.signal_umbrella / r.mean_edge_length : 0.0);
    out.metric("mu", r.mu);
    out.metric("crease_edges", static_cast<double>(r.crease_edges));
    out.metric("corners", static_cast<double>(r.corners));
    out.metric("pinned_vertices", static_cast<double>(r.pinned_vertices));
    out.metric("boundary_vertices", static_cast<double>(r.boundary_vertices));
    if (r.closed) {
      out.metric("volume_change_percent", 100.0 * r.volume_change());
      out.metric(
          "volume_change_before_correction_percent",
          r.volume_before != 0 ? 100.0 * (r.volume_uncorrected / r.volume_before - 1.0) : 0.0);
      out.metric("volume_offset_edge_lengths",
                 r.mean_edge_length > 0 ? r.volume_offset / r.mean_edge_length : 0.0);
    }
    const double e = r.mean_edge_length > 0 ? r.mean_edge_length : 1.0;
    out.metric("mean_displacement_edge_lengths", r.mean_displacement / e);
    out.metric("max_displacement_edge_lengths", r.max_displacement / e);
    out.metric("residual", r.residual);
    out.metric("morph_targets", r.morph_targets);
    out.metric("morph_target_normals", r.morph_target_normals);
    out.metric("features_seconds", r.seconds.features);
    out.metric("assembly_seconds", r.seconds.assembly);
    out.metric("factorization_seconds", r.seconds.factorization);
    out.metric("solve_seconds", r.seconds.solve);
    out.metric("normal_guided_seconds", r.seconds.normal_guided);
    out.metric("attributes_seconds", r.seconds.attributes);
    out.note("solver", to_string(r.solver.backend));
    out.note("normal_guided", r.normal_guided ? "on" : "off");
    out.note("closed", r.closed ? "yes" : "no");
    out.warnings = r.warnings;
    return out;
  }

 private:
  DenoiseOptions options_;
};

template <class E>
E parse_choice(const std::string& s, std::initializer_list<std::pair<const char*, E>> table) {
  for (const auto& [name, value] : table)
    if (s == name) return value;
  throw InvalidArgument("denoise: unknown choice '" + s + "'");
}

}  // namespace

DenoiseOptions denoise_options_from(const StageOptions& options) {
  DenoiseOptions o;
  o.strength = option_number(options, "strength");
  if (const double l = option_number(options, "lambda"); l > 0) o.lambda = l;
  o.mu = option_number(options, "mu");
  o.crease_edge_weight = option_number(options, "crease_weight");
  o.features =
      parse_choice<FeatureMode>(option_string(options, "features"),
                                {{"auto", FeatureMode::automatic}, {"off", FeatureMode::off}});
  o.feature_detection.feature_angle = option_number(options, "feature_angle");
  o.normal_guided = parse_choice<NormalGuidedMode>(option_string(options, "normal_guided"),
                                                   {{"auto", NormalGuidedMode::automatic},
                                                    {"on", NormalGuidedMode::on},
                                                    {"off", NormalGuidedMode::off}});
  o.normal_guided_iterations =
      static_cast<int>(option_integer(options, "normal_guided_iterations"));
  o.boundary = parse_choice<BoundaryMode>(option_string(options, "boundary"),
                                          {{"fixed", BoundaryMode::fixed},
                                           {"free", BoundaryMode::free},
                                           {"smooth", BoundaryMode::smooth}});
  o.weights = parse_choice<LaplacianWeights>(
      option_string(options, "weights"), {{"uniform", LaplacianWeights::uniform},
                                          {"cotangent", LaplacianWeights::cotangent},
                                          {"inverse_distance", LaplacianWeights::inverse_distance},
                                          {"mean_value", LaplacianWeights::mean_value}});
  o.preserve_volume = option_bool(options, "preserve_volume");
  o.pin_corners = option_bool(options, "pin_corners");
  o.adaptive_lambda = option_bool(options, "adaptive_lambda");
  return o;
}

StageInfo denoise_stage_info() {
  StageInfo info;
  info.name = "denoise";
  info.summary =
      "Feature-preserving, non-shrinking smoothing: one global solve (Laplacian fairness + face "
      "barycenter fidelity), creases and corners detected on filtered normals and constrained";
  info.options = {
      number_option("strength",
                    "0 barely smooths, 1 smooths strongly (sets lambda = 10^(-1.3 strength))", 0.7,
                    0.0, 1.0),
      number_option("lambda", "face barycenter weight (smaller = smoother); 0 = from strength", 0.0,
                    0.0, 1e6),
      number_option("mu", "positional weight of crease vertices (corners get 10 mu unless pinned)",
                    1.0, 0.0, 1e6),
      number_option("crease_weight", "edge-midpoint weight along crease edges", 1.0, 0.0, 1e6),
      choice_option("features", "automatic crease/corner detection", "auto", {"auto", "off"}),
      number_option("feature_angle",
                    "dihedral angle (degrees, between filtered normals) from which an edge is a "
                    "crease",
                    35.0, 0.0, 180.0, true),
      choice_option("normal_guided", "second, normal-guided pass (auto: when creases were found)",
                    "auto", {"auto", "on", "off"}),
      integer_option("normal_guided_iterations", "re-solves of the normal-guided pass", 10, 0, 100),
      choice_option("boundary", "boundary vertices: fixed (pinned), free, smooth (as curves)",
                    "fixed", {"fixed", "free", "smooth"}),
      choice_option("weights", "Laplacian weights", "uniform",
                    {"uniform", "cotangent", "inverse_distance", "mean_value"}),
      bool_option("preserve_volume",
                  "closed meshes: restore the input volume by a common normal offset after the "
                  "solve",
                  true),
      bool_option("pin_corners",
                  "pin detected corners at their input positions (false: placed by the "
                  "normal-guided pass)",
                  true),
      bool_option("adaptive_lambda",
                  "meshes without creases, lambda not given: lambda from the estimated "
                  "signal-to-noise ratio (Wiener filter), scaled by strength",
                  true),
  };
  info.create = [](const StageOptions& options) -> std::unique_ptr<Stage> {
    return std::make_unique<DenoiseStage>(denoise_options_from(options));
  };
  return info;
}

}  // namespace fairmesh::detail
