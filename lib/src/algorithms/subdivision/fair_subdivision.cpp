// Fine positions of a subdivision-connectivity mesh from global least-squares
// solves: feature curves first (a small 1-D system), then the surface with the
// feature vertices held.

#include "fairmesh/algorithms/fair_subdivision.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "fairmesh/core/error.hpp"

namespace fairmesh {

namespace {

std::string label(const Cage& cage) {
  return cage.name.empty() ? std::string("cage") : "cage '" + cage.name + "'";
}

// Where the target of a pinned surface vertex comes from.
enum class PinSource : std::uint8_t { cage, curve, reference };

// The options and the refinement, checked before anything is built.
void check_fair_inputs(const std::string& who, const Cage& cage, const SubdivisionResult& r,
                       const FairSubdivisionOptions& options) {
  const auto ncage = static_cast<Eigen::Index>(cage.vertex_count());
  const auto nfine = static_cast<Eigen::Index>(r.positions.rows());
  if (r.S.rows() != nfine || r.S.cols() != ncage ||
      r.control_vertices.size() != cage.vertex_count() ||
      r.cage_vertex_sharpness.size() != cage.vertex_count())
    throw InvalidArgument(who + ": the refinement does not belong to this cage");
  auto check_weight = [&](double w, const char* name) {
    if (!std::isfinite(w) || w < 0.0)
      throw InvalidArgument(who + ": " + name + " must be finite and >= 0");
  };
  check_weight(options.control_weight, "control weight");
  check_weight(options.barycenter_weight, "barycenter weight");
  check_weight(options.reference_weight, "reference weight");
  if (!(options.feature_sharpness > 0.0))
    throw InvalidArgument(who + ": feature sharpness must be > 0");
  if (!(options.boundary_corner_angle >= 0.0 && options.boundary_corner_angle <= 180.0))
    throw InvalidArgument(who + ": the boundary corner angle must be in [0, 180] degrees");
  const bool interpolate = options.mode == FairSubdivisionMode::interpolate;
  const bool pins = interpolate && options.hard_pins;
  if (interpolate && !pins && options.control_weight <= 0.0)
    throw InvalidArgument(who + ": interpolation with soft pins needs a control weight > 0");
  if (!interpolate && options.barycenter_weight <= 0.0 && options.control_weight <= 0.0 &&
      options.reference_weight <= 0.0)
    throw InvalidArgument(who +
                          ": approximation needs a barycenter, control or reference weight > 0");
}

// The fine vertices' cage vertices and feature lines: fine edges on sharp cage
// edges and on the boundary.
struct FeatureGraph {
  const SubdivisionResult& r;
  const FairSubdivisionOptions& options;
  std::vector<std::int64_t> cage_of;                    // fine vertex -> cage vertex or -1
  std::vector<std::vector<std::uint32_t>> feature_nbr;  // fine vertex -> feature neighbours
  std::vector<std::int64_t> feature_of;                 // fine vertex -> feature index or -1
  std::vector<std::uint8_t> cage_corner;  // cage vertex -> the boundary turns sharply there

