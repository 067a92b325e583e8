// NORMAL streams rebuilt from the faces (see vertex_normals.hpp).

#include "scene/vertex_normals.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

namespace fairmesh::detail {

namespace {

Eigen::Vector3d corner_position(const AttributeStream& P, std::size_t v) {
  return {P.at(v, 0), P.at(v, 1), P.at(v, 2)};
}

// Area-weighted face normals (cross products) of a triangle list over P (+ D).
std::vector<Eigen::Vector3d> face_normals(const AttributeStream& P, const AttributeStream* D,
                                          const std::vector<std::uint32_t>& idx) {
  std::vector<Eigen::Vector3d> n(idx.size() / 3);
  auto at = [&](std::uint32_t v) {
    Eigen::Vector3d p = corner_position(P, v);
    if (D) p += corner_position(*D, v);
    return p;
  };
  for (std::size_t f = 0; f < n.size(); ++f) {
    const Eigen::Vector3d a = at(idx[3 * f]), b = at(idx[3 * f + 1]), c = at(idx[3 * f + 2]);
    n[f] = (b - a).cross(c - a);
  }
  return n;
}

// Removes the streams named `name` from a primitive and its targets; returns
// the removed base stream's header (values cleared), or nullopt.
std::optional<AttributeStream> take_stream(Primitive& prim, const std::string& name) {
  std::optional<AttributeStream> header;
  auto erase = [&](std::vector<AttributeStream>& streams, bool base) {
    for (auto it = streams.begin(); it != streams.end();)
      if (it->name == name) {
        if (base) {
          header = *it;
          header->values.clear();
        }
        it = streams.erase(it);
      } else {
        ++it;
      }
  };
  erase(prim.attributes, true);
  for (auto& t : prim.targets) erase(t.attributes, false);
  return header;
}

}  // namespace

// A face's normal may be its polygon's (a non-planar quad), so it need not
// equal the triangle's own.
bool flat_shaded(const Mesh& mesh) {
  const double cos_same = std::cos(1.0 * 3.14159265358979323846 / 180.0);
  bool any = false;
  for (const Primitive& prim : mesh.primitives) {
    const AttributeStream* N = prim.find("NORMAL");
    const AttributeStream* P = prim.find("POSITION");
    if (!prim.is_surface() || !N || !P || N->components != 3 || P->components != 3) continue;
    if (!prim.is_triangulated()) return false;
    const auto fn = face_normals(*P, nullptr, prim.indices);
    for (std::size_t f = 0; f < fn.size(); ++f) {
      auto normal = [&](int k) {
        const std::uint32_t v = prim.indices[3 * f + static_cast<std::size_t>(k)];
        return Eigen::Vector3d(N->at(v, 0), N->at(v, 1), N->at(v, 2));
      };
      const Eigen::Vector3d n0 = normal(0);
      for (int k = 1; k < 3; ++k) {
        const Eigen::Vector3d nk = normal(k);
        if (!(n0.dot(nk) >= cos_same * n0.norm() * nk.norm())) return false;
      }
      if (fn[f].norm() > 0 && !(n0.dot(fn[f]) > 0)) return false;
      any = true;
    }
  }
  return any;
}

TakenNormals take_normals(Mesh& mesh, const std::vector<bool>& process) {
  TakenNormals t;
  t.header.resize(mesh.primitives.size());
  t.target_had_normal.resize(mesh.primitives.size());
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    if (p >= process.size() || !process[p]) continue;
    Primitive& prim = mesh.primitives[p];
    for (const auto& target : prim.targets)
      t.target_had_normal[p].push_back(target.find("NORMAL") != nullptr);
    t.header[p] = take_stream(prim, "NORMAL");
    t.tangents_dropped = take_stream(prim, "TANGENT").has_value() || t.tangents_dropped;
  }
  return t;
}

