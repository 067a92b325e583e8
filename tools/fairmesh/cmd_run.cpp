// fairmesh run [PIPELINE.json] IN OUT [--stage S]... : run a pipeline of stages
// over every mesh of a scene.

#include <CLI/CLI.hpp>
#include <iostream>

#include "commands.hpp"
#include "fairmesh/error.hpp"
#include "fairmesh/io.hpp"
#include "fairmesh/pipeline.hpp"
#include "progress_display.hpp"

namespace fairmesh::cli {

namespace {

struct RunArgs {
  std::vector<std::string> positionals;  // [PIPELINE] IN OUT
  std::vector<std::string> stages;
  std::vector<std::string> meshes;
  int threads = 0;
  std::string report;
  bool dry_run = false;
  bool in_place = false;
};

int run(const RunArgs& a, const GlobalFlags& flags) {
  const StageRegistry registry = StageRegistry::builtin();
  PipelineSpec spec;
  std::string pipeline_file, in, out;
  if (a.positionals.size() == 3) {
    if (!a.stages.empty())
      throw InvalidArgument("give either a pipeline file or --stage options, not both");
    pipeline_file = a.positionals[0];
    in = a.positionals[1];
    out = a.positionals[2];
    const std::string text = read_text_file(pipeline_file);
    spec = parse_pipeline(text, registry, pipeline_file);
  } else if (a.positionals.size() == 2) {
    if (a.stages.empty())
      throw InvalidArgument("no stages: give a pipeline file or at least one --stage");
    in = a.positionals[0];
    out = a.positionals[1];
    for (const auto& s : a.stages) spec.steps.push_back(parse_step(s, registry));
  } else {
    throw InvalidArgument("expected [PIPELINE.json] IN OUT");
  }
  if (a.threads < 0) throw InvalidArgument("--threads must be 0 (all cores) or positive");
  check_not_input(in, out, a.in_place);
  format_from_path(out);  // unknown output extension: usage error before any work

  if (a.dry_run) {
    check_pipeline(spec, registry);
    std::cout << to_json(spec) << "\n";
    Scene scene = read_scene(in);
    for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
      const auto& mesh = scene.meshes[m];
      std::size_t tris = 0, faces = 0;
      for (const auto& p : mesh.primitives)
        if (p.is_surface()) {
          ++tris;
          faces += p.face_count();
        }
      std::cout << "mesh " << m << " '" << mesh.name << "': " << tris << " surface primitive(s), "
                << faces << " faces" << (tris ? "" : " (passed through)") << "\n";
    }
    return exit_ok;
  }

  ProgressDisplay display(flags.quiet);
  Progress hooks = display.hooks();
  Scene scene = read_scene(in);
  PipelineOptions po;
  po.threads = a.threads;
  po.meshes = a.meshes;
  const PipelineReport report = run_pipeline(scene, spec, registry, po, hooks);
  display.finish();
  hooks.check();
  write_scene(scene, out, {.allow_overwrite_input = a.in_place});
  if (!a.report.empty()) write_text_file(a.report, report.to_json() + "\n");
  int processed = 0;
  for (const auto& m : report.meshes) processed += m.processed;
  display.log("fairmesh: " + std::to_string(processed) + " mesh(es) processed in " +
              std::to_string(report.seconds).substr(0, 5) + " s with " +
              std::to_string(report.threads) + " thread(s); wrote " + out);
  return exit_ok;
}

}  // namespace

void add_run_command(CLI::App& app, CommandContext& ctx) {
  auto args = std::make_shared<RunArgs>();
  auto* sub = app.add_subcommand("run", "Run a pipeline of stages over every mesh of a scene");
  sub->footer(
      "A pipeline file lists stages and options, e.g.\n"
      "  {\"stages\": [{\"stage\": \"denoise\", \"strength\": 0.3}, {\"stage\": \"simplify\", "
      "\"ratio\": 0.5}]}\n"
      "The same inline: fairmesh run --stage denoise:strength=0.3 --stage simplify:ratio=0.5 IN "
      "OUT\n"
      "'fairmesh stages' lists every stage and its options.");
  sub->add_option("files", args->positionals, "[PIPELINE.json] IN OUT")->required()->expected(2, 3);
  // one value per occurrence, so that `--stage A --stage B IN OUT` leaves IN OUT positional
  sub->add_option("--stage", args->stages, "Inline stage NAME or NAME:option=value,...; repeatable")
      ->allow_extra_args(false);
  sub->add_option("--mesh", args->meshes, "Only process this mesh (name or index); repeatable")
      ->allow_extra_args(false);
  sub->add_option("--threads", args->threads, "Meshes processed in parallel (0 = all cores)");
  sub->add_option("--report", args->report,
                  "Write a JSON report (per mesh and stage: timings, metrics, warnings)");
  sub->add_flag("--dry-run", args->dry_run,
                "Validate, print the plan and the meshes it would process; write nothing");
  sub->add_flag("--in-place", args->in_place, "Allow OUT to be the input file");
  sub->callback([args, &ctx] { ctx.exit_code = guarded([&] { return run(*args, ctx.flags); }); });
}

}  // namespace fairmesh::cli
