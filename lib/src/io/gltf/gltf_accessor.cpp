// glTF accessor decoding and encoding, buffer range checks, URI helpers.

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>

#include "fairmesh/core/error.hpp"
#include "io/gltf/gltf_document.hpp"

namespace fairmesh::detail {

static_assert(std::endian::native == std::endian::little,
              "glTF buffers are little-endian; fairmesh decodes them in place");

namespace {

using u64 = std::uint64_t;

[[noreturn]] void fail(const std::string& file, const std::string& pointer,
                       const std::string& message) {
  throw InputError(file + ": " + pointer + ": " + message);
}

u64 get_u64(const Json& obj, const char* key, u64 fallback = 0) {
  const auto it = obj.find(key);
  if (it == obj.end()) return fallback;
  return static_cast<u64>(it->get<double>());
}

bool is_valid_component_type(int c) {
  return c == 5120 || c == 5121 || c == 5122 || c == 5123 || c == 5125 || c == 5126;
}

template <class T>
T load(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

template <class T>
double normalise(T c) {
  if constexpr (std::is_same_v<T, std::int8_t>) return std::max(c / 127.0, -1.0);
  if constexpr (std::is_same_v<T, std::uint8_t>) return c / 255.0;
  if constexpr (std::is_same_v<T, std::int16_t>) return std::max(c / 32767.0, -1.0);
  if constexpr (std::is_same_v<T, std::uint16_t>) return c / 65535.0;
  return static_cast<double>(c);
}

// Decodes `count` elements starting at `base`, `stride` bytes apart, into `out`.
template <class T>
void decode_elements(const std::uint8_t* base, std::size_t stride, std::size_t count, int rows,
                     int cols, std::size_t column_stride, bool normalized, double* out) {
  const int comps = rows * cols;
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint8_t* e = base + i * stride;
    double* o = out + i * static_cast<std::size_t>(comps);
    for (int c = 0; c < cols; ++c) {
      const std::uint8_t* col = e + static_cast<std::size_t>(c) * column_stride;
      for (int r = 0; r < rows; ++r) {
        const T v = load<T>(col + static_cast<std::size_t>(r) * sizeof(T));
        o[c * rows + r] = normalized ? normalise(v) : static_cast<double>(v);
      }
    }
  }
}

void decode_any(ComponentType type, const std::uint8_t* base, std::size_t stride, std::size_t count,
                int rows, int cols, std::size_t column_stride, bool normalized, double* out) {
  switch (type) {
    case ComponentType::i8:
      return decode_elements<std::int8_t>(base, stride, count, rows, cols, column_stride,
                                          normalized, out);
    case ComponentType::u8:
      return decode_elements<std::uint8_t>(base, stride, count, rows, cols, column_stride,
                                           normalized, out);
    case ComponentType::i16:
      return decode_elements<std::int16_t>(base, stride, count, rows, cols, column_stride,
                                           normalized, out);
    case ComponentType::u16:
      return decode_elements<std::uint16_t>(base, stride, count, rows, cols, column_stride,
                                            normalized, out);
    case ComponentType::u32:
      return decode_elements<std::uint32_t>(base, stride, count, rows, cols, column_stride,
                                            normalized, out);
    case ComponentType::f32:
      return decode_elements<float>(base, stride, count, rows, cols, column_stride, false, out);
  }
}

struct Layout {
  int rows = 1;
  int cols = 1;
  std::size_t column_stride = 0;
  std::size_t element = 0;
};

Layout layout_of(int components, bool matrix, std::size_t csize) {
  Layout l;
  if (matrix) {
    l.rows = l.cols = components == 4 ? 2 : components == 9 ? 3 : 4;
    // Columns of MAT2/MAT3 with 1- or 2-byte components start on 4-byte boundaries.
    l.column_stride = (static_cast<std::size_t>(l.rows) * csize + 3) / 4 * 4;
    l.element = l.column_stride * static_cast<std::size_t>(l.cols);
  } else {
    l.rows = components;
    l.column_stride = static_cast<std::size_t>(components) * csize;
    l.element = l.column_stride;
  }
  return l;
}

std::string ptr(const char* array, std::size_t index) {
  return std::string("/") + array + "/" + std::to_string(index);
}

// Returns the view's data as (pointer, length) once ranges have been checked.
const std::uint8_t* view_data(const SourceDocument& doc, std::size_t view, u64& length) {
  const Json& v = doc.json["bufferViews"][view];
  const auto buffer = static_cast<std::size_t>(v["buffer"].get<double>());
  length = get_u64(v, "byteLength");
  return doc.buffers[buffer].data() + get_u64(v, "byteOffset");
}

}  // namespace

int type_components(const std::string& type) {
  if (type == "SCALAR") return 1;
  if (type == "VEC2") return 2;
  if (type == "VEC3") return 3;
  if (type == "VEC4") return 4;
  if (type == "MAT2") return 4;
  if (type == "MAT3") return 9;
  if (type == "MAT4") return 16;
  return 0;
}

std::string type_name(int components, bool matrix) {
  if (matrix) return components == 4 ? "MAT2" : components == 9 ? "MAT3" : "MAT4";
  switch (components) {
    case 1:
      return "SCALAR";
    case 2:
      return "VEC2";
    case 3:
      return "VEC3";
    default:
      return "VEC4";
  }
}

std::size_t element_size(int components, bool matrix, std::size_t component_bytes) {
  return layout_of(components, matrix, component_bytes).element;
}

void check_buffer_ranges(const SourceDocument& doc, const std::string& file,
                         std::size_t max_elements) {
  const Json& root = doc.json;
  std::vector<u64> view_length;
  if (auto it = root.find("bufferViews"); it != root.end()) {
    for (std::size_t i = 0; i < it->size(); ++i) {
      const Json& v = (*it)[i];
      const auto b = static_cast<std::size_t>(v["buffer"].get<double>());
      const u64 off = get_u64(v, "byteOffset");
      const u64 len = get_u64(v, "byteLength");
      const u64 size = doc.buffers[b].size();
      if (off > size || len > size - off)
        fail(file, ptr("bufferViews", i),
             "byteOffset " + std::to_string(off) + " + byteLength " + std::to_string(len) +
                 " exceeds the " + std::to_string(size) + " bytes of buffer " + std::to_string(b));
      view_length.push_back(len);
    }
  }
  const auto accessors = root.find("accessors");
  if (accessors == root.end()) return;
  // Accessors without a bufferView (zeros, maybe with sparse values) cost memory
  // without costing file size; in real files they describe data of stored
  // accessors (sparse morph targets of a stored POSITION, ...), so their count
  // is bounded by the largest stored count.
  u64 largest_stored = 1;
  for (const Json& a : *accessors)
    if (a.contains("bufferView")) largest_stored = std::max(largest_stored, get_u64(a, "count"));
  // Accessors of Draco-compressed primitives describe the decoded stream (whose
  // counts decode_draco checks against the stream).
  std::vector<char> draco_accessor(accessors->size(), 0);
  if (const auto meshes = root.find("meshes"); meshes != root.end())
    for (const Json& m : *meshes)
      for (const Json& p : m["primitives"]) {
        if (!has_draco(p)) continue;
        for (const auto& [k, v] : p["attributes"].items()) draco_accessor[v.get<std::size_t>()] = 1;
        if (p.contains("indices")) draco_accessor[p["indices"].get<std::size_t>()] = 1;
      }
  for (std::size_t i = 0; i < accessors->size(); ++i) {
    const Json& a = (*accessors)[i];
    const std::string where = ptr("accessors", i);
    const int ctype = a["componentType"].get<int>();
    if (!is_valid_component_type(ctype))
      fail(file, where + "/componentType", "unsupported componentType " + std::to_string(ctype));
    const auto type = static_cast<ComponentType>(ctype);
    const bool normalized = a.value("normalized", false);
    if (normalized && (type == ComponentType::f32 || type == ComponentType::u32))
      fail(file, where + "/normalized",
           "normalized must not be true for componentType " + std::to_string(ctype));
    const std::string type_str = a["type"].get<std::string>();
    const int comps = type_components(type_str);
    const u64 count = get_u64(a, "count");
    if (count > max_elements)
      fail(file, where + "/count",
           "count " + std::to_string(count) + " exceeds the limit of " +
               std::to_string(max_elements) + " elements");
    const std::size_t csize = component_size(type);
    const Layout l = layout_of(comps, type_str.rfind("MAT", 0) == 0, csize);
    if (auto bv = a.find("bufferView"); bv != a.end()) {
      const auto view = static_cast<std::size_t>(bv->get<double>());
      const Json& v = root["bufferViews"][view];
      u64 stride = l.element;
      if (auto s = v.find("byteStride"); s != v.end()) {
        stride = static_cast<u64>(s->get<double>());
        if (stride < l.element)
          fail(file, where,
               "bufferView " + std::to_string(view) + " has byteStride " + std::to_string(stride) +
                   ", smaller than the accessor's element size of " + std::to_string(l.element) +
                   " bytes");
      }
      const u64 off = get_u64(a, "byteOffset");
      const u64 needed = count == 0 ? off : off + stride * (count - 1) + l.element;
      if (needed > view_length[view])
        fail(file, where,
             "accessor needs " + std::to_string(needed) + " bytes (byteOffset " +
                 std::to_string(off) + ", " + std::to_string(count) + " elements of " +
                 std::to_string(l.element) + " bytes, stride " + std::to_string(stride) +
                 ") but bufferView " + std::to_string(view) + " has only " +
                 std::to_string(view_length[view]));
    } else {
      if (a.contains("byteOffset") && get_u64(a, "byteOffset") != 0)
        fail(file, where + "/byteOffset", "byteOffset is set but bufferView is not");
      if (count > largest_stored && !draco_accessor[i])
        fail(file, where + "/count",
             "count " + std::to_string(count) +
                 " without a bufferView exceeds every stored "
                 "accessor's count (at most " +
                 std::to_string(largest_stored) + ")");
    }
    if (auto sp = a.find("sparse"); sp != a.end()) {
      const u64 scount = get_u64(*sp, "count");
      if (scount > count)
        fail(file, where + "/sparse/count",
             "sparse count " + std::to_string(scount) + " exceeds the accessor count " +
                 std::to_string(count));
      const Json& ind = (*sp)["indices"];
      const int ictype = ind["componentType"].get<int>();
      const auto iview = static_cast<std::size_t>(ind["bufferView"].get<double>());
      const u64 ineeded =
          get_u64(ind, "byteOffset") + scount * component_size(static_cast<ComponentType>(ictype));
      if (ineeded > view_length[iview])
        fail(file, where + "/sparse/indices",
             "sparse indices need " + std::to_string(ineeded) + " bytes but bufferView " +
                 std::to_string(iview) + " has only " + std::to_string(view_length[iview]));
      const Json& val = (*sp)["values"];
      const auto vview = static_cast<std::size_t>(val["bufferView"].get<double>());
      const u64 vneeded = get_u64(val, "byteOffset") + scount * l.element;
      if (vneeded > view_length[vview])
        fail(file, where + "/sparse/values",
             "sparse values need " + std::to_string(vneeded) + " bytes but bufferView " +
                 std::to_string(vview) + " has only " + std::to_string(view_length[vview]));
    }
  }
}

DecodedAccessor decode_accessor(const SourceDocument& doc, std::size_t index,
                                const std::string& file) {
  const Json& a = doc.json["accessors"][index];
  DecodedAccessor out;
  const std::string type_str = a["type"].get<std::string>();
  out.components = type_components(type_str);
  out.matrix = type_str.rfind("MAT", 0) == 0;
  out.component_type = static_cast<ComponentType>(a["componentType"].get<int>());
  out.normalized = a.value("normalized", false);
  const auto count = static_cast<std::size_t>(get_u64(a, "count"));
  const std::size_t csize = component_size(out.component_type);
  const Layout l = layout_of(out.components, out.matrix, csize);
  out.values.assign(count * static_cast<std::size_t>(out.components), 0.0);
  if (auto bv = a.find("bufferView"); bv != a.end()) {
    const auto view = static_cast<std::size_t>(bv->get<double>());
    u64 length = 0;
    const std::uint8_t* data = view_data(doc, view, length);
    const Json& v = doc.json["bufferViews"][view];
    const std::size_t stride =
        v.contains("byteStride") ? static_cast<std::size_t>(get_u64(v, "byteStride")) : l.element;
    decode_any(out.component_type, data + get_u64(a, "byteOffset"), stride, count, l.rows, l.cols,
               l.column_stride, out.normalized, out.values.data());
  }
  if (auto sp = a.find("sparse"); sp != a.end()) {
    const auto scount = static_cast<std::size_t>(get_u64(*sp, "count"));
    const Json& ind = (*sp)["indices"];
    const auto itype = static_cast<ComponentType>(ind["componentType"].get<int>());
    u64 ilen = 0;
    const std::uint8_t* idata =
        view_data(doc, static_cast<std::size_t>(ind["bufferView"].get<double>()), ilen) +
        get_u64(ind, "byteOffset");
    std::vector<double> positions(scount);
    decode_any(itype, idata, component_size(itype), scount, 1, 1, component_size(itype), false,
               positions.data());
    const Json& val = (*sp)["values"];
    u64 vlen = 0;
    const std::uint8_t* vdata =
        view_data(doc, static_cast<std::size_t>(val["bufferView"].get<double>()), vlen) +
        get_u64(val, "byteOffset");
    std::vector<double> values(scount * static_cast<std::size_t>(out.components));
    decode_any(out.component_type, vdata, l.element, scount, l.rows, l.cols, l.column_stride,
               out.normalized, values.data());
    const auto comps = static_cast<std::size_t>(out.components);
    for (std::size_t s = 0; s < scount; ++s) {
      const double target = positions[s];
      if (target >= static_cast<double>(count))
        fail(file, ptr("accessors", index) + "/sparse/indices",
             "sparse index " + std::to_string(static_cast<u64>(target)) +
                 " is not below the accessor count " + std::to_string(count));
      std::copy_n(values.begin() + static_cast<std::ptrdiff_t>(s * comps), comps,
                  out.values.begin() +
                      static_cast<std::ptrdiff_t>(static_cast<std::size_t>(target) * comps));
    }
  }
  return out;
}

namespace {

template <class T>
T quantise(double v, bool normalized) {
  constexpr double lo = static_cast<double>(std::numeric_limits<T>::min());
  constexpr double hi = static_cast<double>(std::numeric_limits<T>::max());
  double scaled = normalized ? v * hi : v;
  // Signed normalised values use [-max, max]: -max and min both decode to -1.
  const double low = (normalized && lo < 0) ? -hi : lo;
  scaled = std::nearbyint(scaled);
  if (!(scaled >= low)) scaled = low;  // also maps NaN to the low end
  if (scaled > hi) scaled = hi;
  return static_cast<T>(scaled);
}

template <class T>
void encode_elements(const std::vector<double>& values, std::size_t count, const Layout& l,
                     bool normalized, std::size_t stride, std::uint8_t* out) {
  const int comps = l.rows * l.cols;
  for (std::size_t i = 0; i < count; ++i) {
    std::uint8_t* e = out + i * stride;
    const double* in = values.data() + i * static_cast<std::size_t>(comps);
    for (int c = 0; c < l.cols; ++c) {
      for (int r = 0; r < l.rows; ++r) {
        T v;
        if constexpr (std::is_same_v<T, float>) {
          v = static_cast<float>(in[c * l.rows + r]);
        } else {
          v = quantise<T>(in[c * l.rows + r], normalized);
        }
        std::memcpy(e + static_cast<std::size_t>(c) * l.column_stride +
                        static_cast<std::size_t>(r) * sizeof(T),
                    &v, sizeof(T));
      }
    }
  }
}

}  // namespace

Bytes encode_values(const std::vector<double>& values, int components, bool matrix,
                    ComponentType type, bool normalized, std::size_t stride) {
  const Layout l = layout_of(components, matrix, component_size(type));
  if (stride == 0) stride = l.element;
  const std::size_t count = values.size() / static_cast<std::size_t>(components);
  Bytes out(count == 0 ? 0 : stride * (count - 1) + l.element, 0);
  switch (type) {
    case ComponentType::i8:
      encode_elements<std::int8_t>(values, count, l, normalized, stride, out.data());
      break;
    case ComponentType::u8:
      encode_elements<std::uint8_t>(values, count, l, normalized, stride, out.data());
      break;
    case ComponentType::i16:
      encode_elements<std::int16_t>(values, count, l, normalized, stride, out.data());
      break;
    case ComponentType::u16:
      encode_elements<std::uint16_t>(values, count, l, normalized, stride, out.data());
      break;
    case ComponentType::u32:
      encode_elements<std::uint32_t>(values, count, l, false, stride, out.data());
      break;
    case ComponentType::f32:
      encode_elements<float>(values, count, l, false, stride, out.data());
      break;
  }
  // Pad the last element to the stride so interleaving-style padding is uniform.
  if (count > 0 && stride > l.element) out.resize(stride * count, 0);
  return out;
}

void raw_bounds(const std::vector<double>& values, int components, ComponentType type,
                bool normalized, std::vector<double>& min, std::vector<double>& max) {
  const auto comps = static_cast<std::size_t>(components);
  min.assign(comps, std::numeric_limits<double>::infinity());
  max.assign(comps, -std::numeric_limits<double>::infinity());
  auto raw = [&](double v) -> double {
    switch (type) {
      case ComponentType::i8:
        return quantise<std::int8_t>(v, normalized);
      case ComponentType::u8:
        return quantise<std::uint8_t>(v, normalized);
      case ComponentType::i16:
        return quantise<std::int16_t>(v, normalized);
      case ComponentType::u16:
        return quantise<std::uint16_t>(v, normalized);
      case ComponentType::u32:
        return quantise<std::uint32_t>(v, false);
      case ComponentType::f32:
        return static_cast<double>(static_cast<float>(v));
    }
    return v;
  };
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double r = raw(values[i]);
    double& lo = min[i % comps];
    double& hi = max[i % comps];
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
}

// ---------------------------------------------------------------- URIs

bool percent_decode(const std::string& uri, std::string& out) {
  out.clear();
  out.reserve(uri.size());
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] != '%') {
      out += uri[i];
      continue;
    }
    if (i + 2 >= uri.size()) return false;
    const int h = hex(uri[i + 1]);
    const int l = hex(uri[i + 2]);
    if (h < 0 || l < 0) return false;
    out += static_cast<char>(h * 16 + l);
    i += 2;
  }
  return true;
}

