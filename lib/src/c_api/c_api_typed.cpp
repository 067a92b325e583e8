// C API: typed calls of the built-in stages (fm_denoise, fm_simplify,
// fm_improve, fm_simplify_improve, fm_subdivide, fm_fit) with versioned
// options structs.
//
// Each struct is described by a table mapping its members to the stage's
// registered options. The defaults written by fm_*_options_init are read from
// the registry (the same OptionSpec defaults `fairmesh stages` lists and the
// C++ adapters use), never repeated here; a call turns the members within the
// caller's `size` into StageOptions, lets the registry check ranges and fill
// in the rest, and runs the same path as fm_run_stage (run_stages).

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "c_api/c_api_internal.hpp"

using namespace fairmesh;
using namespace fairmesh::capi;

namespace {

enum class Kind { number, int32, int64, boolean, choice, text };

struct Field {
  const char* option;  // registered option name
  const char* member;  // C member name (messages)
  Kind kind;
  std::size_t offset, size;
  std::vector<const char*> choices;    // Kind::choice: option value of C constant i
  std::vector<const char*> constants;  // their C names (messages)
};

struct TypedStage {
  const char* stage;      // registered stage name
  const char* type_name;  // "fm_denoise_options"
  std::size_t struct_size;
  std::vector<Field> fields;
};

template <class T, class M>
constexpr std::size_t member_size(M T::*) {
  return sizeof(M);
}

Field make_field(const char* option, const char* member, Kind kind, std::size_t offset,
                 std::size_t size, std::vector<const char*> choices = {},
                 std::vector<const char*> constants = {}) {
  return Field{option, member, kind, offset, size, std::move(choices), std::move(constants)};
}

// A member named like its option; a choice member with its option value and
// C constant name per constant.
#define FM_FIELD(T, m, kind) make_field(#m, #m, Kind::kind, offsetof(T, m), member_size(&T::m))
#define FM_CHOICE(T, m, option, choices, constants) \
  make_field(option, #m, Kind::choice, offsetof(T, m), member_size(&T::m), choices, constants)

using Names = std::vector<const char*>;
const Names laplacian_choices{"uniform", "cotangent", "inverse_distance", "mean_value"};
const Names laplacian_constants{"FM_LAPLACIAN_UNIFORM", "FM_LAPLACIAN_COTANGENT",
                                "FM_LAPLACIAN_INVERSE_DISTANCE", "FM_LAPLACIAN_MEAN_VALUE"};
const Names scheme_choices{"auto", "loop", "catmark", "bilinear"};
const Names scheme_constants{"FM_SCHEME_AUTO", "FM_SCHEME_LOOP", "FM_SCHEME_CATMARK",
                             "FM_SCHEME_BILINEAR"};
const Names boundary_choices{"none", "edge-only", "edge-and-corner"};
const Names boundary_constants{"FM_SUBDIVISION_BOUNDARY_NONE", "FM_SUBDIVISION_BOUNDARY_EDGE_ONLY",
                               "FM_SUBDIVISION_BOUNDARY_EDGE_AND_CORNER"};

const TypedStage& denoise_table() {
  using T = fm_denoise_options;
  static const TypedStage t{
      "denoise",
      "fm_denoise_options",
      sizeof(T),
      {
          FM_FIELD(T, strength, number),
          FM_FIELD(T, lambda, number),
          FM_FIELD(T, mu, number),
          FM_FIELD(T, crease_weight, number),
          FM_CHOICE(T, features, "features", (Names{"auto", "off"}),
                    (Names{"FM_DENOISE_FEATURES_AUTO", "FM_DENOISE_FEATURES_OFF"})),
          FM_FIELD(T, feature_angle, number),
          FM_CHOICE(T, normal_guided, "normal_guided", (Names{"auto", "on", "off"}),
                    (Names{"FM_DENOISE_NORMAL_GUIDED_AUTO", "FM_DENOISE_NORMAL_GUIDED_ON",
                           "FM_DENOISE_NORMAL_GUIDED_OFF"})),
          FM_FIELD(T, normal_guided_iterations, int32),
          FM_CHOICE(T, boundary, "boundary", (Names{"fixed", "free", "smooth"}),
                    (Names{"FM_DENOISE_BOUNDARY_FIXED", "FM_DENOISE_BOUNDARY_FREE",
                           "FM_DENOISE_BOUNDARY_SMOOTH"})),
          FM_CHOICE(T, weights, "weights", laplacian_choices, laplacian_constants),
          FM_FIELD(T, preserve_volume, boolean),
          FM_FIELD(T, pin_corners, boolean),
          FM_FIELD(T, adaptive_lambda, boolean),
          FM_FIELD(T, noise_budget, number),
          FM_FIELD(T, fold_guard, boolean),
          FM_FIELD(T, normal_displacement, boolean),
          FM_FIELD(T, tangential_limit, number),
          FM_FIELD(T, max_move, number),
      }};
  return t;
}

const TypedStage& simplify_table() {
  using T = fm_simplify_options;
  static const TypedStage t{
      "simplify",
      "fm_simplify_options",
      sizeof(T),
      {
          FM_FIELD(T, ratio, number),
          FM_FIELD(T, faces, int64),
          FM_FIELD(T, max_error, number),
          FM_FIELD(T, lock_border, boolean),
          FM_FIELD(T, preserve_seams, boolean),
          FM_FIELD(T, max_normal_deviation, number),
          FM_FIELD(T, min_angle, number),
          FM_FIELD(T, max_valence, int32),
          FM_FIELD(T, flip_angle, number),
          FM_FIELD(T, flip_tolerance, number),
          FM_FIELD(T, flip_error_growth, number),
          FM_FIELD(T, crease_refine, boolean),
          FM_FIELD(T, crease_angle, number),
          FM_FIELD(T, crease_aspect, number),
          FM_CHOICE(T, normals, "normals", (Names{"auto", "keep", "recompute"}),
                    (Names{"FM_NORMALS_AUTO", "FM_NORMALS_KEEP", "FM_NORMALS_RECOMPUTE"})),
          FM_FIELD(T, normal_angle, number),
          FM_FIELD(T, remesh_iterations, int32),
          FM_FIELD(T, remesh_error_growth, number),
          FM_FIELD(T, measure_error, boolean),
          FM_FIELD(T, max_distance, number),
      }};
  return t;
}

const TypedStage& improve_table() {
  using T = fm_improve_options;
  static const TypedStage t{
      "improve",
      "fm_improve_options",
      sizeof(T),
      {
          FM_CHOICE(T, shape, "shape", (Names{"uniform_normal", "cotangent", "zero"}),
                    (Names{"FM_IMPROVE_SHAPE_UNIFORM_NORMAL", "FM_IMPROVE_SHAPE_COTANGENT",
                           "FM_IMPROVE_SHAPE_ZERO"})),
          FM_FIELD(T, fidelity, number),
          FM_FIELD(T, curve_fidelity, number),
          FM_FIELD(T, barycenter, number),
          FM_FIELD(T, density, number),
          FM_FIELD(T, feature_angle, number),
          FM_FIELD(T, lock_border, boolean),
          FM_FIELD(T, slide_curves, boolean),
          FM_CHOICE(T, projection, "projection", (Names{"none", "project", "project_and_resolve"}),
                    (Names{"FM_IMPROVE_PROJECTION_NONE", "FM_IMPROVE_PROJECTION_PROJECT",
                           "FM_IMPROVE_PROJECTION_PROJECT_AND_RESOLVE"})),
          FM_FIELD(T, max_error_growth, number),
          FM_FIELD(T, max_deviation, number),
          FM_FIELD(T, repair_rounds, int32),
          FM_CHOICE(T, normals, "normals", (Names{"auto", "keep", "recompute"}),
                    (Names{"FM_NORMALS_AUTO", "FM_NORMALS_KEEP", "FM_NORMALS_RECOMPUTE"})),
          FM_FIELD(T, normal_angle, number),
          FM_FIELD(T, polish, boolean),
          FM_FIELD(T, polish_angle, number),
          FM_FIELD(T, polish_ratio, number),
      }};
  return t;
}

const TypedStage& subdivide_table() {
  using T = fm_subdivide_options;
  static const TypedStage t{
      "subdivide",
      "fm_subdivide_options",
      sizeof(T),
      {
          FM_FIELD(T, levels, int32),
          FM_CHOICE(T, scheme, "scheme", scheme_choices, scheme_constants),
          FM_CHOICE(T, mode, "mode", (Names{"limit", "refined", "interpolate", "approximate"}),
                    (Names{"FM_SUBDIVIDE_LIMIT", "FM_SUBDIVIDE_REFINED", "FM_SUBDIVIDE_INTERPOLATE",
                           "FM_SUBDIVIDE_APPROXIMATE"})),
          FM_CHOICE(T, boundary, "boundary", boundary_choices, boundary_constants),
          FM_CHOICE(T, fvar, "fvar",
                    (Names{"none", "corners-only", "corners-plus1", "corners-plus2", "boundaries",
                           "all"}),
                    (Names{"FM_FVAR_NONE", "FM_FVAR_CORNERS_ONLY", "FM_FVAR_CORNERS_PLUS1",
                           "FM_FVAR_CORNERS_PLUS2", "FM_FVAR_BOUNDARIES", "FM_FVAR_ALL"})),
          FM_CHOICE(T, crease_method, "crease_method", (Names{"uniform", "chaikin"}),
                    (Names{"FM_CREASE_UNIFORM", "FM_CREASE_CHAIKIN"})),
          FM_FIELD(T, smooth_triangles, boolean),
          FM_FIELD(T, weld, boolean),
          FM_FIELD(T, max_faces, int64),
          FM_CHOICE(T, weights, "weights", laplacian_choices, laplacian_constants),
          FM_CHOICE(T, pins, "pins", (Names{"hard", "soft"}),
                    (Names{"FM_SUBDIVIDE_PINS_HARD", "FM_SUBDIVIDE_PINS_SOFT"})),
          FM_FIELD(T, control_weight, number),
          FM_FIELD(T, barycenter_weight, number),
          FM_FIELD(T, reference_weight, number),
          FM_FIELD(T, feature_curves, boolean),
          FM_FIELD(T, triangulate, boolean),
          FM_CHOICE(
              T, fairness, "fairness", (Names{"displacement", "position"}),
              (Names{"FM_SUBDIVIDE_FAIRNESS_DISPLACEMENT", "FM_SUBDIVIDE_FAIRNESS_POSITION"})),
          FM_FIELD(T, boundary_corner_angle, number),
          FM_FIELD(T, hard_edge_angle, number),
      }};
  return t;
}

const TypedStage& fit_table() {
  using T = fm_fit_options;
  static const TypedStage t{
      "fit",
      "fm_fit_options",
      sizeof(T),
      {
          Field{"target",
                "target_file",
                Kind::text,
                offsetof(T, target_file),
                member_size(&T::target_file),
                {},
                {}},
          FM_FIELD(T, levels, int32),
          FM_CHOICE(T, scheme, "scheme", scheme_choices, scheme_constants),
          FM_CHOICE(T, boundary, "boundary", boundary_choices, boundary_constants),
          FM_CHOICE(T, surface, "surface", (Names{"limit", "refined"}),
                    (Names{"FM_FIT_SURFACE_LIMIT", "FM_FIT_SURFACE_REFINED"})),
          FM_FIELD(T, smoothness, number),
          FM_FIELD(T, keep_shape, boolean),
          FM_FIELD(T, iterations, int32),
          FM_FIELD(T, tolerance, number),
          FM_FIELD(T, max_distance, number),
          FM_CHOICE(T, output, "output", (Names{"cage", "surface"}),
                    (Names{"FM_FIT_OUTPUT_CAGE", "FM_FIT_OUTPUT_SURFACE"})),
          FM_FIELD(T, two_sided, boolean),
          FM_FIELD(T, target_weight, number),
          FM_FIELD(T, surface_levels, int32),
      }};
  return t;
}

#undef FM_FIELD
#undef FM_CHOICE

const OptionSpec& spec_of(const StageInfo& info, const Field& f, const char* fn) {
  for (const OptionSpec& o : info.options)
    if (o.name == f.option) return o;
  throw ProcessingError(std::string("internal: ") + fn + ": stage " + info.name +
                        " has no option '" + f.option + "'");
}

template <class V>
void put(unsigned char* base, const Field& f, V value) {
  std::memcpy(base + f.offset, &value, sizeof value);
}
template <class V>
V get(const unsigned char* base, const Field& f) {
  V value;
  std::memcpy(&value, base + f.offset, sizeof value);
  return value;
}

/// Writes the registered defaults of every member within `struct_size`.
void write_defaults(const TypedStage& t, unsigned char* out, std::size_t struct_size,
                    const char* fn) {
  const StageInfo info = find_stage_info(t.stage, fn);
  for (const Field& f : t.fields) {
    if (f.offset + f.size > struct_size) continue;
    const OptionValue& d = spec_of(info, f, fn).default_value;
    switch (f.kind) {
      case Kind::number:
        put(out, f,
            std::holds_alternative<long long>(d) ? static_cast<double>(std::get<long long>(d))
                                                 : std::get<double>(d));
        break;
      case Kind::int32:
        put(out, f, static_cast<std::int32_t>(std::get<long long>(d)));
        break;
      case Kind::int64:
        put(out, f, static_cast<std::int64_t>(std::get<long long>(d)));
        break;
      case Kind::boolean:
        put(out, f, static_cast<std::int32_t>(std::get<bool>(d) ? 1 : 0));
        break;
      case Kind::choice: {
        const std::string& s = std::get<std::string>(d);
        std::int32_t index = -1;
        for (std::size_t i = 0; i < f.choices.size(); ++i)
          if (s == f.choices[i]) index = static_cast<std::int32_t>(i);
        if (index < 0)
          throw ProcessingError(std::string("internal: ") + fn + ": the default '" + s +
                                "' of option '" + f.option + "' has no C constant");
        put(out, f, index);
        break;
      }
      case Kind::text:
        put(out, f, static_cast<const char*>(nullptr));  // "" (the only text default)
        break;
    }
  }
}

fm_status init_typed(const TypedStage& t, void* p, std::size_t struct_size, const char* fn) {
  return guard([&] {
    require(p, fn, "options");
    if (struct_size < sizeof(std::size_t))
      throw InvalidArgument(std::string(fn) + ": struct_size " + std::to_string(struct_size) +
                            " is smaller than the size member (pass sizeof(" + t.type_name + "))");
    auto* bytes = static_cast<unsigned char*>(p);
    std::vector<unsigned char> tmp(struct_size, 0);  // commit only when the defaults were read
    write_defaults(t, tmp.data(), struct_size, fn);
    std::memcpy(bytes, tmp.data(), struct_size);
    std::memcpy(bytes, &struct_size, sizeof struct_size);
  });
}

/// The caller's members (those within its `size`) as stage options, checked
/// and completed with the defaults by the registry.
StageOptions read_typed(const TypedStage& t, const StageInfo& info, const void* in, const char* fn,
                        const char* what) {
  StageOptions given;
  if (in != nullptr) {
    const auto* bytes = static_cast<const unsigned char*>(in);
    std::size_t size = 0;
    std::memcpy(&size, bytes, sizeof size);
    const std::string name = std::string(fn) + ": " + what;
    if (size == 0)
      throw InvalidArgument(name + "->size is 0 (initialise it with " +
                            std::string(t.type_name, std::strlen(t.type_name) - 8) +
                            "_options_default)");
    if (size < sizeof(std::size_t))
      throw InvalidArgument(name + "->size " + std::to_string(size) +
                            " is smaller than its size member");
    if (size > t.struct_size)
      for (std::size_t i = t.struct_size; i < size; ++i)
        if (bytes[i] != 0)
          throw InvalidArgument(name + "->size is " + std::to_string(size) +
                                " and sets members this library version (" + t.type_name + " of " +
                                std::to_string(t.struct_size) + " bytes) does not know");
    for (const Field& f : t.fields) {
      if (f.offset + f.size > size) continue;  // an older caller: the default
      const std::string member = name + "->" + f.member;
      switch (f.kind) {
        case Kind::number: {
          const double v = get<double>(bytes, f);
          if (std::isnan(v)) throw InvalidArgument(member + " is NaN");
          given[f.option] = v;
          break;
        }
        case Kind::int32:
          given[f.option] = static_cast<long long>(get<std::int32_t>(bytes, f));
          break;
        case Kind::int64:
          given[f.option] = static_cast<long long>(get<std::int64_t>(bytes, f));
          break;
        case Kind::boolean:
          given[f.option] = get<std::int32_t>(bytes, f) != 0;
          break;
        case Kind::choice: {
          const auto v = get<std::int32_t>(bytes, f);
          if (v < 0 || static_cast<std::size_t>(v) >= f.choices.size()) {
            std::string list;
            for (std::size_t i = 0; i < f.constants.size(); ++i)
              list += (i ? ", " : "") + std::string(f.constants[i]) + " = " + std::to_string(i);
            throw InvalidArgument(member + " is " + std::to_string(v) + " (accepted: " + list +
                                  ")");
          }
          given[f.option] = std::string(f.choices[static_cast<std::size_t>(v)]);
          break;
        }
        case Kind::text: {
          const char* s = get<const char*>(bytes, f);
          given[f.option] = std::string(s ? s : "");
          break;
        }
      }
    }
  }
  return validate_stage_options(info, given, fn);
}

struct Prepared {
  StageInfo info;
  StageOptions options;
};

Prepared prepare(const TypedStage& t, const void* options, const char* fn, const char* what) {
  Prepared p{find_stage_info(t.stage, fn), {}};
  p.options = read_typed(t, p.info, options, fn, what);
  return p;
}

}  // namespace

// ====================================================================== C functions

FM_API fm_status fm_denoise_options_init(fm_denoise_options* options, size_t struct_size) {
  return init_typed(denoise_table(), options, struct_size, "fm_denoise_options_init");
}
FM_API fm_status fm_simplify_options_init(fm_simplify_options* options, size_t struct_size) {
  return init_typed(simplify_table(), options, struct_size, "fm_simplify_options_init");
}
FM_API fm_status fm_improve_options_init(fm_improve_options* options, size_t struct_size) {
  return init_typed(improve_table(), options, struct_size, "fm_improve_options_init");
}
FM_API fm_status fm_subdivide_options_init(fm_subdivide_options* options, size_t struct_size) {
  return init_typed(subdivide_table(), options, struct_size, "fm_subdivide_options_init");
}
FM_API fm_status fm_fit_options_init(fm_fit_options* options, size_t struct_size) {
  return init_typed(fit_table(), options, struct_size, "fm_fit_options_init");
}

FM_API fm_status fm_denoise(fm_mesh* mesh, const fm_denoise_options* options,
                            fm_progress_fn progress, void* user_data) {
  return guard([&] {
    const char* fn = "fm_denoise";
    require(mesh, fn, "mesh");
    const Prepared p = prepare(denoise_table(), options, fn, "options");
    run_stages(*mesh, {p.info}, {p.options}, nullptr, make_progress(progress, user_data), fn);
  });
}

FM_API fm_status fm_simplify(fm_mesh* mesh, const fm_simplify_options* options,
                             fm_progress_fn progress, void* user_data) {
  return guard([&] {
    const char* fn = "fm_simplify";
    require(mesh, fn, "mesh");
    const Prepared p = prepare(simplify_table(), options, fn, "options");
    run_stages(*mesh, {p.info}, {p.options}, nullptr, make_progress(progress, user_data), fn);
  });
}

FM_API fm_status fm_improve(fm_mesh* mesh, const fm_mesh* reference,
                            const fm_improve_options* options, fm_progress_fn progress,
                            void* user_data) {
  return guard([&] {
    const char* fn = "fm_improve";
    require(mesh, fn, "mesh");
    const Prepared p = prepare(improve_table(), options, fn, "options");
    run_stages(*mesh, {p.info}, {p.options}, reference, make_progress(progress, user_data), fn);
  });
}

FM_API fm_status fm_simplify_improve(fm_mesh* mesh, const fm_simplify_options* simplify,
                                     const fm_improve_options* improve, fm_progress_fn progress,
                                     void* user_data) {
  return guard([&] {
    const char* fn = "fm_simplify_improve";
    require(mesh, fn, "mesh");
    const Prepared s = prepare(simplify_table(), simplify, fn, "simplify");
    const Prepared i = prepare(improve_table(), improve, fn, "improve");
    run_stages(*mesh, {s.info, i.info}, {s.options, i.options}, nullptr,
               make_progress(progress, user_data), fn);
  });
}

FM_API fm_status fm_subdivide(fm_mesh* mesh, const fm_subdivide_options* options,
                              fm_progress_fn progress, void* user_data) {
  return guard([&] {
    const char* fn = "fm_subdivide";
    require(mesh, fn, "mesh");
    const Prepared p = prepare(subdivide_table(), options, fn, "options");
    run_stages(*mesh, {p.info}, {p.options}, nullptr, make_progress(progress, user_data), fn);
  });
}

FM_API fm_status fm_fit(fm_mesh* mesh, const fm_mesh* target, const fm_fit_options* options,
                        fm_progress_fn progress, void* user_data) {
  return guard([&] {
    const char* fn = "fm_fit";
    require(mesh, fn, "mesh");
    const Prepared p = prepare(fit_table(), options, fn, "options");
    const bool has_file = !option_string(p.options, "target").empty();
    if (target == nullptr && !has_file)
      throw InvalidArgument(std::string(fn) +
                            ": no target: give a target mesh or options->target_file");
    if (target != nullptr && has_file)
      throw InvalidArgument(std::string(fn) +
                            ": give a target mesh or options->target_file, not both");
    // a target mesh is the pipeline's reference, which the fit stage fits to
    // when its target option is empty
    run_stages(*mesh, {p.info}, {p.options}, target, make_progress(progress, user_data), fn);
  });
}
