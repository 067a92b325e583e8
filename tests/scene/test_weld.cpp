// Welding: seams, primitive borders, non-manifold input, degenerate and
// duplicate faces, tolerance, and writing positions back.

#include <doctest/doctest.h>

#include <cmath>

#include "fairmesh/core/error.hpp"
#include "fairmesh/scene/topology.hpp"
#include "fairmesh/scene/weld.hpp"
#include "scene_fixtures.hpp"

using namespace fairmesh;

namespace {

/// Every TriMesh face must sit exactly on the source corners it names.
void check_face_sources(const WeldedMesh& w, const Mesh& m) {
  REQUIRE(w.faces.size() == w.mesh.n_faces());
  for (const auto f : w.mesh.faces()) {
    const FaceSource& src = w.faces[static_cast<std::size_t>(f.idx())];
    const AttributeStream* pos = m.primitives[src.primitive].find("POSITION");
    int k = 0;
    // fv_range starts at the face's first corner as added
    for (const auto v : w.mesh.fv_range(f)) {
      const auto& p = w.mesh.point(v);
      for (int c = 0; c < 3; ++c) CHECK(p[c] == pos->at(src.corner[k], c));
      // the welded vertex is (a split copy of) the one the source vertex maps to
      CHECK(w.parent[static_cast<std::size_t>(v.idx())] ==
            w.vertex_map[src.primitive][src.corner[k]]);
      ++k;
    }
  }
}

void move_all(WeldedMesh& w, double dx, double scale) {
  for (auto v : w.mesh.vertices()) {
    auto p = w.mesh.point(v);
    w.mesh.set_point(v, TriMesh::Point(p[0] * scale + dx, p[1] * scale, p[2] * scale));
  }
}

}  // namespace

TEST_CASE("weld: a UV-seamed cube welds to 8 vertices and unwelds to its 24-vertex layout") {
  Mesh cube = fixtures::seamed_cube();
  const Primitive original = cube.primitives[0];
  WeldedMesh w = weld(cube);
  CHECK(w.stats.input_vertices == 24);
  CHECK(w.stats.welded_vertices == 8);
  CHECK(w.mesh.n_vertices() == 8);
  CHECK(w.mesh.n_faces() == 12);
  CHECK(w.stats.nonmanifold_splits == 0);
  CHECK(w.stats.degenerate_faces == 0);
  check_face_sources(w, cube);
  const TopologyReport t = analyze_topology(w);
  CHECK(t.boundary_edges == 0);
  REQUIRE(t.components.size() == 1);
  CHECK(t.components[0].genus == 0);

  // Unweld without moving: byte-identical.
  unweld_positions(w, cube);
  CHECK(cube.primitives[0].find("POSITION")->values == original.find("POSITION")->values);

  move_all(w, 0.25, 2.0);
  unweld_positions(w, cube);
  const Primitive& p = cube.primitives[0];
  CHECK(p.vertex_count() == 24);
  CHECK(p.indices == original.indices);
  CHECK(p.find("TEXCOORD_0")->values == original.find("TEXCOORD_0")->values);
  CHECK(p.find("NORMAL")->values == original.find("NORMAL")->values);
  for (std::size_t v = 0; v < 24; ++v)
    for (int c = 0; c < 3; ++c)
      CHECK(p.find("POSITION")->at(v, c) ==
            original.find("POSITION")->at(v, c) * 2.0 + (c == 0 ? 0.25 : 0.0));
}

