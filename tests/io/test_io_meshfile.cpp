// OBJ / PLY / OFF / STL readers and writers: layouts, round trips, errors.

#include <doctest/doctest.h>

#include <cstring>
#include <limits>
#include <sstream>

#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "scene_fixtures.hpp"

using namespace fairmesh;
namespace fs = std::filesystem;
using fixtures::read_text;
using fixtures::temp_dir;
using fixtures::write_text;

namespace {

const fs::path bad_dir = fs::path(FAIRMESH_TEST_DATA_DIR) / "meshes" / "bad";

std::string error_of(const fs::path& p, const ReadOptions& o = {}) {
  return fixtures::read_error(p, o);
}

std::vector<std::string> lines_starting(const std::string& text, const std::string& prefix) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(prefix, 0) == 0) out.push_back(line);
  return out;
}

template <class T>
void put(std::string& s, T v, bool big_endian = false) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big_endian)
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  s.append(b, sizeof(T));
}

Primitive only_primitive(const Scene& s) {
  REQUIRE(s.meshes.size() == 1);
  REQUIRE(s.meshes[0].primitives.size() == 1);
  return s.meshes[0].primitives[0];
}

}  // namespace

// ------------------------------------------------------------------ OBJ

TEST_CASE("OBJ: v only keeps vertex order, unreferenced vertices and polygons") {
  const fs::path dir = temp_dir("obj_v_only");
  write_text(dir / "a.obj",
             "# a comment\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 5 5 5\n"
             "f 1 2 3 4\nf -5 -3 -2\ng group\ns 1\nl 1 2\np 5\n");
  const Scene s = read_scene(dir / "a.obj");
  const Primitive& p = only_primitive(s);
  CHECK(p.vertex_count() == 5);  // vertex 5 is unreferenced but kept
  CHECK(p.face_sizes == std::vector<std::uint32_t>{4, 3});
  CHECK(p.indices == std::vector<std::uint32_t>{0, 1, 2, 3, 0, 2, 3});
  CHECK(p.find("POSITION")->at(4, 2) == 5.0);
  CHECK(p.material == -1);
  REQUIRE(s.warnings.size() == 2);
  CHECK(s.warnings[0].find("1 line elements ('l') skipped") != std::string::npos);
  CHECK(s.warnings[1].find("1 point elements ('p') skipped") != std::string::npos);

  write_scene(s, dir / "b.obj");
  const std::string out = read_text(dir / "b.obj");
  CHECK(lines_starting(out, "v ") ==
        std::vector<std::string>{"v 0 0 0", "v 1 0 0", "v 1 1 0", "v 0 1 0", "v 5 5 5"});
  CHECK(lines_starting(out, "f ") == std::vector<std::string>{"f 1 2 3 4", "f 1 3 4"});
  CHECK(lines_starting(out, "# ") == std::vector<std::string>{"# a comment"});
}

