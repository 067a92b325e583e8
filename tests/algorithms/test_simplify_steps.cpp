// The steps of simplify() (lib/src/algorithms/simplify/simplify_steps.hpp)
// called one at a time on small meshes built here: the centring and the mesh
// of prepare(), the output and the error measure of an unchanged mesh, one
// decimation.

#include <doctest/doctest.h>

#include <cmath>

#include "algorithms/simplify/simplify_steps.hpp"
#include "fixtures.hpp"

using namespace fairmesh;

namespace {

std::size_t live_faces(const TriMesh& m) {
  std::size_t n = 0;
  for (auto f : m.faces()) n += m.status(f).deleted() ? 0 : 1;
  return n;
}

}  // namespace

TEST_CASE("simplify steps: prepare centres a mesh far from the origin, not one near it") {
  const fixtures::VF g = fixtures::grid(8, 8);  // [0, 1]^2, 81 vertices, 128 faces
  const SimplifyOptions options;                // ratio 0.5
  const SimplifyConstraints constraints;
  const Progress progress;

  Positions far = g.V;
  far.rowwise() += Eigen::RowVector3d(1e6, -2e6, 5e5);
  detail::SimplifyState s(far, g.F, options, constraints, progress);
  detail::prepare(s);
  CHECK(s.center == Eigen::RowVector3d(1e6 + 0.5, -2e6 + 0.5, 5e5));
  CHECK(s.V.cwiseAbs().maxCoeff() == 0.5);
  CHECK(s.m.n_vertices() == 81);
  CHECK(s.m.n_faces() == 128);
  CHECK(s.extra_faces.empty());
  CHECK(s.target_faces == 64);
  CHECK(s.goal == 64);
  CHECK(s.result.report.input_vertices == 81);
  CHECK(s.result.report.diagonal == doctest::Approx(std::sqrt(2.0)));
  CHECK(s.result.report.locked_vertices == 32);  // the locked border
  CHECK_FALSE(s.input_tree.has_value());         // no step asked for the error estimate

  detail::SimplifyState near(g.V, g.F, options, constraints, progress);
  detail::prepare(near);
  CHECK(near.center == Eigen::RowVector3d::Zero());
  CHECK(near.V == g.V);
}

TEST_CASE("simplify steps: an unchanged mesh comes out as it went in, at distance 0") {
  const fixtures::VF g = fixtures::grid(6, 4, 3.0, 2.0);
  Positions V = g.V;
  for (Eigen::Index i = 0; i < V.rows(); ++i) V(i, 2) = 0.1 * std::sin(V(i, 0)) * V(i, 1);
  V.rowwise() += Eigen::RowVector3d(-4e5, 0.0, 3e5);  // measured centred
  const SimplifyOptions options;
  const SimplifyConstraints constraints;
  const Progress progress;
  detail::SimplifyState s(V, g.F, options, constraints, progress);
  detail::prepare(s);
  detail::rebuild_output(s);
  detail::measure_error(s);
  const SimplifyResult& r = s.result;
  CHECK(r.V == V);
  CHECK(r.F == g.F);
  CHECK(r.report.output_faces == static_cast<std::size_t>(g.F.rows()));
  MESSAGE("Hausdorff " << r.report.hausdorff << ", RMS " << r.report.rms);
  // 0 up to the closest-point queries' rounding (measured: 9e-17 of the diagonal)
  CHECK(r.report.hausdorff >= 0.0);
  CHECK(r.report.hausdorff_relative < 1e-12);
  CHECK(r.report.rms <= r.report.hausdorff);
  // not decimated: the face target was not reached
  detail::check_target(s);
  CHECK_FALSE(r.report.target_reached);
}

TEST_CASE("simplify steps: decimate reaches the goal and estimates the faces' errors") {
  fixtures::VF g = fixtures::grid(10, 10);
  for (Eigen::Index i = 0; i < g.V.rows(); ++i)
    g.V(i, 2) = 0.05 * std::sin(6.0 * g.V(i, 0)) * std::cos(5.0 * g.V(i, 1));
  SimplifyOptions options;
  options.ratio = 0.25;
  options.crease_refine = true;  // so decimate() estimates the errors
  const SimplifyConstraints constraints;
  const Progress progress;
  detail::SimplifyState s(g.V, g.F, options, constraints, progress);
  detail::prepare(s);
  REQUIRE(s.input_tree.has_value());
  CHECK(s.crease.size() == static_cast<std::size_t>(g.V.rows()));
  s.m.request_face_normals();
  s.m.update_face_normals();
  detail::Decimation d(s);
  detail::decimate(s, d);
  CHECK(s.goal == 50);
  CHECK(live_faces(s.m) <= s.goal);
  CHECK(s.collapses > 0);
  REQUIRE(s.error.size() == s.m.n_faces());
  CHECK(s.result.report.decimation_error > 0.0);
  CHECK(s.result.report.decimation_error < 0.05);
}
