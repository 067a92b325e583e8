// Tests of fair_subdivision.hpp: the global least-squares modes on subdivision
// connectivity.

#include <doctest/doctest.h>

#include <cmath>

#include "fairmesh/algorithms/fair_subdivision.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/eval/baselines_subdivision.hpp"
#include "fairmesh/geometry/metrics.hpp"

using namespace fairmesh;

namespace {

Cage cube_cage() {
  Cage c;
  c.name = "cube";
  c.positions.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    c.positions.row(i) << (i & 1 ? 1 : -1), (i & 2 ? 1 : -1), (i & 4 ? 1 : -1);
  c.face_sizes = {4, 4, 4, 4, 4, 4};
  c.face_indices = {0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5};
  return c;
}

Cage octahedron() {
  Cage c;
  c.name = "octahedron";
  c.positions.resize(6, 3);
  c.positions << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  c.face_sizes.assign(8, 3);
  c.face_indices = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  return c;
}

Cage grid(int n) {
  Cage c;
  c.positions.resize((n + 1) * (n + 1), 3);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i)
      c.positions.row(j * (n + 1) + i) << i + 0.3 * std::sin(1.7 * i + 0.4 * j),
          j + 0.25 * std::cos(0.9 * i * j + j), 0.0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const auto v = static_cast<std::uint32_t>(j * (n + 1) + i),
                 w = static_cast<std::uint32_t>(n + 1);
      c.face_sizes.push_back(4);
      c.face_indices.insert(c.face_indices.end(), {v, v + 1, v + 1 + w, v + w});
    }
  return c;
}

// sum_i |L_i X|^2 with the uniform Laplacian of a triangle mesh
double umbrella_energy(const Positions& X, const std::vector<std::uint32_t>& tris) {
  std::vector<std::array<int, 2>> edges;
  for (std::size_t t = 0; t < tris.size(); t += 3)
    for (int k = 0; k < 3; ++k) {
      int a = static_cast<int>(tris[t + static_cast<std::size_t>(k)]),
          b = static_cast<int>(tris[t + static_cast<std::size_t>((k + 1) % 3)]);
      edges.push_back({std::min(a, b), std::max(a, b)});
    }
  const SparseMatrix L = uniform_laplacian(static_cast<int>(X.rows()), edges);
  return (L * X).squaredNorm();
}

// An n-sided prism: two n-gon caps and n quads (valence-3 vertices, n-gon face points).
Cage prism(std::uint32_t n, double height) {
  Cage c;
  c.name = std::to_string(n) + "-prism";
  c.positions.resize(2 * n, 3);
  for (std::uint32_t i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * i / n;
    // slightly irregular caps, so that no symmetry hides anisotropy
    const double rad = 1.0 + 0.15 * std::sin(3.0 * a + 0.5);
    c.positions.row(i) << rad * std::cos(a), rad * std::sin(a), -0.5 * height;
    c.positions.row(n + i) << rad * std::cos(a), rad * std::sin(a), 0.5 * height;
  }
  c.face_sizes.push_back(n);
  for (std::uint32_t i = 0; i < n; ++i) c.face_indices.push_back(n - 1 - i);  // bottom, outward
  c.face_sizes.push_back(n);
  for (std::uint32_t i = 0; i < n; ++i) c.face_indices.push_back(n + i);
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t j = (i + 1) % n;
    c.face_sizes.push_back(4);
    c.face_indices.insert(c.face_indices.end(), {i, j, n + j, n + i});
  }
  return c;
}

Cage fan_triangulated(const Cage& c) {
  Cage t;
  t.name = c.name;
  t.positions = c.positions;
  std::size_t k = 0;
  for (std::uint32_t n : c.face_sizes) {
    for (std::uint32_t i = 1; i + 1 < n; ++i) {
      t.face_sizes.push_back(3);
      t.face_indices.insert(t.face_indices.end(),
                            {c.face_indices[k], c.face_indices[k + i], c.face_indices[k + i + 1]});
    }
    k += n;
  }
  return t;
}

