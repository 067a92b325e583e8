// The "subdivide" pipeline stage: validated options -> subdivide_mesh().

#include "fairmesh/subdivision_scene.hpp"
#include "stages_internal.hpp"

namespace fairmesh::detail {

namespace {

class SubdivideStage : public Stage {
 public:
  explicit SubdivideStage(SubdivideMeshOptions options) : options_(std::move(options)) {}
  [[nodiscard]] std::string name() const override { return "subdivide"; }
  [[nodiscard]] bool changes_connectivity() const override { return true; }

  StageReport run(Mesh& mesh, const StageContext& context) const override {
    SubdivideMeshOptions o = options_;
    o.fair.solver.threads = context.threads;
    static const Progress no_progress;
    const SubdivideMeshReport r =
        subdivide_mesh(mesh, o, context.progress ? *context.progress : no_progress);
    StageReport rep;
    rep.stage = name();
    rep.note("scheme", r.scheme == SubdivisionScheme::loop      ? "loop"
                       : r.scheme == SubdivisionScheme::catmark ? "catmark"
                                                                : "bilinear");
    rep.metric("cage_vertices", static_cast<double>(r.cage_vertices));
    rep.metric("cage_faces", static_cast<double>(r.cage_faces));
    rep.metric("crease_edges", static_cast<double>(r.crease_edges));
    rep.metric("fine_vertices", static_cast<double>(r.fine_vertices));
    rep.metric("fine_faces", static_cast<double>(r.fine_faces));
    rep.metric("output_vertices", static_cast<double>(r.output_vertices));
    rep.metric("refine_seconds", r.refine_seconds);
    if (r.fair) {
      rep.metric("max_control_error", r.fair->max_control_error);
      rep.metric("rms_control_error", r.fair->rms_control_error);
      rep.metric("max_reference_distance", r.fair->max_reference_distance);
      rep.metric("residual", r.fair->residual);
      rep.metric("solve_seconds", r.solve_seconds);
      rep.note("solver", to_string(r.fair->precompute.backend));
    }
    rep.warnings = r.warnings;
    return rep;
  }

 private:
  SubdivideMeshOptions options_;
};

OptionSpec choice(std::string name, std::string help, std::string def,
                  std::vector<std::string> choices) {
  OptionSpec s;
  s.name = std::move(name);
  s.type = OptionType::choice;
  s.help = std::move(help);
  s.default_value = std::move(def);
  s.choices = std::move(choices);
  return s;
}

OptionSpec number(std::string name, std::string help, double def, double min, double max) {
  OptionSpec s;
  s.name = std::move(name);
  s.type = OptionType::number;
  s.help = std::move(help);
  s.default_value = def;
  s.min = min;
  s.max = max;
  return s;
}

}  // namespace

StageInfo subdivide_stage_info() {
  StageInfo info;
  info.name = "subdivide";
  info.summary =
      "refine every mesh as a subdivision cage (OpenSubdiv); positions from the limit or "
      "refined surface, or from a global fair solve through (interpolate) or near "
      "(approximate) the cage";
  OptionSpec levels;
  levels.name = "levels";
  levels.type = OptionType::integer;
  levels.help = "uniform refinement levels (each multiplies the faces by 4)";
  levels.default_value = 2LL;
  levels.min = 0;
  levels.max = 8;
  info.options = {
      levels,
      choice("scheme", "subdivision scheme (auto: loop for all-triangle meshes, catmark otherwise)",
             "auto", {"auto", "loop", "catmark", "bilinear"}),
      choice("mode", "where the fine positions come from", "limit",
             {"limit", "refined", "interpolate", "approximate"}),
      choice("boundary", "boundary interpolation", "edge-and-corner",
             {"none", "edge-only", "edge-and-corner"}),
      choice("fvar", "face-varying (UV) interpolation", "corners-plus1",
             {"none", "corners-only", "corners-plus1", "corners-plus2", "boundaries", "all"}),
      choice("crease_method", "decay of semi-sharp creases", "uniform", {"uniform", "chaikin"}),
      choice("weights", "interpolate/approximate: Laplacian weights", "uniform",
             {"uniform", "cotangent", "inverse_distance", "mean_value"}),
      number("barycenter_weight", "approximate: weight of the cage face barycenter rows", 1.0, 0.0,
             1e6),
      number("reference_weight", "interpolate/approximate: pull towards the limit surface", 0.0,
             0.0, 1e6),
  };
  OptionSpec tri;
  tri.name = "triangulate";
  tri.type = OptionType::boolean;
  tri.help = "write triangles (false keeps the fine quads, for OBJ/PLY/OFF)";
  tri.default_value = true;
  info.options.push_back(tri);
  info.create = [](const StageOptions& o) {
    SubdivideMeshOptions s;
    s.refinement.levels = static_cast<int>(option_integer(o, "levels"));
    const std::string& scheme = option_string(o, "scheme");
    if (scheme != "auto") s.scheme = parse_subdivision_scheme(scheme);
    s.positions = parse_subdivision_positions(option_string(o, "mode"));
    s.refinement.boundary = parse_boundary_interpolation(option_string(o, "boundary"));
    s.refinement.face_varying = parse_fvar_interpolation(option_string(o, "fvar"));
    s.refinement.crease_method = option_string(o, "crease_method") == "chaikin"
                                     ? CreaseMethod::chaikin
                                     : CreaseMethod::uniform;
    const std::string& w = option_string(o, "weights");
    s.fair.weights = w == "cotangent"          ? LaplacianWeights::cotangent
                     : w == "inverse_distance" ? LaplacianWeights::inverse_distance
                     : w == "mean_value"       ? LaplacianWeights::mean_value
                                               : LaplacianWeights::uniform;
    s.fair.barycenter_weight = option_number(o, "barycenter_weight");
    s.fair.reference_weight = option_number(o, "reference_weight");
    s.triangulate = option_bool(o, "triangulate");
    return std::make_unique<SubdivideStage>(std::move(s));
  };
  return info;
}

}  // namespace fairmesh::detail
