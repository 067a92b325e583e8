// Tests of subdivision_scene.hpp: cages from scene meshes, crease tags from glTF
// extras, refined meshes back into primitives.

#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "fairmesh/algorithms/subdivision_scene.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "scene_fixtures.hpp"

using namespace fairmesh;

namespace {

AttributeStream stream(const std::string& name, int comps, std::vector<double> values) {
  AttributeStream s;
  s.name = name;
  s.components = comps;
  s.values = std::move(values);
  return s;
}

// The way glTF stores a textured cube: 4 vertices per face (24 in all), each
// face with its own normal, tangent and UV square; quads as two triangles when
// `triangles`, else as polygons (the OBJ way).
Primitive gltf_cube(bool triangles) {
  // corners of [-1,1]^3, faces counter-clockwise seen from outside
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  const double normals[6][3] = {{0, 0, -1}, {0, 0, 1},  {0, -1, 0},
                                {0, 1, 0},  {-1, 0, 0}, {1, 0, 0}};
  std::vector<double> pos, nrm, tan, uv;
  Primitive p;
  for (int f = 0; f < 6; ++f) {
    for (int k = 0; k < 4; ++k) {
      const int i = quads[f][k];
      pos.insert(pos.end(), {i & 1 ? 1.0 : -1.0, i & 2 ? 1.0 : -1.0, i & 4 ? 1.0 : -1.0});
      nrm.insert(nrm.end(), {normals[f][0], normals[f][1], normals[f][2]});
      tan.insert(tan.end(), {1, 0, 0, 1});
      const double a = (k == 1 || k == 2) ? 1 : 0, b = (k >= 2) ? 1 : 0;
      uv.insert(uv.end(), {(f % 3 + 0.1 + 0.8 * a) / 3.0, (f / 3 + 0.1 + 0.8 * b) / 2.0});
    }
    const auto v = static_cast<std::uint32_t>(4 * f);
    if (triangles) {
      p.indices.insert(p.indices.end(), {v, v + 1, v + 2, v, v + 2, v + 3});
    } else {
      p.indices.insert(p.indices.end(), {v, v + 1, v + 2, v + 3});
      p.face_sizes.push_back(4);
    }
  }
  p.attributes = {stream("POSITION", 3, pos), stream("NORMAL", 3, nrm), stream("TANGENT", 4, tan),
                  stream("TEXCOORD_0", 2, uv)};
  return p;
}

Mesh one_mesh(Primitive p, const std::string& name = "Cube") {
  Mesh m;
  m.name = name;
  m.primitives.push_back(std::move(p));
  return m;
}

}  // namespace

TEST_CASE("cage_from_mesh welds seams and keeps UVs face-varying") {
  const Mesh m = one_mesh(gltf_cube(false));
  const MeshCage mc = cage_from_mesh(m);
  CHECK(mc.cage.vertex_count() == 8);
  CHECK(mc.cage.face_count() == 6);
  REQUIRE(mc.cage.face_varying.size() == 1);
  CHECK(mc.cage.face_varying[0].name == "TEXCOORD_0");
  CHECK(mc.cage.face_varying[0].values.rows() == 24);
  CHECK(mc.vertex_map[0].size() == 24);
  std::set<std::int64_t> distinct(mc.vertex_map[0].begin(), mc.vertex_map[0].end());
  CHECK(distinct.size() == 8);
  CHECK(mc.corner_vertex.size() == 24);
  CHECK(mc.degenerate_faces == 0);
  // every cage corner's UV is the source vertex's UV
  const AttributeStream* uv = m.primitives[0].find("TEXCOORD_0");
  for (std::size_t c = 0; c < 24; ++c)
    for (int d = 0; d < 2; ++d)
      CHECK(mc.cage.face_varying[0].values(mc.cage.face_varying[0].indices[c], d) ==
            uv->at(mc.corner_vertex[c], d));
  // welding off: 24 cage vertices, the cube falls apart into 6 squares
  CHECK(cage_from_mesh(m, {.weld = false}).cage.vertex_count() == 24);
  CHECK(cage_from_mesh(m, {.face_varying = false}).cage.face_varying.empty());
}

TEST_CASE("copies of a vertex with equal UVs share one face-varying value") {
  // two triangles of a quad whose shared edge is split by a normal seam only
  Primitive p;
  p.attributes = {stream("POSITION", 3, {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 0, 0, 1, 1, 0, 0, 1, 0}),
                  stream("TEXCOORD_0", 2, {0, 0, 1, 0, 1, 1, 0, 0, 1, 1, 0, 1})};
  p.indices = {0, 1, 2, 3, 4, 5};
  const MeshCage mc = cage_from_mesh(one_mesh(p));
  CHECK(mc.cage.vertex_count() == 4);
  CHECK(mc.cage.face_varying[0].values.rows() == 4);  // no spurious UV seam
}

