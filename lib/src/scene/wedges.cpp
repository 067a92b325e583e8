#include "scene/wedges.hpp"

#include <algorithm>
#include <cstring>
#include <string>
#include <unordered_map>

#include "fairmesh/core/error.hpp"

namespace fairmesh::detail {

namespace {

// The bytes of every value vertex v carries in primitive p.
std::string vertex_key(const Primitive& p, std::size_t v) {
  std::string key;
  auto add = [&](const AttributeStream& s) {
    if (s.components <= 0 || v >= s.count()) return;
    const double* d = s.values.data() + v * static_cast<std::size_t>(s.components);
    key.append(reinterpret_cast<const char*>(d),
               sizeof(double) * static_cast<std::size_t>(s.components));
  };
  for (const auto& s : p.attributes) add(s);
  for (const auto& t : p.targets)
    for (const auto& s : t.attributes) add(s);
  return key;
}

int root(const WeldedMesh& w, int v) {
  while (v >= 0 && static_cast<std::size_t>(v) < w.parent.size() &&
         w.parent[static_cast<std::size_t>(v)] != v)
    v = w.parent[static_cast<std::size_t>(v)];
  return v;
}

}  // namespace

std::pair<int, int> WedgeMap::decode(int wedge) const {
  const auto it = std::upper_bound(offset.begin(), offset.end(), wedge);
  const int p = static_cast<int>(it - offset.begin()) - 1;
  return {p, wedge - offset[static_cast<std::size_t>(p)]};
}

WedgeMap build_wedges(const Mesh& mesh, const WeldedMesh& welded) {
  WedgeMap m;
  const std::size_t np = mesh.primitives.size();
  m.canonical.resize(np);
  m.offset.resize(np);
  int total = 0;
  for (std::size_t p = 0; p < np; ++p) {
    const Primitive& prim = mesh.primitives[p];
    m.offset[p] = total;
    const std::size_t n = prim.vertex_count();
    total += static_cast<int>(n);
    auto& canon = m.canonical[p];
    canon.resize(n);
    if (!prim.is_surface()) {
      for (std::size_t v = 0; v < n; ++v) canon[v] = static_cast<int>(v);
      continue;
    }
    std::unordered_map<std::string, int> first;
    first.reserve(n);
    for (std::size_t v = 0; v < n; ++v)
      canon[v] = first.emplace(vertex_key(prim, v), static_cast<int>(v)).first->second;
  }

  const TriMesh& tm = welded.mesh;
  const auto nf = static_cast<Eigen::Index>(tm.n_faces());
  if (welded.faces.size() != tm.n_faces())
    throw InvalidArgument("wedges: the welded mesh has " + std::to_string(tm.n_faces()) +
                          " faces but " + std::to_string(welded.faces.size()) + " face sources");
  m.corner_wedges.resize(nf, 3);
  m.corner_local.resize(nf, 3);
  m.flipped.assign(static_cast<std::size_t>(nf), false);
  m.face_primitive.assign(static_cast<std::size_t>(nf), 0);
  for (auto f : tm.faces()) {
    const FaceSource& src = welded.faces[static_cast<std::size_t>(f.idx())];
    const std::size_t p = src.primitive;
    m.face_primitive[static_cast<std::size_t>(f.idx())] = static_cast<int>(p);
    m.flipped[static_cast<std::size_t>(f.idx())] = src.flipped;
    const auto& vmap = welded.vertex_map[p];
    int k = 0;
    for (auto v : tm.fv_range(f)) {
      // the source corner whose welded vertex is this one (split copies share
      // their parent's root)
      int local = static_cast<int>(src.corner[k]);
      for (int c = 0; c < 3; ++c)
        if (root(welded, vmap[src.corner[c]]) == root(welded, v.idx())) {
          local = static_cast<int>(src.corner[c]);
          break;
        }
      const int canon = m.canonical[p][static_cast<std::size_t>(local)];
      m.corner_local(f.idx(), k) = canon;
      m.corner_wedges(f.idx(), k) = m.offset[p] + canon;
      ++k;
    }
  }
  return m;
}

std::vector<std::array<int, 2>> seam_edges(const WeldedMesh& welded, const WedgeMap& wedges) {
  const TriMesh& tm = welded.mesh;
  auto wedge_at = [&](OpenMesh::FaceHandle f, OpenMesh::VertexHandle v) {
    int k = 0;
    for (auto u : tm.fv_range(f)) {
      if (u == v) return wedges.corner_wedges(f.idx(), k);
      ++k;
    }
    return -1;
  };
  std::vector<std::array<int, 2>> out;
  for (auto e : tm.edges()) {
    if (tm.is_boundary(e)) continue;
    const auto h = tm.halfedge_handle(e, 0);
    const auto f0 = tm.face_handle(h), f1 = tm.opposite_face_handle(h);
    const auto a = tm.from_vertex_handle(h), b = tm.to_vertex_handle(h);
    if (wedge_at(f0, a) != wedge_at(f1, a) || wedge_at(f0, b) != wedge_at(f1, b))
      out.push_back({std::min(a.idx(), b.idx()), std::max(a.idx(), b.idx())});
  }
  return out;
}

std::vector<bool> primitive_border_vertices(const WeldedMesh& welded, const WedgeMap& wedges) {
  const TriMesh& tm = welded.mesh;
  std::vector<bool> out(tm.n_vertices(), false);
  for (auto e : tm.edges()) {
    if (tm.is_boundary(e)) continue;
    const auto h = tm.halfedge_handle(e, 0);
    const int p0 = wedges.face_primitive[static_cast<std::size_t>(tm.face_handle(h).idx())];
    const int p1 =
        wedges.face_primitive[static_cast<std::size_t>(tm.opposite_face_handle(h).idx())];
    if (p0 != p1) {
      out[static_cast<std::size_t>(tm.from_vertex_handle(h).idx())] = true;
      out[static_cast<std::size_t>(tm.to_vertex_handle(h).idx())] = true;
    }
  }
  return out;
}

std::vector<bool> split_vertices(const WeldedMesh& welded) {
  std::vector<bool> out(welded.mesh.n_vertices(), false);
  for (std::size_t v = 0; v < welded.parent.size() && v < out.size(); ++v)
    if (welded.parent[v] != static_cast<int>(v)) {
      out[v] = true;
      const int r = root(welded, static_cast<int>(v));
      if (r >= 0 && static_cast<std::size_t>(r) < out.size())
        out[static_cast<std::size_t>(r)] = true;
    }
  return out;
}

std::optional<SeamedMesh> seamed_mesh(Mesh& mesh, NormalHandling normals, double normal_angle,
                                      bool lock_border) {
  SeamedMesh s;
  s.welded = weld(mesh);
  if (s.welded.mesh.n_faces() == 0) return std::nullopt;
  s.normal_angle = take_normals_for(mesh, s.welded, normals, normal_angle, s.taken);
  s.wedges = build_wedges(mesh, s.welded);
  s.V = positions(s.welded.mesh);
  s.F = triangles(s.welded.mesh);
  s.held = split_vertices(s.welded);
  if (lock_border) {
    const std::vector<bool> border = primitive_border_vertices(s.welded, s.wedges);
    for (std::size_t v = 0; v < border.size(); ++v)
      if (border[v]) s.held[v] = true;
  }
  return s;
}

}  // namespace fairmesh::detail
