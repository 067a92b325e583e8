// The steps of the low-level simplify() (simplify_steps.hpp) but the crease
// refinement (simplify_crease.cpp).

#include "algorithms/simplify/simplify_steps.hpp"

#include <OpenMesh/Tools/Decimater/Observer.hh>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "algorithms/simplify/simplify_internal.hpp"
#include "core/openmesh_quiet.hpp"
#include "core/timing.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/metrics.hpp"

namespace fairmesh::detail {

namespace {

using Clock = std::chrono::steady_clock;

// Reports progress and forwards cancellation to the decimater.
class ProgressObserver : public OpenMesh::Decimater::Observer {
 public:
  ProgressObserver(const Progress& progress, std::size_t expected)
      : Observer(std::max<std::size_t>(1, expected / 100)),
        progress_(progress),
        expected_(expected) {}
  void notify(std::size_t step) override {
    if (expected_ > 0)
      progress_.report("simplify", std::min(1.0, static_cast<double>(step) / expected_));
  }
  bool abort() const override { return progress_.cancel.cancelled(); }

 private:
  const Progress& progress_;
  std::size_t expected_;
};

// Input crease graph of crease_refine and the remeshing: for every input
// vertex, its neighbours across input edges whose dihedral angle exceeds the
// crease angle.
std::vector<std::vector<int>> crease_graph(const TriMesh& m, double angle_deg) {
  std::vector<std::vector<int>> nbrs(m.n_vertices());
  const double cos_c = std::cos(angle_deg * M_PI / 180.0);
  for (auto e : m.edges()) {
    if (m.is_boundary(e)) continue;
    const auto h = m.halfedge_handle(e, 0);
    auto n0 = m.calc_face_normal(m.face_handle(h));
    auto n1 = m.calc_face_normal(m.face_handle(m.opposite_halfedge_handle(h)));
    const double l0 = n0.norm(), l1 = n1.norm();
    if (!(l0 > 0 && l1 > 0)) continue;
    if (OpenMesh::dot(n0, n1) / (l0 * l1) >= cos_c) continue;
    const int a = m.from_vertex_handle(h).idx(), b = m.to_vertex_handle(h).idx();
    nbrs[static_cast<std::size_t>(a)].push_back(b);
    nbrs[static_cast<std::size_t>(b)].push_back(a);
  }
  return nbrs;
}

std::size_t live_faces(const TriMesh& m) {
  std::size_t live = 0;
  for (auto f : m.faces()) live += m.status(f).deleted() ? 0 : 1;
  return live;
}

}  // namespace

SimplifyState::SimplifyState(const Positions& input_positions, const Triangles& faces,
                             const SimplifyOptions& options_,
                             const SimplifyConstraints& constraints_, const Progress& progress_)
    : input(input_positions),
      F(faces),
      options(options_),
      constraints(constraints_),
      progress(progress_),
      nv(input_positions.rows()),
      nf(faces.rows()),
      has_wedges(constraints_.corner_wedges.rows() > 0) {}

void check_inputs(const Positions& V, const Triangles& F, const SimplifyConstraints& constraints) {
  const Eigen::Index nv = V.rows(), nf = F.rows();
  const bool has_wedges = constraints.corner_wedges.rows() > 0;
  if (has_wedges && constraints.corner_wedges.rows() != nf)
    throw InvalidArgument("simplify: corner_wedges has " +
                          std::to_string(constraints.corner_wedges.rows()) + " rows for " +
                          std::to_string(nf) + " faces");
  if (!constraints.locked.empty() && static_cast<Eigen::Index>(constraints.locked.size()) != nv)
    throw InvalidArgument("simplify: locked has " + std::to_string(constraints.locked.size()) +
                          " entries for " + std::to_string(nv) + " vertices");
  if (!constraints.face_groups.empty() &&
      static_cast<Eigen::Index>(constraints.face_groups.size()) != nf)
    throw InvalidArgument("simplify: face_groups has " +
                          std::to_string(constraints.face_groups.size()) + " entries for " +
                          std::to_string(nf) + " faces");
  if (nf > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= nv))
    throw InvalidArgument("simplify: a face references a vertex out of range");
  if (!V.allFinite()) throw InvalidArgument("simplify: positions contain NaN or infinity");
}

