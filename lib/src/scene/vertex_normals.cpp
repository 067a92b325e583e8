// NORMAL streams rebuilt from the faces (see vertex_normals.hpp).

#include "scene/vertex_normals.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "geometry/polygon.hpp"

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

// ---- normals rebuilt per smoothing group of the input normals (denoise, fit) ----

NormalGroups normal_groups(const Mesh& mesh, const VertexId& vertex_id) {
  NormalGroups out;
  out.group.resize(mesh.primitives.size());
  // welded vertex -> list of (group id, representative input normal)
  std::unordered_map<std::int64_t, std::vector<std::pair<int, Eigen::Vector3d>>> by_vertex;
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    const Primitive& prim = mesh.primitives[p];
    const AttributeStream* nrm = prim.find("NORMAL");
    if (!prim.is_surface() || !nrm || nrm->components != 3 || nrm->count() < prim.vertex_count())
      continue;
    out.group[p].assign(prim.vertex_count(), -1);
    for (std::size_t v = 0; v < prim.vertex_count(); ++v) {
      const std::int64_t w = vertex_id(p, v);
      if (w < 0) continue;
      const Eigen::Vector3d n0 = corner_position(*nrm, v);
      auto& list = by_vertex[w];
      int g = -1;
      for (const auto& [id, rep] : list)
        if ((rep - n0).squaredNorm() <= 1e-10 * std::max(1.0, rep.squaredNorm())) {
          g = id;
          break;
        }
      if (g < 0) {
        g = static_cast<int>(out.count++);
        list.emplace_back(g, n0);
      }
      out.group[p][v] = g;
    }
  }
  return out;
}

namespace {

/// Area-weighted normal sums per group: every face adds its vector area (a triangle's cross
/// product, a polygon's Newell vector) to the groups of its corners; `position(p, v)` gives
/// the position of vertex v of primitive p.
template <class PositionFn>
std::vector<Eigen::Vector3d> group_normal_sums(const Mesh& mesh, const NormalGroups& groups,
                                               PositionFn&& position) {
  std::vector<Eigen::Vector3d> sum(groups.count, Eigen::Vector3d::Zero());
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    const auto& group = groups.group[p];
    if (group.empty()) continue;
    const Primitive& prim = mesh.primitives[p];
    const auto& idx = prim.indices;
    std::size_t c = 0;
    for (std::size_t f = 0; f < prim.face_count(); ++f) {
      const std::uint32_t n = prim.face_sizes.empty() ? 3u : prim.face_sizes[f];
      const std::size_t first = c;
      c += n;
      if (n < 3 || c > idx.size()) continue;
      bool inside = true;
      for (std::size_t k = first; k < c; ++k) inside = inside && idx[k] < group.size();
      if (!inside) continue;
      auto at = [&](std::uint32_t k) { return position(p, idx[first + k]); };
      const Eigen::Vector3d a = n == 3 ? Eigen::Vector3d((at(1) - at(0)).cross(at(2) - at(0)))
                                       : newell_normal(n, at);  // twice the area
      for (std::size_t k = first; k < c; ++k)
        if (group[idx[k]] >= 0) sum[static_cast<std::size_t>(group[idx[k]])] += a;
    }
  }
  return sum;
}

/// Unit normal of a group sum, or nullopt when it is degenerate.
std::optional<Eigen::Vector3d> unit(const Eigen::Vector3d& s) {
  const double len = s.norm();
  if (!(len > 0.0) || !std::isfinite(len)) return std::nullopt;
  return Eigen::Vector3d(s / len);
}

/// A tangent rotated by the rotation taking normal n0 to n1, re-orthogonalised
/// against n1 and normalised; nullopt when it degenerates.
std::optional<Eigen::Vector3d> rotate_tangent(Eigen::Vector3d t, const Eigen::Vector3d& n0,
                                              const Eigen::Vector3d& n1) {
  if (n0.norm() > 0.0) t = Eigen::Quaterniond::FromTwoVectors(n0.normalized(), n1) * t;
  t -= n1 * n1.dot(t);
  if (!(t.norm() > 1e-12)) return std::nullopt;
  return Eigen::Vector3d(t.normalized());
}

/// Recomputes NORMAL (and adjusts TANGENT) of every processed primitive from
/// its current positions, per smoothing group (normal_groups, computed from the
/// input normals before this call).
void rebuild_group_normals(Mesh& mesh, const NormalGroups& groups) {
  if (groups.count == 0) return;
  const std::vector<Eigen::Vector3d> sum =
      group_normal_sums(mesh, groups, [&](std::size_t p, std::uint32_t v) {
        return corner_position(*mesh.primitives[p].find("POSITION"), v);
      });
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    if (groups.group[p].empty()) continue;
    Primitive& prim = mesh.primitives[p];
    AttributeStream* nrm = prim.find("NORMAL");
    AttributeStream* tan = prim.find("TANGENT");
    if (tan && (tan->components < 3 || tan->count() != nrm->count())) tan = nullptr;
    for (std::size_t v = 0; v < groups.group[p].size(); ++v) {
      if (groups.group[p][v] < 0) continue;
      const auto n1 = unit(sum[static_cast<std::size_t>(groups.group[p][v])]);
      if (!n1) continue;  // keep the input normal
      const Eigen::Vector3d n0 = corner_position(*nrm, v);
      for (int k = 0; k < 3; ++k) nrm->values[3 * v + static_cast<std::size_t>(k)] = (*n1)[k];
      if (!tan) continue;
      // handedness w untouched
      const auto tc = static_cast<std::size_t>(tan->components);
      if (const auto t = rotate_tangent(corner_position(*tan, v), n0, *n1))
        for (int k = 0; k < 3; ++k) tan->values[tc * v + static_cast<std::size_t>(k)] = (*t)[k];
    }
  }
}