std::string percent_encode_path(const std::string& path) {
  static const char* digits = "0123456789ABCDEF";
  std::string out;
  for (const char ch : path) {
    const auto c = static_cast<unsigned char>(ch);
    const bool keep = std::isalnum(c) || std::strchr("-._~/!$&'()*+,;=:@", ch) != nullptr;
    if (keep && c < 0x80) {
      out += ch;
    } else {
      out += '%';
      out += digits[c >> 4];
      out += digits[c & 15];
    }
  }
  return out;
}

bool is_data_uri(const std::string& uri) {
  return uri.rfind("data:", 0) == 0;
}

std::string data_uri_media_type(const std::string& uri) {
  if (!is_data_uri(uri)) return {};
  const std::size_t end = uri.find_first_of(";,", 5);
  return end == std::string::npos ? std::string{} : uri.substr(5, end - 5);
}

std::string base64_encode(const std::uint8_t* data, std::size_t size) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < size; i += 3) {
    const std::uint32_t v = (std::uint32_t{data[i]} << 16) | (std::uint32_t{data[i + 1]} << 8) |
                            std::uint32_t{data[i + 2]};
    out += table[(v >> 18) & 63];
    out += table[(v >> 12) & 63];
    out += table[(v >> 6) & 63];
    out += table[v & 63];
  }
  if (i < size) {
    std::uint32_t v = std::uint32_t{data[i]} << 16;
    if (i + 1 < size) v |= std::uint32_t{data[i + 1]} << 8;
    out += table[(v >> 18) & 63];
    out += table[(v >> 12) & 63];
    out += i + 1 < size ? table[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

std::string sniff_image_mime(const Bytes& b) {
  auto starts = [&](std::initializer_list<int> sig, std::size_t at = 0) {
    if (b.size() < at + sig.size()) return false;
    std::size_t i = at;
    for (const int s : sig)
      if (b[i++] != s) return false;
    return true;
  };
  if (starts({0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A})) return "image/png";
  if (starts({0xFF, 0xD8, 0xFF})) return "image/jpeg";
  if (starts({'R', 'I', 'F', 'F'}) && starts({'W', 'E', 'B', 'P'}, 8)) return "image/webp";
  if (starts({0xAB, 'K', 'T', 'X', ' ', '2', '0', 0xBB})) return "image/ktx2";
  if (starts({'D', 'D', 'S', ' '})) return "image/vnd-ms.dds";
  if (starts({'f', 't', 'y', 'p'}, 4) && starts({'a', 'v', 'i', 'f'}, 8)) return "image/avif";
  return {};
}

}  // namespace fairmesh::detail
