// The glTF node hierarchy: world transforms, mesh instances (including
// EXT_mesh_gpu_instancing), and flattening a scene into one world-space mesh for
// the mesh-file writers (node transforms, default morph weights and the rest
// pose of skins baked in).

#include <algorithm>
#include <cmath>
#include <functional>

#include "fairmesh/core/error.hpp"
#include "io/gltf/gltf_document.hpp"
#include "io/io_internal.hpp"

namespace fairmesh {
namespace detail {

Matrix4 identity_matrix() {
  return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
}

Matrix4 multiply(const Matrix4& a, const Matrix4& b) {
  Matrix4 r{};
  for (int c = 0; c < 4; ++c)
    for (int row = 0; row < 4; ++row) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += a[k * 4 + row] * b[c * 4 + k];
      r[c * 4 + row] = s;
    }
  return r;
}

namespace {

// T * R * S from a translation, a unit quaternion (x, y, z, w) and a scale.
Matrix4 trs_matrix(const double t[3], const double q[4], const double s[3]) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  const double r[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
                          {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
                          {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)}};
  Matrix4 m = identity_matrix();
  for (int c = 0; c < 3; ++c)
    for (int row = 0; row < 3; ++row) m[c * 4 + row] = r[row][c] * s[c];
  for (int row = 0; row < 3; ++row) m[12 + row] = t[row];
  return m;
}

double det3(const Matrix4& m) {
  auto a = [&](int r, int c) { return m[c * 4 + r]; };
  return a(0, 0) * (a(1, 1) * a(2, 2) - a(1, 2) * a(2, 1)) -
         a(0, 1) * (a(1, 0) * a(2, 2) - a(1, 2) * a(2, 0)) +
         a(0, 2) * (a(1, 0) * a(2, 1) - a(1, 1) * a(2, 0));
}

// Transforms a point, a direction, and a normal (inverse transpose) in place.
void transform_point(const Matrix4& m, double* p) {
  const double x = p[0], y = p[1], z = p[2];
  for (int r = 0; r < 3; ++r) p[r] = m[r] * x + m[4 + r] * y + m[8 + r] * z + m[12 + r];
}

void transform_direction(const Matrix4& m, double* v) {
  const double x = v[0], y = v[1], z = v[2];
  for (int r = 0; r < 3; ++r) v[r] = m[r] * x + m[4 + r] * y + m[8 + r] * z;
}

void normalise3(double* v) {
  const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (n > 0 && std::isfinite(n))
    for (int k = 0; k < 3; ++k) v[k] /= n;
}

void transform_normal(const Matrix4& m, double* n) {
  auto a = [&](int r, int c) { return m[c * 4 + r]; };
  // Cofactor matrix = det * inverse transpose; the sign of det keeps mirrored
  // normals pointing outwards.
  double cof[3][3];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      const int r1 = (r + 1) % 3, r2 = (r + 2) % 3, c1 = (c + 1) % 3, c2 = (c + 2) % 3;
      cof[r][c] = a(r1, c1) * a(r2, c2) - a(r1, c2) * a(r2, c1);
    }
  const double sign = det3(m) < 0 ? -1.0 : 1.0;
  const double x = n[0], y = n[1], z = n[2];
  double out[3];
  for (int r = 0; r < 3; ++r) out[r] = sign * (cof[r][0] * x + cof[r][1] * y + cof[r][2] * z);
  normalise3(out);
  if (out[0] != 0 || out[1] != 0 || out[2] != 0) std::copy(out, out + 3, n);
}

struct Hierarchy {
  std::vector<int> parent;
  std::vector<Matrix4> local;
  std::vector<Matrix4> world;
};

Hierarchy build_hierarchy(const Json& root) {
  Hierarchy h;
  const auto nodes = root.find("nodes");
  if (nodes == root.end()) return h;
  const std::size_t n = nodes->size();
  h.parent.assign(n, -1);
  h.local.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    h.local[i] = node_local_matrix((*nodes)[i]);
    if (const auto c = (*nodes)[i].find("children"); c != (*nodes)[i].end())
      for (const Json& child : *c) h.parent[child.get<std::size_t>()] = static_cast<int>(i);
  }
  // The schema check guarantees a forest, so walking up terminates.
  h.world.resize(n);
  std::vector<char> done(n, 0);
  std::function<const Matrix4&(std::size_t)> world = [&](std::size_t i) -> const Matrix4& {
    if (!done[i]) {
      h.world[i] = h.parent[i] < 0
                       ? h.local[i]
                       : multiply(world(static_cast<std::size_t>(h.parent[i])), h.local[i]);
      done[i] = 1;
    }
    return h.world[i];
  };
  for (std::size_t i = 0; i < n; ++i) world(i);
  return h;
}

