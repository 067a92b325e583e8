// `fairmesh simplify`, `fairmesh improve` and `fairmesh run --stage simplify
// --stage improve` run as a user would, on a two-primitive UV-mapped glTF and
// on a real exporter's GLB: face counts, reports, quality, error, exit codes.

#include <doctest/doctest.h>
#include <unistd.h>

#ifdef FAIRMESH_CLI

#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/scene/weld.hpp"
#include "fixtures.hpp"
#include "scene_fixtures.hpp"
#include "uv_torus_fixture.hpp"

using namespace fairmesh;
namespace fs = std::filesystem;

namespace {

using Run = fixtures::CliRun;
std::string q(const fs::path& p) {
  return fixtures::quote(p);
}
using fixtures::run_cli;

std::size_t faces(const Mesh& m) {
  std::size_t n = 0;
  for (const auto& p : m.primitives) n += p.face_count();
  return n;
}

double metric(const nlohmann::json& report, std::size_t mesh, std::size_t stage,
              const std::string& name) {
  const auto& s = report.at("meshes").at(mesh).at("stages").at(stage);
  REQUIRE(s.contains("metrics"));
  return s.at("metrics").at(name).get<double>();
}

double hausdorff(const TriMesh& a, const TriMesh& b) {
  return surface_distance(a, b, {.edge_midpoints = true, .face_centroids = true}).hausdorff;
}

}  // namespace

