// `fairmesh subdivide`, `fairmesh fit` and the subdivide / fit stages through
// `fairmesh run`, run as a user would, on glTF scenes and mesh files generated
// here (triangle and quad cages, UVs, crease extras, a dense sphere target).

#include <doctest/doctest.h>
#include <unistd.h>

#ifdef FAIRMESH_CLI

#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_run.hpp"
#include "fairmesh/algorithms/subdivision_scene.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "scene_fixtures.hpp"

using namespace fairmesh;
namespace fs = std::filesystem;

namespace {

using Run = fixtures::CliRun;
using fixtures::quote;
using fixtures::run_cli;

// All surface positions of a scene, one row per vertex.
Positions scene_positions(const Scene& s) {
  std::vector<double> v;
  for (const auto& m : s.meshes)
    for (const auto& p : m.primitives)
      if (const auto* pos = p.find("POSITION"); pos && p.is_surface())
        v.insert(v.end(), pos->values.begin(), pos->values.end());
  Positions P(static_cast<Eigen::Index>(v.size() / 3), 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i)
    for (int k = 0; k < 3; ++k) P(i, k) = v[static_cast<std::size_t>(3 * i + k)];
  return P;
}

std::size_t scene_faces(const Scene& s) {
  std::size_t f = 0;
  for (const auto& m : s.meshes)
    for (const auto& p : m.primitives)
      if (p.is_surface()) f += p.face_count();
  return f;
}

double nearest(const Positions& P, const Eigen::RowVector3d& x) {
  return std::sqrt((P.rowwise() - x).rowwise().squaredNorm().minCoeff());
}

// The seamed unit cube (24 vertices, UVs, normals) as a .gltf; with
// `creases`, all 12 cube edges are tagged infinitely sharp in mesh.extras.
fs::path write_cube_gltf(const fs::path& dir, const std::string& name, bool creases) {
  Scene s;
  s.meshes.push_back(fixtures::seamed_cube());
  const fs::path path = dir / name;
  write_scene(s, path);
  if (creases) {
    nlohmann::json j = nlohmann::json::parse(fixtures::read_text(path));
    nlohmann::json edges = nlohmann::json::array();
    for (int side = 0; side < 6; ++side)
      for (int k = 0; k < 4; ++k) edges.push_back({4 * side + k, 4 * side + (k + 1) % 4, "inf"});
    j["meshes"][0]["extras"] = {{"fairmesh_creases", {{"edges", edges}}}};
    fixtures::write_text(path, j.dump());
  }
  return path;
}

// A Catmull-Clark cube cage [-s,s]^3 as an OBJ of 6 quads.
fs::path write_quad_cube(const fs::path& dir, const std::string& name, double s) {
  std::string text;
  for (int i = 0; i < 8; ++i)
    text += "v " + std::to_string(i & 1 ? s : -s) + " " + std::to_string(i & 2 ? s : -s) + " " +
            std::to_string(i & 4 ? s : -s) + "\n";
  text += "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
  fixtures::write_text(dir / name, text);
  return dir / name;
}

// The largest distance of a vertex from the surface of the unit cube [0,1]^3
// (for points inside or on it).
double off_cube(const Positions& P) {
  double worst = 0;
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    double d = 1e9;
    for (int k = 0; k < 3; ++k) d = std::min({d, std::abs(P(i, k)), std::abs(P(i, k) - 1.0)});
    worst = std::max(worst, d);
  }
  return worst;
}

Eigen::RowVector3d cube_corner(int i) {
  return {i & 1 ? 1.0 : 0.0, i & 2 ? 1.0 : 0.0, i & 4 ? 1.0 : 0.0};
}

}  // namespace

