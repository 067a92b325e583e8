#include "fairmesh/geometry/features.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <numeric>
#include <string>

#include "core/parallel.hpp"
#include "fairmesh/core/error.hpp"
#include "geometry/features_internal.hpp"
#include "geometry/mesh_topology.hpp"

namespace fairmesh {

namespace {

constexpr double deg = M_PI / 180.0;

void check_faces(int n, const Triangles& F, const char* who) {
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (F(f, k) < 0 || F(f, k) >= n)
        throw InvalidArgument(std::string(who) + ": face " + std::to_string(f) +
                              " references vertex " + std::to_string(F(f, k)) + " (mesh has " +
                              std::to_string(n) + " vertices)");
}

void check_filter_options(const NormalFilterOptions& o) {
  if (o.iterations < 0) throw InvalidArgument("normal filter: iterations must be >= 0");
  if (!(o.sigma_normal > 0.0) || !std::isfinite(o.sigma_normal))
    throw InvalidArgument("normal filter: sigma_normal must be positive");
  if (!(o.sigma_spatial > 0.0) || !std::isfinite(o.sigma_spatial))
    throw InvalidArgument("normal filter: sigma_spatial must be positive");
}

using Vec3 = Eigen::Vector3d;

/// exp(x) for x <= 0 to about 1e-7 relative accuracy: the filters evaluate one
/// range kernel per ring entry and iteration (tens of millions on big scans),
/// where std::exp dominates the running time.
inline double fast_exp(double x) {
  if (x < -700.0) return 0.0;
  const double t = x * 1.4426950408889634;  // log2(e)
  const double fl = std::floor(t);
  const double f = t - fl;  // [0, 1)
  // 2^f on [0, 1): minimax polynomial of degree 6
  const double p = 1.0 + f * (0.6931471805599453 +
                              f * (0.2402265069591007 +
                                   f * (0.0555041086648216 +
                                        f * (0.0096181291076285 +
                                             f * (0.0013333558146428 + f * 0.0001540353039338)))));
  // scale by 2^fl through the exponent bits (fl >= -1010 here, so the result
  // stays a normal number or flushes towards zero harmlessly)
  const auto k = static_cast<std::int64_t>(fl);
  if (k < -1020) return 0.0;
  const std::uint64_t bits = static_cast<std::uint64_t>(k + 1023) << 52;
  double scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

/// The filter state shared by the bilateral and guided variants: rings,
/// spatial weights (area times spatial Gaussian) and edge adjacency, which
/// never change because the positions do not move while normals are filtered.
struct FilterContext {
  int faces = 0;
  std::vector<int> ring_begin, ring;  // faces sharing a vertex with each face (sorted)
  std::vector<double> spatial;        // per ring entry: area_j * exp(-|c_i - c_j|^2 / 2 sigma_s^2)
  std::vector<int> adj;               // 3 per face: face across each edge, -1 if none/non-manifold
  std::vector<Vec3> N0;               // unit face normals of the input (zero if degenerate)
  std::vector<double> area;
  /// Guided filter only, per ring entry q of patch p (face a = ring[q]): bit k
  /// set when the face o across a's edge k is in the same ring and o > a, i.e.
  /// when that edge is one of the patch's inner edges, counted once. Found
  /// once here instead of by a search in every iteration.
  std::vector<unsigned char> inner;
};

/// FilterContext::inner of every patch.
void mark_inner_edges(FilterContext& c) {
  c.inner.assign(c.ring.size(), 0);
  const int* ring = c.ring.data();
#pragma omp parallel for schedule(static) if (c.faces > detail::parallel_threshold)
  for (int p = 0; p < c.faces; ++p) {
    const int b = c.ring_begin[static_cast<std::size_t>(p)],
              e = c.ring_begin[static_cast<std::size_t>(p) + 1];
    for (int q = b; q < e; ++q) {
      const int a = ring[q];
      unsigned char bits = 0;
      for (int k = 0; k < 3; ++k) {
        const int o = c.adj[3 * static_cast<std::size_t>(a) + static_cast<std::size_t>(k)];
        if (o > a && std::binary_search(ring + b, ring + e, o)) bits |= 1u << k;
      }
      c.inner[static_cast<std::size_t>(q)] = bits;
    }
  }
}

FilterContext make_context(const Positions& V, const Triangles& F, const detail::Topology& topo,
                           const NormalFilterOptions& options) {
  const double sigma_spatial = options.sigma_spatial;
  FilterContext c;
  const int nf = static_cast<int>(F.rows());
  c.faces = nf;
  detail::face_vertex_rings(topo, F, c.ring_begin, c.ring);
  c.N0.resize(static_cast<std::size_t>(nf));
  c.area.resize(static_cast<std::size_t>(nf));
  std::vector<Vec3> C(static_cast<std::size_t>(nf));
#pragma omp parallel for schedule(static) if (nf > detail::parallel_threshold)
  for (int f = 0; f < nf; ++f) {
    const Vec3 a = V.row(F(f, 0)).transpose(), b = V.row(F(f, 1)).transpose(),
               d = V.row(F(f, 2)).transpose();
    const Vec3 n = (b - a).cross(d - a);
    const double len = n.norm();
    c.area[static_cast<std::size_t>(f)] = 0.5 * len;
    c.N0[static_cast<std::size_t>(f)] =
        len > 0.0 && std::isfinite(len) ? Vec3(n / len) : Vec3::Zero();
    C[static_cast<std::size_t>(f)] = (a + b + d) / 3.0;
  }
  c.adj.assign(3 * static_cast<std::size_t>(nf), -1);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int e = topo.face_edges[3 * static_cast<std::size_t>(f) + static_cast<std::size_t>(k)];
      if (e < 0 || topo.edge_face_count(e) != 2) continue;
      const int b = topo.edge_face_begin[static_cast<std::size_t>(e)];
      const int f0 = topo.edge_faces[static_cast<std::size_t>(b)],
                f1 = topo.edge_faces[static_cast<std::size_t>(b) + 1];
      c.adj[3 * static_cast<std::size_t>(f) + static_cast<std::size_t>(k)] = f0 == f ? f1 : f0;
    }
  // spatial scale: mean distance between the centroids of edge-adjacent faces
  double sum = 0.0;
  std::size_t count = 0;
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int g = c.adj[3 * static_cast<std::size_t>(f) + static_cast<std::size_t>(k)];
      if (g > f) {
        sum += (C[static_cast<std::size_t>(f)] - C[static_cast<std::size_t>(g)]).norm();
        ++count;
      }
    }
  const double scale = count && sum > 0 ? sum / static_cast<double>(count) : 1.0;
  const double s = sigma_spatial * scale;
  const double inv = 1.0 / (2.0 * s * s);
  c.spatial.resize(c.ring.size());
#pragma omp parallel for schedule(static) if (nf > detail::parallel_threshold)
  for (int i = 0; i < nf; ++i)
    for (int q = c.ring_begin[static_cast<std::size_t>(i)];
         q < c.ring_begin[static_cast<std::size_t>(i) + 1]; ++q) {
      const auto j = static_cast<std::size_t>(c.ring[static_cast<std::size_t>(q)]);
      c.spatial[static_cast<std::size_t>(q)] =
          c.area[j] * fast_exp(-(C[static_cast<std::size_t>(i)] - C[j]).squaredNorm() * inv);
    }
  if (options.method == NormalFilterMethod::guided && options.iterations > 0) mark_inner_edges(c);
  return c;
}

/// Guidance normals (Zhang et al. 2015): for every face, the area-weighted mean
/// normal of the most consistent patch containing it. Patches are the face
/// rings (the patches containing face i are the rings of the faces in i's
/// ring); consistency H = D * R with D the largest normal difference inside
/// the patch and R = max_e phi(e) / (eps + sum_e phi(e)) over its inner edges,
/// phi(e) = |n_a - n_b|.
void guidance_normals(const FilterContext& c, const std::vector<Vec3>& N, std::vector<double>& H,
                      std::vector<Vec3>& mean, std::vector<Vec3>& G) {
  const int nf = c.faces;
#pragma omp parallel for schedule(static) if (nf > detail::parallel_threshold)
  for (int p = 0; p < nf; ++p) {
    const int b = c.ring_begin[static_cast<std::size_t>(p)],
              e = c.ring_begin[static_cast<std::size_t>(p) + 1];
    const int* ring = c.ring.data();
    Vec3 m = Vec3::Zero();
    for (int q = b; q < e; ++q) {
      const auto j = static_cast<std::size_t>(ring[q]);
      m += c.area[j] * N[j];
    }
    const double len = m.norm();
    mean[static_cast<std::size_t>(p)] = len > 0 ? Vec3(m / len) : Vec3::Zero();
    // D: the spread of the patch's normals. Zhang et al. use the largest
    // pairwise difference; the largest difference to the mean normal is within
    // a factor of two of it, ranks patches the same way in practice and costs
    // O(k) instead of O(k^2).
    const Vec3 mu = mean[static_cast<std::size_t>(p)];
    double D = 0.0;
    for (int q = b; q < e; ++q)
      D = std::max(D, (N[static_cast<std::size_t>(ring[q])] - mu).squaredNorm());
    D = std::sqrt(D);
    double phi_max = 0.0, phi_sum = 0.0;
    for (int q = b; q < e; ++q) {
      const unsigned bits = c.inner[static_cast<std::size_t>(q)];
      if (!bits) continue;
      const int a = ring[q];
      for (int k = 0; k < 3; ++k) {
        if (!(bits & (1u << k))) continue;  // not an inner edge, or counted from its other face
        const int o = c.adj[3 * static_cast<std::size_t>(a) + static_cast<std::size_t>(k)];
        const double phi = (N[static_cast<std::size_t>(a)] - N[static_cast<std::size_t>(o)]).norm();
        phi_max = std::max(phi_max, phi);
        phi_sum += phi;
      }
    }
    H[static_cast<std::size_t>(p)] = D * phi_max / (1e-9 + phi_sum);
  }
#pragma omp parallel for schedule(static) if (nf > detail::parallel_threshold)
  for (int i = 0; i < nf; ++i) {
    int best = i;
    double best_h = H[static_cast<std::size_t>(i)];
    for (int q = c.ring_begin[static_cast<std::size_t>(i)];
         q < c.ring_begin[static_cast<std::size_t>(i) + 1]; ++q) {
      const int p = c.ring[static_cast<std::size_t>(q)];
      if (H[static_cast<std::size_t>(p)] < best_h) {
        best_h = H[static_cast<std::size_t>(p)];
        best = p;
      }
    }
    G[static_cast<std::size_t>(i)] = mean[static_cast<std::size_t>(best)];
  }
}

/// Runs the filter; `checkpoint(iteration, N)` is called after each iteration
/// and stops the filter early by returning false.
std::vector<Vec3> run_filter(
    const FilterContext& c, const NormalFilterOptions& o,
    const std::function<bool(int, const std::vector<Vec3>&)>& checkpoint = {}) {
  std::vector<Vec3> N = c.N0, next(N.size()), G, mean;
  std::vector<double> H;
  const bool guided = o.method == NormalFilterMethod::guided;
  if (guided) {
    G.resize(N.size());
    mean.resize(N.size());
    H.resize(N.size());
  }
  const int nf = c.faces;
  const double inv_r = 1.0 / (2.0 * o.sigma_normal * o.sigma_normal);
  for (int it = 0; it < o.iterations; ++it) {
    if (guided) guidance_normals(c, N, H, mean, G);
    const std::vector<Vec3>& guide = guided ? G : N;
#pragma omp parallel for schedule(static) if (nf > detail::parallel_threshold)
    for (int i = 0; i < nf; ++i) {
      Vec3 s = Vec3::Zero();
      const Vec3& gi = guide[static_cast<std::size_t>(i)];
      for (int q = c.ring_begin[static_cast<std::size_t>(i)];
           q < c.ring_begin[static_cast<std::size_t>(i) + 1]; ++q) {
        const auto j = static_cast<std::size_t>(c.ring[static_cast<std::size_t>(q)]);
        s += (c.spatial[static_cast<std::size_t>(q)] *
              fast_exp(-(gi - guide[j]).squaredNorm() * inv_r)) *
             N[j];
      }
      const double len = s.norm();
      next[static_cast<std::size_t>(i)] = len > 0 ? Vec3(s / len) : N[static_cast<std::size_t>(i)];
    }
    N.swap(next);
    if (checkpoint && !checkpoint(it + 1, N)) break;
  }
  return N;
}

Positions to_positions(const std::vector<Vec3>& N) {
  Positions P(static_cast<Eigen::Index>(N.size()), 3);
  for (std::size_t i = 0; i < N.size(); ++i) P.row(static_cast<Eigen::Index>(i)) = N[i].transpose();
  return P;
}

}  // namespace

