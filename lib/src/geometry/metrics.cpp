#include "fairmesh/geometry/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "fairmesh/core/error.hpp"
#include "fairmesh/core/random.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "geometry/metrics_internal.hpp"

namespace fairmesh {

using detail::corners;
using detail::point;
using Vec = Eigen::Vector3d;

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool has_zero_edge(const Vec& a, const Vec& b, const Vec& c) {
  return a == b || b == c || c == a;
}

double corner_angle(const Vec& u, const Vec& v) {
  return std::atan2(u.cross(v).norm(), u.dot(v));
}

}  // namespace

// ------------------------------------------------------------------ triangles

double triangle_area(const Vec& a, const Vec& b, const Vec& c) {
  return 0.5 * detail::twice_area(a, b, c);
}

double triangle_min_angle(const Vec& a, const Vec& b, const Vec& c) {
  if (has_zero_edge(a, b, c)) return 0.0;
  return std::min(60.0, detail::triangle_min_angle_rad(a, b, c) * kRadToDeg);
}

double triangle_max_angle(const Vec& a, const Vec& b, const Vec& c) {
  if (has_zero_edge(a, b, c)) return 180.0;
  const double m = std::max(
      {corner_angle(b - a, c - a), corner_angle(c - b, a - b), corner_angle(a - c, b - c)});
  return std::clamp(m * kRadToDeg, 60.0, 180.0);
}

double triangle_radius_ratio(const Vec& a, const Vec& b, const Vec& c) {
  return std::clamp(detail::triangle_radius_ratio_unclamped(a, b, c), 0.0, 1.0);
}

TriangleQuality triangle_quality(const TriMesh& mesh, const QualityOptions& options) {
  if (!(options.histogram_bin_degrees > 0.0) || !std::isfinite(options.histogram_bin_degrees))
    throw InvalidArgument("triangle quality: histogram_bin_degrees must be > 0");
  TriangleQuality q;
  q.histogram_bin_degrees = options.histogram_bin_degrees;
  const auto bins =
      static_cast<std::size_t>(std::ceil(60.0 / options.histogram_bin_degrees - 1e-9));
  q.min_angle_histogram.assign(std::max<std::size_t>(1, bins), 0);
  double sum_angle = 0.0, sum_rr = 0.0;
  q.min_angle_min = 60.0;
  q.radius_ratio_min = 1.0;
  std::size_t below20 = 0, below30 = 0;
  for (const auto fh : mesh.faces()) {
    Vec a, b, c;
    if (!corners(mesh, fh, a, b, c)) continue;
    const double mn = triangle_min_angle(a, b, c);
    const double mx = triangle_max_angle(a, b, c);
    const double rr = triangle_radius_ratio(a, b, c);
    ++q.triangles;
    if (detail::is_degenerate(a, b, c, options.degenerate_tolerance)) ++q.degenerate;
    sum_angle += mn;
    sum_rr += rr;
    q.min_angle_min = std::min(q.min_angle_min, mn);
    q.max_angle_max = std::max(q.max_angle_max, mx);
    q.radius_ratio_min = std::min(q.radius_ratio_min, rr);
    if (mn < 20.0) ++below20;
    if (mn < 30.0) ++below30;
    const auto bin = std::min(q.min_angle_histogram.size() - 1,
                              static_cast<std::size_t>(mn / options.histogram_bin_degrees));
    ++q.min_angle_histogram[bin];
  }
  if (q.triangles == 0) {
    q.min_angle_min = 0.0;
    q.radius_ratio_min = 0.0;
    return q;
  }
  const auto n = static_cast<double>(q.triangles);
  q.min_angle_mean = sum_angle / n;
  q.radius_ratio_mean = sum_rr / n;
  q.share_below_20 = static_cast<double>(below20) / n;
  q.share_below_30 = static_cast<double>(below30) / n;
  return q;
}

namespace {

// measure(a, b, c) of every triangle, NaN for faces that are not triangles.
template <class Measure>
std::vector<double> per_face(const TriMesh& mesh, Measure measure) {
  std::vector<double> out(mesh.n_faces(), kNaN);
  for (const auto fh : mesh.faces()) {
    Vec a, b, c;
    if (corners(mesh, fh, a, b, c)) out[static_cast<std::size_t>(fh.idx())] = measure(a, b, c);
  }
  return out;
}

}  // namespace

