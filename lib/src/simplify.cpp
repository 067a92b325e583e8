#include "fairmesh/simplify.hpp"

#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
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

#include "decimate_modules.hpp"
#include "fairmesh/closest_point.hpp"
#include "fairmesh/error.hpp"
#include "fairmesh/metrics.hpp"
#include "openmesh_quiet.hpp"

namespace fairmesh {

namespace {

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
      if (s.has_wedges) {
        const std::array<TriMesh::VertexHandle, 4> vs{a, b, c, d};
        for (auto f : {m.face_handle(h0), m.face_handle(h1)}) {
          detail::CornerWedges cw;
          int k = 0;
          for (auto v : m.fv_range(f)) {
            cw.vertex[k] = v.idx();
            for (int j = 0; j < 4; ++j)
              if (vs[j] == v) cw.wedge[k] = wedge[j];
            ++k;
          }
          m.property(s.wedges, f) = cw;
        }
      }
      ++flips;
    }
    total += flips;
    if (flips == 0) break;
  }
  return total;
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
  if (!(o.seam_quadric_weight >= 0.0 && std::isfinite(o.seam_quadric_weight)))
    throw InvalidArgument("simplify: seam_quadric_weight must be >= 0");
}

SimplifyResult simplify(const Positions& V, const Triangles& F, const SimplifyOptions& options,
                        const SimplifyConstraints& constraints, const Progress& progress) {
  validate(options);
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

  const auto t0 = Clock::now();
  SimplifyResult result;
  SimplifyReport& report = result.report;
  report.input_faces = static_cast<std::size_t>(nf);

  // --- the halfedge mesh; faces OpenMesh rejects are carried along untouched
  TriMesh m;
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

  std::size_t collapses = 0;
  if (mesh_faces > 0) {
    m.request_face_normals();
    m.update_face_normals();
    OpenMesh::Decimater::DecimaterT<TriMesh> decimater(m);
    detail::ModWedgeT<TriMesh>::Handle h_wedge;
    detail::ModSeamQuadricT<TriMesh>::Handle h_quadric;
    OpenMesh::Decimater::ModNormalFlippingT<TriMesh>::Handle h_normal;
    OpenMesh::Decimater::ModHausdorffT<TriMesh>::Handle h_hausdorff;
    decimater.add(h_wedge);
    decimater.module(h_wedge).set_state(&state);
    decimater.add(h_quadric);
    decimater.module(h_quadric).set_state(&state);
    decimater.add(h_normal);
    decimater.module(h_normal).set_max_normal_deviation(options.max_normal_deviation);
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
    m.release_face_normals();
  }
  report.collapses = collapses;
  if (options.flip_angle > 0 && mesh_faces > 0) {
    progress.report("simplify: flipping", 0.0);
    const double bound = options.flip_tolerance * report.diagonal;
    std::vector<double> error;
    if (options.flip_error_growth > 0) {
      // every face's distance to the input, estimated from both sides: the
      // input vertices whose closest point lies on the face, and the face's
      // centroid and edge midpoints (its corners are input vertices)
      error.assign(m.n_faces(), 0.0);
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
      Triangles Fin(nf, 3);
      rows = 0;
      for (Eigen::Index f = 0; f < nf; ++f)
        if (F(f, 0) != F(f, 1) && F(f, 1) != F(f, 2) && F(f, 0) != F(f, 2))
          Fin.row(rows++) = F.row(f);
      Fin.conservativeResize(rows, 3);
      const ClosestPointTree input(V, Fin);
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
      const auto near = input.closest_batch(S);
      for (std::size_t k = 0; k < faces.size(); ++k)
        for (std::size_t j = 0; j < 4; ++j)
          error[static_cast<std::size_t>(faces[k].idx())] =
              std::max(error[static_cast<std::size_t>(faces[k].idx())], near[4 * k + j].distance());
      report.decimation_error = *std::max_element(error.begin(), error.end());
    }
    const double error_bound =
        error.empty() ? 0.0 : options.flip_error_growth * report.decimation_error;
    report.flip_bound = std::max(bound, error_bound);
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
      tri[k] = v.idx();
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
    result.V.row(i) = V.row(result.vertex_origin[static_cast<std::size_t>(i)]);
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
    Triangles Fin(nf, 3);
    Eigen::Index rows = 0;
    for (Eigen::Index f = 0; f < nf; ++f)
      if (F(f, 0) != F(f, 1) && F(f, 1) != F(f, 2) && F(f, 0) != F(f, 2))
        Fin.row(rows++) = F.row(f);
    Fin.conservativeResize(rows, 3);
    const TriMesh a = make_trimesh(V, Fin), b = make_trimesh(result.V, result.F);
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
        " faces left: locked borders, seams or the normal-deviation guard stopped the "
        "decimation)");
  }
  return result;
}

}  // namespace fairmesh
