#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fixtures.hpp"

using namespace fairmesh;
using Eigen::Vector3d;

namespace {

Eigen::Matrix3d rotation_z(double degrees) {
  return Eigen::AngleAxisd(degrees * M_PI / 180.0, Vector3d::UnitZ()).toRotationMatrix();
}

}  // namespace

TEST_CASE("triangle quality: exact values") {
  const Vector3d a(0, 0, 0), b(1, 0, 0), c(0.5, std::sqrt(3.0) / 2, 0);
  CHECK(triangle_min_angle(a, b, c) == doctest::Approx(60.0));
  CHECK(triangle_max_angle(a, b, c) == doctest::Approx(60.0));
  CHECK(triangle_radius_ratio(a, b, c) == doctest::Approx(1.0));
  CHECK(triangle_area(a, b, c) == doctest::Approx(std::sqrt(3.0) / 4));

  // right isosceles: angles 45/45/90, radius ratio 2 (sqrt 2 - 1)
  const Vector3d r(0, 1, 0);
  CHECK(triangle_min_angle(a, b, r) == doctest::Approx(45.0));
  CHECK(triangle_max_angle(a, b, r) == doctest::Approx(90.0));
  CHECK(triangle_radius_ratio(a, b, r) == doctest::Approx(2.0 * (std::sqrt(2.0) - 1.0)));

  // scale and rigid-motion invariance
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Vector3d t(1e3, -2e3, 5e2);
  CHECK(triangle_radius_ratio(1e-4 * R * a + t, 1e-4 * R * b + t, 1e-4 * R * r + t) ==
        doctest::Approx(2.0 * (std::sqrt(2.0) - 1.0)).epsilon(1e-9));
  CHECK(triangle_min_angle(1e6 * a, 1e6 * b, 1e6 * r) == doctest::Approx(45.0));

  // degenerate: collinear and repeated corners
  CHECK(triangle_min_angle(a, b, Vector3d(2, 0, 0)) == doctest::Approx(0.0));
  CHECK(triangle_max_angle(a, Vector3d(2, 0, 0), b) == doctest::Approx(180.0));
  CHECK(triangle_radius_ratio(a, b, Vector3d(2, 0, 0)) == doctest::Approx(0.0));
  CHECK(triangle_min_angle(a, a, b) == 0.0);
  CHECK(triangle_radius_ratio(a, a, b) == 0.0);
  // 30-60-90
  CHECK(triangle_min_angle(a, Vector3d(std::sqrt(3.0), 0, 0), r) == doctest::Approx(30.0));
}

TEST_CASE("triangle quality summary of a grid and a sphere") {
  const TriMesh g = fixtures::grid(8, 8).mesh();
  const auto q = triangle_quality(g);
  CHECK(q.triangles == 128);
  CHECK(q.degenerate == 0);
  CHECK(q.min_angle_mean == doctest::Approx(45.0));
  CHECK(q.min_angle_min == doctest::Approx(45.0));
  CHECK(q.max_angle_max == doctest::Approx(90.0));
  CHECK(q.radius_ratio_mean == doctest::Approx(2.0 * (std::sqrt(2.0) - 1.0)));
  CHECK(q.share_below_20 == 0.0);
  CHECK(q.share_below_30 == 0.0);
  REQUIRE(q.min_angle_histogram.size() == 6);
  CHECK(q.min_angle_histogram[4] == 128);
  CHECK(std::accumulate(q.min_angle_histogram.begin(), q.min_angle_histogram.end(),
                        std::size_t{0}) == 128);

  // A 4 x 1 grid stretched to width 4, height 0.25: min angles atan(1/16) = 3.58 degrees.
  const auto s =
      triangle_quality(fixtures::grid(1, 1, 4.0, 0.25).mesh(), {.histogram_bin_degrees = 5.0});
  CHECK(s.min_angle_min == doctest::Approx(std::atan(1.0 / 16.0) * 180.0 / M_PI));
  CHECK(s.share_below_20 == 1.0);
  CHECK(s.min_angle_histogram.size() == 12);
  CHECK(s.min_angle_histogram[0] == 2);

  // Icosphere triangles are near-equilateral.
  const auto ico = triangle_quality(fixtures::icosphere(3).mesh());
  CHECK(ico.triangles == 1280);
  CHECK(ico.min_angle_min > 50.0);
  CHECK(ico.radius_ratio_min > 0.95);
  CHECK(ico.min_angle_histogram.back() == 1280);

  // per-face values agree with the summary
  const auto mins = face_min_angles(g);
  const auto rrs = face_radius_ratios(g);
  CHECK(mins.size() == g.n_faces());
  CHECK(mins[5] == doctest::Approx(45.0));
  CHECK(rrs[5] == doctest::Approx(2.0 * (std::sqrt(2.0) - 1.0)));

  CHECK_THROWS_AS(triangle_quality(g, {.histogram_bin_degrees = 0.0}), InvalidArgument);
  const auto empty = triangle_quality(TriMesh{});
  CHECK(empty.triangles == 0);
}

