#include "fairmesh/geometry/closest_point.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include "fairmesh/core/error.hpp"
#include "geometry/closest_point_internal.hpp"

namespace fairmesh {

namespace detail {

namespace {

// Closest point on segment [a, b]; t is the weight of b.
inline double segment_closest(const double* p, const double* a, const double* b, double* q,
                              double& t) {
  const double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  const double ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  const double len2 = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
  t = 0.0;
  if (len2 > 0.0) {
    t = (ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / len2;
    t = std::clamp(t, 0.0, 1.0);
  }
  double d2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    q[k] = a[k] + t * ab[k];
    const double d = p[k] - q[k];
    d2 += d * d;
  }
  return d2;
}

}  // namespace

bool triangle_is_degenerate(const double* a, const double* b, const double* c) {
  const double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  const double ac[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  const double bc[3] = {c[0] - b[0], c[1] - b[1], c[2] - b[2]};
  const double n[3] = {ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2],
                       ab[0] * ac[1] - ab[1] * ac[0]};
  const double nn = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
  const double l2 = std::max({ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2],
                              ac[0] * ac[0] + ac[1] * ac[1] + ac[2] * ac[2],
                              bc[0] * bc[0] + bc[1] * bc[1] + bc[2] * bc[2]});
  // Sine of the smallest angle below ~1e-8: the face-region barycentrics would be
  // ill-conditioned (error ~ eps / sin), while the triangle is within 1e-8 of its
  // longest edge, so the edges give the closest point to that accuracy.
  return !(nn > 1e-16 * l2 * l2);
}

double triangle_closest(const double* p, const double* a, const double* b, const double* c,
                        bool degenerate, double* q, double* bary) {
  if (degenerate) {
    double qs[3], t = 0.0;
    double best = segment_closest(p, a, b, q, t);
    bary[0] = 1.0 - t;
    bary[1] = t;
    bary[2] = 0.0;
    double d2 = segment_closest(p, b, c, qs, t);
    if (d2 < best) {
      best = d2;
      std::copy(qs, qs + 3, q);
      bary[0] = 0.0;
      bary[1] = 1.0 - t;
      bary[2] = t;
    }
    d2 = segment_closest(p, c, a, qs, t);
    if (d2 < best) {
      best = d2;
      std::copy(qs, qs + 3, q);
      bary[0] = t;
      bary[1] = 0.0;
      bary[2] = 1.0 - t;
    }
    return best;
  }
  // Voronoi-region walk (Ericson, Real-Time Collision Detection, 5.1.5).
  const double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  const double ac[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  const double ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  auto dot = [](const double* x, const double* y) {
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
  };
  double u = 1.0, v = 0.0, w = 0.0;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0.0 && d2 <= 0.0) {
    u = 1.0, v = 0.0, w = 0.0;
  } else {
    const double bp[3] = {p[0] - b[0], p[1] - b[1], p[2] - b[2]};
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    const double cp[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
    const double d5 = dot(ab, cp), d6 = dot(ac, cp);
    const double vc = d1 * d4 - d3 * d2;
    const double vb = d5 * d2 - d1 * d6;
    const double va = d3 * d6 - d5 * d4;
    if (d3 >= 0.0 && d4 <= d3) {
      u = 0.0, v = 1.0, w = 0.0;
    } else if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
      const double den = d1 - d3;
      v = den > 0.0 ? d1 / den : 0.0;
      u = 1.0 - v, w = 0.0;
    } else if (d6 >= 0.0 && d5 <= d6) {
      u = 0.0, v = 0.0, w = 1.0;
    } else if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
      const double den = d2 - d6;
      w = den > 0.0 ? d2 / den : 0.0;
      u = 1.0 - w, v = 0.0;
    } else if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
      const double den = (d4 - d3) + (d5 - d6);
      w = den > 0.0 ? (d4 - d3) / den : 0.0;
      u = 0.0, v = 1.0 - w;
    } else {
      const double den = va + vb + vc;
      if (!(den > 0.0)) return triangle_closest(p, a, b, c, true, q, bary);
      v = vb / den;
      w = vc / den;
      u = 1.0 - v - w;
    }
  }
  double d2sum = 0.0;
  for (int k = 0; k < 3; ++k) {
    // From the corner with the largest weight: keeps q exact at vertices.
    q[k] = u * a[k] + v * b[k] + w * c[k];
    if (u == 1.0) q[k] = a[k];
    if (v == 1.0) q[k] = b[k];
    if (w == 1.0) q[k] = c[k];
    const double d = p[k] - q[k];
    d2sum += d * d;
  }
  bary[0] = u;
  bary[1] = v;
  bary[2] = w;
  return d2sum;
}

}  // namespace detail

