// fairmesh improve IN OUT [--reference ORIGINAL] [--report R.json] [options]
//
// Runs the improve stage on every mesh of a scene; with --reference, mesh i of
// the reference file is the surface mesh i is projected onto and bounded by.

#include <CLI/CLI.hpp>
#include <chrono>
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
  ImproveArgs args;
};

int run_improve(const ImproveCmdArgs& a, const GlobalFlags& flags) {
  const std::optional<bool> lock = lock_choice(a.lock_border, a.no_lock_border);
  check_not_input(a.in, a.out, a.in_place);
  format_from_path(a.out);
  const StageRegistry registry = StageRegistry::builtin();
  const StageOptions io = a.args.options(lock);
  const auto stage = registry.create("improve", io);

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
  // Improve every mesh on a copy; the scene is only changed when all succeeded.
  PipelineReport report;
  std::vector<Mesh> results;
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
    Mesh mesh = scene.meshes[m];
    MeshReport mr;
    mr.mesh = static_cast<int>(m);
    mr.name = mesh.name;
    bool surface = false;
    for (const auto& p : mesh.primitives) surface = surface || p.is_surface();
    if (surface) {
      Progress local = hooks;
      const std::string phase =
          "mesh " + std::to_string(m + 1) + "/" + std::to_string(scene.meshes.size());
      local.on_progress = [&hooks, phase](std::string_view p, double f) {
        hooks.report(phase + ": " + std::string(p), f);
      };
      const StageContext ctx{&local, reference ? &reference->meshes[m] : nullptr, 0, {}};
      try {
        mr.stages.push_back(stage->run(mesh, ctx));
      } catch (const Cancelled&) {
        throw;
      } catch (const InvalidArgument& e) {
        throw InvalidArgument("mesh " + std::to_string(m) + " '" + mesh.name + "': " + e.what());
      } catch (const InputError& e) {
        throw InputError("mesh " + std::to_string(m) + " '" + mesh.name + "': " + e.what());
      } catch (const ProcessingError& e) {
        throw ProcessingError("mesh " + std::to_string(m) + " '" + mesh.name + "': " + e.what());
      }
      mr.stages.back().stage = "improve";
      mr.processed = true;
    }
    results.push_back(std::move(mesh));
    report.meshes.push_back(std::move(mr));
    hooks.check();
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  report.threads = 1;
  display.finish();
  for (std::size_t m = 0; m < results.size(); ++m) scene.meshes[m] = std::move(results[m]);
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
  sub->add_flag("--in-place", a->in_place, "Allow OUT to be the input file");
  sub->callback([a, &ctx] { ctx.exit_code = guarded([&] { return run_improve(*a, ctx.flags); }); });
}

}  // namespace fairmesh::cli
