#pragma once
// Denoising (METHOD.md §3.1): one global least-squares solve removes noise while
// keeping volume and sharp features.
//
//   pass 1 (the paper): uniform global Laplacian rows L X' = 0 on every vertex,
//     face barycenter rows (weight lambda) on every face, positional rows
//     (weight mu) on crease vertices, edge-midpoint rows along crease edges,
//     hard pins on corners and (boundary = fixed) on boundary vertices. Crease
//     vertices use a curve Laplacian along their crease, so a sharp crease is
//     a zero-fairness configuration and is not rounded.
//   pass 2 (normal-guided, optional): face normals are filtered on the noisy
//     input (guided normal filtering, see features.hpp); then positions are
//     solved so that every face edge lies in the plane of its filtered normal,
//     with face barycenter fidelity. The system matrix does not depend on the
//     normals, so it is factored once and re-solved a few times (targets only).
//
// See docs/denoise.md for the measured effect of each option.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "fairmesh/core/mesh.hpp"
#include "fairmesh/core/progress.hpp"
#include "fairmesh/geometry/features.hpp"
#include "fairmesh/scene/scene.hpp"
#include "fairmesh/solve/constraints.hpp"
#include "fairmesh/solve/laplacian.hpp"
#include "fairmesh/solve/solver.hpp"

namespace fairmesh {

// Boundary vertices (edges used by one face) and vertices of non-manifold edges
// follow fairmesh::BoundaryMode (constraints.hpp): fixed pins them at their
// input positions, free treats them like interior vertices, smooth fairs them as
// curves (curve Laplacian rows) with a positional constraint of weight
// DenoiseOptions::boundary_weight.

/// Automatic feature detection.
enum class FeatureMode {
  automatic,  ///< detect creases and corners (user-given features are added)
  off,        ///< only user-given features (DenoiseConstraints)
};

/// The second, normal-guided pass.
enum class NormalGuidedMode {
  automatic,  ///< on when creases were found (CAD-like input), off otherwise
  on,
  off,
};

struct DenoiseOptions {
  /// One knob in [0, 1]: 0 barely smooths, 1 smooths strongly. Maps to the
  /// face barycenter weight of pass 1, lambda = 10^(-1.3 * strength)
  /// (strength 0 -> lambda 1, 0.5 -> 0.22, 0.7 -> 0.12, 1 -> 0.05). Pass 2
  /// (normal-guided) depends on the filtered normals, hardly on lambda.
  /// Ignored when `lambda` is set. The default 0.7 was chosen on the meshes of
  /// docs/benchmarks/denoise.md (noise of 0.2 mean edge lengths).
  double strength = 0.7;
  /// Face barycenter weight lambda (smaller = smoother); overrides strength.
  std::optional<double> lambda;
  /// Meshes without creases (scans, organic shapes; `lambda` not given): lambda
  /// from the estimated signal-to-noise ratio instead of a fixed value. The
  /// noise sigma and the noise-free surface's RMS umbrella length s are
  /// estimated from the noisy mesh (DenoiseReport::noise_sigma,
  /// signal_umbrella); lambda = s / (sigma sqrt(18)) * 10^(-1.3 (strength -
  /// 0.7)), clamped to [0.02, 1]: the Wiener filter when the surface's
  /// curvature is white (pass 1's response is 18 lambda^2 / (18 lambda^2 +
  /// mu^2) at Laplacian eigenvalue mu). Creased (CAD) meshes keep the strength
  /// mapping: their curvature sits in the creases, handled by the features.
  /// Meshes above SolverOptions::auto_direct_limit vertices with the automatic
  /// backend (solved by conjugate gradient) never get a lambda below the
  /// strength mapping: CG needs the face rows' weight to converge quickly.
  bool adaptive_lambda = true;
  /// Positional weight mu of crease vertices (relative to the unit Laplacian
  /// rows); default 1.
  std::optional<double> mu;
  /// Edge-midpoint weight eta of crease edges; default 1.
  double crease_edge_weight = 1.0;
  /// Laplacian weights of pass 1 (uniform is robust on noise; cotangent weights
  /// are computed from the noisy input and are guarded, see laplacian.hpp).
  LaplacianWeights weights = LaplacianWeights::uniform;
  BoundaryMode boundary = BoundaryMode::fixed;
  /// BoundaryMode::smooth: positional weight of boundary vertices.
  double boundary_weight = 1.0;

