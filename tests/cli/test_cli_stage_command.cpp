// The one path of the stage commands (denoise, simplify, improve, run,
// subdivide; tools/fairmesh/stage_command.cpp) run as a user would: files
// without a surface mesh are refused with exit 2 and no output, the readers'
// warnings reach stderr (not with -q), every command ends with the same summary.

#include <doctest/doctest.h>

#ifdef FAIRMESH_CLI

#include <algorithm>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"  // also scene_fixtures.hpp, fairmesh/io.hpp

using namespace fairmesh;
namespace fs = std::filesystem;

namespace {

using Run = fixtures::CliRun;
using fixtures::quote;

std::size_t lines(const std::string& s) {
  return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n'));
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// Every stage command on IN -> OUT, with the options it needs.
std::vector<std::string> stage_commands(const fs::path& in, const fs::path& out,
                                        const fs::path& pipeline) {
  const std::string io = " " + quote(in) + " " + quote(out);
  return {"denoise" + io,
          "simplify" + io + " --ratio 0.5",
          "simplify" + io + " --ratio 0.5 --improve",
          "improve" + io,
          "run --stage denoise" + io,
          "run --stage simplify:ratio=0.5 --stage improve" + io,
          "run " + quote(pipeline) + io,
          "run --dry-run --stage denoise" + io,
          "subdivide" + io + " --levels 1"};
}

// A mesh of one POINTS and one LINES primitive over the same 4 positions.
Mesh points_and_lines() {
  Mesh m;
  m.name = "wire";
  Primitive points;
  points.mode = PrimitiveMode::points;
  points.attributes.push_back(
      {.name = "POSITION", .components = 3, .values = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1}});
  points.source_indexed = false;
  Primitive lines = points;
  lines.mode = PrimitiveMode::lines;
  lines.indices = {0, 1, 1, 2, 2, 3};
  lines.source_indexed = true;
  m.primitives = {points, lines};
  return m;
}

}  // namespace