ClosestPoint closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  ClosestPoint r;
  const bool deg = detail::triangle_is_degenerate(a.data(), b.data(), c.data());
  r.squared_distance = detail::triangle_closest(p.data(), a.data(), b.data(), c.data(), deg,
                                                r.point.data(), r.barycentric.data());
  r.face = 0;
  return r;
}

// ------------------------------------------------------------------ construction

ClosestPointTree::ClosestPointTree(const Positions& V, const Triangles& F,
                                   const ClosestPointTreeOptions& options) {
  if (F.rows() == 0) throw InvalidArgument("closest-point tree: the mesh has no faces");
  if (F.rows() >= (Eigen::Index{1} << 31) - 1)
    throw InvalidArgument("closest-point tree: too many faces");
  const Eigen::Index nf = F.rows();
  // Interleaved copy of the positions (much smaller than the 9 doubles per face
  // the tree stores), checked for finiteness.
  std::vector<double> xyz(static_cast<std::size_t>(V.rows()) * 3);
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    for (int d = 0; d < 3; ++d) xyz[3 * static_cast<std::size_t>(v) + d] = V(v, d);
  face_vertices_.reserve(static_cast<std::size_t>(nf) * 3);
  tri_face_.reserve(static_cast<std::size_t>(nf));
  for (Eigen::Index f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int vi = F(f, k);
      if (vi < 0 || vi >= V.rows())
        throw InvalidArgument("closest-point tree: face " + std::to_string(f) +
                              " has vertex index " + std::to_string(vi) + " out of range [0, " +
                              std::to_string(V.rows()) + ")");
      face_vertices_.push_back(vi);
      const double* p = &xyz[3 * static_cast<std::size_t>(vi)];
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
        throw InvalidArgument("closest-point tree: vertex " + std::to_string(vi) +
                              " has a non-finite position");
    }
    tri_face_.push_back(static_cast<std::int32_t>(f));
  }
  build(options, xyz.data());
}

ClosestPointTree::ClosestPointTree(const TriMesh& mesh, const ClosestPointTreeOptions& options) {
  const std::size_t nf = mesh.n_faces();
  if (nf >= (std::size_t{1} << 31) - 1) throw InvalidArgument("closest-point tree: too many faces");
  face_vertices_.assign(nf * 3, -1);
  tri_face_.reserve(nf);
  for (const auto fh : mesh.faces()) {  // skips deleted faces
    const int f = fh.idx();
    int k = 0;
    for (const auto vh : mesh.fv_range(fh)) {
      if (k == 3)
        throw InvalidArgument("closest-point tree: face " + std::to_string(f) +
                              " is not a triangle");
      face_vertices_[3 * static_cast<std::size_t>(f) + k] = vh.idx();
      const auto& p = mesh.point(vh);
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
        throw InvalidArgument("closest-point tree: vertex " + std::to_string(vh.idx()) +
                              " has a non-finite position");
      ++k;
    }
    if (k != 3)
      throw InvalidArgument("closest-point tree: face " + std::to_string(f) + " is not a triangle");
    tri_face_.push_back(f);
  }
  if (tri_face_.empty()) throw InvalidArgument("closest-point tree: the mesh has no faces");
  // TriMesh stores its points contiguously as 3 doubles each.
  static_assert(sizeof(TriMesh::Point) == 3 * sizeof(double));
  build(options, mesh.points()[0].data());
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Box {
  double lo[3] = {kInf, kInf, kInf};
  double hi[3] = {-kInf, -kInf, -kInf};
  void grow(const double* l, const double* h) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], l[k]);
      hi[k] = std::max(hi[k], h[k]);
    }
  }
  void grow(const Box& b) { grow(b.lo, b.hi); }
  [[nodiscard]] double half_area() const {
    const double dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
    if (!(dx >= 0.0)) return 0.0;  // empty
    return dx * dy + dy * dz + dz * dx;
  }
};