TEST_CASE("bad primitives give InputError naming the mesh") {
  Primitive p = gltf_cube(true);
  p.indices[5] = 99;
  CHECK_THROWS_WITH_AS(cage_from_mesh(one_mesh(p)), doctest::Contains("mesh 'Cube' primitive 0"),
                       InputError);
  Primitive q = gltf_cube(true);
  q.find("POSITION")->values[4] = std::nan("");
  CHECK_THROWS_AS(cage_from_mesh(one_mesh(q)), InputError);
  Primitive points;
  points.mode = PrimitiveMode::points;
  points.attributes = {stream("POSITION", 3, {0, 0, 0})};
  CHECK_THROWS_WITH_AS(cage_from_mesh(one_mesh(points)), doctest::Contains("no surface faces"),
                       InputError);
}

TEST_CASE("crease tags from glTF mesh extras") {
  const Mesh m = one_mesh(gltf_cube(true));
  MeshCage mc = cage_from_mesh(m);
  // POSITION indices 0 and 1 are corners (-1,-1,-1) and (-1,1,-1) of face 0
  const CreaseTags tags = parse_crease_extras(
      R"({"other": 1, "fairmesh_creases": {"edges": [[0, 1, "inf"], [1, 2, 2.5], [8, 9], [3, 0, 1]], "corners": [[3, 4], 5]}})",
      "test.gltf: mesh 'Cube'");
  REQUIRE(tags.edges.size() == 4);
  CHECK(tags.edges[0].sharpness == infinitely_sharp);
  CHECK(tags.edges[1].sharpness == 2.5);
  CHECK(tags.edges[2].sharpness == infinitely_sharp);
  REQUIRE(tags.corners.size() == 2);
  CHECK(tags.corners[1].vertex == 5);
  apply_crease_tags(mc, tags, "test.gltf: mesh 'Cube'");
  // POSITION 8 and 9 are cube corners 0 and 1, as are POSITION 0 and 3: one
  // welded edge, named twice (the larger sharpness wins)
  REQUIRE(mc.cage.creases.size() == 3);
  int infinite = 0;
  for (const auto& e : mc.cage.creases) infinite += e.sharpness == infinitely_sharp;
  CHECK(infinite == 2);
  CHECK(mc.cage.corners.size() == 2);
  const auto r = subdivide(mc.cage, {.levels = 2});
  CHECK(r.crease_edges.size() == 3 * 4);

  CHECK(parse_crease_extras("", "x").empty());
  CHECK(parse_crease_extras(R"({"name": "no creases"})", "x").empty());
  CHECK_THROWS_AS(parse_crease_extras("{not json", "x"), InputError);
  CHECK_THROWS_AS(parse_crease_extras(R"({"fairmesh_creases": {"edges": [[0]]}})", "x"),
                  InputError);
  CHECK_THROWS_AS(parse_crease_extras(R"({"fairmesh_creases": {"edges": [[0, 1, -2]]}})", "x"),
                  InputError);
  CHECK_THROWS_AS(parse_crease_extras(R"({"fairmesh_creases": {"edges": [[0, -1]]}})", "x"),
                  InputError);
  MeshCage mc2 = cage_from_mesh(m);
  CHECK_THROWS_WITH_AS(
      apply_crease_tags(
          mc2, parse_crease_extras(R"({"fairmesh_creases": {"edges": [[1, 3]]}})", "f"), "f"),
      doctest::Contains("is not an edge"), InputError);  // the diagonal not used by the triangles
  CHECK_THROWS_AS(
      apply_crease_tags(
          mc2, parse_crease_extras(R"({"fairmesh_creases": {"edges": [[0, 99]]}})", "f"), "f"),
      InputError);
  CHECK_THROWS_AS(
      apply_crease_tags(
          mc2,
          parse_crease_extras(R"({"fairmesh_creases": [{"primitive": 3, "corners": [0]}]})", "f"),
          "f"),
      InputError);
}

