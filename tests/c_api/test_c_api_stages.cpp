// The C API's generic stage runner against the C++ pipeline: for every stage
// fairmesh ships (StageRegistry::builtin()), fm_run_stage on an fm_mesh must
// give the same result as run_pipeline on the equivalent scene mesh (1e-12),
// and the C API must list exactly the built-in stages with their options.
// Links libfairmesh_c (C API, C++ hidden inside) and the C++ library.

#include <doctest/doctest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "fairmesh/algorithms/cage_fitting.hpp"
#include "fairmesh/algorithms/denoise.hpp"
#include "fairmesh/algorithms/improve.hpp"
#include "fairmesh/algorithms/simplify.hpp"
#include "fairmesh/algorithms/subdivision_scene.hpp"
#include "fairmesh/fairmesh.h"
#include "fairmesh/pipeline/pipeline.hpp"
#include "fixtures.hpp"
#include "pipeline/stages_internal.hpp"

using namespace fairmesh;
namespace fs = std::filesystem;

namespace {

/// The scene mesh fm_run_stage builds for a plain triangle mesh: one primitive.
Mesh scene_mesh(const Positions& V, const Triangles& F) {
  Mesh mesh;
  mesh.name = "fm_mesh";
  Primitive p;
  AttributeStream pos;
  pos.name = "POSITION";
  pos.components = 3;
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    for (int k = 0; k < 3; ++k) pos.values.push_back(V(v, k));
  p.attributes.push_back(pos);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) p.indices.push_back(static_cast<std::uint32_t>(F(f, k)));
  p.source_primitive = 0;
  mesh.primitives.push_back(p);
  return mesh;
}

}  // namespace

TEST_CASE("c api: the stage listing is the C++ registry") {
  const StageRegistry registry = StageRegistry::builtin();
  // host stages registered by other tests would be listed too: this test
  // binary registers none
  REQUIRE(fm_stage_count() == registry.stages().size());
  std::string caps = "optimizer";
  for (std::size_t i = 0; i < registry.stages().size(); ++i) {
    const StageInfo& info = registry.stages()[i];
    caps += "," + info.name;
    const char* name = nullptr;
    REQUIRE(fm_stage_name(i, &name) == FM_OK);
    CHECK(std::string(name) == info.name);
    fm_stage_info si;
    fm_stage_info_default(&si);
    REQUIRE(fm_stage_get_info(name, &si) == FM_OK);
    CHECK(si.option_count == info.options.size());
    CHECK(std::string(si.summary) == info.summary);
    for (std::size_t k = 0; k < info.options.size(); ++k) {
      fm_option_spec spec;
      fm_option_spec_default(&spec);
      REQUIRE(fm_stage_option(name, k, &spec) == FM_OK);
      CHECK(std::string(spec.name) == info.options[k].name);
      CHECK(spec.min == info.options[k].min);
      CHECK(spec.max == info.options[k].max);
    }
  }
  CHECK(std::string(fm_capabilities()) == caps);
  fm_stage_info si;
  fm_stage_info_default(&si);
  CHECK(fm_stage_get_info("no_such_stage", &si) == FM_ERROR_UNSUPPORTED);
  CHECK(std::string(fm_last_error_message()).find("unknown stage 'no_such_stage'") !=
        std::string::npos);
}

