// The fast path of simplify(): the steps from the centring to the output on
// the flat-array decimater (flat_decimater.hpp) instead of OpenMesh's.

#include <string>

#include "algorithms/simplify/flat_decimater.hpp"
#include "algorithms/simplify/simplify_steps.hpp"

namespace fairmesh::detail {

bool fast_path_supported(const SimplifyOptions& o) {
  return o.target != SimplifyTarget::error && o.min_angle == 0.0 && o.max_valence == 0 &&
         o.flip_angle == 0.0 && !o.crease_refine && o.remesh_iterations == 0;
}

namespace {

// The report's input fields and warnings of the flat mesh, as build_mesh and
// init_constraints write them for the OpenMesh path.
void describe_input(SimplifyState& s, const FlatDecimater& d) {
  SimplifyReport& report = s.result.report;
  if (d.degenerate_faces())
    report.warnings.push_back(std::to_string(d.degenerate_faces()) +
                              " faces with repeated corners dropped");
  s.extra_faces = d.extra_faces();
  if (!s.extra_faces.empty())
    report.warnings.push_back(std::to_string(s.extra_faces.size()) +
                              " non-manifold faces kept unsimplified (their vertices locked)");
  s.used.assign(d.used().begin(), d.used().end());
  measure_input(s);
  report.seam_edges = d.seam_edges();
  report.locked_vertices = d.locked_vertices();
}

}  // namespace

void flat_decimate(SimplifyState& s) {
  centre(s);
  const SimplifyOptions& o = s.options;
  const FlatDecimaterInput in{s.V, s.F, s.has_wedges ? &s.constraints.corner_wedges : nullptr,
                              &s.constraints.face_groups, &s.constraints.locked, o.lock_border,
                              o.preserve_seams, o.max_normal_deviation, o.seam_quadric_weight,
                              // the fold guard where the distance is held, as init_constraints
                              o.max_distance > 0};
  OutputFaces out;
  {
    FlatDecimater d(in);
    describe_input(s, d);
    s.mesh_faces = d.mesh_faces();
    set_target(s);
    s.progress.report("simplify", 0.0);
    if (s.goal < s.mesh_faces) s.collapses = d.decimate(s.goal, s.progress);
    s.progress.report("simplify", 1.0);
    out.faces.reserve(d.live_faces());
    out.wedges.reserve(d.live_faces());
    s.result.face_origin.reserve(d.live_faces() + s.extra_faces.size());
    d.for_each_face([&](int input_face, int a, int b, int c, int wa, int wb, int wc) {
      out.faces.push_back({a, b, c});
      out.wedges.push_back({wa, wb, wc});
      s.result.face_origin.push_back(input_face);
    });
  }
  s.result.report.collapses = s.collapses;
  assemble_output(s, out);
}

}  // namespace fairmesh::detail
