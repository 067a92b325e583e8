// Pipeline adapters of the simplify and improve stages: typed option specs and
// a Stage wrapping simplify(Mesh&) / improve(Mesh&). `improve` after `simplify`
// in a pipeline uses the mesh before simplification as its reference.

#include <memory>
#include <string>
#include <vector>

#include "fairmesh/core/error.hpp"
#include "pipeline/stages/stage_choices.hpp"
#include "pipeline/stages_internal.hpp"

namespace fairmesh::detail {

namespace {

void add_warnings(StageReport& r, const std::vector<std::string>& warnings) {
  r.warnings.insert(r.warnings.end(), warnings.begin(), warnings.end());
}

class SimplifyStage : public Stage {
 public:
  explicit SimplifyStage(SimplifyOptions o) : options_(o) {}
  [[nodiscard]] std::string name() const override { return "simplify"; }
  [[nodiscard]] bool changes_connectivity() const override { return true; }
  /// The target (ratio or faces); the error target removes an unknown share.
  [[nodiscard]] FaceCountEstimate estimate_faces(FaceCountEstimate faces) const override {
    switch (options_.target) {
      case SimplifyTarget::ratio:
        return {faces.low * options_.ratio, faces.high * options_.ratio};
      case SimplifyTarget::faces: {
        const auto n = static_cast<double>(options_.faces);
        return {std::min(faces.low, n), std::min(faces.high, n)};
      }
      case SimplifyTarget::error:
        break;
    }
    return {std::min(faces.low, 4.0), faces.high};
  }
  StageReport run(Mesh& mesh, const StageContext& ctx) const override {
    const Progress none;
    const SimplifyReport s = simplify(mesh, options_, ctx.progress ? *ctx.progress : none);
    StageReport r;
    r.metric("input_faces", static_cast<double>(s.input_faces));
    r.metric("output_faces", static_cast<double>(s.output_faces));
    r.metric("input_vertices", static_cast<double>(s.input_vertices));
    r.metric("output_vertices", static_cast<double>(s.output_vertices));
    r.metric("collapses", static_cast<double>(s.collapses));
    r.metric("flips", static_cast<double>(s.flips));
    r.metric("crease_splits", static_cast<double>(s.crease_splits));
    r.metric("normals_recomputed", s.normals_recomputed ? 1.0 : 0.0);
    r.metric("crease_collapses", static_cast<double>(s.crease_collapses));
    r.metric("remesh_splits", static_cast<double>(s.remesh_splits));
    r.metric("remesh_collapses", static_cast<double>(s.remesh_collapses));
    r.metric("remesh_flips", static_cast<double>(s.remesh_flips));
    r.metric("remesh_moves", static_cast<double>(s.remesh_moves));
    r.metric("decimation_error_relative",
             s.decimation_error >= 0 && s.diagonal > 0 ? s.decimation_error / s.diagonal : -1.0);
    r.metric("locked_vertices", static_cast<double>(s.locked_vertices));
    r.metric("seam_edges", static_cast<double>(s.seam_edges));
    r.metric("hausdorff_relative", s.hausdorff_relative);
    r.metric("rms_relative", s.rms_relative);
    r.metric("target_reached", s.target_reached ? 1.0 : 0.0);
    r.metric("distance_limited", s.distance_limited ? 1.0 : 0.0);
    r.metric("folds", static_cast<double>(s.folds));
    r.metric("attempts", static_cast<double>(s.attempts));
    r.metric("decimation_seconds", s.seconds);
    add_warnings(r, s.warnings);
    return r;
  }

