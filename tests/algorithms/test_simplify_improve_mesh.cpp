// Mesh-level simplify/improve and the 'simplify' / 'improve' pipeline stages on
// glTF-like meshes: several primitives, UV seams, normals; attributes kept by
// simplify and re-evaluated by improve; no cracks, no flips, bounded error.

#include <doctest/doctest.h>

#include <cmath>
#include <map>
#include <set>
#include <tuple>

#include "fairmesh/algorithms/improve.hpp"
#include "fairmesh/algorithms/simplify.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "fairmesh/scene/weld.hpp"
#include "scene_fixtures.hpp"
#include "uv_torus_fixture.hpp"

using namespace fairmesh;
using namespace fixtures::uv_torus;

namespace {

Eigen::Vector3d position(const Primitive& p, std::size_t v) {
  const auto& s = *p.find("POSITION");
  return {s.at(v, 0), s.at(v, 1), s.at(v, 2)};
}

// Distance between two UVs on the torus's periodic chart.
double uv_distance(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  double d = 0;
  for (int k = 0; k < 2; ++k) {
    const double x = std::abs(a[k] - b[k]);
    d += std::pow(std::min(x, 1 - x), 2);
  }
  return std::sqrt(d);
}

TriMesh welded_trimesh(const Mesh& m) {
  return weld(m).mesh;
}

std::size_t faces(const Mesh& m) {
  std::size_t n = 0;
  for (const auto& p : m.primitives) n += p.face_count();
  return n;
}

double hausdorff(const TriMesh& a, const TriMesh& b) {
  return surface_distance(a, b, {.edge_midpoints = true, .face_centroids = true}).hausdorff;
}

// The metrics of one pipeline step run on an icosphere(4).
std::map<std::string, double> sphere_stage_metrics(const StageRegistry& registry,
                                                   const std::string& step) {
  Scene scene;
  scene.meshes.push_back(fixtures::mesh(fixtures::icosphere(4), "sphere"));
  PipelineSpec spec;
  spec.steps.push_back(parse_step(step, registry));
  const PipelineReport report = run_pipeline(scene, spec, registry, {.threads = 1});
  REQUIRE(report.meshes.size() == 1);
  std::map<std::string, double> m;
  for (const auto& [k, v] : report.meshes[0].stages.at(0).metrics) m[k] = v;
  return m;
}

}  // namespace

