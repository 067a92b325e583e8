// glTF 2.0 writer. It edits the source document's JSON instead of re-serialising
// a model: everything the Scene does not represent (scenes, nodes, materials,
// animations, skins, extras, unknown extensions, asset metadata) is copied as it
// is. Only mesh primitives' accessor references, accessors, bufferViews and
// buffers change:
//
// * a slot (attribute, indices, morph target attribute) whose data equals the
//   decoded original, in the same format, keeps its accessor untouched;
// * otherwise, if every slot that references that accessor receives the same new
//   data and nothing else (animation, skin, instancing) references it, the
//   accessor is overwritten in place (same index, new bufferView);
// * otherwise a new accessor is appended. Accessor indices are never renumbered.
//
// All bufferViews still referenced are copied into one output buffer; views
// nobody references any more are dropped (unless the document uses an extension
// fairmesh does not know, which might reference views in its own way).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <tuple>

#include "fairmesh/core/error.hpp"
#include "fairmesh/core/version.hpp"
#include "io/gltf/gltf_document.hpp"
#include "io/io_internal.hpp"

namespace fs = std::filesystem;

namespace fairmesh::detail {

Json minimal_document() {
  Json j = Json::object();
  j["asset"] = {{"version", "2.0"}, {"generator", std::string("fairmesh ") + version_string}};
  return j;
}

namespace {

constexpr int target_array_buffer = 34962;
constexpr int target_element_array_buffer = 34963;

// An index value (JSON integer, or a float with an integral value).
bool is_index(const Json& v) {
  if (v.is_number_unsigned() || (v.is_number_integer() && v.get<std::int64_t>() >= 0)) return true;
  if (!v.is_number_float()) return false;
  const double d = v.get<double>();
  return d >= 0 && std::floor(d) == d;
}

bool bits_equal(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

bool starts_with(const std::string& s, const char* p) {
  return s.rfind(p, 0) == 0;
}

bool numbered(const std::string& name, const char* prefix) {
  if (!starts_with(name, prefix)) return false;
  const std::string rest = name.substr(std::strlen(prefix));
  return !rest.empty() &&
         std::all_of(rest.begin(), rest.end(), [](char c) { return c >= '0' && c <= '9'; });
}

bool valid_semantic(const std::string& n) {
  return n == "POSITION" || n == "NORMAL" || n == "TANGENT" || numbered(n, "TEXCOORD_") ||
         numbered(n, "COLOR_") || numbered(n, "JOINTS_") || numbered(n, "WEIGHTS_") ||
         (starts_with(n, "_") && n.size() > 1);
}

/// Data to be stored in one accessor.
struct Payload {
  std::string semantic;  // attribute name; "" for indices
  bool indices = false;
  bool target = false;  // morph target displacement
  int components = 1;
  bool matrix = false;
  ComponentType type = ComponentType::f32;
  bool normalized = false;
  std::shared_ptr<const std::vector<double>> owned;
  const std::vector<double>* values = nullptr;

  [[nodiscard]] std::size_t count() const {
    return values->size() / static_cast<std::size_t>(components);
  }
  [[nodiscard]] bool same(const Payload& o) const {
    return components == o.components && matrix == o.matrix && type == o.type &&
           normalized == o.normalized && bits_equal(*values, *o.values);
  }
};

Payload stream_payload(const AttributeStream& s, bool target) {
  Payload p;
  p.semantic = s.name;
  p.target = target;
  p.components = s.components;
  p.matrix = s.matrix;
  p.type = s.component_type;
  p.normalized = s.normalized && s.component_type != ComponentType::f32 &&
                 s.component_type != ComponentType::u32;
  p.values = &s.values;
  return p;
}

bool same_stream(const AttributeStream& s, const AttributeStream* d) {
  return d && s.components == d->components && s.matrix == d->matrix &&
         s.component_type == d->component_type && s.normalized == d->normalized &&
         bits_equal(s.values, d->values);
}

struct Slot {
  enum class Kind { attribute, indices, target } kind = Kind::attribute;
  std::size_t mesh = 0;  // Scene mesh
  std::size_t prim = 0;  // index in Mesh::primitives
  int target = -1;
  std::string name;
  Payload data;
  int original = -1;  // accessor the source primitive used for this slot
  bool unchanged = false;
  int accessor = -1;  // final accessor index
};

// Triangulates polygon faces (face_sizes) for glTF: quads along the diagonal
// that does not fold, larger polygons by ear clipping in their best-fit plane.
std::vector<std::uint32_t> triangulate(const Primitive& p) {
  if (p.face_sizes.empty()) return p.indices;
  const AttributeStream* pos = p.find("POSITION");
  auto point = [&](std::uint32_t v, int k) { return pos ? pos->at(v, k) : 0.0; };
  std::vector<std::uint32_t> out;
  std::size_t at = 0;
  for (const std::uint32_t n : p.face_sizes) {
    const std::uint32_t* f = p.indices.data() + at;
    at += n;
    if (n < 3) continue;
    if (n == 3 || !pos) {
      for (std::uint32_t k = 1; k + 1 < n; ++k) out.insert(out.end(), {f[0], f[k], f[k + 1]});
      continue;
    }
    double normal[3] = {0, 0, 0};  // Newell's method
    for (std::uint32_t k = 0; k < n; ++k) {
      const std::uint32_t a = f[k], b = f[(k + 1) % n];
      normal[0] += (point(a, 1) - point(b, 1)) * (point(a, 2) + point(b, 2));
      normal[1] += (point(a, 2) - point(b, 2)) * (point(a, 0) + point(b, 0));
      normal[2] += (point(a, 0) - point(b, 0)) * (point(a, 1) + point(b, 1));
    }
    int axis = 0;
    for (int k = 1; k < 3; ++k)
      if (std::fabs(normal[k]) > std::fabs(normal[axis])) axis = k;
    const int u = (axis + 1) % 3, w = (axis + 2) % 3;
    const double sign = normal[axis] < 0 ? -1.0 : 1.0;
    auto cross2 = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
      return sign * ((point(b, u) - point(a, u)) * (point(c, w) - point(a, w)) -
                     (point(b, w) - point(a, w)) * (point(c, u) - point(a, u)));
    };
    std::vector<std::uint32_t> ring(f, f + n);
    while (ring.size() > 3) {
      bool clipped = false;
      const std::size_t m = ring.size();
      for (std::size_t i = 0; i < m && !clipped; ++i) {
        const std::uint32_t a = ring[(i + m - 1) % m], b = ring[i], c = ring[(i + 1) % m];
        if (cross2(a, b, c) <= 0) continue;  // reflex or degenerate corner
        bool inside = false;
        for (std::size_t j = 0; j < m && !inside; ++j) {
          const std::uint32_t q = ring[j];
          if (q == a || q == b || q == c) continue;
          inside = cross2(a, b, q) >= 0 && cross2(b, c, q) >= 0 && cross2(c, a, q) >= 0;
        }
        if (inside) continue;
        out.insert(out.end(), {a, b, c});
        ring.erase(ring.begin() + static_cast<std::ptrdiff_t>(i));
        clipped = true;
      }
      if (!clipped) break;  // degenerate or self-intersecting: fan the rest
    }
    for (std::size_t k = 1; k + 1 < ring.size(); ++k)
      out.insert(out.end(), {ring[0], ring[k], ring[k + 1]});
  }
  return out;
}

ComponentType index_type(const std::vector<double>& v) {
  double max = 0;
  for (const double x : v) max = std::max(max, x);
  // The largest value of each type is the primitive restart value: never used.
  if (max < 255) return ComponentType::u8;
  if (max < 65535) return ComponentType::u16;
  return ComponentType::u32;
}

bool float_allowed(const Payload& p) {
  return !numbered(p.semantic, "JOINTS_") && !p.indices;
}

bool needs_quantization_extension(const Payload& p) {
  if (p.indices || p.type == ComponentType::f32) return false;
  if (p.semantic == "POSITION" || p.semantic == "NORMAL" || p.semantic == "TANGENT") return true;
  if (numbered(p.semantic, "TEXCOORD_"))
    return p.target || !p.normalized ||
           (p.type != ComponentType::u8 && p.type != ComponentType::u16);
  return false;
}

std::string where(const Scene& scene, std::size_t mesh, std::size_t prim) {
  const Mesh& m = scene.meshes[mesh];
  return "mesh " + std::to_string(mesh) + (m.name.empty() ? "" : " '" + m.name + "'") +
         " primitive " + std::to_string(prim);
}

// Checks a payload and settles the component type it is stored with.
void settle_payload(Payload& p, const std::string& file, const std::string& what) {
  const auto comps = p.components;
  const bool ok_comps =
      p.matrix ? (comps == 4 || comps == 9 || comps == 16) : (comps >= 1 && comps <= 4);
  if (!ok_comps || p.values->size() % static_cast<std::size_t>(comps) != 0)
    throw OutputError(file + ": " + what + ": " + std::to_string(p.values->size()) +
                      " values do not form elements of " + std::to_string(comps) + " components");
  auto expect = [&](std::initializer_list<int> allowed) {
    for (const int a : allowed)
      if (a == comps && !p.matrix) return;
    throw OutputError(file + ": " + what + ": " + p.semantic + " cannot have " +
                      std::to_string(comps) + " components");
  };
  if (!p.indices) {
    if (p.semantic == "POSITION" || p.semantic == "NORMAL") expect({3});
    if (p.semantic == "TANGENT")
      expect(p.target ? std::initializer_list<int>{3} : std::initializer_list<int>{4});
    if (numbered(p.semantic, "TEXCOORD_")) expect({2});
    if (numbered(p.semantic, "COLOR_")) expect({3, 4});
    if (numbered(p.semantic, "JOINTS_") || numbered(p.semantic, "WEIGHTS_")) expect({4});
  }
  bool finite = true, integral = true, in_range = true;
  double lo = 0, hi = 0;
  switch (p.type) {
    case ComponentType::i8:
      lo = -128, hi = 127;
      break;
    case ComponentType::u8:
      lo = 0, hi = 255;
      break;
    case ComponentType::i16:
      lo = -32768, hi = 32767;
      break;
    case ComponentType::u16:
      lo = 0, hi = 65535;
      break;
    case ComponentType::u32:
      lo = 0, hi = 4294967295.0;
      break;
    case ComponentType::f32:
      break;
  }
  // In range: what the encoder stores after rounding to the nearest step (a
  // unorm colour at 1 + 1e-12 is 1, not a reason to store floats). Signed
  // normalised values use [-max, max].
  const double step_lo = p.normalized && lo < 0 ? -hi : lo, step_hi = hi;
  const double scale = p.normalized ? hi : 1.0;
  for (const double v : *p.values) {
    if (!std::isfinite(v)) {
      finite = false;
      break;
    }
    if (p.type == ComponentType::f32) continue;
    const double stored = std::nearbyint(v * scale);
    if (!(stored >= step_lo && stored <= step_hi)) in_range = false;
    if (!p.normalized && std::floor(v) != v) integral = false;
  }
  if (!finite)
    throw OutputError(file + ": " + what + ": " + (p.indices ? "indices" : p.semantic) +
                      " holds a non-finite value");
  if (p.indices) return;
  if (p.type == ComponentType::u32 && !numbered(p.semantic, "JOINTS_")) {
    p.type = ComponentType::f32;  // 5125 is for indices only
    return;
  }
  if (numbered(p.semantic, "JOINTS_")) {
    if (p.type != ComponentType::u8 && p.type != ComponentType::u16) {
      p.type = ComponentType::u16;
      lo = 0, hi = 65535, in_range = true;
      for (const double v : *p.values)
        in_range = in_range && v >= lo && v <= hi && std::floor(v) == v;
      p.normalized = false;
    }
    if (!in_range || !integral)
      throw OutputError(file + ": " + what + ": " + p.semantic +
                        " holds values that are not joint indices");
    return;
  }
  // Values the integer type cannot hold would be clamped: store floats instead.
  if (p.type != ComponentType::f32 && !in_range && float_allowed(p)) {
    p.type = ComponentType::f32;
    p.normalized = false;
  }
}

// A byte range of a source view that is still read, and where it goes.
struct Segment {
  std::size_t start = 0, end = 0;  // in the source view
  std::size_t new_start = 0;       // in the output view
};

struct ViewData {
  Bytes bytes;                    // owned data, or
  const Bytes* source = nullptr;  // a range of a source buffer
  std::size_t offset = 0;
  std::size_t length = 0;
  std::size_t align_mod = 0;      // output offset must be congruent to this modulo 4
  bool old = false;               // a view of the source document
  std::vector<Segment> segments;  // compacted source view: the ranges kept
  std::size_t source_buffer = 0;
  Json json;
};

class Writer {
 public:
  Writer(const Scene& scene, const SourceDocument& src, const fs::path& path, FileFormat format,
         const WriteOptions& options)
      : scene_(scene),
        src_(src),
        path_(path),
        file_(display_name(path)),
        format_(format),
        options_(options),
        json_(src.json) {}