TEST_CASE("degenerate faces are counted") {
  // A fan whose last triangle is collinear (0-area, but a valid OpenMesh face).
  const TriMesh m = fixtures::make_mesh({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {2, 0, 0}},
                                        {{0, 1, 2}, {1, 3, 2}, {0, 3, 1}});
  const auto q = triangle_quality(m);
  CHECK(q.triangles == 3);
  CHECK(q.degenerate == 1);
  CHECK(q.min_angle_min == doctest::Approx(0.0));
  CHECK(q.radius_ratio_min == doctest::Approx(0.0));
  CHECK(q.max_angle_max == doctest::Approx(180.0));
}

TEST_CASE("measures: unit cube, grid, sphere volume convergence") {
  for (const int n : {1, 4}) {
    CAPTURE(n);
    const auto m = measure(fixtures::corner_cube(n).mesh());
    CHECK(m.closed);
    CHECK(m.boundary_edges == 0);
    CHECK(m.faces == static_cast<std::size_t>(12 * n * n));
    CHECK(m.vertices == static_cast<std::size_t>(6 * n * n + 2));
    CHECK(m.volume == doctest::Approx(1.0).epsilon(1e-14));
    CHECK(m.area == doctest::Approx(6.0).epsilon(1e-14));
    CHECK((m.area_centroid - Vector3d(0.5, 0.5, 0.5)).norm() < 1e-14);
    CHECK((m.volume_centroid - Vector3d(0.5, 0.5, 0.5)).norm() < 1e-14);
    CHECK(m.bbox_diagonal == doctest::Approx(std::sqrt(3.0)));
  }
  // cube(1): 12 unit edges + 6 face diagonals
  CHECK(measure(fixtures::corner_cube(1).mesh()).mean_edge_length ==
        doctest::Approx((12 + 6 * std::sqrt(2.0)) / 18));
  CHECK(mean_edge_length(fixtures::corner_cube(1).mesh()) ==
        doctest::Approx((12 + 6 * std::sqrt(2.0)) / 18));

  // volume and centroid follow a translation; reversed faces give negative volume
  const TriMesh moved =
      fixtures::translated(fixtures::corner_cube(2, 2.0), Vector3d(10, -3, 7)).mesh();
  const auto mm = measure(moved);
  CHECK(mm.volume == doctest::Approx(8.0));
  CHECK((mm.volume_centroid - Vector3d(11, -2, 8)).norm() < 1e-12);
  CHECK(measure(fixtures::reversed(moved)).volume == doctest::Approx(-8.0));

  const auto g = measure(fixtures::grid(5, 3, 2.0, 1.0).mesh());
  CHECK_FALSE(g.closed);
  CHECK(g.boundary_edges == 16);
  CHECK(g.area == doctest::Approx(2.0));
  CHECK((g.area_centroid - Vector3d(1.0, 0.5, 0.0)).norm() < 1e-14);

  // inscribed icospheres: volume converges to 4/3 pi r^3 from below, error ~ h^2
  const double r = 1.5, exact = 4.0 / 3.0 * M_PI * r * r * r;
  double previous_error = 1.0;
  for (int s = 1; s <= 5; ++s) {
    const auto m = measure(fixtures::icosphere(s, r, Vector3d(1, 2, 3)).mesh());
    const double rel = (exact - m.volume) / exact;
    CAPTURE(s);
    CHECK(rel > 0.0);
    CHECK(rel < previous_error / 3.5);  // each 1-to-4 split quarters h^2
    previous_error = rel;
    CHECK((m.volume_centroid - Vector3d(1, 2, 3)).norm() < 1e-12);
  }
  CHECK(previous_error < 1e-3);
  CHECK(measure(fixtures::torus(3.0, 1.0, 200, 100).mesh()).volume ==
        doctest::Approx(2 * M_PI * M_PI * 3.0).epsilon(2e-3));
}