TEST_CASE("OBJ: v/vt/vn corners, materials and the source map") {
  const fs::path dir = temp_dir("obj_corners");
  // positions 1..5, vertex 5 unused; two materials interleaved; all corner forms
  const std::string text =
      "mtllib scene.mtl\n"
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 9 9 9\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0.1 0.25\n"
      "vn 0 0 1\nvn 0 0 -1\n"
      "usemtl red\n"
      "f 1/1/1 2/2/1 3/3/1\n"
      "usemtl blue\n"
      "f 1//2 3//2 4//2\n"
      "usemtl red\n"
      "f 1/4/1 3/3/1 4/4/1\n";
  write_text(dir / "a.obj", text);
  const Scene s = read_scene(dir / "a.obj");
  REQUIRE(s.meshes.size() == 1);
  const Mesh& m = s.meshes[0];
  REQUIRE(m.primitives.size() == 2);
  const Primitive& red = m.primitives[0];
  const Primitive& blue = m.primitives[1];
  CHECK(red.material == 0);
  CHECK(blue.material == 1);
  // red: corners (1,1,1) (2,2,1) (3,3,1) (1,4,1) (4,4,1) -> 5 distinct vertices
  CHECK(red.vertex_count() == 5);
  CHECK(red.face_count() == 2);
  REQUIRE(red.find("TEXCOORD_0") != nullptr);
  REQUIRE(red.find("NORMAL") != nullptr);
  // glTF convention: v flipped
  CHECK(red.find("TEXCOORD_0")->at(3, 0) == doctest::Approx(0.1));
  CHECK(red.find("TEXCOORD_0")->at(3, 1) == doctest::Approx(0.75));
  CHECK(blue.vertex_count() == 3);
  CHECK(blue.find("TEXCOORD_0") == nullptr);
  CHECK(blue.find("NORMAL")->at(0, 2) == -1.0);

  write_scene(s, dir / "b.obj");
  const std::string out = read_text(dir / "b.obj");
  // v, vt and vn lines come back in their original order (vertex 5 included)
  CHECK(lines_starting(out, "v ") == lines_starting(text, "v "));
  CHECK(lines_starting(out, "vt ") == lines_starting(text, "vt "));
  CHECK(lines_starting(out, "vn ") == lines_starting(text, "vn "));
  CHECK(lines_starting(out, "mtllib ") == std::vector<std::string>{"mtllib scene.mtl"});
  CHECK(lines_starting(out, "usemtl ") == std::vector<std::string>{"usemtl red", "usemtl blue"});
  CHECK(lines_starting(out, "f ") ==
        std::vector<std::string>{"f 1/1/1 2/2/1 3/3/1", "f 1/4/1 3/3/1 4/4/1", "f 1//2 3//2 4//2"});
  // reading the written file gives the same scene
  const Scene back = read_scene(dir / "b.obj");
  REQUIRE(back.meshes[0].primitives.size() == 2);
  CHECK(back.meshes[0].primitives[0].find("POSITION")->values == red.find("POSITION")->values);
  CHECK(back.meshes[0].primitives[0].find("TEXCOORD_0")->values == red.find("TEXCOORD_0")->values);
  CHECK(back.meshes[0].primitives[1].find("NORMAL")->values == blue.find("NORMAL")->values);
}

TEST_CASE("OBJ: a moved vertex keeps its line; a vertex that split apart gets a new one") {
  const fs::path dir = temp_dir("obj_moved");
  write_text(dir / "a.obj",
             "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n"
             "f 1/1 2/2 3/3\nf 1/4 3/3 2/2\n");
  Scene s = read_scene(dir / "a.obj");
  Primitive& p = s.meshes[0].primitives[0];
  REQUIRE(p.vertex_count() == 4);  // v1 appears with vt1 and vt4
  AttributeStream& pos = *p.find("POSITION");
  pos.values[1 * 3 + 2] = 0.5;  // move (v2, vt2) consistently
  write_scene(s, dir / "b.obj");
  CHECK(lines_starting(read_text(dir / "b.obj"), "v ") ==
        std::vector<std::string>{"v 0 0 0", "v 1 0 0.5", "v 0 1 0"});
  pos.values[3 * 3 + 0] = 7;  // (v1, vt4) no longer coincides with (v1, vt1)
  write_scene(s, dir / "c.obj");
  const std::string c = read_text(dir / "c.obj");
  CHECK(lines_starting(c, "v ") ==
        std::vector<std::string>{"v 0 0 0", "v 1 0 0.5", "v 0 1 0", "v 7 0 0"});
  CHECK(lines_starting(c, "f ") == std::vector<std::string>{"f 1/1 2/2 3/3", "f 4/4 3/3 2/2"});
}

TEST_CASE("OBJ: vertex colours and line continuations") {
  const fs::path dir = temp_dir("obj_colors");
  write_text(dir / "a.obj", "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 \\\n 0 0 1\nf 1 2 \\\n 3\n");
  const Scene s = read_scene(dir / "a.obj");
  const Primitive& p = only_primitive(s);
  REQUIRE(p.find("COLOR_0") != nullptr);
  CHECK(p.find("COLOR_0")->components == 3);
  CHECK(p.find("COLOR_0")->values == std::vector<double>{1, 0, 0, 0, 1, 0, 0, 0, 1});
  CHECK(p.indices == std::vector<std::uint32_t>{0, 1, 2});
  write_scene(s, dir / "b.obj");
  CHECK(lines_starting(read_text(dir / "b.obj"), "v ")[2] == "v 0 1 0 0 0 1");
}

