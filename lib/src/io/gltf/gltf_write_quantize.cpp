// glTF writer: integer POSITION streams for --compress meshopt (gltfpack's default, -vp):
// the positions of a mesh are stored as unsigned 16-bit integers on a grid of
// (2^bits - 1) steps over the mesh's largest extent, and the node that places the mesh
// carries the dequantisation (translation + uniform scale) - KHR_mesh_quantization.
// A mesh whose nodes cannot take a transform (skinned, GPU-instanced, placed by no node)
// keeps float positions with the EXPONENTIAL filter. See gltf_write.cpp.

#include "io/gltf/gltf_writer.hpp"

namespace fairmesh::detail::gltf_writer {

namespace {

// The nodes of the source document that place JSON mesh `jm`.
std::vector<std::size_t> nodes_of(const Json& root, std::size_t jm) {
  std::vector<std::size_t> out;
  if (!root.contains("nodes")) return out;
  const Json& nodes = root["nodes"];
  for (std::size_t n = 0; n < nodes.size(); ++n) {
    const auto it = nodes[n].find("mesh");
    if (it != nodes[n].end() && is_index(*it) && it->get<std::size_t>() == jm) out.push_back(n);
  }
  return out;
}

// A float the reader gets back exactly from the JSON, at or below x.
double float_at_or_below(double x) {
  float f = static_cast<float>(x);
  if (static_cast<double>(f) > x) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  return f;
}

}  // namespace

bool Writer::can_take_dequantization(std::size_t mesh, const std::vector<Slot*>& positions) const {
  std::size_t written = 0;
  for (std::size_t p = 0; p < scene_.meshes[mesh].primitives.size(); ++p)
    written += skipped_[mesh][p] ? 0 : 1;
  if (positions.empty() || positions.size() != written) return false;
  for (const Slot* s : positions)
    if (!s->meshopt || s->unchanged || s->data.type != ComponentType::f32) return false;
  const auto jm = static_cast<std::size_t>(json_mesh_[mesh]);
  const std::size_t doc_meshes = src_.json.contains("meshes") ? src_.json["meshes"].size() : 0;
  if (jm >= doc_meshes) return true;  // placed by a new root node of its own
  const std::vector<std::size_t> nodes = nodes_of(json_, jm);
  if (nodes.empty()) return false;
  for (const std::size_t n : nodes) {
    const Json& node = json_["nodes"][n];
    // A skinned mesh's node transform is ignored; instancing applies to the node's mesh.
    if (node.contains("skin")) return false;
    if (node.contains("extensions") && node["extensions"].contains("EXT_mesh_gpu_instancing"))
      return false;
  }
  return true;
}

Dequantization dequantization_of(const std::vector<Slot*>& positions, int bits) {
  std::array<double, 3> lo{}, hi{};
  lo.fill(std::numeric_limits<double>::infinity());
  hi.fill(-std::numeric_limits<double>::infinity());
  for (const Slot* s : positions) {
    const std::vector<double>& v = *s->data.values;
    for (std::size_t i = 0; i + 2 < v.size(); i += 3)
      for (std::size_t k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], v[i + k]);
        hi[k] = std::max(hi[k], v[i + k]);
      }
  }
  Dequantization d;
  double extent = 0;
  for (std::size_t k = 0; k < 3; ++k) {
    if (!(lo[k] <= hi[k])) lo[k] = hi[k] = 0;  // no vertices
    d.offset[k] = float_at_or_below(lo[k]);
    extent = std::max(extent, hi[k] - d.offset[k]);
  }
  const double levels = std::ldexp(1.0, bits) - 1;
  // The step is a float too (what a reader applies); rounded up so that the largest
  // coordinate stays within the grid.
  double step = extent > 0 ? extent / levels : 1.0;
  float f = static_cast<float>(step);
  if (static_cast<double>(f) < step) f = std::nextafter(f, std::numeric_limits<float>::infinity());
  d.scale = f > 0 && std::isfinite(f) ? f : 1.0;
  return d;
}