TEST_CASE("weld: two primitives sharing a border weld crack-free and stay coincident") {
  // A 4 x 2 grid cut into a left and a right primitive, each with its own copy
  // of the middle column.
  const fixtures::VF g = fixtures::grid(4, 2);
  Mesh m;
  for (int half = 0; half < 2; ++half) {
    Primitive p;
    AttributeStream pos{.name = "POSITION", .components = 3};
    std::vector<int> local(static_cast<std::size_t>(g.V.rows()), -1);
    for (Eigen::Index f = 0; f < g.F.rows(); ++f) {
      double cx = 0;
      for (int k = 0; k < 3; ++k) cx += g.V(g.F(f, k), 0) / 3;
      if ((cx < 0.5) != (half == 0)) continue;
      for (int k = 0; k < 3; ++k) {
        const int v = g.F(f, k);
        if (local[static_cast<std::size_t>(v)] < 0) {
          local[static_cast<std::size_t>(v)] = static_cast<int>(pos.count());
          for (int c = 0; c < 3; ++c) pos.values.push_back(g.V(v, c));
        }
        p.indices.push_back(static_cast<std::uint32_t>(local[static_cast<std::size_t>(v)]));
      }
    }
    p.attributes.push_back(pos);
    m.primitives.push_back(p);
  }
  REQUIRE(m.primitives[0].vertex_count() == 9);
  REQUIRE(m.primitives[1].vertex_count() == 9);
  WeldedMesh w = weld(m);
  CHECK(w.mesh.n_vertices() == 15);
  CHECK(w.mesh.n_faces() == 16);
  check_face_sources(w, m);
  const TopologyReport t = analyze_topology(w);
  CHECK(t.components.size() == 1);
  CHECK(t.boundary_loops == 1);
  CHECK(t.boundary_edges == 12);  // the outline only: no crack along x = 0.5

  // move interior welded vertices in z and write back
  for (auto v : w.mesh.vertices()) {
    auto p = w.mesh.point(v);
    w.mesh.set_point(v, TriMesh::Point(p[0], p[1], std::sin(3 * p[0]) * std::cos(2 * p[1])));
  }
  unweld_positions(w, m);
  std::size_t shared = 0;
  for (std::size_t a = 0; a < 9; ++a)
    for (std::size_t b = 0; b < 9; ++b) {
      const AttributeStream& pa = *m.primitives[0].find("POSITION");
      const AttributeStream& pb = *m.primitives[1].find("POSITION");
      if (pa.at(a, 0) == 0.5 && pb.at(b, 0) == 0.5 && pa.at(a, 1) == pb.at(b, 1)) {
        ++shared;
        CHECK(pa.at(a, 2) == pb.at(b, 2));
        CHECK(pa.at(a, 2) == std::sin(1.5) * std::cos(2 * pa.at(a, 1)));
      }
    }
  CHECK(shared == 3);

  // across_primitives = false keeps the border open
  const WeldedMesh apart = weld(m, {.across_primitives = false});
  CHECK(apart.mesh.n_vertices() == 18);
  CHECK(analyze_topology(apart).components.size() == 2);
}

TEST_CASE("weld: three faces on an edge load without loss") {
  // edge a-b with faces towards c, d and e
  Mesh m = fixtures::raw_mesh({0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, -1, 0, 0.5, 0, 1},
                              {0, 1, 2, 1, 0, 3, 0, 1, 4});
  WeldedMesh w = weld(m);
  CHECK(w.mesh.n_faces() == 3);
  CHECK(w.stats.nonmanifold_splits >= 1);
  CHECK(w.parent.size() == w.mesh.n_vertices());
  check_face_sources(w, m);
  const TopologyReport t = analyze_topology(w);
  CHECK(t.vertices == 5);  // split copies are not counted
  CHECK(t.edges == 7);
  CHECK(t.nonmanifold_edges == 1);
  CHECK(t.nonmanifold_vertices == 2);
  CHECK(t.components.size() == 1);
  CHECK_FALSE(t.components[0].manifold);
  CHECK(t.components[0].genus == -1);

  // moving a split copy and its parent differently: unweld averages them
  const int copy = static_cast<int>(w.mesh.n_vertices()) - 1;
  const int root = w.parent[static_cast<std::size_t>(copy)];
  REQUIRE(root != copy);
  auto p = w.mesh.point(TriMesh::VertexHandle(root));
  w.mesh.set_point(TriMesh::VertexHandle(root), p + TriMesh::Point(0, 0, 0.2));
  w.mesh.set_point(TriMesh::VertexHandle(copy), p + TriMesh::Point(0, 0, 0.4));
  unweld_positions(w, m);
  CHECK(m.primitives[0].find("POSITION")->at(static_cast<std::size_t>(root), 2) ==
        doctest::Approx(p[2] + 0.3));
}