CurvatureVariation variation(const Positions& X, const std::vector<std::uint32_t>& tris) {
  Triangles F(static_cast<Eigen::Index>(tris.size() / 3), 3);
  for (Eigen::Index t = 0; t < F.rows(); ++t)
    for (int k = 0; k < 3; ++k)
      F(t, k) = static_cast<int>(tris[static_cast<std::size_t>(3 * t + k)]);
  return curvature_variation(make_trimesh(X, F));
}

}  // namespace

TEST_CASE("interpolate: hard pins pass exactly through the cage") {
  const Cage c = octahedron();
  const auto r = subdivide(c, {.scheme = SubdivisionScheme::loop, .levels = 3});
  const auto f = fair_subdivision(c, r);
  CHECK(f.max_control_error == 0.0);
  CHECK(f.residual < 1e-10);
  CHECK(f.feature_vertices == 0);
  for (std::size_t i = 0; i < c.vertex_count(); ++i)
    CHECK(f.positions.row(r.control_vertices[i]) == c.positions.row(static_cast<Eigen::Index>(i)));
  // symmetric cage, symmetric result: the centroid stays at the origin
  CHECK(f.positions.colwise().mean().norm() < 1e-10);
}

TEST_CASE("interpolate is fairer than modified butterfly on the same connectivity") {
  // Both pass through the cage vertices on isomorphic meshes; the least-squares
  // solution of fairness=position minimises the umbrella energy among all such
  // meshes, so it cannot lose against butterfly on that energy.
  for (const Cage& c : {octahedron()}) {
    const int K = 3;
    const auto r = subdivide(c, {.scheme = SubdivisionScheme::loop, .levels = K});
    const auto f = fair_subdivision(
        c, r, {.fairness = FairnessOperator::position, .boundary_features = false});
    const auto b = subdivide_baseline(c, BaselineSubdivision::modified_butterfly, K);
    REQUIRE(b.positions.rows() == f.positions.rows());
    const double e_fair = umbrella_energy(f.positions, r.triangles);
    const double e_butterfly = umbrella_energy(b.positions, b.triangles);
    CHECK(e_fair < e_butterfly);
    // the OpenSubdiv Loop surface does not interpolate, so it is no competitor here,
    // but it is the reference of the soft mode: pulling towards it moves the result
    const auto g =
        fair_subdivision(c, r, {.fairness = FairnessOperator::position, .reference_weight = 1.0});
    CHECK(g.rms_reference_distance < f.rms_reference_distance);
  }
}

TEST_CASE("interpolate keeps planar grids planar and straight boundaries straight") {
  const Cage g = grid(3);
  const auto r = subdivide(g, {.levels = 3});
  const auto f = fair_subdivision(g, r);
  CHECK(f.positions.col(2).cwiseAbs().maxCoeff() < 1e-12);
  CHECK(f.feature_corners == 4);
  // the bottom row of the grid lies on y = 0.25: its fine boundary does too
  for (Eigen::Index v = 0; v < f.positions.rows(); ++v)
    if (r.boundary_vertices[static_cast<std::size_t>(v)] &&
        std::abs(r.positions(v, 1) - 0.25) < 1e-9)
      CHECK(f.positions(v, 1) == doctest::Approx(0.25).epsilon(1e-12));
}

TEST_CASE("interpolate: a two-triangle square keeps its straight sides (boundary corners)") {
  // The corners shared by both triangles are no sharp vertices for OpenSubdiv;
  // without boundary_corner_angle the boundary curve through the 4 corners is
  // faired as one closed curve and bulges outwards (a blob 18 % larger).
  Cage c;
  c.name = "ground";
  c.positions.resize(4, 3);
  c.positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  c.face_sizes = {3, 3};
  c.face_indices = {0, 1, 2, 0, 2, 3};
  const auto r = subdivide(c, {.scheme = SubdivisionScheme::loop, .levels = 2});
  const auto f = fair_subdivision(c, r);
  CHECK(f.feature_corners == 4);
  const Eigen::Vector3d lo = f.positions.colwise().minCoeff(),
                        hi = f.positions.colwise().maxCoeff();
  CHECK(lo.norm() < 1e-12);
  CHECK((hi - Eigen::Vector3d(1, 1, 0)).norm() < 1e-12);
  const auto old = fair_subdivision(c, r, {.boundary_corner_angle = 180.0});
  CHECK(old.feature_corners == 2);                      // the single-face corners (edge_and_corner)
  CHECK(old.positions.colwise().maxCoeff()(0) > 1.05);  // the blob
  CHECK_THROWS_AS(fair_subdivision(c, r, {.boundary_corner_angle = -1.0}), InvalidArgument);
}

