#pragma once
// The test fixture library: meshes generated in code (grid, icosphere, cube with sharp creases,
// UV sphere, torus, capped cylinder, beveled box), volume, seeded noise, and the OpenMesh
// adapters (VF::mesh(), matrices(), transformed/translated/reversed). Every generator returns
// (V, F) matrices, the library's own mesh data; tests that need an OpenMesh TriMesh call .mesh().
// Closed generators give outward (counter-clockwise seen from outside) faces. Header-only,
// deterministic. Scene-model fixtures build on it in scene_fixtures.hpp.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <stdexcept>
#include <utility>
#include <vector>

#include "fairmesh/core/mesh.hpp"

namespace fixtures {

using fairmesh::Positions;
using fairmesh::Triangles;
using fairmesh::TriMesh;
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

/// A generated mesh: #V by 3 positions, #F by 3 triangles.
struct VF {
  Positions V;
  Triangles F;
  /// The same mesh as an OpenMesh TriMesh (for the OpenMesh-level tests).
  TriMesh mesh() const {
    Points P(static_cast<std::size_t>(V.rows()));
    for (Eigen::Index i = 0; i < V.rows(); ++i) P[static_cast<std::size_t>(i)] = V.row(i);
    Faces T(static_cast<std::size_t>(F.rows()));
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      T[static_cast<std::size_t>(f)] = {F(f, 0), F(f, 1), F(f, 2)};
    return make_mesh(P, T);
  }
};

inline TriMesh make_mesh(const VF& m) {
  return m.mesh();
}

inline VF to_vf(const Points& P, const Faces& T) {
  VF m;
  m.V.resize(static_cast<Eigen::Index>(P.size()), 3);
  for (std::size_t i = 0; i < P.size(); ++i)
    m.V.row(static_cast<Eigen::Index>(i)) = P[i].transpose();
  m.F.resize(static_cast<Eigen::Index>(T.size()), 3);
  for (std::size_t f = 0; f < T.size(); ++f)
    m.F.row(static_cast<Eigen::Index>(f)) << T[f][0], T[f][1], T[f][2];
  return m;
}

/// #V by 3 positions and #F by 3 faces of a TriMesh (non-deleted faces).
inline void to_matrices(const TriMesh& m, Positions& V, Triangles& F) {
  V = fairmesh::positions(m);
  F = fairmesh::triangles(m);
}

/// The same as one value.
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

/// The same on (V, F).
inline VF transformed(VF m, const Eigen::Matrix3d& A,
                      const Eigen::Vector3d& t = Eigen::Vector3d::Zero()) {
  for (Eigen::Index v = 0; v < m.V.rows(); ++v)
    m.V.row(v) = (A * Eigen::Vector3d(m.V.row(v).transpose()) + t).transpose();
  return m;
}

inline VF translated(const VF& m, const Eigen::Vector3d& t) {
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

/// (nx+1) x (ny+1) vertices on [0,sx] x [0,sy] in the z = 0 plane, 2 triangles per cell, facing
/// +z.
inline VF grid(int nx, int ny, double sx = 1.0, double sy = 1.0) {
  VF m;
  m.V.resize((nx + 1) * (ny + 1), 3);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) m.V.row(j * (nx + 1) + i) << sx * i / nx, sy * j / ny, 0.0;
  m.F.resize(2 * nx * ny, 3);
  int f = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      m.F.row(f++) << a, b, d;
      m.F.row(f++) << a, d, c;
    }
  return m;
}

/// Icosphere of radius r around `center` with `level` 1-to-4 subdivisions (10*4^level + 2
/// vertices), faces counter-clockwise seen from outside.
inline VF icosphere(int level, double r = 1.0,
                    const Eigen::Vector3d& center = Eigen::Vector3d::Zero()) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<std::array<int, 3>> g;
    for (auto [a, b, c] : f) {
      const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      g.push_back({a, ab, ca});
      g.push_back({b, bc, ab});
      g.push_back({c, ca, bc});
      g.push_back({ab, bc, ca});
    }
    f = std::move(g);
  }
  // outward whatever the table's winding (it is outward: a check, no swap happens)
  for (auto& t : f)
    if ((v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]).dot(v[t[0]] + v[t[1]] + v[t[2]]) < 0.0)
      std::swap(t[1], t[2]);
  VF m;
  m.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (std::size_t i = 0; i < v.size(); ++i)
    m.V.row(static_cast<Eigen::Index>(i)) = r * v[i].transpose();
  if (!center.isZero()) m.V.rowwise() += center.transpose();
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (std::size_t i = 0; i < f.size(); ++i)
    m.F.row(static_cast<Eigen::Index>(i)) << f[i][0], f[i][1], f[i][2];
  return m;
}