TEST_CASE("same_connectivity and flipped triangles") {
  const TriMesh g = fixtures::grid(4, 4).mesh();
  CHECK(same_connectivity(g, g));
  CHECK_FALSE(same_connectivity(g, fixtures::grid(4, 5).mesh()));
  CHECK_FALSE(same_connectivity(g, fixtures::reversed(g)));

  // a rigid rotation flips nothing
  const auto none = flipped_triangles(g, fixtures::transformed(g, rotation_z(170)));
  CHECK(none.faces == 32);
  CHECK(none.flipped == 0);

  // mirroring the plane reverses every face
  Eigen::Matrix3d mirror = Eigen::Matrix3d::Identity();
  mirror(0, 0) = -1;
  CHECK(flipped_triangles(g, fixtures::transformed(g, mirror)).flipped == 32);

  // pushing interior vertex 6 (at (0.5, 0.25)) across its neighbours folds the faces around it
  TriMesh folded = g;
  const auto v = folded.vertex_handle(6);
  folded.set_point(v, folded.point(v) + TriMesh::Point(0.6, 0.0, 0.0));
  const auto f = flipped_triangles(g, folded);
  CHECK(f.flipped > 0);
  CHECK(f.flipped < 6);
  for (const int face : f.flipped_faces) {
    bool adjacent = false;
    for (const auto vh : g.fv_range(g.face_handle(face))) adjacent = adjacent || vh.idx() == 6;
    CHECK(adjacent);
  }
  // folds the change made are not input folds; turning the folded mesh back flips
  // the same faces, all of them folded against their neighbours in that reference
  CHECK(f.flipped_input_folds == 0);
  CHECK(none.flipped_input_folds == 0);
  const auto back = flipped_triangles(folded, g);
  CHECK(back.flipped == f.flipped);
  CHECK(back.flipped_input_folds == back.flipped);
  CHECK_THROWS_AS(flipped_triangles(g, fixtures::grid(3, 3).mesh()), InvalidArgument);
}

TEST_CASE("same-connectivity comparison: identity, translation, rotation") {
  const TriMesh cube = fixtures::corner_cube(3).mesh();
  const auto same = compare_same_connectivity(cube, cube);
  CHECK(same.normal_error_mean == 0.0);
  CHECK(same.normal_error_max == 0.0);
  CHECK(same.displacement_max == 0.0);
  CHECK(same.vertex_error == 0.0);
  CHECK(same.flips.flipped == 0);

  // a grid lifted by d along its normal: every error is exactly d
  const double d = 0.125;
  const TriMesh g = fixtures::grid(6, 6).mesh();
  const auto lifted = compare_same_connectivity(g, fixtures::translated(g, Vector3d(0, 0, d)));
  CHECK(lifted.normal_error_mean == doctest::Approx(0.0));
  CHECK(lifted.displacement_mean == doctest::Approx(d));
  CHECK(lifted.displacement_rms == doctest::Approx(d));
  CHECK(lifted.displacement_max == doctest::Approx(d));
  CHECK(lifted.vertex_error == doctest::Approx(d));
  CHECK(lifted.vertex_error_relative == doctest::Approx(d / std::sqrt(2.0)));

  // cube rotated by a about z: the 4 side faces (2/3 of the area) turn by a,
  // top and bottom by 0, so the area-weighted mean is 2a/3.
  const double a = 12.0;
  const auto rot = compare_same_connectivity(cube, fixtures::transformed(cube, rotation_z(a)));
  CHECK(rot.normal_error_mean == doctest::Approx(2.0 * a / 3.0));
  CHECK(rot.normal_error_max == doctest::Approx(a));
  // a corner at distance sqrt(2) from the axis moves by 2 sqrt(2) sin(a/2)
  CHECK(rot.displacement_max == doctest::Approx(2 * std::sqrt(2.0) * std::sin(a * M_PI / 360.0)));
  CHECK(rot.faces_compared == cube.n_faces());
  CHECK_THROWS_AS(compare_same_connectivity(cube, fixtures::corner_cube(2).mesh()),
                  InvalidArgument);
}

