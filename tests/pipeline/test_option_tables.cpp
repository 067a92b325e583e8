// The option tables of the built-in stages (lib/src/pipeline/option_table.hpp): for every
// stage, the registered option specs are the table's; each default is the value read from a
// default-constructed options struct (except the listed stage defaults); from(to(o)) == o for
// the defaults and a non-default setting; every option reaches the struct and reads back; a
// wrong type, an out-of-range value or an unknown choice throws InvalidArgument naming the
// option; the choice strings agree with the library's own names for its enumerations.

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "fairmesh/core/error.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "fixtures.hpp"
#include "pipeline/option_table.hpp"
#include "pipeline/stages_internal.hpp"

using namespace fairmesh;
using detail::OptionTable;

namespace {

bool same_spec(const OptionSpec& a, const OptionSpec& b) {
  return a.name == b.name && a.type == b.type && a.help == b.help &&
         a.default_value == b.default_value && a.min == b.min && a.max == b.max &&
         a.min_exclusive == b.min_exclusive && a.choices == b.choices;
}

// A valid value of the option other than its default.
OptionValue other_value(const OptionSpec& s) {
  switch (s.type) {
    case OptionType::boolean:
      return !std::get<bool>(s.default_value);
    case OptionType::choice:
      for (const std::string& c : s.choices)
        if (OptionValue(c) != s.default_value) return c;
      break;
    case OptionType::text:
      return std::get<std::string>(s.default_value) + "other.obj";
    case OptionType::integer: {
      const long long d = std::get<long long>(s.default_value);
      return static_cast<double>(d + 1) <= s.max ? d + 1 : d - 1;
    }
    case OptionType::number: {
      const double d = std::get<double>(s.default_value);
      if (!std::isfinite(s.max)) return d + 1.0;
      if ((d + s.max) / 2 != d) return (d + s.max) / 2;
      return (d + s.min) / 2;
    }
  }
  FAIL("no other value for option '" << s.name << "'");
  return s.default_value;
}

// Values the spec refuses: of the wrong type, out of range, an unknown choice.
std::vector<OptionValue> bad_values(const OptionSpec& s) {
  std::vector<OptionValue> bad;
  switch (s.type) {
    case OptionType::boolean:
      bad = {2.5, std::string("perhaps")};
      break;
    case OptionType::choice:
      bad = {1.0, std::string("no_such_choice")};
      break;
    case OptionType::text:
      bad = {1.0, true};
      break;
    case OptionType::integer:
      bad = {0.5, true, std::string("many")};
      if (std::isfinite(s.min)) bad.emplace_back(static_cast<long long>(s.min) - 1);
      if (std::isfinite(s.max) && s.max < 9e15) bad.emplace_back(static_cast<long long>(s.max) + 1);
      break;
    case OptionType::number:
      bad = {true, std::string("much"), std::numeric_limits<double>::quiet_NaN()};
      if (std::isfinite(s.min)) bad.emplace_back(s.min_exclusive ? s.min : s.min - 1.0);
      if (std::isfinite(s.max)) bad.emplace_back(s.max + 1.0);
      break;
  }
  return bad;
}

std::map<std::string, std::vector<std::string>> expected_stage_defaults() {
  // every option whose stage default is not the options struct's (OptionTable::stage_default)
  return {{"fit", {"levels"}}};
}

// Options whose value another option changes (option, the one it changes).
bool coupled(const std::string& stage, const std::string& option, const std::string& changed) {
  // soft pins without a control weight get 10
  return stage == "subdivide" && option == "pins" && changed == "control_weight";
}

template <class Options>
void check_table(const OptionTable<Options>& t, const Options& non_default) {
  CAPTURE(t.stage());
  const StageRegistry registry = StageRegistry::builtin();
  const StageInfo* info = registry.find(t.stage());
  REQUIRE(info != nullptr);
  const std::vector<OptionSpec> specs = t.specs();
  // the registered specs are the table's
  REQUIRE(info->options.size() == specs.size());
  for (std::size_t i = 0; i < specs.size(); ++i) CHECK(same_spec(info->options[i], specs[i]));

  // defaults: read from a default-constructed struct, except the listed stage defaults
  std::vector<std::string> overridden;
  for (const auto& [name, reason] : t.stage_defaults()) {
    overridden.push_back(name);
    CHECK(reason.find("stage default differs from the library default because") !=
          std::string::npos);
  }
  CHECK(overridden == expected_stage_defaults()[t.stage()]);
  const Options d{};
  for (const OptionSpec& s : specs) {
    CAPTURE(s.name);
    const bool listed = std::find(overridden.begin(), overridden.end(), s.name) != overridden.end();
    CHECK((t.value(d, s.name) == s.default_value) != listed);
  }

  // round trips; to() gives options the registry accepts
  CHECK(t.equal(t.from(t.to(d)), d));
  CHECK(t.equal(t.from({}), t.from(registry.validate(t.stage(), {}))));
  CHECK(t.equal(t.from(t.to(non_default)), non_default));
  CHECK(t.to(non_default) != t.to(d));
  CHECK(registry.validate(t.stage(), t.to(non_default)) == t.to(non_default));

  for (const OptionSpec& s : specs) {
    CAPTURE(s.name);
    // each option alone reaches the struct and reads back, and changes no other option
    // (but the documented couplings)
    const OptionValue v = other_value(s);
    const StageOptions back = t.to(t.from({{s.name, v}}));
    CHECK(back.at(s.name) == v);
    for (const OptionSpec& other : specs)
      if (other.name != s.name && !coupled(t.stage(), s.name, other.name)) {
        CAPTURE(other.name);
        CHECK(back.at(other.name) == other.default_value);
      }
    // and a bad value throws InvalidArgument naming it
    for (const OptionValue& b : bad_values(s)) {
      try {
        (void)t.from({{s.name, b}});
        FAIL("accepted a bad value for option '" << s.name << "'");
      } catch (const InvalidArgument& e) {
        CHECK(std::string(e.what()).find(t.stage() + ": option '" + s.name + "'") !=
              std::string::npos);
      }
    }
  }
  CHECK_THROWS_AS((void)t.from({{"no_such_option", 1.0}}), InvalidArgument);
}

}  // namespace