  void run();

 private:
  const Scene& scene_;
  const SourceDocument& src_;
  const fs::path path_;
  const std::string file_;
  const FileFormat format_;
  const WriteOptions& options_;
  Json json_;

  // Names from mesh files (OBJ `o`/`usemtl`, PLY comments) may be Latin-1 or
  // other non-UTF-8 bytes: replaced by U+FFFD, glTF JSON must be UTF-8.
  std::string dump_json() const {
    return json_.dump(options_.pretty ? 2 : -1, ' ', false, Json::error_handler_t::replace);
  }

  std::vector<Slot> slots_;
  std::map<std::pair<std::size_t, std::size_t>, Primitive> decoded_;
  std::vector<int> json_mesh_;                 // Scene mesh -> JSON mesh index
  std::vector<bool> rewritten_;                // JSON mesh rewritten from the Scene
  std::vector<std::vector<int>> prim_source_;  // [scene mesh][prim] -> source primitive or -1
  std::vector<std::vector<bool>> topology_kept_;
  std::vector<std::vector<bool>> skipped_;  // empty primitives, not written
  std::vector<ViewData> new_views_;
  std::size_t old_view_count_ = 0;
  std::vector<std::pair<fs::path, const Bytes*>> extra_files_;

  const Primitive& original(std::size_t json_mesh, std::size_t prim) {
    const auto key = std::make_pair(json_mesh, prim);
    auto it = decoded_.find(key);
    if (it == decoded_.end())
      it = decoded_.emplace(key, decode_primitive(src_, json_mesh, prim, src_.path.string())).first;
    return it->second;
  }

