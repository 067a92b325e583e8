#pragma once
// The steps of improve() (fairmesh/algorithms/improve.hpp) that a test can run
// on their own, each with the state it needs:
//
//   ErrorMeasure     (improve_measure.cpp)   the two-sided sampled distance, grids and cache

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <vector>

#include "fairmesh/algorithms/improve.hpp"
#include "fairmesh/core/mesh.hpp"
#include "fairmesh/geometry/closest_point.hpp"

namespace fairmesh::improve_steps {

// ---------------------------------------------------------------- error control

inline constexpr int max_grid = 64;                       ///< finest sampling grid of a face (even)
inline constexpr std::size_t max_mesh_samples = 4000000;  ///< per side, before coarsening
/// Faces whose samples come within half of the bound are sampled this much finer.
inline constexpr int refine_factor = 4;

/// The sample spacing: the surface's mean edge length (0 without edges).
double mean_edge_length(const ReferenceSurface& surface);

/// The even grid of a face whose longest edge is `longest` (2 when spacing is 0).
inline int grid_for(double longest, double spacing) {
  int g = spacing > 0 ? static_cast<int>(std::clamp(std::ceil(longest / spacing), 2.0,
                                                    static_cast<double>(max_grid)))
                      : 2;
  return g + g % 2;
}

/// The grid of face f of (P, T).
inline int grid_size(const Positions& P, const Triangles& T, Eigen::Index f, double spacing) {
  double longest = 0;
  for (int k = 0; k < 3; ++k)
    longest = std::max(longest, (P.row(T(f, k)) - P.row(T(f, (k + 1) % 3))).norm());
  return grid_for(longest, spacing);
}

/// Samples of face f of (P, T) on its grid g (corners excluded) plus its centroid
/// when g is no multiple of 3: add(point, corners) with the corners each sample
/// depends on (-1 where its barycentric weight is 0).
template <class Add>
void face_samples(const Positions& P, const Triangles& T, Eigen::Index f, int g, Add&& add) {
  const Eigen::RowVector3d p0 = P.row(T(f, 0)), p1 = P.row(T(f, 1)), p2 = P.row(T(f, 2));
  for (int i = 0; i <= g; ++i)
    for (int j = 0; i + j <= g; ++j) {
      const int k = g - i - j;
      if (i == g || j == g || k == g) continue;
      add((i * p0 + j * p1 + k * p2) / g,
          std::array<int, 3>{i > 0 ? T(f, 0) : -1, j > 0 ? T(f, 1) : -1, k > 0 ? T(f, 2) : -1});
    }
  if (g % 3) add((p0 + p1 + p2) / 3.0, std::array<int, 3>{T(f, 0), T(f, 1), T(f, 2)});
}

/// How many samples face_samples() gives on grid g.
inline std::size_t samples_per_face(int g) {
  return static_cast<std::size_t>((g + 1) * (g + 2) / 2 - 3 + (g % 3 ? 1 : 0));
}

/// The two-sided sampled distance between a mesh (P, F) and a surface.
///
/// Samples on both sides: the used vertices, an even barycentric grid per face
/// (edge midpoints included; spaced at most the surface's mean edge length,
/// coarser only beyond max_mesh_samples) and the face centroids: a coarse
/// triangle's largest distance can sit anywhere in it, and so can the
/// surface's (large flat CAD triangles). The faces (of either side) whose
/// samples come within half of the bound (or of the worst distance found) are
/// sampled again on a grid refine_factor times finer, so the peaks of
/// distances much smaller than an edge are found.
///
/// Between measurements most of the mesh moves little, so a sample whose
/// distance is provably below half the bound is not queried again: for a
/// surface sample, the point with the same barycentrics on its previous nearest
/// face (moved) bounds its new distance from above; for a mesh face on the same
/// grid, its previous largest sampled distance plus the largest displacement of
/// its corners bounds its samples' (and likewise for a vertex). Blame and
/// refinement only look at distances from half the bound up, so they are the
/// exact measurement's; a worst distance below half the bound may come out as
/// an upper bound (`exact` measures everything).
class ErrorMeasure {
 public:
  /// What the last measurement found, for the next one (and the polish).
  struct Cache {
    bool valid = false;
    Positions P;                      ///< the positions measured last
    std::vector<int> reference_face;  ///< per surface sample: its nearest mesh face
    std::vector<std::array<float, 2>> reference_bary;  ///< and its first two barycentrics
    std::vector<double> vertex_distance;  ///< per vertex: distance to the surface (or a bound)
    std::vector<int> face_grid;           ///< per mesh face: its sampling grid at P
    std::vector<double> face_max;         ///< its largest sampled distance (or a bound)
  };

  /// Samples `surface` for measuring meshes of the faces F over vertex_count
  /// vertices; both must outlive the measure. threads: of the closest-point
  /// queries (results do not depend on it).
  ErrorMeasure(const ReferenceSurface& surface, const Triangles& F, int vertex_count, int threads);

  /// The largest sampled distance between (P, F) and the surface (both
  /// directions). With `mark` (#V), marks the vertices next to samples farther
  /// than `bound`: a mesh sample blames the corners it depends on, a surface
  /// sample the corner of its nearest mesh face nearest to it (all_corners: all
  /// three). Updates the cache.
  double measure(const Positions& P, double bound, std::vector<bool>* mark,
                 bool all_corners = false, bool exact = false);

  [[nodiscard]] double sample_spacing() const { return sample_spacing_; }
  [[nodiscard]] const Cache& cache() const { return cache_; }
  /// The surface's samples: its used vertices, then its faces' grids.
  [[nodiscard]] const Positions& reference_samples() const { return reference_samples_; }

 private:
  struct Call;
  void sample_reference();
  void reference_to_mesh(Call& call, std::vector<double>& reference_face_max);
  void reference_hit(Call& call, const ClosestPoint& c) const;
  [[nodiscard]] std::vector<int> mesh_grids(const Positions& P) const;
  void mesh_to_reference(Call& call, const std::vector<Eigen::Index>& faces,
                         const std::vector<int>& g, const std::vector<int>& vertices,
                         std::vector<double>& mesh_face_max,
                         std::vector<double>& vertex_distance) const;
  void mesh_to_reference_uncached(Call& call, const std::vector<int>& grid,
                                  std::vector<double>& mesh_face_max,
                                  std::vector<double>& vertex_distance) const;
  void refine(Call& call, const std::vector<int>& grid, std::vector<double>& mesh_face_max,
              std::vector<double>& vertex_distance,
              const std::vector<double>& reference_face_max) const;

  const ReferenceSurface& surface_;
  const Triangles& F_;
  int n_ = 0;
  int threads_ = 0;
  std::vector<bool> has_face_;  ///< per mesh vertex: used by a face of F
  double sample_spacing_ = 0;
  std::vector<int> reference_grid_;         ///< per surface face: its grid
  std::vector<int> reference_sample_face_;  ///< per surface sample: its face (-1: a vertex)
  Positions reference_samples_;
  Cache cache_;
};

}  // namespace fairmesh::improve_steps
