// glTF writer: the document's meshes rebuilt from the scene, extensionsUsed/Required and
// images (embedded or copied next to the output); see gltf_write.cpp.

#include "io/gltf/gltf_writer.hpp"

namespace fairmesh::detail::gltf_writer {

namespace {

Json weights_json(const Mesh& mesh) {
  Json w = Json::array();
  for (const double v : mesh.weights) w.push_back(v);
  return w;
}

/// The mesh's name, morph weights and target names (mesh.extras.targetNames) on its
/// JSON, each left as the document had it when unchanged.
void set_mesh_fields(const Mesh& mesh, bool from_doc, std::size_t target_count, Json& jmesh) {
  if (!mesh.name.empty()) {
    jmesh["name"] = mesh.name;
  } else {
    jmesh.erase("name");
  }
  if (!mesh.weights.empty()) {
    const Json w = weights_json(mesh);
    if (!from_doc || !jmesh.contains("weights") || jmesh["weights"] != w) jmesh["weights"] = w;
  } else {
    jmesh.erase("weights");
  }
  std::vector<std::string> names(target_count);
  bool any_name = false;
  for (const Primitive& prim : mesh.primitives)
    for (std::size_t t = 0; t < prim.targets.size(); ++t)
      if (names[t].empty() && !prim.targets[t].name.empty()) {
        names[t] = prim.targets[t].name;
        any_name = true;
      }
  if (!any_name) return;
  if (!jmesh.contains("extras")) jmesh["extras"] = Json::object();
  if (!jmesh["extras"].is_object()) return;
  Json list = Json::array();
  for (const std::string& n : names) list.push_back(n);
  if (!jmesh["extras"].contains("targetNames") || jmesh["extras"]["targetNames"] != list)
    jmesh["extras"]["targetNames"] = std::move(list);
}

}  // namespace

void Writer::check_target_counts(std::size_t i, const std::string& mesh_what) const {
  const Mesh& mesh = scene_.meshes[i];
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
                        std::to_string(first_written) + " has " + std::to_string(f.targets.size()) +
                        " (glTF needs the same number in every primitive of a mesh)");
    }
  }
}

Json Writer::primitive_json(std::size_t i, std::size_t p, const Json& jmesh,
                            const std::vector<const Slot*>& slots,
                            std::size_t material_count) const {
  const Primitive& prim = scene_.meshes[i].primitives[p];
  const int sp = prim_source_[i][p];
  Json jp = sp >= 0 ? jmesh.at("primitives").at(static_cast<std::size_t>(sp)) : Json::object();
  const Json original = jp;
  Json attributes = Json::object();
  Json targets = Json::array();
  for (std::size_t t = 0; t < prim.targets.size(); ++t) targets.push_back(Json::object());
  bool all_kept = topology_kept_[i][p];
  bool indices_written = false;
  for (const Slot* s : slots) {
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
  return jp;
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
    const std::string mesh_what =
        "mesh " + std::to_string(i) + (mesh.name.empty() ? "" : " '" + mesh.name + "'");
    // glTF: every primitive of a mesh has the same number of morph targets, and
    // the mesh's (and its nodes') weights have one value per target.
    const std::size_t doc_targets =
        from_doc && !jmesh["primitives"].empty() && jmesh["primitives"][0].contains("targets")
            ? jmesh["primitives"][0]["targets"].size()
            : 0;
    check_target_counts(i, mesh_what);
    Json prims = Json::array();
    std::size_t target_count = 0;
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      if (skipped_[i][p]) continue;
      prims.push_back(primitive_json(i, p, jmesh, by_prim[{i, p}], material_count));
      target_count = std::max(target_count, mesh.primitives[p].targets.size());
    }
    if (prims.empty())
      throw OutputError(file_ + ": " + mesh_what +
                        " has no vertices or faces (a glTF mesh needs a non-empty primitive)");
    // A mismatch the source document already had is passed through as it was
    // (the reader warned about it); a new one is an error.
    const bool source_weights = from_doc && target_count == doc_targets &&
                                jmesh.contains("weights") && jmesh["weights"] == weights_json(mesh);
    if (!mesh.weights.empty() && mesh.weights.size() != target_count && !source_weights)
      throw OutputError(file_ + ": " + mesh_what + ": " + std::to_string(mesh.weights.size()) +
                        " morph weights for " + std::to_string(target_count) + " morph targets");
    if (from_doc && target_count != doc_targets) check_morph_users(jm, target_count, mesh_what);
    jmesh["primitives"] = std::move(prims);
    set_mesh_fields(mesh, from_doc, target_count, jmesh);
    if (from_doc) {
      json_["meshes"][jm] = std::move(jmesh);
    } else {
      json_["meshes"].push_back(std::move(jmesh));
      new_meshes.push_back(json_["meshes"].size() - 1);
    }
  }
  place_new_meshes(new_meshes);
}