TEST_CASE("c api: fm_run_stage equals run_pipeline for every built-in stage") {
  const StageRegistry registry = StageRegistry::builtin();
  const auto [V0, F] = fixtures::icosphere(3);
  const Positions V = fixtures::noisy(V0, 0.01, 7);
  std::vector<std::uint32_t> idx;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) idx.push_back(static_cast<std::uint32_t>(F(f, k)));
  int compared = 0;
  for (const StageInfo& info : registry.stages()) {
    CAPTURE(info.name);
    // C++: the pipeline on the scene mesh, defaults
    Scene scene;
    scene.meshes.push_back(scene_mesh(V, F));
    // Stages that need an input besides the mesh get one: fit fits the cage to a
    // target surface file (the clean sphere, written as OBJ).
    StageOptions given;
    std::string c_options;
    const bool needs_target = std::any_of(info.options.begin(), info.options.end(),
                                          [](const OptionSpec& o) { return o.name == "target"; });
    if (needs_target) {
      const fs::path target =
          fs::path(FAIRMESH_TEST_TMP_DIR) / ("c_api_target_" + std::to_string(::getpid()) + ".obj");
      fs::create_directories(target.parent_path());
      std::ofstream obj(target);
      obj.precision(17);
      for (Eigen::Index v = 0; v < V0.rows(); ++v)
        obj << "v " << V0(v, 0) << ' ' << V0(v, 1) << ' ' << V0(v, 2) << '\n';
      for (Eigen::Index f = 0; f < F.rows(); ++f)
        obj << "f " << F(f, 0) + 1 << ' ' << F(f, 1) + 1 << ' ' << F(f, 2) + 1 << '\n';
      given["target"] = target.string();
      c_options = "target=" + target.string();
    }
    PipelineSpec spec;
    spec.steps.push_back({info.name, registry.validate(info.name, given)});
    PipelineOptions po;
    po.threads = 1;
    run_pipeline(scene, spec, registry, po);
    const Primitive& out = scene.meshes[0].primitives.at(0);
    // C: the same through the C API
    fm_mesh* mesh = nullptr;
    std::vector<double> flat(static_cast<std::size_t>(V.rows()) * 3);
    for (Eigen::Index v = 0; v < V.rows(); ++v)
      for (int k = 0; k < 3; ++k) flat[static_cast<std::size_t>(3 * v + k)] = V(v, k);
    REQUIRE(fm_mesh_create(flat.data(), static_cast<std::size_t>(V.rows()), nullptr,
                           static_cast<std::size_t>(F.rows()), idx.data(), idx.size(),
                           &mesh) == FM_OK);
    REQUIRE_MESSAGE(
        fm_run_stage(mesh, info.name.c_str(), c_options.empty() ? nullptr : c_options.c_str(),
                     nullptr, nullptr) == FM_OK,
        fm_last_error_message());
    fm_mesh_info mi;
    fm_mesh_info_default(&mi);
    REQUIRE(fm_mesh_get_info(mesh, &mi) == FM_OK);
    std::vector<double> got(mi.vertex_count * 3);
    REQUIRE(fm_mesh_get_positions(mesh, got.data(), mi.vertex_count) == FM_OK);
    if (mi.connectivity_changes == 0) {
      const AttributeStream* pos = out.find("POSITION");
      REQUIRE(pos != nullptr);
      REQUIRE(pos->values.size() == got.size());
      double diff = 0;
      for (std::size_t i = 0; i < got.size(); ++i)
        diff = std::max(diff, std::abs(got[i] - pos->values[i]));
      CHECK(diff <= 1e-12);
    } else {
      CHECK(mi.face_count == out.face_count());
    }
    fm_mesh_destroy(mesh);
    ++compared;
  }
  MESSAGE(compared << " built-in stages compared (C API vs C++ pipeline)");
  CHECK(compared == static_cast<int>(registry.stages().size()));
}

