// Two-sided surface distances (metrics.hpp): the samples of one surface
// (face centroids, vertices, edge midpoints, area-uniform random points)
// measured against a closest-point tree of the other.
//
// The samples are generated on demand from a compact copy of the sampled
// surface (used vertices, face corners, distinct edges) instead of being
// stored: for the Stanford dragon's 3.5M samples the stored points, the
// copied face corners and their growth took about 250 MB, more than the
// simplified mesh and its input together.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "fairmesh/core/error.hpp"
#include "fairmesh/core/random.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "geometry/metrics_internal.hpp"

namespace fairmesh {

using detail::point;
using Vec = Eigen::Vector3d;

namespace {

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

// The samples of a surface, in order: face centroids, vertices, edge midpoints
// (as asked), then the random ones. Positions are held once, compactly.
class SamplingFrame {
 public:
  /// Vertex `v` (of the caller's numbering, below `vertex_count`) is sampled.
  void use_vertex(std::size_t v) { compact_[v] = 0; }
  void reset(std::size_t vertex_count) { compact_.assign(vertex_count, kNone); }
  /// After the faces: numbers the used vertices (in the caller's order) and
  /// stores their positions; `at(v)` gives vertex v's position.
  template <class At>
  void store_vertices(At at, bool samples) {
    std::uint32_t next = 0;
    for (std::size_t v = 0; v < compact_.size(); ++v) {
      if (compact_[v] == kNone) continue;
      compact_[v] = next++;
      const Vec p = at(v);
      xyz_.insert(xyz_.end(), {p.x(), p.y(), p.z()});
    }
    vertex_samples_ = samples ? next : 0;
  }
  /// A face (caller's vertex numbers) for the random samples, and a centroid sample.
  void add_face(const int* c) { raw_corners_.insert(raw_corners_.end(), {c[0], c[1], c[2]}); }
  /// An edge midpoint sample (caller's vertex numbers).
  void add_edge(int a, int b) { raw_edges_.insert(raw_edges_.end(), {a, b}); }
  /// After store_vertices: corners and edges to compact numbers, face areas.
  void finish(bool centroids) {
    corners_.resize(raw_corners_.size());
    for (std::size_t k = 0; k < corners_.size(); ++k)
      corners_[k] = compact_[static_cast<std::size_t>(raw_corners_[k])];
    edges_.resize(raw_edges_.size());
    for (std::size_t k = 0; k < edges_.size(); ++k)
      edges_[k] = compact_[static_cast<std::size_t>(raw_edges_[k])];
    raw_corners_ = {};
    raw_edges_ = {};
    compact_ = {};
    centroids_ = centroids ? faces() : 0;
    cumulative_.reserve(faces());
    for (std::size_t f = 0; f < faces(); ++f)
      cumulative_.push_back((cumulative_.empty() ? 0.0 : cumulative_.back()) +
                            triangle_area(vertex(corners_[3 * f]), vertex(corners_[3 * f + 1]),
                                          vertex(corners_[3 * f + 2])));
  }

  [[nodiscard]] std::size_t faces() const { return corners_.size() / 3; }
  [[nodiscard]] double total_area() const { return cumulative_.empty() ? 0.0 : cumulative_.back(); }
  [[nodiscard]] std::size_t vertex_begin() const { return centroids_; }
  [[nodiscard]] std::size_t vertex_end() const { return centroids_ + vertex_samples_; }
  [[nodiscard]] std::size_t deterministic() const { return vertex_end() + edges_.size() / 2; }
  [[nodiscard]] std::size_t size() const { return deterministic() + random_face_.size(); }
  [[nodiscard]] std::uint32_t random_face(std::size_t r) const { return random_face_[r]; }

  /// Sample i's position.
  [[nodiscard]] Vec sample(std::size_t i) const {
    if (i < centroids_) {
      const Vec a = vertex(corners_[3 * i]), b = vertex(corners_[3 * i + 1]),
                c = vertex(corners_[3 * i + 2]);
      return (a + b + c) / 3.0;
    }
    if (i < vertex_end()) return vertex(static_cast<std::uint32_t>(i - centroids_));
    if (i < deterministic()) {
      const std::size_t e = 2 * (i - vertex_end());
      return 0.5 * (vertex(edges_[e]) + vertex(edges_[e + 1]));
    }
    const std::size_t r = 3 * (i - deterministic());
    return {random_[r], random_[r + 1], random_[r + 2]};
  }

