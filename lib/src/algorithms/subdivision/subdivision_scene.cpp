// Cages from scene meshes (welding, face-varying channels, the crease tags io read with
// the mesh) and refined meshes back into the scene model.

#include "fairmesh/algorithms/subdivision_scene.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <unordered_map>
#include <unordered_set>

#include "fairmesh/core/error.hpp"
#include "geometry/polygon.hpp"

namespace fairmesh {

namespace {

std::string mesh_label(const Mesh& mesh) {
  if (!mesh.name.empty()) return "mesh '" + mesh.name + "'";
  if (mesh.source_mesh >= 0) return "mesh " + std::to_string(mesh.source_mesh);
  return "mesh";
}

std::uint64_t bits(double x) {
  if (x == 0.0) x = 0.0;  // -0 and +0 weld
  std::uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

struct PosKey {
  std::array<std::uint64_t, 3> b;
  bool operator==(const PosKey& o) const { return b == o.b; }
};
struct PosKeyHash {
  std::size_t operator()(const PosKey& k) const {
    std::size_t h = 1469598103934665603ull;
    for (auto x : k.b) h = (h ^ std::hash<std::uint64_t>{}(x)) * 1099511628211ull;
    return h;
  }
};

// A face-varying value: belongs to one cage vertex (OpenSubdiv requires values
// not to be shared between vertices) and is deduplicated by its bits.
struct FVarKey {
  std::uint32_t vertex;
  bool absent;
  std::array<std::uint64_t, 4> b;
  bool operator==(const FVarKey& o) const {
    return vertex == o.vertex && absent == o.absent && b == o.b;
  }
};
struct FVarKeyHash {
  std::size_t operator()(const FVarKey& k) const {
    std::size_t h = std::hash<std::uint32_t>{}(k.vertex) * 31u + (k.absent ? 7u : 0u);
    for (auto x : k.b) h = (h ^ std::hash<std::uint64_t>{}(x)) * 1099511628211ull;
    return h;
  }
};

bool is_fvar_attribute(const std::string& name) {
  return name.rfind("TEXCOORD_", 0) == 0 || name.rfind("COLOR_", 0) == 0;
}

// Union-find over face corners (normal groups).
struct DisjointSets {
  std::vector<std::uint32_t> parent;
  explicit DisjointSets(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

}  // namespace

// ---------------------------------------------------------------- cage_from_mesh

namespace {

// The face-varying attribute names of the surface primitives, TEXCOORD_* before COLOR_*.
std::vector<std::string> face_varying_names(const Mesh& mesh) {
  std::vector<std::string> names;
  for (const Primitive& prim : mesh.primitives) {
    if (!prim.is_surface()) continue;
    for (const auto& a : prim.attributes)
      if (is_fvar_attribute(a.name) && !a.matrix && a.components >= 1 && a.components <= 4 &&
          std::find(names.begin(), names.end(), a.name) == names.end())
        names.push_back(a.name);
  }
  std::sort(names.begin(), names.end(), [](const std::string& a, const std::string& b) {
    const bool ta = a[0] == 'T', tb = b[0] == 'T';  // TEXCOORD before COLOR
    return ta != tb ? ta : a < b;
  });
  return names;
}

// Face-varying channel `name` of the cage mc built from mesh (absent values where a
// primitive lacks it), appended with its per-primitive presence.
void add_face_varying_channel(const Mesh& mesh, const std::string& who, const std::string& name,
                              MeshCage& mc) {
  FaceVaryingChannel ch;
  ch.name = name;
  int dim = 0;
  std::vector<std::uint8_t> present(mesh.primitives.size(), 0);
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    const AttributeStream* a = mesh.primitives[p].find(name);
    if (a && mesh.primitives[p].is_surface() && a->count() == mc.vertex_map[p].size()) {
      dim = std::max(dim, a->components);
      present[p] = 1;
    } else if (a && mesh.primitives[p].is_surface()) {
      throw InputError(who + " primitive " + std::to_string(p) + ": " + name + " has " +
                       std::to_string(a->count()) + " values for " +
                       std::to_string(mc.vertex_map[p].size()) + " vertices");
    }
  }
  std::unordered_map<FVarKey, std::uint32_t, FVarKeyHash> ids;
  std::vector<double> values;
  ch.indices.assign(mc.cage.face_indices.size(), 0);
  std::size_t c = 0;
  for (std::size_t f = 0; f < mc.cage.face_sizes.size(); ++f) {
    const std::uint32_t p = mc.face_primitive[f];
    const AttributeStream* a = present[p] ? mesh.primitives[p].find(name) : nullptr;
    for (std::uint32_t k = 0; k < mc.cage.face_sizes[f]; ++k, ++c) {
      FVarKey key{mc.cage.face_indices[c], a == nullptr, {0, 0, 0, 0}};
      std::array<double, 4> v{0.0, 0.0, 0.0, 1.0};
      if (a) {
        const std::uint32_t lv = mc.corner_vertex[c];
        for (int d = 0; d < a->components; ++d) v[static_cast<std::size_t>(d)] = a->at(lv, d);
        for (int d = 0; d < 4; ++d)
          key.b[static_cast<std::size_t>(d)] = bits(v[static_cast<std::size_t>(d)]);
      }
      auto [it, inserted] = ids.emplace(
          key, static_cast<std::uint32_t>(values.size() / static_cast<std::size_t>(dim)));
      if (inserted)
        for (int d = 0; d < dim; ++d) values.push_back(v[static_cast<std::size_t>(d)]);
      ch.indices[c] = it->second;
    }
  }
  ch.values =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          values.data(), static_cast<Eigen::Index>(values.size() / static_cast<std::size_t>(dim)),
          dim);
  if (!ch.values.allFinite()) throw InputError(who + ": " + name + " contains NaN or Inf values");
  mc.cage.face_varying.push_back(std::move(ch));
  mc.channel_present.push_back(std::move(present));
}

}  // namespace

MeshCage cage_from_mesh(const Mesh& mesh, const CageOptions& options) {
  const std::string who = mesh_label(mesh);
  MeshCage mc;
  mc.cage.name = mesh.name.empty() ? who : mesh.name;
  mc.vertex_map.resize(mesh.primitives.size());
  std::unordered_map<PosKey, std::uint32_t, PosKeyHash> weld;
  std::vector<double> pos;

  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    const Primitive& prim = mesh.primitives[p];
    const std::string pwho = who + " primitive " + std::to_string(p);
    const AttributeStream* P = prim.find("POSITION");
    mc.vertex_map[p].assign(P ? P->count() : 0, -1);
    if (!prim.is_surface()) continue;
    if (!P || P->components != 3 || P->matrix)
      throw InputError(pwho + ": has no 3-component POSITION attribute");
    const std::size_t n = P->count();
    std::size_t corners = 0;
    if (prim.face_sizes.empty()) {
      if (prim.indices.size() % 3 != 0)
        throw InputError(pwho + ": triangle index count " + std::to_string(prim.indices.size()) +
                         " is not a multiple of 3");
      corners = prim.indices.size();
    } else {
      for (std::uint32_t s : prim.face_sizes) {
        if (s < 3) throw InputError(pwho + ": has a face with " + std::to_string(s) + " corners");
        corners += s;
      }
      if (corners != prim.indices.size())
        throw InputError(pwho + ": face sizes add up to " + std::to_string(corners) +
                         " corners but " + std::to_string(prim.indices.size()) +
                         " indices are given");
    }
    for (std::uint32_t i : prim.indices)
      if (i >= n)
        throw InputError(pwho + ": index " + std::to_string(i) + " is out of range (" +
                         std::to_string(n) + " vertices)");
    auto cage_vertex = [&](std::uint32_t v) -> std::uint32_t {
      std::int64_t& slot = mc.vertex_map[p][v];
      if (slot >= 0) return static_cast<std::uint32_t>(slot);
      const double x = P->at(v, 0), y = P->at(v, 1), z = P->at(v, 2);
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
        throw InputError(pwho + ": vertex " + std::to_string(v) + " has a NaN or Inf position");
      std::uint32_t id;
      const auto next = static_cast<std::uint32_t>(pos.size() / 3);
      if (options.weld) {
        auto [it, inserted] = weld.emplace(PosKey{{bits(x), bits(y), bits(z)}}, next);
        id = it->second;
        if (!inserted) {
          slot = id;
          return id;
        }
      } else {
        id = next;
      }
      pos.insert(pos.end(), {x, y, z});
      mc.vertex_primitive.push_back(static_cast<std::uint32_t>(p));
      mc.vertex_source.push_back(v);
      slot = id;
      return id;
    };
    const std::size_t nfaces =
        prim.face_sizes.empty() ? prim.indices.size() / 3 : prim.face_sizes.size();
    std::size_t c = 0;
    std::vector<std::uint32_t> face;
    for (std::size_t f = 0; f < nfaces; ++f) {
      const std::uint32_t s = prim.face_sizes.empty() ? 3u : prim.face_sizes[f];
      face.clear();
      bool degenerate = false;
      for (std::uint32_t k = 0; k < s; ++k) {
        const std::uint32_t cv = cage_vertex(prim.indices[c + k]);
        if (std::find(face.begin(), face.end(), cv) != face.end()) degenerate = true;
        face.push_back(cv);
      }
      if (degenerate) {
        ++mc.degenerate_faces;
      } else {
        mc.cage.face_sizes.push_back(s);
        mc.cage.face_indices.insert(mc.cage.face_indices.end(), face.begin(), face.end());
        mc.face_primitive.push_back(static_cast<std::uint32_t>(p));
        mc.face_source.push_back(static_cast<std::uint32_t>(f));
        for (std::uint32_t k = 0; k < s; ++k) mc.corner_vertex.push_back(prim.indices[c + k]);
      }
      c += s;
    }
  }
  if (mc.cage.face_sizes.empty()) throw InputError(who + ": has no surface faces to subdivide");
  mc.cage.positions = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(
      pos.data(), static_cast<Eigen::Index>(pos.size() / 3), 3);
  if (mc.degenerate_faces > 0)
    mc.warnings.push_back(who + ": " + std::to_string(mc.degenerate_faces) +
                          " degenerate faces (repeated welded corner) left out of the cage");

