// Check of a glTF 2.0 document against the core schema: JSON types, required
// properties, enumerations, numeric ranges, index references and the node
// hierarchy. Unknown properties are allowed (as the schema allows them); unknown
// extensions are only checked to be objects. Errors name the file and the JSON
// pointer of the offending value, like the Khronos validator does.

#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <set>

#include "fairmesh/core/error.hpp"
#include "io/gltf/gltf_document.hpp"

namespace fairmesh::detail {
namespace {

std::string describe(const Json& v) {
  auto shortened = [](std::string s) {
    if (s.size() > 40) s = s.substr(0, 37) + "...";
    return s;
  };
  switch (v.type()) {
    case Json::value_t::null:
      return "null";
    case Json::value_t::boolean:
      return std::string("a boolean (") + (v.get<bool>() ? "true" : "false") + ")";
    case Json::value_t::string:
      return "a string (" + shortened(v.dump()) + ")";
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned:
    case Json::value_t::number_float:
      return "a number (" + shortened(v.dump()) + ")";
    case Json::value_t::array:
      return "an array";
    case Json::value_t::object:
      return "an object";
    default:
      return "an unsupported value";
  }
}

// Integers are accepted up to 2^53 in magnitude (what a JSON number holds
// exactly as a double). Larger ones are refused as out of range: every later
// use converts them to sizes and offsets, where they would overflow.
constexpr double max_integer = 9007199254740992.0;  // 2^53

bool is_integral(const Json& v) {
  if (v.is_number_integer()) return true;  // also unsigned
  if (!v.is_number_float()) return false;
  const double d = v.get<double>();
  return std::isfinite(d) && std::floor(d) == d;
}

bool in_integer_range(const Json& v) {
  if (v.is_number_unsigned()) return v.get<std::uint64_t>() <= std::uint64_t{1} << 53;
  if (v.is_number_integer()) {
    const std::int64_t i = v.get<std::int64_t>();
    return i >= -(std::int64_t{1} << 53) && i <= std::int64_t{1} << 53;
  }
  return std::fabs(v.get<double>()) <= max_integer;
}

class Checker {
 public:
  Checker(const Json& root, const std::string& file) : root_(root), file_(file) {}

  void run() {
    if (!root_.is_object()) fail("", "the JSON root is " + describe(root_) + ", not an object");
    check_asset();
    common(root_, "", false);
    const Json* used = string_array(root_, "extensionsUsed", "");
    if (const Json* req = string_array(root_, "extensionsRequired", "")) {
      for (std::size_t i = 0; i < req->size(); ++i) {
        const std::string name = (*req)[i].get<std::string>();
        bool found = false;
        if (used)
          for (const Json& u : *used) found = found || u.get<std::string>() == name;
        if (!found)
          fail("/extensionsRequired/" + std::to_string(i),
               "extension '" + name + "' is required but not listed in extensionsUsed");
      }
    }
    each("accessors", [&](const Json& o, const std::string& p) { accessor(o, p); });
    each("animations", [&](const Json& o, const std::string& p) { animation(o, p); });
    each("buffers", [&](const Json& o, const std::string& p) { buffer(o, p); });
    each("bufferViews", [&](const Json& o, const std::string& p) { buffer_view(o, p); });
    each("cameras", [&](const Json& o, const std::string& p) { camera(o, p); });
    each("images", [&](const Json& o, const std::string& p) { image(o, p); });
    each("materials", [&](const Json& o, const std::string& p) { material(o, p); });
    each("meshes", [&](const Json& o, const std::string& p) { mesh(o, p); });
    each("nodes", [&](const Json& o, const std::string& p) { node(o, p); });
    each("samplers", [&](const Json& o, const std::string& p) { sampler(o, p); });
    each("scenes", [&](const Json& o, const std::string& p) { scene(o, p); });
    each("skins", [&](const Json& o, const std::string& p) { skin(o, p); });
    each("textures", [&](const Json& o, const std::string& p) { texture(o, p); });
    index(root_, "scene", "", "scenes", false);
    hierarchy();
  }