std::vector<double> face_min_angles(const TriMesh& mesh) {
  return per_face(
      mesh, [](const Vec& a, const Vec& b, const Vec& c) { return triangle_min_angle(a, b, c); });
}

std::vector<double> face_radius_ratios(const TriMesh& mesh) {
  return per_face(mesh, [](const Vec& a, const Vec& b, const Vec& c) {
    return triangle_radius_ratio(a, b, c);
  });
}

// ------------------------------------------------------------------ distributions

std::size_t Histogram::binned() const {
  std::size_t n = 0;
  for (const std::size_t c : counts) n += c;
  return n;
}

Histogram histogram(std::span<const double> values, double lo, double hi, std::size_t bins) {
  if (bins < 1 || !std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi))
    throw InvalidArgument("histogram: need bins >= 1 and finite lo < hi (got " +
                          std::to_string(bins) + " bins over [" + std::to_string(lo) + ", " +
                          std::to_string(hi) + "])");
  Histogram h;
  h.lo = lo;
  h.hi = hi;
  h.counts.assign(bins, 0);
  const double scale = static_cast<double>(bins) / (hi - lo);
  for (const double v : values) {
    if (std::isnan(v))
      ++h.skipped;
    else if (v < lo)
      ++h.below;
    else if (v > hi)
      ++h.above;
    else
      ++h.counts[std::min(bins - 1, static_cast<std::size_t>((v - lo) * scale))];
  }
  return h;
}

// ------------------------------------------------------------------ connectivity, flips

bool same_connectivity(const TriMesh& a, const TriMesh& b) {
  if (a.n_vertices() != b.n_vertices() || a.n_faces() != b.n_faces()) return false;
  for (std::size_t f = 0; f < a.n_faces(); ++f) {
    const auto fa = a.face_handle(static_cast<int>(f));
    const auto fb = b.face_handle(static_cast<int>(f));
    const bool da = a.status(fa).deleted(), db = b.status(fb).deleted();
    if (da != db) return false;
    if (da) continue;
    int va[4] = {-1, -1, -1, -1}, vb[4] = {-1, -1, -1, -1};
    int na = 0, nb = 0;
    for (const auto vh : a.fv_range(fa)) {
      if (na == 4) return false;
      va[na++] = vh.idx();
    }
    for (const auto vh : b.fv_range(fb)) {
      if (nb == 4) return false;
      vb[nb++] = vh.idx();
    }
    if (na != nb) return false;
    bool match = false;
    for (int r = 0; r < na && !match; ++r) {
      match = true;
      for (int k = 0; k < na; ++k)
        if (va[k] != vb[(k + r) % na]) {
          match = false;
          break;
        }
    }
    if (!match) return false;
  }
  return true;
}

FlipResult flipped_triangles(const TriMesh& reference, const TriMesh& mesh,
                             const FlipOptions& options) {
  if (!same_connectivity(reference, mesh))
    throw InvalidArgument("flipped triangles: the meshes do not have the same connectivity");
  FlipResult r;
  for (const auto fh : reference.faces()) {
    Vec a0, b0, c0, a1, b1, c1;
    if (!corners(reference, fh, a0, b0, c0) || !corners(mesh, fh, a1, b1, c1)) continue;
    if (detail::is_degenerate(a0, b0, c0, options.degenerate_tolerance)) continue;
    ++r.faces;
    if (detail::is_degenerate(a1, b1, c1, options.degenerate_tolerance)) {
      ++r.collapsed;
      continue;
    }
    const Vec n0 = (b0 - a0).cross(c0 - a0);
    const Vec n1 = (b1 - a1).cross(c1 - a1);
    if (n0.dot(n1) < 0.0) {
      ++r.flipped;
      r.flipped_faces.push_back(fh.idx());
    }
  }
  if (r.flipped == 0) return r;
  const std::vector<char> input_folds = detail::folded_against_neighbours(
      reference.n_vertices(), reference.n_faces(),
      [&](std::size_t f) {
        Vec a, b, c;
        if (!corners(reference, TriMesh::FaceHandle(static_cast<int>(f)), a, b, c))
          return Vec(Vec::Zero());
        return Vec((b - a).cross(c - a));
      },
      [&](std::size_t f, int k) {
        auto it = reference.cfv_begin(TriMesh::FaceHandle(static_cast<int>(f)));
        for (int j = 0; j < k; ++j) ++it;
        return it->idx();
      });
  for (int f : r.flipped_faces) r.flipped_input_folds += input_folds[static_cast<std::size_t>(f)];
  return r;
}

