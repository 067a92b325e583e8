#pragma once
// Private OpenMesh Decimater modules of simplify.cpp:
//   - ModWedgeT: binary module enforcing the seam/lock rules and carrying the
//     per-corner attribute ids (wedges) through every halfedge collapse, plus an
//     optional min-angle guard;
//   - ModSeamQuadricT: the priority module, Garland-Heckbert quadrics with
//     area-weighted face planes plus planes through constraint edges
//     (boundaries, seams) perpendicular to their faces, so collapses along a
//     seam or boundary curve keep the curve's shape.
// Both read the shared properties in DecimateState (created by simplify.cpp).

// first: QuadricT.hh uses OpenMesh's vector traits without including them
#include "fairmesh/core/mesh.hpp"

#include <OpenMesh/Core/Geometry/QuadricT.hh>
#include <OpenMesh/Tools/Decimater/ModBaseT.hh>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "fairmesh/geometry/closest_point.hpp"

namespace fairmesh::detail {

/// The mesh the Decimater works on: a TriMesh whose topology tests called for
/// every collapse candidate (BaseDecimaterT::is_collapse_legal calls
/// is_collapse_ok, find_halfedge and valence once per outgoing halfedge of each
/// vertex it re-heaps) are compiled here instead of in the OpenMesh library.
/// Debian's libOpenMeshCore is built with assertions, and each property access
/// there compares the property's type name as a freshly built std::string;
/// that made these three tests more than half of the decimation time
/// (docs/benchmarks/simplify.md). The tests are the same as OpenMesh 9.0's
/// TriConnectivity / PolyConnectivity ones, with the same answers (checked
/// against them on every candidate of random decimations in
/// test_decimate_modules); is_collapse_ok compares the two one-rings directly
/// instead of marking the vertices' status tags, which nothing else reads.
class DecimationMesh : public TriMesh {
 public:
  /// TriConnectivity::is_collapse_ok: v0v1 and its ends are alive, neither
  /// triangle next to it has its two other edges on the boundary, vl != vr
  /// (not both missing), the one-rings of v0 and v1 share no vertex besides vl
  /// and vr, and an edge between two boundary vertices is a boundary edge.
  bool is_collapse_ok(HalfedgeHandle v0v1) const {
    if (status(edge_handle(v0v1)).deleted()) return false;
    const HalfedgeHandle v1v0 = opposite_halfedge_handle(v0v1);
    const VertexHandle v0 = to_vertex_handle(v1v0), v1 = to_vertex_handle(v0v1);
    if (status(v0).deleted() || status(v1).deleted()) return false;
    VertexHandle vl, vr;
    if (!is_boundary(v0v1)) {
      const HalfedgeHandle h1 = next_halfedge_handle(v0v1), h2 = next_halfedge_handle(h1);
      vl = to_vertex_handle(h1);
      if (is_boundary(opposite_halfedge_handle(h1)) && is_boundary(opposite_halfedge_handle(h2)))
        return false;
    }
    if (!is_boundary(v1v0)) {
      const HalfedgeHandle h1 = next_halfedge_handle(v1v0), h2 = next_halfedge_handle(h1);
      vr = to_vertex_handle(h1);
      if (is_boundary(opposite_halfedge_handle(h1)) && is_boundary(opposite_halfedge_handle(h2)))
        return false;
    }
    if (vl == vr) return false;
    // one-ring intersection: a common neighbour other than vl and vr would
    // make the collapse non-manifold
    ring_.clear();
    for (auto w : vv_range(v1)) ring_.push_back(w.idx());
    for (auto w : vv_range(v0))
      if (w != vl && w != vr && std::find(ring_.begin(), ring_.end(), w.idx()) != ring_.end())
        return false;
    if (is_boundary(v0) && is_boundary(v1) && !is_boundary(v0v1) && !is_boundary(v1v0))
      return false;
    return true;
  }

  /// PolyConnectivity::find_halfedge: the first outgoing halfedge of `from`
  /// pointing to `to` (invalid when there is none).
  OpenMesh::SmartHalfedgeHandle find_halfedge(VertexHandle from, VertexHandle to) const {
    for (auto h : voh_range(from))
      if (to_vertex_handle(h) == to) return h;
    return OpenMesh::make_smart(HalfedgeHandle(), this);
  }

  /// PolyConnectivity::valence: the number of outgoing halfedges.
  unsigned int valence(VertexHandle v) const {
    unsigned int n = 0;
    for ([[maybe_unused]] auto h : voh_range(v)) ++n;
    return n;
  }
  using TriMesh::valence;  // of faces

