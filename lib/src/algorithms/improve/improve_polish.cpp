// improve(), polish: the global solve evens the triangles in the mean, but a
// stretched regular grid is its own uniform Laplacian's equilibrium and the
// least-squares compromise leaves single bad triangles. Every vertex of a
// triangle under polish_angle or polish_ratio then moves on its own: free
// vertices on the surface, curve vertices along their curve, each to raise
// its ring's quality (per triangle its radius ratio, a barrier against
// slivers, minus polish_weight times the radians by which its smallest
// angle falls short of polish_angle), by a pattern search whose candidates
// are projected; no ring face may flip or degenerate, and no sample of a ring
// face may leave the error bound. A few sweeps, then the two-sided error is
// measured as above and moves next to a violation are undone until it holds.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include "algorithms/improve/improve_steps.hpp"
#include "geometry/mesh_topology.hpp"

namespace fairmesh::improve_steps {

namespace {

// quality of a ring that would flip or degenerate
constexpr double none = -std::numeric_limits<double>::infinity();
// the barrier: a sliver costs more than any gain of its neighbours (without
// it the sum trades one triangle down to RR 0 on noisy scans)
constexpr double barrier = 0.1;

// The search frame of a vertex: directions in the tangent plane (or t1 along
// the chord of its two curve neighbours) and the ring's mean half edge length.
struct Frame {
  Eigen::Vector3d t1, t2;
  double length = 0;
};

// The polish of one ImproveState: its sweeps over the vertices and the undoing
// of moves next to violations.
class Polish {
 public:
  explicit Polish(ImproveState& state);
  // At most polish_sweeps passes, until one moves nothing.
  void sweeps();
  // Undoes moves next to error violations and flipped or degenerate faces: the
  // blamed vertices, else their rings, else all (the state before is valid).
  void undo_violations();

 private:
  std::array<Eigen::Vector3d, 3> corners(const Positions& P, int f, int v,
                                         const Eigen::Vector3d& p) const;
  double ring_quality(const Positions& P, int v, const Eigen::Vector3d& p) const;
  bool needs_polish(const Positions& P, int v) const;
  bool ring_within(const Positions& P, int v, const Eigen::Vector3d& p) const;
  bool place(int v, bool on_curve, const Eigen::Vector3d& at, double max_distance,
             Eigen::Vector3d& out) const;
  bool frame(int v, bool on_curve, Frame& out) const;
  bool search(int v, bool on_curve, const Frame& fr, Eigen::Vector3d& p, double& q) const;
  bool within_bound(int v, bool on_curve, const Eigen::Vector3d& start, double q_start,
                    Eigen::Vector3d& p) const;
  bool polish_vertex(int v);
  bool undo(int v);

