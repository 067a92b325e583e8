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

Scene torus_scene() {
  Scene s;
  s.meshes.push_back(fixtures::uv_torus::seamed_torus(24, 12));
  s.meshes[0].source_mesh = -1;
  return s;
}

// All world-space vertices of a scene (node transforms, dequantisation included).
std::vector<double> world_positions(const Scene& s) {
  const Scene flat = detail::flatten_instances(s);
  std::vector<double> out;
  for (const Primitive& p : flat.meshes[0].primitives) {
    const auto& v = p.find("POSITION")->values;
    out.insert(out.end(), v.begin(), v.end());
  }
  return out;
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

TEST_CASE("compression: meshopt written by the library is lossless") {
  const fs::path dir = dir_for("meshopt_own");
  const Scene src = torus_scene();
  write_scene(src, dir / "t.glb", {.compression = WriteCompression::meshopt});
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
    // The triangle codec may rotate a triangle's corners (winding kept).
    REQUIRE(b.indices.size() == a.indices.size());
    for (std::size_t f = 0; f < a.indices.size(); f += 3) {
      bool same = false;
      for (int r = 0; r < 3; ++r)
        same = same || (b.indices[f] == a.indices[f + r] &&
                        b.indices[f + 1] == a.indices[f + (r + 1) % 3] &&
                        b.indices[f + 2] == a.indices[f + (r + 2) % 3]);
      CHECK(same);
    }
  }
}

TEST_CASE("compression: keep copies untouched streams and re-encodes changed ones") {
  const fs::path dir = dir_for("keep");
  write_scene(torus_scene(), dir / "d.glb", {.compression = WriteCompression::draco});
  write_scene(torus_scene(), dir / "m.glb", {.compression = WriteCompression::meshopt});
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
  write_scene(src, dir / "m.glb", {.compression = WriteCompression::meshopt});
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
  // Changed: written uncompressed (the writer does not Draco-encode morph primitives),
  // each vertex with its own delta.
  s.meshes[0].primitives[0].find("POSITION")->values[0] += 1e-3;
  write_scene(s, dir / "changed.glb");
  const Glb changed = read_glb(dir / "changed.glb");
  CHECK_FALSE(changed.j["meshes"][0]["primitives"][0]
                  .value("extensions", json::object())
                  .contains("KHR_draco_mesh_compression"));
  CHECK(target_error(read_scene(dir / "changed.glb").meshes[0].primitives[0], p0, deltas) <= 1e-6);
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
