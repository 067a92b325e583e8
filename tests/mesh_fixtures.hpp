#pragma once
// Meshes generated in code for the core tests: flat grids, icospheres, cubes,
// tori, and a seeded noise helper. Header-only, deterministic.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <utility>

#include "fairmesh/core/mesh.hpp"

namespace fixtures {

struct VF {
  fairmesh::Positions V;
  fairmesh::Triangles F;
};

/// (nx+1) x (ny+1) vertices on [0,sx] x [0,sy] in the z = 0 plane, 2 triangles per cell, facing
/// +z. The one grid generator: the TriMesh fixture (fairmesh::test::grid) is this mesh too.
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
/// vertices), faces counter-clockwise seen from outside. The one icosphere generator: the TriMesh
/// fixture (fairmesh::test::icosphere, fixtures.hpp) is this mesh too.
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

/// Axis-aligned cube [-h, h]^3 with each face an n x n grid (shared edges welded).
inline VF cube(int n, double h = 1.0) {
  VF m;
  std::map<std::array<long, 3>, int> index;
  std::vector<Eigen::Vector3d> pts;
  std::vector<std::array<int, 3>> tris;
  auto vertex = [&](const Eigen::Vector3d& p) {
    std::array<long, 3> key{std::lround(p.x() * 1e6), std::lround(p.y() * 1e6),
                            std::lround(p.z() * 1e6)};
    auto it = index.find(key);
    if (it != index.end()) return it->second;
    pts.push_back(p);
    return index[key] = static_cast<int>(pts.size()) - 1;
  };
  for (int axis = 0; axis < 3; ++axis)
    for (int side = -1; side <= 1; side += 2) {
      const int u = (axis + 1) % 3, w = (axis + 2) % 3;
      std::vector<int> ids((n + 1) * (n + 1));
      for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
          Eigen::Vector3d p;
          p[axis] = side * h;
          p[u] = -h + 2 * h * i / n;
          p[w] = -h + 2 * h * j / n;
          ids[j * (n + 1) + i] = vertex(p);
        }
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const int a = ids[j * (n + 1) + i], b = ids[j * (n + 1) + i + 1],
                    c = ids[(j + 1) * (n + 1) + i], d = ids[(j + 1) * (n + 1) + i + 1];
          if (side > 0) {
            tris.push_back({a, b, d});
            tris.push_back({a, d, c});
          } else {
            tris.push_back({a, d, b});
            tris.push_back({a, c, d});
          }
        }
    }
  m.V.resize(static_cast<Eigen::Index>(pts.size()), 3);
  for (std::size_t i = 0; i < pts.size(); ++i)
    m.V.row(static_cast<Eigen::Index>(i)) = pts[i].transpose();
  m.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (std::size_t i = 0; i < tris.size(); ++i)
    m.F.row(static_cast<Eigen::Index>(i)) << tris[i][0], tris[i][1], tris[i][2];
  return m;
}

/// Signed volume of a closed triangle mesh (divergence theorem).
inline double volume(const fairmesh::Positions& V, const fairmesh::Triangles& F) {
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
inline fairmesh::Positions noisy(const fairmesh::Positions& V, double sigma, std::uint64_t seed) {
  Normal g(seed);
  fairmesh::Positions W = V;
  for (Eigen::Index i = 0; i < W.rows(); ++i)
    for (int c = 0; c < 3; ++c) W(i, c) += sigma * g();
  return W;
}

}  // namespace fixtures