TEST_CASE("option tables: every built-in stage has one") {
  std::vector<std::string> names = StageRegistry::builtin().names();
  std::sort(names.begin(), names.end());
  // a new built-in stage gets its table checked below
  CHECK(names == std::vector<std::string>{"denoise", "fit", "improve", "simplify", "subdivide"});
}

TEST_CASE("option tables: denoise") {
  DenoiseOptions o;
  o.strength = 0.3;
  o.lambda = 0.2;
  o.mu = 2.0;
  o.crease_edge_weight = 0.5;
  o.features = FeatureMode::off;
  o.feature_detection.feature_angle = 50;
  o.normal_guided = NormalGuidedMode::on;
  o.normal_guided_iterations = 3;
  o.boundary = BoundaryMode::smooth;
  o.weights = LaplacianWeights::cotangent;
  o.preserve_volume = false;
  o.pin_corners = false;
  o.adaptive_lambda = false;
  const auto& t = detail::denoise_option_table();
  check_table(t, o);
  const DenoiseOptions back = t.from(t.to(o));
  CHECK(back.lambda == 0.2);
  CHECK(back.feature_detection.feature_angle == 50);
  CHECK(!t.from({{"lambda", 0.0}}).lambda.has_value());  // 0: from strength
  // an unset mu reads as the value denoise() uses for it
  const fixtures::VF sphere = fixtures::icosphere(1);
  CHECK(OptionValue(denoise(sphere.V, sphere.F, DenoiseOptions{}).report.mu) ==
        t.value(DenoiseOptions{}, "mu"));
  // the defaults the stage leaves to the library (the solver's CG tolerance)
  CHECK(t.from({}).solver.cg_tolerance == DenoiseOptions{}.solver.cg_tolerance);
  // the choice strings are the library's names of the values
  for (const std::string name : {"fixed", "free", "smooth"})
    CHECK(to_string(t.from({{"boundary", name}}).boundary) == name);
  for (const std::string name : {"auto", "off"})
    CHECK(to_string(t.from({{"features", name}}).features) == name);
  for (const std::string name : {"auto", "on", "off"})
    CHECK(to_string(t.from({{"normal_guided", name}}).normal_guided) == name);
}

TEST_CASE("option tables: simplify") {
  SimplifyOptions o;
  o.target = SimplifyTarget::faces;
  o.faces = 1000;
  o.lock_border = false;
  o.preserve_seams = false;
  o.max_normal_deviation = 45;
  o.min_angle = 15;
  o.max_valence = 8;
  o.flip_angle = 30;
  o.flip_tolerance = 1e-5;
  o.flip_error_growth = 1;
  o.crease_refine = true;
  o.crease_angle = 40;
  o.crease_aspect = 3;
  o.remesh_iterations = 5;
  o.remesh_error_growth = 2;
  o.measure_error = false;
  o.normals = NormalHandling::recompute;
  o.normal_angle = 20;
  const auto& t = detail::simplify_option_table();
  check_table(t, o);
  // the target follows the option given
  CHECK(t.from({}).target == SimplifyTarget::ratio);
  const SimplifyOptions f = t.from({{"faces", 1000LL}});
  CHECK(f.target == SimplifyTarget::faces);
  CHECK(f.faces == 1000);
  const SimplifyOptions e = t.from({{"max_error", 0.02}});
  CHECK(e.target == SimplifyTarget::error);
  CHECK(e.max_error == 0.02);
  CHECK(t.from({{"ratio", 0.25}}).ratio == 0.25);
  CHECK_THROWS_AS((void)t.from({{"ratio", 0.25}, {"faces", 10LL}}), InvalidArgument);
  CHECK_THROWS_AS((void)t.from({{"faces", 10LL}, {"max_error", 0.1}}), InvalidArgument);
}