// A mesh far from the origin (further than its own size: a part placed at 1e6
// in world or georeferenced coordinates) is simplified in coordinates centred
// on its bounding box: the quadric error of a point far from the origin is a
// difference of terms ~1e12 and loses its precision (fandisk moved by 1e6,
// simplified to 10%, ended 130x as far from the input). Meshes near the
// origin keep their coordinates, so their results stay exactly as they were
// (QEM breaks its many zero-error ties by rounding). The result's positions
// are the input's own rows either way.
Eigen::RowVector3d far_center(const Positions& V) {
  Eigen::RowVector3d center = Eigen::RowVector3d::Zero();
  if (V.rows() > 0) {
    const Eigen::RowVector3d lo_all = V.colwise().minCoeff(), hi_all = V.colwise().maxCoeff();
    const Eigen::RowVector3d mid = 0.5 * (lo_all + hi_all);
    if (mid.norm() > (hi_all - lo_all).norm()) center = mid;
  }
  return center;
}

void prepare(SimplifyState& s) {
  centre(s);
  build_mesh(s);
  init_constraints(s);
  set_target(s);
  prepare_error_inputs(s);
}

void centre(SimplifyState& s) {
  s.center = far_center(s.input);
  s.V = s.input.rowwise() - s.center;
  s.t0 = Clock::now();
  s.result.report.input_faces = static_cast<std::size_t>(s.nf);
}

// The halfedge mesh (DecimationMesh: a TriMesh with the Decimater's
// per-candidate topology tests inlined); faces OpenMesh rejects are carried
// along untouched, their vertices locked. Also the input's diagonal over the
// used vertices.
void build_mesh(SimplifyState& s) {
  const Eigen::Index nv = s.nv, nf = s.nf;
  const Positions& V = s.V;
  const Triangles& F = s.F;
  SimplifyReport& report = s.result.report;
  DecimationMesh& m = s.m;
  m.reserve(static_cast<std::size_t>(nv), static_cast<std::size_t>(3 * nf),
            static_cast<std::size_t>(nf));
  s.vh.reserve(static_cast<std::size_t>(nv));
  for (Eigen::Index i = 0; i < nv; ++i)
    s.vh.push_back(m.add_vertex(TriMesh::Point(V(i, 0), V(i, 1), V(i, 2))));
  s.used.assign(static_cast<std::size_t>(nv), false);
  s.locked.assign(static_cast<std::size_t>(nv), false);
  std::size_t degenerate = 0;
  std::optional<QuietOpenMesh> quiet(std::in_place);
  for (Eigen::Index f = 0; f < nf; ++f) {
    const int a = F(f, 0), b = F(f, 1), c = F(f, 2);
    if (a == b || b == c || a == c) {
      ++degenerate;
      continue;
    }
    for (int k = 0; k < 3; ++k) s.used[static_cast<std::size_t>(F(f, k))] = true;
    const auto fh = m.add_face(s.vh[a], s.vh[b], s.vh[c]);
    if (fh.is_valid()) {
      s.face_input.push_back(static_cast<int>(f));
    } else {
      s.extra_faces.push_back(static_cast<int>(f));
      for (int k = 0; k < 3; ++k) s.locked[static_cast<std::size_t>(F(f, k))] = true;
    }
  }
  quiet.reset();
  if (degenerate)
    report.warnings.push_back(std::to_string(degenerate) + " faces with repeated corners dropped");
  if (!s.extra_faces.empty())
    report.warnings.push_back(std::to_string(s.extra_faces.size()) +
                              " non-manifold faces kept unsimplified (their vertices locked)");

  s.mesh_faces = m.n_faces();
  measure_input(s);
}

// The used input vertices and their bounding box's diagonal.
void measure_input(SimplifyState& s) {
  SimplifyReport& report = s.result.report;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (Eigen::Index i = 0; i < s.nv; ++i)
    if (s.used[static_cast<std::size_t>(i)]) {
      lo = lo.cwiseMin(s.V.row(i).transpose());
      hi = hi.cwiseMax(s.V.row(i).transpose());
    }
  for (bool u : s.used) report.input_vertices += u ? 1 : 0;
  report.diagonal = report.input_vertices ? (hi - lo).norm() : 0.0;
}

