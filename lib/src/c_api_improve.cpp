// C API: the improve stage (fairmesh/improve.hpp) on an fm_mesh. The C++
// stage moves vertices along the surface; this wrapper adds what a host's
// mesh needs on top: UV seams and face-group borders become curve edges, locks
// become pins, and per-corner UVs and shape displacements are re-evaluated
// where vertices moved (the mesh-level improve(Mesh&) does the same for
// glTF primitives).

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <memory>

#include "c_api_internal.hpp"
#include "fairmesh/closest_point.hpp"

#ifdef FM_CAPI_HAS_IMPROVE

#include "fairmesh/improve.hpp"
using namespace fairmesh;
using namespace fairmesh::capi;

namespace {

fm_improve_options defaults() {
  const ImproveOptions d;
  fm_improve_options o{};
  o.size = sizeof o;
  o.shape = static_cast<int32_t>(d.shape);
  o.fidelity = d.fidelity;
  o.density = d.density;
  o.barycenter = d.barycenter;
  o.curve_fidelity = d.curve_fidelity;
  o.feature_angle = d.feature_angle;
  o.lock_border = d.lock_border ? 1 : 0;
  o.slide_curves = d.slide_curves ? 1 : 0;
  o.projection = static_cast<int32_t>(d.projection);
  o.max_error_growth = d.max_error_growth;
  o.max_deviation = d.max_deviation;
  o.repair_rounds = d.repair_rounds;
  o.threads = d.solver.threads;
  return o;
}

ImproveOptions convert(const fm_improve_options& o, const char* fn) {
  check_enum(o.shape, FM_SHAPE_COTANGENT, FM_SHAPE_ZERO, fn, "shape targets");
  check_enum(o.projection, FM_PROJECTION_NONE, FM_PROJECTION_PROJECT_AND_RESOLVE, fn, "projection");
  if (o.threads < 0) throw InvalidArgument(std::string(fn) + ": threads is negative");
  ImproveOptions d;
  d.shape = static_cast<ShapeTargets>(o.shape);
  d.fidelity = o.fidelity;
  d.density = o.density;
  d.barycenter = o.barycenter;
  d.curve_fidelity = o.curve_fidelity;
  d.feature_angle = o.feature_angle;
  d.lock_border = o.lock_border != 0;
  d.slide_curves = o.slide_curves != 0;
  d.projection = static_cast<Projection>(o.projection);
  d.max_error_growth = o.max_error_growth;
  d.max_deviation = o.max_deviation;
  d.repair_rounds = o.repair_rounds;
  d.solver.threads = o.threads;
  validate(d);
  return d;
}

/// The triangulated mesh with, per triangle corner, its mesh corner and wedge,
/// and the seam structure between triangles.
struct Charts {
  Triangles F, corners;              // #T by 3: vertices, mesh corners
  std::vector<int> face;             // #T: mesh face
  std::vector<std::uint32_t> wedge;  // per mesh corner (the corner itself when no attributes)
  std::vector<std::vector<std::pair<int, int>>> around;  // vertex -> (triangle, k)
  // (triangle, edge k from corner k to k+1) -> neighbouring triangle or -1
  std::vector<std::array<int, 3>> neighbour;
  std::vector<std::array<bool, 3>> seam;

