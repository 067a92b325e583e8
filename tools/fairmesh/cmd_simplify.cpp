// fairmesh simplify IN OUT (--ratio R | --faces N | --error E) [--quality] [--improve] ...
//
// Runs the simplify stage through the stage registry (options validated exactly
// like pipeline files). `--improve` makes it the pipeline simplify -> improve:
// improve gets the mesh before simplification as its reference, as
// `fairmesh run` does.

#include <CLI/CLI.hpp>
#include <memory>
#include <optional>

#include "commands.hpp"
#include "fairmesh/core/error.hpp"
#include "stage_command.hpp"
#include "stage_flags.hpp"

namespace fairmesh::cli {

namespace {

struct SimplifyArgs {
  StageCommand command;  ///< files and the shared options
  /// The target, checked here with the flags' names (the stage checks it again).
  std::optional<double> ratio, error;
  std::optional<long long> faces;
  bool improve = false, quality = false;
  StageFlags simplify;         ///< the simplify stage's other options (only those given)
  StageFlags improve_options;  ///< the improve stage's (--normals, --normal-angle for both)
};

int run_simplify(const SimplifyArgs& a, const GlobalFlags& flags) {
  const int targets = (a.ratio ? 1 : 0) + (a.faces ? 1 : 0) + (a.error ? 1 : 0);
  if (targets == 0)
    throw InvalidArgument("simplify: give one target: --ratio R, --faces N or --error E");
  if (targets > 1) throw InvalidArgument("simplify: give only one of --ratio, --faces and --error");
  if (a.ratio && !(*a.ratio > 0 && *a.ratio <= 1))
    throw InvalidArgument("simplify: --ratio must be in (0, 1], got " + std::to_string(*a.ratio));
  if (a.faces && *a.faces <= 0)
    throw InvalidArgument("simplify: --faces must be a positive count, got " +
                          std::to_string(*a.faces));
  if (a.error && !(*a.error > 0))
    throw InvalidArgument("simplify: --error must be a positive relative distance, got " +
                          std::to_string(*a.error));
  StageOptions so = a.simplify.given();
  StageOptions io = a.improve_options.given();
  if (a.ratio) so["ratio"] = *a.ratio;
  if (a.faces) so["faces"] = *a.faces;
  if (a.error) so["max_error"] = *a.error;
  // --quality: the documented quality setting for every option not given
  if (a.quality) {
    const StageOptions preset = {{"min_angle", 15.0},     {"max_valence", 8LL},
                                 {"flip_angle", 30.0},    {"flip_error_growth", 1.0},
                                 {"crease_refine", true}, {"remesh_iterations", 5LL}};
    for (const auto& [name, value] : preset) so.emplace(name, value);
  }
  // --normals / --normal-angle apply to both stages, --lock-border / --no-lock-border too
  for (const char* name : {"normals", "normal_angle"})
    if (const auto it = io.find(name); it != io.end()) so[name] = it->second;
  if (const auto it = so.find("lock_border"); it != so.end()) io["lock_border"] = it->second;
  StageCommand c = a.command;
  c.name = "simplify";
  add_step(c, "simplify", so);
  // improve gets the mesh before simplification as its reference (pipeline runner)
  if (a.improve) add_step(c, "improve", io);
  return run_stage_command(c, flags);
}

}  // namespace

void add_simplify_command(CLI::App& app, CommandContext& ctx) {
  auto a = std::make_shared<SimplifyArgs>();
  auto* sub = app.add_subcommand("simplify",
                                 "Simplify by quadric edge collapse, keeping seams and attributes");
  sub->footer(
      "Examples:\n"
      "  fairmesh simplify scan.ply lod1.ply --ratio 0.2\n"
      "  fairmesh simplify asset.glb asset_lod.glb --faces 5000 --improve --report lod.json\n"
      "  fairmesh simplify part.obj part_lod.obj --ratio 0.05 --quality --improve\n"
      "Seams (UV, normal, material) collapse only along themselves; borders and primitive\n"
      "boundaries are locked unless --no-lock-border. --improve runs `improve` on the result\n"
      "with the input as the reference.");
  sub->add_option("input", a->command.input, "Input file (glTF, GLB, OBJ, PLY, OFF, STL)")
      ->required();
  sub->add_option("output", a->command.output, "Output file (format from the extension)")
      ->required();
  sub->add_option("--ratio", a->ratio, "Share of the faces to keep, 0 < R <= 1");
  sub->add_option("--faces", a->faces, "Target face count");
  sub->add_option("--error", a->error,
                  "Maximum geometric error relative to the bounding-box diagonal");
  // the target (--ratio, --faces, --error) and the options both stages share are set above
  add_stage_flags(sub, stage_specs("simplify"), a->simplify,
                  {.skip = {"ratio", "faces", "max_error", "normals", "normal_angle"}});
  a->simplify.alias_flag(sub, "--lock-border", "lock_border", true,
                         "Keep borders and primitive boundaries (the default)");
  a->simplify.alias_flag(sub, "--ignore-seams", "preserve_seams", false,
                         "Let seam vertices collapse across seams within a primitive (the same "
                         "as --no-preserve-seams)");
  a->simplify.alias_option(sub, "--remesh", "remesh_iterations", OptionType::integer,
                           "Remesh over the input vertices toward even edges at the same face "
                           "count, within the decimation's error: iterations (default 0 = off; "
                           "CAD meshes: 5; the same as --remesh-iterations)");
  a->simplify.alias_flag(sub, "--no-measure", "measure_error", false,
                         "Skip measuring the Hausdorff distance to the input (the report then "
                         "gives -1; saves about 40% of the time on large scans); the distance "
                         "cap and --error measure anyway, so give --max-distance 0 with it");
  sub->add_flag("--quality", a->quality,
                "Rounder triangles at about the same distance: --min-angle 15 --max-valence 8 "
                "--flip-angle 30 --flip-error-growth 1 --crease-refine --remesh 5 (options given "
                "explicitly win); add --improve to finish with improve");
  sub->add_flag("--improve", a->improve,
                "Improve the triangles afterwards (see `fairmesh improve --help`)");
  add_improve_flags(sub, a->improve_options, {.skip = {"lock_border"}});
  add_stage_options(sub, a->command,
                    "Write a JSON report (faces, Hausdorff error, timings, warnings)");
  sub->callback(
      [a, &ctx] { ctx.exit_code = guarded([&] { return run_simplify(*a, ctx.flags); }); });
}

}  // namespace fairmesh::cli
