#pragma once
// Evaluation metrics shared by tests, CLI reports (`fairmesh compare`) and
// benchmarks: triangle quality, flipped triangles, volume/area/centroid,
// same-connectivity errors (normal error, displacement, E_v), two-sided surface
// distances (Hausdorff, mean, RMS), dihedral angles and discrete mean curvature.
// Exact definitions and formulas: docs/metrics.md.
//
// Conventions: angles in degrees; lengths, areas and volumes in mesh units
// ("absolute"); "relative" values are divided by a bounding-box diagonal (named
// in each field). Deleted elements of a TriMesh are skipped; per-element arrays
// are indexed by the handle index (idx()) and hold NaN for skipped elements.
// Nothing here modifies a mesh.

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "fairmesh/core/mesh.hpp"

namespace fairmesh {

class ClosestPointTree;

// ------------------------------------------------------------------ triangles

/// Smallest interior angle of triangle (a, b, c), degrees in [0, 60]; 0 when an
/// edge has zero length.
double triangle_min_angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          const Eigen::Vector3d& c);
/// Largest interior angle, degrees in [60, 180]; 180 when an edge has zero length.
double triangle_max_angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          const Eigen::Vector3d& c);
/// Radius ratio 2 r_in / r_circ = 16 A^2 / ((la + lb + lc) la lb lc), in [0, 1]:
/// 1 for an equilateral triangle, 0 for a degenerate one.
double triangle_radius_ratio(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                             const Eigen::Vector3d& c);
/// Area of triangle (a, b, c).
double triangle_area(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c);

struct QualityOptions {
  /// A triangle is degenerate when 2 * area <= degenerate_tolerance * (longest
  /// edge)^2 (dimensionless; about the sine of its smallest angle). Zero-length
  /// edges and collinear corners are always degenerate.
  double degenerate_tolerance = 1e-12;
  /// Width of the min-angle histogram bins, degrees (> 0).
  double histogram_bin_degrees = 10.0;
};

/// Triangle-quality summary of a mesh. Degenerate triangles are included in
/// every mean and minimum (with their computed, near-zero values).
struct TriangleQuality {
  std::size_t triangles = 0;       ///< faces evaluated
  std::size_t degenerate = 0;      ///< faces degenerate per QualityOptions
  double min_angle_mean = 0.0;     ///< mean over faces of the smallest angle, degrees
  double min_angle_min = 0.0;      ///< smallest angle of the mesh, degrees
  double max_angle_max = 0.0;      ///< largest angle of the mesh, degrees
  double radius_ratio_mean = 0.0;  ///< mean radius ratio, [0, 1]
  double radius_ratio_min = 0.0;   ///< worst radius ratio, [0, 1]
  double share_below_20 = 0.0;     ///< fraction of faces with min angle < 20 degrees
  double share_below_30 = 0.0;     ///< fraction of faces with min angle < 30 degrees
  double histogram_bin_degrees = 10.0;
  /// min_angle_histogram[i] counts faces whose min angle lies in
  /// [i * bin, (i + 1) * bin); the last bin also holds 60 degrees exactly.
  std::vector<std::size_t> min_angle_histogram;
};

TriangleQuality triangle_quality(const TriMesh& mesh, const QualityOptions& options = {});

/// Per-face smallest angle (degrees) and radius ratio, indexed by face idx().
std::vector<double> face_min_angles(const TriMesh& mesh);
std::vector<double> face_radius_ratios(const TriMesh& mesh);

// ------------------------------------------------------------------ distributions

/// Counts of values in equal-width bins: the distributions behind the means and
/// extremes below (per-face angles, per-sample distances, per-face normal errors).
struct Histogram {
  double lo = 0.0;  ///< lower end of the first bin
  double hi = 1.0;  ///< upper end of the last bin
  /// counts[i]: values in [lo + i w, lo + (i + 1) w), w = (hi - lo) / counts.size();
  /// the last bin also holds hi itself.
  std::vector<std::size_t> counts;
  std::size_t below = 0;    ///< finite values < lo
  std::size_t above = 0;    ///< values > hi (including +inf)
  std::size_t skipped = 0;  ///< NaN values (skipped elements of per-element arrays)
  /// Values counted in a bin (the sum of counts).
  std::size_t binned() const;
};

/// Histogram of `values` over [lo, hi] in `bins` equal bins. Throws InvalidArgument
/// unless bins >= 1 and lo < hi are finite.
Histogram histogram(std::span<const double> values, double lo, double hi, std::size_t bins);

// ------------------------------------------------------------------ connectivity, flips

/// True when both meshes have the same vertex and face counts, the same deleted
/// faces, and every face has the same corner indices in the same cyclic order.
bool same_connectivity(const TriMesh& a, const TriMesh& b);