// ------------------------------------------------------------------ measures

MeshMeasures measure(const TriMesh& mesh) {
  MeshMeasures m;
  Eigen::AlignedBox3d box;
  for (const auto vh : mesh.vertices()) {
    ++m.vertices;
    box.extend(point(mesh, vh));
  }
  if (m.vertices > 0) {
    m.bbox_min = box.min();
    m.bbox_max = box.max();
    m.bbox_diagonal = (m.bbox_max - m.bbox_min).norm();
  }
  const Vec o = 0.5 * (m.bbox_min + m.bbox_max);
  Vec area_moment = Vec::Zero(), volume_moment = Vec::Zero();
  for (const auto fh : mesh.faces()) {
    Vec a, b, c;
    if (!corners(mesh, fh, a, b, c)) continue;
    ++m.faces;
    const double area = triangle_area(a, b, c);
    m.area += area;
    area_moment += area * (a + b + c) / 3.0;
    const Vec ao = a - o, bo = b - o, co = c - o;
    const double v6 = ao.dot(bo.cross(co));
    m.volume += v6 / 6.0;
    volume_moment += (v6 / 6.0) * (ao + bo + co) / 4.0;
  }
  double edge_sum = 0.0;
  for (const auto eh : mesh.edges()) {
    ++m.edges;
    if (mesh.is_boundary(eh)) ++m.boundary_edges;
    edge_sum += (point(mesh, mesh.from_vertex_handle(mesh.halfedge_handle(eh, 0))) -
                 point(mesh, mesh.to_vertex_handle(mesh.halfedge_handle(eh, 0))))
                    .norm();
  }
  m.mean_edge_length = m.edges > 0 ? edge_sum / static_cast<double>(m.edges) : 0.0;
  m.closed = m.faces > 0 && m.boundary_edges == 0;
  m.area_centroid = m.area > 0.0 ? Vec(area_moment / m.area) : o;
  m.volume_centroid =
      (m.closed && m.volume != 0.0) ? Vec(o + volume_moment / m.volume) : m.area_centroid;
  return m;
}

double mean_edge_length(const TriMesh& mesh) {
  double sum = 0.0;
  std::size_t n = 0;
  for (const auto eh : mesh.edges()) {
    const auto h = mesh.halfedge_handle(eh, 0);
    sum += (point(mesh, mesh.from_vertex_handle(h)) - point(mesh, mesh.to_vertex_handle(h))).norm();
    ++n;
  }
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

double bounding_box_diagonal(const TriMesh& mesh) {
  Eigen::AlignedBox3d box;
  bool any = false;
  for (const auto vh : mesh.vertices()) {
    box.extend(point(mesh, vh));
    any = true;
  }
  return any ? box.diagonal().norm() : 0.0;
}

// ------------------------------------------------------------------ same connectivity

double vertex_error(const TriMesh& mesh, const ClosestPointTree& reference, int threads) {
  std::vector<double> vertex_area(mesh.n_vertices(), 0.0);
  for (const auto fh : mesh.faces()) {
    Vec a, b, c;
    if (!corners(mesh, fh, a, b, c)) continue;
    const double area = triangle_area(a, b, c);
    for (const auto vh : mesh.fv_range(fh)) vertex_area[static_cast<std::size_t>(vh.idx())] += area;
  }
  std::vector<int> ids;
  for (const auto vh : mesh.vertices())
    if (vertex_area[static_cast<std::size_t>(vh.idx())] > 0.0) ids.push_back(vh.idx());
  if (ids.empty()) return 0.0;
  std::vector<double> pts(ids.size() * 3);
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const auto& p = mesh.point(mesh.vertex_handle(ids[i]));
    for (int k = 0; k < 3; ++k) pts[3 * i + k] = p[k];
  }
  std::vector<ClosestPoint> cp(ids.size());
  reference.closest_batch(pts.data(), ids.size(), cp.data(), {.threads = threads});
  double num = 0.0, den = 0.0;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const double w = vertex_area[static_cast<std::size_t>(ids[i])];
    num += w * cp[i].squared_distance;
    den += w;
  }
  return std::sqrt(num / den);
}

