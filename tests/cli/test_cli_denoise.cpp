// `fairmesh denoise` and `fairmesh run --stage denoise` run as a user would:
// same result through both, exit codes, report, no output on errors.

#include <doctest/doctest.h>
#include <unistd.h>

#ifdef FAIRMESH_CLI

#include <sys/wait.h>

#include <cstdlib>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "fairmesh/io/io.hpp"
#include "fixtures.hpp"
#include "scene_fixtures.hpp"

using namespace fairmesh;
namespace fs = std::filesystem;

namespace {

using Run = fixtures::CliRun;
using fixtures::quote;
using fixtures::run_cli;

const std::vector<double>& positions_of(const Scene& s) {
  return s.meshes.at(0).primitives.at(0).find("POSITION")->values;
}

}  // namespace

TEST_CASE("cli: denoise and run --stage denoise give the same glb; report; errors") {
  const fs::path dir = fixtures::temp_dir("cli_denoise");
  const fixtures::VF cube = fixtures::cube(6);
  Scene scene;
  scene.meshes.push_back(fixtures::mesh({fixtures::noisy(cube.V, 0.03, 4), cube.F}, "cube"));
  write_scene(scene, dir / "in.glb");

  Run r = run_cli("-q denoise " + quote(dir / "in.glb") + " " + quote(dir / "a.glb") +
                  " --strength 0.6 --report " + quote(dir / "r.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  r = run_cli("-q run --stage denoise:strength=0.6 " + quote(dir / "in.glb") + " " +
              quote(dir / "b.glb"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const Scene in = read_scene(dir / "in.glb"), a = read_scene(dir / "a.glb"),
              b = read_scene(dir / "b.glb");
  CHECK(positions_of(a) == positions_of(b));
  CHECK(positions_of(a).size() == positions_of(in).size());
  CHECK(positions_of(a) != positions_of(in));
  CHECK(a.meshes[0].primitives[0].indices == in.meshes[0].primitives[0].indices);

  const auto j = nlohmann::json::parse(fixtures::read_text(dir / "r.json"));
  const std::string text = j.dump();
  CHECK(text.find("volume_change_percent") != std::string::npos);
  CHECK(text.find("\"denoise\"") != std::string::npos);

  r = run_cli("denoise " + quote(dir / "in.glb") + " " + quote(dir / "c.glb") + " --strength 3");
  CHECK(r.code == 1);
  CHECK(r.err.find("strength") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "c.glb"));
  r = run_cli("denoise " + quote(dir / "in.glb") + " " + quote(dir / "c.glb") +
              " --features maybe");
  CHECK(r.code == 1);
  CHECK_FALSE(fs::exists(dir / "c.glb"));
  r = run_cli("denoise " + quote(dir / "missing.glb") + " " + quote(dir / "c.glb"));
  CHECK(r.code == 2);
  CHECK(r.err.find("missing.glb") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "c.glb"));
  r = run_cli("denoise " + quote(dir / "in.glb") + " " + quote(dir / "in.glb"));
  CHECK(r.code == 4);  // never overwrites the input without --in-place (output error)
}

#endif