 private:
  const Json& root_;
  const std::string& file_;

  [[noreturn]] void fail(const std::string& pointer, const std::string& message) const {
    throw InputError(file_ + ": " + (pointer.empty() ? std::string("/") : pointer) + ": " +
                     message);
  }

  static const Json* find(const Json& obj, const char* key) {
    const auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }

  const Json* get(const Json& obj, const char* key, const std::string& p, bool required) const {
    const Json* v = find(obj, key);
    if (!v && required) fail(p, std::string("required property '") + key + "' is missing");
    return v;
  }

  // Top-level arrays: each element must be an object.
  template <class F>
  void each(const char* key, F&& check) {
    const Json* arr = find(root_, key);
    if (!arr) return;
    const std::string p = std::string("/") + key;
    if (!arr->is_array()) fail(p, "expected an array, got " + describe(*arr));
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const std::string ip = p + "/" + std::to_string(i);
      check(object((*arr)[i], ip), ip);
    }
  }

  const Json& object(const Json& v, const std::string& p) const {
    if (!v.is_object()) fail(p, "expected an object, got " + describe(v));
    return v;
  }

  const Json* object_prop(const Json& obj, const char* key, const std::string& p,
                          bool required = false) const {
    const Json* v = get(obj, key, p, required);
    if (v) object(*v, p + "/" + key);
    return v;
  }

  const Json* array_prop(const Json& obj, const char* key, const std::string& p, bool required,
                         std::size_t min_items = 0) const {
    const Json* v = get(obj, key, p, required);
    if (!v) return nullptr;
    if (!v->is_array()) fail(p + "/" + key, "expected an array, got " + describe(*v));
    if (v->size() < min_items)
      fail(p + "/" + key, "expected at least " + std::to_string(min_items) + " element(s)");
    return v;
  }

  void string_prop(const Json& obj, const char* key, const std::string& p,
                   bool required = false) const {
    const Json* v = get(obj, key, p, required);
    if (v && !v->is_string()) fail(p + "/" + key, "expected a string, got " + describe(*v));
  }

  void bool_prop(const Json& obj, const char* key, const std::string& p) const {
    const Json* v = find(obj, key);
    if (v && !v->is_boolean()) fail(p + "/" + key, "expected a boolean, got " + describe(*v));
  }

  std::optional<double> number_value(const Json& v, const std::string& p,
                                     std::optional<double> min = {}, bool exclusive = false,
                                     std::optional<double> max = {}) const {
    if (!v.is_number()) fail(p, "expected a number, got " + describe(v));
    const double d = v.get<double>();
    if (min && (exclusive ? !(d > *min) : !(d >= *min)))
      fail(p, "value " + v.dump() + " must be " + (exclusive ? "greater than " : "at least ") +
                  Json(*min).dump());
    if (max && !(d <= *max)) fail(p, "value " + v.dump() + " must be at most " + Json(*max).dump());
    return d;
  }

  std::optional<double> number_prop(const Json& obj, const char* key, const std::string& p,
                                    bool required = false, std::optional<double> min = {},
                                    bool exclusive = false, std::optional<double> max = {}) const {
    const Json* v = get(obj, key, p, required);
    if (!v) return std::nullopt;
    return number_value(*v, p + "/" + key, min, exclusive, max);
  }

  std::optional<std::int64_t> integer_value(const Json& v, const std::string& p,
                                            std::int64_t min = 0) const {
    if (!is_integral(v)) fail(p, "expected an integer, got " + describe(v));
    if (!in_integer_range(v)) fail(p, "value " + v.dump() + " is out of range (above 2^53)");
    const auto i = static_cast<std::int64_t>(v.get<double>());
    if (i < min) fail(p, "value " + std::to_string(i) + " must be at least " + std::to_string(min));
    return i;
  }

  std::optional<std::int64_t> integer_prop(const Json& obj, const char* key, const std::string& p,
                                           bool required = false, std::int64_t min = 0) const {
    const Json* v = get(obj, key, p, required);
    if (!v) return std::nullopt;
    return integer_value(*v, p + "/" + key, min);
  }