  std::size_t add_view(ViewData v) {
    new_views_.push_back(std::move(v));
    return old_view_count_ + new_views_.size() - 1;
  }

  void map_meshes();
  void collect_slots();
  void resolve_accessors();
  void build_meshes();
  void check_morph_users(std::size_t jm, std::size_t count, const std::string& what) const;
  void update_extensions();
  void embed_or_copy_images();
  Bytes layout_buffers();
  void compact_views(std::vector<ViewData>& layout, const std::vector<std::int64_t>& slot);
  void write_files(const Bytes& buffer);
};

void Writer::map_meshes() {
  const std::size_t json_meshes = json_.contains("meshes") ? json_["meshes"].size() : 0;
  rewritten_.assign(json_meshes, false);
  json_mesh_.assign(scene_.meshes.size(), -1);
  prim_source_.resize(scene_.meshes.size());
  topology_kept_.resize(scene_.meshes.size());
  skipped_.resize(scene_.meshes.size());
  std::size_t next = json_meshes;
  for (std::size_t i = 0; i < scene_.meshes.size(); ++i) {
    const Mesh& m = scene_.meshes[i];
    const int s = m.source_mesh;
    const bool from_doc = s >= 0 && static_cast<std::size_t>(s) < json_meshes && !rewritten_[s];
    json_mesh_[i] = from_doc ? s : static_cast<int>(next++);
    if (from_doc) rewritten_[static_cast<std::size_t>(s)] = true;
    prim_source_[i].assign(m.primitives.size(), -1);
    topology_kept_[i].assign(m.primitives.size(), false);
    skipped_[i].assign(m.primitives.size(), false);
    if (!from_doc) continue;
    const std::size_t count = json_["meshes"][s]["primitives"].size();
    std::vector<bool> used(count, false);
    for (std::size_t p = 0; p < m.primitives.size(); ++p) {
      const int sp = m.primitives[p].source_primitive;
      if (sp >= 0 && static_cast<std::size_t>(sp) < count && !used[sp]) {
        used[static_cast<std::size_t>(sp)] = true;
        prim_source_[i][p] = sp;
      }
    }
  }
}

void Writer::collect_slots() {
  for (std::size_t i = 0; i < scene_.meshes.size(); ++i) {
    const Mesh& mesh = scene_.meshes[i];
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      const Primitive& prim = mesh.primitives[p];
      const std::string what = where(scene_, i, p);
      const int sp = prim_source_[i][p];
      const Json* oj = nullptr;
      const Primitive* orig = nullptr;
      if (sp >= 0) {
        const auto jm = static_cast<std::size_t>(json_mesh_[i]);
        oj = &json_["meshes"][jm]["primitives"][static_cast<std::size_t>(sp)];
        orig = &original(jm, static_cast<std::size_t>(sp));
      }
      const std::size_t vertices = prim.attributes.empty() ? 0 : prim.attributes[0].count();
      // Topology: kept as it is (mode and indices untouched) when unchanged.
      const bool kept = orig && prim.face_sizes.empty() && prim.mode == orig->mode &&
                        prim.indices == orig->indices;
      topology_kept_[i][p] = kept;
      std::vector<std::uint32_t> tri;
      if (!kept) tri = prim.is_surface() ? triangulate(prim) : prim.indices;
      // glTF cannot hold an empty primitive (accessors need count >= 1): drop it.
      if (vertices == 0 || (!kept && prim.is_surface() && tri.empty())) {
        skipped_[i][p] = true;
        continue;
      }
      std::set<std::string> names;
      for (const AttributeStream& s : prim.attributes) {
        const std::string name = valid_semantic(s.name) ? s.name : "_" + s.name;
        if (!names.insert(name).second)
          throw OutputError(file_ + ": " + what + ": attribute " + name + " appears twice");
        if (s.count() != vertices)
          throw OutputError(file_ + ": " + what + ": attribute " + name + " has " +
                            std::to_string(s.count()) + " elements but " + prim.attributes[0].name +
                            " has " + std::to_string(vertices));
        Slot slot;
        slot.kind = Slot::Kind::attribute;
        slot.mesh = i;
        slot.prim = p;
        slot.name = name;
        slot.data = stream_payload(s, false);
        slot.data.semantic = name;
        if (oj)
          if (const auto it = (*oj)["attributes"].find(name); it != (*oj)["attributes"].end()) {
            slot.original = it->get<int>();
            slot.unchanged = same_stream(s, orig->find(name));
          }
        slots_.push_back(std::move(slot));
      }
      if (!kept) {
        for (const std::uint32_t v : tri)
          if (v >= vertices)
            throw OutputError(file_ + ": " + what + ": index " + std::to_string(v) +
                              " is out of range (" + std::to_string(vertices) + " vertices)");
        if (prim.is_surface() && tri.size() % 3 != 0)
          throw OutputError(file_ + ": " + what + ": " + std::to_string(tri.size()) +
                            " triangle indices (not a multiple of 3)");
        if (!tri.empty()) {
          Slot slot;
          slot.kind = Slot::Kind::indices;
          slot.mesh = i;
          slot.prim = p;
          auto values = std::make_shared<std::vector<double>>(tri.begin(), tri.end());
          slot.data.indices = true;
          slot.data.components = 1;
          slot.data.type = index_type(*values);
          slot.data.values = values.get();
          slot.data.owned = std::move(values);
          if (oj && oj->contains("indices")) slot.original = (*oj)["indices"].get<int>();
          slots_.push_back(std::move(slot));
        }
      }
      const Json* otargets = oj && oj->contains("targets") ? &(*oj)["targets"] : nullptr;
      for (std::size_t t = 0; t < prim.targets.size(); ++t) {
        std::set<std::string> tnames;
        for (const AttributeStream& s : prim.targets[t].attributes) {
          const std::string name = valid_semantic(s.name) ? s.name : "_" + s.name;
          if (!tnames.insert(name).second)
            throw OutputError(file_ + ": " + what + ": morph target " + std::to_string(t) +
                              " has attribute " + name + " twice");
          if (s.count() != vertices)
            throw OutputError(file_ + ": " + what + ": morph target " + std::to_string(t) + " " +
                              name + " has " + std::to_string(s.count()) + " elements, expected " +
                              std::to_string(vertices));
          Slot slot;
          slot.kind = Slot::Kind::target;
          slot.mesh = i;
          slot.prim = p;
          slot.target = static_cast<int>(t);
          slot.name = name;
          slot.data = stream_payload(s, true);
          slot.data.semantic = name;
          if (otargets && t < otargets->size()) {
            const Json& map = (*otargets)[t];
            if (const auto it = map.find(name); it != map.end()) {
              slot.original = it->get<int>();
              const AttributeStream* d =
                  t < orig->targets.size() ? orig->targets[t].find(name) : nullptr;
              slot.unchanged = same_stream(s, d);
            }
          }
          slots_.push_back(std::move(slot));
        }
      }
    }
  }
  for (Slot& s : slots_) {
    if (!s.unchanged) settle_payload(s.data, file_, where(scene_, s.mesh, s.prim));
    if (s.unchanged) s.accessor = s.original;
  }
}

// Decides, for every changed slot, whether its accessor is overwritten in place
// or a new one is appended, and writes the accessors' data into new views.
void Writer::resolve_accessors() {
  const std::size_t accessor_count = json_.contains("accessors") ? json_["accessors"].size() : 0;
  // References that stay as they are: kept slots, meshes not rewritten, animations,
  // skins, GPU instancing.
  std::vector<int> fixed_refs(accessor_count, 0);
  auto ref = [&](const Json& v) {
    if (is_index(v) && v.get<std::size_t>() < accessor_count) ++fixed_refs[v.get<std::size_t>()];
  };
  for (const Slot& s : slots_)
    if (s.unchanged) ++fixed_refs[static_cast<std::size_t>(s.original)];
  for (std::size_t i = 0; i < scene_.meshes.size(); ++i)
    for (std::size_t p = 0; p < scene_.meshes[i].primitives.size(); ++p)
      if (topology_kept_[i][p] && !skipped_[i][p]) {
        const Json& oj = json_["meshes"][json_mesh_[i]]["primitives"][prim_source_[i][p]];
        if (oj.contains("indices")) ref(oj["indices"]);
      }
  for (std::size_t m = 0; m < rewritten_.size(); ++m) {
    if (rewritten_[m]) continue;
    for (const Json& prim : json_["meshes"][m]["primitives"]) {
      for (const auto& [k, v] : prim["attributes"].items()) ref(v);
      if (prim.contains("indices")) ref(prim["indices"]);
      if (prim.contains("targets"))
        for (const Json& t : prim["targets"])
          for (const auto& [k, v] : t.items()) ref(v);
    }
  }
  if (json_.contains("animations"))
    for (const Json& a : json_["animations"])
      for (const Json& s : a["samplers"]) ref(s["input"]), ref(s["output"]);
  if (json_.contains("skins"))
    for (const Json& s : json_["skins"])
      if (s.contains("inverseBindMatrices")) ref(s["inverseBindMatrices"]);
  if (json_.contains("nodes"))
    for (const Json& n : json_["nodes"])
      if (n.contains("extensions") && n["extensions"].contains("EXT_mesh_gpu_instancing")) {
        const Json& inst = n["extensions"]["EXT_mesh_gpu_instancing"];
        if (inst.is_object() && inst.contains("attributes") && inst["attributes"].is_object())
          for (const auto& [k, v] : inst["attributes"].items()) ref(v);
      }

  // Group changed slots by their original accessor.
  std::map<int, std::vector<std::size_t>> by_original;
  std::vector<std::size_t> fresh;
  for (std::size_t k = 0; k < slots_.size(); ++k) {
    if (slots_[k].unchanged) continue;
    if (slots_[k].original >= 0 && static_cast<std::size_t>(slots_[k].original) < accessor_count)
      by_original[slots_[k].original].push_back(k);
    else
      fresh.push_back(k);
  }
  if (!json_.contains("accessors")) json_["accessors"] = Json::array();
  Json& accessors = json_["accessors"];

  auto store = [&](const Payload& p, Json* existing) -> int {
    const std::size_t csize = component_size(p.type);
    const std::size_t element = element_size(p.components, p.matrix, csize);
    const bool vertex = !p.indices;
    // Vertex attribute elements start on 4-byte boundaries.
    const std::size_t stride = vertex && element % 4 != 0 ? (element + 3) / 4 * 4 : 0;
    // A stage (or a mesh-file input) may hold values no 32-bit float can store:
    // refuse them rather than write Inf and bounds that are not numbers.
    if (p.type == ComponentType::f32)
      for (std::size_t i = 0; i < p.values->size(); ++i)
        if (!(std::fabs((*p.values)[i]) <= std::numeric_limits<float>::max()))
          throw OutputError(
              file_ + ": " + (p.indices ? std::string("indices") : p.semantic) +
              (p.target ? " (morph target)" : "") + ": value " + std::to_string((*p.values)[i]) +
              " at element " +
              std::to_string(i / static_cast<std::size_t>(std::max(p.components, 1))) +
              " is not a finite 32-bit float");
    ViewData view;
    view.bytes = encode_values(*p.values, p.components, p.matrix, p.type, p.normalized, stride);
    view.length = view.bytes.size();
    view.json = Json::object();
    view.json["buffer"] = 0;
    view.json["byteLength"] = view.length;
    if (stride) view.json["byteStride"] = stride;
    view.json["target"] = p.indices ? target_element_array_buffer : target_array_buffer;
    const std::size_t view_index = add_view(std::move(view));
    const bool bounds = p.semantic == "POSITION" || (existing && existing->contains("min"));
    Json a = existing ? *existing : Json::object();
    a.erase("byteOffset");
    a.erase("sparse");
    a["bufferView"] = view_index;
    a["componentType"] = static_cast<int>(p.type);
    if (p.normalized) {
      a["normalized"] = true;
    } else {
      a.erase("normalized");
    }
    a["count"] = p.count();
    a["type"] = type_name(p.components, p.matrix);
    a.erase("min");
    a.erase("max");
    if (bounds && p.count() > 0) {
      std::vector<double> lo, hi;
      raw_bounds(*p.values, p.components, p.type, p.normalized, lo, hi);
      Json jlo = Json::array(), jhi = Json::array();
      for (std::size_t c = 0; c < lo.size(); ++c) {
        if (p.type == ComponentType::f32) {
          jlo.push_back(lo[c]);
          jhi.push_back(hi[c]);
        } else {
          jlo.push_back(static_cast<std::int64_t>(lo[c]));
          jhi.push_back(static_cast<std::int64_t>(hi[c]));
        }
      }
      a["min"] = std::move(jlo);
      a["max"] = std::move(jhi);
    }
    if (existing) {
      *existing = std::move(a);
      return -1;
    }
    accessors.push_back(std::move(a));
    return static_cast<int>(accessors.size() - 1);
  };

  for (auto& [acc, members] : by_original) {
    std::vector<std::vector<std::size_t>> classes;
    for (const std::size_t k : members) {
      bool placed = false;
      for (auto& c : classes)
        if (slots_[c.front()].data.same(slots_[k].data)) {
          c.push_back(k);
          placed = true;
          break;
        }
      if (!placed) classes.push_back({k});
    }
    std::size_t first_new = 0;
    if (fixed_refs[static_cast<std::size_t>(acc)] == 0 && classes.size() == 1) {
      store(slots_[classes[0].front()].data, &accessors[static_cast<std::size_t>(acc)]);
      for (const std::size_t k : classes[0]) slots_[k].accessor = acc;
      first_new = 1;
    }
    for (std::size_t c = first_new; c < classes.size(); ++c) {
      const int index = store(slots_[classes[c].front()].data, nullptr);
      for (const std::size_t k : classes[c]) slots_[k].accessor = index;
    }
  }
  for (const std::size_t k : fresh) slots_[k].accessor = store(slots_[k].data, nullptr);
  if (accessors.empty()) json_.erase("accessors");
}

// The morph target count of document mesh `jm` changed to `count`: the node
// weights and "weights" animation channels sized for the old count would be
// invalid, so they are refused (the caller must update or drop them).
void Writer::check_morph_users(std::size_t jm, std::size_t count, const std::string& what) const {
  if (!json_.contains("nodes")) return;
  const Json& nodes = json_["nodes"];
  std::vector<bool> uses(nodes.size(), false);
  for (std::size_t n = 0; n < nodes.size(); ++n) {
    const Json& node = nodes[n];
    if (!node.contains("mesh") || !is_index(node["mesh"]) || node["mesh"].get<std::size_t>() != jm)
      continue;
    uses[n] = true;
    if (node.contains("weights") && node["weights"].is_array() && node["weights"].size() != count)
      throw OutputError(file_ + ": " + what + " now has " + std::to_string(count) +
                        " morph targets but node " + std::to_string(n) + " has " +
                        std::to_string(node["weights"].size()) + " weights for it");
  }
  if (!json_.contains("animations")) return;
  for (std::size_t a = 0; a < json_["animations"].size(); ++a)
    for (const Json& c : json_["animations"][a].value("channels", Json::array())) {
      if (!c.contains("target") || !c["target"].is_object()) continue;
      const Json& t = c["target"];
      if (t.value("path", "") == "weights" && t.contains("node") && is_index(t["node"]) &&
          t["node"].get<std::size_t>() < uses.size() && uses[t["node"].get<std::size_t>()])
        throw OutputError(file_ + ": " + what + " now has " + std::to_string(count) +
                          " morph targets but animation " + std::to_string(a) +
                          " animates the weights of node " +
                          std::to_string(t["node"].get<std::size_t>()) + " for the old count");
    }
}

void Writer::build_meshes() {
  if (!json_.contains("meshes") && !scene_.meshes.empty()) json_["meshes"] = Json::array();
  // Slots by (mesh, prim), in order.
  std::map<std::pair<std::size_t, std::size_t>, std::vector<const Slot*>> by_prim;
  for (const Slot& s : slots_) by_prim[{s.mesh, s.prim}].push_back(&s);
  const std::size_t material_count = json_.contains("materials") ? json_["materials"].size() : 0;
  std::vector<std::size_t> new_meshes;

  for (std::size_t i = 0; i < scene_.meshes.size(); ++i) {
    const Mesh& mesh = scene_.meshes[i];
    const auto jm = static_cast<std::size_t>(json_mesh_[i]);
    const bool from_doc = jm < json_["meshes"].size();
    Json jmesh = from_doc ? json_["meshes"][jm] : Json::object();
    Json prims = Json::array();
    std::size_t target_count = 0;
    const std::string mesh_what =
        "mesh " + std::to_string(i) + (mesh.name.empty() ? "" : " '" + mesh.name + "'");
    // glTF: every primitive of a mesh has the same number of morph targets, and
    // the mesh's (and its nodes') weights have one value per target.
    const std::size_t doc_targets =
        from_doc && !jmesh["primitives"].empty() && jmesh["primitives"][0].contains("targets")
            ? jmesh["primitives"][0]["targets"].size()
            : 0;
    std::ptrdiff_t first_written = -1;
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      if (skipped_[i][p]) continue;
      const Primitive& prim = mesh.primitives[p];
      if (first_written < 0) {
        first_written = static_cast<std::ptrdiff_t>(p);
      } else if (const Primitive& f = mesh.primitives[static_cast<std::size_t>(first_written)];
                 f.targets.size() != prim.targets.size()) {
        throw OutputError(file_ + ": " + mesh_what + ": primitive " + std::to_string(p) + " has " +
                          std::to_string(prim.targets.size()) + " morph targets but primitive " +
                          std::to_string(first_written) + " has " +
                          std::to_string(f.targets.size()) +
                          " (glTF needs the same number in every primitive of a mesh)");
      }
      const int sp = prim_source_[i][p];
      Json jp = sp >= 0 ? jmesh["primitives"][static_cast<std::size_t>(sp)] : Json::object();
      const Json original = jp;
      Json attributes = Json::object();
      Json targets = Json::array();
      for (std::size_t t = 0; t < prim.targets.size(); ++t) targets.push_back(Json::object());
      bool all_kept = topology_kept_[i][p];
      bool indices_written = false;
      for (const Slot* s : by_prim[{i, p}]) {
        all_kept = all_kept && s->unchanged;
        switch (s->kind) {
          case Slot::Kind::attribute:
            attributes[s->name] = s->accessor;
            break;
          case Slot::Kind::target:
            targets[static_cast<std::size_t>(s->target)][s->name] = s->accessor;
            break;
          case Slot::Kind::indices:
            jp["indices"] = s->accessor;
            indices_written = true;
            break;
        }
      }
      jp["attributes"] = std::move(attributes);
      if (!topology_kept_[i][p]) {
        if (!indices_written) jp.erase("indices");
        const int mode = prim.is_surface() ? 4 : static_cast<int>(prim.mode);
        if (mode != 4 || jp.contains("mode")) jp["mode"] = mode;
      }
      if (prim.targets.empty()) {
        jp.erase("targets");
      } else {
        jp["targets"] = std::move(targets);
      }
      target_count = std::max(target_count, prim.targets.size());
      if (prim.material >= 0 && static_cast<std::size_t>(prim.material) < material_count) {
        jp["material"] = prim.material;
      } else {
        jp.erase("material");
      }
      // Compressed copies would be stale once anything changed.
      if (!all_kept || original.value("attributes", Json::object()) != jp["attributes"]) {
        if (jp.contains("extensions") && jp["extensions"].is_object()) {
          jp["extensions"].erase("KHR_draco_mesh_compression");
          if (jp["extensions"].empty()) jp.erase("extensions");
        }
      }
      prims.push_back(std::move(jp));
    }
    if (prims.empty())
      throw OutputError(file_ + ": " + mesh_what +
                        " has no vertices or faces (a glTF mesh needs a non-empty primitive)");
    if (!mesh.weights.empty() && mesh.weights.size() != target_count)
      throw OutputError(file_ + ": " + mesh_what + ": " + std::to_string(mesh.weights.size()) +
                        " morph weights for " + std::to_string(target_count) + " morph targets");
    if (from_doc && target_count != doc_targets) check_morph_users(jm, target_count, mesh_what);
    jmesh["primitives"] = std::move(prims);
    if (!mesh.name.empty()) {
      jmesh["name"] = mesh.name;
    } else {
      jmesh.erase("name");
    }
    if (!mesh.weights.empty()) {
      Json w = Json::array();
      for (const double v : mesh.weights) w.push_back(v);
      if (!from_doc || !jmesh.contains("weights") || jmesh["weights"] != w) jmesh["weights"] = w;
    } else {
      jmesh.erase("weights");
    }
    // Target names live in mesh.extras.targetNames.
    std::vector<std::string> names(target_count);
    bool any_name = false;
    for (const Primitive& prim : mesh.primitives)
      for (std::size_t t = 0; t < prim.targets.size(); ++t)
        if (names[t].empty() && !prim.targets[t].name.empty()) {
          names[t] = prim.targets[t].name;
          any_name = true;
        }
    if (any_name) {
      if (!jmesh.contains("extras")) jmesh["extras"] = Json::object();
      if (jmesh["extras"].is_object()) {
        Json list = Json::array();
        for (const std::string& n : names) list.push_back(n);
        if (!jmesh["extras"].contains("targetNames") || jmesh["extras"]["targetNames"] != list)
          jmesh["extras"]["targetNames"] = std::move(list);
      }
    }
    if (from_doc) {
      json_["meshes"][jm] = std::move(jmesh);
    } else {
      json_["meshes"].push_back(std::move(jmesh));
      new_meshes.push_back(json_["meshes"].size() - 1);
    }
  }
  // New meshes are placed by new root nodes of the default scene.
  if (!new_meshes.empty()) {
    if (!json_.contains("nodes")) json_["nodes"] = Json::array();
    if (!json_.contains("scenes") || json_["scenes"].empty()) {
      json_["scenes"] = Json::array({Json::object()});
      json_["scene"] = 0;
    }
    const std::size_t s = json_.contains("scene") ? json_["scene"].get<std::size_t>() : 0;
    Json& scene = json_["scenes"][s];
    if (!scene.contains("nodes")) scene["nodes"] = Json::array();
    for (const std::size_t m : new_meshes) {
      Json node = Json::object();
      const Json& jm = json_["meshes"][m];
      if (jm.contains("name")) node["name"] = jm["name"];
      node["mesh"] = m;
      json_["nodes"].push_back(std::move(node));
      scene["nodes"].push_back(json_["nodes"].size() - 1);
    }
  }
}