 private:
  SimplifyOptions options_;
};

class ImproveStage : public Stage {
 public:
  explicit ImproveStage(ImproveOptions o) : options_(o) {}
  [[nodiscard]] std::string name() const override { return "improve"; }
  StageReport run(Mesh& mesh, const StageContext& ctx) const override {
    const Progress none;
    ImproveOptions o = options_;
    o.solver.threads = ctx.threads;
    const ImproveReport s = improve(mesh, o, ctx.reference, ctx.progress ? *ctx.progress : none);
    StageReport r;
    r.metric("pinned_vertices", static_cast<double>(s.pinned));
    r.metric("curve_vertices", static_cast<double>(s.curve_vertices));
    r.metric("crease_edges", static_cast<double>(s.crease_edges));
    r.metric("displacement_mean", s.displacement_mean);
    r.metric("displacement_max", s.displacement_max);
    r.metric("error_bound", s.error_bound);
    r.metric("input_error", s.input_error);
    r.metric("output_error", s.output_error);
    r.metric("stiffened_vertices", static_cast<double>(s.stiffened_vertices));
    r.metric("restored_vertices", static_cast<double>(s.restored_vertices));
    r.metric("polished_vertices", static_cast<double>(s.polished_vertices));
    r.metric("polish_undone", static_cast<double>(s.polish_undone));
    r.metric("polish_rounds", static_cast<double>(s.polish_rounds));
    r.metric("bad_faces_final", static_cast<double>(s.bad_faces_final));
    r.metric("folds", static_cast<double>(s.folds));
    r.metric("folds_unguarded", static_cast<double>(s.folds_unguarded));
    r.metric("guard_limited_vertices", static_cast<double>(s.guard_limited));
    r.metric("residual", s.residual);
    r.metric("normals_recomputed", s.normals_recomputed ? 1.0 : 0.0);
    r.metric("repair_rounds", static_cast<double>(s.repair_rounds));
    r.metric("error_rounds", static_cast<double>(s.error_rounds));
    r.metric("solve_seconds", s.solve_seconds);
    r.metric("projection_seconds", s.projection_seconds);
    r.metric("polish_seconds", s.polish_seconds);
    r.note("reference", ctx.reference ? "reference mesh" : "input surface");
    add_warnings(r, s.warnings);
    return r;
  }