std::vector<std::size_t> scene_roots(const Json& root, const Hierarchy& h) {
  std::vector<std::size_t> roots;
  const auto scenes = root.find("scenes");
  if (scenes != root.end() && !scenes->empty()) {
    const std::size_t s = root.contains("scene") ? root["scene"].get<std::size_t>() : 0;
    if (const auto nodes = (*scenes)[s].find("nodes"); nodes != (*scenes)[s].end())
      for (const Json& n : *nodes) roots.push_back(n.get<std::size_t>());
    return roots;
  }
  for (std::size_t i = 0; i < h.parent.size(); ++i)
    if (h.parent[i] < 0) roots.push_back(i);
  return roots;
}

// Per-instance transforms of EXT_mesh_gpu_instancing (empty if the node has none).
std::vector<Matrix4> gpu_instances(const SourceDocument& doc, const Json& node,
                                   const std::string& file) {
  std::vector<Matrix4> out;
  const auto ext = node.find("extensions");
  if (ext == node.end()) return out;
  const auto inst = ext->find("EXT_mesh_gpu_instancing");
  if (inst == ext->end() || !inst->contains("attributes") || !(*inst)["attributes"].is_object())
    return out;
  const Json& attrs = (*inst)["attributes"];
  std::vector<double> t, r, s;
  std::size_t count = 0;
  auto load = [&](const char* name, std::vector<double>& v, int comps) {
    const auto it = attrs.find(name);
    if (it == attrs.end() || !it->is_number()) return;
    const auto index = it->get<std::size_t>();
    if (!doc.json.contains("accessors") || index >= doc.json["accessors"].size()) return;
    DecodedAccessor d = decode_accessor(doc, index, file);
    if (d.components != comps) return;
    count = std::max(count, d.count());
    v = std::move(d.values);
  };
  load("TRANSLATION", t, 3);
  load("ROTATION", r, 4);
  load("SCALE", s, 3);
  for (std::size_t i = 0; i < count; ++i) {
    const double zero[3] = {0, 0, 0}, one[3] = {1, 1, 1}, unit[4] = {0, 0, 0, 1};
    const double* ti = t.size() >= (i + 1) * 3 ? &t[i * 3] : zero;
    const double* ri = r.size() >= (i + 1) * 4 ? &r[i * 4] : unit;
    const double* si = s.size() >= (i + 1) * 3 ? &s[i * 3] : one;
    out.push_back(trs_matrix(ti, ri, si));
  }
  return out;
}

void flip_winding(Primitive& p) {
  if (p.face_sizes.empty()) {
    for (std::size_t f = 0; f + 2 < p.indices.size(); f += 3)
      std::swap(p.indices[f + 1], p.indices[f + 2]);
    return;
  }
  std::size_t at = 0;
  for (const std::uint32_t n : p.face_sizes) {
    std::reverse(p.indices.begin() + static_cast<std::ptrdiff_t>(at),
                 p.indices.begin() + static_cast<std::ptrdiff_t>(at + n));
    at += n;
  }
}

bool starts_with(const std::string& s, const char* prefix) {
  return s.rfind(prefix, 0) == 0;
}

}  // namespace

Matrix4 node_local_matrix(const Json& node) {
  if (const auto m = node.find("matrix"); m != node.end()) {
    Matrix4 r{};
    for (std::size_t k = 0; k < 16; ++k) r[k] = (*m)[k].get<double>();
    return r;
  }
  double t[3] = {0, 0, 0}, q[4] = {0, 0, 0, 1}, s[3] = {1, 1, 1};
  if (const auto v = node.find("translation"); v != node.end())
    for (std::size_t k = 0; k < 3; ++k) t[k] = (*v)[k].get<double>();
  if (const auto v = node.find("rotation"); v != node.end())
    for (std::size_t k = 0; k < 4; ++k) q[k] = (*v)[k].get<double>();
  if (const auto v = node.find("scale"); v != node.end())
    for (std::size_t k = 0; k < 3; ++k) s[k] = (*v)[k].get<double>();
  return trs_matrix(t, q, s);
}

}  // namespace detail

