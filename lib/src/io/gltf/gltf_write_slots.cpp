// glTF writer: the streams' payloads and which accessor each slot of each primitive gets
// (kept, overwritten in place, or appended); see gltf_write.cpp.

#include "io/gltf/gltf_writer.hpp"

#include "geometry/polygon.hpp"

namespace fairmesh::detail::gltf_writer {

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
    const Eigen::Vector3d normal = detail::newell_normal(n, [&](std::uint32_t k) {
      return Eigen::Vector3d(point(f[k], 0), point(f[k], 1), point(f[k], 2));
    });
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

bool same_geometry(const Primitive& p, const Primitive& o) {
  if (p.attributes.size() != o.attributes.size() || p.targets.size() != o.targets.size())
    return false;
  for (const AttributeStream& s : p.attributes)
    if (!same_stream(s, o.find(s.name))) return false;
  for (std::size_t t = 0; t < p.targets.size(); ++t) {
    if (p.targets[t].attributes.size() != o.targets[t].attributes.size()) return false;
    for (const AttributeStream& s : p.targets[t].attributes)
      if (!same_stream(s, o.targets[t].find(s.name))) return false;
  }
  return true;
}

// The compression each primitive is written with: what it came with (keep) or the
// one asked for. Draco holds triangle lists; a primitive with morph targets is
// encoded with the sequential method, which keeps the vertex order that its
// uncompressed target accessors follow (encode_draco_primitive).
void Writer::plan_compression() {
  compression_.resize(scene_.meshes.size());
  draco_kept_.resize(scene_.meshes.size());
  for (std::size_t i = 0; i < scene_.meshes.size(); ++i) {
    const Mesh& mesh = scene_.meshes[i];
    compression_[i].assign(mesh.primitives.size(), GeometryCompression::none);
    draco_kept_[i].assign(mesh.primitives.size(), false);
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      const Primitive& prim = mesh.primitives[p];
      GeometryCompression c = GeometryCompression::none;
      if (const int sp = prim_source_[i][p]; sp >= 0 && src_.json.contains("meshes")) {
        const Json& prims =
            src_.json["meshes"][static_cast<std::size_t>(json_mesh_[i])]["primitives"];
        c = primitive_compression(src_, prims[static_cast<std::size_t>(sp)]);
      }
      switch (options_.compression) {
        case WriteCompression::keep:
          break;
        case WriteCompression::none:
          c = GeometryCompression::none;
          break;
        case WriteCompression::draco:
          c = GeometryCompression::draco;
          break;
        case WriteCompression::meshopt:
          c = GeometryCompression::meshopt;
          break;
      }
      if (c == GeometryCompression::draco && !prim.is_surface()) c = GeometryCompression::none;
      compression_[i][p] = c;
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
      bool kept = orig && prim.face_sizes.empty() && prim.mode == orig->mode &&
                  prim.indices == orig->indices;
      // A source Draco stream is copied only when it is written as Draco and nothing
      // changed; otherwise every stream of the primitive is written anew.
      const bool draco_source = oj && has_draco(*oj);
      if (draco_source) {
        draco_kept_[i][p] =
            compression_[i][p] == GeometryCompression::draco && kept && same_geometry(prim, *orig);
        kept = kept && draco_kept_[i][p];
      }
      const bool rewrite = draco_source && !draco_kept_[i][p];
      const bool meshopt = compression_[i][p] == GeometryCompression::meshopt;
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
        slot.meshopt = meshopt;
        if (oj)
          if (const auto it = (*oj)["attributes"].find(name); it != (*oj)["attributes"].end()) {
            slot.original = it->get<int>();
            slot.unchanged = !rewrite && same_stream(s, orig->find(name)) && !refilter(slot);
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
          slot.meshopt = meshopt;
          // meshopt's index codecs take 2- or 4-byte indices.
          if (meshopt && slot.data.type == ComponentType::u8) slot.data.type = ComponentType::u16;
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
          slot.meshopt = meshopt;
          if (otargets && t < otargets->size()) {
            const Json& map = (*otargets)[t];
            if (const auto it = map.find(name); it != map.end()) {
              slot.original = it->get<int>();
              const AttributeStream* d =
                  t < orig->targets.size() ? orig->targets[t].find(name) : nullptr;
              slot.unchanged = same_stream(s, d);  // Draco leaves targets uncompressed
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

MeshoptFilter filter_kind(const Payload& p, const MeshoptFilterBits& bits) {
  if (p.indices || p.target || p.matrix) return MeshoptFilter::none;
  const bool f32 = p.type == ComponentType::f32;
  if (p.semantic == "POSITION" && f32 && bits.position > 0) return MeshoptFilter::exponential;
  if (numbered(p.semantic, "TEXCOORD_") && f32 && bits.texcoord > 0)
    return MeshoptFilter::exponential;
  const bool direction =
      f32 || (p.normalized && (p.type == ComponentType::i8 || p.type == ComponentType::i16));
  if ((p.semantic == "NORMAL" || p.semantic == "TANGENT") && direction && bits.normal > 0)
    return MeshoptFilter::octahedral;
  return MeshoptFilter::none;
}

// --compress meshopt: an unchanged stream that is stored uncompressed in the source and
// gets a filter is written anew (filtered) instead of keeping its accessor.
bool Writer::refilter(const Slot& slot) const {
  if (options_.compression != WriteCompression::meshopt || slot.original < 0 ||
      filter_kind(slot.data, options_.meshopt_filters) == MeshoptFilter::none)
    return false;
  const Json& a = src_.json["accessors"][static_cast<std::size_t>(slot.original)];
  if (!a.contains("bufferView")) return true;
  const auto view = a["bufferView"].get<std::size_t>();
  return view >= src_.meshopt_views.size() || !src_.meshopt_views[view];
}

// The filter named by the EXT_meshopt_compression view of the slot's source accessor.
MeshoptFilter Writer::source_filter(const Slot& slot) const {
  if (slot.original < 0 || !src_.json.contains("accessors")) return MeshoptFilter::none;
  const Json& a = src_.json["accessors"][static_cast<std::size_t>(slot.original)];
  if (!a.contains("bufferView")) return MeshoptFilter::none;
  const Json& view = src_.json["bufferViews"][a["bufferView"].get<std::size_t>()];
  const auto ext = view.find("extensions");
  if (ext == view.end() || !ext->contains("EXT_meshopt_compression")) return MeshoptFilter::none;
  const std::string name = (*ext)["EXT_meshopt_compression"].value("filter", "NONE");
  return name == "OCTAHEDRAL"    ? MeshoptFilter::octahedral
         : name == "EXPONENTIAL" ? MeshoptFilter::exponential
                                 : MeshoptFilter::none;
}

// The vertex streams written with meshopt get their filter (options_.meshopt_filters;
// with keep only where the source view had the same filter): from here on their values
// are the ones a reader decodes (bounds, shared accessors). A stream the filter cannot
// take (e.g. a zero normal) is stored as it is.
void Writer::apply_meshopt_filters() {
  const MeshoptFilterBits& bits = options_.meshopt_filters;
  const bool keep = options_.compression == WriteCompression::keep;
  for (Slot& s : slots_) {
    if (!s.meshopt || s.unchanged) continue;
    const MeshoptFilter kind = filter_kind(s.data, bits);
    if (keep && kind != source_filter(s)) continue;
    std::optional<FilteredStream> f;
    if (kind == MeshoptFilter::exponential)
      f = exponential_filter(*s.data.values, s.data.components,
                             s.data.semantic == "POSITION" ? bits.position : bits.texcoord);
    if (kind == MeshoptFilter::octahedral)
      f = octahedral_filter(*s.data.values, s.data.components, bits.normal);
    if (!f) continue;
    auto values = std::make_shared<std::vector<double>>(std::move(f->decoded));
    s.data.values = values.get();
    s.data.owned = std::move(values);
    s.data.type = f->type;
    s.data.normalized = f->normalized;
    s.data.filter = f->filter;
    s.data.filtered = std::make_shared<const Bytes>(std::move(f->bytes));
  }
}

// Writes a changed slot's data into a new view and its accessor: over `existing`
// (returns -1) or appended to the accessors (returns its index).
int Writer::store_accessor(const Slot& slot, Json* existing) {
  Json& accessors = json_["accessors"];
  const Payload& p = slot.data;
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
        throw OutputError(file_ + ": " + (p.indices ? std::string("indices") : p.semantic) +
                          (p.target ? " (morph target)" : "") + ": value " +
                          std::to_string((*p.values)[i]) + " at element " +
                          std::to_string(i / static_cast<std::size_t>(std::max(p.components, 1))) +
                          " is not a finite 32-bit float");
  ViewData view;
  if (p.filtered) {
    view.bytes = *p.filtered;
    view.filter = p.filter;
    if (view.bytes.size() != p.count() * (stride ? stride : element))
      throw OutputError(file_ + ": " + p.semantic + ": the " + meshopt_filter_name(p.filter) +
                        " filter's elements do not match the accessor's layout");
  } else {
    view.bytes = encode_values(*p.values, p.components, p.matrix, p.type, p.normalized, stride);
  }
  view.length = view.bytes.size();
  view.json = Json::object();
  view.json["buffer"] = 0;
  view.json["byteLength"] = view.length;
  if (stride) view.json["byteStride"] = stride;
  view.json["target"] = p.indices ? target_element_array_buffer : target_array_buffer;
  view.meshopt = slot.meshopt;
  view.stride = stride ? stride : element;
  const bool surface = scene_.meshes[slot.mesh].primitives[slot.prim].is_surface();
  view.mode = !p.indices ? MeshoptMode::attributes
              : surface  ? MeshoptMode::triangles
                         : MeshoptMode::indices;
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
      store_accessor(slots_[classes[0].front()], &accessors[static_cast<std::size_t>(acc)]);
      for (const std::size_t k : classes[0]) slots_[k].accessor = acc;
      first_new = 1;
    }
    for (std::size_t c = first_new; c < classes.size(); ++c) {
      const int index = store_accessor(slots_[classes[c].front()], nullptr);
      for (const std::size_t k : classes[c]) slots_[k].accessor = index;
    }
  }
  for (const std::size_t k : fresh) slots_[k].accessor = store_accessor(slots_[k], nullptr);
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

}  // namespace fairmesh::detail::gltf_writer