TEST_CASE("OBJ: malformed input gives one-line errors with the line number") {
  const fs::path dir = temp_dir("obj_errors");
  auto err = [&](const std::string& text) {
    write_text(dir / "e.obj", text);
    return error_of(dir / "e.obj");
  };
  CHECK(error_of(bad_dir / "assimp_malformed.obj")
            .find("assimp_malformed.obj:23: vertex index 12 is out of range") != std::string::npos);
  CHECK(err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n").find("e.obj:4: vertex index 0 is invalid") !=
        std::string::npos);
  CHECK(err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n").find("e.obj:4: relative vertex index -4") !=
        std::string::npos);
  CHECK(err("v 0 0 0\nv 1 x 0\n").find("e.obj:2: cannot parse 'x' as a number") !=
        std::string::npos);
  CHECK(err("v 0 0 nan\n").find("e.obj:1: non-finite") != std::string::npos);
  CHECK(err("v 0 0 inf\n").find("e.obj:1: non-finite") != std::string::npos);
  CHECK(err("v 0 0\n").find("e.obj:1: a 'v' line needs 3 coordinates") != std::string::npos);
  CHECK(err("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/2 2/1 3/1\n")
            .find("texture coordinate index 2 is out of range") != std::string::npos);
  CHECK(err("v 0 0 0\nf 1/a 1 1\n").find("e.obj:2: cannot parse face corner '1/a'") !=
        std::string::npos);
  CHECK(err("# nothing\n").find("no vertices") != std::string::npos);
  ReadOptions small;
  small.max_elements = 2;
  write_text(dir / "e.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  CHECK(error_of(dir / "e.obj", small).find("e.obj:3: more than 2 vertices") != std::string::npos);
}

TEST_CASE("OBJ: a file without faces reads as a point cloud") {
  const fs::path dir = temp_dir("obj_points");
  write_text(dir / "a.obj", "v 0 0 0\nv 1 0 0\n");
  const Primitive& p = only_primitive(read_scene(dir / "a.obj"));
  CHECK(p.mode == PrimitiveMode::points);
  CHECK(p.vertex_count() == 2);
  CHECK(p.face_count() == 0);
}

// ------------------------------------------------------------------ PLY

namespace {

/// The same small mesh in each PLY encoding, with properties and elements the
/// reader must skip (a list in the vertex element, an edge element, a per-face
/// list of texture coordinates), uchar colours, double positions and s/t.
std::string ply_file(const std::string& encoding) {
  std::string h = "ply\nformat " + encoding +
                  " 1.0\ncomment made by a test\n"
                  "element vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
                  "property list uchar int extra\nproperty uchar red\nproperty uchar "
                  "green\nproperty uchar blue\n"
                  "property float s\nproperty float t\nproperty float confidence\n"
                  "element face 2\nproperty list uchar uint vertex_indices\nproperty list uchar "
                  "float texcoord\n"
                  "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
                  "end_header\n";
  const double pos[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0.1}, {0, 1, -2.5e-3}};
  const int col[4][3] = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {51, 102, 153}};
  const float st[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0.25f, 0.75f}};
  const unsigned faces[2][3] = {{0, 1, 2}, {0, 2, 3}};
  if (encoding == "ascii") {
    std::ostringstream o;
    o.precision(17);
    for (int i = 0; i < 4; ++i)
      o << pos[i][0] << " " << pos[i][1] << " " << pos[i][2] << " 2 7 8 " << col[i][0] << " "
        << col[i][1] << " " << col[i][2] << " " << st[i][0] << " " << st[i][1] << " 0.5\n";
    for (const auto& f : faces) o << "3 " << f[0] << " " << f[1] << " " << f[2] << " 2 0.5 0.5\n";
    o << "0 1\n";
    return h + o.str();
  }
  const bool be = encoding == "binary_big_endian";
  for (int i = 0; i < 4; ++i) {
    for (double x : pos[i]) put(h, x, be);
    put(h, std::uint8_t{2});
    put(h, std::int32_t{7}, be);
    put(h, std::int32_t{8}, be);
    for (int c : col[i]) put(h, static_cast<std::uint8_t>(c));
    for (float x : st[i]) put(h, x, be);
    put(h, 0.5f, be);
  }
  for (const auto& f : faces) {
    put(h, std::uint8_t{3});
    for (unsigned v : f) put(h, std::uint32_t{v}, be);
    put(h, std::uint8_t{2});
    put(h, 0.5f, be);
    put(h, 0.5f, be);
  }
  put(h, std::int32_t{0}, be);
  put(h, std::int32_t{1}, be);
  return h;
}

}  // namespace

