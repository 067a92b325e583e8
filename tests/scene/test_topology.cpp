// Topology analysis on generated meshes with known invariants.

#include <doctest/doctest.h>

#include <cmath>

#include "fairmesh/io/io.hpp"
#include "fairmesh/scene/topology.hpp"
#include "fairmesh/scene/weld.hpp"
#include "scene/topology_steps.hpp"
#include "scene_fixtures.hpp"

using namespace fairmesh;

namespace {

TopologyReport analyze(const Mesh& m) {
  return analyze_topology(weld(m));
}

fixtures::VF translated(fixtures::VF m, double dx) {
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) m.V(i, 0) += dx;
  return m;
}

fixtures::VF concat(const fixtures::VF& a, const fixtures::VF& b) {
  fixtures::VF c;
  c.V.resize(a.V.rows() + b.V.rows(), 3);
  c.V << a.V, b.V;
  c.F.resize(a.F.rows() + b.F.rows(), 3);
  c.F << a.F, (b.F.array() + static_cast<int>(a.V.rows())).matrix();
  return c;
}

}  // namespace

TEST_CASE("topology: closed sphere has genus 0") {
  const fixtures::VF s = fixtures::icosphere(3);
  const TopologyReport t = analyze(fixtures::mesh(s));
  CHECK(t.vertices == 642);
  CHECK(t.faces == 1280);
  CHECK(t.edges == 1920);
  CHECK(t.euler_characteristic == 2);
  CHECK(t.boundary_edges == 0);
  CHECK(t.boundary_loops == 0);
  CHECK(t.nonmanifold_edges == 0);
  CHECK(t.nonmanifold_vertices == 0);
  CHECK(t.orientation_conflicts == 0);
  CHECK(t.degenerate_faces == 0);
  CHECK(t.isolated_vertices == 0);
  REQUIRE(t.components.size() == 1);
  const ComponentTopology& c = t.components[0];
  CHECK(c.closed);
  CHECK(c.manifold);
  CHECK(c.orientable);
  CHECK(c.genus == 0);
  for (int k = 0; k < 3; ++k) {
    CHECK(t.bbox_min[static_cast<std::size_t>(k)] == doctest::Approx(-1.0));
    CHECK(t.bbox_max[static_cast<std::size_t>(k)] == doctest::Approx(1.0));
  }
}

TEST_CASE("topology: torus has genus 1") {
  const TopologyReport t = analyze(fixtures::mesh(fixtures::torus(2.0, 0.5, 24, 12)));
  CHECK(t.euler_characteristic == 0);
  REQUIRE(t.components.size() == 1);
  CHECK(t.components[0].closed);
  CHECK(t.components[0].genus == 1);
}

TEST_CASE("topology: an open disk has one boundary loop") {
  const fixtures::VF d = fixtures::disk(4, 16);
  const TopologyReport t = analyze(fixtures::mesh(d));
  CHECK(t.boundary_loops == 1);
  CHECK(t.boundary_edges == 16);
  CHECK(t.euler_characteristic == 1);
  REQUIRE(t.components.size() == 1);
  CHECK_FALSE(t.components[0].closed);
  CHECK(t.components[0].boundary_loops == 1);
  CHECK(t.components[0].genus == 0);
  // an annulus: remove the centre fan -> two loops, still genus 0
  fixtures::VF annulus = d;
  annulus.F = d.F.bottomRows(d.F.rows() - 16);
  const TopologyReport a = analyze(fixtures::mesh(annulus));
  CHECK(a.boundary_loops == 2);
  CHECK(a.isolated_vertices == 1);  // the centre vertex is kept
  CHECK(a.components[0].genus == 0);
}

TEST_CASE("topology: boundary loops around pinch vertices follow the face fans") {
  // 4 x 4 cells, cells (1,1) and (2,2) removed: they share grid vertex (2,2),
  // where each of the two remaining fans is one triangle bordered by both holes.
  // Split into one copy per fan, the holes form a single loop.
  fixtures::VF g = fixtures::grid(4, 4);
  std::vector<int> keep;
  for (Eigen::Index f = 0; f < g.F.rows(); ++f) {
    const int cell = static_cast<int>(f / 2), i = cell % 4, j = cell / 4;
    if (!((i == 1 && j == 1) || (i == 2 && j == 2))) keep.push_back(static_cast<int>(f));
  }
  fixtures::VF h = g;
  h.F.resize(static_cast<Eigen::Index>(keep.size()), 3);
  for (std::size_t f = 0; f < keep.size(); ++f)
    h.F.row(static_cast<Eigen::Index>(f)) = g.F.row(keep[f]);
  const TopologyReport t = analyze(fixtures::mesh(h));
  CHECK(t.boundary_loops == 2);  // the outline and the joined holes
  CHECK(t.boundary_edges == 16 + 8);
  CHECK(t.nonmanifold_vertices == 1);
  CHECK(t.components[0].genus == -1);

  // Two annuli in perpendicular planes that touch at one inner-border vertex
  // (stored twice, welded by position): each fan at the pinch is bordered by
  // one hole only, so all four borders stay separate loops.
  const fixtures::VF d = fixtures::disk(3, 12);
  fixtures::VF ann = d;
  ann.F = d.F.bottomRows(d.F.rows() - 12);  // drop the centre fan
  fixtures::VF other = ann;
  for (Eigen::Index i = 0; i < other.V.rows(); ++i)
    other.V.row(i) << 1.0 / 3.0, ann.V(i, 1), ann.V(i, 0) - 1.0 / 3.0;
  REQUIRE(ann.V(1, 0) == 1.0 / 3.0);  // inner ring vertex 0 lies on the shared point
  const TopologyReport two = analyze(fixtures::mesh(concat(ann, other)));
  CHECK(two.components.size() == 1);
  CHECK(two.nonmanifold_vertices == 1);
  CHECK(two.boundary_loops == 4);
  CHECK(two.isolated_vertices == 2);  // the two unused centre vertices
}

