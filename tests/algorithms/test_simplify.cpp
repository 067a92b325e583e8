#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <map>
#include <set>

#include "algorithms/simplify/simplify_steps.hpp"
#include "fairmesh/algorithms/simplify.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/scene/weld.hpp"
#include "fixtures.hpp"

using namespace fairmesh;

namespace {

using fixtures::matrices;
using fixtures::VF;

// A wavy height field over [0,1]^2 (n x n quads), so that quadric errors differ.
VF wavy_grid(int n) {
  VF g = fixtures::grid(n, n);
  for (Eigen::Index i = 0; i < g.V.rows(); ++i)
    g.V(i, 2) = 0.05 * std::sin(6.0 * g.V(i, 0)) * std::cos(5.0 * g.V(i, 1));
  return g;
}

// Corner wedges of a UV seam along x = 0.5: corners on the seam of faces right
// of it get wedge v + #V, every other corner wedge v.
Triangles seam_wedges(const VF& g) {
  const auto nv = static_cast<int>(g.V.rows());
  Triangles W(g.F.rows(), 3);
  for (Eigen::Index f = 0; f < g.F.rows(); ++f) {
    const double cx = (g.V(g.F(f, 0), 0) + g.V(g.F(f, 1), 0) + g.V(g.F(f, 2), 0)) / 3.0;
    for (int k = 0; k < 3; ++k) {
      const int v = g.F(f, k);
      W(f, k) = (g.V(v, 0) == 0.5 && cx > 0.5) ? v + nv : v;
    }
  }
  return W;
}

long euler_characteristic(const Triangles& F, Eigen::Index vertices) {
  std::set<std::pair<int, int>> edges;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      edges.insert({std::min(a, b), std::max(a, b)});
    }
  return static_cast<long>(vertices) - static_cast<long>(edges.size()) +
         static_cast<long>(F.rows());
}

}  // namespace

TEST_CASE("simplify: ratio target on a sphere keeps input vertices, topology and a small error") {
  const VF s = fixtures::icosphere(4);  // 5120 faces
  const SimplifyResult r = simplify(s.V, s.F, {.ratio = 0.1});
  CHECK(r.report.input_faces == 5120);
  CHECK(r.report.target_faces == 512);
  CHECK(r.report.target_reached);
  CHECK(r.report.output_faces <= 512);
  CHECK(r.report.output_faces >= 510);
  CHECK(r.F.rows() == static_cast<Eigen::Index>(r.report.output_faces));
  CHECK(r.report.collapses == (5120 - r.report.output_faces) / 2);
  // halfedge collapses never move a vertex
  REQUIRE(r.vertex_origin.size() == static_cast<std::size_t>(r.V.rows()));
  for (Eigen::Index i = 0; i < r.V.rows(); ++i)
    CHECK((r.V.row(i) - s.V.row(r.vertex_origin[static_cast<std::size_t>(i)])).norm() == 0.0);
  CHECK(euler_characteristic(r.F, r.V.rows()) == 2);
  // two-sided Hausdorff distance, relative to the diagonal (2 sqrt 3)
  CHECK(r.report.diagonal == doctest::Approx(2 * std::sqrt(3.0)).epsilon(1e-6));
  CHECK(r.report.hausdorff_relative > 0);
  CHECK(r.report.hausdorff_relative < 0.01);
  // every face keeps its orientation: outward normals
  for (Eigen::Index f = 0; f < r.F.rows(); ++f) {
    const Eigen::Vector3d a = r.V.row(r.F(f, 0)), b = r.V.row(r.F(f, 1)), c = r.V.row(r.F(f, 2));
    CHECK((b - a).cross(c - a).dot(a + b + c) > 0);
  }
}

TEST_CASE("simplify: a mesh far from the origin simplifies as well as at the origin") {
  // a wavy grid (unit size) moved to 1e6 (world or georeferenced coordinates):
  // quadric errors in absolute coordinates cancel to noise there
  const VF g = wavy_grid(40);
  VF far = g;
  far.V.rowwise() += Eigen::RowVector3d(1e6, -2e6, 5e5);
  for (const SimplifyOptions& o :
       {SimplifyOptions{.ratio = 0.1},
        SimplifyOptions{.ratio = 0.1, .min_angle = 15, .max_valence = 8, .remesh_iterations = 5}}) {
    const SimplifyResult near = simplify(g.V, g.F, o), moved = simplify(far.V, far.F, o);
    MESSAGE("H at the origin " << near.report.hausdorff_relative << ", at 1e6 "
                               << moved.report.hausdorff_relative);
    CHECK(moved.report.output_faces == near.report.output_faces);
    CHECK(moved.report.hausdorff_relative <= 1.1 * near.report.hausdorff_relative);
    // the result's positions are the input's own rows, bit for bit
    for (Eigen::Index i = 0; i < moved.V.rows(); ++i)
      CHECK((moved.V.row(i) - far.V.row(moved.vertex_origin[static_cast<std::size_t>(i)]))
                .cwiseAbs()
                .maxCoeff() == 0.0);
  }
}