TEST_CASE("interpolate with sharp creases reproduces a cube exactly") {
  Cage c = cube_cage();
  // all 12 edges infinitely sharp
  for (std::size_t f = 0; f < 6; ++f)
    for (std::size_t k = 0; k < 4; ++k) {
      const std::uint32_t a = c.face_indices[4 * f + k], b = c.face_indices[4 * f + (k + 1) % 4];
      if (a < b) c.creases.push_back({a, b, infinitely_sharp});
    }
  const auto r = subdivide(c, {.levels = 3});
  const auto f = fair_subdivision(c, r);
  CHECK(f.feature_corners == 8);
  CHECK(f.feature_vertices == 8 + 12 * 7);
  for (Eigen::Index v = 0; v < f.positions.rows(); ++v)
    CHECK(f.positions.row(v).cwiseAbs().maxCoeff() == doctest::Approx(1.0).epsilon(1e-10));
  // without the feature rows the default operator still keeps the creases: it
  // fairs the displacement from the limit surface, which is the sharp cube itself
  const auto held = fair_subdivision(c, r, {.feature_sharpness = 1e9});
  CHECK(held.feature_vertices == 0);
  for (Eigen::Index v = 0; v < held.positions.rows(); ++v)
    CHECK(held.positions.row(v).cwiseAbs().maxCoeff() == doctest::Approx(1.0).epsilon(1e-9));
  // fairing the positions instead rounds them off
  const auto smooth =
      fair_subdivision(c, r, {.fairness = FairnessOperator::position, .feature_sharpness = 1e9});
  // (a fair surface through the 8 corners bulges out like their circumsphere)
  double outside = 0.0;
  for (Eigen::Index v = 0; v < smooth.positions.rows(); ++v)
    outside = std::max(outside, smooth.positions.row(v).cwiseAbs().maxCoeff());
  CHECK(outside > 1.1);
}

TEST_CASE("approximate holds feature lines on OpenSubdiv's crease curves") {
  Cage c = cube_cage();
  c.creases = {{0, 1, infinitely_sharp},
               {1, 3, infinitely_sharp},
               {3, 2, infinitely_sharp},
               {2, 0, infinitely_sharp}};
  const auto r = subdivide(c, {.levels = 3, .compute_limit = true});
  FairSubdivisionSolver solver(c, r, {.mode = FairSubdivisionMode::approximate});
  const auto f = solver.solve(c.positions);
  REQUIRE(solver.feature_vertices().size() == 4 * 8);  // the loop around the bottom face
  CHECK(f.feature_corners == 0);                       // a closed loop has no ends
  for (std::uint32_t v : solver.feature_vertices())
    CHECK((f.positions.row(v) - r.limit_positions.row(v)).norm() < 1e-12);
  // the other vertices moved off the limit surface
  CHECK(f.max_reference_distance > 1e-3);
}

TEST_CASE("soft pins approach the cage as their weight grows") {
  const Cage c = octahedron();
  const auto r = subdivide(c, {.scheme = SubdivisionScheme::loop, .levels = 2});
  double prev = 1e9;
  for (double mu : {0.5, 5.0, 50.0}) {
    const auto f = fair_subdivision(c, r, {.hard_pins = false, .control_weight = mu});
    CHECK(f.max_control_error > 0.0);
    CHECK(f.max_control_error < prev);
    prev = f.max_control_error;
  }
  CHECK(prev < 1e-2);
  CHECK_THROWS_AS(fair_subdivision(c, r, {.hard_pins = false, .control_weight = 0.0}),
                  InvalidArgument);
}

