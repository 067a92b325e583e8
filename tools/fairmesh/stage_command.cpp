#include "stage_command.hpp"

#include <CLI/CLI.hpp>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "progress_display.hpp"
#include "report_html.hpp"

namespace fairmesh::cli {

namespace {

std::string mesh_label(const MeshReport& m) {
  return "mesh " + std::to_string(m.mesh) + (m.name.empty() ? "" : " '" + m.name + "'");
}

// Whether --mesh FILTERS (names or decimal indices, as run_pipeline reads
// them; empty: all) select mesh m.
bool selected(const Scene& scene, std::size_t m, const std::vector<std::string>& filters) {
  if (filters.empty()) return true;
  for (const auto& f : filters) {
    std::size_t index = 0;
    const auto [end, ec] = std::from_chars(f.data(), f.data() + f.size(), index);
    if ((ec == std::errc() && end == f.data() + f.size() && index == m) ||
        scene.meshes[m].name == f)
      return true;
  }
  return false;
}

// Refuses, before any work, a file without a surface mesh among the selected
// ones (a point cloud, a glTF of POINTS/LINES primitives): InputError naming it.
void require_surface(const Scene& scene, const std::string& file,
                     const std::vector<std::string>& filters) {
  // a filter naming no mesh is run_pipeline's usage error (exit 1)
  for (const auto& f : filters) {
    bool found = false;
    for (std::size_t m = 0; m < scene.meshes.size() && !found; ++m) found = selected(scene, m, {f});
    if (!found) return;
  }
  std::size_t other = 0;
  for (std::size_t m = 0; m < scene.meshes.size(); ++m)
    for (const auto& p : scene.meshes[m].primitives) {
      if (p.is_surface() && selected(scene, m, filters)) return;
      other += !p.is_surface();
    }
  if (!filters.empty())
    throw InputError(file +
                     ": no surface mesh to process among the --mesh names or indices; nothing "
                     "written");
  throw InputError(file + ": no surface mesh to process (" +
                   (other ? "only " + std::to_string(other) + " point/line primitive(s)"
                          : std::string("no meshes")) +
                   "); nothing written");
}

Scene read_reporting(const std::string& path, const std::function<void(std::string_view)>& log) {
  Scene scene = read_scene(path);
  for (const auto& w : scene.warnings) log("fairmesh: warning: " + w);
  return scene;
}

std::string face_range(const FaceCountEstimate& e) {
  const auto low = static_cast<long long>(std::llround(e.low)),
             high = static_cast<long long>(std::llround(e.high));
  return low == high ? std::to_string(low) : std::to_string(low) + "-" + std::to_string(high);
}

// Growth that deserves a warning before a run: at least 4x and at least this
// many faces in the whole scene (memory and time grow with the face count).
constexpr double large_growth_ratio = 4.0, large_output_faces = 200000.0;

int dry_run(const StageCommand& c, const StageRegistry& registry, const PipelineOptions& po,
            const GlobalFlags& flags) {
  const PreparedPipeline prepared = prepare_pipeline(c.spec, registry, po);
  std::cout << to_json(c.spec) << "\n";
  const Scene scene =
      read_reporting(c.input, [&](std::string_view line) { log_line(flags, std::string(line)); });
  std::size_t total_in = 0;
  FaceCountEstimate total{0, 0};
  for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
    const auto& mesh = scene.meshes[m];
    std::size_t surfaces = 0, faces = 0;
    for (const auto& p : mesh.primitives)
      if (p.is_surface()) {
        ++surfaces;
        faces += p.face_count();
      }
    std::cout << "mesh " << m << " '" << mesh.name << "': " << surfaces << " surface primitive(s), "
              << faces << " faces";
    if (surfaces) {
      const FaceCountEstimate out = estimate_faces(prepared, faces);
      std::cout << ", estimated output " << face_range(out) << " faces";
      total_in += faces;
      total.low += out.low;
      total.high += out.high;
    } else {
      std::cout << " (passed through)";
    }
    std::cout << "\n";
  }
  require_surface(scene, c.input, {});
  std::cout << "total: " << total_in << " faces, estimated output " << face_range(total)
            << " faces\n";
  if (total.high >= large_growth_ratio * static_cast<double>(total_in) &&
      total.high >= large_output_faces) {
    char ratio[32];
    std::snprintf(ratio, sizeof ratio, "%.3g", total.high / static_cast<double>(total_in));
    log_line(flags, "fairmesh: warning: " + c.input + ": the pipeline grows the scene from " +
                        std::to_string(total_in) + " to up to " +
                        face_range({total.high, total.high}) + " faces (x" + ratio +
                        "); time and memory grow with it");
  }
  return exit_ok;
}

// Neither the output nor the report may overwrite a file the command reads:
// the input (the output may with --in-place), the reference, the pipeline
// file, or a file a stage's text option names (fit's target); nor may the
// report be the output.
void check_outputs(const StageCommand& c) {
  check_not_input(c.input, c.output, c.in_place);
  std::vector<std::pair<std::string, std::string>> read;  // what, path
  if (!c.reference.empty()) read.emplace_back("the reference", c.reference);
  if (!c.pipeline_file.empty()) read.emplace_back("the pipeline file", c.pipeline_file);
  const StageRegistry registry = StageRegistry::builtin();
  for (const auto& step : c.spec.steps) {
    const StageInfo* info = registry.find(step.stage);
    if (!info) continue;
    for (const OptionSpec& o : info->options) {  // text options name files (choices do not)
      if (o.type != OptionType::text) continue;
      const auto it = step.options.find(o.name);
      if (it == step.options.end()) continue;
      if (const auto* path = std::get_if<std::string>(&it->second); path && !path->empty())
        read.emplace_back("the file of " + step.stage + " option '" + o.name + "'", *path);
    }
  }
  for (const auto& [what, path] : read)
    if (same_file(c.output, path))
      throw OutputError(c.output + ": is " + what + "; choose another output file");
  read.emplace_back("the input", c.input);
  read.emplace_back("the output", c.output);
  for (const auto& [what, path] : read) {
    if (!c.report.empty() && same_file(c.report, path))
      throw OutputError(c.report + ": the report would overwrite " + what);
    if (!c.report_html.empty() && same_file(c.report_html, path))
      throw OutputError(c.report_html + ": the HTML report would overwrite " + what);
  }
  if (!c.report.empty() && !c.report_html.empty() && same_file(c.report, c.report_html))
    throw OutputError(c.report_html + ": the HTML report would overwrite the JSON report");
}

// The HTML report of the run: the input (as read, before the stages) against the
// output, with the run's warnings and timings.
void write_report_html(const StageCommand& c, const Scene& input, const Scene& output,
                       const PipelineReport& report) {
  HtmlReport r = pipeline_html_report(input, output, report, {.threads = c.threads});
  r.title = "fairmesh " + c.name;
  r.facts = {{"input", c.input}, {"output", c.output}, {"pipeline", to_json(c.spec)}};
  char seconds[48];
  std::snprintf(seconds, sizeof seconds, "%.3g s with %d thread(s)", report.seconds,
                report.threads);
  r.facts.emplace_back("time", seconds);
  write_text_file(c.report_html, report_html(r));
}

}  // namespace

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

