// fairmesh simplify IN OUT (--ratio R | --faces N | --error E) [--quality] [--improve] ...
//
// Runs the simplify stage through the stage registry (options validated exactly
// like pipeline files). `--improve` makes it the pipeline simplify -> improve:
// improve gets the mesh before simplification as its reference, as
// `fairmesh run` does.

#include <CLI/CLI.hpp>
#include <optional>

#include "commands.hpp"
#include "fairmesh/core/error.hpp"
#include "stage_args.hpp"
#include "stage_command.hpp"

namespace fairmesh::cli {

namespace {

struct SimplifyArgs {
  StageCommand command;  ///< files and the shared options
  std::optional<double> ratio, error, max_normal_deviation, min_angle, flip_angle,
      flip_error_growth, crease_angle, remesh_error_growth;
  std::optional<long long> faces, max_valence, remesh;
  bool lock_border = false, no_lock_border = false, ignore_seams = false, improve = false,
       crease_refine = false, no_measure = false, quality = false;
  ImproveArgs improve_args;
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
  const std::optional<bool> lock = lock_choice(a.lock_border, a.no_lock_border);
  StageOptions so;
  if (a.ratio) so["ratio"] = *a.ratio;
  if (a.faces) so["faces"] = *a.faces;
  if (a.error) so["max_error"] = *a.error;
  if (lock) so["lock_border"] = *lock;
  if (a.ignore_seams) so["preserve_seams"] = false;
  if (a.max_normal_deviation) so["max_normal_deviation"] = *a.max_normal_deviation;
  if (a.min_angle) so["min_angle"] = *a.min_angle;
  if (a.max_valence) so["max_valence"] = *a.max_valence;
  if (a.flip_angle) so["flip_angle"] = *a.flip_angle;
  if (a.flip_error_growth) so["flip_error_growth"] = *a.flip_error_growth;
  if (a.crease_refine) so["crease_refine"] = true;
  if (a.crease_angle) so["crease_angle"] = *a.crease_angle;
  if (a.remesh) so["remesh_iterations"] = *a.remesh;
  if (a.remesh_error_growth) so["remesh_error_growth"] = *a.remesh_error_growth;
  if (a.no_measure) so["measure_error"] = false;
  // --quality: the documented quality setting for every option not given
  if (a.quality) {
    const StageOptions preset = {{"min_angle", 15.0},     {"max_valence", 8LL},
                                 {"flip_angle", 30.0},    {"flip_error_growth", 1.0},
                                 {"crease_refine", true}, {"remesh_iterations", 5LL}};
    for (const auto& [name, value] : preset) so.emplace(name, value);
  }
  // --normals / --normal-angle (ImproveArgs) apply to both stages
  if (a.improve_args.normals) so["normals"] = *a.improve_args.normals;
  if (a.improve_args.normal_angle) so["normal_angle"] = *a.improve_args.normal_angle;
  StageCommand c = a.command;
  c.name = "simplify";
  add_step(c, "simplify", so);
  // improve gets the mesh before simplification as its reference (pipeline runner)
  if (a.improve) add_step(c, "improve", a.improve_args.options(lock));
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
  sub->add_flag("--lock-border", a->lock_border, "Keep borders and primitive boundaries (default)");
  sub->add_flag("--no-lock-border", a->no_lock_border, "Simplify borders along themselves");
  sub->add_flag("--ignore-seams", a->ignore_seams,
                "Let seam vertices collapse across seams within a primitive");
  sub->add_option("--max-normal-deviation", a->max_normal_deviation,
                  "Largest face-normal change per collapse, degrees (default 60)");
  sub->add_option("--min-angle", a->min_angle,
                  "Reject collapses creating smaller angles, degrees (default 0)");
  sub->add_option("--max-valence", a->max_valence,
                  "Reject collapses raising a valence above this (default 0 = off)");
  sub->add_option("--flip-angle", a->flip_angle,
                  "Flip edges of flat regions (faces within this many degrees) toward larger "
                  "angles (default 0 = off; CAD meshes: 1)");
  sub->add_option("--flip-error-growth", a->flip_error_growth,
                  "Also flip edges (not across --flip-angle creases) while the faces stay within "
                  "this multiple of the decimation's own error (default 0 = off; CAD meshes: 1)");
  sub->add_flag("--crease-refine", a->crease_refine,
                "Split crease edges of thin strips between creases (CAD) at input crease "
                "vertices, collapsing elsewhere back to the target (default off)");
  sub->add_option("--crease-angle", a->crease_angle,
                  "Dihedral angle above which an edge is a crease for --crease-refine, degrees "
                  "(default 45)");
  sub->add_option("--remesh", a->remesh,
                  "Remesh over the input vertices toward even edges at the same face count, "
                  "within the decimation's error: iterations (default 0 = off; CAD meshes: 5)");
  sub->add_option("--remesh-error-growth", a->remesh_error_growth,
                  "Multiple of the decimation's own error the remeshing may use (default 1; more "
                  "trades distance for rounder triangles on curved CAD faces)");
  sub->add_flag("--no-measure", a->no_measure,
                "Skip measuring the Hausdorff distance to the input (the report then gives -1; "
                "saves about 40% of the time on large scans)");
  sub->add_flag("--quality", a->quality,
                "Rounder triangles at about the same distance: --min-angle 15 --max-valence 8 "
                "--flip-angle 30 --flip-error-growth 1 --crease-refine --remesh 5 (options given "
                "explicitly win); add --improve to finish with improve");
  sub->add_flag("--improve", a->improve,
                "Improve the triangles afterwards (see `fairmesh improve --help`)");
  a->improve_args.add_to(sub);
  add_stage_options(sub, a->command,
                    "Write a JSON report (faces, Hausdorff error, timings, warnings)");
  sub->callback(
      [a, &ctx] { ctx.exit_code = guarded([&] { return run_simplify(*a, ctx.flags); }); });
}

}  // namespace fairmesh::cli