TEST_CASE("refined_mesh: a hard-creased textured cube stays a cube with flat shading") {
  const Mesh m = one_mesh(gltf_cube(false));
  MeshCage mc = cage_from_mesh(m);
  // crease every edge of the cube through its POSITION indices (face-local quads)
  CreaseTags tags;
  for (std::uint32_t f = 0; f < 6; ++f)
    for (std::uint32_t k = 0; k < 4; ++k)
      tags.edges.push_back({0, 4 * f + k, 4 * f + (k + 1) % 4, infinitely_sharp});
  apply_crease_tags(mc, tags, "cube");
  CHECK(mc.cage.creases.size() == 12);
  const int K = 2;
  const auto r = subdivide(mc.cage, {.levels = K, .compute_limit = true});
  std::vector<std::string> warnings;
  const Mesh out = refined_mesh(m, mc, r, {.limit = true}, &warnings);
  REQUIRE(out.primitives.size() == 1);
  const Primitive& p = out.primitives[0];
  CHECK(p.face_count() == 2 * 6 * (1u << (2 * K)));
  CHECK(p.is_triangulated());
  // every face is its own UV and normal island: 6 (2^K + 1)^2 output vertices
  CHECK(p.vertex_count() == 6 * 25);
  const AttributeStream* P = p.find("POSITION");
  const AttributeStream* N = p.find("NORMAL");
  const AttributeStream* T = p.find("TEXCOORD_0");
  REQUIRE(N);
  REQUIRE(T);
  CHECK(p.find("TANGENT") == nullptr);
  for (std::size_t v = 0; v < p.vertex_count(); ++v) {
    // positions on the cube's surface, normals axis-aligned and outward
    double maxabs = 0;
    int axis = 0;
    for (int k = 0; k < 3; ++k)
      if (std::abs(N->at(v, k)) > maxabs) {
        maxabs = std::abs(N->at(v, k));
        axis = k;
      }
    CHECK(maxabs == doctest::Approx(1.0).epsilon(1e-12));
    CHECK(P->at(v, axis) * N->at(v, axis) == doctest::Approx(1.0).epsilon(1e-12));
  }
  bool tangent_warned = false;
  for (const auto& w : warnings)
    tangent_warned = tangent_warned || w.find("TANGENT") != std::string::npos;
  CHECK(tangent_warned);
}

TEST_CASE("refined_mesh: smooth normals, morph deltas and skin weights follow S") {
  Primitive prim = gltf_cube(true);
  const std::size_t n = prim.vertex_count();
  // a morph target moving everything up by 0.5, and a skin binding x < 0 to joint 2, x > 0 to joint
  // 5
  MorphTarget up;
  up.name = "up";
  std::vector<double> d;
  for (std::size_t i = 0; i < n; ++i) d.insert(d.end(), {0.0, 0.0, 0.5});
  up.attributes.push_back(stream("POSITION", 3, d));
  prim.targets.push_back(up);
  std::vector<double> joints, weights;
  const AttributeStream* P0 = prim.find("POSITION");
  for (std::size_t i = 0; i < n; ++i) {
    joints.insert(joints.end(), {P0->at(i, 0) < 0 ? 2.0 : 5.0, 0, 0, 0});
    weights.insert(weights.end(), {1, 0, 0, 0});
  }
  prim.attributes.push_back(stream("JOINTS_0", 4, joints));
  prim.attributes.back().component_type = ComponentType::u8;
  prim.attributes.push_back(stream("WEIGHTS_0", 4, weights));
  Mesh m = one_mesh(prim);
  Primitive points;
  points.mode = PrimitiveMode::points;
  points.attributes = {stream("POSITION", 3, {0, 0, 0, 1, 1, 1})};
  m.primitives.push_back(points);

  const MeshCage mc = cage_from_mesh(m);
  const auto r = subdivide(mc.cage, {.levels = 2});
  const Mesh out = refined_mesh(m, mc, r, {});
  REQUIRE(out.primitives.size() == 2);
  CHECK(out.primitives[1].mode == PrimitiveMode::points);
  CHECK(out.primitives[1].vertex_count() == 2);
  const Primitive& p = out.primitives[0];
  const AttributeStream* P = p.find("POSITION");
  const AttributeStream* N = p.find("NORMAL");
  const AttributeStream* J = p.find("JOINTS_0");
  const AttributeStream* W = p.find("WEIGHTS_0");
  REQUIRE(J);
  REQUIRE(W);
  CHECK(J->component_type == ComponentType::u8);
  REQUIRE(p.targets.size() == 1);
  CHECK(p.targets[0].name == "up");
  const AttributeStream* D = p.targets[0].find("POSITION");
  REQUIRE(D);
  for (std::size_t v = 0; v < p.vertex_count(); ++v) {
    double len = 0, dot = 0;
    for (int k = 0; k < 3; ++k) {
      len += N->at(v, k) * N->at(v, k);
      dot += N->at(v, k) * P->at(v, k);
    }
    CHECK(len == doctest::Approx(1.0));
    CHECK(dot > 0.0);
    CHECK(D->at(v, 2) == doctest::Approx(0.5).epsilon(1e-12));
    CHECK(std::abs(D->at(v, 0)) < 1e-12);
    double wsum = 0;
    for (int k = 0; k < 4; ++k) {
      wsum += W->at(v, k);
      if (W->at(v, k) > 0) {
        const double j = J->at(v, k);
        CHECK((j == 2.0 || j == 5.0));
        // only vertices near the x = 0 plane blend both joints
        if (j == 2.0 && W->at(v, k) == doctest::Approx(1.0)) CHECK(P->at(v, 0) < 0.0);
      }
    }
    CHECK(wsum == doctest::Approx(1.0).epsilon(1e-12));
  }
  // smooth: the 98 fine vertices of a 2-level cube carry one normal each, split
  // only by the UV seams of the 6 tiles
  CHECK(p.vertex_count() > 98);
}