TEST_CASE("cli stage commands: no surface mesh is an input error, nothing written") {
  const fs::path dir = fixtures::temp_dir("cli_stage_no_surface");
  fixtures::write_text(dir / "denoise.json", R"({"stages": [{"stage": "denoise"}]})");
  // a PLY point cloud (vertices, no face element)
  fixtures::write_text(
      dir / "cloud.ply",
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n");
  // a glTF whose only mesh has POINTS and LINES primitives
  Scene wire;
  wire.meshes.push_back(points_and_lines());
  write_scene(wire, dir / "wire.gltf");
  const Scene back = read_scene(dir / "wire.gltf");
  REQUIRE(back.meshes.size() == 1);
  REQUIRE(back.meshes[0].primitives.size() == 2);
  CHECK(back.meshes[0].primitives[0].mode == PrimitiveMode::points);
  CHECK(back.meshes[0].primitives[1].mode == PrimitiveMode::lines);

  for (const auto& [file, primitives] :
       std::vector<std::pair<std::string, int>>{{"cloud.ply", 1}, {"wire.gltf", 2}}) {
    const fs::path in = dir / file;
    const std::string before = fixtures::read_text(in);
    for (const std::string ext : {".ply", ".glb"}) {
      const fs::path out = dir / ("out" + ext);
      for (const std::string& cmd : stage_commands(in, out, dir / "denoise.json")) {
        CAPTURE(cmd);
        const Run r = fixtures::run_cli(cmd);
        CHECK(r.code == 2);
        CHECK(lines(r.err) == 1);
        CHECK(r.err == "fairmesh: error: " + in.string() + ": no surface mesh to process (only " +
                           std::to_string(primitives) +
                           " point/line primitive(s)); nothing written\n");
        CHECK_FALSE(fs::exists(out));
      }
      // an existing output is left as it was
      fixtures::write_text(out, "precious");
      const Run r = fixtures::run_cli("-q denoise " + quote(in) + " " + quote(out));
      CHECK(r.code == 2);
      CHECK(fixtures::read_text(out) == "precious");
      fs::remove(out);
    }
    CHECK(fixtures::read_text(in) == before);  // the input is only read
  }

  // a scene with a surface mesh, but --mesh picks only the wire mesh
  Scene mixed;
  mixed.meshes.push_back(fixtures::mesh(fixtures::icosphere(1), "ball"));
  mixed.meshes.push_back(points_and_lines());
  write_scene(mixed, dir / "mixed.glb");
  Run r = fixtures::run_cli("run --stage denoise --mesh wire " + quote(dir / "mixed.glb") + " " +
                            quote(dir / "m.glb"));
  CHECK(r.code == 2);
  CHECK(lines(r.err) == 1);
  CHECK(contains(r.err, "mixed.glb: no surface mesh to process among the --mesh names"));
  CHECK_FALSE(fs::exists(dir / "m.glb"));
  // without the filter the ball is processed and the wire mesh is passed through
  r = fixtures::run_cli("-q denoise " + quote(dir / "mixed.glb") + " " + quote(dir / "m.glb"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const Scene m = read_scene(dir / "m.glb");
  REQUIRE(m.meshes.size() == 2);
  CHECK(m.meshes[1].primitives.size() == 2);
  CHECK(m.meshes[1].primitives[1].indices == std::vector<std::uint32_t>{0, 1, 1, 2, 2, 3});

  // --mesh takes one value per occurrence in every stage command (IN OUT stay positional)
  for (const std::string cmd : {"denoise", "improve", "simplify --ratio 0.5", "subdivide"}) {
    CAPTURE(cmd);
    r = fixtures::run_cli("-q " + cmd + " --mesh ball " + quote(dir / "mixed.glb") + " " +
                          quote(dir / "m2.glb"));
    CHECK(r.code == 0);
    CHECK(fs::exists(dir / "m2.glb"));
    fs::remove(dir / "m2.glb");
  }

  // usage errors still come first (exit 1), before the input is looked at
  r = fixtures::run_cli("denoise " + quote(dir / "cloud.ply") + " " + quote(dir / "x.ply") +
                        " --strength 3");
  CHECK(r.code == 1);
  r = fixtures::run_cli("simplify " + quote(dir / "cloud.ply") + " " + quote(dir / "x.ply"));
  CHECK(r.code == 1);  // no target
  CHECK_FALSE(fs::exists(dir / "x.ply"));
}

TEST_CASE(
    "cli stage commands: never overwrite the reference, a fit target or the input by --report") {
  const fs::path dir = fixtures::temp_dir("cli_stage_overwrite");
  for (const auto& [file, level] :
       std::vector<std::pair<std::string, int>>{{"ref.off", 2}, {"in.off", 1}}) {
    Scene s;
    s.meshes.push_back(fixtures::mesh(fixtures::icosphere(level), "ball"));
    write_scene(s, dir / file);
  }
  fixtures::write_text(dir / "p.json", R"({"stages": [{"stage": "denoise"}]})");
  const std::string ref_before = fixtures::read_text(dir / "ref.off");
  const std::string in_before = fixtures::read_text(dir / "in.off");
  const std::string in = quote(dir / "in.off"), ref = quote(dir / "ref.off");
  struct Case {
    std::string cmd, message;
  };
  const std::vector<Case> cases = {
      {"improve " + in + " " + ref + " --reference " + ref, "ref.off: is the reference"},
      {"fit " + in + " " + ref + " " + ref, "ref.off: is the file of fit option 'target'"},
      {"run --stage fit:target=" + quote(dir / "ref.off") + " " + in + " " + ref,
       "ref.off: is the file of fit option 'target'"},
      {"improve " + in + " " + quote(dir / "o.off") + " --reference " + ref + " --report " + ref,
       "ref.off: the report would overwrite the reference"},
      {"denoise " + in + " " + quote(dir / "o.off") + " --report " + in,
       "in.off: the report would overwrite the input"},
      // the same path spelled differently, before the output exists
      {"denoise " + in + " " + quote(dir / "o.off") + " --report " +
           quote(dir / "sub" / ".." / "o.off"),
       "o.off: the report would overwrite the output"},
      {"run " + quote(dir / "p.json") + " " + in + " " + quote(dir / "o.off") + " --report " +
           quote(dir / "p.json"),
       "p.json: the report would overwrite the pipeline file"},
      {"denoise --in-place " + in + " " + in + " --report " + in,
       "in.off: the report would overwrite the input"},
  };
  fs::create_directories(dir / "sub");
  for (const Case& c : cases) {
    CAPTURE(c.cmd);
    const Run r = fixtures::run_cli(c.cmd);
    CHECK(r.code == 4);  // output error
    CHECK(lines(r.err) == 1);
    CHECK(contains(r.err, c.message));
    CHECK_FALSE(fs::exists(dir / "o.off"));
    CHECK(fixtures::read_text(dir / "ref.off") == ref_before);
    CHECK(fixtures::read_text(dir / "in.off") == in_before);
    CHECK(fixtures::read_text(dir / "p.json") == R"({"stages": [{"stage": "denoise"}]})");
  }
  // a reference that is not the output is fine
  const Run r = fixtures::run_cli("-q improve " + in + " " + quote(dir / "o.off") +
                                  " --reference " + ref + " --report " + quote(dir / "r.json"));
  CHECK_MESSAGE(r.code == 0, r.err);
  CHECK(fs::exists(dir / "o.off"));
  CHECK(fs::exists(dir / "r.json"));
}

TEST_CASE("cli stage commands: reader warnings on stderr, -q silences them, one summary") {
  const fs::path dir = fixtures::temp_dir("cli_stage_warnings");
  fixtures::write_text(dir / "denoise.json", R"({"stages": [{"stage": "denoise"}]})");
  Scene ball;
  ball.meshes.push_back(fixtures::mesh(fixtures::icosphere(2), "ball"));
  write_scene(ball, dir / "clean.obj");
  // the OBJ reader skips (and reports) statements it does not support
  fixtures::write_text(dir / "ball.obj",
                       fixtures::read_text(dir / "clean.obj") + "cstype bspline\ncstype bspline\n");
  const std::string warning = "fairmesh: warning: " + (dir / "ball.obj").string() +
                              ": 2 unsupported 'cstype' statements skipped\n";
  REQUIRE(read_scene(dir / "ball.obj").warnings.size() == 1);

  const fs::path in = dir / "ball.obj", out = dir / "out.obj";
  for (const std::string& cmd : stage_commands(in, out, dir / "denoise.json")) {
    CAPTURE(cmd);
    Run r = fixtures::run_cli(cmd);
    REQUIRE_MESSAGE(r.code == 0, r.err);
    CHECK(r.err.rfind(warning, 0) == 0);  // the first line, before any work
    const std::string name = cmd.substr(0, cmd.find(' '));
    if (contains(cmd, "--dry-run")) {
      CHECK_FALSE(fs::exists(out));
      CHECK(contains(r.out, "mesh 0 'ball': 1 surface primitive(s)"));
    } else {
      REQUIRE(fs::exists(out));
      // one summary line per stage, the common last line
      CHECK(contains(r.err, "fairmesh: mesh 0 'ball' ") != (name == "subdivide"));
      CHECK(contains(r.err, "fairmesh: " + name + ": 1 mesh(es) in "));
      CHECK(r.err.size() >= out.string().size() + 7);
      CHECK(r.err.substr(r.err.size() - out.string().size() - 7) == "wrote " + out.string() + "\n");
      fs::remove(out);
    }
    r = fixtures::run_cli("-q " + cmd);
    REQUIRE_MESSAGE(r.code == 0, r.err);
    CHECK(r.err.empty());
    CHECK(fs::exists(out) != contains(cmd, "--dry-run"));
    fs::remove(out);
  }

  // the warnings of the --reference file too; the report names every stage run
  Run r = fixtures::run_cli("improve " + quote(dir / "clean.obj") + " " + quote(out) +
                            " --reference " + quote(in) + " --report " + quote(dir / "r.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  CHECK(contains(r.err, warning));
  CHECK(contains(r.err, "fairmesh: mesh 0 'ball' improve: "));
  const auto j = nlohmann::json::parse(fixtures::read_text(dir / "r.json"));
  CHECK(j["meshes"][0]["stages"][0]["stage"] == "improve");
  r = fixtures::run_cli("-q simplify " + quote(in) + " " + quote(out) +
                        " --ratio 0.5 --improve --report " + quote(dir / "s.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const auto s = nlohmann::json::parse(fixtures::read_text(dir / "s.json"));
  REQUIRE(s["meshes"][0]["stages"].size() == 2);
  CHECK(s["meshes"][0]["stages"][0]["stage"] == "simplify");
  CHECK(s["meshes"][0]["stages"][1]["stage"] == "improve");

  // a report into a missing folder is an output error before any work
  r = fixtures::run_cli("denoise " + quote(in) + " " + quote(dir / "o2.obj") + " --report " +
                        quote(dir / "nope" / "r.json"));
  CHECK(r.code == 4);
  CHECK(lines(r.err) == 1);
  CHECK_FALSE(fs::exists(dir / "o2.obj"));
}

TEST_CASE("--dry-run estimates each mesh's output faces and warns on large growth") {
  const fs::path dir = fixtures::temp_dir("cli_dry_run_growth");
  // two triangles and an octahedron (8 triangles)
  fixtures::write_text(dir / "quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n");
  fixtures::write_text(dir / "octa.obj",
                       "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n"
                       "f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n");
  const auto dry = [&](const std::string& file, const std::string& stages) {
    return fixtures::run_cli("run --dry-run " + stages + " " + quote(dir / file) + " " +
                             quote(dir / "out.obj"));
  };
  // Loop: x4 per level; simplify: its ratio; denoise: unchanged
  Run r = dry("quad.obj",
              "--stage subdivide:levels=2,scheme=loop --stage simplify:ratio=0.5 "
              "--stage denoise");
  REQUIRE_MESSAGE(r.code == 0, r.err);
  CHECK(
      contains(r.out, "mesh 0 'quad': 1 surface primitive(s), 2 faces, estimated output 16 faces"));
  CHECK(contains(r.out, "total: 2 faces, estimated output 16 faces\n"));
  CHECK_FALSE(contains(r.err, "warning"));
  // the automatic scheme may be Catmull-Clark: a range
  r = dry("quad.obj", "--stage subdivide:levels=1");
  CHECK(contains(r.out, "estimated output 8-12 faces"));
  // 8 x 4^8 = 524288 faces: a warning naming the file and the growth; -q silences it
  r = dry("octa.obj", "--stage subdivide:levels=8,scheme=loop");
  REQUIRE_MESSAGE(r.code == 0, r.err);
  CHECK(contains(r.out, "estimated output 524288 faces"));
  CHECK(contains(r.err,
                 "fairmesh: warning: " + (dir / "octa.obj").string() +
                     ": the pipeline grows the scene from 8 to up to 524288 faces (x6.55e+04)"));
  CHECK_FALSE(fs::exists(dir / "out.obj"));
  r = fixtures::run_cli("-q run --dry-run --stage subdivide:levels=8,scheme=loop " +
                        quote(dir / "octa.obj") + " " + quote(dir / "out.obj"));
  CHECK(r.err.empty());
  // 2 x 4^8 = 131072 faces is under the warning's size
  r = dry("quad.obj", "--stage subdivide:levels=8,scheme=loop");
  CHECK_FALSE(contains(r.err, "warning"));
}

#endif  // FAIRMESH_CLI
