// FlatDecimater (flat_decimater.hpp): quadric halfedge collapses on indexed
// triangles with per-vertex corner lists.

#include "algorithms/simplify/flat_decimater.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>

namespace fairmesh::detail {

namespace {

inline void cross(const double* a, const double* b, const double* c, double* n) {
  const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  const double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  n[0] = u[1] * v[2] - u[2] * v[1];
  n[1] = u[2] * v[0] - u[0] * v[2];
  n[2] = u[0] * v[1] - u[1] * v[0];
}

inline double norm(const double* n) {
  return std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
}

inline int next3(int c) {
  return c % 3 == 2 ? c - 2 : c + 1;
}
inline int prev3(int c) {
  return c % 3 == 0 ? c + 2 : c - 1;
}

}  // namespace

// --- quadrics

void FlatDecimater::Quadric::add_plane(double nx, double ny, double nz, double d, double w) {
  a[0] += w * nx * nx;
  a[1] += w * nx * ny;
  a[2] += w * nx * nz;
  a[3] += w * ny * ny;
  a[4] += w * ny * nz;
  a[5] += w * nz * nz;
  a[6] += w * nx * d;
  a[7] += w * ny * d;
  a[8] += w * nz * d;
  a[9] += w * d * d;
}

void FlatDecimater::Quadric::operator+=(const Quadric& q) {
  for (int i = 0; i < 10; ++i) a[i] += q.a[i];
}

double FlatDecimater::Quadric::eval(const double* p) const {
  const double x = p[0], y = p[1], z = p[2];
  return a[0] * x * x + 2 * a[1] * x * y + 2 * a[2] * x * z + a[3] * y * y + 2 * a[4] * y * z +
         a[5] * z * z + 2 * (a[6] * x + a[7] * y + a[8] * z) + a[9];
}

// --- adjacency: the corner lists

template <class Fn>
void FlatDecimater::corners(int v, Fn&& fn) {
  int prev = -1;
  for (int c = head_[static_cast<std::size_t>(v)]; c >= 0;) {
    const int next = corner_next_[static_cast<std::size_t>(c)];
    if (!alive_[static_cast<std::size_t>(c / 3)]) {
      if (prev < 0)
        head_[static_cast<std::size_t>(v)] = next;
      else
        corner_next_[static_cast<std::size_t>(prev)] = next;
    } else {
      fn(c);
      prev = c;
    }
    c = next;
  }
}

// --- construction

FlatDecimater::FlatDecimater(const FlatDecimaterInput& in)
    : Vin_(in.V),
      has_wedges_(in.corner_wedges != nullptr && in.corner_wedges->rows() > 0),
      has_groups_(in.face_groups != nullptr && !in.face_groups->empty()),
      preserve_seams_(in.preserve_seams),
      lock_border_(in.lock_border),
      min_cos_(std::cos(in.max_normal_deviation * M_PI / 180.0)) {
  const auto nv = static_cast<std::size_t>(in.V.rows());
  xyz_.resize(3 * nv);
  for (std::size_t i = 0; i < nv; ++i)
    for (int k = 0; k < 3; ++k) xyz_[3 * i + k] = in.V(static_cast<Eigen::Index>(i), k);
  add_faces(in);
  classify_vertices(in);
  init_quadrics(in.seam_weight);
  init_normals(in.fold_guard);
}

void FlatDecimater::add_faces(const FlatDecimaterInput& in) {
  const auto nv = static_cast<std::size_t>(in.V.rows());
  const auto nf = static_cast<std::size_t>(in.F.rows());
  head_.assign(nv, -1);
  used_.assign(nv, 0);
  tri_.reserve(3 * nf);
  corner_next_.reserve(3 * nf);
  face_input_.reserve(nf);
  if (has_wedges_) wedge_.reserve(3 * nf);
  if (has_groups_) group_.reserve(nf);
  std::vector<int> extra_vertices;
  for (std::size_t f = 0; f < nf; ++f) {
    const auto row = static_cast<Eigen::Index>(f);
    const int v[3] = {in.F(row, 0), in.F(row, 1), in.F(row, 2)};
    if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) {
      ++degenerate_;
      continue;
    }
    for (int k = 0; k < 3; ++k) used_[static_cast<std::size_t>(v[k])] = 1;
    if (has_halfedge(v[0], v[1]) || has_halfedge(v[1], v[2]) || has_halfedge(v[2], v[0])) {
      extra_faces_.push_back(static_cast<int>(f));
      extra_vertices.insert(extra_vertices.end(), v, v + 3);
      continue;
    }
    const int c0 = static_cast<int>(tri_.size());
    for (int k = 0; k < 3; ++k) {
      tri_.push_back(v[k]);
      corner_next_.push_back(head_[static_cast<std::size_t>(v[k])]);
      head_[static_cast<std::size_t>(v[k])] = c0 + k;
      if (has_wedges_) wedge_.push_back((*in.corner_wedges)(row, k));
    }
    if (has_groups_) group_.push_back((*in.face_groups)[f]);
    face_input_.push_back(static_cast<int>(f));
    alive_.push_back(1);  // after the corners: has_halfedge reads alive_
  }
  live_faces_ = face_input_.size();
  face_count_.assign(nv, 0);
  for (int v : tri_) ++face_count_[static_cast<std::size_t>(v)];
  user_locked_.assign(nv, 0);
  for (int v : extra_vertices) user_locked_[static_cast<std::size_t>(v)] = 1;
}