TEST_CASE("vertex error E_v against a different connectivity") {
  // a fine grid lifted by d measured against a coarse one: E_v = d
  const TriMesh coarse = fixtures::grid(2, 2).mesh();
  const TriMesh fine = fixtures::translated(fixtures::grid(9, 7), Vector3d(0, 0, 0.3)).mesh();
  const ClosestPointTree tree(coarse);
  CHECK(vertex_error(fine, tree) == doctest::Approx(0.3));
  // area weighting: on a sphere of radius 1.1 against the unit sphere, E_v ~ 0.1
  const ClosestPointTree unit(fixtures::icosphere(4).mesh());
  CHECK(vertex_error(fixtures::icosphere(2, 1.1).mesh(), unit) ==
        doctest::Approx(0.1).epsilon(0.01));
}

TEST_CASE("surface distance: Hausdorff of a translate equals the translation") {
  const TriMesh cube = fixtures::corner_cube(3).mesh();
  const Vector3d d(0.03, 0.02, 0.01);
  const TriMesh moved = fixtures::translated(cube, d);
  const auto r = surface_distance(cube, moved, {.random_samples = 5000, .seed = 3});
  CHECK(r.hausdorff == doctest::Approx(d.norm()).epsilon(1e-12));
  CHECK(r.a_to_b.max == doctest::Approx(d.norm()).epsilon(1e-12));
  CHECK(r.b_to_a.max == doctest::Approx(d.norm()).epsilon(1e-12));
  CHECK(r.diagonal == doctest::Approx(std::sqrt(3.0)));
  CHECK(r.hausdorff_relative == doctest::Approx(d.norm() / std::sqrt(3.0)));
  CHECK(r.mean < r.hausdorff);
  CHECK(r.mean > 0.0);
  CHECK(r.a_to_b.samples == 5000 + cube.n_vertices());
  // the worst point is a corner of A that B does not cover
  CHECK((r.a_to_b.max_at - Vector3d(0, 0, 0)).norm() < 1e-12);

  // a plane lifted along its normal: every sample is at distance d exactly
  const TriMesh g = fixtures::grid(5, 5).mesh();
  const auto p = surface_distance(g, fixtures::translated(g, Vector3d(0, 0, 0.2)),
                                  {.edge_midpoints = true, .face_centroids = true});
  CHECK(p.hausdorff == doctest::Approx(0.2));
  CHECK(p.mean == doctest::Approx(0.2));
  CHECK(p.rms == doctest::Approx(0.2));

  // identical surfaces, different connectivity: 0 up to rounding
  const auto same = surface_distance(fixtures::grid(3, 3).mesh(), fixtures::grid(7, 5).mesh());
  CHECK(same.hausdorff < 1e-15);

  // sampling is deterministic for a seed and the thread count does not matter
  const auto s1 = surface_distance(cube, moved, {.random_samples = 2000, .seed = 9, .threads = 1});
  const auto s2 = surface_distance(cube, moved, {.random_samples = 2000, .seed = 9, .threads = 2});
  CHECK(s1.mean == s2.mean);
  CHECK(s1.rms == s2.rms);
  CHECK_THROWS_AS(surface_distance(cube, TriMesh{}), InvalidArgument);
}

TEST_CASE("surface distance: mean distance between concentric spheres") {
  // Concentric spheres of radius 1 and 1.05: all distances are close to 0.05.
  const TriMesh a = fixtures::icosphere(4, 1.0).mesh(), b = fixtures::icosphere(4, 1.05).mesh();
  const auto r = surface_distance(a, b);
  CHECK(r.mean == doctest::Approx(0.05).epsilon(0.05));
  CHECK(r.rms == doctest::Approx(0.05).epsilon(0.05));
  CHECK(r.hausdorff == doctest::Approx(0.05).epsilon(0.05));
  CHECK(r.a_to_b.samples == a.n_vertices() + std::max<std::size_t>(10000, a.n_faces()));
}