  ImproveState& s;
  const double polish_rad;
  // Every comparison of a smallest angle here is with polish_rad or the fold check's
  // min_angle_rad: angles clearly above both need no atan2 (detail::triangle_shape).
  const double angle_floor, cot_floor;
  detail::VertexFaces vertex_faces;
  Positions before;     // X before the sweeps
  double allowed = 0;   // the error bound of the polish
  bool cached = false;  // the measure's cache covers X's faces
  std::vector<int> polished;
  std::vector<bool> is_polished, undone;
};

Polish::Polish(ImproveState& state)
    : s(state),
      polish_rad(state.options.polish_angle * deg),
      angle_floor(std::max(polish_rad, state.checks.min_angle_rad)),
      cot_floor(std::cos(angle_floor) / std::sin(angle_floor)),
      vertex_faces(detail::build_vertex_faces(static_cast<int>(state.n), state.F)) {
  const Triangles& F = s.F;
  before = s.X;
  // The ring's faces with v at p stay within the bound of the surface (mesh
  // to surface, sampled as measure() samples: a face whose previous largest
  // distance plus its corners' displacement stays below the bound is within
  // it; else its grid, 4x finer where it comes within half the bound). The
  // other direction is left to the measurement after the sweeps.
  allowed = s.control ? std::max(s.report.error_bound, s.report.output_error) : 0.0;
  cached = s.control && s.error->cache().valid &&
           s.error->cache().face_max.size() == static_cast<std::size_t>(F.rows());
  is_polished.assign(static_cast<std::size_t>(s.n), false);
}

// The corners of face f of P, with v at p.
std::array<Eigen::Vector3d, 3> Polish::corners(const Positions& P, int f, int v,
                                               const Eigen::Vector3d& p) const {
  std::array<Eigen::Vector3d, 3> c;
  for (int k = 0; k < 3; ++k) c[k] = s.F(f, k) == v ? p : Eigen::Vector3d(P.row(s.F(f, k)));
  return c;
}

// quality of v's ring with v at p; `none` when a ring face would flip or
// degenerate (as bad_faces() judges)
double Polish::ring_quality(const Positions& P, int v, const Eigen::Vector3d& p) const {
  const FaceChecks& checks = s.checks;
  double q = 0;
  for (int f : vertex_faces[static_cast<std::size_t>(v)]) {
    const auto c = corners(P, f, v, p);
    const Eigen::Vector3d n1 = (c[1] - c[0]).cross(c[2] - c[0]);
    const Eigen::Vector3d& n0 = s.features.face_normals[static_cast<std::size_t>(f)];
    const double l = n0.norm() * n1.norm();
    if (!(l > 0) || n0.dot(n1) <= checks.cos_flip * l) return none;
    // the smallest angle only matters below angle_floor (see the constructor)
    const detail::TriangleShape shape =
        detail::triangle_shape(c[0], c[1], c[2], angle_floor, cot_floor);
    const double a = shape.min_angle;
    if (a < checks.min_angle_rad && a < checks.input_min_angle[static_cast<std::size_t>(f)])
      return none;
    const double rr = std::max(shape.radius_ratio, 1e-12);
    q += rr - barrier / rr + s.options.polish_weight * std::min(0.0, a - polish_rad);
  }
  return q;
}

bool Polish::needs_polish(const Positions& P, int v) const {
  for (int f : vertex_faces[static_cast<std::size_t>(v)]) {
    const auto c = corners(P, f, -1, {});
    const detail::TriangleShape shape =
        detail::triangle_shape(c[0], c[1], c[2], angle_floor, cot_floor);
    if (shape.min_angle < polish_rad || shape.radius_ratio < s.options.polish_ratio) return true;
  }
  return false;
}

bool Polish::ring_within(const Positions& P, int v, const Eigen::Vector3d& p) const {
  if (!s.control) return true;
  for (int f : vertex_faces[static_cast<std::size_t>(v)]) {
    const auto c = corners(P, f, v, p);
    if (cached) {
      double shift = 0;
      for (int k = 0; k < 3; ++k)
        shift = std::max(shift, (c[k] - before.row(s.F(f, k)).transpose()).norm());
      if (s.error->cache().face_max[static_cast<std::size_t>(f)] + shift < allowed) continue;
    }
    double longest = 0;
    for (int k = 0; k < 3; ++k) longest = std::max(longest, (c[k] - c[(k + 1) % 3]).norm());
    int g = grid_for(longest, s.error->sample_spacing());
    for (int pass = 0; pass < 2; ++pass, g = std::min(max_grid, refine_factor * g)) {
      double worst = 0;
      for (int i = 0; i <= g; ++i)
        for (int j = 0; i + j <= g; ++j) {
          const ClosestPoint h =
              s.surface->tree().closest((i * c[0] + j * c[1] + (g - i - j) * c[2]) / g, allowed);
          if (!h.found()) return false;
          worst = std::max(worst, h.distance());
        }
      if (worst < 0.5 * allowed) break;
    }
  }
  return true;
}

// candidates onto the surface (at most max_distance away) or the curve
bool Polish::place(int v, bool on_curve, const Eigen::Vector3d& at, double max_distance,
                   Eigen::Vector3d& out) const {
  if (on_curve) {
    out = onto_curve(s.V, s.features.curve, v, at);
    return true;
  }
  const ClosestPoint c = s.surface->tree().closest(at, max_distance);
  if (c.found()) out = c.point;
  return c.found();
}

// search directions: the tangent plane, or along the curve (the chord of its
// two curve neighbours); steps from a quarter of the ring's mean edge length
bool Polish::frame(int v, bool on_curve, Frame& out) const {
  const Positions& X = s.X;
  const Triangles& F = s.F;
  const auto u = static_cast<std::size_t>(v);
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  double length = 0;
  for (int f : vertex_faces[u]) {
    normal += face_normal(X, F, f);
    for (int k = 0; k < 3; ++k)
      if (F(f, k) != v) length += 0.5 * (X.row(F(f, k)) - X.row(v)).norm();
  }
  length /= static_cast<double>(vertex_faces[u].size());
  if (!(normal.norm() > 0) || !(length > 0)) return false;
  normal.normalize();
  Eigen::Vector3d t1 = normal.unitOrthogonal(), t2 = normal.cross(t1);
  if (on_curve) {
    const auto& curve = s.features.curve[u];
    t1 = X.row(curve[1]) - X.row(curve[0]);
    if (!(t1.norm() > 0)) return false;
    t1.normalize();
  }
  out = {t1, t2, length};
  return true;
}

// The pattern search from p (quality q): true when it found a better point (p, q).
bool Polish::search(int v, bool on_curve, const Frame& fr, Eigen::Vector3d& p, double& q) const {
  const Positions& X = s.X;
  bool moved = false;
  double step = 0.25 * fr.length;
  for (int it = 0; it < 40 && step > 0.01 * fr.length; ++it) {
    std::array<std::pair<double, Eigen::Vector3d>, 8> cand;
    std::size_t nc = 0;
    // candidates ranked in the tangent plane (or along the chord), then
    // projected best first: the projection moves them by O(step^2)
    for (int d = 0; d < 8; d += on_curve ? 4 : 1) {
      const double a = d * M_PI / 4;
      const Eigen::Vector3d target = p + step * (std::cos(a) * fr.t1 + std::sin(a) * fr.t2);
      const double cq = ring_quality(X, v, target);
      if (cq > q + 1e-9) cand[nc++] = {cq, target};
    }
    for (std::size_t k = 1; k < nc; ++k)  // best first (insertion sort, at most 8)
      for (std::size_t j = k; j > 0 && cand[j].first > cand[j - 1].first; --j)
        std::swap(cand[j], cand[j - 1]);
    bool took = false;
    for (std::size_t k = 0; k < nc && !took; ++k) {
      // p is on the surface, so its closest point is at most `step` away
      Eigen::Vector3d at;
      if (!place(v, on_curve, cand[k].second, 1.01 * step, at)) continue;
      const double cq = ring_quality(X, v, at);
      if (cq > q + 1e-9) {
        q = cq;
        p = at;
        took = moved = true;
      }
    }
    if (!took) step *= 0.5;
  }
  return moved;
}

// the error bound for the end point p, else part of the way there (the start
// is within it); one check per vertex and try, not per step
bool Polish::within_bound(int v, bool on_curve, const Eigen::Vector3d& start, double q_start,
                          Eigen::Vector3d& p) const {
  const Positions& X = s.X;
  bool ok = ring_within(X, v, p);
  for (double t : {0.5, 0.25}) {
    if (ok) break;
    Eigen::Vector3d at;
    if (!place(v, on_curve, start + t * (p - start), std::numeric_limits<double>::infinity(), at))
      continue;
    if (ring_quality(X, v, at) > q_start + 1e-9 && ring_within(X, v, at)) {
      p = at;
      ok = true;
    }
  }
  return ok;
}

// Polishes vertex v if it is a free or curve vertex of a bad triangle: true
// when it moved.
bool Polish::polish_vertex(int v) {
  Positions& X = s.X;
  const auto u = static_cast<std::size_t>(v);
  const VertexKind kind = s.features.kind[u];
  const bool on_curve = kind == VertexKind::curve;
  if ((kind != VertexKind::free && !on_curve) || s.restored[u] || vertex_faces[u].empty() ||
      !needs_polish(X, v))
    return false;
  Eigen::Vector3d p = X.row(v).transpose();
  double q = ring_quality(X, v, p);
  if (q == none) return false;
  Frame fr;
  if (!frame(v, on_curve, fr)) return false;
  const Eigen::Vector3d start = p;
  const double q_start = q;
  if (!search(v, on_curve, fr, p, q)) return false;
  if (!within_bound(v, on_curve, start, q_start, p)) return false;
  X.row(v) = p.transpose();
  if (!is_polished[u]) {
    is_polished[u] = true;
    polished.push_back(v);
  }
  return true;
}

void Polish::sweeps() {
  const ImproveOptions& options = s.options;
  for (int sweep = 0; sweep < options.polish_sweeps; ++sweep) {
    // one phase per sweep, its fraction through the vertices: a long polish
    // shows progress
    const std::string phase = "improve: polish sweep " + std::to_string(sweep + 1) + "/" +
                              std::to_string(options.polish_sweeps);
    s.progress.report(phase, 0.0);
    s.progress.check();
    std::size_t moves = 0;
    for (int v = 0; v < s.n; ++v) {
      if (polish_vertex(v)) ++moves;
      if ((v & 4095) == 4095) {
        s.progress.report(phase, static_cast<double>(v) / s.n);
        s.progress.check();
      }
    }
    if (moves == 0) break;
  }
  s.report.polished_vertices = polished.size();
}

bool Polish::undo(int v) {
  const auto u = static_cast<std::size_t>(v);
  if (!is_polished[u] || undone[u]) return false;
  s.X.row(v) = before.row(v);
  undone[u] = true;
  ++s.report.polish_undone;
  return true;
}

void Polish::undo_violations() {
  const Triangles& F = s.F;
  ImproveReport& report = s.report;
  undone.assign(static_cast<std::size_t>(s.n), false);
  while (!polished.empty()) {
    ++report.polish_rounds;
    std::vector<bool> mark(static_cast<std::size_t>(s.n), false);
    const double e = s.control ? s.measure(s.X, allowed, &mark, true) : 0.0;
    const std::vector<int> now_bad = s.checks.bad_faces(s.X);
    for (int f : now_bad)
      for (int k = 0; k < 3; ++k) mark[static_cast<std::size_t>(F(f, k))] = true;
    if (!(e > allowed) && now_bad.size() <= s.bad.size()) {
      if (s.control) report.output_error = e;
      break;
    }
    bool changed = false;
    for (int v = 0; v < s.n; ++v)
      if (mark[static_cast<std::size_t>(v)]) changed = undo(v) || changed;
    for (Eigen::Index f = 0; f < F.rows() && !changed; ++f)
      if (mark[static_cast<std::size_t>(F(f, 0))] || mark[static_cast<std::size_t>(F(f, 1))] ||
          mark[static_cast<std::size_t>(F(f, 2))])
        for (int k = 0; k < 3; ++k) changed = undo(F(f, k)) || changed;
    if (!changed) {
      for (int v : polished) undo(v);
      if (s.control) report.output_error = s.measure(s.X, allowed, nullptr, true);
      break;
    }
  }
}

}  // namespace

void ImproveState::polish() {
  if (!(options.polish && surface && options.projection != Projection::none &&
        options.polish_sweeps > 0))
    return;
  const auto tp = Clock::now();
  Polish p(*this);
  p.sweeps();
  p.undo_violations();
  bad = checks.bad_faces(X);
  report.polish_seconds = seconds_since(tp);
}

}  // namespace fairmesh::improve_steps