// The modules' shared state: corner wedges, face groups, locks (caller's,
// non-manifold, borders), constraint (seam) edges and vertex degrees.
void init_constraints(SimplifyState& s) {
  const SimplifyOptions& options = s.options;
  const SimplifyConstraints& constraints = s.constraints;
  SimplifyReport& report = s.result.report;
  DecimationMesh& m = s.m;
  DecimateState& state = s.state;
  state.has_wedges = s.has_wedges;
  state.preserve_seams = options.preserve_seams;
  state.min_angle_cos = options.min_angle > 0 ? std::cos(options.min_angle * M_PI / 180.0) : 2.0;
  state.seam_weight = options.seam_quadric_weight;
  state.max_valence = options.max_valence;
  m.add_property(state.constraint);
  m.add_property(state.user_locked);
  m.add_property(state.degree);
  if (s.has_wedges) {
    m.add_property(state.wedges);
    for (auto f : m.faces()) {
      const int src = s.face_input[static_cast<std::size_t>(f.idx())];
      CornerWedges cw;
      for (int k = 0; k < 3; ++k) {
        cw.vertex[k] = s.F(src, k);
        cw.wedge[k] = constraints.corner_wedges(src, k);
      }
      m.property(state.wedges, f) = cw;
    }
  }
  if (!constraints.face_groups.empty()) {
    state.has_groups = true;
    m.add_property(state.group);
    for (auto f : m.faces())
      m.property(state.group, f) = constraints.face_groups[static_cast<std::size_t>(
          s.face_input[static_cast<std::size_t>(f.idx())])];
  }
  for (auto v : m.vertices()) {
    const auto i = static_cast<std::size_t>(v.idx());
    bool l = s.locked[i] || (!constraints.locked.empty() && constraints.locked[i]);
    if (options.lock_border && m.is_boundary(v)) l = true;
    m.property(state.user_locked, v) = l;
  }
  // the fold guard where the distance is held (the cap, the error target):
  // folds would make the search keep many more faces (a scan at 10 %: 5x)
  if (options.max_distance > 0 || options.target == SimplifyTarget::error) {
    state.origin_normal.resize(m.n_faces());
    for (auto f : m.faces()) {
      auto n = m.calc_face_normal(f);
      const double l = n.norm();
      state.origin_normal[static_cast<std::size_t>(f.idx())] = l > 0 ? n / l : n;
    }
  }
  for (auto e : m.edges()) update_constraint(m, state, e);
  for (auto v : m.vertices()) update_vertex(m, state, v);
  for (auto e : m.edges())
    if (m.property(state.constraint, e) && !m.is_boundary(e)) ++report.seam_edges;
  for (auto v : m.vertices())
    if (s.used[static_cast<std::size_t>(v.idx())] && m.status(v).locked()) ++report.locked_vertices;
}

// The face target (0 for the error target) and the TriMesh's share of it.
void set_target(SimplifyState& s) {
  const SimplifyOptions& options = s.options;
  std::size_t target_faces = 0;
  if (options.target == SimplifyTarget::ratio)
    target_faces =
        std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(options.ratio * s.nf)));
  else if (options.target == SimplifyTarget::faces)
    target_faces = options.faces;
  s.result.report.target_faces = target_faces;
  // the search's face count replaces the ratio and faces targets and stops the
  // error target's decimation too (decimate())
  const std::size_t aim = s.face_floor > 0 ? s.face_floor : target_faces;
  s.target_faces = options.target == SimplifyTarget::error ? target_faces : aim;
  const std::size_t extra = s.extra_faces.size();
  s.goal = aim > extra ? aim - extra : 1;
}

const Triangles& input_faces(SimplifyState& s) {
  if (!s.proper_faces) {
    const Triangles& F = s.F;
    Triangles Fin(s.nf, 3);
    Eigen::Index rows = 0;
    for (Eigen::Index f = 0; f < s.nf; ++f)
      if (F(f, 0) != F(f, 1) && F(f, 1) != F(f, 2) && F(f, 0) != F(f, 2))
        Fin.row(rows++) = F.row(f);
    Fin.conservativeResize(rows, 3);
    s.proper_faces = std::move(Fin);
  }
  return *s.proper_faces;
}

