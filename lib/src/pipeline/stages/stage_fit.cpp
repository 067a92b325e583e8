// The "fit" pipeline stage: the mesh is a subdivision cage; its vertices move so
// that its subdivision surface fits a target surface (fit_cage(): closest-point
// targets alternated with one factored least-squares solve in the cage).

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>

#include "algorithms/subdivision/cage_fitting_internal.hpp"
#include "fairmesh/algorithms/cage_fitting.hpp"
#include "fairmesh/algorithms/subdivision_scene.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "geometry/polygon.hpp"
#include "pipeline/stages/stage_choices.hpp"
#include "pipeline/stages_internal.hpp"
#include "scene/vertex_normals.hpp"

namespace fairmesh::detail {

namespace {

struct TargetSurface {
  Positions V;
  Triangles F;
  /// The target file's reader warnings (reported with every mesh fitted to it).
  std::vector<std::string> warnings;
};

std::string mesh_label(const Mesh& mesh) {
  return mesh.name.empty() ? "mesh " + std::to_string(mesh.source_mesh)
                           : "mesh '" + mesh.name + "'";
}

// Every surface face of the mesh (welded, polygons fanned) appended to `t`.
void append_surface(const Mesh& mesh, TargetSurface& t) {
  const bool has_surface =
      std::any_of(mesh.primitives.begin(), mesh.primitives.end(),
                  [](const Primitive& p) { return p.is_surface() && p.face_count() > 0; });
  if (!has_surface) return;
  const MeshCage mc = cage_from_mesh(mesh, {.weld = true, .face_varying = false});
  const auto base = static_cast<int>(t.V.rows());
  std::size_t tris = 0;
  for (std::uint32_t n : mc.cage.face_sizes) tris += n - 2;
  Positions V(t.V.rows() + mc.cage.positions.rows(), 3);
  V << t.V, mc.cage.positions;
  Triangles F(t.F.rows() + static_cast<Eigen::Index>(tris), 3);
  F.topRows(t.F.rows()) = t.F;
  Eigen::Index row = t.F.rows();
  const auto& idx = mc.cage.face_indices;
  for_each_fan_triangle(mc.cage.face_sizes, idx.size(),
                        [&](std::size_t, std::size_t a, std::size_t b, std::size_t c) {
                          F.row(row++) << base + static_cast<int>(idx[a]),
                              base + static_cast<int>(idx[b]), base + static_cast<int>(idx[c]);
                        });
  t.V = std::move(V);
  t.F = std::move(F);
}

std::string join(const std::vector<double>& v) {
  std::ostringstream s;
  s.precision(6);
  for (std::size_t i = 0; i < v.size(); ++i) s << (i ? "," : "") << v[i];
  return s.str();
}

class FitStage : public Stage {
 public:
  /// `target`: the surface of s.target, read; null: the pipeline's reference.
  FitStage(FitStageOptions s, std::shared_ptr<const TargetSurface> target)
      : s_(std::move(s)), target_(std::move(target)) {}
  [[nodiscard]] std::string name() const override { return "fit"; }
  [[nodiscard]] bool changes_connectivity() const override { return s_.output_surface; }
  [[nodiscard]] bool needs_reference() const override { return !target_; }

