#include <doctest/doctest.h>

#include <cstring>
#include <limits>

#include "fairmesh/core/error.hpp"
#include "fairmesh/core/random.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fixtures.hpp"

using namespace fairmesh;
using Eigen::Vector3d;

namespace {

Vector3d random_point(Random& rng, const Eigen::AlignedBox3d& box, double margin) {
  const Vector3d lo = box.min().array() - margin, hi = box.max().array() + margin;
  return {rng.uniform(lo.x(), hi.x()), rng.uniform(lo.y(), hi.y()), rng.uniform(lo.z(), hi.z())};
}

// Brute force over all faces with the same triangle kernel.
ClosestPoint brute_force(const Positions& V, const Triangles& F, const Vector3d& p) {
  ClosestPoint best;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    ClosestPoint c = closest_point_on_triangle(
        p, V.row(F(f, 0)).transpose(), V.row(F(f, 1)).transpose(), V.row(F(f, 2)).transpose());
    if (c.squared_distance < best.squared_distance) {
      best = c;
      best.face = static_cast<int>(f);
    }
  }
  return best;
}

// Checks a tree result against brute force and for internal consistency.
void check_against_brute_force(const ClosestPointTree& tree, const Positions& V, const Triangles& F,
                               const Vector3d& p, double scale) {
  const ClosestPoint t = tree.closest(p);
  const ClosestPoint b = brute_force(V, F, p);
  REQUIRE(t.found());
  CHECK(t.squared_distance ==
        doctest::Approx(b.squared_distance).epsilon(1e-12).scale(scale * scale * 1e-12));
  CHECK((t.point - p).squaredNorm() ==
        doctest::Approx(t.squared_distance).scale(scale * scale * 1e-12));
  // The point is the barycentric combination of the face's corners.
  const auto fv = tree.face_vertices(t.face);
  const Vector3d q = t.barycentric[0] * V.row(fv[0]).transpose() +
                     t.barycentric[1] * V.row(fv[1]).transpose() +
                     t.barycentric[2] * V.row(fv[2]).transpose();
  CHECK((q - t.point).norm() <= 1e-9 * scale);
  CHECK(t.barycentric.sum() == doctest::Approx(1.0));
  CHECK(t.barycentric.minCoeff() >= -1e-12);
}

}  // namespace

TEST_CASE("closest_point_on_triangle: regions and exact values") {
  const Vector3d a(0, 0, 0), b(2, 0, 0), c(0, 2, 0);
  SUBCASE("above the interior projects orthogonally") {
    const auto r = closest_point_on_triangle(Vector3d(0.5, 0.5, 3.0), a, b, c);
    CHECK(r.squared_distance == doctest::Approx(9.0));
    CHECK((r.point - Vector3d(0.5, 0.5, 0)).norm() < 1e-15);
    CHECK(r.barycentric[0] == doctest::Approx(0.5));
    CHECK(r.barycentric[1] == doctest::Approx(0.25));
    CHECK(r.barycentric[2] == doctest::Approx(0.25));
  }
  SUBCASE("vertex region") {
    const auto r = closest_point_on_triangle(Vector3d(-1, -1, 1), a, b, c);
    CHECK(r.squared_distance == doctest::Approx(3.0));
    CHECK(r.point == a);
    CHECK(r.barycentric == Vector3d(1, 0, 0));
    const auto rb = closest_point_on_triangle(Vector3d(3, -1, 0), a, b, c);
    CHECK(rb.point == b);
    CHECK(rb.barycentric == Vector3d(0, 1, 0));
  }
  SUBCASE("edge regions") {
    const auto r = closest_point_on_triangle(Vector3d(1, -2, 0), a, b, c);
    CHECK(r.squared_distance == doctest::Approx(4.0));
    CHECK((r.point - Vector3d(1, 0, 0)).norm() < 1e-15);
    const auto h = closest_point_on_triangle(Vector3d(2, 2, 0), a, b, c);  // hypotenuse
    CHECK(h.squared_distance == doctest::Approx(2.0));
    CHECK((h.point - Vector3d(1, 1, 0)).norm() < 1e-15);
    CHECK(h.barycentric[0] == doctest::Approx(0.0));
  }
  SUBCASE("degenerate triangles behave as segments and points") {
    // collinear corners
    const auto r = closest_point_on_triangle(Vector3d(1, 1, 0), a, b, Vector3d(1, 0, 0));
    CHECK(r.squared_distance == doctest::Approx(1.0));
    CHECK((r.point - Vector3d(1, 0, 0)).norm() < 1e-15);
    // all corners equal
    const Vector3d q(1, 2, 3);
    const auto s = closest_point_on_triangle(Vector3d(1, 2, 5), q, q, q);
    CHECK(s.squared_distance == doctest::Approx(4.0));
    CHECK(s.point == q);
    // two equal corners
    const auto e = closest_point_on_triangle(Vector3d(5, 1, 0), a, a, b);
    CHECK(e.squared_distance == doctest::Approx(10.0));
    CHECK(e.point == b);
  }
}