void erase_string(Json& root, const char* key, const std::string& value) {
  if (!root.contains(key)) return;
  Json& arr = root[key];
  Json out = Json::array();
  for (const Json& v : arr)
    if (!(v.is_string() && v.get<std::string>() == value)) out.push_back(v);
  if (out.empty()) {
    root.erase(key);
  } else {
    arr = std::move(out);
  }
}

void add_string(Json& root, const char* key, const std::string& value) {
  if (!root.contains(key)) root[key] = Json::array();
  for (const Json& v : root[key])
    if (v.is_string() && v.get<std::string>() == value) return;
  root[key].push_back(value);
}

void Writer::update_extensions() {
  // Draco: declared only while some primitive still carries it.
  bool draco = false;
  if (json_.contains("meshes"))
    for (const Json& m : json_["meshes"])
      for (const Json& p : m["primitives"])
        draco = draco || (p.contains("extensions") && p["extensions"].is_object() &&
                          p["extensions"].contains("KHR_draco_mesh_compression"));
  if (!draco) {
    erase_string(json_, "extensionsUsed", "KHR_draco_mesh_compression");
    erase_string(json_, "extensionsRequired", "KHR_draco_mesh_compression");
  }
  // meshopt: the fallback (uncompressed) data is what we read and write.
  if (json_.contains("bufferViews"))
    for (Json& v : json_["bufferViews"])
      if (v.contains("extensions") && v["extensions"].is_object()) {
        v["extensions"].erase("EXT_meshopt_compression");
        if (v["extensions"].empty()) v.erase("extensions");
      }
  erase_string(json_, "extensionsUsed", "EXT_meshopt_compression");
  // Quantised attributes need KHR_mesh_quantization.
  for (const Slot& s : slots_)
    if (!s.unchanged && needs_quantization_extension(s.data)) {
      add_string(json_, "extensionsUsed", "KHR_mesh_quantization");
      add_string(json_, "extensionsRequired", "KHR_mesh_quantization");
      break;
    }
}