  /// Upper bound of the distance of deterministic sample i from the distances
  /// of the vertex samples (vd2, squared, from vertex_begin on) it lies
  /// between: d(p) <= d(v) + |p - v|. +inf for the vertices themselves.
  [[nodiscard]] double vertex_bound(std::size_t i, const std::vector<double>& vd2) const {
    const std::uint32_t* ends = nullptr;
    int n = 0;
    if (i < centroids_) {
      ends = &corners_[3 * i];
      n = 3;
    } else if (i >= vertex_end() && i < deterministic()) {
      ends = &edges_[2 * (i - vertex_end())];
      n = 2;
    }
    double bound = std::numeric_limits<double>::infinity();
    const Vec p = sample(i);
    for (int k = 0; k < n; ++k)
      bound = std::min(bound, std::sqrt(vd2[ends[k]]) + (p - vertex(ends[k])).norm());
    return bound;
  }

  /// Appends `count` area-uniform samples of the faces.
  void add_random(std::size_t count, std::uint64_t seed, std::uint64_t stream) {
    const double total = total_area();
    Random rng(seed, stream);
    random_.reserve(3 * count);
    random_face_.reserve(count);
    for (std::size_t i = 0; i < count; ++i) {
      const double u = rng.uniform() * total;
      auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), u);
      if (it == cumulative_.end()) --it;
      const auto f = static_cast<std::size_t>(it - cumulative_.begin());
      const Vec a = vertex(corners_[3 * f]), b = vertex(corners_[3 * f + 1]),
                c = vertex(corners_[3 * f + 2]);
      const double r1 = std::sqrt(rng.uniform()), r2 = rng.uniform();
      const Vec p = (1.0 - r1) * a + (r1 * (1.0 - r2)) * b + (r1 * r2) * c;
      random_.insert(random_.end(), {p.x(), p.y(), p.z()});
      random_face_.push_back(static_cast<std::uint32_t>(f));
    }
    cumulative_ = {};
  }

 private:
  [[nodiscard]] Vec vertex(std::uint32_t v) const {
    const double* p = &xyz_[3 * static_cast<std::size_t>(v)];
    return {p[0], p[1], p[2]};
  }

  std::vector<std::uint32_t> compact_;  // caller's vertex -> compact number (while building)
  std::vector<int> raw_corners_, raw_edges_;
  std::vector<double> xyz_;                 // used vertices, compact
  std::vector<std::uint32_t> corners_;      // 3 per face, compact
  std::vector<std::uint32_t> edges_;        // 2 per midpoint sample, compact
  std::vector<double> cumulative_;          // face areas, prefix sums
  std::vector<double> random_;              // 3 per random sample
  std::vector<std::uint32_t> random_face_;  // face of each random sample
  std::size_t centroids_ = 0, vertex_samples_ = 0;
};

// The samples of a TriMesh: its triangles, its vertices that are not
// isolated, its edges.
SamplingFrame deterministic_samples(const TriMesh& from, const DistanceOptions& options) {
  SamplingFrame s;
  s.reset(from.n_vertices());
  for (const auto fh : from.faces()) {
    int idx[3], k = 0;
    for (const auto vh : from.fv_range(fh)) {
      if (k < 3) idx[k] = vh.idx();
      ++k;
    }
    if (k == 3) s.add_face(idx);  // triangles only
  }
  for (const auto vh : from.vertices())
    if (!from.is_isolated(vh)) s.use_vertex(static_cast<std::size_t>(vh.idx()));
  if (options.edge_midpoints)
    for (const auto eh : from.edges()) {
      const auto h = from.halfedge_handle(eh, 0);
      s.add_edge(from.from_vertex_handle(h).idx(), from.to_vertex_handle(h).idx());
    }
  s.store_vertices(
      [&from](std::size_t v) { return point(from, TriMesh::VertexHandle(static_cast<int>(v))); },
      options.vertices);
  s.finish(options.face_centroids);
  if (s.faces() == 0) throw InvalidArgument("surface distance: a mesh has no faces");
  return s;
}