  std::size_t array_size(const char* array) const {
    const Json* a = find(root_, array);
    return a && a->is_array() ? a->size() : 0;
  }

  void index_value(const Json& v, const std::string& p, const char* array, std::size_t size) const {
    if (!is_integral(v)) fail(p, "expected an index (integer), got " + describe(v));
    if (!in_integer_range(v)) fail(p, "invalid index " + v.dump() + " into " + array);
    const auto i = static_cast<std::int64_t>(v.get<double>());
    if (i < 0 || static_cast<std::size_t>(i) >= size)
      fail(p, "invalid index " + std::to_string(i) + " into " + array +
                  (size == 0 ? " (there are none)"
                             : " (expected 0 to " + std::to_string(size - 1) + ")"));
  }

  void index(const Json& obj, const char* key, const std::string& p, const char* array,
             bool required) const {
    const Json* v = get(obj, key, p, required);
    if (v) index_value(*v, p + "/" + key, array, array_size(array));
  }

  void index_array(const Json& obj, const char* key, const std::string& p, const char* array,
                   bool required, std::size_t min_items, bool unique) const {
    const Json* a = array_prop(obj, key, p, required, min_items);
    if (!a) return;
    std::set<std::int64_t> seen;
    for (std::size_t i = 0; i < a->size(); ++i) {
      const std::string ip = p + "/" + key + "/" + std::to_string(i);
      index_value((*a)[i], ip, array, array_size(array));
      if (unique && !seen.insert((*a)[i].get<std::int64_t>()).second)
        fail(ip, "index " + (*a)[i].dump() + " is listed twice");
    }
  }

  void number_array(const Json& obj, const char* key, const std::string& p, std::size_t length,
                    std::optional<double> min = {}, std::optional<double> max = {}) const {
    const Json* a = array_prop(obj, key, p, false);
    if (!a) return;
    if (length != 0 && a->size() != length)
      fail(p + "/" + key,
           "expected " + std::to_string(length) + " numbers, got " + std::to_string(a->size()));
    for (std::size_t i = 0; i < a->size(); ++i)
      number_value((*a)[i], p + "/" + key + "/" + std::to_string(i), min, false, max);
  }

  const Json* string_array(const Json& obj, const char* key, const std::string& p) const {
    const Json* a = array_prop(obj, key, p, false);
    if (!a) return nullptr;
    for (std::size_t i = 0; i < a->size(); ++i)
      if (!(*a)[i].is_string())
        fail(p + "/" + key + "/" + std::to_string(i),
             "expected a string, got " + describe((*a)[i]));
    return a;
  }

  void enum_int(const Json& obj, const char* key, const std::string& p, bool required,
                std::initializer_list<int> allowed) const {
    const Json* v = get(obj, key, p, required);
    if (!v) return;
    const std::int64_t i = *integer_value(*v, p + "/" + key, INT64_MIN);
    for (const int a : allowed)
      if (a == i) return;
    std::string list;
    for (const int a : allowed) list += (list.empty() ? "" : ", ") + std::to_string(a);
    fail(p + "/" + key, "invalid value " + std::to_string(i) + " (expected one of " + list + ")");
  }

  // extensions (an object of objects), extras (anything), name (a string).
  void common(const Json& obj, const std::string& p, bool named = true) const {
    if (const Json* ext = object_prop(obj, "extensions", p)) {
      for (auto it = ext->begin(); it != ext->end(); ++it)
        if (!it.value().is_object())
          fail(p + "/extensions/" + it.key(), "expected an object, got " + describe(it.value()));
    }
    if (named) string_prop(obj, "name", p);
  }

