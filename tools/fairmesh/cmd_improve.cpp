// fairmesh improve IN OUT [--reference ORIGINAL] [--report R.json] [options]
//
// A thin wrapper over the pipeline runner with the single stage `improve`
// (options validated like pipeline files); with --reference, mesh i of the
// reference file is the surface mesh i is projected onto and bounded by.

#include <CLI/CLI.hpp>
#include <memory>

#include "commands.hpp"
#include "stage_command.hpp"
#include "stage_flags.hpp"

namespace fairmesh::cli {

namespace {

struct ImproveCmdArgs {
  StageCommand command;  ///< files (also --reference) and the shared options
  StageFlags options;    ///< the stage's options (only those given)
};

int run_improve(const ImproveCmdArgs& a, const GlobalFlags& flags) {
  StageCommand c = a.command;
  c.name = "improve";
  add_step(c, "improve", a.options.given());
  return run_stage_command(c, flags);
}

}  // namespace

void add_improve_command(CLI::App& app, CommandContext& ctx) {
  auto a = std::make_shared<ImproveCmdArgs>();
  auto* sub = app.add_subcommand(
      "improve", "Regularise triangles with one global solve, same connectivity, error bounded");
  sub->footer(
      "Examples:\n"
      "  fairmesh improve lod.glb lod_improved.glb --reference original.glb --report r.json\n"
      "  fairmesh improve coarse.obj coarse_fair.obj --feature-angle 60\n"
      "With --reference (the mesh before simplification; same meshes in the same order) the\n"
      "vertices are projected onto it and the distance to it does not grow; without, onto the\n"
      "input surface. UVs, colors and morph-target deltas are re-evaluated where vertices moved.");
  sub->add_option("input", a->command.input, "Input file")->required();
  sub->add_option("output", a->command.output, "Output file")->required();
  sub->add_option("--reference", a->command.reference,
                  "The original (dense) mesh to project onto and bound the error by");
  add_improve_flags(sub, a->options);
  a->options.alias_flag(sub, "--lock-border", "lock_border", true,
                        "Pin borders and primitive boundaries (the default)");
  add_stage_options(sub, a->command, "Write a JSON report (per mesh: error, repairs, warnings)");
  sub->callback([a, &ctx] { ctx.exit_code = guarded([&] { return run_improve(*a, ctx.flags); }); });
}

}  // namespace fairmesh::cli