// The same samples of the surface (V, F): faces in row order (those with
// repeated corners skipped), the vertices they use, their distinct edges.
SamplingFrame deterministic_samples(const Positions& V, const Triangles& F,
                                    const DistanceOptions& options) {
  SamplingFrame s;
  s.reset(static_cast<std::size_t>(V.rows()));
  std::vector<std::uint64_t> edges;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int i[3] = {F(f, 0), F(f, 1), F(f, 2)};
    if (i[0] == i[1] || i[1] == i[2] || i[0] == i[2]) continue;
    s.add_face(i);
    for (int k = 0; k < 3; ++k) {
      s.use_vertex(static_cast<std::size_t>(i[k]));
      const auto lo = static_cast<std::uint64_t>(std::min(i[k], i[(k + 1) % 3]));
      const auto hi = static_cast<std::uint64_t>(std::max(i[k], i[(k + 1) % 3]));
      if (options.edge_midpoints) edges.push_back(lo << 32 | hi);
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  for (const std::uint64_t e : edges)
    s.add_edge(static_cast<int>(e >> 32), static_cast<int>(e & 0xffffffffu));
  edges = {};
  s.store_vertices(
      [&V](std::size_t v) { return Vec(V.row(static_cast<Eigen::Index>(v)).transpose()); },
      options.vertices);
  s.finish(options.face_centroids);
  if (s.faces() == 0) throw InvalidArgument("surface distance: a mesh has no faces");
  return s;
}

// The random samples one_sided_distance() adds to the frame's.
std::size_t random_count(const SamplingFrame& frame, const DistanceOptions& options) {
  if (options.random_samples < -1)
    throw InvalidArgument("surface distance: random_samples must be >= -1");
  std::size_t random = options.random_samples < 0
                           ? std::max<std::size_t>(10000, frame.faces())
                           : static_cast<std::size_t>(options.random_samples);
  return frame.total_area() > 0.0 ? random : 0;  // all faces degenerate: nothing to sample
}

// Squared distances of samples of [begin, end) of the frame, written to
// d2[i - begin]: those `order` lists, in its order (indices relative to begin;
// all, in order, when `all`), queried coherently in chunks.
void query_samples(const SamplingFrame& frame, std::size_t begin, std::size_t end,
                   const std::vector<std::uint32_t>& order, bool all, const ClosestPointTree& to,
                   int threads, std::vector<double>& d2) {
  constexpr std::size_t chunk = 1 << 16;
  const std::size_t n = all ? end - begin : order.size();
  d2.resize(end - begin);
  std::vector<double> buffer(3 * std::min(chunk, n));
  std::vector<ClosestPoint> cp(std::min(chunk, n));
  for (std::size_t c = 0; c < n; c += chunk) {
    const std::size_t m = std::min(chunk, n - c);
    for (std::size_t j = 0; j < m; ++j) {
      const Vec p = frame.sample(begin + (all ? c + j : order[c + j]));
      std::copy_n(p.data(), 3, buffer.data() + 3 * j);
    }
    to.closest_batch(buffer.data(), m, cp.data(), {.threads = threads, .coherent = true});
    for (std::size_t j = 0; j < m; ++j) d2[all ? c + j : order[c + j]] = cp[j].squared_distance;
  }
}

// Max (and where), mean and RMS of one-sided distances fed sample by sample in
// sample order; samples before `mean_begin` (the deterministic ones, when
// random ones follow) count for the max only.
class DistanceSummary {
 public:
  DistanceSummary(std::size_t count, std::size_t mean_begin)
      : count_(count), mean_begin_(mean_begin) {}
  template <class Where>
  void add(std::size_t i, double d2, Where where) {
    if (d2 > max2_) {
      max2_ = d2;
      max_at_ = where(i);
    }
    if (i >= mean_begin_) {
      sum_ += std::sqrt(d2);
      sum2_ += d2;
    }
  }
  [[nodiscard]] OneSidedDistance result() const {
    OneSidedDistance r;
    r.samples = count_;
    r.max_at = max_at_;
    r.max = count_ > 0 ? std::sqrt(std::max(0.0, max2_)) : 0.0;
    const std::size_t mean_count = count_ - mean_begin_;
    if (mean_count > 0) {
      r.mean = sum_ / static_cast<double>(mean_count);
      r.rms = std::sqrt(sum2_ / static_cast<double>(mean_count));
    }
    return r;
  }

 private:
  std::size_t count_, mean_begin_;
  double sum_ = 0.0, sum2_ = 0.0, max2_ = -1.0;
  Vec max_at_ = Vec::Zero();
};

// The deterministic samples in order into `summary`. Where random samples carry
// the mean and RMS, the others count for the maximum only: the vertices go first,
// and a centroid or edge midpoint is not queried when the bound its vertices give
// is below their largest distance, as it cannot be the maximum then (on a fine
// input against a coarse result, nearly all of them: the Stanford dragon at 5 %,
// 2.2M of 3.5M queries). The summary is that of querying every sample.
void summarise_deterministic(const SamplingFrame& frame, bool bounded, const ClosestPointTree& to,
                             int threads, DistanceSummary& summary) {
  const auto where = [&frame](std::size_t i) { return frame.sample(i); };
  const std::size_t vb = frame.vertex_begin(), ve = frame.vertex_end();
  std::vector<double> vd2, d2;
  double vmax = -1.0;
  if (bounded) {
    query_samples(frame, vb, ve, {}, true, to, threads, vd2);
    for (const double v : vd2) vmax = std::max(vmax, std::sqrt(v));
  }
  const auto skipped = [&](std::size_t i) {
    // with room for rounding: a skipped sample is strictly below the maximum
    return bounded && frame.vertex_bound(i, vd2) * (1.0 + 1e-9) < vmax;
  };
  constexpr std::size_t chunk = 1 << 16;
  const std::size_t deterministic = frame.deterministic();
  std::vector<std::uint32_t> pick;
  std::vector<char> skip;
  for (std::size_t begin = 0; begin < deterministic; begin += chunk) {
    const std::size_t end = std::min(deterministic, begin + chunk);
    pick.clear();
    skip.assign(end - begin, 0);
    for (std::size_t i = begin; i < end; ++i) {
      const bool vertex = bounded && i >= vb && i < ve;
      skip[i - begin] = !vertex && skipped(i);
      if (!vertex && !skip[i - begin]) pick.push_back(static_cast<std::uint32_t>(i - begin));
    }
    query_samples(frame, begin, end, pick, false, to, threads, d2);
    for (std::size_t i = begin; i < end; ++i) {
      if (bounded && i >= vb && i < ve)
        summary.add(i, vd2[i - vb], where);
      else if (!skip[i - begin])
        summary.add(i, d2[i - begin], where);
    }
  }
}

// one_sided_distance(DistanceSamples) of the frame's samples, without keeping
// per-sample results; the numbers are those of querying every sample in
// order. The random samples are queried in the order of their faces (coherent:
// each query starts from its predecessor's bound) and summed in the order they
// were drawn.
OneSidedDistance summarise(SamplingFrame& frame, const ClosestPointTree& to,
                           const DistanceOptions& options, std::uint64_t stream) {
  const std::size_t deterministic = frame.deterministic();
  const std::size_t random = random_count(frame, options);
  if (random > 0) frame.add_random(random, options.seed, stream);
  const std::size_t count = frame.size();
  DistanceSummary summary(count, deterministic < count ? deterministic : 0);
  summarise_deterministic(frame, random > 0 && frame.vertex_end() > frame.vertex_begin(), to,
                          options.threads, summary);
  if (random > 0) {
    std::vector<std::uint32_t> by_face(random);
    for (std::uint32_t i = 0; i < random; ++i) by_face[i] = i;
    std::stable_sort(by_face.begin(), by_face.end(), [&frame](std::uint32_t a, std::uint32_t b) {
      return frame.random_face(a) < frame.random_face(b);
    });
    std::vector<double> d2;
    query_samples(frame, deterministic, count, by_face, false, to, options.threads, d2);
    const auto where = [&frame](std::size_t i) { return frame.sample(i); };
    for (std::size_t i = deterministic; i < count; ++i)
      summary.add(i, d2[i - deterministic], where);
  }
  return summary.result();
}

}  // namespace

