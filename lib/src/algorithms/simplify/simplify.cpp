#include "fairmesh/algorithms/simplify.hpp"

#include <OpenMesh/Tools/Decimater/ModHausdorffT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/Observer.hh>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "algorithms/simplify/decimate_modules.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "algorithms/simplify/lazy_decimater.hpp"
#include "core/openmesh_quiet.hpp"
#include "algorithms/simplify/simplify_internal.hpp"

namespace fairmesh {

namespace detail {

// Smallest angle of triangle (p, q, r), radians (0 for degenerate ones).
double smallest_angle(const TriMesh::Point& p, const TriMesh::Point& q, const TriMesh::Point& r) {
  const TriMesh::Point c[3] = {p, q, r};
  double best = M_PI;
  for (int k = 0; k < 3; ++k) {
    const auto u = c[(k + 1) % 3] - c[k], v = c[(k + 2) % 3] - c[k];
    const double s = OpenMesh::cross(u, v).norm();
    if (!(s > 0)) return 0.0;
    best = std::min(best, std::atan2(s, OpenMesh::dot(u, v)));
  }
  return best;
}

// The input vertices strictly between a and c on an input crease chain from a
// to c (through vertices of crease degree 2 only, at most max_length long), in
// order from a; empty when there is none.
std::vector<int> crease_path(const std::vector<std::vector<int>>& nbrs, const Positions& V, int a,
                             int c, double max_length) {
  for (int first : nbrs[static_cast<std::size_t>(a)]) {
    std::vector<int> path;
    int prev = a, cur = first;
    double length = (V.row(a) - V.row(first)).norm();
    bool ok = true;
    while (cur != c) {
      const auto& n = nbrs[static_cast<std::size_t>(cur)];
      if (n.size() != 2 || length > max_length) {
        ok = false;
        break;
      }
      path.push_back(cur);
      const int next = n[0] == prev ? n[1] : n[0];
      length += (V.row(cur) - V.row(next)).norm();
      prev = cur;
      cur = next;
    }
    if (ok && !path.empty()) return path;
  }
  return {};
}

// Largest distance to the input of a few points of triangle (a, b, c): its
// centroid and edge midpoints (its corners are input vertices).
double triangle_error(const ClosestPointTree& input, const TriMesh::Point& a,
                      const TriMesh::Point& b, const TriMesh::Point& c) {
  const Eigen::Vector3d p(a[0], a[1], a[2]), q(b[0], b[1], b[2]), r(c[0], c[1], c[2]);
  double e = 0;
  for (const Eigen::Vector3d& x :
       {Eigen::Vector3d((p + q + r) / 3.0), Eigen::Vector3d(0.5 * (p + q)),
        Eigen::Vector3d(0.5 * (q + r)), Eigen::Vector3d(0.5 * (r + p))}) {
    const ClosestPoint cp = input.closest(x);
    if (cp.found()) e = std::max(e, cp.distance());
  }
  return e;
}

void set_flipped_wedges(TriMesh& m, const DecimateState& s, TriMesh::FaceHandle f,
                        const std::array<TriMesh::VertexHandle, 4>& vs,
                        const std::array<int, 4>& wedge) {
  CornerWedges cw;
  int k = 0;
  for (auto v : m.fv_range(f)) {
    cw.vertex[k] = v.idx();
    for (int j = 0; j < 4; ++j)
      if (vs[j] == v) cw.wedge[k] = wedge[j];
    ++k;
  }
  m.property(s.wedges, f) = cw;
}

int input_wedge_toward(const Positions& V, const Triangles& F, const Triangles& corner_wedges,
                       const std::vector<int>& faces_of_p, int p, const TriMesh::Point& n) {
  int wedge = -1;
  double best = -2;
  for (int f : faces_of_p) {
    const Eigen::Vector3d x0 = V.row(F(f, 0)), x1 = V.row(F(f, 1)), x2 = V.row(F(f, 2));
    Eigen::Vector3d fn = (x1 - x0).cross(x2 - x0);
    if (!(fn.norm() > 0)) continue;
    fn.normalize();
    const double d = fn.dot(Eigen::Vector3d(n[0], n[1], n[2]));
    if (d > best) {
      best = d;
      for (int j = 0; j < 3; ++j)
        if (F(f, j) == p) wedge = corner_wedges(f, j);
    }
  }
  return wedge;
}

CornerWedges split_face_wedges(const TriMesh& m, TriMesh::FaceHandle f, TriMesh::VertexHandle vm,
                               int w_new, const CornerWedges& old) {
  CornerWedges cw;
  int j = 0;
  for (auto v : m.fv_range(f)) {
    cw.vertex[j] = v.idx();
    cw.wedge[j] = v == vm ? w_new : old.find(v.idx());
    ++j;
  }
  return cw;
}

}  // namespace detail

namespace {

using detail::crease_path;
using detail::smallest_angle;
using detail::triangle_error;

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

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
std::size_t flip_flat_edges(TriMesh& m, detail::DecimateState& s, double max_angle,
                            double tolerance, int max_valence, std::vector<double> error,
                            double error_bound) {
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
        wedge = {detail::wedge_of(m, s, f0, a), detail::wedge_of(m, s, f0, b),
                 detail::wedge_of(m, s, f0, c), detail::wedge_of(m, s, f1, d)};
      }
      m.flip(e);
      for (auto f : {m.face_handle(h0), m.face_handle(h1)}) {
        moved[static_cast<std::size_t>(f.idx())] = motion;
        if (!error.empty()) error[static_cast<std::size_t>(f.idx())] = err;
      }
      if (s.has_wedges)
        for (auto f : {m.face_handle(h0), m.face_handle(h1)})
          detail::set_flipped_wedges(m, s, f, {a, b, c, d}, wedge);
      ++flips;
    }
    total += flips;
    if (flips == 0) break;
  }
  return total;
}

