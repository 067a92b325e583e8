// Remeshing post-pass of simplify() (SimplifyOptions::remesh_iterations): the
// decimated mesh is remeshed toward edges of one length (Botsch & Kobbelt's
// incremental remeshing: split long edges, collapse short ones, flip toward
// valence 6, relax vertices tangentially) at the decimation's face count, with
// every vertex an input vertex: splits insert an unused input vertex near the
// edge's midpoint (on a crease, one of the input crease chain between the
// edge's ends), the relaxation moves a vertex to the unused input vertex
// nearest its tangential one-ring centroid, and collapses are halfedge
// collapses. So the output keeps the simplifier's contract (every vertex an
// input vertex with its own attribute values, seams and borders as they were)
// and leaves the continuous placement to improve(). Every operation keeps its
// new faces within the decimation's own estimated error of the input
// (triangle_error), folds no face beyond max_normal_deviation and never touches
// a seam, border, lock or crease corner.

#include "algorithms/simplify/simplify_internal.hpp"
//
#include "algorithms/simplify/lazy_decimater.hpp"

#include <OpenMesh/Tools/Decimater/ModBaseT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

namespace fairmesh::detail {

namespace {

using Point = TriMesh::Point;
using VH = TriMesh::VertexHandle;

Eigen::Vector3d vec(const Point& p) {
  return {p[0], p[1], p[2]};
}
Point point(const Positions& V, int i) {
  return {V(i, 0), V(i, 1), V(i, 2)};
}

// Unit normal of triangle (a, b, c); false when degenerate.
bool unit_normal(const Point& a, const Point& b, const Point& c, Point& n) {
  n = OpenMesh::cross(b - a, c - a);
  const double l = n.norm();
  if (!(l > 0)) return false;
  n /= l;
  return true;
}

/// Target edge length of the remeshing at every input vertex; an edge's target
/// is the mean of its ends' (through origin: the input vertex each TriMesh
/// vertex stands for).
struct Sizing {
  const std::vector<int>* origin = nullptr;
  std::vector<double> size;
  [[nodiscard]] double at(TriMesh::VertexHandle a, TriMesh::VertexHandle b) const {
    return 0.5 * (size[static_cast<std::size_t>((*origin)[static_cast<std::size_t>(a.idx())])] +
                  size[static_cast<std::size_t>((*origin)[static_cast<std::size_t>(b.idx())])]);
  }
};

/// Priority module of the remesher's collapses: shortest edge (relative to
/// its target) first, only edges shorter than `short_len` times their target
/// whose collapse makes no edge longer than `long_len` times its target
/// (Botsch & Kobbelt's rule).
template <class MeshT>
class ModEdgeLengthT : public OpenMesh::Decimater::ModBaseT<MeshT> {
 public:
  DECIMATING_MODULE(ModEdgeLengthT, MeshT, EdgeLength);

  explicit ModEdgeLengthT(MeshT& mesh) : Base(mesh, false) {}

  void set_lengths(const Sizing* sizing, double short_len, double long_len) {
    sizing_ = sizing;
    short_ = short_len;
    long_ = long_len;
  }

  float collapse_priority(const CollapseInfo& ci) override {
    const double rel = (ci.p1 - ci.p0).norm() / sizing_->at(ci.v0, ci.v1);
    if (!(rel < short_)) return Base::ILLEGAL_COLLAPSE;
    const MeshT& m = Base::mesh();
    for (auto w : m.vv_range(ci.v0))
      if (w != ci.v1 && (m.point(w) - ci.p1).norm() > long_ * sizing_->at(w, ci.v1))
        return Base::ILLEGAL_COLLAPSE;
    return static_cast<float>(rel);
  }

 private:
  const Sizing* sizing_ = nullptr;
  double short_ = 0, long_ = 0;
};

// Largest distance to the input surface of the 12 points of triangle (a, b,
// c)'s barycentric grid of step 1/4 other than its corners, stopping early
// above `bound` (denser than triangle_error: the remeshed faces are not where
// the decimation put them and cut across what it saw).
double grid_error(const ClosestPointTree& tree, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                  const Eigen::Vector3d& c, double bound) {
  double e = 0;
  for (int i = 0; i <= 4; ++i)
    for (int j = 0; i + j <= 4; ++j) {
      const int k = 4 - i - j;
      if (i == 4 || j == 4 || k == 4) continue;
      const ClosestPoint cp = tree.closest((i * a + j * b + k * c) / 4.0);
      if (!cp.found()) continue;
      e = std::max(e, cp.distance());
      if (e > bound) return e;
    }
  return e;
}

/// The input vertices each face of the remeshed mesh answers for (indexed by
/// face handle): at first those whose closest point lies on it; an operation
/// replacing faces must keep every input vertex of the old faces within the
/// bound of one of the new faces, which then answers for it (the old faces'
/// vertices are checked against the new local faces only, so the bound holds
/// from the input to the result as well: the one-sided distance a sampled
/// check of the new faces cannot see, e.g. at a thin part's tip).
struct Coverage {
  const Positions* V = nullptr;
  std::vector<std::vector<int>> points;
  double bound = 0;