TEST_CASE("simplify: face-count and error targets") {
  const VF s = fixtures::icosphere(4);
  const SimplifyResult r =
      simplify(s.V, s.F, {.target = SimplifyTarget::faces, .faces = 300, .max_distance = 0.0});
  CHECK(r.report.output_faces <= 300);
  CHECK(r.report.output_faces >= 298);

  // error target: coarser for a larger bound, and the measured distance near it
  const SimplifyResult fine =
      simplify(s.V, s.F, {.target = SimplifyTarget::error, .max_error = 0.002});
  const SimplifyResult coarse =
      simplify(s.V, s.F, {.target = SimplifyTarget::error, .max_error = 0.01});
  CHECK(fine.report.output_faces < 5120);
  CHECK(coarse.report.output_faces < fine.report.output_faces);
  CHECK(fine.report.hausdorff_relative <= 0.002 * 1.5);
  CHECK(coarse.report.hausdorff_relative <= 0.01 * 1.5);
  CHECK(coarse.report.hausdorff_relative > fine.report.hausdorff_relative);
}

TEST_CASE("simplify: locked borders stay, free borders stay on the boundary curve") {
  const VF g = wavy_grid(24);
  std::vector<int> boundary;
  for (Eigen::Index i = 0; i < g.V.rows(); ++i) {
    const double x = g.V(i, 0), y = g.V(i, 1);
    if (x == 0 || y == 0 || x == 1 || y == 1) boundary.push_back(static_cast<int>(i));
  }
  REQUIRE(boundary.size() == 96);
  auto kept = [](const SimplifyResult& r) {
    return std::set<int>(r.vertex_origin.begin(), r.vertex_origin.end());
  };

  const SimplifyResult locked = simplify(g.V, g.F, {.ratio = 0.2});
  const auto k1 = kept(locked);
  for (int v : boundary) CHECK(k1.count(v) == 1);
  CHECK(locked.report.locked_vertices >= 96);

  const SimplifyResult free = simplify(g.V, g.F, {.ratio = 0.2, .lock_border = false});
  CHECK(free.report.output_faces <= locked.report.output_faces);
  const auto k2 = kept(free);
  int boundary_kept = 0;
  for (int v : boundary) boundary_kept += static_cast<int>(k2.count(v));
  CHECK(boundary_kept < 96);  // the border was simplified
  // the four corners stay (the seam/boundary quadrics make cutting them costly)
  for (int corner : {0, 24, 24 * 25, 25 * 25 - 1}) CHECK(k2.count(corner) == 1);
  // boundary edges of the result lie on the square's sides
  std::map<std::pair<int, int>, int> count;
  for (Eigen::Index f = 0; f < free.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = free.F(f, k), b = free.F(f, (k + 1) % 3);
      ++count[{std::min(a, b), std::max(a, b)}];
    }
  int boundary_edges = 0;
  for (const auto& [e, c] : count)
    if (c == 1) {
      ++boundary_edges;
      const Eigen::RowVector3d a = free.V.row(e.first), b = free.V.row(e.second);
      const bool same_side = (a.x() == 0 && b.x() == 0) || (a.x() == 1 && b.x() == 1) ||
                             (a.y() == 0 && b.y() == 0) || (a.y() == 1 && b.y() == 1);
      CHECK(same_side);
    }
  CHECK(boundary_edges >= 4);
}

TEST_CASE("simplify: user-locked vertices survive") {
  const VF s = fixtures::icosphere(3);
  std::vector<bool> locked(static_cast<std::size_t>(s.V.rows()), false);
  for (int v = 0; v < s.V.rows(); v += 7) locked[static_cast<std::size_t>(v)] = true;
  const SimplifyResult r = simplify(s.V, s.F, {.ratio = 0.05}, {.locked = locked});
  const std::set<int> kept(r.vertex_origin.begin(), r.vertex_origin.end());
  for (int v = 0; v < s.V.rows(); v += 7) CHECK(kept.count(v) == 1);
  CHECK_FALSE(r.report.target_reached);  // the locks stop it before 5%
  CHECK_FALSE(r.report.warnings.empty());
}

TEST_CASE("simplify: attribute seams collapse only along the seam and keep both sides' wedges") {
  // A UV seam along x = 0.5: the seam vertices have one wedge on each side
  // (ids v and v + #V), every other corner has wedge v.
  const VF g = wavy_grid(24);
  const auto nv = static_cast<int>(g.V.rows());
  const Triangles W = seam_wedges(g);
  int seam_vertices = 0;
  for (Eigen::Index i = 0; i < g.V.rows(); ++i) seam_vertices += g.V(i, 0) == 0.5 ? 1 : 0;
  REQUIRE(seam_vertices == 25);
  const SimplifyResult r = simplify(g.V, g.F, {.ratio = 0.15}, {.corner_wedges = W});
  CHECK(r.report.seam_edges == 24);
  REQUIRE(r.corner_wedges.rows() == r.F.rows());
  int seam_kept = 0;
  for (Eigen::Index i = 0; i < r.V.rows(); ++i) seam_kept += r.V(i, 0) == 0.5 ? 1 : 0;
  CHECK(seam_kept < 25);  // the seam was simplified along itself
  CHECK(seam_kept >= 2);
  for (Eigen::Index f = 0; f < r.F.rows(); ++f) {
    double lo = 1, hi = 0, cx = 0;
    for (int k = 0; k < 3; ++k) {
      const double x = r.V(r.F(f, k), 0);
      lo = std::min(lo, x);
      hi = std::max(hi, x);
      cx += x / 3.0;
    }
    // no face straddles the seam: seam vertices never merged across it
    CHECK((hi <= 0.5 || lo >= 0.5));
    for (int k = 0; k < 3; ++k) {
      const int original = r.vertex_origin[static_cast<std::size_t>(r.F(f, k))];
      const bool on_seam = r.V(r.F(f, k), 0) == 0.5;
      // the corner carries the wedge of its own side
      CHECK(r.corner_wedges(f, k) == (on_seam && cx > 0.5 ? original + nv : original));
    }
  }
}

