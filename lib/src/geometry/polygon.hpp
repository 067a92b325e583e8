#pragma once
// Private: measures of one triangle and of one polygon, shared by every module
// that needs them (metrics, simplify, improve, subdivision, the glTF writer, the
// fit stage, the C API): the smallest angle, the radius ratio, the Newell area
// vector, the triangulation of polygon faces and the key of an undirected edge.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace fairmesh::detail {

/// The smallest of three corner angles given as |u x v| (all > 0) and u . v per
/// corner. atan2(s, d) falls as the cotangent d / s rises: only the corners whose
/// cotangent is within far more than rounding of the largest one can be the
/// smallest angle, so atan2 runs once or twice instead of three times and the
/// minimum is the same value. With a floor (cot_floor = 1 / tan(floor)): when
/// every cotangent is below cot_floor by far more than rounding, every angle is
/// clearly wider than the floor and `floor` is returned without atan2.
inline double smallest_corner_angle(const double (&sine)[3], const double (&cosine)[3],
                                    double floor = 0.0,
                                    double cot_floor = std::numeric_limits<double>::infinity()) {
  double cot = -std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) cot = std::max(cot, cosine[k] / sine[k]);
  if (cot < cot_floor - 1e-9 * (1.0 + std::abs(cot_floor))) return floor;
  const double near = cot - 1e-9 * (1.0 + std::abs(cot));
  double best = M_PI;
  for (int k = 0; k < 3; ++k)
    if (cosine[k] / sine[k] >= near) best = std::min(best, std::atan2(sine[k], cosine[k]));
  return best;
}

/// Smallest angle of triangle (a, b, c), radians, each corner's angle as
/// atan2(|u x v|, u . v); 0 when a corner's cross product is zero or not a
/// number (a zero-length edge, a flat corner: a degenerate triangle).
inline double triangle_min_angle_rad(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                     const Eigen::Vector3d& c) {
  const Eigen::Vector3d p[3] = {a, b, c};
  double sine[3], cosine[3];  // |u x v| and u . v at each corner
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d u = p[(k + 1) % 3] - p[k], v = p[(k + 2) % 3] - p[k];
    sine[k] = u.cross(v).norm();
    if (!(sine[k] > 0)) return 0.0;
    cosine[k] = u.dot(v);
  }
  return smallest_corner_angle(sine, cosine);
}

/// The smallest angle and the radius ratio of one triangle at once, with the same
/// values as triangle_min_angle_rad() and triangle_radius_ratio_unclamped() (the
/// same operations on the same operands), for loops that need both. With a `floor`
/// (radians, cot_floor = 1 / tan(floor)), an angle clearly wider than the floor at
/// every corner (cotangents below cot_floor by far more than rounding) skips atan2
/// and gives min_angle = floor: a caller that only compares the smallest angle
/// with thresholds at or below the floor, or uses min(0, angle - floor), gets the
/// same answers.
struct TriangleShape {
  double min_angle = 0;     ///< radians; 0 for a degenerate triangle
  double radius_ratio = 0;  ///< unclamped
};

inline TriangleShape triangle_shape(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                    const Eigen::Vector3d& c, double floor = 0.0,
                                    double cot_floor = std::numeric_limits<double>::infinity()) {
  const Eigen::Vector3d p[3] = {a, b, c};
  double sine[3], cosine[3];
  bool degenerate = false;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d u = p[(k + 1) % 3] - p[k], v = p[(k + 2) % 3] - p[k];
    sine[k] = u.cross(v).norm();
    if (!(sine[k] > 0)) degenerate = true;
    cosine[k] = u.dot(v);
  }
  TriangleShape out;
  // the radius ratio as triangle_radius_ratio_unclamped: twice the area from the
  // corner opposite the longest edge, which is sine[k] of that corner
  const Eigen::Vector3d ea = c - b, eb = a - c, ec = b - a;
  const double sa = ea.squaredNorm(), sb = eb.squaredNorm(), sc = ec.squaredNorm();
  const double area2 = sa >= sb && sa >= sc ? sine[0] : sb >= sc ? sine[1] : sine[2];
  const double la = ea.norm(), lb = eb.norm(), lc = ec.norm();
  const double denominator = (la + lb + lc) * la * lb * lc;
  out.radius_ratio = denominator > 0 ? 4.0 * area2 * area2 / denominator : 0.0;
  if (!degenerate) out.min_angle = smallest_corner_angle(sine, cosine, floor, cot_floor);
  return out;
}

/// Twice the area of triangle (a, b, c), from the corner opposite the longest
/// edge (the best-conditioned cross product).
inline double twice_area(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                         const Eigen::Vector3d& c) {
  const double la = (c - b).squaredNorm(), lb = (a - c).squaredNorm(), lc = (b - a).squaredNorm();
  if (la >= lb && la >= lc) return (b - a).cross(c - a).norm();
  if (lb >= lc) return (c - b).cross(a - b).norm();
  return (a - c).cross(b - c).norm();
}