std::string mime_from_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".webp") return "image/webp";
  if (ext == ".ktx2") return "image/ktx2";
  if (ext == ".dds") return "image/vnd-ms.dds";
  return {};
}

bool same_file_content(const fs::path& p, const Bytes& bytes) {
  std::error_code ec;
  if (!fs::is_regular_file(p, ec) || fs::file_size(p, ec) != bytes.size()) return false;
  std::ifstream in(p, std::ios::binary);
  Bytes have(bytes.size());
  in.read(reinterpret_cast<char*>(have.data()), static_cast<std::streamsize>(have.size()));
  return in && have == bytes;
}

void Writer::embed_or_copy_images() {
  if (!json_.contains("images")) return;
  Json& images = json_["images"];
  std::error_code ec;
  const fs::path out_dir = fs::absolute(path_, ec).parent_path();
  const bool same_dir = !src_.base_dir.empty() && fs::equivalent(out_dir, src_.base_dir, ec);
  std::map<std::string, std::string> copied;  // source path -> output relative path
  std::set<std::string> taken = {path_.filename().string(), path_.stem().string() + ".bin"};
  for (std::size_t i = 0; i < images.size() && i < src_.images.size(); ++i) {
    const SourceImage& im = src_.images[i];
    if (!im.has_uri || !im.bytes) continue;  // bufferView images, missing files
    Json& j = images[i];
    if (format_ == FileFormat::glb) {
      std::string mime = j.value("mimeType", std::string());
      if (mime.empty()) mime = im.mime_type;
      if (mime.empty()) mime = sniff_image_mime(*im.bytes);
      if (mime.empty() && !im.data_uri) mime = mime_from_extension(im.path);
      if (mime.empty()) continue;  // cannot embed without a media type: keep the URI
      ViewData view;
      view.source = &*im.bytes;
      view.offset = 0;
      view.length = im.bytes->size();
      view.json = Json::object();
      view.json["buffer"] = 0;
      view.json["byteLength"] = view.length;
      const std::size_t index = add_view(std::move(view));
      j.erase("uri");
      j["bufferView"] = index;
      j["mimeType"] = mime;
      continue;
    }
    if (im.data_uri || same_dir) continue;  // still resolvable as it is
    // Keep the relative layout below the output folder; flatten anything that
    // would escape it.
    fs::path rel = fs::path(im.path).lexically_normal();
    bool escapes = rel.is_absolute() || rel.empty();
    for (const auto& part : rel) escapes = escapes || part == "..";
    if (escapes) rel = rel.filename();
    const std::string key = (src_.base_dir / fs::path(im.path)).lexically_normal().string();
    std::string dest;
    if (const auto it = copied.find(key); it != copied.end()) {
      dest = it->second;
    } else {
      fs::path candidate = rel;
      for (int n = 1;; ++n) {
        const fs::path target = out_dir / candidate;
        const bool free = !taken.count(candidate.generic_string()) &&
                          (!fs::exists(target, ec) || same_file_content(target, *im.bytes));
        if (free) break;
        candidate = rel.parent_path() / fs::path(rel.stem().string() + "_" + std::to_string(n) +
                                                 rel.extension().string());
      }
      dest = candidate.generic_string();
      taken.insert(dest);
      copied[key] = dest;
      const fs::path target = out_dir / candidate;
      if (!same_file_content(target, *im.bytes)) extra_files_.emplace_back(target, &*im.bytes);
    }
    if (dest != im.path) j["uri"] = percent_encode_path(dest);
  }
}