// The input as a closest-point tree (for the decimated faces' estimated
// distances: flip_error_growth, crease_refine, remeshing), the input crease
// graph, the input faces of every vertex, the vertices the remeshing may move
// to, and the identity origin of every TriMesh vertex.
void prepare_error_inputs(SimplifyState& s) {
  const SimplifyOptions& options = s.options;
  s.need_error = options.flip_angle > 0 && options.flip_error_growth > 0;
  s.refine = options.crease_refine && s.mesh_faces > 0;
  s.remesh = options.remesh_iterations > 0 && s.mesh_faces > 0;
  if (s.need_error || s.refine || s.remesh) s.input_tree.emplace(s.V, input_faces(s));
  if (s.refine || s.remesh) {
    s.crease = crease_graph(s.m, options.crease_angle);
    if (s.has_wedges || s.remesh) {
      s.vertex_faces = build_vertex_faces(s.nv, s.F);
    }
    if (s.remesh) {
      // unconstrained (one wedge, one group), unlocked, off borders and creases
      s.movable.assign(static_cast<std::size_t>(s.nv), 0);
      for (auto v : s.m.vertices()) {
        const auto i = static_cast<std::size_t>(v.idx());
        s.movable[i] = s.used[i] && !s.m.status(v).locked() &&
                       !s.m.property(s.state.user_locked, v) && !s.m.is_boundary(v) &&
                       s.m.property(s.state.degree, v) == 0 && s.crease[i].empty() &&
                       !s.m.is_isolated(v);
      }
    }
  }
  s.origin.resize(static_cast<std::size_t>(s.nv));
  for (Eigen::Index i = 0; i < s.nv; ++i)
    s.origin[static_cast<std::size_t>(i)] = static_cast<int>(i);
}

std::vector<double> estimate_errors(const SimplifyState& s) {
  const DecimationMesh& m = s.m;
  std::vector<double> error(m.n_faces(), 0.0);
  const ClosestPointTree decimated(m);
  Positions P(s.nv, 3);
  Eigen::Index rows = 0;
  for (Eigen::Index i = 0; i < s.nv; ++i)
    if (s.used[static_cast<std::size_t>(i)]) P.row(rows++) = s.V.row(i);
  P.conservativeResize(rows, 3);
  for (const auto& c : decimated.closest_batch(P))
    if (c.found())
      error[static_cast<std::size_t>(c.face)] =
          std::max(error[static_cast<std::size_t>(c.face)], c.distance());
  std::vector<TriMesh::FaceHandle> faces;
  for (auto f : m.faces())
    if (!m.status(f).deleted()) faces.push_back(f);
  Positions S(static_cast<Eigen::Index>(4 * faces.size()), 3);
  for (std::size_t k = 0; k < faces.size(); ++k) {
    std::array<Eigen::Vector3d, 3> c;
    int j = 0;
    for (auto v : m.fv_range(faces[k])) {
      const auto& p = m.point(v);
      c[j++] = Eigen::Vector3d(p[0], p[1], p[2]);
    }
    const auto r = static_cast<Eigen::Index>(4 * k);
    S.row(r) = (c[0] + c[1] + c[2]) / 3.0;
    for (int e = 0; e < 3; ++e) S.row(r + 1 + e) = 0.5 * (c[e] + c[(e + 1) % 3]);
  }
  const auto near = s.input_tree->closest_batch(S);
  for (std::size_t k = 0; k < faces.size(); ++k)
    for (std::size_t j = 0; j < 4; ++j)
      error[static_cast<std::size_t>(faces[k].idx())] =
          std::max(error[static_cast<std::size_t>(faces[k].idx())], near[4 * k + j].distance());
  return error;
}

Decimation::Decimation(SimplifyState& s) : decimater(s.m) {
  decimater.add(wedge);
  decimater.module(wedge).set_state(&s.state);
  decimater.add(quadric);
  decimater.module(quadric).set_state(&s.state);
  decimater.add(normal);
  decimater.module(normal).set_max_normal_deviation(s.options.max_normal_deviation);
  if (s.refine) decimater.add(crease);
  if (s.options.target == SimplifyTarget::error) {
    decimater.add(hausdorff);
    decimater.module(hausdorff).set_tolerance(s.options.max_error * s.result.report.diagonal);
  }
  if (!decimater.initialize())
    throw ProcessingError("simplify: the decimater could not be initialised");
}