  // Whether every point of `from` is within the bound of a triangle of `tris`;
  // with `assign`, also which one (best[k]).
  bool covered(const std::vector<int>& from,
               const std::vector<std::array<Eigen::Vector3d, 3>>& tris,
               std::vector<int>* assign) const {
    if (assign) assign->resize(from.size());
    for (std::size_t k = 0; k < from.size(); ++k) {
      const Eigen::Vector3d x = V->row(from[k]).transpose();
      double best = std::numeric_limits<double>::infinity();
      int which = -1;
      for (std::size_t t = 0; t < tris.size(); ++t) {
        const double d =
            closest_point_on_triangle(x, tris[t][0], tris[t][1], tris[t][2]).distance();
        if (d < best) {
          best = d;
          which = static_cast<int>(t);
        }
      }
      if (!(best <= bound)) return false;
      if (assign) (*assign)[k] = which;
    }
    return true;
  }
};

/// Binary module of the remesher's collapses: the faces around v0 after the
/// collapse stay within `bound` of the input (grid_error), and so does the
/// removed vertex.
template <class MeshT>
class ModGridErrorT : public OpenMesh::Decimater::ModBaseT<MeshT> {
 public:
  DECIMATING_MODULE(ModGridErrorT, MeshT, GridError);

  explicit ModGridErrorT(MeshT& mesh) : Base(mesh, true) {}

  /// short_len, long_len: the priority module's length limits, tested here
  /// first (the Decimater asks the binary modules before the priority module,
  /// and this is the expensive test).
  void set_bound(const ClosestPointTree* tree, double bound, Coverage* coverage,
                 const Sizing* sizing, double short_len, double long_len) {
    tree_ = tree;
    bound_ = bound;
    coverage_ = coverage;
    sizing_ = sizing;
    short_ = short_len;
    long_ = long_len;
  }

  float collapse_priority(const CollapseInfo& ci) override {
    if (!((ci.p1 - ci.p0).norm() < short_ * sizing_->at(ci.v0, ci.v1)))
      return Base::ILLEGAL_COLLAPSE;
    const MeshT& m = Base::mesh();
    for (auto w : m.vv_range(ci.v0))
      if (w != ci.v1 && (m.point(w) - ci.p1).norm() > long_ * sizing_->at(w, ci.v1))
        return Base::ILLEGAL_COLLAPSE;
    const Eigen::Vector3d p0 = vec(ci.p0);
    double removed = std::numeric_limits<double>::infinity();
    tris_.clear();
    from_.clear();
    for (auto f : m.vf_range(ci.v0)) {
      const auto& pts = coverage_->points[static_cast<std::size_t>(f.idx())];
      from_.insert(from_.end(), pts.begin(), pts.end());
      if (f == ci.fl || f == ci.fr) continue;
      std::array<Eigen::Vector3d, 3> c;
      int k = 0;
      for (auto v : m.fv_range(f)) c[k++] = v == ci.v0 ? vec(ci.p1) : vec(m.point(v));
      removed = std::min(removed, closest_point_on_triangle(p0, c[0], c[1], c[2]).distance());
      if (grid_error(*tree_, c[0], c[1], c[2], bound_) > bound_) return Base::ILLEGAL_COLLAPSE;
      tris_.push_back(c);
    }
    if (removed > bound_ || !coverage_->covered(from_, tris_, nullptr))
      return Base::ILLEGAL_COLLAPSE;
    return Base::LEGAL_COLLAPSE;
  }

  // the faces around v0 hand their input vertices to the faces around v1
  void preprocess_collapse(const CollapseInfo& ci) override {
    const MeshT& m = Base::mesh();
    from_.clear();
    for (auto f : m.vf_range(ci.v0)) {
      auto& pts = coverage_->points[static_cast<std::size_t>(f.idx())];
      from_.insert(from_.end(), pts.begin(), pts.end());
      pts.clear();
    }
  }
  void postprocess_collapse(const CollapseInfo& ci) override {
    const MeshT& m = Base::mesh();
    tris_.clear();
    faces_.clear();
    for (auto f : m.vf_range(ci.v1)) {
      std::array<Eigen::Vector3d, 3> c;
      int k = 0;
      for (auto v : m.fv_range(f)) c[k++] = vec(m.point(v));
      tris_.push_back(c);
      faces_.push_back(f.idx());
    }
    std::vector<int> assign;
    const double keep = coverage_->bound;
    coverage_->bound = std::numeric_limits<double>::infinity();  // assign all, checked before
    coverage_->covered(from_, tris_, &assign);
    coverage_->bound = keep;
    for (std::size_t k = 0; k < from_.size(); ++k)
      if (assign[k] >= 0)
        coverage_->points[static_cast<std::size_t>(faces_[static_cast<std::size_t>(assign[k])])]
            .push_back(from_[k]);
  }

 private:
  const ClosestPointTree* tree_ = nullptr;
  double bound_ = 0;
  Coverage* coverage_ = nullptr;
  const Sizing* sizing_ = nullptr;
  double short_ = std::numeric_limits<double>::infinity(), long_ = short_;
  std::vector<std::array<Eigen::Vector3d, 3>> tris_;
  std::vector<int> from_, faces_;
};

class Remesher {
 public:
  Remesher(DecimationMesh& m, DecimateState& s, const RemeshInput& in, const std::vector<VH>& vh,
           std::vector<int>& origin, std::vector<int>& face_input)
      : m_(m),
        s_(s),
        in_(in),
        vh_(vh),
        origin_(origin),
        face_input_(face_input),
        cos_dev_(std::cos(in.max_normal_deviation * M_PI / 180.0)) {}

