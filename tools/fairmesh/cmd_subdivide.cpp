// fairmesh subdivide IN OUT [--levels K --mode M --scheme S ...]: the 'subdivide'
// stage run over every mesh of a scene (same stage and runner as
// `fairmesh run --stage subdivide:...`).

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <sstream>

#include "commands.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "stage_command.hpp"
#include "stage_flags.hpp"

namespace fairmesh::cli {

namespace {

struct SubdivideArgs {
  StageCommand command;  ///< files and the shared options
  StageFlags options;    ///< the stage's options (only those given)
  /// --weights also accepts dashes (inverse-distance, mean-value).
  std::optional<std::string> weights;
};

std::string count(double v) {
  return std::to_string(static_cast<long long>(v));
}

std::string number(double v) {
  std::ostringstream s;
  s.precision(3);
  s << v;
  return s.str();
}

int run(const SubdivideArgs& a, const GlobalFlags& flags) {
  StageOptions given = a.options.given();
  const FileFormat out_format = format_from_path(a.command.output);
  const auto triangulate = given.find("triangulate");
  if (triangulate != given.end() && !std::get<bool>(triangulate->second) &&
      (out_format == FileFormat::gltf || out_format == FileFormat::glb ||
       out_format == FileFormat::stl))
    throw InvalidArgument("--quads (--no-triangulate): " + a.command.output +
                          " can only hold triangles");
  if (a.weights) {
    std::string weights = *a.weights;
    std::replace(weights.begin(), weights.end(), '-', '_');
    given["weights"] = weights;
  }
  StageCommand c = a.command;
  c.name = "subdivide";
  add_step(c, "subdivide", given);
  const std::string mode = option_string(c.spec.steps.back().options, "mode");
  c.summary = [mode](const MeshReport& m, const StageReport& r) {
    std::string line =
        "fairmesh: " + (m.name.empty() ? "mesh " + std::to_string(m.mesh) : "'" + m.name + "'") +
        ": " + report_note(r, "scheme") + " " + mode + ", " +
        count(report_metric(r, "cage_faces")) + " -> " +
        std::to_string(static_cast<long long>(report_metric(r, "output_faces"))) + " faces";
    const double crease = report_metric(r, "crease_edges");
    if (crease > 0) line += ", " + count(crease) + " crease edges";
    const double err = report_metric(r, "max_control_error");
    if (!std::isnan(err))
      line += ", solve " + number(report_metric(r, "solve_seconds")) + " s, max control error " +
              number(err);
    return line;
  };
  return run_stage_command(c, flags);
}

}  // namespace

void add_subdivide_command(CLI::App& app, CommandContext& ctx) {
  auto a = std::make_shared<SubdivideArgs>();
  auto* sub = app.add_subcommand(
      "subdivide",
      "Refine meshes as subdivision cages (OpenSubdiv), optionally faired by one global solve");
  sub->footer(
      "Modes: limit (OpenSubdiv limit surface, exact normals), refined (level-K control points),\n"
      "interpolate (global least-squares surface through the cage vertices), approximate\n"
      "(least-squares surface keeping the cage face barycenters). Creases come from glTF\n"
      "mesh.extras.fairmesh_creases or OBJ 't crease' / 't corner' tags (see\n"
      "docs/subdivision.md). Same as\n"
      "'fairmesh run --stage subdivide:levels=K,mode=M IN OUT'.\n"
      "Example: fairmesh subdivide cage.glb smooth.glb --levels 3 --mode interpolate");
  sub->add_option("input", a->command.input, "Input scene or mesh file")->required();
  sub->add_option("output", a->command.output, "Output file (.gltf/.glb/.obj/.ply/.off/.stl)")
      ->required();
  add_stage_flags(sub, stage_specs("subdivide"), a->options,
                  {.skip = {"weights"}, .short_names = {{"levels", "-l"}}});
  sub->add_option("--weights", a->weights,
                  "fairness position: Laplacian weights: uniform (default), cotangent, "
                  "inverse-distance, mean-value (or with underscores)");
  a->options.alias_flag(sub, "--soft-pins", "pins", std::string("soft"),
                        "interpolate: soft control rows instead of exact pins (the same as --pins "
                        "soft; --control-weight 0 then means 10)");
  a->options.alias_flag(sub, "--quads", "triangulate", false,
                        "OBJ/PLY/OFF: keep the fine quads (the same as --no-triangulate; glTF "
                        "and STL hold triangles only)");
  a->options.alias_flag(sub, "--triangulate", "triangulate", true,
                        "Write triangles (the default, for every output format)");
  add_stage_options(sub, a->command, "Write a JSON report (per mesh: counts, timings, errors)");
  sub->callback([a, &ctx] { ctx.exit_code = guarded([&] { return run(*a, ctx.flags); }); });
}

}  // namespace fairmesh::cli
