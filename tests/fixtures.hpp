#pragma once
// TriMesh fixtures generated in code, shared by the test files: icosphere, UV
// sphere, cube with subdivided faces (sharp creases), flat grid, torus, capped
// cylinder, beveled box (narrow chamfer strips between creases), plus
// conversions between TriMesh and (V, F) matrices. All closed generators give
// consistently outward-oriented (counter-clockwise seen from outside) faces.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <utility>
#include <vector>

#include "fairmesh/core/mesh.hpp"
#include "mesh_fixtures.hpp"

namespace fairmesh::test {

using Faces = std::vector<std::array<int, 3>>;
using Points = std::vector<Eigen::Vector3d>;

/// A TriMesh from positions and triangles (throws if OpenMesh rejects a face).
inline TriMesh make_mesh(const Points& V, const Faces& F) {
  TriMesh m;
  std::vector<TriMesh::VertexHandle> vh;
  vh.reserve(V.size());
  for (const auto& p : V) vh.push_back(m.add_vertex(TriMesh::Point(p.x(), p.y(), p.z())));
  for (const auto& f : F) {
    const auto fh =
        m.add_face(vh[static_cast<std::size_t>(f[0])], vh[static_cast<std::size_t>(f[1])],
                   vh[static_cast<std::size_t>(f[2])]);
    if (!fh.is_valid()) throw std::runtime_error("fixtures: OpenMesh rejected a face");
  }
  return m;
}

/// A TriMesh from a (V, F) fixture of mesh_fixtures.hpp.
inline TriMesh make_mesh(const fixtures::VF& m) {
  Points V(static_cast<std::size_t>(m.V.rows()));
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) V[static_cast<std::size_t>(i)] = m.V.row(i);
  Faces F(static_cast<std::size_t>(m.F.rows()));
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    F[static_cast<std::size_t>(f)] = {m.F(f, 0), m.F(f, 1), m.F(f, 2)};
  return make_mesh(V, F);
}

/// #V by 3 positions and #F by 3 faces of a TriMesh (non-deleted faces).
inline void to_matrices(const TriMesh& m, Positions& V, Triangles& F) {
  V = positions(m);
  F = triangles(m);
}

/// The same as one value.
using fixtures::VF;
inline VF matrices(const TriMesh& m) {
  VF r;
  to_matrices(m, r.V, r.F);
  return r;
}

/// Applies x -> A x + t to every vertex.
inline TriMesh transformed(TriMesh m, const Eigen::Matrix3d& A,
                           const Eigen::Vector3d& t = Eigen::Vector3d::Zero()) {
  for (const auto vh : m.vertices()) {
    const auto& p = m.point(vh);
    const Eigen::Vector3d q = A * Eigen::Vector3d(p[0], p[1], p[2]) + t;
    m.set_point(vh, TriMesh::Point(q.x(), q.y(), q.z()));
  }
  return m;
}

inline TriMesh translated(const TriMesh& m, const Eigen::Vector3d& t) {
  return transformed(m, Eigen::Matrix3d::Identity(), t);
}

/// Reverses the winding of every face (normals point inward afterwards).
inline TriMesh reversed(const TriMesh& m) {
  Points V;
  for (const auto vh : m.vertices()) {
    const auto& p = m.point(vh);
    V.emplace_back(p[0], p[1], p[2]);
  }
  Faces F;
  for (const auto fh : m.faces()) {
    std::array<int, 3> c{};
    int k = 0;
    for (const auto v : m.fv_range(fh)) c[static_cast<std::size_t>(k++)] = v.idx();
    F.push_back({c[0], c[2], c[1]});
  }
  return make_mesh(V, F);
}

/// Icosahedron refined `subdivisions` times by 1-to-4 splits, vertices projected
/// onto the sphere of `radius` around `center`. 10 * 4^n + 2 vertices. The mesh of
/// fixtures::icosphere (mesh_fixtures.hpp) as a TriMesh.
inline TriMesh icosphere(int subdivisions, double radius = 1.0,
                         const Eigen::Vector3d& center = Eigen::Vector3d::Zero()) {
  return make_mesh(fixtures::icosphere(subdivisions, radius, center));
}