// Quadric decimation to the goal (or, for the error target, as far as the
// Hausdorff module allows), then the faces' estimated errors when a later step
// needs them.
void decimate(SimplifyState& s, Decimation& d) {
  const SimplifyOptions& options = s.options;
  const Progress& progress = s.progress;
  const std::size_t mesh_faces = s.mesh_faces, goal = s.goal;
  ProgressObserver observer(progress, options.target == SimplifyTarget::error && s.face_floor == 0
                                          ? mesh_faces / 2
                                          : (mesh_faces > goal ? (mesh_faces - goal) / 2 : 0));
  d.decimater.set_observer(&observer);
  progress.report("simplify", 0.0);
  if (options.target == SimplifyTarget::error && s.face_floor == 0)
    s.collapses = d.decimater.decimate(0);
  else if (goal < mesh_faces)
    s.collapses = d.decimater.decimate_to_faces(0, goal);
  d.decimater.set_observer(nullptr);
  progress.check();
  progress.report("simplify", 1.0);
  if (s.need_error || s.refine || s.remesh) {
    s.error = estimate_errors(s);
    s.result.report.decimation_error = *std::max_element(s.error.begin(), s.error.end());
  }
}

// Remeshing over the input vertices at the same face count (remesh_iterations).
void remesh(SimplifyState& s) {
  const SimplifyOptions& options = s.options;
  SimplifyReport& report = s.result.report;
  const std::size_t live = live_faces(s.m);
  const std::size_t remesh_goal = options.target == SimplifyTarget::error ? live : s.goal;
  const RemeshInput in{s.V, s.F, s.has_wedges ? &s.constraints.corner_wedges : nullptr,
                       s.state.has_groups ? &s.constraints.face_groups : nullptr, s.crease,
                       s.vertex_faces, s.movable, *s.input_tree,
                       // at least flip_tolerance: a decimation at
                       // zero error leaves only rounding to spend
                       std::max(options.remesh_error_growth * report.decimation_error,
                                options.flip_tolerance * report.diagonal),
                       std::cos(options.crease_angle * M_PI / 180.0), options.crease_aspect,
                       options.max_normal_deviation, options.max_valence};
  const RemeshStats st = remesh_over_input(s.m, s.state, in, s.vh, s.origin, s.face_input,
                                           remesh_goal, options.remesh_iterations, s.progress);
  report.remesh_splits = st.splits;
  report.remesh_collapses = st.collapses;
  report.remesh_flips = st.flips;
  report.remesh_moves = st.moves;
  const std::size_t after = live_faces(s.m);
  if (after + 2 < remesh_goal)
    report.warnings.push_back("remeshing ended " + std::to_string(remesh_goal - after) +
                              " faces under the target (no edge could be split back within "
                              "the error bound and the guards)");
  s.collapses += st.collapses;
  if (s.need_error) s.error = estimate_errors(s);
}

// The final flat-edge flips (flip_angle), error-bounded with flip_error_growth.
void flip_pass(SimplifyState& s) {
  const SimplifyOptions& options = s.options;
  SimplifyReport& report = s.result.report;
  if (!(options.flip_angle > 0 && s.mesh_faces > 0)) return;
  s.progress.report("simplify: flipping", 0.0);
  const double bound = options.flip_tolerance * report.diagonal;
  const double error_bound =
      s.error.empty() ? 0.0 : options.flip_error_growth * report.decimation_error;
  report.flip_bound = std::max(bound, error_bound);
  if (!s.need_error) s.error.clear();
  report.flips = flip_flat_edges(s.m, s.state, options.flip_angle, bound, options.max_valence,
                                 std::move(s.error), error_bound);
  s.progress.check();
}

// The output over the kept vertices, in input order; non-manifold faces kept
// as they were are appended.
void rebuild_output(SimplifyState& s) {
  const DecimationMesh& m = s.m;
  OutputFaces out;
  for (auto f : m.faces()) {
    if (m.status(f).deleted()) continue;
    std::array<int, 3> tri{};
    std::array<int, 3> w{-1, -1, -1};
    int k = 0;
    for (auto v : m.fv_range(f)) {
      tri[k] = s.origin[static_cast<std::size_t>(v.idx())];
      if (s.has_wedges) w[k] = wedge_of(m, s.state, f, v);
      ++k;
    }
    out.faces.push_back(tri);
    out.wedges.push_back(w);
    s.result.face_origin.push_back(s.face_input[static_cast<std::size_t>(f.idx())]);
  }
  assemble_output(s, out);
}