TEST_CASE("cli subdivide: a textured triangle cage, interpolate passes through the cage") {
  const fs::path dir = fixtures::temp_dir("cli_subdivide_tri");
  const fs::path in = write_cube_gltf(dir, "cube.gltf", false);
  // the fixture is flat-shaded: --hard-edge-angle 180 lets its edges round off
  Run r = run_cli("subdivide " + quote(in) + " " + quote(dir / "fair.glb") +
                  " --levels 2 --mode interpolate --hard-edge-angle 180 --report " +
                  quote(dir / "report.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  CHECK(r.err.find("loop interpolate, 12 -> 192 faces") != std::string::npos);
  const Scene out = read_scene(dir / "fair.glb");
  REQUIRE(out.meshes.size() == 1);
  CHECK(scene_faces(out) == 12 * 16);  // Loop: 4^2 triangles per cage triangle
  const Primitive& p = out.meshes[0].primitives[0];
  REQUIRE(p.find("TEXCOORD_0"));
  REQUIRE(p.find("NORMAL"));
  const auto* uv = p.find("TEXCOORD_0");
  for (double x : uv->values) CHECK((x >= -1e-12 && x <= 1.0 + 1e-12));
  const Positions P = scene_positions(out);
  const double diag = std::sqrt(3.0);
  for (int i = 0; i < 8; ++i) CHECK(nearest(P, cube_corner(i)) <= 1e-9 * diag);
  // the fair surface rounds the cube off between the corners
  CHECK(off_cube(P) > 0.01);
  const auto report = nlohmann::json::parse(fixtures::read_text(dir / "report.json"));
  const auto& metrics = report["meshes"][0]["stages"][0]["metrics"];
  CHECK(metrics["max_control_error"].get<double>() == 0.0);
  CHECK(metrics["fine_faces"].get<double>() == 192.0);

  // the same stage through `fairmesh run` writes the same positions
  r = run_cli("run --stage subdivide:levels=2,mode=interpolate,hard_edge_angle=180 " + quote(in) +
              " " + quote(dir / "run.glb"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const Positions Q = scene_positions(read_scene(dir / "run.glb"));
  REQUIRE(Q.rows() == P.rows());
  CHECK((Q - P).cwiseAbs().maxCoeff() == 0.0);

  // limit mode does not pass through the corners (Loop shrinks the cube)
  r = run_cli("subdivide " + quote(in) + " " + quote(dir / "limit.glb") +
              " --levels 2 --hard-edge-angle 180");
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const Positions L = scene_positions(read_scene(dir / "limit.glb"));
  CHECK(nearest(L, cube_corner(7)) > 0.05);
}

TEST_CASE("cli subdivide: a quad cage keeps quads in OBJ with --quads, else triangles") {
  const fs::path dir = fixtures::temp_dir("cli_subdivide_quad");
  const fs::path in = write_quad_cube(dir, "cage.obj", 1.0);
  Run r = run_cli("subdivide " + quote(in) + " " + quote(dir / "out.obj") +
                  " --levels 2 --mode interpolate --quads");
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const Scene quads = read_scene(dir / "out.obj");
  CHECK(scene_faces(quads) == 6 * 16);
  CHECK(quads.meshes[0].primitives[0].face_sizes.size() == 96);
  // Catmull-Clark level 2 of a cube: V = 8 + 12*3 + 6*9 = 98
  const Positions P = scene_positions(quads);
  CHECK(P.rows() == 98);
  for (int i = 0; i < 8; ++i) {
    const Eigen::RowVector3d c = 2.0 * cube_corner(i) - Eigen::RowVector3d::Ones();
    CHECK(nearest(P, c) <= 1e-9 * 2 * std::sqrt(3.0));
  }
  r = run_cli("subdivide " + quote(in) + " " + quote(dir / "out.gltf") +
              " --levels 3 --mode approximate");
  REQUIRE_MESSAGE(r.code == 0, r.err);
  CHECK(scene_faces(read_scene(dir / "out.gltf")) == 2 * 6 * 64);
  r = run_cli("subdivide " + quote(in) + " " + quote(dir / "tris.obj") +
              " --levels 1 --triangulate");
  REQUIRE_MESSAGE(r.code == 0, r.err);
  CHECK(scene_faces(read_scene(dir / "tris.obj")) == 2 * 24);
  // the default is the stage's (triangulate=true), for OBJ as for glTF; the same
  // file as `run --stage subdivide`
  r = run_cli("subdivide " + quote(in) + " " + quote(dir / "default.obj") + " --levels 1");
  REQUIRE_MESSAGE(r.code == 0, r.err);
  CHECK(scene_faces(read_scene(dir / "default.obj")) == 2 * 24);
  r = run_cli("run --stage subdivide:levels=1 " + quote(in) + " " + quote(dir / "stage.obj"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  CHECK(fixtures::read_text(dir / "default.obj") == fixtures::read_text(dir / "stage.obj"));
  r = run_cli("subdivide " + quote(in) + " " + quote(dir / "no.obj") +
              " --levels 1 --no-triangulate");
  REQUIRE_MESSAGE(r.code == 0, r.err);
  CHECK(scene_faces(read_scene(dir / "no.obj")) == 24);
  // two flags that disagree: a usage error
  r = run_cli("subdivide " + quote(in) + " " + quote(dir / "both.obj") + " --triangulate --quads");
  CHECK(r.code == 1);
  CHECK(!fs::exists(dir / "both.obj"));
}

TEST_CASE("cli subdivide: crease extras keep a cube a cube") {
  const fs::path dir = fixtures::temp_dir("cli_subdivide_crease");
  const fs::path in = write_cube_gltf(dir, "creased.gltf", true);
  // every vertex of a fully creased unit cube stays on the cube's surface
  for (const std::string mode : {"limit", "interpolate"}) {
    CAPTURE(mode);
    const fs::path out = dir / (mode + ".glb");
    Run r = run_cli("subdivide " + quote(in) + " " + quote(out) + " --levels 2 --mode " + mode);
    REQUIRE_MESSAGE(r.code == 0, r.err);
    CHECK(r.err.find("12 crease edges") != std::string::npos);
    CHECK(off_cube(scene_positions(read_scene(out))) < 1e-9);
    // without the tags the cube's flat-shaded normals keep its edges hard
    const fs::path hard = dir / (mode + "_hard.glb");
    r = run_cli("subdivide " + quote(in) + " " + quote(hard) + " --levels 2 --no-creases --mode " +
                mode);
    REQUIRE_MESSAGE(r.code == 0, r.err);
    CHECK(off_cube(scene_positions(read_scene(hard))) < 1e-9);
    // ignoring both rounds the cube off
    const fs::path soft = dir / (mode + "_soft.glb");
    r = run_cli("subdivide " + quote(in) + " " + quote(soft) +
                " --levels 2 --no-creases --hard-edge-angle 180 --mode " + mode);
    REQUIRE_MESSAGE(r.code == 0, r.err);
    CHECK(off_cube(scene_positions(read_scene(soft))) > 0.01);
  }
  // the pipeline stage reads the same tags
  Run r = run_cli("run --stage subdivide:levels=2,mode=interpolate " + quote(in) + " " +
                  quote(dir / "run.glb"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  CHECK(off_cube(scene_positions(read_scene(dir / "run.glb"))) < 1e-9);
}

TEST_CASE("cli subdivide: OBJ t crease tags keep a cube a cube") {
  const fs::path dir = fixtures::temp_dir("cli_subdivide_obj_crease");
  // the unit cube as 6 quads; its 12 edges tagged infinitely sharp in OpenSubdiv's
  // shape syntax (0-based v lines): one tag of 8 pairs with one sharpness, and
  // four single-pair tags
  std::string text;
  for (int i = 0; i < 8; ++i)
    text += "v " + std::to_string(i & 1) + " " + std::to_string((i >> 1) & 1) + " " +
            std::to_string((i >> 2) & 1) + "\n";
  text += "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
  text += "t crease 16/1 0 1 1 3 3 2 2 0 4 5 5 7 7 6 6 4 10\n";
  text += "t crease 2/1 0 4 10\nt crease 2/1 1 5 10\nt crease 2/1 2 6 10\nt crease 2/1 3 7 10\n";
  fixtures::write_text(dir / "creased.obj", text);
  for (const std::string mode : {"limit", "interpolate"}) {
    CAPTURE(mode);
    const fs::path out = dir / (mode + ".obj");
    Run r = run_cli("subdivide " + quote(dir / "creased.obj") + " " + quote(out) +
                    " --levels 2 --mode " + mode);
    REQUIRE_MESSAGE(r.code == 0, r.err);
    CHECK(r.err.find("12 crease edges") != std::string::npos);
    const Positions P = scene_positions(read_scene(out));
    CHECK(off_cube(P) < 1e-9);
    for (int c = 0; c < 8; ++c) CHECK(nearest(P, cube_corner(c)) < 1e-12);
    // the refined mesh has other vertices: the cage's tags are not written to it
    CHECK(fixtures::read_text(out).find("t crease") == std::string::npos);
    // without the tags the cube is rounded off
    const fs::path soft = dir / (mode + "_soft.obj");
    r = run_cli("subdivide " + quote(dir / "creased.obj") + " " + quote(soft) +
                " --levels 2 --no-creases --mode " + mode);
    REQUIRE_MESSAGE(r.code == 0, r.err);
    CHECK(off_cube(scene_positions(read_scene(soft))) > 0.01);
  }
  // a conversion keeps the tags (one line per edge), and they still work
  Run r = run_cli("convert " + quote(dir / "creased.obj") + " " + quote(dir / "copy.obj"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const std::string copy = fixtures::read_text(dir / "copy.obj");
  std::size_t tags = 0;
  for (std::size_t at = copy.find("t crease 2/1 "); at != std::string::npos;
       at = copy.find("t crease 2/1 ", at + 1))
    ++tags;
  CHECK(tags == 12);
  r = run_cli("subdivide " + quote(dir / "copy.obj") + " " + quote(dir / "copy_sub.obj") +
              " --levels 2 --mode limit");
  REQUIRE_MESSAGE(r.code == 0, r.err);
  CHECK(off_cube(scene_positions(read_scene(dir / "copy_sub.obj"))) < 1e-9);
  // a tag naming a vertex the file does not have: exit 2, one line with file:line
  fixtures::write_text(dir / "bad.obj", text + "t corner 1/1 12 3\n");
  r = run_cli("subdivide " + quote(dir / "bad.obj") + " " + quote(dir / "bad_out.obj"));
  CHECK(r.code == 2);
  CHECK(r.err.find("bad.obj:20") != std::string::npos);
  CHECK(r.err.find("names vertex 12") != std::string::npos);
  CHECK(!fs::exists(dir / "bad_out.obj"));
}

TEST_CASE("cli subdivide: bad options and inputs exit with one line, no output") {
  const fs::path dir = fixtures::temp_dir("cli_subdivide_bad");
  const fs::path in = write_cube_gltf(dir, "cube.gltf", false);
  Run r = run_cli("subdivide " + quote(in) + " " + quote(dir / "a.glb") + " --mode smooth");
  CHECK(r.code == 1);
  CHECK(r.err.find("mode") != std::string::npos);
  r = run_cli("subdivide " + quote(in) + " " + quote(dir / "a.glb") + " --levels 9");
  CHECK(r.code == 1);
  r = run_cli("subdivide " + quote(in) + " " + quote(dir / "a.glb") + " --quads");
  CHECK(r.code == 1);
  CHECK(!fs::exists(dir / "a.glb"));
  // a crease on an edge the cage does not have: input error naming the file and mesh
  nlohmann::json j = nlohmann::json::parse(fixtures::read_text(in));
  j["meshes"][0]["extras"] = {{"fairmesh_creases", {{"edges", {{0, 6}}}}}};
  fixtures::write_text(dir / "bad.gltf", j.dump());
  r = run_cli("subdivide " + quote(dir / "bad.gltf") + " " + quote(dir / "b.glb"));
  CHECK(r.code == 2);
  CHECK(r.err.find("bad.gltf: mesh 'cube'") != std::string::npos);
  CHECK(r.err.find("is not an edge of the cage") != std::string::npos);
  CHECK(!fs::exists(dir / "b.glb"));
}

TEST_CASE("crease tags are decoded with the file; malformed ones fail only where they are used") {
  const fs::path dir = fixtures::temp_dir("cli_subdivide_tags");
  const fs::path in = write_cube_gltf(dir, "tagged.gltf", true);
  const Scene s = read_scene(in);
  REQUIRE(s.meshes.size() == 1);
  CHECK(s.meshes[0].creases_error.empty());
  REQUIRE(s.meshes[0].creases.edges.size() == 24);  // 12 cube edges, on both seam copies
  CHECK(s.meshes[0].creases.edges[0].a == 0);
  CHECK(s.meshes[0].creases.edges[0].b == 1);
  CHECK(s.meshes[0].creases.edges[0].sharpness == infinitely_sharp);
  CHECK(s.meshes[0].creases.source.find("tagged.gltf: mesh 'cube'") != std::string::npos);
  // sharpness that is no number: reading, info and convert still work, subdivide refuses
  nlohmann::json j = nlohmann::json::parse(fixtures::read_text(in));
  j["meshes"][0]["extras"]["fairmesh_creases"]["edges"][0][2] = "very";
  fixtures::write_text(dir / "bad.gltf", j.dump());
  const Scene bad = read_scene(dir / "bad.gltf");
  CHECK(bad.meshes[0].creases.empty());
  CHECK(bad.meshes[0].creases_error.find("bad.gltf: mesh 'cube'") != std::string::npos);
  CHECK_THROWS_AS((void)mesh_crease_tags(bad.meshes[0]), InputError);
  Run r = run_cli("convert " + quote(dir / "bad.gltf") + " " + quote(dir / "bad.glb"));
  CHECK(r.code == 0);
  r = run_cli("subdivide " + quote(dir / "bad.gltf") + " " + quote(dir / "sub.glb"));
  CHECK(r.code == 2);
  CHECK(r.err.find("bad.gltf: mesh 'cube'") != std::string::npos);
  CHECK(!fs::exists(dir / "sub.glb"));
  // a mesh built in code has no tags
  CHECK(mesh_crease_tags(fixtures::seamed_cube()).empty());
}

TEST_CASE("cli fit: a cube cage fitted to a dense sphere, distance decreasing per step") {
  const fs::path dir = fixtures::temp_dir("cli_fit");
  Scene sphere;
  sphere.meshes.push_back(fixtures::mesh(fixtures::icosphere(4), "sphere"));
  write_scene(sphere, dir / "sphere.glb");
  const fs::path cage = write_quad_cube(dir, "cage.obj", 1.0);
  Run r = run_cli("fit " + quote(cage) + " " + quote(dir / "sphere.glb") + " " +
                  quote(dir / "fitted.obj") + " --levels 3 --report " + quote(dir / "fit.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  // both directions per step, then a summary with both and the Hausdorff distance
  CHECK(r.err.find("step 0: fit->target RMS") != std::string::npos);
  CHECK(r.err.find("; target->fit RMS") != std::string::npos);
  CHECK(r.err.find("two-sided catmark fit of 8 cage vertices") != std::string::npos);
  CHECK(r.err.find("Hausdorff") != std::string::npos);
  const auto report = nlohmann::json::parse(fixtures::read_text(dir / "fit.json"));
  const auto& st = report["meshes"][0]["stages"][0];
  CHECK(st["notes"]["mode"] == "two-sided");
  for (const char* prefix : {"", "target_"}) {
    CAPTURE(prefix);
    const double before = st["metrics"][std::string(prefix) + "rms_before"].get<double>();
    const double after = st["metrics"][std::string(prefix) + "rms_after"].get<double>();
    CHECK(before > 0.1);  // the cube's limit surface sits well inside the unit sphere
    CHECK(after < 0.02);  // fitted: within 2% of the radius
    CHECK(after < 0.1 * before);
    CHECK(st["metrics"][std::string(prefix) + "max_after"].get<double>() <=
          st["metrics"]["hausdorff_after"].get<double>());
  }
  CHECK(st["metrics"]["surface_triangles"].get<double>() == 2 * 6 * 256);  // level 3 + 1
  // the objective per step never increases
  auto per_step = [&](const char* note) {
    std::vector<double> steps;
    std::stringstream list(st["notes"][note].get<std::string>());
    for (std::string item; std::getline(list, item, ',');) steps.push_back(std::stod(item));
    return steps;
  };
  const std::vector<double> steps = per_step("objective_per_step");
  REQUIRE(steps.size() >= 3);
  CHECK(per_step("rms_per_step").size() == steps.size());
  CHECK(per_step("target_rms_per_step").size() == steps.size());
  CHECK(per_step("target_max_per_step").size() == steps.size());
  for (std::size_t i = 1; i < steps.size(); ++i) CHECK(steps[i] <= steps[i - 1] * (1 + 1e-9));

  // --one-sided; a target whose reader warns: the warning is printed (naming it)
  write_scene(sphere, dir / "sphere.obj");
  {
    std::ofstream extra(dir / "sphere.obj", std::ios::app);
    extra << "bogus 1 2 3\n";
  }
  r = run_cli("fit " + quote(cage) + " " + quote(dir / "sphere.obj") + " " +
              quote(dir / "one.obj") + " --levels 2 --one-sided --report " +
              quote(dir / "one.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  CHECK(r.err.find("one-sided catmark fit") != std::string::npos);
  CHECK(r.err.find("warning: " + (dir / "sphere.obj").string() +
                   ": 1 unsupported 'bogus' statements skipped") != std::string::npos);
  const auto one = nlohmann::json::parse(fixtures::read_text(dir / "one.json"));
  CHECK(one["meshes"][0]["stages"][0]["notes"]["mode"] == "one-sided");
  CHECK(one["meshes"][0]["stages"][0]["warnings"].size() == 1);
  // the output is the moved cage: same 8 vertices and 6 quads, symmetric about 0
  const Scene fitted = read_scene(dir / "fitted.obj");
  CHECK(scene_faces(fitted) == 6);
  const Positions P = scene_positions(fitted);
  REQUIRE(P.rows() == 8);
  CHECK(P.colwise().mean().norm() < 1e-4);     // float32 target, symmetric fit
  CHECK(P.rowwise().norm().minCoeff() > 1.0);  // a cube cage of a sphere is larger than it

  // --write surface: the subdivision surface of the fitted cage, on the sphere
  r = run_cli("fit " + quote(cage) + " " + quote(dir / "sphere.glb") + " " +
              quote(dir / "surface.glb") + " --levels 2 --write surface");
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const Scene surf = read_scene(dir / "surface.glb");
  CHECK(scene_faces(surf) == 2 * 6 * 16);
  const Positions S = scene_positions(surf);
  CHECK((S.rowwise().norm().array() - 1.0).abs().maxCoeff() < 0.06);

  // the same stage inline
  r = run_cli("run --stage fit:target=" + (dir / "sphere.glb").string() + ",levels=3 " +
              quote(cage) + " " + quote(dir / "run.obj"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  CHECK((scene_positions(read_scene(dir / "run.obj")) - P).cwiseAbs().maxCoeff() < 1e-9);

  // errors: a missing target (input error), no target in a pipeline (usage error)
  r = run_cli("fit " + quote(cage) + " " + quote(dir / "missing.glb") + " " + quote(dir / "x.obj"));
  CHECK(r.code == 2);
  CHECK(r.err.find("missing.glb") != std::string::npos);
  r = run_cli("run --stage fit " + quote(cage) + " " + quote(dir / "y.obj"));
  CHECK(r.code == 1);
  CHECK(r.err.find("'fit' needs a reference surface") != std::string::npos);
  // --dry-run finds it too, and a connectivity-changing stage before fit provides one
  r = run_cli("run --dry-run --stage fit " + quote(cage) + " " + quote(dir / "y.obj"));
  CHECK(r.code == 1);
  CHECK(r.err.find("'fit' needs a reference surface") != std::string::npos);
  r = run_cli("run --dry-run --stage subdivide:levels=1 --stage fit " + quote(cage) + " " +
              quote(dir / "y.obj"));
  CHECK(r.code == 0);
  r = run_cli("fit " + quote(cage) + " " + quote(dir / "sphere.glb") + " " + quote(dir / "z.obj") +
              " --smoothness 0");
  CHECK(r.code == 1);
  CHECK(!fs::exists(dir / "x.obj"));
  CHECK(!fs::exists(dir / "y.obj"));
  CHECK(!fs::exists(dir / "z.obj"));
}

TEST_CASE("cli fit: a missing or broken TARGET is one error line naming it, exit 2, no output") {
  const fs::path dir = fixtures::temp_dir("cli_fit_bad_target");
  const fs::path cage = write_quad_cube(dir, "cage.obj", 1.0);
  fixtures::write_text(dir / "truncated.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n");
  fixtures::write_text(dir / "points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  fixtures::write_text(dir / "flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
  const std::pair<std::string, std::string> cases[] = {
      {"missing.glb", "no such file"},
      {"truncated.off", "truncated"},
      {"points.obj", "has no surface faces to fit to"},
      {"flat.obj", "zero area"},
  };
  for (const auto& [file, problem] : cases) {
    CAPTURE(file);
    const fs::path target = dir / file;
    // the fit command, the stage inline, and --dry-run (which only checks)
    for (const std::string& command :
         {"fit " + quote(cage) + " " + quote(target) + " " + quote(dir / "out.obj"),
          "run --stage fit:target=" + target.string() + " " + quote(cage) + " " +
              quote(dir / "out.obj"),
          "run --dry-run --stage fit:target=" + target.string() + " " + quote(cage) + " " +
              quote(dir / "out.obj")}) {
      CAPTURE(command);
      const Run r = run_cli(command);
      CHECK(r.code == 2);
      CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
      CHECK(r.err.rfind("fairmesh: error: " + target.string() + ": ", 0) == 0);
      CHECK(r.err.find(problem) != std::string::npos);
      CHECK(!fs::exists(dir / "out.obj"));
    }
  }
  // the target is checked before the input is read: a bad target is the error
  // reported when both are bad
  const Run r = run_cli("fit " + quote(dir / "no_cage.obj") + " " + quote(dir / "points.obj") +
                        " " + quote(dir / "out.obj"));
  CHECK(r.code == 2);
  CHECK(r.err.find("points.obj: has no surface faces") != std::string::npos);
}

#endif  // FAIRMESH_CLI