  // a sharp cage vertex (explicit corner, or a boundary corner with
  // edge_and_corner) or an end / junction of feature lines is a corner
  [[nodiscard]] bool is_corner(std::uint32_t v) const {
    if (feature_nbr[v].size() != 2) return true;
    const std::int64_t c = cage_of[v];
    if (c < 0) return false;
    const double s = r.cage_vertex_sharpness[static_cast<std::size_t>(c)];
    return s >= options.feature_sharpness || (options.boundary_features && s >= infinitely_sharp) ||
           (options.boundary_features && cage_corner[static_cast<std::size_t>(c)]);
  }
};

// The cage vertices where the boundary turns by more than
// options.boundary_corner_angle: exactly two boundary cage edges whose
// directions differ by more than the angle.
std::vector<std::uint8_t> boundary_corners(const Cage& cage, const SubdivisionResult& r,
                                           const FairSubdivisionOptions& options) {
  std::vector<std::uint8_t> corner(cage.vertex_count(), 0);
  if (!(options.boundary_corner_angle < 180.0)) return corner;
  std::vector<std::vector<std::uint32_t>> along(cage.vertex_count());
  for (std::size_t e = 0; e < r.cage_edges.size(); ++e)
    if (r.cage_edge_boundary[e]) {
      const auto [a, b] = r.cage_edges[e];
      if (a >= along.size() || b >= along.size()) continue;
      along[a].push_back(b);
      along[b].push_back(a);
    }
  const double cos_limit = std::cos(options.boundary_corner_angle * M_PI / 180.0);
  for (std::size_t v = 0; v < along.size(); ++v) {
    if (along[v].size() != 2) continue;
    const Eigen::Vector3d p = cage.positions.row(static_cast<Eigen::Index>(v)).transpose();
    const Eigen::Vector3d in =
        p - cage.positions.row(static_cast<Eigen::Index>(along[v][0])).transpose();
    const Eigen::Vector3d out =
        cage.positions.row(static_cast<Eigen::Index>(along[v][1])).transpose() - p;
    const double n = in.norm() * out.norm();
    if (n > 0 && in.dot(out) / n < cos_limit) corner[v] = 1;
  }
  return corner;
}

// The feature graph of r; features gets the fine vertex of every feature index.
FeatureGraph feature_graph(const Cage& cage, const SubdivisionResult& r,
                           const FairSubdivisionOptions& options,
                           const std::vector<std::uint32_t>& control,
                           std::vector<std::uint32_t>& features) {
  const auto nfine = static_cast<Eigen::Index>(r.positions.rows());
  FeatureGraph g{r, options, {}, {}, {}, boundary_corners(cage, r, options)};
  g.cage_of.assign(static_cast<std::size_t>(nfine), -1);
  for (std::size_t i = 0; i < control.size(); ++i)
    g.cage_of[control[i]] = static_cast<std::int64_t>(i);
  std::vector<std::vector<std::uint32_t>>& feature_nbr = g.feature_nbr;
  feature_nbr.resize(static_cast<std::size_t>(nfine));
  for (std::size_t e = 0; e < r.edges.size(); ++e) {
    const std::int32_t ce = r.edge_cage_edge[e];
    if (ce < 0) continue;
    const auto cei = static_cast<std::size_t>(ce);
    const bool feature = r.cage_edge_boundary[cei]
                             ? options.boundary_features
                             : r.cage_edge_sharpness[cei] >= options.feature_sharpness;
    if (!feature) continue;
    feature_nbr[r.edges[e][0]].push_back(r.edges[e][1]);
    feature_nbr[r.edges[e][1]].push_back(r.edges[e][0]);
  }
  g.feature_of.assign(static_cast<std::size_t>(nfine), -1);
  for (std::size_t v = 0; v < static_cast<std::size_t>(nfine); ++v)
    if (!feature_nbr[v].empty()) {
      g.feature_of[v] = static_cast<std::int64_t>(features.size());
      features.push_back(static_cast<std::uint32_t>(v));
    }
  return g;
}

// The feature curves' system (interpolate): a curve Laplacian over the feature
// vertices (none at corners), their cage vertices pinned (hard) or pulled (soft).
struct CurveSystem {
  Problem problem;
  std::size_t corners = 0;
  std::vector<std::int64_t> pin_cage, soft_cage;
};

CurveSystem curve_system(const FeatureGraph& g, const std::vector<std::uint32_t>& features,
                         bool pins) {
  CurveSystem out;
  Problem& cp = out.problem;
  const auto nfeat = static_cast<Eigen::Index>(features.size());
  cp.vertex_count = static_cast<int>(nfeat);
  cp.laplacian_weights = Eigen::VectorXd::Ones(nfeat);
  std::vector<Eigen::Triplet<double>> t;
  for (Eigen::Index k = 0; k < nfeat; ++k) {
    const std::uint32_t v = features[static_cast<std::size_t>(k)];
    if (g.is_corner(v)) {
      ++out.corners;
      cp.laplacian_weights(k) = 0.0;
      continue;
    }
    t.emplace_back(k, k, 1.0);
    for (std::uint32_t nb : g.feature_nbr[v]) t.emplace_back(k, g.feature_of[nb], -0.5);
  }
  cp.laplacian.resize(nfeat, nfeat);
  cp.laplacian.setFromTriplets(t.begin(), t.end());
  for (Eigen::Index k = 0; k < nfeat; ++k) {
    const std::int64_t c = g.cage_of[features[static_cast<std::size_t>(k)]];
    if (c < 0) continue;
    if (pins) {
      cp.pinned.push_back(static_cast<int>(k));
      out.pin_cage.push_back(c);
    } else {
      cp.vertices.push_back({static_cast<int>(k), g.options.control_weight});
      out.soft_cage.push_back(c);
    }
  }
  return out;
}

// Thin-plate energy of the displacement d = x - reference on the fine mesh:
// sum_i A_i |Delta d|_i^2 with Delta_i ~ (L_i d) / A_i for the row-normalised
// cotangent Laplacian (signed weights: the Laplace-Beltrami operator, not a
// convex combination), so row i is weighted by 1 / sqrt(A_i). A_i is the cage
// area per fine vertex: the size the interpolating surface has there (the
// limit surface shrinks where the cage bends sharply).
void displacement_operator(const Cage& cage, const SubdivisionResult& r, const Triangles& F,
                           SparseMatrix& L, Eigen::VectorXd& row_weight) {
  const auto nfine = static_cast<Eigen::Index>(r.positions.rows());
  LaplacianOptions lo;
  lo.weights = LaplacianWeights::cotangent;
  lo.clamp_negative = false;
  L = laplacian(r.positions, F, lo);
  std::vector<double> cage_area(cage.face_count(), 0.0), fine_faces(cage.face_count(), 0.0);
  std::size_t c0 = 0;
  for (std::size_t f = 0; f < cage.face_count(); ++f) {
    const auto corner = [&](std::uint32_t i) -> Eigen::Vector3d {
      return cage.positions.row(cage.face_indices[c0 + i]).transpose();
    };
    for (std::uint32_t i = 1; i + 1 < cage.face_sizes[f]; ++i)
      cage_area[f] += 0.5 * (corner(i) - corner(0)).cross(corner(i + 1) - corner(0)).norm();
    c0 += cage.face_sizes[f];
  }
  for (std::uint32_t parent : r.face_parent) fine_faces[parent] += 1.0;
  Eigen::VectorXd area = Eigen::VectorXd::Zero(nfine);
  std::size_t k0 = 0;
  for (std::size_t f = 0; f < r.face_sizes.size(); ++f) {
    const std::uint32_t parent = r.face_parent[f];
    const double a = cage_area[parent] / (fine_faces[parent] * r.face_sizes[f]);
    for (std::uint32_t i = 0; i < r.face_sizes[f]; ++i) area(r.face_indices[k0 + i]) += a;
    k0 += r.face_sizes[f];
  }
  // degenerate cage faces: floor the area so that no weight is infinite (a cage
  // without any area keeps unit rows)
  const double mean_area = area.mean();
  if (mean_area > 0.0)
    for (Eigen::Index v = 0; v < nfine; ++v)
      row_weight(v) = 1.0 / std::sqrt(std::max(area(v) / mean_area, 1e-6));
}

// ---- the surface's fairness operator L and its row weights
void fairness_operator(const Cage& cage, const SubdivisionResult& r,
                       const FairSubdivisionOptions& options, bool use_limit, SparseMatrix& L,
                       Eigen::VectorXd& row_weight) {
  const auto nfine = static_cast<Eigen::Index>(r.positions.rows());
  Triangles F(static_cast<Eigen::Index>(r.triangles.size() / 3), 3);
  for (Eigen::Index t = 0; t < F.rows(); ++t)
    for (int k = 0; k < 3; ++k)
      F(t, k) = static_cast<int>(r.triangles[static_cast<std::size_t>(3 * t + k)]);
  if (options.fairness == FairnessOperator::displacement) {
    displacement_operator(cage, r, F, L, row_weight);
  } else if (options.weights == LaplacianWeights::uniform) {
    std::vector<std::array<int, 2>> edges(r.edges.size());
    for (std::size_t e = 0; e < r.edges.size(); ++e)
      edges[e] = {static_cast<int>(r.edges[e][0]), static_cast<int>(r.edges[e][1])};
    L = uniform_laplacian(static_cast<int>(nfine), edges);
  } else {
    LaplacianOptions lo;
    lo.weights = options.weights;
    L = laplacian(use_limit ? r.limit_positions : r.positions, F, lo);
  }
}

// Per cage face: the mean of the fine vertices inside it (Catmull-Clark level
// 1: its face point); faces without inner vertices (Loop, level 1) use every
// fine vertex of their closed region.
void add_barycenter_rows(const Cage& cage, const SubdivisionResult& r, double weight, Problem& p) {
  const auto nfine = static_cast<Eigen::Index>(r.positions.rows());
  std::vector<std::vector<std::uint32_t>> inner(cage.face_count()), region(cage.face_count());
  for (std::size_t v = 0; v < static_cast<std::size_t>(nfine); ++v)
    if (r.vertex_origin[v] == FineOrigin::cage_face)
      inner[r.vertex_origin_index[v]].push_back(static_cast<std::uint32_t>(v));
  std::size_t k = 0;
  for (std::size_t f = 0; f < r.face_sizes.size(); ++f) {
    auto& reg = region[r.face_parent[f]];
    for (std::uint32_t i = 0; i < r.face_sizes[f]; ++i) reg.push_back(r.face_indices[k + i]);
    k += r.face_sizes[f];
  }
  for (std::size_t f = 0; f < cage.face_count(); ++f) {
    auto& reg = inner[f].empty() ? region[f] : inner[f];
    std::sort(reg.begin(), reg.end());
    reg.erase(std::unique(reg.begin(), reg.end()), reg.end());
    LinearConstraint row;
    row.weight = weight;
    const double a = 1.0 / static_cast<double>(reg.size());
    for (std::uint32_t v : reg) row.terms.emplace_back(static_cast<int>(v), a);
    p.rows.push_back(std::move(row));
  }
}

// The surface solver's options: the refinement levels are a ready-made multigrid hierarchy.
SolverOptions surface_solver_options(const SubdivisionResult& r,
                                     const FairSubdivisionOptions& options) {
  SolverOptions surface_solver = options.solver;
  surface_solver.compute_energies = false;  // FairSubdivisionResult reports none
  if (!surface_solver.hierarchy && !r.level_refinement.empty() &&
      r.level_refinement.size() == r.level_vertex_child.size()) {
    auto h = std::make_shared<MultigridHierarchy>();
    h->prolongation = r.level_refinement;
    h->vertex_child = r.level_vertex_child;
    surface_solver.hierarchy = std::move(h);
  }
  return surface_solver;
}

}  // namespace

struct FairSubdivisionSolver::Impl {
  FairSubdivisionOptions options;
  std::string who;
  SparseMatrix S_ref;                                    // #fine by #cage: reference = S_ref * cage
  std::vector<std::uint32_t> control;                    // cage vertex -> fine vertex
  std::vector<std::vector<std::uint32_t>> face_corners;  // cage face -> cage vertices