TEST_CASE("option tables: improve") {
  ImproveOptions o;
  o.shape = ShapeTargets::cotangent;
  o.fidelity = 0.3;
  o.curve_fidelity = 0.2;
  o.barycenter = 0.1;
  o.density = 0.5;
  o.feature_angle = 60;
  o.lock_border = false;
  o.slide_curves = false;
  o.projection = Projection::project_and_resolve;
  o.max_error_growth = 1.5;
  o.max_deviation = 0.01;
  o.normals = NormalHandling::keep;
  o.normal_angle = 10;
  o.repair_rounds = 4;
  o.polish = false;
  o.polish_angle = 20;
  o.polish_ratio = 0.8;
  check_table(detail::improve_option_table(), o);
}

TEST_CASE("option tables: subdivide") {
  detail::SubdivideStageOptions o;
  o.mesh.refinement.levels = 3;
  o.mesh.scheme = SubdivisionScheme::loop;
  o.mesh.positions = SubdivisionPositions::interpolate;
  o.mesh.refinement.boundary = BoundaryInterpolation::edge_only;
  o.mesh.refinement.face_varying = FVarInterpolation::all;
  o.mesh.refinement.crease_method = CreaseMethod::chaikin;
  o.mesh.refinement.triangle_subdivision = TriangleSubdivision::smooth;
  o.read_creases = false;
  o.mesh.cage.weld = false;
  o.mesh.refinement.max_fine_faces = 1000;
  o.mesh.fair.weights = LaplacianWeights::mean_value;
  o.mesh.fair.hard_pins = false;
  o.mesh.fair.control_weight = 5;
  o.mesh.fair.barycenter_weight = 2;
  o.mesh.fair.reference_weight = 0.5;
  o.mesh.fair.feature_sharpness = std::numeric_limits<double>::infinity();
  o.mesh.fair.boundary_features = false;
  o.mesh.triangulate = false;
  o.mesh.fair.fairness = FairnessOperator::position;
  const auto& t = detail::subdivide_option_table();
  check_table(t, o);
  CHECK(!t.from({}).mesh.scheme.has_value());  // auto
  CHECK(std::isinf(t.from({{"feature_curves", false}}).mesh.fair.feature_sharpness));
  // soft pins without a weight get 10; with one, that
  CHECK(t.from({{"pins", std::string("soft")}}).mesh.fair.control_weight == 10.0);
  CHECK(t.from({{"pins", std::string("soft")}, {"control_weight", 3.0}}).mesh.fair.control_weight ==
        3.0);
  // the choice strings are the names the library parses
  const std::vector<OptionSpec> specs = t.specs();
  for (const std::string& name : specs[1].choices)
    if (name != "auto")
      CHECK(*t.from({{"scheme", name}}).mesh.scheme == parse_subdivision_scheme(name));
  for (const std::string& name : specs[2].choices)
    CHECK(t.from({{"mode", name}}).mesh.positions == parse_subdivision_positions(name));
  for (const std::string& name : specs[3].choices)
    CHECK(t.from({{"boundary", name}}).mesh.refinement.boundary ==
          parse_boundary_interpolation(name));
  for (const std::string& name : specs[4].choices)
    CHECK(t.from({{"fvar", name}}).mesh.refinement.face_varying == parse_fvar_interpolation(name));
}

TEST_CASE("option tables: fit") {
  detail::FitStageOptions o;
  o.target = "target.obj";
  o.refinement.levels = 2;
  o.scheme = SubdivisionScheme::bilinear;
  o.refinement.boundary = BoundaryInterpolation::none;
  o.fit.fit_limit = false;
  o.fit.smoothness = 0.1;
  o.fit.keep_cage_shape = true;
  o.fit.iterations = 5;
  o.fit.tolerance = 1e-5;
  o.fit.max_distance = 0.5;
  o.fit.two_sided = false;
  o.fit.target_weight = 2;
  o.surface_levels = 0;
  o.output_surface = true;
  const auto& t = detail::fit_option_table();
  check_table(t, o);
  // the stage's own default of levels; no limit (infinity) is max_distance 0
  CHECK(t.from({}).refinement.levels == 3);
  CHECK(SubdivisionOptions{}.levels == 2);
  CHECK(std::isinf(t.from({}).fit.max_distance));
  CHECK(t.from({{"max_distance", 0.5}}).fit.max_distance == 0.5);
}
