#pragma once
// Private: feature detection on a mesh whose adjacency is already built (the
// stages build it once and share it).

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

/// detect_features() with a prebuilt topology of (V, F); F is not re-checked.
Features detect_features(const Positions& V, const Triangles& F, const Topology& topo,
                         const FeatureOptions& options);

}  // namespace fairmesh::detail