struct FlipOptions {
  /// Degeneracy threshold as in QualityOptions::degenerate_tolerance.
  double degenerate_tolerance = 1e-12;
};

struct FlipResult {
  std::size_t faces = 0;    ///< faces compared (non-degenerate in the reference)
  std::size_t flipped = 0;  ///< faces whose normal turned by more than 90 degrees
  /// Faces non-degenerate in the reference but degenerate in the mesh (their
  /// orientation is undefined; not counted as flipped).
  std::size_t collapsed = 0;
  std::vector<int> flipped_faces;  ///< face indices of the flipped faces
  /// Of the flipped faces, those already folded against their neighbourhood in
  /// the reference (a noisy scan's or a broken export's folds, which a stage may
  /// turn back): flipped - flipped_input_folds were turned over by the change.
  std::size_t flipped_input_folds = 0;
};

/// Flipped triangles of `mesh` relative to `reference` (same connectivity): a
/// face is flipped when n_ref . n < 0 (unnormalised face normals), i.e. its
/// orientation reversed. Throws InvalidArgument when connectivities differ.
FlipResult flipped_triangles(const TriMesh& reference, const TriMesh& mesh,
                             const FlipOptions& options = {});

// ------------------------------------------------------------------ measures

struct MeshMeasures {
  std::size_t vertices = 0;        ///< non-deleted vertices (incl. isolated ones)
  std::size_t faces = 0;           ///< non-deleted faces
  std::size_t edges = 0;           ///< non-deleted edges
  std::size_t boundary_edges = 0;  ///< edges with one face
  /// True when there is at least one face and no boundary edge. Volume and
  /// volume centroid only have their meaning for closed meshes.
  bool closed = false;
  double area = 0.0;  ///< total surface area
  /// Signed enclosed volume by the divergence theorem, sum over faces of
  /// (a - o) . ((b - o) x (c - o)) / 6 with o the bounding-box centre; positive
  /// for a closed mesh with outward-facing (counter-clockwise) faces. For an open
  /// mesh it is the volume of the cone from o and depends on o.
  double volume = 0.0;
  Eigen::Vector3d area_centroid = Eigen::Vector3d::Zero();  ///< area-weighted surface centroid
  /// Centroid of the enclosed solid (closed meshes with volume != 0), else the
  /// area centroid.
  Eigen::Vector3d volume_centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d bbox_min = Eigen::Vector3d::Zero();  ///< of the non-deleted vertices
  Eigen::Vector3d bbox_max = Eigen::Vector3d::Zero();
  double bbox_diagonal = 0.0;     ///< |bbox_max - bbox_min|
  double mean_edge_length = 0.0;  ///< over non-deleted edges
};

MeshMeasures measure(const TriMesh& mesh);

/// Mean length of the non-deleted edges (0 without edges).
double mean_edge_length(const TriMesh& mesh);
/// Diagonal of the bounding box of the non-deleted vertices (0 when empty).
double bounding_box_diagonal(const TriMesh& mesh);

// ------------------------------------------------------------------ same connectivity

struct ComparisonOptions {
  /// OpenMP threads for the closest-point queries (0: OpenMP default).
  int threads = 0;
  /// Degeneracy threshold as in QualityOptions::degenerate_tolerance.
  double degenerate_tolerance = 1e-12;
};

/// Errors of `mesh` against `reference` with identical connectivity (e.g. a
/// denoised mesh against its clean ground truth, or a stage's output against
/// its input).
struct SameConnectivityComparison {
  /// Mean angle between corresponding face normals, degrees, weighted by the
  /// reference face areas; faces degenerate in either mesh are left out.
  double normal_error_mean = 0.0;
  double normal_error_max = 0.0;  ///< degrees
  /// |x_i - x_ref_i| over the non-deleted vertices, absolute.
  double displacement_mean = 0.0;
  double displacement_rms = 0.0;
  double displacement_max = 0.0;
  int displacement_max_vertex = -1;  ///< vertex attaining displacement_max
  /// E_v of Sun et al. 2007, absolute: see vertex_error().
  double vertex_error = 0.0;
  /// Reference bounding-box diagonal; the *_relative values are divided by it.
  double diagonal = 0.0;
  double displacement_mean_relative = 0.0;
  double displacement_rms_relative = 0.0;
  double displacement_max_relative = 0.0;
  double vertex_error_relative = 0.0;
  FlipResult flips;                ///< flipped_triangles(reference, mesh)
  std::size_t faces_compared = 0;  ///< faces entering the normal error
};

/// Throws InvalidArgument when the connectivities differ or the reference has no
/// faces.
SameConnectivityComparison compare_same_connectivity(const TriMesh& reference, const TriMesh& mesh,
                                                     const ComparisonOptions& options = {});