TEST_CASE("PLY: ascii, binary little and big endian read the same values") {
  const fs::path dir = temp_dir("ply_encodings");
  std::vector<Scene> scenes;
  for (const char* enc : {"ascii", "binary_little_endian", "binary_big_endian"}) {
    CAPTURE(enc);
    write_text(dir / (std::string(enc) + ".ply"), ply_file(enc));
    scenes.push_back(read_scene(dir / (std::string(enc) + ".ply")));
    const Primitive& p = only_primitive(scenes.back());
    CHECK(p.vertex_count() == 4);
    CHECK(p.indices == std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3});
    CHECK(p.find("POSITION")->at(3, 2) == -2.5e-3);
    const AttributeStream* c = p.find("COLOR_0");
    REQUIRE(c != nullptr);
    CHECK(c->component_type == ComponentType::u8);
    CHECK(c->normalized);
    CHECK(c->at(3, 0) == doctest::Approx(0.2));
    CHECK(p.find("TEXCOORD_0")->at(3, 1) == 0.25);  // 1 - 0.75
    const std::string warnings = [&] {
      std::string all;
      for (const auto& w : scenes.back().warnings) all += w + "\n";
      return all;
    }();
    CHECK(warnings.find("vertex properties skipped: extra, confidence") != std::string::npos);
    CHECK(warnings.find("element 'edge' (1) skipped") != std::string::npos);
    CHECK(warnings.find("face properties skipped: texcoord") != std::string::npos);
  }
  for (std::size_t i = 1; i < scenes.size(); ++i)
    for (const char* a : {"POSITION", "COLOR_0", "TEXCOORD_0"})
      CHECK(only_primitive(scenes[i]).find(a)->values == only_primitive(scenes[0]).find(a)->values);
}

TEST_CASE("PLY: binary <-> ascii round trips keep every value") {
  const fs::path dir = temp_dir("ply_roundtrip");
  write_text(dir / "in.ply", ply_file("binary_little_endian"));
  const Scene a = read_scene(dir / "in.ply");
  write_scene(a, dir / "ascii.ply", {.binary = false});
  CHECK(read_text(dir / "ascii.ply").rfind("ply\nformat ascii 1.0\n", 0) == 0);
  const Scene b = read_scene(dir / "ascii.ply");
  write_scene(b, dir / "binary.ply", {.binary = true});
  CHECK(read_text(dir / "binary.ply").rfind("ply\nformat binary_little_endian 1.0\n", 0) == 0);
  const Scene c = read_scene(dir / "binary.ply");
  for (const Scene* s : {&b, &c}) {
    const Primitive& p = only_primitive(*s);
    for (const char* name : {"POSITION", "COLOR_0", "TEXCOORD_0"}) {
      CAPTURE(name);
      CHECK(p.find(name)->values == only_primitive(a).find(name)->values);
    }
    CHECK(p.indices == only_primitive(a).indices);
  }
  // double positions stay double, comments are kept
  CHECK(read_text(dir / "ascii.ply").find("property double x\n") != std::string::npos);
  CHECK(read_text(dir / "ascii.ply").find("comment made by a test\n") != std::string::npos);

  // float data: the dragon's layout
  write_text(dir / "f.ply",
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float "
             "y\nproperty float z\n"
             "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
             "0.032027 0.056575 -0.0503644\n0.1 0.2 0.3\n1e-7 3.4028e38 -0\n3 0 1 2\n");
  const Scene f = read_scene(dir / "f.ply");
  CHECK(only_primitive(f).find("POSITION")->at(1, 0) == static_cast<double>(0.1f));
  write_scene(f, dir / "f_bin.ply");
  write_scene(read_scene(dir / "f_bin.ply"), dir / "f_ascii.ply", {.binary = false});
  CHECK(read_text(dir / "f_ascii.ply").find("0.032027 0.056575 -0.0503644\n0.1 0.2 0.3\n") !=
        std::string::npos);
  CHECK(only_primitive(read_scene(dir / "f_ascii.ply")).find("POSITION")->values ==
        only_primitive(f).find("POSITION")->values);
}

