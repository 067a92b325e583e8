// fairmesh denoise IN OUT [options]: the 'denoise' stage on every mesh of a
// scene, through the same pipeline runner as `fairmesh run --stage denoise`.

#include <CLI/CLI.hpp>
#include <memory>

#include "commands.hpp"
#include "stage_command.hpp"
#include "stage_flags.hpp"

namespace fairmesh::cli {

namespace {

struct DenoiseArgs {
  StageCommand command;  ///< files and the shared options
  StageFlags options;    ///< the stage's options (only those given)
};

int run(const DenoiseArgs& a, const GlobalFlags& flags) {
  StageCommand c = a.command;
  c.name = "denoise";
  add_step(c, "denoise", a.options.given());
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
  add_stage_flags(sub, stage_specs("denoise"), a->options);
  a->options.alias_flag(sub, "--free-corners", "pin_corners", false,
                        "Do not pin detected corners: the normal-guided pass places them (the "
                        "same as --no-pin-corners)");
  a->options.alias_flag(sub, "--fixed-lambda", "adaptive_lambda", false,
                        "Meshes without creases: lambda from --strength alone, not from the noise "
                        "estimate (the same as --no-adaptive-lambda)");
  add_stage_options(sub, a->command, "Write a JSON report (metrics and timings per mesh)");
  sub->callback([a, &ctx] { ctx.exit_code = guarded([&] { return run(*a, ctx.flags); }); });
}

}  // namespace fairmesh::cli
