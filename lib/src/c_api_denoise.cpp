// C API: the denoise stage (fairmesh/denoise.hpp) on an fm_mesh.

#include <cmath>

#include "c_api_internal.hpp"

#ifdef FM_CAPI_HAS_DENOISE

#include "fairmesh/denoise.hpp"
using namespace fairmesh;
using namespace fairmesh::capi;

namespace {

fm_denoise_options defaults() {
  const DenoiseOptions d;
  fm_denoise_options o{};
  o.size = sizeof o;
  o.strength = d.strength;
  o.lambda = 0.0;
  o.mu = -1.0;
  o.weights = static_cast<int32_t>(d.weights);
  o.boundary = static_cast<int32_t>(d.boundary);
  o.boundary_weight = d.boundary_weight;
  o.features = d.features == FeatureMode::automatic ? FM_AUTO : FM_OFF;
  o.feature_angle = d.feature_detection.feature_angle;
  o.normal_guided = d.normal_guided == NormalGuidedMode::automatic ? FM_AUTO
                    : d.normal_guided == NormalGuidedMode::on      ? FM_ON
                                                                   : FM_OFF;
  o.normal_guided_iterations = d.normal_guided_iterations;
  o.threads = d.solver.threads;
  return o;
}

DenoiseOptions convert(const fm_denoise_options& o, const char* fn) {
  check_enum(o.weights, FM_LAPLACIAN_UNIFORM, FM_LAPLACIAN_MEAN_VALUE, fn, "Laplacian weights");
  check_enum(o.boundary, FM_BOUNDARY_FIXED, FM_BOUNDARY_SMOOTH, fn, "boundary mode");
  if (o.features != FM_AUTO && o.features != FM_OFF)
    throw InvalidArgument(std::string(fn) + ": features must be FM_AUTO or FM_OFF");
  check_enum(o.normal_guided, FM_AUTO, FM_OFF, fn, "normal_guided switch");
  if (!(o.lambda >= 0) || !std::isfinite(o.lambda))
    throw InvalidArgument(std::string(fn) + ": lambda must be >= 0 (0: from strength)");
  if (!std::isfinite(o.mu)) throw InvalidArgument(std::string(fn) + ": mu is not finite");
  if (o.threads < 0) throw InvalidArgument(std::string(fn) + ": threads is negative");
  DenoiseOptions d;
  d.strength = o.strength;
  if (o.lambda > 0) d.lambda = o.lambda;
  if (o.mu >= 0) d.mu = o.mu;
  d.weights = static_cast<LaplacianWeights>(o.weights);
  d.boundary = static_cast<BoundaryMode>(o.boundary);
  d.boundary_weight = o.boundary_weight;
  d.features = o.features == FM_AUTO ? FeatureMode::automatic : FeatureMode::off;
  d.feature_detection.feature_angle = o.feature_angle;
  d.normal_guided = o.normal_guided == FM_AUTO ? NormalGuidedMode::automatic
                    : o.normal_guided == FM_ON ? NormalGuidedMode::on
                                               : NormalGuidedMode::off;
  d.normal_guided_iterations = o.normal_guided_iterations;
  d.solver.threads = o.threads;
  return d;
}

}  // namespace

FM_API fm_status fm_denoise_options_init(fm_denoise_options* options, size_t struct_size) {
  return init_struct(options, struct_size, defaults(), "fm_denoise_options_init");
}

FM_API fm_status fm_denoise_report_init(fm_denoise_report* report, size_t struct_size) {
  fm_denoise_report d{};
  d.size = sizeof d;
  return init_struct(report, struct_size, d, "fm_denoise_report_init");
}

FM_API fm_status fm_denoise(fm_mesh* mesh, const fm_denoise_options* options,
                            fm_progress_fn progress, void* user_data, fm_denoise_report* report) {
  return guard([&] {
    const char* fn = "fm_denoise";
    require(mesh, fn, "mesh");
    if (report) check_struct(report, fn, "report");
    DenoiseOptions o = convert(read_struct(options, defaults(), fn, "options"), fn);
    // Locked vertices are user corners (pinned exactly in the first pass);
    // commit_positions() keeps them exact through the normal-guided pass too.
    o.corners = locked_vertices(*mesh);
    o.pin_corners = true;
    const Progress pr = make_progress(progress, user_data);
    DenoiseResult r = denoise(mesh->V, triangulate(*mesh), o, pr, mesh->shapes);
    pr.check();
    const DenoiseReport& d = r.report;
    fm_denoise_report out{};
    out.size = sizeof out;
    out.lambda = d.lambda;
    out.mu = d.mu;
    out.crease_edges = d.crease_edges;
    out.crease_vertices = d.crease_vertices;
    out.corners = d.corners;
    out.boundary_vertices = d.boundary_vertices;
    out.pinned_vertices = d.pinned_vertices;
    out.closed = d.closed ? 1 : 0;
    out.normal_guided = d.normal_guided ? 1 : 0;
    out.shapes = static_cast<int32_t>(r.shapes.size());
    out.volume_before = d.volume_before;
    out.volume_after = d.volume_after;
    out.mean_displacement = d.mean_displacement;
    out.max_displacement = d.max_displacement;
    out.residual = d.residual;
    out.seconds = d.seconds.total;
    commit_positions(*mesh, std::move(r.positions), &r.shapes);
    write_struct(report, out, fn, "report");
  });
}

#else  // the stage is not part of this build

using namespace fairmesh::capi;

FM_API fm_status fm_denoise_options_init(fm_denoise_options* options, size_t struct_size) {
  fm_denoise_options d{};
  d.size = sizeof d;
  return init_struct(options, struct_size, d, "fm_denoise_options_init");
}

FM_API fm_status fm_denoise_report_init(fm_denoise_report* report, size_t struct_size) {
  fm_denoise_report d{};
  d.size = sizeof d;
  return init_struct(report, struct_size, d, "fm_denoise_report_init");
}

FM_API fm_status fm_denoise(fm_mesh* mesh, const fm_denoise_options* options,
                            fm_progress_fn progress, void* user_data, fm_denoise_report* report) {
  (void)mesh, (void)options, (void)progress, (void)user_data, (void)report;
  return guard([] { unsupported("fm_denoise", "denoise"); });
}

#endif
