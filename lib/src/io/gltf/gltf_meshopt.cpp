// EXT_meshopt_compression: compressed bufferViews decoded on reading (into the
// view's own, usually data-less "fallback" buffer, so that accessors decode as
// for any file) and views compressed on writing, with meshoptimizer's codecs.

#include <meshoptimizer.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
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

namespace {

Bytes encode_triangles(const std::vector<unsigned int>& indices) {
  std::size_t vertices = 0;
  for (const unsigned int i : indices) vertices = std::max<std::size_t>(vertices, i + 1);
  Bytes out(meshopt_encodeIndexBufferBound(indices.size(), vertices));
  out.resize(meshopt_encodeIndexBuffer(out.data(), out.size(), indices.data(), indices.size()));
  return out;
}

// The triangles of each range in vertex-cache order (meshopt_optimizeVertexCache).
std::vector<unsigned int> cache_ordered(std::vector<unsigned int> indices,
                                        const IndexRanges& ranges) {
  std::size_t vertices = 0;
  for (const unsigned int i : indices) vertices = std::max<std::size_t>(vertices, i + 1);
  for (const auto& [first, n] : ranges) {
    if (first > indices.size() || n > indices.size() - first || n % 3 != 0) continue;
    std::vector<unsigned int> ordered(n);
    meshopt_optimizeVertexCache(ordered.data(), indices.data() + first, n, vertices);
    std::copy(ordered.begin(), ordered.end(), indices.begin() + static_cast<std::ptrdiff_t>(first));
  }
  return indices;
}

}  // namespace

std::optional<MeshoptStream> encode_meshopt(const std::uint8_t* data, std::size_t length,
                                            std::size_t stride, MeshoptMode mode,
                                            const IndexRanges& reorder) {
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
      out.bytes = encode_triangles(indices);
      // Cache order helps most meshes (scans); one already in a good order keeps it.
      if (!reorder.empty()) {
        Bytes ordered = encode_triangles(cache_ordered(indices, reorder));
        if (ordered.size() < out.bytes.size()) out.bytes = std::move(ordered);
      }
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

const char* meshopt_filter_name(MeshoptFilter filter) {
  switch (filter) {
    case MeshoptFilter::octahedral:
      return "OCTAHEDRAL";
    case MeshoptFilter::exponential:
      return "EXPONENTIAL";
    case MeshoptFilter::none:
      break;
  }
  return "NONE";
}

namespace {

// The values as float32, or empty when one is not a finite float.
std::vector<float> finite_floats(const std::vector<double>& values) {
  std::vector<float> f(values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!(std::fabs(values[i]) <= FLT_MAX)) return {};
    f[i] = static_cast<float>(values[i]);
  }
  return f;
}

// Largest per-component extent (max - min), and per component the largest binary
// exponent e (|x| < 2^e; -126 for a component that is all zeros).
std::pair<double, std::vector<int>> extent_and_exponents(const std::vector<float>& f,
                                                         int components) {
  const auto n = static_cast<std::size_t>(components);
  double extent = 0;
  std::vector<int> exponents(n, -126);
  for (std::size_t c = 0; c < n; ++c) {
    double lo = INFINITY, hi = -INFINITY;
    for (std::size_t i = c; i < f.size(); i += n) {
      lo = std::min(lo, static_cast<double>(f[i]));
      hi = std::max(hi, static_cast<double>(f[i]));
      int e = 0;
      std::frexp(f[i], &e);
      if (f[i] != 0) exponents[c] = std::max(exponents[c], e);
    }
    extent = std::max(extent, hi - lo);
  }
  return {extent, exponents};
}

}  // namespace