void assemble_output(SimplifyState& s, OutputFaces& out) {
  const Eigen::Index nv = s.nv;
  const Triangles& F = s.F;
  SimplifyResult& result = s.result;
  SimplifyReport& report = result.report;
  std::vector<std::array<int, 3>>& faces = out.faces;
  std::vector<std::array<int, 3>>& wedges = out.wedges;
  for (int f : s.extra_faces) {
    faces.push_back({F(f, 0), F(f, 1), F(f, 2)});
    if (s.has_wedges)
      wedges.push_back({s.constraints.corner_wedges(f, 0), s.constraints.corner_wedges(f, 1),
                        s.constraints.corner_wedges(f, 2)});
    else
      wedges.push_back({-1, -1, -1});
    result.face_origin.push_back(f);
  }
  std::vector<int> new_index(static_cast<std::size_t>(nv), -1);
  for (const auto& tri : faces)
    for (int v : tri) new_index[static_cast<std::size_t>(v)] = 0;
  int count = 0;
  for (Eigen::Index i = 0; i < nv; ++i)
    if (new_index[static_cast<std::size_t>(i)] == 0) {
      new_index[static_cast<std::size_t>(i)] = count++;
      result.vertex_origin.push_back(static_cast<int>(i));
    }
  result.V.resize(count, 3);
  for (int i = 0; i < count; ++i)
    result.V.row(i) = s.input.row(result.vertex_origin[static_cast<std::size_t>(i)]);
  result.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  if (s.has_wedges) result.corner_wedges.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      result.F(static_cast<Eigen::Index>(f), k) = new_index[static_cast<std::size_t>(faces[f][k])];
      if (s.has_wedges) result.corner_wedges(static_cast<Eigen::Index>(f), k) = wedges[f][k];
    }
  report.output_vertices = static_cast<std::size_t>(count);
  report.output_faces = faces.size();
  report.seconds = seconds_since(s.t0);
}

const ClosestPointTree& InputSurface::tree() const {
  if (!tree_) tree_.emplace(V_, F_);
  return *tree_;
}

// The two-sided distance between the result and the input (measure_error, or
// force_measure for the search), measured where V is (centred), and the folds.
void measure_error(SimplifyState& s) {
  SimplifyResult& result = s.result;
  SimplifyReport& report = result.report;
  if (!((s.options.measure_error || s.force_measure) && s.nf > 0 && result.F.rows() > 0)) return;
  s.progress.report("simplify: measuring", 0.0);
  std::optional<InputSurface> own;
  if (!s.surface) own.emplace(s.V, input_faces(s));
  const InputSurface& in = s.surface ? *s.surface : *own;
  if (in.F().rows() == 0) return;
  const Positions local = result.V.rowwise() - s.center;  // measured where V is
  // vertices, edge midpoints and centroids on both sides besides the random
  // samples: the largest distances of coarse triangles sit at those points;
  // sampled from the arrays (no halfedge meshes of either side)
  const DistanceOptions sampling{.edge_midpoints = true, .face_centroids = true};
  const ClosestPointTree tree_b(local, result.F);
  const SurfaceDistance d = surface_distance(
      one_sided_distance(in.V(), in.F(), tree_b, sampling, 0),
      one_sided_distance(local, result.F, in.tree(), sampling, 1), report.diagonal);
  report.hausdorff = d.hausdorff;
  report.rms = d.rms;
  report.hausdorff_relative = report.diagonal > 0 ? d.hausdorff / report.diagonal : 0.0;
  report.rms_relative = report.diagonal > 0 ? d.rms / report.diagonal : 0.0;
  report.folds =
      static_cast<long long>(count_folds(in, s.V, s.F, local, result.F, result.face_origin));
}

namespace {

Eigen::Vector3d unit_normal(const Positions& V, int a, int b, int c) {
  const Eigen::Vector3d p = V.row(a).transpose(), q = V.row(b).transpose(),
                        r = V.row(c).transpose();
  const Eigen::Vector3d n = (q - p).cross(r - p);
  const double l = n.norm();
  return l > 0 ? Eigen::Vector3d(n / l) : Eigen::Vector3d::Zero();
}

}  // namespace