TEST_CASE("simplify(Mesh): two primitives with UV seams reach the target without cracks") {
  const Mesh input = seamed_torus();
  REQUIRE(faces(input) == 2 * kN * kM);
  Mesh mesh = input;
  // no distance cap: the seams are tested at the face target (the cap stops at 528 faces)
  const SimplifyReport r = simplify(mesh, {.ratio = 0.2, .max_distance = 0.0});
  MESSAGE("faces " << r.input_faces << " -> " << r.output_faces << ", Hausdorff "
                   << r.hausdorff_relative << ", seam edges " << r.seam_edges);
  CHECK(r.input_faces == 2 * kN * kM);
  CHECK(r.target_reached);
  CHECK(r.output_faces == faces(mesh));
  CHECK(static_cast<double>(r.output_faces) <= 0.2 * r.input_faces + 2);
  CHECK(static_cast<double>(r.output_faces) >= 0.18 * r.input_faces);
  CHECK(r.seam_edges >= static_cast<std::size_t>(2 * kN + kM));  // v seam, u seam, 2 borders
  CHECK(r.hausdorff_relative > 0);
  CHECK(r.hausdorff_relative < 0.02);

  // every output vertex is an input vertex of its primitive with all its attributes
  for (std::size_t p = 0; p < 2; ++p) {
    const Primitive &in = input.primitives[p], &out = mesh.primitives[p];
    std::set<std::vector<double>> known;
    for (std::size_t v = 0; v < in.vertex_count(); ++v) {
      std::vector<double> key;
      for (const auto& s : in.attributes)
        for (int c = 0; c < s.components; ++c) key.push_back(s.at(v, c));
      known.insert(key);
    }
    std::size_t unknown = 0;
    for (std::size_t v = 0; v < out.vertex_count(); ++v) {
      std::vector<double> key;
      for (const auto& s : out.attributes)
        for (int c = 0; c < s.components; ++c) key.push_back(s.at(v, c));
      unknown += known.count(key) == 0;
    }
    CHECK(unknown == 0);
    CHECK(out.vertex_count() < in.vertex_count());
  }

  // the u seam survives inside primitive 1: every vertex with u = 0 has a twin
  // at the same position with u = 1 and vice versa
  const Primitive& p1 = mesh.primitives[1];
  const auto& uv = *p1.find("TEXCOORD_0");
  std::map<std::array<double, 3>, std::set<double>> us;
  for (std::size_t v = 0; v < p1.vertex_count(); ++v) {
    const Eigen::Vector3d x = position(p1, v);
    us[{x.x(), x.y(), x.z()}].insert(uv.at(v, 0));
  }
  std::size_t seam_vertices = 0;
  for (std::size_t v = 0; v < p1.vertex_count(); ++v) {
    const double u = uv.at(v, 0);
    if (u != 0 && u != 1) continue;
    ++seam_vertices;
    const Eigen::Vector3d x = position(p1, v);
    CHECK(us[{x.x(), x.y(), x.z()}].count(1 - u) == 1);
  }
  CHECK(seam_vertices >= 4);

  // locked primitive borders: every border vertex (major angle 0 and pi) survives
  std::set<std::array<double, 3>> out_positions;
  for (const auto& prim : mesh.primitives)
    for (std::size_t v = 0; v < prim.vertex_count(); ++v) {
      const Eigen::Vector3d x = position(prim, v);
      out_positions.insert({x.x(), x.y(), x.z()});
    }
  const Primitive& p0 = input.primitives[0];
  std::size_t border = 0, kept = 0;
  for (std::size_t v = 0; v < p0.vertex_count(); ++v) {
    const Eigen::Vector3d x = position(p0, v);
    if (std::abs(x.y()) > 1e-12) continue;
    ++border;
    kept += out_positions.count({x.x(), x.y(), x.z()});
  }
  CHECK(border == 2 * (kM + 1));  // the v seam doubles one vertex per border
  CHECK(kept == border);

  // welded, the result is still a closed torus: no crack along seams or borders
  const MeshMeasures mm = measure(welded_trimesh(mesh));
  CHECK(mm.boundary_edges == 0);
  CHECK(static_cast<long long>(mm.vertices) - static_cast<long long>(mm.edges) +
            static_cast<long long>(mm.faces) ==
        0);
}

