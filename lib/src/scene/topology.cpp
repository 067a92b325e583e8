// Topology analysis (see fairmesh/topology.hpp). Works on a plain face list so
// that it sees the input connectivity, not OpenMesh's repaired one.

#include "fairmesh/scene/topology.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>

#include "scene/topology_steps.hpp"

namespace fairmesh {

namespace detail {

bool degenerate_triangle(const double* a, const double* b, const double* c) {
  const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  const double w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  const double x[3] = {c[0] - b[0], c[1] - b[1], c[2] - b[2]};
  const double n[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2],
                       u[0] * w[1] - u[1] * w[0]};
  const double area2 = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  const double l2 =
      std::max({u[0] * u[0] + u[1] * u[1] + u[2] * u[2], w[0] * w[0] + w[1] * w[1] + w[2] * w[2],
                x[0] * x[0] + x[1] * x[1] + x[2] * x[2]});
  return area2 <= 1e-12 * l2;
}

}  // namespace detail

namespace {

struct Input {
  std::vector<char> present;                        // vertex exists (roots only for welded meshes)
  std::vector<double> points;                       // 3 per vertex
  std::vector<std::array<std::uint32_t, 3>> faces;  // in source orientation
};

class UnionFind {
 public:
  explicit UnionFind(std::size_t n) : p_(n) { std::iota(p_.begin(), p_.end(), 0u); }
  std::uint32_t find(std::uint32_t x) {
    while (p_[x] != x) {
      p_[x] = p_[p_[x]];
      x = p_[x];
    }
    return x;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) p_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<std::uint32_t> p_;
};

struct HalfEdge {
  std::uint64_t key;  // min << 32 | max
  std::uint32_t face;
  std::uint8_t corner;  // edge from corner to corner+1
  bool forward;         // traversed from min to max
};

/// Whether a vertex's incident faces form one fan: the link (the opposite edges)
/// must be a single path or cycle.
bool manifold_link(const std::vector<std::array<std::uint32_t, 2>>& link,
                   std::vector<std::uint32_t>& verts, std::vector<int>& degree,
                   std::vector<std::uint32_t>& uf) {
  verts.clear();
  for (const auto& e : link) {
    verts.push_back(e[0]);
    verts.push_back(e[1]);
  }
  std::sort(verts.begin(), verts.end());
  verts.erase(std::unique(verts.begin(), verts.end()), verts.end());
  degree.assign(verts.size(), 0);
  uf.resize(verts.size());
  std::iota(uf.begin(), uf.end(), 0u);
  auto find = [&](std::uint32_t x) {
    while (uf[x] != x) x = uf[x] = uf[uf[x]];
    return x;
  };
  std::size_t comps = verts.size();
  for (const auto& e : link) {
    const auto a = static_cast<std::uint32_t>(std::lower_bound(verts.begin(), verts.end(), e[0]) -
                                              verts.begin());
    const auto b = static_cast<std::uint32_t>(std::lower_bound(verts.begin(), verts.end(), e[1]) -
                                              verts.begin());
    if (++degree[a] > 2 || ++degree[b] > 2) return false;
    const std::uint32_t ra = find(a), rb = find(b);
    if (ra != rb) {
      uf[std::max(ra, rb)] = std::min(ra, rb);
      --comps;
    }
  }
  return comps == 1;
}

/// Per-vertex coordinates (3 doubles) of vertex v.
const double* point_of(const Input& in, std::uint32_t v) {
  return &in.points[static_cast<std::size_t>(v) * 3];
}

/// Counts the present vertices and the faces, and takes their bounding box.
void count_and_bound(const Input& in, TopologyReport& r) {
  const std::size_t nv = in.present.size();
  r.faces = in.faces.size();
  for (std::size_t v = 0; v < nv; ++v) r.vertices += in.present[v] ? 1 : 0;
  bool first = true;
  for (std::size_t v = 0; v < nv; ++v) {
    if (!in.present[v]) continue;
    for (int k = 0; k < 3; ++k) {
      const double x = in.points[v * 3 + static_cast<std::size_t>(k)];
      if (first || x < r.bbox_min[static_cast<std::size_t>(k)])
        r.bbox_min[static_cast<std::size_t>(k)] = x;
      if (first || x > r.bbox_max[static_cast<std::size_t>(k)])
        r.bbox_max[static_cast<std::size_t>(k)] = x;
    }
    first = false;
  }
}

void count_degenerate_faces(const Input& in, TopologyReport& r) {
  for (const auto& f : in.faces)
    if (detail::degenerate_triangle(point_of(in, f[0]), point_of(in, f[1]), point_of(in, f[2])))
      ++r.degenerate_faces;
}

/// The half-edges grouped by undirected edge (key), each group ordered by face.
/// Counting sort by the lower vertex, then a small sort within each bucket:
/// linear in the face count, unlike one global sort.
std::vector<HalfEdge> sorted_half_edges(const Input& in) {
  const std::size_t nv = in.present.size();
  const std::size_t nf = in.faces.size();
  std::vector<HalfEdge> he;
  std::vector<std::uint32_t> start(nv + 1, 0);
  for (const auto& f : in.faces)
    for (int k = 0; k < 3; ++k)
      ++start[std::min(f[static_cast<std::size_t>(k)], f[static_cast<std::size_t>((k + 1) % 3)]) +
              1];
  for (std::size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
  he.resize(nf * 3);
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (std::size_t f = 0; f < nf; ++f)
    for (std::uint8_t k = 0; k < 3; ++k) {
      const std::uint32_t a = in.faces[f][k], b = in.faces[f][(k + 1) % 3];
      const std::uint64_t lo = std::min(a, b), hi = std::max(a, b);
      he[fill[lo]++] = {lo << 32 | hi, static_cast<std::uint32_t>(f), k, a < b};
    }
  for (std::size_t v = 0; v < nv; ++v)
    std::sort(he.begin() + start[v], he.begin() + start[v + 1],
              [](const HalfEdge& x, const HalfEdge& y) {
                return x.key != y.key ? x.key < y.key : x.face < y.face;
              });
  return he;
}

/// Component index of every face and vertex (-1: isolated vertex).
struct ComponentLabels {
  std::vector<int> face_comp;
  std::vector<int> vert_comp;
};

/// Components: faces connected through shared vertices; counts their faces and
/// vertices and the isolated vertices.
ComponentLabels label_components(const Input& in, TopologyReport& r) {
  const std::size_t nv = in.present.size();
  const std::size_t nf = in.faces.size();
  UnionFind uf(nv);
  for (const auto& f : in.faces) {
    uf.unite(f[0], f[1]);
    uf.unite(f[1], f[2]);
  }
  ComponentLabels l;
  std::vector<int> comp_of_root(nv, -1);
  l.face_comp.resize(nf);
  for (std::size_t f = 0; f < nf; ++f) {
    const std::uint32_t root = uf.find(in.faces[f][0]);
    if (comp_of_root[root] < 0) {
      comp_of_root[root] = static_cast<int>(r.components.size());
      r.components.emplace_back();
    }
    l.face_comp[f] = comp_of_root[root];
    ++r.components[static_cast<std::size_t>(l.face_comp[f])].faces;
  }
  l.vert_comp.assign(nv, -1);
  for (std::size_t f = 0; f < nf; ++f)
    for (std::uint32_t v : in.faces[f]) l.vert_comp[v] = l.face_comp[f];
  for (std::size_t v = 0; v < nv; ++v) {
    if (!in.present[v]) continue;
    if (l.vert_comp[v] < 0)
      ++r.isolated_vertices;
    else
      ++r.components[static_cast<std::size_t>(l.vert_comp[v])].vertices;
  }
  return l;
}

/// Two faces adjacent across a manifold edge.
struct Adj {
  std::uint32_t f, g;
  bool same_direction;
};

struct BoundaryEdge {
  std::uint32_t from, to, face;  // boundary direction: opposite to the face's
  std::uint32_t edge;
};

/// The distinct edges: per face corner k the edge from corner k to k+1; per edge
/// its face count, first two faces and boundary-edge index; the boundary edges
/// and the face adjacency across manifold edges.
struct EdgeTable {
  std::vector<Adj> adj;
  std::vector<BoundaryEdge> bnd;
  std::vector<std::uint32_t> edge_of;
  std::vector<std::uint32_t> edge_nfaces, edge_face0, edge_face1, edge_bnd;
};

/// Edge classification (boundary, manifold, non-manifold; orientation conflicts)
/// and the mean edge length.
EdgeTable classify_edges(const Input& in, const std::vector<HalfEdge>& he,
                         const std::vector<int>& face_comp, TopologyReport& r) {
  const std::size_t nf = in.faces.size();
  EdgeTable t;
  t.adj.reserve(nf * 3 / 2);
  t.edge_of.resize(nf * 3);
  t.edge_nfaces.reserve(nf * 3 / 2 + 3);
  t.edge_face0.reserve(nf * 3 / 2 + 3);
  t.edge_face1.reserve(nf * 3 / 2 + 3);
  t.edge_bnd.reserve(nf * 3 / 2 + 3);
  double length_sum = 0.0;
  for (std::size_t i = 0; i < he.size();) {
    std::size_t j = i + 1;
    while (j < he.size() && he[j].key == he[i].key) ++j;
    const std::size_t k = j - i;
    const auto eid = static_cast<std::uint32_t>(t.edge_nfaces.size());
    for (std::size_t q = i; q < j; ++q)
      t.edge_of[static_cast<std::size_t>(he[q].face) * 3 + he[q].corner] = eid;
    t.edge_nfaces.push_back(static_cast<std::uint32_t>(k));
    t.edge_face0.push_back(he[i].face);
    t.edge_face1.push_back(k > 1 ? he[i + 1].face : he[i].face);
    t.edge_bnd.push_back(k == 1 ? static_cast<std::uint32_t>(t.bnd.size()) : 0xffffffffu);
    const auto lo = static_cast<std::uint32_t>(he[i].key >> 32);
    const auto hi = static_cast<std::uint32_t>(he[i].key & 0xffffffffu);
    ++r.edges;
    ComponentTopology& c = r.components[static_cast<std::size_t>(face_comp[he[i].face])];
    ++c.edges;
    const double *a = point_of(in, lo), *b = point_of(in, hi);
    length_sum += std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                            (a[2] - b[2]) * (a[2] - b[2]));
    if (k == 1) {
      ++r.boundary_edges;
      ++c.boundary_edges;
      const auto& h = he[i];
      const std::uint32_t from = in.faces[h.face][h.corner],
                          to = in.faces[h.face][(h.corner + 1) % 3];
      t.bnd.push_back({to, from, h.face, eid});
    } else if (k == 2) {
      const bool same = he[i].forward == he[i + 1].forward;
      if (same) {
        ++r.orientation_conflicts;
        c.consistently_oriented = false;
      }
      t.adj.push_back({he[i].face, he[i + 1].face, same});
    } else {
      ++r.nonmanifold_edges;
      c.manifold = false;
    }
    i = j;
  }
  r.mean_edge_length = r.edges ? length_sum / static_cast<double>(r.edges) : 0.0;
  return t;
}

/// Non-manifold vertices: vertex -> faces (CSR), link check.
void count_nonmanifold_vertices(const Input& in, const std::vector<int>& vert_comp,
                                TopologyReport& r) {
  const std::size_t nv = in.present.size();
  const std::size_t nf = in.faces.size();
  std::vector<std::uint32_t> start(nv + 1, 0);
  for (const auto& f : in.faces)
    for (std::uint32_t v : f) ++start[v + 1];
  for (std::size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
  std::vector<std::uint32_t> vf(start[nv]);
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (std::size_t f = 0; f < nf; ++f)
    for (std::uint32_t v : in.faces[f]) vf[fill[v]++] = static_cast<std::uint32_t>(f);
  std::vector<std::array<std::uint32_t, 2>> link;
  std::vector<std::uint32_t> verts, ufs;
  std::vector<int> degree;
  for (std::size_t v = 0; v < nv; ++v) {
    if (start[v] == start[v + 1]) continue;
    link.clear();
    for (std::uint32_t i = start[v]; i < start[v + 1]; ++i) {
      const auto& f = in.faces[vf[i]];
      const int k = f[0] == v ? 0 : (f[1] == v ? 1 : 2);
      link.push_back(
          {f[static_cast<std::size_t>((k + 1) % 3)], f[static_cast<std::size_t>((k + 2) % 3)]});
    }
    if (!manifold_link(link, verts, degree, ufs)) {
      ++r.nonmanifold_vertices;
      r.components[static_cast<std::size_t>(vert_comp[v])].manifold = false;
    }
  }
}

constexpr std::uint32_t kNone = 0xffffffffu;

/// The boundary edge that follows boundary edge `b` at vertex u, found by turning
/// around u through the faces of the same fan; kNone where that fails.
std::uint32_t fan_next(const Input& in, const EdgeTable& t, std::uint32_t b, std::uint32_t u) {
  const std::size_t nf = in.faces.size();
  auto corner_of = [&](std::uint32_t f, std::uint32_t v) {
    const auto& c = in.faces[f];
    return c[0] == v ? 0u : (c[1] == v ? 1u : 2u);
  };
  std::uint32_t f = t.bnd[b].face;
  std::uint32_t came = t.bnd[b].edge;
  for (std::size_t steps = 0; steps <= nf; ++steps) {
    const std::uint32_t k = corner_of(f, u);
    const std::uint32_t e1 = t.edge_of[f * 3 + k], e2 = t.edge_of[f * 3 + (k + 2) % 3];
    const std::uint32_t out = e1 == came ? e2 : e1;
    if (t.edge_nfaces[out] == 1) return t.edge_bnd[out];
    if (t.edge_nfaces[out] != 2) return kNone;
    f = t.edge_face0[out] == f ? t.edge_face1[out] : t.edge_face0[out];
    came = out;
  }
  return kNone;
}

/// Boundary loops: from a boundary edge arriving at vertex u, the next one is
/// found by turning around u through the faces of the same fan (so loops that
/// touch at a pinch vertex stay separate); where that fails (non-manifold
/// edges) any unused boundary edge at u is taken.
void count_boundary_loops(const Input& in, const EdgeTable& t, const std::vector<int>& face_comp,
                          TopologyReport& r) {
  const std::size_t nv = in.present.size();
  const auto& bnd = t.bnd;
  const std::size_t nb = bnd.size();
  std::vector<std::uint32_t> start(nv + 1, 0);
  for (const auto& b : bnd) {
    ++start[b.from + 1];
    ++start[b.to + 1];
  }
  for (std::size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
  std::vector<std::uint32_t> inc(start[nv]);
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (std::size_t e = 0; e < nb; ++e) {
    inc[fill[bnd[e].from]++] = static_cast<std::uint32_t>(e);
    inc[fill[bnd[e].to]++] = static_cast<std::uint32_t>(e);
  }
  std::vector<char> used(nb, 0);
  for (std::size_t e0 = 0; e0 < nb; ++e0) {
    if (used[e0]) continue;
    used[e0] = 1;
    auto b = static_cast<std::uint32_t>(e0);
    std::uint32_t cur = bnd[e0].to;
    while (true) {
      std::uint32_t next = fan_next(in, t, b, cur);
      if (next == e0) break;  // closed
      if (next == kNone || used[next]) {
        next = kNone;
        for (std::uint32_t i = start[cur]; i < start[cur + 1]; ++i)
          if (!used[inc[i]]) {
            next = inc[i];
            break;
          }
      }
      if (next == kNone) break;  // closed at a pinch, or an open chain (inconsistent input)
      used[next] = 1;
      cur = bnd[next].from == cur ? bnd[next].to : bnd[next].from;
      b = next;
    }
    ++r.boundary_loops;
    ++r.components[static_cast<std::size_t>(face_comp[bnd[e0].face])].boundary_loops;
  }
}

/// Orientability: propagate orientation signs across manifold edges.
void check_orientability(std::size_t nf, const std::vector<Adj>& adj,
                         const std::vector<int>& face_comp, TopologyReport& r) {
  std::vector<std::uint32_t> start(nf + 1, 0);
  for (const auto& a : adj) {
    ++start[a.f + 1];
    ++start[a.g + 1];
  }
  for (std::size_t f = 0; f < nf; ++f) start[f + 1] += start[f];
  std::vector<std::pair<std::uint32_t, bool>> nb(start[nf]);
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (const auto& a : adj) {
    nb[fill[a.f]++] = {a.g, a.same_direction};
    nb[fill[a.g]++] = {a.f, a.same_direction};
  }
  std::vector<signed char> sign(nf, 0);
  std::vector<std::uint32_t> stack;
  for (std::size_t f0 = 0; f0 < nf; ++f0) {
    if (sign[f0]) continue;
    sign[f0] = 1;
    stack.push_back(static_cast<std::uint32_t>(f0));
    while (!stack.empty()) {
      const std::uint32_t f = stack.back();
      stack.pop_back();
      for (std::uint32_t i = start[f]; i < start[f + 1]; ++i) {
        const auto [g, same] = nb[i];
        const signed char want = same ? static_cast<signed char>(-sign[f]) : sign[f];
        if (sign[g] == 0) {
          sign[g] = want;
          stack.push_back(g);
        } else if (sign[g] != want) {
          r.components[static_cast<std::size_t>(face_comp[f])].orientable = false;
        }
      }
    }
  }
}

/// Closedness, Euler characteristic and genus per component, and the mesh's Euler
/// characteristic.
void finish_characteristics(TopologyReport& r) {
  for (ComponentTopology& c : r.components) {
    c.closed = c.boundary_edges == 0;
    c.euler_characteristic =
        static_cast<long>(c.vertices) - static_cast<long>(c.edges) + static_cast<long>(c.faces);
    const long twice = 2 - c.euler_characteristic - static_cast<long>(c.boundary_loops);
    if (c.manifold && c.orientable && twice >= 0 && twice % 2 == 0)
      c.genus = static_cast<int>(twice / 2);
  }
  r.euler_characteristic =
      static_cast<long>(r.vertices) - static_cast<long>(r.edges) + static_cast<long>(r.faces);
}

TopologyReport analyze(const Input& in) {
  TopologyReport r;
  count_and_bound(in, r);
  count_degenerate_faces(in, r);
  const std::vector<HalfEdge> he = sorted_half_edges(in);
  const ComponentLabels labels = label_components(in, r);
  const EdgeTable edges = classify_edges(in, he, labels.face_comp, r);
  count_nonmanifold_vertices(in, labels.vert_comp, r);
  count_boundary_loops(in, edges, labels.face_comp, r);
  check_orientability(in.faces.size(), edges.adj, labels.face_comp, r);
  finish_characteristics(r);
  return r;
}

}  // namespace

TopologyReport analyze_topology(const WeldedMesh& welded) {
  const TriMesh& tm = welded.mesh;
  Input in;
  const std::size_t nv = tm.n_vertices();
  in.present.assign(nv, 1);
  in.points.resize(nv * 3);
  for (std::size_t v = 0; v < nv; ++v) {
    const auto& p = tm.point(TriMesh::VertexHandle(static_cast<int>(v)));
    for (int k = 0; k < 3; ++k) in.points[v * 3 + static_cast<std::size_t>(k)] = p[k];
    if (v < welded.parent.size() && welded.parent[v] != static_cast<int>(v)) in.present[v] = 0;
  }
  auto root = [&](int v) {
    return static_cast<std::uint32_t>(static_cast<std::size_t>(v) < welded.parent.size()
                                          ? welded.parent[static_cast<std::size_t>(v)]
                                          : v);
  };
  in.faces.reserve(tm.n_faces());
  for (const auto f : tm.faces()) {
    if (tm.status(f).deleted()) continue;
    std::array<std::uint32_t, 3> c{};
    int k = 0;
    for (const auto v : tm.fv_range(f)) {
      if (k < 3) c[static_cast<std::size_t>(k)] = root(v.idx());
      ++k;
    }
    const auto fi = static_cast<std::size_t>(f.idx());
    if (fi < welded.faces.size() && welded.faces[fi].flipped) std::swap(c[1], c[2]);
    in.faces.push_back(c);
  }
  return analyze(in);
}

TopologyReport analyze_topology(const TriMesh& tm) {
  Input in;
  const std::size_t nv = tm.n_vertices();
  in.present.assign(nv, 1);
  in.points.resize(nv * 3);
  for (std::size_t v = 0; v < nv; ++v) {
    const TriMesh::VertexHandle vh(static_cast<int>(v));
    const auto& p = tm.point(vh);
    for (int k = 0; k < 3; ++k) in.points[v * 3 + static_cast<std::size_t>(k)] = p[k];
    if (tm.status(vh).deleted()) in.present[v] = 0;
  }
  for (const auto f : tm.faces()) {
    if (tm.status(f).deleted()) continue;
    std::array<std::uint32_t, 3> c{};
    int k = 0;
    for (const auto v : tm.fv_range(f)) {
      if (k < 3) c[static_cast<std::size_t>(k)] = static_cast<std::uint32_t>(v.idx());
      ++k;
    }
    in.faces.push_back(c);
  }
  return analyze(in);
}

}  // namespace fairmesh
