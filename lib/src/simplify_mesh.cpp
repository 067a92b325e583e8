// Mesh-level simplify(): weld, decimate with wedges, rebuild every primitive's
// vertex streams from the surviving original vertices.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <unordered_map>

#include <optional>

#include "fairmesh/error.hpp"
#include "fairmesh/simplify.hpp"
#include "fairmesh/weld.hpp"
#include "wedges.hpp"

namespace fairmesh {

namespace {

// Keeps the vertices `used` (sorted) of every stream of `s`, in that order.
void select(AttributeStream& s, const std::vector<int>& used) {
  if (s.components <= 0) return;
  const auto c = static_cast<std::size_t>(s.components);
  std::vector<double> values;
  values.reserve(used.size() * c);
  for (int v : used) {
    const auto begin =
        s.values.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(v) * c);
    values.insert(values.end(), begin, begin + static_cast<std::ptrdiff_t>(c));
  }
  s.values = std::move(values);
}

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

// Every triangle of every triangulated surface primitive with NORMAL has the
// same normal at its three corners (within 0.1 degree), on the side of its
// geometric normal: a flat-shaded export (a face's normal may be its polygon's,
// so it need not equal the triangle's own). False when no primitive has normals.
bool flat_shaded(const Mesh& mesh) {
  const double cos_same = std::cos(0.1 * 3.14159265358979323846 / 180.0);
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

// Rebuilds NORMAL of a simplified primitive: around every vertex its faces
// are grouped across the edges whose two faces' normals differ by at most
// `angle_deg` (at least 0.5 degrees, so coplanar faces share normals); every
// group after the first gets a copy of the vertex. Morph targets that had
// NORMAL deltas get the displaced surface's normals minus the base's.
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

}  // namespace

SimplifyReport simplify(Mesh& mesh, const SimplifyOptions& options, const Progress& progress) {
  validate(options);
  const std::string who = "simplify: mesh '" + mesh.name + "'";
  WeldedMesh welded = weld(mesh);
  SimplifyReport empty;
  if (welded.mesh.n_faces() == 0) {
    empty.warnings.push_back(who + " has no triangles");
    return empty;
  }
  // normals to rebuild afterwards: taken out before the wedges are built, so
  // normal discontinuities are no seams
  const bool recompute = options.normals == SimplifyNormals::recompute ||
                         (options.normals == SimplifyNormals::automatic && flat_shaded(mesh));
  const double normal_angle =
      options.normals == SimplifyNormals::recompute ? options.normal_angle : 0.0;
  std::vector<std::optional<AttributeStream>> normal_header(mesh.primitives.size());
  std::vector<std::vector<bool>> target_had_normal(mesh.primitives.size());
  bool tangents_dropped = false;
  if (recompute)
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      Primitive& prim = mesh.primitives[p];
      // the primitives the rebuild below processes
      if (!prim.is_surface() || welded.vertex_map[p].empty() || welded.vertex_map[p][0] < 0)
        continue;
      for (const auto& t : prim.targets)
        target_had_normal[p].push_back(t.find("NORMAL") != nullptr);
      normal_header[p] = take_stream(prim, "NORMAL");
      tangents_dropped = take_stream(prim, "TANGENT").has_value() || tangents_dropped;
    }
  const detail::WedgeMap wedges = detail::build_wedges(mesh, welded);
  const Positions V = positions(welded.mesh);
  const Triangles F = triangles(welded.mesh);

  SimplifyConstraints constraints;
  constraints.corner_wedges = wedges.corner_wedges;
  constraints.face_groups = wedges.face_primitive;
  constraints.locked = detail::split_vertices(welded);
  if (options.lock_border) {
    const std::vector<bool> border = detail::primitive_border_vertices(welded, wedges);
    for (std::size_t v = 0; v < border.size(); ++v)
      if (border[v]) constraints.locked[v] = true;
  }
  const SimplifyResult r = simplify(V, F, options, constraints, progress);

  // --- faces per primitive, over canonical primitive-local vertices
  const std::size_t np = mesh.primitives.size();
  std::vector<std::vector<std::array<int, 3>>> faces(np);
  for (Eigen::Index f = 0; f < r.F.rows(); ++f) {
    const int origin = r.face_origin[static_cast<std::size_t>(f)];
    const auto p =
        static_cast<std::size_t>(wedges.face_primitive[static_cast<std::size_t>(origin)]);
    std::array<int, 3> tri{};
    for (int k = 0; k < 3; ++k) {
      const auto [wp, local] = wedges.decode(r.corner_wedges(f, k));
      if (static_cast<std::size_t>(wp) != p)  // cannot happen: primitive borders are seams
        throw ProcessingError(who + ": a corner lost its primitive during simplification");
      tri[k] = local;
    }
    // the source winding (weld() may have reversed a face to attach it)
    if (wedges.flipped[static_cast<std::size_t>(origin)]) std::swap(tri[1], tri[2]);
    faces[p].push_back(tri);
  }

  // --- rebuild each processed primitive from its surviving vertices
  for (std::size_t p = 0; p < np; ++p) {
    Primitive& prim = mesh.primitives[p];
    if (!prim.is_surface() || welded.vertex_map[p].empty() || welded.vertex_map[p][0] < 0) continue;
    std::vector<int> used;
    for (const auto& t : faces[p]) used.insert(used.end(), t.begin(), t.end());
    std::sort(used.begin(), used.end());
    used.erase(std::unique(used.begin(), used.end()), used.end());
    std::vector<std::uint32_t> remap(prim.vertex_count(), 0);
    for (std::size_t i = 0; i < used.size(); ++i)
      remap[static_cast<std::size_t>(used[i])] = static_cast<std::uint32_t>(i);
    for (auto& s : prim.attributes) select(s, used);
    for (auto& t : prim.targets)
      for (auto& s : t.attributes) select(s, used);
    prim.indices.clear();
    prim.indices.reserve(3 * faces[p].size());
    for (const auto& t : faces[p])
      for (int v : t) prim.indices.push_back(remap[static_cast<std::size_t>(v)]);
    prim.face_sizes.clear();
    prim.source_indexed = true;
    if (normal_header[p])
      rebuild_normals(prim, *normal_header[p], normal_angle, target_had_normal[p]);
    if (faces[p].empty())
      empty.warnings.push_back(who + ": primitive " + std::to_string(p) + " lost all its faces");
  }
  SimplifyReport report = r.report;
  report.normals_recomputed = recompute;
  report.normal_angle = recompute ? normal_angle : 0.0;
  if (tangents_dropped)
    report.warnings.push_back(who + ": TANGENT dropped (normals were recomputed)");
  for (auto& w : empty.warnings) report.warnings.push_back(std::move(w));
  for (auto& w : report.warnings)
    if (w.rfind("simplify", 0) != 0) w = who + ": " + w;
  return report;
}

}  // namespace fairmesh