/// Radius ratio 2 r_in / r_circ = 16 A^2 / (perimeter * la * lb * lc) of a
/// triangle: 1 equilateral, 0 degenerate (and for a zero-length edge). Not
/// clamped: rounding may give slightly more than 1.
inline double triangle_radius_ratio_unclamped(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                              const Eigen::Vector3d& c) {
  const double la = (c - b).norm(), lb = (a - c).norm(), lc = (b - a).norm();
  const double denominator = (la + lb + lc) * la * lb * lc;
  const double area2 = twice_area(a, b, c);
  return denominator > 0 ? 4.0 * area2 * area2 / denominator : 0.0;
}

/// Newell's area vector of the polygon point(0), ..., point(n - 1): the sum of
/// point(k) x point(k + 1), twice the area times the unit normal for a planar
/// polygon, robust for others (zero for fewer than 3 corners).
template <class PointFn>
Eigen::Vector3d newell_normal(std::uint32_t n, PointFn&& point) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::uint32_t k = 0; k < n; ++k) {
    const Eigen::Vector3d a = point(k), b = point((k + 1) % n);
    sum += a.cross(b);
  }
  return sum;
}

/// The one polygon triangulation of the library, for faces stored as face sizes
/// and one flat corner list: fn(face, c0, c1, c2) for the triangles of every
/// face, with corner indices into the flat list. A face of n corners gives the
/// fan (first, k, k + 1); a quad for which split13(first corner) is true is cut
/// along its other diagonal instead, (0, 1, 3) and (1, 2, 3). Faces with fewer
/// than 3 corners give none; an empty face_sizes means a triangle list.
template <class SplitFn, class Fn>
void for_each_polygon_triangle(const std::vector<std::uint32_t>& face_sizes,
                               std::size_t corner_count, SplitFn&& split13, Fn&& fn) {
  if (face_sizes.empty()) {
    for (std::size_t t = 0; t + 2 < corner_count; t += 3) fn(t / 3, t, t + 1, t + 2);
    return;
  }
  std::size_t at = 0;
  for (std::size_t f = 0; f < face_sizes.size(); ++f) {
    const std::uint32_t n = face_sizes[f];
    if (n == 4 && split13(at)) {
      fn(f, at, at + 1, at + 3);
      fn(f, at + 1, at + 2, at + 3);
    } else {
      for (std::uint32_t k = 1; k + 1 < n; ++k) fn(f, at, at + k, at + k + 1);
    }
    at += n;
  }
}

/// Fan triangulation (first, k, k + 1) of every face: for_each_polygon_triangle
/// with every quad cut along its first diagonal.
template <class Fn>
void for_each_fan_triangle(const std::vector<std::uint32_t>& face_sizes, std::size_t corner_count,
                           Fn&& fn) {
  for_each_polygon_triangle(
      face_sizes, corner_count, [](std::size_t) { return false; }, std::forward<Fn>(fn));
}

/// Key of the undirected edge (a, b) for hashing and sorting: the smaller
/// vertex index in the high 32 bits.
inline std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) {
  if (a > b) std::swap(a, b);
  return (std::uint64_t{a} << 32) | b;
}

/// Faces folded against their neighbourhood: per face f, the sum of the
/// doubled-area normals of the faces at its corners (f itself excluded) points
/// against f's own. A noisy scan or a broken export has such faces; a stage
/// that turns them back is not at fault (the guard exempts them, compare counts
/// them apart). `normal(f)` gives face f's doubled-area normal, `corner(f, k)`
/// its k-th vertex (0 <= vertex < vertex_count).
template <class NormalFn, class CornerFn>
std::vector<char> folded_against_neighbours(std::size_t vertex_count, std::size_t face_count,
                                            NormalFn&& normal, CornerFn&& corner) {
  std::vector<Eigen::Vector3d> fn(face_count), vn(vertex_count, Eigen::Vector3d::Zero());
  for (std::size_t f = 0; f < face_count; ++f) {
    fn[f] = normal(f);
    for (int k = 0; k < 3; ++k) vn[static_cast<std::size_t>(corner(f, k))] += fn[f];
  }
  std::vector<char> folded(face_count, 0);
  for (std::size_t f = 0; f < face_count; ++f) {
    Eigen::Vector3d m = -3.0 * fn[f];
    for (int k = 0; k < 3; ++k) m += vn[static_cast<std::size_t>(corner(f, k))];
    folded[f] = m.dot(fn[f]) < 0.0;
  }
  return folded;
}

}  // namespace fairmesh::detail