TEST_CASE("weld: two cones touching at their apex, and a bow-tie") {
  std::vector<double> pos = {0, 0, 0};
  std::vector<std::uint32_t> idx;
  const int n = 6;
  for (int cone = 0; cone < 2; ++cone) {
    const auto base = static_cast<std::uint32_t>(pos.size() / 3);
    for (int i = 0; i < n; ++i) {
      const double a = 2 * M_PI * i / n;
      pos.insert(pos.end(), {std::cos(a), std::sin(a), cone ? -1.0 : 1.0});
    }
    for (std::uint32_t i = 0; i < static_cast<std::uint32_t>(n); ++i) {
      const std::uint32_t a = base + i, b = base + (i + 1) % n;
      if (cone)
        idx.insert(idx.end(), {0, b, a});
      else
        idx.insert(idx.end(), {0, a, b});
    }
  }
  Mesh cones = fixtures::raw_mesh(pos, idx);
  WeldedMesh w = weld(cones);
  CHECK(w.mesh.n_faces() == 2 * n);
  CHECK(w.stats.nonmanifold_splits == 1);  // the apex, once: later faces reuse the copy
  check_face_sources(w, cones);
  TopologyReport t = analyze_topology(w);
  CHECK(t.nonmanifold_vertices == 1);
  CHECK(t.nonmanifold_edges == 0);
  CHECK(t.boundary_loops == 2);
  CHECK(t.components.size() == 1);  // connected through the shared apex

  Mesh bowtie =
      fixtures::raw_mesh({0, 0, 0, 1, 1, 0, 1, -1, 0, -1, 1, 0, -1, -1, 0}, {0, 2, 1, 0, 3, 4});
  w = weld(bowtie);
  CHECK(w.mesh.n_faces() == 2);
  CHECK(w.stats.nonmanifold_splits == 0);  // OpenMesh holds boundary pinch vertices
  t = analyze_topology(w);
  CHECK(t.nonmanifold_vertices == 1);
  CHECK(t.boundary_edges == 6);
}

TEST_CASE("weld: inconsistent orientation is repaired by flipping, and reported") {
  // two triangles sharing edge 0-1, both traversing it from 0 to 1
  Mesh m = fixtures::raw_mesh({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0}, {0, 1, 2, 0, 1, 3});
  WeldedMesh w = weld(m);
  CHECK(w.mesh.n_faces() == 2);
  CHECK(w.stats.flipped_faces == 1);
  CHECK(w.stats.nonmanifold_splits == 0);
  CHECK(w.faces[1].flipped);
  check_face_sources(w, m);
  const TopologyReport t = analyze_topology(w);
  CHECK(t.orientation_conflicts == 1);
  CHECK(t.nonmanifold_edges == 0);
  CHECK(t.components[0].orientable);
  CHECK_FALSE(t.components[0].consistently_oriented);
  CHECK(t.boundary_loops == 1);
}

