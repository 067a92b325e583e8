#pragma once
// Scene-model fixtures (namespace fixtures, on top of the mesh generators of fixtures.hpp):
// fairmesh::Mesh / Primitive builders, a disk, a UV-seamed cube, and temporary-file helpers.
// Header-only, deterministic.

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/scene/scene.hpp"
#include "fixtures.hpp"

namespace fixtures {

/// The InputError message read_scene() gives for `path`; "NO ERROR" when it
/// reads, "WRONG EXCEPTION TYPE: ..." for any other exception.
inline std::string read_error(const std::filesystem::path& path,
                              const fairmesh::ReadOptions& options = {}) {
  try {
    (void)fairmesh::read_scene(path, options);
  } catch (const fairmesh::InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("WRONG EXCEPTION TYPE: ") + e.what();
  }
  return "NO ERROR";
}

/// A triangle primitive with POSITION from a VF.
inline fairmesh::Primitive primitive(const VF& m) {
  fairmesh::Primitive p;
  fairmesh::AttributeStream pos{.name = "POSITION", .components = 3};
  for (Eigen::Index i = 0; i < m.V.rows(); ++i)
    for (int k = 0; k < 3; ++k) pos.values.push_back(m.V(i, k));
  p.attributes.push_back(pos);
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) p.indices.push_back(static_cast<std::uint32_t>(m.F(f, k)));
  p.source_primitive = 0;
  return p;
}

/// A one-primitive mesh from a VF.
inline fairmesh::Mesh mesh(const VF& m, std::string name = "fixture") {
  fairmesh::Mesh out;
  out.name = std::move(name);
  out.primitives.push_back(primitive(m));
  out.source_mesh = 0;
  return out;
}

/// A mesh from raw positions (3 per vertex) and triangle indices.
inline fairmesh::Mesh raw_mesh(std::vector<double> positions, std::vector<std::uint32_t> indices) {
  fairmesh::Mesh out;
  out.name = "raw";
  fairmesh::Primitive p;
  p.attributes.push_back({.name = "POSITION", .components = 3, .values = std::move(positions)});
  p.indices = std::move(indices);
  out.primitives.push_back(std::move(p));
  return out;
}

/// Flat disk of radius 1: a centre vertex and `rings` rings of `segments`
/// vertices (open, one boundary loop).
inline VF disk(int rings, int segments) {
  VF d;
  d.V.resize(1 + rings * segments, 3);
  d.V.row(0) << 0, 0, 0;
  for (int r = 1; r <= rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const double a = 2 * M_PI * s / segments, rad = static_cast<double>(r) / rings;
      d.V.row(1 + (r - 1) * segments + s) << rad * std::cos(a), rad * std::sin(a), 0;
    }
  std::vector<std::array<int, 3>> tris;
  for (int s = 0; s < segments; ++s) tris.push_back({0, 1 + s, 1 + (s + 1) % segments});
  for (int r = 1; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const int a = 1 + (r - 1) * segments + s, b = 1 + (r - 1) * segments + (s + 1) % segments;
      const int c = a + segments, e = b + segments;
      tris.push_back({a, c, e});
      tris.push_back({a, e, b});
    }
  d.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (std::size_t i = 0; i < tris.size(); ++i)
    d.F.row(static_cast<Eigen::Index>(i)) << tris[i][0], tris[i][1], tris[i][2];
  return d;
}

/// Unit cube [0,1]^3 as glTF exporters write it: 24 vertices (4 per side, so
/// positions repeat along the UV and normal seams), NORMAL and TEXCOORD_0, 12
/// triangles, outward orientation.
inline fairmesh::Mesh seamed_cube() {
  fairmesh::Primitive p;
  fairmesh::AttributeStream pos{.name = "POSITION", .components = 3};
  fairmesh::AttributeStream nrm{.name = "NORMAL", .components = 3};
  fairmesh::AttributeStream uv{.name = "TEXCOORD_0", .components = 2};
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side <= 1; ++side) {
      const int u = (axis + 1) % 3, w = (axis + 2) % 3;
      const auto base = static_cast<std::uint32_t>(pos.count());
      const double corners[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      for (const auto& c : corners) {
        double x[3];
        x[axis] = side;
        x[u] = c[0];
        x[w] = c[1];
        pos.values.insert(pos.values.end(), x, x + 3);
        double n[3] = {0, 0, 0};
        n[axis] = side ? 1 : -1;
        nrm.values.insert(nrm.values.end(), n, n + 3);
        // a distinct UV island per side
        uv.values.push_back((c[0] + axis) / 3.0);
        uv.values.push_back((c[1] + side) / 2.0);
      }
      // (u, w, axis) is right-handed: counter-clockwise in (u, w) faces +axis
      if (side)
        p.indices.insert(p.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
      else
        p.indices.insert(p.indices.end(), {base, base + 2, base + 1, base, base + 3, base + 2});
    }
  p.attributes = {pos, nrm, uv};
  p.source_primitive = 0;
  fairmesh::Mesh m;
  m.name = "cube";
  m.primitives.push_back(std::move(p));
  m.source_mesh = 0;
  return m;
}

/// A fresh empty folder under the build tree's test temporary folder.
inline std::filesystem::path temp_dir(const std::string& name) {
  const std::filesystem::path d = std::filesystem::path(FAIRMESH_TEST_TMP_DIR) / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

inline void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

inline std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace fixtures