TEST_CASE("refined_mesh keeps quads for mesh files when asked") {
  const Mesh m = one_mesh(gltf_cube(false));
  const MeshCage mc = cage_from_mesh(m, {.face_varying = false});
  const auto r = subdivide(mc.cage, {.levels = 1});
  const Mesh out = refined_mesh(m, mc, r, {.triangulate = false});
  const Primitive& p = out.primitives[0];
  CHECK(p.face_sizes.size() == 24);
  CHECK(p.indices.size() == 96);
  CHECK_FALSE(p.is_triangulated());
  // custom positions (e.g. from a global solve) replace the refined ones
  Positions moved = r.positions * 2.0;
  const Mesh out2 = refined_mesh(m, mc, r, {.positions = &moved});
  double maxc = 0;
  for (double x : out2.primitives[0].find("POSITION")->values) maxc = std::max(maxc, std::abs(x));
  CHECK(maxc > 1.5);
  Positions wrong = Positions::Zero(3, 3);
  CHECK_THROWS_AS(refined_mesh(m, mc, r, {.positions = &wrong}), InvalidArgument);
  CHECK_THROWS_AS(refined_mesh(m, mc, r, {.limit = true}), InvalidArgument);  // limit not computed
}

TEST_CASE("subdivide_mesh picks the scheme and runs every mode") {
  for (auto mode : {SubdivisionPositions::limit, SubdivisionPositions::refined,
                    SubdivisionPositions::interpolate, SubdivisionPositions::approximate}) {
    Mesh tri = one_mesh(gltf_cube(true));
    const auto r = subdivide_mesh(tri, {.refinement = {.levels = 2}, .positions = mode});
    CHECK(r.scheme == SubdivisionScheme::loop);  // glTF triangles
    CHECK(r.cage_vertices == 8);
    CHECK(r.fine_faces == 12 * 16);
    CHECK(tri.primitives[0].face_count() == 12 * 16);
    CHECK(r.fair.has_value() ==
          (mode == SubdivisionPositions::interpolate || mode == SubdivisionPositions::approximate));
    if (mode == SubdivisionPositions::interpolate) CHECK(r.fair->max_control_error == 0.0);
    Mesh quad = one_mesh(gltf_cube(false));
    const auto q = subdivide_mesh(
        quad, {.refinement = {.levels = 1}, .positions = mode, .triangulate = false});
    CHECK(q.scheme == SubdivisionScheme::catmark);
    CHECK(quad.primitives[0].face_count() == 24);
  }
  CHECK(parse_subdivision_positions("interpolate") == SubdivisionPositions::interpolate);
  CHECK_THROWS_AS(parse_subdivision_positions("smooth"), InvalidArgument);
}

TEST_CASE("the subdivide pipeline stage") {
  const StageRegistry registry = StageRegistry::builtin();
  REQUIRE(registry.find("subdivide"));
  const PipelineStep step =
      parse_step("subdivide:levels=1,mode=interpolate,scheme=catmark", registry);
  auto stage = registry.create("subdivide", step.options);
  CHECK(stage->changes_connectivity());
  Mesh m = one_mesh(gltf_cube(false));
  const Progress progress;
  const StageReport rep = stage->run(m, {.progress = &progress});
  CHECK(m.primitives[0].face_count() == 2 * 24);
  bool found = false;
  for (const auto& [name, value] : rep.metrics)
    if (name == "max_control_error") {
      found = true;
      CHECK(value == 0.0);
    }
  CHECK(found);
  CHECK_THROWS_AS(parse_step("subdivide:levels=9", registry), InvalidArgument);
  CHECK_THROWS_AS(parse_step("subdivide:scheme=sqrt3", registry), InvalidArgument);
}