  // ---- face-varying channels
  if (options.face_varying)
    for (const std::string& name : face_varying_names(mesh))
      add_face_varying_channel(mesh, who, name, mc);
  return mc;
}

Cage cage_from_primitive(const Primitive& primitive, const CageOptions& options,
                         const std::string& name) {
  Mesh m;
  m.name = name;
  m.primitives.push_back(primitive);
  return cage_from_mesh(m, options).cage;
}

// ---------------------------------------------------------------- crease tags

const CreaseTags& mesh_crease_tags(const Mesh& mesh) {
  if (!mesh.creases_error.empty()) throw InputError(mesh.creases_error);
  return mesh.creases;
}

void apply_crease_tags(MeshCage& mc, const CreaseTags& tags, const std::string& where) {
  auto map_vertex = [&](std::uint32_t p, std::uint32_t v) -> std::uint32_t {
    if (p >= mc.vertex_map.size())
      throw InputError(where + ": fairmesh_creases names primitive " + std::to_string(p) + " of " +
                       std::to_string(mc.vertex_map.size()));
    if (v >= mc.vertex_map[p].size())
      throw InputError(where + ": fairmesh_creases names vertex " + std::to_string(v) +
                       " of primitive " + std::to_string(p) + ", which has " +
                       std::to_string(mc.vertex_map[p].size()));
    const std::int64_t cv = mc.vertex_map[p][v];
    if (cv < 0)
      throw InputError(where + ": fairmesh_creases names vertex " + std::to_string(v) +
                       " of primitive " + std::to_string(p) + ", which no face uses");
    return static_cast<std::uint32_t>(cv);
  };
  std::unordered_set<std::uint64_t> edges;
  std::size_t c = 0;
  for (std::uint32_t n : mc.cage.face_sizes) {
    for (std::uint32_t k = 0; k < n; ++k)
      edges.insert(
          detail::edge_key(mc.cage.face_indices[c + k], mc.cage.face_indices[c + (k + 1) % n]));
    c += n;
  }
  // Merge with existing tags: one entry per edge / vertex, the largest sharpness wins.
  std::map<std::uint64_t, double> edge_sharpness;
  for (const auto& e : mc.cage.creases) {
    double& s = edge_sharpness[detail::edge_key(e.v0, e.v1)];
    s = std::max(s, e.sharpness);
  }
  for (const auto& e : tags.edges) {
    const std::uint32_t a = map_vertex(e.primitive, e.a), b = map_vertex(e.primitive, e.b);
    if (a == b || !edges.count(detail::edge_key(a, b)))
      throw InputError(where + ": fairmesh_creases edge [" + std::to_string(e.a) + ", " +
                       std::to_string(e.b) + "] of primitive " + std::to_string(e.primitive) +
                       " is not an edge of the cage");
    double& s = edge_sharpness[detail::edge_key(a, b)];
    s = std::max(s, e.sharpness);
  }
  mc.cage.creases.clear();
  for (const auto& [key, s] : edge_sharpness)
    mc.cage.creases.push_back(
        {static_cast<std::uint32_t>(key >> 32), static_cast<std::uint32_t>(key & 0xffffffffu), s});
  std::map<std::uint32_t, double> corner_sharpness;
  for (const auto& v : mc.cage.corners) {
    double& s = corner_sharpness[v.vertex];
    s = std::max(s, v.sharpness);
  }
  for (const auto& v : tags.corners) {
    double& s = corner_sharpness[map_vertex(v.primitive, v.vertex)];
    s = std::max(s, v.sharpness);
  }
  mc.cage.corners.clear();
  for (const auto& [v, s] : corner_sharpness) mc.cage.corners.push_back({v, s});
}

namespace {

// One face's side of a cage edge: its corner normals at the edge's two ends
// (lower cage vertex first) and the face's normal.
struct EdgeSide {
  Eigen::Vector3d at_lo, at_hi, face;
};

Eigen::Vector3d stream_vector(const AttributeStream& s, std::uint32_t v) {
  return {s.at(v, 0), s.at(v, 1), s.at(v, 2)};
}

}  // namespace

std::size_t add_hard_edge_creases(MeshCage& mc, const Mesh& mesh, double angle_deg) {
  if (!(angle_deg < 180.0)) return 0;
  const Cage& cage = mc.cage;
  const double split_cos = std::cos(M_PI / 180.0);  // normals 1 degree apart are split
  const double dihedral_cos = std::cos(angle_deg * M_PI / 180.0);
  // per edge: the first face's side, and whether it is hard (-1: not a
  // two-face edge with normals on both sides)
  std::unordered_map<std::uint64_t, std::pair<EdgeSide, int>> edges;
  std::size_t c = 0;
  for (std::size_t f = 0; f < cage.face_sizes.size(); ++f) {
    const std::uint32_t n = cage.face_sizes[f];
    const Primitive& prim = mesh.primitives[mc.face_primitive[f]];
    const AttributeStream* normal = prim.find("NORMAL");
    Eigen::Vector3d fn = Eigen::Vector3d::Zero();  // Newell normal of the cage face
    for (std::uint32_t k = 0; k < n; ++k)
      fn += Eigen::Vector3d(cage.positions.row(cage.face_indices[c + k]))
                .cross(Eigen::Vector3d(cage.positions.row(cage.face_indices[c + (k + 1) % n])));
    const bool usable = normal && normal->components == 3 && fn.norm() > 0;
    for (std::uint32_t k = 0; k < n; ++k) {
      const std::uint32_t a = cage.face_indices[c + k], b = cage.face_indices[c + (k + 1) % n];
      EdgeSide side;
      if (usable) {
        const Eigen::Vector3d na = stream_vector(*normal, mc.corner_vertex[c + k]),
                              nb = stream_vector(*normal, mc.corner_vertex[c + (k + 1) % n]);
        side = {a < b ? na : nb, a < b ? nb : na, fn.normalized()};
      }
      auto [it, first] = edges.try_emplace(detail::edge_key(a, b), side, usable ? 0 : -1);
      if (first) continue;
      int& state = it->second.second;
      if (state != 0 || !usable) {  // a third face, or normals missing on a side
        state = -1;
        continue;
      }
      const EdgeSide& o = it->second.first;
      auto differ = [split_cos](const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
        const double l = p.norm() * q.norm();
        return !(l > 0) || p.dot(q) < split_cos * l;
      };
      const bool split = differ(o.at_lo, side.at_lo) || differ(o.at_hi, side.at_hi);
      state = split && o.face.dot(side.face) < dihedral_cos ? 1 : 2;
    }
    c += n;
  }
  std::unordered_set<std::uint64_t> tagged;
  for (const auto& e : cage.creases) tagged.insert(detail::edge_key(e.v0, e.v1));
  std::vector<std::uint64_t> hard;
  for (const auto& [key, entry] : edges)
    if (entry.second == 1 && !tagged.count(key)) hard.push_back(key);
  std::sort(hard.begin(), hard.end());  // a deterministic order
  for (const std::uint64_t key : hard)
    mc.cage.creases.push_back({static_cast<std::uint32_t>(key >> 32),
                               static_cast<std::uint32_t>(key & 0xffffffffu), infinitely_sharp});
  return hard.size();
}

// ---------------------------------------------------------------- refined_mesh

namespace {

// Skin influences of a cage vertex: (joint, weight) pairs.
using Influences = std::vector<std::pair<std::uint32_t, double>>;

int joint_sets(const Primitive& p) {
  int n = 0;
  while (p.find("JOINTS_" + std::to_string(n)) && p.find("WEIGHTS_" + std::to_string(n))) ++n;
  return n;
}

}  // namespace

namespace {

// The refined mesh refined_mesh() rebuilds the scene primitives from: the fine
// faces and corners, the normal groups and the vertex-interpolated data.
struct RefinedState {
  RefinedState(const SubdivisionResult& res, const Positions& fine, const SparseMatrix& map)
      : r(res), P(fine), VM(map), nfine(static_cast<Eigen::Index>(res.positions.rows())) {}