TEST_CASE(
    "weld: degenerate and duplicate faces are dropped and counted, polygons fan-triangulated") {
  Mesh m =
      fixtures::raw_mesh({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 0 /* = vertex 0 */, 5, 5, 5},
                         {0, 1, 2, 0, 1, 2, 2, 1, 0, 0, 4, 1, 1, 1, 2});
  WeldedMesh w = weld(m);
  CHECK(w.stats.welded_vertices == 5);
  CHECK(w.stats.degenerate_faces == 2);  // 0-4-1 (4 welds to 0) and 1-1-2
  CHECK(w.stats.duplicate_faces == 2);   // the repeat and the reversed repeat
  CHECK(w.mesh.n_faces() == 1);
  CHECK(w.stats.isolated_vertices == 2);  // vertices 3 and 5
  CHECK(w.vertex_map[0][4] == 0);

  Mesh quad =
      fixtures::raw_mesh({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 2, 0.5, 0}, {0, 1, 2, 3, 1, 4, 2});
  quad.primitives[0].face_sizes = {4, 3};
  w = weld(quad);
  CHECK(w.mesh.n_faces() == 3);
  CHECK(w.stats.triangulated_polygons == 1);
  CHECK(w.stats.input_faces == 2);
  REQUIRE(w.faces.size() == 3);
  CHECK(w.faces[0].face == 0);
  CHECK(w.faces[0].fan == 0);
  CHECK(w.faces[1].face == 0);
  CHECK(w.faces[1].fan == 1);
  CHECK(w.faces[1].corner[1] == 2);
  CHECK(w.faces[2].face == 1);
  check_face_sources(w, quad);
}

TEST_CASE("weld: tolerance merges near-coincident vertices and keeps their offsets") {
  // two triangles whose shared edge differs by 1e-9 in one copy
  Mesh m = fixtures::raw_mesh({0, 0, 0, 1, 0, 0, 0, 1, 0, 1e-9, 0, 0, 1, 0, 0, 1, 1, 0},
                              {0, 1, 2, 3, 5, 4});
  CHECK(weld(m).mesh.n_vertices() == 5);
  WeldedMesh w = weld(m, {.tolerance = 1e-6});
  CHECK(w.mesh.n_vertices() == 4);
  CHECK(analyze_topology(w).boundary_loops == 1);
  move_all(w, 1.0, 1.0);
  unweld_positions(w, m);
  const AttributeStream& pos = *m.primitives[0].find("POSITION");
  CHECK(pos.at(0, 0) == 1.0);
  CHECK(pos.at(3, 0) == doctest::Approx(1.0 + 1e-9).epsilon(1e-15));
  CHECK(pos.at(3, 0) != pos.at(0, 0));  // the input's gap is neither closed nor widened
  CHECK_THROWS_AS(weld(m, {.tolerance = -1}), InvalidArgument);
}

TEST_CASE("weld: invalid input and primitives that are not processed") {
  Mesh nan = fixtures::raw_mesh({0, 0, 0, 1, 0, 0, 0, std::nan(""), 0}, {0, 1, 2});
  CHECK_THROWS_WITH_AS(weld(nan), "mesh 'raw' primitive 0: vertex 2 has a non-finite position",
                       InputError);
  Mesh oor = fixtures::raw_mesh({0, 0, 0, 1, 0, 0, 0, 1, 0}, {0, 1, 3});
  CHECK_THROWS_WITH_AS(
      weld(oor), "mesh 'raw' primitive 0: face 0: index 3 out of range (3 vertices)", InputError);

  Mesh m = fixtures::seamed_cube();
  Primitive points = m.primitives[0];
  points.mode = PrimitiveMode::points;
  points.indices.clear();
  m.primitives.push_back(points);
  WeldedMesh w = weld(m);
  CHECK(w.mesh.n_vertices() == 8);
  REQUIRE(w.vertex_map.size() == 2);
  CHECK(w.vertex_map[1] == std::vector<int>(24, -1));
  move_all(w, 1.0, 1.0);
  unweld_positions(w, m);
  CHECK(m.primitives[1].find("POSITION")->values == points.find("POSITION")->values);
  m.primitives[0].find("POSITION")->values.resize(3);
  CHECK_THROWS_AS(unweld_positions(w, m), InvalidArgument);
}

TEST_CASE("weld: a large sphere keeps its vertex order") {
  const fixtures::VF s = fixtures::icosphere(4);
  Mesh m = fixtures::mesh(s);
  const WeldedMesh w = weld(m);
  REQUIRE(w.mesh.n_vertices() == static_cast<std::size_t>(s.V.rows()));
  for (Eigen::Index i = 0; i < s.V.rows(); ++i)
    CHECK(w.vertex_map[0][static_cast<std::size_t>(i)] == i);
  check_face_sources(w, m);
}
