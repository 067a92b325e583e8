// improve(), step 1: the topology and the features of the input: boundaries,
// creases, given curves, and which vertex is free, slides along a curve or is
// pinned.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <utility>

#include "algorithms/improve/improve_steps.hpp"

namespace fairmesh {

namespace detail {

MeshEdges mesh_edges(int vertex_count, const Triangles& F) {
  MeshEdges out;
  std::vector<std::pair<std::uint64_t, int>> half;  // (edge key, face)
  half.reserve(static_cast<std::size_t>(3 * F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint32_t>(F(f, k)),
                 b = static_cast<std::uint32_t>(F(f, (k + 1) % 3));
      const std::uint64_t key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
      half.emplace_back(key, static_cast<int>(f));
    }
  std::sort(half.begin(), half.end());
  for (std::size_t i = 0; i < half.size();) {
    std::size_t j = i;
    while (j < half.size() && half[j].first == half[i].first) ++j;
    Edge e;
    e.v = {static_cast<int>(half[i].first >> 32), static_cast<int>(half[i].first & 0xffffffffu)};
    e.faces_begin = static_cast<int>(out.edge_faces.size());
    for (std::size_t k = i; k < j; ++k) out.edge_faces.push_back(half[k].second);
    e.face_count = static_cast<int>(j - i);
    out.edges.push_back(e);
    i = j;
  }
  out.vertex_count = vertex_count;
  return out;
}

}  // namespace detail

namespace improve_steps {

namespace {

// Per edge: what kind of curve it is.
constexpr unsigned char not_curve = 0, plain_curve = 1, crease_curve = 2;

// A sharp coarse edge is a crease only if the reference is sharp there too,
// right next to the edge: the mean of the reference's unit normals at three
// points a tenth of the way into each face (a quarter, half and three quarters
// along the edge) must differ between the two sides by more than the feature
// angle. A coarse mesh of a smooth, bumpy surface has many sharp dihedral
// angles (a finger or an ear spanned by a few faces); on the reference those
// are smooth bends, whose normals so close to the edge differ little, and
// averaging keeps the reference's own small bumps (a scan's noise) from
// passing for one. A real crease's normals jump at the edge.
bool reference_crease(const Positions& V, const Triangles& F, const detail::MeshEdges& topo,
                      const ReferenceSurface& reference, double cos_feature,
                      const detail::Edge& e) {
  const Eigen::Vector3d a = V.row(e.v[0]).transpose(), b = V.row(e.v[1]).transpose();
  const Positions& RV = reference.positions();
  Eigen::Vector3d nr[2];
  for (int side = 0; side < 2; ++side) {
    const int f = topo.edge_faces[static_cast<std::size_t>(e.faces_begin + side)];
    int opposite = F(f, 0);
    for (int k = 0; k < 3; ++k)
      if (F(f, k) != e.v[0] && F(f, k) != e.v[1]) opposite = F(f, k);
    const Eigen::Vector3d o = V.row(opposite).transpose();
    nr[side].setZero();
    for (const double t : {0.25, 0.5, 0.75}) {
      const Eigen::Vector3d on_edge = a + t * (b - a);
      const ClosestPoint c = reference.tree().closest(on_edge + 0.1 * (o - on_edge));
      if (!c.found()) return true;
      const auto cv = reference.tree().face_vertices(c.face);
      const Eigen::Vector3d nf =
          (RV.row(cv[1]) - RV.row(cv[0])).cross(RV.row(cv[2]) - RV.row(cv[0])).transpose();
      if (nf.norm() > 0) nr[side] += nf.normalized();
    }
  }
  const double l = nr[0].norm() * nr[1].norm();
  return !(l > 0) || nr[0].dot(nr[1]) < cos_feature * l;
}

// The kind of every edge of out.topo: boundary and non-manifold edges and the
// given curve edges are curves, edges sharper than feature_angle creases. Fills
// out.ring and out.on_boundary and counts the creases.
std::vector<unsigned char> edge_kinds(const Positions& V, const Triangles& F,
                                      const ImproveOptions& options,
                                      const ImproveConstraints& constraints,
                                      const ReferenceSurface* reference, Classification& out) {
  const detail::MeshEdges& topo = out.topo;
  const double cos_feature = std::cos(options.feature_angle * deg);
  std::vector<std::uint64_t> extra;
  for (const auto& e : constraints.curve_edges) {
    const auto a = static_cast<std::uint64_t>(std::min(e[0], e[1])),
               b = static_cast<std::uint64_t>(std::max(e[0], e[1]));
    extra.push_back((a << 32) | b);
  }
  std::sort(extra.begin(), extra.end());
  std::vector<unsigned char> edge_kind;
  edge_kind.reserve(topo.edges.size());
  for (const auto& e : topo.edges) {
    const auto [a, b] = e.v;
    out.ring[static_cast<std::size_t>(a)].push_back(b);
    out.ring[static_cast<std::size_t>(b)].push_back(a);
    bool is_curve = false, crease = false;
    if (e.face_count != 2) {  // boundary or non-manifold
      is_curve = true;
      if (e.face_count == 1)
        out.on_boundary[static_cast<std::size_t>(a)] =
            out.on_boundary[static_cast<std::size_t>(b)] = true;
    } else if (options.feature_angle > 0) {
      const Eigen::Vector3d& n0 = out.face_normals[static_cast<std::size_t>(
          topo.edge_faces[static_cast<std::size_t>(e.faces_begin)])];
      const Eigen::Vector3d& n1 = out.face_normals[static_cast<std::size_t>(
          topo.edge_faces[static_cast<std::size_t>(e.faces_begin + 1)])];
      const double l = n0.norm() * n1.norm();
      if (l > 0 && n0.dot(n1) < cos_feature * l &&
          (!reference || reference_crease(V, F, topo, *reference, cos_feature, e))) {
        is_curve = crease = true;
        ++out.crease_edges;
      }
    }
    const std::uint64_t key = (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint64_t>(b);
    if (!is_curve && std::binary_search(extra.begin(), extra.end(), key)) is_curve = true;
    edge_kind.push_back(is_curve ? (crease ? crease_curve : plain_curve) : not_curve);
  }
  return edge_kind;
}

// Crease chains of fewer than min_crease_edges edges are noise (a bumpy
// surface), not features: drop them. Chains are connected components of the
// crease edges.
void drop_short_creases(int n, int min_crease_edges, std::vector<unsigned char>& edge_kind,
                        Classification& out) {
  const detail::MeshEdges& topo = out.topo;
  std::vector<int> parent(static_cast<std::size_t>(n));
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[static_cast<std::size_t>(x)] != x)
      x = parent[static_cast<std::size_t>(x)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
    return x;
  };
  for (std::size_t k = 0; k < topo.edges.size(); ++k)
    if (edge_kind[k] == crease_curve)
      parent[static_cast<std::size_t>(find(topo.edges[k].v[0]))] = find(topo.edges[k].v[1]);
  std::vector<int> chain_edges(static_cast<std::size_t>(n), 0);
  for (std::size_t k = 0; k < topo.edges.size(); ++k)
    if (edge_kind[k] == crease_curve)
      ++chain_edges[static_cast<std::size_t>(find(topo.edges[k].v[0]))];
  for (std::size_t k = 0; k < topo.edges.size(); ++k)
    if (edge_kind[k] == crease_curve &&
        chain_edges[static_cast<std::size_t>(find(topo.edges[k].v[0]))] < min_crease_edges) {
      edge_kind[k] = not_curve;
      --out.crease_edges;
    }
}

// Vertex classes from the curve graph: no curve edge free, two curve edges
// sliding (unless slide_curves is off or the curve turns by more than
// corner_angle there), else pinned; pins, locked borders and vertices without a
// face are pinned too.
void classify_vertices(const Positions& V, const ImproveOptions& options,
                       const ImproveConstraints& constraints, Classification& out) {
  const int n = static_cast<int>(V.rows());
  out.kind.assign(static_cast<std::size_t>(n), VertexKind::free);
  const double cos_corner = std::cos(options.corner_angle * deg);
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const std::size_t d = out.curve[u].size();
    VertexKind k = d == 0 ? VertexKind::free : (d == 2 ? VertexKind::curve : VertexKind::pinned);
    if (k == VertexKind::curve && !options.slide_curves) k = VertexKind::pinned;
    if (k == VertexKind::curve) {
      // a corner of its curve (it turns by more than corner_angle) stays put
      const Eigen::RowVector3d e0 = V.row(i) - V.row(out.curve[u][0]),
                               e1 = V.row(out.curve[u][1]) - V.row(i);
      const double l = e0.norm() * e1.norm();
      if (!(l > 0) || e0.dot(e1) < cos_corner * l) k = VertexKind::pinned;
    }
    if (!out.has_face[u] || (!constraints.pinned.empty() && constraints.pinned[u]) ||
        (options.lock_border && out.on_boundary[u]))
      k = VertexKind::pinned;
    out.kind[u] = k;
    if (k == VertexKind::pinned && out.has_face[u]) ++out.pinned;
    if (k == VertexKind::curve) ++out.curve_vertices;
  }
}

}  // namespace

Classification classify(const Positions& V, const Triangles& F, const ImproveOptions& options,
                        const ImproveConstraints& constraints, const ReferenceSurface* reference) {
  const int n = static_cast<int>(V.rows());
  Classification out;
  out.topo = detail::mesh_edges(n, F);
  out.face_normals.resize(static_cast<std::size_t>(F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    out.face_normals[static_cast<std::size_t>(f)] = face_normal(V, F, f);
  out.ring.resize(static_cast<std::size_t>(n));
  out.curve.resize(static_cast<std::size_t>(n));
  out.on_boundary.assign(static_cast<std::size_t>(n), false);
  out.has_face.assign(static_cast<std::size_t>(n), false);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) out.has_face[static_cast<std::size_t>(F(f, k))] = true;
  std::vector<unsigned char> edge_kind = edge_kinds(V, F, options, constraints, reference, out);
  if (options.min_crease_edges > 1 && out.crease_edges > 0)
    drop_short_creases(n, options.min_crease_edges, edge_kind, out);
  for (std::size_t k = 0; k < out.topo.edges.size(); ++k)
    if (edge_kind[k] != not_curve) {
      const auto [a, b] = out.topo.edges[k].v;
      out.curve[static_cast<std::size_t>(a)].push_back(b);
      out.curve[static_cast<std::size_t>(b)].push_back(a);
    }
  classify_vertices(V, options, constraints, out);
  return out;
}

}  // namespace improve_steps

}  // namespace fairmesh