 private:
  mutable std::vector<int> ring_;  // is_collapse_ok's scratch: the one-ring of v1
};

/// Attribute id per face corner, keyed by the corner's vertex (vertices change
/// under collapses, so the key is rewritten in preprocess_collapse).
struct CornerWedges {
  std::array<int, 3> vertex{-1, -1, -1};
  std::array<int, 3> wedge{-1, -1, -1};

  [[nodiscard]] int find(int v) const {
    for (int k = 0; k < 3; ++k)
      if (vertex[k] == v) return wedge[k];
    return -1;
  }
  void replace(int v_old, int v_new, int w_new) {
    for (int k = 0; k < 3; ++k)
      if (vertex[k] == v_old) {
        vertex[k] = v_new;
        wedge[k] = w_new;
      }
  }
};

/// Properties shared by the modules and simplify.cpp.
struct DecimateState {
  OpenMesh::FPropHandleT<CornerWedges> wedges;  // only when has_wedges
  OpenMesh::EPropHandleT<bool> constraint;      // boundary or seam edge
  OpenMesh::VPropHandleT<bool> user_locked;     // locked by the caller / border / non-manifold
  OpenMesh::VPropHandleT<int> degree;           // number of incident constraint edges
  OpenMesh::FPropHandleT<int> group;            // only when has_groups
  bool has_wedges = false;
  bool has_groups = false;
  bool preserve_seams = true;
  double min_angle_cos = 2.0;  // cos of the min-angle guard (> 1: off)
  int max_valence = 0;         // valence guard (0: off)
  double seam_weight = 1.0;
  // Fold guard (empty: off): the unit normal every face handle had in the
  // input; a collapse may not turn a face against it.
  std::vector<TriMesh::Normal> origin_normal;
};

inline int wedge_of(const TriMesh& mesh, const DecimateState& s, OpenMesh::FaceHandle f,
                    OpenMesh::VertexHandle v) {
  return mesh.property(s.wedges, f).find(v.idx());
}

/// Recomputes the constraint flag of edge e from the wedges of its faces.
inline void update_constraint(TriMesh& mesh, const DecimateState& s, OpenMesh::EdgeHandle e) {
  bool c = mesh.is_boundary(e);
  const auto h0 = mesh.halfedge_handle(e, 0), h1 = mesh.halfedge_handle(e, 1);
  const auto f0 = mesh.face_handle(h0), f1 = mesh.face_handle(h1);
  if (!c && s.has_groups) c = mesh.property(s.group, f0) != mesh.property(s.group, f1);
  if (!c && s.has_wedges && s.preserve_seams) {
    const auto a = mesh.to_vertex_handle(h0), b = mesh.from_vertex_handle(h0);
    c = wedge_of(mesh, s, f0, a) != wedge_of(mesh, s, f1, a) ||
        wedge_of(mesh, s, f0, b) != wedge_of(mesh, s, f1, b);
  }
  mesh.property(s.constraint, e) = c;
}

/// Recomputes a vertex's constraint degree and lock status: a vertex can be
/// removed when it is free (degree 0) or on exactly one constraint curve
/// (degree 2, then only along the curve), has a single fan and is not locked by
/// the caller.
inline void update_vertex(TriMesh& mesh, const DecimateState& s, OpenMesh::VertexHandle v) {
  int degree = 0, boundary_gaps = 0;
  for (auto h : mesh.voh_range(v)) {
    if (mesh.property(s.constraint, mesh.edge_handle(h))) ++degree;
    if (mesh.is_boundary(h)) ++boundary_gaps;
  }
  mesh.property(s.degree, v) = degree;
  const bool locked =
      mesh.property(s.user_locked, v) || boundary_gaps > 1 || (degree != 0 && degree != 2);
  mesh.status(v).set_locked(locked);
}

template <class MeshT>
class ModWedgeT : public OpenMesh::Decimater::ModBaseT<MeshT> {
 public:
  DECIMATING_MODULE(ModWedgeT, MeshT, Wedge);

  explicit ModWedgeT(MeshT& mesh) : Base(mesh, true) {}

  void set_state(const DecimateState* state) { state_ = state; }

