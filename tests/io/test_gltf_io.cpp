// glTF reading and writing: lossless round trips (checked against an independent
// decoder built on tinygltf), in-place and appended accessors, strip/fan
// conversion, quantised/sparse/interleaved data, broken inputs, atomic output,
// flattening of node instances.

#include <doctest/doctest.h>
#include <tiny_gltf.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "fairmesh/algorithms/subdivision_scene.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "fairmesh/scene/scene.hpp"
#include "io/io_internal.hpp"
#include "scene_fixtures.hpp"
#include "uv_torus_fixture.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace fairmesh;

namespace {

const fs::path samples = fs::path(FAIRMESH_SAMPLES_DIR) / "data" / "gltf";
const fs::path bad_dir = fs::path(FAIRMESH_TEST_DATA_DIR) / "gltf-bad";

fs::path tmp_dir(const std::string& name) {
  const fs::path d = fs::path(FAIRMESH_TEST_TMP_DIR) / "gltf" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void spit(const fs::path& p, const std::string& data) {
  std::ofstream out(p, std::ios::binary);
  out.write(data.data(), static_cast<std::streamsize>(data.size()));
}

std::uint32_t u32_at(const std::string& s, std::size_t at) {
  std::uint32_t v;
  std::memcpy(&v, s.data() + at, 4);
  return v;
}

void put_u32(std::string& s, std::size_t at, std::uint32_t v) {
  std::memcpy(s.data() + at, &v, 4);
}

// The JSON of a .gltf or .glb file.
json file_json(const fs::path& p) {
  const std::string bytes = slurp(p);
  if (bytes.size() >= 20 && bytes.compare(0, 4, "glTF") == 0)
    return json::parse(bytes.substr(20, u32_at(bytes, 12)));
  return json::parse(bytes);
}

// ------------------------------------------------------------ independent oracle
// tinygltf resolves buffers and images; accessors are decoded here, independently
// of fairmesh's decoder.

bool keep_image_bytes(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                      const unsigned char* bytes, int size, void*) {
  image->image.assign(bytes, bytes + size);
  return true;
}

struct Oracle {
  tinygltf::Model model;
  json doc;

  explicit Oracle(const fs::path& p) {
    tinygltf::TinyGLTF loader;
    loader.SetImageLoader(keep_image_bytes, nullptr);
    std::string err, warn;
    const bool glb = p.extension() == ".glb";
    const bool ok = glb ? loader.LoadBinaryFromFile(&model, &err, &warn, p.string())
                        : loader.LoadASCIIFromFile(&model, &err, &warn, p.string());
    INFO(p.string(), ": ", err);
    REQUIRE(ok);
    doc = file_json(p);
  }

  [[nodiscard]] std::vector<double> decode(int index) const {
    const tinygltf::Accessor& a = model.accessors[static_cast<std::size_t>(index)];
    const int comps = tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(a.type));
    const int csize =
        tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(a.componentType));
    std::vector<double> out(a.count * static_cast<std::size_t>(comps), 0.0);
    auto component = [&](const unsigned char* p, int type) -> double {
      switch (type) {
        case 5120: {
          std::int8_t v;
          std::memcpy(&v, p, 1);
          return a.normalized ? std::max(v / 127.0, -1.0) : v;
        }
        case 5121:
          return a.normalized ? *p / 255.0 : *p;
        case 5122: {
          std::int16_t v;
          std::memcpy(&v, p, 2);
          return a.normalized ? std::max(v / 32767.0, -1.0) : v;
        }
        case 5123: {
          std::uint16_t v;
          std::memcpy(&v, p, 2);
          return a.normalized ? v / 65535.0 : v;
        }
        case 5125: {
          std::uint32_t v;
          std::memcpy(&v, p, 4);
          return v;
        }
        default: {
          float v;
          std::memcpy(&v, p, 4);
          return v;
        }
      }
    };
    if (a.bufferView >= 0) {
      const tinygltf::BufferView& v = model.bufferViews[static_cast<std::size_t>(a.bufferView)];
      const unsigned char* base = model.buffers[static_cast<std::size_t>(v.buffer)].data.data() +
                                  v.byteOffset + a.byteOffset;
      const std::size_t stride =
          v.byteStride ? v.byteStride : static_cast<std::size_t>(comps * csize);
      for (std::size_t i = 0; i < a.count; ++i)
        for (int c = 0; c < comps; ++c)
          out[i * static_cast<std::size_t>(comps) + static_cast<std::size_t>(c)] =
              component(base + i * stride + static_cast<std::size_t>(c * csize), a.componentType);
    }
    if (a.sparse.isSparse) {
      const auto& iv = model.bufferViews[static_cast<std::size_t>(a.sparse.indices.bufferView)];
      const auto& vv = model.bufferViews[static_cast<std::size_t>(a.sparse.values.bufferView)];
      const unsigned char* ib = model.buffers[static_cast<std::size_t>(iv.buffer)].data.data() +
                                iv.byteOffset +
                                static_cast<std::size_t>(a.sparse.indices.byteOffset);
      const unsigned char* vb = model.buffers[static_cast<std::size_t>(vv.buffer)].data.data() +
                                vv.byteOffset +
                                static_cast<std::size_t>(a.sparse.values.byteOffset);
      const int isize = tinygltf::GetComponentSizeInBytes(
          static_cast<std::uint32_t>(a.sparse.indices.componentType));
      for (int s = 0; s < a.sparse.count; ++s) {
        const double target = component(ib + s * isize, a.sparse.indices.componentType);
        for (int c = 0; c < comps; ++c)
          out[static_cast<std::size_t>(target) * static_cast<std::size_t>(comps) +
              static_cast<std::size_t>(c)] =
              component(vb + (s * comps + c) * csize, a.componentType);
      }
    }
    return out;
  }

  [[nodiscard]] const std::vector<unsigned char>& image(std::size_t i) const {
    return model.images[i].image;
  }

  // The document with its data layout normalised away: every accessor reference
  // replaced by the accessor's description and decoded data, images by their
  // bytes, and accessors / bufferViews / buffers removed. Everything else
  // (scenes, nodes, materials, animations, skins, extras, extensions, asset) is
  // compared as it is.
  [[nodiscard]] json canonical() const {
    json j = doc;
    auto desc = [&](const json& index) {
      json d = doc["accessors"][index.get<std::size_t>()];
      d.erase("bufferView");
      d.erase("byteOffset");
      d.erase("sparse");
      d["data"] = decode(index.get<int>());
      return d;
    };
    if (j.contains("meshes"))
      for (json& m : j["meshes"])
        for (json& p : m["primitives"]) {
          for (auto& [k, v] : p["attributes"].items()) v = desc(v);
          if (p.contains("indices")) p["indices"] = desc(p["indices"]);
          if (p.contains("targets"))
            for (json& t : p["targets"])
              for (auto& [k, v] : t.items()) v = desc(v);
        }
    if (j.contains("animations"))
      for (json& a : j["animations"])
        for (json& s : a["samplers"]) {
          s["input"] = desc(s["input"]);
          s["output"] = desc(s["output"]);
        }
    if (j.contains("skins"))
      for (json& s : j["skins"])
        if (s.contains("inverseBindMatrices"))
          s["inverseBindMatrices"] = desc(s["inverseBindMatrices"]);
    if (j.contains("images"))
      for (std::size_t i = 0; i < j["images"].size(); ++i) {
        json& im = j["images"][i];
        im.erase("uri");
        im.erase("bufferView");
        im.erase("mimeType");
        const auto& bytes = image(i);
        std::uint64_t h = 1469598103934665603ull;  // FNV-1a
        for (const unsigned char b : bytes) h = (h ^ b) * 1099511628211ull;
        im["bytes"] = {bytes.size(), h};
      }
    j.erase("accessors");
    j.erase("bufferViews");
    j.erase("buffers");
    return j;
  }
};

// Scene-level equality of decoded data.
void check_same_meshes(const Scene& a, const Scene& b) {
  REQUIRE(a.meshes.size() == b.meshes.size());
  for (std::size_t m = 0; m < a.meshes.size(); ++m) {
    const Mesh& ma = a.meshes[m];
    const Mesh& mb = b.meshes[m];
    CHECK(ma.name == mb.name);
    CHECK(ma.weights == mb.weights);
    CHECK(ma.instance_count == mb.instance_count);
    REQUIRE(ma.primitives.size() == mb.primitives.size());
    for (std::size_t p = 0; p < ma.primitives.size(); ++p) {
      const Primitive& pa = ma.primitives[p];
      const Primitive& pb = mb.primitives[p];
      CHECK(pa.mode == pb.mode);
      CHECK(pa.indices == pb.indices);
      CHECK(pa.material == pb.material);
      REQUIRE(pa.attributes.size() == pb.attributes.size());
      for (std::size_t s = 0; s < pa.attributes.size(); ++s) {
        CHECK(pa.attributes[s].name == pb.attributes[s].name);
        CHECK(pa.attributes[s].component_type == pb.attributes[s].component_type);
        CHECK(pa.attributes[s].values == pb.attributes[s].values);
      }
      REQUIRE(pa.targets.size() == pb.targets.size());
      for (std::size_t t = 0; t < pa.targets.size(); ++t) {
        CHECK(pa.targets[t].name == pb.targets[t].name);
        REQUIRE(pa.targets[t].attributes.size() == pb.targets[t].attributes.size());
        for (std::size_t s = 0; s < pa.targets[t].attributes.size(); ++s)
          CHECK(pa.targets[t].attributes[s].values == pb.targets[t].attributes[s].values);
      }
    }
  }
}

// ------------------------------------------------------------ generated documents

struct Builder {
  json j = {{"asset", {{"version", "2.0"}}}};
  std::string bin;

  template <class T>
  int view(const std::vector<T>& data, int target = 0, int stride = 0) {
    while (bin.size() % 4) bin += '\0';
    json v = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", data.size() * sizeof(T)}};
    if (target) v["target"] = target;
    if (stride) v["byteStride"] = stride;
    bin.append(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(T));
    j["bufferViews"].push_back(v);
    return static_cast<int>(j["bufferViews"].size() - 1);
  }
  int accessor(json a) {
    j["accessors"].push_back(std::move(a));
    return static_cast<int>(j["accessors"].size() - 1);
  }
  int floats(const std::vector<float>& v, const char* type, int comps, bool bounds = false) {
    json a = {{"bufferView", view(v, 34962)},
              {"componentType", 5126},
              {"count", v.size() / static_cast<std::size_t>(comps)},
              {"type", type}};
    if (bounds) {
      std::vector<float> lo(static_cast<std::size_t>(comps), INFINITY), hi(lo.size(), -INFINITY);
      for (std::size_t i = 0; i < v.size(); ++i) {
        lo[i % lo.size()] = std::min(lo[i % lo.size()], v[i]);
        hi[i % lo.size()] = std::max(hi[i % lo.size()], v[i]);
      }
      a["min"] = lo;
      a["max"] = hi;
    }
    return accessor(a);
  }
  void write(const fs::path& gltf) {
    if (!bin.empty()) {
      const std::string name = gltf.stem().string() + ".bin";
      j["buffers"] = json::array({{{"byteLength", bin.size()}, {"uri", name}}});
      spit(gltf.parent_path() / name, bin);
    }
    spit(gltf, j.dump(1));
  }
};

// A unit square made of two triangles in one primitive with POSITION and NORMAL.
Builder square_document(int mesh_nodes = 1) {
  Builder b;
  const int pos = b.floats({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, "VEC3", 3, true);
  const int nrm = b.floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  const int idx =
      b.accessor({{"bufferView", b.view(std::vector<std::uint16_t>{0, 1, 2, 0, 2, 3}, 34963)},
                  {"componentType", 5123},
                  {"count", 6},
                  {"type", "SCALAR"}});
  b.j["meshes"] = json::array(
      {{{"name", "square"},
        {"primitives", json::array({{{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}}},
                                     {"indices", idx}}})}}});
  b.j["nodes"] = json::array();
  b.j["scenes"] = json::array({{{"nodes", json::array()}}});
  for (int n = 0; n < mesh_nodes; ++n) {
    b.j["nodes"].push_back({{"mesh", 0}});
    b.j["scenes"][0]["nodes"].push_back(n);
  }
  b.j["scene"] = 0;
  return b;
}

