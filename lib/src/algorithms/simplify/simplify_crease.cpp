// The crease refinement of simplify() (SimplifyOptions::crease_refine): crease
// edges of thin strips are split at input crease vertices, the flat quads
// around re-diagonalised, and non-crease vertices collapsed back to the target.

#include <algorithm>
#include <cmath>
#include <vector>

#include "algorithms/simplify/simplify_internal.hpp"
#include "algorithms/simplify/simplify_steps.hpp"

namespace fairmesh::detail {

namespace {

// What crease_refine needs of the input besides the TriMesh.
struct CreaseInput {
  const Positions& V;
  const Triangles& F;
  const Triangles* corner_wedges;               // null without wedges
  const std::vector<std::vector<int>>& crease;  // crease_graph()
  const VertexFaces* vertex_faces;              // input faces of every vertex (wedges only)
  const ClosestPointTree& tree;                 // over the input
  double error_bound;                           // per new face
};

// One round of crease splits (SimplifyOptions::crease_refine): every crease
// edge of the decimated mesh longer than `aspect` times the height of one of
// its triangles is split at the input crease vertex (between its ends) that
// maximises the smallest angle of the four new faces, when that raises the
// pair's smallest angle and the new faces stay within the error bound. Edges
// next to a face already changed in this round wait for the next one.
// `face_input` and `error` (per face) grow with the new faces. Returns the splits.
std::size_t split_crease_edges(TriMesh& m, DecimateState& s, const CreaseInput& in,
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
    CornerWedges cw_side[2];
    if (s.has_wedges) {
      cw_side[0] = m.property(s.wedges, f0);
      cw_side[1] = m.property(s.wedges, f1);
      for (int side = 0; side < 2; ++side)
        wedge_side[side] = input_wedge_toward(in.V, in.F, *in.corner_wedges,
                                              (*in.vertex_faces)[static_cast<std::size_t>(best)],
                                              best, side == 0 ? nf0 : nf1);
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
        m.property(s.wedges, f) = split_face_wedges(m, f, vm, wedge_side[side], cw_side[side]);
      m.status(f).set_deleted(false);
    }
    for (auto x : m.ve_range(vm)) update_constraint(m, s, x);
    for (auto v : {vm, a, b, c, d}) update_vertex(m, s, v);
    ++splits;
  }
  return splits;
}

}  // namespace

// Crease refinement: split crease edges of thin strips, re-diagonalise the flat
// quads around, then collapse non-crease vertices back to the target.
void refine_creases(SimplifyState& s, Decimation& d) {
  const SimplifyOptions& options = s.options;
  const Progress& progress = s.progress;
  SimplifyReport& report = s.result.report;
  DecimationMesh& m = s.m;
  DecimateState& state = s.state;
  progress.report("simplify: crease refinement", 0.0);
  std::size_t live = 0;
  for (auto f : m.faces()) live += m.status(f).deleted() ? 0 : 1;
  const CreaseInput in{s.V,
                       s.F,
                       s.has_wedges ? &s.constraints.corner_wedges : nullptr,
                       s.crease,
                       s.has_wedges ? &s.vertex_faces : nullptr,
                       *s.input_tree,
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
      const std::size_t degree = s.crease[static_cast<std::size_t>(v.idx())].size();
      if (degree != 0 && degree != 2) {
        m.property(state.user_locked, v) = true;
        update_vertex(m, state, v);
      }
    }
    d.decimater.module(d.crease).activate(&s.crease, cos_crease, options.crease_aspect,
                                          &*s.input_tree, report.decimation_error);
  }
  // two passes of splits and compensation: the second finds what the
  // first one's collapses left (measured: rarely anything on fandisk)
  for (int pass = 0; pass < 2; ++pass) {
    std::size_t pass_splits = 0;
    for (int round = 0; round < 8 && pass_splits < budget; ++round) {
      const std::size_t n =
          split_crease_edges(m, state, in, s.vh, cos_crease, options.crease_aspect, s.face_input,
                             s.error, budget - pass_splits);
      if (n == 0) break;
      pass_splits += n;
      m.update_face_normals();
      // the flips of the final pass (flip_angle, flip_error_growth) or flat ones
      if (s.need_error)
        report.crease_flips += flip_flat_edges(
            m, state, options.flip_angle, options.flip_tolerance * report.diagonal,
            options.max_valence, s.error, options.flip_error_growth * report.decimation_error);
      else
        report.crease_flips +=
            flip_flat_edges(m, state, std::max(1.0, options.flip_angle),
                            options.flip_tolerance * report.diagonal, options.max_valence, {}, 0.0);
      m.update_face_normals();
    }
    report.crease_splits += pass_splits;
    if (pass_splits == 0 || !compensate) break;
    // the rest of the mesh pays for the splits
    std::size_t alive = 0;  // faces() skips the deleted ones
    for (auto f : m.faces()) alive += m.status(f).deleted() ? 0 : 1;
    const std::size_t deleted = m.n_faces() - alive;
    const std::size_t n = d.decimater.decimate_to_faces(0, s.goal + deleted);
    report.crease_collapses += n;
    s.collapses += n;
    progress.check();
    if (s.need_error) s.error = estimate_errors(s);
  }
  if (compensate)
    for (auto v : m.vertices()) {
      m.property(state.user_locked, v) = was_locked[static_cast<std::size_t>(v.idx())] != 0;
      if (!m.status(v).deleted()) update_vertex(m, state, v);
    }
  if (s.need_error) s.error = estimate_errors(s);
}

}  // namespace fairmesh::detail