  RemeshStats run(std::size_t goal, int iterations, const Progress& progress) {
    RemeshStats st;
    const double L = target_length(goal);
    if (!(L > 0)) return st;
    init_sizing(goal, L);
    init_coverage();
    for (int it = 0; it < iterations; ++it) {
      progress.report("simplify: remeshing", static_cast<double>(it) / (iterations + 1));
      // collapses first, then splits of the longest edges with the faces they
      // freed, so the count never exceeds the goal (measured on fandisk at 5%:
      // splitting every long edge first gave worse shapes and more distance)
      st.collapses += collapse(0.8, 4.0 / 3.0, goal / 2);
      const std::size_t live = live_faces();
      st.splits += split_long(4.0 / 3.0, live < goal ? (goal - live) / 2 : 0);
      st.flips += flip_valence();
      st.moves += move_vertices();
      progress.check();
    }
    // back to the face count: the shortest edges collapse, the longest split
    for (int round = 0; round < 20; ++round) {
      const std::size_t live = live_faces();
      if (live > goal)
        st.collapses += collapse(std::numeric_limits<double>::infinity(),
                                 std::numeric_limits<double>::infinity(), goal);
      else if (live + 1 < goal)
        st.splits += split_long(0.0, (goal - live) / 2);
      if (live_faces() == live) break;
    }
    progress.check();
    for (int it = 0; it < 2; ++it) {
      st.flips += flip_valence();
      st.moves += move_vertices();
    }
    return st;
  }

 private:
  std::size_t live_faces() const {
    std::size_t n = 0;
    for (auto f : m_.faces()) n += m_.status(f).deleted() ? 0 : 1;
    return n;
  }

  // Edge length of equilateral triangles covering the mesh's area with `goal` faces.
  double target_length(std::size_t goal) const {
    double area = 0;
    for (auto f : m_.faces()) {
      if (m_.status(f).deleted()) continue;
      auto it = m_.fv_range(f).begin();
      const Point a = m_.point(*it), b = m_.point(*++it), c = m_.point(*++it);
      area += 0.5 * OpenMesh::cross(b - a, c - a).norm();
    }
    return goal > 0 ? std::sqrt(4.0 * area / (std::sqrt(3.0) * static_cast<double>(goal))) : 0.0;
  }

  // The target edge length at every input vertex: where the input is curved,
  // the length whose equilateral triangles stay within the error bound (a
  // triangle of altitude h across a curvature k deviates by h^2 k / 8 from
  // the surface, h = 0.866 L), elsewhere a common length capped so that the
  // input's area takes about `goal` such triangles (and all scaled alike when
  // the bound asks for more). Curvature: 2 |n . d| / |d|^2 over the input
  // edges d at a vertex (not across creases), averaged twice over the 1-ring
  // (scans are noisy).
  void init_sizing(std::size_t goal, double uniform) {
    sizing_.origin = &origin_;
    const auto nv = static_cast<std::size_t>(in_.V.rows());
    sizing_.size.assign(nv, uniform);
    std::vector<Eigen::Vector3d> normal(nv, Eigen::Vector3d::Zero());
    std::vector<double> area(nv, 0.0);
    for (Eigen::Index f = 0; f < in_.F.rows(); ++f) {
      const Eigen::Vector3d a = in_.V.row(in_.F(f, 0)), b = in_.V.row(in_.F(f, 1)),
                            c = in_.V.row(in_.F(f, 2));
      const Eigen::Vector3d n = (b - a).cross(c - a);
      for (int k = 0; k < 3; ++k) {
        normal[static_cast<std::size_t>(in_.F(f, k))] += n;
        area[static_cast<std::size_t>(in_.F(f, k))] += n.norm() / 6.0;
      }
    }
    auto crease_edge = [&](int u, int w) {
      const auto& c = in_.crease[static_cast<std::size_t>(u)];
      return std::find(c.begin(), c.end(), w) != c.end();
    };
    auto for_neighbours = [&](int u, auto&& fn) {
      for (int f : in_.vertex_faces[static_cast<std::size_t>(u)])
        for (int j = 0; j < 3; ++j) {
          const int w = in_.F(f, j);
          if (w != u && !crease_edge(u, w)) fn(w);
        }
    };
    std::vector<double> k(nv, 0.0);
    for (std::size_t u = 0; u < nv; ++u) {
      if (!(normal[u].norm() > 0) || !in_.crease[u].empty()) continue;
      const Eigen::Vector3d n = normal[u].normalized();
      for_neighbours(static_cast<int>(u), [&](int w) {
        const Eigen::Vector3d d = in_.V.row(w) - in_.V.row(static_cast<Eigen::Index>(u));
        const double l2 = d.squaredNorm();
        if (l2 > 0) k[u] = std::max(k[u], 2.0 * std::abs(n.dot(d)) / l2);
      });
    }
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<double> next(nv, 0.0);
      for (std::size_t u = 0; u < nv; ++u) {
        double sum = in_.crease[u].empty() ? k[u] : 0.0;
        int count = in_.crease[u].empty() ? 1 : 0;
        for_neighbours(static_cast<int>(u), [&](int w) {
          if (!in_.crease[static_cast<std::size_t>(w)].empty()) return;
          sum += k[static_cast<std::size_t>(w)];
          ++count;
        });
        next[u] = count ? sum / count : 0.0;
      }
      k.swap(next);
    }
    // at most 1 / min_ratio times denser than uniform: where the bound is tiny
    // (a decimation at zero error, noise) the curvature says little
    // (measured on fandisk at 20%: 1/2 gives RR 0.838 after improve, 0.7 0.836,
    // 0.85 0.822 as uniform; the beveled box test loses 0.02 without a limit)
    constexpr double min_ratio = 0.5;
    std::vector<double> err_len(nv, std::numeric_limits<double>::infinity());
    for (std::size_t u = 0; u < nv; ++u)
      if (k[u] > 0)
        err_len[u] =
            std::max(min_ratio * uniform, std::sqrt(8.0 * in_.error_bound / (0.75 * k[u])));
    // predicted faces with the cap `cap`: the vertex areas over equilateral ones
    auto faces_for = [&](double cap, double scale) {
      double n = 0;
      for (std::size_t u = 0; u < nv; ++u) {
        const double l = scale * std::min(cap, err_len[u]);
        n += area[u] / (std::sqrt(3.0) / 4.0 * l * l);
      }
      return n;
    };
    const double want = static_cast<double>(goal);
    const double big = 1e3 * uniform;
    double cap = big, scale = 1.0;
    if (faces_for(big, 1.0) > want) {
      scale = std::sqrt(faces_for(big, 1.0) / want);
    } else {
      double lo = uniform / 100, hi = big;  // faces_for decreases with the cap
      for (int it = 0; it < 60; ++it) {
        const double mid = std::sqrt(lo * hi);
        (faces_for(mid, 1.0) > want ? lo : hi) = mid;
      }
      cap = std::sqrt(lo * hi);
    }
    for (std::size_t u = 0; u < nv; ++u) sizing_.size[u] = scale * std::min(cap, err_len[u]);
    // crease vertices: the mean of their non-crease neighbours (or the cap)
    for (std::size_t u = 0; u < nv; ++u) {
      if (in_.crease[u].empty()) continue;
      double sum = 0;
      int count = 0;
      for_neighbours(static_cast<int>(u), [&](int w) {
        if (!in_.crease[static_cast<std::size_t>(w)].empty()) return;
        sum += sizing_.size[static_cast<std::size_t>(w)];
        ++count;
      });
      sizing_.size[u] = count ? sum / count : scale * cap;
    }
  }