TEST_CASE("PLY: polygons, vertex_index, tristrips and any list types") {
  const fs::path dir = temp_dir("ply_layouts");
  write_text(dir / "quad.ply",
             "ply\r\nformat ascii 1.0\r\nelement vertex 5\r\nproperty float x\r\nproperty float "
             "y\r\nproperty float z\r\n"
             "element face 2\r\nproperty uchar flags\r\nproperty list ushort short "
             "vertex_index\r\nend_header\r\n"
             "0 0 0\r\n1 0 0\r\n1 1 0\r\n0 1 0\r\n2 2 0\r\n7 4 0 1 2 3\r\n7 3 1 4 2\r\n");
  const Primitive& q = only_primitive(read_scene(dir / "quad.ply"));
  CHECK(q.face_sizes == std::vector<std::uint32_t>{4, 3});
  CHECK(q.indices == std::vector<std::uint32_t>{0, 1, 2, 3, 1, 4, 2});

  std::string strip =
      "ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\nproperty float "
      "y\nproperty float z\n"
      "element tristrips 1\nproperty list int int vertex_indices\nend_header\n";
  for (int i = 0; i < 5; ++i) {
    put(strip, static_cast<float>(i));
    put(strip, static_cast<float>(i % 2));
    put(strip, 0.0f);
  }
  put(strip, std::int32_t{6});
  for (int v : {0, 1, 2, -1, 2, 3}) put(strip, std::int32_t{v});
  write_text(dir / "strip.ply", strip);
  // 0 1 2 | restart | 2 3 (too short): one triangle
  const Primitive& t = only_primitive(read_scene(dir / "strip.ply"));
  CHECK(t.indices == std::vector<std::uint32_t>{0, 1, 2});
}

TEST_CASE("PLY: bad files are refused with clear messages") {
  const fs::path dir = temp_dir("ply_errors");
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float "
      "y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  std::string good = header;
  for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) put(good, v);
  put(good, std::uint8_t{3});
  for (int v : {0, 1, 2}) put(good, std::int32_t{v});
  write_text(dir / "good.ply", good);
  CHECK(only_primitive(read_scene(dir / "good.ply")).face_count() == 1);

  auto err = [&](const std::string& bytes) {
    write_text(dir / "e.ply", bytes);
    return error_of(dir / "e.ply");
  };
  // truncated in the face list
  CHECK(err(good.substr(0, good.size() - 3)).find("e.ply: face 0: truncated") != std::string::npos);
  // truncated in the vertex list: detected from the header counts before reading
  CHECK(err(good.substr(0, header.size() + 20))
            .find("truncated: element 'vertex' needs at least 36 bytes") != std::string::npos);
  // index out of range
  std::string oor = good;
  oor[oor.size() - 4] = 9;
  CHECK(err(oor).find("face 0: vertex index 9 out of range (3 vertices)") != std::string::npos);
  // NaN coordinate
  std::string nan = header;
  put(nan, std::numeric_limits<float>::quiet_NaN());
  nan += good.substr(header.size() + 4);
  CHECK(err(nan).find("vertex 0: non-finite coordinate") != std::string::npos);
  // header problems
  CHECK(err("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n")
            .find("lacks x, y or z") != std::string::npos);
  CHECK(
      err("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n").find("no 'end_header'") !=
      std::string::npos);
  CHECK(err("ply\nformat ascii 2.0\n").find("e.ply:2: unsupported PLY version '2.0'") !=
        std::string::npos);
  CHECK(err("ply\nformat ascii 1.0\nelement vertex 1\nproperty quaternion x\n")
            .find("e.ply:4: unknown property type 'quaternion'") != std::string::npos);
  CHECK(err("solid x\n").find("not a PLY file") != std::string::npos);
  // a header claiming a huge count fails before allocating
  CHECK(err("ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\n"
            "property float y\nproperty float z\nend_header\n")
            .find("claims 1000000000000 entries, more than the limit") != std::string::npos);
  CHECK(
      err("ply\nformat binary_little_endian 1.0\nelement vertex 100000000\nproperty float x\n"
          "property float y\nproperty float z\nend_header\n")
          .find("truncated: element 'vertex' needs at least 1200000000 bytes but only 0 remain") !=
      std::string::npos);
  // ascii: unparsable numbers, counts that disagree with the content
  const std::string ah =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float "
      "z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  CHECK(err(ah + "0 0 0\n1 0 zero\n0 1 0\n3 0 1 2\n")
            .find("e.ply:11: cannot parse 'zero' as a number") != std::string::npos);
  CHECK(err(ah + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 2\n")
            .find("e.ply:14: more data than the header declares") != std::string::npos);
  CHECK(
      err(ah + "0 0 0\n1 0 0\n0 1 0\n")
          .find("e.ply: truncated: element 'face' declares 1 entries but the file ends after 0") !=
      std::string::npos);
  CHECK(err(ah + "0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n")
            .find("e.ply:13: face 0: vertex index -1 out of range") != std::string::npos);
  ReadOptions small;
  small.max_elements = 2;
  CHECK(error_of(dir / "good.ply", small).find("element 'vertex' claims 3 entries") !=
        std::string::npos);
}