TEST_CASE("dihedral angles of a cube's edges are 90 degrees") {
  const TriMesh cube = fixtures::corner_cube(3).mesh();
  std::vector<int> creases, flat;
  for (const auto eh : cube.edges()) {
    const auto h = cube.halfedge_handle(eh, 0);
    const auto n0 = cube.calc_face_normal(cube.face_handle(h));
    const auto n1 = cube.calc_face_normal(cube.opposite_face_handle(h));
    ((n0 | n1) < 0.5 ? creases : flat).push_back(eh.idx());
  }
  CHECK(creases.size() == 36);  // 12 crease lines of 3 edges
  for (const double a : dihedral_angles(cube, creases)) CHECK(a == doctest::Approx(90.0));
  for (const double a : dihedral_angles(cube, flat)) CHECK(a == doctest::Approx(180.0));
  // reversing the faces turns convex into concave edges
  const TriMesh inside_out = fixtures::reversed(cube);
  int concave = 0;
  for (const auto eh : inside_out.edges()) {
    const double a = dihedral_angle(inside_out, eh);
    if (a > 181.0) {
      CHECK(a == doctest::Approx(270.0));
      ++concave;
    } else {
      CHECK(a == doctest::Approx(180.0));
    }
  }
  CHECK(concave == 36);

  // by vertex pairs; a non-edge throws
  const std::vector<std::array<int, 2>> pairs = {
      {cube.from_vertex_handle(cube.halfedge_handle(cube.edge_handle(creases[0]), 0)).idx(),
       cube.to_vertex_handle(cube.halfedge_handle(cube.edge_handle(creases[0]), 0)).idx()}};
  CHECK(dihedral_angles(cube, pairs)[0] == doctest::Approx(90.0));
  const std::vector<std::array<int, 2>> not_edge = {{0, 0}};
  CHECK_THROWS_AS(dihedral_angles(cube, not_edge), InvalidArgument);
  const std::vector<int> bad = {-1};
  CHECK_THROWS_AS(dihedral_angles(cube, bad), InvalidArgument);

  // a regular icosahedron: 138.19 degrees (arccos(-sqrt(5)/3))
  const TriMesh ico = fixtures::icosphere(0).mesh();
  for (const auto eh : ico.edges())
    CHECK(dihedral_angle(ico, eh) ==
          doctest::Approx(std::acos(-std::sqrt(5.0) / 3.0) * 180 / M_PI));
  // boundary edges have none
  const TriMesh g = fixtures::grid(2, 2).mesh();
  int boundary = 0;
  for (const auto eh : g.edges())
    if (g.is_boundary(eh)) {
      CHECK(std::isnan(dihedral_angle(g, eh)));
      ++boundary;
    }
  CHECK(boundary == 8);
}

TEST_CASE("mean curvature of a sphere is 1/r") {
  for (const double r : {0.5, 2.0, 1000.0}) {
    CAPTURE(r);
    const TriMesh s = fixtures::icosphere(4, r, Vector3d(3, -1, 2)).mesh();
    const auto H = mean_curvature(s);
    double worst = 0.0;
    for (const double h : H) worst = std::max(worst, std::abs(h * r - 1.0));
    CHECK(worst < 0.01);
    const auto v = curvature_variation(s, H);
    CHECK(v.vertices == s.n_vertices());
    CHECK(v.mean * r == doctest::Approx(1.0).epsilon(1e-3));
    CHECK(v.std_dev * r < 0.005);
    // inside-out sphere: negative curvature
    const auto Hr = mean_curvature(fixtures::reversed(s));
    CHECK(Hr[0] * r == doctest::Approx(-H[0] * r));
  }
  // UV sphere (obtuse triangles near the equator band, skinny ones at the poles)
  const auto Huv = mean_curvature(fixtures::uv_sphere(40, 80, 2.0).mesh());
  double worst = 0.0;
  for (const double h : Huv) worst = std::max(worst, std::abs(h * 2.0 - 1.0));
  CHECK(worst < 0.02);

  // a torus: H = (R + 2 r cos v) / (2 r (R + r cos v)); outer equator (v = 0)
  const double R = 3.0, rr = 1.0;
  const TriMesh t = fixtures::torus(R, rr, 240, 80).mesh();
  const auto Ht = mean_curvature(t);
  CHECK(Ht[0] == doctest::Approx((R + 2 * rr) / (2 * rr * (R + rr))).epsilon(0.01));
  CHECK(Ht[40] == doctest::Approx((R - 2 * rr) / (2 * rr * (R - rr))).epsilon(0.01));  // v = pi

  // flat grid: 0 inside, NaN on the boundary
  const TriMesh g = fixtures::grid(4, 4).mesh();
  const auto Hg = mean_curvature(g);
  int interior = 0;
  for (const auto vh : g.vertices()) {
    const double h = Hg[static_cast<std::size_t>(vh.idx())];
    if (g.is_boundary(vh)) {
      CHECK(std::isnan(h));
    } else {
      CHECK(std::abs(h) < 1e-14);
      ++interior;
    }
  }
  CHECK(interior == 9);
  CHECK_THROWS_AS(mean_curvature(g, {.min_angle_degrees = 90.0}), InvalidArgument);
}