TEST_CASE("the fit stage: a seamed cube cage fitted to the pipeline's reference sphere") {
  const StageRegistry registry = StageRegistry::builtin();
  REQUIRE(registry.find("fit"));
  // target: an icosphere of radius 1.2 as a glTF-like triangle mesh
  const fixtures::VF ico = fixtures::icosphere(3, 1.2);
  const Mesh target = fixtures::mesh(ico, "sphere");
  const Progress progress;
  auto stage = registry.create("fit", parse_step("fit:levels=2", registry).options);
  CHECK(!stage->changes_connectivity());
  Mesh cage = one_mesh(gltf_cube(false));  // 24 vertices, 6 quads, normals, UVs
  CHECK(stage->needs_reference());
  CHECK_THROWS_WITH_AS(stage->run(cage, {.progress = &progress}),
                       doctest::Contains("fit needs a target"), InvalidArgument);
  // the pipeline refuses it before any work, unless a reference is provided
  PipelineSpec alone;
  alone.steps.push_back(parse_step("fit:levels=2", registry));
  CHECK_THROWS_WITH_AS(check_pipeline(alone, registry),
                       doctest::Contains("stage 1 'fit' needs a reference surface"),
                       InvalidArgument);
  Scene reference_scene;
  reference_scene.meshes.push_back(target);
  CHECK_NOTHROW(check_pipeline(alone, registry, {.reference = &reference_scene}));
  PipelineSpec after_subdivide;
  after_subdivide.steps.push_back(parse_step("subdivide:levels=1", registry));
  after_subdivide.steps.push_back(parse_step("fit:levels=2", registry));
  CHECK_NOTHROW(check_pipeline(after_subdivide, registry));
  const StageReport rep = stage->run(cage, {.progress = &progress, .reference = &target});
  double before = -1, after = -1;
  for (const auto& [name, value] : rep.metrics) {
    if (name == "rms_before") before = value;
    if (name == "rms_after") after = value;
  }
  REQUIRE(before > 0);
  CHECK(after < 0.1 * before);
  CHECK(after < 0.02 * 1.2);
  const Primitive& p = cage.primitives[0];
  CHECK(p.vertex_count() == 24);
  CHECK(p.face_count() == 6);
  const AttributeStream* pos = p.find("POSITION");
  const AttributeStream* nrm = p.find("NORMAL");
  REQUIRE(pos);
  REQUIRE(nrm);
  const Primitive original = gltf_cube(false);
  std::map<std::array<double, 3>, Eigen::Vector3d> moved;  // original corner -> fitted position
  for (std::size_t v = 0; v < 24; ++v) {
    const Eigen::Vector3d x(pos->at(v, 0), pos->at(v, 1), pos->at(v, 2));
    const Eigen::Vector3d n(nrm->at(v, 0), nrm->at(v, 1), nrm->at(v, 2));
    const auto* op = original.find("POSITION");
    const std::array<double, 3> key{op->at(v, 0), op->at(v, 1), op->at(v, 2)};
    // every copy of a welded corner moved to the same place
    if (const auto it = moved.find(key); it != moved.end())
      CHECK((it->second - x).norm() == 0.0);
    else
      moved.emplace(key, x);
    // nearly a scaled cube (the icosphere is not exactly cube-symmetric)
    for (int k = 0; k < 3; ++k) CHECK(x[k] * key[static_cast<std::size_t>(k)] > 1.0);
    CHECK(std::abs(std::abs(x.x()) - std::abs(x.y())) < 0.03 * std::abs(x.x()));
    CHECK(std::abs(n.norm() - 1.0) < 1e-12);
    CHECK(n.dot(x) > 0);  // recomputed face normals still point outwards
  }
  CHECK(moved.size() == 8);
  // output=surface: the limit surface of the fitted cage
  auto surface =
      registry.create("fit", parse_step("fit:levels=2,output=surface", registry).options);
  CHECK(surface->changes_connectivity());
  Mesh s = one_mesh(gltf_cube(false));
  surface->run(s, {.progress = &progress, .reference = &target});
  CHECK(s.primitives[0].face_count() == 2 * 6 * 16);
  const AttributeStream* sp = s.primitives[0].find("POSITION");
  for (std::size_t v = 0; v < sp->count(); ++v) {
    const double r = std::sqrt(sp->at(v, 0) * sp->at(v, 0) + sp->at(v, 1) * sp->at(v, 1) +
                               sp->at(v, 2) * sp->at(v, 2));
    CHECK(std::abs(r - 1.2) < 0.06 * 1.2);
  }
  CHECK_THROWS_AS(parse_step("fit:smoothness=0", registry), InvalidArgument);
  CHECK_THROWS_AS(parse_step("fit:output=mesh", registry), InvalidArgument);
  CHECK_THROWS_AS(
      registry.create("fit", parse_step("fit:target=/nonexistent/x.glb", registry).options),
      InputError);
}

