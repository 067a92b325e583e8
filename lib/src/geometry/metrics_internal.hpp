#pragma once
// Small geometric helpers on TriMesh shared by metrics, baselines and noise.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>

#include "fairmesh/core/mesh.hpp"
#include "geometry/polygon.hpp"

namespace fairmesh::detail {

inline Eigen::Vector3d point(const TriMesh& mesh, OpenMesh::VertexHandle v) {
  const auto& p = mesh.point(v);
  return {p[0], p[1], p[2]};
}

/// Corner positions (and indices) of a face; false unless it has exactly 3.
inline bool corners(const TriMesh& mesh, OpenMesh::FaceHandle f, Eigen::Vector3d& a,
                    Eigen::Vector3d& b, Eigen::Vector3d& c, int* idx = nullptr) {
  Eigen::Vector3d* out[3] = {&a, &b, &c};
  int k = 0;
  for (const auto vh : mesh.fv_range(f)) {
    if (k == 3) return false;
    if (idx) idx[k] = vh.idx();
    *out[k++] = point(mesh, vh);
  }
  return k == 3;
}

/// 2 * area <= tolerance * (longest edge)^2 (always true for zero-length edges).
inline bool is_degenerate(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          const Eigen::Vector3d& c, double tolerance) {
  const double l2 = std::max({(c - b).squaredNorm(), (a - c).squaredNorm(), (b - a).squaredNorm()});
  return !(twice_area(a, b, c) > tolerance * l2) || a == b || b == c || c == a;
}

}  // namespace fairmesh::detail
