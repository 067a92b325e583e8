// The fairmesh command-line tool run as a user would: exit codes, one-line
// error messages, conversions, atomic output. Needs FAIRMESH_CLI (the path of
// the built binary, set by tests/CMakeLists.txt when the tool is built).

#include <doctest/doctest.h>
#include <unistd.h>

#ifdef FAIRMESH_CLI

#include <sys/wait.h>

#include <cstdlib>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_run.hpp"
#include "fairmesh/io/io.hpp"
#include "scene_fixtures.hpp"

using namespace fairmesh;
namespace fs = std::filesystem;

namespace {

using Run = fixtures::CliRun;
using fixtures::quote;
using fixtures::run_cli;

std::size_t lines(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

std::vector<std::string> v_lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("v ", 0) == 0) out.push_back(line);
  return out;
}

const fs::path samples = fs::path(FAIRMESH_SAMPLES_DIR) / "data" / "meshes";

}  // namespace

TEST_CASE("cli: input errors exit 2 with one line naming the file") {
  const fs::path dir = fixtures::temp_dir("cli_input");
  Run r = run_cli("info " + quote(dir / "missing.obj"));
  CHECK(r.code == 2);
  CHECK(lines(r.err) == 1);
  CHECK(r.err == "fairmesh: error: " + (dir / "missing.obj").string() + ": no such file\n");

  fs::create_directories(dir / "folder.ply");
  r = run_cli("info " + quote(dir / "folder.ply"));
  CHECK(r.code == 2);
  CHECK(r.err.find("folder.ply: is a directory") != std::string::npos);

  fixtures::write_text(dir / "a.xyz", "1 2 3\n");
  r = run_cli("convert " + quote(dir / "a.xyz") + " " + quote(dir / "b.ply"));
  CHECK(r.code == 2);
  CHECK(r.err.find("a.xyz: unknown file extension '.xyz'") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "b.ply"));

  r = run_cli("info " +
              quote(fs::path(FAIRMESH_TEST_DATA_DIR) / "meshes" / "bad" / "assimp_malformed.obj"));
  CHECK(r.code == 2);
  CHECK(lines(r.err) == 1);
  CHECK(r.err.find("assimp_malformed.obj:23: vertex index 12 is out of range") !=
        std::string::npos);

  r = run_cli("info");
  CHECK(r.code == 1);  // usage
}