TEST_CASE("topology: two components are counted separately") {
  const fixtures::VF both =
      concat(fixtures::icosphere(2), translated(fixtures::torus(2.0, 0.5, 16, 8), 10.0));
  const TopologyReport t = analyze(fixtures::mesh(both));
  REQUIRE(t.components.size() == 2);
  CHECK(t.components[0].genus == 0);
  CHECK(t.components[1].genus == 1);
  CHECK(t.components[0].faces == 320);
  CHECK(t.components[1].faces == 256);
  CHECK(t.euler_characteristic == 2);
  CHECK(t.bbox_max[0] == doctest::Approx(12.5));
}

TEST_CASE("topology: edge lengths, degenerate faces, Moebius strip") {
  const TopologyReport g = analyze(fixtures::mesh(fixtures::grid(1, 1)));
  CHECK(g.edges == 5);
  CHECK(g.mean_edge_length == doctest::Approx((4.0 + std::sqrt(2.0)) / 5.0));

  // a zero-area (collinear) triangle next to a regular one
  const Mesh d = fixtures::raw_mesh({0, 0, 0, 1, 0, 0, 2, 0, 0, 1, 1, 0}, {0, 1, 3, 0, 2, 1});
  CHECK(analyze(d).degenerate_faces == 1);

  // Moebius strip: n quads around a twisted band
  const int n = 12;
  std::vector<double> pos;
  std::vector<std::uint32_t> idx;
  for (int i = 0; i < n; ++i) {
    const double u = 2 * M_PI * i / n;
    for (int s = -1; s <= 1; s += 2) {
      const double w = 0.3 * s;
      pos.insert(pos.end(), {(1 + w * std::cos(u / 2)) * std::cos(u),
                             (1 + w * std::cos(u / 2)) * std::sin(u), w * std::sin(u / 2)});
    }
  }
  for (int i = 0; i < n; ++i) {
    const auto a = static_cast<std::uint32_t>(2 * i), b = a + 1;
    std::uint32_t c = static_cast<std::uint32_t>(2 * ((i + 1) % n)), e = c + 1;
    if (i == n - 1) std::swap(c, e);  // the half twist
    idx.insert(idx.end(), {a, c, e, a, e, b});
  }
  const TopologyReport m = analyze(fixtures::raw_mesh(pos, idx));
  REQUIRE(m.components.size() == 1);
  CHECK_FALSE(m.components[0].orientable);
  CHECK(m.components[0].genus == -1);
  CHECK(m.boundary_loops == 1);  // a Moebius strip has one boundary curve
  CHECK(m.euler_characteristic == 0);
}

TEST_CASE("topology: bundled samples") {
  const std::string dir = std::string(FAIRMESH_SAMPLES_DIR) + "/data/meshes/";
  const TopologyReport joint = analyze(read_scene(dir + "joint.off").meshes[0]);
  REQUIRE(joint.components.size() == 1);
  CHECK(joint.components[0].genus == 2);
  const TopologyReport border = analyze(read_scene(dir + "mesh_with_border.off").meshes[0]);
  CHECK(border.boundary_loops == 1);
  const TopologyReport torus = analyze(read_scene(dir + "double-torus-example.off").meshes[0]);
  CHECK(torus.components[0].genus == 2);
  CHECK(torus.euler_characteristic == -2);
}

TEST_CASE("topology step: a triangle is degenerate when twice its area <= 1e-12 * longest edge^2") {
  const double a[3] = {0, 0, 0}, b[3] = {1, 0, 0}, c[3] = {0, 1, 0};
  CHECK_FALSE(detail::degenerate_triangle(a, b, c));
  // collinear: zero area
  const double m[3] = {0.5, 0, 0};
  CHECK(detail::degenerate_triangle(a, b, m));
  // a repeated corner
  CHECK(detail::degenerate_triangle(a, a, c));
  // a sliver of height h over an edge of length 1: twice the area is h, the longest
  // edge squared just above 1 — degenerate at h = 1e-13, not at h = 1e-11
  const double thin[3] = {0.5, 1e-13, 0}, less_thin[3] = {0.5, 1e-11, 0};
  CHECK(detail::degenerate_triangle(a, b, thin));
  CHECK_FALSE(detail::degenerate_triangle(a, b, less_thin));
  // the threshold scales with the size: the same shape 1e6 times larger
  const double A[3] = {0, 0, 0}, B[3] = {1e6, 0, 0}, T[3] = {5e5, 1e-7, 0}, L[3] = {5e5, 1e-5, 0};
  CHECK(detail::degenerate_triangle(A, B, T));
  CHECK_FALSE(detail::degenerate_triangle(A, B, L));
}