TEST_CASE("simplify: non-manifold faces are kept and their vertices locked") {
  VF s = fixtures::icosphere(2);
  // a fin: a third face on the edge (F(0,0), F(0,1))
  const auto extra = static_cast<int>(s.V.rows());
  s.V.conservativeResize(extra + 1, 3);
  s.V.row(extra) << 3, 3, 3;
  s.F.conservativeResize(s.F.rows() + 1, 3);
  s.F.row(s.F.rows() - 1) << s.F(0, 1), s.F(0, 0), extra;
  const SimplifyResult r = simplify(s.V, s.F, {.ratio = 0.3});
  const std::set<int> kept(r.vertex_origin.begin(), r.vertex_origin.end());
  CHECK(kept.count(extra) == 1);
  CHECK(std::find(r.face_origin.begin(), r.face_origin.end(), static_cast<int>(s.F.rows() - 1)) !=
        r.face_origin.end());
  CHECK_FALSE(r.report.warnings.empty());
}

TEST_CASE("simplify: bad options and inputs are InvalidArgument") {
  const VF s = fixtures::icosphere(1);
  CHECK_THROWS_AS(simplify(s.V, s.F, {.ratio = 0.0}), InvalidArgument);
  CHECK_THROWS_AS(simplify(s.V, s.F, {.ratio = 1.5}), InvalidArgument);
  CHECK_THROWS_AS(simplify(s.V, s.F, {.ratio = -0.2}), InvalidArgument);
  CHECK_THROWS_AS(simplify(s.V, s.F, {.target = SimplifyTarget::faces, .faces = 0}),
                  InvalidArgument);
  CHECK_THROWS_AS(simplify(s.V, s.F, {.target = SimplifyTarget::error, .max_error = -1}),
                  InvalidArgument);
  CHECK_THROWS_AS(simplify(s.V, s.F, {.max_normal_deviation = 0}), InvalidArgument);
  CHECK_THROWS_AS(simplify(s.V, s.F, {.min_angle = 70}), InvalidArgument);
  CHECK_THROWS_AS(simplify(s.V, s.F, {.max_valence = 3}), InvalidArgument);
  CHECK_THROWS_AS(simplify(s.V, s.F, {}, {.corner_wedges = Triangles::Zero(2, 3)}),
                  InvalidArgument);
  CHECK_THROWS_AS(simplify(s.V, s.F, {}, {.locked = std::vector<bool>(3, false)}), InvalidArgument);
  Triangles bad = s.F;
  bad(0, 0) = 1000;
  CHECK_THROWS_AS(simplify(s.V, bad, {}), InvalidArgument);
  // ratio 1 keeps everything
  const SimplifyResult all = simplify(s.V, s.F, {.ratio = 1.0});
  CHECK(all.report.output_faces == static_cast<std::size_t>(s.F.rows()));
  CHECK(all.report.collapses == 0);
}

TEST_CASE("simplify: cancellation") {
  const VF s = fixtures::icosphere(4);
  Progress progress;
  progress.cancel.cancel();
  CHECK_THROWS_AS(simplify(s.V, s.F, {.ratio = 0.1}, {}, progress), Cancelled);
}