Positions filter_face_normals(const Positions& V, const Triangles& F,
                              const NormalFilterOptions& options) {
  check_filter_options(options);
  const int n = static_cast<int>(V.rows());
  check_faces(n, F, "filter_face_normals");
  const detail::Topology topo = detail::build_topology(n, F);
  const FilterContext c = make_context(V, F, topo, options);
  return to_positions(run_filter(c, options));
}

namespace {

/// Orientation of each edge's second face relative to its first: +1 when the
/// two faces traverse the edge in opposite directions (consistent winding), -1
/// otherwise; 0 for edges without exactly two faces.
std::vector<signed char> edge_orientation(const detail::Topology& topo, const Triangles& F) {
  std::vector<signed char> sign(topo.edges.size(), 0);
  for (std::size_t e = 0; e < topo.edges.size(); ++e) {
    if (topo.edge_face_count(static_cast<int>(e)) != 2) continue;
    const int b = topo.edge_face_begin[e];
    const int f0 = topo.edge_faces[static_cast<std::size_t>(b)],
              f1 = topo.edge_faces[static_cast<std::size_t>(b) + 1];
    // Plain ints, not a structured binding: clang before 16 cannot capture one.
    const int u = topo.edges[e][0], v = topo.edges[e][1];
    auto forward = [&](int f) {  // does f traverse u -> v?
      for (int k = 0; k < 3; ++k)
        if (F(f, k) == u && F(f, (k + 1) % 3) == v) return true;
      return false;
    };
    sign[e] = forward(f0) == forward(f1) ? -1 : 1;
  }
  return sign;
}

/// Dihedral angle (radians) between the normals of the two faces of each edge
/// (0 for boundary and non-manifold edges).
template <class NormalAt>
std::vector<double> edge_angles(const detail::Topology& topo, const std::vector<signed char>& sign,
                                NormalAt&& normal) {
  const auto ne = static_cast<std::ptrdiff_t>(topo.edges.size());
  std::vector<double> angle(static_cast<std::size_t>(ne), 0.0);
#pragma omp parallel for schedule(static) if (ne > detail::parallel_threshold)
  for (std::ptrdiff_t e = 0; e < ne; ++e) {
    const auto ue = static_cast<std::size_t>(e);
    if (sign[ue] == 0) continue;
    const int b = topo.edge_face_begin[ue];
    const Vec3 n0 = normal(topo.edge_faces[static_cast<std::size_t>(b)]);
    const Vec3 n1 = normal(topo.edge_faces[static_cast<std::size_t>(b) + 1]);
    angle[ue] = std::acos(std::clamp(sign[ue] * n0.dot(n1), -1.0, 1.0));
  }
  return angle;
}

/// Share of "bent" edges (dihedral in [feature_angle / 4, feature_angle / 2))
/// relative to crease-like edges (>= feature_angle). Piecewise-smooth (CAD)
/// surfaces have a gap between flat and sharp; organic ones do not.
double intermediate_ratio(const std::vector<double>& angle, double feature_angle) {
  std::size_t strong = 0, middle = 0;
  for (double a : angle) {
    if (a >= feature_angle)
      ++strong;
    else if (a >= 0.25 * feature_angle && a < 0.5 * feature_angle)
      ++middle;
  }
  if (strong == 0) return middle ? std::numeric_limits<double>::infinity() : 0.0;
  return static_cast<double>(middle) / static_cast<double>(strong);
}

/// Vertex -> incident edges (CSR over topo.edges).
struct Incidence {
  std::vector<int> begin, inc;
  Incidence(int n, const std::vector<std::array<int, 2>>& edges)
      : begin(static_cast<std::size_t>(n) + 1, 0) {
    for (const auto& e : edges) {
      ++begin[static_cast<std::size_t>(e[0]) + 1];
      ++begin[static_cast<std::size_t>(e[1]) + 1];
    }
    std::partial_sum(begin.begin(), begin.end(), begin.begin());
    inc.resize(static_cast<std::size_t>(begin.back()));
    std::vector<int> fill(begin.begin(), begin.end() - 1);
    for (std::size_t e = 0; e < edges.size(); ++e) {
      inc[static_cast<std::size_t>(fill[static_cast<std::size_t>(edges[e][0])]++)] =
          static_cast<int>(e);
      inc[static_cast<std::size_t>(fill[static_cast<std::size_t>(edges[e][1])]++)] =
          static_cast<int>(e);
    }
  }
  [[nodiscard]] const int* first(int v) const {
    return inc.data() + begin[static_cast<std::size_t>(v)];
  }
  [[nodiscard]] const int* last(int v) const {
    return inc.data() + begin[static_cast<std::size_t>(v) + 1];
  }
};

struct Chain {
  std::vector<int> edges;
  int ends[2] = {-1, -1};
  bool loop = false;
};

std::vector<int> crease_degrees(int n, const std::vector<std::array<int, 2>>& edges,
                                const std::vector<char>& crease) {
  std::vector<int> degree(static_cast<std::size_t>(n), 0);
  for (std::size_t e = 0; e < edges.size(); ++e)
    if (crease[e]) {
      ++degree[static_cast<std::size_t>(edges[e][0])];
      ++degree[static_cast<std::size_t>(edges[e][1])];
    }
  return degree;
}

/// Maximal crease paths through vertices of crease degree 2.
std::vector<Chain> extract_chains(const std::vector<std::array<int, 2>>& edges,
                                  const Incidence& inc, const std::vector<char>& crease,
                                  const std::vector<int>& degree) {
  std::vector<Chain> chains;
  std::vector<char> visited(edges.size(), 0);
  auto other_crease_edge = [&](int v, int e) {
    for (const int* q = inc.first(v); q != inc.last(v); ++q)
      if (*q != e && crease[static_cast<std::size_t>(*q)]) return *q;
    return -1;
  };
  for (std::size_t e0 = 0; e0 < edges.size(); ++e0) {
    if (!crease[e0] || visited[e0]) continue;
    Chain c;
    c.edges.push_back(static_cast<int>(e0));
    visited[e0] = 1;
    for (int side = 0; side < 2 && !c.loop; ++side) {
      int e = static_cast<int>(e0);
      int v = edges[e0][static_cast<std::size_t>(side)];
      while (true) {
        if (degree[static_cast<std::size_t>(v)] != 2) {
          c.ends[side] = v;
          break;
        }
        const int g = other_crease_edge(v, e);
        if (g < 0 || visited[static_cast<std::size_t>(g)]) {
          c.loop = g >= 0;  // came back to the start: closed loop
          c.ends[side] = v;
          break;
        }
        visited[static_cast<std::size_t>(g)] = 1;
        c.edges.push_back(g);
        const auto& ge = edges[static_cast<std::size_t>(g)];
        v = ge[0] == v ? ge[1] : ge[0];
        e = g;
      }
    }
    chains.push_back(std::move(c));
  }
  return chains;
}

/// Removes short crease fragments (repeatedly: removing a spur merges chains);
/// returns the number of chains left.
int clean_up(int n, const std::vector<std::array<int, 2>>& edges, const Incidence& inc,
             std::vector<char>& crease, int min_chain_edges, std::size_t& removed) {
  int count = 0;
  for (int pass = 0; pass < 64; ++pass) {
    const std::vector<int> degree = crease_degrees(n, edges, crease);
    const std::vector<Chain> chains = extract_chains(edges, inc, crease, degree);
    bool changed = false;
    count = 0;
    for (const Chain& c : chains) {
      const bool bridge = !c.loop && c.ends[0] >= 0 && c.ends[1] >= 0 &&
                          degree[static_cast<std::size_t>(c.ends[0])] >= 3 &&
                          degree[static_cast<std::size_t>(c.ends[1])] >= 3;
      if (static_cast<int>(c.edges.size()) < min_chain_edges && !bridge) {
        for (int g : c.edges) crease[static_cast<std::size_t>(g)] = 0;
        removed += c.edges.size();
        changed = true;
      } else {
        ++count;
      }
    }
    if (!changed) break;
  }
  return count;
}

}  // namespace