TEST_CASE("closest_point_on_triangle: optimal against dense sampling of random triangles") {
  Random rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    Vector3d t[3];
    for (auto& x : t) x = Vector3d(rng.normal(), rng.normal(), rng.normal());
    if (trial % 10 == 0) t[2] = t[0] + 0.3 * (t[1] - t[0]) + Vector3d(0, 0, 1e-13);  // sliver
    const Vector3d p(2 * rng.normal(), 2 * rng.normal(), 2 * rng.normal());
    const auto r = closest_point_on_triangle(p, t[0], t[1], t[2]);
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i < 2000; ++i) {
      double u = rng.uniform(), v = rng.uniform();
      if (u + v > 1) u = 1 - u, v = 1 - v;
      const Vector3d s = (1 - u - v) * t[0] + u * t[1] + v * t[2];
      best = std::min(best, (s - p).squaredNorm());
    }
    CHECK(r.squared_distance <= best * (1 + 1e-12) + 1e-20);
    // the point lies on the triangle
    const Vector3d q = r.barycentric[0] * t[0] + r.barycentric[1] * t[1] + r.barycentric[2] * t[2];
    CHECK((q - r.point).norm() < 1e-7);
  }
}

TEST_CASE("ClosestPointTree equals brute force on random queries") {
  std::vector<std::pair<const char*, TriMesh>> meshes;
  meshes.emplace_back("icosphere", fixtures::icosphere(3, 2.0).mesh());
  meshes.emplace_back("cube", fixtures::corner_cube(5).mesh());
  meshes.emplace_back("torus", fixtures::torus(3.0, 1.0, 24, 12).mesh());
  meshes.emplace_back("grid", fixtures::grid(17, 9, 3.0, 1.0).mesh());
  meshes.emplace_back(
      "uv sphere far from origin",
      fixtures::translated(fixtures::uv_sphere(12, 20), Vector3d(1e5, -2e5, 3e5)).mesh());
  for (const auto& [name, mesh] : meshes) {
    CAPTURE(name);
    Positions V;
    Triangles F;
    fixtures::to_matrices(mesh, V, F);
    for (const int leaf : {1, 4, 13}) {
      const ClosestPointTree tree(V, F, {.max_leaf_size = leaf});
      CHECK(tree.triangle_count() == static_cast<std::size_t>(F.rows()));
      const auto box = tree.bounds();
      const double scale = box.diagonal().norm();
      Random rng(3);
      for (int q = 0; q < 300; ++q) {
        Vector3d p = random_point(rng, box, 0.3 * scale);
        if (q % 3 == 0) {  // near the surface
          const int v = static_cast<int>(rng.below(static_cast<std::uint64_t>(V.rows())));
          p = V.row(v).transpose() +
              0.01 * scale * Vector3d(rng.normal(), rng.normal(), rng.normal());
        }
        check_against_brute_force(tree, V, F, p, scale);
      }
      // A vertex is its own closest point.
      const auto r = tree.closest(V.row(0).transpose());
      CHECK(r.squared_distance == 0.0);
    }
  }
}

