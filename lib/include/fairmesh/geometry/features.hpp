#pragma once
// Sharp features of noisy triangle meshes: crease edges and corner vertices.
//
// Raw dihedral angles are useless on noisy input (noise of 0.2 edge lengths
// already makes 30-degree "creases" everywhere), so detection runs on filtered
// face normals:
//
//   1. face normals are filtered with a feature-preserving filter (guided or
//      bilateral normal filtering, see filter_face_normals()): flat regions
//      become flat, creases stay sharp;
//   2. dihedral angles between filtered normals are thresholded with
//      hysteresis: edges above `feature_angle` seed creases, edges above
//      `feature_angle * weak_ratio` extend them along chains;
//   3. clean-up: crease chains (maximal paths between branch points) shorter
//      than `min_chain_edges` that do not connect two other chains are removed,
//      and so are isolated short components;
//   4. corners are crease vertices with three or more crease edges, or two
//      crease edges turning by more than `corner_angle`.

#include <array>
#include <string>
#include <vector>

#include "fairmesh/core/mesh.hpp"

namespace fairmesh {

/// Face-normal filter used for feature detection and the normal-guided pass.
enum class NormalFilterMethod {
  /// Bilateral normal filtering (Zheng et al. 2011): a spatial Gaussian on face
  /// centroids times a range Gaussian on normal differences.
  bilateral,
  /// Guided normal filtering (Zhang et al. 2015): the range kernel compares
  /// guidance normals, each the mean normal of the most consistent patch
  /// around the face, which keeps creases under heavy noise.
  guided,
};

struct NormalFilterOptions {
  NormalFilterMethod method = NormalFilterMethod::guided;
  /// Filter iterations (each one re-filters the previous result). More
  /// iterations remove more noise (15 handles noise of 0.4 mean edge lengths).
  int iterations = 15;
  /// Range kernel width on |n_i - n_j| (chord between unit normals; 0.3 ~ 17
  /// degrees). Smaller keeps more features and removes less noise.
  double sigma_normal = 0.3;
  /// Spatial kernel width in units of the mean distance between the centroids
  /// of adjacent faces.
  double sigma_spatial = 1.0;
};

/// Filtered unit face normals, #F by 3. Degenerate faces get the filtered
/// normal of their neighbourhood (or zero if it has none). Orientation follows
/// the input's face winding.
Positions filter_face_normals(const Positions& V, const Triangles& F,
                              const NormalFilterOptions& options = {});

struct FeatureOptions {
  /// Dihedral angle (degrees, between filtered normals) from which an edge
  /// seeds a crease. 0 < feature_angle < 180.
  double feature_angle = 35.0;
  /// Hysteresis: edges above feature_angle * weak_ratio continue a crease that
  /// a seed edge started. In (0, 1].
  double weak_ratio = 0.5;
  /// Crease chains with fewer edges than this are dropped unless both their
  /// ends are on other chains (chains of a closed loop count as one).
  int min_chain_edges = 4;
  /// A crease vertex with exactly two crease edges is a corner when the crease
  /// turns by more than this angle (degrees) there.
  double corner_angle = 60.0;
  /// Organic-surface test: the ratio of "bent" edges (filtered dihedral in
  /// [feature_angle/4, feature_angle/2)) to crease-like edges (>= feature_angle).
  /// Piecewise-smooth (CAD) surfaces have a gap between flat and sharp (ratio
  /// ~0.05 on noisy fandisk), organic ones do not (0.8-1.6 on noisy scans):
  /// above this limit no features are reported (Features::organic). 0 disables
  /// the test.
  double max_intermediate_ratio = 0.35;
  /// Filter normals before measuring dihedral angles (off: raw normals; only
  /// for clean input).
  bool filter_normals = true;
  NormalFilterOptions normal_filter;
};

struct Features {
  /// Crease edges (a < b), sorted.
  std::vector<std::array<int, 2>> crease_edges;
  /// Vertices on at least one crease edge (corners included), sorted.
  std::vector<int> crease_vertices;
  /// Corner vertices, sorted.
  std::vector<int> corners;
  /// Crease chains after clean-up (maximal paths between corners / branch
  /// points / chain ends, closed loops counted once).
  int chains = 0;
  /// Edges above the seed threshold before hysteresis and clean-up.
  std::size_t seed_edges = 0;
  /// Crease edges removed by the clean-up (short, isolated fragments).
  std::size_t removed_edges = 0;
  /// Filtered face normals used for detection (#F by 3; empty when
  /// FeatureOptions::filter_normals is false).
  Positions filtered_normals;
  /// Filter iterations run (fewer than asked when the organic test stopped
  /// the filter half-way).
  int filter_iterations = 0;
  /// The organic-surface test's ratio (see FeatureOptions::max_intermediate_ratio).
  double intermediate_ratio = 0.0;
  /// True when the surface was judged organic: then no features are reported.
  bool organic = false;
  /// The organic test ran on sampled patches only (meshes above 96k faces:
  /// 24 breadth-first patches of up to 2000 faces; from 24k faces: patches of
  /// half the mesh in all, whose ratio after half the filter iterations was
  /// above twice the limit), so no normals were filtered.
  bool organic_test_sampled = false;
};

/// Detects creases and corners. Throws InvalidArgument for out-of-range options
/// or face indices. Boundary and non-manifold edges are never creases (they are
/// handled as boundaries by the stages).
Features detect_features(const Positions& V, const Triangles& F,
                         const FeatureOptions& options = {});

/// Builds a Features set from user-given crease edges and corner vertices
/// (e.g. from a DCC's "sharp edge" flags): crease vertices are the edges'
/// endpoints, and vertices with 3+ crease edges are added to the corners.
/// Throws InvalidArgument for indices out of range.
Features make_features(int vertex_count, const std::vector<std::array<int, 2>>& crease_edges,
                       const std::vector<int>& corners = {});

}  // namespace fairmesh
