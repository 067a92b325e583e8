// fairmesh subdivide IN OUT --levels K [...]: refine every mesh of a scene as a
// subdivision cage (OpenSubdiv), positions from the limit / refined surface or
// from the global least-squares modes (interpolate / approximate).

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "fairmesh/error.hpp"
#include "fairmesh/io.hpp"
#include "fairmesh/subdivision_scene.hpp"
#include "progress_display.hpp"

namespace fairmesh::cli {

namespace {

struct SubdivideArgs {
  std::string in, out;
  int levels = 2;
  std::string scheme = "auto";
  std::string mode = "limit";
  std::string boundary = "edge-and-corner";
  std::string fvar = "corners-plus1";
  std::string crease_method = "uniform";
  bool smooth_triangles = false;
  std::string weights = "uniform";
  double barycenter_weight = 1.0;
  double reference_weight = 0.0;
  bool soft_pins = false;
  double control_weight = 0.0;
  bool no_feature_curves = false;
  bool triangulate = false;
  bool quads = false;
  bool no_weld = false;
  std::size_t max_faces = std::size_t{1} << 26;
  std::vector<std::string> meshes;
  std::string report;
  bool in_place = false;
};

bool selected(const std::vector<std::string>& wanted, const Mesh& mesh, std::size_t index) {
  if (wanted.empty()) return true;
  for (const auto& w : wanted)
    if (w == mesh.name || w == std::to_string(index)) return true;
  return false;
}

const char* scheme_name(SubdivisionScheme s) {
  switch (s) {
    case SubdivisionScheme::loop:
      return "loop";
    case SubdivisionScheme::bilinear:
      return "bilinear";
    case SubdivisionScheme::catmark:
      break;
  }
  return "catmark";
}

LaplacianWeights parse_weights(const std::string& w) {
  if (w == "uniform") return LaplacianWeights::uniform;
  if (w == "cotangent") return LaplacianWeights::cotangent;
  if (w == "inverse-distance") return LaplacianWeights::inverse_distance;
  if (w == "mean-value") return LaplacianWeights::mean_value;
  throw InvalidArgument("unknown --weights '" + w +
                        "' (expected uniform, cotangent, inverse-distance or mean-value)");
}

int run(const SubdivideArgs& a, const GlobalFlags& flags) {
  // ---- options (all checked before any work)
  if (a.levels < 0 || a.levels > 10) throw InvalidArgument("--levels must be in 0..10");
  SubdivideMeshOptions o;
  if (a.scheme != "auto") o.scheme = parse_subdivision_scheme(a.scheme);
  o.positions = parse_subdivision_positions(a.mode);
  o.refinement.levels = a.levels;
  o.refinement.boundary = parse_boundary_interpolation(a.boundary);
  o.refinement.face_varying = parse_fvar_interpolation(a.fvar);
  if (a.crease_method != "uniform" && a.crease_method != "chaikin")
    throw InvalidArgument("unknown --crease-method '" + a.crease_method + "' (expected uniform or chaikin)");
  o.refinement.crease_method = a.crease_method == "chaikin" ? CreaseMethod::chaikin : CreaseMethod::uniform;
  o.refinement.triangle_subdivision = a.smooth_triangles ? TriangleSubdivision::smooth : TriangleSubdivision::catmark;
  o.refinement.max_fine_faces = a.max_faces;
  o.fair.weights = parse_weights(a.weights);
  if (a.barycenter_weight < 0 || a.reference_weight < 0 || a.control_weight < 0)
    throw InvalidArgument("weights must be >= 0");
  o.fair.barycenter_weight = a.barycenter_weight;
  o.fair.reference_weight = a.reference_weight;
  o.fair.hard_pins = !a.soft_pins;
  o.fair.control_weight = a.soft_pins && a.control_weight == 0.0 ? 10.0 : a.control_weight;
  if (a.no_feature_curves) {
    o.fair.feature_sharpness = std::numeric_limits<double>::infinity();
    o.fair.boundary_features = false;
  }
  o.cage.weld = !a.no_weld;
  if (a.triangulate && a.quads) throw InvalidArgument("give --triangulate or --quads, not both");
  const FileFormat out_format = format_from_path(a.out);
  const bool gltf_out = out_format == FileFormat::gltf || out_format == FileFormat::glb;
  if (a.quads && (gltf_out || out_format == FileFormat::stl))
    throw InvalidArgument("--quads: " + a.out + " can only hold triangles");
  // glTF and STL hold triangles; OBJ/PLY/OFF keep the fine quads unless asked
  o.triangulate = gltf_out || out_format == FileFormat::stl || a.triangulate;
  check_not_input(a.in, a.out, a.in_place);

  ProgressDisplay display(flags.quiet);
  Progress hooks = display.hooks();
  Scene scene = read_scene(a.in);
  for (const auto& w : scene.warnings) display.log("fairmesh: warning: " + w);

  nlohmann::json report = nlohmann::json::object();
  report["input"] = a.in;
  report["output"] = a.out;
  report["levels"] = a.levels;
  report["mode"] = a.mode;
  report["meshes"] = nlohmann::json::array();
  std::size_t processed = 0, faces_out = 0;
  for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
    Mesh& mesh = scene.meshes[m];
    const bool has_surface = std::any_of(mesh.primitives.begin(), mesh.primitives.end(),
                                         [](const Primitive& p) { return p.is_surface() && p.face_count() > 0; });
    if (!selected(a.meshes, mesh, m) || !has_surface) continue;
    hooks.report("mesh " + std::to_string(m + 1) + "/" + std::to_string(scene.meshes.size()), 0.0);
    SubdivideMeshOptions mo = o;
    mo.creases = crease_tags_from_scene(scene, m);
    const SubdivideMeshReport r = subdivide_mesh(mesh, mo, hooks);
    ++processed;
    std::size_t f = 0;
    for (const auto& p : mesh.primitives)
      if (p.is_surface()) f += p.face_count();
    faces_out += f;
    nlohmann::json jm = {{"mesh", m},
                         {"name", mesh.name},
                         {"scheme", scheme_name(r.scheme)},
                         {"cage_vertices", r.cage_vertices},
                         {"cage_faces", r.cage_faces},
                         {"crease_edges", r.crease_edges},
                         {"fine_vertices", r.fine_vertices},
                         {"fine_faces", r.fine_faces},
                         {"output_vertices", r.output_vertices},
                         {"output_faces", f},
                         {"refine_seconds", r.refine_seconds},
                         {"rebuild_seconds", r.rebuild_seconds},
                         {"warnings", r.warnings}};
    if (r.fair) {
      jm["solve_seconds"] = r.solve_seconds;
      jm["solver"] = to_string(r.fair->precompute.backend);
      jm["residual"] = r.fair->residual;
      jm["max_control_error"] = r.fair->max_control_error;
      jm["rms_control_error"] = r.fair->rms_control_error;
      jm["max_reference_distance"] = r.fair->max_reference_distance;
      jm["feature_vertices"] = r.fair->feature_vertices;
    }
    report["meshes"].push_back(jm);
    for (const auto& w : r.warnings) display.log("fairmesh: warning: " + w);
    std::string line = "fairmesh: " + (mesh.name.empty() ? "mesh " + std::to_string(m) : "'" + mesh.name + "'") +
                       ": " + scheme_name(r.scheme) + ", " + std::to_string(r.cage_faces) + " -> " +
                       std::to_string(f) + " faces";
    if (r.fair)
      line += ", " + a.mode + " solve " + std::to_string(r.solve_seconds).substr(0, 5) + " s, max control error " +
              std::to_string(r.fair->max_control_error);
    display.log(line);
  }
  display.finish();
  hooks.check();
  if (processed == 0)
    throw InputError(a.in + (a.meshes.empty() ? ": has no surface meshes to subdivide"
                                              : ": none of the --mesh names or indices matched a surface mesh"));
  write_scene(scene, a.out, {.allow_overwrite_input = a.in_place});
  if (!a.report.empty()) write_text_file(a.report, report.dump(2) + "\n");
  display.log("fairmesh: subdivided " + std::to_string(processed) + " mesh(es), " + std::to_string(faces_out) +
              " faces; wrote " + a.out);
  return exit_ok;
}

}  // namespace

