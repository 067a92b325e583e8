// fairmesh subdivide IN OUT [--levels K --mode M --scheme S ...]: the 'subdivide'
// stage run over every mesh of a scene (same stage and runner as
// `fairmesh run --stage subdivide:...`).

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "commands.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "stage_command.hpp"

namespace fairmesh::cli {

namespace {

struct SubdivideArgs {
  StageCommand command;  ///< files and the shared options
  int levels = 2;
  std::string scheme = "auto";
  std::string mode = "limit";
  std::string boundary = "edge-and-corner";
  std::string fvar = "corners-plus1";
  std::string crease_method = "uniform";
  bool smooth_triangles = false;
  std::string weights = "uniform";
  std::string fairness = "displacement";
  double barycenter_weight = 1.0;
  double reference_weight = 0.0;
  bool soft_pins = false;
  double control_weight = 0.0;
  bool no_feature_curves = false;
  bool no_creases = false;
  bool triangulate = false;
  bool quads = false;
  bool no_weld = false;
  long long max_faces = 67108864;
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
  if (a.triangulate && a.quads) throw InvalidArgument("give --triangulate or --quads, not both");
  const FileFormat out_format = format_from_path(a.command.output);
  const bool triangles_only = out_format == FileFormat::gltf || out_format == FileFormat::glb ||
                              out_format == FileFormat::stl;
  if (a.quads && triangles_only)
    throw InvalidArgument("--quads: " + a.command.output + " can only hold triangles");
  std::string weights = a.weights;
  std::replace(weights.begin(), weights.end(), '-', '_');

  StageCommand c = a.command;
  c.name = "subdivide";
  add_step(c, "subdivide",
           {{"levels", static_cast<long long>(a.levels)},
            {"scheme", a.scheme},
            {"mode", a.mode},
            {"boundary", a.boundary},
            {"fvar", a.fvar},
            {"crease_method", a.crease_method},
            {"smooth_triangles", a.smooth_triangles},
            {"creases", !a.no_creases},
            {"weld", !a.no_weld},
            {"max_faces", a.max_faces},
            {"weights", weights},
            {"fairness", a.fairness},
            {"pins", std::string(a.soft_pins ? "soft" : "hard")},
            {"control_weight", a.control_weight},
            {"barycenter_weight", a.barycenter_weight},
            {"reference_weight", a.reference_weight},
            {"feature_curves", !a.no_feature_curves},
            // glTF and STL hold triangles; OBJ/PLY/OFF keep the fine quads unless asked
            {"triangulate", triangles_only || a.triangulate}});
  const std::string mode = a.mode;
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
  sub->add_option("-l,--levels", a->levels, "Uniform refinement levels 0..8 (faces x4 per level)")
      ->capture_default_str();
  sub->add_option("--scheme", a->scheme,
                  "auto (loop for triangle cages, else catmark), loop, catmark, bilinear")
      ->capture_default_str();
  sub->add_option("--mode", a->mode, "limit, refined, interpolate or approximate")
      ->capture_default_str();
  sub->add_option("--boundary", a->boundary, "none, edge-only or edge-and-corner")
      ->capture_default_str();
  sub->add_option(
         "--fvar", a->fvar,
         "UV interpolation: none, corners-only, corners-plus1, corners-plus2, boundaries, all")
      ->capture_default_str();
  sub->add_option("--crease-method", a->crease_method, "uniform or chaikin")->capture_default_str();
  sub->add_flag("--smooth-triangles", a->smooth_triangles,
                "Catmull-Clark: smooth-triangle weights");
  sub->add_option("--weights", a->weights,
                  "fairness position: uniform, cotangent, inverse-distance, mean-value")
      ->capture_default_str();
  sub->add_option("--fairness", a->fairness,
                  "interpolate/approximate: displacement (thin-plate displacement of the limit "
                  "surface) or position (umbrella on the positions, --weights)")
      ->capture_default_str();
  sub->add_option("--barycenter-weight", a->barycenter_weight,
                  "approximate: weight of the face barycenter rows")
      ->capture_default_str();
  sub->add_option("--reference-weight", a->reference_weight,
                  "interpolate/approximate: pull towards the limit surface (0: none)")
      ->capture_default_str();
  sub->add_flag("--soft-pins", a->soft_pins,
                "interpolate: soft control rows instead of exact pins");
  sub->add_option("--control-weight", a->control_weight,
                  "weight of the soft control rows (default 10 with --soft-pins)");
  sub->add_flag(
      "--no-feature-curves", a->no_feature_curves,
      "interpolate/approximate: treat creases and the boundary like the rest of the surface");
  sub->add_flag("--no-creases", a->no_creases,
                "Ignore crease tags (glTF fairmesh_creases, OBJ t crease/corner)");
  sub->add_flag("--triangulate", a->triangulate,
                "OBJ/PLY/OFF: write triangles instead of the fine quads");
  sub->add_flag("--quads", a->quads,
                "OBJ/PLY/OFF: keep the fine quads (the default for these formats)");
  sub->add_flag("--no-weld", a->no_weld, "Do not merge identical positions (seams then open up)");
  sub->add_option("--max-faces", a->max_faces,
                  "Refuse refinements beyond this many fine faces per mesh")
      ->capture_default_str();
  add_stage_options(sub, a->command, "Write a JSON report (per mesh: counts, timings, errors)");
  sub->callback([a, &ctx] { ctx.exit_code = guarded([&] { return run(*a, ctx.flags); }); });
}

}  // namespace fairmesh::cli
