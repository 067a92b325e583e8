// glTF geometry compression: KHR_draco_mesh_compression and EXT_meshopt_compression
// read (files made by the library's own writer, and by Debian's gltfpack -c / -cc,
// draco_transcoder and draco_encoder, run at test time on meshes generated here),
// written back as they came (`keep`: untouched streams byte for byte, changed ones
// re-encoded) or as asked (none / draco / meshopt), read back by draco_decoder,
// draco_transcoder and meshoptimizer's decoders (gltfpack refuses compressed input);
// corrupt streams are input errors naming the mesh.

#include <doctest/doctest.h>
#include <draco/compression/decode.h>
#include <meshoptimizer.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_run.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "io/gltf/gltf_document.hpp"
#include "io/io_internal.hpp"
#include "scene_fixtures.hpp"
#include "uv_torus_fixture.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace fairmesh;

namespace {

fs::path dir_for(const std::string& name) {
  const fs::path d = fs::path(FAIRMESH_TEST_TMP_DIR) / "gltf-compression" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void spit(const fs::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary) << bytes;
}

// JSON and BIN chunk of a .glb.
struct Glb {
  json j;
  std::string bin;
};

Glb read_glb(const fs::path& p) {
  const std::string b = slurp(p);
  std::uint32_t json_length = 0;
  std::memcpy(&json_length, b.data() + 12, 4);
  Glb g;
  g.j = json::parse(b.substr(20, json_length));
  if (b.size() > 20 + json_length + 8) {
    std::uint32_t bin_length = 0;
    std::memcpy(&bin_length, b.data() + 20 + json_length, 4);
    g.bin = b.substr(28 + json_length, bin_length);
  }
  return g;
}

void write_glb(const fs::path& p, const Glb& g) {
  std::string text = g.j.dump();
  while (text.size() % 4) text += ' ';
  std::string bin = g.bin;
  while (bin.size() % 4) bin += '\0';
  auto u32 = [](std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  const auto total = static_cast<std::uint32_t>(12 + 8 + text.size() + 8 + bin.size());
  spit(p, u32(0x46546C67) + u32(2) + u32(total) + u32(static_cast<std::uint32_t>(text.size())) +
              u32(0x4E4F534A) + text + u32(static_cast<std::uint32_t>(bin.size())) +
              u32(0x004E4942) + bin);
}

// The bytes of bufferView `v` in buffer 0 (the BIN chunk).
std::string view_bytes(const Glb& g, std::size_t v) {
  const json& view = g.j["bufferViews"][v];
  return g.bin.substr(view.value("byteOffset", 0u), view["byteLength"].get<std::size_t>());
}

// The compressed bytes of a meshopt view.
std::string meshopt_bytes(const Glb& g, std::size_t v) {
  const json& ext = g.j["bufferViews"][v]["extensions"]["EXT_meshopt_compression"];
  return g.bin.substr(ext.value("byteOffset", 0u), ext["byteLength"].get<std::size_t>());
}

// The triangles of an index list, each rotated to start at its smallest corner
// (winding kept), sorted.
std::vector<std::array<std::uint32_t, 3>> triangle_set(const std::vector<std::uint32_t>& indices) {
  std::vector<std::array<std::uint32_t, 3>> out;
  for (std::size_t f = 0; f + 2 < indices.size(); f += 3) {
    std::array<std::uint32_t, 3> t = {indices[f], indices[f + 1], indices[f + 2]};
    std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    out.push_back(t);
  }
  std::sort(out.begin(), out.end());
  return out;
}

// No meshopt filter: the streams keep their values.
constexpr MeshoptFilterBits lossless{0, 0, 0};

Scene torus_scene() {
  Scene s;
  s.meshes.push_back(fixtures::uv_torus::seamed_torus(24, 12));
  s.meshes[0].source_mesh = -1;
  return s;
}

// One stream of every vertex of a scene in world space (node transforms,
// dequantisation included; normals renormalised).
std::vector<double> world_stream(const Scene& s, const char* name) {
  const Scene flat = detail::flatten_instances(s);
  std::vector<double> out;
  for (const Primitive& p : flat.meshes[0].primitives) {
    const auto& v = p.find(name)->values;
    out.insert(out.end(), v.begin(), v.end());
  }
  return out;
}

std::vector<double> world_positions(const Scene& s) {
  return world_stream(s, "POSITION");
}

std::size_t face_total(const Scene& s) {
  std::size_t n = 0;
  for (const Mesh& m : s.meshes)
    for (const Primitive& p : m.primitives) n += p.face_count();
  return n;
}

// Largest distance from a point of `a` to the nearest point of `b` (brute force:
// the meshes here have a few hundred vertices).
double one_sided(const std::vector<double>& a, const std::vector<double>& b) {
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); i += 3) {
    double best = INFINITY;
    for (std::size_t k = 0; k < b.size(); k += 3) {
      const double dx = a[i] - b[k], dy = a[i + 1] - b[k + 1], dz = a[i + 2] - b[k + 2];
      best = std::min(best, dx * dx + dy * dy + dz * dz);
    }
    worst = std::max(worst, std::sqrt(best));
  }
  return worst;
}

double hausdorff(const std::vector<double>& a, const std::vector<double>& b) {
  return std::max(one_sided(a, b), one_sided(b, a));
}

// Largest extent of the bounding box: Draco and gltfpack quantise over it.
double extent(const std::vector<double>& p) {
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (std::size_t i = 0; i < p.size(); ++i) {
    lo[i % 3] = std::min(lo[i % 3], p[i]);
    hi[i % 3] = std::max(hi[i % 3], p[i]);
  }
  return std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
}

// Grid step of `bits`-bit quantisation over the scene's extent.
double step(const std::vector<double>& p, int bits) {
  return extent(p) / ((1 << bits) - 1);
}

int run(const std::string& command) {
  return std::system((command + " >/dev/null 2>&1").c_str());
}

bool contains(const json& list, const char* name) {
  if (!list.is_array()) return false;
  for (const json& e : list)
    if (e == name) return true;
  return false;
}

// Both kinds of bits are read from the stream itself.
int draco_position_bits(const fs::path& glb, std::size_t mesh, std::size_t prim) {
  const Scene s = read_scene(glb);
  const auto* doc = detail::gltf_document(s);
  const json& jp = doc->json["meshes"][mesh]["primitives"][prim];
  const auto bits = detail::draco_quantization_bits(*doc, jp);
  const auto it = bits.find("POSITION");
  return it == bits.end() ? -1 : it->second;
}

}  // namespace

TEST_CASE("compression: Draco written by the library decodes within the quantisation step") {
  const fs::path dir = dir_for("draco_own");
  const Scene src = torus_scene();
  write_scene(src, dir / "t.glb", {.compression = WriteCompression::draco});
  const Glb g = read_glb(dir / "t.glb");
  CHECK(contains(g.j["extensionsUsed"], "KHR_draco_mesh_compression"));
  CHECK(contains(g.j["extensionsRequired"], "KHR_draco_mesh_compression"));
  for (const json& p : g.j["meshes"][0]["primitives"]) {
    REQUIRE(p["extensions"].contains("KHR_draco_mesh_compression"));
    for (const auto& [name, a] : p["attributes"].items())
      CHECK_FALSE(g.j["accessors"][a.get<std::size_t>()].contains("bufferView"));
  }
  const Scene back = read_scene(dir / "t.glb");
  REQUIRE(back.meshes[0].primitives.size() == 2);
  for (std::size_t p = 0; p < 2; ++p) {
    CHECK(source_compression(back, 0, p) == GeometryCompression::draco);
    const Primitive& a = src.meshes[0].primitives[p];
    const Primitive& b = back.meshes[0].primitives[p];
    CHECK(b.vertex_count() == a.vertex_count());
    CHECK(b.face_count() == a.face_count());
    const auto& pa = a.find("POSITION")->values;
    const auto& pb = b.find("POSITION")->values;
    // 11 bits over the primitive's own extent; half a step per axis.
    CHECK(hausdorff(pa, pb) <= step(pa, 11) * std::sqrt(3.0));
    CHECK(hausdorff(pa, pb) > 0);  // quantised, not stored raw
    REQUIRE(b.find("TEXCOORD_0"));
    REQUIRE(b.find("NORMAL"));
  }
}

TEST_CASE("compression: meshopt written by the library without filters is lossless") {
  const fs::path dir = dir_for("meshopt_own");
  const Scene src = torus_scene();
  write_scene(src, dir / "t.glb",
              {.compression = WriteCompression::meshopt, .meshopt_filters = lossless});
  const Glb g = read_glb(dir / "t.glb");
  CHECK(contains(g.j["extensionsRequired"], "EXT_meshopt_compression"));
  REQUIRE(g.j["buffers"].size() == 2);
  CHECK(g.j["buffers"][1]["extensions"]["EXT_meshopt_compression"]["fallback"] == true);
  CHECK_FALSE(g.j["buffers"][1].contains("uri"));
  std::size_t compressed = 0, raw = 0, packed = 0;
  for (const json& v : g.j["bufferViews"])
    if (v.contains("extensions")) {
      ++compressed;
      raw += v["byteLength"].get<std::size_t>();
      packed += v["extensions"]["EXT_meshopt_compression"]["byteLength"].get<std::size_t>();
    }
  CHECK(compressed == 8);  // POSITION, NORMAL, TEXCOORD_0 and indices of 2 primitives
  CHECK(packed < raw);
  const Scene back = read_scene(dir / "t.glb");
  for (std::size_t p = 0; p < 2; ++p) {
    CHECK(source_compression(back, 0, p) == GeometryCompression::meshopt);
    const Primitive& a = src.meshes[0].primitives[p];
    const Primitive& b = back.meshes[0].primitives[p];
    for (const AttributeStream& s : a.attributes) {
      const AttributeStream* t = b.find(s.name);
      REQUIRE(t);
      REQUIRE(t->values.size() == s.values.size());
      for (std::size_t k = 0; k < s.values.size(); ++k)
        CHECK(t->values[k] == static_cast<double>(static_cast<float>(s.values[k])));
    }
    // The same triangles with the same windings; the writer may put them in vertex-cache
    // order and the codec may rotate a triangle's corners.
    CHECK(triangle_set(b.indices) == triangle_set(a.indices));
  }
}