  FeatureMode features = FeatureMode::automatic;
  /// Detection parameters (feature_angle in degrees, chain clean-up, normal
  /// filter). The CLI's --feature-angle sets feature_detection.feature_angle.
  FeatureOptions feature_detection;
  /// Pin detected corners at their (noisy) input positions (default: they
  /// never drift further than the noise). Off: they get a positional row of
  /// weight 10 * mu in pass 1 and are placed by the normal-guided pass where
  /// their creases' planes meet; better on real CAD meshes (cube-meshed at
  /// sigma 0.4: Hausdorff 0.024 instead of 0.057 of the diagonal, no flipped
  /// triangles instead of 4; see docs/benchmarks/denoise.md), worse where the
  /// filtered normals around a corner are poor (the tests' coarse grid cube:
  /// corners drift by half an edge). User-given corners are always pinned.
  bool pin_corners = true;

  NormalGuidedMode normal_guided = NormalGuidedMode::automatic;
  /// Pass 2: number of re-solves (targets from the current positions).
  int normal_guided_iterations = 10;
  /// Pass 2: face barycenter weight (fidelity to the input) relative to the
  /// unit edge rows.
  double normal_guided_lambda = 0.1;

  /// Closed meshes: after the solve, offset every non-pinned vertex along its
  /// normal by one common distance so that the enclosed volume equals the
  /// input's (Desbrun et al. 1999 restore volume by scaling; a uniform normal
  /// offset keeps flat faces flat and creases straight). The offset is
  /// reported (DenoiseReport::volume_offset) and is a small fraction of the
  /// mean edge length; the solve alone already changes volume little.
  bool preserve_volume = true;

  /// Vertices move along their normal (of the solved positions), crease
  /// vertices across their crease: the tangential part of the solve's
  /// displacement (the uniform Laplacian's slide on irregular meshes, which
  /// takes vertices away from their true places and makes textures swim) is
  /// removed (beyond tangential_limit times DenoiseReport::budget_sigma)
  /// before the guard. Corners, pinned and boundary vertices keep theirs. On the eval
  /// corpus (noise 0.2/0.4 mean edges) the vertices' RMS distance to their
  /// clean places drops by up to 50 % (tools/eval).
  bool normal_displacement = true;
  /// normal_displacement: tangential motion kept, in units of budget_sigma
  /// (0: none). Slivers need some to turn their normals back: blade.off (all
  /// triangles under 30 deg) at noise 0.4 has normal error 20.8 deg with 0,
  /// 15.4 with 1; over the eval corpus 1 raises the median RMS distance to
  /// the clean vertices from 0.94 to 1.06 of the noise's.
  double tangential_limit = 0.0;

  /// Distance budget ("do no harm"): no vertex moves further than noise_budget
  /// times the estimated noise (DenoiseReport::budget_sigma: about 0 on a clean
  /// mesh, so a clean input comes back unchanged); vertices beyond it are
  /// blended back toward their input positions (guard.hpp). 0 = no budget.
  /// The default 3 keeps 99.7 % of Gaussian noise along the normals movable.
  double noise_budget = 3.0;
  /// A second distance budget, relative to the mesh's own bounding-box
  /// diagonal: no vertex moves further than max_move times it (0 = none). The
  /// noise budget alone lets a clean low-poly organic mesh, whose coarse
  /// curvature reads as noise, move by 1.4 % of its diagonal (Suzanne, 968
  /// faces); the sample denoise pipeline sets 0.01. The tighter of the two holds.
  double max_move = 0.0;
  /// Fold guard: no triangle turns over relative to the input (faces degenerate
  /// in the input excepted); the vertices of folded faces are blended back
  /// toward their input positions until none is left (guard.hpp).
  bool fold_guard = true;