std::optional<FilteredStream> exponential_filter(const std::vector<double>& values, int components,
                                                 int bits) {
  if (components < 1 || components > 4 || bits < 1 || values.empty()) return std::nullopt;
  const std::vector<float> f = finite_floats(values);
  if (f.empty()) return std::nullopt;
  const auto [extent, exponents] = extent_and_exponents(f, components);
  if (!(extent > 0)) return std::nullopt;
  // The filter decodes each 32-bit word as M * 2^E (E the top byte, M the low 24 bits,
  // both signed) whatever exponent the encoder chose. One exponent per component for the
  // whole stream (meshoptimizer 0.18's encoder takes one per vertex, which changes from
  // vertex to vertex and compresses badly) puts the values on a uniform grid of step
  // 2^step <= extent / 2^bits (frexp: extent >= 2^(x - 1)), half a step within the bound;
  // coarser only where |M| would not fit in 23 bits (the float's own precision).
  int x = 0;
  std::frexp(extent, &x);
  const int step = x - 1 - bits;
  const auto n = static_cast<std::size_t>(components);
  std::vector<int> exponent(n);
  int largest = -126;
  for (std::size_t c = 0; c < n; ++c) {
    // -126..127: SIMD decoders build 2^E as a normal float.
    exponent[c] = std::clamp(std::max(step, exponents[c] - 22), -126, 127);
    largest = std::max(largest, exponents[c]);
  }
  const double bound = std::max(std::ldexp(extent, -(bits + 1)), std::ldexp(1.0, largest - 23));
  const std::size_t count = f.size() / n, stride = 4 * n;
  FilteredStream out;
  out.filter = MeshoptFilter::exponential;
  out.stride = stride;
  out.bytes.resize(count * stride);
  for (std::size_t i = 0; i < f.size(); ++i) {
    const int e = exponent[i % n];
    const auto m = static_cast<std::int32_t>(std::nearbyint(std::ldexp(f[i], -e)));
    const std::uint32_t word =
        (static_cast<std::uint32_t>(e & 0xFF) << 24) | (static_cast<std::uint32_t>(m) & 0xFFFFFFu);
    std::memcpy(out.bytes.data() + 4 * i, &word, 4);
  }
  std::vector<float> back(f.size());
  std::memcpy(back.data(), out.bytes.data(), out.bytes.size());
  meshopt_decodeFilterExp(back.data(), count, stride);
  out.decoded.assign(back.begin(), back.end());
  for (std::size_t i = 0; i < f.size(); ++i)
    out.max_error = std::max(out.max_error, std::fabs(out.decoded[i] - static_cast<double>(f[i])));
  if (!(out.max_error <= bound)) return std::nullopt;  // never expected: stored as it is
  return out;
}

std::optional<FilteredStream> octahedral_filter(const std::vector<double>& values, int components,
                                                int bits) {
  if ((components != 3 && components != 4) || bits < 2 || bits > 16 || values.empty())
    return std::nullopt;
  const auto n = static_cast<std::size_t>(components);
  const std::size_t count = values.size() / n;
  // The filter's input: four floats per vector, (x, y, z) unit length, w kept.
  std::vector<float> in(count * 4, 0.0f);
  for (std::size_t i = 0; i < count; ++i) {
    const double* v = values.data() + i * n;
    const double length = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (!(std::fabs(length - 1) <= 0.1)) return std::nullopt;
    for (std::size_t c = 0; c < 3; ++c) in[4 * i + c] = static_cast<float>(v[c] / length);
    if (n == 4) {
      if (!(std::fabs(v[3]) <= 1)) return std::nullopt;
      in[4 * i + 3] = static_cast<float>(v[3]);
    }
  }
  FilteredStream out;
  out.filter = MeshoptFilter::octahedral;
  const bool wide = bits > 8;
  out.stride = wide ? 8 : 4;
  out.type = wide ? ComponentType::i16 : ComponentType::i8;
  out.normalized = true;
  out.bytes.resize(count * out.stride);
  meshopt_encodeFilterOct(out.bytes.data(), count, out.stride, bits, in.data());
  Bytes back = out.bytes;
  meshopt_decodeFilterOct(back.data(), count, out.stride);
  // Dequantised as glTF's normalised integers are (max(c / 127, -1), max(c / 32767, -1)).
  out.decoded.resize(count * n);
  for (std::size_t i = 0; i < count; ++i)
    for (std::size_t c = 0; c < n; ++c) {
      double q = 0;
      if (wide) {
        std::int16_t k = 0;
        std::memcpy(&k, back.data() + i * 8 + 2 * c, 2);
        q = std::max(k / 32767.0, -1.0);
      } else {
        q = std::max(static_cast<std::int8_t>(back[i * 4 + c]) / 127.0, -1.0);
      }
      out.decoded[i * n + c] = q;
      out.max_error = std::max(out.max_error, std::fabs(q - static_cast<double>(in[4 * i + c])));
    }
  return out;
}

}  // namespace fairmesh::detail

namespace fairmesh {

void check_meshopt_filters(const MeshoptFilterBits& bits) {
  auto check = [](int value, int lo, int hi, const char* name) {
    if (value != 0 && (value < lo || value > hi))
      throw InvalidArgument(std::string("meshopt filter bits: ") + name + " is " +
                            std::to_string(value) + ", expected 0 (off) or " + std::to_string(lo) +
                            ".." + std::to_string(hi));
  };
  check(bits.position, 1, 24, "position");
  check(bits.normal, 2, 16, "normal");
  check(bits.texcoord, 1, 24, "texcoord");
}

}  // namespace fairmesh