  const SubdivisionResult& r;
  const Positions& P;      // fine positions written out
  const SparseMatrix& VM;  // #fine by #cage, interpolates the per-vertex data
  Eigen::Index nfine;
  bool limit = false;

  std::size_t nf = 0, ncorners = 0;
  std::vector<std::uint32_t> face_start;   // #nf + 1: first corner per fine face
  std::vector<std::uint32_t> corner_face;  // per corner: its fine face
  std::vector<std::uint32_t> tri_start;    // #nf + 1: first triangle per fine face
  std::vector<std::uint32_t> group_of;     // per corner: its normal group (a corner id)
  Eigen::MatrixXd group_normal;            // per group representative corner: the normal

  int sets = 0;                       // joint sets (4 influences each)
  std::vector<Influences> fine_skin;  // per fine vertex
  std::size_t ntargets = 0;           // morph targets
  // fine_delta[t][attr] : #fine by 3 (attr 0 POSITION, 1 NORMAL); empty when absent
  std::vector<std::array<Eigen::MatrixXd, 2>> fine_delta;
};

constexpr const char* delta_names[2] = {"POSITION", "NORMAL"};

// ---- faces and corners of the fine mesh; triangles grouped by fine face
// (triangle_corners follow face order)
void map_corners(RefinedState& s, bool triangulate) {
  const SubdivisionResult& r = s.r;
  const std::size_t nf = s.nf = r.face_sizes.size();
  s.face_start.assign(nf + 1, 0);
  for (std::size_t f = 0; f < nf; ++f) s.face_start[f + 1] = s.face_start[f] + r.face_sizes[f];
  s.ncorners = s.face_start[nf];
  s.corner_face.resize(s.ncorners);
  for (std::size_t f = 0; f < nf; ++f)
    for (std::uint32_t c = s.face_start[f]; c < s.face_start[f + 1]; ++c)
      s.corner_face[c] = static_cast<std::uint32_t>(f);
  s.tri_start.assign(nf + 1, 0);
  if (triangulate) {
    const std::size_t ntris = r.triangle_corners.size() / 3;
    for (std::size_t t = 0; t < ntris; ++t)
      ++s.tri_start[s.corner_face[r.triangle_corners[3 * t]] + 1];
    for (std::size_t f = 0; f < nf; ++f) s.tri_start[f + 1] += s.tri_start[f];
  }
}

// Face normals (area weighted, Newell's method: exact for planar polygons).
Eigen::MatrixXd face_normals(const RefinedState& s) {
  const SubdivisionResult& r = s.r;
  Eigen::MatrixXd face_normal(static_cast<Eigen::Index>(s.nf), 3);
  for (std::size_t f = 0; f < s.nf; ++f) {
    const Eigen::Vector3d n = detail::newell_normal(r.face_sizes[f], [&](std::uint32_t k) {
      return Eigen::Vector3d(s.P.row(r.face_indices[s.face_start[f] + k]).transpose());
    });
    face_normal.row(static_cast<Eigen::Index>(f)) = 0.5 * n.transpose();
  }
  return face_normal;
}

// Normal groups: the corners around a fine vertex joined across every shared
// edge but the hard ones (fine edges on infinitely sharp non-boundary cage edges).
DisjointSets normal_groups(const RefinedState& s, bool split_at_creases) {
  const SubdivisionResult& r = s.r;
  std::vector<std::uint64_t> hard;
  if (split_at_creases)
    for (std::size_t e = 0; e < r.edges.size(); ++e) {
      const std::int32_t ce = r.edge_cage_edge[e];
      if (ce >= 0 && !r.cage_edge_boundary[static_cast<std::size_t>(ce)] &&
          r.cage_edge_sharpness[static_cast<std::size_t>(ce)] >= infinitely_sharp)
        hard.push_back(detail::edge_key(r.edges[e][0], r.edges[e][1]));
    }
  std::sort(hard.begin(), hard.end());
  // pair the uses of every edge by sorting (corner at the smaller vertex first)
  struct EdgeUse {
    std::uint64_t key;
    std::uint32_t at_lo, at_hi;
  };
  std::vector<EdgeUse> uses;
  uses.reserve(s.ncorners);
  for (std::size_t f = 0; f < s.nf; ++f) {
    const std::uint32_t sz = r.face_sizes[f];
    for (std::uint32_t k = 0; k < sz; ++k) {
      const std::uint32_t ca = s.face_start[f] + k, cb = s.face_start[f] + (k + 1) % sz;
      const std::uint32_t a = r.face_indices[ca], b = r.face_indices[cb];
      uses.push_back(a < b ? EdgeUse{detail::edge_key(a, b), ca, cb}
                           : EdgeUse{detail::edge_key(a, b), cb, ca});
    }
  }
  std::sort(uses.begin(), uses.end(), [](const EdgeUse& x, const EdgeUse& y) {
    return x.key != y.key ? x.key < y.key : x.at_lo < y.at_lo;
  });
  DisjointSets groups(s.ncorners);
  for (std::size_t i = 0; i < uses.size();) {
    std::size_t j = i + 1;
    while (j < uses.size() && uses[j].key == uses[i].key) ++j;
    if (j - i > 1 && !std::binary_search(hard.begin(), hard.end(), uses[i].key))
      for (std::size_t k = i + 1; k < j; ++k) {
        groups.unite(uses[i].at_lo, uses[k].at_lo);
        groups.unite(uses[i].at_hi, uses[k].at_hi);
      }
    i = j;
  }
  return groups;
}

// ---- face normals and normal groups: group_of and group_normal. A group that
// spans every corner of its vertex may use the limit normal.
void rebuild_normals(RefinedState& s, bool split_at_creases) {
  const SubdivisionResult& r = s.r;
  const Eigen::MatrixXd face_normal = face_normals(s);
  DisjointSets groups = normal_groups(s, split_at_creases);
  const std::size_t ncorners = s.ncorners;
  std::vector<std::uint32_t> corners_of_vertex(static_cast<std::size_t>(s.nfine), 0);
  for (std::size_t c = 0; c < ncorners; ++c) ++corners_of_vertex[r.face_indices[c]];
  std::vector<std::uint32_t> group_size(ncorners, 0);
  Eigen::MatrixXd& group_normal = s.group_normal;
  group_normal = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(ncorners), 3);
  for (std::size_t c = 0; c < ncorners; ++c) {
    const std::uint32_t g = groups.find(static_cast<std::uint32_t>(c));
    ++group_size[g];
    group_normal.row(g) += face_normal.row(s.corner_face[c]);
  }
  const bool use_limit_normals = s.limit && r.limit_normals.rows() == s.nfine;
  for (std::size_t c = 0; c < ncorners; ++c) {
    if (groups.find(static_cast<std::uint32_t>(c)) != c) continue;
    const std::uint32_t v = r.face_indices[c];
    if (use_limit_normals && group_size[c] == corners_of_vertex[v] &&
        r.limit_normals.row(v).squaredNorm() > 0.0) {
      group_normal.row(static_cast<Eigen::Index>(c)) = r.limit_normals.row(v);
    } else {
      const double len = group_normal.row(static_cast<Eigen::Index>(c)).norm();
      if (len > 0.0)
        group_normal.row(static_cast<Eigen::Index>(c)) /= len;
      else
        group_normal.row(static_cast<Eigen::Index>(c)) << 0.0, 0.0, 1.0;
    }
  }
  s.group_of.resize(ncorners);
  for (std::size_t c = 0; c < ncorners; ++c)
    s.group_of[c] = groups.find(static_cast<std::uint32_t>(c));
}

// ---- skins: the influences of every cage vertex (its first primitive's),
// interpolated to the fine vertices, the 4 * sets largest kept and normalised.
void interpolate_skin(RefinedState& s, const Mesh& source, const MeshCage& mc) {
  const std::size_t ncage = mc.cage.vertex_count();
  for (const Primitive& p : source.primitives)
    if (p.is_surface()) s.sets = std::max(s.sets, joint_sets(p));
  const int sets = s.sets;
  if (sets <= 0) return;
  std::vector<Influences> cage_skin(ncage);
  std::vector<std::uint8_t> done(ncage, 0);
  for (std::size_t p = 0; p < source.primitives.size(); ++p) {
    const Primitive& prim = source.primitives[p];
    const int ps = prim.is_surface() ? joint_sets(prim) : 0;
    for (std::size_t v = 0; v < mc.vertex_map[p].size() && ps > 0; ++v) {
      const std::int64_t cv = mc.vertex_map[p][v];
      if (cv < 0 || done[static_cast<std::size_t>(cv)]) continue;
      done[static_cast<std::size_t>(cv)] = 1;
      for (int j = 0; j < ps; ++j) {
        const AttributeStream* J = prim.find("JOINTS_" + std::to_string(j));
        const AttributeStream* W = prim.find("WEIGHTS_" + std::to_string(j));
        for (int k = 0; k < std::min(J->components, W->components); ++k) {
          const double w = W->at(v, k);
          if (w > 0.0)
            cage_skin[static_cast<std::size_t>(cv)].emplace_back(
                static_cast<std::uint32_t>(J->at(v, k)), w);
        }
      }
    }
  }
  s.fine_skin.resize(static_cast<std::size_t>(s.nfine));
  std::map<std::uint32_t, double> acc;
  for (Eigen::Index i = 0; i < s.nfine; ++i) {
    acc.clear();
    for (SparseMatrix::InnerIterator it(s.VM, i); it; ++it)
      for (const auto& [j, w] : cage_skin[static_cast<std::size_t>(it.col())])
        acc[j] += it.value() * w;
    Influences inf;
    for (const auto& [j, w] : acc)
      if (w > 0.0) inf.emplace_back(j, w);
    std::sort(inf.begin(), inf.end(), [](const auto& a, const auto& b) {
      return a.second != b.second ? a.second > b.second : a.first < b.first;
    });
    if (inf.size() > static_cast<std::size_t>(4 * sets))
      inf.resize(static_cast<std::size_t>(4 * sets));
    double sum = 0.0;
    for (const auto& x : inf) sum += x.second;
    for (auto& x : inf) x.second /= sum;
    s.fine_skin[static_cast<std::size_t>(i)] = std::move(inf);
  }
}

// ---- morph targets, per cage vertex, interpolated to the fine vertices. glTF
// requires every primitive of a mesh to have the same count.
void interpolate_morph_targets(RefinedState& s, const Mesh& source, const MeshCage& mc) {
  const std::size_t ncage = mc.cage.vertex_count();
  for (const Primitive& p : source.primitives)
    if (p.is_surface()) s.ntargets = std::max(s.ntargets, p.targets.size());
  s.fine_delta.resize(s.ntargets);
  for (std::size_t t = 0; t < s.ntargets; ++t) {
    for (int a = 0; a < 2; ++a) {
      Eigen::MatrixXd cd = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(ncage), 3);
      bool any = false;
      std::vector<std::uint8_t> done(ncage, 0);
      for (std::size_t p = 0; p < source.primitives.size(); ++p) {
        const Primitive& prim = source.primitives[p];
        if (!prim.is_surface() || t >= prim.targets.size()) continue;
        const AttributeStream* D = prim.targets[t].find(delta_names[a]);
        if (!D || D->components != 3 || D->count() != mc.vertex_map[p].size()) continue;
        any = true;
        for (std::size_t v = 0; v < mc.vertex_map[p].size(); ++v) {
          const std::int64_t cv = mc.vertex_map[p][v];
          if (cv < 0 || done[static_cast<std::size_t>(cv)]) continue;
          done[static_cast<std::size_t>(cv)] = 1;
          for (int k = 0; k < 3; ++k) cd(cv, k) = D->at(v, k);
        }
      }
      if (any) s.fine_delta[t][static_cast<std::size_t>(a)] = s.VM * cd;
    }
  }
}