TEST_CASE("compression: keep copies untouched streams and re-encodes changed ones") {
  const fs::path dir = dir_for("keep");
  write_scene(torus_scene(), dir / "d.glb", {.compression = WriteCompression::draco});
  write_scene(torus_scene(), dir / "m.glb",
              {.compression = WriteCompression::meshopt, .meshopt_filters = lossless});
  SUBCASE("Draco") {
    Scene s = read_scene(dir / "d.glb");
    write_scene(s, dir / "same.glb");
    const Glb in = read_glb(dir / "d.glb"), same = read_glb(dir / "same.glb");
    CHECK(slurp(dir / "same.glb") == slurp(dir / "d.glb"));
    // One primitive changed: it is re-encoded, the other keeps its stream's bytes.
    s.meshes[0].primitives[1].find("POSITION")->values[0] += 0.25;
    write_scene(s, dir / "changed.glb");
    const Glb out = read_glb(dir / "changed.glb");
    auto stream = [](const Glb& g, int p) {
      return view_bytes(g, g.j["meshes"][0]["primitives"][p]["extensions"]
                              ["KHR_draco_mesh_compression"]["bufferView"]
                                  .get<std::size_t>());
    };
    CHECK(stream(out, 0) == stream(in, 0));
    CHECK(stream(out, 1) != stream(in, 1));
    CHECK(contains(out.j["extensionsRequired"], "KHR_draco_mesh_compression"));
    const Scene back = read_scene(dir / "changed.glb");
    const auto& moved = back.meshes[0].primitives[1].find("POSITION")->values;
    const auto& want = s.meshes[0].primitives[1].find("POSITION")->values;
    CHECK(hausdorff(moved, want) <= step(want, 11) * std::sqrt(3.0));
    // Nothing stays behind: every view is referenced, no accessor holds stale data.
    CHECK(out.j["bufferViews"].size() == 2);
    // --compress none: plain accessors, no declaration.
    write_scene(back, dir / "none.glb", {.compression = WriteCompression::none});
    const Glb none = read_glb(dir / "none.glb");
    CHECK_FALSE(none.j.contains("extensionsUsed"));
    CHECK_FALSE(none.j["meshes"][0]["primitives"][0].contains("extensions"));
    const Scene plain = read_scene(dir / "none.glb");
    CHECK(plain.meshes[0].primitives[1].find("POSITION")->values == moved);
  }
  SUBCASE("meshopt") {
    Scene s = read_scene(dir / "m.glb");
    write_scene(s, dir / "same.glb");
    CHECK(slurp(dir / "same.glb") == slurp(dir / "m.glb"));
    s.meshes[0].primitives[1].find("POSITION")->values[0] += 0.25;
    write_scene(s, dir / "changed.glb");
    const Glb in = read_glb(dir / "m.glb"), out = read_glb(dir / "changed.glb");
    // Views of primitive 0 are untouched (same compressed bytes); primitive 1's
    // POSITION is a new view, compressed as well.
    const json& p0 = out.j["meshes"][0]["primitives"][0];
    const json& in0 = in.j["meshes"][0]["primitives"][0];
    for (const char* name : {"POSITION", "NORMAL", "TEXCOORD_0"}) {
      const std::size_t vo =
          out.j["accessors"][p0["attributes"][name].get<std::size_t>()]["bufferView"];
      const std::size_t vi =
          in.j["accessors"][in0["attributes"][name].get<std::size_t>()]["bufferView"];
      CHECK(meshopt_bytes(out, vo) == meshopt_bytes(in, vi));
    }
    for (const json& v : out.j["bufferViews"]) CHECK(v.contains("extensions"));
    const Scene back = read_scene(dir / "changed.glb");
    CHECK(back.meshes[0].primitives[1].find("POSITION")->values[0] ==
          static_cast<double>(
              static_cast<float>(s.meshes[0].primitives[1].find("POSITION")->values[0])));
    write_scene(back, dir / "draco.glb", {.compression = WriteCompression::draco});
    const Glb d = read_glb(dir / "draco.glb");
    CHECK(contains(d.j["extensionsUsed"], "KHR_draco_mesh_compression"));
    CHECK_FALSE(contains(d.j["extensionsUsed"], "EXT_meshopt_compression"));
    CHECK(d.j["buffers"].size() == 1);
  }
}

TEST_CASE("compression: files made by gltfpack -c / -cc and draco_transcoder are read") {
  const fs::path dir = dir_for("tools_in");
  const Scene src = torus_scene();
  write_scene(src, dir / "t.glb");
  const std::vector<double> want = world_positions(src);
  // gltfpack's defaults: 14-bit positions, with the dequantising node transform.
  for (const char* flag : {"-c", "-cc"}) {
    CAPTURE(flag);
    const fs::path packed = dir / (std::string("t") + flag + ".glb");
    REQUIRE(run(std::string(FAIRMESH_GLTFPACK) + " -i " + fixtures::quote(dir / "t.glb") + " -o " +
                fixtures::quote(packed) + " " + flag) == 0);
    const Glb g = read_glb(packed);
    REQUIRE(contains(g.j["extensionsRequired"], "EXT_meshopt_compression"));
    const Scene s = read_scene(packed);
    CHECK(source_compression(s, 0, 0) == GeometryCompression::meshopt);
    CHECK(face_total(s) == face_total(src));
    CHECK(hausdorff(world_positions(s), want) <= step(want, 14) * std::sqrt(3.0));
    // Written back unchanged: every compressed view keeps its bytes.
    write_scene(s, dir / "back.glb");
    const Glb back = read_glb(dir / "back.glb");
    std::size_t kept = 0;
    for (std::size_t v = 0; v < back.j["bufferViews"].size(); ++v)
      if (back.j["bufferViews"][v].contains("extensions"))
        for (std::size_t w = 0; w < g.j["bufferViews"].size(); ++w)
          if (g.j["bufferViews"][w].contains("extensions") &&
              meshopt_bytes(g, w) == meshopt_bytes(back, v)) {
            ++kept;
            break;
          }
    CHECK(kept == g.j["bufferViews"].size());
  }
  // draco_transcoder (Debian's draco) with 14-bit positions: the bits survive a change.
  const fs::path d = dir / "t_draco.glb";
  REQUIRE(run(std::string(FAIRMESH_DRACO_TRANSCODER) + " -i " + fixtures::quote(dir / "t.glb") +
              " -o " + fixtures::quote(d) + " -qp 14") == 0);
  Scene s = read_scene(d);
  CHECK(source_compression(s, 0, 0) == GeometryCompression::draco);
  CHECK(face_total(s) == face_total(src));
  CHECK(hausdorff(world_positions(s), want) <= step(want, 14) * std::sqrt(3.0));
  CHECK(draco_position_bits(d, 0, 0) == 14);
  s.meshes[0].primitives[0].find("POSITION")->values[1] += 0.125;
  write_scene(s, dir / "changed.glb");
  CHECK(draco_position_bits(dir / "changed.glb", 0, 0) == 14);
}

TEST_CASE("compression: a draco_encoder stream wrapped in glTF is read") {
  const fs::path dir = dir_for("draco_encoder");
  // A torus without seams: OBJ positions only, then draco_encoder's .drc.
  Scene src;
  src.meshes.push_back(fixtures::mesh(fixtures::torus(2.0, 0.5, 16, 8)));
  write_scene(src, dir / "t.obj");
  REQUIRE(run(std::string(FAIRMESH_DRACO_ENCODER) + " -i " + fixtures::quote(dir / "t.obj") +
              " -o " + fixtures::quote(dir / "t.drc") + " -qp 12") == 0);
  const std::string drc = slurp(dir / "t.drc");
  draco::DecoderBuffer buffer;
  buffer.Init(drc.data(), drc.size());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  REQUIRE(decoded.ok());
  const std::unique_ptr<draco::Mesh> m = std::move(decoded).value();
  const auto* pos = m->GetNamedAttribute(draco::GeometryAttribute::POSITION);
  REQUIRE(pos);
  Glb g;
  g.bin = drc;
  g.j = {{"asset", {{"version", "2.0"}}},
         {"extensionsUsed", {"KHR_draco_mesh_compression"}},
         {"extensionsRequired", {"KHR_draco_mesh_compression"}},
         {"buffers", {{{"byteLength", drc.size()}}}},
         {"bufferViews", {{{"buffer", 0}, {"byteLength", drc.size()}}}},
         {"accessors",
          {{{"componentType", 5126},
            {"count", m->num_points()},
            {"type", "VEC3"},
            {"min", {-2.5, -2.5, -0.5}},
            {"max", {2.5, 2.5, 0.5}}},
           {{"componentType", 5125}, {"count", m->num_faces() * 3}, {"type", "SCALAR"}}}},
         {"meshes",
          {{{"primitives",
             {{{"attributes", {{"POSITION", 0}}},
               {"indices", 1},
               {"extensions",
                {{"KHR_draco_mesh_compression",
                  {{"bufferView", 0}, {"attributes", {{"POSITION", pos->unique_id()}}}}}}}}}}}}},
         {"nodes", {{{"mesh", 0}}}},
         {"scenes", {{{"nodes", {0}}}}},
         {"scene", 0}};
  write_glb(dir / "wrapped.glb", g);
  const Scene s = read_scene(dir / "wrapped.glb");
  const auto& want = src.meshes[0].primitives[0].find("POSITION")->values;
  CHECK(face_total(s) == face_total(src));
  CHECK(hausdorff(s.meshes[0].primitives[0].find("POSITION")->values, want) <=
        step(want, 12) * std::sqrt(3.0));
  CHECK(draco_position_bits(dir / "wrapped.glb", 0, 0) == 12);
}