TEST_CASE("improve(Mesh): regular triangles, no flips, bounded error, UVs re-evaluated") {
  // 64 x 32 quads simplified to 20% with the quality guards; borders and seams
  // are pinned / sliding curves, which limits how regular triangles can become
  const Mesh dense = seamed_torus(64, 32);
  Mesh simplified = dense;
  simplify(simplified, {.ratio = 0.2, .min_angle = 15, .max_valence = 8});
  Mesh improved = simplified;
  const ImproveReport r = improve(improved, {}, &dense);

  const TriMesh d = welded_trimesh(dense), s = welded_trimesh(simplified),
                im = welded_trimesh(improved);
  REQUIRE(same_connectivity(s, im));
  const TriangleQuality qs = triangle_quality(s), qi = triangle_quality(im);
  const double hs = hausdorff(d, s), hi = hausdorff(d, im);
  MESSAGE("share < 30: " << qs.share_below_30 << " -> " << qi.share_below_30 << ", radius ratio "
                         << qs.radius_ratio_mean << " -> " << qi.radius_ratio_mean << ", Hausdorff "
                         << hs << " -> " << hi << ", restored " << r.restored_vertices);
  CHECK(qi.share_below_30 <= 0.7 * qs.share_below_30);
  CHECK(qi.radius_ratio_mean >= qs.radius_ratio_mean + 0.07);
  CHECK(qi.min_angle_mean > qs.min_angle_mean + 3);
  CHECK(flipped_triangles(s, im).flipped == 0);
  CHECK(r.bad_faces_final == 0);
  CHECK(r.output_error <= r.error_bound * (1 + 1e-9));
  CHECK(hi <= 1.1 * hs);
  CHECK(r.displacement_max > 0);

  // no crack: welded, still closed
  CHECK(measure(im).boundary_edges == 0);

  // UVs follow the surface: for moved vertices the re-evaluated UV stays close to
  // the torus's parametrisation at the new position, the stale UV would not
  std::size_t moved = 0;
  double fresh_max = 0, stale_max = 0;
  for (std::size_t p = 0; p < 2; ++p) {
    const Primitive &before = simplified.primitives[p], &after = improved.primitives[p];
    REQUIRE(before.vertex_count() == after.vertex_count());
    REQUIRE(before.indices == after.indices);
    const auto &uv0 = *before.find("TEXCOORD_0"), &uv1 = *after.find("TEXCOORD_0");
    const auto& n1 = *after.find("NORMAL");
    for (std::size_t v = 0; v < after.vertex_count(); ++v) {
      const Eigen::Vector3d x0 = position(before, v), x1 = position(after, v);
      const Eigen::Vector2d t0(uv0.at(v, 0), uv0.at(v, 1)), t1(uv1.at(v, 0), uv1.at(v, 1));
      CHECK(Eigen::Vector3d(n1.at(v, 0), n1.at(v, 1), n1.at(v, 2)).norm() ==
            doctest::Approx(1.0).epsilon(1e-9));
      // seam vertices keep their side of the seam
      if (uv0.at(v, 0) == 0 || uv0.at(v, 0) == 1) CHECK(std::abs(t1[0] - t0[0]) < 1e-9);
      if (uv0.at(v, 1) == 0 || uv0.at(v, 1) == 1) CHECK(std::abs(t1[1] - t0[1]) < 1e-9);
      if ((x1 - x0).norm() < 1e-3) continue;
      ++moved;
      const Eigen::Vector2d truth = analytic_uv(x1, 64);
      fresh_max = std::max(fresh_max, uv_distance(t1, truth));
      stale_max = std::max(stale_max, uv_distance(t0, truth));
    }
  }
  // the simplified mesh's own UV error (linear UVs on coarse triangles, at
  // face centroids): re-evaluated UVs should not be worse than that
  double inherent_max = 0;
  for (const auto& prim : simplified.primitives) {
    const auto& uv = *prim.find("TEXCOORD_0");
    for (std::size_t f = 0; f < prim.face_count(); ++f) {
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      Eigen::Vector2d t = Eigen::Vector2d::Zero();
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = prim.indices[3 * f + static_cast<std::size_t>(k)];
        c += position(prim, v) / 3;
        t += Eigen::Vector2d(uv.at(v, 0), uv.at(v, 1)) / 3;
      }
      inherent_max = std::max(inherent_max, uv_distance(t, analytic_uv(c, 64)));
    }
  }
  MESSAGE(moved << " moved vertices; UV error re-evaluated " << fresh_max << ", stale " << stale_max
                << ", simplified mesh's own " << inherent_max);
  CHECK(moved > 20);
  CHECK(fresh_max < 0.25 * stale_max);
  CHECK(fresh_max <= 1.1 * inherent_max);
}

TEST_CASE("pipeline: simplify then improve on every mesh, improve referenced to the dense mesh") {
  const StageRegistry registry = StageRegistry::builtin();
  REQUIRE(registry.find("simplify") != nullptr);
  REQUIRE(registry.find("improve") != nullptr);
  Scene scene;
  scene.meshes.push_back(seamed_torus(64, 32));
  scene.meshes.push_back(fixtures::mesh(fixtures::icosphere(4), "sphere"));
  const Scene original = scene;

  PipelineSpec spec;
  spec.steps.push_back(
      parse_step("simplify:ratio=0.2,min_angle=15,max_valence=8,max_distance=0", registry));
  spec.steps.push_back(parse_step("improve", registry));
  Scene two_threads = scene;
  const PipelineReport report = run_pipeline(scene, spec, registry, {.threads = 1});
  run_pipeline(two_threads, spec, registry, {.threads = 2});

  REQUIRE(report.meshes.size() == 2);
  for (std::size_t m = 0; m < 2; ++m) {
    const MeshReport& mr = report.meshes[m];
    CHECK(mr.processed);
    REQUIRE(mr.stages.size() == 2);
    CHECK(mr.stages[0].stage == "simplify");
    CHECK(mr.stages[1].stage == "improve");
    auto metric = [&](const StageReport& s, const std::string& name) {
      for (const auto& [k, v] : s.metrics)
        if (k == name) return v;
      FAIL("missing metric " << name);
      return 0.0;
    };
    const double in_faces = metric(mr.stages[0], "input_faces");
    const double out_faces = metric(mr.stages[0], "output_faces");
    CHECK(out_faces <= 0.2 * in_faces + 2);
    CHECK(out_faces == static_cast<double>(faces(scene.meshes[m])));
    CHECK(metric(mr.stages[1], "output_error") <= metric(mr.stages[1], "error_bound") * (1 + 1e-9));
    CHECK(metric(mr.stages[1], "bad_faces_final") == 0);
    bool referenced = false;
    for (const auto& [k, v] : mr.stages[1].notes)
      referenced = referenced || (k == "reference" && v == "reference mesh");
    CHECK(referenced);

    // the stage's simplification is the library's; improve kept its connectivity
    Mesh direct = original.meshes[m];
    simplify(direct, {.ratio = 0.2, .max_distance = 0.0, .min_angle = 15, .max_valence = 8});
    const TriMesh s = welded_trimesh(direct);
    const TriMesh dense = welded_trimesh(original.meshes[m]), out = welded_trimesh(scene.meshes[m]);
    REQUIRE(same_connectivity(s, out));
    CHECK(flipped_triangles(s, out).flipped == 0);
    CHECK(triangle_quality(out).share_below_30 <= 0.7 * triangle_quality(s).share_below_30);
    CHECK(hausdorff(dense, out) <= 1.1 * hausdorff(dense, s));
    // thread count does not change results
    const auto& a = scene.meshes[m].primitives[0].find("POSITION")->values;
    const auto& b = two_threads.meshes[m].primitives[0].find("POSITION")->values;
    CHECK(a == b);
  }
}