AttributeStream make_stream(const std::string& name, int comps, std::size_t nout) {
  AttributeStream s;
  s.name = name;
  s.components = comps;
  s.component_type = ComponentType::f32;
  s.values.resize(nout * static_cast<std::size_t>(comps));
  return s;
}

// One output primitive: its fine faces, the face-varying channels it carries and
// its output vertices (a representative fine corner each; corner_id numbers the
// fine corners).
struct OutPrimitive {
  const Primitive& src;
  const std::vector<std::uint32_t>& faces;
  std::vector<std::size_t> chans;
  std::vector<std::uint32_t> out_corner_source;
};

// Output vertex = (fine vertex, normal group, fvar value per channel): sort the
// primitive's corners by that key and number the distinct keys.
void number_output_vertices(const RefinedState& s, OutPrimitive& op,
                            std::vector<std::uint32_t>& corner_id) {
  const SubdivisionResult& r = s.r;
  const std::vector<std::size_t>& chans = op.chans;
  const std::size_t stride = 2 + chans.size();
  std::vector<std::uint32_t> corners;
  for (std::uint32_t f : op.faces)
    for (std::uint32_t c = s.face_start[f]; c < s.face_start[f + 1]; ++c) corners.push_back(c);
  std::vector<std::uint32_t> keys(corners.size() * stride);
  for (std::size_t i = 0; i < corners.size(); ++i) {
    const std::uint32_t c = corners[i];
    keys[i * stride] = r.face_indices[c];
    keys[i * stride + 1] = s.group_of[c];
    for (std::size_t k = 0; k < chans.size(); ++k)
      keys[i * stride + 2 + k] = r.face_varying[chans[k]].indices[c];
  }
  std::vector<std::uint32_t> order(corners.size());
  std::iota(order.begin(), order.end(), 0u);
  auto key_less = [&](std::uint32_t a, std::uint32_t b) {
    return std::lexicographical_compare(keys.begin() + static_cast<long>(a * stride),
                                        keys.begin() + static_cast<long>((a + 1) * stride),
                                        keys.begin() + static_cast<long>(b * stride),
                                        keys.begin() + static_cast<long>((b + 1) * stride));
  };
  std::sort(order.begin(), order.end(), key_less);
  for (std::size_t i = 0; i < order.size(); ++i) {
    if (i == 0 || key_less(order[i - 1], order[i]))
      op.out_corner_source.push_back(corners[order[i]]);
    corner_id[corners[order[i]]] = static_cast<std::uint32_t>(op.out_corner_source.size() - 1);
  }
}

