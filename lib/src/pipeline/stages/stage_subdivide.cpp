// The "subdivide" pipeline stage: validated options -> subdivide_mesh().

#include <cmath>
#include <limits>
#include <memory>
#include <utility>

#include "fairmesh/algorithms/subdivision_scene.hpp"
#include "pipeline/stages/stage_choices.hpp"
#include "pipeline/stages_internal.hpp"

namespace fairmesh::detail {

namespace {

class SubdivideStage : public Stage {
 public:
  SubdivideStage(SubdivideMeshOptions options, bool read_creases)
      : options_(std::move(options)), read_creases_(read_creases) {}
  [[nodiscard]] std::string name() const override { return "subdivide"; }
  [[nodiscard]] bool changes_connectivity() const override { return true; }
  /// Each level multiplies the faces by 4 (Loop, or Catmull-Clark on quads made
  /// of triangle pairs) and by up to 6 at the first Catmull-Clark level on
  /// triangles (3 quads, 6 triangles each).
  [[nodiscard]] FaceCountEstimate estimate_faces(FaceCountEstimate faces) const override {
    const int levels = options_.refinement.levels;
    if (levels <= 0) return faces;
    const double growth = std::pow(4.0, levels);
    const bool loop = options_.scheme == std::optional(SubdivisionScheme::loop);
    return {faces.low * growth, faces.high * growth * (loop ? 1.0 : 1.5)};
  }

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
    rep.metric("hard_edge_creases", static_cast<double>(r.hard_edge_creases));
    rep.metric("diagonal_growth_percent", 100.0 * r.diagonal_growth);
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

// Subdivide-only choices.
const Choices<SubdivisionPositions>& position_choices() {
  static const Choices<SubdivisionPositions> c{{"limit", SubdivisionPositions::limit},
                                               {"refined", SubdivisionPositions::refined},
                                               {"interpolate", SubdivisionPositions::interpolate},
                                               {"approximate", SubdivisionPositions::approximate}};
  return c;
}
const Choices<FVarInterpolation>& fvar_choices() {
  static const Choices<FVarInterpolation> c{{"none", FVarInterpolation::none},
                                            {"corners-only", FVarInterpolation::corners_only},
                                            {"corners-plus1", FVarInterpolation::corners_plus1},
                                            {"corners-plus2", FVarInterpolation::corners_plus2},
                                            {"boundaries", FVarInterpolation::boundaries},
                                            {"all", FVarInterpolation::all}};
  return c;
}

// levels .. max_faces: how the cage is refined.
void bind_refinement(OptionTable<SubdivideStageOptions>& t) {
  t.integer("levels", "uniform refinement levels (each multiplies the faces by 4)",
            [](auto& o) -> auto& { return o.mesh.refinement.levels; }, {0.0, 8.0});
  t.optional_choice(
      "scheme", "subdivision scheme (auto: loop for all-triangle meshes, catmark otherwise)",
      [](auto& o) -> auto& { return o.mesh.scheme; }, "auto", subdivision_scheme_choices());
  t.choice(
      "mode",
      "where the fine positions come from: OpenSubdiv's limit or refined surface, or a "
      "global fair solve through (interpolate) or near (approximate) the cage",
      [](auto& o) -> auto& { return o.mesh.positions; }, position_choices());
  t.choice(
      "boundary", "boundary interpolation",
      [](auto& o) -> auto& { return o.mesh.refinement.boundary; },
      boundary_interpolation_choices());
  t.choice(
      "fvar", "face-varying (UV) interpolation",
      [](auto& o) -> auto& { return o.mesh.refinement.face_varying; }, fvar_choices());
  t.choice(
      "crease_method", "decay of semi-sharp creases",
      [](auto& o) -> auto& { return o.mesh.refinement.crease_method; },
      Choices<CreaseMethod>{{"uniform", CreaseMethod::uniform},
                            {"chaikin", CreaseMethod::chaikin}});
  t.custom(
      option_spec("smooth_triangles", OptionType::boolean,
                  "catmark: smooth-triangle weights on triangle faces"),
      [](const SubdivideStageOptions& o) -> OptionValue {
        return o.mesh.refinement.triangle_subdivision == TriangleSubdivision::smooth;
      },
      [](SubdivideStageOptions& o, const OptionValue& v) {
        o.mesh.refinement.triangle_subdivision =
            std::get<bool>(v) ? TriangleSubdivision::smooth : TriangleSubdivision::catmark;
      });
  t.boolean(
      "creases", "read crease tags (glTF mesh.extras.fairmesh_creases, OBJ t crease/corner)",
      [](auto& o) -> auto& { return o.read_creases; });
  t.number("hard_edge_angle",
           "edges where the input's normals are split and the faces meet at more than this "
           "angle become sharp creases (degrees; 180: none)",
           [](auto& o) -> auto& { return o.mesh.hard_edge_angle; }, {0.0, 180.0});
  t.boolean(
      "weld", "merge bit-identical positions into one cage vertex (seams stay closed)",
      [](auto& o) -> auto& { return o.mesh.cage.weld; });
  t.integer("max_faces", "refuse refinements beyond this many fine faces per mesh",
            [](auto& o) -> auto& { return o.mesh.refinement.max_fine_faces; }, {1.0, 1e12});
}

// weights .. fairness: the global solve of interpolate / approximate.
void bind_fair_solve(OptionTable<SubdivideStageOptions>& t) {
  t.choice(
      "weights", "fairness=position: Laplacian weights",
      [](auto& o) -> auto& { return o.mesh.fair.weights; }, laplacian_weight_choices());
  t.choice(
      "pins", "interpolate: the cage vertices are exact (hard) or weighted (soft) constraints",
      [](auto& o) -> auto& { return o.mesh.fair.hard_pins; },
      Choices<bool>{{"hard", true}, {"soft", false}});
  t.number("control_weight",
           "weight of soft control-vertex rows (pins=soft: 0 means 10; approximate: extra pull "
           "towards the cage vertices)",
           [](auto& o) -> auto& { return o.mesh.fair.control_weight; }, {0.0, 1e6});
  t.number("barycenter_weight", "approximate: weight of the cage face barycenter rows",
           [](auto& o) -> auto& { return o.mesh.fair.barycenter_weight; }, {0.0, 1e6});
  t.number("reference_weight", "interpolate/approximate: pull towards the limit surface (0: none)",
           [](auto& o) -> auto& { return o.mesh.fair.reference_weight; }, {0.0, 1e6});
  // off: no sharpness makes a feature line, and the boundary is none either
  t.custom(
      option_spec("feature_curves", OptionType::boolean,
                  "interpolate/approximate: solve sharp creases and the boundary first as "
                  "curves"),
      [](const SubdivideStageOptions& o) -> OptionValue {
        return !std::isinf(o.mesh.fair.feature_sharpness) || o.mesh.fair.boundary_features;
      },
      [](SubdivideStageOptions& o, const OptionValue& v) {
        const FairSubdivisionOptions d;
        const bool on = std::get<bool>(v);
        o.mesh.fair.feature_sharpness =
            on ? d.feature_sharpness : std::numeric_limits<double>::infinity();
        o.mesh.fair.boundary_features = on && d.boundary_features;
      });
  t.number("boundary_corner_angle",
           "interpolate/approximate: the boundary curve has a corner where it turns by more "
           "than this (degrees; 180: only sharp cage vertices)",
           [](auto& o) -> auto& { return o.mesh.fair.boundary_corner_angle; }, {0.0, 180.0});
  t.boolean(
      "triangulate", "write triangles (false keeps the fine quads, for OBJ/PLY/OFF)",
      [](auto& o) -> auto& { return o.mesh.triangulate; });
  t.choice(
      "fairness",
      "interpolate/approximate: what the solve makes fair: the displacement from the limit "
      "surface (thin plate, cotangent, area-weighted) or the positions (umbrella with "
      "`weights`)",
      [](auto& o) -> auto& { return o.mesh.fair.fairness; },
      Choices<FairnessOperator>{{"displacement", FairnessOperator::displacement},
                                {"position", FairnessOperator::position}});
  // soft pins need a weight: 0 (the default) means 10
  t.finish([](SubdivideStageOptions& o, const StageOptions&) {
    if (!o.mesh.fair.hard_pins && o.mesh.fair.control_weight == 0.0)
      o.mesh.fair.control_weight = 10.0;
  });
}

}  // namespace

const OptionTable<SubdivideStageOptions>& subdivide_option_table() {
  static const OptionTable<SubdivideStageOptions> table = [] {
    OptionTable<SubdivideStageOptions> t("subdivide");
    bind_refinement(t);
    bind_fair_solve(t);
    return t;
  }();
  return table;
}

StageInfo subdivide_stage_info() {
  StageInfo info;
  info.name = "subdivide";
  info.summary =
      "refine every mesh as a subdivision cage (OpenSubdiv); positions from the limit or "
      "refined surface, or from a global fair solve through (interpolate) or near "
      "(approximate) the cage";
  info.options = subdivide_option_table().specs();
  info.create = [](const StageOptions& o) {
    SubdivideStageOptions s = subdivide_option_table().from(o);
    return std::make_unique<SubdivideStage>(std::move(s.mesh), s.read_creases);
  };
  return info;
}

}  // namespace fairmesh::detail
