// The low-level simplify(): its options check, the geometric helpers shared by
// its steps and the remeshing (simplify_internal.hpp), and the order of the
// steps (simplify_steps.hpp: simplify_steps.cpp, simplify_crease.cpp).

#include "fairmesh/algorithms/simplify.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "algorithms/simplify/simplify_internal.hpp"
#include "algorithms/simplify/simplify_steps.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/closest_point.hpp"

namespace fairmesh {

namespace detail {

// The input vertices strictly between a and c on an input crease chain from a
// to c (through vertices of crease degree 2 only, at most max_length long), in
// order from a; empty when there is none.
std::vector<int> crease_path(const std::vector<std::vector<int>>& nbrs, const Positions& V, int a,
                             int c, double max_length) {
  for (int first : nbrs[static_cast<std::size_t>(a)]) {
    std::vector<int> path;
    int prev = a, cur = first;
    double length = (V.row(a) - V.row(first)).norm();
    bool ok = true;
    while (cur != c) {
      const auto& n = nbrs[static_cast<std::size_t>(cur)];
      if (n.size() != 2 || length > max_length) {
        ok = false;
        break;
      }
      path.push_back(cur);
      const int next = n[0] == prev ? n[1] : n[0];
      length += (V.row(cur) - V.row(next)).norm();
      prev = cur;
      cur = next;
    }
    if (ok && !path.empty()) return path;
  }
  return {};
}

// Largest distance to the input of a few points of triangle (a, b, c): its
// centroid and edge midpoints (its corners are input vertices).
double triangle_error(const ClosestPointTree& input, const TriMesh::Point& a,
                      const TriMesh::Point& b, const TriMesh::Point& c) {
  const Eigen::Vector3d p(a[0], a[1], a[2]), q(b[0], b[1], b[2]), r(c[0], c[1], c[2]);
  double e = 0;
  for (const Eigen::Vector3d& x :
       {Eigen::Vector3d((p + q + r) / 3.0), Eigen::Vector3d(0.5 * (p + q)),
        Eigen::Vector3d(0.5 * (q + r)), Eigen::Vector3d(0.5 * (r + p))}) {
    const ClosestPoint cp = input.closest(x);
    if (cp.found()) e = std::max(e, cp.distance());
  }
  return e;
}

void set_flipped_wedges(TriMesh& m, const DecimateState& s, TriMesh::FaceHandle f,
                        const std::array<TriMesh::VertexHandle, 4>& vs,
                        const std::array<int, 4>& wedge) {
  CornerWedges cw;
  int k = 0;
  for (auto v : m.fv_range(f)) {
    cw.vertex[k] = v.idx();
    for (int j = 0; j < 4; ++j)
      if (vs[j] == v) cw.wedge[k] = wedge[j];
    ++k;
  }
  m.property(s.wedges, f) = cw;
}

int input_wedge_toward(const Positions& V, const Triangles& F, const Triangles& corner_wedges,
                       std::span<const int> faces_of_p, int p, const TriMesh::Point& n) {
  int wedge = -1;
  double best = -2;
  for (int f : faces_of_p) {
    const Eigen::Vector3d x0 = V.row(F(f, 0)), x1 = V.row(F(f, 1)), x2 = V.row(F(f, 2));
    Eigen::Vector3d fn = (x1 - x0).cross(x2 - x0);
    if (!(fn.norm() > 0)) continue;
    fn.normalize();
    const double d = fn.dot(Eigen::Vector3d(n[0], n[1], n[2]));
    if (d > best) {
      best = d;
      for (int j = 0; j < 3; ++j)
        if (F(f, j) == p) wedge = corner_wedges(f, j);
    }
  }
  return wedge;
}

CornerWedges split_face_wedges(const TriMesh& m, TriMesh::FaceHandle f, TriMesh::VertexHandle vm,
                               int w_new, const CornerWedges& old) {
  CornerWedges cw;
  int j = 0;
  for (auto v : m.fv_range(f)) {
    cw.vertex[j] = v.idx();
    cw.wedge[j] = v == vm ? w_new : old.find(v.idx());
    ++j;
  }
  return cw;
}

}  // namespace detail

void validate(const SimplifyOptions& o) {
  switch (o.target) {
    case SimplifyTarget::ratio:
      if (!(o.ratio > 0.0 && o.ratio <= 1.0))
        throw InvalidArgument("simplify: ratio must be in (0, 1], got " + std::to_string(o.ratio));
      break;
    case SimplifyTarget::faces:
      if (o.faces < 1) throw InvalidArgument("simplify: target face count must be at least 1");
      break;
    case SimplifyTarget::error:
      if (!(o.max_error > 0.0 && std::isfinite(o.max_error)))
        throw InvalidArgument("simplify: max_error must be a positive relative distance, got " +
                              std::to_string(o.max_error));
      break;
  }
  if (!(o.max_distance >= 0.0 && std::isfinite(o.max_distance)))
    throw InvalidArgument(
        "simplify: max_distance must be a relative distance >= 0 (0 = no cap), "
        "got " +
        std::to_string(o.max_distance));
  if (!(o.max_normal_deviation > 0.0 && o.max_normal_deviation <= 180.0))
    throw InvalidArgument("simplify: max_normal_deviation must be in (0, 180] degrees");
  if (!(o.min_angle >= 0.0 && o.min_angle < 60.0))
    throw InvalidArgument("simplify: min_angle must be in [0, 60) degrees");
  if (o.max_valence != 0 && o.max_valence < 6)
    throw InvalidArgument("simplify: max_valence must be 0 (off) or at least 6");
  if (!(o.flip_angle >= 0.0 && o.flip_angle < 90.0))
    throw InvalidArgument("simplify: flip_angle must be in [0, 90) degrees");
  if (!(o.flip_tolerance >= 0.0 && std::isfinite(o.flip_tolerance)))
    throw InvalidArgument("simplify: flip_tolerance must be >= 0");
  if (!(o.flip_error_growth >= 0.0 && std::isfinite(o.flip_error_growth)))
    throw InvalidArgument("simplify: flip_error_growth must be >= 0");
  if (!(o.crease_angle > 0.0 && o.crease_angle < 180.0))
    throw InvalidArgument("simplify: crease_angle must be in (0, 180) degrees");
  if (!(o.crease_aspect > 1.0 && std::isfinite(o.crease_aspect)))
    throw InvalidArgument("simplify: crease_aspect must be > 1");
  if (!(o.normal_angle >= 0.0 && o.normal_angle <= 180.0))
    throw InvalidArgument("simplify: normal_angle must be in [0, 180] degrees");
  if (!(o.seam_quadric_weight >= 0.0 && std::isfinite(o.seam_quadric_weight)))
    throw InvalidArgument("simplify: seam_quadric_weight must be >= 0");
  if (!(o.remesh_error_growth > 0.0 && std::isfinite(o.remesh_error_growth)))
    throw InvalidArgument("simplify: remesh_error_growth must be > 0");
  if (o.remesh_iterations < 0 || o.remesh_iterations > 100)
    throw InvalidArgument("simplify: remesh_iterations must be in [0, 100], got " +
                          std::to_string(o.remesh_iterations));
}

namespace detail {

// The steps and their state: simplify_steps.hpp.
SimplifyResult simplify_attempt(const Positions& input_positions, const Triangles& F,
                                const SimplifyOptions& options,
                                const SimplifyConstraints& constraints, const Progress& progress,
                                std::size_t face_floor, bool force_measure,
                                const InputSurface* surface, Decimator decimator) {
  SimplifyState s(input_positions, F, options, constraints, progress);
  s.face_floor = face_floor;
  s.force_measure = force_measure;
  s.surface = surface;
  if (decimator == Decimator::automatic && fast_path_supported(options)) {
    flat_decimate(s);
    measure_error(s);
    return std::move(s.result);
  }
  prepare(s);
  if (s.mesh_faces > 0) {
    s.m.request_face_normals();
    s.m.update_face_normals();
    Decimation d(s);
    decimate(s, d);
    if (s.refine) refine_creases(s, d);
    if (s.remesh) remesh(s);
    s.m.release_face_normals();
  }
  s.result.report.collapses = s.collapses;
  flip_pass(s);
  rebuild_output(s);
  measure_error(s);
  return std::move(s.result);
}

}  // namespace detail

SimplifyResult simplify(const Positions& input_positions, const Triangles& F,
                        const SimplifyOptions& options, const SimplifyConstraints& constraints,
                        const Progress& progress) {
  validate(options);
  detail::check_inputs(input_positions, F, constraints);
  return detail::simplify_held(input_positions, F, options, constraints, progress);
}

}  // namespace fairmesh