  void check_asset() {
    const Json* asset = get(root_, "asset", "", true);
    object(*asset, "/asset");
    common(*asset, "/asset", false);
    string_prop(*asset, "version", "/asset", true);
    string_prop(*asset, "generator", "/asset");
    string_prop(*asset, "copyright", "/asset");
    string_prop(*asset, "minVersion", "/asset");
    const std::string version = (*asset)["version"].get<std::string>();
    if (version.rfind("2.", 0) != 0)
      fail("/asset/version",
           "unsupported glTF version '" + version + "' (fairmesh reads glTF 2.x)");
    if (const Json* mv = find(*asset, "minVersion")) {
      const std::string m = mv->get<std::string>();
      if (m != "2.0")
        fail("/asset/minVersion", "the asset requires glTF " + m + " (fairmesh reads glTF 2.0)");
    }
  }

  void accessor(const Json& a, const std::string& p) const {
    common(a, p);
    index(a, "bufferView", p, "bufferViews", false);
    integer_prop(a, "byteOffset", p);
    enum_int(a, "componentType", p, true, {5120, 5121, 5122, 5123, 5125, 5126});
    bool_prop(a, "normalized", p);
    integer_prop(a, "count", p, true, 1);
    string_prop(a, "type", p, true);
    const std::string type = a["type"].get<std::string>();
    const int comps = type_components(type);
    if (comps == 0)
      fail(p + "/type", "invalid accessor type '" + type +
                            "' (expected SCALAR, VEC2, VEC3, VEC4, MAT2, MAT3 or MAT4)");
    number_array(a, "min", p, static_cast<std::size_t>(comps));
    number_array(a, "max", p, static_cast<std::size_t>(comps));
    if (const Json* sp = object_prop(a, "sparse", p)) {
      const std::string sp_p = p + "/sparse";
      common(*sp, sp_p, false);
      integer_prop(*sp, "count", sp_p, true, 1);
      const Json* ind = object_prop(*sp, "indices", sp_p, true);
      common(*ind, sp_p + "/indices", false);
      index(*ind, "bufferView", sp_p + "/indices", "bufferViews", true);
      integer_prop(*ind, "byteOffset", sp_p + "/indices");
      enum_int(*ind, "componentType", sp_p + "/indices", true, {5121, 5123, 5125});
      const Json* val = object_prop(*sp, "values", sp_p, true);
      common(*val, sp_p + "/values", false);
      index(*val, "bufferView", sp_p + "/values", "bufferViews", true);
      integer_prop(*val, "byteOffset", sp_p + "/values");
    }
  }

  void animation(const Json& a, const std::string& p) const {
    common(a, p);
    const Json* samplers = array_prop(a, "samplers", p, true, 1);
    for (std::size_t i = 0; i < samplers->size(); ++i) {
      const std::string sp = p + "/samplers/" + std::to_string(i);
      const Json& s = object((*samplers)[i], sp);
      common(s, sp, false);
      index(s, "input", sp, "accessors", true);
      index(s, "output", sp, "accessors", true);
      string_prop(s, "interpolation", sp);
    }
    const Json* channels = array_prop(a, "channels", p, true, 1);
    for (std::size_t i = 0; i < channels->size(); ++i) {
      const std::string cp = p + "/channels/" + std::to_string(i);
      const Json& c = object((*channels)[i], cp);
      common(c, cp, false);
      const Json* sampler = get(c, "sampler", cp, true);
      index_value(*sampler, cp + "/sampler", "the animation's samplers", samplers->size());
      const Json* target = object_prop(c, "target", cp, true);
      common(*target, cp + "/target", false);
      index(*target, "node", cp + "/target", "nodes", false);
      string_prop(*target, "path", cp + "/target", true);
    }
  }

  void buffer(const Json& b, const std::string& p) const {
    common(b, p);
    string_prop(b, "uri", p);
    integer_prop(b, "byteLength", p, true, 1);
  }

  void buffer_view(const Json& v, const std::string& p) const {
    common(v, p);
    index(v, "buffer", p, "buffers", true);
    integer_prop(v, "byteOffset", p);
    integer_prop(v, "byteLength", p, true, 1);
    if (auto stride = integer_prop(v, "byteStride", p, false, 4)) {
      if (*stride > 252 || *stride % 4 != 0)
        fail(p + "/byteStride",
             "byteStride " + std::to_string(*stride) + " must be a multiple of 4 from 4 to 252");
    }
    integer_prop(v, "target", p, false, INT64_MIN);
  }

