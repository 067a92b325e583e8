// Pipeline adapters of the simplify and improve stages: typed option specs and
// a Stage wrapping simplify(Mesh&) / improve(Mesh&). `improve` after `simplify`
// in a pipeline uses the mesh before simplification as its reference.

#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "fairmesh/core/error.hpp"
#include "fairmesh/algorithms/improve.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "fairmesh/algorithms/simplify.hpp"
#include "pipeline/stages_internal.hpp"

namespace fairmesh::detail {

namespace {

double number(const StageOptions& o, const char* name) {
  const auto& v = o.at(name);
  if (const auto* d = std::get_if<double>(&v)) return *d;
  if (const auto* i = std::get_if<long long>(&v)) return static_cast<double>(*i);
  throw InvalidArgument(std::string("option '") + name + "' is not a number");
}
bool flag(const StageOptions& o, const char* name) {
  return std::get<bool>(o.at(name));
}
long long integer(const StageOptions& o, const char* name) {
  return std::get<long long>(o.at(name));
}
const std::string& text(const StageOptions& o, const char* name) {
  return std::get<std::string>(o.at(name));
}

OptionSpec spec(std::string name, OptionType type, std::string help, OptionValue def,
                double min = -std::numeric_limits<double>::infinity(),
                double max = std::numeric_limits<double>::infinity(), bool min_exclusive = false,
                std::vector<std::string> choices = {}) {
  OptionSpec o;
  o.name = std::move(name);
  o.type = type;
  o.help = std::move(help);
  o.default_value = std::move(def);
  o.min = min;
  o.max = max;
  o.min_exclusive = min_exclusive;
  o.choices = std::move(choices);
  return o;
}

void add_warnings(StageReport& r, const std::vector<std::string>& warnings) {
  r.warnings.insert(r.warnings.end(), warnings.begin(), warnings.end());
}

class SimplifyStage : public Stage {
 public:
  explicit SimplifyStage(SimplifyOptions o) : options_(o) {}
  [[nodiscard]] std::string name() const override { return "simplify"; }
  [[nodiscard]] bool changes_connectivity() const override { return true; }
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

}  // namespace

SimplifyOptions simplify_options(double ratio, long long faces, double max_error) {
  SimplifyOptions o;
  const int targets = (faces > 0 ? 1 : 0) + (max_error > 0 ? 1 : 0);
  if (targets > 1 || (targets == 1 && ratio != 0.5 && ratio != 0.0))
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
  return o;
}

StageInfo simplify_stage_info() {
  StageInfo info;
  info.name = "simplify";
  info.summary =
      "quadric edge-collapse simplification keeping UV/normal/material seams and attributes";
  info.options = {
      spec("ratio", OptionType::number, "share of the faces to keep (0, 1]", 0.5, 0.0, 1.0, true),
      spec("faces", OptionType::integer, "target face count instead of a ratio (0 = unused)", 0LL,
           0.0),
      spec("max_error", OptionType::number,
           "collapse while the error stays below this, relative to the bounding-box diagonal (0 = "
           "unused)",
           0.0, 0.0),
      spec("lock_border", OptionType::boolean, "keep boundaries and borders between primitives",
           true),
      spec("preserve_seams", OptionType::boolean, "collapse seam vertices only along their seam",
           true),
      spec("max_normal_deviation", OptionType::number,
           "largest face-normal change per collapse (degrees)", 60.0, 0.0, 180.0, true),
      spec("min_angle", OptionType::number,
           "reject collapses creating smaller angles (degrees, 0 = off)", 0.0, 0.0, 59.0),
      spec("max_valence", OptionType::integer,
           "reject collapses raising a valence above this (0 = off)", 0LL, 0.0),
      spec("flip_angle", OptionType::number,
           "flip edges of flat regions (faces within this many degrees) toward larger angles (0 "
           "= off)",
           0.0, 0.0, 89.0),
      spec("flip_tolerance", OptionType::number,
           "largest surface change of the flips, relative to the bounding-box diagonal", 1e-6, 0.0),
      spec("flip_error_growth", OptionType::number,
           "also flip while the faces' distance to the input stays within this multiple of the "
           "decimation's own error (0 = off)",
           0.0, 0.0),
      spec("crease_refine", OptionType::boolean,
           "split crease edges of thin strips at input crease vertices, collapse elsewhere back "
           "to the target",
           false),
      spec("crease_angle", OptionType::number,
           "dihedral angle above which an input edge is a crease for crease_refine (degrees)", 45.0,
           0.0, 180.0, true),
      spec("crease_aspect", OptionType::number,
           "crease_refine splits crease edges longer than this times their triangles' height", 2.0,
           1.0, std::numeric_limits<double>::infinity(), true),
      spec("remesh_iterations", OptionType::integer,
           "remesh over the input vertices toward even edges at the same face count "
           "(iterations, 0 = off)",
           0LL, 0.0, 100.0),
      spec("remesh_error_growth", OptionType::number,
           "remeshing: multiple of the decimation's own estimated error its faces stay within", 1.0,
           0.0, std::numeric_limits<double>::infinity(), true),
      spec("measure_error", OptionType::boolean,
           "measure the two-sided Hausdorff distance of the result to the input for the report",
           true),
      spec("normals", OptionType::choice,
           "NORMAL streams: keep (seams), recompute (rebuilt, hard above normal_angle, TANGENT "
           "dropped), auto (recompute flat-shaded input as flat)",
           std::string("auto"), 0, 0, false, {"auto", "keep", "recompute"}),
      spec("normal_angle", OptionType::number,
           "normals=recompute: hard-edge angle between face normals (degrees; 0 = flat)", 30.0, 0.0,
           180.0),
  };
  info.create = [](const StageOptions& o) {
    SimplifyOptions s =
        simplify_options(number(o, "ratio"), integer(o, "faces"), number(o, "max_error"));
    s.lock_border = flag(o, "lock_border");
    s.preserve_seams = flag(o, "preserve_seams");
    s.max_normal_deviation = number(o, "max_normal_deviation");
    s.min_angle = number(o, "min_angle");
    s.max_valence = static_cast<int>(integer(o, "max_valence"));
    s.flip_angle = number(o, "flip_angle");
    s.flip_tolerance = number(o, "flip_tolerance");
    s.flip_error_growth = number(o, "flip_error_growth");
    s.crease_refine = flag(o, "crease_refine");
    s.crease_angle = number(o, "crease_angle");
    s.crease_aspect = number(o, "crease_aspect");
    s.remesh_iterations = static_cast<int>(integer(o, "remesh_iterations"));
    s.remesh_error_growth = number(o, "remesh_error_growth");
    s.measure_error = flag(o, "measure_error");
    const std::string normals = text(o, "normals");
    s.normals = normals == "keep"        ? NormalHandling::keep
                : normals == "recompute" ? NormalHandling::recompute
                                         : NormalHandling::automatic;
    s.normal_angle = number(o, "normal_angle");
    validate(s);
    return std::make_unique<SimplifyStage>(s);
  };
  return info;
}

ShapeTargets shape_targets(const std::string& s) {
  if (s == "uniform_normal") return ShapeTargets::uniform_normal;
  if (s == "cotangent") return ShapeTargets::cotangent;
  if (s == "zero") return ShapeTargets::zero;
  throw InvalidArgument("improve: unknown shape targets '" + s +
                        "' (uniform_normal, cotangent, zero)");
}

Projection projection(const std::string& s) {
  if (s == "none") return Projection::none;
  if (s == "project") return Projection::project;
  if (s == "project_and_resolve") return Projection::project_and_resolve;
  throw InvalidArgument("improve: unknown projection '" + s +
                        "' (none, project, project_and_resolve)");
}

StageInfo improve_stage_info() {
  const ImproveOptions d;
  StageInfo info;
  info.name = "improve";
  info.summary =
      "regular triangles by one global uniform-Laplacian solve, same connectivity, error bounded "
      "against the "
      "mesh before simplification";
  info.options = {
      spec("shape", OptionType::choice, "Laplacian targets keeping the shape",
           std::string(d.shape == ShapeTargets::cotangent ? "cotangent"
                       : d.shape == ShapeTargets::zero    ? "zero"
                                                          : "uniform_normal"),
           0, 0, false, {"uniform_normal", "cotangent", "zero"}),
      spec("fidelity", OptionType::number, "weight pulling vertices to their input positions",
           d.fidelity, 0.0),
      spec("curve_fidelity", OptionType::number, "the same for vertices on creases, seams, borders",
           d.curve_fidelity, 0.0, std::numeric_limits<double>::infinity(), true),
      spec("barycenter", OptionType::number, "weight of face barycenter rows (0 = none)",
           d.barycenter, 0.0),
      spec("density", OptionType::number, "how much of the input's vertex density to keep [0, 1]",
           d.density, 0.0, 1.0),
      spec("feature_angle", OptionType::number, "crease detection angle (degrees, 0 = none)",
           d.feature_angle, 0.0, 180.0),
      spec("lock_border", OptionType::boolean, "pin boundaries and primitive borders",
           d.lock_border),
      spec("slide_curves", OptionType::boolean, "creases, seams, borders slide along themselves",
           d.slide_curves),
      spec("projection", OptionType::choice, "projection onto the reference",
           std::string("project"), 0, 0, false, {"none", "project", "project_and_resolve"}),
      spec("max_error_growth", OptionType::number,
           "allowed growth of the distance to the reference (0 = no bound)", d.max_error_growth,
           0.0),
      spec("max_deviation", OptionType::number,
           "without reference: allowed distance to the input, relative (0 = none)", d.max_deviation,
           0.0),
      spec("normals", OptionType::choice,
           "NORMAL streams: keep (seams, re-evaluated), recompute (rebuilt, hard above "
           "normal_angle, TANGENT dropped), auto (recompute flat-shaded input as flat)",
           std::string("auto"), 0, 0, false, {"auto", "keep", "recompute"}),
      spec("normal_angle", OptionType::number,
           "normals=recompute: hard-edge angle between face normals (degrees; 0 = flat)",
           d.normal_angle, 0.0, 180.0),
      spec("repair_rounds", OptionType::integer,
           "rounds of raising weights at flips and error violations",
           static_cast<long long>(d.repair_rounds), 0.0, 100.0),
      spec("polish", OptionType::boolean,
           "after the solve, vertices of the worst triangles move on their own to round them "
           "(within the error bound)",
           d.polish),
      spec("polish_angle", OptionType::number,
           "polish triangles with a smallest angle under this (degrees)", d.polish_angle, 0.0, 60.0,
           true),
      spec("polish_ratio", OptionType::number,
           "polish triangles with a radius ratio under this [0, 1]", d.polish_ratio, 0.0, 1.0),
  };
  info.create = [](const StageOptions& o) {
    ImproveOptions s;
    s.shape = shape_targets(text(o, "shape"));
    s.fidelity = number(o, "fidelity");
    s.curve_fidelity = number(o, "curve_fidelity");
    s.barycenter = number(o, "barycenter");
    s.density = number(o, "density");
    s.feature_angle = number(o, "feature_angle");
    s.lock_border = flag(o, "lock_border");
    s.slide_curves = flag(o, "slide_curves");
    s.projection = projection(text(o, "projection"));
    const std::string normals = text(o, "normals");
    s.normals = normals == "keep"        ? NormalHandling::keep
                : normals == "recompute" ? NormalHandling::recompute
                                         : NormalHandling::automatic;
    s.normal_angle = number(o, "normal_angle");
    s.max_error_growth = number(o, "max_error_growth");
    s.max_deviation = number(o, "max_deviation");
    s.repair_rounds = static_cast<int>(integer(o, "repair_rounds"));
    s.polish = flag(o, "polish");
    s.polish_angle = number(o, "polish_angle");
    s.polish_ratio = number(o, "polish_ratio");
    validate(s);
    return std::make_unique<ImproveStage>(s);
  };
  return info;
}

}  // namespace fairmesh::detail