// The typed C options structs start from the registered stage defaults (the
// C test checks that against fm_stage_option); here the same values against
// the C++ options structs the stage adapters fill, where a member maps to one
// C++ field that the stage leaves at its C++ default.
TEST_CASE("c api: typed option defaults are the C++ defaults") {
  fm_denoise_options d;
  fm_denoise_options_default(&d);
  const DenoiseOptions dc;
  CHECK(d.strength == dc.strength);
  CHECK(d.lambda == 0.0);  // unset lambda: from strength
  CHECK(!dc.lambda.has_value());
  CHECK(d.crease_weight == dc.crease_edge_weight);
  CHECK(d.feature_angle == dc.feature_detection.feature_angle);
  CHECK(d.normal_guided_iterations == dc.normal_guided_iterations);
  CHECK(d.weights == static_cast<int>(dc.weights));
  CHECK(d.boundary == static_cast<int>(dc.boundary));
  CHECK((d.features == FM_DENOISE_FEATURES_AUTO) == (dc.features == FeatureMode::automatic));
  CHECK((d.normal_guided == FM_DENOISE_NORMAL_GUIDED_AUTO) ==
        (dc.normal_guided == NormalGuidedMode::automatic));
  CHECK(d.preserve_volume == (dc.preserve_volume ? 1 : 0));
  CHECK(d.pin_corners == (dc.pin_corners ? 1 : 0));
  CHECK(d.adaptive_lambda == (dc.adaptive_lambda ? 1 : 0));
  CHECK(d.noise_budget == dc.noise_budget);
  CHECK(d.max_move == dc.max_move);
  CHECK(d.fold_guard == (dc.fold_guard ? 1 : 0));
  CHECK(d.normal_displacement == (dc.normal_displacement ? 1 : 0));
  CHECK(d.tangential_limit == dc.tangential_limit);

  fm_simplify_options s;
  fm_simplify_options_default(&s);
  const SimplifyOptions sc;
  CHECK(s.ratio == sc.ratio);
  CHECK(s.lock_border == (sc.lock_border ? 1 : 0));
  CHECK(s.preserve_seams == (sc.preserve_seams ? 1 : 0));
  CHECK(s.max_normal_deviation == sc.max_normal_deviation);
  CHECK(s.min_angle == sc.min_angle);
  CHECK(s.max_valence == sc.max_valence);
  CHECK(s.flip_angle == sc.flip_angle);
  CHECK(s.flip_tolerance == sc.flip_tolerance);
  CHECK(s.flip_error_growth == sc.flip_error_growth);
  CHECK(s.crease_refine == (sc.crease_refine ? 1 : 0));
  CHECK(s.crease_angle == sc.crease_angle);
  CHECK(s.crease_aspect == sc.crease_aspect);
  CHECK(s.max_distance == sc.max_distance);
  CHECK(s.max_distance == 0.01);

  fm_improve_options i;
  fm_improve_options_default(&i);
  const ImproveOptions ic;
  // the C constants follow the registered choices, not the C++ enum order
  const ShapeTargets shapes[] = {ShapeTargets::uniform_normal, ShapeTargets::cotangent,
                                 ShapeTargets::zero};
  REQUIRE(i.shape >= 0);
  REQUIRE(i.shape < 3);
  CHECK(shapes[i.shape] == ic.shape);
  CHECK(i.fidelity == ic.fidelity);
  CHECK(i.curve_fidelity == ic.curve_fidelity);
  CHECK(i.barycenter == ic.barycenter);
  CHECK(i.density == ic.density);
  CHECK(i.feature_angle == ic.feature_angle);
  CHECK(i.lock_border == (ic.lock_border ? 1 : 0));
  CHECK(i.slide_curves == (ic.slide_curves ? 1 : 0));
  CHECK(i.projection == static_cast<int>(ic.projection));
  CHECK(i.max_error_growth == ic.max_error_growth);
  CHECK(i.max_deviation == ic.max_deviation);
  CHECK(i.repair_rounds == ic.repair_rounds);

  fm_subdivide_options sd;
  fm_subdivide_options_default(&sd);
  const SubdivideMeshOptions sdc;
  CHECK(sd.levels == sdc.refinement.levels);
  CHECK(sd.boundary == static_cast<int>(sdc.refinement.boundary));
  CHECK(sd.fvar == static_cast<int>(sdc.refinement.face_varying));
  CHECK(sd.crease_method == static_cast<int>(sdc.refinement.crease_method));
  CHECK(static_cast<std::size_t>(sd.max_faces) == sdc.refinement.max_fine_faces);
  CHECK(sd.mode == FM_SUBDIVIDE_LIMIT);
  CHECK(sdc.positions == SubdivisionPositions::limit);
  CHECK(sd.weights == static_cast<int>(sdc.fair.weights));
  CHECK(sd.pins == (sdc.fair.hard_pins ? FM_SUBDIVIDE_PINS_HARD : FM_SUBDIVIDE_PINS_SOFT));
  CHECK(sd.control_weight == sdc.fair.control_weight);
  CHECK(sd.barycenter_weight == sdc.fair.barycenter_weight);
  CHECK(sd.reference_weight == sdc.fair.reference_weight);
  CHECK(sd.weld == (sdc.cage.weld ? 1 : 0));
  CHECK(sd.triangulate == (sdc.triangulate ? 1 : 0));
  CHECK(sd.fairness == static_cast<int>(sdc.fair.fairness));
  CHECK(sd.boundary_corner_angle == sdc.fair.boundary_corner_angle);
  CHECK(sd.hard_edge_angle == sdc.hard_edge_angle);

  fm_fit_options f;
  fm_fit_options_default(&f);
  const CageFitOptions fc;
  CHECK(f.smoothness == fc.smoothness);
  CHECK(f.iterations == fc.iterations);
  CHECK(f.tolerance == fc.tolerance);
  CHECK(f.keep_shape == (fc.keep_cage_shape ? 1 : 0));
  CHECK((f.surface == FM_FIT_SURFACE_LIMIT) == fc.fit_limit);
  CHECK(f.max_distance == 0.0);  // 0 = no limit (C++: infinity)
  CHECK(std::isinf(fc.max_distance));
}