// Six vertices drawn as a strip, a fan, an indexed strip with a degenerate join,
// and lines.
Builder strip_document() {
  Builder b;
  const int pos = b.floats({0, 0, 0, 0, 1, 0, 1, 0, 0, 1, 1, 0, 2, 0, 0, 2, 1, 0}, "VEC3", 3, true);
  const int strip_idx =
      b.accessor({{"bufferView", b.view(std::vector<std::uint8_t>{0, 1, 2, 2, 3, 4, 5}, 34963)},
                  {"componentType", 5121},
                  {"count", 7},
                  {"type", "SCALAR"}});
  const int line_idx =
      b.accessor({{"bufferView", b.view(std::vector<std::uint16_t>{0, 5, 1, 4}, 34963)},
                  {"componentType", 5123},
                  {"count", 4},
                  {"type", "SCALAR"}});
  b.j["meshes"] = json::array(
      {{{"primitives",
         json::array(
             {{{"attributes", {{"POSITION", pos}}}, {"mode", 5}},                          // strip
              {{"attributes", {{"POSITION", pos}}}, {"mode", 6}},                          // fan
              {{"attributes", {{"POSITION", pos}}}, {"indices", strip_idx}, {"mode", 5}},  // joined
                                                                                           // strip
              {{"attributes", {{"POSITION", pos}}}, {"indices", line_idx}, {"mode", 1}}})}}});
  b.j["nodes"] = json::array({{{"mesh", 0}}});
  b.j["scenes"] = json::array({{{"nodes", {0}}}});
  return b;
}

struct Quantised {
  Builder builder;
  int pos = -1, target = -1, idx = -1;
};

// KHR_mesh_quantization: interleaved i16 positions and i8 normalised normals,
// u16 normalised UVs, a sparse morph target without bufferView, u32 indices.
Quantised quantised_document() {
  Quantised out;
  Builder& b = out.builder;
  b.j["extensionsUsed"] = {"KHR_mesh_quantization"};
  b.j["extensionsRequired"] = {"KHR_mesh_quantization"};
  // Interleaved: position i16 x3 (+2 padding) and normal i8 normalised x3 (+1) per vertex.
  struct Vertex {
    std::int16_t p[3];
    std::int16_t pad;
    std::int8_t n[3];
    std::int8_t pad2;
  };
  static_assert(sizeof(Vertex) == 12);
  const std::vector<Vertex> verts = {{{0, 0, 0}, 0, {0, 0, 127}, 0},
                                     {{100, 0, 0}, 0, {0, 0, 127}, 0},
                                     {{100, 200, -300}, 0, {-128, 0, 0}, 0},
                                     {{0, 200, 0}, 0, {0, 127, 0}, 0}};
  const int view = b.view(verts, 34962, 12);
  const int pos = b.accessor({{"bufferView", view},
                              {"componentType", 5122},
                              {"count", 4},
                              {"type", "VEC3"},
                              {"min", {0, 0, -300}},
                              {"max", {100, 200, 0}}});
  const int nrm = b.accessor({{"bufferView", view},
                              {"byteOffset", 8},
                              {"componentType", 5120},
                              {"normalized", true},
                              {"count", 4},
                              {"type", "VEC3"}});
  const int uv = b.accessor(
      {{"bufferView",
        b.view(std::vector<std::uint16_t>{0, 0, 65535, 0, 65535, 65535, 0, 32768}, 34962)},
       {"componentType", 5123},
       {"normalized", true},
       {"count", 4},
       {"type", "VEC2"}});
  // A sparse morph target without a base bufferView: zeros except vertex 2.
  const int sparse_idx = b.view(std::vector<std::uint8_t>{2, 0, 0, 0});
  const int sparse_val = b.view(std::vector<float>{0.5f, -0.25f, 1.0f});
  const int target =
      b.accessor({{"componentType", 5126},
                  {"count", 4},
                  {"type", "VEC3"},
                  {"min", {0.0, -0.25, 0.0}},
                  {"max", {0.5, 0.0, 1.0}},
                  {"sparse",
                   {{"count", 1},
                    {"indices", {{"bufferView", sparse_idx}, {"componentType", 5121}}},
                    {"values", {{"bufferView", sparse_val}}}}}});
  const int idx =
      b.accessor({{"bufferView", b.view(std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3}, 34963)},
                  {"componentType", 5125},
                  {"count", 6},
                  {"type", "SCALAR"}});
  b.j["meshes"] = json::array(
      {{{"primitives",
         json::array({{{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}}},
                       {"indices", idx},
                       {"targets", json::array({{{"POSITION", target}}})}}})},
        {"weights", {0.5}},
        {"extras", {{"targetNames", {"bulge"}}}}}});
  b.j["nodes"] = json::array({{{"mesh", 0}, {"scale", {0.01, 0.01, 0.01}}}});
  b.j["scenes"] = json::array({{{"nodes", {0}}}});
  out.pos = pos;
  out.target = target;
  out.idx = idx;
  return out;
}

// A scene built in code: a quad and a non-convex hexagon, with a custom attribute.
Scene cage_scene() {
  Scene s;
  Mesh m;
  m.name = "cage";
  Primitive p;
  AttributeStream pos{.name = "POSITION", .components = 3};
  // A quad and a non-convex (L-shaped) hexagon in the z = 0 plane.
  pos.values = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0,                     // quad 0-3
                2, 0, 0, 4, 0, 0, 4, 1, 0, 3, 1, 0, 3, 2, 0, 2, 2, 0};  // L 4-9
  p.attributes.push_back(pos);
  p.indices = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  p.face_sizes = {4, 6};
  AttributeStream color{
      .name = "color", .components = 3, .component_type = ComponentType::u8, .normalized = true};
  color.values.assign(30, 1.0);
  p.attributes.push_back(color);
  m.primitives.push_back(p);
  s.meshes.push_back(m);
  return s;
}

std::string error_of(const fs::path& p) {
  return fixtures::read_error(p);
}

struct Sample {
  const char* name;
  fs::path path;
};

std::vector<Sample> all_samples() {
  return {{"BoxTextured .gltf+.bin", samples / "BoxTextured-glTF/BoxTextured.gltf"},
          {"BoxTextured .glb", samples / "BoxTextured-glTF-Binary/BoxTextured.glb"},
          {"BoxTextured embedded", samples / "BoxTextured-glTF-Embedded/BoxTextured.gltf"},
          {"AnimatedMorphCube", samples / "AnimatedMorphCube-glTF/AnimatedMorphCube.gltf"},
          {"simple_skin", samples / "simple_skin/simple_skin.gltf"},
          {"suzanne (Blender 3.4.1)", samples / "suzanne_blender341.glb"}};
}

}  // namespace

TEST_CASE("the reader decodes every mesh accessor like an independent decoder") {
  for (const Sample& s : all_samples()) {
    CAPTURE(s.name);
    const Scene scene = read_scene(s.path);
    const Oracle oracle(s.path);
    CHECK(scene.warnings.empty());
    REQUIRE(scene.meshes.size() == oracle.doc["meshes"].size());
    for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
      const json& jm = oracle.doc["meshes"][m];
      for (std::size_t p = 0; p < scene.meshes[m].primitives.size(); ++p) {
        const Primitive& prim = scene.meshes[m].primitives[p];
        const json& jp = jm["primitives"][p];
        CHECK(prim.source_primitive == static_cast<int>(p));
        for (const AttributeStream& a : prim.attributes)
          CHECK(a.values == oracle.decode(jp["attributes"][a.name].get<int>()));
        const std::vector<double> idx = oracle.decode(jp["indices"].get<int>());
        CHECK(std::vector<double>(prim.indices.begin(), prim.indices.end()) == idx);
        CHECK(prim.mode == PrimitiveMode::triangles);
        CHECK(prim.source_indexed);
      }
    }
  }
}

TEST_CASE("AnimatedMorphCube: morph targets, names and weights are read") {
  const Scene s = read_scene(samples / "AnimatedMorphCube-glTF/AnimatedMorphCube.gltf");
  REQUIRE(s.meshes.size() == 1);
  const Primitive& p = s.meshes[0].primitives[0];
  REQUIRE(p.targets.size() == 2);
  // This asset has no mesh.extras.targetNames (names are tested on generated data).
  CHECK(p.targets[0].name.empty());
  REQUIRE(p.targets[0].find("POSITION") != nullptr);
  CHECK(p.targets[0].find("POSITION")->count() == 24);
  CHECK(s.meshes[0].weights == std::vector<double>{0.0, 0.0});
  CHECK(s.meshes[0].instance_count == 1);
}

TEST_CASE("pure round trips keep the document, every accessor's data and the images") {
  struct Out {
    const char* name;
    const char* file;
    bool embed;
  };
  const Out outs[] = {{".gltf + .bin", "out.gltf", false},
                      {".glb", "out.glb", false},
                      {".gltf with data URIs", "out.gltf", true}};
  int n = 0;
  for (const Sample& s : all_samples()) {
    for (const Out& o : outs) {
      CAPTURE(s.name);
      CAPTURE(o.name);
      const fs::path dir = tmp_dir("roundtrip" + std::to_string(n++));
      const Scene in = read_scene(s.path);
      const fs::path out = dir / o.file;
      write_scene(in, out, WriteOptions{.embed_buffers = o.embed});
      const Scene back = read_scene(out);
      check_same_meshes(in, back);
      CHECK(back.warnings.empty());
      const Oracle a(s.path), b(out);
      CHECK(a.canonical() == b.canonical());
      // Accessor indices are never renumbered.
      CHECK(a.doc["accessors"].size() == b.doc["accessors"].size());
      for (std::size_t k = 0; k < a.doc["accessors"].size(); ++k)
        CHECK(a.decode(static_cast<int>(k)) == b.decode(static_cast<int>(k)));
      REQUIRE(a.model.images.size() == b.model.images.size());
      for (std::size_t k = 0; k < a.model.images.size(); ++k) {
        CHECK(!a.image(k).empty());
        CHECK(a.image(k) == b.image(k));
      }
      // The output is self-contained: one buffer, embedded or beside the file.
      const json j = file_json(out);
      if (j.contains("buffers")) {
        REQUIRE(j["buffers"].size() == 1);
        if (o.embed) CHECK(j["buffers"][0]["uri"].get<std::string>().rfind("data:", 0) == 0);
        if (std::string(o.file) == "out.glb") CHECK_FALSE(j["buffers"][0].contains("uri"));
      }
      if (std::string(o.file) == "out.glb" && j.contains("images"))
        for (const json& im : j["images"]) {
          CHECK(im.contains("bufferView"));
          CHECK(im.contains("mimeType"));
        }
    }
  }
}

TEST_CASE("an unchanged single-buffer .gltf gets its buffer back byte for byte") {
  const fs::path dir = tmp_dir("identical_bin");
  const Scene in = read_scene(samples / "BoxTextured-glTF/BoxTextured.gltf");
  write_scene(in, dir / "box.gltf");
  CHECK(slurp(dir / "box.bin") == slurp(samples / "BoxTextured-glTF/BoxTextured0.bin"));
  // The image was copied next to the output, byte for byte, under its own name.
  CHECK(slurp(dir / "CesiumLogoFlat.png") ==
        slurp(samples / "BoxTextured-glTF/CesiumLogoFlat.png"));
  CHECK(file_json(dir / "box.gltf")["images"][0]["uri"] == "CesiumLogoFlat.png");
}

TEST_CASE(".gltf -> .glb -> .gltf keeps everything") {
  const fs::path dir = tmp_dir("chain");
  for (const Sample& s : all_samples()) {
    CAPTURE(s.name);
    write_scene(read_scene(s.path), dir / "a.glb");
    write_scene(read_scene(dir / "a.glb"), dir / "b.gltf");
    write_scene(read_scene(dir / "b.gltf"), dir / "c.glb");
    const Oracle src(s.path), b(dir / "b.gltf"), c(dir / "c.glb");
    CHECK(src.canonical() == b.canonical());
    CHECK(src.canonical() == c.canonical());
  }
}

TEST_CASE("the canonical comparison catches lost extras, extensions, material properties, nodes") {
  const fs::path dir = tmp_dir("negative_control");
  json base = json::parse(slurp(samples / "BoxTextured-glTF/BoxTextured.gltf"));
  base["materials"][0]["extras"] = {{"studio", "kept"}};
  base["nodes"][0]["extensions"] = {{"VENDOR_custom", {{"value", 7}}}};
  base["extensionsUsed"] = {"VENDOR_custom"};
  fs::copy_file(samples / "BoxTextured-glTF/BoxTextured0.bin", dir / "BoxTextured0.bin");
  fs::copy_file(samples / "BoxTextured-glTF/CesiumLogoFlat.png", dir / "CesiumLogoFlat.png");
  spit(dir / "base.gltf", base.dump());
  // Our writer keeps all of it ...
  write_scene(read_scene(dir / "base.gltf"), dir / "out.glb");
  const json ref = Oracle(dir / "base.gltf").canonical();
  CHECK(Oracle(dir / "out.glb").canonical() == ref);
  CHECK(file_json(dir / "out.glb")["materials"][0]["extras"]["studio"] == "kept");
  CHECK(file_json(dir / "out.glb")["nodes"][0]["extensions"]["VENDOR_custom"]["value"] == 7);
  // ... and the comparison would notice each kind of loss.
  auto changed = [&](auto mutate) {
    json j = base;
    mutate(j);
    spit(dir / "mutated.gltf", j.dump());
    return Oracle(dir / "mutated.gltf").canonical() != ref;
  };
  CHECK(changed([](json& j) { j["materials"][0].erase("extras"); }));
  CHECK(changed([](json& j) { j["nodes"][0].erase("extensions"); }));
  CHECK(
      changed([](json& j) { j["materials"][0]["pbrMetallicRoughness"].erase("metallicFactor"); }));
  CHECK(changed([](json& j) {
    j["nodes"].erase(1);
    j["nodes"][0].erase("children");
  }));
  CHECK(changed([](json& j) { j["asset"]["generator"] = "other"; }));
}

