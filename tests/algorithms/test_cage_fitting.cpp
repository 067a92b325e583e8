// Tests of cage_fitting.hpp.

#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "fairmesh/algorithms/cage_fitting.hpp"
#include "fairmesh/algorithms/simplify.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fixtures.hpp"

using namespace fairmesh;

namespace {

Cage cube_cage(double s = 1.0) {
  Cage c;
  c.name = "cube";
  c.positions.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    c.positions.row(i) << (i & 1 ? s : -s), (i & 2 ? s : -s), (i & 4 ? s : -s);
  c.face_sizes = {4, 4, 4, 4, 4, 4};
  c.face_indices = {0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5};
  return c;
}

Triangles to_triangles(const std::vector<std::uint32_t>& t) {
  Triangles F(static_cast<Eigen::Index>(t.size() / 3), 3);
  for (Eigen::Index i = 0; i < F.rows(); ++i)
    for (int k = 0; k < 3; ++k) F(i, k) = static_cast<int>(t[static_cast<std::size_t>(3 * i + k)]);
  return F;
}

// The smallest valid target: one right triangle in the plane z = 0.
std::pair<Positions, Triangles> one_triangle() {
  Positions V(3, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  Triangles F(1, 3);
  F << 0, 1, 2;
  return {V, F};
}

}  // namespace

TEST_CASE("cage fitting approaches a limit surface, whose own cage is a fixed point") {
  // target: the dense limit surface of a skewed cube cage P*
  Cage truth = cube_cage();
  truth.positions(7, 0) = 1.6;
  truth.positions(7, 2) = 1.3;
  truth.positions(0, 1) = -0.6;
  const auto dense = subdivide(truth, {.levels = 4, .compute_limit = true});
  const Positions V = dense.limit_positions;
  const Triangles F = to_triangles(dense.triangles);
  // start from the plain cube, fit with level-2 limit stencils
  const Cage start = cube_cage();
  const auto r = subdivide(start, {.levels = 2, .compute_limit = true});
  // the target is measured against the level-4 triangles (through limit points,
  // like the target's own vertices)
  const auto r4 = subdivide(start, {.levels = 4, .compute_limit = true});
  // one-sided: 0.13% / 0.32% (fit -> target / target -> fit) after 100 steps,
  // two-sided: 0.19% / 0.19%; the symmetric RMS is lower two-sided
  double symmetric[2] = {0, 0};
  for (const bool two_sided : {false, true}) {
    CAPTURE(two_sided);
    const auto fit = fit_cage(start, r, r4, V, F,
                              {.iterations = 100, .smoothness = 1e-3, .two_sided = two_sided});
    symmetric[two_sided] = std::hypot(fit.rms_distance.back(), fit.target_rms_distance.back());
    CHECK(fit.two_sided == two_sided);
    REQUIRE(fit.rms_distance.size() == static_cast<std::size_t>(fit.iterations) + 1);
    REQUIRE(fit.target_rms_distance.size() == fit.rms_distance.size());
    REQUIRE(fit.objective.size() == fit.rms_distance.size());
    CHECK(fit.rms_distance.back() < 0.03 * fit.rms_distance.front());
    CHECK(fit.rms_distance.back() < 2.5e-3);
    CHECK(fit.target_rms_distance.back() < 0.05 * fit.target_rms_distance.front());
    CHECK((fit.fine_positions - r.limit_S * fit.cage_positions).cwiseAbs().maxCoeff() < 1e-12);
    // the objective never grows from one iteration to the next (each solve is
    // optimal for the current correspondences, each closest-point update can only
    // shorten the distances)
    for (std::size_t i = 1; i < fit.objective.size(); ++i)
      CHECK(fit.objective[i] <= fit.objective[i - 1] * (1 + 1e-9));
    // one-sided, the objective is the mean squared distance plus the regulariser
    if (!two_sided)
      for (std::size_t i = 0; i < fit.objective.size(); ++i)
        CHECK(fit.objective[i] >= fit.rms_distance[i] * fit.rms_distance[i] * (1 - 1e-12));
  }
  CHECK(symmetric[1] < 0.85 * symmetric[0]);
  // the level-2 limit points of P* are level-4 limit points, and its level-4
  // triangles are the target's, so with the shape-keeping regulariser P* itself
  // is the exact minimiser, one- and two-sided: nothing moves
  for (const bool two_sided : {false, true}) {
    const auto exact = fit_cage(
        truth, r, r4, V, F,
        {.iterations = 3, .smoothness = 0.5, .keep_cage_shape = true, .two_sided = two_sided});
    CHECK(exact.rms_distance.front() < 1e-12);
    CHECK(exact.target_max_distance.front() < 1e-12);
    CHECK((exact.cage_positions - truth.positions).cwiseAbs().maxCoeff() < 1e-10);
    CHECK(exact.converged);
  }
  // (against the level-2 triangles the target's vertices are off the surface)
  const auto chords =
      fit_cage(truth, r, V, F, {.iterations = 1, .smoothness = 0.5, .keep_cage_shape = true});
  CHECK(chords.target_max_distance.front() > 1e-3);
  // a smoothing regulariser makes the exact cage suboptimal: it moves
  const auto smooth =
      fit_cage(truth, r, V, F, {.iterations = 3, .smoothness = 0.5, .two_sided = false});
  CHECK((smooth.cage_positions - truth.positions).cwiseAbs().maxCoeff() > 1e-3);
}

TEST_CASE("cage fitting to a sphere: smoothness trades fit for a smoother cage") {
  // target: a unit sphere (a finely refined, normalised octahedron)
  Cage oct;
  oct.positions.resize(6, 3);
  oct.positions << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  oct.face_sizes.assign(8, 3);
  oct.face_indices = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  const auto s = subdivide(oct, {.scheme = SubdivisionScheme::bilinear, .levels = 5});
  Positions V = s.positions.rowwise().normalized();
  const Triangles F = to_triangles(s.triangles);

  const Cage start = cube_cage(0.3);
  const auto r = subdivide(start, {.levels = 3, .compute_limit = true});
  const auto tight = fit_cage(start, r, V, F, {.iterations = 30, .smoothness = 0.01});
  const auto loose = fit_cage(start, r, V, F, {.iterations = 30, .smoothness = 1.0});
  CHECK(tight.rms_distance.back() < 0.02);
  CHECK(tight.rms_distance.back() < loose.rms_distance.back());
  // symmetric problem: the fitted cage stays centred
  CHECK(tight.cage_positions.colwise().mean().norm() < 1e-3);
  // every fitted limit point is near the sphere
  for (Eigen::Index i = 0; i < tight.fine_positions.rows(); ++i)
    CHECK(std::abs(tight.fine_positions.row(i).norm() - 1.0) < 0.06);
}

TEST_CASE("cage fitting rejects bad input") {
  const Cage c = cube_cage();
  const auto r = subdivide(c, {.levels = 1});
  const auto [V, F] = one_triangle();
  CHECK_THROWS_AS(fit_cage(c, r, V, F, {.iterations = 0}), InvalidArgument);
  CHECK_THROWS_AS(fit_cage(c, r, V, F, {.smoothness = -1}), InvalidArgument);
  CHECK_THROWS_AS(fit_cage(c, r, V, F, {.smoothness = 0}), InvalidArgument);
  CHECK_THROWS_AS(fit_cage(c, r, Positions(), Triangles(), {}), InvalidArgument);
  Cage other = c;
  other.positions.conservativeResize(9, 3);
  CHECK_THROWS_AS(fit_cage(other, r, V, F), InvalidArgument);
  // no limit stencils: falls back to the refined positions and says so
  const auto fit = fit_cage(c, r, V, F, {.iterations = 1});
  CHECK(fit.warnings.size() == 1);
}

namespace {

// RMS of |p| - 1 over the rows of X (the radial error to the unit sphere).
double radial_rms(const Positions& X) {
  return std::sqrt((X.rowwise().norm().array() - 1.0).square().mean());
}

// The best radial RMS of s * X over the scale s (closed form: the RMS of
// s r_i - 1 is minimal at s = sum r_i / sum r_i^2).
std::pair<double, double> best_scale(const Positions& X) {
  const Eigen::VectorXd r = X.rowwise().norm();
  const double s = r.sum() / r.squaredNorm();
  return {s, radial_rms(s * X)};
}

}  // namespace

TEST_CASE("a cube cage fitted to a unit sphere reaches the best the scheme allows") {
  // issue #6 target: the 6-face cube at Catmull-Clark level 3 comes within 5% of
  // the best RMS radial error, about 0.75% of the radius for the level-3 refined
  // vertices (the best uniformly scaled cube). Target: a normalised level-6
  // octahedron, 32768 triangles (chord error below 1e-4 of the radius).
  Cage oct;
  oct.positions.resize(6, 3);
  oct.positions << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  oct.face_sizes.assign(8, 3);
  oct.face_indices = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  const auto s = subdivide(oct, {.scheme = SubdivisionScheme::bilinear, .levels = 6});
  const Positions V = s.positions.rowwise().normalized();
  const Triangles F = to_triangles(s.triangles);

  const Cage cube = cube_cage();
  const auto r = subdivide(cube, {.levels = 3, .compute_limit = true});
  REQUIRE(r.positions.rows() == 386);

  SUBCASE("refined level-3 vertices") {
    const auto [scale, best] = best_scale(r.S * cube.positions);
    // the reference number, computed here rather than assumed
    CHECK(best > 0.0075);
    CHECK(best < 0.0076);
    CHECK(scale == doctest::Approx(1.1551).epsilon(1e-3));
    // the number is a vertex metric: the one-sided objective
    const auto fit =
        fit_cage(cube, r, V, F, {.iterations = 60, .fit_limit = false, .two_sided = false});
    CHECK(fit.converged);
    CHECK(fit.rms_distance.front() > 0.1);
    const double err = radial_rms(fit.fine_positions);
    CHECK(err <= 1.05 * 0.0075);  // the target: within 5% of 0.75%
    // a cube is a special cage: the fit must not be worse than the best scaled
    // cube (the free-cage optimum is that cube, up to rotations and the modes
    // S cannot see); the regulariser and the tessellated target cost < 0.1%
    CHECK(err <= 1.001 * best);
    CHECK(fit.cage_positions.colwise().mean().norm() < 1e-4);
    // two-sided, the level-3 polyhedron itself (the refined surface) is fitted:
    // its flat quads cut chords up to ~0.5% of the radius under the sphere, so
    // the sphere's points pull it outwards: closer as a surface, farther at the
    // vertices
    const auto two = fit_cage(cube, r, V, F, {.iterations = 60, .fit_limit = false});
    CHECK(two.target_rms_distance.back() < fit.target_rms_distance.back());
  }
  SUBCASE("limit positions of the level-3 vertices") {
    // the limit surface is farther from a sphere: its best scaled cube leaves 0.815%
    const auto [scale, best] = best_scale(r.limit_S * cube.positions);
    CHECK(best > 0.0081);
    CHECK(best < 0.0082);
    CHECK(scale == doctest::Approx(1.1677).epsilon(1e-3));
    const auto fit = fit_cage(cube, r, V, F, {.iterations = 60, .two_sided = false});
    CHECK(fit.converged);
    CHECK(radial_rms(fit.fine_positions) <= 1.001 * best);
    // two-sided against the level-5 triangles (chords 1/16 of level 3's): the
    // surface is closer to the sphere's points, the vertices stay within 0.5%
    // of the best (0.3% measured; 1% against level 4, 7.7% against level 3)
    const auto deeper = subdivide(cube, {.levels = 5, .compute_limit = true});
    const auto one = fit_cage(cube, r, deeper, V, F, {.iterations = 60, .two_sided = false});
    const auto two = fit_cage(cube, r, deeper, V, F, {.iterations = 60});
    CHECK(two.converged);
    CHECK(radial_rms(two.fine_positions) <= 1.005 * best);
    CHECK(two.target_rms_distance.back() < one.target_rms_distance.back());
  }
}

TEST_CASE("cage fitting rejects non-finite and inconsistent targets and cages") {
  const Cage c = cube_cage();
  const auto r = subdivide(c, {.levels = 1});
  const auto [V, F] = one_triangle();
  Positions bad = V;
  bad(2, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH_AS(fit_cage(c, r, bad, F),
                       "cage 'cube': fitting target vertex 2 has a non-finite coordinate",
                       InvalidArgument);
  Triangles out_of_range = F;
  out_of_range(0, 2) = 3;
  CHECK_THROWS_AS(fit_cage(c, r, V, out_of_range), InvalidArgument);
  out_of_range(0, 2) = -1;
  CHECK_THROWS_AS(fit_cage(c, r, V, out_of_range), InvalidArgument);
  Positions collinear = V;
  collinear.row(2) << 2, 0, 0;
  CHECK_THROWS_WITH_AS(fit_cage(c, r, collinear, F),
                       "cage 'cube': the fitting target has zero area (degenerate triangles only)",
                       InvalidArgument);
  Cage nan_cage = c;
  nan_cage.positions(5, 0) = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH_AS(fit_cage(nan_cage, r, V, F),
                       "cage 'cube': cage vertex 5 has a non-finite coordinate", InvalidArgument);
}

TEST_CASE("cage fitting warns about non-manifold cage edges") {
  // a tetrahedron, then the same with a fin: a third face on edge 0-1
  Cage tet;
  tet.name = "tet";
  tet.positions.resize(5, 3);
  tet.positions << 1, 1, 1, -1, -1, 1, -1, 1, -1, 1, -1, -1, 0, 0, 3;
  tet.face_sizes = {3, 3, 3, 3};
  tet.face_indices = {0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2};
  const auto target = fixtures::icosphere(3);
  auto warned = [](const CageFitResult& f) {
    for (const std::string& w : f.warnings)
      if (w.find("non-manifold") != std::string::npos) return true;
    return false;
  };
  {
    // vertex 4 is unused: subdivide keeps it, fitting leaves it where it is
    const auto r =
        subdivide(tet, {.scheme = SubdivisionScheme::loop, .levels = 2, .compute_limit = true});
    const auto fit = fit_cage(tet, r, target.V, target.F, {.iterations = 3});
    CHECK_FALSE(warned(fit));
  }
  Cage fin = tet;
  fin.face_sizes.push_back(3);
  fin.face_indices.insert(fin.face_indices.end(), {0, 1, 4});
  const auto r =
      subdivide(fin, {.scheme = SubdivisionScheme::loop, .levels = 2, .compute_limit = true});
  const auto fit = fit_cage(fin, r, target.V, target.F, {.iterations = 3});
  CHECK(warned(fit));
  CHECK(fit.cage_positions.allFinite());
  CHECK(fit.rms_distance.back() < fit.rms_distance.front());
}

TEST_CASE(
    "a simplified cage fitted back to its dense lumpy source: under 0.5% RMS, never worse per "
    "step") {
  // what `fairmesh simplify dense.off cage.obj --faces 300` then `fairmesh fit
  // cage.obj dense.off out.obj --levels 2` does, on a generated star-shaped body
  // with a protrusion (an "ear") and waves: 5120 triangles
  auto dense = fixtures::icosphere(4);
  for (Eigen::Index i = 0; i < dense.V.rows(); ++i) {
    const Eigen::Vector3d n = dense.V.row(i).normalized();
    const double r = 1.0 + 0.6 * std::exp(-6.0 * (n - Eigen::Vector3d(0, 0.6, 0.8)).squaredNorm()) +
                     0.12 * std::sin(3.0 * n.x()) * std::cos(2.0 * n.y());
    dense.V.row(i) = r * n.transpose();
  }
  const double diag = (dense.V.colwise().maxCoeff() - dense.V.colwise().minCoeff()).norm();
  const SimplifyResult s = simplify(
      dense.V, dense.F, {.target = SimplifyTarget::faces, .faces = 300, .max_distance = 0.0});
  REQUIRE(s.F.rows() == 300);
  Cage cage;
  cage.name = "lumpy 300";
  cage.positions = s.V;
  for (Eigen::Index f = 0; f < s.F.rows(); ++f) {
    cage.face_sizes.push_back(3);
    for (int k = 0; k < 3; ++k) cage.face_indices.push_back(static_cast<std::uint32_t>(s.F(f, k)));
  }
  const auto r =
      subdivide(cage, {.scheme = SubdivisionScheme::loop, .levels = 2, .compute_limit = true});
  const auto r3 =
      subdivide(cage, {.scheme = SubdivisionScheme::loop, .levels = 3, .compute_limit = true});
  const CageFitResult one = fit_cage(cage, r, r3, dense.V, dense.F, {.two_sided = false});
  const CageFitResult fit = fit_cage(cage, r, r3, dense.V, dense.F);
  for (const CageFitResult* f : {&one, &fit}) {
    REQUIRE(f->iterations == 20);
    CHECK(f->warnings.empty());
    CHECK(f->ignored_rows == 0);
    CHECK(f->ignored_target_samples == 0);
    // the limit surface of the simplified cage shrinks away from the source (0.71%
    // of the diagonal)...
    CHECK(f->rms_distance.front() > 0.005 * diag);
    // ...the fit brings it well under the 0.5% in both directions
    CHECK(f->rms_distance.back() < 0.001 * diag);
    CHECK(f->target_rms_distance.back() < 0.002 * diag);
    CHECK(f->rms_distance.back() < 0.1 * f->rms_distance.front());
    for (std::size_t i = 1; i < f->objective.size(); ++i)
      CHECK(f->objective[i] <= f->objective[i - 1] * (1 + 1e-9));
  }
  // one-sided, the fit -> target RMS itself decreased at every step here
  for (std::size_t i = 1; i < one.rms_distance.size(); ++i)
    CHECK(one.rms_distance[i] <= one.rms_distance[i - 1] * (1 + 1e-9));
  // two-sided is closer target -> fit
  CHECK(fit.target_rms_distance.back() < one.target_rms_distance.back());
}

namespace {

// The fine triangles of a refinement as a Triangles matrix.
Triangles fine_triangles(const SubdivisionResult& r) {
  return to_triangles(r.triangles);
}

Cage triangle_cage(const Positions& V, const Triangles& F, std::string name) {
  Cage c;
  c.name = std::move(name);
  c.positions = V;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    c.face_sizes.push_back(3);
    for (int k = 0; k < 3; ++k) c.face_indices.push_back(static_cast<std::uint32_t>(F(f, k)));
  }
  return c;
}

}  // namespace

TEST_CASE("two-sided cage fitting covers a protrusion the one-sided fit leaves out") {
  // target: a unit sphere with a narrow spike (height 0.6, angular radius ~0.2)
  // off every axis; cage: an 80-face icosahedral sphere that knows nothing of it
  auto dense = fixtures::icosphere(4);
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, 0.2, 1.0).normalized();
  for (Eigen::Index i = 0; i < dense.V.rows(); ++i) {
    const Eigen::Vector3d n = dense.V.row(i).normalized();
    const double theta = std::acos(std::clamp(n.dot(axis), -1.0, 1.0));
    dense.V.row(i) = (1.0 + 0.6 * std::exp(-theta * theta / 0.04)) * n.transpose();
  }
  const double diag = (dense.V.colwise().maxCoeff() - dense.V.colwise().minCoeff()).norm();
  const auto ico = fixtures::icosphere(1);
  const Cage cage = triangle_cage(ico.V, ico.F, "ico");
  const auto r =
      subdivide(cage, {.scheme = SubdivisionScheme::loop, .levels = 2, .compute_limit = true});
  // the target -> fit direction against the level-3 triangles (what the fit stage
  // does by default: one level deeper than the fitted vertices)
  const auto r3 =
      subdivide(cage, {.scheme = SubdivisionScheme::loop, .levels = 3, .compute_limit = true});
  const CageFitResult one = fit_cage(cage, r, r3, dense.V, dense.F, {.two_sided = false});
  const CageFitResult two = fit_cage(cage, r, r3, dense.V, dense.F);
  CHECK_FALSE(one.two_sided);
  CHECK(two.two_sided);
  CHECK(one.target_samples == static_cast<std::size_t>(dense.V.rows()));
  // one-sided leaves the spike uncovered: 1.5% / 12.8% of the diagonal (target
  // -> fit RMS / max); two-sided closes more than two thirds of it (0.48% /
  // 3.7%) and is no farther fit -> target (0.36% against 0.38%)
  CHECK(one.target_rms_distance.back() > 0.01 * diag);
  CHECK(one.target_max_distance.back() > 0.1 * diag);
  CHECK(two.target_rms_distance.back() < one.target_rms_distance.back() / 3);
  CHECK(two.target_max_distance.back() < one.target_max_distance.back() / 3);
  CHECK(two.rms_distance.back() <= one.rms_distance.back());
  CHECK(two.max_distance.back() < one.max_distance.back());
  // the objective of each mode never grows
  for (const CageFitResult* f : {&one, &two})
    for (std::size_t i = 1; i < f->objective.size(); ++i)
      CHECK(f->objective[i] <= f->objective[i - 1] * (1 + 1e-9));

