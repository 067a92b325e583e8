#pragma once
// The steps of improve() (fairmesh/algorithms/improve.hpp), each a function or a type with the
// state it needs, so that a test can run one on its own. In the order improve() runs them:
//
//   classify         (improve_classify.cpp)  borders, creases, corners and pins: Classification
//   build_operator   (improve_operator.cpp)  fairness rows, their targets, positional rows
//   ImproveState     (improve.cpp)           the run's state, built once the operator is
//                    (improve_project.cpp)   solve, project (onto_curve)
//   ErrorMeasure     (improve_measure.cpp)   the two-sided sampled distance, grids and cache
//   FaceChecks       (improve_repair.cpp)    flipped and degenerate faces; the repair rounds
//                                            and the last-resort restore
//   polish           (improve_polish.cpp)    the per-vertex quality search after the solve

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <memory>
#include <vector>

#include "algorithms/improve/improve_internal.hpp"
#include "core/timing.hpp"
#include "fairmesh/algorithms/improve.hpp"
#include "fairmesh/core/mesh.hpp"
#include "fairmesh/core/progress.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/solve/constraints.hpp"
#include "fairmesh/solve/solver.hpp"
#include "geometry/polygon.hpp"

namespace fairmesh::improve_steps {

// ---------------------------------------------------------------- small helpers

using Clock = std::chrono::steady_clock;
using detail::seconds_since;
using detail::triangle_min_angle_rad;
using detail::triangle_radius_ratio_unclamped;

inline constexpr double deg = M_PI / 180.0;

/// (b - a) x (c - a) of face f: twice its area times its unit normal.
inline Eigen::Vector3d face_normal(const Positions& V, const Triangles& F, Eigen::Index f) {
  const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
  return (b - a).cross(c - a);
}

/// Closest point on segment [a, b] to p.
inline Eigen::Vector3d closest_on_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                          const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double l2 = d.squaredNorm();
  if (!(l2 > 0)) return a;
  const double t = std::clamp((p - a).dot(d) / l2, 0.0, 1.0);
  return a + t * d;
}

// ---------------------------------------------------------------- classify

/// How a vertex moves: freely (on the surface), along its curve, or not at all.
enum class VertexKind : unsigned char { free, curve, pinned };

/// The input's topology and features: which edges are curves (boundaries,
/// non-manifold edges, creases, given curve edges) and which vertices are free,
/// slide along a curve or are pinned (curve ends and branchings, corners, user
/// pins, locked borders, vertices without a face).
struct Classification {
  detail::MeshEdges topo;                     ///< the edges of F with their faces
  std::vector<Eigen::Vector3d> face_normals;  ///< per input face: face_normal() (not unit)
  std::vector<std::vector<int>> ring;         ///< per vertex: its edge neighbours, in edge order
  std::vector<std::vector<int>> curve;        ///< per vertex: its neighbours along curve edges
  std::vector<bool> on_boundary;              ///< per vertex: on an edge with one face
  std::vector<bool> has_face;                 ///< per vertex: used by a face
  std::vector<VertexKind> kind;               ///< per vertex
  std::size_t crease_edges = 0;    ///< sharp edges kept (feature_angle, min_crease_edges)
  std::size_t pinned = 0;          ///< pinned vertices that have a face
  std::size_t curve_vertices = 0;  ///< vertices sliding along a curve
};

/// Classifies edges and vertices of (V, F) per options.feature_angle,
/// min_crease_edges, corner_angle, lock_border and slide_curves, the given pins
/// and curve edges; with a reference, a sharp edge is a crease only where the
/// reference is sharp too. V and F must be valid (improve() checks them).
Classification classify(const Positions& V, const Triangles& F, const ImproveOptions& options,
                        const ImproveConstraints& constraints, const ReferenceSurface* reference);

// ---------------------------------------------------------------- build operator

/// The least-squares problem of the global solve.
struct Operator {
  /// Fairness rows (free vertices: weighted ring, curve vertices: their two curve
  /// neighbours; pinned: an unweighted row for the structure), positional rows of
  /// the moving vertices (the repair rounds raise their weights), barycenter rows.
  Problem problem;
  Positions delta;               ///< the fairness rows' targets, #V by 3
  std::vector<int> constrained;  ///< the vertex of each of problem.vertices, in order
};