  void camera(const Json& c, const std::string& p) const {
    common(c, p);
    string_prop(c, "type", p, true);
    if (const Json* persp = object_prop(c, "perspective", p)) {
      const std::string pp = p + "/perspective";
      common(*persp, pp, false);
      number_prop(*persp, "aspectRatio", pp, false, 0.0, true);
      number_prop(*persp, "yfov", pp, true, 0.0, true);
      number_prop(*persp, "zfar", pp, false, 0.0, true);
      number_prop(*persp, "znear", pp, true, 0.0, true);
    }
    if (const Json* ortho = object_prop(c, "orthographic", p)) {
      const std::string op = p + "/orthographic";
      common(*ortho, op, false);
      number_prop(*ortho, "xmag", op, true);
      number_prop(*ortho, "ymag", op, true);
      number_prop(*ortho, "zfar", op, true, 0.0, true);
      number_prop(*ortho, "znear", op, true, 0.0);
    }
    const std::string type = c["type"].get<std::string>();
    if ((type == "perspective" || type == "orthographic") && !find(c, type.c_str()))
      fail(p, "camera of type '" + type + "' has no '" + type + "' object");
  }

  void image(const Json& i, const std::string& p) const {
    common(i, p);
    string_prop(i, "uri", p);
    string_prop(i, "mimeType", p);
    index(i, "bufferView", p, "bufferViews", false);
    const bool uri = find(i, "uri") != nullptr;
    const bool view = find(i, "bufferView") != nullptr;
    if (uri && view) fail(p, "both 'uri' and 'bufferView' are defined");
    if (!uri && !view) fail(p, "neither 'uri' nor 'bufferView' is defined");
  }

  void texture_info(const Json& obj, const char* key, const std::string& p) const {
    const Json* t = object_prop(obj, key, p);
    if (!t) return;
    const std::string tp = p + "/" + key;
    common(*t, tp, false);
    index(*t, "index", tp, "textures", true);
    integer_prop(*t, "texCoord", tp);
    if (std::string(key) == "normalTexture") number_prop(*t, "scale", tp);
    if (std::string(key) == "occlusionTexture")
      number_prop(*t, "strength", tp, false, 0.0, false, 1.0);
  }

  void material(const Json& m, const std::string& p) const {
    common(m, p);
    if (const Json* pbr = object_prop(m, "pbrMetallicRoughness", p)) {
      const std::string pp = p + "/pbrMetallicRoughness";
      common(*pbr, pp, false);
      number_array(*pbr, "baseColorFactor", pp, 4, 0.0, 1.0);
      texture_info(*pbr, "baseColorTexture", pp);
      number_prop(*pbr, "metallicFactor", pp, false, 0.0, false, 1.0);
      number_prop(*pbr, "roughnessFactor", pp, false, 0.0, false, 1.0);
      texture_info(*pbr, "metallicRoughnessTexture", pp);
    }
    texture_info(m, "normalTexture", p);
    texture_info(m, "occlusionTexture", p);
    texture_info(m, "emissiveTexture", p);
    number_array(m, "emissiveFactor", p, 3, 0.0, 1.0);
    string_prop(m, "alphaMode", p);
    number_prop(m, "alphaCutoff", p, false, 0.0);
    bool_prop(m, "doubleSided", p);
  }

  void attribute_map(const Json& obj, const std::string& p) const {
    for (auto it = obj.begin(); it != obj.end(); ++it)
      index_value(it.value(), p + "/" + it.key(), "accessors", array_size("accessors"));
  }