TEST_CASE("modified positions are written back with correct bounds; other accessors stay") {
  for (const char* name :
       {"AnimatedMorphCube-glTF/AnimatedMorphCube.gltf", "simple_skin/simple_skin.gltf"}) {
    CAPTURE(name);
    const fs::path dir = tmp_dir("modified");
    Scene s = read_scene(samples / name);
    const json before = file_json(samples / name);
    const int pos_accessor =
        before["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<int>();
    AttributeStream* pos = s.meshes[0].primitives[0].find("POSITION");
    REQUIRE(pos);
    for (std::size_t k = 0; k < pos->values.size(); ++k)
      pos->values[k] = pos->values[k] * 2.0 + (k % 3 == 0 ? 0.25 : -0.5);
    const std::vector<double> expected = pos->values;
    write_scene(s, dir / "out.gltf");
    const Scene back = read_scene(dir / "out.gltf");
    const std::vector<double>& got = back.meshes[0].primitives[0].find("POSITION")->values;
    REQUIRE(got.size() == expected.size());
    for (std::size_t k = 0; k < got.size(); ++k)
      CHECK(got[k] == static_cast<double>(static_cast<float>(expected[k])));
    const json after = file_json(dir / "out.gltf");
    // The only slot using the POSITION accessor changed: overwritten in place.
    CHECK(after["meshes"][0]["primitives"][0]["attributes"]["POSITION"] == pos_accessor);
    const json& acc = after["accessors"][static_cast<std::size_t>(pos_accessor)];
    for (int c = 0; c < 3; ++c) {
      double lo = INFINITY, hi = -INFINITY;
      for (std::size_t v = 0; v < got.size() / 3; ++v) {
        lo = std::min(lo, got[v * 3 + static_cast<std::size_t>(c)]);
        hi = std::max(hi, got[v * 3 + static_cast<std::size_t>(c)]);
      }
      CHECK(acc["min"][static_cast<std::size_t>(c)].get<double>() == lo);
      CHECK(acc["max"][static_cast<std::size_t>(c)].get<double>() == hi);
    }
    // Every other accessor keeps its description and data, at the same index.
    const Oracle a(samples / name), b(dir / "out.gltf");
    REQUIRE(a.doc["accessors"].size() == b.doc["accessors"].size());
    for (std::size_t k = 0; k < a.doc["accessors"].size(); ++k) {
      if (static_cast<int>(k) == pos_accessor) continue;
      CAPTURE(k);
      json da = a.doc["accessors"][k], db = b.doc["accessors"][k];
      for (json* d : {&da, &db}) d->erase("bufferView"), d->erase("byteOffset");
      CHECK(da == db);
      CHECK(a.decode(static_cast<int>(k)) == b.decode(static_cast<int>(k)));
    }
    CHECK(a.doc["animations"] == b.doc["animations"]);
    if (a.doc.contains("skins")) CHECK(a.doc["skins"] == b.doc["skins"]);
    // The old POSITION data is no longer referenced: its bufferView was dropped.
    CHECK(b.doc["bufferViews"].size() == a.doc["bufferViews"].size());
  }
}

TEST_CASE("a shared accessor is overwritten in place only when every user gets the same data") {
  const fs::path dir = tmp_dir("shared");
  Builder b = square_document();
  json prim = b.j["meshes"][0]["primitives"][0];
  b.j["meshes"][0]["primitives"].push_back(prim);  // both primitives share all accessors
  b.write(dir / "shared.gltf");
  const std::size_t accessors = b.j["accessors"].size();

  SUBCASE("same new data for both users: in place") {
    Scene s = read_scene(dir / "shared.gltf");
    for (Primitive& p : s.meshes[0].primitives) p.find("POSITION")->values[0] = -1.0;
    write_scene(s, dir / "same.gltf");
    const json j = file_json(dir / "same.gltf");
    CHECK(j["accessors"].size() == accessors);
    CHECK(j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] == 0);
    CHECK(j["meshes"][0]["primitives"][1]["attributes"]["POSITION"] == 0);
    CHECK(j["accessors"][0]["min"][0] == -1.0);
  }
  SUBCASE("one user changed: it gets a new accessor, the other keeps the original") {
    Scene s = read_scene(dir / "shared.gltf");
    s.meshes[0].primitives[1].find("POSITION")->values[0] = -1.0;
    write_scene(s, dir / "one.gltf");
    const json j = file_json(dir / "one.gltf");
    CHECK(j["accessors"].size() == accessors + 1);
    CHECK(j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] == 0);
    CHECK(j["meshes"][0]["primitives"][1]["attributes"]["POSITION"] == accessors);
    CHECK(j["accessors"][0]["min"][0] == 0.0);
    const Scene back = read_scene(dir / "one.gltf");
    CHECK(back.meshes[0].primitives[0].find("POSITION")->values[0] == 0.0);
    CHECK(back.meshes[0].primitives[1].find("POSITION")->values[0] == -1.0);
  }
  SUBCASE("different new data for both users: two new accessors, the original stays valid") {
    Scene s = read_scene(dir / "shared.gltf");
    s.meshes[0].primitives[0].find("POSITION")->values[0] = -1.0;
    s.meshes[0].primitives[1].find("POSITION")->values[0] = -2.0;
    write_scene(s, dir / "two.gltf");
    const json j = file_json(dir / "two.gltf");
    CHECK(j["accessors"].size() == accessors + 2);
    const Scene back = read_scene(dir / "two.gltf");
    CHECK(back.meshes[0].primitives[0].find("POSITION")->values[0] == -1.0);
    CHECK(back.meshes[0].primitives[1].find("POSITION")->values[0] == -2.0);
  }
}

TEST_CASE("triangle strips and fans become triangle lists; lines pass through") {
  const fs::path dir = tmp_dir("strips");
  Builder b = strip_document();
  b.write(dir / "strips.gltf");

  Scene s = read_scene(dir / "strips.gltf");
  const auto& prims = s.meshes[0].primitives;
  REQUIRE(prims.size() == 4);
  // Strip over 6 vertices: p_i = {v_i, v_{i+1+i%2}, v_{i+2-i%2}}.
  CHECK(prims[0].mode == PrimitiveMode::triangles);
  CHECK(prims[0].indices == std::vector<std::uint32_t>{0, 1, 2, 1, 3, 2, 2, 3, 4, 3, 5, 4});
  CHECK_FALSE(prims[0].source_indexed);
  // Fan: p_i = {v_{i+1}, v_{i+2}, v_0}.
  CHECK(prims[1].mode == PrimitiveMode::triangles);
  CHECK(prims[1].indices == std::vector<std::uint32_t>{1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5, 0});
  // Indexed strip with repeated vertices: the degenerate joining triangles are dropped.
  // {0,1,2} {1,2,2}x {2,2,3}x {2,4,3} {3,4,5}
  CHECK(prims[2].indices == std::vector<std::uint32_t>{0, 1, 2, 2, 4, 3, 3, 4, 5});
  CHECK(prims[2].source_indexed);
  // Lines keep their mode and indices.
  CHECK(prims[3].mode == PrimitiveMode::lines);
  CHECK(prims[3].indices == std::vector<std::uint32_t>{0, 5, 1, 4});
  CHECK_FALSE(prims[3].is_surface());

  // Unchanged: the strips are written back as they were.
  write_scene(s, dir / "same.gltf");
  const json same = file_json(dir / "same.gltf");
  CHECK(same["meshes"] == b.j["meshes"]);

  // Changed connectivity: a triangle list with the smallest index type.
  s.meshes[0].primitives[0].indices = {0, 2, 1, 1, 2, 3};
  write_scene(s, dir / "changed.gltf");
  const json changed = file_json(dir / "changed.gltf");
  const json& p0 = changed["meshes"][0]["primitives"][0];
  CHECK(p0["mode"] == 4);
  REQUIRE(p0.contains("indices"));
  CHECK(changed["accessors"][p0["indices"].get<std::size_t>()]["componentType"] == 5121);
  CHECK(changed["meshes"][0]["primitives"][3] == b.j["meshes"][0]["primitives"][3]);
  const Scene back = read_scene(dir / "changed.gltf");
  CHECK(back.meshes[0].primitives[0].indices == std::vector<std::uint32_t>{0, 2, 1, 1, 2, 3});
  CHECK(back.meshes[0].primitives[1].indices == prims[1].indices);
}

TEST_CASE("quantised, interleaved, sparse and bufferView-less accessors") {
  const fs::path dir = tmp_dir("quantised");
  const Quantised doc = quantised_document();
  Builder b = doc.builder;
  const int pos = doc.pos, target = doc.target, idx = doc.idx;
  b.write(dir / "q.gltf");

  Scene s = read_scene(dir / "q.gltf");
  const Primitive& p = s.meshes[0].primitives[0];
  const AttributeStream* P = p.find("POSITION");
  const AttributeStream* N = p.find("NORMAL");
  const AttributeStream* T = p.find("TEXCOORD_0");
  REQUIRE((P && N && T));
  CHECK(P->component_type == ComponentType::i16);
  CHECK_FALSE(P->normalized);
  CHECK(P->values == std::vector<double>{0, 0, 0, 100, 0, 0, 100, 200, -300, 0, 200, 0});
  CHECK(N->component_type == ComponentType::i8);
  CHECK(N->normalized);
  CHECK(N->at(0, 2) == 1.0);
  CHECK(N->at(2, 0) == -1.0);  // -128 clamps to -1
  CHECK(N->at(3, 1) == 1.0);
  CHECK(T->at(3, 1) == 32768.0 / 65535.0);
  REQUIRE(p.targets.size() == 1);
  CHECK(p.targets[0].name == "bulge");
  CHECK(p.targets[0].find("POSITION")->values ==
        std::vector<double>{0, 0, 0, 0, 0, 0, 0.5, -0.25, 1.0, 0, 0, 0});

  // Unchanged: every accessor is kept, including the interleaved view.
  write_scene(s, dir / "same.gltf");
  const json same = file_json(dir / "same.gltf");
  CHECK(same["accessors"] == b.j["accessors"]);
  CHECK(same["meshes"] == b.j["meshes"]);

  // Changed: re-quantised exactly in the stream's own format.
  AttributeStream* Pm = s.meshes[0].primitives[0].find("POSITION");
  Pm->values[0] = 7.4;  // rounds to 7 in i16
  AttributeStream* Nm = s.meshes[0].primitives[0].find("NORMAL");
  Nm->values[1] = 0.6;  // i8 normalised: round(76.2) = 76 -> 76/127
  Nm->values[2] = 0.8;  // round(101.6) = 102
  s.meshes[0].primitives[0].targets[0].attributes[0].values[0] = 0.125;
  write_scene(s, dir / "changed.gltf");
  const Scene back = read_scene(dir / "changed.gltf");
  const Primitive& q = back.meshes[0].primitives[0];
  CHECK(q.find("POSITION")->values[0] == 7.0);
  CHECK(q.find("POSITION")->component_type == ComponentType::i16);
  CHECK(q.find("NORMAL")->values[1] == 76.0 / 127.0);
  CHECK(q.find("NORMAL")->values[2] == 102.0 / 127.0);
  CHECK(q.find("NORMAL")->values[3] == N->values[3]);
  CHECK(q.find("TEXCOORD_0")->values == T->values);
  CHECK(q.targets[0].find("POSITION")->values[0] == 0.125);
  CHECK(q.targets[0].name == "bulge");
  const json changed = file_json(dir / "changed.gltf");
  // Bounds of an integer accessor are raw integers.
  CHECK(changed["accessors"][pos]["min"] == json({0, 0, -300}));
  CHECK(changed["accessors"][pos]["max"] == json({100, 200, 0}));
  CHECK(changed["accessors"][pos]["min"][0].is_number_integer());
  // Positions of 6 bytes are padded to a 4-byte aligned stride.
  const json& pv =
      changed["bufferViews"][changed["accessors"][pos]["bufferView"].get<std::size_t>()];
  CHECK(pv["byteStride"] == 8);
  // The sparse target was rewritten dense, with bounds.
  CHECK_FALSE(changed["accessors"][target].contains("sparse"));
  CHECK(changed["accessors"][target]["min"] == json({0.0, -0.25, 0.0}));
  CHECK(changed["accessors"][target]["max"] == json({0.5, 0.0, 1.0}));
  // The unchanged index accessor (u32) was kept as it is; only its bufferView was
  // renumbered, because the views nobody references any more were dropped.
  json kept = changed["accessors"][idx], orig = b.j["accessors"][idx];
  kept.erase("bufferView");
  orig.erase("bufferView");
  CHECK(kept == orig);
  CHECK(Oracle(dir / "changed.gltf").decode(idx) == std::vector<double>{0, 1, 2, 0, 2, 3});
  // Kept: the UV and index views; new: position, normal, target. The interleaved
  // view and the two sparse views were dropped.
  CHECK(changed["bufferViews"].size() == 2 + 3);
  for (const json& v : changed["bufferViews"]) CHECK(v.value("byteStride", 0) != 12);

  // A value the integer type cannot hold is stored as float rather than clamped.
  Pm->values[0] = 40000.5;
  write_scene(s, dir / "promoted.gltf");
  const Scene promoted = read_scene(dir / "promoted.gltf");
  CHECK(promoted.meshes[0].primitives[0].find("POSITION")->component_type == ComponentType::f32);
  CHECK(promoted.meshes[0].primitives[0].find("POSITION")->values[0] == 40000.5);
}