TEST_CASE("simplify: the flat-region flip pass raises angles, keeps the surface and the seams") {
  // A flat grid with a UV seam along x = 0.5 (wedges as in the seam test): QEM
  // leaves long thin triangles on the flat parts; the flips may not cross the
  // seam nor move the (planar) surface.
  const VF g = fixtures::grid(24, 24);
  const auto nv = static_cast<int>(g.V.rows());
  const Triangles W = seam_wedges(g);
  const SimplifyOptions plain{.ratio = 0.1, .lock_border = false};
  SimplifyOptions flipping = plain;
  flipping.flip_angle = 1.0;
  const SimplifyResult a = simplify(g.V, g.F, plain, {.corner_wedges = W});
  const SimplifyResult b = simplify(g.V, g.F, flipping, {.corner_wedges = W});
  CHECK(a.report.flips == 0);
  CHECK(b.report.flips > 0);
  // the flips come after the collapses: same vertices, same face count
  CHECK(a.vertex_origin == b.vertex_origin);
  CHECK(a.F.rows() == b.F.rows());
  CHECK(euler_characteristic(b.F, b.V.rows()) == 1);
  const TriangleQuality qa = triangle_quality(make_trimesh(a.V, a.F)),
                        qb = triangle_quality(make_trimesh(b.V, b.F));
  MESSAGE("flips " << b.report.flips << ": min angle " << qa.min_angle_mean << " -> "
                   << qb.min_angle_mean << ", < 30 deg " << qa.share_below_30 << " -> "
                   << qb.share_below_30);
  CHECK(qb.min_angle_mean > qa.min_angle_mean + 3);
  CHECK(qb.share_below_30 < qa.share_below_30);
  CHECK(b.report.hausdorff_relative < 1e-9);
  REQUIRE(b.corner_wedges.rows() == b.F.rows());
  for (Eigen::Index f = 0; f < b.F.rows(); ++f) {
    double lo = 1, hi = 0, cx = 0;
    Eigen::Vector3d p[3];
    for (int k = 0; k < 3; ++k) {
      p[k] = b.V.row(b.F(f, k)).transpose();
      lo = std::min(lo, p[k].x());
      hi = std::max(hi, p[k].x());
      cx += p[k].x() / 3.0;
    }
    CHECK((hi <= 0.5 || lo >= 0.5));                      // no flip across the seam
    CHECK((p[1] - p[0]).cross(p[2] - p[0]).z() > 1e-12);  // orientation kept, no fold
    for (int k = 0; k < 3; ++k) {
      const int original = b.vertex_origin[static_cast<std::size_t>(b.F(f, k))];
      CHECK(b.corner_wedges(f, k) == (p[k].x() == 0.5 && cx > 0.5 ? original + nv : original));
    }
  }
}

TEST_CASE("simplify: flips skip bent edges (flip_angle, flip_tolerance)") {
  // A wavy surface: no two faces are coplanar within 0.01 degrees.
  const VF g = wavy_grid(24);
  const SimplifyResult tight = simplify(g.V, g.F, {.ratio = 0.2, .flip_angle = 0.01});
  CHECK(tight.report.flips == 0);
  SimplifyOptions loose{.ratio = 0.2, .flip_angle = 20.0};
  loose.flip_tolerance = 0;  // any surface change is too much
  CHECK(simplify(g.V, g.F, loose).report.flips == 0);
  loose.flip_tolerance = 1.0;
  CHECK(simplify(g.V, g.F, loose).report.flips > 0);
  CHECK_THROWS_AS(simplify(g.V, g.F, {.flip_angle = -1}), InvalidArgument);
  CHECK_THROWS_AS(simplify(g.V, g.F, {.flip_angle = 90}), InvalidArgument);
  SimplifyOptions bad{};
  bad.flip_tolerance = -1;
  CHECK_THROWS_AS(simplify(g.V, g.F, bad), InvalidArgument);
}

TEST_CASE("simplify: error-bounded flips reach curved faces within the decimation's error") {
  // the wavy surface: no flat region, so the flat flips do nothing while the
  // error-bounded ones (flip_error_growth) flip wherever the estimated local
  // distance to the input stays under the decimation's peak
  const VF g = wavy_grid(32);
  SimplifyOptions o{.ratio = 0.1, .min_angle = 15, .max_valence = 8, .flip_angle = 30};
  const SimplifyResult flat = simplify(g.V, g.F, o);
  o.flip_error_growth = 1.0;
  const SimplifyResult bounded = simplify(g.V, g.F, o);
  CHECK(flat.report.flips == 0);
  CHECK(flat.report.decimation_error == -1);
  CHECK(bounded.report.flips > 0);
  CHECK(bounded.report.decimation_error > 0);
  CHECK(bounded.report.flip_bound == doctest::Approx(bounded.report.decimation_error));
  CHECK(bounded.F.rows() == flat.F.rows());
  CHECK(bounded.vertex_origin == flat.vertex_origin);
  // the estimate is below the sampled two-sided distance, which the flips
  // keep within 10%
  CHECK(bounded.report.decimation_error <= flat.report.hausdorff * 1.001);
  CHECK(bounded.report.hausdorff <= 1.1 * flat.report.hausdorff);
  const TriangleQuality qa = triangle_quality(make_trimesh(flat.V, flat.F)),
                        qb = triangle_quality(make_trimesh(bounded.V, bounded.F));
  MESSAGE("error-bounded flips " << bounded.report.flips << ": < 30 deg " << qa.share_below_30
                                 << " -> " << qb.share_below_30 << ", H " << flat.report.hausdorff
                                 << " -> " << bounded.report.hausdorff);
  CHECK(qb.share_below_30 < qa.share_below_30 - 0.02);
  // growth 0.5 allows fewer flips than 1
  o.flip_error_growth = 0.5;
  CHECK(simplify(g.V, g.F, o).report.flips < bounded.report.flips);
  SimplifyOptions bad{};
  bad.flip_error_growth = -1;
  CHECK_THROWS_AS(simplify(g.V, g.F, bad), InvalidArgument);
}