// The primitive's index buffer (triangles or the fine faces) over its output vertices.
void build_indices(const RefinedState& s, const OutPrimitive& op,
                   const std::vector<std::uint32_t>& corner_id, bool triangulate, Primitive& prim) {
  const SubdivisionResult& r = s.r;
  bool all_tris = true;
  for (std::uint32_t f : op.faces) {
    if (triangulate) {
      for (std::uint32_t t = s.tri_start[f]; t < s.tri_start[f + 1]; ++t)
        for (int k = 0; k < 3; ++k)
          prim.indices.push_back(
              corner_id[r.triangle_corners[3 * t + static_cast<std::uint32_t>(k)]]);
    } else {
      prim.face_sizes.push_back(r.face_sizes[f]);
      all_tris = all_tris && r.face_sizes[f] == 3;
      for (std::uint32_t c = s.face_start[f]; c < s.face_start[f + 1]; ++c)
        prim.indices.push_back(corner_id[c]);
    }
  }
  if (all_tris) prim.face_sizes.clear();
}

// POSITION, NORMAL and the face-varying channels (UVs, colours) of the output vertices.
void carry_vertex_attributes(const RefinedState& s, const OutPrimitive& op, Primitive& prim) {
  const SubdivisionResult& r = s.r;
  const std::size_t nout = op.out_corner_source.size();
  AttributeStream pos = make_stream("POSITION", 3, nout), nrm = make_stream("NORMAL", 3, nout);
  for (std::size_t o = 0; o < nout; ++o) {
    const std::uint32_t c = op.out_corner_source[o];
    const std::uint32_t v = r.face_indices[c];
    const std::uint32_t g = s.group_of[c];
    for (int k = 0; k < 3; ++k) {
      pos.values[3 * o + static_cast<std::size_t>(k)] = s.P(v, k);
      nrm.values[3 * o + static_cast<std::size_t>(k)] = s.group_normal(g, k);
    }
  }
  prim.attributes.push_back(std::move(pos));
  prim.attributes.push_back(std::move(nrm));
  for (std::size_t ch : op.chans) {
    const auto& rc = r.face_varying[ch];
    const Eigen::MatrixXd& vals =
        (s.limit && rc.limit_values.rows() == rc.values.rows()) ? rc.limit_values : rc.values;
    const AttributeStream* sa = op.src.find(rc.name);
    const int comps = sa ? sa->components : static_cast<int>(vals.cols());
    AttributeStream a = make_stream(rc.name, comps, nout);
    // Normalised storage (unorm8/16 colours, quantised UVs) is kept: subdivision
    // weights are convex, so the values stay in range (the writer stores any
    // value the type cannot hold as float).
    if (sa && sa->normalized) {
      a.component_type = sa->component_type;
      a.normalized = true;
    }
    for (std::size_t o = 0; o < nout; ++o) {
      const std::uint32_t idx = rc.indices[op.out_corner_source[o]];
      for (int k = 0; k < comps; ++k)
        a.values[o * static_cast<std::size_t>(comps) + static_cast<std::size_t>(k)] = vals(idx, k);
    }
    prim.attributes.push_back(std::move(a));
  }
}