 private:
  ImproveOptions options_;
};

// simplify's target: one of ratio, faces (> 0) and max_error (> 0); ratio may stay at its
// default (or 0) when another is given.
void set_target(SimplifyOptions& o, double ratio, long long faces, double max_error) {
  const int targets = (faces > 0 ? 1 : 0) + (max_error > 0 ? 1 : 0);
  if (targets > 1 || (targets == 1 && ratio != SimplifyOptions{}.ratio && ratio != 0.0))
    throw InvalidArgument("simplify: give one target: ratio, faces or max_error");
  if (faces < 0)
    throw InvalidArgument("simplify: faces must be positive, got " + std::to_string(faces));
  if (faces > 0) {
    o.target = SimplifyTarget::faces;
    o.faces = static_cast<std::size_t>(faces);
  } else if (max_error > 0) {
    o.target = SimplifyTarget::error;
    o.max_error = max_error;
  } else {
    o.target = SimplifyTarget::ratio;
    o.ratio = ratio;
  }
}

// ratio, faces and max_error select SimplifyOptions::target together (set_target() in the
// table's finish); each reads back as unused (its default, 0) under another target.
void bind_target(OptionTable<SimplifyOptions>& t) {
  t.custom(option_spec("ratio", OptionType::number, "share of the faces to keep (0, 1]",
                       {.min = 0.0, .max = 1.0, .min_exclusive = true}),
           [](const SimplifyOptions& o) -> OptionValue {
             return o.target == SimplifyTarget::ratio ? o.ratio : SimplifyOptions{}.ratio;
           },
           {});
  t.custom(option_spec("faces", OptionType::integer,
                       "target face count instead of a ratio (0 = unused)", {.min = 0.0}),
           [](const SimplifyOptions& o) -> OptionValue {
             return o.target == SimplifyTarget::faces ? static_cast<long long>(o.faces) : 0LL;
           },
           {});
  t.custom(option_spec("max_error", OptionType::number,
                       "collapse while the error stays below this, relative to the bounding-box "
                       "diagonal (0 = unused)",
                       {.min = 0.0}),
           [](const SimplifyOptions& o) -> OptionValue {
             return o.target == SimplifyTarget::error ? o.max_error : 0.0;
           },
           {});
  t.number("max_distance",
           "ratio and faces targets stop at this measured distance to the input, relative to "
           "the mesh's bounding-box diagonal (more faces are kept; 0 = no cap)",
           [](auto& o) -> auto& { return o.max_distance; }, {.min = 0.0});
  t.finish([](SimplifyOptions& o, const StageOptions& v) {
    set_target(o, option_number(v, "ratio"), option_integer(v, "faces"),
               option_number(v, "max_error"));
  });
}

}  // namespace

const OptionTable<SimplifyOptions>& simplify_option_table() {
  static const OptionTable<SimplifyOptions> table = [] {
    OptionTable<SimplifyOptions> t("simplify");
    bind_target(t);
    t.boolean(
        "lock_border", "keep boundaries and borders between primitives",
        [](auto& o) -> auto& { return o.lock_border; });
    t.boolean(
        "preserve_seams", "collapse seam vertices only along their seam",
        [](auto& o) -> auto& { return o.preserve_seams; });
    t.number("max_normal_deviation", "largest face-normal change per collapse (degrees)",
             [](auto& o) -> auto& { return o.max_normal_deviation; },
             {.min = 0.0, .max = 180.0, .min_exclusive = true});
    t.number("min_angle", "reject collapses creating smaller angles (degrees, 0 = off)",
             [](auto& o) -> auto& { return o.min_angle; }, {0.0, 59.0});
    t.integer("max_valence", "reject collapses raising a valence above this (0 = off)",
              [](auto& o) -> auto& { return o.max_valence; }, {.min = 0.0});
    t.number("flip_angle",
             "flip edges of flat regions (faces within this many degrees) toward larger angles "
             "(0 = off)",
             [](auto& o) -> auto& { return o.flip_angle; }, {0.0, 89.0});
    t.number("flip_tolerance",
             "largest surface change of the flips, relative to the bounding-box diagonal",
             [](auto& o) -> auto& { return o.flip_tolerance; }, {.min = 0.0});
    t.number("flip_error_growth",
             "also flip while the faces' distance to the input stays within this multiple of the "
             "decimation's own error (0 = off)",
             [](auto& o) -> auto& { return o.flip_error_growth; }, {.min = 0.0});
    t.boolean(
        "crease_refine",
        "split crease edges of thin strips at input crease vertices, collapse elsewhere "
        "back to the target",
        [](auto& o) -> auto& { return o.crease_refine; });
    t.number("crease_angle",
             "dihedral angle above which an input edge is a crease for crease_refine (degrees)",
             [](auto& o) -> auto& { return o.crease_angle; },
             {.min = 0.0, .max = 180.0, .min_exclusive = true});
    t.number("crease_aspect",
             "crease_refine splits crease edges longer than this times their triangles' height",
             [](auto& o) -> auto& { return o.crease_aspect; }, {.min = 1.0, .min_exclusive = true});
    t.integer("remesh_iterations",
              "remesh over the input vertices toward even edges at the same face count "
              "(iterations, 0 = off)",
              [](auto& o) -> auto& { return o.remesh_iterations; }, {0.0, 100.0});
    t.number("remesh_error_growth",
             "remeshing: multiple of the decimation's own estimated error its faces stay within",
             [](auto& o) -> auto& { return o.remesh_error_growth; },
             {.min = 0.0, .min_exclusive = true});
    t.boolean(
        "measure_error",
        "measure the two-sided Hausdorff distance of the result to the input for the report",
        [](auto& o) -> auto& { return o.measure_error; });
    t.choice(
        "normals",
        "NORMAL streams: keep (seams), recompute (rebuilt, hard above normal_angle, TANGENT "
        "dropped), auto (recompute flat-shaded input as flat)",
        [](auto& o) -> auto& { return o.normals; }, normal_handling_choices());
    t.number("normal_angle",
             "normals=recompute: hard-edge angle between face normals (degrees; 0 = flat)",
             [](auto& o) -> auto& { return o.normal_angle; }, {0.0, 180.0});
    return t;
  }();
  return table;
}

StageInfo simplify_stage_info() {
  StageInfo info;
  info.name = "simplify";
  info.summary =
      "quadric edge-collapse simplification keeping UV/normal/material seams and attributes";
  info.options = simplify_option_table().specs();
  info.create = [](const StageOptions& o) {
    const SimplifyOptions s = simplify_option_table().from(o);
    validate(s);
    return std::make_unique<SimplifyStage>(s);
  };
  return info;
}

const OptionTable<ImproveOptions>& improve_option_table() {
  static const OptionTable<ImproveOptions> table = [] {
    OptionTable<ImproveOptions> t("improve");
    t.choice(
        "shape", "Laplacian targets keeping the shape", [](auto& o) -> auto& { return o.shape; },
        Choices<ShapeTargets>{{"uniform_normal", ShapeTargets::uniform_normal},
                              {"cotangent", ShapeTargets::cotangent},
                              {"zero", ShapeTargets::zero}});
    t.number("fidelity", "weight pulling vertices to their input positions",
             [](auto& o) -> auto& { return o.fidelity; }, {.min = 0.0});
    t.number("curve_fidelity", "the same for vertices on creases, seams, borders",
             [](auto& o) -> auto& { return o.curve_fidelity; },
             {.min = 0.0, .min_exclusive = true});
    t.number("barycenter", "weight of face barycenter rows (0 = none)",
             [](auto& o) -> auto& { return o.barycenter; }, {.min = 0.0});
    t.number("density", "how much of the input's vertex density to keep [0, 1]",
             [](auto& o) -> auto& { return o.density; }, {0.0, 1.0});
    t.number("feature_angle", "crease detection angle (degrees, 0 = none)",
             [](auto& o) -> auto& { return o.feature_angle; }, {0.0, 180.0});
    t.boolean(
        "lock_border", "pin boundaries and primitive borders",
        [](auto& o) -> auto& { return o.lock_border; });
    t.boolean(
        "slide_curves", "creases, seams, borders slide along themselves",
        [](auto& o) -> auto& { return o.slide_curves; });
    t.choice(
        "projection", "projection onto the reference",
        [](auto& o) -> auto& { return o.projection; },
        Choices<Projection>{{"none", Projection::none},
                            {"project", Projection::project},
                            {"project_and_resolve", Projection::project_and_resolve}});
    t.number("max_error_growth", "allowed growth of the distance to the reference (0 = no bound)",
             [](auto& o) -> auto& { return o.max_error_growth; }, {.min = 0.0});
    t.number("max_deviation",
             "without reference: allowed distance to the input, relative (0 = none)",
             [](auto& o) -> auto& { return o.max_deviation; }, {.min = 0.0});
    t.choice(
        "normals",
        "NORMAL streams: keep (seams, re-evaluated), recompute (rebuilt, hard above "
        "normal_angle, TANGENT dropped), auto (recompute flat-shaded input as flat)",
        [](auto& o) -> auto& { return o.normals; }, normal_handling_choices());
    t.number("normal_angle",
             "normals=recompute: hard-edge angle between face normals (degrees; 0 = flat)",
             [](auto& o) -> auto& { return o.normal_angle; }, {0.0, 180.0});
    t.integer("repair_rounds", "rounds of raising weights at flips and error violations",
              [](auto& o) -> auto& { return o.repair_rounds; }, {0.0, 100.0});
    t.boolean(
        "polish",
        "after the solve, vertices of the worst triangles move on their own to round them "
        "(within the error bound)",
        [](auto& o) -> auto& { return o.polish; });
    t.number("polish_angle", "polish triangles with a smallest angle under this (degrees)",
             [](auto& o) -> auto& { return o.polish_angle; },
             {.min = 0.0, .max = 60.0, .min_exclusive = true});
    t.number("polish_ratio", "polish triangles with a radius ratio under this [0, 1]",
             [](auto& o) -> auto& { return o.polish_ratio; }, {0.0, 1.0});
    return t;
  }();
  return table;
}

StageInfo improve_stage_info() {
  StageInfo info;
  info.name = "improve";
  info.summary =
      "regular triangles by one global uniform-Laplacian solve, same connectivity, error bounded "
      "against the "
      "mesh before simplification";
  info.options = improve_option_table().specs();
  info.create = [](const StageOptions& o) {
    const ImproveOptions s = improve_option_table().from(o);
    validate(s);
    return std::make_unique<ImproveStage>(s);
  };
  return info;
}

}  // namespace fairmesh::detail