// Input crease graph of crease_refine: for every input vertex, its neighbours
// across input edges whose dihedral angle exceeds the crease angle.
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

// What crease_refine needs of the input besides the TriMesh.
struct CreaseInput {
  const Positions& V;
  const Triangles& F;
  const Triangles* corner_wedges;                     // null without wedges
  const std::vector<std::vector<int>>& crease;        // crease_graph()
  const std::vector<std::vector<int>>* vertex_faces;  // input faces of every vertex (wedges only)
  const ClosestPointTree& tree;                       // over the input
  double error_bound;                                 // per new face
};

// One round of crease splits (SimplifyOptions::crease_refine): every crease
// edge of the decimated mesh longer than `aspect` times the height of one of
// its triangles is split at the input crease vertex (between its ends) that
// maximises the smallest angle of the four new faces, when that raises the
// pair's smallest angle and the new faces stay within the error bound. Edges
// next to a face already changed in this round wait for the next one.
// `face_input` and `error` (per face) grow with the new faces. Returns the splits.
std::size_t split_crease_edges(TriMesh& m, detail::DecimateState& s, const CreaseInput& in,
                               const std::vector<TriMesh::VertexHandle>& vh, double cos_crease,
                               double aspect, std::vector<int>& face_input,
                               std::vector<double>& error, std::size_t max_splits) {
  struct Candidate {
    double ratio;
    TriMesh::EdgeHandle e;
  };
  std::vector<Candidate> cand;
  for (auto e : m.edges()) {
    if (m.status(e).deleted() || m.is_boundary(e)) continue;
    const auto h0 = m.halfedge_handle(e, 0), h1 = m.halfedge_handle(e, 1);
    const auto a = m.to_vertex_handle(h0), c = m.to_vertex_handle(h1);
    if (in.crease[static_cast<std::size_t>(a.idx())].empty() ||
        in.crease[static_cast<std::size_t>(c.idx())].empty())
      continue;
    auto n0 = m.calc_face_normal(m.face_handle(h0)), n1 = m.calc_face_normal(m.face_handle(h1));
    const double l0 = n0.norm(), l1 = n1.norm();
    if (!(l0 > 0 && l1 > 0) || OpenMesh::dot(n0, n1) / (l0 * l1) >= cos_crease) continue;
    const auto b = m.to_vertex_handle(m.next_halfedge_handle(h0)),
               d = m.to_vertex_handle(m.next_halfedge_handle(h1));
    const auto ac = m.point(c) - m.point(a);
    const double len = ac.norm();
    if (!(len > 0)) continue;
    const double hb = OpenMesh::cross(ac, m.point(b) - m.point(a)).norm() / len,
                 hd = OpenMesh::cross(ac, m.point(d) - m.point(a)).norm() / len;
    const double h = std::min(hb, hd);
    if (!(h > 0) || len <= aspect * h) continue;
    cand.push_back({len / h, e});
  }
  std::sort(cand.begin(), cand.end(),
            [](const Candidate& x, const Candidate& y) { return x.ratio > y.ratio; });
  std::vector<char> touched(m.n_faces(), 0);
  std::size_t splits = 0;
  for (const Candidate& k : cand) {
    if (splits >= max_splits) break;
    const auto e = k.e;
    const auto h0 = m.halfedge_handle(e, 0), h1 = m.halfedge_handle(e, 1);
    const auto f0 = m.face_handle(h0), f1 = m.face_handle(h1);
    if (touched[static_cast<std::size_t>(f0.idx())] || touched[static_cast<std::size_t>(f1.idx())])
      continue;
    // h0: c -> a in face (c, a, b); h1: a -> c in face (a, c, d)
    const auto a = m.to_vertex_handle(h0), c = m.to_vertex_handle(h1);
    const auto b = m.to_vertex_handle(m.next_halfedge_handle(h0)),
               d = m.to_vertex_handle(m.next_halfedge_handle(h1));
    const auto &pa = m.point(a), &pb = m.point(b), &pc = m.point(c), &pd = m.point(d);
    const std::vector<int> path =
        crease_path(in.crease, in.V, a.idx(), c.idx(), 4.0 * (pc - pa).norm());
    if (path.empty()) continue;
    const double before = std::min(smallest_angle(pc, pa, pb), smallest_angle(pa, pc, pd));
    const auto nf0 = m.calc_face_normal(f0), nf1 = m.calc_face_normal(f1);
    // the split keeps the angles at a and c (p lies on the crease line when
    // the crease is straight); it must not lower the pair's smallest angle
    int best = -1;
    double best_angle = before - 1e-9;
    for (int v : path) {
      const auto& vh_v = vh[static_cast<std::size_t>(v)];
      if (!m.status(vh_v).deleted()) continue;  // a live vertex elsewhere: not this edge's
      const TriMesh::Point p(in.V(v, 0), in.V(v, 1), in.V(v, 2));
      // the new faces (c, p, b), (p, a, b), (a, p, d), (p, c, d) may not fold
      const auto g0 = OpenMesh::cross(p - pc, pb - pc), g1 = OpenMesh::cross(pa - p, pb - p),
                 g2 = OpenMesh::cross(p - pa, pd - pa), g3 = OpenMesh::cross(pc - p, pd - p);
      if (OpenMesh::dot(g0, nf0) <= 0 || OpenMesh::dot(g1, nf0) <= 0 ||
          OpenMesh::dot(g2, nf1) <= 0 || OpenMesh::dot(g3, nf1) <= 0)
        continue;
      const double q = std::min(std::min(smallest_angle(pc, p, pb), smallest_angle(p, pa, pb)),
                                std::min(smallest_angle(pa, p, pd), smallest_angle(p, pc, pd)));
      if (q > best_angle) {
        best_angle = q;
        best = v;
      }
    }
    if (best < 0) continue;
    const TriMesh::Point p(in.V(best, 0), in.V(best, 1), in.V(best, 2));
    const double err =
        std::max(std::max(triangle_error(in.tree, pc, p, pb), triangle_error(in.tree, p, pa, pb)),
                 std::max(triangle_error(in.tree, pa, p, pd), triangle_error(in.tree, p, pc, pd)));
    if (err > in.error_bound) continue;
    // the split vertex's attribute id on each side: its corner in the input
    // face of that side (the incident input face best aligned with the side)
    int wedge_side[2] = {-1, -1};
    detail::CornerWedges cw_side[2];
    if (s.has_wedges) {
      cw_side[0] = m.property(s.wedges, f0);
      cw_side[1] = m.property(s.wedges, f1);
      for (int side = 0; side < 2; ++side)
        wedge_side[side] = detail::input_wedge_toward(
            in.V, in.F, *in.corner_wedges, (*in.vertex_faces)[static_cast<std::size_t>(best)], best,
            side == 0 ? nf0 : nf1);
    }
    const int group_side[2] = {s.has_groups ? m.property(s.group, f0) : 0,
                               s.has_groups ? m.property(s.group, f1) : 0};
    const int input_side[2] = {face_input[static_cast<std::size_t>(f0.idx())],
                               face_input[static_cast<std::size_t>(f1.idx())]};
    const auto vm = vh[static_cast<std::size_t>(best)];
    m.status(vm).set_deleted(false);
    m.split(e, vm);
    face_input.resize(m.n_faces(), -1);
    error.resize(m.n_faces(), 0.0);
    touched.resize(m.n_faces(), 0);
    for (auto f : m.vf_range(vm)) {
      int side = 0;
      for (auto v : m.fv_range(f))
        if (v == d) side = 1;
      const auto fi = static_cast<std::size_t>(f.idx());
      face_input[fi] = input_side[side];
      error[fi] = err;
      touched[fi] = 1;
      if (s.has_groups) m.property(s.group, f) = group_side[side];
      if (s.has_wedges)
        m.property(s.wedges, f) =
            detail::split_face_wedges(m, f, vm, wedge_side[side], cw_side[side]);
      m.status(f).set_deleted(false);
    }
    for (auto x : m.ve_range(vm)) detail::update_constraint(m, s, x);
    for (auto v : {vm, a, b, c, d}) detail::update_vertex(m, s, v);
    ++splits;
  }
  return splits;
}
}  // namespace