// Walks the JSON (application extras excluded) calling f on every "bufferView" value.
void for_each_view_ref(Json& j, const std::function<void(Json&)>& f) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (it.key() == "extras") continue;
      if (it.key() == "bufferView" && is_index(it.value())) {
        f(it.value());
      } else {
        for_each_view_ref(it.value(), f);
      }
    }
  } else if (j.is_array()) {
    for (Json& e : j) for_each_view_ref(e, f);
  }
}

bool all_extensions_known(const Json& root) {
  if (!root.contains("extensionsUsed")) return true;
  static const char* prefixes[] = {"KHR_materials_", "KHR_texture_", "EXT_texture_"};
  static const std::set<std::string> names = {
      "KHR_mesh_quantization", "KHR_lights_punctual",        "KHR_xmp_json_ld",
      "KHR_animation_pointer", "KHR_draco_mesh_compression", "EXT_mesh_gpu_instancing",
      "MSFT_texture_dds",      "KHR_node_visibility",        "MSFT_lod",
      "KHR_materials_variants"};
  for (const Json& e : root["extensionsUsed"]) {
    const std::string n = e.get<std::string>();
    bool known = names.count(n) != 0;
    for (const char* p : prefixes) known = known || n.rfind(p, 0) == 0;
    if (!known) return false;
  }
  return true;
}

