#pragma once
// Private: feature detection on a mesh whose adjacency is already built (the
// stages build it once and share it).

#include <algorithm>

#include "fairmesh/geometry/features.hpp"
#include "geometry/mesh_topology.hpp"

namespace fairmesh::detail {

/// Meshes with more faces than this run the organic-surface test on sampled
/// patches first (organic_sample_regions patches of up to
/// organic_sample_region_faces faces each): a clearly organic scan then skips
/// the full normal filter. Twice the sample's faces, so the sample is at most
/// half the mesh (it was 200k until issue 22: 100k-vertex scans then filtered
/// every face and took longer than the 437k-vertex dragon; on the meshes of
/// 96k-200k faces tried, CAD ones with and without noise and noisy and clean
/// scans, the decisions and the outputs stayed the same).
inline constexpr int organic_sample_regions = 24;
inline constexpr int organic_sample_region_faces = 2000;
inline constexpr Eigen::Index organic_sample_min_faces =
    2 * static_cast<Eigen::Index>(organic_sample_regions) * organic_sample_region_faces;
/// Below organic_sample_min_faces, down to this many faces, the patches shrink
/// so that the sample stays half the mesh (at least 500 faces each; issue 22:
/// a 37k-vertex scan filtered all of its 75k faces and spent more time in
/// feature detection than the 100k-vertex scans).
inline constexpr Eigen::Index organic_sample_mid_faces =
    2 * static_cast<Eigen::Index>(organic_sample_regions) * 500;

/// The faces per sampled patch for a mesh of `faces` faces (0: no sampled test).
inline int organic_sample_patch_faces(Eigen::Index faces) {
  if (faces <= organic_sample_mid_faces) return 0;
  return static_cast<int>(
      std::min<Eigen::Index>(organic_sample_region_faces,
                             faces / (2 * static_cast<Eigen::Index>(organic_sample_regions))));
}

/// detect_features() with a prebuilt topology of (V, F); F is not re-checked.
/// `sampled_test` false: no sampled organic test, the full mesh is filtered
/// whatever its size (the tests compare the two decisions).
Features detect_features(const Positions& V, const Triangles& F, const Topology& topo,
                         const FeatureOptions& options, bool sampled_test = true);

}  // namespace fairmesh::detail