// Locks (caller's, extra faces', borders, vertices of several fans), degrees,
// boundary flags, and the interior constraint edges of the input.
void FlatDecimater::classify_vertices(const FlatDecimaterInput& in) {
  const std::size_t nv = head_.size();
  find_opposites();
  locked_.assign(nv, 0);
  boundary_.assign(nv, 0);
  dead_.assign(nv, 0);
  degree_.assign(nv, 0);
  for (std::size_t v = 0; v < nv; ++v) {
    if (in.locked && !in.locked->empty() && (*in.locked)[v]) user_locked_[v] = 1;
    int gaps = 0, degree = 0, first = -1, faces = 0;
    corners(static_cast<int>(v), [&](int c) {
      ++faces;
      if (first < 0) first = c;
      const bool border = opposite_[static_cast<std::size_t>(prev3(c))] < 0;  // v -> prev
      gaps += border ? 1 : 0;
      degree += (border ? 1 : 0) + (constraint_[static_cast<std::size_t>(c)] ? 1 : 0);
    });
    if (gaps == 0 && faces > 0 && closed_fan_size(first) < faces) user_locked_[v] = 1;
    if (lock_border_ && gaps > 0) user_locked_[v] = 1;
    degree_[v] = static_cast<signed char>(std::min(degree, 100));
    boundary_[v] = gaps > 0;
    locked_[v] = user_locked_[v] || gaps > 1 || (degree != 0 && degree != 2);
  }
  for (std::size_t c = 0; c < opposite_.size(); ++c)
    if (opposite_[c] > static_cast<int>(c) && constraint_[c]) ++seam_edges_;
  // Without interior constraint edges and with locked borders no collapse
  // makes one (every vertex has one wedge, which v0's corners take from v1),
  // and border vertices are locked: degrees and locks stay as they are.
  constraints_change_ = !lock_border_ || seam_edges_ > 0;
}

// The opposite of every halfedge (corner c: tri c -> tri next3(c)) and whether
// its edge is a constraint, for the construction (freed by init_quadrics).
void FlatDecimater::find_opposites() {
  opposite_.assign(tri_.size(), -1);
  for (std::size_t c = 0; c < tri_.size(); ++c) {
    const int a = tri_[c], b = tri_[static_cast<std::size_t>(next3(static_cast<int>(c)))];
    corners(b, [&](int o) {
      if (tri_[static_cast<std::size_t>(next3(o))] == a) opposite_[c] = o;
    });
  }
  constraint_.assign(tri_.size(), 0);
  for (std::size_t c = 0; c < tri_.size(); ++c) {
    const int o = opposite_[c];
    bool x = o < 0;
    const auto f = c / 3, g = static_cast<std::size_t>(o) / 3;
    if (!x && has_groups_) x = group_[f] != group_[g];
    if (!x && has_wedges_ && preserve_seams_) {
      const auto nc = static_cast<std::size_t>(next3(static_cast<int>(c)));
      const auto no = static_cast<std::size_t>(next3(o));
      x = wedge_[c] != wedge_[no] || wedge_[nc] != wedge_[static_cast<std::size_t>(o)];
    }
    constraint_[c] = x;
  }
}

