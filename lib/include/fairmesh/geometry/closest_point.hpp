#pragma once
// Closest-point queries on a triangle surface: an axis-aligned bounding-box tree
// (binned-SAH bounding volume hierarchy in flat arrays) built once over the
// triangles, answering "which point of the surface is nearest to p" with the face
// and the barycentric coordinates of that point. Used to project vertices back
// onto an original dense surface (and re-evaluate UVs or other attributes from
// the barycentric coordinates), to fit subdivision cages to dense targets, and
// for Hausdorff / surface distances (metrics.hpp).
//
// Degenerate triangles (zero area, repeated corners) are allowed: they behave as
// the segment or point they collapse to.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "fairmesh/core/mesh.hpp"

namespace fairmesh {

/// Result of one closest-point query.
struct ClosestPoint {
  /// The closest surface point (NaN when nothing was found).
  Eigen::Vector3d point{std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::quiet_NaN()};
  /// Squared Euclidean distance from the query to `point` (+inf when not found).
  double squared_distance = std::numeric_limits<double>::infinity();
  /// Index of the face holding `point`: the row of F, or the TriMesh face index
  /// (FaceHandle::idx()). -1 when nothing was found (only with a max distance).
  int face = -1;
  /// Weights of the face's three corners, in the order of
  /// ClosestPointTree::face_vertices(face): point = b0*V[c0] + b1*V[c1] + b2*V[c2],
  /// each in [0, 1], summing to 1. Use them to interpolate any vertex attribute.
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();

  [[nodiscard]] bool found() const { return face >= 0; }
  [[nodiscard]] double distance() const { return std::sqrt(squared_distance); }
};

/// How the tree is built (affects speed only, never the answers' distances).
struct ClosestPointTreeOptions {
  /// Maximum number of triangles in a leaf (1..32). Small leaves: faster
  /// queries, more memory and a slightly slower build.
  int max_leaf_size = 4;
  /// OpenMP threads of the build (0 = the OpenMP default), used from 65536
  /// triangles on: the subtrees below the first splits are built in parallel.
  /// The tree, and so every answer, is the same for any count.
  int threads = 0;
};

/// Options of batched queries.
struct ClosestPointQueryOptions {
  /// OpenMP threads; 0 uses the OpenMP default (OMP_NUM_THREADS or all cores).
  /// Results are identical for any thread count.
  int threads = 0;
  /// Only surface points within this absolute distance are searched for; queries
  /// farther away return face -1. A finite bound makes far queries cheap.
  double max_distance = std::numeric_limits<double>::infinity();
  /// The points come in an order where consecutive ones lie near each other
  /// (samples in mesh order): within blocks of 256, each query starts from the
  /// bound its predecessor gives (that one's distance plus the step between
  /// them), which prunes most of the search. The answers are the same.
  bool coherent = false;
};

/// Closest point on triangle (a, b, c) to p, with barycentric weights of
/// (a, b, c). Robust for degenerate triangles (treated as their edges).
ClosestPoint closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/// An immutable AABB tree over a triangle surface. Thread-safe for concurrent
/// queries once built. Holds a copy of the triangle corners (the source mesh may
/// change or go away after construction).
class ClosestPointTree {
 public:
  /// Builds over positions V (#V by 3) and faces F (#F by 3, indices into V).
  /// Throws InvalidArgument if F is empty, an index is out of range, or a used
  /// position is not finite.
  ClosestPointTree(const Positions& V, const Triangles& F,
                   const ClosestPointTreeOptions& options = {});
  /// Builds over the faces of a TriMesh (deleted faces are skipped; face indices
  /// in results are FaceHandle::idx()). Same exceptions.
  explicit ClosestPointTree(const TriMesh& mesh, const ClosestPointTreeOptions& options = {});

  /// Closest surface point to p. With a finite `max_distance` (absolute), points
  /// farther than that return face -1; so do non-finite queries. Ties between
  /// equally close faces are broken deterministically (first found in the tree).
  [[nodiscard]] ClosestPoint closest(
      const Eigen::Vector3d& p,
      double max_distance = std::numeric_limits<double>::infinity()) const;

  /// Batched queries: one result per row of P (#P by 3), OpenMP-parallel.
  [[nodiscard]] std::vector<ClosestPoint> closest_batch(
      const Positions& P, const ClosestPointQueryOptions& options = {}) const;
  /// Batched queries over `count` points stored xyz-interleaved at `points`
  /// (e.g. TriMesh::points()); writes `count` results to `out`.
  void closest_batch(const double* points, std::size_t count, ClosestPoint* out,
                     const ClosestPointQueryOptions& options = {}) const;

  /// The vertex indices of face `face` (as given at construction), in the order
  /// the barycentric coordinates refer to. {-1,-1,-1} for faces not in the tree.
  [[nodiscard]] std::array<int, 3> face_vertices(int face) const;

  /// Number of triangles in the tree.
  [[nodiscard]] std::size_t triangle_count() const { return tri_face_.size(); }
  /// Number of face indices (rows of F or TriMesh::n_faces(), incl. skipped ones).
  [[nodiscard]] std::size_t face_index_count() const { return face_vertices_.size() / 3; }
  /// Number of tree nodes and the depth of the deepest leaf (root = 0).
  [[nodiscard]] std::size_t node_count() const { return nodes_.size(); }
  [[nodiscard]] int depth() const { return depth_; }
  /// Bounding box of all triangles.
  [[nodiscard]] Eigen::AlignedBox3d bounds() const;

 private:
  struct Node {
    double lo[3];
    double hi[3];
    std::uint32_t first;  // internal: left child (right = first + 1); leaf: first triangle
    std::uint32_t count;  // 0 for internal nodes, else number of triangles
  };

  // xyz: interleaved vertex positions indexed by face_vertices_.
  void build(const ClosestPointTreeOptions& options, const double* xyz);
  void query_one(const double* p, double max_d2, ClosestPoint& out) const;

  std::vector<Node> nodes_;
  std::vector<double> tri_;                   // 9 doubles per triangle, leaf order
  std::vector<std::int32_t> tri_face_;        // leaf order -> face index
  std::vector<std::uint8_t> tri_degenerate_;  // leaf order: 1 = treat as its edges
  std::vector<std::int32_t> face_vertices_;   // 3 per face index
  int depth_ = 0;
};

}  // namespace fairmesh