void quantize_base(Slot& s, const Dequantization& d) {
  auto q = std::make_shared<std::vector<double>>(s.data.values->size());
  const std::vector<double>& v = *s.data.values;
  for (std::size_t i = 0; i < v.size(); ++i)
    (*q)[i] = std::clamp(std::nearbyint((v[i] - d.offset[i % 3]) / d.scale), 0.0, 65535.0);
  s.data.values = q.get();
  s.data.owned = std::move(q);
  s.data.type = ComponentType::u16;
  s.data.normalized = false;
}

// A morph target's displacements in grid steps: signed 16-bit integers where they fit,
// else floats (both allowed by KHR_mesh_quantization).
void quantize_displacement(Slot& s, const Dequantization& d) {
  auto q = std::make_shared<std::vector<double>>(s.data.values->size());
  const std::vector<double>& v = *s.data.values;
  bool fits = true;
  for (std::size_t i = 0; i < v.size(); ++i) {
    (*q)[i] = v[i] / d.scale;
    fits = fits && std::abs(std::nearbyint((*q)[i])) <= 32767;
  }
  if (fits)
    for (double& x : *q) x = std::nearbyint(x);
  s.data.values = q.get();
  s.data.owned = std::move(q);
  s.data.type = fits ? ComponentType::i16 : ComponentType::f32;
  s.data.normalized = false;
}

void Writer::quantize_positions() {
  doc_nodes_ = json_.contains("nodes") ? json_["nodes"].size() : 0;
  const MeshoptFilterBits& bits = options_.meshopt_filters;
  if (options_.compression != WriteCompression::meshopt || bits.float_positions ||
      bits.position < 1 || bits.position > 16)
    return;
  std::map<std::size_t, std::vector<Slot*>> positions, targets;  // by Scene mesh
  for (Slot& s : slots_) {
    if (s.kind == Slot::Kind::attribute && s.data.semantic == "POSITION")
      positions[s.mesh].push_back(&s);
    if (s.kind == Slot::Kind::target && s.data.semantic == "POSITION")
      targets[s.mesh].push_back(&s);
  }
  for (auto& [mesh, slots] : positions) {
    if (!can_take_dequantization(mesh, slots)) continue;
    const Dequantization d = dequantization_of(slots, bits.position);
    for (Slot* s : slots) quantize_base(*s, d);
    for (Slot* s : targets[mesh]) {
      // Displacements kept from the source are in the old units: written anew.
      s->unchanged = false;
      s->accessor = -1;
      quantize_displacement(*s, d);
    }
    dequantizations_[static_cast<std::size_t>(json_mesh_[mesh])] = d;
  }
}

// Each node that places a quantised mesh gets its dequantisation: a node of the source
// document hands the mesh (and its morph weights, and animations of them) to a new child
// node that carries the transform, so that its own transform, children and animations are
// untouched; a root node made for a new mesh carries it itself.
void Writer::place_dequantization() {
  for (const auto& [jm, d] : dequantizations_) {
    for (const std::size_t n : nodes_of(json_, jm)) {
      const Json translation = {d.offset[0], d.offset[1], d.offset[2]};
      const Json scale = {d.scale, d.scale, d.scale};
      if (n >= doc_nodes_) {
        json_["nodes"][n]["translation"] = translation;
        json_["nodes"][n]["scale"] = scale;
        continue;
      }
      Json child = {{"mesh", jm}, {"translation", translation}, {"scale", scale}};
      Json& node = json_["nodes"][n];
      if (node.contains("weights")) {
        child["weights"] = node["weights"];
        node.erase("weights");
      }
      node.erase("mesh");
      const std::size_t c = json_["nodes"].size();
      if (!json_["nodes"][n].contains("children")) json_["nodes"][n]["children"] = Json::array();
      json_["nodes"][n]["children"].push_back(c);
      json_["nodes"].push_back(std::move(child));
      if (!json_.contains("animations")) continue;
      for (Json& a : json_["animations"])
        for (Json& ch : a["channels"]) {
          Json& t = ch["target"];
          if (t.value("path", "") == "weights" && t.contains("node") && is_index(t["node"]) &&
              t["node"].get<std::size_t>() == n)
            t["node"] = c;
        }
    }
  }
}

}  // namespace fairmesh::detail::gltf_writer