TEST_CASE("each file of tests/data/gltf-bad gives an InputError naming the file and the problem") {
  struct Case {
    const char* file;
    std::vector<const char*> words;
  };
  const Case cases[] = {
      {"BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb", {"POSITION", "non-finite"}},
      {"IndexOutOfRange/AllIndicesOutOfRange.gltf", {"/indices", "index 65535", "out of range"}},
      {"IndexOutOfRange/IndexOutOfRange.gltf",
       {"/indices", "index 255", "out of range", "24 vertices"}},
      {"MissingBin/BoxTextured.gltf", {"/buffers/0/uri", "BoxTextured0.bin", "not found"}},
      {"wrongTypes/badArray.gltf", {"/meshes/0/primitives", "expected an array"}},
      {"wrongTypes/badExtension.gltf", {"KHR_texture_transform", "expected an object"}},
      {"wrongTypes/badNumber.gltf", {"/materials/0/normalTexture", "'index' is missing"}},
      {"wrongTypes/badObject.gltf", {"/materials/0/pbrMetallicRoughness", "expected an object"}},
      {"wrongTypes/badString.gltf", {"/scenes/0/name", "expected a string"}},
      {"wrongTypes/badUint.gltf", {"baseColorTexture/index", "invalid index -1"}},
  };
  std::size_t tested = 0;
  for (const Case& c : cases) {
    const fs::path p = bad_dir / c.file;
    const std::string msg = error_of(p);
    CAPTURE(msg);
    CHECK(msg.find(p.string()) == 0);
    CHECK(msg.find('\n') == std::string::npos);
    for (const char* w : c.words) CHECK(msg.find(w) != std::string::npos);
    ++tested;
  }
  // Every bad file is covered.
  std::size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(bad_dir))
    if (e.path().extension() == ".gltf" || e.path().extension() == ".glb") ++files;
  CHECK(files == tested);
}

TEST_CASE("broken containers and documents give InputError, never a crash") {
  const fs::path dir = tmp_dir("broken");
  const std::string glb = slurp(samples / "BoxTextured-glTF-Binary/BoxTextured.glb");
  const std::string gltf = slurp(samples / "BoxTextured-glTF/BoxTextured.gltf");
  fs::copy_file(samples / "BoxTextured-glTF/BoxTextured0.bin", dir / "BoxTextured0.bin");
  auto expect = [&](const std::string& name, const std::string& data,
                    std::vector<const char*> words) {
    const fs::path p = dir / name;
    spit(p, data);
    const std::string msg = error_of(p);
    CAPTURE(name);
    CAPTURE(msg);
    CHECK(msg.find(p.string()) == 0);
    for (const char* w : words) CHECK(msg.find(w) != std::string::npos);
  };
  expect("empty.glb", "", {"empty"});
  expect("empty.gltf", "", {"empty"});
  expect("short.glb", glb.substr(0, 7), {"truncated", "12"});
  expect("truncated.glb", glb.substr(0, glb.size() / 2), {"truncated", "header declares"});
  {
    std::string g = glb;
    g[0] = 'x';
    expect("magic.glb", g, {"not a GLB", "magic"});
  }
  {
    std::string g = glb;
    put_u32(g, 4, 1);
    expect("version.glb", g, {"version 1"});
  }
  {
    std::string g = glb;
    put_u32(g, 12, u32_at(g, 12) + 1000000);
    expect("chunk.glb", g, {"chunk 0", "declares"});
  }
  {
    std::string g = glb;
    const std::size_t bin_at = 20 + u32_at(g, 12);
    put_u32(g, bin_at, u32_at(g, bin_at) + 8);
    expect("binchunk.glb", g, {"chunk 1", "declares"});
  }
  {
    std::string g = glb;
    put_u32(g, 16, 0x12345678);
    expect("firstchunk.glb", g, {"first GLB chunk"});
  }
  expect("json.gltf", gltf.substr(0, gltf.size() / 2), {"invalid JSON", "line"});
  expect("notobject.gltf", "[1, 2, 3]", {"not an object"});
  expect("noasset.gltf", "{}", {"'asset' is missing"});
  expect("version1.gltf", R"({"asset": {"version": "1.0"}})", {"unsupported glTF version"});
  {
    json j = json::parse(gltf);
    j["accessors"][2]["count"] = 1000;
    expect("pastend.gltf", j.dump(), {"/accessors/2", "needs", "bufferView 1"});
  }
  {
    json j = json::parse(gltf);
    j["bufferViews"][1]["byteLength"] = 100000;
    expect("viewpastend.gltf", j.dump(), {"/bufferViews/1", "exceeds"});
  }
  {
    json j = json::parse(gltf);
    j["buffers"][0]["byteLength"] = 841;
    expect("buffersize.gltf", j.dump(), {"/buffers/0", "840 bytes", "841"});
  }
  {
    json j = json::parse(gltf);
    j["accessors"][1]["count"] = 20;
    expect("countmismatch.gltf", j.dump(),
           {"/meshes/0/primitives/0/attributes/NORMAL", "20 elements"});
  }
  {
    json j = json::parse(gltf);
    j["nodes"][1]["children"] = {0};
    expect("cycle.gltf", j.dump(), {"cycle"});
  }
  {
    json j = json::parse(gltf);
    j["buffers"][0]["uri"] = "data:application/octet-stream;base64,AAAA";
    expect("datauri.gltf", j.dump(), {"/buffers/0/uri", "data URI"});
  }
  {
    // Draco-compressed primitive without fallback data.
    json j = json::parse(gltf);
    j["extensionsUsed"] = {"KHR_draco_mesh_compression"};
    j["meshes"][0]["primitives"][0]["extensions"] = {
        {"KHR_draco_mesh_compression", {{"bufferView", 0}, {"attributes", {{"POSITION", 0}}}}}};
    j["accessors"][2].erase("bufferView");
    j["accessors"][2].erase("byteOffset");
    // (The view holds positions, not a Draco stream.)
    expect("draco.gltf", j.dump(),
           {"KHR_draco_mesh_compression", "/meshes/0/primitives/0", "corrupt Draco stream"});
    j["extensionsRequired"] = {"KHR_draco_mesh_compression"};
    expect("draco_required.gltf", j.dump(), {"corrupt Draco stream"});
  }
  {
    // A meshopt view whose compressed range lies outside its buffer.
    json j = json::parse(gltf);
    j["extensionsUsed"] = {"EXT_meshopt_compression"};
    j["extensionsRequired"] = {"EXT_meshopt_compression"};
    j["bufferViews"][0]["extensions"] = {
        {"EXT_meshopt_compression",
         {{"buffer", 0},
          {"byteOffset", 4},
          {"byteLength", 1000000},
          {"byteStride", 4},
          {"count", j["bufferViews"][0]["byteLength"].get<int>() / 4},
          {"mode", "ATTRIBUTES"}}}};
    expect("meshopt.gltf", j.dump(), {"EXT_meshopt_compression", "out of range"});
  }
  {
    std::string deep = R"({"asset": {"version": "2.0"}, "extras": )";
    deep += std::string(100000, '[') + std::string(100000, ']') + "}";
    expect("deep.gltf", deep, {"nested deeper than 512"});
  }
  {
    // A bufferView-less accessor may not claim more elements than any stored one.
    json j = json::parse(gltf);
    j["accessors"].push_back({{"componentType", 5126}, {"count", 1u << 28}, {"type", "MAT4"}});
    j["meshes"][0]["primitives"][0]["targets"] = {{{"POSITION", j["accessors"].size() - 1}}};
    expect("hugezeros.gltf", j.dump(), {"/accessors/4/count", "without a bufferView"});
  }
  {
    ReadOptions small{.max_elements = 10};
    CHECK_THROWS_AS(read_scene(samples / "BoxTextured-glTF/BoxTextured.gltf", small), InputError);
  }
}

TEST_CASE("a Draco primitive with uncompressed fallback is read from the fallback") {
  const fs::path dir = tmp_dir("draco_fallback");
  Builder b = square_document();
  b.j["extensionsUsed"] = {"KHR_draco_mesh_compression"};
  const int compressed = b.view(std::vector<std::uint8_t>{1, 2, 3, 4});
  b.j["meshes"][0]["primitives"][0]["extensions"] = {
      {"KHR_draco_mesh_compression",
       {{"bufferView", compressed}, {"attributes", {{"POSITION", 0}, {"NORMAL", 1}}}}}};
  b.write(dir / "d.gltf");
  Scene s = read_scene(dir / "d.gltf");
  CHECK(s.meshes[0].primitives[0].find("POSITION")->values[3] == 1.0);
  // Unchanged: the compressed copy stays valid and is kept.
  write_scene(s, dir / "same.gltf");
  json j = file_json(dir / "same.gltf");
  CHECK(j["meshes"][0]["primitives"][0]["extensions"].contains("KHR_draco_mesh_compression"));
  CHECK(j["bufferViews"].size() == b.j["bufferViews"].size());
  // Changed, written uncompressed: the stale compressed copy and its declaration are
  // dropped. (With the default --compress keep it would be re-encoded: see
  // test_gltf_compression.cpp.)
  s.meshes[0].primitives[0].find("POSITION")->values[0] = 0.5;
  write_scene(s, dir / "changed.gltf", {.compression = WriteCompression::none});
  j = file_json(dir / "changed.gltf");
  CHECK_FALSE(j["meshes"][0]["primitives"][0].contains("extensions"));
  CHECK_FALSE(j.contains("extensionsUsed"));
  CHECK(j["bufferViews"].size() == b.j["bufferViews"].size() - 1);
  CHECK(read_scene(dir / "changed.gltf").meshes[0].primitives[0].find("POSITION")->values[0] ==
        0.5);
}

TEST_CASE("a missing image is a warning; the reference is kept") {
  const fs::path dir = tmp_dir("missing_image");
  json j = json::parse(slurp(samples / "BoxTextured-glTF/BoxTextured.gltf"));
  fs::copy_file(samples / "BoxTextured-glTF/BoxTextured0.bin", dir / "BoxTextured0.bin");
  spit(dir / "box.gltf", j.dump());
  const Scene s = read_scene(dir / "box.gltf");
  REQUIRE(s.warnings.size() == 1);
  CHECK(s.warnings[0].find("CesiumLogoFlat.png") != std::string::npos);
  write_scene(s, dir / "out.glb");
  CHECK(file_json(dir / "out.glb")["images"][0]["uri"] == "CesiumLogoFlat.png");
}

TEST_CASE("images: copied next to a .gltf written elsewhere, embedded in a .glb") {
  const fs::path dir = tmp_dir("images");
  fs::create_directories(dir / "src" / "tex");
  json j = json::parse(slurp(samples / "BoxTextured-glTF/BoxTextured.gltf"));
  j["images"][0]["uri"] = "tex/Cesium%20Logo.png";
  fs::copy_file(samples / "BoxTextured-glTF/BoxTextured0.bin", dir / "src" / "BoxTextured0.bin");
  fs::copy_file(samples / "BoxTextured-glTF/CesiumLogoFlat.png",
                dir / "src" / "tex" / "Cesium Logo.png");
  spit(dir / "src" / "box.gltf", j.dump());
  const std::string png = slurp(samples / "BoxTextured-glTF/CesiumLogoFlat.png");
  const Scene s = read_scene(dir / "src" / "box.gltf");
  fs::create_directories(dir / "out");
  write_scene(s, dir / "out" / "box.gltf");
  CHECK(slurp(dir / "out" / "tex" / "Cesium Logo.png") == png);
  CHECK(file_json(dir / "out" / "box.gltf")["images"][0]["uri"] == "tex/Cesium%20Logo.png");
  // A different file already there is not overwritten.
  fs::create_directories(dir / "out2" / "tex");
  spit(dir / "out2" / "tex" / "Cesium Logo.png", "something else");
  write_scene(s, dir / "out2" / "box.gltf");
  CHECK(slurp(dir / "out2" / "tex" / "Cesium Logo.png") == "something else");
  const std::string uri = file_json(dir / "out2" / "box.gltf")["images"][0]["uri"];
  CHECK(uri == "tex/Cesium%20Logo_1.png");
  CHECK(slurp(dir / "out2" / "tex" / "Cesium Logo_1.png") == png);
  // GLB: the image moves into a bufferView with its media type, bytes unchanged.
  write_scene(s, dir / "out" / "box.glb");
  const Oracle g(dir / "out" / "box.glb");
  CHECK(g.doc["images"][0]["mimeType"] == "image/png");
  CHECK(std::string(g.image(0).begin(), g.image(0).end()) == png);
}