  void init_coverage() {
    cover_.V = &in_.V;
    cover_.bound = in_.error_bound;
    cover_.points.assign(m_.n_faces(), {});
    const ClosestPointTree current(m_);
    std::vector<char> referenced(static_cast<std::size_t>(in_.V.rows()), 0);
    for (Eigen::Index f = 0; f < in_.F.rows(); ++f)
      for (int k = 0; k < 3; ++k) referenced[static_cast<std::size_t>(in_.F(f, k))] = 1;
    for (Eigen::Index i = 0; i < in_.V.rows(); ++i) {
      if (!referenced[static_cast<std::size_t>(i)]) continue;
      const ClosestPoint cp = current.closest(in_.V.row(i).transpose());
      if (cp.found())
        cover_.points[static_cast<std::size_t>(cp.face)].push_back(static_cast<int>(i));
    }
  }

  // Coverage of an operation replacing faces `old_faces` by triangles `tris`
  // (before it is done): whether every input vertex of the old faces stays
  // within the bound; the vertices and the triangle each goes to.
  bool check_cover(std::initializer_list<TriMesh::FaceHandle> old_faces,
                   const std::vector<std::array<Eigen::Vector3d, 3>>& tris) {
    pending_.clear();
    for (auto f : old_faces) {
      const auto& pts = cover_.points[static_cast<std::size_t>(f.idx())];
      pending_.insert(pending_.end(), pts.begin(), pts.end());
    }
    return cover_.covered(pending_, tris, &pending_to_);
  }
  // After the operation: the checked vertices go to the new faces (new_faces[t]
  // is triangle t of check_cover's call).
  void commit_cover(std::initializer_list<TriMesh::FaceHandle> old_faces,
                    const std::vector<TriMesh::FaceHandle>& new_faces) {
    cover_.points.resize(m_.n_faces());
    for (auto f : old_faces) cover_.points[static_cast<std::size_t>(f.idx())].clear();
    for (std::size_t k = 0; k < pending_.size(); ++k)
      cover_
          .points[static_cast<std::size_t>(
              new_faces[static_cast<std::size_t>(pending_to_[k])].idx())]
          .push_back(pending_[k]);
  }

  void refresh_used() {
    used_.assign(static_cast<std::size_t>(in_.V.rows()), 0);
    for (auto v : m_.vertices())
      if (!m_.status(v).deleted()) used_[static_cast<std::size_t>(origin_[v.idx()])] = 1;
  }

  bool crease_vertex(VH v) const { return !in_.crease[static_cast<std::size_t>(v.idx())].empty(); }

  bool sharp(TriMesh::EdgeHandle e) const {
    const auto h = m_.halfedge_handle(e, 0);
    Point n0, n1;
    auto f0 = m_.face_handle(h), f1 = m_.face_handle(m_.opposite_halfedge_handle(h));
    auto corners = [&](TriMesh::FaceHandle f, Point& n) {
      auto it = m_.fv_range(f).begin();
      const Point a = m_.point(*it), b = m_.point(*++it), c = m_.point(*++it);
      return unit_normal(a, b, c, n);
    };
    if (!corners(f0, n0) || !corners(f1, n1)) return true;
    return OpenMesh::dot(n0, n1) < in_.cos_crease;
  }

  // A vertex the relaxation may move: unconstrained, not locked, not on a
  // border or crease, standing for a movable input vertex.
  bool free_vertex(VH v) const {
    return !m_.status(v).deleted() && !m_.status(v).locked() && !m_.is_boundary(v) &&
           m_.property(s_.degree, v) == 0 && !m_.property(s_.user_locked, v) && !crease_vertex(v) &&
           in_.movable[static_cast<std::size_t>(origin_[v.idx()])];
  }

