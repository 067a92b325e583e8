// The "subdivide" pipeline stage: validated options -> subdivide_mesh().

#include <limits>

#include "fairmesh/algorithms/subdivision_scene.hpp"
#include "pipeline/stages_internal.hpp"

namespace fairmesh::detail {

namespace {

class SubdivideStage : public Stage {
 public:
  SubdivideStage(SubdivideMeshOptions options, bool read_creases)
      : options_(std::move(options)), read_creases_(read_creases) {}
  [[nodiscard]] std::string name() const override { return "subdivide"; }
  [[nodiscard]] bool changes_connectivity() const override { return true; }

  StageReport run(Mesh& mesh, const StageContext& context) const override {
    if (!has_cage_face(mesh, options_.cage.weld)) {
      // Only degenerate faces (e.g. an exporter's placeholder primitive): there
      // is nothing to refine; the mesh is left as it is instead of failing the
      // whole file.
      StageReport rep;
      rep.stage = name();
      rep.note("scheme", "none");
      rep.metric("cage_faces", 0.0);
      rep.metric("cage_vertices", 0.0);
      rep.metric("output_faces", static_cast<double>(output_faces(mesh)));
      rep.warnings.push_back("mesh '" + mesh.name +
                             "': no non-degenerate surface face to subdivide; left unchanged");
      return rep;
    }
    SubdivideMeshOptions o = options_;
    o.fair.solver.threads = context.threads;
    // Crease tags name the source's vertices: only valid while no earlier stage
    // of the pipeline changed the connectivity (then `reference` is set).
    if (read_creases_ && !context.reference) o.creases = mesh_crease_tags(mesh);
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
    rep.metric("output_faces", static_cast<double>(output_faces(mesh)));
    rep.metric("refine_seconds", r.refine_seconds);
    rep.metric("rebuild_seconds", r.rebuild_seconds);
    if (r.fair) {
      rep.metric("max_control_error", r.fair->max_control_error);
      rep.metric("rms_control_error", r.fair->rms_control_error);
      rep.metric("max_reference_distance", r.fair->max_reference_distance);
      rep.metric("residual", r.fair->residual);
      rep.metric("feature_vertices", static_cast<double>(r.fair->feature_vertices));
      rep.metric("solve_seconds", r.solve_seconds);
      rep.note("solver", to_string(r.fair->precompute.backend));
    }
    rep.warnings = r.warnings;
    return rep;
  }