TEST_CASE("the fit stage reads target=FILE once: a prepared pipeline runs without the file") {
  const StageRegistry registry = StageRegistry::builtin();
  const std::filesystem::path dir = fixtures::temp_dir("fit_target_once");
  const std::filesystem::path target = dir / "sphere.obj";
  const std::string target_name = target.string();
  Scene sphere;
  sphere.meshes.push_back(fixtures::mesh(fixtures::icosphere(3, 1.2), "sphere"));
  write_scene(sphere, target);
  PipelineSpec spec;
  spec.steps.push_back(parse_step("fit:levels=2,target=" + target.string(), registry));
  Scene cages;
  cages.meshes.push_back(one_mesh(gltf_cube(false), "a"));
  cages.meshes.push_back(one_mesh(gltf_cube(true), "b"));

  // the reference result: run_pipeline over the spec (creates the stage, reads the file)
  Scene expected = cages;
  const PipelineReport want = run_pipeline(expected, spec, registry, {.threads = 1});

  // prepare_pipeline reads and parses the target; the run must not open it again
  const PreparedPipeline prepared = prepare_pipeline(spec, registry);
  REQUIRE(prepared.stages.size() == 1);
  CHECK(prepared.stages[0]->name() == "fit");
  REQUIRE(std::filesystem::remove(target));
  // ... which a run from the spec would (it creates the stage again)
  Scene again = cages;
  CHECK_THROWS_WITH_AS(run_pipeline(again, spec, registry), doctest::Contains(target_name.c_str()),
                       InputError);
  CHECK(again.meshes[0].primitives[0].find("POSITION")->values ==
        cages.meshes[0].primitives[0].find("POSITION")->values);
  // the prepared stages give the same meshes and report, twice (also concurrently
  // over two meshes: the loaded target is shared read-only)
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    Scene got = cages;
    const PipelineReport rep = run_pipeline(got, prepared, {.threads = threads});
    REQUIRE(got.meshes.size() == 2);
    REQUIRE(rep.meshes.size() == 2);
    for (std::size_t m = 0; m < 2; ++m) {
      CHECK(rep.meshes[m].processed);
      for (std::size_t p = 0; p < got.meshes[m].primitives.size(); ++p)
        for (const char* attribute : {"POSITION", "NORMAL"})
          CHECK(got.meshes[m].primitives[p].find(attribute)->values ==
                expected.meshes[m].primitives[p].find(attribute)->values);
      REQUIRE(rep.meshes[m].stages.size() == 1);
      const StageReport& a = rep.meshes[m].stages[0];
      const StageReport& b = want.meshes[m].stages[0];
      CHECK(a.notes == b.notes);
      CHECK(a.warnings == b.warnings);
      REQUIRE(a.metrics.size() == b.metrics.size());
      for (std::size_t i = 0; i < a.metrics.size(); ++i) {
        CAPTURE(a.metrics[i].first);
        CHECK(a.metrics[i].first == b.metrics[i].first);
        if (a.metrics[i].first.find("seconds") == std::string::npos)
          CHECK(a.metrics[i].second == b.metrics[i].second);
      }
    }
  }
  const double rms_after = [&] {
    for (const auto& [name, value] : want.meshes[0].stages[0].metrics)
      if (name == "rms_after") return value;
    return -1.0;
  }();
  CHECK(rms_after > 0.0);
  CHECK(rms_after < 0.02 * 1.2);  // a real fit, not a pass-through

  // prepared for a reference the run does not give: the same refusal as check_pipeline
  PipelineSpec no_target;
  no_target.steps.push_back(parse_step("fit:levels=2", registry));
  const PreparedPipeline needs = prepare_pipeline(no_target, registry, {.reference = &sphere});
  Scene c = cages;
  CHECK_THROWS_WITH_AS(run_pipeline(c, needs),
                       doctest::Contains("stage 1 'fit' needs a reference surface"),
                       InvalidArgument);
  Scene reference_scene;
  reference_scene.meshes = {sphere.meshes[0], sphere.meshes[0]};
  CHECK_NOTHROW(run_pipeline(c, needs, {.reference = &reference_scene}));
  // a missing file fails in prepare_pipeline, naming it (before any input is read)
  CHECK_THROWS_WITH_AS(prepare_pipeline(spec, registry), doctest::Contains(target_name.c_str()),
                       InputError);
}

