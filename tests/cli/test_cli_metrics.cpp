// End-to-end tests of `fairmesh noise` and `fairmesh compare` (run the built CLI).
#ifdef FAIRMESH_CLI

#include <doctest/doctest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include <unistd.h>

#include "cli_run.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/scene/weld.hpp"
#include "fixtures.hpp"

using namespace fairmesh;
namespace fs = std::filesystem;

namespace {

fs::path tmp_dir() {
  // One folder per process: CTest runs the test cases of this file in parallel.
  const fs::path d =
      fs::path(FAIRMESH_TEST_TMP_DIR) / ("cli_metrics_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

void write_off(const TriMesh& m, const fs::path& path) {
  std::ofstream out(path);
  out.precision(17);
  out << "OFF\n" << m.n_vertices() << " " << m.n_faces() << " 0\n";
  for (const auto vh : m.vertices()) {
    const auto& p = m.point(vh);
    out << p[0] << " " << p[1] << " " << p[2] << "\n";
  }
  for (const auto fh : m.faces()) {
    out << "3";
    for (const auto vh : m.fv_range(fh)) out << " " << vh.idx();
    out << "\n";
  }
}

using Run = fixtures::CliRun;
Run cli(const std::string& args) {
  return fixtures::run_cli(args);
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TriMesh welded(const fs::path& p) {
  const Scene s = read_scene(p);
  REQUIRE(s.meshes.size() == 1);
  return weld(s.meshes[0]).mesh;
}

}  // namespace

TEST_CASE("cli: noise is reproducible and keeps the connectivity") {
  const fs::path in = tmp_dir() / "sphere.off";
  write_off(fixtures::icosphere(3).mesh(), in);
  const fs::path a = tmp_dir() / "noisy_a.off", b = tmp_dir() / "noisy_b.off",
                 c = tmp_dir() / "noisy_c.off";
  const Run ra =
      cli("-q noise \"" + in.string() + "\" \"" + a.string() + "\" --sigma 0.2 --seed 7");
  REQUIRE(ra.code == 0);
  REQUIRE(
      cli("-q noise \"" + in.string() + "\" \"" + b.string() + "\" --sigma 0.2 --seed 7").code ==
      0);
  REQUIRE(
      cli("-q noise \"" + in.string() + "\" \"" + c.string() + "\" --sigma 0.2 --seed 8").code ==
      0);
  CHECK(slurp(a) == slurp(b));
  CHECK(slurp(a) != slurp(c));

  const TriMesh clean = welded(in), noisy = welded(a);
  REQUIRE(same_connectivity(clean, noisy));
  const auto cmp = compare_same_connectivity(clean, noisy);
  const double h = mean_edge_length(clean);
  CHECK(cmp.displacement_rms == doctest::Approx(0.2 * h).epsilon(0.1));

  // isotropic, absolute
  const fs::path d = tmp_dir() / "noisy_d.off";
  REQUIRE(cli("-q noise \"" + in.string() + "\" \"" + d.string() +
              "\" --sigma 0.01 --absolute --mode isotropic")
              .code == 0);
  const auto iso = compare_same_connectivity(clean, welded(d));
  CHECK(iso.displacement_rms == doctest::Approx(0.01 * std::sqrt(3.0)).epsilon(0.1));
}

TEST_CASE("cli: compare reports distances, volume change and same-connectivity errors") {
  const fs::path a = tmp_dir() / "cube.off", b = tmp_dir() / "cube_moved.off",
                 c = tmp_dir() / "cube_coarse.off";
  const TriMesh cube = fixtures::corner_cube(3).mesh();
  write_off(cube, a);
  write_off(fixtures::translated(cube, Eigen::Vector3d(0.03, 0.0, 0.04)), b);
  write_off(fixtures::corner_cube(1, 1.1).mesh(), c);

  const Run same = cli("compare \"" + a.string() + "\" \"" + a.string() + "\" --json");
  REQUIRE(same.code == 0);
  const auto js = nlohmann::json::parse(same.out);
  REQUIRE(js["meshes"].size() == 1);
  const auto& m0 = js["meshes"][0];
  CHECK(m0["same_connectivity"] == true);
  CHECK(m0["distance"]["hausdorff"].get<double>() < 1e-12);  // random samples: rounding only
  CHECK(m0["volume_change_percent"].get<double>() == 0.0);
  CHECK(m0["connectivity"]["normal_error_mean_deg"].get<double>() == 0.0);
  CHECK(m0["a"]["volume"].get<double>() == doctest::Approx(1.0));
  CHECK(m0["a"]["quality"]["min_angle_mean_deg"].get<double>() == doctest::Approx(45.0));

  const Run moved = cli("compare \"" + a.string() + "\" \"" + b.string() + "\" --json");
  REQUIRE(moved.code == 0);
  const auto jm = nlohmann::json::parse(moved.out)["meshes"][0];
  CHECK(jm["distance"]["hausdorff"].get<double>() == doctest::Approx(0.05));
  CHECK(jm["distance"]["hausdorff_relative"].get<double>() ==
        doctest::Approx(0.05 / std::sqrt(3.0)));
  CHECK(jm["connectivity"]["displacement_max"].get<double>() == doctest::Approx(0.05));
  CHECK(jm["connectivity"]["flipped_triangles"].get<int>() == 0);
  CHECK(jm["volume_change_percent"].get<double>() == doctest::Approx(0.0).scale(1.0));

  const Run other = cli("compare \"" + a.string() + "\" \"" + c.string() + "\" --json");
  REQUIRE(other.code == 0);
  const auto jo = nlohmann::json::parse(other.out)["meshes"][0];
  CHECK(jo["same_connectivity"] == false);
  CHECK(jo["connectivity"].is_null());
  CHECK(jo["volume_change_percent"].get<double>() == doctest::Approx(100.0 * (1.331 - 1.0)));
  CHECK(jo["distance"]["hausdorff"].get<double>() == doctest::Approx(0.1 * std::sqrt(3.0)));

  // the largest distance between coarse meshes sits inside their faces: a
  // non-planar quad split along one diagonal (A) and the other (B) share all
  // four vertices, so vertex samples alone (--samples 0) see no distance; the
  // midpoint of B's diagonal is 1/sqrt(3) from A
  const fs::path qa = tmp_dir() / "quad_a.off", qb = tmp_dir() / "quad_b.off";
  const std::string corners = "OFF\n4 2 0\n0 0 0\n1 0 1\n1 1 0\n0 1 1\n";
  {
    std::ofstream(qa) << corners << "3 0 1 2\n3 0 2 3\n";
    std::ofstream(qb) << corners << "3 0 1 3\n3 1 2 3\n";
  }
  const Run quads =
      cli("compare \"" + qa.string() + "\" \"" + qb.string() + "\" --json --samples 0");
  REQUIRE_MESSAGE(quads.code == 0, quads.err);
  const double h = nlohmann::json::parse(quads.out)["meshes"][0]["distance"]["hausdorff"];
  CHECK(h == doctest::Approx(1.0 / std::sqrt(3.0)));

  // the table
  const Run table = cli("compare \"" + a.string() + "\" \"" + b.string() + "\"");
  REQUIRE(table.code == 0);
  CHECK(table.out.find("Hausdorff") != std::string::npos);
  CHECK(table.out.find("flipped triangles") != std::string::npos);
}

TEST_CASE("cli: compare --heatmap colours B by each vertex's distance to A") {
  const fs::path dir = tmp_dir();
  const fs::path a = dir / "heat_a.off", b = dir / "heat_b.off", h = dir / "heat.glb";
  const TriMesh sphere = fixtures::icosphere(2).mesh();
  TriMesh bumped = sphere;
  // vertex 0 pushed out along its radius by 0.1: inside its normal cone, so its closest
  // point on the sphere is where it was, at distance 0.1; every other vertex stays
  const auto v0 = bumped.vertex_handle(0);
  bumped.set_point(v0, bumped.point(v0) * 1.1);
  write_off(sphere, a);
  write_off(bumped, b);
  const Run r = cli("compare \"" + a.string() + "\" \"" + b.string() + "\" --json --heatmap \"" +
                    h.string() + "\"");
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const auto j = nlohmann::json::parse(r.out);
  REQUIRE(j["heatmap"]["meshes"].size() == 1);
  const auto& hm = j["heatmap"]["meshes"][0];
  CHECK(hm["max_distance"].get<double>() == doctest::Approx(0.1).epsilon(1e-9));
  CHECK(hm["scale"].get<double>() == hm["max_distance"].get<double>());
  CHECK(hm["vertices"].get<std::size_t>() == sphere.n_vertices());
  // the written file: B's geometry plus COLOR_0, red at the bumped vertex, blue elsewhere
  const Scene s = read_scene(h);
  REQUIRE(s.meshes.size() == 1);
  const Primitive& p = s.meshes[0].primitives[0];
  const AttributeStream* c = p.find("COLOR_0");
  REQUIRE(c != nullptr);
  REQUIRE(c->count() == p.vertex_count());
  const AttributeStream* pos = p.find("POSITION");
  int red = 0, blue = 0;
  for (std::size_t i = 0; i < c->count(); ++i) {
    const Eigen::Vector3d x(pos->at(i, 0), pos->at(i, 1), pos->at(i, 2));
    const Eigen::Vector3d col(c->at(i, 0), c->at(i, 1), c->at(i, 2));
    if (x.norm() > 1.05) {
      CHECK((col - Eigen::Vector3d(1, 0, 0)).norm() < 1e-6);
      ++red;
    } else {
      CHECK((col - Eigen::Vector3d(0, 0, 1)).norm() < 1e-6);
      ++blue;
    }
  }
  CHECK(red == 1);
  CHECK(blue == static_cast<int>(c->count()) - 1);
  // a fixed scale: red at 0.4 of the diagonal (2*sqrt(3) for the unit sphere's box), so the
  // bump reads 0.1 / (0.4 * 2 sqrt 3) = 0.072 of the ramp: between blue and cyan
  const Run fixed = cli("compare \"" + a.string() + "\" \"" + b.string() +
                        "\" --json --heatmap-max 0.4 --heatmap \"" + h.string() + "\"");
  REQUIRE(fixed.code == 0);
  const auto jf = nlohmann::json::parse(fixed.out)["heatmap"]["meshes"][0];
  CHECK(jf["scale_relative"].get<double>() == doctest::Approx(0.4));
  // bad heat map requests: usage errors, nothing written
  const fs::path obj = dir / "heat.obj";
  CHECK(cli("compare \"" + a.string() + "\" \"" + b.string() + "\" --heatmap \"" + obj.string() +
            "\"")
            .code == 1);
  CHECK(!fs::exists(obj));
  CHECK(cli("compare \"" + a.string() + "\" \"" + b.string() + "\" --heatmap-max -1 --heatmap \"" +
            h.string() + "\"")
            .code == 1);
}

TEST_CASE("cli: noise and compare errors map to exit codes") {
  const fs::path a = tmp_dir() / "grid.off";
  write_off(fixtures::grid(3, 3).mesh(), a);
  const fs::path out = tmp_dir() / "never_written.off";
  fs::remove(out);
  CHECK(cli("noise \"" + a.string() + "\" \"" + out.string() + "\" --sigma -1").code == 1);
  CHECK(cli("noise \"" + a.string() + "\" \"" + out.string() + "\" --sigma 0.1 --mode sideways")
            .code == 1);
  CHECK(cli("noise \"" + a.string() + "\" \"" + a.string() + "\" --sigma 0.1").code ==
        4);  // own input: an output error, as in every command
  CHECK(cli("noise missing.off \"" + out.string() + "\" --sigma 0.1").code == 2);
  CHECK_FALSE(fs::exists(out));
  const Run r = cli("compare \"" + a.string() + "\" missing.off");
  CHECK(r.code == 2);
  CHECK(r.err.find("missing.off") != std::string::npos);
}

TEST_CASE("cli: compare --html and --report-html: the histograms, and refused outputs") {
  const fs::path a = tmp_dir() / "hcube.off", b = tmp_dir() / "hcube_moved.off";
  const TriMesh cube = fixtures::corner_cube(3).mesh();
  write_off(cube, a);
  write_off(fixtures::translated(cube, Eigen::Vector3d(0.03, 0.0, 0.04)), b);
  const fs::path page = tmp_dir() / "page.html";
  fs::remove(page);
  const Run r = cli("compare \"" + a.string() + "\" \"" + b.string() + "\" --json --html \"" +
                    page.string() + "\"");
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const auto m = nlohmann::json::parse(r.out)["meshes"][0];
  // every triangle of the cube grid has a smallest angle of 45 degrees: bin [44, 46)
  const auto counts = m["histograms"]["min_angle_deg"]["a"]["counts"];
  REQUIRE(counts.size() == 30);
  CHECK(counts[22].get<std::size_t>() == cube.n_faces());
  CHECK(m["histograms"]["normal_error_deg"]["faces"]["counts"][0].get<std::size_t>() ==
        cube.n_faces());  // a translation turns no normal
  // the distances' range: the Hausdorff distance rounded up to 1, 2 or 5 times a power of ten
  const double hi = m["histograms"]["distance"]["a_to_b"]["hi"];
  const double hausdorff = m["distance"]["hausdorff"];
  CHECK(hi >= hausdorff);
  CHECK(hi <= 2.5 * hausdorff);
  CHECK(m["warnings"].empty());
  const std::string html = slurp(page);
  CHECK(html.find("data-distribution=\"min_angle_deg\" data-mesh=\"0\"") != std::string::npos);
  CHECK(html.find("data-count=\"" + std::to_string(cube.n_faces()) + "\"") != std::string::npos);
  CHECK(html.find("No warnings.") != std::string::npos);
  CHECK(html.find("<script") == std::string::npos);

  // refused before any work: into a missing folder (exit 4), over an input (exit 1)
  const fs::path nowhere = tmp_dir() / "no_such_dir" / "page.html";
  CHECK(cli("compare \"" + a.string() + "\" \"" + b.string() + "\" --html \"" + nowhere.string() +
            "\"")
            .code == 4);
  CHECK(cli("compare \"" + a.string() + "\" \"" + b.string() + "\" --html \"" + a.string() + "\"")
            .code == 1);
  const fs::path out = tmp_dir() / "hcube_out.off";
  fs::remove(out);
  CHECK(cli("run --stage denoise \"" + a.string() + "\" \"" + out.string() + "\" --report-html \"" +
            nowhere.string() + "\"")
            .code == 4);
  CHECK(cli("run --stage denoise \"" + a.string() + "\" \"" + out.string() + "\" --report-html \"" +
            a.string() + "\"")
            .code == 4);
  CHECK_FALSE(fs::exists(out));
  CHECK(welded(a).n_faces() == cube.n_faces());  // the input is untouched
}

#endif  // FAIRMESH_CLI