// JOINTS_n / WEIGHTS_n for the joint sets the source primitive had.
void carry_skin(const RefinedState& s, const OutPrimitive& op, Primitive& prim) {
  const SubdivisionResult& r = s.r;
  const int ps = joint_sets(op.src);
  if (ps <= 0) return;
  const std::size_t nout = op.out_corner_source.size();
  std::uint32_t max_joint = 0;
  for (std::size_t o = 0; o < nout; ++o)
    for (const auto& x : s.fine_skin[r.face_indices[op.out_corner_source[o]]])
      max_joint = std::max(max_joint, x.first);
  for (int j = 0; j < ps; ++j) {
    const AttributeStream* J0 = op.src.find("JOINTS_" + std::to_string(j));
    AttributeStream J = make_stream("JOINTS_" + std::to_string(j), 4, nout);
    J.component_type = (J0->component_type == ComponentType::u8 && max_joint < 256)
                           ? ComponentType::u8
                           : ComponentType::u16;
    AttributeStream W = make_stream("WEIGHTS_" + std::to_string(j), 4, nout);
    for (std::size_t o = 0; o < nout; ++o) {
      const auto& inf = s.fine_skin[r.face_indices[op.out_corner_source[o]]];
      // renormalise over the influences this primitive has room for
      const std::size_t kept = std::min(inf.size(), static_cast<std::size_t>(4 * ps));
      double sum = 0.0;
      for (std::size_t i = 0; i < kept; ++i) sum += inf[i].second;
      for (std::size_t k = 0; k < 4; ++k) {
        const std::size_t i = static_cast<std::size_t>(j) * 4 + k;
        J.values[4 * o + k] = i < kept ? inf[i].first : 0.0;
        W.values[4 * o + k] = i < kept && sum > 0.0 ? inf[i].second / sum : 0.0;
      }
    }
    prim.attributes.push_back(std::move(J));
    prim.attributes.push_back(std::move(W));
  }
}

