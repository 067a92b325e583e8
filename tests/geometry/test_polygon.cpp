// The shared triangle and polygon measures (lib/src/geometry/polygon.hpp).
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <cstdint>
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

// triangle_shape gives the two measures' values bit for bit, and with a floor it gives
// the floor exactly for triangles clearly wider than it at every corner: the improve
// polish's comparisons with thresholds at or below the floor are unchanged.
TEST_CASE("polygon: triangle_shape equals the smallest angle and the radius ratio") {
  std::uint64_t state = 12345;
  auto uniform = [&] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) * 0x1.0p-53;
  };
  const double floor = 30.0 * M_PI / 180, cot_floor = std::cos(floor) / std::sin(floor);
  int floored = 0, exact = 0;
  for (int i = 0; i < 20000; ++i) {
    Vector3d p[3];
    for (auto& x : p) x = Vector3d(uniform(), uniform(), 0.1 * uniform());
    if (i % 100 == 0) p[2] = p[0] + 0.5 * (p[1] - p[0]);  // collinear
    if (i % 101 == 0) p[2] = p[1];                        // a zero-length edge
    const double angle = triangle_min_angle_rad(p[0], p[1], p[2]);
    const double ratio = triangle_radius_ratio_unclamped(p[0], p[1], p[2]);
    const TriangleShape plain = triangle_shape(p[0], p[1], p[2]);
    CHECK(plain.min_angle == angle);
    CHECK(plain.radius_ratio == ratio);
    const TriangleShape f = triangle_shape(p[0], p[1], p[2], floor, cot_floor);
    CHECK(f.radius_ratio == ratio);
    if (f.min_angle == angle) {
      ++exact;
    } else {
      ++floored;
      CHECK(f.min_angle == floor);
      CHECK(angle > floor);
    }
    CHECK((f.min_angle < floor) == (angle < floor));
    CHECK(std::min(0.0, f.min_angle - floor) == std::min(0.0, angle - floor));
  }
  CHECK(floored > 1000);  // the shortcut is taken
  CHECK(exact > 1000);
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
