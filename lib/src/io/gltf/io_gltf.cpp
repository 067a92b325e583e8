// glTF 2.0 reader: container (.gltf / .glb), schema check, buffers and images,
// accessor decoding into the Scene model. The JSON is kept verbatim in the
// SourceDocument so that the writer (gltf_write.cpp) can edit it losslessly.
//
// tinygltf is used for data-URI decoding only. Its parser (2.7) accepts
// documents with wrongly typed properties (8 of the 9 files in
// tests/data/gltf-bad load without error), reports problems without saying
// where, and would keep a second copy of every buffer and image; structure is
// therefore checked by gltf_schema.cpp, on the JSON we keep anyway.

#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <set>

#include "fairmesh/core/error.hpp"
#include "io/gltf/gltf_document.hpp"
#include "io/io_internal.hpp"

namespace fs = std::filesystem;

namespace fairmesh {
namespace detail {

std::string display_name(const fs::path& path) {
  return path.string();
}

namespace {

constexpr std::uint32_t glb_magic = 0x46546C67;   // "glTF"
constexpr std::uint32_t chunk_json = 0x4E4F534A;  // "JSON"
constexpr std::uint32_t chunk_bin = 0x004E4942;   // "BIN\0"

std::uint32_t read_u32(const std::string& bytes, std::size_t at) {
  std::uint32_t v;
  std::memcpy(&v, bytes.data() + at, 4);
  return v;
}

std::string hex32(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08X", v);
  return buf;
}

struct GlbParts {
  std::string_view json;
  std::optional<std::string_view> bin;
};

GlbParts parse_glb(const std::string& bytes, const std::string& file) {
  const std::size_t size = bytes.size();
  if (size < 12)
    throw InputError(file + ": truncated GLB: " + std::to_string(size) +
                     " bytes, the header alone needs 12");
  const std::uint32_t magic = read_u32(bytes, 0);
  if (magic != glb_magic)
    throw InputError(file + ": not a GLB file (magic " + hex32(magic) + ", expected 'glTF')");
  const std::uint32_t version = read_u32(bytes, 4);
  if (version != 2)
    throw InputError(file + ": unsupported GLB container version " + std::to_string(version) +
                     " (fairmesh reads version 2)");
  const std::uint32_t length = read_u32(bytes, 8);
  if (length > size)
    throw InputError(file + ": truncated GLB: the header declares " + std::to_string(length) +
                     " bytes but the file has " + std::to_string(size));
  if (length < size)
    throw InputError(file + ": GLB header declares " + std::to_string(length) +
                     " bytes but the file has " + std::to_string(size));
  GlbParts parts;
  std::size_t at = 12;
  int index = 0;
  bool have_json = false;
  while (at < length) {
    if (length - at < 8)
      throw InputError(file + ": truncated GLB: chunk " + std::to_string(index) +
                       " header at byte " + std::to_string(at) + " needs 8 bytes, " +
                       std::to_string(length - at) + " remain");
    const std::uint32_t chunk_length = read_u32(bytes, at);
    const std::uint32_t type = read_u32(bytes, at + 4);
    if (chunk_length > length - at - 8)
      throw InputError(file + ": GLB chunk " + std::to_string(index) + " at byte " +
                       std::to_string(at) + " declares " + std::to_string(chunk_length) +
                       " bytes but only " + std::to_string(length - at - 8) + " remain");
    const std::string_view data(bytes.data() + at + 8, chunk_length);
    if (index == 0) {
      if (type != chunk_json)
        throw InputError(file + ": the first GLB chunk has type " + hex32(type) +
                         ", expected JSON (0x4E4F534A)");
      parts.json = data;
      have_json = true;
    } else if (type == chunk_json) {
      throw InputError(file + ": GLB has a second JSON chunk (chunk " + std::to_string(index) +
                       ")");
    } else if (type == chunk_bin) {
      if (index != 1)
        throw InputError(file +
                         ": GLB BIN chunk must directly follow the JSON chunk (found as chunk " +
                         std::to_string(index) + ")");
      parts.bin = data;
    }  // other chunk types are ignored, as the specification requires
    at += 8 + static_cast<std::size_t>(chunk_length);
    ++index;
  }
  if (!have_json) throw InputError(file + ": GLB has no JSON chunk");
  return parts;
}

// Deeper JSON would make recursive walks (serialisation, reference scans)
// exhaust the stack; real glTF documents stay far below this.
constexpr int max_json_depth = 512;

struct TooDeep {};

Json parse_json(std::string_view text, const std::string& file) {
  try {
    return Json::parse(text.begin(), text.end(), [](int depth, Json::parse_event_t, Json&) {
      if (depth > max_json_depth) throw TooDeep{};
      return true;
    });
  } catch (const TooDeep&) {
    throw InputError(file + ": JSON nested deeper than " + std::to_string(max_json_depth) +
                     " levels");
  } catch (const Json::exception& e) {  // parse_error, also out_of_range (a number like 1e999)
    std::string what = e.what();
    // "[json.exception.parse_error.101] parse error at line 3, ..." -> "parse error at line 3, ..."
    if (const auto pos = what.find("] ");
        what.rfind("[json.exception", 0) == 0 && pos != std::string::npos)
      what = what.substr(pos + 2);
    throw InputError(file + ": invalid JSON: " + what);
  }
}

bool known_extension(const std::string& name) {
  static const char* prefixes[] = {"KHR_materials_", "KHR_texture_", "EXT_texture_"};
  for (const char* p : prefixes)
    if (name.rfind(p, 0) == 0) return true;
  static const std::set<std::string> names = {"KHR_mesh_quantization",
                                              "KHR_lights_punctual",
                                              "KHR_xmp_json_ld",
                                              "KHR_animation_pointer",
                                              "KHR_draco_mesh_compression",
                                              "EXT_meshopt_compression",
                                              "EXT_mesh_gpu_instancing",
                                              "MSFT_texture_dds",
                                              "EXT_lights_image_based",
                                              "KHR_node_visibility",
                                              "MSFT_lod",
                                              "KHR_materials_variants"};
  return names.count(name) != 0;
}

std::string mesh_pointer(std::size_t mesh, std::size_t prim) {
  return "/meshes/" + std::to_string(mesh) + "/primitives/" + std::to_string(prim);
}

Bytes to_bytes(std::string_view s) {
  return Bytes(s.begin(), s.end());
}

// Loads every buffer: the GLB BIN chunk, data URIs (tinygltf's decoder) or
// external files next to the document.
void load_buffers(SourceDocument& doc, const std::optional<std::string_view>& bin,
                  const std::string& file, std::size_t max_bytes) {
  const auto buffers = doc.json.find("buffers");
  if (buffers == doc.json.end()) return;
  for (std::size_t i = 0; i < buffers->size(); ++i) {
    const Json& b = (*buffers)[i];
    const std::string where = "/buffers/" + std::to_string(i);
    const auto length = static_cast<std::size_t>(b["byteLength"].get<double>());
    if (!b.contains("uri") && is_meshopt_fallback(b)) {
      // Filled by decode_meshopt_views; bounded like any decoded data.
      if (length > max_bytes)
        throw InputError(file + ": " + where + ": meshopt fallback buffer of " +
                         std::to_string(length) + " bytes exceeds the limit of " +
                         std::to_string(max_bytes) + " (ReadOptions::max_decoded_bytes)");
      doc.buffers.emplace_back(length, 0);
      continue;
    }
    if (!b.contains("uri")) {
      if (doc.format != FileFormat::glb || i != 0)
        throw InputError(file + ": " + where +
                         ": no 'uri' (only buffer 0 of a .glb may omit it, to use the BIN chunk)");
      if (!bin)
        throw InputError(file + ": " + where +
                         ": refers to the GLB BIN chunk, but the file has none");
      if (bin->size() < length)
        throw InputError(file + ": " + where + ": byteLength " + std::to_string(length) +
                         " exceeds the " + std::to_string(bin->size()) + " bytes of the BIN chunk");
      doc.buffers.push_back(to_bytes(bin->substr(0, length)));
      continue;
    }
    const std::string uri = b["uri"].get<std::string>();
    if (is_data_uri(uri)) {
      std::vector<unsigned char> data;
      std::string mime;
      if (!tinygltf::DecodeDataURI(&data, mime, uri, length, true))
        throw InputError(file + ": " + where +
                         "/uri: cannot decode the data URI (not base64 application/octet-stream "
                         "or application/gltf-buffer data of byteLength " +
                         std::to_string(length) + " bytes)");
      doc.buffers.emplace_back(data.begin(), data.end());
      continue;
    }
    std::string decoded;
    if (!percent_decode(uri, decoded))
      throw InputError(file + ": " + where + "/uri: malformed percent-encoding in '" + uri + "'");
    const fs::path p = doc.base_dir / fs::path(decoded);
    std::error_code ec;
    if (!fs::is_regular_file(p, ec))
      throw InputError(file + ": " + where + "/uri: buffer file '" + decoded + "' not found (in " +
                       doc.base_dir.string() + ")");
    const auto size = fs::file_size(p, ec);
    if (!ec && size != length)
      throw InputError(file + ": " + where + "/uri: '" + decoded + "' has " + std::to_string(size) +
                       " bytes but the buffer's byteLength is " + std::to_string(length));
    const std::string data = read_file_bytes(p);
    doc.buffers.push_back(to_bytes(data));
  }
}

void load_images(SourceDocument& doc, Scene& scene, const std::string& file) {
  const auto images = doc.json.find("images");
  if (images == doc.json.end()) return;
  for (std::size_t i = 0; i < images->size(); ++i) {
    const Json& im = (*images)[i];
    SourceImage out;
    out.mime_type = im.value("mimeType", std::string());
    if (im.contains("uri")) {
      out.has_uri = true;
      const std::string uri = im["uri"].get<std::string>();
      if (is_data_uri(uri)) {
        out.data_uri = true;
        std::vector<unsigned char> data;
        std::string mime;
        // tinygltf decodes the common media types; others stay a data URI.
        if (tinygltf::DecodeDataURI(&data, mime, uri, 0, false) && !data.empty())
          out.bytes = Bytes(data.begin(), data.end());
        if (out.mime_type.empty()) out.mime_type = data_uri_media_type(uri);
      } else if (uri.find("://") == std::string::npos) {
        std::string decoded;
        if (!percent_decode(uri, decoded))
          throw InputError(file + ": /images/" + std::to_string(i) +
                           "/uri: malformed percent-encoding in '" + uri + "'");
        out.path = decoded;
        const fs::path p = doc.base_dir / fs::path(decoded);
        std::error_code ec;
        if (fs::is_regular_file(p, ec)) {
          out.bytes = to_bytes(read_file_bytes(p));
        } else {
          scene.warnings.push_back(file + ": image " + std::to_string(i) + " '" + decoded +
                                   "' not found; it is kept as a reference");
        }
      }
    }
    doc.images.push_back(std::move(out));
  }
}

void check_finite(const DecodedAccessor& d, const std::string& file, const std::string& where) {
  for (std::size_t k = 0; k < d.values.size(); ++k)
    if (!std::isfinite(d.values[k]))
      throw InputError(file + ": " + where + ": non-finite value (" + std::to_string(d.values[k]) +
                       ") at vertex " + std::to_string(k / static_cast<std::size_t>(d.components)));
}

AttributeStream to_stream(std::string name, DecodedAccessor&& d) {
  AttributeStream s;
  s.name = std::move(name);
  s.components = d.components;
  s.matrix = d.matrix;
  s.component_type = d.component_type;
  s.normalized = d.normalized;
  s.values = std::move(d.values);
  return s;
}

std::vector<std::uint32_t> triangulate_strip(const std::vector<std::uint32_t>& v, bool fan) {
  std::vector<std::uint32_t> out;
  if (v.size() < 3) return out;
  out.reserve((v.size() - 2) * 3);
  for (std::size_t i = 0; i + 2 < v.size(); ++i) {
    std::uint32_t a, b, c;
    if (fan) {  // glTF 2.0 §3.7.2.1: p_i = {v_{i+1}, v_{i+2}, v_0}
      a = v[i + 1];
      b = v[i + 2];
      c = v[0];
    } else {  // p_i = {v_i, v_{i+(1+i%2)}, v_{i+(2-i%2)}}
      a = v[i];
      b = v[i + 1 + i % 2];
      c = v[i + 2 - i % 2];
    }
    // Degenerate triangles join strips; they have no area and are dropped.
    if (a == b || b == c || a == c) continue;
    out.insert(out.end(), {a, b, c});
  }
  return out;
}

// Bytes the reader will allocate for the decoded streams of every primitive
// (doubles per component, 4-byte indices plus their decoded doubles), summed in
// 64 bits; the JSON has been checked, so every count is below 2^53.
void check_decoded_size(const Json& root, const std::string& file, std::size_t max_bytes) {
  const auto meshes = root.find("meshes");
  if (meshes == root.end()) return;
  const auto accessors_it = root.find("accessors");
  if (accessors_it == root.end()) return;  // then no primitive references one
  const Json& accessors = *accessors_it;
  auto bytes_of = [&](const Json& index) -> long double {
    const Json& a = accessors[index.get<std::size_t>()];
    return static_cast<long double>(a["count"].get<double>()) *
           type_components(a["type"].get<std::string>()) * sizeof(double);
  };
  long double total = 0;
  for (const Json& mesh : *meshes)
    for (const Json& prim : mesh["primitives"]) {
      for (const auto& [name, index] : prim["attributes"].items()) total += bytes_of(index);
      if (const auto idx = prim.find("indices"); idx != prim.end())
        total += bytes_of(*idx) * (sizeof(double) + sizeof(std::uint32_t)) / sizeof(double);
      if (const auto targets = prim.find("targets"); targets != prim.end())
        for (const Json& t : *targets)
          for (const auto& [name, index] : t.items()) total += bytes_of(index);
    }
  if (total > static_cast<long double>(max_bytes))
    throw InputError(file + ": decoding the meshes would take " +
                     std::to_string(static_cast<unsigned long long>(total)) +
                     " bytes, more than the limit of " + std::to_string(max_bytes) +
                     " (ReadOptions::max_decoded_bytes; accessors shared by many primitives are "
                     "decoded once per primitive)");
}

// True when every accessor of a Draco primitive also holds the data uncompressed:
// then the fallback is read (lossless, and no stream to trust).
bool has_draco_fallback(const Json& root, const Json& prim) {
  const Json& accessors = root["accessors"];
  auto has_data = [&](const Json& index) {
    const Json& a = accessors[index.get<std::size_t>()];
    return a.contains("bufferView") || a.contains("sparse");
  };
  bool fallback = !prim.contains("indices") || has_data(prim["indices"]);
  for (const auto& [name, index] : prim["attributes"].items())
    fallback = fallback && has_data(index);
  return fallback;
}

// An attribute from the primitive's Draco stream when the stream holds it, else from
// its accessor.
DecodedAccessor draco_or_accessor(const SourceDocument& doc, std::optional<DracoGeometry>& draco,
                                  const std::string& name, const Json& accessor,
                                  const std::string& file) {
  if (draco)
    for (auto& [semantic, values] : draco->attributes)
      if (semantic == name) return std::move(values);
  return decode_accessor(doc, accessor.get<std::size_t>(), file);
}

}  // namespace

Primitive decode_primitive(const SourceDocument& doc, std::size_t mesh, std::size_t index,
                           const std::string& file) {
  const Json& jmesh = doc.json["meshes"][mesh];
  const Json& prim = jmesh["primitives"][index];
  const std::string where = mesh_pointer(mesh, index);
  Primitive out;
  out.source_primitive = static_cast<int>(index);
  out.mode = static_cast<PrimitiveMode>(prim.value("mode", 4));
  out.material = prim.contains("material") ? prim["material"].get<int>() : -1;

  std::size_t vertices = 0;
  bool have_count = false;
  const Json& attributes = prim["attributes"];
  if (const auto pos = attributes.find("POSITION"); pos != attributes.end()) {
    vertices = static_cast<std::size_t>(
        doc.json["accessors"][pos->get<std::size_t>()]["count"].get<double>());
    have_count = true;
  }
  std::optional<DracoGeometry> draco;
  if (has_draco(prim) && !has_draco_fallback(doc.json, prim)) {
    const std::string name = jmesh.value("name", std::string());
    draco = decode_draco(doc, prim, file, where + (name.empty() ? "" : " (mesh '" + name + "')"));
  }
  for (const auto& [name, acc] : attributes.items()) {
    const std::string aw = where + "/attributes/" + name;
    DecodedAccessor d = draco_or_accessor(doc, draco, name, acc, file);
    if (!have_count) {
      vertices = d.count();
      have_count = true;
    }
    if (d.count() != vertices)
      throw InputError(file + ": " + aw + ": accessor " + acc.dump() + " has " +
                       std::to_string(d.count()) + " elements but the primitive has " +
                       std::to_string(vertices) + " vertices");
    if (name == "POSITION") {
      if (d.components != 3 || d.matrix)
        throw InputError(file + ": " + aw + ": POSITION accessor " + acc.dump() + " is " +
                         type_name(d.components, d.matrix) + ", expected VEC3");
      check_finite(d, file, aw);
    }
    out.attributes.push_back(to_stream(name, std::move(d)));
  }

  std::vector<std::uint32_t> seq;
  out.source_indexed = prim.contains("indices");
  if (draco && !draco->indices.empty()) {
    // Draco streams always decode to a triangle list (strips included).
    out.indices = std::move(draco->indices);
    out.mode = PrimitiveMode::triangles;
    for (const std::uint32_t v : out.indices)
      if (v >= vertices)
        throw InputError(file + ": " + where + " (KHR_draco_mesh_compression): index " +
                         std::to_string(v) + " is out of range (" + std::to_string(vertices) +
                         " vertices)");
  } else if (out.source_indexed) {
    const std::string iw = where + "/indices";
    const DecodedAccessor d = decode_accessor(doc, prim["indices"].get<std::size_t>(), file);
    if (d.components != 1 || d.normalized ||
        (d.component_type != ComponentType::u8 && d.component_type != ComponentType::u16 &&
         d.component_type != ComponentType::u32))
      throw InputError(file + ": " + iw +
                       ": indices must be unsigned, not normalised SCALAR values");
    seq.resize(d.values.size());
    for (std::size_t k = 0; k < d.values.size(); ++k) {
      if (d.values[k] >= static_cast<double>(vertices))
        throw InputError(file + ": " + iw + ": index " +
                         std::to_string(static_cast<std::uint64_t>(d.values[k])) + " at position " +
                         std::to_string(k) + " is out of range (the primitive has " +
                         std::to_string(vertices) + " vertices)");
      seq[k] = static_cast<std::uint32_t>(d.values[k]);
    }
  }
  auto generated = [&] {
    std::vector<std::uint32_t> v(vertices);
    std::iota(v.begin(), v.end(), 0u);
    return v;
  };
  if (!draco || out.indices.empty()) switch (out.mode) {
      case PrimitiveMode::triangles:
        out.indices = out.source_indexed ? std::move(seq) : generated();
        if (out.indices.size() % 3 != 0)
          throw InputError(file + ": " + where + ": TRIANGLES primitive with " +
                           std::to_string(out.indices.size()) + " " +
                           (out.source_indexed ? "indices" : "vertices") +
                           " (not a multiple of 3)");
        break;
      case PrimitiveMode::triangle_strip:
      case PrimitiveMode::triangle_fan:
        out.indices = triangulate_strip(out.source_indexed ? seq : generated(),
                                        out.mode == PrimitiveMode::triangle_fan);
        out.mode = PrimitiveMode::triangles;
        break;
      default:  // points and lines pass through with their own indices
        out.indices = std::move(seq);
        break;
    }

  if (const auto targets = prim.find("targets"); targets != prim.end()) {
    const Json* names = nullptr;
    if (const auto extras = jmesh.find("extras"); extras != jmesh.end() && extras->is_object())
      if (const auto tn = extras->find("targetNames"); tn != extras->end() && tn->is_array())
        names = &*tn;
    for (std::size_t t = 0; t < targets->size(); ++t) {
      MorphTarget target;
      if (names && t < names->size() && (*names)[t].is_string())
        target.name = (*names)[t].get<std::string>();
      for (const auto& [name, acc] : (*targets)[t].items()) {
        const std::string tw = where + "/targets/" + std::to_string(t) + "/" + name;
        DecodedAccessor d = decode_accessor(doc, acc.get<std::size_t>(), file);
        if (d.count() != vertices)
          throw InputError(file + ": " + tw + ": accessor " + acc.dump() + " has " +
                           std::to_string(d.count()) + " elements but the primitive has " +
                           std::to_string(vertices) + " vertices");
        if (name == "POSITION") check_finite(d, file, tw);
        target.attributes.push_back(to_stream(name, std::move(d)));
      }
      out.targets.push_back(std::move(target));
    }
  }
  return out;
}

// True if an accessor of the primitive reads an EXT_meshopt_compression view.
bool uses_meshopt(const SourceDocument& doc, const Json& prim) {
  if (doc.meshopt_views.empty()) return false;
  const Json& accessors = doc.json["accessors"];
  auto compressed = [&](const Json& index) {
    const Json& a = accessors[index.get<std::size_t>()];
    return a.contains("bufferView") && doc.meshopt_views[a["bufferView"].get<std::size_t>()];
  };
  for (const auto& [name, index] : prim["attributes"].items())
    if (compressed(index)) return true;
  return prim.contains("indices") && compressed(prim["indices"]);
}

GeometryCompression primitive_compression(const SourceDocument& doc, const Json& prim) {
  if (has_draco(prim)) return GeometryCompression::draco;
  return uses_meshopt(doc, prim) ? GeometryCompression::meshopt : GeometryCompression::none;
}

Scene read_gltf(const fs::path& path, const ReadOptions& options) {
  return read_gltf_bytes(read_file_bytes(path), path, options);
}

Scene read_gltf_bytes(const std::string& bytes, const fs::path& path, const ReadOptions& options) {
  const std::string file = display_name(path);
  if (bytes.empty()) throw InputError(file + ": file is empty (0 bytes)");

  auto doc = std::make_shared<SourceDocument>();
  std::error_code ec;
  doc->path = fs::absolute(path, ec);
  doc->base_dir = doc->path.parent_path();
  const bool glb_magic_found = bytes.size() >= 4 && read_u32(bytes, 0) == glb_magic;
  const bool glb_extension = format_from_path(path) == FileFormat::glb;
  doc->format = (glb_magic_found || glb_extension) ? FileFormat::glb : FileFormat::gltf;

  std::optional<std::string_view> bin;
  if (doc->format == FileFormat::glb) {
    const GlbParts parts = parse_glb(bytes, file);
    doc->json = parse_json(parts.json, file);
    bin = parts.bin;
  } else {
    doc->json = parse_json(bytes, file);
  }
  check_gltf_schema(doc->json, file);

  Scene scene;
  if (const auto req = doc->json.find("extensionsRequired"); req != doc->json.end())
    for (const Json& e : *req)
      if (!known_extension(e.get<std::string>()))
        scene.warnings.push_back(file + ": requires extension " + e.get<std::string>() +
                                 ", which fairmesh does not interpret; it is kept as it is");
  check_gltf_semantics(doc->json, file, scene.warnings);

  load_buffers(*doc, bin, file, options.max_decoded_bytes);
  check_buffer_ranges(*doc, file, options.max_elements);
  decode_meshopt_views(*doc, file);
  load_images(*doc, scene, file);

  check_decoded_size(doc->json, file, options.max_decoded_bytes);

  std::vector<int> instances;
  if (const auto meshes = doc->json.find("meshes"); meshes != doc->json.end())
    instances.assign(meshes->size(), 0);
  if (const auto nodes = doc->json.find("nodes"); nodes != doc->json.end())
    for (const Json& n : *nodes)
      if (n.contains("mesh")) ++instances[n["mesh"].get<std::size_t>()];

  for (std::size_t m = 0; m < instances.size(); ++m) {
    const Json& jm = doc->json["meshes"][m];
    Mesh mesh;
    mesh.name = jm.value("name", std::string());
    mesh.source_mesh = static_cast<int>(m);
    mesh.instance_count = instances[m];
    if (const auto w = jm.find("weights"); w != jm.end())
      for (const Json& v : *w) mesh.weights.push_back(v.get<double>());
    const std::size_t count = jm["primitives"].size();
    for (std::size_t p = 0; p < count; ++p)
      mesh.primitives.push_back(decode_primitive(*doc, m, p, file));
    scene.meshes.push_back(std::move(mesh));
  }
  scene.source_format = doc->format;
  scene.source_path = path.string();
  scene.source = std::move(doc);
  return scene;
}

}  // namespace detail

GeometryCompression source_compression(const Scene& scene, std::size_t mesh, std::size_t prim) {
  const SourceDocument* doc = detail::gltf_document(scene);
  if (!doc || mesh >= scene.meshes.size() || prim >= scene.meshes[mesh].primitives.size())
    return GeometryCompression::none;
  const int m = scene.meshes[mesh].source_mesh;
  const int p = scene.meshes[mesh].primitives[prim].source_primitive;
  const auto meshes = doc->json.find("meshes");
  if (m < 0 || p < 0 || meshes == doc->json.end() || static_cast<std::size_t>(m) >= meshes->size())
    return GeometryCompression::none;
  const Json& prims = (*meshes)[static_cast<std::size_t>(m)]["primitives"];
  if (static_cast<std::size_t>(p) >= prims.size()) return GeometryCompression::none;
  return detail::primitive_compression(*doc, prims[static_cast<std::size_t>(p)]);
}

}  // namespace fairmesh