TEST_CASE("mean curvature ignores degenerate triangles") {
  // An icosphere with one extra vertex on an edge midpoint: splitting the two
  // faces around that edge creates no degenerate face, but collapsing the new
  // vertex onto a corner does; H stays finite everywhere.
  TriMesh s = fixtures::icosphere(3).mesh();
  const auto eh = s.edge_handle(10);
  const auto h = s.halfedge_handle(eh, 0);
  const auto a = s.from_vertex_handle(h), b = s.to_vertex_handle(h);
  const auto vm = s.add_vertex(s.point(a));  // exactly on a: zero-length edge
  s.split(eh, vm);
  const auto H = mean_curvature(s);
  for (const auto vh : s.vertices())
    if (vh != vm) {
      CHECK(std::isfinite(H[static_cast<std::size_t>(vh.idx())]));
    }
  CHECK(H[static_cast<std::size_t>(b.idx())] == doctest::Approx(1.0).epsilon(0.2));
  const auto q = triangle_quality(s);
  CHECK(q.degenerate == 2);
}

TEST_CASE("curvature variation: cube creases and a fair sphere") {
  const auto cube = curvature_variation(fixtures::corner_cube(4).mesh());
  CHECK(cube.normal_change_max == doctest::Approx(90.0));
  CHECK(cube.interior_edges == fixtures::corner_cube(4).mesh().n_edges());
  const auto sphere = curvature_variation(fixtures::icosphere(4).mesh());
  CHECK(sphere.normal_change_max < 5.0);
  CHECK(sphere.jump_max < 0.02);
  CHECK(sphere.jump_rms <= sphere.jump_max);
  CHECK(sphere.gradient_max > 0.0);
  // a noisier surface varies more
  TriMesh bumpy = fixtures::icosphere(4).mesh();
  for (const auto vh : bumpy.vertices())
    if (vh.idx() % 7 == 0) bumpy.set_point(vh, bumpy.point(vh) * 1.01);
  const auto b = curvature_variation(bumpy);
  CHECK(b.std_dev > 10 * sphere.std_dev);
  CHECK(b.jump_mean > 10 * sphere.jump_mean);
  const std::vector<double> wrong(3, 0.0);
  CHECK_THROWS_AS(curvature_variation(bumpy, wrong), InvalidArgument);
}

TEST_CASE("histogram: bins, ends, out-of-range and NaN values") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> v = {0.0, 0.49, 0.5, 0.99, 1.0, -0.1, 1.5, nan, 0.25};
  const Histogram h = histogram(v, 0.0, 1.0, 4);
  // bins of 0.25: 0 | 0.25, 0.49 | 0.5 | 0.99 and 1.0 (hi falls in the last bin)
  CHECK(h.counts == std::vector<std::size_t>{1, 2, 1, 2});
  CHECK(h.below == 1);
  CHECK(h.above == 1);
  CHECK(h.skipped == 1);
  CHECK(h.binned() == 6);
  CHECK(h.binned() + h.below + h.above + h.skipped == v.size());
  CHECK_THROWS_AS(histogram(v, 1.0, 1.0, 4), InvalidArgument);
  CHECK_THROWS_AS(histogram(v, 0.0, 1.0, 0), InvalidArgument);
  // the per-face angles of a sphere: every face binned once
  const TriMesh s = fixtures::icosphere(2).mesh();
  const Histogram a = histogram(face_min_angles(s), 0, 60, 30);
  CHECK(a.binned() == s.n_faces());
  CHECK(a.counts.size() == 30);
}