std::vector<double> DistanceSamples::averaged_distances() const {
  const std::size_t begin = deterministic < size() ? deterministic : 0;
  std::vector<double> out;
  out.reserve(size() - begin);
  for (std::size_t i = begin; i < size(); ++i) out.push_back(std::sqrt(squared_distances[i]));
  return out;
}

DistanceSamples distance_samples(const TriMesh& from, const ClosestPointTree& to,
                                 const DistanceOptions& options, std::uint64_t stream) {
  if (options.random_samples < -1)
    throw InvalidArgument("surface distance: random_samples must be >= -1");
  SamplingFrame frame = deterministic_samples(from, options);
  DistanceSamples r;
  r.deterministic = frame.deterministic();
  const std::size_t random = random_count(frame, options);
  if (random > 0) frame.add_random(random, options.seed, stream);
  const std::size_t count = frame.size();
  r.points.resize(3 * count);
  for (std::size_t i = 0; i < count; ++i) {
    const Vec p = frame.sample(i);
    std::copy_n(p.data(), 3, r.points.data() + 3 * i);
  }
  std::vector<ClosestPoint> cp(count);
  to.closest_batch(r.points.data(), count, cp.data(), {.threads = options.threads});
  r.squared_distances.resize(count);
  for (std::size_t i = 0; i < count; ++i) r.squared_distances[i] = cp[i].squared_distance;
  return r;
}