// Build record of one triangle; the records themselves are partitioned (not an
// index array into them) so that every pass over a node's range is sequential.
struct Prim {
  double lo[3], hi[3], c[3];
  std::uint32_t id;
};

constexpr int kBins = 16;
constexpr int kMaxSahDepth = 96;  // beyond: median splits, which bound the depth

struct Bin {
  Box box;  // triangle bounds
  std::uint32_t count = 0;
};

inline int bin_of(double c, double lo, double scale, int bins) {
  return std::clamp(static_cast<int>((c - lo) * scale), 0, bins - 1);
}

void range_bounds(const Prim* p, std::size_t n, Box& box, Box& cbox) {
  box = Box{};
  cbox = Box{};
  for (std::size_t i = 0; i < n; ++i) {
    box.grow(p[i].lo, p[i].hi);
    cbox.grow(p[i].c, p[i].c);
  }
}

/// Corner k of triangle t (t indexes tri_face): its 3 coordinates in xyz.
struct CornerLookup {
  const double* xyz;
  const std::vector<std::int32_t>& tri_face;
  const std::vector<std::int32_t>& face_vertices;
  const double* operator()(std::size_t t, int k) const {
    const auto f = static_cast<std::size_t>(tri_face[t]);
    return xyz + 3 * static_cast<std::size_t>(face_vertices[3 * f + static_cast<std::size_t>(k)]);
  }
};

/// The build records of the n triangles: bounds, box centre, id.
std::unique_ptr<Prim[]> make_prims(const CornerLookup& corner, std::size_t n) {
  // Default-initialised (not zeroed): every field is written below.
  std::unique_ptr<Prim[]> prims(new Prim[n]);
  for (std::size_t t = 0; t < n; ++t) {
    const double* c0 = corner(t, 0);
    const double* c1 = corner(t, 1);
    const double* c2 = corner(t, 2);
    Prim& p = prims[t];
    for (int k = 0; k < 3; ++k) {
      p.lo[k] = std::min({c0[k], c1[k], c2[k]});
      p.hi[k] = std::max({c0[k], c1[k], c2[k]});
      p.c[k] = 0.5 * (p.lo[k] + p.hi[k]);
    }
    p.id = static_cast<std::uint32_t>(t);
  }
  return prims;
}

/// A node's range of build records still to be split, with its bounds.
struct Task {
  std::uint32_t node, begin, end;
  int depth;
  Box box, cbox;
};

/// The best binned surface-area-heuristic split of a node (axis -1: none usable).
struct SahSplit {
  int axis = -1, split = -1;
  int nb = 0;  // bins in use
  double scale[3] = {0.0, 0.0, 0.0};
};

using SahBins = Bin[3][kBins];