// The faces reached walking around a vertex from its corner `first` across
// its outgoing edges (all of them for a manifold vertex).
int FlatDecimater::closed_fan_size(int first) const {
  int walked = 0, c = first;
  do {
    ++walked;
    const int o = opposite_[static_cast<std::size_t>(c)];  // next -> v in the next face
    if (o < 0) break;
    c = next3(o);
  } while (c != first && walked < 1000000);
  return walked;
}

void FlatDecimater::init_quadrics(double seam_weight) {
  quadric_.assign(head_.size(), Quadric{});
  for (std::size_t f = 0; f < face_input_.size(); ++f) {
    const int* t = &tri_[3 * f];
    double n[3];
    cross(&xyz_[3 * t[0]], &xyz_[3 * t[1]], &xyz_[3 * t[2]], n);
    const double twice_area = norm(n);
    if (!(twice_area > 0)) continue;
    for (double& x : n) x /= twice_area;
    const double* p0 = &xyz_[3 * t[0]];
    const double d = -(n[0] * p0[0] + n[1] * p0[1] + n[2] * p0[2]);
    for (int k = 0; k < 3; ++k) quadric_[t[k]].add_plane(n[0], n[1], n[2], d, 0.5 * twice_area);
  }
  if (seam_weight > 0) add_seam_planes(seam_weight);
  opposite_ = {};
  constraint_ = {};
  self_cost_.resize(head_.size());
  for (std::size_t v = 0; v < head_.size(); ++v) self_cost_[v] = quadric_[v].eval(&xyz_[3 * v]);
}