TEST_CASE("cli: output errors exit 4 and leave nothing behind") {
  const fs::path dir = fixtures::temp_dir("cli_output");
  const fs::path in = samples / "cube_quad.off";
  // the output folder does not exist / is a file
  Run r = run_cli("convert " + quote(in) + " " + quote(dir / "nope" / "out.ply"));
  CHECK(r.code == 4);
  CHECK(lines(r.err) == 1);
  CHECK(r.err.find("out.ply: output folder") != std::string::npos);
  fixtures::write_text(dir / "file", "x");
  r = run_cli("convert " + quote(in) + " " + quote(dir / "file" / "out.ply"));
  CHECK(r.code == 4);
  CHECK(fs::is_regular_file(dir / "file"));

  // unknown output extension: a usage error, detected before reading
  r = run_cli("convert " + quote(in) + " " + quote(dir / "out.dae"));
  CHECK(r.code == 1);

  // an existing output is left intact when the conversion fails
  fixtures::write_text(dir / "keep.ply", "precious");
  r = run_cli("convert " +
              quote(fs::path(FAIRMESH_TEST_DATA_DIR) / "meshes" / "bad" / "assimp_empty.off") +
              " " + quote(dir / "keep.ply"));
  CHECK(r.code == 2);
  CHECK(fixtures::read_text(dir / "keep.ply") == "precious");
  fixtures::write_text(
      dir / "points.ply",
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n0 0 0\n1 1 1\n");
  fixtures::write_text(dir / "keep.stl", "precious");
  r = run_cli("convert " + quote(dir / "points.ply") + " " + quote(dir / "keep.stl"));
  CHECK(r.code == 4);
  CHECK(r.err.find("keep.stl: nothing to write") != std::string::npos);
  CHECK(fixtures::read_text(dir / "keep.stl") == "precious");

  // refusing to overwrite the input without --in-place
  fs::copy_file(in, dir / "self.off");
  const std::string before = fixtures::read_text(dir / "self.off");
  r = run_cli("convert " + quote(dir / "self.off") + " " + quote(dir / "self.off"));
  CHECK(r.code == 4);
  CHECK(r.err.find("use --in-place") != std::string::npos);
  CHECK(fixtures::read_text(dir / "self.off") == before);
  r = run_cli("-q convert --in-place " + quote(dir / "self.off") + " " + quote(dir / "self.off"));
  CHECK(r.code == 0);
  CHECK(r.err.empty());
  CHECK(read_scene(dir / "self.off").meshes[0].primitives[0].face_count() == 6);

  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  CHECK(names ==
        std::vector<std::string>{"file", "keep.ply", "keep.stl", "points.ply", "self.off"});
}

TEST_CASE("cli: convert round trips") {
  const fs::path dir = fixtures::temp_dir("cli_convert");
  // OBJ -> OBJ keeps the vertex order exactly
  Run r = run_cli("convert " + quote(samples / "bunny_npm.obj") + " " + quote(dir / "bunny.obj"));
  REQUIRE(r.code == 0);
  CHECK(r.err.find("wrote") != std::string::npos);
  CHECK(v_lines(fixtures::read_text(dir / "bunny.obj")) ==
        v_lines(fixtures::read_text(samples / "bunny_npm.obj")));

  // OFF -> PLY (binary) -> PLY (ascii) -> PLY (binary): equal values
  REQUIRE(run_cli("convert " + quote(samples / "fandisk.off") + " " + quote(dir / "a.ply")).code ==
          0);
  REQUIRE(run_cli("convert --ascii " + quote(dir / "a.ply") + " " + quote(dir / "b.ply")).code ==
          0);
  REQUIRE(run_cli("convert " + quote(dir / "b.ply") + " " + quote(dir / "c.ply")).code == 0);
  CHECK(fixtures::read_text(dir / "b.ply").find("format ascii 1.0") != std::string::npos);
  const Scene a = read_scene(dir / "a.ply"), b = read_scene(dir / "b.ply"),
              c = read_scene(dir / "c.ply");
  CHECK(a.meshes[0].primitives[0].find("POSITION")->values ==
        b.meshes[0].primitives[0].find("POSITION")->values);
  CHECK(a.meshes[0].primitives[0].find("POSITION")->values ==
        c.meshes[0].primitives[0].find("POSITION")->values);
  CHECK(a.meshes[0].primitives[0].indices == c.meshes[0].primitives[0].indices);
  CHECK(fixtures::read_text(dir / "a.ply") == fixtures::read_text(dir / "c.ply"));

  // OFF (polygons) -> OFF, -> STL (soup) -> OBJ
  REQUIRE(
      run_cli("convert " + quote(samples / "double-torus-example.off") + " " + quote(dir / "t.off"))
          .code == 0);
  const Scene t = read_scene(dir / "t.off");
  CHECK(t.meshes[0].primitives[0].face_sizes ==
        read_scene(samples / "double-torus-example.off").meshes[0].primitives[0].face_sizes);
  REQUIRE(run_cli("convert --ascii " + quote(dir / "t.off") + " " + quote(dir / "t.stl")).code ==
          0);
  REQUIRE(run_cli("convert " + quote(dir / "t.stl") + " " + quote(dir / "t.obj")).code == 0);
  const Scene soup_scene = read_scene(dir / "t.obj");
  const Primitive& soup = soup_scene.meshes[0].primitives[0];
  CHECK(soup.face_count() == 466);
  CHECK(soup.vertex_count() == 3 * 466);

  // gzip
  REQUIRE(run_cli("convert " + quote(samples / "joint.off") + " " + quote(dir / "j.ply.gz")).code ==
          0);
  CHECK(read_scene(dir / "j.ply.gz").meshes[0].primitives[0].vertex_count() == 221);
}

TEST_CASE("cli: info, human-readable and JSON") {
  Run r = run_cli("info " + quote(samples / "joint.off"));
  REQUIRE(r.code == 0);
  CHECK(r.out.find("primitive 0: triangles, 221 vertices, 446 triangles") != std::string::npos);
  CHECK(r.out.find("genus: 2") != std::string::npos);

  r = run_cli("info --json " + quote(samples / "mesh_with_border.off"));
  REQUIRE(r.code == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["info_version"] == 1);
  CHECK(j["format"] == "off");
  const auto& m = j["meshes"][0];
  CHECK(m["primitives"][0]["attributes"][0]["name"] == "POSITION");
  CHECK(m["primitives"][0]["attributes"][0]["component_type"] == "FLOAT");
  CHECK(m["welded"]["boundary_loops"] == 1);
  CHECK(m["welded"]["genus"] == 0);
  CHECK(m["welded"]["component_list"].size() == 1);
  CHECK(m["welded"]["bounding_box"]["min"].size() == 3);

  // the seamed layout of an OBJ with UVs welds
  const fs::path dir = fixtures::temp_dir("cli_info");
  Scene cube;
  cube.meshes.push_back(fixtures::seamed_cube());
  write_scene(cube, dir / "cube.obj");
  r = run_cli("info --json " + quote(dir / "cube.obj"));
  REQUIRE(r.code == 0);
  const auto c = nlohmann::json::parse(r.out);
  CHECK(c["meshes"][0]["primitives"][0]["vertices"] == 24);
  CHECK(c["meshes"][0]["welded"]["vertices"] == 8);
  CHECK(c["meshes"][0]["welded"]["genus"] == 0);
}

#endif  // FAIRMESH_CLI

TEST_CASE("cli: stages lists every stage with its options and untruncated bounds") {
  const Run r = run_cli("stages");
  CHECK(r.code == 0);
  for (const char* stage : {"subdivide:", "fit:", "simplify:", "improve:", "denoise:"})
    CHECK(r.out.find(stage) != std::string::npos);
  // denoise's lambda is bounded by 1e6: printed whole, not cut to "100000"
  const auto at = r.out.find("    lambda = 0");
  REQUIRE(at != std::string::npos);
  CHECK(r.out.substr(at, r.out.find('\n', at) - at) == "    lambda = 0  (>= 0, <= 1e+06)");
}