// ------------------------------------------------------------------ OFF

TEST_CASE("OFF: headers, comments, polygons, colours") {
  const fs::path dir = temp_dir("off_variants");
  write_text(dir / "a.off",
             "OFF 4 2 0 # counts on the header line\n# comment\n0 0 0\n1 0 0\n\n1 1 0\n0 1 0\n"
             "4 0 1 2 3 255 0 0\n3 0 2 3\n");
  const Primitive& a = only_primitive(read_scene(dir / "a.off"));
  CHECK(a.vertex_count() == 4);
  CHECK(a.face_sizes == std::vector<std::uint32_t>{4, 3});
  CHECK(a.find("COLOR_0") == nullptr);  // per-face colours are ignored

  write_text(dir / "c.off",
             "COFF\n3 1 0\n0 0 0 255 0 0\n1 0 0 0 255 0 128\n0 1 0 0 0 255\n3 0 1 2\n");
  const Primitive& c = only_primitive(read_scene(dir / "c.off"));
  REQUIRE(c.find("COLOR_0") != nullptr);
  CHECK(c.find("COLOR_0")->components == 4);
  CHECK(c.find("COLOR_0")->at(0, 0) == 1.0);
  CHECK(c.find("COLOR_0")->at(1, 3) == doctest::Approx(128.0 / 255.0));
  CHECK(c.find("COLOR_0")->at(2, 3) == 1.0);

  write_text(dir / "n.off",
             "STNOFF\n3 1 0\n0 0 0 0 0 1 0 0\n1 0 0 0 0 1 1 0\n0 1 0 0 0 1 0 1\n3 0 1 2\n");
  const Primitive& n = only_primitive(read_scene(dir / "n.off"));
  CHECK(n.find("NORMAL")->at(2, 2) == 1.0);
  CHECK(n.find("TEXCOORD_0")->at(2, 1) == 0.0);  // flipped
  write_scene(read_scene(dir / "n.off"), dir / "n2.off");
  CHECK(read_text(dir / "n2.off") ==
        "STNOFF\n3 1 0\n0 0 0 0 0 1 0 0\n1 0 0 0 0 1 1 0\n0 1 0 0 0 1 0 1\n3 0 1 2\n");

  // the bundled bad-but-valid files read
  CHECK(only_primitive(read_scene(bad_dir / "degtri_sliding.off")).face_count() == 8);
  CHECK(only_primitive(read_scene(bad_dir / "fold.off")).face_count() == 12);
  CHECK(only_primitive(read_scene(bad_dir / "negative.off")).face_count() == 6);
}