  /// Solver settings. Denoising defaults the conjugate-gradient tolerance
  /// (used by the automatic backend above 200k unknowns) to 1e-6 instead of
  /// SolverOptions' 1e-10: on the Stanford dragon (sigma 0.2) the positions then
  /// lie within 1e-3 mean edge lengths of the exact solution, far below the
  /// noise removed, in half the iterations (14 instead of 27). The direct
  /// solves are ordered by AMD instead of METIS: on the bi-Laplacian-like
  /// system of pass 1, METIS's nested dissection cost more than the factorization
  /// it saves (noisy bunny, 37k vertices: analysis 0.53 -> 0.13 s for 14 % more
  /// factor entries; 100k: 6 % more; the outputs are byte-identical).
  SolverOptions solver = [] {
    SolverOptions s;
    s.cg_tolerance = 1e-6;
    s.ordering = Ordering::amd;
    return s;
  }();
};

/// Wall-clock seconds per phase.
struct DenoiseTimings {
  double topology = 0;       ///< adjacency, boundary detection
  double features = 0;       ///< normal filtering + crease detection
  double assembly = 0;       ///< both passes: rows, A^T A
  double factorization = 0;  ///< both passes: analysis + numeric factorization
  double solve = 0;          ///< pass 1 solves (all shapes)
  double normal_guided = 0;  ///< pass 2 target updates and solves (without assembly/factor)
  double attributes = 0;     ///< Mesh-level: normals, tangents, unweld
  double total = 0;
};

/// Extra constraints of the low-level denoise() (vertex indices of V), like
/// SimplifyConstraints and ImproveConstraints.
struct DenoiseConstraints {
  /// Crease edges (vertex pairs that are edges of F) added to the detected ones
  /// (FeatureMode::off: the only ones).
  std::vector<std::array<int, 2>> crease_edges;
  /// Corner vertices: always pinned (DenoiseOptions::pin_corners is for detected ones).
  std::vector<int> corners;
};

struct DenoiseReport {
  std::string mesh;              ///< mesh name (Mesh-level) or empty
  int vertices = 0;              ///< welded vertices
  int faces = 0;                 ///< welded triangles
  double lambda = 0, mu = 0;     ///< weights actually used
  bool lambda_adaptive = false;  ///< lambda came from the noise estimate (adaptive_lambda)
  /// Estimated noise along the normals (standard deviation, mesh units) and RMS
  /// normal component of the noise-free surface's umbrella vectors x_i - mean of
  /// the neighbours (mesh units), from the noisy mesh by the method of moments:
  /// white noise adds sigma^2 (1 + 1/d) to an umbrella's square and a known
  /// negative amount to the product of neighbouring umbrellas, the smooth
  /// surface adds s^2 to both. Interior vertices only; 0 when not estimated.
  double noise_sigma = 0, signal_umbrella = 0;
  /// Robust noise estimate along the normals (mesh units) from the edges'
  /// bending residuals, creases and curvature excluded: about 0 on a clean
  /// mesh. Sets the distance budget (DenoiseOptions::noise_budget).
  double noise_sigma_robust = 0;
  /// The noise level of the distance budget: noise_sigma_robust, raised toward
  /// noise_sigma by at most 4x (the robust estimate is low on noisy sliver
  /// tessellations, the moments' reads creases of clean meshes as noise).
  double budget_sigma = 0;
  /// The guard (guard.hpp): the displacement budget used (mesh units; 0 with
  /// `budget` false when off), the faces the unguarded solve folded and those
  /// folded after the guard (0 with fold_guard), and the vertices pulled back
  /// by the budget, by the fold guard, by either.
  bool budget = false;
  double displacement_budget = 0;
  /// The budget came from DenoiseOptions::max_move (tighter than the noise's).
  bool diagonal_budget = false;
  std::size_t folds_unguarded = 0, folds = 0;
  std::size_t budget_limited = 0, fold_limited = 0, limited_vertices = 0;
  /// Largest vertex displacement of the unguarded solve (mesh units).
  double max_displacement_unguarded = 0;
  std::size_t crease_edges = 0, crease_vertices = 0, corners = 0;
  std::size_t boundary_vertices = 0;
  std::size_t pinned_vertices = 0;
  bool closed = false;       ///< no boundary and no non-manifold edge
  double volume_before = 0;  ///< closed meshes only
  double volume_after = 0;
  /// Closed meshes: volume after the solve, before the volume correction
  /// (DenoiseOptions::preserve_volume), and the correction's normal offset
  /// (mesh units; positive = outwards).
  double volume_uncorrected = 0;
  double volume_offset = 0;
  double mean_edge_length = 0;   ///< of the input
  double mean_displacement = 0;  ///< mean |x' - x| over vertices
  double max_displacement = 0;
  bool normal_guided = false;  ///< pass 2 ran
  int morph_targets = 0;       ///< morph targets denoised with the same factorization
  /// Morph targets whose NORMAL (and TANGENT) deltas were recomputed from the
  /// denoised displaced positions (Mesh-level denoise only).
  int morph_target_normals = 0;
  PrecomputeReport solver;                ///< pass 1
  double residual = 0;                    ///< pass 1, max over shapes
  int iterations = 0;                     ///< pass 1 CG iterations (0 for direct)
  PrecomputeReport normal_guided_solver;  ///< pass 2 (when it ran)
  int normal_guided_cg_iterations = 0;    ///< pass 2, summed over re-solves
  DenoiseTimings seconds;
  std::vector<std::string> warnings;