TEST_CASE("ClosestPointTree on a soup with degenerate and coincident triangles") {
  Random rng(5);
  std::vector<Vector3d> pts;
  std::vector<std::array<int, 3>> faces;
  auto add = [&](const Vector3d& a, const Vector3d& b, const Vector3d& c) {
    const int i = static_cast<int>(pts.size());
    pts.insert(pts.end(), {a, b, c});
    faces.push_back({i, i + 1, i + 2});
  };
  for (int i = 0; i < 400; ++i) {
    const Vector3d a(rng.normal(), rng.normal(), rng.normal());
    const Vector3d d1(rng.normal(), rng.normal(), rng.normal());
    const Vector3d d2(rng.normal(), rng.normal(), rng.normal());
    switch (i % 5) {
      case 0:
        add(a, a + 0.3 * d1, a + 0.3 * d2);
        break;  // ordinary
      case 1:
        add(a, a + d1, a + 0.5 * d1);
        break;  // collinear
      case 2:
        add(a, a, a);
        break;  // a point
      case 3:
        add(a, a, a + d1);
        break;  // repeated corner
      case 4:
        add(a, a + d1, a + d1 + 1e-14 * d2);
        break;  // needle
    }
  }
  // many copies of one triangle: identical centroids force median splits
  for (int i = 0; i < 64; ++i) add(Vector3d(5, 5, 5), Vector3d(6, 5, 5), Vector3d(5, 6, 5));
  Eigen::MatrixXd V(static_cast<Eigen::Index>(pts.size()), 3);
  for (std::size_t i = 0; i < pts.size(); ++i)
    V.row(static_cast<Eigen::Index>(i)) = pts[i].transpose();
  Eigen::MatrixXi F(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t i = 0; i < faces.size(); ++i)
    F.row(static_cast<Eigen::Index>(i)) << faces[i][0], faces[i][1], faces[i][2];
  const ClosestPointTree tree(V, F);
  const double scale = tree.bounds().diagonal().norm();
  for (int q = 0; q < 500; ++q)
    check_against_brute_force(tree, V, F, random_point(rng, tree.bounds(), 1.0), scale);
}

TEST_CASE("ClosestPointTree batched queries: identical for any thread count") {
  const TriMesh mesh = fixtures::torus(2.0, 0.7, 64, 32).mesh();
  const ClosestPointTree tree(mesh);
  Random rng(9);
  Positions P(20000, 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i)
    P.row(i) = random_point(rng, tree.bounds(), 1.0).transpose();
  const auto r1 = tree.closest_batch(P, {.threads = 1});
  for (const int threads : {2, 3, 7}) {
    const auto rn = tree.closest_batch(P, {.threads = threads});
    REQUIRE(rn.size() == r1.size());
    bool identical = true;
    for (std::size_t i = 0; i < r1.size(); ++i)
      identical =
          identical && rn[i].face == r1[i].face &&
          std::memcmp(&rn[i].squared_distance, &r1[i].squared_distance, sizeof(double)) == 0 &&
          rn[i].point == r1[i].point && rn[i].barycentric == r1[i].barycentric;
    CHECK(identical);
  }
  // the single-point query gives the same answers
  for (Eigen::Index i = 0; i < 100; ++i) {
    const auto s = tree.closest(Vector3d(P.row(i).transpose()));
    CHECK(s.face == r1[static_cast<std::size_t>(i)].face);
    CHECK(s.squared_distance == r1[static_cast<std::size_t>(i)].squared_distance);
  }
  // interleaved raw points (TriMesh storage) give the same answers
  std::vector<ClosestPoint> raw(static_cast<std::size_t>(mesh.n_vertices()));
  tree.closest_batch(mesh.points()[0].data(), mesh.n_vertices(), raw.data(), {.threads = 2});
  for (const auto& r : raw) CHECK(r.squared_distance == 0.0);
}