// A face is folded when it points against the input twice: at most of its
// four samples (centroid, half way from it to each corner) against the normal
// of the closest input face, and against the input face it descends from. The
// second test keeps double-sided input (coincident faces of both orientations,
// where the closest face is either) and thin sheets from counting.
std::size_t count_folds(const InputSurface& in, const Positions& input_V, const Triangles& input_F,
                        const Positions& V, const Triangles& F,
                        const std::vector<int>& face_origin) {
  const Eigen::Index nf = F.rows();
  Positions S(4 * nf, 3);
  std::vector<Eigen::Vector3d> normal(static_cast<std::size_t>(nf));
  for (Eigen::Index f = 0; f < nf; ++f) {
    normal[static_cast<std::size_t>(f)] = unit_normal(V, F(f, 0), F(f, 1), F(f, 2));
    const Eigen::RowVector3d c = (V.row(F(f, 0)) + V.row(F(f, 1)) + V.row(F(f, 2))) / 3.0;
    S.row(4 * f) = c;
    for (int k = 0; k < 3; ++k) S.row(4 * f + 1 + k) = 0.5 * (c + V.row(F(f, k)));
  }
  const auto near = in.tree().closest_batch(S);
  std::size_t folds = 0;
  for (Eigen::Index f = 0; f < nf; ++f) {
    const Eigen::Vector3d& n = normal[static_cast<std::size_t>(f)];
    if (n.isZero()) continue;  // degenerate: no orientation to lose
    int against = 0;
    for (int k = 0; k < 4; ++k) {
      const ClosestPoint& c = near[static_cast<std::size_t>(4 * f + k)];
      if (!c.found()) continue;
      const Triangles& iF = in.F();
      if (n.dot(unit_normal(in.V(), iF(c.face, 0), iF(c.face, 1), iF(c.face, 2))) < 0) ++against;
    }
    if (against < 3) continue;
    const auto o = static_cast<Eigen::Index>(face_origin[static_cast<std::size_t>(f)]);
    if (n.dot(unit_normal(input_V, input_F(o, 0), input_F(o, 1), input_F(o, 2))) < 0) ++folds;
  }
  return folds;
}

void check_target(SimplifyState& s) {
  check_target(s.result.report, s.options, s.target_faces);
}

// The warnings of the finished result: the error target's bound not held as
// measured (a safety net: the search holds it), the face target not reached
// for another reason than the distance cap (whose search says so itself).
void check_target(SimplifyReport& report, const SimplifyOptions& options,
                  std::size_t target_faces) {
  if (options.target == SimplifyTarget::error && report.hausdorff_relative > options.max_error) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "error bound not held: measured Hausdorff distance %.3g %% of the diagonal, "
                  "requested %.3g %%",
                  100.0 * report.hausdorff_relative, 100.0 * options.max_error);
    report.warnings.push_back(buf);
  }
  if (options.target != SimplifyTarget::error && report.output_faces > target_faces) {
    report.target_reached = false;
    if (!report.distance_limited)
      report.warnings.push_back(
          "target of " + std::to_string(target_faces) + " faces not reached (" +
          std::to_string(report.output_faces) +
          " faces left: locked borders, seams, the normal-deviation or quality guards, or "
          "components too small to collapse (a tetrahedron) stopped the decimation)");
  }
}