TEST_CASE(
    "compression: outputs are read back by draco_decoder, draco_transcoder and meshoptimizer") {
  const fs::path dir = dir_for("tools_out");
  const Scene src = torus_scene();
  write_scene(src, dir / "d.glb", {.compression = WriteCompression::draco});
  const Glb g = read_glb(dir / "d.glb");
  for (std::size_t p = 0; p < 2; ++p) {
    const json& jp = g.j["meshes"][0]["primitives"][p];
    const std::size_t v = jp["extensions"]["KHR_draco_mesh_compression"]["bufferView"];
    const fs::path drc = dir / ("p" + std::to_string(p) + ".drc");
    const fs::path obj = dir / ("p" + std::to_string(p) + ".obj");
    spit(drc, view_bytes(g, v));
    REQUIRE(run(std::string(FAIRMESH_DRACO_DECODER) + " -i " + fixtures::quote(drc) + " -o " +
                fixtures::quote(obj)) == 0);
    const Scene o = read_scene(obj);
    CHECK(face_total(o) == src.meshes[0].primitives[p].face_count());
  }
  // draco_transcoder reads the Draco glTF as a whole (and writes it again).
  REQUIRE(run(std::string(FAIRMESH_DRACO_TRANSCODER) + " -i " + fixtures::quote(dir / "d.glb") +
              " -o " + fixtures::quote(dir / "transcoded.glb")) == 0);
  CHECK(face_total(read_scene(dir / "transcoded.glb")) == face_total(src));
  // gltfpack refuses any meshopt-compressed input ("already compressed"), so the
  // meshopt views are decoded here with meshoptimizer's own decoders, apart from
  // the reader: the POSITION floats come back exactly.
  write_scene(src, dir / "m.glb",
              {.compression = WriteCompression::meshopt, .meshopt_filters = lossless});
  const Glb m = read_glb(dir / "m.glb");
  for (std::size_t p = 0; p < 2; ++p) {
    const std::size_t a = m.j["meshes"][0]["primitives"][p]["attributes"]["POSITION"];
    const std::size_t v = m.j["accessors"][a]["bufferView"];
    const json& ext = m.j["bufferViews"][v]["extensions"]["EXT_meshopt_compression"];
    REQUIRE(ext["mode"] == "ATTRIBUTES");
    const std::string packed = meshopt_bytes(m, v);
    const std::size_t count = ext["count"], stride = ext["byteStride"];
    std::vector<float> out(count * stride / 4);
    REQUIRE(meshopt_decodeVertexBuffer(out.data(), count, stride,
                                       reinterpret_cast<const unsigned char*>(packed.data()),
                                       packed.size()) == 0);
    const auto& want = src.meshes[0].primitives[p].find("POSITION")->values;
    REQUIRE(count == want.size() / 3);
    std::size_t equal = 0;
    for (std::size_t i = 0; i < count; ++i)
      for (std::size_t k = 0; k < 3; ++k)
        equal += out[i * stride / 4 + k] == static_cast<float>(want[i * 3 + k]);
    CHECK(equal == want.size());
  }
}

