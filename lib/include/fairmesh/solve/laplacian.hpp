#pragma once
// Discrete Laplacians L = I - W with row-normalised weights (sum_j w_ij = 1),
// computed once from the input geometry (METHOD.md §1):
//
//     L(v_i) = v_i - sum_{j in N(i)} w_ij v_j
//
// Constant vectors are in the null space of every scheme (rows sum to 0). Rows of
// isolated vertices (no neighbours) are zero.

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "fairmesh/core/mesh.hpp"

namespace fairmesh {

/// Weight scheme of the Laplacian.
enum class LaplacianWeights {
  /// w_ij = 1/d_i (umbrella). Connectivity only; pulls vertices to one-ring
  /// centroids, so it regularises triangle shapes. Robust on noise.
  uniform,
  /// w_ij proportional to cot(alpha_ij) + cot(beta_ij) (approximates the mean
  /// curvature normal; little tangential drift). Guarded: see LaplacianOptions.
  cotangent,
  /// w_ij proportional to 1/|e_ij| (scale-dependent umbrella, Fujiwara).
  inverse_distance,
  /// w_ij proportional to (tan(theta_1/2) + tan(theta_2/2)) / |e_ij| (Floater's
  /// mean-value weights; always positive).
  mean_value,
};

/// Which neighbours a boundary vertex's row uses.
enum class BoundaryRows {
  /// the full one-ring, like interior vertices (the boundary curve is pulled
  /// inwards unless constrained)
  one_ring,
  /// only the neighbours along the boundary curve (uniform 1/2, 1/2): the
  /// boundary is smoothed as a curve, independently of the interior
  curve,
};

struct LaplacianOptions {
  LaplacianWeights weights = LaplacianWeights::uniform;
  BoundaryRows boundary = BoundaryRows::one_ring;
  /// Cotangent weights: each cotangent is clamped to [-cotangent_clamp,
  /// cotangent_clamp] (1e3 ~ angles within 0.057 degrees of 0 or 180), and a
  /// corner whose triangle is degenerate (area below 1e-12 of its squared
  /// longest edge) contributes nothing, so no NaN/Inf ever appears.
  double cotangent_clamp = 1e3;
  /// Cotangent weights: negative edge weights (obtuse opposite angles) are set
  /// to zero, which keeps W non-negative (a convex combination).
  bool clamp_negative = true;
};

struct LaplacianStats {
  std::size_t clamped_cotangents = 0;     ///< cotangents limited by cotangent_clamp
  std::size_t degenerate_corners = 0;     ///< corners skipped because their triangle is degenerate
  std::size_t negative_weights = 0;       ///< edge weights that were negative (clamped if asked)
  std::size_t uniform_fallback_rows = 0;  ///< rows whose weights summed to ~0, made uniform
  std::size_t isolated_vertices = 0;      ///< zero rows
};

/// The Laplacian of a triangle mesh: #V by #V, rows sum to zero, diagonal 1
/// (0 for isolated vertices). `vertex_count` may exceed the largest index in F
/// (isolated vertices). Non-manifold edges are fine (weights sum over all
/// incident triangles).
SparseMatrix laplacian(const Positions& V, const Triangles& F, const LaplacianOptions& options = {},
                       LaplacianStats* stats = nullptr);
SparseMatrix laplacian(const TriMesh& mesh, const LaplacianOptions& options = {},
                       LaplacianStats* stats = nullptr);

/// Uniform Laplacian over an explicit edge list (e.g. a polygon cage's edges):
/// #V by #V, w_ij = 1/d_i. Duplicate edges count once.
SparseMatrix uniform_laplacian(int vertex_count, const std::vector<std::array<int, 2>>& edges);

/// Undirected edges of a triangle list, sorted (a < b), each once.
std::vector<std::array<int, 2>> unique_edges(const Triangles& F);

/// Vertices on a boundary (an edge used by exactly one triangle), as a #V mask.
std::vector<bool> boundary_vertex_mask(int vertex_count, const Triangles& F);

}  // namespace fairmesh