namespace {

// The table's default of one option (its spec's, stage defaults included).
template <class Options>
OptionValue table_default(const detail::OptionTable<Options>& t, const std::string& name) {
  for (const OptionSpec& s : t.specs())
    if (s.name == name) return s.default_value;
  FAIL("stage " << t.stage() << " has no option '" << name << "'");
  return {};
}

// The option's choice that C constant `value` stands for (C constants follow the choices).
template <class Options>
std::string table_choice(const detail::OptionTable<Options>& t, const std::string& name,
                         std::int32_t value) {
  for (const OptionSpec& s : t.specs())
    if (s.name == name) {
      REQUIRE(value >= 0);
      REQUIRE(static_cast<std::size_t>(value) < s.choices.size());
      return s.choices[static_cast<std::size_t>(value)];
    }
  FAIL("stage " << t.stage() << " has no option '" << name << "'");
  return {};
}

}  // namespace

// Every member of the typed C options structs (hand-written for ABI stability) starts at the
// default of the option table of its stage; the one option without a C member is listed.
#define FM_NUMBER(t, c, m) CHECK(OptionValue(c.m) == table_default(t, #m))
#define FM_INTEGER(t, c, m) CHECK(OptionValue(static_cast<long long>(c.m)) == table_default(t, #m))
#define FM_BOOL(t, c, m) CHECK(OptionValue(c.m != 0) == table_default(t, #m))
#define FM_CHOICE(t, c, m) CHECK(OptionValue(table_choice(t, #m, c.m)) == table_default(t, #m))