/// Latitude-longitude sphere: `rings` latitude bands (>= 2), `segments` meridians
/// (>= 3), two poles. (rings - 1) * segments + 2 vertices.
inline TriMesh uv_sphere(int rings, int segments, double radius = 1.0) {
  Points V;
  V.emplace_back(0, 0, radius);
  for (int i = 1; i < rings; ++i) {
    const double th = M_PI * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double ph = 2.0 * M_PI * j / segments;
      V.emplace_back(radius * std::sin(th) * std::cos(ph), radius * std::sin(th) * std::sin(ph),
                     radius * std::cos(th));
    }
  }
  V.emplace_back(0, 0, -radius);
  const int south = static_cast<int>(V.size()) - 1;
  auto ring = [&](int i, int j) { return 1 + (i - 1) * segments + (j % segments); };
  Faces F;
  for (int j = 0; j < segments; ++j) F.push_back({0, ring(1, j), ring(1, j + 1)});
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      F.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      F.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  for (int j = 0; j < segments; ++j)
    F.push_back({ring(rings - 1, j), south, ring(rings - 1, j + 1)});
  return make_mesh(V, F);
}

/// The cube [0, size]^3 with each face an n by n grid of quads split into two
/// triangles; vertices are shared along the 12 sharp crease edges and 8 corners.
/// 6 n^2 + 2 vertices, 12 n^2 faces.
inline TriMesh cube(int n = 1, double size = 1.0) {
  const int m = n + 1;
  std::map<int, int> index;
  Points V;
  auto vertex = [&](const Eigen::Vector3i& q) {
    const int key = (q.x() * m + q.y()) * m + q.z();
    auto it = index.find(key);
    if (it != index.end()) return it->second;
    V.push_back(q.cast<double>() * (size / n));
    index.emplace(key, static_cast<int>(V.size()) - 1);
    return static_cast<int>(V.size()) - 1;
  };
  const Eigen::Vector3i X(1, 0, 0), Y(0, 1, 0), Z(0, 0, 1), O(0, 0, 0);
  // origin, du, dv with du x dv = outward normal
  const std::array<std::array<Eigen::Vector3i, 3>, 6> sides = {
      {{O, Z, Y}, {X * n, Y, Z}, {O, X, Z}, {Y * n, Z, X}, {O, Y, X}, {Z * n, X, Y}}};
  Faces F;
  for (const auto& s : sides)
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const int p00 = vertex(s[0] + s[1] * i + s[2] * j);
        const int p10 = vertex(s[0] + s[1] * (i + 1) + s[2] * j);
        const int p11 = vertex(s[0] + s[1] * (i + 1) + s[2] * (j + 1));
        const int p01 = vertex(s[0] + s[1] * i + s[2] * (j + 1));
        F.push_back({p00, p10, p11});
        F.push_back({p00, p11, p01});
      }
  return make_mesh(V, F);
}

/// Flat grid in the plane z = 0 over [0, width] x [0, height], nx by ny quads
/// split along one diagonal, faces facing +z. (nx + 1)(ny + 1) vertices. The mesh
/// of fixtures::grid (mesh_fixtures.hpp) as a TriMesh.
inline TriMesh grid(int nx, int ny, double width = 1.0, double height = 1.0) {
  return make_mesh(fixtures::grid(nx, ny, width, height));
}

/// Torus around the z axis: major radius R, minor radius r, nu segments around
/// the axis and nv around the tube. nu * nv vertices.
inline TriMesh torus(double R, double r, int nu, int nv) {
  Points V;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2.0 * M_PI * i / nu, v = 2.0 * M_PI * j / nv;
      V.emplace_back((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u),
                     r * std::sin(v));
    }
  auto id = [&](int i, int j) { return (i % nu) * nv + (j % nv); };
  Faces F;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      F.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      F.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return make_mesh(V, F);
}