  // feature curves (interpolate mode): unknowns are the feature vertices
  std::vector<std::uint32_t> features;        // feature index -> fine vertex
  std::vector<std::int64_t> curve_pin_cage;   // curve pins: cage vertex of each (hard pins)
  std::vector<std::int64_t> curve_soft_cage;  // curve soft rows: cage vertex of each
  std::unique_ptr<Optimizer> curves;
  std::size_t feature_corners = 0;

  // surface
  std::vector<PinSource> pin_source;            // per Problem::pinned entry
  std::vector<std::uint32_t> pin_index;         // cage vertex / feature index / fine vertex
  std::size_t control_rows = 0;                 // soft control rows first in Problem::vertices
  std::vector<std::uint32_t> control_row_cage;  // their cage vertices
  std::size_t reference_rows = 0;               // then reference rows (fine vertex order)
  std::vector<std::uint32_t> reference_vertices;
  std::unique_ptr<Optimizer> surface;
  bool displacement = false;  // Laplacian targets L * reference (FairnessOperator::displacement)
};

FairSubdivisionSolver::FairSubdivisionSolver(const Cage& cage, const SubdivisionResult& r,
                                             const FairSubdivisionOptions& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.options = options;
  m.who = label(cage);
  const auto nfine = static_cast<Eigen::Index>(r.positions.rows());
  check_fair_inputs(m.who, cage, r, options);
  const bool interpolate = options.mode == FairSubdivisionMode::interpolate;
  const bool pins = interpolate && options.hard_pins;

  const bool use_limit = options.limit_reference && r.limit_S.rows() == nfine;
  m.S_ref = use_limit ? r.limit_S : r.S;
  m.control = r.control_vertices;
  const FeatureGraph g = feature_graph(cage, r, options, m.control, m.features);
  const std::vector<std::int64_t>& cage_of = g.cage_of;
  const std::vector<std::int64_t>& feature_of = g.feature_of;

  // ---- the feature curves' system (interpolate)
  if (interpolate && !m.features.empty()) {
    CurveSystem cs = curve_system(g, m.features, pins);
    m.feature_corners = cs.corners;
    m.curve_pin_cage = std::move(cs.pin_cage);
    m.curve_soft_cage = std::move(cs.soft_cage);
    SolverOptions curve_solver = options.solver;
    curve_solver.hierarchy.reset();  // the curves' unknowns are not the fine mesh
    if (curve_solver.backend == SolverBackend::multigrid)
      curve_solver.backend = SolverBackend::automatic;
    m.curves = std::make_unique<Optimizer>(std::move(cs.problem), curve_solver);
  } else {
    for (std::uint32_t v : m.features) m.feature_corners += g.is_corner(v) ? 1 : 0;
  }

  // ---- the surface's fairness operator
  SparseMatrix L;
  Eigen::VectorXd row_weight = Eigen::VectorXd::Ones(nfine);
  m.displacement = options.fairness == FairnessOperator::displacement;
  fairness_operator(cage, r, options, use_limit, L, row_weight);
  Problem p;
  p.vertex_count = static_cast<int>(nfine);
  p.laplacian = std::move(L);
  // feature vertices are held by their curves: no surface row of their own
  // (a one-sided umbrella would pull the surface off the feature line)
  p.laplacian_weights = std::move(row_weight);
  for (std::uint32_t v : m.features) p.laplacian_weights(v) = 0.0;

  // ---- surface constraints
  for (std::uint32_t v = 0; v < static_cast<std::uint32_t>(nfine); ++v) {
    if (feature_of[v] >= 0) {
      p.pinned.push_back(static_cast<int>(v));
      m.pin_source.push_back(interpolate ? PinSource::curve : PinSource::reference);
      m.pin_index.push_back(interpolate ? static_cast<std::uint32_t>(feature_of[v]) : v);
    } else if (pins && cage_of[v] >= 0) {
      p.pinned.push_back(static_cast<int>(v));
      m.pin_source.push_back(PinSource::cage);
      m.pin_index.push_back(static_cast<std::uint32_t>(cage_of[v]));
    }
  }
  if (options.control_weight > 0.0 && !pins) {
    for (std::size_t i = 0; i < m.control.size(); ++i)
      if (feature_of[m.control[i]] < 0) {
        p.vertices.push_back({static_cast<int>(m.control[i]), options.control_weight});
        m.control_row_cage.push_back(static_cast<std::uint32_t>(i));
        ++m.control_rows;
      }
  }
  if (options.reference_weight > 0.0) {
    for (std::uint32_t v = 0; v < static_cast<std::uint32_t>(nfine); ++v)
      if (feature_of[v] < 0) {
        p.vertices.push_back({static_cast<int>(v), options.reference_weight});
        m.reference_vertices.push_back(v);
      }
    m.reference_rows = m.reference_vertices.size();
  }
  std::size_t c = 0;
  m.face_corners.resize(cage.face_count());
  for (std::size_t f = 0; f < cage.face_count(); ++f) {
    m.face_corners[f].assign(cage.face_indices.begin() + static_cast<long>(c),
                             cage.face_indices.begin() + static_cast<long>(c + cage.face_sizes[f]));
    c += cage.face_sizes[f];
  }
  if (!interpolate && options.barycenter_weight > 0.0)
    add_barycenter_rows(cage, r, options.barycenter_weight, p);
  m.surface = std::make_unique<Optimizer>(std::move(p), surface_solver_options(r, options));
}

FairSubdivisionSolver::~FairSubdivisionSolver() = default;
FairSubdivisionSolver::FairSubdivisionSolver(FairSubdivisionSolver&&) noexcept = default;
FairSubdivisionSolver& FairSubdivisionSolver::operator=(FairSubdivisionSolver&&) noexcept = default;

const PrecomputeReport& FairSubdivisionSolver::precompute(const Progress& progress) {
  if (impl_->curves && !impl_->curves->precomputed()) impl_->curves->precompute(progress);
  if (impl_->surface->precomputed()) return impl_->surface->precompute_report();
  return impl_->surface->precompute(progress);
}

const Problem& FairSubdivisionSolver::problem() const {
  return impl_->surface->problem();
}

const std::vector<std::uint32_t>& FairSubdivisionSolver::feature_vertices() const {
  return impl_->features;
}

FairSubdivisionResult FairSubdivisionSolver::solve(const Positions& P, const Progress& progress) {
  Impl& m = *impl_;
  if (P.rows() != m.S_ref.cols())
    throw InvalidArgument(m.who + ": cage positions must be " + std::to_string(m.S_ref.cols()) +
                          " by 3");
  if (!P.allFinite()) throw InvalidArgument(m.who + ": cage positions contain NaN or Inf");
  const auto t0 = std::chrono::steady_clock::now();
  FairSubdivisionResult res;
  res.precompute = precompute(progress);
  const Positions reference = m.S_ref * P;

  // ---- stage 1: feature curves
  Positions curve;
  if (m.curves) {
    Targets ct;
    ct.reference.resize(static_cast<Eigen::Index>(m.features.size()), 3);
    for (std::size_t k = 0; k < m.features.size(); ++k)
      ct.reference.row(static_cast<Eigen::Index>(k)) = reference.row(m.features[k]);
    auto cage_rows = [&](const std::vector<std::int64_t>& idx) {
      Positions out(static_cast<Eigen::Index>(idx.size()), 3);
      for (std::size_t k = 0; k < idx.size(); ++k)
        out.row(static_cast<Eigen::Index>(k)) = P.row(idx[k]);
      return out;
    };
    if (!m.curve_pin_cage.empty()) ct.pin_targets = cage_rows(m.curve_pin_cage);
    if (!m.curve_soft_cage.empty()) ct.vertex_targets = cage_rows(m.curve_soft_cage);
    SolveResult cs = m.curves->solve(ct, progress);
    curve = std::move(cs.positions);
    res.warnings.insert(res.warnings.end(), cs.warnings.begin(), cs.warnings.end());
  }

  // ---- stage 2: the surface
  const Problem& p = m.surface->problem();
  Targets t;
  t.reference = reference;
  if (m.displacement) t.laplacian_targets = p.laplacian * reference;
  if (!p.pinned.empty()) {
    t.pin_targets.resize(static_cast<Eigen::Index>(p.pinned.size()), 3);
    for (std::size_t k = 0; k < p.pinned.size(); ++k) {
      const std::uint32_t i = m.pin_index[k];
      const auto row = static_cast<Eigen::Index>(k);
      switch (m.pin_source[k]) {
        case PinSource::cage:
          t.pin_targets.row(row) = P.row(i);
          break;
        case PinSource::curve:
          t.pin_targets.row(row) = curve.row(i);
          break;
        case PinSource::reference:
          t.pin_targets.row(row) = reference.row(i);
          break;
      }
    }
  }
  if (!p.vertices.empty()) {
    t.vertex_targets.resize(static_cast<Eigen::Index>(p.vertices.size()), 3);
    for (std::size_t k = 0; k < p.vertices.size(); ++k) {
      const auto row = static_cast<Eigen::Index>(k);
      if (k < m.control_rows) {
        t.vertex_targets.row(row) = P.row(m.control_row_cage[k]);
      } else {
        t.vertex_targets.row(row) = reference.row(m.reference_vertices[k - m.control_rows]);
      }
    }
  }
  if (!p.rows.empty()) {
    t.row_targets.resize(static_cast<Eigen::Index>(p.rows.size()), 3);
    for (std::size_t f = 0; f < m.face_corners.size(); ++f) {
      Eigen::RowVector3d b = Eigen::RowVector3d::Zero();
      for (std::uint32_t v : m.face_corners[f]) b += P.row(v);
      t.row_targets.row(static_cast<Eigen::Index>(f)) =
          b / static_cast<double>(m.face_corners[f].size());
    }
  }
  SolveResult s = m.surface->solve(t, progress);
  res.positions = std::move(s.positions);
  res.residual = s.residual;
  res.iterations = s.iterations;
  res.warnings.insert(res.warnings.end(), res.precompute.warnings.begin(),
                      res.precompute.warnings.end());
  res.warnings.insert(res.warnings.end(), s.warnings.begin(), s.warnings.end());
  res.feature_vertices = m.features.size();
  res.feature_corners = m.feature_corners;
  double sq = 0;
  for (std::size_t i = 0; i < m.control.size(); ++i) {
    const double d = (res.positions.row(m.control[i]) - P.row(static_cast<Eigen::Index>(i))).norm();
    res.max_control_error = std::max(res.max_control_error, d);
    sq += d * d;
  }
  res.rms_control_error =
      m.control.empty() ? 0.0 : std::sqrt(sq / static_cast<double>(m.control.size()));
  const Eigen::VectorXd dist = (res.positions - reference).rowwise().norm();
  res.max_reference_distance = dist.maxCoeff();
  res.rms_reference_distance = std::sqrt(dist.squaredNorm() / static_cast<double>(dist.size()));
  res.solve_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

FairSubdivisionResult fair_subdivision(const Cage& cage, const SubdivisionResult& refinement,
                                       const FairSubdivisionOptions& options,
                                       const Progress& progress) {
  FairSubdivisionSolver solver(cage, refinement, options);
  return solver.solve(cage.positions, progress);
}

}  // namespace fairmesh