TEST_CASE("approximate keeps face barycenters, not control points, and is linear in the cage") {
  const Cage c = cube_cage();
  const auto r = subdivide(c, {.levels = 3});
  FairSubdivisionSolver solver(
      c, r, {.mode = FairSubdivisionMode::approximate, .barycenter_weight = 1e3});
  const auto f = solver.solve(c.positions);
  CHECK(f.max_control_error > 0.05);
  CHECK(f.residual < 1e-10);
  // barycenter rows nearly met with a large weight: mean of the fine vertices inside each face
  std::vector<std::vector<std::uint32_t>> region(6);
  for (std::size_t v = 0; v < r.vertex_origin.size(); ++v)
    if (r.vertex_origin[v] == FineOrigin::cage_face)
      region[r.vertex_origin_index[v]].push_back(static_cast<std::uint32_t>(v));
  for (std::size_t q = 0; q < 6; ++q) {
    CHECK(region[q].size() == 49);
    Eigen::RowVector3d mean = Eigen::RowVector3d::Zero(), bary = Eigen::RowVector3d::Zero();
    for (std::uint32_t v : region[q])
      mean += f.positions.row(v) / static_cast<double>(region[q].size());
    for (std::size_t i = 0; i < 4; ++i) bary += c.positions.row(c.face_indices[4 * q + i]) / 4.0;
    CHECK((mean - bary).norm() < 1e-3);
  }
  // affine equivariance with the same factorization
  const auto factor_time = solver.precompute().factorization_seconds;
  Positions moved = 2.0 * c.positions;
  moved.rowwise() += Eigen::RowVector3d(0.5, -1.0, 3.0);
  const auto g = solver.solve(moved);
  Positions expected = 2.0 * f.positions;
  expected.rowwise() += Eigen::RowVector3d(0.5, -1.0, 3.0);
  CHECK((g.positions - expected).cwiseAbs().maxCoeff() < 1e-8);
  CHECK(solver.precompute().factorization_seconds == factor_time);  // not refactored
  CHECK(f.positions.colwise().mean().norm() < 1e-9);
}

TEST_CASE("fair subdivision rejects inconsistent inputs") {
  const Cage c = cube_cage();
  const auto r = subdivide(c, {.levels = 1});
  const Cage other = octahedron();
  CHECK_THROWS_AS(fair_subdivision(other, r), InvalidArgument);
  CHECK_THROWS_AS(fair_subdivision(c, r, {.reference_weight = -1.0}), InvalidArgument);
  CHECK_THROWS_AS(
      fair_subdivision(c, r, {.mode = FairSubdivisionMode::approximate, .barycenter_weight = 0.0}),
      InvalidArgument);
  FairSubdivisionSolver s(c, r);
  CHECK_THROWS_AS(s.solve(Positions::Zero(3, 3)), InvalidArgument);
}

TEST_CASE("fair subdivision on a non-manifold fin and with an isolated cage vertex") {
  Cage c;
  c.name = "fin";
  c.positions.resize(8, 3);
  c.positions << 0, 0, 0, 0, 0, 1, 1, 0, 0, 1, 0, 1, -1, 0, 0, -1, 0, 1, 0, 1, 0, 0, 1, 1;
  c.face_sizes = {4, 4, 4};
  c.face_indices = {0, 2, 3, 1, 1, 5, 4, 0, 0, 6, 7, 1};
  const auto r = subdivide(c, {.levels = 2});
  const auto f = fair_subdivision(c, r);
  CHECK(f.max_control_error == 0.0);
  CHECK(f.positions.allFinite());
  // the non-manifold edge is a boundary of none of the sheets: three open sheets
  // share it; the boundary curves are straight lines between the pinned corners
  CHECK(f.residual < 1e-10);

  Cage lone = cube_cage();
  lone.positions.conservativeResize(9, 3);
  lone.positions.row(8) << 5, 5, 5;
  const auto rl = subdivide(lone, {.levels = 1});
  const auto fl = fair_subdivision(lone, rl);  // pinned: fine
  CHECK((fl.positions.row(rl.control_vertices[8]) - lone.positions.row(8)).norm() == 0.0);
  // approximate: nothing constrains the lone vertex, the solver says so
  CHECK_THROWS_AS(fair_subdivision(lone, rl, {.mode = FairSubdivisionMode::approximate}),
                  ProcessingError);
}