void FlatDecimater::add_seam_planes(double seam_weight) {
  // planes through every constraint edge, perpendicular to each of its faces
  for (std::size_t f = 0; f < face_input_.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = tri_[3 * f + k], b = tri_[3 * f + (k + 1) % 3];
      if (!constraint_[3 * f + static_cast<std::size_t>(k)]) continue;
      const int* t = &tri_[3 * f];
      double fn[3];
      cross(&xyz_[3 * t[0]], &xyz_[3 * t[1]], &xyz_[3 * t[2]], fn);
      const double fl = norm(fn);
      const double* pa = &xyz_[3 * a];
      const double* pb = &xyz_[3 * b];
      const double d[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
      const double len = norm(d);
      if (!(fl > 0) || !(len > 0)) continue;
      double n[3] = {d[1] * fn[2] - d[2] * fn[1], d[2] * fn[0] - d[0] * fn[2],
                     d[0] * fn[1] - d[1] * fn[0]};
      const double nn = norm(n);
      if (!(nn > 0)) continue;
      for (double& x : n) x /= nn;
      const double off = -(n[0] * pa[0] + n[1] * pa[1] + n[2] * pa[2]);
      quadric_[a].add_plane(n[0], n[1], n[2], off, seam_weight * len * len);
      quadric_[b].add_plane(n[0], n[1], n[2], off, seam_weight * len * len);
    }
}

void FlatDecimater::init_normals(bool fold_guard) {
  const std::size_t nf = face_input_.size();
  normal_.assign(3 * nf, 0.0f);
  for (std::size_t f = 0; f < nf; ++f) {
    const int* t = &tri_[3 * f];
    double n[3];
    cross(&xyz_[3 * t[0]], &xyz_[3 * t[1]], &xyz_[3 * t[2]], n);
    const double l = norm(n);
    for (int k = 0; k < 3; ++k) normal_[3 * f + k] = static_cast<float>(l > 0 ? n[k] / l : 0.0);
  }
  if (fold_guard) origin_normal_ = normal_;
}

std::size_t FlatDecimater::locked_vertices() const {
  std::size_t n = 0;
  for (std::size_t v = 0; v < used_.size(); ++v) n += used_[v] && locked_[v] ? 1 : 0;
  return n;
}

// --- adjacency

int FlatDecimater::face_with_halfedge(int a, int b) {
  int found = -1;
  corners(a, [&](int c) {
    if (found < 0 && tri_[static_cast<std::size_t>(next3(c))] == b) found = c / 3;
  });
  return found;
}

int FlatDecimater::wedge_at(int f, int v) const {
  for (int k = 0; k < 3; ++k)
    if (tri_[static_cast<std::size_t>(3 * f + k)] == v)
      return wedge_[static_cast<std::size_t>(3 * f + k)];
  return -1;
}

// A border edge, a border between groups, or (preserve_seams) an attribute
// seam: the two faces disagree on the wedge of either end.
bool FlatDecimater::edge_is_constraint(int a, int b) {
  const int f0 = face_with_halfedge(a, b), f1 = face_with_halfedge(b, a);
  if (f0 < 0 || f1 < 0) return true;
  if (has_groups_ && group_[static_cast<std::size_t>(f0)] != group_[static_cast<std::size_t>(f1)])
    return true;
  if (has_wedges_ && preserve_seams_)
    return wedge_at(f0, a) != wedge_at(f1, a) || wedge_at(f0, b) != wedge_at(f1, b);
  return false;
}

// ModWedgeT's update_vertex: the constraint degree, and the lock of a vertex
// that is not free (degree 0) or on one constraint curve (degree 2).
void FlatDecimater::update_vertex(int v) {
  const auto i = static_cast<std::size_t>(v);
  int degree = 0, gaps = 0;
  corners(v, [&](int c) {
    const int n = tri_[static_cast<std::size_t>(next3(c))];
    const int p = tri_[static_cast<std::size_t>(prev3(c))];
    if (!has_halfedge(v, p)) {  // border edge v -> p has no face
      ++gaps;
      ++degree;
    }
    if (edge_is_constraint(v, n)) ++degree;
  });
  degree_[i] = static_cast<signed char>(std::min(degree, 100));
  boundary_[i] = gaps > 0;
  locked_[i] = user_locked_[i] || gaps > 1 || (degree != 0 && degree != 2);
}

namespace {

bool contains(const std::vector<int>& ring, int w) {
  return std::find(ring.begin(), ring.end(), w) != ring.end();
}

}  // namespace

// v's live corners with their faces' other two vertices (fan_), and its
// distinct neighbours (ring_): the heads of its faces' outgoing edges, and on
// a border the ends of its incoming border edges too. The collapse tests of v
// read these instead of walking v's list again.
void FlatDecimater::load_fan(int v) {
  fan_.clear();
  ring_.clear();
  corners(v, [&](int k) {
    const FanCorner fc{k, tri_[static_cast<std::size_t>(next3(k))],
                       tri_[static_cast<std::size_t>(prev3(k))]};
    fan_.push_back(fc);
    ring_.push_back(fc.next);
  });
  if (!boundary_[static_cast<std::size_t>(v)]) return;
  for (const FanCorner& fc : fan_)
    if (!contains(ring_, fc.prev)) ring_.push_back(fc.prev);
}

// --- collapses

// The collapse of v0 (whose fan is loaded) into v1.
bool FlatDecimater::find_collapse(int v0, int v1, Collapse& c) const {
  c = {v0, v1, -1, -1, -1, -1};
  for (const FanCorner& fc : fan_) {
    if (fc.next == v1) {
      c.fl = fc.corner / 3;
      c.vl = fc.prev;
    } else if (fc.prev == v1) {
      c.fr = fc.corner / 3;
      c.vr = fc.next;
    }
  }
  return c.fl >= 0 || c.fr >= 0;
}

// OpenMesh's is_collapse_ok and BaseDecimaterT::is_collapse_legal (topology
// part), v0's fan loaded.
bool FlatDecimater::topology_ok(const Collapse& c) {
  const int v0 = c.v0, v1 = c.v1;
  if (dead_[static_cast<std::size_t>(v0)] || dead_[static_cast<std::size_t>(v1)]) return false;
  // a face whose two other edges are border edges (both need v0 on the border)
  const bool b0 = boundary_[static_cast<std::size_t>(v0)] != 0;
  const bool b1 = boundary_[static_cast<std::size_t>(v1)] != 0;
  if (b0 && c.fl >= 0 && !has_halfedge(c.vl, v1) && !has_halfedge(v0, c.vl)) return false;
  if (b0 && c.fr >= 0 && !has_halfedge(c.vr, v0) && !has_halfedge(v1, c.vr)) return false;
  if (c.vl == c.vr) return false;
  // the link condition: v0 and v1 share no neighbour but vl and vr (ring_:
  // the neighbours of v0)
  bool shared = false;
  corners(v1, [&](int k) {
    for (int w :
         {tri_[static_cast<std::size_t>(next3(k))], tri_[static_cast<std::size_t>(prev3(k))]})
      if (w != c.vl && w != c.vr && w != v0 && contains(ring_, w)) shared = true;
  });
  if (shared) return false;
  const bool interior_edge = c.fl >= 0 && c.fr >= 0;
  if (b0 && b1 && interior_edge) return false;
  if (b0 && !b1) return false;
  // vl and vr of valence 3 joined by an edge (a tetrahedron's last collapse);
  // faces + 1 on a border counts a single fan's valence
  if (c.vl >= 0 && c.vr >= 0) {
    auto valence3 = [&](int w) {
      const auto i = static_cast<std::size_t>(w);
      return face_count_[i] + (boundary_[i] ? 1 : 0) == 3;
    };
    if (valence3(c.vl) && valence3(c.vr) && (has_halfedge(c.vl, c.vr) || has_halfedge(c.vr, c.vl)))
      return false;
  }
  return ring_.size() >= 3;
}

// ModWedgeT: v0 not locked, a curve vertex only along its curve.
bool FlatDecimater::rules_ok(const Collapse& c) {
  const auto i = static_cast<std::size_t>(c.v0);
  if (locked_[i]) return false;
  return degree_[i] == 0 || edge_is_constraint(c.v0, c.v1);
}

// ModNormalFlippingT and the fold guard over the faces that stay around v0,
// with v0 moved onto v1.
bool FlatDecimater::normals_ok(const Collapse& c) const {
  const double* p1 = &xyz_[3 * static_cast<std::size_t>(c.v1)];
  for (const FanCorner& fc : fan_) {
    const int f = fc.corner / 3;
    if (f == c.fl || f == c.fr) continue;
    double n[3];
    cross(p1, &xyz_[3 * static_cast<std::size_t>(fc.next)],
          &xyz_[3 * static_cast<std::size_t>(fc.prev)], n);
    const float* old = &normal_[3 * static_cast<std::size_t>(f)];
    if (!origin_normal_.empty()) {
      const float* o = &origin_normal_[3 * static_cast<std::size_t>(f)];
      if (n[0] * o[0] + n[1] * o[1] + n[2] * o[2] < 0) return false;
    }
    const double l = norm(n);
    const double dot = l > 0 ? (n[0] * old[0] + n[1] * old[1] + n[2] * old[2]) / l : 0.0;
    if (dot < min_cos_) return false;
  }
  return true;
}

float FlatDecimater::cost(int v0, int v1) const {
  const double* p = &xyz_[3 * static_cast<std::size_t>(v1)];
  const double e =
      quadric_[static_cast<std::size_t>(v0)].eval(p) + self_cost_[static_cast<std::size_t>(v1)];
  return static_cast<float>(std::max(0.0, e));
}

// The vertex's heap key: the smallest cost of its collapses, legal or not (a
// lower bound of its best legal one; the tests run when it is popped).
void FlatDecimater::heap_vertex(int v) {
  const auto i = static_cast<std::size_t>(v);
  if (dead_[i] || locked_[i]) {
    heap_remove(v);
    return;
  }
  float best = FLT_MAX;
  const auto consider = [&](int n) { best = std::min(best, cost(v, n)); };
  corners(v, [&](int k) {
    consider(tri_[static_cast<std::size_t>(next3(k))]);
    // a border vertex's last neighbour is only the tail of an incoming edge
    if (boundary_[i]) consider(tri_[static_cast<std::size_t>(prev3(k))]);
  });
  if (best == FLT_MAX) {
    heap_remove(v);
    return;
  }
  heap_set(v, best);
}

// v's best legal collapse now (the legality tests only for a cost that beats
// the best so far), with its cost; false when it has none.
bool FlatDecimater::best_collapse(int v, Collapse& best, float& best_cost) {
  load_fan(v);
  best_cost = FLT_MAX;
  bool found = false;
  candidates_ = ring_;
  for (int n : candidates_) {
    const float p = cost(v, n);
    if (!(p >= 0.0f && p < best_cost)) continue;
    Collapse c;
    if (!find_collapse(v, n, c) || !rules_ok(c) || !topology_ok(c) || !normals_ok(c)) continue;
    best_cost = p;
    best = c;
    found = true;
  }
  return found;
}

// The left and right walks of ModWedgeT::preprocess_collapse: the faces
// around v0 up to the next constraint edge on either side take the wedge v1
// has in the removed face of their side. Collected first, then written, so
// the walks see the wedges as they were.
void FlatDecimater::carry_wedges(const Collapse& c) {
  const int v0 = c.v0;
  if (!constraints_change_) {  // no seams: one walk all around v0
    const int w = wedge_at(c.fl >= 0 ? c.fl : c.fr, c.v1);
    corners(v0, [&](int k) { wedge_[static_cast<std::size_t>(k)] = w; });
    return;
  }
  wedge_faces_.clear();
  auto corner_of = [&](int f, int v) {
    for (int k = 0; k < 3; ++k)
      if (tri_[static_cast<std::size_t>(3 * f + k)] == v) return 3 * f + k;
    return -1;
  };
  bool around = false;
  if (c.fl >= 0) {
    const int w = wedge_at(c.fl, c.v1);
    for (int f = c.fl;;) {
      const int p = tri_[static_cast<std::size_t>(prev3(corner_of(f, v0)))];
      if (edge_is_constraint(p, v0)) break;
      const int g = face_with_halfedge(v0, p);
      if (g < 0 || g == c.fl) break;
      if (g == c.fr) {
        around = true;
        break;
      }
      wedge_faces_.push_back({corner_of(g, v0), w});
      f = g;
    }
  }
  if (c.fr >= 0 && !around) {
    const int w = wedge_at(c.fr, c.v1);
    for (int f = c.fr;;) {
      const int n = tri_[static_cast<std::size_t>(next3(corner_of(f, v0)))];
      if (edge_is_constraint(v0, n)) break;
      const int g = face_with_halfedge(n, v0);
      if (g < 0 || g == c.fl || g == c.fr) break;
      wedge_faces_.push_back({corner_of(g, v0), w});
      f = g;
    }
  }
  for (const auto& [corner, w] : wedge_faces_) wedge_[static_cast<std::size_t>(corner)] = w;
}

// v0's live corners become v1's: re-pointed and put in front of v1's list.
void FlatDecimater::splice_corners(int v0, int v1) {
  int last = -1, first = -1;
  corners(v0, [&](int k) {
    tri_[static_cast<std::size_t>(k)] = v1;
    if (first < 0) first = k;
    last = k;
  });
  head_[static_cast<std::size_t>(v0)] = -1;
  if (first < 0) return;
  // corners() left the live corners linked from first to last
  corner_next_[static_cast<std::size_t>(last)] = head_[static_cast<std::size_t>(v1)];
  head_[static_cast<std::size_t>(v1)] = first;
}

void FlatDecimater::collapse(const Collapse& c) {
  if (has_wedges_) carry_wedges(c);
  for (int f : {c.fl, c.fr})
    if (f >= 0) {
      alive_[static_cast<std::size_t>(f)] = 0;
      --live_faces_;
      for (int k = 0; k < 3; ++k)
        --face_count_[static_cast<std::size_t>(tri_[3 * static_cast<std::size_t>(f) + k])];
    }
  face_count_[static_cast<std::size_t>(c.v1)] += face_count_[static_cast<std::size_t>(c.v0)];
  face_count_[static_cast<std::size_t>(c.v0)] = 0;
  splice_corners(c.v0, c.v1);
  dead_[static_cast<std::size_t>(c.v0)] = 1;
  quadric_[static_cast<std::size_t>(c.v1)] += quadric_[static_cast<std::size_t>(c.v0)];
  self_cost_[static_cast<std::size_t>(c.v1)] =
      quadric_[static_cast<std::size_t>(c.v1)].eval(&xyz_[3 * static_cast<std::size_t>(c.v1)]);
  corners(c.v1, [&](int k) {
    const int f = k / 3;
    const int* t = &tri_[3 * static_cast<std::size_t>(f)];
    double n[3];
    cross(&xyz_[3 * static_cast<std::size_t>(t[0])], &xyz_[3 * static_cast<std::size_t>(t[1])],
          &xyz_[3 * static_cast<std::size_t>(t[2])], n);
    const double l = norm(n);
    for (int j = 0; j < 3; ++j)
      normal_[3 * static_cast<std::size_t>(f) + j] = static_cast<float>(l > 0 ? n[j] / l : 0.0);
  });
  if (!constraints_change_) return;
  load_fan(c.v1);
  const std::vector<int> around = ring_;
  update_vertex(c.v1);
  for (int w : around) {
    const auto i = static_cast<std::size_t>(w);
    if (degree_[i] == 0 && !boundary_[i]) {
      // of a free inner vertex only the edge to v1 changed
      const bool seam = edge_is_constraint(w, c.v1);
      degree_[i] = seam ? 1 : 0;
      locked_[i] = user_locked_[i] || seam;
    } else {
      update_vertex(w);
    }
  }
}

std::size_t FlatDecimater::decimate(std::size_t goal, const Progress& progress) {
  const std::size_t nv = head_.size();
  heap_pos_.assign(nv, -1);
  heap_.clear();
  heap_.reserve(nv);
  for (std::size_t v = 0; v < nv; ++v)
    if (used_[v]) heap_vertex(static_cast<int>(v));
  const std::size_t expected = live_faces_ > goal ? (live_faces_ - goal) / 2 : 0;
  const std::size_t step = std::max<std::size_t>(1, expected / 100);
  std::size_t collapses = 0;
  while (!heap_.empty() && live_faces_ > goal) {
    const HeapEntry top = heap_.front();
    Collapse c;
    float legal_cost = 0;
    if (!best_collapse(top.vertex, c, legal_cost)) {
      heap_remove(top.vertex);  // back when a collapse next to it changes its neighbourhood
      continue;
    }
    if (legal_cost > top.key) {  // its cheapest collapse is not legal: queued at the best legal one
      heap_set(top.vertex, legal_cost);
      continue;
    }
    heap_remove(top.vertex);
    support_ = ring_;
    collapse(c);
    ++collapses;
    for (int w : support_) heap_vertex(w);
    if (collapses % step == 0) {
      progress.report("simplify", std::min(1.0, static_cast<double>(collapses) / expected));
      progress.check();
    }
  }
  return collapses;
}

// --- the heap (a binary min-heap of (key, vertex), heap_pos_ their places)

void FlatDecimater::heap_up(int pos) {
  const HeapEntry e = heap_[static_cast<std::size_t>(pos)];
  while (pos > 0) {
    const int parent = (pos - 1) / 2;
    const HeapEntry& p = heap_[static_cast<std::size_t>(parent)];
    if (!(e.key < p.key)) break;
    heap_[static_cast<std::size_t>(pos)] = p;
    heap_pos_[static_cast<std::size_t>(p.vertex)] = pos;
    pos = parent;
  }
  heap_[static_cast<std::size_t>(pos)] = e;
  heap_pos_[static_cast<std::size_t>(e.vertex)] = pos;
}

void FlatDecimater::heap_down(int pos) {
  const int n = static_cast<int>(heap_.size());
  const HeapEntry e = heap_[static_cast<std::size_t>(pos)];
  for (;;) {
    int child = 2 * pos + 1;
    if (child >= n) break;
    if (child + 1 < n &&
        heap_[static_cast<std::size_t>(child + 1)].key < heap_[static_cast<std::size_t>(child)].key)
      ++child;
    const HeapEntry& ch = heap_[static_cast<std::size_t>(child)];
    if (!(ch.key < e.key)) break;
    heap_[static_cast<std::size_t>(pos)] = ch;
    heap_pos_[static_cast<std::size_t>(ch.vertex)] = pos;
    pos = child;
  }
  heap_[static_cast<std::size_t>(pos)] = e;
  heap_pos_[static_cast<std::size_t>(e.vertex)] = pos;
}

void FlatDecimater::heap_set(int v, float key) {
  const auto i = static_cast<std::size_t>(v);
  const int pos = heap_pos_[i];
  if (pos < 0) {
    heap_.push_back({key, v});
    heap_up(static_cast<int>(heap_.size()) - 1);
    return;
  }
  const float old = heap_[static_cast<std::size_t>(pos)].key;
  heap_[static_cast<std::size_t>(pos)].key = key;
  if (key < old)
    heap_up(pos);
  else
    heap_down(pos);
}

void FlatDecimater::heap_remove(int v) {
  const auto i = static_cast<std::size_t>(v);
  const int pos = heap_pos_[i];
  if (pos < 0) return;
  heap_pos_[i] = -1;
  const HeapEntry last = heap_.back();
  heap_.pop_back();
  if (last.vertex == v) return;
  heap_[static_cast<std::size_t>(pos)] = last;
  heap_pos_[static_cast<std::size_t>(last.vertex)] = pos;
  heap_up(pos);
  heap_down(heap_pos_[static_cast<std::size_t>(last.vertex)]);
}

}  // namespace fairmesh::detail