/// Binned surface-area heuristic, all three axes in one pass; fills `bins`.
SahSplit find_sah_split(const Prim* range, std::uint32_t count, const Task& task, SahBins& bins) {
  const Box& cb = task.cbox;
  SahSplit s;
  double best_cost = kInf;
  // Fewer bins for small nodes: initialising 3 x 16 bins costs more than
  // binning a handful of triangles.
  const int nb =
      static_cast<int>(std::min<std::uint32_t>(kBins, std::max<std::uint32_t>(4, count)));
  s.nb = nb;
  if (task.depth >= kMaxSahDepth) return s;
  for (auto& axis_bins : bins)
    for (int b = 0; b < nb; ++b) axis_bins[b] = Bin{};
  for (int a = 0; a < 3; ++a) {
    const double extent = cb.hi[a] - cb.lo[a];
    s.scale[a] = extent > 0.0 ? nb / extent : 0.0;
  }
  for (std::uint32_t i = 0; i < count; ++i) {
    const Prim& p = range[i];
    for (int a = 0; a < 3; ++a) {
      Bin& b = bins[a][bin_of(p.c[a], cb.lo[a], s.scale[a], nb)];
      ++b.count;
      b.box.grow(p.lo, p.hi);
    }
  }
  for (int a = 0; a < 3; ++a) {
    if (!(s.scale[a] > 0.0)) continue;
    double right_area[kBins];
    std::uint32_t right_count[kBins];
    Box acc;
    std::uint32_t cnt = 0;
    for (int b = nb - 1; b > 0; --b) {
      acc.grow(bins[a][b].box);
      cnt += bins[a][b].count;
      right_area[b] = acc.half_area();
      right_count[b] = cnt;
    }
    acc = Box{};
    cnt = 0;
    for (int b = 0; b < nb - 1; ++b) {
      acc.grow(bins[a][b].box);
      cnt += bins[a][b].count;
      if (cnt == 0 || right_count[b + 1] == 0) continue;
      const double cost = acc.half_area() * cnt + right_area[b + 1] * right_count[b + 1];
      if (cost < best_cost) {
        best_cost = cost;
        s.axis = a;
        s.split = b;
      }
    }
  }
  return s;
}

/// Partitions the range by the SAH split: a Hoare partition that also gathers the
/// children's centroid bounds (the triangle bounds come from the bins).
void partition_sah(Prim* range, std::uint32_t count, const Task& task, const SahSplit& sah,
                   const SahBins& bins, Task& left, Task& right) {
  const int a = sah.axis, split = sah.split, nb = sah.nb;
  const double lo = task.cbox.lo[a], s = sah.scale[a];
  auto goes_left = [&](const Prim& p) { return bin_of(p.c[a], lo, s, nb) <= split; };
  Prim* i = range;
  Prim* j = range + count;
  for (;;) {
    while (i < j && goes_left(*i)) {
      left.cbox.grow(i->c, i->c);
      ++i;
    }
    while (i < j && !goes_left(*(j - 1))) {
      --j;
      right.cbox.grow(j->c, j->c);
    }
    if (i >= j) break;
    --j;
    std::swap(*i, *j);
    left.cbox.grow(i->c, i->c);
    right.cbox.grow(j->c, j->c);
    ++i;
  }
  left.end = right.begin = task.begin + static_cast<std::uint32_t>(i - range);
  for (int b = 0; b < nb; ++b) (b <= split ? left : right).box.grow(bins[a][b].box);
}

/// No usable SAH split (coincident centroids, or too deep): median split on the
/// longest centroid axis; child bounds by one more pass.
void partition_median(Prim* range, std::uint32_t count, const Task& task, Task& left, Task& right) {
  const Box& cb = task.cbox;
  int a = 0;
  for (int k = 1; k < 3; ++k)
    if (cb.hi[k] - cb.lo[k] > cb.hi[a] - cb.lo[a]) a = k;
  const std::uint32_t half = count / 2;
  std::nth_element(range, range + half, range + count, [&](const Prim& x, const Prim& y) {
    return x.c[a] < y.c[a] || (x.c[a] == y.c[a] && x.id < y.id);
  });
  left.end = right.begin = task.begin + half;
  range_bounds(range, half, left.box, left.cbox);
  range_bounds(range + half, count - half, right.box, right.cbox);
}

/// Triangle corners in leaf order (gathered: sequential writes), their faces and
/// degeneracy flags.
void gather_leaf_order(const Prim* prims, std::size_t n, const CornerLookup& corner,
                       std::vector<double>& tri, std::vector<std::int32_t>& face,
                       std::vector<std::uint8_t>& degenerate) {
  tri.clear();
  tri.reserve(n * 9);
  face.reserve(n);
  degenerate.clear();
  degenerate.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t t = prims[i].id;
    for (int k = 0; k < 3; ++k) {
      const double* c = corner(t, k);
      tri.insert(tri.end(), {c[0], c[1], c[2]});
    }
    face.push_back(corner.tri_face[t]);
    const double* tc = &tri[9 * i];
    degenerate.push_back(detail::triangle_is_degenerate(tc, tc + 3, tc + 6) ? 1 : 0);
  }
}

}  // namespace