TEST_CASE("stages: bad simplify/improve options are InvalidArgument before any work") {
  const StageRegistry registry = StageRegistry::builtin();
  for (const char* bad :
       {"simplify:ratio=0", "simplify:ratio=1.5", "simplify:ratio=-0.2", "simplify:faces=-3",
        "simplify:ratio=0.3,faces=100", "simplify:faces=100,max_error=0.01",
        "simplify:max_normal_deviation=0", "simplify:bogus=1", "improve:shape=round",
        "improve:density=2", "improve:curve_fidelity=0", "improve:projection=sideways"}) {
    CAPTURE(bad);
    CHECK_THROWS_AS(
        [&] {
          const PipelineStep step = parse_step(bad, registry);
          (void)registry.create(step.stage, step.options);
        }(),
        InvalidArgument);
  }
  // a face target on a mesh with fewer faces keeps it (and says so)
  Scene scene;
  scene.meshes.push_back(fixtures::mesh(fixtures::icosphere(1), "small"));
  PipelineSpec spec;
  spec.steps.push_back(parse_step("simplify:faces=1000", registry));
  const PipelineReport r = run_pipeline(scene, spec, registry);
  CHECK(faces(scene.meshes[0]) == 80);
}

TEST_CASE("pipeline: simplify's error-bounded flips (flip_error_growth) through the stage") {
  const StageRegistry registry = StageRegistry::builtin();
  auto run = [&](const std::string& step) { return sphere_stage_metrics(registry, step); };
  const auto flat = run("simplify:ratio=0.2,flip_angle=30");
  const auto bounded = run("simplify:ratio=0.2,flip_angle=30,flip_error_growth=1");
  CHECK(flat.at("decimation_error_relative") == -1.0);
  CHECK(bounded.at("decimation_error_relative") > 0);
  CHECK(bounded.at("decimation_error_relative") <= bounded.at("hausdorff_relative") * 1.001);
  CHECK(bounded.at("flips") > flat.at("flips"));
  CHECK(bounded.at("output_faces") == flat.at("output_faces"));
  CHECK(bounded.at("hausdorff_relative") <= 1.1 * flat.at("hausdorff_relative"));
  CHECK_THROWS_AS(parse_step("simplify:flip_error_growth=-1", registry), InvalidArgument);
}

TEST_CASE("pipeline: simplify's crease refinement through the stage (inert without creases)") {
  const StageRegistry registry = StageRegistry::builtin();
  auto run = [&](const std::string& step) { return sphere_stage_metrics(registry, step); };
  // a sphere has no crease: the pass finds nothing to split and changes nothing
  const auto off = run("simplify:ratio=0.2,flip_angle=30,flip_error_growth=1");
  const auto on =
      run("simplify:ratio=0.2,flip_angle=30,flip_error_growth=1,crease_refine=true,crease_angle=40,"
          "crease_aspect=3");
  CHECK(off.at("crease_splits") == 0);
  CHECK(on.at("crease_splits") == 0);
  CHECK(on.at("crease_collapses") == 0);
  CHECK(on.at("output_faces") == off.at("output_faces"));
  CHECK(on.at("flips") == off.at("flips"));
  CHECK(on.at("hausdorff_relative") == off.at("hausdorff_relative"));
  CHECK_THROWS_AS(parse_step("simplify:crease_angle=0", registry), InvalidArgument);
  CHECK_THROWS_AS(parse_step("simplify:crease_aspect=1", registry), InvalidArgument);
}