  int input_group(int p) const {
    if (!in_.face_groups) return 0;
    const auto& fs = in_.vertex_faces[static_cast<std::size_t>(p)];
    return fs.empty() ? 0 : (*in_.face_groups)[static_cast<std::size_t>(fs[0])];
  }
  int face_group(TriMesh::FaceHandle f) const {
    return s_.has_groups ? m_.property(s_.group, f) : 0;
  }

  // The attribute id of input vertex p on the side of normal n: its corner in
  // the incident input face best aligned with n (-1 without wedges).
  int wedge_for_side(int p, const Point& n) const {
    if (!in_.corner_wedges) return -1;
    return input_wedge_toward(in_.V, in_.F, *in_.corner_wedges,
                              in_.vertex_faces[static_cast<std::size_t>(p)], p, n);
  }

  // The input vertex of `candidates` nearest x and nearer than `limit` (-1: none).
  int nearest_input(const std::vector<int>& candidates, const Eigen::Vector3d& x,
                    double limit) const {
    int best = -1;
    for (int q : candidates) {
      const double d = (in_.V.row(q).transpose() - x).norm();
      if (d < limit) {
        limit = d;
        best = q;
      }
    }
    return best;
  }

  // Unused movable input vertices of group `group` within `radius` of x that
  // the input surface connects to input vertex `seed` inside that ball (a walk
  // over input edges from seed, so a thin part's other side, near in space but
  // not along the surface, is not reached).
  void candidates_near(int seed, const Eigen::Vector3d& x, double radius, int group,
                       std::vector<int>& out) {
    out.clear();
    if (stamp_.size() != static_cast<std::size_t>(in_.V.rows()))
      stamp_.assign(static_cast<std::size_t>(in_.V.rows()), 0);
    ++visit_;
    const double r2 = radius * radius;
    queue_.clear();
    queue_.push_back(seed);
    stamp_[static_cast<std::size_t>(seed)] = visit_;
    for (std::size_t head = 0; head < queue_.size() && queue_.size() < 4096; ++head) {
      const int u = queue_[head];
      for (int f : in_.vertex_faces[static_cast<std::size_t>(u)])
        for (int j = 0; j < 3; ++j) {
          const int q = in_.F(f, j);
          auto& st = stamp_[static_cast<std::size_t>(q)];
          if (st == visit_) continue;
          st = visit_;
          if ((in_.V.row(q).transpose() - x).squaredNorm() > r2) continue;
          queue_.push_back(q);
          if (!used_[static_cast<std::size_t>(q)] && in_.movable[static_cast<std::size_t>(q)] &&
              m_.status(vh_[static_cast<std::size_t>(q)]).deleted() && input_group(q) == group)
            out.push_back(q);
        }
    }
  }

  // A new face is not degenerate and folds no more than the normal deviation
  // allows against an old face's normal.
  bool fold_ok(const std::array<Point, 3>& t, const Point& old_normal) const {
    Point n;
    if (!unit_normal(t[0], t[1], t[2], n)) return false;
    return OpenMesh::dot(n, old_normal) >= cos_dev_;
  }
  // A new face stays within the error bound (grid_error; the expensive test,
  // run after the others).
  bool grid_ok(const std::array<Point, 3>& t) const {
    return grid_error(in_.tree, vec(t[0]), vec(t[1]), vec(t[2]), in_.error_bound) <=
           in_.error_bound;
  }