std::vector<double> face_normal_errors(const TriMesh& reference, const TriMesh& mesh,
                                       double degenerate_tolerance) {
  if (!same_connectivity(reference, mesh))
    throw InvalidArgument("normal errors: the meshes do not have the same connectivity");
  std::vector<double> out(reference.n_faces(), kNaN);
  for (const auto fh : reference.faces()) {
    Vec a0, b0, c0, a1, b1, c1;
    if (!corners(reference, fh, a0, b0, c0) || !corners(mesh, fh, a1, b1, c1)) continue;
    if (detail::is_degenerate(a0, b0, c0, degenerate_tolerance) ||
        detail::is_degenerate(a1, b1, c1, degenerate_tolerance))
      continue;
    const Vec n0 = (b0 - a0).cross(c0 - a0);
    const Vec n1 = (b1 - a1).cross(c1 - a1);
    out[static_cast<std::size_t>(fh.idx())] = corner_angle(n0, n1) * kRadToDeg;
  }
  return out;
}

SameConnectivityComparison compare_same_connectivity(const TriMesh& reference, const TriMesh& mesh,
                                                     const ComparisonOptions& options) {
  if (!same_connectivity(reference, mesh))
    throw InvalidArgument("compare: the meshes do not have the same connectivity");
  SameConnectivityComparison r;
  r.diagonal = bounding_box_diagonal(reference);

  // Displacement.
  double sum = 0.0, sum2 = 0.0;
  std::size_t n = 0;
  for (const auto vh : reference.vertices()) {
    const double d = (point(reference, vh) - point(mesh, vh)).norm();
    sum += d;
    sum2 += d * d;
    ++n;
    if (d > r.displacement_max || r.displacement_max_vertex < 0) {
      r.displacement_max = d;
      r.displacement_max_vertex = vh.idx();
    }
  }
  if (n > 0) {
    r.displacement_mean = sum / static_cast<double>(n);
    r.displacement_rms = std::sqrt(sum2 / static_cast<double>(n));
  }

  // Normal error, weighted by reference areas.
  const std::vector<double> errors =
      face_normal_errors(reference, mesh, options.degenerate_tolerance);
  double wsum = 0.0, esum = 0.0;
  for (const auto fh : reference.faces()) {
    const double angle = errors[static_cast<std::size_t>(fh.idx())];
    Vec a0, b0, c0;
    if (std::isnan(angle) || !corners(reference, fh, a0, b0, c0)) continue;
    const double w = 0.5 * (b0 - a0).cross(c0 - a0).norm();
    esum += w * angle;
    wsum += w;
    r.normal_error_max = std::max(r.normal_error_max, angle);
    ++r.faces_compared;
  }
  r.normal_error_mean = wsum > 0.0 ? esum / wsum : 0.0;

  bool has_faces = false;
  for ([[maybe_unused]] const auto fh : reference.faces()) {
    has_faces = true;
    break;
  }
  if (!has_faces) throw InvalidArgument("compare: the reference mesh has no faces");
  const ClosestPointTree tree(reference);
  r.vertex_error = vertex_error(mesh, tree, options.threads);
  r.flips =
      flipped_triangles(reference, mesh, {.degenerate_tolerance = options.degenerate_tolerance});
  if (r.diagonal > 0.0) {
    r.displacement_mean_relative = r.displacement_mean / r.diagonal;
    r.displacement_rms_relative = r.displacement_rms / r.diagonal;
    r.displacement_max_relative = r.displacement_max / r.diagonal;
    r.vertex_error_relative = r.vertex_error / r.diagonal;
  }
  return r;
}

// ------------------------------------------------------------------ dihedral angles