TEST_CASE("failed writes leave no partial files") {
  const fs::path dir = tmp_dir("atomic");
  const Scene s = read_scene(samples / "BoxTextured-glTF/BoxTextured.gltf");
  CHECK_THROWS_AS(write_scene(s, dir / "missing" / "out.gltf"), OutputError);
  CHECK_FALSE(fs::exists(dir / "missing"));
  // The .bin cannot be written (a folder is in the way): neither file appears.
  fs::create_directories(dir / "out.bin");
  CHECK_THROWS_AS(write_scene(s, dir / "out.gltf"), OutputError);
  CHECK_FALSE(fs::exists(dir / "out.gltf"));
  std::size_t entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) entries += e.path().filename() != "out.bin";
  CHECK(entries == 0);
  // An existing output is left untouched on failure.
  spit(dir / "out.gltf", "old");
  CHECK_THROWS_AS(write_scene(s, dir / "out.gltf"), OutputError);
  CHECK(slurp(dir / "out.gltf") == "old");
  // Inconsistent scenes are refused before anything is written.
  Scene broken = s;
  broken.meshes[0].primitives[0].find("NORMAL")->values.pop_back();
  CHECK_THROWS_AS(write_scene(broken, dir / "broken.glb"), OutputError);
  Scene nan = s;
  nan.meshes[0].primitives[0].find("POSITION")->values[4] = NAN;
  CHECK_THROWS_AS(write_scene(nan, dir / "nan.glb"), OutputError);
  CHECK_FALSE(fs::exists(dir / "broken.glb"));
  CHECK_FALSE(fs::exists(dir / "nan.glb"));
}

TEST_CASE("scenes built in code become a minimal valid glTF") {
  const fs::path dir = tmp_dir("built");
  const Scene s = cage_scene();
  write_scene(s, dir / "built.gltf");
  const json j = file_json(dir / "built.gltf");
  CHECK(j["asset"]["version"] == "2.0");
  CHECK(j["asset"]["generator"].get<std::string>().rfind("fairmesh ", 0) == 0);
  CHECK(j["scene"] == 0);
  CHECK(j["scenes"][0]["nodes"] == json({0}));
  CHECK(j["nodes"][0]["mesh"] == 0);
  CHECK(j["nodes"][0]["name"] == "cage");
  // Not a valid glTF semantic: written as an application-specific attribute.
  CHECK(j["meshes"][0]["primitives"][0]["attributes"].contains("_color"));
  const Scene back = read_scene(dir / "built.gltf");
  const Primitive& q = back.meshes[0].primitives[0];
  REQUIRE(q.indices.size() == 3 * (2 + 4));
  // The triangles cover the polygons exactly (area 1 + 3) with consistent +z winding.
  double area = 0;
  for (std::size_t t = 0; t < q.indices.size(); t += 3) {
    const auto* P = q.find("POSITION");
    const double ax = P->at(q.indices[t], 0), ay = P->at(q.indices[t], 1);
    const double bx = P->at(q.indices[t + 1], 0), by = P->at(q.indices[t + 1], 1);
    const double cx = P->at(q.indices[t + 2], 0), cy = P->at(q.indices[t + 2], 1);
    const double a = 0.5 * ((bx - ax) * (cy - ay) - (by - ay) * (cx - ax));
    CHECK(a > 0);
    area += a;
  }
  CHECK(area == doctest::Approx(4.0));
  CHECK(q.find("_color")->component_type == ComponentType::u8);
  CHECK(q.find("_color")->values == std::vector<double>(30, 1.0));
}

TEST_CASE("mesh instances and flattening bake node transforms, morph weights and mirroring") {
  const fs::path dir = tmp_dir("flatten");
  Builder b = square_document(0);
  b.j["meshes"][0]["weights"] = {0.5};
  const int target = b.floats({0, 0, 2, 0, 0, 2, 0, 0, 2, 0, 0, 2}, "VEC3", 3, true);
  b.j["meshes"][0]["primitives"][0]["targets"] = json::array({{{"POSITION", target}}});
  b.j["nodes"] = json::array({{{"mesh", 0}, {"translation", {10, 0, 0}}},
                              {{"scale", {-1, 1, 1}}, {"children", {2}}},
                              {{"mesh", 0}, {"weights", {0.0}}, {"translation", {0, 5, 0}}},
                              {{"mesh", 0}}});  // not in the scene
  b.j["scenes"] = json::array({{{"nodes", {0, 1}}}});
  b.j["scene"] = 0;
  b.write(dir / "inst.gltf");
  const Scene s = read_scene(dir / "inst.gltf");
  CHECK(s.meshes[0].instance_count == 3);
  const std::vector<MeshInstance> inst = mesh_instances(s);
  REQUIRE(inst.size() == 2);
  CHECK(inst[0].node == 0);
  CHECK(inst[0].world[12] == 10.0);
  CHECK(inst[1].node == 2);
  CHECK(inst[1].world[0] == -1.0);
  CHECK(inst[1].world[13] == 5.0);

  // write_scene() flattens like this when a glTF scene goes to a mesh file.
  const Scene flat = detail::flatten_instances(s);
  REQUIRE(flat.meshes.size() == 1);
  REQUIRE(flat.meshes[0].primitives.size() == 2);
  const Primitive& a = flat.meshes[0].primitives[0];
  const Primitive& c = flat.meshes[0].primitives[1];
  CHECK(a.targets.empty());
  // Node 0: translated by 10 in x, the mesh's default weight 0.5 moves z by 0.5 * 2.
  CHECK(a.find("POSITION")->values == std::vector<double>{10, 0, 1, 11, 0, 1, 11, 1, 1, 10, 1, 1});
  CHECK(a.indices == std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3});
  // Node 2: mirrored by its parent (x -> -x), moved up by 5, its own weight 0.
  CHECK(c.find("POSITION")->values == std::vector<double>{0, 5, 0, -1, 5, 0, -1, 6, 0, 0, 6, 0});
  // The winding is flipped so the faces still point along their normals (+z).
  CHECK(c.indices == std::vector<std::uint32_t>{0, 2, 1, 0, 3, 2});
  CHECK(c.find("NORMAL")->values == std::vector<double>{0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1});
  for (std::size_t t = 0; t < c.indices.size(); t += 3) {
    const AttributeStream* P = c.find("POSITION");
    const std::uint32_t i = c.indices[t], j = c.indices[t + 1], k = c.indices[t + 2];
    const double z = (P->at(j, 0) - P->at(i, 0)) * (P->at(k, 1) - P->at(i, 1)) -
                     (P->at(j, 1) - P->at(i, 1)) * (P->at(k, 0) - P->at(i, 0));
    CHECK(z > 0);
  }
}

TEST_CASE("flattening a skinned mesh applies the rest pose of its joints") {
  const Scene s = read_scene(samples / "simple_skin/simple_skin.gltf");
  const Scene flat = detail::flatten_instances(s);
  REQUIRE(flat.meshes.size() == 1);
  const Primitive& p = flat.meshes[0].primitives[0];
  // Both joints sit at world (0, 1, 0) with inverse bind matrices translating by
  // (-0.5, -1, 0): every vertex moves by (-0.5, 0, 0).
  const AttributeStream* src = s.meshes[0].primitives[0].find("POSITION");
  const AttributeStream* got = p.find("POSITION");
  REQUIRE(got->values.size() == src->values.size());
  for (std::size_t v = 0; v < src->count(); ++v) {
    CHECK(got->at(v, 0) == doctest::Approx(src->at(v, 0) - 0.5));
    CHECK(got->at(v, 1) == doctest::Approx(src->at(v, 1)));
    CHECK(got->at(v, 2) == doctest::Approx(src->at(v, 2)));
  }
  CHECK(p.find("JOINTS_0") == nullptr);
  CHECK(p.find("WEIGHTS_0") == nullptr);
}

// ---------------------------------------------------- files from other exporters
// Variants seen in Blender / gltf-transform / gltfpack / DCC exporter outputs.

namespace {

// The GLB container around a document and an optional BIN chunk.
std::string glb_of(const json& j, const std::string& bin) {
  std::string text = j.dump();
  while (text.size() % 4) text += ' ';
  std::string padded = bin;
  while (padded.size() % 4) padded += '\0';
  std::string out(12, '\0');
  out.replace(0, 4, "glTF");
  put_u32(out, 4, 2);
  std::string chunk(8, '\0');
  put_u32(chunk, 0, static_cast<std::uint32_t>(text.size()));
  chunk.replace(4, 4, "JSON");
  out += chunk + text;
  if (!bin.empty()) {
    put_u32(chunk, 0, static_cast<std::uint32_t>(padded.size()));
    chunk.replace(4, 4, std::string("BIN\0", 4));
    out += chunk + padded;
  }
  put_u32(out, 8, static_cast<std::uint32_t>(out.size()));
  return out;
}

// A square whose vertex data uses every KHR_mesh_quantization / colour storage
// exporters write: u16 positions (not normalised, scaled by the node), i8
// normalised normals, u8 and u16 normalised UVs, unorm8 VEC4 and unorm16 VEC3
// colours (padded to 4-byte strides), float VEC3 colours, u8 indices.
Builder quantised_colours_document() {
  Builder b;
  b.j["extensionsUsed"] = {"KHR_mesh_quantization"};
  b.j["extensionsRequired"] = {"KHR_mesh_quantization"};
  auto acc = [&](int view, int ctype, const char* type, bool normalized, int count = 4) {
    json a = {{"bufferView", view}, {"componentType", ctype}, {"count", count}, {"type", type}};
    if (normalized) a["normalized"] = true;
    return b.accessor(a);
  };
  const int pos = acc(b.view(std::vector<std::uint16_t>{0, 0, 0, 0, 1000, 0, 0, 0, 1000, 1000, 10,
                                                        0, 0, 1000, 0, 0},
                             34962, 8),
                      5123, "VEC3", false);
  b.j["accessors"][pos]["min"] = {0, 0, 0};
  b.j["accessors"][pos]["max"] = {1000, 1000, 10};
  const int nrm =
      acc(b.view(std::vector<std::int8_t>{0, 0, 127, 0, 0, 0, 127, 0, 0, 0, 127, 0, 0, 0, 127, 0},
                 34962, 4),
          5120, "VEC3", true);
  const int uv8 =
      acc(b.view(std::vector<std::uint8_t>{0, 0, 0, 0, 255, 0, 0, 0, 255, 255, 0, 0, 0, 255, 0, 0},
                 34962, 4),
          5121, "VEC2", true);
  const int uv16 =
      acc(b.view(std::vector<std::uint16_t>{0, 0, 65535, 0, 65535, 65535, 0, 32768}, 34962), 5123,
          "VEC2", true);
  const int c8 = acc(b.view(std::vector<std::uint8_t>{255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255,
                                                      128, 51, 102, 153, 204},
                            34962),
                     5121, "VEC4", true);
  const int c16 = acc(b.view(std::vector<std::uint16_t>{65535, 0, 0, 0, 0, 65535, 0, 0, 0, 0, 65535,
                                                        0, 13107, 26214, 39321, 0},
                             34962, 8),
                      5123, "VEC3", true);
  const int cf = b.floats({1, 0, 0, 0, 1, 0, 0, 0, 1, 0.25f, 0.5f, 0.75f}, "VEC3", 3);
  const int idx =
      acc(b.view(std::vector<std::uint8_t>{0, 1, 2, 0, 2, 3}, 34963), 5121, "SCALAR", false, 6);
  b.j["meshes"] = json::array({{{"name", "quantised"},
                                {"primitives", json::array({{{"attributes",
                                                              {{"POSITION", pos},
                                                               {"NORMAL", nrm},
                                                               {"TEXCOORD_0", uv8},
                                                               {"TEXCOORD_1", uv16},
                                                               {"COLOR_0", c8},
                                                               {"COLOR_1", c16},
                                                               {"COLOR_2", cf}}},
                                                             {"indices", idx}}})}}});
  b.j["nodes"] = json::array({{{"mesh", 0}, {"scale", {0.001, 0.001, 0.001}}}});
  b.j["scenes"] = json::array({{{"nodes", {0}}}});
  b.j["scene"] = 0;
  return b;
}

// square_document() with what material-heavy exporters add: KHR_materials_*,
// KHR_texture_transform, KHR_materials_variants (root and primitive), an
// unknown vendor extension, a texture in a data URI.
Builder materials_document() {
  Builder b = square_document(1);
  b.j["images"] = json::array(
      {{{"uri",
         "data:image/"
         "png;base64,iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8BQDwAEh"
         "QGAhKmMIQAAAABJRU5ErkJggg=="}}});
  b.j["textures"] = json::array({{{"source", 0}}});
  b.j["materials"] =
      json::array({{{"name", "coat"},
                    {"pbrMetallicRoughness",
                     {{"baseColorTexture",
                       {{"index", 0},
                        {"extensions",
                         {{"KHR_texture_transform",
                           {{"offset", {0.5, 0.25}}, {"rotation", 0.3}, {"scale", {2, 2}}}}}}}}}},
                    {"extensions",
                     {{"KHR_materials_clearcoat", {{"clearcoatFactor", 0.5}}},
                      {"KHR_materials_transmission", {{"transmissionFactor", 0.25}}},
                      {"KHR_materials_ior", {{"ior", 1.4}}},
                      {"KHR_materials_sheen", {{"sheenColorFactor", {1, 0, 0}}}}}}},
                   {{"name", "plain"}, {"extensions", {{"KHR_materials_unlit", json::object()}}}}});
  json& prim = b.j["meshes"][0]["primitives"][0];
  prim["attributes"]["TEXCOORD_0"] = b.floats({0, 0, 1, 0, 1, 1, 0, 1}, "VEC2", 2);
  prim["material"] = 0;
  prim["extensions"] = {{"KHR_materials_variants",
                         {{"mappings", json::array({{{"material", 1}, {"variants", {0}}},
                                                    {{"material", 0}, {"variants", {1}}}})}}},
                        {"VENDOR_primitive_tag", {{"id", 7}}}};
  b.j["extensions"] = {{"KHR_materials_variants",
                        {{"variants", json::array({{{"name", "plain"}}, {{"name", "coated"}}})}}}};
  b.j["extensionsUsed"] = {"KHR_texture_transform",      "KHR_materials_clearcoat",
                           "KHR_materials_transmission", "KHR_materials_ior",
                           "KHR_materials_sheen",        "KHR_materials_unlit",
                           "KHR_materials_variants",     "VENDOR_primitive_tag"};
  return b;
}

// square_document() with one morph target, mesh and node weights and an
// animation of the node's weights.
Builder morph_document() {
  Builder b = square_document(1);
  const int t = b.floats({0, 0, 0.5f, 0, 0, 0, 0, 0, 0, 0, 0, 0}, "VEC3", 3, true);
  b.j["meshes"][0]["primitives"][0]["targets"] = json::array({{{"POSITION", t}}});
  b.j["meshes"][0]["weights"] = {0.5};
  b.j["nodes"][0]["weights"] = {0.25};
  // Animation data: views without a vertex-buffer target.
  const int in = b.accessor({{"bufferView", b.view(std::vector<float>{0, 1})},
                             {"componentType", 5126},
                             {"count", 2},
                             {"type", "SCALAR"},
                             {"min", {0.0}},
                             {"max", {1.0}}});
  const int out = b.accessor({{"bufferView", b.view(std::vector<float>{0, 1})},
                              {"componentType", 5126},
                              {"count", 2},
                              {"type", "SCALAR"}});
  b.j["animations"] = json::array(
      {{{"samplers", json::array({{{"input", in}, {"output", out}}})},
        {"channels",
         json::array({{{"sampler", 0}, {"target", {{"node", 0}, {"path", "weights"}}}}})}}});
  return b;
}

}  // namespace