namespace {

// Unit normal of input face f.
Eigen::Vector3d face_normal(const Positions& V, const Triangles& F, Eigen::Index f) {
  const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
  return (b - a).cross(c - a).normalized();
}

// The plane index of every face (faces whose normals agree within 0.999 share
// one); count: how many planes.
std::vector<int> face_planes(const VF& m, std::size_t& count) {
  std::vector<Eigen::Vector3d> planes;
  std::vector<int> plane(static_cast<std::size_t>(m.F.rows()));
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::Vector3d n = face_normal(m.V, m.F, f);
    int k = 0;
    while (k < static_cast<int>(planes.size()) &&
           planes[static_cast<std::size_t>(k)].dot(n) < 0.999)
      ++k;
    if (k == static_cast<int>(planes.size())) planes.push_back(n);
    plane[static_cast<std::size_t>(f)] = k;
  }
  count = planes.size();
  return plane;
}

// Corners whose wedge id (vertex * 256 + plane) is not their own input
// vertex's in the plane of their face's input face.
int wrong_plane_wedges(const SimplifyResult& r, const std::vector<int>& plane) {
  int wrong = 0;
  for (Eigen::Index f = 0; f < r.F.rows(); ++f) {
    const int src = r.face_origin[static_cast<std::size_t>(f)];
    for (int k = 0; k < 3; ++k) {
      const int w = r.corner_wedges(f, k);
      if (w / 256 != r.vertex_origin[static_cast<std::size_t>(r.F(f, k))] ||
          w % 256 != plane[static_cast<std::size_t>(src)])
        ++wrong;
    }
  }
  return wrong;
}

}  // namespace

