// fairmesh noise IN OUT --sigma S [--seed N] [--mode normal|isotropic] [--absolute]
// Adds seeded Gaussian noise to every surface primitive of every mesh. Each mesh
// is welded first, so seams and primitive borders stay closed; only POSITION
// streams change.

#include <CLI/CLI.hpp>
#include <cstdio>
#include <map>

#include "commands.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/eval/noise.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/scene/weld.hpp"

namespace fairmesh::cli {

namespace {

struct NoiseArgs {
  std::string in, out;
  double sigma = -1.0;
  std::uint64_t seed = 1;
  NoiseMode mode = NoiseMode::normal;
  bool absolute = false;
  bool keep_boundary = false;
  bool in_place = false;
};

int run(const NoiseArgs& a, const GlobalFlags& flags) {
  if (!(a.sigma >= 0.0) || !std::isfinite(a.sigma))
    throw InvalidArgument("--sigma must be a finite number >= 0");
  check_not_input(a.in, a.out, a.in_place);
  format_from_path(a.out);  // unknown output extension: usage error before any work

  Scene scene = read_scene(a.in);
  std::size_t processed = 0;
  for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
    Mesh& mesh = scene.meshes[m];
    if (!has_surface(mesh)) continue;
    WeldedMesh welded = weld(mesh);
    if (welded.mesh.n_faces() == 0) continue;
    const NoiseResult r = add_noise(
        welded.mesh, {.sigma = a.sigma,
                      .scale = a.absolute ? NoiseScale::absolute : NoiseScale::mean_edge_length,
                      .mode = a.mode,
                      .seed = a.seed,
                      .stream = m,
                      .displace_boundary = !a.keep_boundary});
    unweld_positions(welded, mesh);
    ++processed;
    char line[256];
    std::snprintf(line, sizeof line,
                  "mesh %zu '%s': sigma %.6g (mean edge %.6g), %zu vertices displaced, %zu kept", m,
                  mesh.name.c_str(), r.sigma, r.mean_edge_length, r.displaced, r.skipped);
    log_line(flags, line);
  }
  if (processed == 0) throw InputError(a.in + ": no triangle surface to add noise to");
  write_scene(scene, a.out, {.allow_overwrite_input = a.in_place});
  log_line(flags,
           "fairmesh: noise added to " + std::to_string(processed) + " mesh(es); wrote " + a.out);
  return exit_ok;
}

}  // namespace

void add_noise_command(CLI::App& app, CommandContext& ctx) {
  auto args = std::make_shared<NoiseArgs>();
  auto* sub = app.add_subcommand(
      "noise", "Add seeded Gaussian noise to every surface (for denoising experiments)");
  sub->footer(
      "Each mesh is welded so seams stay closed; only positions change (normals, UVs and\n"
      "all other attributes are written back untouched). Mesh k of the scene uses random\n"
      "stream k of the seed, so the output is identical on every platform.\n"
      "Example: fairmesh noise clean.glb noisy.glb --sigma 0.2 --seed 7");
  sub->add_option("input", args->in, "Input scene or mesh file")->required();
  sub->add_option("output", args->out, "Output file (format from the extension)")->required();
  sub->add_option("--sigma", args->sigma,
                  "Standard deviation: times the mean edge length of each mesh, or in mesh units "
                  "with --absolute")
      ->required();
  sub->add_option("--seed", args->seed, "Random seed (default 1)");
  const std::map<std::string, NoiseMode> modes = {{"normal", NoiseMode::normal},
                                                  {"isotropic", NoiseMode::isotropic}};
  sub->add_option("--mode", args->mode,
                  "normal: along vertex normals (default); isotropic: independently per axis")
      ->transform(CLI::CheckedTransformer(modes, CLI::ignore_case));
  sub->add_flag("--absolute", args->absolute, "--sigma is in mesh units");
  sub->add_flag("--keep-boundary", args->keep_boundary, "Do not move boundary vertices");
  sub->add_flag("--in-place", args->in_place, "Allow OUT to be the input file");
  sub->callback([args, &ctx] { ctx.exit_code = guarded([&] { return run(*args, ctx.flags); }); });
}

}  // namespace fairmesh::cli
