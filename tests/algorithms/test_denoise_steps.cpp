// The steps of denoise() (lib/src/algorithms/denoise/denoise_steps.hpp) called
// one at a time on small meshes built here: the topology, the noise estimate
// and pass 1's problem.

#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "algorithms/denoise/denoise_steps.hpp"
#include "fixtures.hpp"

using namespace fairmesh;

TEST_CASE("denoise steps: the noise estimate is sigma on a noisy plane and 0 on a clean one") {
  const int cells = 60;
  const fixtures::VF plane = fixtures::grid(cells, cells);  // edge length 1/60
  const DenoiseOptions options;
  const DenoiseConstraints given;
  const Progress progress;
  const std::vector<Positions> shapes;

  detail::DenoiseState clean(plane.V, plane.F, options, given, progress, shapes);
  detail::analyse_topology(clean);
  CHECK(clean.out.report.boundary_vertices == 4 * cells);
  CHECK_FALSE(clean.out.report.closed);
  CHECK(clean.out.report.mean_edge_length > 1.0 / cells);
  const detail::NoiseEstimate none =
      detail::estimate_noise(plane.V, plane.F, clean.topo, clean.on_boundary);
  CHECK(none.sigma == 0.0);
  CHECK(none.signal == 0.0);

  // Gaussian noise along the plane's normal, sigma = 0.2 edge lengths
  const double sigma = 0.2 / cells;
  Positions noisy = plane.V;
  fixtures::Normal gauss(17);
  for (Eigen::Index i = 0; i < noisy.rows(); ++i) noisy(i, 2) += sigma * gauss();
  detail::DenoiseState s(noisy, plane.F, options, given, progress, shapes);
  detail::analyse_topology(s);
  const detail::NoiseEstimate est = detail::estimate_noise(noisy, plane.F, s.topo, s.on_boundary);
  MESSAGE("estimate " << est.sigma / sigma << " x sigma, signal " << est.signal / sigma
                      << " x sigma");
  CHECK(est.sigma == doctest::Approx(sigma).epsilon(0.1));
  CHECK(est.signal < 0.3 * sigma);  // a plane has no umbrella of its own
  // choose_lambda reports the same estimate and, without creases, an adaptive lambda
  detail::choose_lambda(s);
  CHECK(s.out.report.noise_sigma == est.sigma);
  CHECK(s.out.report.lambda_adaptive);
}

TEST_CASE("denoise steps: pass 1's problem pins a fixed boundary and weights the faces by lambda") {
  const int cells = 6;
  const fixtures::VF plane = fixtures::grid(cells, cells);
  DenoiseOptions options;
  options.features = FeatureMode::off;
  options.lambda = 0.25;
  const DenoiseConstraints given;
  const Progress progress;
  const std::vector<Positions> shapes;
  detail::DenoiseState s(plane.V, plane.F, options, given, progress, shapes);
  detail::analyse_topology(s);
  detail::find_features(s);
  CHECK(s.feat.crease_edges.empty());
  detail::classify_vertices(s);
  const Problem p = detail::build_problem(s);
  CHECK(p.vertex_count == (cells + 1) * (cells + 1));
  CHECK(p.pinned.size() == 4 * cells);  // BoundaryMode::fixed
  CHECK(s.pass1_pins == p.pinned);
  CHECK(s.out.report.pinned_vertices == p.pinned.size());
  CHECK(p.vertices.empty());  // no corners, creases or smooth boundary
  REQUIRE(p.faces.size() == static_cast<std::size_t>(plane.F.rows()));
  for (const auto& f : p.faces) CHECK(f.weight == 0.25);
  CHECK(p.laplacian.rows() == p.vertex_count);
}