std::string stage_summary(const MeshReport& m, const StageReport& s) {
  static const char* const keys[] = {
      "vertices",     "crease_edges",       "corners",      "volume_change_percent", "input_faces",
      "output_faces", "hausdorff_relative", "output_error", "restored_vertices"};
  std::string line = "fairmesh: " + mesh_label(m) + " " + s.stage + ":";
  for (const char* key : keys) {
    const double v = report_metric(s, key);
    if (std::isnan(v)) continue;
    // distances of -1: not measured (simplify --no-measure)
    if (v < 0 &&
        (std::string_view(key) == "hausdorff_relative" || std::string_view(key) == "output_error"))
      continue;
    char buf[96];
    if (v == std::floor(v) && std::abs(v) < 1e15)  // counts as integers, not 1.295e+04
      std::snprintf(buf, sizeof buf, " %s=%.0f", key, v);
    else
      std::snprintf(buf, sizeof buf, " %s=%.4g", key, v);
    line += buf;
  }
  char buf[48];
  std::snprintf(buf, sizeof buf, " in %.3g s", s.seconds);
  return line + buf;
}

void add_stage_options(CLI::App* sub, StageCommand& c, const std::string& report_help,
                       const std::string& in_place_help) {
  // one value per occurrence, so that `--mesh A IN OUT` leaves IN OUT positional
  sub->add_option("--mesh", c.meshes, "Only process this mesh (name or index); repeatable")
      ->allow_extra_args(false);
  sub->add_option("--threads", c.threads, "Meshes processed in parallel (0 = all cores)");
  sub->add_option("--report", c.report, report_help);
  sub->add_option("--report-html", c.report_html,
                  "Write a self-contained HTML report: input vs output (numbers, histograms), "
                  "warnings, stage timings");
  sub->add_flag("--in-place", c.in_place, in_place_help);
  add_compress_option(sub, c.compress, c.meshopt_bits);
}