  [[nodiscard]] std::uint32_t wedge_at(int t, int k) const {
    return wedge[static_cast<std::size_t>(corners(t, k))];
  }
};

Charts build_charts(const fm_mesh& m) {
  Charts c;
  c.F = triangulate(m, &c.face, &c.corners);
  c.wedge = corner_wedges(m);
  const bool attributes = !c.wedge.empty();
  if (!attributes) {
    // One wedge per vertex: its first corner.
    c.wedge.assign(m.corner_count(), 0);
    std::vector<std::int64_t> first(m.vertex_count(), -1);
    for (std::size_t k = 0; k < m.corner_count(); ++k) {
      auto& f = first[m.indices[k]];
      if (f < 0) f = static_cast<std::int64_t>(k);
      c.wedge[k] = static_cast<std::uint32_t>(f);
    }
  }
  const auto nt = static_cast<std::size_t>(c.F.rows());
  c.around.assign(m.vertex_count(), {});
  for (std::size_t t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k)
      c.around[static_cast<std::size_t>(c.F(static_cast<Eigen::Index>(t), k))].emplace_back(
          static_cast<int>(t), k);
  std::map<std::pair<int, int>, std::vector<std::pair<int, int>>> edges;
  for (std::size_t t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k) {
      const int a = c.F(static_cast<Eigen::Index>(t), k),
                b = c.F(static_cast<Eigen::Index>(t), (k + 1) % 3);
      edges[{std::min(a, b), std::max(a, b)}].emplace_back(static_cast<int>(t), k);
    }
  c.neighbour.assign(nt, {-1, -1, -1});
  c.seam.assign(nt, {false, false, false});
  auto wedge_of = [&](int t, int vertex) {
    for (int k = 0; k < 3; ++k)
      if (c.F(t, k) == vertex) return c.wedge_at(t, k);
    return std::uint32_t(-1);
  };
  auto group_of = [&](int t) {
    return m.face_groups.empty()
               ? 0
               : m.face_groups[static_cast<std::size_t>(c.face[static_cast<std::size_t>(t)])];
  };
  for (const auto& [key, uses] : edges) {
    if (uses.size() != 2) continue;  // boundary or non-manifold: no neighbour
    const auto [t0, k0] = uses[0];
    const auto [t1, k1] = uses[1];
    c.neighbour[static_cast<std::size_t>(t0)][static_cast<std::size_t>(k0)] = t1;
    c.neighbour[static_cast<std::size_t>(t1)][static_cast<std::size_t>(k1)] = t0;
    const bool s = wedge_of(t0, key.first) != wedge_of(t1, key.first) ||
                   wedge_of(t0, key.second) != wedge_of(t1, key.second) ||
                   group_of(t0) != group_of(t1);
    c.seam[static_cast<std::size_t>(t0)][static_cast<std::size_t>(k0)] = s;
    c.seam[static_cast<std::size_t>(t1)][static_cast<std::size_t>(k1)] = s;
  }
  return c;
}

std::vector<std::array<int, 2>> seam_edges(const Charts& c) {
  std::vector<std::array<int, 2>> out;
  for (Eigen::Index t = 0; t < c.F.rows(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int n = c.neighbour[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)];
      if (!c.seam[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)] || n < t) continue;
      const int a = c.F(t, k), b = c.F(t, (k + 1) % 3);
      out.push_back({std::min(a, b), std::max(a, b)});
    }
  return out;
}

struct Location {
  int triangle = -1;
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
};

/// The point of the input surface closest to p among the triangles reachable
/// from vertex v's triangles of wedge `wedge` without crossing a seam, up to
/// `rings` steps.
Location locate(const Charts& c, const Positions& V, int v, std::uint32_t wedge,
                const Eigen::Vector3d& p, int rings) {
  Location best;
  double best_d2 = std::numeric_limits<double>::infinity();
  std::deque<std::pair<int, int>> queue;
  std::vector<int> seen;
  for (const auto& [t, k] : c.around[static_cast<std::size_t>(v)])
    if (c.wedge_at(t, k) == wedge) {
      queue.emplace_back(t, 0);
      seen.push_back(t);
    }
  while (!queue.empty()) {
    const auto [t, ring] = queue.front();
    queue.pop_front();
    const ClosestPoint cp =
        closest_point_on_triangle(p, V.row(c.F(t, 0)).transpose(), V.row(c.F(t, 1)).transpose(),
                                  V.row(c.F(t, 2)).transpose());
    if (cp.squared_distance < best_d2) {
      best_d2 = cp.squared_distance;
      best.triangle = t;
      best.barycentric = cp.barycentric;
    }
    if (ring >= rings) continue;
    for (int k = 0; k < 3; ++k) {
      const int n = c.neighbour[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)];
      if (n < 0 || c.seam[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)] ||
          std::find(seen.begin(), seen.end(), n) != seen.end())
        continue;
      seen.push_back(n);
      queue.emplace_back(n, ring + 1);
    }
  }
  return best;
}

}  // namespace

FM_API fm_status fm_improve_options_init(fm_improve_options* options, size_t struct_size) {
  return init_struct(options, struct_size, defaults(), "fm_improve_options_init");
}

FM_API fm_status fm_improve_report_init(fm_improve_report* report, size_t struct_size) {
  fm_improve_report d{};
  d.size = sizeof d;
  return init_struct(report, struct_size, d, "fm_improve_report_init");
}