  void mesh(const Json& m, const std::string& p) const {
    common(m, p);
    number_array(m, "weights", p, 0);
    const Json* prims = array_prop(m, "primitives", p, true, 1);
    for (std::size_t i = 0; i < prims->size(); ++i) {
      const std::string pp = p + "/primitives/" + std::to_string(i);
      const Json& prim = object((*prims)[i], pp);
      common(prim, pp, false);
      attribute_map(*object_prop(prim, "attributes", pp, true), pp + "/attributes");
      index(prim, "indices", pp, "accessors", false);
      index(prim, "material", pp, "materials", false);
      enum_int(prim, "mode", pp, false, {0, 1, 2, 3, 4, 5, 6});
      if (const Json* targets = array_prop(prim, "targets", pp, false, 1)) {
        for (std::size_t t = 0; t < targets->size(); ++t) {
          const std::string tp = pp + "/targets/" + std::to_string(t);
          attribute_map(object((*targets)[t], tp), tp);
        }
      }
    }
  }

  void node(const Json& n, const std::string& p) const {
    common(n, p);
    index(n, "camera", p, "cameras", false);
    index_array(n, "children", p, "nodes", false, 1, true);
    index(n, "skin", p, "skins", false);
    index(n, "mesh", p, "meshes", false);
    number_array(n, "matrix", p, 16);
    number_array(n, "rotation", p, 4, -1.0, 1.0);
    number_array(n, "scale", p, 3);
    number_array(n, "translation", p, 3);
    number_array(n, "weights", p, 0);
    if (find(n, "matrix") && (find(n, "rotation") || find(n, "scale") || find(n, "translation")))
      fail(p, "both 'matrix' and translation/rotation/scale are defined");
  }

  void sampler(const Json& s, const std::string& p) const {
    common(s, p);
    for (const char* key : {"magFilter", "minFilter", "wrapS", "wrapT"})
      integer_prop(s, key, p, false, INT64_MIN);
  }

  void scene(const Json& s, const std::string& p) const {
    common(s, p);
    index_array(s, "nodes", p, "nodes", false, 0, true);
  }

  void skin(const Json& s, const std::string& p) const {
    common(s, p);
    index(s, "inverseBindMatrices", p, "accessors", false);
    index(s, "skeleton", p, "nodes", false);
    index_array(s, "joints", p, "nodes", true, 1, true);
  }

  void texture(const Json& t, const std::string& p) const {
    common(t, p);
    index(t, "sampler", p, "samplers", false);
    index(t, "source", p, "images", false);
  }

  // Nodes form a forest: at most one parent each and no cycles.
  void hierarchy() const {
    const std::size_t n = array_size("nodes");
    if (n == 0) return;
    const Json& nodes = root_["nodes"];
    std::vector<std::int64_t> parent(n, -1);
    for (std::size_t i = 0; i < n; ++i) {
      const Json* children = find(nodes[i], "children");
      if (!children) continue;
      for (const Json& c : *children) {
        const auto child = c.get<std::size_t>();
        if (parent[child] >= 0)
          fail("/nodes/" + std::to_string(i) + "/children", "node " + std::to_string(child) +
                                                                " is already a child of node " +
                                                                std::to_string(parent[child]));
        parent[child] = static_cast<std::int64_t>(i);
      }
    }
    // Walk up from every node; a walk longer than n steps is a cycle.
    std::vector<char> state(n, 0);  // 0 unknown, 1 on the current path, 2 reaches a root
    for (std::size_t start = 0; start < n; ++start) {
      std::vector<std::size_t> path;
      std::int64_t v = static_cast<std::int64_t>(start);
      while (v >= 0 && state[static_cast<std::size_t>(v)] == 0) {
        state[static_cast<std::size_t>(v)] = 1;
        path.push_back(static_cast<std::size_t>(v));
        v = parent[static_cast<std::size_t>(v)];
      }
      if (v >= 0 && state[static_cast<std::size_t>(v)] == 1)
        fail("/nodes/" + std::to_string(v),
             "the node hierarchy has a cycle through node " + std::to_string(v));
      for (const std::size_t u : path) state[u] = 2;
    }
  }
};

}  // namespace

void check_gltf_schema(const Json& root, const std::string& file) {
  Checker(root, file).run();
}

}  // namespace fairmesh::detail