  // Splits edges longer than `min_len` times their target (longest relative to
  // it first, at most max_splits, an edge next to a face changed in this round
  // waits for the next round).
  std::size_t split_long(double min_len, std::size_t max_splits) {
    refresh_used();
    struct Candidate {
      double rel, len;
      TriMesh::EdgeHandle e;
    };
    std::vector<Candidate> cand;
    for (auto e : m_.edges()) {
      if (m_.status(e).deleted() || m_.is_boundary(e) || m_.property(s_.constraint, e)) continue;
      const double len = m_.calc_edge_length(e);
      const auto h = m_.halfedge_handle(e, 0);
      const double rel = len / sizing_.at(m_.from_vertex_handle(h), m_.to_vertex_handle(h));
      if (rel > min_len) cand.push_back({rel, len, e});
    }
    std::sort(cand.begin(), cand.end(),
              [](const Candidate& x, const Candidate& y) { return x.rel > y.rel; });
    std::vector<char> touched(m_.n_faces(), 0);
    std::vector<int> near;
    std::size_t splits = 0;
    for (const Candidate& k : cand) {
      if (splits >= max_splits) break;
      const auto e = k.e;
      const auto h0 = m_.halfedge_handle(e, 0), h1 = m_.halfedge_handle(e, 1);
      const auto f0 = m_.face_handle(h0), f1 = m_.face_handle(h1);
      if (touched[static_cast<std::size_t>(f0.idx())] ||
          touched[static_cast<std::size_t>(f1.idx())])
        continue;
      // h0: c -> a in face (c, a, b); h1: a -> c in face (a, c, d)
      const auto a = m_.to_vertex_handle(h0), c = m_.to_vertex_handle(h1);
      const auto b = m_.to_vertex_handle(m_.next_halfedge_handle(h0)),
                 d = m_.to_vertex_handle(m_.next_halfedge_handle(h1));
      const Point pa = m_.point(a), pb = m_.point(b), pc = m_.point(c), pd = m_.point(d);
      Point n0, n1;
      if (!unit_normal(pc, pa, pb, n0) || !unit_normal(pa, pc, pd, n1)) continue;
      const Eigen::Vector3d mid = 0.5 * (vec(pa) + vec(pc));
      const bool crease_edge = crease_vertex(a) && crease_vertex(c) && sharp(e);
      near.clear();
      if (crease_edge) {
        for (int q :
             crease_path(in_.crease, in_.V, origin_[a.idx()], origin_[c.idx()], 4.0 * k.len))
          if (!used_[static_cast<std::size_t>(q)] &&
              m_.status(vh_[static_cast<std::size_t>(q)]).deleted())
            near.push_back(q);
      } else {
        if (face_group(f0) != face_group(f1)) continue;
        // the ball around the middle through the edge's ends, entered from a
        candidates_near(origin_[a.idx()], mid, 0.5 * k.len * 1.0001, face_group(f0), near);
      }
      // the split point stays near the middle
      const int best = nearest_input(near, mid, 0.25 * k.len);
      if (best < 0) continue;
      const Point p = point(in_.V, best);
      // the new faces (c, p, b), (p, a, b), (a, p, d), (p, c, d)
      if (!fold_ok({pc, p, pb}, n0) || !fold_ok({p, pa, pb}, n0) || !fold_ok({pa, p, pd}, n1) ||
          !fold_ok({p, pc, pd}, n1))
        continue;
      {
        // no sliver: the smallest angle stays above the old pair's or 20 degrees
        const double old_min = std::min(smallest_angle(pc, pa, pb), smallest_angle(pa, pc, pd));
        const double new_min =
            std::min(std::min(smallest_angle(pc, p, pb), smallest_angle(p, pa, pb)),
                     std::min(smallest_angle(pa, p, pd), smallest_angle(p, pc, pd)));
        if (new_min < std::min(old_min, 20.0 * M_PI / 180.0)) continue;
      }
      if (!grid_ok({pc, p, pb}) || !grid_ok({p, pa, pb}) || !grid_ok({pa, p, pd}) ||
          !grid_ok({p, pc, pd}))
        continue;
      if (!check_cover({f0, f1}, {{vec(pc), vec(p), vec(pb)},
                                  {vec(p), vec(pa), vec(pb)},
                                  {vec(pa), vec(p), vec(pd)},
                                  {vec(p), vec(pc), vec(pd)}}))
        continue;
      const int wedge_side[2] = {wedge_for_side(best, n0), wedge_for_side(best, n1)};
      CornerWedges cw_side[2];
      if (s_.has_wedges) {
        cw_side[0] = m_.property(s_.wedges, f0);
        cw_side[1] = m_.property(s_.wedges, f1);
      }
      const int group_side[2] = {face_group(f0), face_group(f1)};
      const int input_side[2] = {face_input_[static_cast<std::size_t>(f0.idx())],
                                 face_input_[static_cast<std::size_t>(f1.idx())]};
      const VH vm = vh_[static_cast<std::size_t>(best)];
      m_.status(vm).set_deleted(false);
      m_.set_point(vm, p);
      origin_[vm.idx()] = best;
      used_[static_cast<std::size_t>(best)] = 1;
      m_.split(e, vm);
      face_input_.resize(m_.n_faces(), -1);
      touched.resize(m_.n_faces(), 0);
      std::vector<TriMesh::FaceHandle> new_faces(4);
      for (auto f : m_.vf_range(vm)) {
        int side = 0;
        bool has_a = false, has_b = false;
        for (auto v : m_.fv_range(f)) {
          if (v == d) side = 1;
          if (v == a) has_a = true;
          if (v == b) has_b = true;
        }
        new_faces[static_cast<std::size_t>(side == 0 ? (has_a ? 1 : 0) : (has_a ? 2 : 3))] = f;
        (void)has_b;
        const auto fi = static_cast<std::size_t>(f.idx());
        face_input_[fi] = input_side[side];
        touched[fi] = 1;
        if (s_.has_groups) m_.property(s_.group, f) = group_side[side];
        if (s_.has_wedges)
          m_.property(s_.wedges, f) = split_face_wedges(m_, f, vm, wedge_side[side], cw_side[side]);
        m_.status(f).set_deleted(false);
        m_.set_normal(f, m_.calc_face_normal(f));
      }
      commit_cover({f0, f1}, new_faces);
      for (auto x : m_.ve_range(vm)) update_constraint(m_, s_, x);
      for (auto v : {vm, a, b, c, d}) update_vertex(m_, s_, v);
      ++splits;
    }
    return splits;
  }

  // Halfedge collapses of edges shorter than short_len (shortest first, none
  // making an edge longer than long_len) with the simplifier's rules (seams,
  // locks, guards: ModWedgeT; folds: ModNormalFlippingT; crease chains and the
  // error bound: ModCreaseT), down to at least `floor` faces.
  std::size_t collapse(double short_len, double long_len, std::size_t floor) {
    LazyDecimaterT<DecimationMesh> dec(m_);
    typename ModWedgeT<DecimationMesh>::Handle h_wedge;
    typename ModEdgeLengthT<DecimationMesh>::Handle h_length;
    typename ModCreaseT<DecimationMesh>::Handle h_crease;
    typename ModGridErrorT<DecimationMesh>::Handle h_error;
    OpenMesh::Decimater::ModNormalFlippingT<DecimationMesh>::Handle h_normal;
    dec.add(h_wedge);
    dec.module(h_wedge).set_state(&s_);
    dec.add(h_length);
    dec.module(h_length).set_lengths(&sizing_, short_len, long_len);
    dec.add(h_crease);
    dec.module(h_crease).activate(&in_.crease, in_.cos_crease, in_.crease_aspect, nullptr, 0.0);
    dec.add(h_normal);
    dec.module(h_normal).set_max_normal_deviation(in_.max_normal_deviation);
    dec.add(h_error);  // the expensive test last
    dec.module(h_error).set_bound(&in_.tree, in_.error_bound, &cover_, &sizing_, short_len,
                                  long_len);
    if (!dec.initialize()) return 0;
    return dec.decimate_to_faces(0, floor);
  }