namespace {

// The unit cube as 6 OBJ quads (v lines 0..7 = the corners, 0-based), followed by `tags`.
std::string cube_obj(const std::string& tags, bool with_uvs = false) {
  std::string t;
  for (int i = 0; i < 8; ++i)
    t += "v " + std::to_string(i & 1) + " " + std::to_string((i >> 1) & 1) + " " +
         std::to_string((i >> 2) & 1) + "\n";
  const int f[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                       {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  if (with_uvs) t += "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n";
  for (int k = 0; k < 6; ++k) {
    if (with_uvs && k == 3) t += "usemtl second\n";
    t += "f";
    for (int j = 0; j < 4; ++j)
      t += " " + std::to_string(f[k][j] + 1) + (with_uvs ? "/" + std::to_string(j + 1) : "");
    t += "\n";
  }
  return t + tags;
}

}  // namespace

TEST_CASE("OBJ t crease / t corner tags become crease tags and are written back") {
  const auto dir = fixtures::temp_dir("obj_crease_tags");
  SUBCASE("one primitive, vertex i is v line i") {
    fixtures::write_text(dir / "tags.obj", cube_obj("t crease 2/1 0 1 10\n"
                                                    "t crease 4/2 1 3 3 2 2.5 0.5\n"
                                                    "t corner 1/1 7 4\n"
                                                    "t interpolateboundary 1/0 1\n"));
    const Scene s = read_scene(dir / "tags.obj");
    const CreaseTags tags = mesh_crease_tags(s.meshes[0]);
    REQUIRE(tags.edges.size() == 3);
    CHECK(tags.edges[0].a == 0);
    CHECK(tags.edges[0].b == 1);
    CHECK(tags.edges[0].sharpness == 10.0);
    CHECK(tags.edges[1].sharpness == 2.5);
    CHECK(tags.edges[2].a == 3);
    CHECK(tags.edges[2].b == 2);
    CHECK(tags.edges[2].sharpness == 0.5);
    REQUIRE(tags.corners.size() == 1);
    CHECK(tags.corners[0].vertex == 7);
    CHECK(tags.corners[0].sharpness == 4.0);
    bool warned = false;
    for (const auto& w : s.warnings)
      warned = warned || w.find("'t interpolateboundary'") != std::string::npos;
    CHECK(warned);
    // the subdivision honours them
    MeshCage mc = cage_from_mesh(s.meshes[0]);
    apply_crease_tags(mc, tags, tags.source);
    CHECK(mc.cage.creases.size() == 3);
    CHECK(mc.cage.corners.size() == 1);
    // written back unchanged by a round trip, one tag per edge
    write_scene(s, dir / "back.obj");
    const std::string text = fixtures::read_text(dir / "back.obj");
    CHECK(text.find("t crease 2/1 0 1 10\n") != std::string::npos);
    CHECK(text.find("t crease 2/1 1 3 2.5\n") != std::string::npos);
    CHECK(text.find("t crease 2/1 3 2 0.5\n") != std::string::npos);
    CHECK(text.find("t corner 1/1 7 4\n") != std::string::npos);
    const Scene again = read_scene(dir / "back.obj");
    CHECK(mesh_crease_tags(again.meshes[0]).edges.size() == 3);
  }
  SUBCASE("two materials and UVs: tags follow the v lines") {
    fixtures::write_text(dir / "uv.obj", cube_obj("t crease 2/1 2 3 inf_is_not_a_number\n", true));
    CHECK_THROWS_AS(read_scene(dir / "uv.obj"), InputError);
    fixtures::write_text(dir / "uv.obj", cube_obj("t crease 2/1 2 3 10\n", true));
    const Scene s = read_scene(dir / "uv.obj");
    REQUIRE(s.meshes[0].primitives.size() == 2);
    const CreaseTags tags = mesh_crease_tags(s.meshes[0]);
    REQUIRE(tags.edges.size() == 1);
    MeshCage mc = cage_from_mesh(s.meshes[0]);
    apply_crease_tags(mc, tags, tags.source);
    REQUIRE(mc.cage.creases.size() == 1);
    // the welded cage vertices of the tagged edge sit at the v lines' positions
    const auto& e = mc.cage.creases[0];
    CHECK((mc.cage.positions.row(e.v0) - Eigen::RowVector3d(0, 1, 0)).norm() == 0.0);
    CHECK((mc.cage.positions.row(e.v1) - Eigen::RowVector3d(1, 1, 0)).norm() == 0.0);
    write_scene(s, dir / "uv_back.obj");
    CHECK(fixtures::read_text(dir / "uv_back.obj").find("t crease 2/1 2 3 10\n") !=
          std::string::npos);
  }
  SUBCASE("bad tags: one-line InputError naming the file and line") {
    const std::pair<const char*, const char*> bad[] = {
        {"t crease 2/1 0 8 10\n", "names vertex 8 but the file has 8 vertices"},
        {"t crease 3/1 0 1 2 10\n", "pairs"},
        {"t crease 2/1 0 1 -1\n", "must be finite and >= 0"},
        {"t crease 2/2 0 1 1\n", "expects 2 sharpness values"},
        {"t crease 2/1 0 0 1\n", "to itself"},
        {"t crease x/1 0 1 1\n", "tag counts"},
        {"t corner 1/1 -3 1\n", "out of range"},
    };
    for (const auto& [tag, message] : bad) {
      CAPTURE(tag);
      fixtures::write_text(dir / "bad.obj", cube_obj(tag));
      try {
        (void)read_scene(dir / "bad.obj");
        FAIL("no error");
      } catch (const InputError& e) {
        const std::string what = e.what();
        CHECK(what.find("bad.obj") != std::string::npos);
        CHECK(what.find(":15") != std::string::npos);  // the tag's line
        CHECK(what.find(message) != std::string::npos);
        CHECK(what.find('\n') == std::string::npos);
      }
    }
    // an edge the faces do not have (a face diagonal) fails when it is applied
    fixtures::write_text(dir / "diag.obj", cube_obj("t crease 2/1 0 3 10\n"));
    const Scene s = read_scene(dir / "diag.obj");
    MeshCage mc = cage_from_mesh(s.meshes[0]);
    CHECK_THROWS_AS(apply_crease_tags(mc, mesh_crease_tags(s.meshes[0]), "diag.obj"), InputError);
  }
}

namespace {

// The bounding-box diagonal of a mesh's surface POSITIONs.
double surface_diagonal(const Mesh& m) {
  Eigen::AlignedBox3d box;
  for (const Primitive& p : m.primitives) {
    const AttributeStream* pos = p.find("POSITION");
    for (std::size_t v = 0; v < pos->count(); ++v)
      box.extend(Eigen::Vector3d(pos->at(v, 0), pos->at(v, 1), pos->at(v, 2)));
  }
  return box.diagonal().norm();
}

// A flat-shaded icosphere: three vertices of its own per face, the face normal.
Mesh flat_icosphere(int level) {
  const auto s = fixtures::icosphere(level);
  Primitive p;
  AttributeStream pos{.name = "POSITION", .components = 3};
  AttributeStream nrm{.name = "NORMAL", .components = 3};
  for (Eigen::Index f = 0; f < s.F.rows(); ++f) {
    const Eigen::Vector3d a = s.V.row(s.F(f, 0)), b = s.V.row(s.F(f, 1)), c = s.V.row(s.F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    for (const Eigen::Vector3d& q : {a, b, c}) {
      pos.values.insert(pos.values.end(), {q.x(), q.y(), q.z()});
      nrm.values.insert(nrm.values.end(), {n.x(), n.y(), n.z()});
      p.indices.push_back(static_cast<std::uint32_t>(p.indices.size()));
    }
  }
  p.attributes = {pos, nrm};
  Mesh m;
  m.name = "ico";
  m.primitives.push_back(std::move(p));
  return m;
}

}  // namespace

TEST_CASE("subdivide_mesh: the input's hard edges stay sharp creases") {
  SubdivideMeshOptions o;
  o.positions = SubdivisionPositions::interpolate;
  o.refinement.levels = 2;
  // a flat-shaded cube: its 12 edges have split normals at 90 degrees
  Mesh flat = fixtures::seamed_cube();
  const double cage = surface_diagonal(flat);
  const SubdivideMeshReport r = subdivide_mesh(flat, o);
  CHECK(r.hard_edge_creases == 12);
  CHECK(r.crease_edges == 12);
  CHECK(surface_diagonal(flat) == doctest::Approx(cage).epsilon(1e-9));
  CHECK(r.diagonal_growth == doctest::Approx(0.0).epsilon(1e-9));
  CHECK(r.warnings.empty());

  // hard_edge_angle 180: none; the cube rounds off outwards, and says so
  Mesh off = fixtures::seamed_cube();
  o.hard_edge_angle = 180.0;
  const SubdivideMeshReport r0 = subdivide_mesh(off, o);
  CHECK(r0.hard_edge_creases == 0);
  CHECK(r0.diagonal_growth > 0.05);
  CHECK(surface_diagonal(off) > 1.05 * cage);
  bool warned = false;
  for (const auto& w : r0.warnings) warned = warned || w.find("larger") != std::string::npos;
  CHECK(warned);

  // smooth normals (the cube's corners' directions): no hard edge
  Mesh smooth = fixtures::seamed_cube();
  {
    Primitive& p = smooth.primitives[0];
    AttributeStream* pos = p.find("POSITION");
    AttributeStream* nrm = p.find("NORMAL");
    for (std::size_t v = 0; v < pos->count(); ++v) {
      const Eigen::Vector3d n = (Eigen::Vector3d(pos->at(v, 0), pos->at(v, 1), pos->at(v, 2)) -
                                 Eigen::Vector3d::Constant(0.5))
                                    .normalized();
      for (int k = 0; k < 3; ++k) nrm->values[3 * v + static_cast<std::size_t>(k)] = n[k];
    }
  }
  o.hard_edge_angle = 30.0;
  CHECK(subdivide_mesh(smooth, o).hard_edge_creases == 0);

  // a flat-shaded icosphere: split normals everywhere, but its faces meet at
  // about 20 degrees: below 30 they round off, above 10 they are creases
  Mesh ico = flat_icosphere(1);
  MeshCage mc = cage_from_mesh(ico);
  CHECK(add_hard_edge_creases(mc, ico, 30.0) == 0);
  CHECK(add_hard_edge_creases(mc, ico, 10.0) == 120);  // all its edges
  CHECK(mc.cage.creases.size() == 120);
  CHECK(add_hard_edge_creases(mc, ico, 10.0) == 0);  // tagged edges are not added twice
}