double dihedral_angle(const TriMesh& mesh, OpenMesh::EdgeHandle edge) {
  if (mesh.is_boundary(edge)) return kNaN;
  const auto h0 = mesh.halfedge_handle(edge, 0);
  const auto h1 = mesh.halfedge_handle(edge, 1);
  Vec a0, b0, c0, a1, b1, c1;
  if (!corners(mesh, mesh.face_handle(h0), a0, b0, c0) ||
      !corners(mesh, mesh.face_handle(h1), a1, b1, c1))
    return kNaN;
  constexpr double tol = 1e-12;
  if (detail::is_degenerate(a0, b0, c0, tol) || detail::is_degenerate(a1, b1, c1, tol)) return kNaN;
  const Vec n0 = (b0 - a0).cross(c0 - a0);
  const Vec n1 = (b1 - a1).cross(c1 - a1);
  const double theta = corner_angle(n0, n1) * kRadToDeg;
  // Convex when the far corner of face 1 lies below face 0's plane.
  const Vec p = point(mesh, mesh.from_vertex_handle(h0));
  const Vec far1 = point(mesh, mesh.to_vertex_handle(mesh.next_halfedge_handle(h1)));
  const bool concave = n0.dot(far1 - p) > 0.0;
  return concave ? 180.0 + theta : 180.0 - theta;
}

std::vector<double> dihedral_angles(const TriMesh& mesh, std::span<const int> edges) {
  std::vector<double> out;
  out.reserve(edges.size());
  for (const int e : edges) {
    if (e < 0 || static_cast<std::size_t>(e) >= mesh.n_edges())
      throw InvalidArgument("dihedral angles: edge index " + std::to_string(e) +
                            " out of range [0, " + std::to_string(mesh.n_edges()) + ")");
    out.push_back(dihedral_angle(mesh, mesh.edge_handle(e)));
  }
  return out;
}

std::vector<double> dihedral_angles(const TriMesh& mesh,
                                    std::span<const std::array<int, 2>> vertex_pairs) {
  std::vector<double> out;
  out.reserve(vertex_pairs.size());
  const auto nv = static_cast<int>(mesh.n_vertices());
  for (const auto& pr : vertex_pairs) {
    if (pr[0] < 0 || pr[0] >= nv || pr[1] < 0 || pr[1] >= nv)
      throw InvalidArgument("dihedral angles: vertex pair (" + std::to_string(pr[0]) + ", " +
                            std::to_string(pr[1]) + ") out of range");
    const auto h = mesh.find_halfedge(mesh.vertex_handle(pr[0]), mesh.vertex_handle(pr[1]));
    if (!h.is_valid())
      throw InvalidArgument("dihedral angles: vertices " + std::to_string(pr[0]) + " and " +
                            std::to_string(pr[1]) + " are not joined by an edge");
    out.push_back(dihedral_angle(mesh, mesh.edge_handle(h)));
  }
  return out;
}

// ------------------------------------------------------------------ curvature

std::vector<double> mean_curvature(const TriMesh& mesh, const CurvatureOptions& options) {
  if (!(options.min_angle_degrees >= 0.0 && options.min_angle_degrees < 90.0))
    throw InvalidArgument("mean curvature: min_angle_degrees must be in [0, 90)");
  const std::size_t nv = mesh.n_vertices();
  std::vector<Vec> lap(nv, Vec::Zero()), normal(nv, Vec::Zero());
  std::vector<double> area(nv, 0.0);
  const double cot_max = options.min_angle_degrees > 0.0
                             ? 1.0 / std::tan(options.min_angle_degrees * M_PI / 180.0)
                             : std::numeric_limits<double>::infinity();
  for (const auto fh : mesh.faces()) {
    int v[3];
    Vec x[3];
    if (!detail::corners(mesh, fh, x[0], x[1], x[2], v)) continue;
    if (detail::is_degenerate(x[0], x[1], x[2], options.degenerate_tolerance)) continue;
    const Vec n = (x[1] - x[0]).cross(x[2] - x[0]);
    const double twice_a = n.norm();
    double cot[3];
    bool obtuse[3];
    for (int i = 0; i < 3; ++i) {
      const Vec u = x[(i + 1) % 3] - x[i], w = x[(i + 2) % 3] - x[i];
      const double d = u.dot(w);
      cot[i] = std::clamp(d / twice_a, -cot_max, cot_max);
      obtuse[i] = d < 0.0;
    }
    const bool any_obtuse = obtuse[0] || obtuse[1] || obtuse[2];
    for (int i = 0; i < 3; ++i) {
      const int j = (i + 1) % 3, k = (i + 2) % 3;
      // The angle at i weighs the opposite edge (j, k).
      const Vec e = x[j] - x[k];
      lap[static_cast<std::size_t>(v[j])] += cot[i] * e;
      lap[static_cast<std::size_t>(v[k])] -= cot[i] * e;
      normal[static_cast<std::size_t>(v[i])] += n;
      double ai;
      if (!any_obtuse)
        ai = ((x[i] - x[k]).squaredNorm() * cot[j] + (x[i] - x[j]).squaredNorm() * cot[k]) / 8.0;
      else
        ai = obtuse[i] ? 0.25 * twice_a : 0.125 * twice_a;
      area[static_cast<std::size_t>(v[i])] += ai;
    }
  }
  std::vector<double> H(nv, kNaN);
  for (const auto vh : mesh.vertices()) {
    const auto i = static_cast<std::size_t>(vh.idx());
    if (mesh.is_isolated(vh) || mesh.is_boundary(vh)) continue;
    const double nn = normal[i].norm();
    if (!(area[i] > 0.0) || !(nn > 0.0)) continue;
    H[i] = lap[i].dot(normal[i] / nn) / (4.0 * area[i]);
  }
  return H;
}