namespace {

void check_feature_options(const FeatureOptions& options) {
  if (!(options.feature_angle > 0.0 && options.feature_angle < 180.0))
    throw InvalidArgument("features: feature_angle must be in (0, 180) degrees");
  if (!(options.weak_ratio > 0.0 && options.weak_ratio <= 1.0))
    throw InvalidArgument("features: weak_ratio must be in (0, 1]");
  if (options.min_chain_edges < 1) throw InvalidArgument("features: min_chain_edges must be >= 1");
  if (!(options.corner_angle > 0.0 && options.corner_angle < 180.0))
    throw InvalidArgument("features: corner_angle must be in (0, 180) degrees");
  if (!(options.max_intermediate_ratio >= 0.0) || !std::isfinite(options.max_intermediate_ratio))
    throw InvalidArgument("features: max_intermediate_ratio must be >= 0");
  if (options.filter_normals) check_filter_options(options.normal_filter);
}

/// Runs the normal filter with the organic early exit: half-way through, the
/// ratio only decreases further; if it is already twice the limit the surface
/// is organic and the rest of the filter is skipped. Returns the normals and
/// sets `ratio` (of the final or the half-way normals) and `iterations`.
std::vector<Vec3> filter_with_test(const Positions& V, const Triangles& F,
                                   const detail::Topology& topo,
                                   const std::vector<signed char>& sign,
                                   const FeatureOptions& options, double& ratio, int& iterations,
                                   bool& stopped) {
  const FilterContext c = make_context(V, F, topo, options.normal_filter);
  const double strong = options.feature_angle * deg;
  const int half = options.normal_filter.iterations / 2;
  stopped = false;
  auto checkpoint = [&](int it, const std::vector<Vec3>& N) {
    if (options.max_intermediate_ratio <= 0 || half < 4 || it != half) return true;
    const double r = intermediate_ratio(
        edge_angles(topo, sign, [&](int f) { return N[static_cast<std::size_t>(f)]; }), strong);
    stopped = r > 2.0 * options.max_intermediate_ratio;
    if (stopped) ratio = r;
    return !stopped;
  };
  std::vector<Vec3> N = run_filter(c, options.normal_filter, checkpoint);
  iterations = stopped ? half : options.normal_filter.iterations;
  if (!stopped)
    ratio = intermediate_ratio(
        edge_angles(topo, sign, [&](int f) { return N[static_cast<std::size_t>(f)]; }), strong);
  return N;
}

/// The organic test on sampled patches of a big mesh: `regions` breadth-first
/// patches of up to `region_faces` faces around evenly spaced seed faces,
/// filtered as one sub-mesh. Returns the intermediate ratio of the sample.
double sampled_ratio(const Positions& V, const Triangles& F, const detail::Topology& topo,
                     const FeatureOptions& options, int regions, int region_faces) {
  const int nf = static_cast<int>(F.rows());
  std::vector<char> in(static_cast<std::size_t>(nf), 0);
  std::vector<int> faces, queue;
  for (int r = 0; r < regions; ++r) {
    const int seed = static_cast<int>((2LL * r + 1) * nf / (2LL * regions));
    if (in[static_cast<std::size_t>(seed)]) continue;
    queue.assign(1, seed);
    in[static_cast<std::size_t>(seed)] = 1;
    std::size_t head = 0;
    int count = 0;
    while (head < queue.size() && count < region_faces) {
      const int f = queue[head++];
      faces.push_back(f);
      ++count;
      for (int k = 0; k < 3; ++k) {
        const int e =
            topo.face_edges[3 * static_cast<std::size_t>(f) + static_cast<std::size_t>(k)];
        if (e < 0) continue;
        for (int q = topo.edge_face_begin[static_cast<std::size_t>(e)];
             q < topo.edge_face_begin[static_cast<std::size_t>(e) + 1]; ++q) {
          const int g = topo.edge_faces[static_cast<std::size_t>(q)];
          if (!in[static_cast<std::size_t>(g)]) {
            in[static_cast<std::size_t>(g)] = 1;
            queue.push_back(g);
          }
        }
      }
    }
    for (std::size_t q = head; q < queue.size(); ++q) in[static_cast<std::size_t>(queue[q])] = 0;
  }
  std::sort(faces.begin(), faces.end());
  std::vector<int> vmap(static_cast<std::size_t>(V.rows()), -1);
  int nv = 0;
  Triangles Fs(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t i = 0; i < faces.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      int& m = vmap[static_cast<std::size_t>(F(faces[i], k))];
      if (m < 0) m = nv++;
      Fs(static_cast<Eigen::Index>(i), k) = m;
    }
  Positions Vs(nv, 3);
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    if (vmap[static_cast<std::size_t>(v)] >= 0)
      Vs.row(vmap[static_cast<std::size_t>(v)]) = V.row(v);
  const detail::Topology ts = detail::build_topology(nv, Fs);
  const std::vector<signed char> sign = edge_orientation(ts, Fs);
  double ratio = 0.0;
  int iterations = 0;
  bool stopped = false;
  filter_with_test(Vs, Fs, ts, sign, options, ratio, iterations, stopped);
  return ratio;
}

/// The organic test on sampled patches (features_internal.hpp): true (and
/// `out` marked organic) when the sample decides that the mesh is organic.
/// From organic_sample_min_faces on, the sample's final ratio decides as the
/// full test would; below it (patches of fewer faces, the sample half the
/// mesh), only the half-way early exit does (ratio above twice the limit
/// after half the iterations): a sample not clearly organic leaves the
/// decision to the full test, so CAD meshes pay a quarter of a filter more
/// instead of a half.
bool sampled_test_organic(const Positions& V, const Triangles& F, const detail::Topology& topo,
                          const FeatureOptions& options, Features& out) {
  const int patch_faces = detail::organic_sample_patch_faces(F.rows());
  if (!options.filter_normals || !(options.max_intermediate_ratio > 0) || patch_faces == 0)
    return false;
  const bool mid = F.rows() <= detail::organic_sample_min_faces;
  FeatureOptions sample = options;
  double limit = options.max_intermediate_ratio;
  if (mid) {
    if (options.normal_filter.iterations / 2 < 4) return false;  // no half-way exit
    sample.normal_filter.iterations = options.normal_filter.iterations / 2;
    sample.max_intermediate_ratio = 0.0;  // no early exit inside the half filter
    limit *= 2.0;
  }
  const double ratio =
      sampled_ratio(V, F, topo, sample, detail::organic_sample_regions, patch_faces);
  if (!(ratio > limit)) return false;
  out.intermediate_ratio = ratio;
  out.organic = true;
  out.organic_test_sampled = true;
  return true;
}

}  // namespace

