// The C API's bridge to the pipeline: an fm_mesh as a scene Mesh (primitives per face group,
// wedge attributes as streams) and a stage's result read back into the fm_mesh, with the
// report as JSON.

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <shared_mutex>
#include <unordered_map>

#include "c_api/c_api_internal.hpp"
#include "c_api/c_api_stage_mesh.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "fairmesh/scene/scene.hpp"

using namespace fairmesh;
using namespace fairmesh::capi;

namespace fairmesh::capi {

// ------------------------------------------------------------------ fm_mesh <-> Scene mesh

static AttributeStream stream(std::string name, int components, std::size_t count) {
  AttributeStream s;
  s.name = std::move(name);
  s.components = components;
  s.component_type = ComponentType::f32;  // storage only; values stay double
  s.values.assign(count * static_cast<std::size_t>(components), 0.0);
  return s;
}

Mesh to_scene(const fm_mesh& m, std::vector<PrimitiveLayout>& layout) {
  const std::vector<std::uint32_t> wedges = corner_wedges(m);
  const std::vector<std::size_t> offsets = face_offsets(m);
  // faces by group, groups in order of first appearance
  std::vector<std::int32_t> group_ids;
  std::vector<std::vector<std::size_t>> group_faces;
  if (m.face_groups.empty()) {
    group_ids.push_back(0);
    group_faces.emplace_back(m.face_count());
    for (std::size_t f = 0; f < m.face_count(); ++f) group_faces[0][f] = f;
  } else {
    std::map<std::int32_t, std::size_t> index;
    for (std::size_t f = 0; f < m.face_count(); ++f) {
      auto [it, added] = index.emplace(m.face_groups[f], group_ids.size());
      if (added) {
        group_ids.push_back(m.face_groups[f]);
        group_faces.emplace_back();
      }
      group_faces[it->second].push_back(f);
    }
  }
  Mesh mesh;
  mesh.name = "fm_mesh";
  mesh.weights.assign(m.shapes.size(), 0.0);
  layout.clear();
  // key of a corner: its wedge (a corner id) with per-corner data, else its vertex
  std::vector<int> local(wedges.empty() ? m.vertex_count() : m.corner_count(), -1);
  for (std::size_t g = 0; g < group_ids.size(); ++g) {
    PrimitiveLayout pl;
    pl.group = group_ids[g];
    Primitive p;
    p.mode = PrimitiveMode::triangles;
    std::vector<std::size_t> key_of_vertex;  // primitive vertex -> key
    if (wedges.empty() && group_ids.size() == 1) {
      // one primitive without splits: keep the vertex order (and isolated vertices)
      for (std::size_t v = 0; v < m.vertex_count(); ++v) {
        local[v] = static_cast<int>(v);
        pl.vertex_src.push_back(static_cast<int>(v));
        key_of_vertex.push_back(v);
      }
    }
    bool polygons = false;
    for (std::size_t f : group_faces[g]) {
      const std::uint32_t n = m.face_sizes[f];
      polygons |= n != 3;
      p.face_sizes.push_back(n);
      for (std::uint32_t k = 0; k < n; ++k) {
        const std::size_t c = offsets[f] + k;
        const std::size_t key = wedges.empty() ? m.indices[c] : wedges[c];
        if (local[key] < 0) {
          local[key] = static_cast<int>(pl.vertex_src.size());
          pl.vertex_src.push_back(static_cast<int>(m.indices[c]));
          key_of_vertex.push_back(key);
        }
        p.indices.push_back(static_cast<std::uint32_t>(local[key]));
        pl.corner_src.push_back(c);
      }
    }
    for (std::size_t key : key_of_vertex) local[key] = -1;
    if (!polygons) p.face_sizes.clear();
    const std::size_t nv = pl.vertex_src.size();
    AttributeStream pos = stream("POSITION", 3, nv);
    for (std::size_t i = 0; i < nv; ++i)
      for (int k = 0; k < 3; ++k)
        pos.values[3 * i + static_cast<std::size_t>(k)] = m.V(pl.vertex_src[i], k);
    p.attributes.push_back(std::move(pos));
    for (std::size_t l = 0; l < m.uvs.size(); ++l) {
      const fm_attribute& uv = m.uvs[l];
      AttributeStream t = stream("TEXCOORD_" + std::to_string(l), 2, nv);
      for (std::size_t i = 0; i < nv; ++i) {
        // vertex domain: the vertex's value; corner domain: the wedge's corner
        const auto row = static_cast<Eigen::Index>(uv.domain == FM_DOMAIN_VERTEX
                                                       ? static_cast<std::size_t>(pl.vertex_src[i])
                                                       : key_of_vertex[i]);
        t.values[2 * i] = uv.values(row, 0);
        t.values[2 * i + 1] = uv.values(row, 1);
      }
      p.attributes.push_back(std::move(t));
    }
    for (std::size_t s = 0; s < m.shapes.size(); ++s) {
      MorphTarget target;
      target.name = "shape_" + std::to_string(s);
      AttributeStream d = stream("POSITION", 3, nv);
      for (std::size_t i = 0; i < nv; ++i)
        for (int k = 0; k < 3; ++k)
          d.values[3 * i + static_cast<std::size_t>(k)] =
              m.shapes[s](pl.vertex_src[i], k) - m.V(pl.vertex_src[i], k);
      target.attributes.push_back(std::move(d));
      p.targets.push_back(std::move(target));
    }
    p.source_primitive = static_cast<int>(g);
    mesh.primitives.push_back(std::move(p));
    layout.push_back(std::move(pl));
  }
  return mesh;
}

static bool same_faces(const Primitive& p, const std::vector<std::uint32_t>& indices,
                       const std::vector<std::uint32_t>& sizes) {
  // an empty face_sizes means triangles
  auto normal = [](const std::vector<std::uint32_t>& s, std::size_t corners) {
    return s.empty() ? std::vector<std::uint32_t>(corners / 3, 3) : s;
  };
  return p.indices == indices &&
         normal(p.face_sizes, p.indices.size()) == normal(sizes, indices.size());
}

static const AttributeStream* positions_of(const Primitive& p) {
  const AttributeStream* s = p.find("POSITION");
  if (s == nullptr || s->components != 3) return nullptr;
  return s;
}

FromScene from_scene(const Mesh& mesh) {
  FromScene out;
  fm_mesh& m = out.mesh;
  struct Key {
    std::array<double, 3> p;
    bool operator==(const Key& o) const { return std::memcmp(p.data(), o.p.data(), sizeof p) == 0; }
  };
  struct Hash {
    std::size_t operator()(const Key& k) const {
      std::size_t h = 1469598103934665603ull;
      const auto* b = reinterpret_cast<const unsigned char*>(k.p.data());
      for (std::size_t i = 0; i < sizeof k.p; ++i) h = (h ^ b[i]) * 1099511628211ull;
      return h;
    }
  };
  std::unordered_map<Key, int, Hash> ids;
  std::vector<std::array<double, 3>> V;
  for (std::size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
    const Primitive& p = mesh.primitives[pi];
    const AttributeStream* pos = positions_of(p);
    if (!p.is_surface() || pos == nullptr) continue;
    out.primitives.push_back(static_cast<int>(pi));
    std::vector<int> map(pos->count());
    for (std::size_t i = 0; i < pos->count(); ++i) {
      Key k{{pos->at(i, 0), pos->at(i, 1), pos->at(i, 2)}};
      for (double& x : k.p)
        if (x == 0.0) x = 0.0;  // -0 and +0 are one position
      auto [it, added] = ids.emplace(k, static_cast<int>(V.size()));
      if (added) V.push_back(k.p);
      map[i] = it->second;
    }
    out.vertex_of.push_back(std::move(map));
  }
  const std::size_t nv = V.size();
  m.V.resize(static_cast<Eigen::Index>(nv), 3);
  for (std::size_t v = 0; v < nv; ++v)
    for (int k = 0; k < 3; ++k)
      m.V(static_cast<Eigen::Index>(v), k) = V[v][static_cast<std::size_t>(k)];
  for (double x : m.V.reshaped())
    if (!std::isfinite(x)) throw ProcessingError("the stage produced a non-finite position");
  // faces
  std::vector<std::pair<int, std::uint32_t>> corner_vertex;  // (primitive slot, primitive vertex)
  for (std::size_t slot = 0; slot < out.primitives.size(); ++slot) {
    const Primitive& p = mesh.primitives[static_cast<std::size_t>(out.primitives[slot])];
    const auto& map = out.vertex_of[slot];
    std::vector<std::int64_t> corners(p.indices.size(), -1);
    const std::size_t nf = p.face_count();
    std::size_t c0 = 0;
    for (std::size_t f = 0; f < nf; ++f) {
      const std::size_t n = p.face_sizes.empty() ? 3 : p.face_sizes[f];
      if (c0 + n > p.indices.size())
        throw ProcessingError("the stage produced inconsistent face indices");
      bool ok = true;
      for (std::size_t k = 0; k < n && ok; ++k) {
        const std::uint32_t i = p.indices[c0 + k];
        if (i >= map.size()) throw ProcessingError("the stage produced an out-of-range index");
        for (std::size_t j = 0; j < k; ++j)
          if (map[p.indices[c0 + j]] == map[i]) ok = false;
      }
      if (ok && n >= 3) {
        m.face_sizes.push_back(static_cast<std::uint32_t>(n));
        if (out.primitives.size() > 1) m.face_groups.push_back(static_cast<std::int32_t>(slot));
        out.face_slot.push_back(static_cast<int>(slot));
        for (std::size_t k = 0; k < n; ++k) {
          corners[c0 + k] = static_cast<std::int64_t>(m.indices.size());
          m.indices.push_back(static_cast<std::uint32_t>(map[p.indices[c0 + k]]));
          corner_vertex.emplace_back(static_cast<int>(slot), p.indices[c0 + k]);
        }
      }
      c0 += n;
    }
    out.corner_of.push_back(std::move(corners));
  }
  // UV layers present in every used primitive
  for (int l = 0;; ++l) {
    const std::string name = "TEXCOORD_" + std::to_string(l);
    std::vector<const AttributeStream*> streams;
    for (int pi : out.primitives) {
      const AttributeStream* s = mesh.primitives[static_cast<std::size_t>(pi)].find(name);
      if (s == nullptr || s->components != 2) break;
      streams.push_back(s);
    }
    if (streams.empty() || streams.size() != out.primitives.size()) break;
    fm_attribute corner;
    corner.domain = FM_DOMAIN_CORNER;
    corner.values.resize(static_cast<Eigen::Index>(m.indices.size()), 2);
    for (std::size_t c = 0; c < corner_vertex.size(); ++c) {
      const auto [slot, i] = corner_vertex[c];
      corner.values(static_cast<Eigen::Index>(c), 0) =
          streams[static_cast<std::size_t>(slot)]->at(i, 0);
      corner.values(static_cast<Eigen::Index>(c), 1) =
          streams[static_cast<std::size_t>(slot)]->at(i, 1);
    }
    // per vertex when every corner of a vertex agrees
    fm_attribute vertex;
    vertex.domain = FM_DOMAIN_VERTEX;
    vertex.values.setZero(static_cast<Eigen::Index>(nv), 2);
    std::vector<char> seen(nv, 0);
    bool per_vertex = true;
    for (std::size_t c = 0; c < m.indices.size() && per_vertex; ++c) {
      const auto v = static_cast<Eigen::Index>(m.indices[c]);
      if (!seen[m.indices[c]]) {
        vertex.values.row(v) = corner.values.row(static_cast<Eigen::Index>(c));
        seen[m.indices[c]] = 1;
      } else if (vertex.values.row(v) != corner.values.row(static_cast<Eigen::Index>(c))) {
        per_vertex = false;
      }
    }
    m.uvs.push_back(per_vertex ? std::move(vertex) : std::move(corner));
  }
  // shapes: morph target POSITION displacements present in every used primitive
  std::size_t targets = out.primitives.empty() ? 0 : SIZE_MAX;
  for (int pi : out.primitives)
    targets = std::min(targets, mesh.primitives[static_cast<std::size_t>(pi)].targets.size());
  for (std::size_t t = 0; t < targets; ++t) {
    Positions S = m.V;
    bool complete = true;
    for (std::size_t slot = 0; slot < out.primitives.size() && complete; ++slot) {
      const Primitive& p = mesh.primitives[static_cast<std::size_t>(out.primitives[slot])];
      const AttributeStream* d = p.targets[t].find("POSITION");
      const std::size_t count = out.vertex_of[slot].size();
      if (d == nullptr || d->components != 3 || d->count() != count) {
        complete = false;
        break;
      }
      for (std::size_t i = 0; i < count; ++i)
        for (int k = 0; k < 3; ++k)
          S(out.vertex_of[slot][i], k) = m.V(out.vertex_of[slot][i], k) + d->at(i, k);
    }
    if (!complete) break;
    m.shapes.push_back(std::move(S));
  }
  m.created_vertices = nv;
  m.created_faces = m.face_count();
  m.created_corners = m.corner_count();
  return out;
}

// ------------------------------------------------------------------ reading results back

/// True when the stage kept every primitive's vertices and faces.
bool kept_connectivity(const Mesh& result, const Mesh& input) {
  if (result.primitives.size() != input.primitives.size()) return false;
  for (std::size_t p = 0; p < input.primitives.size(); ++p) {
    const Primitive& a = result.primitives[p];
    const Primitive& b = input.primitives[p];
    const AttributeStream* pos = positions_of(a);
    if (!a.is_surface() || pos == nullptr || pos->count() != b.vertex_count()) return false;
    if (!same_faces(a, b.indices, b.face_sizes)) return false;
  }
  return true;
}

/// Commits a connectivity-keeping result into `m` (positions, shapes, UVs).
void read_back_same(fm_mesh& m, const Mesh& result, const std::vector<PrimitiveLayout>& layout) {
  Positions V = m.V;
  std::vector<fm_attribute> uvs = m.uvs;
  for (std::size_t p = 0; p < layout.size(); ++p) {
    const Primitive& prim = result.primitives[p];
    const PrimitiveLayout& pl = layout[p];
    const AttributeStream* pos = positions_of(prim);
    for (std::size_t i = 0; i < pl.vertex_src.size(); ++i)
      for (int k = 0; k < 3; ++k) V(pl.vertex_src[i], k) = pos->at(i, k);
  }
  for (double x : V.reshaped())
    if (!std::isfinite(x)) throw ProcessingError("the stage produced a non-finite position");
  std::vector<Positions> shapes = m.shapes;
  for (std::size_t s = 0; s < shapes.size(); ++s) {
    Positions S = V + (m.shapes[s] - m.V);  // default: keep the displacement
    for (std::size_t p = 0; p < layout.size(); ++p) {
      const Primitive& prim = result.primitives[p];
      if (s >= prim.targets.size()) continue;
      const AttributeStream* d = prim.targets[s].find("POSITION");
      if (d == nullptr || d->components != 3 || d->count() != layout[p].vertex_src.size()) continue;
      for (std::size_t i = 0; i < layout[p].vertex_src.size(); ++i)
        for (int k = 0; k < 3; ++k)
          S(layout[p].vertex_src[i], k) = V(layout[p].vertex_src[i], k) + d->at(i, k);
    }
    shapes[s] = std::move(S);
  }
  for (std::size_t l = 0; l < uvs.size(); ++l) {
    const std::string name = "TEXCOORD_" + std::to_string(l);
    for (std::size_t p = 0; p < layout.size(); ++p) {
      const Primitive& prim = result.primitives[p];
      const AttributeStream* t = prim.find(name);
      if (t == nullptr || t->components != 2 || t->count() != layout[p].vertex_src.size()) continue;
      const PrimitiveLayout& pl = layout[p];
      if (uvs[l].domain == FM_DOMAIN_VERTEX) {
        for (std::size_t i = 0; i < pl.vertex_src.size(); ++i)
          for (int k = 0; k < 2; ++k) uvs[l].values(pl.vertex_src[i], k) = t->at(i, k);
      } else {
        for (std::size_t c = 0; c < pl.corner_src.size(); ++c)
          for (int k = 0; k < 2; ++k)
            uvs[l].values(static_cast<Eigen::Index>(pl.corner_src[c]), k) =
                t->at(prim.indices[c], k);
      }
    }
  }
  // commit (locked vertices restored exactly by commit_positions)
  commit_positions(m, std::move(V), &shapes);
  m.uvs = std::move(uvs);
}

/// Replaces `m` by a rebuilt result (new connectivity), tracing vertices at
/// bit-identical positions back to the old ones.
void read_back_rebuilt(fm_mesh& m, const Mesh& result, const std::vector<PrimitiveLayout>& layout) {
  const bool had_groups = !m.face_groups.empty();
  FromScene rebuilt = from_scene(result);
  fm_mesh& n = rebuilt.mesh;
  if (n.face_count() == 0) throw ProcessingError("the stage produced no faces");
  std::unordered_map<std::string, int> old;
  auto key = [](const Positions& P, Eigen::Index v) {
    std::array<double, 3> p{P(v, 0), P(v, 1), P(v, 2)};
    for (double& x : p)
      if (x == 0.0) x = 0.0;
    return std::string(reinterpret_cast<const char*>(p.data()), sizeof p);
  };
  for (Eigen::Index v = 0; v < m.V.rows(); ++v) old.emplace(key(m.V, v), static_cast<int>(v));
  const std::size_t nv = n.vertex_count();
  std::vector<int> origin(nv, -1);
  for (std::size_t v = 0; v < nv; ++v) {
    auto it = old.find(key(n.V, static_cast<Eigen::Index>(v)));
    if (it != old.end()) origin[v] = it->second;
  }
  // shapes the stage did not carry keep the traced vertices' offsets
  if (n.shapes.size() < m.shapes.size()) {
    for (std::size_t s = n.shapes.size(); s < m.shapes.size(); ++s) {
      Positions S = n.V;
      for (std::size_t v = 0; v < nv; ++v)
        if (origin[v] >= 0)
          S.row(static_cast<Eigen::Index>(v)) += m.shapes[s].row(origin[v]) - m.V.row(origin[v]);
      n.shapes.push_back(std::move(S));
    }
  }
  n.shapes.resize(m.shapes.size());
  std::vector<std::uint8_t> locks;
  if (!m.locks.empty()) {
    locks.assign(nv, 0);
    for (std::size_t v = 0; v < nv; ++v)
      if (origin[v] >= 0) locks[v] = m.locks[static_cast<std::size_t>(origin[v])];
  }
  SparseMatrix step(static_cast<Eigen::Index>(nv), static_cast<Eigen::Index>(m.vertex_count()));
  std::vector<Eigen::Triplet<double>> entries;
  for (std::size_t v = 0; v < nv; ++v)
    if (origin[v] >= 0) entries.emplace_back(static_cast<int>(v), origin[v], 1.0);
  step.setFromTriplets(entries.begin(), entries.end());
  const std::vector<std::int32_t> face_from(n.face_count(), -1), corner_from(n.corner_count(), -1);
  const std::size_t pv = m.vertex_count(), pf = m.face_count(), pc = m.corner_count();
  // commit
  fm_mesh next = m;
  next.V = std::move(n.V);
  next.face_sizes = std::move(n.face_sizes);
  next.indices = std::move(n.indices);
  next.uvs = std::move(n.uvs);
  next.normals.reset();
  next.shapes = std::move(n.shapes);
  next.locks = std::move(locks);
  next.face_groups.clear();
  if (had_groups) {
    // the group of each output primitive: the input primitive's group when
    // the stage kept the primitives, else the primitive's index
    const bool same_primitives = rebuilt.primitives.size() == layout.size();
    for (int slot : rebuilt.face_slot)
      next.face_groups.push_back(same_primitives ? layout[static_cast<std::size_t>(slot)].group
                                                 : static_cast<std::int32_t>(slot));
  }
  record_connectivity_change(next, step, face_from, corner_from, pv, pf, pc);
  m = std::move(next);
}

std::string report_json(const StageReport& r) {
  nlohmann::json metrics = nlohmann::json::object(), notes = nlohmann::json::object();
  for (const auto& [k, v] : r.metrics)
    metrics[k] = std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
  for (const auto& [k, v] : r.notes) notes[k] = v;
  nlohmann::json j = {{"stage", r.stage},
                      {"seconds", r.seconds},
                      {"metrics", metrics},
                      {"notes", notes},
                      {"warnings", r.warnings}};
  return j.dump();
}

}  // namespace fairmesh::capi