  // both directions as an independent metric measures them (metrics.hpp): the
  // fine vertices against the target (exactly the reported numbers), and the
  // target's vertices (max: exact) and area samples (RMS: a Monte-Carlo estimate
  // of the same area mean) against the fine triangle surface
  const TriMesh target_mesh = make_trimesh(dense.V, dense.F);
  const ClosestPointTree target_tree(dense.V, dense.F);
  for (const CageFitResult* f : {&one, &two}) {
    const TriMesh fit_mesh = make_trimesh(f->fine_positions, fine_triangles(r));
    const Positions surface = r3.limit_S * f->cage_positions;
    const ClosestPointTree fit_tree(surface, fine_triangles(r3));
    const OneSidedDistance fwd =
        one_sided_distance(fit_mesh, target_tree, {.random_samples = 0, .vertices = true});
    CHECK(fwd.rms == doctest::Approx(f->rms_distance.back()).epsilon(1e-9));
    CHECK(fwd.max == doctest::Approx(f->max_distance.back()).epsilon(1e-9));
    const OneSidedDistance at_vertices =
        one_sided_distance(target_mesh, fit_tree, {.random_samples = 0, .vertices = true});
    CHECK(at_vertices.max == doctest::Approx(f->target_max_distance.back()).epsilon(1e-9));
    const OneSidedDistance area =
        one_sided_distance(target_mesh, fit_tree, {.random_samples = 200000, .vertices = false});
    CHECK(area.rms == doctest::Approx(f->target_rms_distance.back()).epsilon(0.05));
  }
}