TEST_CASE("cli: run --stage simplify --stage improve on a two-primitive glTF") {
  const fs::path dir = fixtures::temp_dir("cli_simplify_improve");
  Scene scene;
  scene.meshes.push_back(fixtures::uv_torus::seamed_torus(64, 32));
  write_scene(scene, dir / "torus.glb");
  const Scene dense = read_scene(dir / "torus.glb");
  const std::size_t dense_faces = faces(dense.meshes[0]);
  REQUIRE(dense_faces == 2 * 64 * 32);

  // simplify only: the target is reached, the report has the Hausdorff error
  Run r =
      run_cli("-q run --stage simplify:ratio=0.2,min_angle=15,max_valence=8 " +
              q(dir / "torus.glb") + " " + q(dir / "lod.glb") + " --report " + q(dir / "lod.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const Scene lod = read_scene(dir / "lod.glb");
  CHECK(lod.meshes[0].primitives.size() == 2);
  CHECK(static_cast<double>(faces(lod.meshes[0])) <= 0.2 * dense_faces + 2);
  const auto lod_report = nlohmann::json::parse(fixtures::read_text(dir / "lod.json"));
  CHECK(metric(lod_report, 0, 0, "output_faces") == faces(lod.meshes[0]));
  CHECK(metric(lod_report, 0, 0, "hausdorff_relative") > 0);
  CHECK(metric(lod_report, 0, 0, "hausdorff_relative") < 0.03);

  // the same simplification followed by improve, in one pipeline
  r = run_cli("-q run --stage simplify:ratio=0.2,min_angle=15,max_valence=8 --stage improve " +
              q(dir / "torus.glb") + " " + q(dir / "run.glb") + " --report " + q(dir / "run.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const Scene improved = read_scene(dir / "run.glb");
  REQUIRE(improved.meshes[0].primitives.size() == 2);
  for (std::size_t p = 0; p < 2; ++p) {
    CHECK(improved.meshes[0].primitives[p].indices == lod.meshes[0].primitives[p].indices);
    CHECK(improved.meshes[0].primitives[p].find("TEXCOORD_0") != nullptr);
    CHECK(improved.meshes[0].primitives[p].find("NORMAL") != nullptr);
  }
  const TriMesh d = weld(dense.meshes[0]).mesh, s = weld(lod.meshes[0]).mesh,
                im = weld(improved.meshes[0]).mesh;
  REQUIRE(same_connectivity(s, im));
  const TriangleQuality qs = triangle_quality(s), qi = triangle_quality(im);
  MESSAGE("share < 30: " << qs.share_below_30 << " -> " << qi.share_below_30 << "; radius ratio "
                         << qs.radius_ratio_mean << " -> " << qi.radius_ratio_mean);
  CHECK(qi.share_below_30 <= 0.7 * qs.share_below_30);
  CHECK(qi.min_angle_mean > qs.min_angle_mean);
  CHECK(flipped_triangles(s, im).flipped == 0);
  CHECK(measure(im).boundary_edges == 0);  // no crack between the primitives
  // float32 storage: allow for its rounding on top of the 10% bound
  CHECK(hausdorff(d, im) <= 1.1 * hausdorff(d, s) + 1e-5);
  const auto run_report = nlohmann::json::parse(fixtures::read_text(dir / "run.json"));
  CHECK(metric(run_report, 0, 1, "output_error") <=
        metric(run_report, 0, 1, "error_bound") * (1 + 1e-9));

  // `fairmesh simplify --improve` is the same pipeline
  r = run_cli("-q simplify " + q(dir / "torus.glb") + " " + q(dir / "cmd.glb") +
              " --ratio 0.2 --min-angle 15 --max-valence 8 --improve");
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const Scene cmd = read_scene(dir / "cmd.glb");
  for (std::size_t p = 0; p < 2; ++p)
    CHECK(cmd.meshes[0].primitives[p].find("POSITION")->values ==
          improved.meshes[0].primitives[p].find("POSITION")->values);

  // `fairmesh improve --reference` on the simplified file: the same result
  r = run_cli("-q improve " + q(dir / "lod.glb") + " " + q(dir / "imp.glb") + " --reference " +
              q(dir / "torus.glb") + " --report " + q(dir / "imp.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const Scene imp = read_scene(dir / "imp.glb");
  const TriMesh imw = weld(imp.meshes[0]).mesh;
  CHECK(flipped_triangles(s, imw).flipped == 0);
  CHECK(triangle_quality(imw).share_below_30 <= 0.7 * qs.share_below_30);
  CHECK(hausdorff(d, imw) <= 1.1 * hausdorff(d, s) + 1e-5);
  const auto imp_report = nlohmann::json::parse(fixtures::read_text(dir / "imp.json"));
  CHECK(metric(imp_report, 0, 0, "bad_faces_final") == 0);

  // improve without a reference keeps the result near its own input: the bound
  // (max_deviation 0.001 of the diagonal) holds on the control samples (vertices,
  // edge midpoints, face centroids); densely measured it may be exceeded a little
  r = run_cli("-q improve " + q(dir / "lod.glb") + " " + q(dir / "self.glb") + " --report " +
              q(dir / "self.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const TriMesh self = weld(read_scene(dir / "self.glb").meshes[0]).mesh;
  CHECK(flipped_triangles(s, self).flipped == 0);
  const auto self_report = nlohmann::json::parse(fixtures::read_text(dir / "self.json"));
  const double bound = metric(self_report, 0, 0, "error_bound");
  CHECK(bound == doctest::Approx(0.001 * measure(s).bbox_diagonal).epsilon(0.01));
  CHECK(metric(self_report, 0, 0, "output_error") <= bound * (1 + 1e-9));
  MESSAGE("without reference: measured " << hausdorff(s, self) << ", bound " << bound);
  CHECK(hausdorff(s, self) <= 2 * bound + 1e-5);
}

TEST_CASE("cli: simplify/improve on a Blender export, and usage errors") {
  const fs::path dir = fixtures::temp_dir("cli_simplify_improve_errors");
  const fs::path suzanne =
      fs::path(FAIRMESH_SAMPLES_DIR) / "data" / "gltf" / "suzanne_blender341.glb";
  const Scene input = read_scene(suzanne);
  // at the face targets (no distance cap: the cap stops Suzanne at about 860 of 968 faces)
  const std::size_t n = faces(input.meshes[0]);

  Run r =
      run_cli("-q simplify " + q(suzanne) + " " + q(dir / "s.glb") + " --max-distance 0 --faces " +
              std::to_string(n / 2) + " --flip-angle 1 --improve --report " + q(dir / "s.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const auto s_report = nlohmann::json::parse(fixtures::read_text(dir / "s.json"));
  CHECK(metric(s_report, 0, 0, "flips") >= 0);  // the flat-region pass ran and reported
  // improve's polish ran; --no-polish is the global solve alone
  CHECK(metric(s_report, 0, 1, "polished_vertices") > 0);
  r = run_cli("-q simplify " + q(suzanne) + " " + q(dir / "np.glb") + " --max-distance 0 --faces " +
              std::to_string(n / 2) + " --flip-angle 1 --improve --no-polish --report " +
              q(dir / "np.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const auto np_report = nlohmann::json::parse(fixtures::read_text(dir / "np.json"));
  CHECK(metric(np_report, 0, 1, "polished_vertices") == 0);
  CHECK(fixtures::read_text(dir / "np.glb") != fixtures::read_text(dir / "s.glb"));
  const Scene out = read_scene(dir / "s.glb");
  CHECK(faces(out.meshes[0]) <= n / 2 + 2);
  CHECK(faces(out.meshes[0]) >= n / 2 - 40);
  for (const auto& name : {"NORMAL", "TEXCOORD_0"})
    CHECK(out.meshes[0].primitives[0].find(name) != nullptr);

  // the crease refinement on a textured asset with UV and normal seams
  r = run_cli(
      "-q simplify " + q(suzanne) + " " + q(dir / "c.glb") + " --max-distance 0 --faces " +
      std::to_string(n / 4) +
      " --min-angle 15 --max-valence 8 --flip-angle 30 --flip-error-growth 1 --crease-refine "
      "--crease-angle 40 --improve --report " +
      q(dir / "c.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const auto c_report = nlohmann::json::parse(fixtures::read_text(dir / "c.json"));
  MESSAGE("suzanne crease refinement: " << metric(c_report, 0, 0, "crease_splits") << " splits, "
                                        << metric(c_report, 0, 0, "crease_collapses")
                                        << " collapses");
  CHECK(metric(c_report, 0, 0, "crease_collapses") >= 0);
  const Scene c_out = read_scene(dir / "c.glb");
  CHECK(faces(c_out.meshes[0]) <= n / 4 + 40);
  for (const auto& name : {"NORMAL", "TEXCOORD_0"})
    CHECK(c_out.meshes[0].primitives[0].find(name) != nullptr);

  // the remeshing on the same asset: the seams' attributes survive, the face
  // count is the target's, the distance stays near the decimation's
  r = run_cli("-q simplify " + q(suzanne) + " " + q(dir / "m.glb") + " --max-distance 0 --faces " +
              std::to_string(n / 4) + " --min-angle 15 --max-valence 8 --remesh 5 --report " +
              q(dir / "m.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const auto m_report = nlohmann::json::parse(fixtures::read_text(dir / "m.json"));
  r = run_cli("-q simplify " + q(suzanne) + " " + q(dir / "m0.glb") + " --max-distance 0 --faces " +
              std::to_string(n / 4) + " --min-angle 15 --max-valence 8 --report " +
              q(dir / "m0.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const auto m0_report = nlohmann::json::parse(fixtures::read_text(dir / "m0.json"));
  MESSAGE("suzanne remeshing: " << metric(m_report, 0, 0, "remesh_moves") << " moves, "
                                << metric(m_report, 0, 0, "remesh_splits") << " splits, H "
                                << metric(m0_report, 0, 0, "hausdorff_relative") << " -> "
                                << metric(m_report, 0, 0, "hausdorff_relative"));
  CHECK(metric(m_report, 0, 0, "remesh_moves") > 0);
  CHECK(metric(m_report, 0, 0, "output_faces") == metric(m0_report, 0, 0, "output_faces"));
  CHECK(metric(m_report, 0, 0, "hausdorff_relative") <=
        1.1 * metric(m0_report, 0, 0, "hausdorff_relative"));
  // --no-measure: the same mesh, no distance in the report
  r = run_cli("-q simplify " + q(suzanne) + " " + q(dir / "nm.glb") + " --max-distance 0 --faces " +
              std::to_string(n / 4) + " --min-angle 15 --max-valence 8 --no-measure --report " +
              q(dir / "nm.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const auto nm_report = nlohmann::json::parse(fixtures::read_text(dir / "nm.json"));
  CHECK(metric(nm_report, 0, 0, "hausdorff_relative") == -1);
  CHECK(metric(nm_report, 0, 0, "output_faces") == metric(m0_report, 0, 0, "output_faces"));
  CHECK(fixtures::read_text(dir / "nm.glb") == fixtures::read_text(dir / "m0.glb"));
  const Scene m_out = read_scene(dir / "m.glb");
  for (const auto& name : {"NORMAL", "TEXCOORD_0"})
    CHECK(m_out.meshes[0].primitives[0].find(name) != nullptr);

  // --quality is the explicit setting, byte for byte, and explicit options win
  const std::string lod = " --max-distance 0 --faces " + std::to_string(n / 4);
  const std::string explicit_quality =
      lod +
      " --min-angle 15 --max-valence 8 --flip-angle 30 --flip-error-growth 1 "
      "--crease-refine --remesh 5";
  for (const auto& [file, args] : std::vector<std::pair<std::string, std::string>>{
           {"qa.glb", lod + " --quality"},
           {"qb.glb", explicit_quality},
           {"qc.glb", lod + " --quality --remesh 0 --min-angle 10"},
           {"qd.glb", lod + " --min-angle 10 --max-valence 8 --flip-angle 30 "
                            "--flip-error-growth 1 --crease-refine"}}) {
    CAPTURE(args);
    r = run_cli("-q simplify " + q(suzanne) + " " + q(dir / file) + args);
    REQUIRE_MESSAGE(r.code == 0, r.err);
  }
  CHECK(fixtures::read_text(dir / "qa.glb") == fixtures::read_text(dir / "qb.glb"));
  CHECK(fixtures::read_text(dir / "qc.glb") == fixtures::read_text(dir / "qd.glb"));
  CHECK(fixtures::read_text(dir / "qa.glb") != fixtures::read_text(dir / "qc.glb"));

  // usage errors: exit 1, one line, no output file
  for (const std::string bad :
       {"--ratio 0", "--ratio 1.5", "--ratio -1", "--faces 0", "", "--ratio 0.5 --faces 10",
        "--ratio 0.5 --lock-border --no-lock-border", "--ratio 0.5 --max-normal-deviation 0",
        "--ratio 0.5 --improve --shape round", "--ratio 0.5 --flip-angle 90",
        "--ratio 0.5 --flip-angle -1", "--ratio 0.5 --crease-refine --crease-angle 0",
        "--ratio 0.5 --remesh -1", "--ratio 0.5 --remesh 1000",
        "--ratio 0.5 --remesh 5 --remesh-error-growth 0", "--ratio 0.5 --quality --remesh -1",
        "--ratio 0.5 --improve --polish-angle 0", "--ratio 0.5 --improve --polish-angle 60",
        "--ratio 0.5 --improve --polish-ratio 1.5"}) {
    CAPTURE(bad);
    r = run_cli("simplify " + q(suzanne) + " " + q(dir / "bad.glb") + " " + bad);
    CHECK(r.code == 1);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK(!fs::exists(dir / "bad.glb"));
  }
  r = run_cli("run --stage simplify:ratio=0 " + q(suzanne) + " " + q(dir / "bad.glb"));
  CHECK(r.code == 1);
  CHECK(r.err.find("ratio") != std::string::npos);
  r = run_cli("improve " + q(suzanne) + " " + q(dir / "bad.glb") + " --density 3");
  CHECK(r.code == 1);
  CHECK(!fs::exists(dir / "bad.glb"));

  // input errors: exit 2 naming the file
  r = run_cli("simplify " + q(dir / "missing.glb") + " " + q(dir / "bad.glb") + " --ratio 0.5");
  CHECK(r.code == 2);
  CHECK(r.err.find("missing.glb") != std::string::npos);
  Scene two;
  two.meshes.push_back(fixtures::mesh(fixtures::icosphere(2), "a"));
  two.meshes.push_back(fixtures::mesh(fixtures::icosphere(2), "b"));
  write_scene(two, dir / "two.glb");
  r = run_cli("improve " + q(suzanne) + " " + q(dir / "bad.glb") + " --reference " +
              q(dir / "two.glb"));
  CHECK(r.code == 2);
  CHECK(r.err.find("two.glb") != std::string::npos);
  CHECK(!fs::exists(dir / "bad.glb"));
}

TEST_CASE("cli: simplify --ratio stops at the distance cap and names the mesh") {
  const fs::path dir = fixtures::temp_dir("cli_simplify_cap");
  // a 16-segment cylinder prop (64 triangles): 10 % of it is a needle
  TriMesh cyl = fixtures::capped_cylinder(1.0, 2.0, 16, 1, 1).mesh();
  fixtures::VF vf;
  fixtures::to_matrices(cyl, vf.V, vf.F);
  Scene scene;
  scene.meshes.push_back(fixtures::mesh(vf, "prop_cylinder_16seg"));
  write_scene(scene, dir / "prop.glb");
  Run r = run_cli("simplify " + q(dir / "prop.glb") + " " + q(dir / "out.glb") +
                  " --ratio 0.1 --report " + q(dir / "r.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  CHECK(r.err.find("warning: simplify: mesh 'prop_cylinder_16seg': stopped at ") !=
        std::string::npos);
  CHECK(r.err.find("instead of 6: the distance cap of 1 % of the diagonal") != std::string::npos);
  const auto report = nlohmann::json::parse(fixtures::read_text(dir / "r.json"));
  CHECK(metric(report, 0, 0, "target_reached") == 0);
  CHECK(metric(report, 0, 0, "distance_limited") == 1);
  CHECK(metric(report, 0, 0, "folds") == 0);
  CHECK(metric(report, 0, 0, "hausdorff_relative") <= 0.01);
  const auto& warnings = report.at("meshes").at(0).at("stages").at(0).at("warnings");
  REQUIRE(warnings.size() == 1);
  CHECK(warnings[0].get<std::string>().find("mesh 'prop_cylinder_16seg': stopped at") !=
        std::string::npos);
  // the output is what the report says, and within the cap as compare measures it
  const Scene out = read_scene(dir / "out.glb");
  CHECK(faces(out.meshes[0]) == static_cast<std::size_t>(metric(report, 0, 0, "output_faces")));
  const TriMesh simplified = weld(out.meshes[0]).mesh;
  CHECK(hausdorff(cyl, simplified) <= 0.0125 * bounding_box_diagonal(cyl));
  // --max-distance 0: no cap, the target is reached
  r = run_cli("-q simplify " + q(dir / "prop.glb") + " " + q(dir / "nocap.glb") +
              " --ratio 0.1 --max-distance 0 --report " + q(dir / "n.json"));
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const auto nocap = nlohmann::json::parse(fixtures::read_text(dir / "n.json"));
  CHECK(metric(nocap, 0, 0, "target_reached") == 1);
  CHECK(metric(nocap, 0, 0, "output_faces") <= 8);
}

#endif  // FAIRMESH_CLI
