#include "heatmap.hpp"

#include <algorithm>
#include <cmath>

#include "common.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/geometry/metrics.hpp"

namespace fairmesh::cli {

std::array<double, 3> heat_color(double t) {
  if (!(t > 0)) t = 0;  // also NaN
  t = std::min(t, 1.0);
  // 5 stops, linear between them
  static constexpr std::array<std::array<double, 3>, 5> stops = {
      {{0, 0, 1}, {0, 1, 1}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}}};
  const double x = t * 4.0;
  const int i = std::min(static_cast<int>(x), 3);
  const double f = x - i;
  std::array<double, 3> c{};
  for (int k = 0; k < 3; ++k)
    c[static_cast<std::size_t>(k)] =
        (1 - f) * stops[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)] +
        f * stops[static_cast<std::size_t>(i) + 1][static_cast<std::size_t>(k)];
  return c;
}

namespace {

// Distance of every POSITION of the surface primitives of `mesh` to `tree`, per primitive.
std::vector<std::vector<double>> vertex_distances(const Mesh& mesh, const ClosestPointTree& tree,
                                                  int threads) {
  std::vector<std::vector<double>> out(mesh.primitives.size());
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    const Primitive& prim = mesh.primitives[p];
    const AttributeStream* pos = prim.find("POSITION");
    if (!prim.is_surface() || !pos || pos->components != 3) continue;
    const std::size_t n = pos->count();
    std::vector<ClosestPoint> hits(n);
    tree.closest_batch(pos->values.data(), n, hits.data(), {.threads = threads});
    out[p].resize(n);
    for (std::size_t i = 0; i < n; ++i) out[p][i] = hits[i].distance();
  }
  return out;
}

void set_colors(Primitive& prim, const std::vector<double>& d, double scale) {
  AttributeStream* c = prim.find("COLOR_0");
  if (!c) {
    prim.attributes.push_back({});
    c = &prim.attributes.back();
    c->name = "COLOR_0";
  }
  c->components = 3;
  c->matrix = false;
  c->component_type = ComponentType::f32;
  c->normalized = false;
  c->values.resize(3 * d.size());
  for (std::size_t i = 0; i < d.size(); ++i) {
    const auto rgb = heat_color(scale > 0 ? d[i] / scale : 0.0);
    for (std::size_t k = 0; k < 3; ++k) c->values[3 * i + k] = rgb[k];
  }
}

}  // namespace

std::vector<HeatmapMesh> add_distance_colors(Scene& b,
                                             const std::vector<const TriMesh*>& a_surfaces,
                                             double max_relative, int threads) {
  if (a_surfaces.empty()) throw InvalidArgument("heat map: no surface to measure against");
  std::vector<HeatmapMesh> out;
  std::size_t k = 0;
  for (Mesh& mesh : b.meshes) {
    if (!has_surface(mesh)) continue;
    const TriMesh& a = *a_surfaces[a_surfaces.size() == 1 ? 0 : std::min(k, a_surfaces.size() - 1)];
    ++k;
    const ClosestPointTree tree(a);
    const auto d = vertex_distances(mesh, tree, threads);
    HeatmapMesh h;
    h.name = mesh.name;
    h.diagonal = measure(a).bbox_diagonal;
    for (const auto& v : d) {
      h.vertices += v.size();
      for (double x : v) h.max = std::max(h.max, x);
    }
    h.scale = max_relative > 0 ? max_relative * h.diagonal : h.max;
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p)
      if (!d[p].empty()) set_colors(mesh.primitives[p], d[p], h.scale);
    out.push_back(h);
  }
  return out;
}

}  // namespace fairmesh::cli
