#include <doctest/doctest.h>

#include <cmath>

#include "fairmesh/core/error.hpp"
#include "fairmesh/eval/baselines.hpp"
#include "fairmesh/eval/noise.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fixtures.hpp"

using namespace fairmesh;

TEST_CASE("Taubin reduces the noise of a sphere and keeps its volume; Laplacian shrinks it") {
  const TriMesh clean = fixtures::icosphere(4).mesh();  // 2562 vertices, unit radius
  TriMesh noisy = clean;
  add_noise(noisy, {.sigma = 0.2, .seed = 7});
  const ClosestPointTree tree(clean);
  const double v0 = measure(clean).volume;
  const double ev_noisy = vertex_error(noisy, tree);
  const auto c_noisy = compare_same_connectivity(clean, noisy);

  TriMesh taubin = noisy;
  const auto rt = taubin_smooth(taubin, {.iterations = 10});
  CHECK(rt.steps == 20);
  CHECK(rt.moving_vertices == clean.n_vertices());
  const auto c_taubin = compare_same_connectivity(clean, taubin);
  const double v_taubin = measure(taubin).volume;

  TriMesh laplace = noisy;
  laplacian_smooth(laplace, {.iterations = 20});
  const double v_laplace = measure(laplace).volume;
  const auto c_laplace = compare_same_connectivity(clean, laplace);

  MESSAGE("E_v noisy " << ev_noisy << ", taubin " << c_taubin.vertex_error << ", laplace "
                       << c_laplace.vertex_error << "; normal error noisy "
                       << c_noisy.normal_error_mean << ", taubin " << c_taubin.normal_error_mean
                       << "; volume ratio noisy " << measure(noisy).volume / v0 << ", taubin "
                       << v_taubin / v0 << ", laplace " << v_laplace / v0);
  CHECK(c_taubin.vertex_error < 0.5 * ev_noisy);
  CHECK(c_taubin.normal_error_mean < 0.5 * c_noisy.normal_error_mean);
  CHECK(std::abs(v_taubin / v0 - 1.0) < 0.005);
  CHECK(v_laplace / v0 < 0.97);  // shrinks
  CHECK(measure(laplace).bbox_diagonal < measure(clean).bbox_diagonal);
}

TEST_CASE("smoothing keeps a plane and fixes the boundary") {
  const TriMesh g = fixtures::grid(6, 6).mesh();
  TriMesh m = g;
  // lift the interior: Laplacian smoothing with fixed borders pulls it back to z = 0
  for (const auto vh : m.vertices())
    if (!m.is_boundary(vh)) m.set_point(vh, m.point(vh) + TriMesh::Point(0, 0, 0.1));
  const auto r = laplacian_smooth(m, {.lambda = 1.0, .iterations = 200});
  CHECK(r.moving_vertices == 25);
  for (const auto vh : m.vertices()) {
    if (g.is_boundary(vh)) CHECK(m.point(vh) == g.point(vh));
    CHECK(std::abs(m.point(vh)[2]) < 1e-6);
  }
  // along_boundary: the boundary moves within its polyline's plane
  TriMesh b = g;
  taubin_smooth(b, {.iterations = 5, .boundary = SmoothingBoundary::along_boundary});
  for (const auto vh : b.vertices()) CHECK(b.point(vh)[2] == 0.0);
  // corners of the square boundary are rounded off (pulled inward)
  const auto corner = b.point(b.vertex_handle(0));
  CHECK(corner[0] > 0.01);
  CHECK(corner[1] > 0.01);
  CHECK(std::abs(b.point(b.vertex_handle(3))[1]) < 0.01);

  // thread count does not change the result
  TriMesh t1 = fixtures::icosphere(3).mesh(), t2 = t1;
  add_noise(t1, {.sigma = 0.3, .seed = 1});
  add_noise(t2, {.sigma = 0.3, .seed = 1});
  taubin_smooth(t1, {.threads = 1});
  taubin_smooth(t2, {.threads = 2});
  bool same = true;
  for (const auto vh : t1.vertices()) same = same && t1.point(vh) == t2.point(vh);
  CHECK(same);
}

TEST_CASE("smoothing: bad options and cancellation") {
  TriMesh m = fixtures::icosphere(2).mesh();
  CHECK_THROWS_AS(taubin_smooth(m, {.mu = 0.2}), InvalidArgument);
  CHECK_THROWS_AS(taubin_smooth(m, {.lambda = 0.5, .mu = -0.4}), InvalidArgument);
  CHECK_THROWS_AS(laplacian_smooth(m, {.lambda = 0.0}), InvalidArgument);
  CHECK_THROWS_AS(laplacian_smooth(m, {.iterations = -1}), InvalidArgument);
  Progress p;
  p.cancel.cancel();
  CHECK_THROWS_AS(taubin_smooth(m, {}, p), Cancelled);
}