// Edge-flip post-pass (SimplifyOptions::flip_angle): flips interior, non-seam
// edges between faces whose normals differ by at most `max_angle` (so never
// across a sharper edge) when the flip raises the smaller of the pair's
// smallest angles, keeps every valence >= 3 (and <= max_valence when set) and
// folds no face. A flip moves the surface by about the distance between the
// quad's diagonals (exactly so for a nearly planar quad: the gap between its
// two triangulations is piecewise linear, zero at the corners and largest where
// the diagonals cross); every face carries the motion accumulated by the flips
// that made it, and a flip is done while the sum stays within `tolerance` (so
// the flipped surface stays within `tolerance` of the decimated one however
// many flips chain) or, with `error` (an estimate of every face's distance to
// the input, grown by the same motions), while that stays within
// `error_bound`. Each flip strictly raises the pair's worst angle, so the
// passes end; they are capped anyway. Corner wedges follow their vertices.
// Returns the flips done.
std::size_t flip_flat_edges(TriMesh& m, DecimateState& s, double max_angle, double tolerance,
                            int max_valence, std::vector<double> error, double error_bound) {
  const double cos_max = std::cos(max_angle * M_PI / 180.0);
  auto unit_normal = [&](const TriMesh::Point& a, const TriMesh::Point& b, const TriMesh::Point& c,
                         TriMesh::Point& n) {
    n = OpenMesh::cross(b - a, c - a);
    const double l = n.norm();
    if (!(l > 0)) return false;
    n /= l;
    return true;
  };
  // surface motion accumulated by the flips that made a face (face index)
  std::vector<double> moved(m.n_faces(), 0.0);
  std::size_t total = 0;
  for (int pass = 0; pass < 50; ++pass) {
    std::size_t flips = 0;
    for (auto e : m.edges()) {
      if (m.status(e).deleted() || m.is_boundary(e) || m.property(s.constraint, e)) continue;
      const auto h0 = m.halfedge_handle(e, 0), h1 = m.halfedge_handle(e, 1);
      // h0: c -> a in face (c, a, b); h1: a -> c in face (a, c, d)
      const auto a = m.to_vertex_handle(h0), c = m.to_vertex_handle(h1);
      const auto b = m.to_vertex_handle(m.next_halfedge_handle(h0)),
                 d = m.to_vertex_handle(m.next_halfedge_handle(h1));
      if (b == d || m.valence(a) <= 3 || m.valence(c) <= 3 || !m.is_flip_ok(e)) continue;
      if (max_valence > 0 && (static_cast<int>(m.valence(b)) >= max_valence ||
                              static_cast<int>(m.valence(d)) >= max_valence))
        continue;
      const auto &pa = m.point(a), &pb = m.point(b), &pc = m.point(c), &pd = m.point(d);
      TriMesh::Point n0, n1, m0, m1;
      if (!unit_normal(pc, pa, pb, n0) || !unit_normal(pa, pc, pd, n1)) continue;
      if (OpenMesh::dot(n0, n1) < cos_max) continue;
      // the new faces (a, b, d) and (b, c, d) keep the orientation
      if (!unit_normal(pa, pb, pd, m0) || !unit_normal(pb, pc, pd, m1)) continue;
      if (OpenMesh::dot(m0, m1) < cos_max || OpenMesh::dot(m0, n0) < cos_max ||
          OpenMesh::dot(m0, n1) < cos_max || OpenMesh::dot(m1, n0) < cos_max ||
          OpenMesh::dot(m1, n1) < cos_max)
        continue;
      const double before = std::min(smallest_angle(pc, pa, pb), smallest_angle(pa, pc, pd));
      const double after = std::min(smallest_angle(pa, pb, pd), smallest_angle(pb, pc, pd));
      if (!(after > before + 1e-9)) continue;
      // how far the flip moves the surface: the distance between the diagonals
      const auto x = OpenMesh::cross(pc - pa, pd - pb);
      const double xl = x.norm();
      if (!(xl > 0)) continue;
      const auto f0 = m.face_handle(h0), f1 = m.face_handle(h1);
      const auto i0 = static_cast<std::size_t>(f0.idx()), i1 = static_cast<std::size_t>(f1.idx());
      const double step = std::abs(OpenMesh::dot(pb - pa, x)) / xl;
      const double motion = std::max(moved[i0], moved[i1]) + step;
      const double err = error.empty() ? 0.0 : std::max(error[i0], error[i1]) + step;
      if (motion > tolerance && (error.empty() || err > error_bound)) continue;
      std::array<int, 4> wedge{-1, -1, -1, -1};  // of a, b, c, d
      if (s.has_wedges) {
        wedge = {wedge_of(m, s, f0, a), wedge_of(m, s, f0, b), wedge_of(m, s, f0, c),
                 wedge_of(m, s, f1, d)};
      }
      m.flip(e);
      for (auto f : {m.face_handle(h0), m.face_handle(h1)}) {
        moved[static_cast<std::size_t>(f.idx())] = motion;
        if (!error.empty()) error[static_cast<std::size_t>(f.idx())] = err;
      }
      if (s.has_wedges)
        for (auto f : {m.face_handle(h0), m.face_handle(h1)})
          set_flipped_wedges(m, s, f, {a, b, c, d}, wedge);
      ++flips;
    }
    total += flips;
    if (flips == 0) break;
  }
  return total;
}

}  // namespace fairmesh::detail
