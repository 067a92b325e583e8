#pragma once
// `compare --heatmap`: scene B with a COLOR_0 per vertex showing how far each vertex of B is
// from A's surface, so that any glTF viewer shows where a stage moved the mesh.

#include <array>
#include <string>
#include <vector>

#include "fairmesh/core/mesh.hpp"
#include "fairmesh/scene/scene.hpp"

namespace fairmesh::cli {

/// The colour ramp, t in [0, 1] (clamped): blue, cyan, green, yellow, red; linear RGB.
std::array<double, 3> heat_color(double t);

/// What the heat map of one mesh shows.
struct HeatmapMesh {
  std::string name;
  std::size_t vertices = 0;  ///< vertices coloured (all surface primitives of the mesh)
  double max = 0;            ///< largest vertex distance to A, mesh units
  double scale = 0;          ///< the distance shown as red, mesh units
  double diagonal = 0;       ///< A's bounding-box diagonal (the unit of the relative figures)
};

/// Sets COLOR_0 (VEC3 float, replacing any there was) on every surface primitive of the
/// meshes of `b` that have a surface: the distance of each vertex to `a_surfaces[k]` (the
/// k-th such mesh; with one entry, every mesh is measured against it), mapped by heat_color
/// over [0, scale], scale = max_relative * A's diagonal when max_relative > 0, else that
/// mesh's largest distance. Returns one entry per coloured mesh.
std::vector<HeatmapMesh> add_distance_colors(Scene& b,
                                             const std::vector<const TriMesh*>& a_surfaces,
                                             double max_relative, int threads);

}  // namespace fairmesh::cli