void add_subdivide_command(CLI::App& app, CommandContext& ctx) {
  auto a = std::make_shared<SubdivideArgs>();
  auto* sub = app.add_subcommand("subdivide", "Refine meshes as subdivision cages (OpenSubdiv) or fair them on subdivision connectivity");
  sub->footer(
      "Modes: limit (OpenSubdiv limit surface, exact normals), refined (level-K control points),\n"
      "interpolate (global least-squares surface through the cage vertices), approximate\n"
      "(least-squares surface keeping the cage face barycenters). Creases come from glTF\n"
      "mesh.extras.fairmesh_creases (see docs/subdivision.md).\n"
      "Example: fairmesh subdivide cage.obj smooth.glb --levels 3 --mode interpolate");
  sub->add_option("input", a->in, "Input scene or mesh file")->required();
  sub->add_option("output", a->out, "Output file (.gltf/.glb/.obj/.ply/.off/.stl)")->required();
  sub->add_option("-l,--levels", a->levels, "Uniform refinement levels (faces x4 per level)")->capture_default_str();
  sub->add_option("--scheme", a->scheme, "auto (loop for triangle cages, else catmark), loop, catmark, bilinear")
      ->capture_default_str();
  sub->add_option("--mode", a->mode, "limit, refined, interpolate or approximate")->capture_default_str();
  sub->add_option("--boundary", a->boundary, "none, edge-only or edge-and-corner")->capture_default_str();
  sub->add_option("--fvar", a->fvar, "UV interpolation: none, corners-only, corners-plus1, corners-plus2, boundaries, all")
      ->capture_default_str();
  sub->add_option("--crease-method", a->crease_method, "uniform or chaikin")->capture_default_str();
  sub->add_flag("--smooth-triangles", a->smooth_triangles, "Catmull-Clark: smooth-triangle weights");
  sub->add_option("--weights", a->weights, "interpolate/approximate: uniform, cotangent, inverse-distance, mean-value")
      ->capture_default_str();
  sub->add_option("--barycenter-weight", a->barycenter_weight, "approximate: weight of the face barycenter rows")
      ->capture_default_str();
  sub->add_option("--reference-weight", a->reference_weight,
                  "interpolate/approximate: pull towards the limit surface (0: none)")
      ->capture_default_str();
  sub->add_flag("--soft-pins", a->soft_pins, "interpolate: soft control rows instead of exact pins");
  sub->add_option("--control-weight", a->control_weight, "weight of the soft control rows (default 10 with --soft-pins)");
  sub->add_flag("--no-feature-curves", a->no_feature_curves,
                "interpolate/approximate: treat creases and the boundary like the rest of the surface");
  sub->add_flag("--triangulate", a->triangulate, "OBJ/PLY/OFF: write triangles instead of the fine quads");
  sub->add_flag("--quads", a->quads, "OBJ/PLY/OFF: keep the fine quads (the default for these formats)");
  sub->add_flag("--no-weld", a->no_weld, "Do not merge identical positions (seams then open up)");
  sub->add_option("--max-faces", a->max_faces, "Refuse refinements beyond this many fine faces per mesh")
      ->capture_default_str();
  sub->add_option("--mesh", a->meshes, "Only subdivide this mesh (name or index); repeatable");
  sub->add_option("--report", a->report, "Write a JSON report (per mesh: counts, timings, errors)");
  sub->add_flag("--in-place", a->in_place, "Allow OUT to be the input file");
  sub->callback([a, &ctx] { ctx.exit_code = guarded([&] { return run(*a, ctx.flags); }); });
}

}  // namespace fairmesh::cli
