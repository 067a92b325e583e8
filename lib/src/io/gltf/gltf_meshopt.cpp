// EXT_meshopt_compression: compressed bufferViews decoded on reading (into the
// view's own, usually data-less "fallback" buffer, so that accessors decode as
// for any file) and views compressed on writing, with meshoptimizer's codecs.

#include <meshoptimizer.h>

#include <cstring>
#include <set>

#include "fairmesh/core/error.hpp"
#include "io/gltf/gltf_document.hpp"

namespace fairmesh::detail {
namespace {

constexpr const char* ext_name = "EXT_meshopt_compression";

const Json* view_extension(const Json& view) {
  const auto ext = view.find("extensions");
  if (ext == view.end() || !ext->is_object()) return nullptr;
  const auto it = ext->find(ext_name);
  return it == ext->end() ? nullptr : &*it;
}

std::size_t get_size(const Json& j, const char* key, std::size_t fallback, bool& ok) {
  const auto it = j.find(key);
  if (it == j.end()) return fallback;
  if (!it->is_number_unsigned() && !(it->is_number() && it->get<double>() >= 0)) {
    ok = false;
    return 0;
  }
  return static_cast<std::size_t>(it->get<double>());
}

bool mesh_reads_accessor(const Json& mesh, std::size_t accessor) {
  auto is = [&](const Json& v) { return v.is_number() && v.get<std::size_t>() == accessor; };
  const auto prims = mesh.find("primitives");
  if (prims == mesh.end()) return false;
  for (const Json& prim : *prims) {
    for (const auto& [k, v] : prim["attributes"].items())
      if (is(v)) return true;
    if (prim.contains("indices") && is(prim["indices"])) return true;
    if (const auto targets = prim.find("targets"); targets != prim.end())
      for (const Json& t : *targets)
        for (const auto& [k, v] : t.items())
          if (is(v)) return true;
  }
  return false;
}

// The properties of one EXT_meshopt_compression object, checked.
struct Stream {
  std::size_t buffer = 0, offset = 0, length = 0, stride = 0, count = 0;
  MeshoptMode mode = MeshoptMode::attributes;
  std::string filter = "NONE";
};

Stream parse_stream(const SourceDocument& doc, const Json& view, const Json& ext,
                    const std::string& fail_prefix) {
  auto fail = [&](const std::string& what) { throw InputError(fail_prefix + what); };
  if (!ext.is_object()) fail("the extension is not an object");
  bool ok = true;
  Stream s;
  if (!ext.contains("buffer") || !ext.contains("byteLength") || !ext.contains("byteStride") ||
      !ext.contains("count") || !ext.contains("mode"))
    fail("needs buffer, byteLength, byteStride, count and mode");
  s.buffer = get_size(ext, "buffer", 0, ok);
  s.offset = get_size(ext, "byteOffset", 0, ok);
  s.length = get_size(ext, "byteLength", 0, ok);
  s.stride = get_size(ext, "byteStride", 0, ok);
  s.count = get_size(ext, "count", 0, ok);
  if (!ok) fail("buffer, byteOffset, byteLength, byteStride and count must be non-negative");
  const std::string mode = ext["mode"].is_string() ? ext["mode"].get<std::string>() : "";
  if (mode == "ATTRIBUTES")
    s.mode = MeshoptMode::attributes;
  else if (mode == "TRIANGLES")
    s.mode = MeshoptMode::triangles;
  else if (mode == "INDICES")
    s.mode = MeshoptMode::indices;
  else
    fail("unknown mode '" + mode + "'");
  if (ext.contains("filter"))
    s.filter = ext["filter"].is_string() ? ext["filter"].get<std::string>() : "?";
  if (s.buffer >= doc.buffers.size())
    fail("buffer " + std::to_string(s.buffer) + " does not exist");
  const std::size_t size = doc.buffers[s.buffer].size();
  if (s.offset > size || s.length > size - s.offset)
    fail("compressed range byteOffset " + std::to_string(s.offset) + " + byteLength " +
         std::to_string(s.length) + " is out of range of buffer " + std::to_string(s.buffer) +
         " (" + std::to_string(size) + " bytes)");
  const auto view_length = static_cast<std::size_t>(view["byteLength"].get<double>());
  if (s.stride == 0 || s.count > view_length / s.stride || s.count * s.stride != view_length)
    fail("count " + std::to_string(s.count) + " * byteStride " + std::to_string(s.stride) +
         " differs from the bufferView's byteLength " + std::to_string(view_length));
  const bool attributes = s.mode == MeshoptMode::attributes;
  if (attributes && (s.stride % 4 != 0 || s.stride > 256))
    fail("ATTRIBUTES needs a byteStride that is a multiple of 4 up to 256");
  if (!attributes && s.stride != 2 && s.stride != 4) fail(mode + " needs byteStride 2 or 4");
  if (s.mode == MeshoptMode::triangles && s.count % 3 != 0)
    fail("TRIANGLES needs a count that is a multiple of 3");
  static const std::set<std::string> filters = {"NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL"};
  if (!filters.count(s.filter)) fail("unknown filter '" + s.filter + "'");
  if (s.filter != "NONE" && !attributes) fail("filters apply to ATTRIBUTES only");
  if (s.filter == "OCTAHEDRAL" && s.stride != 4 && s.stride != 8)
    fail("OCTAHEDRAL needs byteStride 4 or 8");
  if (s.filter == "QUATERNION" && s.stride != 8) fail("QUATERNION needs byteStride 8");
  return s;
}

void decode_stream(const Stream& s, const std::uint8_t* in, std::uint8_t* out,
                   const std::string& fail_prefix) {
  int rc = 0;
  switch (s.mode) {
    case MeshoptMode::attributes:
      rc = meshopt_decodeVertexBuffer(out, s.count, s.stride, in, s.length);
      break;
    case MeshoptMode::triangles:
      rc = meshopt_decodeIndexBuffer(out, s.count, s.stride, in, s.length);
      break;
    case MeshoptMode::indices:
      rc = meshopt_decodeIndexSequence(out, s.count, s.stride, in, s.length);
      break;
  }
  if (rc != 0)
    throw InputError(fail_prefix + "the compressed stream is corrupt (meshopt error " +
                     std::to_string(rc) + ")");
  if (s.filter == "OCTAHEDRAL") meshopt_decodeFilterOct(out, s.count, s.stride);
  if (s.filter == "QUATERNION") meshopt_decodeFilterQuat(out, s.count, s.stride);
  if (s.filter == "EXPONENTIAL") meshopt_decodeFilterExp(out, s.count, s.stride);
}

}  // namespace

std::string view_owner(const Json& root, std::size_t view) {
  const Json empty = Json::array();
  const Json& accessors = root.contains("accessors") ? root["accessors"] : empty;
  const Json& meshes = root.contains("meshes") ? root["meshes"] : empty;
  for (std::size_t a = 0; a < accessors.size(); ++a) {
    const Json& acc = accessors[a];
    if (!acc.contains("bufferView") || acc["bufferView"].get<std::size_t>() != view) continue;
    for (std::size_t m = 0; m < meshes.size(); ++m)
      if (mesh_reads_accessor(meshes[m], a)) {
        const std::string name = meshes[m].value("name", std::string());
        return "mesh " + std::to_string(m) + (name.empty() ? "" : " '" + name + "'");
      }
  }
  return "bufferView " + std::to_string(view);
}

bool is_meshopt_fallback(const Json& buffer) {
  const auto ext = buffer.find("extensions");
  if (ext == buffer.end() || !ext->is_object()) return false;
  const auto it = ext->find(ext_name);
  return it != ext->end() && it->is_object() && it->value("fallback", false) == true;
}

void decode_meshopt_views(SourceDocument& doc, const std::string& file) {
  const auto views = doc.json.find("bufferViews");
  if (views == doc.json.end()) return;
  doc.meshopt_views.assign(views->size(), false);
  for (std::size_t v = 0; v < views->size(); ++v) {
    const Json& view = (*views)[v];
    const Json* ext = view_extension(view);
    if (!ext) continue;
    const std::string prefix = file + ": " + view_owner(doc.json, v) + ": bufferView " +
                               std::to_string(v) + " (" + ext_name + "): ";
    const Stream s = parse_stream(doc, view, *ext, prefix);
    doc.meshopt_views[v] = true;
    // A buffer with data holds the view uncompressed as well: read as it is.
    const Json& buffer = doc.json["buffers"][view["buffer"].get<std::size_t>()];
    if (buffer.contains("uri") || !is_meshopt_fallback(buffer)) continue;
    // check_buffer_ranges has placed the view inside its buffer.
    Bytes& target = doc.buffers[view["buffer"].get<std::size_t>()];
    const auto at = static_cast<std::size_t>(view.value("byteOffset", 0.0));
    // The source range may overlap the target (a fallback holding the data):
    // decode into scratch space first.
    Bytes decoded(s.count * s.stride);
    decode_stream(s, doc.buffers[s.buffer].data() + s.offset, decoded.data(), prefix);
    if (!decoded.empty()) std::memcpy(target.data() + at, decoded.data(), decoded.size());
  }
}

std::optional<MeshoptStream> encode_meshopt(const std::uint8_t* data, std::size_t length,
                                            std::size_t stride, MeshoptMode mode) {
  const bool attributes = mode == MeshoptMode::attributes;
  if (stride == 0 || length == 0 || length % stride != 0) return std::nullopt;
  if (attributes && (stride % 4 != 0 || stride > 256)) return std::nullopt;
  if (!attributes && stride != 2 && stride != 4) return std::nullopt;
  const std::size_t count = length / stride;
  if (mode == MeshoptMode::triangles && count % 3 != 0) return std::nullopt;
  MeshoptStream out;
  if (attributes) {
    out.bytes.resize(meshopt_encodeVertexBufferBound(count, stride));
    out.bytes.resize(
        meshopt_encodeVertexBuffer(out.bytes.data(), out.bytes.size(), data, count, stride));
  } else {
    std::vector<unsigned int> indices(count);
    for (std::size_t i = 0; i < count; ++i) {
      if (stride == 2) {
        std::uint16_t x;
        std::memcpy(&x, data + 2 * i, 2);
        indices[i] = x;
      } else {
        std::memcpy(&indices[i], data + 4 * i, 4);
      }
    }
    meshopt_encodeIndexVersion(1);
    if (mode == MeshoptMode::triangles) {
      std::size_t vertices = 0;
      for (const unsigned int i : indices) vertices = std::max<std::size_t>(vertices, i + 1);
      out.bytes.resize(meshopt_encodeIndexBufferBound(count, vertices));
      out.bytes.resize(
          meshopt_encodeIndexBuffer(out.bytes.data(), out.bytes.size(), indices.data(), count));
    } else {
      out.bytes.resize(meshopt_encodeIndexSequenceBound(count, 0xFFFFFFFFu));
      out.bytes.resize(
          meshopt_encodeIndexSequence(out.bytes.data(), out.bytes.size(), indices.data(), count));
    }
  }
  if (out.bytes.empty()) return std::nullopt;
  out.extension = Json::object();
  out.extension["byteLength"] = out.bytes.size();
  out.extension["byteStride"] = stride;
  out.extension["count"] = count;
  out.extension["mode"] = attributes                       ? "ATTRIBUTES"
                          : mode == MeshoptMode::triangles ? "TRIANGLES"
                                                           : "INDICES";
  return out;
}

}  // namespace fairmesh::detail