// Views read only by accessors lose the byte ranges no accessor reads any more
// (positions rewritten out of a view they shared with normals, say); the
// accessors' byteOffsets follow. Offsets keep their value modulo 4, so
// alignment is unchanged. Views referenced by anything else are kept whole.
void Writer::compact_views(std::vector<ViewData>& layout, const std::vector<std::int64_t>& slot) {
  if (!json_.contains("accessors")) return;
  std::vector<char> pinned(old_view_count_, 0);
  auto pin = [&](Json& v) {
    const auto k = v.get<std::size_t>();
    if (k < pinned.size()) pinned[k] = 1;
  };
  for (auto it = json_.begin(); it != json_.end(); ++it)
    if (it.key() != "accessors") for_each_view_ref(it.value(), pin);
  struct Use {
    std::size_t start, end;
    Json* holder;  // the object whose byteOffset locates the range
  };
  std::vector<std::vector<Use>> uses(old_view_count_);
  Json& views = json_["bufferViews"];
  for (Json& a : json_["accessors"]) {
    if (a.contains("extensions")) for_each_view_ref(a["extensions"], pin);
    const std::string type = a["type"].get<std::string>();
    const auto csize = component_size(static_cast<ComponentType>(a["componentType"].get<int>()));
    const std::size_t elem = element_size(type_components(type), type.rfind("MAT", 0) == 0, csize);
    const auto count = static_cast<std::size_t>(a["count"].get<double>());
    auto use = [&](Json& holder, std::size_t bytes_per, std::size_t n, bool strided) {
      if (!holder.contains("bufferView")) return;
      const auto k = holder["bufferView"].get<std::size_t>();
      if (k >= old_view_count_) return;
      const auto off = static_cast<std::size_t>(holder.value("byteOffset", 0.0));
      std::size_t stride = bytes_per;
      if (strided && views[k].contains("byteStride"))
        stride = static_cast<std::size_t>(views[k]["byteStride"].get<double>());
      const std::size_t end = n == 0 ? off : off + stride * (n - 1) + bytes_per;
      uses[k].push_back({off, end, &holder});
    };
    use(a, elem, count, true);
    if (a.contains("sparse")) {
      Json& sp = a["sparse"];
      const auto n = static_cast<std::size_t>(sp["count"].get<double>());
      const auto isize =
          component_size(static_cast<ComponentType>(sp["indices"]["componentType"].get<int>()));
      use(sp["indices"], isize, n, false);
      use(sp["values"], elem, n, false);
    }
  }
  for (std::size_t k = 0; k < old_view_count_; ++k) {
    if (pinned[k] || slot[k] < 0 || uses[k].empty()) continue;
    ViewData& d = layout[static_cast<std::size_t>(slot[k])];
    std::vector<Use>& u = uses[k];
    std::sort(u.begin(), u.end(), [](const Use& a, const Use& b) { return a.start < b.start; });
    std::vector<Segment> segs;
    for (const Use& x : u) {
      if (!segs.empty() && x.start <= segs.back().end) {
        segs.back().end = std::max(segs.back().end, x.end);
      } else {
        segs.push_back({x.start, x.end, 0});
      }
    }
    if (segs.size() == 1 && segs[0].start == 0 && segs[0].end >= d.length) continue;
    std::size_t pos = 0;
    for (Segment& g : segs) {
      g.new_start = pos + (g.start % 4 + 4 - pos % 4) % 4;
      pos = g.new_start + (g.end - g.start);
    }
    for (const Use& x : u) {
      const Segment& g = *std::find_if(segs.begin(), segs.end(), [&](const Segment& s) {
        return x.start >= s.start && x.start < std::max(s.end, s.start + 1);
      });
      const std::size_t moved = x.start - g.start + g.new_start;
      if (moved != 0 || x.holder->contains("byteOffset")) (*x.holder)["byteOffset"] = moved;
    }
    d.segments = std::move(segs);
    d.length = pos;
  }
}

