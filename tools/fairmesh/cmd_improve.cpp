// fairmesh improve IN OUT [--reference ORIGINAL] [--report R.json] [options]
//
// A thin wrapper over the pipeline runner with the single stage `improve`
// (options validated like pipeline files); with --reference, mesh i of the
// reference file is the surface mesh i is projected onto and bounded by.

#include <CLI/CLI.hpp>
#include <iostream>
#include <optional>

#include "commands.hpp"
#include "fairmesh/error.hpp"
#include "fairmesh/io.hpp"
#include "fairmesh/pipeline.hpp"
#include "progress_display.hpp"
#include "stage_args.hpp"

namespace fairmesh::cli {

namespace {

struct ImproveCmdArgs {
  std::string in, out, reference, report;
  bool lock_border = false, no_lock_border = false, in_place = false;
  int threads = 0;
  ImproveArgs args;
};

int run_improve(const ImproveCmdArgs& a, const GlobalFlags& flags) {
  const std::optional<bool> lock = lock_choice(a.lock_border, a.no_lock_border);
  check_not_input(a.in, a.out, a.in_place);
  format_from_path(a.out);
  const StageRegistry registry = StageRegistry::builtin();
  const StageOptions io = a.args.options(lock);
  (void)registry.create("improve", io);  // cross-option checks before reading the input
  if (a.threads < 0) throw InvalidArgument("--threads must be 0 (all cores) or positive");

  ProgressDisplay display(flags.quiet);
  Progress hooks = display.hooks();
  Scene scene = read_scene(a.in);
  std::optional<Scene> reference;
  if (!a.reference.empty()) {
    reference = read_scene(a.reference);
    if (reference->meshes.size() != scene.meshes.size())
      throw InputError(a.reference + ": the reference has " +
                       std::to_string(reference->meshes.size()) + " meshes, " + a.in + " has " +
                       std::to_string(scene.meshes.size()));
  }
  PipelineSpec spec;
  spec.steps.push_back({"improve", registry.validate("improve", io, "improve: ")});
  PipelineOptions po;
  po.threads = a.threads;
  po.reference = reference ? &*reference : nullptr;
  const PipelineReport report = run_pipeline(scene, spec, registry, po, hooks);
  display.finish();
  hooks.check();
  write_scene(scene, a.out, {.allow_overwrite_input = a.in_place});
  if (!a.report.empty()) write_text_file(a.report, report.to_json() + "\n");
  log_reports(display, report);
  display.log("fairmesh: wrote " + a.out);
  return exit_ok;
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
  sub->add_option("input", a->in, "Input file")->required();
  sub->add_option("output", a->out, "Output file")->required();
  sub->add_option("--reference", a->reference,
                  "The original (dense) mesh to project onto and bound the error by");
  sub->add_flag("--lock-border", a->lock_border, "Pin borders and primitive boundaries (default)");
  sub->add_flag("--no-lock-border", a->no_lock_border, "Let borders slide along themselves");
  a->args.add_to(sub);
  sub->add_option("--report", a->report,
                  "Write a JSON report (per mesh: error, repairs, warnings)");
  sub->add_option("--threads", a->threads, "Meshes processed in parallel (0 = all cores)");
  sub->add_flag("--in-place", a->in_place, "Allow OUT to be the input file");
  sub->callback([a, &ctx] { ctx.exit_code = guarded([&] { return run_improve(*a, ctx.flags); }); });
}

}  // namespace fairmesh::cli