  // Target valence: 6 inside, 4 on borders and crease chains; crease corners
  // have none (-1).
  int target_valence(VH v) const {
    if (m_.is_boundary(v)) return 4;
    const std::size_t deg = in_.crease[static_cast<std::size_t>(v.idx())].size();
    if (deg == 0) return 6;
    return deg == 2 ? 4 : -1;
  }

  // Flips interior, non-seam, non-crease edges that lower the squared
  // deviation of the four valences from their targets, keep the faces within
  // the error bound and do not lower the pair's smallest angle below both its
  // old value and 20 degrees.
  std::size_t flip_valence() {
    std::size_t total = 0;
    const double min_keep = 20.0 * M_PI / 180.0;
    for (int pass = 0; pass < 5; ++pass) {
      std::size_t flips = 0;
      for (auto e : m_.edges()) {
        if (m_.status(e).deleted() || m_.is_boundary(e) || m_.property(s_.constraint, e)) continue;
        if (sharp(e)) continue;
        const auto h0 = m_.halfedge_handle(e, 0), h1 = m_.halfedge_handle(e, 1);
        const auto a = m_.to_vertex_handle(h0), c = m_.to_vertex_handle(h1);
        const auto b = m_.to_vertex_handle(m_.next_halfedge_handle(h0)),
                   d = m_.to_vertex_handle(m_.next_halfedge_handle(h1));
        if (b == d || m_.valence(a) <= 3 || m_.valence(c) <= 3 || !m_.is_flip_ok(e)) continue;
        if (s_.max_valence > 0 && (static_cast<int>(m_.valence(b)) >= s_.max_valence ||
                                   static_cast<int>(m_.valence(d)) >= s_.max_valence))
          continue;
        const std::array<VH, 4> vs{a, b, c, d};
        const std::array<int, 4> delta{-1, 1, -1, 1};
        int before = 0, after = 0;
        for (int k = 0; k < 4; ++k) {
          const int t = target_valence(vs[k]);
          if (t < 0) continue;
          const int val = static_cast<int>(m_.valence(vs[k]));
          before += (val - t) * (val - t);
          after += (val + delta[k] - t) * (val + delta[k] - t);
        }
        if (after >= before) continue;
        const Point pa = m_.point(a), pb = m_.point(b), pc = m_.point(c), pd = m_.point(d);
        Point n0, n1;
        if (!unit_normal(pc, pa, pb, n0) || !unit_normal(pa, pc, pd, n1)) continue;
        // the new faces (a, b, d) and (b, c, d)
        if (!fold_ok({pa, pb, pd}, n0) || !fold_ok({pa, pb, pd}, n1) ||
            !fold_ok({pb, pc, pd}, n0) || !fold_ok({pb, pc, pd}, n1))
          continue;
        const double old_min = std::min(smallest_angle(pc, pa, pb), smallest_angle(pa, pc, pd));
        const double new_min = std::min(smallest_angle(pa, pb, pd), smallest_angle(pb, pc, pd));
        if (new_min < std::min(old_min, min_keep)) continue;
        if (!grid_ok({pa, pb, pd}) || !grid_ok({pb, pc, pd})) continue;
        const auto f0 = m_.face_handle(h0), f1 = m_.face_handle(h1);
        if (!check_cover({f0, f1}, {{vec(pa), vec(pb), vec(pd)}, {vec(pb), vec(pc), vec(pd)}}))
          continue;
        std::array<int, 4> wedge{-1, -1, -1, -1};
        if (s_.has_wedges)
          wedge = {wedge_of(m_, s_, f0, a), wedge_of(m_, s_, f0, b), wedge_of(m_, s_, f0, c),
                   wedge_of(m_, s_, f1, d)};
        m_.flip(e);
        {
          // the face with a is (a, b, d)
          const auto g0 = m_.face_handle(h0), g1 = m_.face_handle(h1);
          bool g0_has_a = false;
          for (auto v : m_.fv_range(g0))
            if (v == a) g0_has_a = true;
          commit_cover({f0, f1}, g0_has_a ? std::vector<TriMesh::FaceHandle>{g0, g1}
                                          : std::vector<TriMesh::FaceHandle>{g1, g0});
        }
        for (auto f : {m_.face_handle(h0), m_.face_handle(h1)}) {
          m_.set_normal(f, m_.calc_face_normal(f));
          if (s_.has_wedges) set_flipped_wedges(m_, s_, f, vs, wedge);
        }
        ++flips;
      }
      total += flips;
      if (flips == 0) break;
    }
    return total;
  }