namespace {

/// Makes `task`'s node of `nodes` a leaf or splits it, pushing its children's
/// tasks (their nodes appended as a pair). A node's split depends only on its
/// own range and bounds, so the tree's shape does not depend on the order in
/// which nodes are expanded, nor on which vector holds them.
template <class Node>
void expand(const Task& task, Prim* prims, std::uint32_t leaf, std::vector<Node>& nodes,
            std::vector<Task>& tasks, SahBins& bins, int& depth) {
  Node& node = nodes[task.node];
  std::copy(task.box.lo, task.box.lo + 3, node.lo);
  std::copy(task.box.hi, task.box.hi + 3, node.hi);
  const std::uint32_t count = task.end - task.begin;
  if (count <= leaf) {
    node.first = task.begin;
    node.count = count;
    depth = std::max(depth, task.depth);
    return;
  }
  Prim* const range = prims + task.begin;
  const SahSplit sah = find_sah_split(range, count, task, bins);
  Task left{0, task.begin, task.begin, task.depth + 1, {}, {}};
  Task right{0, task.begin, task.end, task.depth + 1, {}, {}};
  if (sah.axis >= 0)
    partition_sah(range, count, task, sah, bins, left, right);
  else
    partition_median(range, count, task, left, right);
  const auto first = static_cast<std::uint32_t>(nodes.size());
  node.first = first;
  node.count = 0;
  left.node = first;
  right.node = first + 1;
  nodes.push_back({});  // invalidates `node`
  nodes.push_back({});
  tasks.push_back(right);
  tasks.push_back(left);
}

/// Builds the subtree of `root` depth first into `nodes` (root at root.node).
template <class Node>
void build_subtree(const Task& root, Prim* prims, std::uint32_t leaf, std::vector<Node>& nodes,
                   int& depth) {
  std::vector<Task> tasks{root};
  SahBins bins;  // reset per node, only the bins in use
  while (!tasks.empty()) {
    const Task task = tasks.back();
    tasks.pop_back();
    expand(task, prims, leaf, nodes, tasks, bins, depth);
  }
}

/// Appends a subtree built on its own (its root at local[0]) to `nodes`, the
/// root taking node `at`: child indices move with it, leaves keep their ranges.
template <class Node>
void splice_subtree(const std::vector<Node>& local, std::uint32_t at, std::vector<Node>& nodes) {
  const auto shift = static_cast<std::uint32_t>(nodes.size()) - 1;
  auto moved = [shift](Node x) {
    if (x.count == 0) x.first += shift;
    return x;
  };
  nodes[at] = moved(local[0]);
  for (std::size_t j = 1; j < local.size(); ++j) nodes.push_back(moved(local[j]));
}

/// Trees of at least this many triangles build their subtrees in parallel.
constexpr std::size_t kParallelBuildMin = 1 << 16;

}  // namespace