FM_API fm_status fm_improve(fm_mesh* mesh, const fm_mesh* reference,
                            const fm_improve_options* options, fm_progress_fn progress,
                            void* user_data, fm_improve_report* report) {
  return guard([&] {
    const char* fn = "fm_improve";
    require(mesh, fn, "mesh");
    if (report) check_struct(report, fn, "report");
    const ImproveOptions o = convert(read_struct(options, defaults(), fn, "options"), fn);
    fm_mesh& m = *mesh;
    const Charts charts = build_charts(m);
    ImproveConstraints c;
    c.curve_edges = seam_edges(charts);
    if (!m.locks.empty())
      for (std::uint8_t l : m.locks) c.pinned.push_back(l != 0);
    std::unique_ptr<ReferenceSurface> surface;
    if (reference) {
      if (reference->face_count() == 0)
        throw InvalidArgument(std::string(fn) + ": the reference mesh has no faces");
      surface = std::make_unique<ReferenceSurface>(reference->V, triangulate(*reference));
    }
    const Progress pr = make_progress(progress, user_data);
    ImproveResult r = improve(m.V, charts.F, o, c, surface.get(), pr);
    pr.check();

    // Re-evaluate per-corner UVs, per-vertex UVs and shape displacements at the
    // moved vertices, on the input surface, chart by chart.
    std::vector<fm_attribute> uvs = m.uvs;
    std::vector<Positions> shapes;
    for (const auto& s : m.shapes) shapes.push_back(s - m.V);  // displacements first
    std::vector<std::vector<std::size_t>> corners_of(m.vertex_count());
    for (std::size_t k = 0; k < m.corner_count(); ++k) corners_of[m.indices[k]].push_back(k);
    for (std::size_t v = 0; v < m.vertex_count(); ++v) {
      const auto vi = static_cast<Eigen::Index>(v);
      if ((r.V.row(vi) - m.V.row(vi)).squaredNorm() == 0 || m.locked(v)) continue;
      const Eigen::Vector3d p = r.V.row(vi).transpose();
      bool first = true;
      std::vector<std::uint32_t> done;
      for (std::size_t k : corners_of[v]) {
        const std::uint32_t w = charts.wedge[k];
        if (std::find(done.begin(), done.end(), w) != done.end()) continue;
        done.push_back(w);
        const Location at = locate(charts, m.V, static_cast<int>(v), w, p, 3);
        if (at.triangle < 0) continue;
        const int t = at.triangle;
        for (std::size_t layer = 0; layer < uvs.size(); ++layer) {
          const fm_attribute& in = m.uvs[layer];
          if (in.domain == FM_DOMAIN_CORNER) {
            Eigen::RowVector2d value = Eigen::RowVector2d::Zero();
            for (int j = 0; j < 3; ++j)
              value += at.barycentric[j] * in.values.row(charts.corners(t, j));
            for (std::size_t q : corners_of[v])
              if (charts.wedge[q] == w) uvs[layer].values.row(static_cast<Eigen::Index>(q)) = value;
          } else if (first) {
            Eigen::RowVector2d value = Eigen::RowVector2d::Zero();
            for (int j = 0; j < 3; ++j) value += at.barycentric[j] * in.values.row(charts.F(t, j));
            uvs[layer].values.row(vi) = value;
          }
        }
        if (first)
          for (std::size_t s = 0; s < shapes.size(); ++s) {
            Eigen::RowVector3d d = Eigen::RowVector3d::Zero();
            for (int j = 0; j < 3; ++j)
              d += at.barycentric[j] * (m.shapes[s].row(charts.F(t, j)) - m.V.row(charts.F(t, j)));
            shapes[s].row(vi) = d;
          }
        first = false;
      }
    }
    for (auto& s : shapes) s += r.V;  // back to absolute positions

    const ImproveReport& d = r.report;
    fm_improve_report out{};
    out.size = sizeof out;
    out.pinned = d.pinned;
    out.curve_vertices = d.curve_vertices;
    out.crease_edges = d.crease_edges;
    out.bad_faces_initial = d.bad_faces_initial;
    out.bad_faces_final = d.bad_faces_final;
    out.restored_vertices = d.restored_vertices;
    out.repair_rounds = d.repair_rounds;
    out.displacement_mean = d.displacement_mean;
    out.displacement_max = d.displacement_max;
    out.projection_distance_max = d.projection_distance_max;
    out.input_error = d.input_error;
    out.output_error = d.output_error;
    out.residual = d.residual;
    out.seconds = d.total_seconds;
    commit_positions(m, std::move(r.V), &shapes);
    m.uvs = std::move(uvs);
    write_struct(report, out, fn, "report");
  });
}

#else  // the stage is not part of this build

using namespace fairmesh::capi;

FM_API fm_status fm_improve_options_init(fm_improve_options* options, size_t struct_size) {
  fm_improve_options d{};
  d.size = sizeof d;
  return init_struct(options, struct_size, d, "fm_improve_options_init");
}

FM_API fm_status fm_improve_report_init(fm_improve_report* report, size_t struct_size) {
  fm_improve_report d{};
  d.size = sizeof d;
  return init_struct(report, struct_size, d, "fm_improve_report_init");
}

FM_API fm_status fm_improve(fm_mesh* mesh, const fm_mesh* reference,
                            const fm_improve_options* options, fm_progress_fn progress,
                            void* user_data, fm_improve_report* report) {
  (void)mesh, (void)reference, (void)options, (void)progress, (void)user_data, (void)report;
  return guard([] { unsupported("fm_improve", "improve"); });
}

#endif
