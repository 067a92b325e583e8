#include "stage_command.hpp"

#include <cmath>
#include <limits>

#include "fairmesh/error.hpp"
#include "fairmesh/io.hpp"
#include "progress_display.hpp"

namespace fairmesh::cli {

double report_metric(const StageReport& report, const std::string& name) {
  for (const auto& [n, v] : report.metrics)
    if (n == name) return v;
  return std::numeric_limits<double>::quiet_NaN();
}

std::string report_note(const StageReport& report, const std::string& name) {
  for (const auto& [n, v] : report.notes)
    if (n == name) return v;
  return {};
}

int run_stage_command(const StageCommand& c, const GlobalFlags& flags) {
  const StageRegistry registry = StageRegistry::builtin();
  // everything is checked before any work: options, threads, output format
  PipelineSpec spec;
  spec.steps.push_back({c.stage, registry.validate(c.stage, c.options, c.stage)});
  if (c.threads < 0) throw InvalidArgument("--threads must be 0 (all cores) or positive");
  check_not_input(c.input, c.output, c.in_place);
  format_from_path(c.output);

  ProgressDisplay display(flags.quiet);
  Progress hooks = display.hooks();
  Scene scene = read_scene(c.input);
  for (const auto& w : scene.warnings) display.log("fairmesh: warning: " + w);
  PipelineOptions po;
  po.threads = c.threads;
  po.meshes = c.meshes;
  const PipelineReport report = run_pipeline(scene, spec, registry, po, hooks);
  display.finish();
  hooks.check();
  int processed = 0;
  for (const auto& m : report.meshes) {
    if (!m.processed || m.stages.empty()) continue;
    ++processed;
    for (const auto& w : m.stages.front().warnings) display.log("fairmesh: warning: " + w);
    if (c.summary) display.log(c.summary(m, m.stages.front()));
  }
  if (processed == 0)
    throw InputError(c.input + (c.meshes.empty()
                                    ? ": has no surface meshes"
                                    : ": none of the --mesh names or indices is a surface mesh"));
  write_scene(scene, c.output, {.allow_overwrite_input = c.in_place});
  if (!c.report.empty()) write_text_file(c.report, report.to_json() + "\n");
  display.log("fairmesh: " + c.stage + ": " + std::to_string(processed) + " mesh(es) in " +
              std::to_string(report.seconds).substr(0, 5) + " s; wrote " + c.output);
  return exit_ok;
}

}  // namespace fairmesh::cli