TEST_CASE("compression: corrupt streams are input errors naming the mesh") {
  const fs::path dir = dir_for("corrupt");
  write_scene(torus_scene(), dir / "d.glb", {.compression = WriteCompression::draco});
  write_scene(torus_scene(), dir / "m.glb", {.compression = WriteCompression::meshopt});
  {
    Glb g = read_glb(dir / "d.glb");
    const std::size_t v =
        g.j["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["bufferView"];
    g.j["bufferViews"][v]["byteLength"] = 8;  // truncated stream
    write_glb(dir / "truncated.glb", g);
    const std::string e = fixtures::read_error(dir / "truncated.glb");
    CHECK(e.find("mesh 'torus'") != std::string::npos);
    CHECK(e.find("corrupt Draco stream") != std::string::npos);
  }
  {
    Glb g = read_glb(dir / "d.glb");
    const std::size_t a = g.j["meshes"][0]["primitives"][1]["attributes"]["POSITION"];
    g.j["accessors"][a]["count"] = g.j["accessors"][a]["count"].get<int>() + 1;
    write_glb(dir / "count.glb", g);
    const std::string e = fixtures::read_error(dir / "count.glb");
    CHECK(e.find("/meshes/0/primitives/1") != std::string::npos);
    CHECK(e.find("vertices but accessor") != std::string::npos);
  }
  {
    Glb g = read_glb(dir / "m.glb");
    g.j["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["byteLength"] = g.bin.size() + 1;
    write_glb(dir / "range.glb", g);
    const std::string e = fixtures::read_error(dir / "range.glb");
    CHECK(e.find("mesh 0 'torus'") != std::string::npos);
    CHECK(e.find("out of range") != std::string::npos);
  }
  {
    Glb g = read_glb(dir / "m.glb");
    const json& ext = g.j["bufferViews"][0]["extensions"]["EXT_meshopt_compression"];
    const std::size_t at = ext.value("byteOffset", 0u);
    for (std::size_t k = 0; k < ext["byteLength"].get<std::size_t>(); ++k) g.bin[at + k] = '\xff';
    write_glb(dir / "garbage.glb", g);
    const std::string e = fixtures::read_error(dir / "garbage.glb");
    CHECK(e.find("mesh 0 'torus'") != std::string::npos);
    CHECK(e.find("corrupt") != std::string::npos);
    // The CLI: input error (exit code 2), no output file.
    const fixtures::CliRun r = fixtures::run_cli("convert " + fixtures::quote(dir / "garbage.glb") +
                                                 " " + fixtures::quote(dir / "out.glb"));
    CHECK(r.code == 2);
    CHECK_FALSE(fs::exists(dir / "out.glb"));
  }
}

TEST_CASE("compression: the CLI shows it (info), keeps it (stages) and converts it (--compress)") {
  const fs::path dir = dir_for("cli");
  write_scene(torus_scene(), dir / "d.glb", {.compression = WriteCompression::draco});
  fixtures::CliRun r = fixtures::run_cli("info " + fixtures::quote(dir / "d.glb"));
  CHECK(r.code == 0);
  CHECK(r.out.find("draco-compressed") != std::string::npos);
  r = fixtures::run_cli("info --json " + fixtures::quote(dir / "d.glb"));
  CHECK(json::parse(r.out)["meshes"][0]["primitives"][1]["compression"] == "draco");
  // A stage changes the geometry: the output is Draco-compressed again.
  r = fixtures::run_cli("simplify --ratio 0.5 " + fixtures::quote(dir / "d.glb") + " " +
                        fixtures::quote(dir / "s.glb"));
  REQUIRE(r.code == 0);
  const Scene s = read_scene(dir / "s.glb");
  CHECK(source_compression(s, 0, 0) == GeometryCompression::draco);
  CHECK(face_total(s) < face_total(torus_scene()));
  r = fixtures::run_cli("convert --compress meshopt " + fixtures::quote(dir / "d.glb") + " " +
                        fixtures::quote(dir / "m.gltf"));
  REQUIRE(r.code == 0);
  CHECK(source_compression(read_scene(dir / "m.gltf"), 0, 1) == GeometryCompression::meshopt);
  // Integer positions: info gives the mesh-local box in grid steps and, from the node that
  // dequantises them, the world box, within half a step of the source's (which has none:
  // no transform places it).
  r = fixtures::run_cli("info --json " + fixtures::quote(dir / "m.gltf"));
  REQUIRE(r.code == 0);
  const json welded = json::parse(r.out)["meshes"][0]["welded"];
  CHECK(welded["bounding_box"]["max"][0].get<double>() > 1000);
  REQUIRE(welded.contains("world_bounding_box"));
  r = fixtures::run_cli("info --json " + fixtures::quote(dir / "d.glb"));
  const json source = json::parse(r.out)["meshes"][0]["welded"];
  CHECK_FALSE(source.contains("world_bounding_box"));
  const double half_step = extent(world_positions(torus_scene())) / 16383 / 2;
  for (const char* end : {"min", "max"})
    for (std::size_t k = 0; k < 3; ++k)
      CHECK(std::abs(welded["world_bounding_box"][end][k].get<double>() -
                     source["bounding_box"][end][k].get<double>()) <=
            half_step * 1.01);  // m.gltf holds d.glb's decoded positions on the grid
  r = fixtures::run_cli("convert --compress zstd " + fixtures::quote(dir / "d.glb") + " " +
                        fixtures::quote(dir / "x.glb"));
  CHECK(r.code != 0);
  CHECK_FALSE(fs::exists(dir / "x.glb"));
}

TEST_CASE("compression: gltfpack -cc filters (OCTAHEDRAL, QUATERNION) on morph targets and skins") {
  const fs::path dir = dir_for("filters");
  const fs::path samples = fs::path(FAIRMESH_SAMPLES_DIR) / "data" / "gltf";
  for (const char* name :
       {"AnimatedMorphCube-glTF/AnimatedMorphCube.gltf", "simple_skin/simple_skin.gltf"}) {
    CAPTURE(name);
    const Scene src = read_scene(samples / name);
    const fs::path packed = dir / (fs::path(name).stem().string() + ".glb");
    REQUIRE(run(std::string(FAIRMESH_GLTFPACK) + " -i " + fixtures::quote(samples / name) + " -o " +
                fixtures::quote(packed) + " -cc") == 0);
    const Scene s = read_scene(packed);
    CHECK(source_compression(s, 0, 0) == GeometryCompression::meshopt);
    const Primitive& a = src.meshes[0].primitives[0];
    const Primitive& b = s.meshes[0].primitives[0];
    CHECK(b.targets.size() == a.targets.size());
    CHECK(b.face_count() == a.face_count());
    CHECK((b.find("JOINTS_0") != nullptr) == (a.find("JOINTS_0") != nullptr));
    const std::vector<double> want = world_positions(src);
    CHECK(hausdorff(world_positions(s), want) <= step(want, 14) * std::sqrt(3.0));
    // The animation data (QUATERNION-filtered rotations) is passed through compressed.
    write_scene(s, dir / "back.glb");
    const Glb in = read_glb(packed), out = read_glb(dir / "back.glb");
    REQUIRE(out.j["bufferViews"].size() == in.j["bufferViews"].size());
    for (std::size_t v = 0; v < in.j["bufferViews"].size(); ++v)
      if (in.j["bufferViews"][v].contains("extensions"))
        CHECK(meshopt_bytes(out, v) == meshopt_bytes(in, v));
  }
}

namespace {

// The source vertex nearest to each vertex of `decoded` (positions of the torus are
// far apart compared with the quantisation step, so the match is unambiguous).
std::vector<std::size_t> nearest_source(const std::vector<double>& decoded,
                                        const std::vector<double>& source) {
  std::vector<std::size_t> map(decoded.size() / 3);
  for (std::size_t j = 0; j < map.size(); ++j) {
    double best = INFINITY;
    for (std::size_t i = 0; i < source.size() / 3; ++i) {
      double d = 0;
      for (std::size_t k = 0; k < 3; ++k)
        d += (decoded[3 * j + k] - source[3 * i + k]) * (decoded[3 * j + k] - source[3 * i + k]);
      if (d < best) best = d, map[j] = i;
    }
  }
  return map;
}

// A morph delta that differs for every source vertex: pairing a target with the
// wrong vertex shows.
std::vector<double> morph_deltas(std::size_t vertices) {
  std::vector<double> d(vertices * 3);
  for (std::size_t i = 0; i < vertices; ++i) {
    d[3 * i] = 0.001 * static_cast<double>(i);
    d[3 * i + 1] = -0.5 + 0.25 * std::sin(static_cast<double>(i));
    d[3 * i + 2] = 0.125;
  }
  return d;
}

// Largest difference between the deltas read for each vertex and the source's
// deltas of the vertex it matches by position.
double target_error(const Primitive& read, const std::vector<double>& source_positions,
                    const std::vector<double>& source_deltas) {
  REQUIRE(read.targets.size() == 1);
  const auto& got = read.targets[0].find("POSITION")->values;
  const auto map = nearest_source(read.find("POSITION")->values, source_positions);
  REQUIRE(got.size() == map.size() * 3);
  double worst = 0;
  for (std::size_t j = 0; j < map.size(); ++j)
    for (std::size_t k = 0; k < 3; ++k)
      worst = std::max(worst, std::abs(got[3 * j + k] - source_deltas[3 * map[j] + k]));
  return worst;
}

}  // namespace

// KHR_draco_mesh_compression: morph target accessors stay uncompressed, in the
// order of the decoded vertices (which Draco reorders). The file is made like a
// conforming encoder would: the library's Draco stream, then a target accessor
// whose deltas are the source's, permuted to the decoded order.
TEST_CASE("compression: a Draco primitive's morph targets pair with the decoded vertices") {
  const fs::path dir = dir_for("draco_morph");
  Scene src;
  src.meshes.push_back(fixtures::mesh(fixtures::torus(2.0, 0.5, 16, 8)));
  write_scene(src, dir / "plain.glb", {.compression = WriteCompression::draco});
  const auto& p0 = src.meshes[0].primitives[0].find("POSITION")->values;
  const std::vector<double> deltas = morph_deltas(p0.size() / 3);

  // Decoded order of the stream, and the source vertex of each decoded one.
  const auto decoded =
      read_scene(dir / "plain.glb").meshes[0].primitives[0].find("POSITION")->values;
  const auto map = nearest_source(decoded, p0);
  std::size_t moved = 0;
  for (std::size_t j = 0; j < map.size(); ++j) moved += map[j] != j;
  REQUIRE(moved > map.size() / 2);  // Draco did reorder: a wrong pairing would show

  Glb g = read_glb(dir / "plain.glb");
  std::vector<float> permuted(decoded.size());
  json lo = {INFINITY, INFINITY, INFINITY}, hi = {-INFINITY, -INFINITY, -INFINITY};
  for (std::size_t j = 0; j < map.size(); ++j)
    for (std::size_t k = 0; k < 3; ++k) {
      permuted[3 * j + k] = static_cast<float>(deltas[3 * map[j] + k]);
      lo[k] = std::min(lo[k].get<double>(), static_cast<double>(permuted[3 * j + k]));
      hi[k] = std::max(hi[k].get<double>(), static_cast<double>(permuted[3 * j + k]));
    }
  while (g.bin.size() % 4) g.bin += '\0';
  const std::size_t offset = g.bin.size();
  g.bin.append(reinterpret_cast<const char*>(permuted.data()), permuted.size() * sizeof(float));
  g.j["buffers"][0]["byteLength"] = g.bin.size();
  g.j["bufferViews"].push_back(
      {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", permuted.size() * sizeof(float)}});
  g.j["accessors"].push_back({{"bufferView", g.j["bufferViews"].size() - 1},
                              {"componentType", 5126},
                              {"count", map.size()},
                              {"type", "VEC3"},
                              {"min", lo},
                              {"max", hi}});
  g.j["meshes"][0]["primitives"][0]["targets"] = {{{"POSITION", g.j["accessors"].size() - 1}}};
  g.j["meshes"][0]["weights"] = {0.0};
  write_glb(dir / "morph.glb", g);

  Scene s = read_scene(dir / "morph.glb");
  CHECK(source_compression(s, 0, 0) == GeometryCompression::draco);
  CHECK(target_error(s.meshes[0].primitives[0], p0, deltas) <= 1e-6);  // float storage
  // Written back untouched: the stream is copied and the targets keep their order.
  write_scene(s, dir / "kept.glb");
  const Glb kept = read_glb(dir / "kept.glb");
  const json& ext = kept.j["meshes"][0]["primitives"][0]["extensions"];
  REQUIRE(ext.contains("KHR_draco_mesh_compression"));
  CHECK(view_bytes(kept, ext["KHR_draco_mesh_compression"]["bufferView"]) ==
        view_bytes(g, g.j["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]
                         ["bufferView"]));
  CHECK(target_error(read_scene(dir / "kept.glb").meshes[0].primitives[0], p0, deltas) <= 1e-6);
  // Changed: re-encoded as Draco with the sequential method, which keeps the vertex
  // order the uncompressed target accessor follows: each vertex keeps its own delta.
  s.meshes[0].primitives[0].find("POSITION")->values[0] += 1e-3;
  write_scene(s, dir / "changed.glb");
  const Glb changed = read_glb(dir / "changed.glb");
  const json& cp = changed.j["meshes"][0]["primitives"][0];
  REQUIRE(cp.value("extensions", json::object()).contains("KHR_draco_mesh_compression"));
  CHECK_FALSE(changed.j["accessors"][cp["attributes"]["POSITION"].get<std::size_t>()].contains(
      "bufferView"));  // the positions are in the stream
  CHECK(changed.j["accessors"][cp["targets"][0]["POSITION"].get<std::size_t>()].contains(
      "bufferView"));  // the target is not
  const Scene back = read_scene(dir / "changed.glb");
  CHECK(source_compression(back, 0, 0) == GeometryCompression::draco);
  CHECK(target_error(back.meshes[0].primitives[0], p0, deltas) <= 1e-6);
  // the decoded vertices are the written ones, in their order (within the 11-bit step)
  const auto& written = s.meshes[0].primitives[0].find("POSITION")->values;
  const auto& decoded_back = back.meshes[0].primitives[0].find("POSITION")->values;
  REQUIRE(decoded_back.size() == written.size());
  double worst = 0;
  for (std::size_t k = 0; k < written.size(); ++k)
    worst = std::max(worst, std::abs(decoded_back[k] - written[k]));
  CHECK(worst < 5.0 / 2047);  // torus extent 5, 11 bits
  // Debian's draco_decoder reads the sequential stream too
  const fs::path drc = dir / "changed.drc", obj = dir / "changed.obj";
  spit(drc, view_bytes(changed, cp["extensions"]["KHR_draco_mesh_compression"]["bufferView"]));
  REQUIRE(run(std::string(FAIRMESH_DRACO_DECODER) + " -i " + fixtures::quote(drc) + " -o " +
              fixtures::quote(obj)) == 0);
  CHECK(face_total(read_scene(obj)) == s.meshes[0].primitives[0].face_count());
}

// EXT_meshopt_compression's EXPONENTIAL filter (gltfpack uses it with -vpf): the
// POSITION view of a plain file replaced by meshopt_encodeFilterExp (15-bit
// mantissas, one exponent per vertex) + meshopt_encodeVertexBuffer, the original
// view moved to a fallback buffer without data.
TEST_CASE("compression: meshopt EXPONENTIAL-filtered positions decode within the mantissa step") {
  const fs::path dir = dir_for("meshopt_exp");
  Scene src;
  src.meshes.push_back(fixtures::mesh(fixtures::torus(2.0, 0.5, 16, 8)));
  write_scene(src, dir / "plain.glb", {.compression = WriteCompression::none});
  Glb g = read_glb(dir / "plain.glb");
  const std::size_t a = g.j["meshes"][0]["primitives"][0]["attributes"]["POSITION"];
  const std::size_t v = g.j["accessors"][a]["bufferView"];
  const std::size_t count = g.j["accessors"][a]["count"];
  REQUIRE(g.j["accessors"][a].value("byteOffset", 0u) == 0);
  REQUIRE(g.j["bufferViews"][v].value("byteStride", 12u) == 12);
  const std::string raw = view_bytes(g, v);
  REQUIRE(raw.size() == count * 12);
  std::vector<float> floats(count * 3);
  std::memcpy(floats.data(), raw.data(), raw.size());

  constexpr int bits = 15;
  std::vector<std::uint32_t> filtered(count * 3);
  meshopt_encodeFilterExp(filtered.data(), count, 12, bits, floats.data());
  std::vector<unsigned char> packed(meshopt_encodeVertexBufferBound(count, 12));
  packed.resize(
      meshopt_encodeVertexBuffer(packed.data(), packed.size(), filtered.data(), count, 12));
  REQUIRE(!packed.empty());
  while (g.bin.size() % 4) g.bin += '\0';
  const std::size_t offset = g.bin.size();
  g.bin.append(reinterpret_cast<const char*>(packed.data()), packed.size());
  g.j["buffers"][0]["byteLength"] = g.bin.size();
  g.j["buffers"].push_back({{"byteLength", count * 12},
                            {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}});
  json& view = g.j["bufferViews"][v];
  view = {{"buffer", 1},
          {"byteLength", count * 12},
          {"byteStride", 12},
          {"extensions",
           {{"EXT_meshopt_compression",
             {{"buffer", 0},
              {"byteOffset", offset},
              {"byteLength", packed.size()},
              {"byteStride", 12},
              {"count", count},
              {"mode", "ATTRIBUTES"},
              {"filter", "EXPONENTIAL"}}}}}};
  g.j["extensionsUsed"] = {"EXT_meshopt_compression"};
  g.j["extensionsRequired"] = {"EXT_meshopt_compression"};
  write_glb(dir / "exp.glb", g);

  const Scene s = read_scene(dir / "exp.glb");
  CHECK(source_compression(s, 0, 0) == GeometryCompression::meshopt);
  const auto& got = s.meshes[0].primitives[0].find("POSITION")->values;
  REQUIRE(got.size() == floats.size());
  std::size_t within = 0, exact = 0;
  for (std::size_t i = 0; i < count; ++i) {
    // The shared exponent is the largest component's: half a mantissa step of it.
    const double largest = std::max(
        {std::abs(floats[3 * i]), std::abs(floats[3 * i + 1]), std::abs(floats[3 * i + 2])});
    const double tolerance = largest * std::ldexp(1.0, -(bits - 1));
    for (std::size_t k = 0; k < 3; ++k) {
      const double d = std::abs(got[3 * i + k] - floats[3 * i + k]);
      within += d <= tolerance;
      exact += d == 0;
    }
  }
  CHECK(within == got.size());
  CHECK(exact < got.size());  // filtered, not the raw floats
  CHECK(face_total(s) == face_total(src));
}

namespace {

// The torus with a TANGENT per vertex (along the tube's direction of travel, the
// handedness alternating so that keeping w shows).
Scene torus_with_tangents() {
  Scene s = torus_scene();
  for (Primitive& p : s.meshes[0].primitives) {
    const auto& x = p.find("POSITION")->values;
    AttributeStream t{.name = "TANGENT", .components = 4};
    for (std::size_t i = 0; i < x.size() / 3; ++i) {
      const double a = std::atan2(x[3 * i + 1], x[3 * i]);
      t.values.insert(t.values.end(), {-std::sin(a), std::cos(a), 0.0, i % 2 ? 1.0 : -1.0});
    }
    p.attributes.push_back(std::move(t));
  }
  return s;
}

// Largest per-component extent of a stream (the bound of the EXPONENTIAL filter).
double stream_extent(const AttributeStream& s) {
  double worst = 0;
  const auto n = static_cast<std::size_t>(s.components);
  for (std::size_t c = 0; c < n; ++c) {
    double lo = INFINITY, hi = -INFINITY;
    for (std::size_t i = c; i < s.values.size(); i += n) {
      lo = std::min(lo, s.values[i]);
      hi = std::max(hi, s.values[i]);
    }
    worst = std::max(worst, hi - lo);
  }
  return worst;
}

// Largest |a - float32(b)| of two streams of the same layout.
double max_difference(const AttributeStream& a, const AttributeStream& b) {
  REQUIRE(a.values.size() == b.values.size());
  double worst = 0;
  for (std::size_t i = 0; i < a.values.size(); ++i)
    worst = std::max(worst, std::abs(a.values[i] - static_cast<float>(b.values[i])));
  return worst;
}

// Largest angle (degrees) between the xyz directions of two streams.
double max_angle(const AttributeStream& a, const AttributeStream& b) {
  REQUIRE(a.values.size() == b.values.size());
  const auto n = static_cast<std::size_t>(a.components);
  double worst = 0;
  for (std::size_t i = 0; i < a.values.size(); i += n) {
    const double* u = &a.values[i];
    const double* v = &b.values[i];
    const double dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    const double lu = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    const double lv = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    worst = std::max(worst, std::acos(std::min(1.0, dot / (lu * lv))) * 180 / M_PI);
  }
  return worst;
}

const json& accessor_of(const Glb& g, std::size_t prim, const char* name) {
  return g
      .j["accessors"][g.j["meshes"][0]["primitives"][prim]["attributes"][name].get<std::size_t>()];
}

std::string filter_of(const Glb& g, std::size_t prim, const char* name) {
  const json& view =
      g.j["bufferViews"][accessor_of(g, prim, name)["bufferView"].get<std::size_t>()];
  if (!view.contains("extensions")) return "uncompressed";
  return view["extensions"]["EXT_meshopt_compression"].value("filter", "NONE");
}

// The view of attribute `name` decoded with meshoptimizer's own decoders (codec, then
// the filter the extension names), apart from the reader.
std::vector<unsigned char> decode_view(const Glb& g, std::size_t prim, const char* name) {
  const std::size_t v = accessor_of(g, prim, name)["bufferView"];
  const json& ext = g.j["bufferViews"][v]["extensions"]["EXT_meshopt_compression"];
  const std::string packed = meshopt_bytes(g, v);
  const std::size_t count = ext["count"], stride = ext["byteStride"];
  std::vector<unsigned char> out(count * stride);
  REQUIRE(meshopt_decodeVertexBuffer(out.data(), count, stride,
                                     reinterpret_cast<const unsigned char*>(packed.data()),
                                     packed.size()) == 0);
  const std::string filter = ext.value("filter", "NONE");
  if (filter == "EXPONENTIAL") meshopt_decodeFilterExp(out.data(), count, stride);
  if (filter == "OCTAHEDRAL") meshopt_decodeFilterOct(out.data(), count, stride);
  return out;
}

}  // namespace

TEST_CASE("compression: meshopt filters (gltfpack's bits by default) stay within their bounds") {
  const fs::path dir = dir_for("meshopt_filters");
  const Scene src = torus_with_tangents();
  write_scene(src, dir / "lossless.glb",
              {.compression = WriteCompression::meshopt, .meshopt_filters = lossless});
  // Float positions (-vpf): the EXPONENTIAL filter; integer positions have a test below.
  const MeshoptFilterBits float_positions{.float_positions = true};
  write_scene(src, dir / "t.glb",
              {.compression = WriteCompression::meshopt, .meshopt_filters = float_positions});
  const Glb g = read_glb(dir / "t.glb");
  for (const char* e : {"EXT_meshopt_compression", "KHR_mesh_quantization"}) {
    CHECK(contains(g.j["extensionsUsed"], e));
    CHECK(contains(g.j["extensionsRequired"], e));
  }
  const Scene back = read_scene(dir / "t.glb");
  const MeshoptFilterBits bits;  // 14 / 8 / 12, integer positions
  for (std::size_t p = 0; p < 2; ++p) {
    CAPTURE(p);
    CHECK(filter_of(g, p, "POSITION") == "EXPONENTIAL");
    CHECK(filter_of(g, p, "TEXCOORD_0") == "EXPONENTIAL");
    CHECK(filter_of(g, p, "NORMAL") == "OCTAHEDRAL");
    CHECK(filter_of(g, p, "TANGENT") == "OCTAHEDRAL");
    CHECK(accessor_of(g, p, "POSITION")["componentType"] == 5126);  // positions stay float
    for (const char* name : {"NORMAL", "TANGENT"}) {
      CHECK(accessor_of(g, p, name)["componentType"] == 5120);
      CHECK(accessor_of(g, p, name)["normalized"] == true);
    }
    const Primitive& a = src.meshes[0].primitives[p];
    const Primitive& b = back.meshes[0].primitives[p];
    const AttributeStream& pa = *a.find("POSITION");
    const AttributeStream& pb = *b.find("POSITION");
    // Every coordinate within the extent / 2^(bits + 1), and really quantised.
    const double position_bound = stream_extent(pa) * std::ldexp(1.0, -(bits.position + 1));
    CHECK(max_difference(pb, pa) <= position_bound);
    CHECK(max_difference(pb, pa) > position_bound / 64);
    const double uv_bound =
        stream_extent(*a.find("TEXCOORD_0")) * std::ldexp(1.0, -(bits.texcoord + 1));
    CHECK(max_difference(*b.find("TEXCOORD_0"), *a.find("TEXCOORD_0")) <= uv_bound);
    // 8-bit octahedral directions: within 1.25 degrees (1.19 measured over 200 000
    // random directions); the tangents' handedness exactly.
    CHECK(max_angle(*b.find("NORMAL"), *a.find("NORMAL")) <= 1.25);
    CHECK(max_angle(*b.find("TANGENT"), *a.find("TANGENT")) <= 1.25);
    const auto& ta = a.find("TANGENT")->values;
    const auto& tb = b.find("TANGENT")->values;
    for (std::size_t i = 3; i < ta.size(); i += 4) CHECK(tb[i] == ta[i]);
    // POSITION bounds are those of the decoded data.
    const json& acc = accessor_of(g, p, "POSITION");
    for (std::size_t c = 0; c < 3; ++c) {
      double lo = INFINITY, hi = -INFINITY;
      for (std::size_t i = c; i < pb.values.size(); i += 3) {
        lo = std::min(lo, pb.values[i]);
        hi = std::max(hi, pb.values[i]);
      }
      CHECK(acc["min"][c].get<double>() == lo);
      CHECK(acc["max"][c].get<double>() == hi);
    }
    // meshoptimizer's own decoders (codec + filter) give what the reader gave.
    const std::vector<unsigned char> raw = decode_view(g, p, "POSITION");
    REQUIRE(raw.size() == pb.values.size() * 4);
    std::vector<float> f(pb.values.size());
    std::memcpy(f.data(), raw.data(), raw.size());
    for (std::size_t i = 0; i < f.size(); ++i) CHECK(f[i] == pb.values[i]);
    const std::vector<unsigned char> n = decode_view(g, p, "NORMAL");
    const auto& nb = b.find("NORMAL")->values;
    REQUIRE(n.size() == nb.size() / 3 * 4);
    for (std::size_t i = 0; i < nb.size(); ++i)
      CHECK(nb[i] == std::max(static_cast<std::int8_t>(n[i / 3 * 4 + i % 3]) / 127.0, -1.0));
  }
  // Smaller than lossless meshopt by a good margin.
  const auto filtered_size = fs::file_size(dir / "t.glb");
  CHECK(filtered_size * 3 < fs::file_size(dir / "lossless.glb") * 2);
  // The lossless file has no filter and no quantisation.
  const Glb l = read_glb(dir / "lossless.glb");
  CHECK(filter_of(l, 0, "POSITION") == "NONE");
  CHECK_FALSE(contains(l.j["extensionsUsed"], "KHR_mesh_quantization"));
  // More bits: smaller errors; normals above 8 bits are int16.
  write_scene(src, dir / "fine.glb",
              {.compression = WriteCompression::meshopt, .meshopt_filters = {20, 12, 16}});
  const Glb fine = read_glb(dir / "fine.glb");
  CHECK(accessor_of(fine, 0, "NORMAL")["componentType"] == 5122);
  const Scene fb = read_scene(dir / "fine.glb");
  const AttributeStream& pa = *src.meshes[0].primitives[0].find("POSITION");
  CHECK(max_difference(*fb.meshes[0].primitives[0].find("POSITION"), pa) <=
        stream_extent(pa) * std::ldexp(1.0, -21));
  CHECK(max_angle(*fb.meshes[0].primitives[0].find("NORMAL"),
                  *src.meshes[0].primitives[0].find("NORMAL")) <= 0.07);
  CHECK(fs::file_size(dir / "fine.glb") > filtered_size);
  // keep: a changed primitive is filtered again as it came, the other keeps its bytes;
  // a lossless source stays lossless.
  for (const char* name : {"t.glb", "lossless.glb"}) {
    CAPTURE(name);
    Scene s = read_scene(dir / name);
    s.meshes[0].primitives[1].find("POSITION")->values[0] += 0.25;
    write_scene(s, dir / "changed.glb");
    const Glb in = read_glb(dir / name), out = read_glb(dir / "changed.glb");
    const std::size_t v0 = accessor_of(out, 0, "NORMAL")["bufferView"];
    CHECK(meshopt_bytes(out, v0) ==
          meshopt_bytes(in, accessor_of(in, 0, "NORMAL")["bufferView"].get<std::size_t>()));
    for (const char* attribute : {"POSITION", "NORMAL", "TANGENT", "TEXCOORD_0"})
      CHECK(filter_of(out, 1, attribute) == filter_of(in, 1, attribute));
    const double moved =
        read_scene(dir / "changed.glb").meshes[0].primitives[1].find("POSITION")->values[0];
    CHECK(std::abs(moved - s.meshes[0].primitives[1].find("POSITION")->values[0]) <=
          stream_extent(*s.meshes[0].primitives[1].find("POSITION")) *
              std::ldexp(1.0, -(bits.position + 1)));
  }
  // Bits out of range: InvalidArgument, nothing written.
  CHECK_THROWS_AS(
      write_scene(src, dir / "bad.glb",
                  {.compression = WriteCompression::meshopt, .meshopt_filters = {.position = 25}}),
      InvalidArgument);
  CHECK_FALSE(fs::exists(dir / "bad.glb"));
}

TEST_CASE("compression: fairmesh compare shows the filtered positions within the bound") {
  const fs::path dir = dir_for("meshopt_compare");
  write_scene(torus_scene(), dir / "t.glb");
  fixtures::CliRun r =
      fixtures::run_cli("convert --compress meshopt " + fixtures::quote(dir / "t.glb") + " " +
                        fixtures::quote(dir / "m.glb"));
  REQUIRE(r.code == 0);
  r = fixtures::run_cli("compare --json " + fixtures::quote(dir / "t.glb") + " " +
                        fixtures::quote(dir / "m.glb"));
  REQUIRE(r.code == 0);
  const json report = json::parse(r.out);
  // Integer positions under a dequantising node: B is compared in A's frame, each
  // coordinate within half a step of the mesh's extent / (2^14 - 1), sqrt(3) of it for a
  // point's distance.
  CHECK(report["b_meshes_in_a_frames"] == json::array({0}));
  const double bound = extent(world_positions(torus_scene())) / 16383 / 2 * std::sqrt(3.0);
  const json& mesh = report["meshes"][0];
  CAPTURE(mesh.dump());
  CHECK(mesh["distance"]["hausdorff"].get<double>() <= bound);
  CHECK(mesh["distance"]["hausdorff"].get<double>() > 0);
  // Files placed alike are compared as they are (nothing carried over).
  r = fixtures::run_cli("compare --json " + fixtures::quote(dir / "m.glb") + " " +
                        fixtures::quote(dir / "m.glb"));
  REQUIRE(r.code == 0);
  CHECK_FALSE(json::parse(r.out).contains("b_meshes_in_a_frames"));
  CHECK(json::parse(r.out)["meshes"][0]["distance"]["hausdorff_relative"].get<double>() < 1e-12);
  // The heat map: distances measured in A's frame, B's own positions written.
  r = fixtures::run_cli("compare --json " + fixtures::quote(dir / "t.glb") + " " +
                        fixtures::quote(dir / "m.glb") + " --heatmap " +
                        fixtures::quote(dir / "h.glb"));
  REQUIRE(r.code == 0);
  CHECK(json::parse(r.out)["heatmap"]["meshes"][0]["max_distance"].get<double>() <= bound);
  const Scene heat = read_scene(dir / "h.glb"), packed = read_scene(dir / "m.glb");
  for (std::size_t p = 0; p < packed.meshes[0].primitives.size(); ++p) {
    CHECK(heat.meshes[0].primitives[p].find("POSITION")->values ==
          packed.meshes[0].primitives[p].find("POSITION")->values);
    CHECK(heat.meshes[0].primitives[p].find("COLOR_0") != nullptr);
  }
  // Out-of-range bits are a usage error before anything is read.
  r = fixtures::run_cli("convert --compress meshopt --meshopt-normal-bits 1 " +
                        fixtures::quote(dir / "t.glb") + " " + fixtures::quote(dir / "x.glb"));
  CHECK(r.code != 0);
  CHECK(r.err.find("normal") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "x.glb"));
}

namespace {

// The POSITION displacements of mesh 0 primitive 0's first morph target (mesh frame).
const std::vector<double>& target_positions(const Scene& s) {
  return s.meshes[0].primitives[0].targets.at(0).find("POSITION")->values;
}

// Largest |a[i] - b[i]| of two arrays of the same size.
double largest_gap(const std::vector<double>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  return worst;
}

const json& node_with_mesh(const Glb& g, std::size_t mesh) {
  for (const json& n : g.j["nodes"])
    if (n.contains("mesh") && n["mesh"] == mesh) return n;
  FAIL("no node places mesh " << mesh);
  return g.j;
}

}  // namespace

// gltfpack's default (-vp 14): positions as unsigned 16-bit integers on a grid of 2^14 - 1
// steps over the mesh's largest extent, the dequantisation on the node that places it.
TEST_CASE("compression: meshopt integer positions decode under their node within half a step") {
  const fs::path dir = dir_for("meshopt_integer");
  const Scene src = torus_with_tangents();
  write_scene(src, dir / "t.glb", {.compression = WriteCompression::meshopt});
  const Glb g = read_glb(dir / "t.glb");
  CHECK(contains(g.j["extensionsRequired"], "KHR_mesh_quantization"));
  const std::vector<double> want = world_positions(src);
  const double half_step = extent(want) / 16383 / 2;
  // One grid for the mesh (both primitives): it starts at 0 on every axis and its
  // largest extent ends on the last step.
  std::array<double, 3> lo = {INFINITY, INFINITY, INFINITY};
  double hi = 0;
  for (std::size_t p = 0; p < 2; ++p) {
    CAPTURE(p);
    const json& a = accessor_of(g, p, "POSITION");
    CHECK(a["componentType"] == 5123);
    CHECK_FALSE(a.contains("normalized"));
    CHECK(filter_of(g, p, "POSITION") == "NONE");
    for (std::size_t k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], a["min"][k].get<double>());
      hi = std::max(hi, a["max"][k].get<double>());
    }
  }
  CHECK(lo == std::array<double, 3>{0, 0, 0});
  CHECK(hi == 16383);
  // A mesh new to the document: its own root node carries the transform.
  REQUIRE(g.j["nodes"].size() == 1);
  const json& node = g.j["nodes"][0];
  REQUIRE(node.contains("translation"));
  REQUIRE(node.contains("scale"));
  const double scale = node["scale"][0];
  CHECK(scale >= extent(want) / 16383);
  CHECK(scale < extent(want) / 16383 * (1 + 1e-6));
  // Every vertex back in place, in order, within half a step per coordinate, and
  // really quantised.
  const double worst = largest_gap(world_positions(read_scene(dir / "t.glb")), want);
  CHECK(worst <= half_step * (1 + 1e-6));
  CHECK(worst > half_step / 64);
  // Smaller than the EXPONENTIAL floats of the same bits.
  write_scene(
      src, dir / "f.glb",
      {.compression = WriteCompression::meshopt, .meshopt_filters = {.float_positions = true}});
  CHECK(view_bytes(g, accessor_of(g, 0, "POSITION")["bufferView"]).size() <
        view_bytes(read_glb(dir / "f.glb"),
                   accessor_of(read_glb(dir / "f.glb"), 0, "POSITION")["bufferView"])
            .size());
  // Written again (a stage changed it, keep): the integers stay on the grid of their
  // node, which is not quantised a second time.
  Scene s = read_scene(dir / "t.glb");
  s.meshes[0].primitives[0].find("POSITION")->values[0] += 100.4;
  write_scene(s, dir / "again.glb");
  const Glb again = read_glb(dir / "again.glb");
  CHECK(again.j["nodes"] == g.j["nodes"]);
  CHECK(accessor_of(again, 0, "POSITION")["componentType"] == 5123);
  CHECK(read_scene(dir / "again.glb").meshes[0].primitives[0].find("POSITION")->values[0] ==
        std::nearbyint(s.meshes[0].primitives[0].find("POSITION")->values[0]));
}

// A mesh of the document: the node that placed it keeps its transform, children and
// animations, and hands the mesh, its morph weights and their animation to a new child
// that carries the dequantisation. Morph displacements are in grid steps. A skinned mesh
// (its node transform is not applied) keeps float positions.
TEST_CASE("compression: meshopt integer positions of a document's meshes: nodes, morphs, skins") {
  const fs::path dir = dir_for("meshopt_integer_nodes");
  const fs::path samples = fs::path(FAIRMESH_SAMPLES_DIR) / "data" / "gltf";
  const fs::path cube = samples / "AnimatedMorphCube-glTF/AnimatedMorphCube.gltf";
  const Scene src = read_scene(cube);
  write_scene(src, dir / "cube.glb", {.compression = WriteCompression::meshopt});
  const json in = json::parse(slurp(cube));
  const Glb g = read_glb(dir / "cube.glb");
  REQUIRE(g.j["nodes"].size() == in["nodes"].size() + 1);
  const std::size_t child = in["nodes"].size();
  for (std::size_t n = 0; n < in["nodes"].size(); ++n) {
    if (!in["nodes"][n].contains("mesh")) {
      CHECK(g.j["nodes"][n] == in["nodes"][n]);
      continue;
    }
    json parent = in["nodes"][n];
    parent.erase("mesh");
    parent.erase("weights");
    parent["children"].push_back(child);
    CHECK(g.j["nodes"][n] == parent);  // its own transform and name unchanged
  }
  const json& c = g.j["nodes"][child];
  CHECK(c["mesh"] == 0);
  for (const json& a : g.j["animations"])
    for (const json& ch : a["channels"])
      if (ch["target"]["path"] == "weights") CHECK(ch["target"]["node"] == child);
  CHECK(accessor_of(g, 0, "POSITION")["componentType"] == 5123);
  const Scene back = read_scene(dir / "cube.glb");
  const std::vector<double> want = world_positions(src);
  // Half a step of the mesh's extent, in world units (the parent's scale applied).
  CHECK(largest_gap(world_positions(back), want) <= extent(want) / 16383 / 2 * (1 + 1e-6));
  // The morph displacements: grid steps, which the child's scale turns back into
  // the source's, within half a step.
  const double scale = c["scale"][0];
  const std::vector<double>& d0 = target_positions(src);
  const std::vector<double>& d1 = target_positions(back);
  REQUIRE(d1.size() == d0.size());
  double local_extent = 0;
  for (std::size_t k = 0; k < 3; ++k) {
    double lo = INFINITY, hi = -INFINITY;
    const auto& x = src.meshes[0].primitives[0].find("POSITION")->values;
    for (std::size_t i = k; i < x.size(); i += 3) lo = std::min(lo, x[i]), hi = std::max(hi, x[i]);
    local_extent = std::max(local_extent, hi - lo);
  }
  double delta_worst = 0;
  for (std::size_t i = 0; i < d0.size(); ++i)
    delta_worst = std::max(delta_worst, std::abs(d1[i] * scale - d0[i]));
  CHECK(delta_worst <= local_extent / 16383 / 2 * (1 + 1e-6));
  CHECK(delta_worst > 0);

  // Skinned: floats with the EXPONENTIAL filter, the nodes as they were.
  const fs::path skin = samples / "simple_skin/simple_skin.gltf";
  write_scene(read_scene(skin), dir / "skin.glb", {.compression = WriteCompression::meshopt});
  const Glb sk = read_glb(dir / "skin.glb");
  CHECK(sk.j["nodes"] == json::parse(slurp(skin))["nodes"]);
  CHECK(accessor_of(sk, 0, "POSITION")["componentType"] == 5126);
  CHECK(filter_of(sk, 0, "POSITION") == "EXPONENTIAL");
  CHECK(node_with_mesh(sk, 0).contains("skin"));
}

TEST_CASE("compression: gltfpack's KHR_mesh_quantization files (plain and -cc) are read") {
  const fs::path dir = dir_for("quantized_in");
  const Scene src = torus_scene();
  write_scene(src, dir / "t.glb");
  const std::vector<double> want = world_positions(src);
  for (const char* flag : {"", "-cc"}) {
    CAPTURE(flag);
    const fs::path packed = dir / (std::string("q") + flag + ".glb");
    REQUIRE(run(std::string(FAIRMESH_GLTFPACK) + " -i " + fixtures::quote(dir / "t.glb") + " -o " +
                fixtures::quote(packed) + " " + flag) == 0);
    const Glb g = read_glb(packed);
    CHECK(contains(g.j["extensionsRequired"], "KHR_mesh_quantization"));
    CHECK(contains(g.j["extensionsRequired"], "EXT_meshopt_compression") ==
          (std::string(flag) == "-cc"));
    // gltfpack's encoding: 14-bit integer positions with a dequantising node transform,
    // int8 normals (OCTAHEDRAL-filtered with -cc).
    const json& prim = g.j["meshes"][0]["primitives"][0];
    CHECK(g.j["accessors"][prim["attributes"]["POSITION"].get<std::size_t>()]["componentType"] ==
          5123);
    CHECK(g.j["accessors"][prim["attributes"]["NORMAL"].get<std::size_t>()]["componentType"] ==
          5120);
    const Scene s = read_scene(packed);
    CHECK(face_total(s) == face_total(src));
    const std::vector<double> got = world_positions(s);
    CHECK(hausdorff(got, want) <= step(want, 14) * std::sqrt(3.0));
    // Normals within the int8 step, each compared with its source vertex's.
    const auto map = nearest_source(got, want);
    const std::vector<double> source_normals = world_stream(src, "NORMAL");
    AttributeStream a{.name = "NORMAL", .components = 3}, b{.name = "NORMAL", .components = 3};
    a.values = world_stream(s, "NORMAL");
    for (const std::size_t i : map)
      b.values.insert(b.values.end(), source_normals.begin() + 3 * static_cast<std::ptrdiff_t>(i),
                      source_normals.begin() + 3 * static_cast<std::ptrdiff_t>(i) + 3);
    CHECK(max_angle(a, b) <= 1.25);
    // Written again with our own filters: integer positions stay as they are, the int8
    // normals are OCTAHEDRAL-filtered; the geometry survives within the same bounds.
    write_scene(s, dir / "again.glb", {.compression = WriteCompression::meshopt});
    const Glb again = read_glb(dir / "again.glb");
    CHECK(filter_of(again, 0, "POSITION") == "NONE");
    CHECK(accessor_of(again, 0, "POSITION")["componentType"] == 5123);
    CHECK(filter_of(again, 0, "NORMAL") == "OCTAHEDRAL");
    const Scene s2 = read_scene(dir / "again.glb");
    CHECK(world_positions(s2) == got);
    AttributeStream c{.name = "NORMAL", .components = 3};
    c.values = world_stream(s2, "NORMAL");
    CHECK(max_angle(c, a) <= 1.25);
  }
}

TEST_CASE("compression: gltfpack -cc QUATERNION-filtered rotations decode to unit quaternions") {
  const fs::path dir = dir_for("quaternion");
  const fs::path samples = fs::path(FAIRMESH_SAMPLES_DIR) / "data" / "gltf";
  const fs::path packed = dir / "skin.glb";
  REQUIRE(run(std::string(FAIRMESH_GLTFPACK) + " -i " +
              fixtures::quote(samples / "simple_skin" / "simple_skin.gltf") + " -o " +
              fixtures::quote(packed) + " -cc") == 0);
  const Scene s = read_scene(packed);
  const auto* doc = detail::gltf_document(s);
  REQUIRE(doc);
  std::size_t checked = 0;
  for (const auto& anim : doc->json["animations"])
    for (const auto& channel : anim["channels"]) {
      if (channel["target"]["path"] != "rotation") continue;
      const std::size_t out = anim["samplers"][channel["sampler"].get<std::size_t>()]["output"];
      const std::size_t view = doc->json["accessors"][out]["bufferView"];
      REQUIRE(doc->json["bufferViews"][view]["extensions"]["EXT_meshopt_compression"]["filter"] ==
              "QUATERNION");
      const detail::DecodedAccessor q = detail::decode_accessor(*doc, out, packed.string());
      REQUIRE(q.components == 4);
      for (std::size_t i = 0; i < q.values.size(); i += 4) {
        const double length =
            std::sqrt(q.values[i] * q.values[i] + q.values[i + 1] * q.values[i + 1] +
                      q.values[i + 2] * q.values[i + 2] + q.values[i + 3] * q.values[i + 3]);
        CHECK(std::abs(length - 1) <= 1e-3);  // 12-bit components, int16 storage
        ++checked;
      }
    }
  CHECK(checked > 0);
}

TEST_CASE("compression: KTX2 (KHR_texture_basisu) textures pass through unchanged") {
  const fs::path dir = dir_for("ktx2");
  write_scene(torus_scene(), dir / "t.glb");
  Glb g = read_glb(dir / "t.glb");
  // Not a real KTX2 texture past its identifier: fairmesh never decodes images.
  std::string ktx2 = "\xABKTX 20\xBB\r\n\x1A\n";
  for (int i = 0; i < 61; ++i) ktx2 += static_cast<char>(i * 7);
  while (g.bin.size() % 4) g.bin += '\0';
  const std::size_t offset = g.bin.size();
  g.bin += ktx2;
  g.j["buffers"][0]["byteLength"] = g.bin.size();
  g.j["bufferViews"].push_back(
      {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", ktx2.size()}});
  g.j["images"] = {{{"bufferView", g.j["bufferViews"].size() - 1}, {"mimeType", "image/ktx2"}}};
  g.j["textures"] = {{{"extensions", {{"KHR_texture_basisu", {{"source", 0}}}}}}};
  g.j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  for (json& p : g.j["meshes"][0]["primitives"]) p["material"] = 0;
  g.j["extensionsUsed"] = {"KHR_texture_basisu"};
  g.j["extensionsRequired"] = {"KHR_texture_basisu"};
  write_glb(dir / "ktx2.glb", g);
  // A .gltf beside its .ktx2 file as well.
  fs::create_directories(dir / "gltf");
  fs::create_directories(dir / "out");
  spit(dir / "gltf" / "tex.ktx2", ktx2);
  write_scene(read_scene(dir / "t.glb"), dir / "gltf" / "t.gltf");
  json plain = json::parse(slurp(dir / "gltf" / "t.gltf"));
  for (const char* key : {"textures", "materials", "extensionsUsed", "extensionsRequired"})
    plain[key] = g.j[key];
  plain["images"] = {{{"uri", "tex.ktx2"}, {"mimeType", "image/ktx2"}}};
  for (json& p : plain["meshes"][0]["primitives"]) p["material"] = 0;
  spit(dir / "gltf" / "ktx2.gltf", plain.dump());

  auto check_output = [&](const json& j) {
    CHECK(contains(j["extensionsUsed"], "KHR_texture_basisu"));
    CHECK(contains(j["extensionsRequired"], "KHR_texture_basisu"));
    CHECK(j["textures"] == g.j["textures"]);
    CHECK(j["images"][0]["mimeType"] == "image/ktx2");
  };
  for (const char* args : {"convert --compress meshopt", "simplify --ratio 0.5 --compress draco",
                           "convert --compress none"}) {
    CAPTURE(args);
    fixtures::CliRun r =
        fixtures::run_cli(std::string(args) + " " + fixtures::quote(dir / "ktx2.glb") + " " +
                          fixtures::quote(dir / "out.glb"));
    REQUIRE(r.code == 0);
    const Glb out = read_glb(dir / "out.glb");
    check_output(out.j);
    CHECK(view_bytes(out, out.j["images"][0]["bufferView"].get<std::size_t>()) == ktx2);
    r = fixtures::run_cli(std::string(args) + " " + fixtures::quote(dir / "gltf" / "ktx2.gltf") +
                          " " + fixtures::quote(dir / "out" / "out.gltf"));
    REQUIRE(r.code == 0);
    check_output(json::parse(slurp(dir / "out" / "out.gltf")));
    CHECK(slurp(dir / "out" / "tex.ktx2") == ktx2);
  }
}

TEST_CASE("compression: meshopt TRIANGLES put shuffled triangles in vertex-cache order") {
  // A torus whose triangles are in a scrambled order: cache order encodes much smaller;
  // the decoded list holds the same triangles with the same windings.
  const Mesh m = fixtures::mesh(fixtures::torus(2.0, 0.5, 48, 24));
  std::vector<std::uint32_t> tri = m.primitives[0].indices;
  const std::size_t faces = tri.size() / 3;
  for (std::size_t f = 0; f < faces; ++f) {
    const std::size_t g = (f * 7919) % faces;  // 7919 is prime: a permutation of the faces
    for (std::size_t k = 0; k < 3; ++k) std::swap(tri[3 * f + k], tri[3 * g + k]);
  }
  const auto* bytes = reinterpret_cast<const std::uint8_t*>(tri.data());
  const auto plain =
      detail::encode_meshopt(bytes, tri.size() * 4, 4, detail::MeshoptMode::triangles);
  const auto ordered = detail::encode_meshopt(bytes, tri.size() * 4, 4,
                                              detail::MeshoptMode::triangles, {{0, tri.size()}});
  REQUIRE(plain);
  REQUIRE(ordered);
  CHECK(ordered->bytes.size() * 3 < plain->bytes.size() * 2);
  std::vector<std::uint32_t> back(tri.size());
  REQUIRE(meshopt_decodeIndexBuffer(back.data(), back.size(), 4, ordered->bytes.data(),
                                    ordered->bytes.size()) == 0);
  CHECK(back != tri);
  CHECK(triangle_set(back) == triangle_set(tri));
  // Already in a good order: kept when reordering would not encode smaller.
  const auto& good = m.primitives[0].indices;
  const auto kept =
      detail::encode_meshopt(reinterpret_cast<const std::uint8_t*>(good.data()), good.size() * 4, 4,
                             detail::MeshoptMode::triangles, {{0, good.size()}});
  const auto unordered = detail::encode_meshopt(reinterpret_cast<const std::uint8_t*>(good.data()),
                                                good.size() * 4, 4, detail::MeshoptMode::triangles);
  REQUIRE(kept);
  CHECK(kept->bytes.size() <= unordered->bytes.size());
}