  /// Relative volume change (volume_after / volume_before - 1), 0 if not closed.
  [[nodiscard]] double volume_change() const {
    return closed && volume_before != 0 ? volume_after / volume_before - 1.0 : 0.0;
  }
};

struct DenoiseResult {
  Positions positions;  ///< #V by 3
  /// Denoised extra shapes (DenoiseInput::shapes), same order.
  std::vector<Positions> shapes;
  Features features;  ///< the features used (detected + user-given)
  DenoiseReport report;
};

/// Low-level denoising of positions V (#V by 3) with triangles F (#F by 3,
/// consistently oriented). `shapes` are further position sets with the same
/// connectivity (e.g. base + morph displacement) denoised with the same
/// factorization and the base's features. Throws InvalidArgument for bad
/// options or indices, NaN/Inf positions or an empty mesh, ProcessingError/SolverError when the
/// solve fails, Cancelled through `progress`.
DenoiseResult denoise(const Positions& V, const Triangles& F, const DenoiseOptions& options = {},
                      const DenoiseConstraints& constraints = {}, const Progress& progress = {},
                      const std::vector<Positions>& shapes = {});

/// Mesh-level denoising: welds the triangle primitives (weld.hpp), denoises,
/// writes the positions back into every primitive, recomputes NORMAL keeping
/// the input's hard edges, keeps TANGENT consistent, denoises POSITION morph
/// targets with the same factorization and recomputes their NORMAL deltas from
/// the denoised displaced positions (same smoothing groups as the base; TANGENT
/// deltas rotated like the base tangents; targets without POSITION or without
/// NORMAL deltas are left as they are), leaves every other stream untouched.
/// A mesh without triangles is left as it is (a warning in the report).
DenoiseReport denoise(Mesh& mesh, const DenoiseOptions& options = {},
                      const Progress& progress = {});

/// lambda for a strength in [0, 1] (the mapping documented at
/// DenoiseOptions::strength).
double lambda_for_strength(double strength);

/// Human-readable names ("fixed", "free", "smooth", "auto", "on", "off").
const char* to_string(BoundaryMode mode);
const char* to_string(FeatureMode mode);
const char* to_string(NormalGuidedMode mode);

}  // namespace fairmesh