namespace detail {

Features detect_features(const Positions& V, const Triangles& F, const Topology& topo,
                         const FeatureOptions& options, bool sampled_test) {
  check_feature_options(options);
  const int n = static_cast<int>(V.rows());
  Features out;
  const double strong = options.feature_angle * deg;
  const double weak = options.feature_angle * options.weak_ratio * deg;
  // Big meshes: the organic test on sampled patches first, so that organic
  // scans do not pay for filtering every face.
  if (sampled_test && sampled_test_organic(V, F, topo, options, out)) return out;
  const std::vector<signed char> sign = edge_orientation(topo, F);
  std::vector<double> angle;
  if (options.filter_normals) {
    bool stopped = false;
    const std::vector<Vec3> N = filter_with_test(V, F, topo, sign, options, out.intermediate_ratio,
                                                 out.filter_iterations, stopped);
    out.filtered_normals = to_positions(N);
    if (stopped) {
      out.organic = true;
      return out;
    }
    angle = edge_angles(topo, sign, [&](int f) { return N[static_cast<std::size_t>(f)]; });
  } else {
    Positions N;
    Eigen::VectorXd area;
    detail::face_normals_areas(V, F, N, area);
    angle = edge_angles(topo, sign, [&](int f) { return Vec3(N.row(f).transpose()); });
    out.intermediate_ratio = intermediate_ratio(angle, strong);
  }
  if (options.max_intermediate_ratio > 0 &&
      out.intermediate_ratio > options.max_intermediate_ratio) {
    out.organic = true;
    return out;
  }
  const std::size_t ne = topo.edges.size();

  // Hysteresis: flood from seed edges through shared vertices along weak edges.
  const Incidence inc(n, topo.edges);
  std::vector<char> crease(ne, 0);
  std::vector<int> stack;
  for (std::size_t e = 0; e < ne; ++e)
    if (angle[e] >= strong) {
      crease[e] = 1;
      stack.push_back(static_cast<int>(e));
      ++out.seed_edges;
    }
  while (!stack.empty()) {
    const int e = stack.back();
    stack.pop_back();
    for (int v : topo.edges[static_cast<std::size_t>(e)])
      for (const int* q = inc.first(v); q != inc.last(v); ++q) {
        const auto g = static_cast<std::size_t>(*q);
        if (!crease[g] && angle[g] >= weak) {
          crease[g] = 1;
          stack.push_back(*q);
        }
      }
  }

  clean_up(n, topo.edges, inc, crease, options.min_chain_edges, out.removed_edges);
  out.chains = clean_up(n, topo.edges, inc, crease, options.min_chain_edges, out.removed_edges);

  std::vector<int> degree(static_cast<std::size_t>(n), 0);
  for (std::size_t e = 0; e < ne; ++e)
    if (crease[e]) {
      out.crease_edges.push_back(topo.edges[e]);
      ++degree[static_cast<std::size_t>(topo.edges[e][0])];
      ++degree[static_cast<std::size_t>(topo.edges[e][1])];
    }
  // Corners: degree >= 3, or a turn sharper than corner_angle measured over up
  // to three edges on each side (single noisy edges make the turn unreliable).
  const double cos_turn = std::cos(options.corner_angle * deg);
  auto step = [&](int v, int e) {  // next crease edge from v other than e, or -1
    if (degree[static_cast<std::size_t>(v)] != 2) return -1;
    for (const int* q = inc.first(v); q != inc.last(v); ++q)
      if (*q != e && crease[static_cast<std::size_t>(*q)]) return *q;
    return -1;
  };
  for (int v = 0; v < n; ++v) {
    const int d = degree[static_cast<std::size_t>(v)];
    if (d == 0) continue;
    out.crease_vertices.push_back(v);
    if (d >= 3) {
      out.corners.push_back(v);
      continue;
    }
    if (d != 2) continue;
    int e2[2], k = 0;
    for (const int* q = inc.first(v); q != inc.last(v); ++q)
      if (crease[static_cast<std::size_t>(*q)]) e2[k++] = *q;
    Eigen::RowVector3d dir[2];
    for (int s = 0; s < 2; ++s) {
      int e = e2[s];
      int w = topo.edges[static_cast<std::size_t>(e)][0] == v
                  ? topo.edges[static_cast<std::size_t>(e)][1]
                  : topo.edges[static_cast<std::size_t>(e)][0];
      for (int hop = 1; hop < 3; ++hop) {
        const int g = step(w, e);
        if (g < 0) break;
        const int x = topo.edges[static_cast<std::size_t>(g)][0] == w
                          ? topo.edges[static_cast<std::size_t>(g)][1]
                          : topo.edges[static_cast<std::size_t>(g)][0];
        if (x == v) break;  // tiny loop
        e = g;
        w = x;
      }
      dir[s] = V.row(w) - V.row(v);
    }
    const double l0 = dir[0].norm(), l1 = dir[1].norm();
    if (l0 <= 0 || l1 <= 0) continue;
    // straight crease: the two directions are opposite (cosine -1)
    const double c = -dir[0].dot(dir[1]) / (l0 * l1);
    if (c < cos_turn) out.corners.push_back(v);
  }
  return out;
}

}  // namespace detail