  float collapse_priority(const CollapseInfo& ci) override {
    const MeshT& m = Base::mesh();
    const DecimateState& s = *state_;
    if (m.status(ci.v0).locked()) return Base::ILLEGAL_COLLAPSE;
    // A curve vertex moves only along its curve.
    if (m.property(s.degree, ci.v0) != 0 && !m.property(s.constraint, m.edge_handle(ci.v0v1)))
      return Base::ILLEGAL_COLLAPSE;
    if (s.max_valence > 0 && !valence_ok(ci)) return Base::ILLEGAL_COLLAPSE;
    if (s.min_angle_cos <= 1.0 && !angle_ok(ci)) return Base::ILLEGAL_COLLAPSE;
    if (!s.origin_normal.empty() && !origin_ok(ci)) return Base::ILLEGAL_COLLAPSE;
    return Base::LEGAL_COLLAPSE;
  }

  void preprocess_collapse(const CollapseInfo& ci) override {
    const DecimateState& s = *state_;
    if (!s.has_wedges) return;
    MeshT& m = Base::mesh();
    const int v0 = ci.v0.idx(), v1 = ci.v1.idx();
    // Faces around v0 fall into groups separated by constraint edges; each group
    // takes the wedge v1 has in the removed face (fl or fr) of that group.
    bool around = false;  // the left walk went all around v0 (a free vertex)
    if (ci.fl.is_valid()) {
      const int w = wedge_of(m, s, ci.fl, ci.v1);
      auto out = ci.v0v1;  // outgoing from v0 in the current face
      for (;;) {
        const auto in = m.prev_halfedge_handle(out);  // incoming to v0, same face
        if (m.property(s.constraint, m.edge_handle(in))) break;
        out = m.opposite_halfedge_handle(in);
        const auto f = m.face_handle(out);
        if (!f.is_valid() || f == ci.fl) break;
        if (f == ci.fr) {
          around = true;
          break;
        }
        m.property(s.wedges, f).replace(v0, v1, w);
      }
    }
    if (ci.fr.is_valid() && !around) {
      const int w = wedge_of(m, s, ci.fr, ci.v1);
      auto in = ci.v1v0;  // incoming to v0 in the current face
      for (;;) {
        const auto out = m.next_halfedge_handle(in);  // outgoing from v0, same face
        if (m.property(s.constraint, m.edge_handle(out))) break;
        in = m.opposite_halfedge_handle(out);
        const auto f = m.face_handle(in);
        if (!f.is_valid() || f == ci.fl || f == ci.fr) break;
        m.property(s.wedges, f).replace(v0, v1, w);
      }
    }
  }

  void postprocess_collapse(const CollapseInfo& ci) override {
    const DecimateState& s = *state_;
    MeshT& m = Base::mesh();
    for (auto e : m.ve_range(ci.v1)) update_constraint(m, s, e);
    update_vertex(m, s, ci.v1);
    for (auto w : m.vv_range(ci.v1)) update_vertex(m, s, w);
  }

 private:
  // Valence guard: the surviving vertex may not exceed max_valence (unless it
  // already does and the collapse does not raise it), and vl / vr may not drop
  // to valence 3 (interior).
  bool valence_ok(const CollapseInfo& ci) {
    const MeshT& m = Base::mesh();
    const int d0 = static_cast<int>(m.valence(ci.v0)), d1 = static_cast<int>(m.valence(ci.v1));
    const int after = d0 + d1 - (ci.vl.is_valid() && ci.vr.is_valid() ? 4 : 3);
    if (after > state_->max_valence && after > d1) return false;
    for (auto w : {ci.vl, ci.vr})
      if (w.is_valid() && !m.is_boundary(w) && m.valence(w) <= 4) return false;
    return true;
  }
  // Min-angle guard: the worst smallest angle around the collapse must stay above
  // the threshold, or at least not get worse.
  bool angle_ok(const CollapseInfo& ci) {
    const MeshT& m = Base::mesh();
    // Worst triangle as the largest cosine of a smallest angle (smaller is better).
    double cos_before = -1.0, cos_after = -1.0;
    for (auto f : m.vf_range(ci.v0)) {
      std::array<typename MeshT::Point, 3> p;
      std::array<typename MeshT::Point, 3> q;
      int k = 0;
      for (auto v : m.fv_range(f)) {
        p[k] = m.point(v);
        q[k] = v == ci.v0 ? ci.p1 : p[k];
        ++k;
      }
      cos_before = std::max(cos_before, max_cos(p));
      if (f != ci.fl && f != ci.fr) cos_after = std::max(cos_after, max_cos(q));
    }
    return cos_after <= state_->min_angle_cos || cos_after <= cos_before;
  }
  // Fold guard: no face that stays (an input face's handle) may point against
  // the normal that face had in the input.
  bool origin_ok(const CollapseInfo& ci) {
    const MeshT& m = Base::mesh();
    const auto& normals = state_->origin_normal;
    for (auto f : m.vf_range(ci.v0)) {
      if (f == ci.fl || f == ci.fr) continue;
      const auto i = static_cast<std::size_t>(f.idx());
      if (i >= normals.size()) continue;  // made after the decimation started
      std::array<typename MeshT::Point, 3> q;
      int k = 0;
      for (auto v : m.fv_range(f)) q[k++] = v == ci.v0 ? ci.p1 : m.point(v);
      if (OpenMesh::dot(OpenMesh::cross(q[1] - q[0], q[2] - q[0]), normals[i]) < 0) return false;
    }
    return true;
  }
  // Cosine of the smallest angle of a triangle (1 for degenerate ones).
  static double max_cos(const std::array<typename MeshT::Point, 3>& p) {
    double c = -1.0;
    for (int k = 0; k < 3; ++k) {
      auto a = p[(k + 1) % 3] - p[k], b = p[(k + 2) % 3] - p[k];
      const double la = a.norm(), lb = b.norm();
      if (la <= 0 || lb <= 0) return 1.0;
      c = std::max(c, OpenMesh::dot(a, b) / (la * lb));
    }
    return c;
  }