// The morph targets' POSITION / NORMAL deltas; other target attributes counted as dropped.
void carry_morph_targets(const RefinedState& s, const OutPrimitive& op, Primitive& prim,
                         std::map<std::string, int>& dropped) {
  const SubdivisionResult& r = s.r;
  const std::size_t nout = op.out_corner_source.size();
  for (std::size_t t = 0; t < s.ntargets; ++t) {
    MorphTarget mt;
    if (t < op.src.targets.size()) mt.name = op.src.targets[t].name;
    for (int a = 0; a < 2; ++a) {
      const Eigen::MatrixXd& d = s.fine_delta[t][static_cast<std::size_t>(a)];
      if (d.rows() == 0) continue;
      AttributeStream st = make_stream(delta_names[a], 3, nout);
      for (std::size_t o = 0; o < nout; ++o) {
        const std::uint32_t v = r.face_indices[op.out_corner_source[o]];
        for (int k = 0; k < 3; ++k) st.values[3 * o + static_cast<std::size_t>(k)] = d(v, k);
      }
      mt.attributes.push_back(std::move(st));
    }
    if (t < op.src.targets.size())
      for (const auto& ta : op.src.targets[t].attributes)
        if (ta.name != "POSITION" && ta.name != "NORMAL") ++dropped["morph " + ta.name];
    prim.targets.push_back(std::move(mt));
  }
}

// Surface primitive p of the source rebuilt over its fine faces.
Primitive refined_primitive(const RefinedState& s, const MeshCage& mc, const Primitive& src,
                            std::size_t p, const std::vector<std::uint32_t>& faces,
                            bool triangulate, std::vector<std::uint32_t>& corner_id,
                            std::map<std::string, int>& dropped) {
  OutPrimitive op{src, faces, {}, {}};
  // channels this primitive carries
  for (std::size_t ch = 0; ch < s.r.face_varying.size(); ++ch)
    if (mc.channel_present[ch][p]) op.chans.push_back(ch);
  number_output_vertices(s, op, corner_id);
  Primitive prim;
  prim.mode = PrimitiveMode::triangles;
  prim.material = src.material;
  prim.source_primitive = src.source_primitive;
  prim.source_indexed = true;
  build_indices(s, op, corner_id, triangulate, prim);
  carry_vertex_attributes(s, op, prim);
  carry_skin(s, op, prim);
  carry_morph_targets(s, op, prim, dropped);
  for (const auto& a : src.attributes) {
    const std::string& n = a.name;
    if (n == "POSITION" || n == "NORMAL" || n.rfind("JOINTS_", 0) == 0 ||
        n.rfind("WEIGHTS_", 0) == 0)
      continue;
    if (is_fvar_attribute(n) && prim.find(n)) continue;
    ++dropped[n];
  }
  return prim;
}

}  // namespace

Mesh refined_mesh(const Mesh& source, const MeshCage& mc, const SubdivisionResult& r,
                  const RefinedMeshOptions& options, std::vector<std::string>* warnings) {
  const std::string who = mesh_label(source);
  const auto nfine = static_cast<Eigen::Index>(r.positions.rows());
  const bool limit = options.limit && !options.positions;
  if (options.limit && r.limit_positions.rows() != nfine)
    throw InvalidArgument(who +
                          ": limit positions were requested but not computed (compute_limit)");
  const Positions& P =
      options.positions ? *options.positions : (limit ? r.limit_positions : r.positions);
  if (P.rows() != nfine || P.cols() != 3)
    throw InvalidArgument(who + ": fine positions must be " + std::to_string(nfine) + " by 3");
  const SparseMatrix& VM =
      options.vertex_map ? *options.vertex_map : (options.limit ? r.limit_S : r.S);
  if (VM.rows() != nfine || VM.cols() != static_cast<Eigen::Index>(mc.cage.vertex_count()))
    throw InvalidArgument(who + ": the vertex map must be #fine by #cage");
  if (mc.vertex_map.size() != source.primitives.size())
    throw InvalidArgument(who + ": the cage was built from a different mesh");
  std::vector<std::string> warn;

  RefinedState s(r, P, VM);
  s.limit = limit;
  map_corners(s, options.triangulate);
  rebuild_normals(s, options.split_normals_at_creases);
  interpolate_skin(s, source, mc);
  interpolate_morph_targets(s, source, mc);

  // ---- fine faces per primitive
  const std::size_t nprims = source.primitives.size();
  std::vector<std::vector<std::uint32_t>> prim_faces(nprims);
  for (std::size_t f = 0; f < s.nf; ++f)
    prim_faces[mc.face_primitive[r.face_parent[f]]].push_back(static_cast<std::uint32_t>(f));

  std::vector<std::uint32_t> corner_id(s.ncorners, 0);
  std::map<std::string, int> dropped;
  Mesh out;
  out.name = source.name;
  out.weights = source.weights;
  out.source_mesh = source.source_mesh;
  out.instance_count = source.instance_count;
  for (std::size_t p = 0; p < nprims; ++p) {
    const Primitive& src = source.primitives[p];
    if (!src.is_surface()) {
      out.primitives.push_back(src);
      continue;
    }
    if (prim_faces[p].empty()) {
      warn.push_back(who + " primitive " + std::to_string(p) +
                     ": no faces left after welding; dropped");
      continue;
    }
    out.primitives.push_back(
        refined_primitive(s, mc, src, p, prim_faces[p], options.triangulate, corner_id, dropped));
  }
  for (const auto& [name, count] : dropped)
    warn.push_back(who + ": attribute " + name + " cannot be refined and was dropped" +
                   (name == "TANGENT" ? " (regenerate tangents, e.g. with MikkTSpace)" : ""));
  if (warnings) warnings->insert(warnings->end(), warn.begin(), warn.end());
  return out;
}