/// Per face of `reference`: the angle between its normal and the normal of the same
/// face of `mesh` (same connectivity), degrees in [0, 180]; NaN for faces degenerate
/// (per `degenerate_tolerance`) in either mesh. The distribution behind
/// SameConnectivityComparison::normal_error_mean and _max. Throws InvalidArgument when
/// the connectivities differ.
std::vector<double> face_normal_errors(const TriMesh& reference, const TriMesh& mesh,
                                       double degenerate_tolerance = 1e-12);

/// Area-weighted vertex error E_v (Sun, Rosin, Martin, Langbein 2007, "Fast and
/// effective feature-preserving mesh denoising"), absolute:
///   E_v = sqrt( sum_i A_i d(x_i, T)^2 / sum_i A_i ),
/// over the vertices x_i of `mesh` that have faces, A_i the sum of the areas of
/// the faces of `mesh` around x_i (so sum_i A_i = 3 x total area), and d(x, T)
/// the distance to the closest point of the reference surface T held by
/// `reference`. Needs no common connectivity.
double vertex_error(const TriMesh& mesh, const ClosestPointTree& reference, int threads = 0);

// ------------------------------------------------------------------ surface distance

struct DistanceOptions {
  /// Area-uniform random samples drawn on each surface: -1 = automatic
  /// (max(10000, #faces)), 0 = none.
  std::int64_t random_samples = -1;
  /// Seed of the sampling (fairmesh::Random; A uses stream 0, B stream 1).
  std::uint64_t seed = 1;
  /// Deterministic samples, used for the maximum (Hausdorff) together with the
  /// random ones.
  bool vertices = true;
  bool edge_midpoints = false;
  bool face_centroids = false;
  /// OpenMP threads for the queries (0: OpenMP default). Results do not depend
  /// on it.
  int threads = 0;
};

/// Distances from the samples of one surface to the other surface, absolute.
struct OneSidedDistance {
  std::size_t samples = 0;  ///< all points measured
  /// Maximum over all samples (a lower bound of the one-sided Hausdorff distance
  /// that converges to it as sampling densifies; exact at vertices).
  double max = 0.0;
  /// Mean and root-mean-square distance over the area-uniform random samples,
  /// i.e. Monte-Carlo estimates of the area-averaged distance; over all samples
  /// when random_samples is 0.
  double mean = 0.0;
  double rms = 0.0;
  Eigen::Vector3d max_at = Eigen::Vector3d::Zero();  ///< sample attaining `max`
};

struct SurfaceDistance {
  OneSidedDistance a_to_b;          ///< samples of A against B
  OneSidedDistance b_to_a;          ///< samples of B against A
  double hausdorff = 0.0;           ///< max(a_to_b.max, b_to_a.max), absolute
  double mean = 0.0;                ///< (a_to_b.mean + b_to_a.mean) / 2, absolute
  double rms = 0.0;                 ///< sqrt((a_to_b.rms^2 + b_to_a.rms^2) / 2), absolute
  double diagonal = 0.0;            ///< bounding-box diagonal of A
  double hausdorff_relative = 0.0;  ///< hausdorff / diagonal
  double mean_relative = 0.0;
  double rms_relative = 0.0;
};

/// Every sample of one side with its distance: the distribution that
/// OneSidedDistance summarises (histograms of it in `fairmesh compare --html`).
struct DistanceSamples {
  std::vector<double> points;             ///< x, y, z per sample
  std::vector<double> squared_distances;  ///< per sample, as the closest-point queries return them
  /// The first `deterministic` samples are the vertices, edge midpoints and face
  /// centroids asked for; the rest are the area-uniform random samples.
  std::size_t deterministic = 0;
  std::size_t size() const { return squared_distances.size(); }
  /// The distances (absolute) the mean and RMS average over: the random samples,
  /// or all samples when there are none.
  std::vector<double> averaged_distances() const;
};

/// The samples of `from` (chosen by `options`, random stream `stream`) measured
/// against the surface in `to`. Throws InvalidArgument if `from` has no faces.
DistanceSamples distance_samples(const TriMesh& from, const ClosestPointTree& to,
                                 const DistanceOptions& options = {}, std::uint64_t stream = 0);
/// The summary of the samples: max over all, mean and RMS over averaged_distances().
OneSidedDistance one_sided_distance(const DistanceSamples& samples);
/// Both sides combined: Hausdorff, mean, RMS, and the relative values over
/// `diagonal` (A's bounding-box diagonal).
SurfaceDistance surface_distance(const OneSidedDistance& a_to_b, const OneSidedDistance& b_to_a,
                                 double diagonal);