/// Closed cylinder around the z axis, z in [0, height], with flat caps: the
/// side is a `segments` by `rings` grid, each cap `cap_rings` concentric rings
/// around a centre vertex (sharp creases along both rims). Outward faces.
inline TriMesh capped_cylinder(double radius, double height, int segments, int rings,
                               int cap_rings) {
  Points V;
  auto ring_point = [&](double r, int k, double z) {
    const double a = 2.0 * M_PI * k / segments;
    return Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z);
  };
  // side rows j = 0..rings (row 0 is the bottom rim, row `rings` the top rim)
  for (int j = 0; j <= rings; ++j)
    for (int k = 0; k < segments; ++k) V.push_back(ring_point(radius, k, height * j / rings));
  auto side = [&](int j, int k) { return j * segments + (k % segments); };
  Faces F;
  for (int j = 0; j < rings; ++j)
    for (int k = 0; k < segments; ++k) {
      F.push_back({side(j, k), side(j, k + 1), side(j + 1, k + 1)});
      F.push_back({side(j, k), side(j + 1, k + 1), side(j + 1, k)});
    }
  // caps: ring c = 0 is the rim, c = cap_rings the centre
  for (int top = 0; top < 2; ++top) {
    const double z = top ? height : 0.0;
    std::vector<int> prev(static_cast<std::size_t>(segments));
    for (int k = 0; k < segments; ++k) prev[static_cast<std::size_t>(k)] = side(top ? rings : 0, k);
    for (int c = 1; c <= cap_rings; ++c) {
      std::vector<int> cur(static_cast<std::size_t>(segments));
      if (c == cap_rings) {
        V.emplace_back(0.0, 0.0, z);
        std::fill(cur.begin(), cur.end(), static_cast<int>(V.size()) - 1);
      } else {
        for (int k = 0; k < segments; ++k) {
          V.push_back(ring_point(radius * (cap_rings - c) / cap_rings, k, z));
          cur[static_cast<std::size_t>(k)] = static_cast<int>(V.size()) - 1;
        }
      }
      for (int k = 0; k < segments; ++k) {
        const auto k0 = static_cast<std::size_t>(k),
                   k1 = static_cast<std::size_t>((k + 1) % segments);
        // bottom cap faces -z (clockwise seen from +z), top cap +z
        auto tri = [&](int a, int b, int d) {
          if (top)
            F.push_back({a, b, d});
          else
            F.push_back({a, d, b});
        };
        if (c == cap_rings) {
          tri(prev[k0], prev[k1], cur[k0]);
        } else {
          tri(prev[k0], prev[k1], cur[k1]);
          tri(prev[k0], cur[k1], cur[k0]);
        }
      }
      prev = cur;
    }
  }
  return make_mesh(V, F);
}

/// The box [-a, a] x [-b, b] x [-c, c] with its 12 edges chamfered at 45
/// degrees (narrow flat strips of width about `bevel` * sqrt(2) between the
/// sides, sharp creases on both of their borders): cube(n) centred on the
/// origin, scaled to the box and pushed radially onto the chamfered solid.
/// `bevel` must be a multiple of every axis' grid spacing (2a/n, 2b/n, 2c/n)
/// for the creases to lie on grid lines.
inline TriMesh beveled_box(int n, const Eigen::Vector3d& half, double bevel) {
  TriMesh m = cube(n, 2.0);
  for (auto v : m.vertices()) {
    const auto q = m.point(v);
    Eigen::Vector3d p = Eigen::Vector3d(q[0] - 1.0, q[1] - 1.0, q[2] - 1.0).cwiseProduct(half);
    // largest t with t p inside every bounding plane: the 6 sides and the 12
    // chamfers s_i x_i / h_i + s_j x_j / h_j <= 2 - bevel / h (h per pair)
    double t = std::numeric_limits<double>::infinity();
    for (int i = 0; i < 3; ++i)
      if (std::abs(p(i)) > 0) t = std::min(t, half(i) / std::abs(p(i)));
    for (int i = 0; i < 3; ++i)
      for (int j = i + 1; j < 3; ++j) {
        const double d = std::abs(p(i)) + std::abs(p(j));
        const double lim = half(i) + half(j) - bevel;
        // chamfer plane |x_i| + |x_j| = h_i + h_j - bevel (45 degrees)
        if (d > 0) t = std::min(t, lim / d);
      }
    p *= t;
    m.set_point(v, TriMesh::Point(p.x(), p.y(), p.z()));
  }
  return m;
}

}  // namespace fairmesh::test