void rebuild_normals(Primitive& prim, const AttributeStream& header, double angle_deg,
                     const std::vector<bool>& target_had_normal) {
  constexpr double pi = 3.14159265358979323846;
  const double cos_join = std::cos(std::max(angle_deg, 0.5) * pi / 180.0);
  const AttributeStream* Pp = prim.find("POSITION");
  if (!Pp) return;
  const std::size_t nv = prim.vertex_count(), nf = prim.indices.size() / 3;
  const auto fn = face_normals(*Pp, nullptr, prim.indices);
  // corners of each vertex, and per vertex the faces through each neighbour
  std::vector<std::vector<std::size_t>> corners(nv);
  for (std::size_t c = 0; c < 3 * nf; ++c) corners[prim.indices[c]].push_back(c);
  auto joins = [&](std::size_t f, std::size_t g) {
    const double l = fn[f].norm() * fn[g].norm();
    return !(l > 0) || fn[f].dot(fn[g]) >= cos_join * l;
  };
  // group id per corner: union-find over the corners of one vertex
  std::vector<std::size_t> parent(3 * nf);
  std::iota(parent.begin(), parent.end(), std::size_t{0});
  auto find = [&](std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (std::size_t v = 0; v < nv; ++v) {
    // faces of v keyed by their other two vertices: faces sharing an edge (v, w) meet there
    std::unordered_map<std::uint32_t, std::vector<std::size_t>> by_neighbour;
    for (std::size_t c : corners[v]) {
      const std::size_t f = c / 3, k = c % 3;
      by_neighbour[prim.indices[3 * f + (k + 1) % 3]].push_back(c);
      by_neighbour[prim.indices[3 * f + (k + 2) % 3]].push_back(c);
    }
    for (const auto& [w, cs] : by_neighbour)
      for (std::size_t i = 1; i < cs.size(); ++i)
        if (joins(cs[0] / 3, cs[i] / 3)) parent[find(cs[i])] = find(cs[0]);
  }
  // a vertex per (vertex, group): the first group keeps the vertex
  std::vector<std::uint32_t> corner_vertex(3 * nf);
  std::vector<std::uint32_t> source;  // per new vertex: the vertex it copies
  std::size_t next = nv;
  for (std::size_t v = 0; v < nv; ++v) {
    std::unordered_map<std::size_t, std::uint32_t> group_vertex;
    for (std::size_t c : corners[v]) {
      const std::size_t g = find(c);
      auto [it, inserted] = group_vertex.try_emplace(g, 0);
      if (inserted) {
        if (group_vertex.size() == 1) {
          it->second = static_cast<std::uint32_t>(v);
        } else {
          it->second = static_cast<std::uint32_t>(next++);
          source.push_back(static_cast<std::uint32_t>(v));
        }
      }
      corner_vertex[c] = it->second;
    }
  }
  auto extend = [&](AttributeStream& s) {
    if (s.components <= 0) return;
    const auto k = static_cast<std::size_t>(s.components);
    s.values.reserve(s.values.size() + source.size() * k);
    for (std::uint32_t v : source)
      for (std::size_t j = 0; j < k; ++j) s.values.push_back(s.values[v * k + j]);
  };
  for (auto& s : prim.attributes) extend(s);
  for (auto& t : prim.targets)
    for (auto& s : t.attributes) extend(s);
  const std::vector<std::uint32_t> old_indices = prim.indices;
  for (std::size_t c = 0; c < 3 * nf; ++c) prim.indices[c] = corner_vertex[c];
  // normals: sum of the group's area-weighted face normals
  auto normals_of = [&](const AttributeStream* D) {
    const auto n = face_normals(*prim.find("POSITION"), D, old_indices);
    std::vector<double> out(3 * next, 0.0);
    for (std::size_t c = 0; c < 3 * nf; ++c)
      for (int j = 0; j < 3; ++j)
        out[3 * prim.indices[c] + static_cast<std::size_t>(j)] += n[c / 3][j];
    for (std::size_t v = 0; v < next; ++v) {
      Eigen::Map<Eigen::Vector3d> x(&out[3 * v]);
      const double l = x.norm();
      if (l > 0)
        x /= l;
      else
        x = Eigen::Vector3d(0, 0, 1);
    }
    return out;
  };
  AttributeStream normal = header;
  normal.components = 3;
  normal.values = normals_of(nullptr);
  for (std::size_t t = 0; t < prim.targets.size(); ++t) {
    if (t >= target_had_normal.size() || !target_had_normal[t]) continue;
    const AttributeStream* D = prim.targets[t].find("POSITION");
    AttributeStream delta;
    delta.name = "NORMAL";
    delta.components = 3;
    delta.values = normals_of(D);
    for (std::size_t i = 0; i < delta.values.size(); ++i) delta.values[i] -= normal.values[i];
    prim.targets[t].attributes.push_back(std::move(delta));
  }
  prim.attributes.push_back(std::move(normal));
}

std::optional<double> take_normals_for(Mesh& mesh, const WeldedMesh& welded,
                                       NormalHandling handling, double angle, TakenNormals& taken) {
  const bool recompute = handling == NormalHandling::recompute ||
                         (handling == NormalHandling::automatic && flat_shaded(mesh));
  if (!recompute) return std::nullopt;
  std::vector<bool> process(mesh.primitives.size(), false);
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p)
    process[p] = mesh.primitives[p].is_surface() && p < welded.vertex_map.size() &&
                 !welded.vertex_map[p].empty() && welded.vertex_map[p][0] >= 0;
  taken = take_normals(mesh, process);
  return handling == NormalHandling::recompute ? angle : 0.0;
}

void rebuild_normals(Mesh& mesh, const TakenNormals& taken, double angle_deg) {
  for (std::size_t p = 0; p < mesh.primitives.size() && p < taken.header.size(); ++p)
    if (taken.header[p])
      rebuild_normals(mesh.primitives[p], *taken.header[p], angle_deg, taken.target_had_normal[p]);
}

}  // namespace fairmesh::detail
