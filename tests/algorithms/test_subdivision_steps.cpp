// The steps of the subdivision module (lib/src/algorithms/subdivision/*_internal.hpp)
// called on their own on tiny meshes built here.

#include <doctest/doctest.h>

#include "algorithms/subdivision/cage_fitting_internal.hpp"

using namespace fairmesh;

TEST_CASE("cage fitting steps: target samples are the used vertices weighted by vertex area") {
  // two right triangles of a unit square (area 1/2 each) and an unused vertex 4
  Positions V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 5, 5, 5;
  Triangles F(2, 3);
  F << 0, 1, 2, 0, 2, 3;
  CHECK(detail::target_area(V, F) == doctest::Approx(1.0));

  const detail::TargetSamples all = detail::target_samples(V, F, 0);
  REQUIRE(all.points.rows() == 4);
  REQUIRE(all.weights.size() == 4);
  // vertex areas 1/3, 1/6, 1/3, 1/6 of a total 1
  CHECK(all.weights[0] == doctest::Approx(1.0 / 3.0));
  CHECK(all.weights[1] == doctest::Approx(1.0 / 6.0));
  CHECK(all.weights[2] == doctest::Approx(1.0 / 3.0));
  CHECK(all.weights[3] == doctest::Approx(1.0 / 6.0));
  CHECK(all.points(2, 0) == 1.0);
  CHECK(all.points(2, 1) == 1.0);

  // at most 2 samples: every second used vertex (0 and 2), renormalised
  const detail::TargetSamples few = detail::target_samples(V, F, 2);
  REQUIRE(few.points.rows() == 2);
  CHECK(few.points(1, 0) == 1.0);
  CHECK(few.points(1, 1) == 1.0);
  CHECK(few.weights[0] == doctest::Approx(0.5));
  CHECK(few.weights[1] == doctest::Approx(0.5));
}