  // Tangential relaxation snapped to the input: every free vertex moves to the
  // unused input vertex nearest its one-ring's centroid projected on its
  // tangent plane, when that is nearer than where it is, folds nothing, keeps
  // the faces within the error bound and does not lower the ring's smallest
  // angle below both its old value and 20 degrees.
  std::size_t move_vertices() {
    refresh_used();
    const double min_keep = 20.0 * M_PI / 180.0;
    std::size_t moves = 0;
    std::vector<int> near;
    std::vector<TriMesh::FaceHandle> ring;
    for (auto v : m_.vertices()) {
      if (!free_vertex(v)) continue;
      const Eigen::Vector3d p = vec(m_.point(v));
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero(), normal = Eigen::Vector3d::Zero();
      int n = 0;
      for (auto w : m_.vv_range(v)) {
        centroid += vec(m_.point(w));
        ++n;
      }
      if (n < 3) continue;
      centroid /= n;
      ring.clear();
      int group = -1;
      bool one_group = true;
      for (auto f : m_.vf_range(v)) {
        ring.push_back(f);
        normal += vec(m_.calc_face_normal(f)) * 1.0;  // unit normals: angle-free average
        const int g = face_group(f);
        if (group >= 0 && g != group) one_group = false;
        group = g;
      }
      if (!one_group || !(normal.norm() > 0)) continue;
      normal.normalize();
      Eigen::Vector3d t = centroid - p;
      t -= normal * normal.dot(t);
      t += p;
      candidates_near(origin_[v.idx()], t, (p - t).norm() * 1.0001, group, near);
      const int best = nearest_input(near, t, (p - t).norm());  // nearer than where it is
      if (best < 0) continue;
      const Point x = point(in_.V, best);
      double old_min = M_PI, new_min = M_PI;
      bool ok = true;
      for (auto f : ring) {
        std::array<Point, 3> before, after;
        int k = 0;
        for (auto w : m_.fv_range(f)) {
          before[k] = m_.point(w);
          after[k] = w == v ? x : before[k];
          ++k;
        }
        Point n0;
        if (!unit_normal(before[0], before[1], before[2], n0) || !fold_ok(after, n0)) {
          ok = false;
          break;
        }
        old_min = std::min(old_min, smallest_angle(before[0], before[1], before[2]));
        new_min = std::min(new_min, smallest_angle(after[0], after[1], after[2]));
      }
      if (!ok || new_min < std::min(old_min, min_keep)) continue;
      // the input vertex left behind stays within the bound of the new ring
      double left = std::numeric_limits<double>::infinity();
      for (auto f : ring) {
        std::array<Eigen::Vector3d, 3> c;
        int k = 0;
        for (auto w : m_.fv_range(f)) c[k++] = w == v ? vec(x) : vec(m_.point(w));
        left = std::min(left, closest_point_on_triangle(p, c[0], c[1], c[2]).distance());
      }
      if (left > in_.error_bound) continue;
      for (auto f : ring) {
        std::array<Point, 3> after;
        int k = 0;
        for (auto w : m_.fv_range(f)) after[k++] = w == v ? x : m_.point(w);
        if (!grid_ok(after)) {
          ok = false;
          break;
        }
      }
      if (!ok) continue;
      {
        std::vector<std::array<Eigen::Vector3d, 3>> tris;
        for (auto f : ring) {
          std::array<Eigen::Vector3d, 3> c;
          int k = 0;
          for (auto w : m_.fv_range(f)) c[k++] = w == v ? vec(x) : vec(m_.point(w));
          tris.push_back(c);
        }
        pending_.clear();
        for (auto f : ring) {
          const auto& pts = cover_.points[static_cast<std::size_t>(f.idx())];
          pending_.insert(pending_.end(), pts.begin(), pts.end());
        }
        if (!cover_.covered(pending_, tris, &pending_to_)) continue;
        for (auto f : ring) cover_.points[static_cast<std::size_t>(f.idx())].clear();
        for (std::size_t k = 0; k < pending_.size(); ++k)
          cover_
              .points[static_cast<std::size_t>(
                  ring[static_cast<std::size_t>(pending_to_[k])].idx())]
              .push_back(pending_[k]);
      }
      used_[static_cast<std::size_t>(origin_[v.idx()])] = 0;
      used_[static_cast<std::size_t>(best)] = 1;
      origin_[v.idx()] = best;
      m_.set_point(v, x);
      for (auto f : ring) {
        m_.set_normal(f, m_.calc_face_normal(f));
        if (!s_.has_wedges) continue;
        auto& cw = m_.property(s_.wedges, f);
        cw.replace(v.idx(), v.idx(), wedge_for_side(best, m_.normal(f)));
      }
      ++moves;
    }
    return moves;
  }

  DecimationMesh& m_;
  DecimateState& s_;
  const RemeshInput& in_;
  const std::vector<VH>& vh_;
  std::vector<int>& origin_;
  std::vector<int>& face_input_;
  double cos_dev_;
  std::vector<char> used_;       // input vertices a live TriMesh vertex stands for
  std::vector<unsigned> stamp_;  // candidates_near's walk
  unsigned visit_ = 0;
  std::vector<int> queue_;
  Coverage cover_;
  Sizing sizing_;
  std::vector<int> pending_, pending_to_;
};

}  // namespace

RemeshStats remesh_over_input(DecimationMesh& m, DecimateState& s, const RemeshInput& in,
                              const std::vector<TriMesh::VertexHandle>& vh,
                              std::vector<int>& origin, std::vector<int>& face_input,
                              std::size_t goal, int iterations, const Progress& progress) {
  Remesher r(m, s, in, vh, origin, face_input);
  return r.run(goal, iterations, progress);
}

}  // namespace fairmesh::detail
