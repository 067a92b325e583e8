#pragma once
// The least-squares problem of METHOD.md §2 as explicit data:
//
//   E(X) = sum_i w_i^2 |L_i X - delta_i|^2                      (fairness)
//        + sum_c mu_c^2 |x_vc - c_c|^2                           (vertex)
//        + sum_f lambda_f^2 |(x_a + x_b + x_c) - t_f|^2          (face barycenter)
//        + sum_e eta_e^2 |(x_a + x_b)/2 - t_e|^2                  (edge midpoint)
//        + sum_r rho_r^2 |(1/d) sum_{j in N(r)} x_j - t_r|^2      (one-ring barycenter)
//        + sum_k w_k^2 |sum_j a_kj x_j - t_k|^2                  (any linear row)
//   subject to x_p = c_p for hard pins p (eliminated unknowns).
//
// A Problem holds what defines the system matrix (the operator, the constraint
// set, the weights). Targets hold what only changes the right-hand side; by
// default every target is derived from a set of *reference* positions (usually
// the input mesh): c = reference, t_f = sum of the face's reference corners,
// t_e = reference midpoint, t_r = reference one-ring centroid, delta = 0. Solving
// again with other targets (morph targets, animation frames, dragged handles)
// reuses the factorization.

#include <array>
#include <optional>
#include <utility>
#include <vector>

#include "fairmesh/solve/laplacian.hpp"
#include "fairmesh/core/mesh.hpp"

namespace fairmesh {

/// Soft positional constraint mu * |x_v - c|^2.
struct VertexConstraint {
  int vertex = -1;
  double weight = 1.0;  ///< mu (dimensionless: every row is in position units)
};

/// Face barycenter row lambda * (x_a + x_b + x_c) (METHOD.md's convention: the
/// sum of the corners, target the sum of the reference corners).
struct FaceConstraint {
  std::array<int, 3> vertices{-1, -1, -1};
  double weight = 1.0;  ///< lambda
};

/// Edge midpoint row eta * (x_a + x_b) / 2.
struct EdgeConstraint {
  std::array<int, 2> vertices{-1, -1};
  double weight = 1.0;  ///< eta
};

/// One-ring barycenter row rho * (1/d) sum_{j in N(v)} x_j, where N(v) are the
/// off-diagonal columns of the problem's Laplacian row v.
struct RingConstraint {
  int vertex = -1;
  double weight = 1.0;  ///< rho
};

/// Any linear row w * sum_j a_j x_j with target t (per coordinate).
struct LinearConstraint {
  std::vector<std::pair<int, double>> terms;  ///< (vertex, coefficient a_j)
  double weight = 1.0;                        ///< w
  /// Target t. When `relative` is true the target is sum_j a_j r_j + target, r
  /// the reference positions (so the row preserves a linear functional of the
  /// reference); otherwise it is `target` itself.
  Eigen::RowVector3d target = Eigen::RowVector3d::Zero();
  bool relative = false;
};

/// What to do with connected components that carry no constraint (their
/// system would be singular: L has the constants in its null space).
enum class FreeComponents {
  error,   ///< throw ProcessingError naming the component (default)
  anchor,  ///< add weak vertex constraints (Problem::anchor_weight) to the reference
};

struct Problem {
  /// Number of unknown vertices #V.
  int vertex_count = 0;
  /// Fairness operator, #V by #V (e.g. laplacian()). May be empty (0 x 0) for
  /// pure fitting problems made only of constraint rows.
  SparseMatrix laplacian;
  /// Weight w_i of each Laplacian row (#V), or empty for all 1. A zero weight
  /// drops the row. Rows of pinned vertices are kept unless their weight is 0:
  /// keep them for least-squares meshes (the pinned vertex's fairness still
  /// shapes its neighbours), drop them for harmonic interpolation.
  Eigen::VectorXd laplacian_weights;

  std::vector<VertexConstraint> vertices;
  std::vector<FaceConstraint> faces;
  std::vector<EdgeConstraint> edges;
  std::vector<RingConstraint> rings;
  std::vector<LinearConstraint> rows;
  /// Hard pins: x_p equals its target exactly (the unknown is eliminated).
  std::vector<int> pinned;

  FreeComponents free_components = FreeComponents::error;
  /// Weight of the anchor rows added with FreeComponents::anchor (small: it only
  /// fixes the otherwise free translation of an unconstrained component).
  double anchor_weight = 1e-4;
};

/// Right-hand side data. Every member is optional; empty means "derive from the
/// reference positions".
struct Targets {
  /// Reference positions r, #V by 3 (required).
  Positions reference;
  /// Targets of Problem::vertices, #vertices by 3 (empty: reference positions).
  Positions vertex_targets;
  /// Targets of Problem::pinned, #pinned by 3 (empty: reference positions).
  Positions pin_targets;
  /// Laplacian targets delta, #V by 3 (empty: zero). E.g. the reference's
  /// cotangent Laplacian under a uniform L (Nealen et al. 2006).
  Positions laplacian_targets;
  /// Targets of Problem::rows, #rows by 3 (empty: each row's own target).
  Positions row_targets;
};

/// How a problem treats the mesh boundary (edges with one incident triangle).
enum class BoundaryMode {
  /// boundary vertices are hard-pinned to their targets and their Laplacian
  /// rows dropped (the interior is harmonic with respect to the boundary)
  fixed,
  /// boundary vertices are unknowns like any other, with full one-ring rows
  /// (the boundary contracts unless other constraints hold it)
  free,
  /// boundary vertices' rows use only their boundary-curve neighbours: the
  /// boundary is faired as a curve, independently of the interior
  smooth,
};

/// A Problem over the mesh (V, F) with its Laplacian built per `laplacian`
/// and the boundary treated per `boundary`; add constraints to it.
Problem make_problem(const Positions& V, const Triangles& F, const LaplacianOptions& laplacian = {},
                     BoundaryMode boundary = BoundaryMode::free);

/// Adds one FaceConstraint per triangle of F with weight `lambda`.
void add_face_constraints(Problem& problem, const Triangles& F, double lambda);
/// Adds VertexConstraints with weight `mu` for the given vertices.
void add_vertex_constraints(Problem& problem, const std::vector<int>& vertices, double mu);

}  // namespace fairmesh
