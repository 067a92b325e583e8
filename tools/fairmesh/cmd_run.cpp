// fairmesh run [PIPELINE.json] IN OUT [--stage S]... : run a pipeline of stages
// over every mesh of a scene.

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "fairmesh/core/error.hpp"
#include "stage_command.hpp"

namespace fairmesh::cli {

namespace {

struct RunArgs {
  std::vector<std::string> positionals;  // [PIPELINE] IN OUT
  std::vector<std::string> stages;
  StageCommand command;  ///< the shared options (and --dry-run)
};

int run(const RunArgs& a, const GlobalFlags& flags) {
  StageCommand c = a.command;
  c.name = "run";
  if (a.positionals.size() == 3) {
    if (!a.stages.empty())
      throw InvalidArgument("give either a pipeline file or --stage options, not both");
    const std::string& pipeline_file = a.positionals[0];
    c.spec = parse_pipeline(read_text_file(pipeline_file), StageRegistry::builtin(), pipeline_file);
    c.pipeline_file = pipeline_file;
    c.input = a.positionals[1];
    c.output = a.positionals[2];
  } else if (a.positionals.size() == 2) {
    if (a.stages.empty())
      throw InvalidArgument("no stages: give a pipeline file or at least one --stage");
    const StageRegistry registry = StageRegistry::builtin();
    for (const auto& s : a.stages) c.spec.steps.push_back(parse_step(s, registry));
    c.input = a.positionals[0];
    c.output = a.positionals[1];
  } else {
    throw InvalidArgument("expected [PIPELINE.json] IN OUT");
  }
  return run_stage_command(c, flags);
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
  add_stage_options(sub, args->command,
                    "Write a JSON report (per mesh and stage: timings, metrics, warnings)");
  sub->add_flag("--dry-run", args->command.dry_run,
                "Validate, print the plan and the meshes it would process; write nothing");
  sub->callback([args, &ctx] { ctx.exit_code = guarded([&] { return run(*args, ctx.flags); }); });
}

}  // namespace fairmesh::cli