// New meshes are placed by new root nodes of the default scene.
void Writer::place_new_meshes(const std::vector<std::size_t>& new_meshes) {
  if (new_meshes.empty()) return;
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

std::vector<int> accessor_references(const Json& root) {
  std::vector<int> refs(root.contains("accessors") ? root["accessors"].size() : 0, 0);
  auto ref = [&](const Json& v) {
    if (is_index(v) && v.get<std::size_t>() < refs.size()) ++refs[v.get<std::size_t>()];
  };
  if (root.contains("meshes"))
    for (const Json& m : root["meshes"])
      for (const Json& prim : m["primitives"]) {
        for (const auto& [k, v] : prim["attributes"].items()) ref(v);
        if (prim.contains("indices")) ref(prim["indices"]);
        if (prim.contains("targets"))
          for (const Json& t : prim["targets"])
            for (const auto& [k, v] : t.items()) ref(v);
      }
  if (root.contains("animations"))
    for (const Json& a : root["animations"])
      for (const Json& s : a["samplers"]) ref(s["input"]), ref(s["output"]);
  if (root.contains("skins"))
    for (const Json& s : root["skins"])
      if (s.contains("inverseBindMatrices")) ref(s["inverseBindMatrices"]);
  if (root.contains("nodes"))
    for (const Json& n : root["nodes"])
      if (n.contains("extensions") && n["extensions"].contains("EXT_mesh_gpu_instancing")) {
        const Json& inst = n["extensions"]["EXT_mesh_gpu_instancing"];
        if (inst.is_object() && inst.contains("attributes") && inst["attributes"].is_object())
          for (const auto& [k, v] : inst["attributes"].items()) ref(v);
      }
  return refs;
}

// Every primitive to be written with Draco whose source stream cannot be copied:
// encoded from the scene, its accessors turned into descriptions of the stream.
void Writer::encode_draco_primitives() {
  std::vector<int> refs = accessor_references(json_);
  for (std::size_t i = 0; i < scene_.meshes.size(); ++i) {
    std::size_t written = 0;
    for (std::size_t p = 0; p < scene_.meshes[i].primitives.size(); ++p) {
      if (skipped_[i][p]) continue;
      Json& jp = json_["meshes"][static_cast<std::size_t>(json_mesh_[i])]["primitives"][written++];
      if (compression_[i][p] == GeometryCompression::draco && !draco_kept_[i][p])
        encode_draco_primitive(i, p, jp, refs);
    }
  }
}

void Writer::encode_draco_primitive(std::size_t i, std::size_t p, Json& jp,
                                    std::vector<int>& refs) {
  const Primitive& prim = scene_.meshes[i].primitives[p];
  std::map<std::string, int> bits;
  if (const int sp = prim_source_[i][p]; sp >= 0) {
    const Json& source = src_.json["meshes"][static_cast<std::size_t>(json_mesh_[i])]["primitives"]
                                  [static_cast<std::size_t>(sp)];
    if (has_draco(source)) bits = draco_quantization_bits(src_, source);
  }
  std::vector<DracoInput> inputs;
  for (const AttributeStream& s : prim.attributes) {
    DracoInput in;
    in.semantic = valid_semantic(s.name) ? s.name : "_" + s.name;
    in.components = s.components;
    in.integer = numbered(in.semantic, "JOINTS_");
    in.values = &s.values;
    const auto b = bits.find(in.semantic);
    in.quantization_bits = b != bits.end() ? b->second : default_draco_bits(in.semantic);
    inputs.push_back(std::move(in));
  }
  const std::vector<std::uint32_t> tri = prim.face_sizes.empty() ? prim.indices : triangulate(prim);
  const std::size_t vertices = prim.attributes.empty() ? 0 : prim.attributes[0].count();
  // Morph targets stay uncompressed beside the stream, in the vertex order: the sequential
  // method keeps it; should the decoded order differ all the same, the primitive is left
  // uncompressed.
  const bool morph = !prim.targets.empty();
  const DracoOutput out =
      encode_draco(inputs, tri, vertices, file_ + ": " + where(scene_, i, p), morph);
  if (!out.order_kept) return;

  Json& accessors = json_["accessors"];
  // An accessor only this primitive reads is rewritten in place, else a new one is added.
  auto describe = [&](Json& ref, Json a) {
    if (is_index(ref) && refs[ref.get<std::size_t>()] == 1) {
      Json& old = accessors[ref.get<std::size_t>()];
      if (old.contains("name")) a["name"] = old["name"];
      old = std::move(a);
      return;
    }
    if (is_index(ref)) --refs[ref.get<std::size_t>()];
    accessors.push_back(std::move(a));
    refs.push_back(1);
    ref = accessors.size() - 1;
  };
  ViewData view;
  view.bytes = out.bytes;
  view.length = view.bytes.size();
  view.json = Json::object();
  view.json["buffer"] = 0;
  view.json["byteLength"] = view.length;
  Json ext = {{"bufferView", add_view(std::move(view))}, {"attributes", Json::object()}};
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    const DracoInput& in = inputs[k];
    ext["attributes"][in.semantic] = out.ids[k];
    Json a = {{"componentType", in.integer ? 5123 : 5126},
              {"count", out.points},
              {"type", type_name(in.components, false)}};
    if (in.semantic == "POSITION" && !out.position_min.empty()) {
      a["min"] = out.position_min;
      a["max"] = out.position_max;
    }
    describe(jp["attributes"][in.semantic], std::move(a));
  }
  Json indices = {{"componentType", out.points <= 65535 ? 5123 : 5125},
                  {"count", out.corners},
                  {"type", "SCALAR"}};
  if (!jp.contains("indices")) jp["indices"] = Json();
  describe(jp["indices"], std::move(indices));
  jp.erase("mode");
  if (!jp.contains("extensions") || !jp["extensions"].is_object())
    jp["extensions"] = Json::object();
  jp["extensions"]["KHR_draco_mesh_compression"] = std::move(ext);
}

