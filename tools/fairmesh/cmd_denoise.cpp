// fairmesh denoise IN OUT [options]: the 'denoise' stage on every mesh of a
// scene, through the same pipeline runner as `fairmesh run --stage denoise`.

#include <CLI/CLI.hpp>
#include <optional>

#include "commands.hpp"
#include "stage_command.hpp"

namespace fairmesh::cli {

namespace {

struct DenoiseArgs {
  StageCommand command;  ///< files and the shared options
  std::optional<double> strength, lambda, mu, crease_weight, feature_angle;
  std::optional<int> normal_guided_iterations;
  std::string features, normal_guided, boundary, weights;
  bool no_volume = false;
  bool free_corners = false;
  bool fixed_lambda = false;
};

int run(const DenoiseArgs& a, const GlobalFlags& flags) {
  StageOptions given;
  auto num = [&](const char* name, const std::optional<double>& v) {
    if (v) given[name] = *v;
  };
  auto text = [&](const char* name, const std::string& v) {
    if (!v.empty()) given[name] = v;
  };
  num("strength", a.strength);
  num("lambda", a.lambda);
  num("mu", a.mu);
  num("crease_weight", a.crease_weight);
  num("feature_angle", a.feature_angle);
  if (a.normal_guided_iterations)
    given["normal_guided_iterations"] = static_cast<long long>(*a.normal_guided_iterations);
  text("features", a.features);
  text("normal_guided", a.normal_guided);
  text("boundary", a.boundary);
  text("weights", a.weights);
  if (a.no_volume) given["preserve_volume"] = false;
  if (a.free_corners) given["pin_corners"] = false;
  if (a.fixed_lambda) given["adaptive_lambda"] = false;
  StageCommand c = a.command;
  c.name = "denoise";
  add_step(c, "denoise", given);
  return run_stage_command(c, flags);
}

}  // namespace

void add_denoise_command(CLI::App& app, CommandContext& ctx) {
  auto a = std::make_shared<DenoiseArgs>();
  auto* sub = app.add_subcommand(
      "denoise", "Remove noise while keeping volume and sharp features (one global solve)");
  sub->footer(
      "Same as: fairmesh run --stage denoise:strength=S,... IN OUT\n"
      "Every triangle primitive of every mesh is denoised (welded per mesh, so seams stay\n"
      "closed); NORMALs are recomputed keeping hard edges, other attributes are kept.");
  sub->add_option("input", a->command.input, "Input scene or mesh file")->required();
  sub->add_option("output", a->command.output, "Output file (.gltf .glb .obj .ply .off .stl)")
      ->required();
  sub->add_option("--strength", a->strength, "0 (barely) .. 1 (strongly), default 0.7");
  sub->add_option("--lambda", a->lambda, "Face barycenter weight (overrides --strength)");
  sub->add_option("--mu", a->mu, "Positional weight of crease vertices, default 1");
  sub->add_option("--crease-weight", a->crease_weight,
                  "Edge-midpoint weight on creases, default 1");
  sub->add_option("--features", a->features, "auto (detect creases/corners) or off");
  sub->add_option("--feature-angle", a->feature_angle, "Crease angle in degrees, default 35");
  sub->add_option("--normal-guided", a->normal_guided, "Second normal-guided pass: auto, on, off");
  sub->add_option("--normal-guided-iterations", a->normal_guided_iterations,
                  "Re-solves of the normal-guided pass, default 10");
  sub->add_option("--boundary", a->boundary, "Boundary vertices: fixed (default), free, smooth");
  sub->add_option("--weights", a->weights,
                  "Laplacian weights: uniform (default), cotangent, inverse_distance, mean_value");
  add_stage_options(sub, a->command, "Write a JSON report (metrics and timings per mesh)");
  sub->add_flag("--no-preserve-volume", a->no_volume,
                "Closed meshes: skip the volume correction after the solve");
  sub->add_flag("--free-corners", a->free_corners,
                "Do not pin detected corners: the normal-guided pass places them");
  sub->add_flag("--fixed-lambda", a->fixed_lambda,
                "Meshes without creases: lambda from --strength alone, not from the noise "
                "estimate");
  sub->callback([a, &ctx] { ctx.exit_code = guarded([&] { return run(*a, ctx.flags); }); });
}

}  // namespace fairmesh::cli