// Writes a representative set of outputs into $FAIRMESH_GLTF_VALIDATE_DIR/outputs
// (set by the CTest fixture gltf_validator_outputs; the test gltf_validator then
// runs the Khronos validator on them), or below <tmp> when run on its own.
TEST_CASE("glTF outputs for the Khronos validator") {
  const char* env = std::getenv("FAIRMESH_GLTF_VALIDATE_DIR");
  const fs::path base = env ? fs::path(env) : fs::path(FAIRMESH_TEST_TMP_DIR) / "gltf" / "validate";
  const fs::path dir = base / "outputs";
  const fs::path in = base / "inputs";
  fs::remove_all(base);
  fs::create_directories(dir);
  fs::create_directories(in);
  int n = 0;
  auto out = [&](const std::string& name) {
    const fs::path d = dir / std::to_string(n++);
    fs::create_directories(d);
    return d / name;
  };
  for (const Sample& s : all_samples()) {
    const Scene scene = read_scene(s.path);
    const std::string stem = s.path.stem().string();
    write_scene(scene, out(stem + ".gltf"));
    write_scene(scene, out(stem + ".glb"));
    write_scene(scene, out(stem + "-embedded.gltf"), WriteOptions{.embed_buffers = true});
    Scene moved = scene;
    for (Mesh& m : moved.meshes)
      for (Primitive& p : m.primitives)
        for (double& v : p.find("POSITION")->values) v = v * 1.5 + 0.125;
    write_scene(moved, out(stem + "-moved.glb"));
    write_scene(moved, out(stem + "-moved.gltf"));
    // Materials, textures, animations, skins and morph targets beside compressed geometry.
    write_scene(scene, out(stem + "-draco.glb"),
                WriteOptions{.compression = WriteCompression::draco});
    write_scene(moved, out(stem + "-meshopt.glb"),
                WriteOptions{.compression = WriteCompression::meshopt});
    // meshopt filters: int16 octahedral normals, lossless.
    write_scene(moved, out(stem + "-meshopt-fine.glb"),
                WriteOptions{.compression = WriteCompression::meshopt,
                             .meshopt_filters = {.position = 20, .normal = 12, .texcoord = 16}});
    write_scene(moved, out(stem + "-meshopt-float.glb"),
                WriteOptions{.compression = WriteCompression::meshopt,
                             .meshopt_filters = {.float_positions = true}});
    write_scene(moved, out(stem + "-meshopt-lossless.glb"),
                WriteOptions{.compression = WriteCompression::meshopt,
                             .meshopt_filters = {.position = 0, .normal = 0, .texcoord = 0}});
  }
  {
    // Compressed inputs through every stage (default --compress keep: the outputs are
    // compressed again), and converted to the other compression or none.
    Scene t;
    t.meshes.push_back(fixtures::uv_torus::seamed_torus(16, 8));
    t.meshes[0].source_mesh = -1;
    write_scene(t, in / "draco.glb", WriteOptions{.compression = WriteCompression::draco});
    write_scene(t, in / "meshopt.glb", WriteOptions{.compression = WriteCompression::meshopt});
    const StageRegistry& reg = StageRegistry::builtin();
    for (const char* kind : {"draco", "meshopt"}) {
      const Scene src = read_scene(in / (std::string(kind) + ".glb"));
      write_scene(src, out(std::string(kind) + "-none.gltf"),
                  WriteOptions{.compression = WriteCompression::none});
      write_scene(
          src, out(std::string(kind) + "-swapped.glb"),
          WriteOptions{.compression = kind == std::string("draco") ? WriteCompression::meshopt
                                                                   : WriteCompression::draco});
      for (const std::string& stage : reg.names()) {
        Scene s = src;
        const std::string step = stage == "simplify" ? R"(, "ratio": 0.5)"
                                 : stage == "fit"    ? R"(, "levels": 1, "iterations": 2)"
                                                     : "";
        // fit needs a reference: the surface before a connectivity change.
        const std::string before = stage == "fit" ? R"({"stage": "simplify"}, )" : "";
        run_pipeline(s,
                     parse_pipeline(R"({"stages": [)" + before + R"({"stage": ")" + stage + "\"" +
                                        step + "}]}",
                                    reg, "inline"),
                     reg);
        write_scene(s, out(std::string(kind) + "-" + stage + ".glb"));
      }
    }
  }
  {
    Builder b = strip_document();
    b.write(in / "strips.gltf");
    Scene s = read_scene(in / "strips.gltf");
    write_scene(s, out("strips-same.gltf"));
    s.meshes[0].primitives[0].indices = {0, 2, 1, 1, 2, 3};
    write_scene(s, out("strips-changed.glb"));
  }
  {
    Quantised q = quantised_document();
    q.builder.write(in / "q.gltf");
    Scene s = read_scene(in / "q.gltf");
    write_scene(s, out("quantised-same.gltf"));
    s.meshes[0].primitives[0].find("POSITION")->values[0] = 7.4;
    s.meshes[0].primitives[0].find("NORMAL")->values[1] = 0.6;
    s.meshes[0].primitives[0].find("NORMAL")->values[2] = 0.8;
    s.meshes[0].primitives[0].targets[0].attributes[0].values[0] = 0.125;
    write_scene(s, out("quantised-changed.gltf"));
    s.meshes[0].primitives[0].find("POSITION")->values[0] = 40000.5;
    write_scene(s, out("quantised-promoted.glb"));
  }
  {
    const Scene s = cage_scene();
    write_scene(s, out("cage.gltf"));
    write_scene(s, out("cage.glb"));
  }
  {
    Builder b = square_document();
    json prim = b.j["meshes"][0]["primitives"][0];
    b.j["meshes"][0]["primitives"].push_back(prim);
    b.write(in / "shared.gltf");
    Scene s = read_scene(in / "shared.gltf");
    s.meshes[0].primitives[1].find("POSITION")->values[0] = -1.0;
    write_scene(s, out("shared-one-changed.gltf"));
  }
  {
    // Exporter variants (see the "compat:" test cases), changed geometry.
    quantised_colours_document().write(in / "qc.gltf");
    Scene s = read_scene(in / "qc.gltf");
    s.meshes[0].primitives[0].find("POSITION")->values[2] = 5.0;
    s.meshes[0].primitives[0].find("COLOR_0")->values[1] = 0.5;
    s.meshes[0].primitives[0].find("TEXCOORD_0")->values[0] = 0.1;
    write_scene(s, out("quantised-colours.glb"));
    materials_document().write(in / "materials.gltf");
    Scene m = read_scene(in / "materials.gltf");
    m.meshes[0].primitives[0].find("POSITION")->values[2] = 0.5;
    write_scene(m, out("materials.gltf"));
    morph_document().write(in / "morph.gltf");
    Scene t = read_scene(in / "morph.gltf");
    t.meshes[0].primitives[0].find("POSITION")->values[2] = 0.5;
    t.meshes[0].primitives[0].targets[0].attributes[0].values[5] = 0.25;
    write_scene(t, out("morph.glb"));
  }
  std::size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    files += e.path().extension() == ".gltf" || e.path().extension() == ".glb";
  CHECK(files == 6 * 10 + 2 + 3 + 2 + 1 + 3 + 2 * (2 + StageRegistry::builtin().names().size()));
}

TEST_CASE("EXT_mesh_gpu_instancing: each instance is a mesh instance") {
  const fs::path dir = tmp_dir("gpu_instancing");
  Builder b = square_document();
  const int t = b.floats({0, 0, 0, 0, 0, 3}, "VEC3", 3);
  const int r = b.floats({0, 0, 0, 1, 0, 0, 1, 0}, "VEC4", 4);  // identity, 180 deg about z
  b.j["extensionsUsed"] = {"EXT_mesh_gpu_instancing"};
  b.j["nodes"][0]["translation"] = {1, 0, 0};
  b.j["nodes"][0]["extensions"] = {
      {"EXT_mesh_gpu_instancing", {{"attributes", {{"TRANSLATION", t}, {"ROTATION", r}}}}}};
  b.write(dir / "inst.gltf");
  const Scene s = read_scene(dir / "inst.gltf");
  const std::vector<MeshInstance> inst = mesh_instances(s);
  REQUIRE(inst.size() == 2);
  // world = node (translate x by 1) * instance (T * R).
  CHECK(inst[0].world[12] == 1.0);
  CHECK(inst[0].world[14] == 0.0);
  CHECK(inst[1].world[0] == doctest::Approx(-1.0));
  CHECK(inst[1].world[5] == doctest::Approx(-1.0));
  CHECK(inst[1].world[12] == 1.0);
  CHECK(inst[1].world[14] == 3.0);
  const Scene flat = detail::flatten_instances(s);
  REQUIRE(flat.meshes[0].primitives.size() == 2);
  const AttributeStream* p1 = flat.meshes[0].primitives[1].find("POSITION");
  // Vertex (1, 1, 0) rotated by 180 degrees about z, then moved by (1, 0, 3).
  CHECK(p1->at(2, 0) == doctest::Approx(0.0));
  CHECK(p1->at(2, 1) == doctest::Approx(-1.0));
  CHECK(p1->at(2, 2) == doctest::Approx(3.0));
  // The writer keeps the instancing accessors when positions change.
  Scene moved = s;
  moved.meshes[0].primitives[0].find("POSITION")->values[0] = 0.5;
  write_scene(moved, dir / "moved.gltf");
  const json j = file_json(dir / "moved.gltf");
  CHECK(j["nodes"][0]["extensions"] == b.j["nodes"][0]["extensions"]);
  CHECK(Oracle(dir / "moved.gltf").decode(t) == std::vector<double>{0, 0, 0, 0, 0, 3});
}