Features detect_features(const Positions& V, const Triangles& F, const FeatureOptions& options) {
  check_feature_options(options);
  const int n = static_cast<int>(V.rows());
  check_faces(n, F, "detect_features");
  return detail::detect_features(V, F, detail::build_topology(n, F), options);
}

Features make_features(int vertex_count, const std::vector<std::array<int, 2>>& crease_edges,
                       const std::vector<int>& corners) {
  Features out;
  std::vector<int> degree(static_cast<std::size_t>(std::max(vertex_count, 0)), 0);
  for (auto e : crease_edges) {
    if (e[0] < 0 || e[1] < 0 || e[0] >= vertex_count || e[1] >= vertex_count || e[0] == e[1])
      throw InvalidArgument("features: crease edge (" + std::to_string(e[0]) + ", " +
                            std::to_string(e[1]) + ") is out of range or degenerate (mesh has " +
                            std::to_string(vertex_count) + " vertices)");
    if (e[0] > e[1]) std::swap(e[0], e[1]);
    out.crease_edges.push_back(e);
  }
  std::sort(out.crease_edges.begin(), out.crease_edges.end());
  out.crease_edges.erase(std::unique(out.crease_edges.begin(), out.crease_edges.end()),
                         out.crease_edges.end());
  for (const auto& e : out.crease_edges) {
    ++degree[static_cast<std::size_t>(e[0])];
    ++degree[static_cast<std::size_t>(e[1])];
  }
  for (int v : corners)
    if (v < 0 || v >= vertex_count)
      throw InvalidArgument("features: corner vertex " + std::to_string(v) +
                            " is out of range (mesh has " + std::to_string(vertex_count) +
                            " vertices)");
  out.corners = corners;
  for (int v = 0; v < vertex_count; ++v) {
    if (degree[static_cast<std::size_t>(v)] >= 3) out.corners.push_back(v);
    if (degree[static_cast<std::size_t>(v)] > 0) out.crease_vertices.push_back(v);
  }
  std::sort(out.corners.begin(), out.corners.end());
  out.corners.erase(std::unique(out.corners.begin(), out.corners.end()), out.corners.end());
  out.seed_edges = out.crease_edges.size();
  return out;
}

}  // namespace fairmesh