  StageReport run(Mesh& mesh, const StageContext& context) const override {
    static const Progress no_progress;
    const Progress& progress = context.progress ? *context.progress : no_progress;
    const std::string who = mesh_label(mesh);
    std::shared_ptr<const TargetSurface> target = target_;
    if (!target) {
      if (!context.reference)
        throw InvalidArgument(
            who +
            ": fit needs a target: give target=FILE, or run it after a stage that "
            "changes the connectivity (the mesh before that stage is the target)");
      auto t = std::make_shared<TargetSurface>();
      append_surface(*context.reference, *t);
      target = std::move(t);
    }
    if (target->F.rows() == 0) throw InputError(who + ": the fit target has no surface faces");
    if (!target_ && !target->V.allFinite())
      throw InputError(who +
                       ": the fit target (the mesh before the last connectivity change) "
                       "has a non-finite vertex position");

    MeshCage mc = cage_from_mesh(mesh, {.weld = true, .face_varying = false});
    if (!mc.cage.positions.allFinite())
      throw InputError(who + ": the cage has a non-finite vertex position");
    if (!context.reference)
      if (const CreaseTags& tags = mesh_crease_tags(mesh); !tags.empty())
        apply_crease_tags(mc, tags, tags.source);
    SubdivisionOptions so = s_.refinement;
    if (s_.scheme) {
      so.scheme = *s_.scheme;
    } else {
      const bool all_tris = std::all_of(mc.cage.face_sizes.begin(), mc.cage.face_sizes.end(),
                                        [](std::uint32_t n) { return n == 3; });
      so.scheme = all_tris ? SubdivisionScheme::loop : SubdivisionScheme::catmark;
    }
    so.compute_limit = s_.fit.fit_limit;
    const SubdivisionResult r = subdivide(mc.cage, so, progress);
    CageFitOptions fo = s_.fit;
    fo.solver.threads = context.threads;
    // the target -> fit direction is measured against a deeper triangulation of
    // the limit surface (the level-K triangles cut chords under it); a refined
    // fit's surface is the level-K polyhedron itself
    std::optional<SubdivisionResult> deeper;
    if (s_.fit.fit_limit && s_.surface_levels > 0) {
      SubdivisionOptions ds = so;
      ds.levels += s_.surface_levels;
      deeper = subdivide(mc.cage, ds, progress);
    }
    const CageFitResult fr =
        fit_cage(mc.cage, r, deeper ? *deeper : r, target->V, target->F, fo, progress);

    // Move every primitive vertex to its cage vertex's fitted position.
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      Primitive& prim = mesh.primitives[p];
      AttributeStream* pos = prim.find("POSITION");
      if (!prim.is_surface() || !pos || p >= mc.vertex_map.size()) continue;
      for (std::size_t v = 0; v < mc.vertex_map[p].size(); ++v) {
        const std::int64_t cv = mc.vertex_map[p][v];
        if (cv < 0) continue;
        for (int k = 0; k < 3; ++k)
          pos->values[v * 3 + static_cast<std::size_t>(k)] = fr.cage_positions(cv, k);
      }
    }
    // normals (and tangents, morph-target normals) from the fitted positions, per smoothing
    // group of the input normals: the input's hard edges stay hard, its UV seams smooth
    detail::rebuild_normals_per_group(
        mesh, detail::normal_groups(mesh, [&mc](std::size_t p, std::size_t v) -> std::int64_t {
          return p < mc.vertex_map.size() && v < mc.vertex_map[p].size() ? mc.vertex_map[p][v] : -1;
        }));