void validate(const SimplifyOptions& o) {
  switch (o.target) {
    case SimplifyTarget::ratio:
      if (!(o.ratio > 0.0 && o.ratio <= 1.0))
        throw InvalidArgument("simplify: ratio must be in (0, 1], got " + std::to_string(o.ratio));
      break;
    case SimplifyTarget::faces:
      if (o.faces < 1) throw InvalidArgument("simplify: target face count must be at least 1");
      break;
    case SimplifyTarget::error:
      if (!(o.max_error > 0.0 && std::isfinite(o.max_error)))
        throw InvalidArgument("simplify: max_error must be a positive relative distance, got " +
                              std::to_string(o.max_error));
      break;
  }
  if (!(o.max_normal_deviation > 0.0 && o.max_normal_deviation <= 180.0))
    throw InvalidArgument("simplify: max_normal_deviation must be in (0, 180] degrees");
  if (!(o.min_angle >= 0.0 && o.min_angle < 60.0))
    throw InvalidArgument("simplify: min_angle must be in [0, 60) degrees");
  if (o.max_valence != 0 && o.max_valence < 6)
    throw InvalidArgument("simplify: max_valence must be 0 (off) or at least 6");
  if (!(o.flip_angle >= 0.0 && o.flip_angle < 90.0))
    throw InvalidArgument("simplify: flip_angle must be in [0, 90) degrees");
  if (!(o.flip_tolerance >= 0.0 && std::isfinite(o.flip_tolerance)))
    throw InvalidArgument("simplify: flip_tolerance must be >= 0");
  if (!(o.flip_error_growth >= 0.0 && std::isfinite(o.flip_error_growth)))
    throw InvalidArgument("simplify: flip_error_growth must be >= 0");
  if (!(o.crease_angle > 0.0 && o.crease_angle < 180.0))
    throw InvalidArgument("simplify: crease_angle must be in (0, 180) degrees");
  if (!(o.crease_aspect > 1.0 && std::isfinite(o.crease_aspect)))
    throw InvalidArgument("simplify: crease_aspect must be > 1");
  if (!(o.normal_angle >= 0.0 && o.normal_angle <= 180.0))
    throw InvalidArgument("simplify: normal_angle must be in [0, 180] degrees");
  if (!(o.seam_quadric_weight >= 0.0 && std::isfinite(o.seam_quadric_weight)))
    throw InvalidArgument("simplify: seam_quadric_weight must be >= 0");
  if (!(o.remesh_error_growth > 0.0 && std::isfinite(o.remesh_error_growth)))
    throw InvalidArgument("simplify: remesh_error_growth must be > 0");
  if (o.remesh_iterations < 0 || o.remesh_iterations > 100)
    throw InvalidArgument("simplify: remesh_iterations must be in [0, 100], got " +
                          std::to_string(o.remesh_iterations));
}