TEST_CASE("ClosestPointTree: the parallel build gives the serial build's tree") {
  // 81920 triangles: above the size from which subtrees are built in parallel
  const TriMesh mesh = fixtures::icosphere(6).mesh();
  const ClosestPointTree serial(mesh, {.threads = 1});
  Random rng(3);
  Positions P(5000, 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i)
    P.row(i) = random_point(rng, serial.bounds(), 0.2).transpose();
  const auto r1 = serial.closest_batch(P, {.threads = 1});
  for (const int threads : {2, 3}) {
    const ClosestPointTree parallel(mesh, {.threads = threads});
    CHECK(parallel.node_count() == serial.node_count());
    CHECK(parallel.depth() == serial.depth());
    const auto rn = parallel.closest_batch(P, {.threads = 1});
    bool identical = true;
    for (std::size_t i = 0; i < r1.size(); ++i)
      identical = identical && rn[i].face == r1[i].face &&
                  rn[i].squared_distance == r1[i].squared_distance &&
                  rn[i].barycentric == r1[i].barycentric;
    CHECK(identical);
  }
  CHECK_THROWS_AS(ClosestPointTree(mesh, {.threads = -1}), InvalidArgument);
}

TEST_CASE("ClosestPointTree: bounded search, TriMesh faces and deleted faces") {
  TriMesh mesh = fixtures::grid(4, 4).mesh();  // [0,1]^2, z = 0
  const ClosestPointTree full(mesh);
  CHECK(full.face_index_count() == mesh.n_faces());
  const auto far = full.closest(Vector3d(0.5, 0.5, 2.0), 1.0);
  CHECK_FALSE(far.found());
  CHECK(std::isinf(far.squared_distance));
  const auto near = full.closest(Vector3d(0.5, 0.5, 0.75), 1.0);
  REQUIRE(near.found());
  CHECK(near.distance() == doctest::Approx(0.75));
  // exactly at the bound is found
  CHECK(full.closest(Vector3d(0.5, 0.5, 1.0), 1.0).found());
  // barycentric interpolation of vertex positions reproduces the point
  const auto fv = full.face_vertices(near.face);
  Vector3d q = Vector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    const auto& p = mesh.point(mesh.vertex_handle(fv[static_cast<std::size_t>(k)]));
    q += near.barycentric[k] * Vector3d(p[0], p[1], p[2]);
  }
  CHECK((q - near.point).norm() < 1e-15);
  const auto nan_query = full.closest(Vector3d(NAN, 0, 0));
  CHECK_FALSE(nan_query.found());
  CHECK(std::isinf(nan_query.squared_distance));

  // Delete the faces around the grid's corner (0,0): their indices never appear.
  // (0.02, 0.01) lies in the corner triangle below the quad's diagonal y = x
  const auto corner_face = full.closest(Vector3d(0.02, 0.01, 0.0)).face;
  mesh.delete_face(mesh.face_handle(corner_face), false);
  const ClosestPointTree pruned(mesh);
  CHECK(pruned.triangle_count() == mesh.n_faces() - 1);
  const auto r = pruned.closest(Vector3d(0.02, 0.01, 0.0));
  CHECK(r.face != corner_face);
  CHECK(r.distance() == doctest::Approx(0.01 / std::sqrt(2.0)));
  CHECK(pruned.face_vertices(corner_face) == std::array<int, 3>{-1, -1, -1});
}

TEST_CASE("ClosestPointTree: invalid input throws InvalidArgument") {
  Eigen::MatrixXd V(3, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  Eigen::MatrixXi F(1, 3);
  F << 0, 1, 2;
  CHECK_NOTHROW(ClosestPointTree(V, F));
  CHECK_THROWS_AS(ClosestPointTree(V, Eigen::MatrixXi(0, 3)), InvalidArgument);
  Eigen::MatrixXi bad = F;
  bad(0, 2) = 3;
  CHECK_THROWS_AS(ClosestPointTree(V, bad), InvalidArgument);
  bad(0, 2) = -1;
  CHECK_THROWS_AS(ClosestPointTree(V, bad), InvalidArgument);
  Eigen::MatrixXd nan = V;
  nan(1, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(ClosestPointTree(nan, F), InvalidArgument);
  CHECK_THROWS_AS(ClosestPointTree(V, F, {.max_leaf_size = 0}), InvalidArgument);
  CHECK_THROWS_AS(ClosestPointTree(TriMesh{}), InvalidArgument);
  const ClosestPointTree tree(V, F);
  CHECK_THROWS_AS((void)tree.closest(Vector3d(0, 0, 0), -1.0), InvalidArgument);
  CHECK_THROWS_AS((void)tree.closest_batch(Eigen::MatrixXd(2, 3), {.threads = -1}),
                  InvalidArgument);
}