  const DecimateState* state_ = nullptr;
};

template <class MeshT>
class ModSeamQuadricT : public OpenMesh::Decimater::ModBaseT<MeshT> {
 public:
  DECIMATING_MODULE(ModSeamQuadricT, MeshT, SeamQuadric);
  using Quadric = OpenMesh::Geometry::QuadricT<double>;

  explicit ModSeamQuadricT(MeshT& mesh) : Base(mesh, false) {
    Base::mesh().add_property(quadrics_);
  }
  ~ModSeamQuadricT() override { Base::mesh().remove_property(quadrics_); }

  void set_state(const DecimateState* state) { state_ = state; }

  void initialize() override {
    MeshT& m = Base::mesh();
    for (auto v : m.vertices()) m.property(quadrics_, v).clear();
    for (auto f : m.faces()) {
      auto fv = m.fv_range(f).begin();
      const auto v0 = *fv, v1 = *++fv, v2 = *++fv;
      const auto &p0 = m.point(v0), &p1 = m.point(v1), &p2 = m.point(v2);
      auto n = (p1 - p0) % (p2 - p0);
      const double twice_area = n.norm();
      if (twice_area <= 0) continue;
      n /= twice_area;
      Quadric q(n[0], n[1], n[2], -OpenMesh::dot(n, p0));
      q *= 0.5 * twice_area;
      m.property(quadrics_, v0) += q;
      m.property(quadrics_, v1) += q;
      m.property(quadrics_, v2) += q;
    }
    if (state_ && state_->seam_weight > 0) {
      for (auto e : m.edges()) {
        if (!m.property(state_->constraint, e)) continue;
        for (int side = 0; side < 2; ++side) {
          const auto h = m.halfedge_handle(e, side);
          const auto f = m.face_handle(h);
          if (!f.is_valid()) continue;
          const auto &a = m.point(m.from_vertex_handle(h)), &b = m.point(m.to_vertex_handle(h));
          auto d = b - a;
          const double len = d.norm();
          auto fn = m.calc_face_normal(f);
          auto n = d % fn;
          const double nn = n.norm();
          if (len <= 0 || nn <= 0) continue;
          n /= nn;
          Quadric q(n[0], n[1], n[2], -OpenMesh::dot(n, a));
          q *= state_->seam_weight * len * len;
          m.property(quadrics_, m.from_vertex_handle(h)) += q;
          m.property(quadrics_, m.to_vertex_handle(h)) += q;
        }
      }
    }
  }

  float collapse_priority(const CollapseInfo& ci) override {
    Quadric q = Base::mesh().property(quadrics_, ci.v0);
    q += Base::mesh().property(quadrics_, ci.v1);
    return static_cast<float>(std::max(0.0, q(ci.p1)));
  }

  void postprocess_collapse(const CollapseInfo& ci) override {
    Base::mesh().property(quadrics_, ci.v1) += Base::mesh().property(quadrics_, ci.v0);
  }

 private:
  OpenMesh::VPropHandleT<Quadric> quadrics_;
  const DecimateState* state_ = nullptr;
};

/// Binary module of crease_refine's second decimation (inactive before): a
/// vertex on an input crease chain (crease degree 2) collapses only along a
/// crease edge of the decimated mesh, and only while the merged crease edge
/// stays at most `aspect` times as long as the heights of the triangles over
/// it, so crease vertices thin out where they are denser than the strips
/// beside them need, and nowhere else. Crease corners and ends are locked by
/// the caller (user_locked).
template <class MeshT>
class ModCreaseT : public OpenMesh::Decimater::ModBaseT<MeshT> {
 public:
  DECIMATING_MODULE(ModCreaseT, MeshT, Crease);