/// Two-sided distance between any two triangle meshes (no common connectivity
/// needed). Throws InvalidArgument if either has no faces.
SurfaceDistance surface_distance(const TriMesh& a, const TriMesh& b,
                                 const DistanceOptions& options = {});
/// The same with trees built beforehand (tree_a over a, tree_b over b).
SurfaceDistance surface_distance(const TriMesh& a, const ClosestPointTree& tree_a, const TriMesh& b,
                                 const ClosestPointTree& tree_b,
                                 const DistanceOptions& options = {});
/// Samples of `from` against the surface in `to`; `stream` selects the random
/// stream of options.seed.
OneSidedDistance one_sided_distance(const TriMesh& from, const ClosestPointTree& to,
                                    const DistanceOptions& options = {}, std::uint64_t stream = 0);
/// The same samples of the surface (V, F) without a TriMesh: faces in row
/// order (those with repeated corners skipped), the vertices they use, their
/// distinct edges (the maximum is the same as over a TriMesh of them; a face
/// OpenMesh would reject is sampled too). Throws InvalidArgument if no face is left.
OneSidedDistance one_sided_distance(const Positions& V, const Triangles& F,
                                    const ClosestPointTree& to, const DistanceOptions& options = {},
                                    std::uint64_t stream = 0);

// ------------------------------------------------------------------ dihedral angles

/// Interior dihedral angle at an edge, degrees in [0, 360): 180 where the two
/// faces are coplanar, < 180 at a convex edge (90 on a cube), > 180 at a concave
/// one; orientation from the face winding. NaN for boundary edges and edges with
/// a degenerate face.
double dihedral_angle(const TriMesh& mesh, OpenMesh::EdgeHandle edge);
/// Dihedral angles of the given edges (edge indices). Throws InvalidArgument for
/// an out-of-range index.
std::vector<double> dihedral_angles(const TriMesh& mesh, std::span<const int> edges);
/// Dihedral angles of the edges joining the given vertex pairs. Throws
/// InvalidArgument when a pair is not an edge.
std::vector<double> dihedral_angles(const TriMesh& mesh,
                                    std::span<const std::array<int, 2>> vertex_pairs);

// ------------------------------------------------------------------ curvature

struct CurvatureOptions {
  /// Faces with 2 * area <= degenerate_tolerance * (longest edge)^2 contribute
  /// neither cotangent weights nor area.
  double degenerate_tolerance = 1e-10;
  /// Cotangents are evaluated with angles clamped to [min_angle, 180 - min_angle]
  /// (degrees) so that needle triangles cannot dominate (0: no clamping).
  double min_angle_degrees = 1.0;
};

/// Discrete mean curvature per vertex (1/length), by the cotangent formula with
/// mixed Voronoi areas (Meyer, Desbrun, Schroeder, Barr 2003):
///   H_i = (L_i . n_i) / (4 A_i),  L_i = sum_j (cot a_ij + cot b_ij)(x_i - x_j),
/// A_i the mixed area, n_i the area-weighted unit vertex normal. Positive where
/// the surface bends away from its normal (a sphere with outward faces has
/// H = 1/r). NaN for boundary, isolated and deleted vertices and where A_i = 0.
std::vector<double> mean_curvature(const TriMesh& mesh, const CurvatureOptions& options = {});

/// Fairness summary: how much the mean curvature and the normals vary.
struct CurvatureVariation {
  std::size_t vertices = 0;        ///< vertices with a finite H
  double mean = 0.0;               ///< mean H, 1/length
  double std_dev = 0.0;            ///< standard deviation of H, 1/length
  double max_abs = 0.0;            ///< max |H|, 1/length
  std::size_t edges = 0;           ///< edges with finite H at both ends
  double jump_mean = 0.0;          ///< mean |H_i - H_j| over those edges, 1/length
  double jump_rms = 0.0;           ///< RMS of H_i - H_j, 1/length
  double jump_max = 0.0;           ///< max |H_i - H_j|, 1/length
  double gradient_mean = 0.0;      ///< mean |H_i - H_j| / |x_i - x_j|, 1/length^2
  double gradient_max = 0.0;       ///< max of the same, 1/length^2
  std::size_t interior_edges = 0;  ///< interior edges between non-degenerate faces
  /// Angle between the normals of the two faces of an interior edge, degrees
  /// (= |180 - dihedral angle|): mean and maximum.
  double normal_change_mean = 0.0;
  double normal_change_max = 0.0;
};

CurvatureVariation curvature_variation(const TriMesh& mesh, const CurvatureOptions& options = {});
/// The same from mean curvatures computed beforehand (one per vertex idx()).
CurvatureVariation curvature_variation(const TriMesh& mesh, std::span<const double> H,
                                       const CurvatureOptions& options = {});

}  // namespace fairmesh
