// The shared triangle and polygon measures (lib/src/geometry/polygon.hpp).
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <vector>

#include "geometry/polygon.hpp"

using namespace fairmesh::detail;
using Eigen::Vector3d;

TEST_CASE("polygon: smallest angle in radians") {
  const Vector3d a(0, 0, 0), b(1, 0, 0), c(0.5, std::sqrt(3.0) / 2, 0), r(0, 1, 0);
  CHECK(triangle_min_angle_rad(a, b, c) == doctest::Approx(M_PI / 3));
  CHECK(triangle_min_angle_rad(a, b, r) == doctest::Approx(M_PI / 4));
  // 3-4-5 right triangle: the smallest angle is atan(3/4)
  CHECK(triangle_min_angle_rad(a, Vector3d(4, 0, 0), Vector3d(0, 3, 0)) ==
        doctest::Approx(std::atan(0.75)));
  // degenerate: a zero-length edge, collinear corners
  CHECK(triangle_min_angle_rad(a, a, b) == 0.0);
  CHECK(triangle_min_angle_rad(a, b, Vector3d(2, 0, 0)) == 0.0);
}

TEST_CASE("polygon: twice the area and the radius ratio") {
  const Vector3d a(0, 0, 0), b(1, 0, 0), c(0.5, std::sqrt(3.0) / 2, 0), r(0, 1, 0);
  CHECK(twice_area(a, b, r) == doctest::Approx(1.0));
  CHECK(twice_area(a, Vector3d(4, 0, 0), Vector3d(0, 3, 0)) == doctest::Approx(12.0));
  CHECK(triangle_radius_ratio_unclamped(a, b, c) == doctest::Approx(1.0));
  // right isosceles: 2 (sqrt 2 - 1)
  CHECK(triangle_radius_ratio_unclamped(a, b, r) == doctest::Approx(2 * (std::sqrt(2.0) - 1)));
  CHECK(triangle_radius_ratio_unclamped(a, a, b) == 0.0);
  CHECK(triangle_radius_ratio_unclamped(a, b, Vector3d(2, 0, 0)) == 0.0);
}

TEST_CASE("polygon: Newell area vector") {
  // unit square in the xy plane, counter-clockwise: +z, twice the area
  const std::array<Vector3d, 4> square = {Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(1, 1, 0),
                                          Vector3d(0, 1, 0)};
  const Vector3d n = newell_normal(4, [&](std::uint32_t k) { return square[k]; });
  CHECK(n.x() == doctest::Approx(0.0));
  CHECK(n.y() == doctest::Approx(0.0));
  CHECK(n.z() == doctest::Approx(2.0));
  // a 2 x 3 rectangle in the yz plane, clockwise seen from +x: -x, 12
  const std::array<Vector3d, 4> rect = {Vector3d(5, 0, 0), Vector3d(5, 0, 3), Vector3d(5, 2, 3),
                                        Vector3d(5, 2, 0)};
  const Vector3d m = newell_normal(4, [&](std::uint32_t k) { return rect[k]; });
  CHECK(m.x() == doctest::Approx(-12.0));
  CHECK(m.y() == doctest::Approx(0.0));
  CHECK(m.z() == doctest::Approx(0.0));
  CHECK(newell_normal(2, [&](std::uint32_t k) { return square[k]; }).norm() == 0.0);
}

TEST_CASE("polygon: fan triangles of polygon faces") {
  std::vector<std::array<std::size_t, 4>> got;
  auto record = [&](std::size_t f, std::size_t a, std::size_t b, std::size_t c) {
    got.push_back({f, a, b, c});
  };
  // a triangle, a quad, a degenerate 2-gon and a pentagon
  for_each_fan_triangle({3, 4, 2, 5}, 14, record);
  const std::vector<std::array<std::size_t, 4>> want = {
      {0, 0, 1, 2}, {1, 3, 4, 5}, {1, 3, 5, 6}, {3, 9, 10, 11}, {3, 9, 11, 12}, {3, 9, 12, 13}};
  CHECK(got == want);
  got.clear();
  for_each_fan_triangle({}, 7, record);  // a triangle list (a trailing corner ignored)
  const std::vector<std::array<std::size_t, 4>> list = {{0, 0, 1, 2}, {1, 3, 4, 5}};
  CHECK(got == list);
}