void add_step(StageCommand& c, const std::string& stage, const StageOptions& given,
              const std::string& context) {
  const StageRegistry registry = StageRegistry::builtin();
  // validate() names the stage itself ("subdivide: option ..."); the context is
  // only a prefix before it
  c.spec.steps.push_back({stage, registry.validate(stage, given, context)});
}

int run_stage_command(const StageCommand& c, const GlobalFlags& flags) {
  const StageRegistry registry = StageRegistry::builtin();
  // everything is checked before any work: options, threads, output format, report folder
  if (c.spec.steps.empty()) throw InvalidArgument(c.name + ": no stages to run");
  if (c.threads < 0) throw InvalidArgument("--threads must be 0 (all cores) or positive");
  check_outputs(c);
  format_from_path(c.output);
  PipelineOptions po;
  po.threads = c.threads;
  po.meshes = c.meshes;
  // check_pipeline only asks whether there is a reference; the file is read below
  const Scene placeholder;
  po.reference = c.reference.empty() ? nullptr : &placeholder;
  if (c.dry_run) return dry_run(c, registry, po, flags);
  // cross-option checks of every stage; the stages are kept and run below, so
  // files they read (fit's target) are read once, before the input
  const PreparedPipeline pipeline = prepare_pipeline(c.spec, registry, po);
  if (!c.report.empty()) check_output_folder(c.report);
  if (!c.report_html.empty()) check_output_folder(c.report_html);

  ProgressDisplay display(flags.quiet);
  Progress hooks = display.hooks();
  auto log = [&](std::string_view line) { display.log(line); };
  Scene scene = read_reporting(c.input, log);
  require_surface(scene, c.input, c.meshes);
  std::optional<Scene> reference;
  if (!c.reference.empty()) {
    reference = read_reporting(c.reference, log);
    if (reference->meshes.size() != scene.meshes.size())
      throw InputError(c.reference + ": the reference has " +
                       std::to_string(reference->meshes.size()) + " meshes, " + c.input + " has " +
                       std::to_string(scene.meshes.size()));
    po.reference = &*reference;
  }
  std::optional<Scene> input;  // the scene before the stages, for the HTML report
  if (!c.report_html.empty()) input = scene;
  const PipelineReport report = run_pipeline(scene, pipeline, po, hooks);
  display.finish();
  hooks.check();
  int processed = 0;
  for (const auto& m : report.meshes) {
    if (!m.processed) continue;
    ++processed;
    for (const auto& s : m.stages) {
      display.log(c.summary ? c.summary(m, s) : stage_summary(m, s));
      // under the summary line, which names the mesh and the stage
      for (const auto& w : s.warnings) display.log("fairmesh: warning: " + w);
    }
  }
  write_scene(scene, c.output,
              {.allow_overwrite_input = c.in_place,
               .compression = c.compress,
               .meshopt_filters = c.meshopt_bits});
  if (!c.report.empty()) write_text_file(c.report, report.to_json() + "\n");
  if (input) write_report_html(c, *input, scene, report);
  char seconds[32];
  std::snprintf(seconds, sizeof seconds, "%.3g", report.seconds);
  display.log("fairmesh: " + c.name + ": " + std::to_string(processed) + " mesh(es) in " + seconds +
              " s with " + std::to_string(report.threads) + " thread(s); wrote " + c.output);
  return exit_ok;
}

}  // namespace fairmesh::cli