OneSidedDistance one_sided_distance(const DistanceSamples& s) {
  const std::size_t count = s.size();
  DistanceSummary summary(count, s.deterministic < count ? s.deterministic : 0);
  const auto where = [&s](std::size_t i) {
    return Vec(s.points[3 * i], s.points[3 * i + 1], s.points[3 * i + 2]);
  };
  for (std::size_t i = 0; i < count; ++i) summary.add(i, s.squared_distances[i], where);
  return summary.result();
}

OneSidedDistance one_sided_distance(const TriMesh& from, const ClosestPointTree& to,
                                    const DistanceOptions& options, std::uint64_t stream) {
  if (options.random_samples < -1)
    throw InvalidArgument("surface distance: random_samples must be >= -1");
  SamplingFrame frame = deterministic_samples(from, options);
  return summarise(frame, to, options, stream);
}

OneSidedDistance one_sided_distance(const Positions& V, const Triangles& F,
                                    const ClosestPointTree& to, const DistanceOptions& options,
                                    std::uint64_t stream) {
  if (options.random_samples < -1)
    throw InvalidArgument("surface distance: random_samples must be >= -1");
  SamplingFrame frame = deterministic_samples(V, F, options);
  return summarise(frame, to, options, stream);
}

SurfaceDistance surface_distance(const OneSidedDistance& a_to_b, const OneSidedDistance& b_to_a,
                                 double diagonal) {
  SurfaceDistance r;
  r.a_to_b = a_to_b;
  r.b_to_a = b_to_a;
  r.hausdorff = std::max(r.a_to_b.max, r.b_to_a.max);
  r.mean = 0.5 * (r.a_to_b.mean + r.b_to_a.mean);
  r.rms = std::sqrt(0.5 * (r.a_to_b.rms * r.a_to_b.rms + r.b_to_a.rms * r.b_to_a.rms));
  r.diagonal = diagonal;
  if (r.diagonal > 0.0) {
    r.hausdorff_relative = r.hausdorff / r.diagonal;
    r.mean_relative = r.mean / r.diagonal;
    r.rms_relative = r.rms / r.diagonal;
  }
  return r;
}

SurfaceDistance surface_distance(const TriMesh& a, const ClosestPointTree& tree_a, const TriMesh& b,
                                 const ClosestPointTree& tree_b, const DistanceOptions& options) {
  return surface_distance(one_sided_distance(a, tree_b, options, 0),
                          one_sided_distance(b, tree_a, options, 1), bounding_box_diagonal(a));
}

SurfaceDistance surface_distance(const TriMesh& a, const TriMesh& b,
                                 const DistanceOptions& options) {
  const ClosestPointTree tree_a(a), tree_b(b);
  return surface_distance(a, tree_a, b, tree_b, options);
}

}  // namespace fairmesh