TEST_CASE("c api: typed option defaults are the option tables' defaults") {
  fm_denoise_options d;
  fm_denoise_options_default(&d);
  const auto& dt = detail::denoise_option_table();
  CHECK(dt.specs().size() == 18);
  FM_NUMBER(dt, d, strength);
  FM_NUMBER(dt, d, lambda);
  FM_NUMBER(dt, d, mu);
  FM_NUMBER(dt, d, crease_weight);
  FM_CHOICE(dt, d, features);
  FM_NUMBER(dt, d, feature_angle);
  FM_CHOICE(dt, d, normal_guided);
  FM_INTEGER(dt, d, normal_guided_iterations);
  FM_CHOICE(dt, d, boundary);
  FM_CHOICE(dt, d, weights);
  FM_BOOL(dt, d, preserve_volume);
  FM_BOOL(dt, d, pin_corners);
  FM_BOOL(dt, d, adaptive_lambda);
  FM_NUMBER(dt, d, noise_budget);
  FM_NUMBER(dt, d, max_move);
  FM_BOOL(dt, d, fold_guard);
  FM_BOOL(dt, d, normal_displacement);
  FM_NUMBER(dt, d, tangential_limit);

  fm_simplify_options s;
  fm_simplify_options_default(&s);
  const auto& st = detail::simplify_option_table();
  CHECK(st.specs().size() == 20);
  FM_NUMBER(st, s, ratio);
  FM_INTEGER(st, s, faces);
  FM_NUMBER(st, s, max_error);
  FM_BOOL(st, s, lock_border);
  FM_BOOL(st, s, preserve_seams);
  FM_NUMBER(st, s, max_normal_deviation);
  FM_NUMBER(st, s, min_angle);
  FM_INTEGER(st, s, max_valence);
  FM_NUMBER(st, s, flip_angle);
  FM_NUMBER(st, s, flip_tolerance);
  FM_NUMBER(st, s, flip_error_growth);
  FM_BOOL(st, s, crease_refine);
  FM_NUMBER(st, s, crease_angle);
  FM_NUMBER(st, s, crease_aspect);
  FM_CHOICE(st, s, normals);
  FM_NUMBER(st, s, normal_angle);
  FM_INTEGER(st, s, remesh_iterations);
  FM_NUMBER(st, s, remesh_error_growth);
  FM_BOOL(st, s, measure_error);
  FM_NUMBER(st, s, max_distance);

  fm_improve_options i;
  fm_improve_options_default(&i);
  const auto& it = detail::improve_option_table();
  CHECK(it.specs().size() == 17);
  FM_CHOICE(it, i, shape);
  FM_NUMBER(it, i, fidelity);
  FM_NUMBER(it, i, curve_fidelity);
  FM_NUMBER(it, i, barycenter);
  FM_NUMBER(it, i, density);
  FM_NUMBER(it, i, feature_angle);
  FM_BOOL(it, i, lock_border);
  FM_BOOL(it, i, slide_curves);
  FM_CHOICE(it, i, projection);
  FM_NUMBER(it, i, max_error_growth);
  FM_NUMBER(it, i, max_deviation);
  FM_INTEGER(it, i, repair_rounds);
  FM_CHOICE(it, i, normals);
  FM_NUMBER(it, i, normal_angle);
  FM_BOOL(it, i, polish);
  FM_NUMBER(it, i, polish_angle);
  FM_NUMBER(it, i, polish_ratio);

  fm_subdivide_options sd;
  fm_subdivide_options_default(&sd);
  const auto& sdt = detail::subdivide_option_table();
  CHECK(sdt.specs().size() == 20);  // `creases` has no C member
  FM_INTEGER(sdt, sd, levels);
  FM_CHOICE(sdt, sd, scheme);
  FM_CHOICE(sdt, sd, mode);
  FM_CHOICE(sdt, sd, boundary);
  FM_CHOICE(sdt, sd, fvar);
  FM_CHOICE(sdt, sd, crease_method);
  FM_BOOL(sdt, sd, smooth_triangles);
  FM_BOOL(sdt, sd, weld);
  FM_INTEGER(sdt, sd, max_faces);
  FM_CHOICE(sdt, sd, weights);
  FM_CHOICE(sdt, sd, pins);
  FM_NUMBER(sdt, sd, control_weight);
  FM_NUMBER(sdt, sd, barycenter_weight);
  FM_NUMBER(sdt, sd, reference_weight);
  FM_BOOL(sdt, sd, feature_curves);
  FM_BOOL(sdt, sd, triangulate);
  FM_CHOICE(sdt, sd, fairness);
  FM_NUMBER(sdt, sd, boundary_corner_angle);
  FM_NUMBER(sdt, sd, hard_edge_angle);

  fm_fit_options f;
  fm_fit_options_default(&f);
  const auto& ft = detail::fit_option_table();
  CHECK(ft.specs().size() == 14);
  CHECK(f.target_file == nullptr);  // NULL: the option's "" (no file)
  CHECK(table_default(ft, "target") == OptionValue(std::string()));
  FM_INTEGER(ft, f, levels);  // the stage's own default, 3
  FM_CHOICE(ft, f, scheme);
  FM_CHOICE(ft, f, boundary);
  FM_CHOICE(ft, f, surface);
  FM_NUMBER(ft, f, smoothness);
  FM_BOOL(ft, f, keep_shape);
  FM_INTEGER(ft, f, iterations);
  FM_NUMBER(ft, f, tolerance);
  FM_NUMBER(ft, f, max_distance);
  FM_CHOICE(ft, f, output);
  FM_BOOL(ft, f, two_sided);
  FM_NUMBER(ft, f, target_weight);
  FM_INTEGER(ft, f, surface_levels);
}

#undef FM_NUMBER
#undef FM_INTEGER
#undef FM_BOOL
#undef FM_CHOICE