Bytes Writer::layout_buffers() {
  Json empty_views = Json::array();
  Json& views = json_.contains("bufferViews") ? json_["bufferViews"] : empty_views;
  // Which views are still referenced.
  std::vector<char> used(old_view_count_ + new_views_.size(), 0);
  for_each_view_ref(json_, [&](Json& v) {
    const auto k = v.get<std::size_t>();
    if (k < used.size()) used[k] = 1;
  });
  const bool drop_unused = all_extensions_known(json_);
  std::vector<ViewData> layout;
  std::vector<std::int64_t> remap(used.size(), -1);
  for (std::size_t k = 0; k < old_view_count_; ++k) {
    if (!used[k] && drop_unused) continue;
    const Json& v = views[k];
    ViewData d;
    const auto buffer = v["buffer"].get<std::size_t>();
    d.source = &src_.buffers[buffer];
    d.old = true;
    d.source_buffer = buffer;
    d.offset = static_cast<std::size_t>(v.value("byteOffset", 0.0));
    d.length = static_cast<std::size_t>(v["byteLength"].get<double>());
    // Same offset modulo 4 as before: accessors keep their alignment.
    d.align_mod = d.offset % 4;
    d.json = v;
    remap[k] = static_cast<std::int64_t>(layout.size());
    layout.push_back(std::move(d));
  }
  if (drop_unused) compact_views(layout, remap);
  for (std::size_t k = 0; k < new_views_.size(); ++k) {
    remap[old_view_count_ + k] = static_cast<std::int64_t>(layout.size());
    layout.push_back(std::move(new_views_[k]));
  }
  for_each_view_ref(json_, [&](Json& v) {
    const auto k = v.get<std::size_t>();
    if (k < remap.size() && remap[k] >= 0) v = remap[k];
  });

  // Old views keep their relative order in their source buffer (an unchanged
  // single-buffer document gets its buffer back byte for byte); new views follow.
  std::vector<std::size_t> order(layout.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  auto rank = [&](std::size_t k) {
    const ViewData& d = layout[k];
    return std::make_tuple(d.old ? 0 : 1, d.source_buffer, d.old ? d.offset : k);
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return rank(a) < rank(b); });
  std::size_t total = 0;
  std::vector<std::size_t> at(layout.size(), 0);
  for (const std::size_t k : order) {
    total = (total + 3) / 4 * 4 + layout[k].align_mod;
    at[k] = total;
    total += layout[k].length;
  }
  Bytes buffer(total, 0);
  for (const std::size_t k : order) {
    const ViewData& d = layout[k];
    if (!d.segments.empty()) {
      for (const Segment& g : d.segments)
        std::memcpy(buffer.data() + at[k] + g.new_start, d.source->data() + d.offset + g.start,
                    g.end - g.start);
      continue;
    }
    const std::uint8_t* from = d.source ? d.source->data() + d.offset : d.bytes.data();
    if (d.length) std::memcpy(buffer.data() + at[k], from, d.length);
  }
  Json out_views = Json::array();
  for (std::size_t k = 0; k < layout.size(); ++k) {
    Json v = std::move(layout[k].json);
    v["buffer"] = 0;
    if (at[k] != 0 || v.contains("byteOffset")) v["byteOffset"] = at[k];
    v["byteLength"] = layout[k].length;
    out_views.push_back(std::move(v));
  }
  if (out_views.empty()) {
    json_.erase("bufferViews");
    json_.erase("buffers");
    return buffer;
  }
  json_["bufferViews"] = std::move(out_views);
  Json b = Json::object();
  if (json_.contains("buffers") && !json_["buffers"].empty()) {
    const Json& old = json_["buffers"][0];
    if (old.contains("name")) b["name"] = old["name"];
    if (old.contains("extras")) b["extras"] = old["extras"];
  }
  b["byteLength"] = buffer.size();
  json_["buffers"] = Json::array({std::move(b)});
  return buffer;
}

using Span = std::pair<const std::uint8_t*, std::size_t>;

void write_spans(const fs::path& tmp, const std::vector<Span>& spans, const std::string& file) {
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  if (!out) throw OutputError(file + ": cannot open '" + tmp.string() + "' for writing");
  for (const auto& [data, size] : spans)
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) throw OutputError(file + ": write error (disk full?)");
}

void Writer::write_files(const Bytes& buffer) {
  // Every file as a list of byte ranges; the main file comes first and is renamed last.
  struct File {
    fs::path path;
    std::vector<Span> spans;
  };
  std::vector<File> files;
  std::string text;
  std::array<std::uint32_t, 5> header{};
  std::array<std::uint32_t, 2> bin_header{};
  static const std::uint8_t zeros[4] = {0, 0, 0, 0};
  auto bytes_of = [](const auto& a) {
    return Span{reinterpret_cast<const std::uint8_t*>(a.data()), a.size() * sizeof(a[0])};
  };
  if (format_ == FileFormat::glb) {
    if (!buffer.empty()) json_["buffers"][0].erase("uri");
    text = dump_json();
    while (text.size() % 4 != 0) text += ' ';  // the JSON chunk is padded with spaces
    const std::size_t bin_padded = (buffer.size() + 3) / 4 * 4;
    const std::size_t total = 12 + 8 + text.size() + (buffer.empty() ? 0 : 8 + bin_padded);
    if (total > 0xFFFFFFFFull)
      throw OutputError(file_ + ": the GLB would be " + std::to_string(total) +
                        " bytes, more than the format's 4 GiB limit (write .gltf instead)");
    header = {0x46546C67, 2, static_cast<std::uint32_t>(total),
              static_cast<std::uint32_t>(text.size()), 0x4E4F534A};
    File f{path_, {bytes_of(header), bytes_of(text)}};
    if (!buffer.empty()) {
      bin_header = {static_cast<std::uint32_t>(bin_padded), 0x004E4942};
      f.spans.push_back(bytes_of(bin_header));
      f.spans.push_back(bytes_of(buffer));
      f.spans.push_back({zeros, bin_padded - buffer.size()});  // BIN is padded with zeros
    }
    files.push_back(std::move(f));
  } else {
    fs::path bin_path = path_;
    bin_path.replace_extension(".bin");
    if (!buffer.empty()) {
      if (options_.embed_buffers) {
        json_["buffers"][0]["uri"] =
            "data:application/octet-stream;base64," + base64_encode(buffer.data(), buffer.size());
      } else {
        json_["buffers"][0]["uri"] = percent_encode_path(bin_path.filename().string());
      }
    }
    text = dump_json();
    if (options_.pretty) text += '\n';
    files.push_back({path_, {bytes_of(text)}});
    if (!buffer.empty() && !options_.embed_buffers) files.push_back({bin_path, {bytes_of(buffer)}});
  }
  for (const auto& [p, bytes] : extra_files_) files.push_back({p, {bytes_of(*bytes)}});

  // Image copies may go to subfolders of the output folder (never the folder itself).
  std::error_code ec;
  const fs::path out_dir = fs::absolute(path_, ec).parent_path();
  if (!fs::is_directory(out_dir, ec))
    throw OutputError(file_ + ": output folder '" + out_dir.string() + "' does not exist");
  for (const auto& [p, bytes] : extra_files_) {
    fs::create_directories(p.parent_path(), ec);
    if (ec)
      throw OutputError(file_ + ": cannot create folder '" + p.parent_path().string() + "' (" +
                        ec.message() + ")");
  }
  // Nested atomic writes: all temporary files are complete before any rename.
  std::vector<fs::path> tmps(files.size());
  std::function<void(std::size_t)> level = [&](std::size_t i) {
    if (i == files.size()) {
      for (std::size_t k = 0; k < files.size(); ++k)
        write_spans(tmps[k], files[k].spans, files[k].path.string());
      return;
    }
    write_atomically(files[i].path, [&](const fs::path& tmp) {
      tmps[i] = tmp;
      level(i + 1);
    });
  };
  level(0);
}

void Writer::run() {
  old_view_count_ = json_.contains("bufferViews") ? json_["bufferViews"].size() : 0;
  map_meshes();
  collect_slots();
  resolve_accessors();
  build_meshes();
  update_extensions();
  embed_or_copy_images();
  const Bytes buffer = layout_buffers();
  write_files(buffer);
}

}  // namespace

void write_gltf(const Scene& scene, const fs::path& path, FileFormat format,
                const WriteOptions& options) {
  if (const SourceDocument* doc = gltf_document(scene)) {
    Writer(scene, *doc, path, format, options).run();
    return;
  }
  SourceDocument empty;
  empty.json = minimal_document();
  Writer(scene, empty, path, format, options).run();
}

}  // namespace fairmesh::detail