    const double diag = (target->V.colwise().maxCoeff() - target->V.colwise().minCoeff()).norm();
    StageReport rep;
    rep.stage = name();
    rep.note("scheme", so.scheme == SubdivisionScheme::loop      ? "loop"
                       : so.scheme == SubdivisionScheme::catmark ? "catmark"
                                                                 : "bilinear");
    rep.metric("cage_vertices", static_cast<double>(mc.cage.vertex_count()));
    rep.metric("cage_faces", static_cast<double>(mc.cage.face_count()));
    rep.metric("fine_vertices", static_cast<double>(r.positions.rows()));
    rep.metric("surface_triangles",
               static_cast<double>((deeper ? deeper->triangles : r.triangles).size() / 3));
    rep.metric("target_triangles", static_cast<double>(target->F.rows()));
    rep.metric("target_diagonal", diag);
    rep.metric("iterations", fr.iterations);
    rep.metric("converged", fr.converged ? 1.0 : 0.0);
    // fit -> target (the fine vertices against the target) keeps the plain names
    rep.metric("rms_before", fr.rms_distance.front());
    rep.metric("rms_after", fr.rms_distance.back());
    rep.metric("max_before", fr.max_distance.front());
    rep.metric("max_after", fr.max_distance.back());
    rep.metric("rms_after_percent_of_diagonal",
               diag > 0 ? 100.0 * fr.rms_distance.back() / diag : 0.0);
    // target -> fit (the target samples against the fine surface)
    rep.metric("target_rms_before", fr.target_rms_distance.front());
    rep.metric("target_rms_after", fr.target_rms_distance.back());
    rep.metric("target_max_before", fr.target_max_distance.front());
    rep.metric("target_max_after", fr.target_max_distance.back());
    rep.metric("target_rms_after_percent_of_diagonal",
               diag > 0 ? 100.0 * fr.target_rms_distance.back() / diag : 0.0);
    rep.metric("hausdorff_after", std::max(fr.max_distance.back(), fr.target_max_distance.back()));
    rep.metric("target_samples", static_cast<double>(fr.target_samples));
    rep.metric("ignored_rows", static_cast<double>(fr.ignored_rows));
    rep.metric("ignored_target_samples", static_cast<double>(fr.ignored_target_samples));
    rep.metric("tree_seconds", fr.tree_seconds);
    rep.metric("query_seconds", fr.query_seconds);
    rep.metric("solve_seconds", fr.solve_seconds);
    rep.note("mode", fr.two_sided ? "two-sided" : "one-sided");
    rep.note("rms_per_step", join(fr.rms_distance));
    rep.note("max_per_step", join(fr.max_distance));
    rep.note("target_rms_per_step", join(fr.target_rms_distance));
    rep.note("target_max_per_step", join(fr.target_max_distance));
    rep.note("objective_per_step", join(fr.objective));
    rep.note("solver", to_string(fr.precompute.backend));
    rep.warnings = target_ ? target_->warnings : std::vector<std::string>{};
    rep.warnings.insert(rep.warnings.end(), mc.warnings.begin(), mc.warnings.end());
    rep.warnings.insert(rep.warnings.end(), r.warnings.begin(), r.warnings.end());
    rep.warnings.insert(rep.warnings.end(), fr.warnings.begin(), fr.warnings.end());

    if (s_.output_surface) {
      SubdivideMeshOptions sm;
      sm.scheme = so.scheme;
      sm.refinement = s_.refinement;
      sm.positions = s_.fit.fit_limit ? SubdivisionPositions::limit : SubdivisionPositions::refined;
      // the surface the fit solved for: no creases from the cage's normals (a
      // cage's shading says nothing about the target's edges)
      sm.hard_edge_angle = 180.0;
      const SubdivideMeshReport sr = subdivide_mesh(mesh, sm, progress);
      rep.metric("output_vertices", static_cast<double>(sr.output_vertices));
      rep.warnings.insert(rep.warnings.end(), sr.warnings.begin(), sr.warnings.end());
    }
    return rep;
  }

 private:
  FitStageOptions s_;
  std::shared_ptr<const TargetSurface> target_;
};

// The surface of the target file: every surface mesh of it, in its own coordinates.
std::shared_ptr<const TargetSurface> read_target(const std::string& path) {
  const Scene scene = read_scene(path);
  auto t = std::make_shared<TargetSurface>();
  for (const Mesh& m : scene.meshes) append_surface(m, *t);
  t->warnings = scene.warnings;
  if (t->F.rows() == 0) throw InputError(path + ": has no surface faces to fit to");
  if (target_area(t->V, t->F) <= 0.0)
    throw InputError(path + ": the fit target has zero area (degenerate triangles only)");
  return t;
}

}  // namespace