CurvatureVariation curvature_variation(const TriMesh& mesh, std::span<const double> H,
                                       const CurvatureOptions& options) {
  if (H.size() != mesh.n_vertices())
    throw InvalidArgument("curvature variation: " + std::to_string(H.size()) +
                          " curvature values for " + std::to_string(mesh.n_vertices()) +
                          " vertices");
  CurvatureVariation r;
  double sum = 0.0;
  for (const auto vh : mesh.vertices()) {
    const double h = H[static_cast<std::size_t>(vh.idx())];
    if (!std::isfinite(h)) continue;
    ++r.vertices;
    sum += h;
    r.max_abs = std::max(r.max_abs, std::abs(h));
  }
  if (r.vertices > 0) {
    r.mean = sum / static_cast<double>(r.vertices);
    double var = 0.0;
    for (const auto vh : mesh.vertices()) {
      const double h = H[static_cast<std::size_t>(vh.idx())];
      if (std::isfinite(h)) var += (h - r.mean) * (h - r.mean);
    }
    r.std_dev = std::sqrt(var / static_cast<double>(r.vertices));
  }
  double jsum = 0.0, j2sum = 0.0, gsum = 0.0, nsum = 0.0;
  for (const auto eh : mesh.edges()) {
    const auto h = mesh.halfedge_handle(eh, 0);
    const auto vi = mesh.from_vertex_handle(h), vj = mesh.to_vertex_handle(h);
    const double hi = H[static_cast<std::size_t>(vi.idx())],
                 hj = H[static_cast<std::size_t>(vj.idx())];
    if (std::isfinite(hi) && std::isfinite(hj)) {
      const double jump = std::abs(hi - hj);
      const double len = (point(mesh, vi) - point(mesh, vj)).norm();
      ++r.edges;
      jsum += jump;
      j2sum += jump * jump;
      r.jump_max = std::max(r.jump_max, jump);
      if (len > 0.0) {
        gsum += jump / len;
        r.gradient_max = std::max(r.gradient_max, jump / len);
      }
    }
    if (mesh.is_boundary(eh)) continue;
    Vec a0, b0, c0, a1, b1, c1;
    if (!corners(mesh, mesh.face_handle(h), a0, b0, c0) ||
        !corners(mesh, mesh.opposite_face_handle(h), a1, b1, c1))
      continue;
    if (detail::is_degenerate(a0, b0, c0, options.degenerate_tolerance) ||
        detail::is_degenerate(a1, b1, c1, options.degenerate_tolerance))
      continue;
    const double change =
        corner_angle((b0 - a0).cross(c0 - a0), (b1 - a1).cross(c1 - a1)) * kRadToDeg;
    ++r.interior_edges;
    nsum += change;
    r.normal_change_max = std::max(r.normal_change_max, change);
  }
  if (r.edges > 0) {
    const auto ne = static_cast<double>(r.edges);
    r.jump_mean = jsum / ne;
    r.jump_rms = std::sqrt(j2sum / ne);
    r.gradient_mean = gsum / ne;
  }
  if (r.interior_edges > 0) r.normal_change_mean = nsum / static_cast<double>(r.interior_edges);
  return r;
}

CurvatureVariation curvature_variation(const TriMesh& mesh, const CurvatureOptions& options) {
  const std::vector<double> H = mean_curvature(mesh, options);
  return curvature_variation(mesh, H, options);
}

}  // namespace fairmesh