TEST_CASE("OFF: errors") {
  const fs::path dir = temp_dir("off_errors");
  auto err = [&](const std::string& text) {
    write_text(dir / "e.off", text);
    return error_of(dir / "e.off");
  };
  CHECK(error_of(bad_dir / "assimp_empty.off").find("assimp_empty.off: empty file") !=
        std::string::npos);
  CHECK(err("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n")
            .find("e.off:6: face 0: vertex index 3 out of range") != std::string::npos);
  CHECK(err("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
            .find("truncated: the header declares 2 faces but the file ends after 1") !=
        std::string::npos);
  CHECK(err("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 2\n")
            .find("more data than the header declares") != std::string::npos);
  CHECK(
      err("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 1.5.5\n3 0 1 2\n").find("e.off:5: cannot parse '1.5.5'") !=
      std::string::npos);
  CHECK(err("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 -nan\n3 0 1 2\n")
            .find("e.off:5: a vertex coordinate is not finite") != std::string::npos);
  CHECK(err("4OFF\n").find("only 3-dimensional OFF") != std::string::npos);
  CHECK(err("OFF BINARY\n").find("binary OFF is not supported") != std::string::npos);
  CHECK(err("PLY\n").find("not an OFF file") != std::string::npos);
  CHECK(err("OFF\n1000000000 1 0\n0 0 0\n")
            .find("truncated: the header declares 1000000000 vertices") != std::string::npos);
  ReadOptions small;
  small.max_elements = 2;
  write_text(dir / "e.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  CHECK(error_of(dir / "e.off", small).find("more than the limit of 2") != std::string::npos);
}

// ------------------------------------------------------------------ STL

TEST_CASE("STL: binary (also when the header begins with 'solid') and ASCII") {
  const fs::path dir = temp_dir("stl");
  std::string bin = "solid but actually binary";
  bin.resize(80, ' ');
  put(bin, std::uint32_t{2});
  const float tris[2][9] = {{0, 0, 0, 1, 0, 0, 0, 1, 0}, {1, 0, 0, 1, 1, 0, 0, 1, 0}};
  for (const auto& t : tris) {
    for (int k = 0; k < 3; ++k) put(bin, 0.0f);
    for (float x : t) put(bin, x);
    put(bin, std::uint16_t{0});
  }
  write_text(dir / "b.stl", bin);
  const Scene b = read_scene(dir / "b.stl");
  const Primitive& p = only_primitive(b);
  CHECK(p.vertex_count() == 6);  // a triangle soup
  CHECK(p.face_count() == 2);
  CHECK_FALSE(p.source_indexed);
  CHECK(p.find("POSITION")->at(4, 1) == 1.0);

  write_text(dir / "a.stl",
             "solid thing\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   "
             "vertex 0 1 0\n"
             "  endloop\n endfacet\nendsolid thing\n");
  const Scene a = read_scene(dir / "a.stl");
  CHECK(a.meshes[0].name == "thing");
  CHECK(only_primitive(a).vertex_count() == 3);

  // round trips, normals computed from the geometry
  write_scene(b, dir / "b2.stl");
  const std::string b2 = read_text(dir / "b2.stl");
  REQUIRE(b2.size() == 84 + 2 * 50);
  CHECK(b2.rfind("solid", 0) != 0);
  float nz;
  std::memcpy(&nz, b2.data() + 84 + 8, 4);
  CHECK(nz == 1.0f);
  CHECK(only_primitive(read_scene(dir / "b2.stl")).find("POSITION")->values ==
        p.find("POSITION")->values);
  write_scene(b, dir / "b3.stl", {.binary = false});
  CHECK(read_text(dir / "b3.stl").rfind("solid b\nfacet normal 0 0 1\n", 0) == 0);
  CHECK(only_primitive(read_scene(dir / "b3.stl")).find("POSITION")->values ==
        p.find("POSITION")->values);
}

TEST_CASE("STL: errors") {
  const fs::path dir = temp_dir("stl_errors");
  auto err = [&](const std::string& bytes) {
    write_text(dir / "e.stl", bytes);
    return error_of(dir / "e.stl");
  };
  std::string bin(80, ' ');
  put(bin, std::uint32_t{3});
  bin.append(60, '\0');
  CHECK(err(bin).find("truncated binary STL: the header declares 3 triangles (234 bytes) but the "
                      "file has 144") != std::string::npos);
  CHECK(
      err("solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0\n  endloop\n")
          .find("e.stl:6: cannot parse 'endloop' as a vertex coordinate") != std::string::npos);
  CHECK(err("solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n  "
            "endloop\n endfacet\n")
            .find("e.stl:2: facet 0 has fewer than 3 vertices") != std::string::npos);
  CHECK(err("solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   "
            "vertex 0 1")
            .find("unexpected end of file") != std::string::npos);
  CHECK(err("solid x\nendsolid x\n").find("no facets") != std::string::npos);
  CHECK(err("hello").find("not an STL file") != std::string::npos);
}

// ------------------------------------------------------------------ common

TEST_CASE("gzip-compressed mesh files read and write") {
  const fs::path dir = temp_dir("gzip");
  write_text(dir / "a.ply", ply_file("ascii"));
  const Scene a = read_scene(dir / "a.ply");
  write_scene(a, dir / "b.ply.gz");
  const std::string gz = read_text(dir / "b.ply.gz");
  REQUIRE(gz.size() > 2);
  CHECK(static_cast<unsigned char>(gz[0]) == 0x1f);
  CHECK(static_cast<unsigned char>(gz[1]) == 0x8b);
  CHECK(format_from_path("x.PLY.GZ") == FileFormat::ply);
  CHECK_THROWS_AS(format_from_path("x.gltf.gz"), InvalidArgument);
  const Scene b = read_scene(dir / "b.ply.gz");
  CHECK(only_primitive(b).find("POSITION")->values == only_primitive(a).find("POSITION")->values);
  write_text(dir / "c.obj.gz", gz.substr(0, gz.size() / 2));
  CHECK(error_of(dir / "c.obj.gz").find("c.obj.gz: truncated gzip data") != std::string::npos);
  write_text(dir / "d.off.gz", "OFF\n");
  CHECK(error_of(dir / "d.off.gz").find("not gzip data") != std::string::npos);
}

TEST_CASE("writers: failures leave no file, scenes built in code write every primitive") {
  const fs::path dir = temp_dir("writers");
  Scene s;
  s.meshes.push_back(fixtures::mesh(fixtures::grid(2, 2)));
  s.meshes.push_back(fixtures::seamed_cube());
  for (const char* ext : {".obj", ".ply", ".off", ".stl"}) {
    CAPTURE(ext);
    const fs::path out = dir / (std::string("s") + ext);
    write_scene(s, out);
    const Scene back = read_scene(out);
    std::size_t faces = 0;
    for (const auto& p : back.meshes[0].primitives) faces += p.face_count();
    CHECK(faces == 8 + 12);
  }
  // OBJ keeps both meshes as objects
  CHECK(lines_starting(read_text(dir / "s.obj"), "o ") ==
        std::vector<std::string>{"o fixture", "o cube"});

  CHECK_THROWS_AS(write_scene(s, dir / "missing" / "x.ply"), OutputError);
  CHECK_FALSE(fs::exists(dir / "missing"));
  Scene points;
  points.meshes.push_back(fixtures::mesh(fixtures::grid(1, 1)));
  points.meshes[0].primitives[0].mode = PrimitiveMode::points;
  points.meshes[0].primitives[0].indices.clear();
  write_text(dir / "keep.stl", "old");
  CHECK_THROWS_AS(write_scene(points, dir / "keep.stl"), OutputError);
  CHECK(read_text(dir / "keep.stl") == "old");
  write_scene(points, dir / "points.ply");
  CHECK(only_primitive(read_scene(dir / "points.ply")).mode == PrimitiveMode::points);
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++files;
  CHECK(files == 6);  // s.obj s.ply s.off s.stl keep.stl points.ply, no temporary files
}