namespace {

// An icosphere as a flat-shaded exporter writes it: three vertices per
// triangle, each with its face's NORMAL and a TANGENT; one morph target that
// rotates the sphere by 90 degrees about z, with its NORMAL deltas.
Mesh flat_shaded_sphere(int level) {
  const fixtures::VF s = fixtures::icosphere(level);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Primitive p;
  AttributeStream pos{.name = "POSITION"}, nrm{.name = "NORMAL"},
      tan{.name = "TANGENT", .components = 4};
  MorphTarget t{.name = "turn"};
  AttributeStream dpos{.name = "POSITION"}, dnrm{.name = "NORMAL"};
  for (Eigen::Index f = 0; f < s.F.rows(); ++f) {
    const Eigen::Vector3d a = s.V.row(s.F(f, 0)), b = s.V.row(s.F(f, 1)), c = s.V.row(s.F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    for (const Eigen::Vector3d& q : {a, b, c}) {
      p.indices.push_back(static_cast<std::uint32_t>(pos.count()));
      for (int k = 0; k < 3; ++k) {
        pos.values.push_back(q[k]);
        nrm.values.push_back(n[k]);
        dpos.values.push_back((R * q - q)[k]);
        dnrm.values.push_back((R * n - n)[k]);
      }
      const Eigen::Vector3d u = (b - a).normalized();
      tan.values.insert(tan.values.end(), {u[0], u[1], u[2], 1.0});
    }
  }
  p.attributes = {pos, nrm, tan};
  t.attributes = {dpos, dnrm};
  p.targets = {t};
  Mesh m;
  m.name = "flat";
  m.primitives = {p};
  m.weights = {0.0};
  return m;
}

Eigen::Vector3d stream3(const AttributeStream& s, std::size_t v) {
  return {s.at(v, 0), s.at(v, 1), s.at(v, 2)};
}

}  // namespace

TEST_CASE(
    "simplify(Mesh): flat-shaded input (every edge a normal seam) is simplified, normals rebuilt") {
  const Mesh input = flat_shaded_sphere(3);  // 1280 triangles, 3840 vertices
  SimplifyOptions o;
  o.ratio = 0.25;
  o.max_distance = 0.0;  // at the face target (the distance cap stops at about 430 faces)

  SUBCASE("keep: normal seams lock every vertex, nothing collapses") {
    Mesh m = input;
    o.normals = NormalHandling::keep;
    const SimplifyReport r = simplify(m, o);
    CHECK(!r.normals_recomputed);
    CHECK(faces(m) == 1280);
  }
  SUBCASE("automatic: flat in, flat out, target reached, morph normals follow the target") {
    Mesh m = input;
    const SimplifyReport r = simplify(m, o);
    CHECK(r.normals_recomputed);
    CHECK(r.normal_angle == 0.0);
    CHECK(faces(m) == doctest::Approx(320).epsilon(0.05));
    const Primitive& p = m.primitives[0];
    REQUIRE(p.find("NORMAL"));
    CHECK(p.find("TANGENT") == nullptr);  // would not match the new normals
    CHECK(std::any_of(r.warnings.begin(), r.warnings.end(), [](const std::string& w) {
      return w.find("TANGENT dropped") != std::string::npos;
    }));
    REQUIRE(p.targets.size() == 1);
    REQUIRE(p.targets[0].find("NORMAL"));
    const auto& P = *p.find("POSITION");
    const auto& N = *p.find("NORMAL");
    const auto& DN = *p.targets[0].find("NORMAL");
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    double worst_face = 0, worst_morph = 0, worst_unit = 0;
    for (std::size_t f = 0; f < p.indices.size() / 3; ++f) {
      const Eigen::Vector3d a = stream3(P, p.indices[3 * f]), b = stream3(P, p.indices[3 * f + 1]),
                            c = stream3(P, p.indices[3 * f + 2]);
      const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = p.indices[3 * f + static_cast<std::size_t>(k)];
        const Eigen::Vector3d nv = stream3(N, v);
        worst_unit = std::max(worst_unit, std::abs(nv.norm() - 1));
        // a vertex may be shared by coplanar faces (within 0.5 degrees)
        worst_face = std::max(worst_face, std::acos(std::min(1.0, nv.dot(n))));
        worst_morph = std::max(worst_morph, (nv + stream3(DN, v) - R * nv).norm());
      }
    }
    CHECK(worst_unit < 1e-12);
    CHECK(worst_face < 0.5 * M_PI / 180 + 1e-9);
    CHECK(worst_morph < 1e-9);  // the rotated surface's normals are the rotated normals
    // flat shading: a vertex per corner except between faces within 0.5 degrees
    CHECK(p.vertex_count() > 2.9 * static_cast<double>(faces(m)));
  }
  SUBCASE("recompute, 180 degrees: smooth, one vertex per position, normals near the radius") {
    Mesh m = input;
    o.normals = NormalHandling::recompute;
    o.normal_angle = 180;
    const SimplifyReport r = simplify(m, o);
    CHECK(r.normals_recomputed);
    const Primitive& p = m.primitives[0];
    const auto welded = weld(m);
    CHECK(p.vertex_count() == welded.mesh.n_vertices());
    const auto& P = *p.find("POSITION");
    const auto& N = *p.find("NORMAL");
    double worst = 0;
    for (std::size_t v = 0; v < p.vertex_count(); ++v)
      worst =
          std::max(worst, std::acos(std::min(1.0, stream3(N, v).dot(stream3(P, v).normalized()))));
    CHECK(worst < 12.0 * M_PI / 180);
  }
  SUBCASE("bad normal_angle is InvalidArgument") {
    Mesh m = input;
    o.normal_angle = 181;
    CHECK_THROWS_AS(simplify(m, o), InvalidArgument);
  }
}