std::vector<MeshInstance> mesh_instances(const Scene& scene) {
  using namespace detail;
  std::vector<MeshInstance> out;
  std::vector<char> placed(scene.meshes.size(), 0);
  if (const SourceDocument* source = gltf_document(scene)) {
    const SourceDocument& doc = *source;
    const Json& root = doc.json;
    std::vector<int> scene_mesh;  // JSON mesh -> Scene mesh (-1: gone)
    if (const auto meshes = root.find("meshes"); meshes != root.end())
      scene_mesh.assign(meshes->size(), -1);
    for (std::size_t i = 0; i < scene.meshes.size(); ++i) {
      const int s = scene.meshes[i].source_mesh;
      if (s >= 0 && static_cast<std::size_t>(s) < scene_mesh.size() && scene_mesh[s] < 0)
        scene_mesh[static_cast<std::size_t>(s)] = static_cast<int>(i);
    }
    const Hierarchy h = build_hierarchy(root);
    const std::string file = scene.source_path;
    std::function<void(std::size_t)> visit = [&](std::size_t n) {
      const Json& node = root["nodes"][n];
      if (const auto m = node.find("mesh"); m != node.end()) {
        const int sm = scene_mesh[m->get<std::size_t>()];
        if (sm >= 0) {
          MeshInstance inst;
          inst.mesh = static_cast<std::size_t>(sm);
          inst.node = static_cast<int>(n);
          inst.skin = node.contains("skin") ? node["skin"].get<int>() : -1;
          const std::vector<Matrix4> gpu = gpu_instances(doc, node, file);
          if (gpu.empty()) {
            inst.world = h.world[n];
            out.push_back(inst);
          } else {
            for (const Matrix4& g : gpu) {
              inst.world = multiply(h.world[n], g);
              out.push_back(inst);
            }
          }
          placed[static_cast<std::size_t>(sm)] = 1;
        }
      }
      if (const auto c = node.find("children"); c != node.end())
        for (const Json& child : *c) visit(child.get<std::size_t>());
    };
    for (const std::size_t r : scene_roots(root, h)) visit(r);
    // Meshes created in code have no node yet; the writer gives each one a root node.
    for (std::size_t i = 0; i < scene.meshes.size(); ++i) {
      const int s = scene.meshes[i].source_mesh;
      const bool from_doc = s >= 0 && static_cast<std::size_t>(s) < scene_mesh.size() &&
                            scene_mesh[static_cast<std::size_t>(s)] == static_cast<int>(i);
      if (!from_doc) out.push_back(MeshInstance{.mesh = i});
    }
    return out;
  }
  for (std::size_t i = 0; i < scene.meshes.size(); ++i) out.push_back(MeshInstance{.mesh = i});
  return out;
}