/// Morph targets with POSITION and NORMAL displacements: the target's normals
/// are recomputed from its displaced (denoised) positions, base POSITION +
/// target POSITION, with the base's smoothing groups, and stored as deltas to
/// the new base normals; TANGENT deltas are rotated like the base tangents
/// (the target's input tangent, base + delta, rotated by its normal change).
/// `base_in` holds the input NORMAL and TANGENT values of each primitive.
/// Targets without POSITION displacements (normal-only morphs) and targets
/// without NORMAL deltas are left as they are. Returns the number of targets
/// whose normals were updated.
int rebuild_target_normals(Mesh& mesh, const NormalGroups& groups,
                           const std::vector<std::array<std::vector<double>, 2>>& base_in) {
  if (groups.count == 0) return 0;
  std::size_t target_count = 0;
  for (const Primitive& prim : mesh.primitives)
    target_count = std::max(target_count, prim.targets.size());
  auto usable = [&](const Primitive& prim, std::size_t t, const char* name) {
    const AttributeStream* s = t < prim.targets.size() ? prim.targets[t].find(name) : nullptr;
    return s && s->components == 3 && s->count() >= prim.vertex_count() ? s : nullptr;
  };
  int updated = 0;
  for (std::size_t t = 0; t < target_count; ++t) {
    bool moves = false, has_normals = false;
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      if (groups.group[p].empty()) continue;
      moves = moves || usable(mesh.primitives[p], t, "POSITION");
      has_normals = has_normals || usable(mesh.primitives[p], t, "NORMAL");
    }
    if (!moves || !has_normals) continue;
    const std::vector<Eigen::Vector3d> sum =
        group_normal_sums(mesh, groups, [&](std::size_t p, std::uint32_t v) {
          const Primitive& prim = mesh.primitives[p];
          Eigen::Vector3d x = corner_position(*prim.find("POSITION"), v);
          if (const AttributeStream* d = usable(prim, t, "POSITION")) x += corner_position(*d, v);
          return x;
        });
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      if (groups.group[p].empty()) continue;
      Primitive& prim = mesh.primitives[p];
      AttributeStream* dn = prim.targets.size() > t ? prim.targets[t].find("NORMAL") : nullptr;
      if (!dn || !usable(prim, t, "NORMAL")) continue;
      AttributeStream* dt = prim.targets[t].find("TANGENT");
      const AttributeStream* nrm = prim.find("NORMAL");
      const AttributeStream* tan = prim.find("TANGENT");
      const auto& [n_in, t_in] = base_in[p];
      const bool tangents = dt && usable(prim, t, "TANGENT") && tan && tan->components >= 3 &&
                            tan->count() == nrm->count() && t_in.size() == tan->values.size();
      const auto tc = tangents ? static_cast<std::size_t>(tan->components) : 0;
      for (std::size_t v = 0; v < groups.group[p].size(); ++v) {
        if (groups.group[p][v] < 0) continue;
        const auto n1 = unit(sum[static_cast<std::size_t>(groups.group[p][v])]);
        if (!n1) continue;  // keep the input delta
        const Eigen::Vector3d base = corner_position(*nrm, v);
        const Eigen::Vector3d n0 = Eigen::Vector3d(n_in[3 * v], n_in[3 * v + 1], n_in[3 * v + 2]) +
                                   corner_position(*dn, v);
        for (int k = 0; k < 3; ++k)
          dn->values[3 * v + static_cast<std::size_t>(k)] = (*n1)[k] - base[k];
        if (!tangents) continue;
        const Eigen::Vector3d t0 =
            Eigen::Vector3d(t_in[tc * v], t_in[tc * v + 1], t_in[tc * v + 2]) +
            corner_position(*dt, v);
        if (const auto t1 = rotate_tangent(t0, n0, *n1)) {
          const Eigen::Vector3d tb = corner_position(*tan, v);
          for (int k = 0; k < 3; ++k)
            dt->values[3 * v + static_cast<std::size_t>(k)] = (*t1)[k] - tb[k];
        }
      }
    }
    ++updated;
  }
  return updated;
}

}  // namespace

NormalGroups normal_groups(const Mesh& mesh, const WeldedMesh& welded) {
  return normal_groups(mesh, [&welded](std::size_t p, std::size_t v) -> std::int64_t {
    if (p >= welded.vertex_map.size() || v >= welded.vertex_map[p].size()) return -1;
    return welded.vertex_map[p][v];
  });
}

int rebuild_normals_per_group(Mesh& mesh, const NormalGroups& groups) {
  std::vector<std::array<std::vector<double>, 2>> base_in(mesh.primitives.size());
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p)
    for (int k = 0; k < 2; ++k)
      if (const AttributeStream* a = mesh.primitives[p].find(k == 0 ? "NORMAL" : "TANGENT"))
        base_in[p][static_cast<std::size_t>(k)] = a->values;
  rebuild_group_normals(mesh, groups);
  return rebuild_target_normals(mesh, groups, base_in);
}

}  // namespace fairmesh::detail