TEST_CASE("simplify: crease refinement keeps creases, corners, the face count and the seams") {
  // Chamfer strips between sharp creases (45 degrees to both sides), with an
  // attribute seam along every crease: corners of faces in different planes
  // carry different wedge ids (vertex * 256 + plane).
  const VF b = fixtures::beveled_box(24, Eigen::Vector3d(2.0, 1.0, 0.5), 4.0 / 24);
  std::size_t plane_count = 0;
  const std::vector<int> plane = face_planes(b, plane_count);
  REQUIRE(plane_count >= 6 + 12);  // sides, chamfers, the corners' facets
  SimplifyConstraints c;
  c.corner_wedges.resize(b.F.rows(), 3);
  for (Eigen::Index f = 0; f < b.F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      c.corner_wedges(f, k) = b.F(f, k) * 256 + plane[static_cast<std::size_t>(f)];
  // input crease vertices: on an edge between faces of different planes
  std::map<std::pair<int, int>, std::vector<int>> edge_faces;
  for (Eigen::Index f = 0; f < b.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int x = b.F(f, k), y = b.F(f, (k + 1) % 3);
      edge_faces[{std::min(x, y), std::max(x, y)}].push_back(static_cast<int>(f));
    }
  std::vector<int> crease_degree(static_cast<std::size_t>(b.V.rows()), 0);
  for (const auto& [e, fs] : edge_faces)
    if (fs.size() == 2 &&
        plane[static_cast<std::size_t>(fs[0])] != plane[static_cast<std::size_t>(fs[1])]) {
      ++crease_degree[static_cast<std::size_t>(e.first)];
      ++crease_degree[static_cast<std::size_t>(e.second)];
    }

  for (double ratio : {0.05, 0.2}) {
    CAPTURE(ratio);
    SimplifyOptions o{.ratio = ratio, .min_angle = 15, .max_valence = 8, .flip_angle = 30};
    o.flip_error_growth = 1;
    const SimplifyResult off = simplify(b.V, b.F, o, c);
    o.crease_refine = true;
    o.crease_angle = 40;
    const SimplifyResult on = simplify(b.V, b.F, o, c);
    const TriangleQuality q_off = triangle_quality(make_trimesh(off.V, off.F)),
                          q_on = triangle_quality(make_trimesh(on.V, on.F));
    MESSAGE("beveled box " << ratio << ": " << on.report.crease_splits << " crease splits, "
                           << on.report.crease_collapses << " collapses; <30 "
                           << q_off.share_below_30 << " -> " << q_on.share_below_30 << ", RR "
                           << q_off.radius_ratio_mean << " -> " << q_on.radius_ratio_mean << ", H "
                           << off.report.hausdorff_relative << " -> "
                           << on.report.hausdorff_relative);
    CHECK(on.report.crease_splits > 0);
    CHECK(on.report.crease_collapses >= on.report.crease_splits);
    // the face count: the requested one, or (seams and locks stop the
    // decimation short of it here) no more than without the pass
    CHECK(on.report.output_faces <= off.report.output_faces);
    CHECK((on.report.output_faces == off.report.output_faces || !off.report.target_reached));
    // the strips' triangles: measured 0.604 -> 0.516 / 0.631 -> 0.584 under 30
    // degrees and mean radius ratio +0.044 / +0.024 (5% / 20%)
    CHECK(q_on.share_below_30 <= 0.95 * q_off.share_below_30);
    CHECK(q_on.radius_ratio_mean >= q_off.radius_ratio_mean + 0.015);
    // the distance to the input stays where the decimation left it
    CHECK(on.report.hausdorff_relative <= 1.1 * off.report.hausdorff_relative + 1e-9);
    // every kept vertex is an input vertex at its position; corners (crease
    // degree 3) all survive; every output crease edge joins input crease vertices
    std::set<int> kept(on.vertex_origin.begin(), on.vertex_origin.end());
    for (Eigen::Index i = 0; i < on.V.rows(); ++i)
      CHECK((on.V.row(i) - b.V.row(on.vertex_origin[static_cast<std::size_t>(i)])).norm() == 0.0);
    for (Eigen::Index v = 0; v < b.V.rows(); ++v)
      if (crease_degree[static_cast<std::size_t>(v)] >= 3)
        CHECK(kept.count(static_cast<int>(v)) == 1);
    std::map<std::pair<int, int>, std::vector<int>> out_edges;
    for (Eigen::Index f = 0; f < on.F.rows(); ++f)
      for (int k = 0; k < 3; ++k) {
        const int x = on.F(f, k), y = on.F(f, (k + 1) % 3);
        out_edges[{std::min(x, y), std::max(x, y)}].push_back(static_cast<int>(f));
      }
    int bad_crease = 0;
    for (const auto& [e, fs] : out_edges) {
      REQUIRE(fs.size() == 2);  // closed and manifold
      if (face_normal(on.V, on.F, fs[0]).dot(face_normal(on.V, on.F, fs[1])) >
          std::cos(40 * M_PI / 180))
        continue;
      for (int v : {e.first, e.second})
        if (crease_degree[static_cast<std::size_t>(
                on.vertex_origin[static_cast<std::size_t>(v)])] == 0)
          ++bad_crease;
    }
    CHECK(bad_crease == 0);
    // no folded face, and every corner carries its own vertex's attributes of
    // its face's plane (seams intact)
    int folded = 0;
    for (Eigen::Index f = 0; f < on.F.rows(); ++f) {
      const int src = on.face_origin[static_cast<std::size_t>(f)];
      if (face_normal(on.V, on.F, f).dot(face_normal(b.V, b.F, src)) < 0.999) ++folded;
    }
    CHECK(folded == 0);
    CHECK(wrong_plane_wedges(on, plane) == 0);
  }
  SimplifyOptions bad;
  bad.crease_angle = 0;
  CHECK_THROWS_AS(validate(bad), InvalidArgument);
  bad = {};
  bad.crease_aspect = 1;
  CHECK_THROWS_AS(validate(bad), InvalidArgument);
}

namespace {

// Corners of a face that lie on the input's closest face with a reversed or
// tilted normal (folds), and faces whose corners are not input vertices at
// their input positions.
struct RemeshChecks {
  int not_input = 0, folded = 0;
};
RemeshChecks remesh_checks(const VF& in, const SimplifyResult& r, double min_dot) {
  RemeshChecks c;
  for (Eigen::Index i = 0; i < r.V.rows(); ++i)
    if ((r.V.row(i) - in.V.row(r.vertex_origin[static_cast<std::size_t>(i)])).norm() != 0.0)
      ++c.not_input;
  for (Eigen::Index f = 0; f < r.F.rows(); ++f) {
    const int src = r.face_origin[static_cast<std::size_t>(f)];
    if (face_normal(r.V, r.F, f).dot(face_normal(in.V, in.F, src)) < min_dot) ++c.folded;
  }
  return c;
}

}  // namespace

TEST_CASE("simplify: remeshing over the input vertices evens the triangles, keeps the seams") {
  // the wavy grid with a UV seam along x = 0.5 (as above) and locked borders
  const VF g = wavy_grid(40);
  const auto nv = static_cast<int>(g.V.rows());
  const Triangles W = seam_wedges(g);
  std::set<int> border;
  for (Eigen::Index i = 0; i < g.V.rows(); ++i) {
    const double x = g.V(i, 0), y = g.V(i, 1);
    if (x == 0 || y == 0 || x == 1 || y == 1) border.insert(static_cast<int>(i));
  }
  // (the locked border holds 160 of the vertices: 5% would leave nothing to remesh)
  for (double ratio : {0.2, 0.3}) {
    CAPTURE(ratio);
    SimplifyOptions o{.ratio = ratio, .min_angle = 15, .max_valence = 8};
    const SimplifyResult off = simplify(g.V, g.F, o, {.corner_wedges = W});
    o.remesh_iterations = 5;
    const SimplifyResult on = simplify(g.V, g.F, o, {.corner_wedges = W});
    const TriangleQuality q_off = triangle_quality(make_trimesh(off.V, off.F)),
                          q_on = triangle_quality(make_trimesh(on.V, on.F));
    MESSAGE("wavy grid " << ratio << ": " << on.report.remesh_splits << " splits, "
                         << on.report.remesh_collapses << " collapses, " << on.report.remesh_flips
                         << " flips, " << on.report.remesh_moves << " moves; <30 "
                         << q_off.share_below_30 << " -> " << q_on.share_below_30 << ", RR "
                         << q_off.radius_ratio_mean << " -> " << q_on.radius_ratio_mean << ", H "
                         << off.report.hausdorff_relative << " -> "
                         << on.report.hausdorff_relative);
    CHECK(on.report.remesh_moves > 0);
    // the face count: the target (or, when the decimation stopped short, no more)
    CHECK(on.report.output_faces <= off.report.output_faces);
    CHECK((on.report.output_faces == off.report.output_faces || !off.report.target_reached));
    // measured: <30 0.494 -> 0.220, RR 0.697 -> 0.810 at 20%
    CHECK(q_on.radius_ratio_mean >= q_off.radius_ratio_mean + 0.05);
    CHECK(q_on.share_below_30 <= 0.6 * q_off.share_below_30);
    CHECK(on.report.hausdorff_relative <= 1.1 * off.report.hausdorff_relative + 1e-9);
    const RemeshChecks c = remesh_checks(g, on, 0.0);
    CHECK(c.not_input == 0);
    CHECK(c.folded == 0);
    CHECK(euler_characteristic(on.F, on.V.rows()) == 1);
    // the borders are locked: every border vertex is still there
    std::set<int> kept(on.vertex_origin.begin(), on.vertex_origin.end());
    for (int v : border) CHECK(kept.count(v) == 1);
    // the seam: no face straddles it, and every corner carries its own side's wedge
    int straddle = 0, wrong_wedge = 0, seam_kept = 0;
    for (Eigen::Index i = 0; i < on.V.rows(); ++i) seam_kept += on.V(i, 0) == 0.5 ? 1 : 0;
    for (Eigen::Index f = 0; f < on.F.rows(); ++f) {
      double lo = 1, hi = 0, cx = 0;
      for (int k = 0; k < 3; ++k) {
        const double x = on.V(on.F(f, k), 0);
        lo = std::min(lo, x);
        hi = std::max(hi, x);
        cx += x / 3.0;
      }
      if (!(hi <= 0.5 || lo >= 0.5)) ++straddle;
      for (int k = 0; k < 3; ++k) {
        const int original = on.vertex_origin[static_cast<std::size_t>(on.F(f, k))];
        const bool on_seam = on.V(on.F(f, k), 0) == 0.5;
        if (on.corner_wedges(f, k) != (on_seam && cx > 0.5 ? original + nv : original))
          ++wrong_wedge;
      }
    }
    CHECK(seam_kept >= 2);
    CHECK(straddle == 0);
    CHECK(wrong_wedge == 0);
  }
  {
    // more error to spend (remesh_error_growth) on a cylinder (QEM
    // triangulates it with long triangles along its axis): rounder triangles
    // than the decimation's, the distance within the larger bound
    const VF cyl = fixtures::capped_cylinder(0.5, 2.0, 96, 48, 8);
    SimplifyOptions o{.ratio = 0.1, .min_angle = 15, .max_valence = 8};
    const SimplifyResult off = simplify(cyl.V, cyl.F, o);
    o.remesh_iterations = 5;
    const SimplifyResult one = simplify(cyl.V, cyl.F, o);
    o.remesh_error_growth = 3;
    const SimplifyResult three = simplify(cyl.V, cyl.F, o);
    const double rr1 = triangle_quality(make_trimesh(one.V, one.F)).radius_ratio_mean,
                 rr3 = triangle_quality(make_trimesh(three.V, three.F)).radius_ratio_mean;
    MESSAGE("cylinder 0.1, remesh_error_growth 1 -> 3: RR "
            << rr1 << " -> " << rr3 << ", H " << one.report.hausdorff_relative << " -> "
            << three.report.hausdorff_relative);
    const double rr0 = triangle_quality(make_trimesh(off.V, off.F)).radius_ratio_mean;
    CHECK(rr1 >= rr0 + 0.02);
    CHECK(rr3 >= rr0 + 0.02);
    CHECK(three.report.hausdorff_relative <= 3.3 * off.report.hausdorff_relative);
  }
  SimplifyOptions bad;
  bad.remesh_iterations = -1;
  CHECK_THROWS_AS(validate(bad), InvalidArgument);
  bad.remesh_iterations = 101;
  CHECK_THROWS_AS(validate(bad), InvalidArgument);
  bad = {};
  for (double g : {0.0, -1.0, std::numeric_limits<double>::infinity()}) {
    bad.remesh_error_growth = g;
    CHECK_THROWS_AS(validate(bad), InvalidArgument);
  }
}

TEST_CASE("simplify: remeshing keeps creases, crease corners and the crease seams of a CAD part") {
  const VF b = fixtures::beveled_box(24, Eigen::Vector3d(2.0, 1.0, 0.5), 4.0 / 24);
  // a wedge id per face plane, so every crease is also an attribute seam
  std::size_t plane_count = 0;
  const std::vector<int> plane = face_planes(b, plane_count);
  for (bool seams : {false, true}) {
    SimplifyConstraints c;
    if (seams) {
      c.corner_wedges.resize(b.F.rows(), 3);
      for (Eigen::Index f = 0; f < b.F.rows(); ++f)
        for (int k = 0; k < 3; ++k)
          c.corner_wedges(f, k) = b.F(f, k) * 256 + plane[static_cast<std::size_t>(f)];
    }
    for (double ratio : {0.05, 0.2}) {
      CAPTURE(seams);
      CAPTURE(ratio);
      SimplifyOptions o{.ratio = ratio, .min_angle = 15, .max_valence = 8, .flip_angle = 30};
      o.flip_error_growth = 1;
      o.crease_refine = true;
      o.crease_angle = 40;
      const SimplifyResult off = simplify(b.V, b.F, o, c);
      o.remesh_iterations = 5;
      const SimplifyResult on = simplify(b.V, b.F, o, c);
      const TriangleQuality q_off = triangle_quality(make_trimesh(off.V, off.F)),
                            q_on = triangle_quality(make_trimesh(on.V, on.F));
      MESSAGE("beveled box " << ratio << std::string(seams ? " (seams)" : "") << ": "
                             << on.report.remesh_splits << " splits, " << on.report.remesh_collapses
                             << " collapses, " << on.report.remesh_flips << " flips, "
                             << on.report.remesh_moves << " moves; <30 " << q_off.share_below_30
                             << " -> " << q_on.share_below_30 << ", RR " << q_off.radius_ratio_mean
                             << " -> " << q_on.radius_ratio_mean << ", H "
                             << off.report.hausdorff_relative << " -> "
                             << on.report.hausdorff_relative);
      CHECK(on.report.output_faces <= off.report.output_faces);
      CHECK((on.report.output_faces == off.report.output_faces || !off.report.target_reached));
      // measured: RR +0.03..0.15, <30 0.77x..0.35x
      CHECK(q_on.radius_ratio_mean >= q_off.radius_ratio_mean + 0.02);
      CHECK(q_on.share_below_30 <= 0.9 * q_off.share_below_30);
      CHECK(on.report.hausdorff_relative <= 1.1 * off.report.hausdorff_relative + 1e-9);
      // no face folds; with the seams (or no error to spend: the faces of the
      // 20% mesh are all in the box's planes) every face stays in its plane
      const bool in_plane = seams || off.report.hausdorff_relative < 1e-9;
      const RemeshChecks k = remesh_checks(b, on, in_plane ? 0.999 : 0.5);
      CHECK(k.not_input == 0);
      CHECK(k.folded == 0);
      CHECK(euler_characteristic(on.F, on.V.rows()) == 2);
      // the crease corners of the decimated mesh are all still there
      std::set<int> kept_off(off.vertex_origin.begin(), off.vertex_origin.end()),
          kept_on(on.vertex_origin.begin(), on.vertex_origin.end());
      int lost = 0;
      for (int v : kept_off) {
        int planes_at_v = 0;
        std::set<int> seen;
        for (Eigen::Index f = 0; f < b.F.rows(); ++f)
          for (int j = 0; j < 3; ++j)
            if (b.F(f, j) == v && seen.insert(plane[static_cast<std::size_t>(f)]).second)
              ++planes_at_v;
        if (planes_at_v >= 3 && kept_on.count(v) == 0) ++lost;
      }
      CHECK(lost == 0);
      if (seams) CHECK(wrong_plane_wedges(on, plane) == 0);
    }
  }
}

TEST_CASE("simplify: an error target is held as measured, the warning stays a safety net") {
  auto warned = [](const SimplifyReport& r) {
    for (const auto& w : r.warnings)
      if (w.find("error bound not held") != std::string::npos) return true;
    return false;
  };
  // the bundled CAD joint (221 vertices, long slivers): per-collapse bounds on the removed
  // vertices let the surface between them move by several times the bound (11.7 % for 1 %);
  // the search over the face count keeps more faces until the measured distance holds
  const Scene joint = read_scene(std::string(FAIRMESH_SAMPLES_DIR) + "/data/meshes/joint.off");
  const TriMesh jm = weld(joint.meshes[0]).mesh;
  const SimplifyResult rj =
      simplify(positions(jm), triangles(jm), {.target = SimplifyTarget::error, .max_error = 0.01});
  MESSAGE("joint: " << rj.report.output_faces << " of " << rj.report.input_faces << " faces, H "
                    << rj.report.hausdorff_relative << ", attempts " << rj.report.attempts);
  CHECK(rj.report.hausdorff_relative <= 0.01);
  CHECK(rj.report.distance_limited);
  CHECK(rj.report.folds == 0);
  CHECK(rj.report.output_faces < rj.report.input_faces);
  CHECK_FALSE(warned(rj.report));
  // the warning comes exactly when the measured distance is over the bound
  for (double e : {0.002, 0.01, 0.05}) {
    CAPTURE(e);
    const VF s = fixtures::icosphere(4);
    const SimplifyResult r = simplify(s.V, s.F, {.target = SimplifyTarget::error, .max_error = e});
    CHECK(r.report.hausdorff_relative <= e);
    CHECK(warned(r.report) == (r.report.hausdorff_relative > e));
  }
  // the check itself, on a report over the bound
  SimplifyReport over;
  over.hausdorff_relative = 0.02;
  detail::check_target(over, {.target = SimplifyTarget::error, .max_error = 0.01}, 0);
  CHECK(warned(over));
}
