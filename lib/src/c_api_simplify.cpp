// C API: the simplify stage (fairmesh/simplify.hpp) on an fm_mesh.

#include <cmath>

#include "c_api_internal.hpp"

#ifdef FM_CAPI_HAS_SIMPLIFY

#include "fairmesh/simplify.hpp"
using namespace fairmesh;
using namespace fairmesh::capi;

namespace {

fm_simplify_options defaults() {
  const SimplifyOptions d;
  fm_simplify_options o{};
  o.size = sizeof o;
  o.target = static_cast<int32_t>(d.target);
  o.ratio = d.ratio;
  o.faces = d.faces;
  o.max_error = d.max_error;
  o.lock_border = d.lock_border ? 1 : 0;
  o.preserve_seams = d.preserve_seams ? 1 : 0;
  o.max_normal_deviation = d.max_normal_deviation;
  o.min_angle = d.min_angle;
  o.max_valence = d.max_valence;
  o.measure_error = d.measure_error ? 1 : 0;
  return o;
}

SimplifyOptions convert(const fm_simplify_options& o, const char* fn) {
  check_enum(o.target, FM_SIMPLIFY_RATIO, FM_SIMPLIFY_ERROR, fn, "simplify target");
  SimplifyOptions s;
  s.target = static_cast<SimplifyTarget>(o.target);
  s.ratio = o.ratio;
  s.faces = o.faces;
  s.max_error = o.max_error;
  s.lock_border = o.lock_border != 0;
  s.preserve_seams = o.preserve_seams != 0;
  s.max_normal_deviation = o.max_normal_deviation;
  s.min_angle = o.min_angle;
  s.max_valence = o.max_valence;
  s.measure_error = o.measure_error != 0;
  validate(s);
  return s;
}

}  // namespace

FM_API fm_status fm_simplify_options_init(fm_simplify_options* options, size_t struct_size) {
  return init_struct(options, struct_size, defaults(), "fm_simplify_options_init");
}

FM_API fm_status fm_simplify_report_init(fm_simplify_report* report, size_t struct_size) {
  fm_simplify_report d{};
  d.size = sizeof d;
  d.hausdorff = d.hausdorff_relative = d.rms = d.rms_relative = -1;
  return init_struct(report, struct_size, d, "fm_simplify_report_init");
}

FM_API fm_status fm_simplify(fm_mesh* mesh, const fm_simplify_options* options,
                             fm_progress_fn progress, void* user_data, fm_simplify_report* report) {
  return guard([&] {
    const char* fn = "fm_simplify";
    require(mesh, fn, "mesh");
    if (report) check_struct(report, fn, "report");
    const SimplifyOptions o = convert(read_struct(options, defaults(), fn, "options"), fn);
    fm_mesh& m = *mesh;

    std::vector<int> triangle_face;
    Triangles triangle_corners;
    const Triangles F = triangulate(m, &triangle_face, &triangle_corners);
    SimplifyConstraints c;
    // Wedge ids are the first corner of each wedge: the result's corner ids are
    // then directly the corner whose attributes an output corner carries.
    const std::vector<std::uint32_t> wedges = corner_wedges(m);
    if (!wedges.empty()) {
      c.corner_wedges.resize(F.rows(), 3);
      for (Eigen::Index t = 0; t < F.rows(); ++t)
        for (int k = 0; k < 3; ++k)
          c.corner_wedges(t, k) = static_cast<int>(wedges[triangle_corners(t, k)]);
    }
    if (!m.locks.empty())
      for (std::uint8_t l : m.locks) c.locked.push_back(l != 0);
    if (!m.face_groups.empty())
      for (int f : triangle_face)
        c.face_groups.push_back(m.face_groups[static_cast<std::size_t>(f)]);

    const Progress pr = make_progress(progress, user_data);
    SimplifyResult r = simplify(m.V, F, o, c, pr);
    pr.check();

    // Face and corner origins in terms of the mesh's own faces and corners.
    const auto nf = static_cast<std::size_t>(r.F.rows());
    std::vector<std::int32_t> face_from(nf), corner_from(3 * nf, -1);
    std::vector<int> first_corner(m.vertex_count(), -1);
    for (std::size_t k = 0; k < m.corner_count(); ++k)
      if (first_corner[m.indices[k]] < 0) first_corner[m.indices[k]] = static_cast<int>(k);
    for (std::size_t f = 0; f < nf; ++f) {
      const int t = r.face_origin[f];
      face_from[f] = triangle_face[static_cast<std::size_t>(t)];
      for (int k = 0; k < 3; ++k) {
        std::int32_t corner = -1;
        if (r.corner_wedges.rows() != 0) {
          corner = r.corner_wedges(static_cast<Eigen::Index>(f), k);
        } else {
          // Without per-corner data any corner of the vertex will do; prefer
          // the one in the face this face descends from.
          const int v =
              r.vertex_origin[static_cast<std::size_t>(r.F(static_cast<Eigen::Index>(f), k))];
          for (int j = 0; j < 3; ++j)
            if (F(t, j) == v) corner = triangle_corners(t, j);
          if (corner < 0) corner = first_corner[static_cast<std::size_t>(v)];
        }
        corner_from[3 * f + static_cast<std::size_t>(k)] = corner;
      }
    }
    const SimplifyReport& s = r.report;
    fm_simplify_report out{};
    out.size = sizeof out;
    out.input_vertices = s.input_vertices;
    out.input_faces = s.input_faces;
    out.output_vertices = s.output_vertices;
    out.output_faces = s.output_faces;
    out.target_faces = s.target_faces;
    out.target_reached = s.target_reached ? 1 : 0;
    out.collapses = s.collapses;
    out.locked_vertices = s.locked_vertices;
    out.seam_edges = s.seam_edges;
    out.hausdorff = s.hausdorff;
    out.hausdorff_relative = s.hausdorff_relative;
    out.rms = s.rms;
    out.rms_relative = s.rms_relative;
    out.diagonal = s.diagonal;
    out.seconds = s.seconds;
    replace_with_subset(m, std::move(r.V), r.F, r.vertex_origin, face_from, corner_from);
    write_struct(report, out, fn, "report");
  });
}

#else  // the stage is not part of this build

using namespace fairmesh::capi;

FM_API fm_status fm_simplify_options_init(fm_simplify_options* options, size_t struct_size) {
  fm_simplify_options d{};
  d.size = sizeof d;
  return init_struct(options, struct_size, d, "fm_simplify_options_init");
}

FM_API fm_status fm_simplify_report_init(fm_simplify_report* report, size_t struct_size) {
  fm_simplify_report d{};
  d.size = sizeof d;
  return init_struct(report, struct_size, d, "fm_simplify_report_init");
}

FM_API fm_status fm_simplify(fm_mesh* mesh, const fm_simplify_options* options,
                             fm_progress_fn progress, void* user_data, fm_simplify_report* report) {
  (void)mesh, (void)options, (void)progress, (void)user_data, (void)report;
  return guard([] { unsupported("fm_simplify", "simplify"); });
}

#endif