// The nodes near the root are expanded one by one (largest range first) until
// there are a few subtrees per thread; those are built in parallel, each into
// a vector of its own, and spliced in. The shape, and so every query's answer,
// is that of the serial build (expand()); only the numbering of nodes differs.
void ClosestPointTree::build(const ClosestPointTreeOptions& options, const double* xyz) {
  if (options.max_leaf_size < 1 || options.max_leaf_size > 32)
    throw InvalidArgument("closest-point tree: max_leaf_size must be in [1, 32], got " +
                          std::to_string(options.max_leaf_size));
  const auto leaf = static_cast<std::uint32_t>(options.max_leaf_size);
  const std::size_t n = tri_face_.size();
  const CornerLookup corner{xyz, tri_face_, face_vertices_};
  std::unique_ptr<Prim[]> prims = make_prims(corner, n);

  nodes_.clear();
  nodes_.reserve(2 * (n / std::max<std::uint32_t>(1, leaf / 2) + 1));
  nodes_.push_back({});
  Task root{0, 0, static_cast<std::uint32_t>(n), 0, {}, {}};
  range_bounds(prims.get(), n, root.box, root.cbox);
  depth_ = 0;
  if (options.threads < 0)
    throw InvalidArgument("closest-point tree: threads must be >= 0, got " +
                          std::to_string(options.threads));
  const int threads = n < kParallelBuildMin ? 1
                      : options.threads > 0 ? options.threads
                                            : omp_get_max_threads();
  if (threads <= 1) {
    build_subtree(root, prims.get(), leaf, nodes_, depth_);
  } else {
    std::vector<Task> frontier{root};
    SahBins bins;
    while (frontier.size() < 4 * static_cast<std::size_t>(threads)) {
      const auto largest = std::max_element(
          frontier.begin(), frontier.end(),
          [](const Task& a, const Task& b) { return a.end - a.begin < b.end - b.begin; });
      if (largest->end - largest->begin <= kParallelBuildMin / 16) break;
      const Task task = *largest;
      frontier.erase(largest);
      expand(task, prims.get(), leaf, nodes_, frontier, bins, depth_);
    }
    std::vector<std::vector<Node>> local(frontier.size());
    std::vector<int> depths(frontier.size(), 0);
    const auto parts = static_cast<std::int64_t>(frontier.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
    for (std::int64_t i = 0; i < parts; ++i) {
      Task t = frontier[static_cast<std::size_t>(i)];
      t.node = 0;
      auto& nodes = local[static_cast<std::size_t>(i)];
      nodes.push_back({});
      build_subtree(t, prims.get(), leaf, nodes, depths[static_cast<std::size_t>(i)]);
    }
    for (std::size_t i = 0; i < frontier.size(); ++i) {
      splice_subtree(local[i], frontier[i].node, nodes_);
      local[i] = {};
      depth_ = std::max(depth_, depths[i]);
    }
  }

  std::vector<std::int32_t> face;
  gather_leaf_order(prims.get(), n, corner, tri_, face, tri_degenerate_);
  prims.reset();
  tri_face_.swap(face);
  nodes_.shrink_to_fit();
}

// ------------------------------------------------------------------ queries

namespace {

inline double box_d2(const double* lo, const double* hi, const double* p) {
  double d2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double d = std::max({lo[k] - p[k], 0.0, p[k] - hi[k]});
    d2 += d * d;
  }
  return d2;
}

}  // namespace

void ClosestPointTree::query_one(const double* p, double max_d2, ClosestPoint& out) const {
  out = ClosestPoint{};
  double best = max_d2;
  bool found = false;
  std::int32_t best_t = -1;
  double best_q[3] = {0, 0, 0}, best_b[3] = {0, 0, 0};

  struct Entry {
    std::uint32_t node;
    double d2;
  };
  // Depth is bounded by kMaxSahDepth + log2(#triangles) + 1 < 130.
  Entry stack[160];
  int sp = 0;
  const Node* nodes = nodes_.data();
  std::uint32_t cur = 0;
  {
    const double d = box_d2(nodes[0].lo, nodes[0].hi, p);
    if (!(d <= best)) return;  // also rejects NaN queries
  }
  for (;;) {
    const Node& nd = nodes[cur];
    if (nd.count > 0) {
      for (std::uint32_t i = nd.first; i < nd.first + nd.count; ++i) {
        const double* t = &tri_[9 * static_cast<std::size_t>(i)];
        double q[3], b[3];
        const double d2 =
            detail::triangle_closest(p, t, t + 3, t + 6, tri_degenerate_[i] != 0, q, b);
        if (d2 < best || (!found && d2 <= best)) {
          best = d2;
          found = true;
          best_t = static_cast<std::int32_t>(i);
          std::copy(q, q + 3, best_q);
          std::copy(b, b + 3, best_b);
        }
      }
    } else {
      std::uint32_t l = nd.first, r = nd.first + 1;
      double dl = box_d2(nodes[l].lo, nodes[l].hi, p);
      double dr = box_d2(nodes[r].lo, nodes[r].hi, p);
      if (dr < dl) {
        std::swap(l, r);
        std::swap(dl, dr);
      }
      if (dl <= best) {
        if (dr <= best) stack[sp++] = {r, dr};
        cur = l;
        continue;
      }
    }
    bool next = false;
    while (sp > 0) {
      const Entry e = stack[--sp];
      if (e.d2 <= best) {
        cur = e.node;
        next = true;
        break;
      }
    }
    if (!next) break;
  }
  if (!found) return;
  out.squared_distance = best;
  out.face = tri_face_[static_cast<std::size_t>(best_t)];
  out.point = Eigen::Vector3d(best_q[0], best_q[1], best_q[2]);
  out.barycentric = Eigen::Vector3d(best_b[0], best_b[1], best_b[2]);
}