// ---------------------------------------------------------------- subdivide_mesh

namespace {

// A warning when the subdivided surface's bounding box is more than 5 % larger
// (diagonal) than the cage's: smooth cage edges at large angles round off
// outwards (interpolate) -- the growth, and how to keep such edges sharp.
void warn_growth(const Cage& cage, const Mesh& out, const std::string& who,
                 SubdivideMeshReport& rep) {
  Eigen::AlignedBox3d in, fine;
  for (Eigen::Index v = 0; v < cage.positions.rows(); ++v)
    in.extend(Eigen::Vector3d(cage.positions.row(v).transpose()));
  for (const Primitive& p : out.primitives) {
    const AttributeStream* pos = p.is_surface() ? p.find("POSITION") : nullptr;
    if (!pos || pos->components != 3) continue;
    for (std::size_t v = 0; v < pos->count(); ++v)
      fine.extend(stream_vector(*pos, static_cast<std::uint32_t>(v)));
  }
  const double d0 = in.isEmpty() ? 0.0 : in.diagonal().norm();
  if (fine.isEmpty() || !(d0 > 0)) return;
  rep.diagonal_growth = fine.diagonal().norm() / d0 - 1.0;
  if (rep.diagonal_growth > 0.05) {
    char growth[32];
    std::snprintf(growth, sizeof growth, "%.1f %%", 100.0 * rep.diagonal_growth);
    rep.warnings.push_back(
        who + ": the subdivided surface's bounding box is " + growth +
        " larger (diagonal) than the cage's: smooth cage edges at large angles round off "
        "outwards; hard edges in the input's normals (hard_edge_angle) or crease tags keep "
        "edges sharp");
  }
}

}  // namespace

SubdivideMeshReport subdivide_mesh(Mesh& mesh, const SubdivideMeshOptions& options,
                                   const Progress& progress) {
  using clock = std::chrono::steady_clock;
  const std::string who = mesh_label(mesh);
  SubdivideMeshReport rep;
  const auto t0 = clock::now();
  MeshCage mc = cage_from_mesh(mesh, options.cage);
  if (!options.creases.empty())
    apply_crease_tags(mc, options.creases,
                      options.creases.source.empty() ? who : options.creases.source);
  rep.hard_edge_creases = add_hard_edge_creases(mc, mesh, options.hard_edge_angle);
  rep.warnings = mc.warnings;
  SubdivisionOptions so = options.refinement;
  if (options.scheme) {
    so.scheme = *options.scheme;
  } else {
    const bool all_tris = std::all_of(mc.cage.face_sizes.begin(), mc.cage.face_sizes.end(),
                                      [](std::uint32_t n) { return n == 3; });
    so.scheme = all_tris ? SubdivisionScheme::loop : SubdivisionScheme::catmark;
  }
  const bool limit = options.positions == SubdivisionPositions::limit;
  const bool fair = options.positions == SubdivisionPositions::interpolate ||
                    options.positions == SubdivisionPositions::approximate;
  if (limit) so.compute_limit = true;
  if (fair && options.fair.limit_reference) so.compute_limit = true;
  const SubdivisionResult r = subdivide(mc.cage, so, progress);
  rep.refine_seconds = std::chrono::duration<double>(clock::now() - t0).count();
  rep.scheme = so.scheme;
  rep.cage_vertices = mc.cage.vertex_count();
  rep.cage_faces = mc.cage.face_count();
  rep.fine_vertices = static_cast<std::size_t>(r.positions.rows());
  rep.fine_faces = r.face_sizes.size();
  rep.levels = r.levels;
  for (std::size_t e = 0; e < r.cage_edge_sharpness.size(); ++e)
    rep.crease_edges += (r.cage_edge_sharpness[e] > 0.0 && !r.cage_edge_boundary[e]) ? 1 : 0;
  rep.warnings.insert(rep.warnings.end(), r.warnings.begin(), r.warnings.end());
  progress.check();

  RefinedMeshOptions ro;
  ro.limit = limit;
  ro.triangulate = options.triangulate;
  Positions solved;
  if (fair) {
    const auto t1 = clock::now();
    FairSubdivisionOptions fo = options.fair;
    fo.mode = options.positions == SubdivisionPositions::interpolate
                  ? FairSubdivisionMode::interpolate
                  : FairSubdivisionMode::approximate;
    FairSubdivisionResult fr = fair_subdivision(mc.cage, r, fo, progress);
    rep.solve_seconds = std::chrono::duration<double>(clock::now() - t1).count();
    rep.warnings.insert(rep.warnings.end(), fr.warnings.begin(), fr.warnings.end());
    solved = std::move(fr.positions);
    rep.fair = std::move(fr);
    ro.positions = &solved;
    // vertex data (skins, morph deltas) follows the reference surface's map
    ro.vertex_map = (fo.limit_reference && r.limit_S.rows() > 0) ? &r.limit_S : &r.S;
  }
  const auto t2 = clock::now();
  Mesh out = refined_mesh(mesh, mc, r, ro, &rep.warnings);
  rep.rebuild_seconds = std::chrono::duration<double>(clock::now() - t2).count();
  for (const Primitive& p : out.primitives)
    if (p.is_surface()) rep.output_vertices += p.vertex_count();
  warn_growth(mc.cage, out, who, rep);
  mesh = std::move(out);
  return rep;
}

SubdivisionPositions parse_subdivision_positions(const std::string& name) {
  if (name == "limit") return SubdivisionPositions::limit;
  if (name == "refined") return SubdivisionPositions::refined;
  if (name == "interpolate") return SubdivisionPositions::interpolate;
  if (name == "approximate") return SubdivisionPositions::approximate;
  throw InvalidArgument("unknown subdivision mode '" + name +
                        "' (expected limit, refined, interpolate or approximate)");
}

}  // namespace fairmesh