TEST_CASE("bytes no accessor reads any more are dropped from shared views") {
  const fs::path dir = tmp_dir("compact");
  Builder b;
  // POSITION and NORMAL one after the other in one view, as COLLADA2GLTF writes.
  const std::vector<float> data = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0,   // positions
                                   0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};  // normals
  const int view = b.view(data, 34962);
  b.accessor({{"bufferView", view},
              {"componentType", 5126},
              {"count", 4},
              {"type", "VEC3"},
              {"min", {0, 0, 0}},
              {"max", {1, 1, 0}}});
  b.accessor({{"bufferView", view},
              {"byteOffset", 48},
              {"componentType", 5126},
              {"count", 4},
              {"type", "VEC3"}});
  const int idx =
      b.accessor({{"bufferView", b.view(std::vector<std::uint16_t>{0, 1, 2, 0, 2, 3}, 34963)},
                  {"componentType", 5123},
                  {"count", 6},
                  {"type", "SCALAR"}});
  b.j["meshes"] = json::array(
      {{{"primitives",
         json::array({{{"attributes", {{"POSITION", 0}, {"NORMAL", 1}}}, {"indices", idx}}})}}});
  b.j["nodes"] = json::array({{{"mesh", 0}}});
  b.j["scenes"] = json::array({{{"nodes", {0}}}});
  b.write(dir / "shared_view.gltf");
  Scene s = read_scene(dir / "shared_view.gltf");
  for (double& v : s.meshes[0].primitives[0].find("POSITION")->values) v += 1.0;
  write_scene(s, dir / "out.gltf");
  const json j = file_json(dir / "out.gltf");
  // The normals' view now holds only the normals; the normal accessor moved to offset 0.
  const json& normal = j["accessors"][1];
  CHECK(normal.value("byteOffset", 0) == 0);
  CHECK(j["bufferViews"][normal["bufferView"].get<std::size_t>()]["byteLength"] == 48);
  // Old view (48 of 96 bytes kept) + indices + new positions: no dead bytes.
  CHECK(j["buffers"][0]["byteLength"] == 48 + 12 + 48);
  const Scene back = read_scene(dir / "out.gltf");
  CHECK(back.meshes[0].primitives[0].find("NORMAL")->values ==
        std::vector<double>(data.begin() + 12, data.end()));
  CHECK(back.meshes[0].primitives[0].find("POSITION")->values[0] == 1.0);
}

TEST_CASE("EXT_meshopt_compression with fallback data: read from the fallback, written as asked") {
  const fs::path dir = tmp_dir("meshopt_fallback");
  Builder b = square_document();
  b.j["extensionsUsed"] = {"EXT_meshopt_compression"};
  b.j["bufferViews"][0]["extensions"] = {{"EXT_meshopt_compression",
                                          {{"buffer", 1},
                                           {"byteLength", 4},
                                           {"byteStride", 12},
                                           {"count", 4},
                                           {"mode", "ATTRIBUTES"}}}};
  b.write(dir / "m.gltf");
  json j = json::parse(slurp(dir / "m.gltf"));
  j["buffers"].push_back({{"byteLength", 4}, {"uri", "compressed.bin"}});
  spit(dir / "compressed.bin", "abcd");
  spit(dir / "m.gltf", j.dump());
  const Scene s = read_scene(dir / "m.gltf");
  CHECK(s.meshes[0].primitives[0].find("POSITION")->values ==
        std::vector<double>{0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0});
  write_scene(s, dir / "out.glb", {.compression = WriteCompression::none});
  const json o = file_json(dir / "out.glb");
  CHECK_FALSE(o.contains("extensionsUsed"));
  for (const json& v : o["bufferViews"]) CHECK_FALSE(v.contains("extensions"));
  CHECK(o["buffers"].size() == 1);
  check_same_meshes(s, read_scene(dir / "out.glb"));
}

namespace {

// Every leaf of a JSON document, as pointers into it.
void leaves(json& j, std::vector<json*>& out) {
  if (j.is_object() || j.is_array()) {
    for (auto& v : j) leaves(v, out);
  } else {
    out.push_back(&j);
  }
}

}  // namespace

TEST_CASE("random corruptions give InputError or a readable scene, never a crash") {
  const fs::path dir = tmp_dir("corrupt");
  std::uint64_t state = 0x9E3779B97F4A7C15ull;  // fixed seed: reproducible
  auto next = [&] {
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return state;
  };
  const json replacements[] = {
      -1,   0,   1,   2,      3,       255,  65536,         4294967296.0,  1e300,
      -0.5, 3.5, "x", "VEC3", nullptr, true, json::array(), json::object()};
  std::size_t read_ok = 0, rejected = 0;
  auto attempt = [&](const fs::path& p) {
    Scene s;
    try {
      s = read_scene(p);
    } catch (const InputError&) {
      ++rejected;
      return;
    }
    ++read_ok;
    try {
      write_scene(s, dir / "out.glb");
    } catch (const OutputError&) {
    }
  };
  // Structural mutations of the JSON: one leaf replaced by a value of another kind.
  for (const char* name :
       {"BoxTextured-glTF/BoxTextured.gltf", "AnimatedMorphCube-glTF/AnimatedMorphCube.gltf",
        "simple_skin/simple_skin.gltf"}) {
    const fs::path src = samples / name;
    for (const auto& e : fs::directory_iterator(src.parent_path()))
      if (e.path().extension() != ".gltf")
        fs::copy_file(e.path(), dir / e.path().filename(), fs::copy_options::overwrite_existing);
    const json original = json::parse(slurp(src));
    for (int i = 0; i < 150; ++i) {
      json j = original;
      for (int k = 0; k < 1 + static_cast<int>(next() % 3); ++k) {
        std::vector<json*> l;
        leaves(j, l);
        *l[next() % l.size()] = replacements[next() % std::size(replacements)];
      }
      spit(dir / "mutated.gltf", j.dump());
      attempt(dir / "mutated.gltf");
    }
  }
  // Byte flips and truncations of binary containers.
  for (const char* name : {"BoxTextured-glTF-Binary/BoxTextured.glb", "suzanne_blender341.glb"}) {
    const std::string original = slurp(samples / name);
    for (int i = 0; i < 150; ++i) {
      std::string g = original;
      if (i % 5 == 0) {
        g.resize(next() % g.size());
      } else {
        for (int k = 0; k < 1 + static_cast<int>(next() % 8); ++k)
          g[next() % g.size()] = static_cast<char>(next());
      }
      spit(dir / "mutated.glb", g);
      attempt(dir / "mutated.glb");
    }
  }
  MESSAGE("corrupted inputs: ", read_ok, " still readable, ", rejected, " rejected");
  CHECK(rejected > 0);
  CHECK(read_ok + rejected == 3 * 150 + 2 * 150);
}