/// Builds the operator of (V, F) with the vertex classes of `features`.
Operator build_operator(const Positions& V, const Triangles& F, const ImproveOptions& options,
                        const Classification& features);

// ---------------------------------------------------------------- project

/// The point nearest to p on the curve polylines (`curve`: per vertex its curve
/// neighbours, positions V) around vertex i: breadth-first over the curve graph,
/// four segments each way.
Eigen::Vector3d onto_curve(const Positions& V, const std::vector<std::vector<int>>& curve, int i,
                           const Eigen::Vector3d& p);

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

// ---------------------------------------------------------------- repair

/// Flipped and degenerate faces relative to the input.
struct FaceChecks {
  FaceChecks(const Positions& V, const Triangles& F, const std::vector<Eigen::Vector3d>& normals,
             const ImproveOptions& options);
  /// Faces of P (with the input's F) whose normal turned by more than
  /// max_normal_change from the input's, or whose smallest angle fell below
  /// min_angle while the input face's did not.
  [[nodiscard]] std::vector<int> bad_faces(const Positions& P) const;

  const Triangles& F;
  const std::vector<Eigen::Vector3d>& input_normals;  ///< Classification::face_normals
  double cos_flip = 0, min_angle_rad = 0;
  std::vector<double> input_min_angle;  ///< per face, radians
};

// ---------------------------------------------------------------- the run

/// One run of improve() after the operator is built: the inputs, the solver and
/// its targets, the projection surface, the error measure and the evolving
/// positions X. Steps in the order improve() calls them: solve_and_project(),
/// start_error_control(), repair(), restore(), polish(), finish().
struct ImproveState {
  ImproveState(const Positions& V, const Triangles& F, const ImproveOptions& options,
               const ReferenceSurface* reference, const Progress& progress, ImproveReport& report,
               Classification features, Operator op);
  ImproveState(const ImproveState&) = delete;
  ImproveState& operator=(const ImproveState&) = delete;

  /// One solve with the current weights and targets.
  Positions solve();
  /// Free vertices onto the surface, curve vertices onto the input's curves.
  void project(Positions& Y);
  /// solve(), then the projection of options.projection.
  Positions solve_and_project();
  /// ErrorMeasure::measure, timed into report.projection_seconds.
  double measure(const Positions& P, double bound, std::vector<bool>* mark,
                 bool all_corners = false, bool exact = false);
  /// Multiplies the positional weights of the vertices in `raise` by
  /// repair_factor and refactors; returns how many were raised.
  std::size_t raise_weights(const std::vector<bool>& raise);

  /// Decides whether the error is controlled and sets the bound (measuring the
  /// input against the reference when there is one).
  void start_error_control();
  /// Rounds of raising weights next to bad faces and error violations and
  /// solving again (improve_repair.cpp).
  void repair();
  /// Sets the vertices still next to a violation or a bad face back to the
  /// input, growing around violations until the bound holds.
  void restore();
  /// The angle polish (improve_polish.cpp).
  void polish();
  /// The final measurement, warnings and displacement statistics.
  void finish();

  const Positions& V;
  const Triangles& F;
  const ImproveOptions& options;
  const ReferenceSurface* reference;
  const Progress& progress;
  ImproveReport& report;
  int n = 0;
  Classification features;
  Operator op;
  Optimizer optimizer;
  Progress inner;  ///< the solver's progress
  Targets targets;
  std::unique_ptr<ReferenceSurface> own_surface;  ///< the input, when there is no reference
  const ReferenceSurface* surface = nullptr;      ///< the projection surface (or null)
  std::vector<int> free_ids;                      ///< the free vertices, in order
  std::unique_ptr<ErrorMeasure> error;            ///< when there is a surface
  FaceChecks checks;
  bool control = false;        ///< error control is on (start_error_control)
  Positions X;                 ///< the current result
  std::vector<int> bad;        ///< bad faces of X
  std::vector<bool> restored;  ///< per vertex: set back to the input by restore()

 private:
  bool restore_marked(const std::vector<bool>& mark);
};

}  // namespace fairmesh::improve_steps