 private:
  // Whether some surface face has distinct corners (by index, and by exact
  // position when the cage welds): the faces cage_from_mesh() keeps.
  static bool has_cage_face(const Mesh& mesh, bool weld) {
    for (const Primitive& p : mesh.primitives) {
      if (!p.is_surface()) continue;
      const AttributeStream* pos = p.find("POSITION");
      if (!pos || pos->components != 3) continue;
      auto same = [&](std::uint32_t a, std::uint32_t b) {
        if (a == b) return true;
        if (!weld || a >= pos->count() || b >= pos->count()) return false;
        for (int k = 0; k < 3; ++k)
          if (pos->at(a, k) != pos->at(b, k)) return false;
        return true;
      };
      std::size_t c = 0;
      const std::size_t faces = p.face_count();
      for (std::size_t f = 0; f < faces && c < p.indices.size(); ++f) {
        const std::size_t n = p.face_sizes.empty() ? 3 : p.face_sizes[f];
        if (c + n > p.indices.size()) break;
        bool distinct = n >= 3;
        for (std::size_t i = 0; i < n && distinct; ++i)
          for (std::size_t j = i + 1; j < n && distinct; ++j)
            distinct = !same(p.indices[c + i], p.indices[c + j]);
        if (distinct) return true;
        c += n;
      }
    }
    return false;
  }
  static std::size_t output_faces(const Mesh& mesh) {
    std::size_t f = 0;
    for (const auto& p : mesh.primitives)
      if (p.is_surface()) f += p.face_count();
    return f;
  }
  SubdivideMeshOptions options_;
  bool read_creases_ = true;
};

}  // namespace

StageInfo subdivide_stage_info() {
  StageInfo info;
  info.name = "subdivide";
  info.summary =
      "refine every mesh as a subdivision cage (OpenSubdiv); positions from the limit or "
      "refined surface, or from a global fair solve through (interpolate) or near "
      "(approximate) the cage";
  info.options = {
      integer_option("levels", "uniform refinement levels (each multiplies the faces by 4)", 2, 0,
                     8),
      choice_option("scheme",
                    "subdivision scheme (auto: loop for all-triangle meshes, catmark otherwise)",
                    "auto", {"auto", "loop", "catmark", "bilinear"}),
      choice_option("mode",
                    "where the fine positions come from: OpenSubdiv's limit or refined surface, "
                    "or a global fair solve through (interpolate) or near (approximate) the cage",
                    "limit", {"limit", "refined", "interpolate", "approximate"}),
      choice_option("boundary", "boundary interpolation", "edge-and-corner",
                    {"none", "edge-only", "edge-and-corner"}),
      choice_option(
          "fvar", "face-varying (UV) interpolation", "corners-plus1",
          {"none", "corners-only", "corners-plus1", "corners-plus2", "boundaries", "all"}),
      choice_option("crease_method", "decay of semi-sharp creases", "uniform",
                    {"uniform", "chaikin"}),
      bool_option("smooth_triangles", "catmark: smooth-triangle weights on triangle faces", false),
      bool_option("creases",
                  "read crease tags (glTF mesh.extras.fairmesh_creases, OBJ t crease/corner)",
                  true),
      bool_option("weld", "merge bit-identical positions into one cage vertex (seams stay closed)",
                  true),
      integer_option("max_faces", "refuse refinements beyond this many fine faces per mesh",
                     67108864, 1, 1e12),
      choice_option("weights", "fairness=position: Laplacian weights", "uniform",
                    {"uniform", "cotangent", "inverse_distance", "mean_value"}),
      choice_option(
          "pins", "interpolate: the cage vertices are exact (hard) or weighted (soft) constraints",
          "hard", {"hard", "soft"}),
      number_option("control_weight",
                    "weight of soft control-vertex rows (pins=soft: 0 means 10; approximate: "
                    "extra pull towards the cage vertices)",
                    0.0, 0.0, 1e6),
      number_option("barycenter_weight", "approximate: weight of the cage face barycenter rows",
                    1.0, 0.0, 1e6),
      number_option("reference_weight",
                    "interpolate/approximate: pull towards the limit surface (0: none)", 0.0, 0.0,
                    1e6),
      bool_option("feature_curves",
                  "interpolate/approximate: solve sharp creases and the boundary first as curves",
                  true),
      bool_option("triangulate", "write triangles (false keeps the fine quads, for OBJ/PLY/OFF)",
                  true),
      choice_option("fairness",
                    "interpolate/approximate: what the solve makes fair: the displacement from "
                    "the limit surface (thin plate, cotangent, area-weighted) or the positions "
                    "(umbrella with `weights`)",
                    "displacement", {"displacement", "position"}),
  };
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
    s.fair.fairness = option_string(o, "fairness") == "position" ? FairnessOperator::position
                                                                 : FairnessOperator::displacement;
    s.fair.barycenter_weight = option_number(o, "barycenter_weight");
    s.fair.reference_weight = option_number(o, "reference_weight");
    s.fair.hard_pins = option_string(o, "pins") == "hard";
    const double cw = option_number(o, "control_weight");
    s.fair.control_weight = !s.fair.hard_pins && cw == 0.0 ? 10.0 : cw;
    if (!option_bool(o, "feature_curves")) {
      s.fair.feature_sharpness = std::numeric_limits<double>::infinity();
      s.fair.boundary_features = false;
    }
    s.refinement.triangle_subdivision = option_bool(o, "smooth_triangles")
                                            ? TriangleSubdivision::smooth
                                            : TriangleSubdivision::catmark;
    s.refinement.max_fine_faces = static_cast<std::size_t>(option_integer(o, "max_faces"));
    s.cage.weld = option_bool(o, "weld");
    s.triangulate = option_bool(o, "triangulate");
    return std::make_unique<SubdivideStage>(std::move(s), option_bool(o, "creases"));
  };
  return info;
}

}  // namespace fairmesh::detail
