#pragma once
// A UV-mapped torus made of two glTF primitives, as exporters write it (shared
// by the simplify/improve mesh and CLI tests). Header-only, deterministic.

#include <cmath>
#include <map>
#include <tuple>

#include "fairmesh/scene/scene.hpp"

namespace fixtures::uv_torus {

constexpr double kR = 2.0, kr = 0.7;
constexpr int kN = 48, kM = 24;    // quads around the major / minor circle
constexpr int kSeam = 3 * kN / 4;  // the u seam column (inside primitive 1)

// A torus (kN x kM quads) as an exporter writes it: two primitives (major angle [0, pi] and
// [pi, 2 pi], so two primitive borders), each with TEXCOORD_0 and NORMAL. The
// UV seams: u jumps from 1 to 0 at column kSeam (inside primitive 1), v at the
// minor angle 0 (across both). Seam and border positions are bit-identical
// copies, so welding joins them.
inline fairmesh::Mesh seamed_torus(int kN = uv_torus::kN, int kM = uv_torus::kM) {
  const int kSeam = 3 * kN / 4;  // the u seam column (inside primitive 1)
  fairmesh::Mesh mesh;
  mesh.name = "torus";
  mesh.source_mesh = 0;
  for (int p = 0; p < 2; ++p) {
    fairmesh::Primitive prim;
    prim.source_primitive = p;
    fairmesh::AttributeStream pos{.name = "POSITION", .components = 3};
    fairmesh::AttributeStream nrm{.name = "NORMAL", .components = 3};
    fairmesh::AttributeStream uv{.name = "TEXCOORD_0", .components = 2};
    std::map<std::tuple<int, int, double, double>, std::uint32_t> index;
    auto vertex = [&](int qi, int i, int j) {
      const int ii = i % kN, jj = j % kM;
      double u = static_cast<double>(((ii - kSeam) % kN + kN) % kN) / kN;
      if (u == 0 && i > qi) u = 1;  // the right-hand corner of the quad left of the seam
      const double v = static_cast<double>(j) / kM;
      const auto key = std::make_tuple(ii, jj, u, v);
      if (auto it = index.find(key); it != index.end()) return it->second;
      const double a = 2 * M_PI * ii / kN, b = 2 * M_PI * jj / kM;
      const double x[3] = {(kR + kr * std::cos(b)) * std::cos(a),
                           (kR + kr * std::cos(b)) * std::sin(a), kr * std::sin(b)};
      const double n[3] = {std::cos(b) * std::cos(a), std::cos(b) * std::sin(a), std::sin(b)};
      pos.values.insert(pos.values.end(), x, x + 3);
      nrm.values.insert(nrm.values.end(), n, n + 3);
      uv.values.push_back(u);
      uv.values.push_back(v);
      const auto id = static_cast<std::uint32_t>(index.size());
      index.emplace(key, id);
      return id;
    };
    for (int i = p * kN / 2; i < (p + 1) * kN / 2; ++i)
      for (int j = 0; j < kM; ++j) {
        const std::uint32_t a = vertex(i, i, j), b = vertex(i, i + 1, j),
                            c = vertex(i, i + 1, j + 1), d = vertex(i, i, j + 1);
        prim.indices.insert(prim.indices.end(), {a, b, c, a, c, d});
      }
    prim.attributes = {pos, nrm, uv};
    mesh.primitives.push_back(std::move(prim));
  }
  return mesh;
}

// The torus's own parametrisation at a point near it (the UV a texture expects).
inline Eigen::Vector2d analytic_uv(const Eigen::Vector3d& x, int kN = uv_torus::kN) {
  const int kSeam = 3 * kN / 4;
  double a = std::atan2(x.y(), x.x());
  if (a < 0) a += 2 * M_PI;
  double b = std::atan2(x.z(), std::hypot(x.x(), x.y()) - kR);
  if (b < 0) b += 2 * M_PI;
  const double i = a / (2 * M_PI) * kN;
  return {std::fmod(i - kSeam + kN, kN) / kN, b / (2 * M_PI)};
}

}  // namespace fixtures::uv_torus
