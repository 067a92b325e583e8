// Mesh-level improve(): weld, improve positions with seams as curves, write the
// positions back and re-evaluate the attributes of every moved vertex on its
// own side of every seam.

#include <algorithm>
#include <cmath>
#include <deque>
#include <memory>
#include <string>
#include <string_view>

#include "fairmesh/algorithms/improve.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/scene/weld.hpp"
#include "scene/vertex_normals.hpp"
#include "scene/wedges.hpp"

namespace fairmesh {

namespace {

bool starts_with(std::string_view s, std::string_view prefix) {
  return s.substr(0, prefix.size()) == prefix;
}

// Streams whose values follow the surface (interpolated at the new position).
bool interpolated(std::string_view name) {
  return starts_with(name, "TEXCOORD_") || starts_with(name, "COLOR_") || name == "NORMAL" ||
         name == "TANGENT";
}

void normalize3(double* v) {
  const double l = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (l > 0)
    for (int k = 0; k < 3; ++k) v[k] /= l;
}

struct Location {
  int face = -1;
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
};

// The point of the input surface under `p` on the side (chart) of wedge `wedge`
// around welded vertex `v`: the closest point among the faces reachable from
// v's faces of that wedge without crossing a seam, up to `rings` steps.
Location locate(const TriMesh& tm, const Positions& V, const Triangles& F,
                const detail::WedgeMap& wm, int v, int wedge, const Eigen::Vector3d& p, int rings) {
  auto wedge_at = [&](int f, int vertex) {
    int k = 0;
    for (auto u : tm.fv_range(OpenMesh::FaceHandle(f))) {
      if (u.idx() == vertex) return wm.corner_wedges(f, k);
      ++k;
    }
    return -1;
  };
  Location best;
  double best_d2 = std::numeric_limits<double>::infinity();
  std::deque<std::pair<int, int>> queue;  // (face, ring)
  std::vector<int> seen;
  for (auto f : tm.vf_range(OpenMesh::VertexHandle(v)))
    if (wedge_at(f.idx(), v) == wedge) {
      queue.emplace_back(f.idx(), 0);
      seen.push_back(f.idx());
    }
  while (!queue.empty()) {
    const auto [f, ring] = queue.front();
    queue.pop_front();
    const Eigen::Vector3d a = V.row(F(f, 0)).transpose(), b = V.row(F(f, 1)).transpose(),
                          c = V.row(F(f, 2)).transpose();
    const ClosestPoint cp = closest_point_on_triangle(p, a, b, c);
    if (cp.squared_distance < best_d2) {
      best_d2 = cp.squared_distance;
      best.face = f;
      best.barycentric = cp.barycentric;
    }
    if (ring >= rings) continue;
    for (auto h : tm.fh_range(OpenMesh::FaceHandle(f))) {
      const auto g = tm.opposite_face_handle(h);
      if (!g.is_valid() || std::find(seen.begin(), seen.end(), g.idx()) != seen.end()) continue;
      const int x = tm.from_vertex_handle(h).idx(), y = tm.to_vertex_handle(h).idx();
      if (wedge_at(f, x) != wedge_at(g.idx(), x) || wedge_at(f, y) != wedge_at(g.idx(), y))
        continue;  // a seam
      seen.push_back(g.idx());
      queue.emplace_back(g.idx(), ring + 1);
    }
  }
  return best;
}

}  // namespace

ImproveReport improve(Mesh& mesh, const ImproveOptions& options, const Mesh* reference,
                      const Progress& progress) {
  validate(options);
  const std::string who = "improve: mesh '" + mesh.name + "'";
  std::optional<detail::SeamedMesh> seamed =
      detail::seamed_mesh(mesh, options.normals, options.normal_angle, options.lock_border);
  if (!seamed) {
    ImproveReport empty;
    empty.warnings.push_back(who + " has no triangles");
    return empty;
  }
  WeldedMesh& welded = seamed->welded;
  const detail::WedgeMap& wm = seamed->wedges;
  const std::optional<double> normal_angle = seamed->normal_angle;
  const detail::TakenNormals& taken = seamed->taken;
  const Positions& V = seamed->V;
  const Triangles& F = seamed->F;

  ImproveConstraints constraints;
  constraints.curve_edges = detail::seam_edges(welded, wm);
  constraints.pinned = std::move(seamed->held);
  std::unique_ptr<ReferenceSurface> surface;
  if (reference) {
    const WeldedMesh wr = weld(*reference);
    if (wr.mesh.n_faces() == 0)
      throw InvalidArgument(who + ": the reference mesh has no triangles");
    surface = std::make_unique<ReferenceSurface>(positions(wr.mesh), triangles(wr.mesh));
  }
  ImproveResult r = improve(V, F, options, constraints, surface.get(), progress);

  // --- attributes of moved vertices, per primitive, from the input values
  progress.report("improve: attributes", 0.0);
  const TriMesh& tm = welded.mesh;
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    Primitive& prim = mesh.primitives[p];
    if (!prim.is_surface() || welded.vertex_map[p].empty() || welded.vertex_map[p][0] < 0) continue;
    const Primitive input = prim;
    for (std::size_t lv = 0; lv < prim.vertex_count(); ++lv) {
      const int w = welded.vertex_map[p][lv];
      if (w < 0 || (r.V.row(w) - V.row(w)).squaredNorm() == 0) continue;
      const int wedge = wm.offset[p] + wm.canonical[p][lv];
      const Location at = locate(tm, V, F, wm, w, wedge, r.V.row(w).transpose(), 3);
      if (at.face < 0) continue;
      int corner[3];
      for (int k = 0; k < 3; ++k) corner[k] = wm.corner_local(at.face, k);
      int nearest = 0;
      at.barycentric.maxCoeff(&nearest);
      auto update = [&](AttributeStream& out, const AttributeStream& in, bool morph) {
        if (!morph && !interpolated(in.name)) return;
        const int c = in.components;
        if (c <= 0 || in.count() != prim.vertex_count()) return;
        double value[16] = {0};
        for (int k = 0; k < 3; ++k)
          for (int j = 0; j < c && j < 16; ++j)
            value[j] += at.barycentric[k] * in.at(static_cast<std::size_t>(corner[k]), j);
        if (!morph && (in.name == "NORMAL" || in.name == "TANGENT") && c >= 3) normalize3(value);
        if (!morph && in.name == "TANGENT" && c == 4)
          value[3] = in.at(static_cast<std::size_t>(corner[nearest]), 3);
        for (int j = 0; j < c && j < 16; ++j)
          out.values[lv * static_cast<std::size_t>(c) + static_cast<std::size_t>(j)] = value[j];
      };
      for (std::size_t s = 0; s < prim.attributes.size(); ++s)
        update(prim.attributes[s], input.attributes[s], false);
      for (std::size_t t = 0; t < prim.targets.size(); ++t)
        for (std::size_t s = 0; s < prim.targets[t].attributes.size(); ++s)
          update(prim.targets[t].attributes[s], input.targets[t].attributes[s], true);
    }
  }
  set_positions(welded.mesh, r.V);
  unweld_positions(welded, mesh);
  if (normal_angle) {
    detail::rebuild_normals(mesh, taken, *normal_angle);
    r.report.normals_recomputed = true;
    if (taken.tangents_dropped)
      r.report.warnings.push_back("TANGENT dropped (normals were recomputed)");
  }
  for (auto& w : r.report.warnings) w = who + ": " + w;
  return r.report;
}

}  // namespace fairmesh