namespace {
double checked_max_d2(double max_distance) {
  if (std::isnan(max_distance) || max_distance < 0.0)
    throw InvalidArgument("closest-point query: max_distance must be >= 0, got " +
                          std::to_string(max_distance));
  return max_distance * max_distance;
}
int thread_count(int requested) {
  if (requested < 0)
    throw InvalidArgument("closest-point query: threads must be >= 0, got " +
                          std::to_string(requested));
  return requested > 0 ? requested : omp_get_max_threads();
}
}  // namespace

ClosestPoint ClosestPointTree::closest(const Eigen::Vector3d& p, double max_distance) const {
  ClosestPoint r;
  query_one(p.data(), checked_max_d2(max_distance), r);
  return r;
}

std::vector<ClosestPoint> ClosestPointTree::closest_batch(
    const Positions& P, const ClosestPointQueryOptions& options) const {
  const double max_d2 = checked_max_d2(options.max_distance);
  const int threads = thread_count(options.threads);
  std::vector<ClosestPoint> out(static_cast<std::size_t>(P.rows()));
  const auto n = static_cast<std::int64_t>(P.rows());
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads) if (n > 2048)
  for (std::int64_t i = 0; i < n; ++i) {
    const double p[3] = {P(i, 0), P(i, 1), P(i, 2)};
    query_one(p, max_d2, out[static_cast<std::size_t>(i)]);
  }
  return out;
}

void ClosestPointTree::closest_batch(const double* points, std::size_t count, ClosestPoint* out,
                                     const ClosestPointQueryOptions& options) const {
  const double max_d2 = checked_max_d2(options.max_distance);
  const int threads = thread_count(options.threads);
  const auto n = static_cast<std::int64_t>(count);
  if (!options.coherent) {
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads) if (n > 2048)
    for (std::int64_t i = 0; i < n; ++i) query_one(points + 3 * i, max_d2, out[i]);
    return;
  }
  constexpr std::int64_t block = 256;
  const std::int64_t blocks = (n + block - 1) / block;
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads) if (n > 2048)
  for (std::int64_t b = 0; b < blocks; ++b) {
    const std::int64_t end = std::min(n, (b + 1) * block);
    for (std::int64_t i = b * block; i < end; ++i) {
      const double* p = points + 3 * i;
      double bound = max_d2;
      if (i > b * block && out[i - 1].found()) {
        // the triangle inequality, with room for rounding: the closest point
        // lies within it, so the search finds the same one
        const double* q = p - 3;
        const double step =
            std::sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                      (p[2] - q[2]) * (p[2] - q[2]));
        const double r = (std::sqrt(out[i - 1].squared_distance) + step) * (1.0 + 1e-9) + 1e-300;
        bound = std::min(max_d2, r * r);
      }
      query_one(p, bound, out[i]);
      if (!out[i].found() && bound < max_d2) query_one(p, max_d2, out[i]);
    }
  }
}

std::array<int, 3> ClosestPointTree::face_vertices(int face) const {
  if (face < 0 || static_cast<std::size_t>(face) >= face_index_count()) return {-1, -1, -1};
  const std::size_t f = static_cast<std::size_t>(face);
  return {face_vertices_[3 * f], face_vertices_[3 * f + 1], face_vertices_[3 * f + 2]};
}

Eigen::AlignedBox3d ClosestPointTree::bounds() const {
  const Node& r = nodes_.front();
  return Eigen::AlignedBox3d(Eigen::Vector3d(r.lo[0], r.lo[1], r.lo[2]),
                             Eigen::Vector3d(r.hi[0], r.hi[1], r.hi[2]));
}

}  // namespace fairmesh