TEST_CASE("compat: quantised positions, normals, UVs and unorm8/16 colours") {
  const fs::path dir = tmp_dir("compat_quantised");
  Builder b = quantised_colours_document();
  b.write(dir / "q.gltf");
  Scene s = read_scene(dir / "q.gltf");
  REQUIRE(s.meshes.size() == 1);
  const Primitive& p = s.meshes[0].primitives[0];
  CHECK(p.find("POSITION")->component_type == ComponentType::u16);
  CHECK(p.find("POSITION")->values ==
        std::vector<double>{0, 0, 0, 1000, 0, 0, 1000, 1000, 10, 0, 1000, 0});
  CHECK(p.find("NORMAL")->at(1, 2) == 1.0);
  CHECK(p.find("TEXCOORD_0")->at(1, 0) == 1.0);
  CHECK(p.find("TEXCOORD_1")->at(3, 1) == doctest::Approx(32768.0 / 65535.0).epsilon(1e-15));
  const AttributeStream* c8 = p.find("COLOR_0");
  const AttributeStream* c16 = p.find("COLOR_1");
  REQUIRE((c8 && c16 && p.find("COLOR_2")));
  CHECK(c8->components == 4);
  CHECK(c8->component_type == ComponentType::u8);
  CHECK(c8->normalized);
  CHECK(c8->at(3, 0) == 51.0 / 255.0);
  CHECK(c8->at(2, 3) == 128.0 / 255.0);
  CHECK(c16->components == 3);
  CHECK(c16->at(3, 1) == 26214.0 / 65535.0);
  CHECK(p.find("COLOR_2")->at(3, 2) == 0.75);
  // The world-space positions follow the node's dequantisation scale.
  const auto inst = mesh_instances(s);
  REQUIRE(inst.size() == 1);
  CHECK(inst[0].world[0] == doctest::Approx(0.001));

  // Unchanged: the .bin comes back byte for byte, the accessors untouched.
  write_scene(s, dir / "same.gltf");
  CHECK(slurp(dir / "same.bin") == b.bin);
  CHECK(file_json(dir / "same.gltf")["accessors"] == b.j["accessors"]);

  // Changed: every stream stays in its storage format, values re-quantised.
  Primitive& m = s.meshes[0].primitives[0];
  m.find("POSITION")->values[2] = 12.4;       // -> 12
  m.find("COLOR_0")->values[1] = 0.5;         // round(127.5) = 128
  m.find("COLOR_1")->values[2] = 0.25;        // round(16383.75) = 16384
  m.find("TEXCOORD_0")->values[0] = 0.1;      // round(25.5) = 26
  m.find("COLOR_0")->values[0] = 1.0 + 1e-9;  // rounds to 255: still unorm8
  m.find("COLOR_1")->values[0] = -1e-9;       // rounds to 0
  write_scene(s, dir / "changed.glb");
  const Scene back = read_scene(dir / "changed.glb");
  const Primitive& q = back.meshes[0].primitives[0];
  CHECK(q.find("POSITION")->component_type == ComponentType::u16);
  CHECK(q.find("POSITION")->values[2] == 12.0);
  CHECK(q.find("COLOR_0")->component_type == ComponentType::u8);
  CHECK(q.find("COLOR_0")->normalized);
  CHECK(q.find("COLOR_0")->values[1] == 128.0 / 255.0);
  CHECK(q.find("COLOR_0")->values[0] == 1.0);
  CHECK(q.find("COLOR_1")->values[0] == 0.0);
  CHECK(q.find("COLOR_1")->component_type == ComponentType::u16);
  CHECK(q.find("COLOR_1")->values[2] == 16384.0 / 65535.0);
  CHECK(q.find("TEXCOORD_0")->values[0] == 26.0 / 255.0);
  CHECK(q.find("NORMAL")->values == p.find("NORMAL")->values);
  const json j = file_json(dir / "changed.glb");
  CHECK(j["extensionsRequired"] == json({"KHR_mesh_quantization"}));
  CHECK(j["nodes"] == b.j["nodes"]);
  const json& pa =
      j["accessors"][j["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<std::size_t>()];
  CHECK(pa["max"] == json({1000, 1000, 12}));
  CHECK(pa["min"] == json({0, 0, 0}));
}

TEST_CASE("compat: material extensions, texture transforms and variants survive a change") {
  const fs::path dir = tmp_dir("compat_materials");
  Builder b = materials_document();
  b.write(dir / "m.gltf");
  Scene s = read_scene(dir / "m.gltf");
  for (double& v : s.meshes[0].primitives[0].find("POSITION")->values) v *= 2.0;
  for (const char* name : {"out.gltf", "out.glb"}) {
    write_scene(s, dir / name);
    const json j = file_json(dir / name);
    CHECK(j["materials"] == b.j["materials"]);
    CHECK(j["extensions"] == b.j["extensions"]);
    CHECK(j["extensionsUsed"] == b.j["extensionsUsed"]);
    CHECK(j["textures"] == b.j["textures"]);
    const json& prim = j["meshes"][0]["primitives"][0];
    CHECK(prim["extensions"] == b.j["meshes"][0]["primitives"][0]["extensions"]);
    CHECK(prim["material"] == 0);
    const Scene back = read_scene(dir / name);
    CHECK(back.meshes[0].primitives[0].find("POSITION")->values[3] == 2.0);
  }
}

TEST_CASE("compat: GLB files without a BIN chunk") {
  const fs::path dir = tmp_dir("compat_glb_nobin");
  {
    // The buffer as a data URI inside the GLB (some converters do this).
    Builder b = square_document(1);
    static const char* b64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string uri = "data:application/octet-stream;base64,";
    for (std::size_t i = 0; i < b.bin.size(); i += 3) {
      std::uint32_t n = static_cast<unsigned char>(b.bin[i]) << 16;
      if (i + 1 < b.bin.size()) n |= static_cast<unsigned char>(b.bin[i + 1]) << 8;
      if (i + 2 < b.bin.size()) n |= static_cast<unsigned char>(b.bin[i + 2]);
      uri += b64[(n >> 18) & 63];
      uri += b64[(n >> 12) & 63];
      uri += i + 1 < b.bin.size() ? b64[(n >> 6) & 63] : '=';
      uri += i + 2 < b.bin.size() ? b64[n & 63] : '=';
    }
    b.j["buffers"] = json::array({{{"byteLength", b.bin.size()}, {"uri", uri}}});
    spit(dir / "datauri.glb", glb_of(b.j, ""));
    Scene s = read_scene(dir / "datauri.glb");
    REQUIRE(s.meshes.size() == 1);
    CHECK(s.meshes[0].primitives[0].find("POSITION")->values[3] == 1.0);
    s.meshes[0].primitives[0].find("POSITION")->values[3] = 3.0;
    write_scene(s, dir / "datauri-out.glb");
    CHECK(read_scene(dir / "datauri-out.glb").meshes[0].primitives[0].find("POSITION")->values[3] ==
          3.0);
    // The output keeps its data in the BIN chunk, not a data URI.
    CHECK_FALSE(file_json(dir / "datauri-out.glb")["buffers"][0].contains("uri"));
  }
  {
    // No buffers at all: nodes only.
    const json j = {{"asset", {{"version", "2.0"}}},
                    {"nodes", json::array({{{"name", "empty"}}})},
                    {"scenes", json::array({{{"nodes", {0}}}})},
                    {"scene", 0}};
    spit(dir / "nodes.glb", glb_of(j, ""));
    const Scene s = read_scene(dir / "nodes.glb");
    CHECK(s.meshes.empty());
    write_scene(s, dir / "nodes-out.glb");
    const json back = file_json(dir / "nodes-out.glb");
    CHECK(back["nodes"] == j["nodes"]);
    CHECK_FALSE(back.contains("buffers"));
  }
}

TEST_CASE("compat: morph targets stay consistent with node weights and animations") {
  const fs::path dir = tmp_dir("compat_morph");
  Builder b = morph_document();
  b.write(dir / "m.gltf");
  {
    Scene s = read_scene(dir / "m.gltf");
    REQUIRE(s.meshes[0].primitives[0].targets.size() == 1);
    for (double& v : s.meshes[0].primitives[0].find("POSITION")->values) v += 0.5;
    write_scene(s, dir / "moved.gltf");
    const json j = file_json(dir / "moved.gltf");
    CHECK(j["nodes"] == b.j["nodes"]);
    CHECK(j["meshes"][0]["weights"] == json({0.5}));
    CHECK(j["meshes"][0]["primitives"][0]["targets"].size() == 1);
  }
  {
    // Targets dropped but the node's weights and the animation still expect one:
    // refused (an output would be invalid), nothing written.
    Scene s = read_scene(dir / "m.gltf");
    s.meshes[0].primitives[0].targets.clear();
    s.meshes[0].weights.clear();
    try {
      write_scene(s, dir / "dropped.gltf");
      FAIL("no OutputError");
    } catch (const OutputError& e) {
      const std::string what = e.what();
      CHECK(what.find("dropped.gltf") != std::string::npos);
      CHECK(what.find("0 morph targets but node 0 has 1 weights") != std::string::npos);
    }
    CHECK_FALSE(fs::exists(dir / "dropped.gltf"));
    // Without the node weights the animation is still in the way.
    Builder nb = b;
    nb.j["nodes"][0].erase("weights");
    nb.write(dir / "anim.gltf");
    Scene a = read_scene(dir / "anim.gltf");
    a.meshes[0].primitives[0].targets.clear();
    a.meshes[0].weights.clear();
    CHECK_THROWS_WITH_AS(write_scene(a, dir / "anim-out.gltf"),
                         doctest::Contains("animation 0 animates the weights of node 0"),
                         OutputError);
    // Without node weights and animations, dropping the targets is fine.
    nb.j.erase("animations");
    nb.write(dir / "plain.gltf");
    Scene c = read_scene(dir / "plain.gltf");
    c.meshes[0].primitives[0].targets.clear();
    c.meshes[0].weights.clear();
    write_scene(c, dir / "plain-out.gltf");
    const json j = file_json(dir / "plain-out.gltf");
    CHECK_FALSE(j["meshes"][0]["primitives"][0].contains("targets"));
    CHECK_FALSE(j["meshes"][0].contains("weights"));
  }
  {
    // Primitives with different target counts, or weights of the wrong length.
    Scene s = read_scene(dir / "m.gltf");
    Primitive copy = s.meshes[0].primitives[0];
    copy.targets.clear();
    copy.source_primitive = -1;
    s.meshes[0].primitives.push_back(copy);
    CHECK_THROWS_WITH_AS(write_scene(s, dir / "mixed.gltf"),
                         doctest::Contains("primitive 1 has 0 morph targets but primitive 0 has 1"),
                         OutputError);
    s.meshes[0].primitives.pop_back();
    s.meshes[0].weights = {0.1, 0.2};
    CHECK_THROWS_WITH_AS(write_scene(s, dir / "weights.gltf"),
                         doctest::Contains("2 morph weights for 1 morph targets"), OutputError);
  }
}

TEST_CASE("compat: instanced meshes, matrix and TRS nodes, several scenes") {
  const fs::path dir = tmp_dir("compat_instances");
  Builder b = square_document(0);
  b.j["nodes"] = json::array(
      {{{"mesh", 0}, {"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 2, 0, 0, 1}}},
       {{"mesh", 0}, {"translation", {0, 2, 0}}, {"rotation", {0, 0, 0.7071068, 0.7071068}}},
       {{"mesh", 0}, {"scale", {-1, 1, 1}}},
       {{"children", {0, 1}}}});
  b.j["scenes"] = json::array({{{"name", "A"}, {"nodes", {3}}}, {{"name", "B"}, {"nodes", {2}}}});
  b.j["scene"] = 1;
  b.write(dir / "i.gltf");
  Scene s = read_scene(dir / "i.gltf");
  REQUIRE(s.meshes.size() == 1);
  CHECK(s.meshes[0].instance_count == 3);
  // The default scene is "B": one mirrored instance.
  const auto inst = mesh_instances(s);
  REQUIRE(inst.size() == 1);
  CHECK(inst[0].node == 2);
  CHECK(inst[0].world[0] == -1.0);
  s.meshes[0].primitives[0].find("POSITION")->values[0] = -0.5;
  write_scene(s, dir / "out.glb");
  const json j = file_json(dir / "out.glb");
  CHECK(j["nodes"] == b.j["nodes"]);
  CHECK(j["scenes"] == b.j["scenes"]);
  CHECK(j["scene"] == 1);
  CHECK(j["meshes"].size() == 1);
}

TEST_CASE("compat: subdivision keeps unorm8/16 colours and normalised UVs in their storage") {
  const fs::path dir = tmp_dir("compat_subdivide");
  quantised_colours_document().write(dir / "q.gltf");
  Scene s = read_scene(dir / "q.gltf");
  const SubdivideMeshReport r = subdivide_mesh(s.meshes[0], SubdivideMeshOptions{});
  CHECK(r.output_vertices > 4);
  const Primitive& p = s.meshes[0].primitives[0];
  for (const char* name : {"COLOR_0", "COLOR_1", "TEXCOORD_0", "TEXCOORD_1"}) {
    INFO(name);
    const AttributeStream* a = p.find(name);
    REQUIRE(a);
    CHECK(a->normalized);
    CHECK(a->component_type != ComponentType::f32);
    for (const double v : a->values) CHECK((v >= 0.0 && v <= 1.0 + 1e-12));
  }
  CHECK(p.find("COLOR_2")->component_type == ComponentType::f32);
  write_scene(s, dir / "sub.glb");
  const Scene back = read_scene(dir / "sub.glb");
  const Primitive& q = back.meshes[0].primitives[0];
  CHECK(q.find("COLOR_0")->component_type == ComponentType::u8);
  CHECK(q.find("COLOR_1")->component_type == ComponentType::u16);
  CHECK(q.find("TEXCOORD_0")->component_type == ComponentType::u8);
  CHECK(q.find("TEXCOORD_1")->component_type == ComponentType::u16);
  // Re-quantised to the nearest step of the storage type.
  const AttributeStream* c = p.find("COLOR_0");
  for (std::size_t k = 0; k < c->values.size(); ++k)
    CHECK(q.find("COLOR_0")->values[k] == std::nearbyint(c->values[k] * 255.0) / 255.0);
}

TEST_CASE("compat: a mesh with only degenerate triangles is left alone by the subdivide stage") {
  // Exporters sometimes write placeholder primitives whose triangles repeat a
  // corner; the other meshes of the file are still subdivided.
  const fs::path dir = tmp_dir("compat_degenerate");
  Builder b = square_document(1);
  const int degenerate =
      b.accessor({{"bufferView", b.view(std::vector<std::uint16_t>{1, 1, 1, 2, 3, 2}, 34963)},
                  {"componentType", 5123},
                  {"count", 6},
                  {"type", "SCALAR"}});
  json prim = b.j["meshes"][0]["primitives"][0];
  prim["indices"] = degenerate;
  b.j["meshes"].push_back({{"name", "placeholder"}, {"primitives", json::array({prim})}});
  b.j["nodes"].push_back({{"mesh", 1}});
  b.j["scenes"][0]["nodes"].push_back(1);
  b.write(dir / "d.gltf");
  Scene s = read_scene(dir / "d.gltf");
  const StageRegistry& reg = StageRegistry::builtin();
  const PipelineSpec spec =
      parse_pipeline(R"({"stages": [{"stage": "subdivide", "levels": 1}]})", reg, "inline");
  const PipelineReport r = run_pipeline(s, spec, reg);
  REQUIRE(r.meshes.size() == 2);
  CHECK(s.meshes[0].primitives[0].face_count() == 8);
  CHECK(s.meshes[1].primitives[0].indices == std::vector<std::uint32_t>{1, 1, 1, 2, 3, 2});
  bool warned = false;
  for (const StageReport& st : r.meshes[1].stages)
    for (const std::string& w : st.warnings)
      warned = warned || w.find("no non-degenerate surface face") != std::string::npos;
  CHECK(warned);
  write_scene(s, dir / "out.glb");
  CHECK(read_scene(dir / "out.glb").meshes.size() == 2);
}

TEST_CASE("broken semantics with readable geometry: passed through, each problem named once") {
  const fs::path src = samples / "BoxTextured-glTF";
  const fs::path dir = tmp_dir("broken-semantics");
  for (const char* f : {"BoxTextured0.bin", "CesiumLogoFlat.png"}) fs::copy_file(src / f, dir / f);
  json doc = file_json(src / "BoxTextured.gltf");
  json& attributes = doc["meshes"][0]["primitives"][0]["attributes"];
  attributes["TEXCOORD_1"] = attributes["TEXCOORD_0"];  // the material samples set 0
  attributes.erase("TEXCOORD_0");
  attributes["JOINTS_0"] = attributes["TEXCOORD_1"];  // no WEIGHTS_0
  doc["meshes"][0]["weights"] = json::array({0.5});   // one weight, no morph target
  spit(dir / "broken.gltf", doc.dump());
  const std::string before = slurp(dir / "broken.gltf");

  Scene scene = read_scene(dir / "broken.gltf");
  REQUIRE(scene.warnings.size() == 3);
  CHECK(scene.warnings[0] ==
        (dir / "broken.gltf").string() +
            ": mesh 0 'Mesh' primitive 0: material 0 'Texture' samples TEXCOORD_0, which "
            "the primitive does not have; its textures cannot be mapped (kept as it is)");
  CHECK(scene.warnings[1].find("JOINTS_0 without WEIGHTS_0") != std::string::npos);
  CHECK(scene.warnings[2].find("1 morph weights for 0 morph targets") != std::string::npos);
  CHECK(scene.meshes.at(0).primitives.at(0).face_count() == 12);

  // a pipeline runs over it, carries the warnings in its report, and the output
  // keeps the primitive's attributes and material as they were
  const auto registry = StageRegistry::builtin();
  const auto spec = parse_pipeline(R"({"stages": [{"stage": "denoise"}]})", registry, "inline");
  const PipelineReport report = run_pipeline(scene, spec, registry, {});
  CHECK(report.warnings == scene.warnings);
  CHECK(json::parse(report.to_json())["warnings"].size() == 3);
  write_scene(scene, dir / "out.gltf");
  const json out = file_json(dir / "out.gltf");
  const json& prim = out["meshes"][0]["primitives"][0];
  CHECK(prim["attributes"].contains("TEXCOORD_1"));
  CHECK_FALSE(prim["attributes"].contains("TEXCOORD_0"));
  CHECK(prim["material"] == 0);
  CHECK(out["materials"] == doc["materials"]);
  CHECK(slurp(dir / "broken.gltf") == before);  // the input is never modified
}

TEST_CASE("well-formed samples raise no semantic warning") {
  for (const char* f :
       {"BoxTextured-glTF/BoxTextured.gltf", "AnimatedMorphCube-glTF/AnimatedMorphCube.gltf",
        "suzanne_blender341.glb"}) {
    CAPTURE(f);
    CHECK(read_scene(samples / f).warnings.empty());
  }
}