namespace detail {

Scene flatten_instances(const Scene& scene) {
  Scene out;
  out.source_format = scene.source_format;
  out.source_path = scene.source_path;
  out.warnings = scene.warnings;
  Mesh flat;
  flat.name = scene.source_path.empty() ? std::string("scene")
                                        : std::filesystem::path(scene.source_path).stem().string();
  const SourceDocument* doc = gltf_document(scene);
  Hierarchy h;
  if (doc) h = build_hierarchy(doc->json);

  for (const MeshInstance& inst : mesh_instances(scene)) {
    const Mesh& mesh = scene.meshes[inst.mesh];
    std::vector<double> weights = mesh.weights;
    std::vector<Matrix4> joints;  // joint matrices of the instance's skin
    if (doc && inst.node >= 0) {
      const Json& node = doc->json["nodes"][static_cast<std::size_t>(inst.node)];
      if (const auto w = node.find("weights"); w != node.end()) {
        weights.clear();
        for (const Json& v : *w) weights.push_back(v.get<double>());
      }
      if (inst.skin >= 0) {
        const Json& skin = doc->json["skins"][static_cast<std::size_t>(inst.skin)];
        std::vector<double> ibm;
        if (skin.contains("inverseBindMatrices"))
          ibm = decode_accessor(*doc, skin["inverseBindMatrices"].get<std::size_t>(),
                                scene.source_path)
                    .values;
        const Json& list = skin["joints"];
        for (std::size_t j = 0; j < list.size(); ++j) {
          Matrix4 inv = identity_matrix();
          if (ibm.size() >= (j + 1) * 16)
            std::copy_n(ibm.begin() + static_cast<std::ptrdiff_t>(j * 16), 16, inv.begin());
          joints.push_back(multiply(h.world[list[j].get<std::size_t>()], inv));
        }
      }
    }
    const bool mirrored = det3(inst.world) < 0;

    for (const Primitive& src : mesh.primitives) {
      if (!src.is_surface() || !src.find("POSITION")) continue;
      Primitive p = src;
      p.source_primitive = -1;
      p.targets.clear();
      const std::size_t n = p.vertex_count();
      // Default morph weights (the node's, else the mesh's).
      for (std::size_t t = 0; t < src.targets.size() && t < weights.size(); ++t) {
        if (weights[t] == 0) continue;
        for (const AttributeStream& d : src.targets[t].attributes) {
          if (d.name != "POSITION" && d.name != "NORMAL" && d.name != "TANGENT") continue;
          AttributeStream* base = p.find(d.name);
          if (!base) continue;
          const int dc = d.components, bc = base->components;
          for (std::size_t v = 0; v < n; ++v)
            for (int k = 0; k < std::min(dc, std::min(bc, 3)); ++k)
              base->values[v * static_cast<std::size_t>(bc) + static_cast<std::size_t>(k)] +=
                  weights[t] *
                  d.values[v * static_cast<std::size_t>(dc) + static_cast<std::size_t>(k)];
        }
      }
      // Per-vertex transforms: the skin's blended joint matrices, or the node's.
      std::vector<Matrix4> skinned;
      if (!joints.empty() && p.find("JOINTS_0") && p.find("WEIGHTS_0")) {
        skinned.assign(n, Matrix4{});
        std::vector<double> total(n, 0.0);
        for (int set = 0;; ++set) {
          const AttributeStream* js = p.find("JOINTS_" + std::to_string(set));
          const AttributeStream* ws = p.find("WEIGHTS_" + std::to_string(set));
          if (!js || !ws) break;
          for (std::size_t v = 0; v < n; ++v)
            for (int k = 0; k < std::min(js->components, ws->components); ++k) {
              const double w = ws->at(v, k);
              const auto j = static_cast<std::size_t>(js->at(v, k));
              if (w == 0 || j >= joints.size()) continue;
              for (int e = 0; e < 16; ++e) skinned[v][e] += w * joints[j][e];
              total[v] += w;
            }
        }
        for (std::size_t v = 0; v < n; ++v) {
          if (total[v] > 0) {
            for (double& e : skinned[v]) e /= total[v];
          } else {
            skinned[v] = inst.world;
          }
        }
        std::erase_if(p.attributes, [](const AttributeStream& s) {
          return starts_with(s.name, "JOINTS_") || starts_with(s.name, "WEIGHTS_");
        });
      }
      auto matrix_of = [&](std::size_t v) -> const Matrix4& {
        return skinned.empty() ? inst.world : skinned[v];
      };
      for (AttributeStream& s : p.attributes) {
        const auto c = static_cast<std::size_t>(s.components);
        if (s.name == "POSITION" && c == 3) {
          for (std::size_t v = 0; v < n; ++v) transform_point(matrix_of(v), &s.values[v * c]);
        } else if (s.name == "NORMAL" && c == 3) {
          for (std::size_t v = 0; v < n; ++v) transform_normal(matrix_of(v), &s.values[v * c]);
        } else if (s.name == "TANGENT" && c == 4) {
          for (std::size_t v = 0; v < n; ++v) {
            transform_direction(matrix_of(v), &s.values[v * c]);
            normalise3(&s.values[v * c]);
            if (det3(matrix_of(v)) < 0) s.values[v * c + 3] = -s.values[v * c + 3];
          }
        } else {
          continue;
        }
        // Transformed values are no longer on the source's quantisation grid.
        s.component_type = ComponentType::f32;
        s.normalized = false;
      }
      if (skinned.empty() && mirrored) flip_winding(p);
      flat.primitives.push_back(std::move(p));
    }
  }
  out.meshes.push_back(std::move(flat));
  return out;
}

}  // namespace detail
}  // namespace fairmesh