TEST_CASE("interpolate on quad and polygon cages is fairer than modified butterfly") {
  // Issue #6: the same cage vertices interpolated by OpenMesh's modified butterfly
  // (on the fan-triangulated cage) and by the global solve on Catmull-Clark
  // connectivity; fairness = spread of the cotangent mean curvature and its jumps
  // across edges. The default operator (thin-plate displacement of the limit
  // surface) must win; the umbrella on the positions loses on quad cages.
  struct Case {
    Cage cage;
    double max_ratio;  // bound on default / butterfly (measured 0.54-0.57, 0.48, 0.13-0.21)
  };
  for (const Case& k :
       {Case{cube_cage(), 0.7}, Case{prism(5, 1.2), 0.65}, Case{prism(7, 0.8), 0.4}}) {
    CAPTURE(k.cage.name);
    const Cage& c = k.cage;
    const double diag =
        (c.positions.colwise().maxCoeff() - c.positions.colwise().minCoeff()).norm();
    const int K = 3;
    const auto r = subdivide(c, {.levels = K, .compute_limit = true});
    const auto f = fair_subdivision(c, r);
    const auto old = fair_subdivision(c, r, {.fairness = FairnessOperator::position});
    const auto b =
        subdivide_baseline(fan_triangulated(c), BaselineSubdivision::modified_butterfly, K);
    CHECK(f.max_control_error <= 1e-9 * diag);
    for (std::size_t i = 0; i < c.vertex_count(); ++i)
      CHECK((f.positions.row(r.control_vertices[i]) - c.positions.row(static_cast<Eigen::Index>(i)))
                .norm() <= 1e-9 * diag);
    const CurvatureVariation vf = variation(f.positions, r.triangles),
                             vo = variation(old.positions, r.triangles),
                             vb = variation(b.positions, b.triangles);
    CHECK(vf.std_dev < k.max_ratio * vb.std_dev);
    CHECK(vf.jump_rms < k.max_ratio * vb.jump_rms);
    CHECK(vf.std_dev < vo.std_dev);
    CHECK(vf.jump_rms < vo.jump_rms);
  }
}

TEST_CASE("interpolate (displacement) re-solves moved cages with one factorization") {
  // the targets L * reference are linear in the cage: a similarity of the cage
  // moves the result with it, without refactoring
  const Cage c = prism(6, 1.0);
  const auto r = subdivide(c, {.levels = 3, .compute_limit = true});
  FairSubdivisionSolver solver(c, r);
  const auto f = solver.solve(c.positions);
  const auto factor_time = solver.precompute().factorization_seconds;
  Eigen::Matrix3d R;
  R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized());
  Positions moved = 1.5 * c.positions * R.transpose();
  moved.rowwise() += Eigen::RowVector3d(-2.0, 0.5, 1.0);
  const auto g = solver.solve(moved);
  Positions expected = 1.5 * f.positions * R.transpose();
  expected.rowwise() += Eigen::RowVector3d(-2.0, 0.5, 1.0);
  CHECK((g.positions - expected).cwiseAbs().maxCoeff() < 1e-8);
  CHECK(g.max_control_error < 1e-12);
  CHECK(solver.precompute().factorization_seconds == factor_time);
  // and it differs from the position umbrella (the option is honoured)
  const auto old = fair_subdivision(c, r, {.fairness = FairnessOperator::position});
  CHECK((old.positions - f.positions).cwiseAbs().maxCoeff() > 1e-3);
}