/// Axis-aligned cube [-h, h]^3 around `center` with each side an n x n grid of quads split into
/// two triangles; vertices shared along the 12 sharp crease edges and 8 corners. 6 n^2 + 2
/// vertices, 12 n^2 faces, outward faces.
inline VF cube(int n, double h = 1.0, const Eigen::Vector3d& center = Eigen::Vector3d::Zero()) {
  const int m = n + 1;
  std::map<int, int> index;
  Points V;
  const Eigen::Vector3d low = center - Eigen::Vector3d::Constant(h);
  auto vertex = [&](const Eigen::Vector3i& q) {
    const int key = (q.x() * m + q.y()) * m + q.z();
    auto it = index.find(key);
    if (it != index.end()) return it->second;
    V.push_back(low + q.cast<double>() * (2.0 * h / n));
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
  return to_vf(V, F);
}

/// cube(n, size / 2) moved to [0, size]^3.
inline VF corner_cube(int n = 1, double size = 1.0) {
  return cube(n, 0.5 * size, Eigen::Vector3d::Constant(0.5 * size));
}

/// Latitude-longitude sphere: `rings` latitude bands (>= 2), `segments` meridians
/// (>= 3), two poles. (rings - 1) * segments + 2 vertices.
inline VF uv_sphere(int rings, int segments, double radius = 1.0) {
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
  return to_vf(V, F);
}

/// Torus around the z axis: major radius R, minor radius r, nu segments around
/// the axis and nv around the tube. nu * nv vertices.
inline VF torus(double R, double r, int nu, int nv) {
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
  return to_vf(V, F);
}

/// Closed cylinder around the z axis, z in [0, height], with flat caps: the
/// side is a `segments` by `rings` grid, each cap `cap_rings` concentric rings
/// around a centre vertex (sharp creases along both rims). Outward faces.
inline VF capped_cylinder(double radius, double height, int segments, int rings, int cap_rings) {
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
  return to_vf(V, F);
}

/// The box [-a, a] x [-b, b] x [-c, c] with its 12 edges chamfered at 45
/// degrees (narrow flat strips of width about `bevel` * sqrt(2) between the
/// sides, sharp creases on both of their borders): cube(n) centred on the
/// origin, scaled to the box and pushed radially onto the chamfered solid.
/// `bevel` must be a multiple of every axis' grid spacing (2a/n, 2b/n, 2c/n)
/// for the creases to lie on grid lines.
inline VF beveled_box(int n, const Eigen::Vector3d& half, double bevel) {
  VF m = cube(n, 1.0);
  for (Eigen::Index v = 0; v < m.V.rows(); ++v) {
    Eigen::Vector3d p = Eigen::Vector3d(m.V.row(v).transpose()).cwiseProduct(half);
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
    m.V.row(v) = (t * p).transpose();
  }
  return m;
}

/// Signed volume of a closed triangle mesh (divergence theorem).
inline double volume(const Positions& V, const Triangles& F) {
  double v = 0.0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    v += V.row(F(f, 0)).dot(V.row(F(f, 1)).cross(V.row(F(f, 2)))) / 6.0;
  return v;
}

/// Deterministic standard normal deviates (splitmix64 + Box-Muller).
class Normal {
 public:
  explicit Normal(std::uint64_t seed) : state_(seed) {}
  double operator()() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = (static_cast<double>(next() >> 11) + 0.5) / 9007199254740992.0;
    const double u2 = (static_cast<double>(next() >> 11) + 0.5) / 9007199254740992.0;
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2 * M_PI * u2);
    has_spare_ = true;
    return r * std::cos(2 * M_PI * u2);
  }

 private:
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  std::uint64_t state_;
  double spare_ = 0;
  bool has_spare_ = false;
};

/// Adds isotropic Gaussian noise of standard deviation `sigma` to every vertex.
inline Positions noisy(const Positions& V, double sigma, std::uint64_t seed) {
  Normal g(seed);
  Positions W = V;
  for (Eigen::Index i = 0; i < W.rows(); ++i)
    for (int c = 0; c < 3; ++c) W(i, c) += sigma * g();
  return W;
}

}  // namespace fixtures