TEST_CASE("improve(Mesh): flat-shaded input moves (normals rebuilt flat), keep pins every vertex") {
  Mesh dense = flat_shaded_sphere(3);
  Mesh coarse = dense;
  SimplifyOptions so;
  so.ratio = 0.2;
  simplify(coarse, so);
  auto worst_flat = [](const Primitive& p) {
    const auto& P = *p.find("POSITION");
    const auto& N = *p.find("NORMAL");
    double worst = 0;
    for (std::size_t f = 0; f < p.indices.size() / 3; ++f) {
      const Eigen::Vector3d a = stream3(P, p.indices[3 * f]), b = stream3(P, p.indices[3 * f + 1]),
                            c = stream3(P, p.indices[3 * f + 2]);
      const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
      for (int k = 0; k < 3; ++k)
        worst = std::max(
            worst, std::acos(std::min(
                       1.0, stream3(N, p.indices[3 * f + static_cast<std::size_t>(k)]).dot(n))));
    }
    return worst;
  };
  auto min_angle_share = [](const Mesh& m) {
    const TriMesh t = weld(m).mesh;
    std::size_t skinny = 0;
    for (auto fh : t.faces()) {
      std::array<Eigen::Vector3d, 3> q;
      int k = 0;
      for (auto vh : t.fv_range(fh)) {
        const auto p = t.point(vh);
        q[static_cast<std::size_t>(k++)] = {p[0], p[1], p[2]};
      }
      double smallest = M_PI;
      for (int i = 0; i < 3; ++i) {
        const Eigen::Vector3d u = q[static_cast<std::size_t>((i + 1) % 3)] -
                                  q[static_cast<std::size_t>(i)],
                              v = q[static_cast<std::size_t>((i + 2) % 3)] -
                                  q[static_cast<std::size_t>(i)];
        smallest = std::min(smallest, std::acos(u.normalized().dot(v.normalized())));
      }
      skinny += smallest < M_PI / 6;
    }
    return static_cast<double>(skinny) / static_cast<double>(t.n_faces());
  };
  REQUIRE(worst_flat(coarse.primitives[0]) < 0.5 * M_PI / 180 + 1e-9);

  Mesh kept = coarse;
  ImproveOptions keep;
  keep.normals = NormalHandling::keep;
  const ImproveReport rk = improve(kept, keep, &dense);
  CHECK(!rk.normals_recomputed);
  CHECK(rk.displacement_max == 0.0);  // every edge a normal seam: all vertices pinned

  Mesh moved = coarse;
  const ImproveReport r = improve(moved, {}, &dense);
  CHECK(r.normals_recomputed);
  CHECK(r.displacement_max > 0.0);
  CHECK(r.output_error <= r.error_bound);
  CHECK(worst_flat(moved.primitives[0]) < 0.5 * M_PI / 180 + 1e-9);  // flat out
  CHECK(faces(moved) == faces(coarse));
  CHECK(min_angle_share(moved) < 0.8 * min_angle_share(coarse));
}