const OptionTable<FitStageOptions>& fit_option_table() {
  static const OptionTable<FitStageOptions> table = [] {
    OptionTable<FitStageOptions> t("fit");
    t.text(
        "target",
        "mesh file to fit to (its surface meshes, in their own coordinates); empty: the mesh "
        "before the pipeline's last connectivity-changing stage",
        [](auto& o) -> auto& { return o.target; });
    t.integer("levels", "subdivision levels of the fitted surface",
              [](auto& o) -> auto& { return o.refinement.levels; }, {1.0, 6.0});
    t.stage_default("levels", 3LL,
                    "stage default differs from the library default because fit has always "
                    "fitted level 3 (docs/subdivision.md): its fine surface is matched against "
                    "a dense target, and level 3 has about 4x the fine vertices of "
                    "SubdivisionOptions::levels = 2");
    t.optional_choice(
        "scheme", "subdivision scheme (auto: loop for all-triangle cages, else catmark)",
        [](auto& o) -> auto& { return o.scheme; }, "auto", subdivision_scheme_choices());
    t.choice(
        "boundary", "boundary interpolation",
        [](auto& o) -> auto& { return o.refinement.boundary; }, boundary_interpolation_choices());
    t.choice(
        "surface", "which surface is fitted: the limit surface or the level-K points",
        [](auto& o) -> auto& { return o.fit.fit_limit; },
        Choices<bool>{{"limit", true}, {"refined", false}});
    t.number("smoothness",
             "weight of the cage Laplacian rows against the data rows (larger: smoother cage, "
             "looser fit)",
             [](auto& o) -> auto& { return o.fit.smoothness; },
             {.min = 0.0, .max = 1e6, .min_exclusive = true});
    t.boolean(
        "keep_shape", "regularise towards the input cage's shape instead of a smooth cage",
        [](auto& o) -> auto& { return o.fit.keep_cage_shape; });
    t.integer("iterations", "closest-point / solve alternations (at most)",
              [](auto& o) -> auto& { return o.fit.iterations; }, {1.0, 1000.0});
    t.number("tolerance",
             "stop when the cage moves less than this fraction of the target's diagonal",
             [](auto& o) -> auto& { return o.fit.tolerance; }, {0.0, 1.0});
    // no limit (infinity in CageFitOptions) is 0 here
    t.custom(
        option_spec("max_distance", OptionType::number,
                    "ignore closest points farther than this fraction of the target's "
                    "diagonal (0: no limit)",
                    {0.0, 10.0}),
        [](const FitStageOptions& o) -> OptionValue {
          return std::isinf(o.fit.max_distance) ? 0.0 : o.fit.max_distance;
        },
        [](FitStageOptions& o, const OptionValue& v) {
          const double d = std::get<double>(v);
          o.fit.max_distance = d > 0.0 ? d : std::numeric_limits<double>::infinity();
        });
    t.boolean(
        "two_sided",
        "also pull the surface to the target points it does not reach (target -> fit "
        "rows); false: fit -> target only",
        [](auto& o) -> auto& { return o.fit.two_sided; });
    t.number("target_weight",
             "two-sided: weight of the target -> fit distances against the fit -> target ones "
             "(1: equal)",
             [](auto& o) -> auto& { return o.fit.target_weight; },
             {.min = 0.0, .max = 1e6, .min_exclusive = true});
    t.integer("surface_levels",
              "limit fits: the target's points are measured against (and pulled to) the "
              "triangles of this many levels more than `levels` (finer chords)",
              [](auto& o) -> auto& { return o.surface_levels; }, {0.0, 3.0});
    t.choice(
        "output", "write the fitted cage, or its subdivision surface",
        [](auto& o) -> auto& { return o.output_surface; },
        Choices<bool>{{"cage", false}, {"surface", true}});
    return t;
  }();
  return table;
}

StageInfo fit_stage_info() {
  StageInfo info;
  info.name = "fit";
  info.summary =
      "treat each mesh as a subdivision cage and move its vertices so that its subdivision "
      "surface fits a target surface (closest points alternated with one factored "
      "least-squares solve)";
  info.options = fit_option_table().specs();
  info.create = [](const StageOptions& o) {
    FitStageOptions s = fit_option_table().from(o);
    // fit has no fvar option: the UVs of a written surface (output=surface) interpolate as
    // corners-plus1
    s.refinement.face_varying = FVarInterpolation::corners_plus1;
    std::shared_ptr<const TargetSurface> target =
        s.target.empty() ? nullptr : read_target(s.target);
    return std::make_unique<FitStage>(std::move(s), std::move(target));
  };
  return info;
}

}  // namespace fairmesh::detail