TEST_CASE("distance samples: the distribution behind one_sided_distance") {
  const TriMesh cube = fixtures::corner_cube(3).mesh();
  const TriMesh moved = fixtures::translated(cube, Vector3d(0.03, 0.02, 0.01));
  const ClosestPointTree tree(moved);
  const DistanceOptions o{.random_samples = 3000, .seed = 4, .edge_midpoints = true};
  const DistanceSamples s = distance_samples(cube, tree, o, 0);
  CHECK(s.deterministic == cube.n_vertices() + cube.n_edges());
  CHECK(s.size() == s.deterministic + 3000);
  CHECK(s.points.size() == 3 * s.size());
  const std::vector<double> d = s.averaged_distances();
  REQUIRE(d.size() == 3000);
  // the summary of the samples is exactly what one_sided_distance reports
  const OneSidedDistance r = one_sided_distance(cube, tree, o, 0);
  const OneSidedDistance from_samples = one_sided_distance(s);
  CHECK(from_samples.max == r.max);
  CHECK(from_samples.mean == r.mean);
  CHECK(from_samples.rms == r.rms);
  CHECK(std::accumulate(d.begin(), d.end(), 0.0) / 3000.0 == doctest::Approx(r.mean));
  // and both sides combine as surface_distance does
  const ClosestPointTree tree_a(cube);
  const SurfaceDistance two = surface_distance(
      one_sided_distance(s), one_sided_distance(distance_samples(moved, tree_a, o, 1)),
      bounding_box_diagonal(cube));
  const SurfaceDistance ref = surface_distance(cube, moved, o);
  CHECK(two.hausdorff == ref.hausdorff);
  CHECK(two.rms == ref.rms);
  CHECK(two.mean_relative == ref.mean_relative);
  // without random samples the averages run over the deterministic ones
  const DistanceSamples v = distance_samples(cube, tree, {.random_samples = 0});
  CHECK(v.averaged_distances().size() == cube.n_vertices());
}

TEST_CASE("one_sided_distance: the bounded samples change no number") {
  // A fine sphere against a coarse one: most centroids and edge midpoints lie
  // within their vertices' distance bound and are not queried; a coarse sphere
  // against a fine one: the maximum lies at a centroid, far from the vertices.
  // Either way the summary equals the one of every sample queried.
  const auto fine = fixtures::icosphere(4), coarse = fixtures::icosphere(1);
  const TriMesh fine_mesh = fine.mesh(),
                coarse_mesh = fixtures::translated(coarse, Vector3d(0.01, 0.0, 0.02)).mesh();
  const ClosestPointTree fine_tree(fine_mesh), coarse_tree(coarse_mesh);
  const DistanceOptions o{
      .random_samples = 2000, .seed = 7, .edge_midpoints = true, .face_centroids = true};
  for (const auto& [from, to] :
       {std::pair{&fine_mesh, &coarse_tree}, std::pair{&coarse_mesh, &fine_tree}}) {
    const OneSidedDistance all = one_sided_distance(distance_samples(*from, *to, o, 0));
    const OneSidedDistance r = one_sided_distance(*from, *to, o, 0);
    CHECK(r.max == all.max);
    CHECK(r.max_at == all.max_at);
    CHECK(r.mean == all.mean);
    CHECK(r.rms == all.rms);
    CHECK(r.samples == all.samples);
    // the same samples from arrays
    Positions V;
    Triangles F;
    fixtures::to_matrices(*from, V, F);
    const OneSidedDistance m = one_sided_distance(V, F, *to, o, 0);
    CHECK(m.max == all.max);
    CHECK(m.rms == all.rms);
  }
  // fine to coarse: the largest distance is that of the coarse chords' sag
  const OneSidedDistance sag = one_sided_distance(fine_mesh, coarse_tree, o, 0);
  CHECK(sag.max > 0.05);
  CHECK(sag.max < 0.3);
}

TEST_CASE("face normal errors: the distribution behind the normal error") {
  const TriMesh cube = fixtures::corner_cube(3).mesh();
  const double a = 12.0;
  const TriMesh rotated = fixtures::transformed(cube, rotation_z(a));
  const std::vector<double> e = face_normal_errors(cube, rotated);
  REQUIRE(e.size() == cube.n_faces());
  std::size_t turned = 0, still = 0;
  for (const double x : e) {
    if (std::abs(x - a) < 1e-9) ++turned;
    if (std::abs(x) < 1e-9) ++still;
  }
  CHECK(turned == 2 * cube.n_faces() / 3);      // the four sides turn by a
  CHECK(still == cube.n_faces() / 3);           // top and bottom keep their normal
  const Histogram h = histogram(e, 0, 25, 10);  // 12 degrees mid-bin 4
  CHECK(h.counts[4] == turned);
  CHECK(h.counts[0] == still);
  CHECK(*std::max_element(e.begin(), e.end()) ==
        doctest::Approx(compare_same_connectivity(cube, rotated).normal_error_max));
  CHECK_THROWS_AS(face_normal_errors(cube, fixtures::corner_cube(2).mesh()), InvalidArgument);
}
