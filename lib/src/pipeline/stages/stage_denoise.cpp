// The 'denoise' stage: an adapter from validated StageOptions to
// fairmesh::denoise(Mesh&) (denoise.hpp).

#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "pipeline/stages/stage_choices.hpp"
#include "pipeline/stages_internal.hpp"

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
    out.metric("noise_estimate_robust_edge_lengths",
               r.mean_edge_length > 0 ? r.noise_sigma_robust / r.mean_edge_length : 0.0);
    out.metric("budget_noise_edge_lengths",
               r.mean_edge_length > 0 ? r.budget_sigma / r.mean_edge_length : 0.0);
    out.metric("displacement_budget_edge_lengths", r.budget && r.mean_edge_length > 0
                                                       ? r.displacement_budget / r.mean_edge_length
                                                       : -1.0);
    out.metric("budget_from_max_move", r.diagonal_budget ? 1.0 : 0.0);
    out.metric("folds", static_cast<double>(r.folds));
    out.metric("folds_unguarded", static_cast<double>(r.folds_unguarded));
    out.metric("limited_vertices", static_cast<double>(r.limited_vertices));
    out.metric("budget_limited_vertices", static_cast<double>(r.budget_limited));
    out.metric("fold_limited_vertices", static_cast<double>(r.fold_limited));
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
    out.metric("max_displacement_unguarded_edge_lengths", r.max_displacement_unguarded / e);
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

}  // namespace

const OptionTable<DenoiseOptions>& denoise_option_table() {
  static const OptionTable<DenoiseOptions> table = [] {
    OptionTable<DenoiseOptions> t("denoise");
    t.number("strength", "0 barely smooths, 1 smooths strongly (sets lambda = 10^(-1.3 strength))",
             [](auto& o) -> auto& { return o.strength; }, {0.0, 1.0});
    // unset lambda (from strength) is 0 here
    t.custom(
        option_spec("lambda", OptionType::number,
                    "face barycenter weight (smaller = smoother); 0 = from strength", {0.0, 1e6}),
        [](const DenoiseOptions& o) -> OptionValue { return o.lambda.value_or(0.0); },
        [](DenoiseOptions& o, const OptionValue& v) {
          const double l = std::get<double>(v);
          o.lambda = l > 0 ? std::optional<double>(l) : std::nullopt;
        });
    // denoise() reads an unset mu as 1 (DenoiseOptions::mu, DenoiseReport::mu); the stage
    // always sets it
    t.custom(
        option_spec("mu", OptionType::number,
                    "positional weight of crease vertices (corners get 10 mu unless pinned)",
                    {0.0, 1e6}),
        [](const DenoiseOptions& o) -> OptionValue { return o.mu.value_or(1.0); },
        [](DenoiseOptions& o, const OptionValue& v) { o.mu = std::get<double>(v); });
    t.number("crease_weight", "edge-midpoint weight along crease edges",
             [](auto& o) -> auto& { return o.crease_edge_weight; }, {0.0, 1e6});
    t.choice(
        "features", "automatic crease/corner detection",
        [](auto& o) -> auto& { return o.features; },
        Choices<FeatureMode>{{"auto", FeatureMode::automatic}, {"off", FeatureMode::off}});
    t.number("feature_angle",
             "dihedral angle (degrees, between filtered normals) from which an edge is a crease",
             [](auto& o) -> auto& { return o.feature_detection.feature_angle; },
             {.min = 0.0, .max = 180.0, .min_exclusive = true});
    t.choice(
        "normal_guided", "second, normal-guided pass (auto: when creases were found)",
        [](auto& o) -> auto& { return o.normal_guided; },
        Choices<NormalGuidedMode>{{"auto", NormalGuidedMode::automatic},
                                  {"on", NormalGuidedMode::on},
                                  {"off", NormalGuidedMode::off}});
    t.integer("normal_guided_iterations", "re-solves of the normal-guided pass",
              [](auto& o) -> auto& { return o.normal_guided_iterations; }, {0.0, 100.0});
    t.choice(
        "boundary", "boundary vertices: fixed (pinned), free, smooth (as curves)",
        [](auto& o) -> auto& { return o.boundary; },
        Choices<BoundaryMode>{{"fixed", BoundaryMode::fixed},
                              {"free", BoundaryMode::free},
                              {"smooth", BoundaryMode::smooth}});
    t.choice(
        "weights", "Laplacian weights", [](auto& o) -> auto& { return o.weights; },
        laplacian_weight_choices());
    t.boolean(
        "preserve_volume",
        "closed meshes: restore the input volume by a common normal offset after the solve",
        [](auto& o) -> auto& { return o.preserve_volume; });
    t.boolean(
        "pin_corners",
        "pin detected corners at their input positions (false: placed by the "
        "normal-guided pass)",
        [](auto& o) -> auto& { return o.pin_corners; });
    t.boolean(
        "adaptive_lambda",
        "meshes without creases, lambda not given: lambda from the estimated "
        "signal-to-noise ratio (Wiener filter), scaled by strength",
        [](auto& o) -> auto& { return o.adaptive_lambda; });
    t.number("noise_budget",
             "distance budget: no vertex moves further than this many times the robustly "
             "estimated noise (a clean input comes back unchanged; 0 = no budget)",
             [](auto& o) -> auto& { return o.noise_budget; }, {0.0, 1e6});
    t.number("max_move",
             "distance budget relative to the mesh's bounding-box diagonal: no vertex moves "
             "further than this share of it (0 = none; the tighter budget holds)",
             [](auto& o) -> auto& { return o.max_move; }, {0.0, 1.0});
    t.boolean(
        "normal_displacement",
        "vertices move along their normal only (crease vertices across their crease)",
        [](auto& o) -> auto& { return o.normal_displacement; });
    t.number("tangential_limit",
             "tangential motion kept by normal_displacement, in estimated noise levels (0 = none)",
             [](auto& o) -> auto& { return o.tangential_limit; }, {0.0, 1e6});
    t.boolean(
        "fold_guard",
        "no triangle turns over: vertices of folded faces are blended back toward the input",
        [](auto& o) -> auto& { return o.fold_guard; });
    return t;
  }();
  return table;
}

StageInfo denoise_stage_info() {
  StageInfo info;
  info.name = "denoise";
  info.summary =
      "Feature-preserving, non-shrinking smoothing: one global solve (Laplacian fairness + face "
      "barycenter fidelity), creases and corners detected on filtered normals and constrained";
  info.options = denoise_option_table().specs();
  info.create = [](const StageOptions& options) -> std::unique_ptr<Stage> {
    return std::make_unique<DenoiseStage>(denoise_option_table().from(options));
  };
  return info;
}

}  // namespace fairmesh::detail