SimplifyResult simplify(const Positions& input_positions, const Triangles& F,
                        const SimplifyOptions& options, const SimplifyConstraints& constraints,
                        const Progress& progress) {
  validate(options);
  const Eigen::Index nv = input_positions.rows(), nf = F.rows();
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
  if (!input_positions.allFinite())
    throw InvalidArgument("simplify: positions contain NaN or infinity");
  // A mesh far from the origin (further than its own size: a part placed at 1e6
  // in world or georeferenced coordinates) is simplified in coordinates centred
  // on its bounding box: the quadric error of a point far from the origin is a
  // difference of terms ~1e12 and loses its precision (fandisk moved by 1e6,
  // simplified to 10%, ended 130x as far from the input). Meshes near the
  // origin keep their coordinates, so their results stay exactly as they were
  // (QEM breaks its many zero-error ties by rounding). The result's positions
  // are the input's own rows either way.
  Eigen::RowVector3d center = Eigen::RowVector3d::Zero();
  if (nv > 0) {
    const Eigen::RowVector3d lo_all = input_positions.colwise().minCoeff(),
                             hi_all = input_positions.colwise().maxCoeff();
    const Eigen::RowVector3d mid = 0.5 * (lo_all + hi_all);
    if (mid.norm() > (hi_all - lo_all).norm()) center = mid;
  }
  const Positions V = input_positions.rowwise() - center;

  const auto t0 = Clock::now();
  SimplifyResult result;
  SimplifyReport& report = result.report;
  report.input_faces = static_cast<std::size_t>(nf);

  // --- the halfedge mesh; faces OpenMesh rejects are carried along untouched
  // (DecimationMesh: a TriMesh with the Decimater's per-candidate topology tests inlined)
  detail::DecimationMesh m;
  m.reserve(static_cast<std::size_t>(nv), static_cast<std::size_t>(3 * nf),
            static_cast<std::size_t>(nf));
  std::vector<TriMesh::VertexHandle> vh;
  vh.reserve(static_cast<std::size_t>(nv));
  for (Eigen::Index i = 0; i < nv; ++i)
    vh.push_back(m.add_vertex(TriMesh::Point(V(i, 0), V(i, 1), V(i, 2))));
  std::vector<int> face_input;   // TriMesh face -> input face
  std::vector<int> extra_faces;  // input faces kept as they are
  std::vector<bool> used(static_cast<std::size_t>(nv), false),
      locked(static_cast<std::size_t>(nv), false);
  std::size_t degenerate = 0;
  std::optional<detail::QuietOpenMesh> quiet(std::in_place);
  for (Eigen::Index f = 0; f < nf; ++f) {
    const int a = F(f, 0), b = F(f, 1), c = F(f, 2);
    if (a == b || b == c || a == c) {
      ++degenerate;
      continue;
    }
    for (int k = 0; k < 3; ++k) used[static_cast<std::size_t>(F(f, k))] = true;
    const auto fh = m.add_face(vh[a], vh[b], vh[c]);
    if (fh.is_valid()) {
      face_input.push_back(static_cast<int>(f));
    } else {
      extra_faces.push_back(static_cast<int>(f));
      for (int k = 0; k < 3; ++k) locked[static_cast<std::size_t>(F(f, k))] = true;
    }
  }
  quiet.reset();
  if (degenerate)
    report.warnings.push_back(std::to_string(degenerate) + " faces with repeated corners dropped");
  if (!extra_faces.empty())
    report.warnings.push_back(std::to_string(extra_faces.size()) +
                              " non-manifold faces kept unsimplified (their vertices locked)");

  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (Eigen::Index i = 0; i < nv; ++i)
    if (used[static_cast<std::size_t>(i)]) {
      lo = lo.cwiseMin(V.row(i).transpose());
      hi = hi.cwiseMax(V.row(i).transpose());
    }
  for (bool u : used) report.input_vertices += u ? 1 : 0;
  report.diagonal = report.input_vertices ? (hi - lo).norm() : 0.0;

  // --- shared state of the modules
  detail::DecimateState state;
  state.has_wedges = has_wedges;
  state.preserve_seams = options.preserve_seams;
  state.min_angle_cos = options.min_angle > 0 ? std::cos(options.min_angle * M_PI / 180.0) : 2.0;
  state.seam_weight = options.seam_quadric_weight;
  state.max_valence = options.max_valence;
  m.add_property(state.constraint);
  m.add_property(state.user_locked);
  m.add_property(state.degree);
  if (has_wedges) {
    m.add_property(state.wedges);
    for (auto f : m.faces()) {
      const int src = face_input[static_cast<std::size_t>(f.idx())];
      detail::CornerWedges cw;
      for (int k = 0; k < 3; ++k) {
        cw.vertex[k] = F(src, k);
        cw.wedge[k] = constraints.corner_wedges(src, k);
      }
      m.property(state.wedges, f) = cw;
    }
  }
  if (!constraints.face_groups.empty()) {
    state.has_groups = true;
    m.add_property(state.group);
    for (auto f : m.faces())
      m.property(state.group, f) =
          constraints
              .face_groups[static_cast<std::size_t>(face_input[static_cast<std::size_t>(f.idx())])];
  }
  for (auto v : m.vertices()) {
    const auto i = static_cast<std::size_t>(v.idx());
    bool l = locked[i] || (!constraints.locked.empty() && constraints.locked[i]);
    if (options.lock_border && m.is_boundary(v)) l = true;
    m.property(state.user_locked, v) = l;
  }
  for (auto e : m.edges()) detail::update_constraint(m, state, e);
  for (auto v : m.vertices()) detail::update_vertex(m, state, v);
  for (auto e : m.edges())
    if (m.property(state.constraint, e) && !m.is_boundary(e)) ++report.seam_edges;
  for (auto v : m.vertices())
    if (used[static_cast<std::size_t>(v.idx())] && m.status(v).locked()) ++report.locked_vertices;

  // --- decimation
  const std::size_t mesh_faces = m.n_faces();
  std::size_t target_faces = 0;
  if (options.target == SimplifyTarget::ratio)
    target_faces =
        std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(options.ratio * nf)));
  else if (options.target == SimplifyTarget::faces)
    target_faces = options.faces;
  report.target_faces = target_faces;

  // --- the input as a closest-point tree and the decimated faces' estimated
  // distances to it (flip_error_growth, crease_refine)
  const bool need_error = options.flip_angle > 0 && options.flip_error_growth > 0;
  const bool refine = options.crease_refine && mesh_faces > 0;
  const bool remesh = options.remesh_iterations > 0 && mesh_faces > 0;
  // the input's faces without repeated corners, built once for whoever needs them
  std::optional<Triangles> proper_faces;
  auto input_faces = [&]() -> const Triangles& {
    if (!proper_faces) {
      Triangles Fin(nf, 3);
      Eigen::Index rows = 0;
      for (Eigen::Index f = 0; f < nf; ++f)
        if (F(f, 0) != F(f, 1) && F(f, 1) != F(f, 2) && F(f, 0) != F(f, 2))
          Fin.row(rows++) = F.row(f);
      Fin.conservativeResize(rows, 3);
      proper_faces = std::move(Fin);
    }
    return *proper_faces;
  };
  std::optional<ClosestPointTree> input_tree;
  if (need_error || refine || remesh) {
    input_tree.emplace(V, input_faces());
  }
  // every face's distance to the input, estimated from both sides: the input
  // vertices whose closest point lies on the face, and the face's centroid and
  // edge midpoints (its corners are input vertices); indexed by face handle
  auto estimate_errors = [&]() {
    std::vector<double> error(m.n_faces(), 0.0);
    const ClosestPointTree decimated(m);
    Positions P(nv, 3);
    Eigen::Index rows = 0;
    for (Eigen::Index i = 0; i < nv; ++i)
      if (used[static_cast<std::size_t>(i)]) P.row(rows++) = V.row(i);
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
    const auto near = input_tree->closest_batch(S);
    for (std::size_t k = 0; k < faces.size(); ++k)
      for (std::size_t j = 0; j < 4; ++j)
        error[static_cast<std::size_t>(faces[k].idx())] =
            std::max(error[static_cast<std::size_t>(faces[k].idx())], near[4 * k + j].distance());
    return error;
  };
  std::vector<std::vector<int>> crease, vertex_faces;
  std::vector<char> movable;  // input vertices the remeshing may insert or move to
  if (refine || remesh) {
    crease = crease_graph(m, options.crease_angle);
    if (has_wedges || remesh) {
      vertex_faces.resize(static_cast<std::size_t>(nv));
      for (Eigen::Index f = 0; f < nf; ++f)
        for (int k = 0; k < 3; ++k)
          vertex_faces[static_cast<std::size_t>(F(f, k))].push_back(static_cast<int>(f));
    }
    if (remesh) {
      // unconstrained (one wedge, one group), unlocked, off borders and creases
      movable.assign(static_cast<std::size_t>(nv), 0);
      for (auto v : m.vertices()) {
        const auto i = static_cast<std::size_t>(v.idx());
        movable[i] = used[i] && !m.status(v).locked() && !m.property(state.user_locked, v) &&
                     !m.is_boundary(v) && m.property(state.degree, v) == 0 && crease[i].empty() &&
                     !m.is_isolated(v);
      }
    }
  }
  // origin[v]: the input vertex TriMesh vertex v stands for (the remeshing moves some)
  std::vector<int> origin(static_cast<std::size_t>(nv));
  for (Eigen::Index i = 0; i < nv; ++i) origin[static_cast<std::size_t>(i)] = static_cast<int>(i);
  std::vector<double> error;  // per face, when estimated

  std::size_t collapses = 0;
  if (mesh_faces > 0) {
    m.request_face_normals();
    m.update_face_normals();
    detail::LazyDecimaterT<detail::DecimationMesh> decimater(m);
    detail::ModWedgeT<detail::DecimationMesh>::Handle h_wedge;
    detail::ModSeamQuadricT<detail::DecimationMesh>::Handle h_quadric;
    OpenMesh::Decimater::ModNormalFlippingT<detail::DecimationMesh>::Handle h_normal;
    OpenMesh::Decimater::ModHausdorffT<detail::DecimationMesh>::Handle h_hausdorff;
    decimater.add(h_wedge);
    decimater.module(h_wedge).set_state(&state);
    decimater.add(h_quadric);
    decimater.module(h_quadric).set_state(&state);
    decimater.add(h_normal);
    decimater.module(h_normal).set_max_normal_deviation(options.max_normal_deviation);
    detail::ModCreaseT<detail::DecimationMesh>::Handle
        h_crease;  // crease_refine's second decimation
    if (refine) decimater.add(h_crease);
    if (options.target == SimplifyTarget::error) {
      decimater.add(h_hausdorff);
      decimater.module(h_hausdorff).set_tolerance(options.max_error * report.diagonal);
    }
    if (!decimater.initialize())
      throw ProcessingError("simplify: the decimater could not be initialised");
    const std::size_t extra = extra_faces.size();
    const std::size_t goal = target_faces > extra ? target_faces - extra : 1;
    ProgressObserver observer(progress, options.target == SimplifyTarget::error
                                            ? mesh_faces / 2
                                            : (mesh_faces > goal ? (mesh_faces - goal) / 2 : 0));
    decimater.set_observer(&observer);
    progress.report("simplify", 0.0);
    if (options.target == SimplifyTarget::error)
      collapses = decimater.decimate(0);
    else if (goal < mesh_faces)
      collapses = decimater.decimate_to_faces(0, goal);
    decimater.set_observer(nullptr);
    progress.check();
    progress.report("simplify", 1.0);
    if (need_error || refine || remesh) {
      error = estimate_errors();
      report.decimation_error = *std::max_element(error.begin(), error.end());
    }
    if (refine) {
      // --- crease refinement: split crease edges of thin strips, re-diagonalise
      // the flat quads around, then collapse non-crease vertices back to the target
      progress.report("simplify: crease refinement", 0.0);
      std::size_t live = 0;
      for (auto f : m.faces()) live += m.status(f).deleted() ? 0 : 1;
      const CreaseInput in{V,
                           F,
                           has_wedges ? &constraints.corner_wedges : nullptr,
                           crease,
                           has_wedges ? &vertex_faces : nullptr,
                           *input_tree,
                           report.decimation_error};
      const double cos_crease = std::cos(options.crease_angle * M_PI / 180.0);
      // at most as many splits per pass as leave half the faces to the rest
      const std::size_t budget = live / 4;
      const bool compensate = options.target != SimplifyTarget::error;
      // while compensating: crease corners and ends stay, chain vertices
      // collapse only along their crease where it is denser than the strips
      // beside it need (ModCreaseT)
      std::vector<char> was_locked(m.n_vertices(), 0);
      if (compensate) {
        for (auto v : m.vertices()) {
          was_locked[static_cast<std::size_t>(v.idx())] = m.property(state.user_locked, v);
          const std::size_t degree = crease[static_cast<std::size_t>(v.idx())].size();
          if (degree != 0 && degree != 2) {
            m.property(state.user_locked, v) = true;
            detail::update_vertex(m, state, v);
          }
        }
        decimater.module(h_crease).activate(&crease, cos_crease, options.crease_aspect,
                                            &*input_tree, report.decimation_error);
      }
      // two passes of splits and compensation: the second finds what the
      // first one's collapses left (measured: rarely anything on fandisk)
      for (int pass = 0; pass < 2; ++pass) {
        std::size_t pass_splits = 0;
        for (int round = 0; round < 8 && pass_splits < budget; ++round) {
          const std::size_t n =
              split_crease_edges(m, state, in, vh, cos_crease, options.crease_aspect, face_input,
                                 error, budget - pass_splits);
          if (n == 0) break;
          pass_splits += n;
          m.update_face_normals();
          // the flips of the final pass (flip_angle, flip_error_growth) or flat ones
          if (need_error)
            report.crease_flips += flip_flat_edges(
                m, state, options.flip_angle, options.flip_tolerance * report.diagonal,
                options.max_valence, error, options.flip_error_growth * report.decimation_error);
          else
            report.crease_flips += flip_flat_edges(m, state, std::max(1.0, options.flip_angle),
                                                   options.flip_tolerance * report.diagonal,
                                                   options.max_valence, {}, 0.0);
          m.update_face_normals();
        }
        report.crease_splits += pass_splits;
        if (pass_splits == 0 || !compensate) break;
        // the rest of the mesh pays for the splits
        std::size_t alive = 0;  // faces() skips the deleted ones
        for (auto f : m.faces()) alive += m.status(f).deleted() ? 0 : 1;
        const std::size_t deleted = m.n_faces() - alive;
        const std::size_t n = decimater.decimate_to_faces(0, goal + deleted);
        report.crease_collapses += n;
        collapses += n;
        progress.check();
        if (need_error) error = estimate_errors();
      }
      if (compensate)
        for (auto v : m.vertices()) {
          m.property(state.user_locked, v) = was_locked[static_cast<std::size_t>(v.idx())] != 0;
          if (!m.status(v).deleted()) detail::update_vertex(m, state, v);
        }
      if (need_error) error = estimate_errors();
    }
    if (remesh) {
      // --- remeshing over the input vertices at the same face count
      std::size_t live = 0;
      for (auto f : m.faces()) live += m.status(f).deleted() ? 0 : 1;
      const std::size_t remesh_goal = options.target == SimplifyTarget::error ? live : goal;
      const detail::RemeshInput in{V, F, has_wedges ? &constraints.corner_wedges : nullptr,
                                   state.has_groups ? &constraints.face_groups : nullptr, crease,
                                   vertex_faces, movable, *input_tree,
                                   // at least flip_tolerance: a decimation at
                                   // zero error leaves only rounding to spend
                                   std::max(options.remesh_error_growth * report.decimation_error,
                                            options.flip_tolerance * report.diagonal),
                                   std::cos(options.crease_angle * M_PI / 180.0),
                                   options.crease_aspect, options.max_normal_deviation,
                                   options.max_valence};
      const detail::RemeshStats st = detail::remesh_over_input(
          m, state, in, vh, origin, face_input, remesh_goal, options.remesh_iterations, progress);
      report.remesh_splits = st.splits;
      report.remesh_collapses = st.collapses;
      report.remesh_flips = st.flips;
      report.remesh_moves = st.moves;
      std::size_t after = 0;
      for (auto f : m.faces()) after += m.status(f).deleted() ? 0 : 1;
      if (after + 2 < remesh_goal)
        report.warnings.push_back("remeshing ended " + std::to_string(remesh_goal - after) +
                                  " faces under the target (no edge could be split back within "
                                  "the error bound and the guards)");
      collapses += st.collapses;
      if (need_error) error = estimate_errors();
    }
    m.release_face_normals();
  }
  report.collapses = collapses;
  if (options.flip_angle > 0 && mesh_faces > 0) {
    progress.report("simplify: flipping", 0.0);
    const double bound = options.flip_tolerance * report.diagonal;
    const double error_bound =
        error.empty() ? 0.0 : options.flip_error_growth * report.decimation_error;
    report.flip_bound = std::max(bound, error_bound);
    if (!need_error) error.clear();
    report.flips = flip_flat_edges(m, state, options.flip_angle, bound, options.max_valence,
                                   std::move(error), error_bound);
    progress.check();
  }

  // --- output over the kept vertices, in input order
  std::vector<int> new_index(static_cast<std::size_t>(nv), -1);
  std::vector<std::array<int, 3>> faces;
  std::vector<std::array<int, 3>> wedges;
  for (auto f : m.faces()) {
    if (m.status(f).deleted()) continue;
    std::array<int, 3> tri{};
    std::array<int, 3> w{-1, -1, -1};
    int k = 0;
    for (auto v : m.fv_range(f)) {
      tri[k] = origin[static_cast<std::size_t>(v.idx())];
      if (has_wedges) w[k] = detail::wedge_of(m, state, f, v);
      ++k;
    }
    faces.push_back(tri);
    wedges.push_back(w);
    result.face_origin.push_back(face_input[static_cast<std::size_t>(f.idx())]);
  }
  for (int f : extra_faces) {
    faces.push_back({F(f, 0), F(f, 1), F(f, 2)});
    if (has_wedges)
      wedges.push_back({constraints.corner_wedges(f, 0), constraints.corner_wedges(f, 1),
                        constraints.corner_wedges(f, 2)});
    else
      wedges.push_back({-1, -1, -1});
    result.face_origin.push_back(f);
  }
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
    result.V.row(i) = input_positions.row(result.vertex_origin[static_cast<std::size_t>(i)]);
  result.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  if (has_wedges) result.corner_wedges.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      result.F(static_cast<Eigen::Index>(f), k) = new_index[static_cast<std::size_t>(faces[f][k])];
      if (has_wedges) result.corner_wedges(static_cast<Eigen::Index>(f), k) = wedges[f][k];
    }
  report.output_vertices = static_cast<std::size_t>(count);
  report.output_faces = faces.size();
  report.seconds = seconds_since(t0);
  if (options.measure_error && nf > 0 && !faces.empty()) {
    progress.report("simplify: measuring", 0.0);
    const Positions local = result.V.rowwise() - center;  // measured where V is
    const TriMesh a = make_trimesh(V, input_faces()), b = make_trimesh(local, result.F);
    if (a.n_faces() > 0 && b.n_faces() > 0) {
      // vertices, edge midpoints and centroids on both sides besides the random
      // samples: the largest distances of coarse triangles sit at those points
      const SurfaceDistance d =
          surface_distance(a, b, {.edge_midpoints = true, .face_centroids = true});
      report.hausdorff = d.hausdorff;
      report.rms = d.rms;
      report.hausdorff_relative = report.diagonal > 0 ? d.hausdorff / report.diagonal : 0.0;
      report.rms_relative = report.diagonal > 0 ? d.rms / report.diagonal : 0.0;
    }
  }
  if (options.target != SimplifyTarget::error && report.output_faces > target_faces) {
    report.target_reached = false;
    report.warnings.push_back(
        "target of " + std::to_string(target_faces) + " faces not reached (" +
        std::to_string(report.output_faces) +
        " faces left: locked borders, seams, the normal-deviation or quality guards, or "
        "components too small to collapse (a tetrahedron) stopped the decimation)");
  }
  return result;
}

}  // namespace fairmesh