void Writer::update_extensions() {
  // Draco: declared while some primitive carries it, required while one of them has
  // no uncompressed fallback.
  bool draco = false, draco_required = false;
  const Json no_accessors = Json::array();
  const Json& accessors = json_.contains("accessors") ? json_["accessors"] : no_accessors;
  auto no_data = [&](const Json& index) {
    return !accessors[index.get<std::size_t>()].contains("bufferView");
  };
  if (json_.contains("meshes"))
    for (const Json& m : json_["meshes"])
      for (const Json& p : m["primitives"]) {
        if (!has_draco(p)) continue;
        draco = true;
        for (const auto& [k, v] : p["attributes"].items())
          draco_required = draco_required || no_data(v);
        if (p.contains("indices")) draco_required = draco_required || no_data(p["indices"]);
      }
  if (!draco) {
    erase_string(json_, "extensionsUsed", "KHR_draco_mesh_compression");
    erase_string(json_, "extensionsRequired", "KHR_draco_mesh_compression");
  } else {
    add_string(json_, "extensionsUsed", "KHR_draco_mesh_compression");
    if (draco_required) add_string(json_, "extensionsRequired", "KHR_draco_mesh_compression");
  }
  // EXT_meshopt_compression is settled with the buffer layout (settle_meshopt).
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

}  // namespace fairmesh::detail::gltf_writer