  explicit ModCreaseT(MeshT& mesh) : Base(mesh, true) {}

  /// crease[v]: the input crease neighbours of vertex v; every collapse keeps
  /// the faces it changes within `bound` of the input surface `tree` (their
  /// centroids and edge midpoints, and the removed vertex).
  void activate(const std::vector<std::vector<int>>* crease, double cos_crease, double aspect,
                const ClosestPointTree* tree, double bound) {
    crease_ = crease;
    cos_crease_ = cos_crease;
    aspect_ = aspect;
    tree_ = tree;
    bound_ = bound;
  }

  float collapse_priority(const CollapseInfo& ci) override {
    if (!crease_) return Base::LEGAL_COLLAPSE;
    if (!error_ok(ci)) return Base::ILLEGAL_COLLAPSE;
    if ((*crease_)[static_cast<std::size_t>(ci.v0.idx())].empty()) return Base::LEGAL_COLLAPSE;
    const MeshT& m = Base::mesh();
    if (!is_crease(m.edge_handle(ci.v0v1))) return Base::ILLEGAL_COLLAPSE;
    // the other crease edge at v0: it becomes (v1, w)
    typename MeshT::HalfedgeHandle other;
    int count = 0;
    for (auto h : m.voh_range(ci.v0))
      if (h != ci.v0v1 && is_crease(m.edge_handle(h))) {
        other = h;
        ++count;
      }
    if (count != 1) return Base::ILLEGAL_COLLAPSE;
    const auto w = m.to_vertex_handle(other);
    const auto& p1 = ci.p1;
    const auto& pw = m.point(w);
    const auto d = pw - p1;
    const double len = d.norm();
    if (!(len > 0)) return Base::ILLEGAL_COLLAPSE;
    for (auto h : {other, m.opposite_halfedge_handle(other)}) {
      if (m.is_boundary(h)) return Base::ILLEGAL_COLLAPSE;
      const auto x = m.to_vertex_handle(m.next_halfedge_handle(h));
      if (x == ci.v1) return Base::ILLEGAL_COLLAPSE;
      const double height = OpenMesh::cross(d, m.point(x) - p1).norm() / len;
      if (len > aspect_ * height) return Base::ILLEGAL_COLLAPSE;
    }
    return Base::LEGAL_COLLAPSE;
  }

 private:
  static Eigen::Vector3d vec(const typename MeshT::Point& p) { return {p[0], p[1], p[2]}; }
  // the faces around v0 after the collapse stay within the bound
  bool error_ok(const CollapseInfo& ci) {
    if (!tree_) return true;
    MeshT& m = Base::mesh();
    const Eigen::Vector3d p0 = vec(ci.p0);
    double removed = std::numeric_limits<double>::infinity();
    for (auto f : m.vf_range(ci.v0)) {
      if (f == ci.fl || f == ci.fr) continue;
      std::array<Eigen::Vector3d, 3> c;
      int k = 0;
      for (auto v : m.fv_range(f)) c[k++] = v == ci.v0 ? vec(ci.p1) : vec(m.point(v));
      removed = std::min(removed, closest_point_on_triangle(p0, c[0], c[1], c[2]).distance());
      for (const Eigen::Vector3d& x :
           {Eigen::Vector3d((c[0] + c[1] + c[2]) / 3.0), Eigen::Vector3d(0.5 * (c[0] + c[1])),
            Eigen::Vector3d(0.5 * (c[1] + c[2])), Eigen::Vector3d(0.5 * (c[2] + c[0]))}) {
        const ClosestPoint cp = tree_->closest(x);
        if (cp.found() && cp.distance() > bound_) return false;
      }
    }
    return !(removed > bound_);
  }

  bool is_crease(typename MeshT::EdgeHandle e) {
    const MeshT& m = Base::mesh();
    if (m.is_boundary(e)) return false;
    const auto h = m.halfedge_handle(e, 0);
    const auto n0 = m.normal(m.face_handle(h)),
               n1 = m.normal(m.face_handle(m.opposite_halfedge_handle(h)));
    return OpenMesh::dot(n0, n1) < cos_crease_;
  }

  const std::vector<std::vector<int>>* crease_ = nullptr;
  double cos_crease_ = 1.0, aspect_ = 2.0;
  const ClosestPointTree* tree_ = nullptr;
  double bound_ = 0;
};

}  // namespace fairmesh::detail
