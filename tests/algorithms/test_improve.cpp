#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <string>

#include "fairmesh/algorithms/improve.hpp"
#include "fairmesh/algorithms/simplify.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fixtures.hpp"

using namespace fairmesh;

namespace {

using fixtures::matrices;
using fixtures::VF;

TriangleQuality quality(const Positions& V, const Triangles& F) {
  return triangle_quality(make_trimesh(V, F));
}

std::size_t flips(const Positions& before, const Positions& after, const Triangles& F) {
  return flipped_triangles(make_trimesh(before, F), make_trimesh(after, F)).flipped;
}

// A bumpy closed surface: a sphere with a smooth radial bump field, so that a
// quadric simplification gives irregular triangles of varying size.
VF bumpy_sphere(int level) {
  VF s = fixtures::icosphere(level);
  for (Eigen::Index i = 0; i < s.V.rows(); ++i) {
    const Eigen::Vector3d p = s.V.row(i).transpose();
    const double r =
        1.0 + 0.08 * std::sin(3 * p.x()) * std::sin(4 * p.y() + 1) * std::cos(2 * p.z());
    s.V.row(i) = r * p.transpose();
  }
  return s;
}

// Moves every vertex by a deterministic pseudo-random offset inside the plane
// of the given axis-aligned face of [-h, h]^3 it lies on (keeps it on the cube).
Positions jitter_on_cube(const Positions& V, double h, double amount) {
  Positions W = V;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    int on = 0, axis = -1;
    for (int c = 0; c < 3; ++c)
      if (std::abs(std::abs(V(i, c)) - h) < 1e-12) {
        ++on;
        axis = c;
      }
    if (on != 1) continue;  // creases and corners stay
    for (int c = 0; c < 3; ++c)
      if (c != axis) W(i, c) += amount * std::sin(12.9898 * static_cast<double>(i) + 78.233 * c);
  }
  return W;
}

}  // namespace

TEST_CASE("improve: a simplified surface gets regular triangles within the simplifier's error") {
  const VF dense = bumpy_sphere(5);  // 20480 faces
  const SimplifyResult s =
      simplify(dense.V, dense.F, {.ratio = 0.05, .min_angle = 15, .max_valence = 8});
  const ReferenceSurface reference(dense.V, dense.F);
  const ImproveResult r = improve(s.V, s.F, {}, {}, &reference);

  const TriangleQuality before = quality(s.V, s.F), after = quality(r.V, s.F);
  MESSAGE("share < 30 deg: " << before.share_below_30 << " -> " << after.share_below_30
                             << ", radius ratio: " << before.radius_ratio_mean << " -> "
                             << after.radius_ratio_mean);
  CHECK(after.share_below_30 <= 0.5 * before.share_below_30);
  CHECK(after.radius_ratio_mean >= 0.85);
  CHECK(after.min_angle_mean > before.min_angle_mean + 5);
  CHECK(flips(s.V, r.V, s.F) == 0);
  CHECK(r.report.bad_faces_final == 0);

  // the error bound holds on its samples, and the measured two-sided Hausdorff
  // distance to the dense surface grows by at most 10%
  CHECK(r.report.output_error <= r.report.error_bound * (1 + 1e-9));
  const TriMesh dense_mesh = make_trimesh(dense.V, dense.F);
  const DistanceOptions dense_samples{.edge_midpoints = true, .face_centroids = true};
  const double h_before =
      surface_distance(dense_mesh, make_trimesh(s.V, s.F), dense_samples).hausdorff;
  const double h_after =
      surface_distance(dense_mesh, make_trimesh(r.V, s.F), dense_samples).hausdorff;
  MESSAGE("Hausdorff: " << h_before << " -> " << h_after);
  CHECK(h_after <= 1.1 * h_before);
  // vertices lie on the dense surface
  const auto hits = reference.tree().closest_batch(r.V);
  for (const auto& h : hits) CHECK(h.distance() < 1e-9);
  CHECK(r.report.solver.unknowns > 0);
}

TEST_CASE("improve: cube creases and corners stay, face vertices stay on their faces") {
  const double h = 1.0;
  const TriMesh cube = fixtures::corner_cube(8, 2 * h).mesh();  // [0, 2]^3
  VF c = matrices(cube);
  for (Eigen::Index i = 0; i < c.V.rows(); ++i) c.V.row(i).array() -= h;  // [-1, 1]^3
  const Positions noisy = jitter_on_cube(c.V, h, 0.06);
  const ImproveResult r = improve(noisy, c.F, {.feature_angle = 45});
  CHECK(r.report.crease_edges == 12 * 8);
  CHECK(r.report.pinned == 8);
  CHECK(r.report.curve_vertices == 12 * 7);
  double corner_move = 0, crease_off = 0, face_off = 0;
  for (Eigen::Index i = 0; i < c.V.rows(); ++i) {
    int on = 0;
    for (int k = 0; k < 3; ++k) on += std::abs(std::abs(c.V(i, k)) - h) < 1e-12 ? 1 : 0;
    const Eigen::RowVector3d p = r.V.row(i);
    if (on == 3) corner_move = std::max(corner_move, (p - c.V.row(i)).norm());
    if (on == 2)  // the two fixed coordinates stay at +-h
      for (int k = 0; k < 3; ++k)
        if (std::abs(std::abs(c.V(i, k)) - h) < 1e-12)
          crease_off = std::max(crease_off, std::abs(p(k) - c.V(i, k)));
    // every vertex stays on the cube's surface
    face_off = std::max(face_off, std::abs(p.cwiseAbs().maxCoeff() - h));
  }
  MESSAGE("corner " << corner_move << " crease " << crease_off << " surface " << face_off);
  CHECK(corner_move == 0.0);
  CHECK(crease_off < 1e-12);
  CHECK(face_off < 1e-12);
  const TriangleQuality before = quality(noisy, c.F), after = quality(r.V, c.F);
  CHECK(after.share_below_30 <= 0.5 * before.share_below_30);
  CHECK(after.radius_ratio_mean > before.radius_ratio_mean);
  CHECK(flips(noisy, r.V, c.F) == 0);
}

TEST_CASE(
    "improve: with a reference, sharp coarse edges are creases only where the reference is sharp") {
  // An octahedron on the unit sphere: every dihedral angle is 109.5 degrees
  // (normals 70.5 degrees apart), but the reference sphere is smooth there. A
  // tenth of the way into the faces its normals differ by 18 degrees (at a
  // quarter of the way, 50: the test close to the edge is what tells them apart).
  VF octa;
  octa.V.resize(6, 3);
  octa.V << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  octa.F.resize(8, 3);
  octa.F << 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5;
  const ImproveOptions o{.feature_angle = 45, .max_error_growth = 0};
  const ImproveResult alone = improve(octa.V, octa.F, o);
  CHECK(alone.report.crease_edges == 12);  // without a reference every edge is sharp
  CHECK(alone.report.pinned == 6);
  const VF sphere = fixtures::icosphere(5);
  const ReferenceSurface smooth(sphere.V, sphere.F);
  const ImproveResult on_sphere = improve(octa.V, octa.F, o, {}, &smooth);
  CHECK(on_sphere.report.crease_edges == 0);
  CHECK(on_sphere.report.pinned == 0);

  // a coarse cube against a dense cube: all 12 x 2 coarse edges of the cube's
  // edges are creases, its 8 corners pinned
  const VF coarse = fixtures::corner_cube(2, 2.0), dense = fixtures::corner_cube(16, 2.0);
  const ReferenceSurface box(dense.V, dense.F);
  const ImproveResult on_box = improve(coarse.V, coarse.F, {.feature_angle = 45}, {}, &box);
  CHECK(on_box.report.crease_edges == 12 * 2);
  CHECK(on_box.report.pinned == 8);
  // and against the smooth sphere (a rounded box would be the same) none are
  const VF big = fixtures::icosphere(5, std::sqrt(3.0));
  VF centred = coarse;
  for (Eigen::Index i = 0; i < centred.V.rows(); ++i) {
    centred.V.row(i).array() -= 1.0;
    centred.V.row(i) *= std::sqrt(3.0) / centred.V.row(i).norm();  // onto the sphere
  }
  const ReferenceSurface round(big.V, big.F);
  const ImproveOptions loose{.feature_angle = 30, .max_error_growth = 0};
  // alone, the 24 edges along the cube's edges and the 24 face diagonals are sharp
  CHECK(improve(centred.V, centred.F, loose).report.crease_edges == 48);
  CHECK(improve(centred.V, centred.F, loose, {}, &round).report.crease_edges == 0);
}

TEST_CASE("improve: borders are pinned, or slide along the border with lock_border off") {
  VF g = fixtures::grid(16, 16);
  // irregular interior and border spacing: a smooth warp of x and y
  Positions warped = g.V;
  for (Eigen::Index i = 0; i < g.V.rows(); ++i) {
    const double x = g.V(i, 0), y = g.V(i, 1);
    warped(i, 0) = x * x * (3 - 2 * x) * 0.7 + 0.3 * x;
    warped(i, 1) = y + 0.25 * std::sin(M_PI * y) * std::sin(M_PI * x);
  }
  const ImproveResult locked = improve(warped, g.F, {});
  // (the border spacing is the solve's: the polish trades it for rounder triangles)
  const ImproveResult sliding = improve(warped, g.F, {.lock_border = false, .polish = false});
  double locked_move = 0, off_border = 0, corner_move = 0;
  int border_moved = 0;
  for (Eigen::Index i = 0; i < g.V.rows(); ++i) {
    const double x = g.V(i, 0), y = g.V(i, 1);
    const bool border = x == 0 || y == 0 || x == 1 || y == 1;
    if (!border) continue;
    locked_move = std::max(locked_move, (locked.V.row(i) - warped.row(i)).norm());
    const Eigen::RowVector3d p = sliding.V.row(i);
    if ((p - warped.row(i)).norm() > 1e-6) ++border_moved;
    // on the same side of the unit square as before
    const double d = (x == 0 || x == 1) ? std::abs(p.x() - x) : std::abs(p.y() - y);
    off_border = std::max(off_border, d + std::abs(p.z()));
    if ((x == 0 || x == 1) && (y == 0 || y == 1))
      corner_move = std::max(corner_move, (p - warped.row(i)).norm());
  }
  CHECK(locked_move == 0.0);
  CHECK(border_moved > 20);
  CHECK(off_border < 1e-12);
  CHECK(corner_move == 0.0);  // corners of the border curve are pinned
  const TriangleQuality before = quality(warped, g.F);
  CHECK(quality(locked.V, g.F).radius_ratio_mean > before.radius_ratio_mean);
  CHECK(quality(sliding.V, g.F).radius_ratio_mean > before.radius_ratio_mean);
  // sliding evens out the spacing along the border (the bottom side y = 0)
  auto spacing_spread = [&](const Positions& P) {
    double lo = 1e9, hi = 0;
    for (int i = 0; i < 16; ++i) {
      const double l = (P.row(i + 1) - P.row(i)).norm();
      lo = std::min(lo, l);
      hi = std::max(hi, l);
    }
    return hi / lo;
  };
  MESSAGE("border spacing max/min: " << spacing_spread(warped) << " -> "
                                     << spacing_spread(sliding.V));
  CHECK(spacing_spread(sliding.V) < 0.7 * spacing_spread(warped));
}

TEST_CASE("improve: no flipped faces even when the unconstrained solve folds") {
  // Weak fidelity, no projection and no error control on a strongly
  // non-uniform simplified mesh: the raw solve folds some faces, the repair
  // rounds must remove every fold.
  const VF dense = bumpy_sphere(4);
  const SimplifyResult s = simplify(dense.V, dense.F, {.ratio = 0.04, .max_distance = 0.0});
  ImproveOptions o{.shape = ShapeTargets::zero,
                   .fidelity = 1e-3,
                   .curve_fidelity = 1e-3,
                   .projection = Projection::none,
                   .max_normal_change = 30};
  const ImproveResult r = improve(s.V, s.F, o);
  MESSAGE("bad faces after the first solve: " << r.report.bad_faces_initial << ", rounds "
                                              << r.report.repair_rounds << ", restored "
                                              << r.report.restored_vertices);
  CHECK(r.report.bad_faces_initial > 0);
  CHECK(r.report.bad_faces_final == 0);
  // no face turned by more than 30 degrees
  const TriMesh a = make_trimesh(s.V, s.F), b = make_trimesh(r.V, s.F);
  CHECK(flipped_triangles(a, b).flipped == 0);
  for (Eigen::Index f = 0; f < s.F.rows(); ++f) {
    const Eigen::Vector3d n0 =
        (s.V.row(s.F(f, 1)) - s.V.row(s.F(f, 0))).cross(s.V.row(s.F(f, 2)) - s.V.row(s.F(f, 0)));
    const Eigen::Vector3d n1 =
        (r.V.row(s.F(f, 1)) - r.V.row(s.F(f, 0))).cross(r.V.row(s.F(f, 2)) - r.V.row(s.F(f, 0)));
    CHECK(n0.dot(n1) > std::cos(30 * M_PI / 180) * n0.norm() * n1.norm());
  }
}

TEST_CASE("improve: shape targets keep the shape, zero targets shrink it") {
  const VF dense = bumpy_sphere(4);
  const SimplifyResult s = simplify(dense.V, dense.F, {.ratio = 0.1});
  ImproveOptions o{.projection = Projection::none};
  o.shape = ShapeTargets::zero;
  const ImproveResult zero = improve(s.V, s.F, o);
  o.shape = ShapeTargets::uniform_normal;
  const ImproveResult normal = improve(s.V, s.F, o);
  o.shape = ShapeTargets::cotangent;
  const ImproveResult cot = improve(s.V, s.F, o);
  const double v0 = measure(make_trimesh(s.V, s.F)).volume;
  const double vz = measure(make_trimesh(zero.V, s.F)).volume,
               vn = measure(make_trimesh(normal.V, s.F)).volume,
               vc = measure(make_trimesh(cot.V, s.F)).volume;
  MESSAGE("volume " << v0 << ": zero " << vz << ", uniform_normal " << vn << ", cotangent " << vc);
  CHECK(std::abs(vz / v0 - 1) > 0.01);
  CHECK(std::abs(vn / v0 - 1) < 0.2 * std::abs(vz / v0 - 1));
  CHECK(std::abs(vc / v0 - 1) < 0.35 * std::abs(vz / v0 - 1));
}

TEST_CASE("improve: the second solve with projected targets (project_and_resolve)") {
  const VF dense = bumpy_sphere(5);
  const SimplifyResult s =
      simplify(dense.V, dense.F, {.ratio = 0.05, .min_angle = 15, .max_valence = 8});
  const ReferenceSurface reference(dense.V, dense.F);
  const ImproveResult once = improve(s.V, s.F, {.projection = Projection::project}, {}, &reference);
  const ImproveResult twice =
      improve(s.V, s.F, {.projection = Projection::project_and_resolve}, {}, &reference);
  CHECK(twice.report.output_error <= twice.report.error_bound * (1 + 1e-9));
  CHECK(quality(twice.V, s.F).radius_ratio_mean >= 0.85);
  CHECK(flips(s.V, twice.V, s.F) == 0);
  MESSAGE("radius ratio once " << quality(once.V, s.F).radius_ratio_mean << ", twice "
                               << quality(twice.V, s.F).radius_ratio_mean);
}

TEST_CASE("improve: pinned vertices and extra curve edges") {
  VF g = fixtures::grid(10, 10);
  Positions W = g.V;
  for (Eigen::Index i = 0; i < W.rows(); ++i) W(i, 0) = std::pow(g.V(i, 0), 1.6);
  std::vector<bool> pinned(static_cast<std::size_t>(W.rows()), false);
  pinned[60] = true;
  // the row y = 0.5 as a curve: its vertices slide along x only
  std::vector<std::array<int, 2>> curve;
  for (int i = 0; i < 10; ++i) curve.push_back({5 * 11 + i, 5 * 11 + i + 1});
  const ImproveResult r = improve(W, g.F, {}, {.pinned = pinned, .curve_edges = curve});
  CHECK((r.V.row(60) - W.row(60)).norm() == 0.0);
  for (int i = 1; i < 10; ++i) CHECK(r.V(5 * 11 + i, 1) == doctest::Approx(0.5).epsilon(1e-12));
  CHECK(r.report.curve_vertices >= 8);
}

TEST_CASE("improve: bad options and inputs are InvalidArgument") {
  const VF s = fixtures::icosphere(1);
  CHECK_THROWS_AS(improve(s.V, s.F, {.fidelity = 0, .barycenter = 0}), InvalidArgument);
  CHECK_THROWS_AS(improve(s.V, s.F, {.fidelity = -1}), InvalidArgument);
  CHECK_THROWS_AS(improve(s.V, s.F, {.density = 2}), InvalidArgument);
  CHECK_THROWS_AS(improve(s.V, s.F, {.feature_angle = 200}), InvalidArgument);
  CHECK_THROWS_AS(improve(s.V, s.F, {.repair_factor = 1}), InvalidArgument);
  CHECK_THROWS_AS(improve(s.V, s.F, {.max_error_growth = -1}), InvalidArgument);
  CHECK_THROWS_AS(improve(s.V, s.F, {}, {.pinned = std::vector<bool>(2, false)}), InvalidArgument);
  CHECK_THROWS_AS(improve(s.V, s.F, {}, {.curve_edges = {{0, 500}}}), InvalidArgument);
  CHECK_THROWS_AS(improve(s.V, s.F, {.polish_angle = 0}), InvalidArgument);
  CHECK_THROWS_AS(improve(s.V, s.F, {.polish_angle = 60}), InvalidArgument);
  CHECK_THROWS_AS(improve(s.V, s.F, {.polish_ratio = 1.5}), InvalidArgument);
  CHECK_THROWS_AS(improve(s.V, s.F, {.polish_weight = -1}), InvalidArgument);
  CHECK_THROWS_AS(improve(s.V, s.F, {.polish_sweeps = -1}), InvalidArgument);
  Triangles bad = s.F;
  bad(1, 2) = -1;
  CHECK_THROWS_AS(improve(s.V, bad, {}), InvalidArgument);
  CHECK_THROWS_AS(ReferenceSurface(s.V, Triangles(0, 3)), InvalidArgument);
}

TEST_CASE("improve: a simplified CAD-like box keeps creases and corners, halves the skinny share") {
  // The box [0, 2] x [0, 1] x [0, 0.5] (flat faces, 12 sharp creases, 8
  // corners), simplified with the quality guards and the flat-region flips.
  Eigen::Matrix3d S = Eigen::Vector3d(2.0, 1.0, 0.5).asDiagonal();
  const VF dense = fixtures::transformed(fixtures::corner_cube(12), S);
  const SimplifyResult s = simplify(
      dense.V, dense.F, {.ratio = 0.2, .min_angle = 15, .max_valence = 8, .flip_angle = 1});
  CHECK(s.report.flips > 0);
  const ReferenceSurface reference(dense.V, dense.F);
  const ImproveResult r = improve(s.V, s.F, {}, {}, &reference);
  const TriangleQuality before = quality(s.V, s.F), after = quality(r.V, s.F);
  MESSAGE("box: share < 30 deg " << before.share_below_30 << " -> " << after.share_below_30
                                 << ", radius ratio " << before.radius_ratio_mean << " -> "
                                 << after.radius_ratio_mean);
  CHECK(after.share_below_30 <= 0.5 * before.share_below_30);
  CHECK(after.radius_ratio_mean >= before.radius_ratio_mean + 0.05);
  CHECK(flips(s.V, r.V, s.F) == 0);
  CHECK(r.report.pinned == 8);
  CHECK(r.report.curve_vertices > 0);
  // corners exactly kept; crease vertices keep the two coordinates of their
  // crease line and every vertex stays on the box surface (tolerance 1e-9 of
  // the diagonal); at least one crease vertex slid along its crease
  const Eigen::Vector3d hi(2.0, 1.0, 0.5);
  const double tol = 1e-9 * hi.norm();
  double corner_move = 0, crease_off = 0, surface_off = 0, crease_slide = 0;
  int corners = 0;
  for (Eigen::Index i = 0; i < s.V.rows(); ++i) {
    int on = 0;
    for (int k = 0; k < 3; ++k)
      on += (std::abs(s.V(i, k)) < 1e-12 || std::abs(s.V(i, k) - hi(k)) < 1e-12) ? 1 : 0;
    const Eigen::RowVector3d p = r.V.row(i);
    if (on == 3) {
      ++corners;
      corner_move = std::max(corner_move, (p - s.V.row(i)).norm());
    }
    if (on == 2) {
      for (int k = 0; k < 3; ++k)
        if (std::abs(s.V(i, k)) < 1e-12 || std::abs(s.V(i, k) - hi(k)) < 1e-12)
          crease_off = std::max(crease_off, std::abs(p(k) - s.V(i, k)));
      crease_slide = std::max(crease_slide, (p - s.V.row(i)).norm());
    }
    double d = std::numeric_limits<double>::infinity();  // distance to the nearest side
    for (int k = 0; k < 3; ++k) d = std::min({d, std::abs(p(k)), std::abs(p(k) - hi(k))});
    surface_off = std::max(surface_off, d);
  }
  MESSAGE("corner " << corner_move << " crease " << crease_off << " surface " << surface_off
                    << " crease slide " << crease_slide);
  CHECK(corners == 8);
  CHECK(corner_move == 0.0);
  CHECK(crease_off < tol);
  CHECK(surface_off < tol);
  CHECK(crease_slide > 1e-3);
  const double h = surface_distance(make_trimesh(dense.V, dense.F), make_trimesh(r.V, s.F),
                                    {.edge_midpoints = true, .face_centroids = true})
                       .hausdorff;
  CHECK(h < tol);
}

namespace {

// simplify (guards, then the given flips) + improve against the dense mesh:
// the quality and distance numbers of issue #5's targets
struct CadRun {
  TriangleQuality simplified, improved;
  double h_simplified = 0, h_improved = 0;  // two-sided, relative to the diagonal
  std::size_t flipped = 0, flips = 0;
};

CadRun cad_run(const VF& dense, double ratio, double flip_angle, double flip_error_growth,
               bool crease_refine = false, bool polish = true) {
  SimplifyOptions so{.ratio = ratio, .min_angle = 15, .max_valence = 8, .flip_angle = flip_angle};
  so.max_distance = 0.0;  // at the face target
  so.flip_error_growth = flip_error_growth;
  so.crease_refine = crease_refine;
  so.crease_angle = 40;  // the beveled box's chamfers meet the sides at 45 degrees
  const SimplifyResult s = simplify(dense.V, dense.F, so);
  const ReferenceSurface reference(dense.V, dense.F);
  const ImproveResult r = improve(s.V, s.F, {.polish = polish}, {}, &reference);
  const TriMesh original = make_trimesh(dense.V, dense.F);
  const double diagonal = bounding_box_diagonal(original);
  CadRun c;
  c.simplified = quality(s.V, s.F);
  c.improved = quality(r.V, s.F);
  const DistanceOptions sd{.edge_midpoints = true, .face_centroids = true};
  c.h_simplified = surface_distance(original, make_trimesh(s.V, s.F), sd).hausdorff / diagonal;
  c.h_improved = surface_distance(original, make_trimesh(r.V, s.F), sd).hausdorff / diagonal;
  c.flipped = flips(s.V, r.V, s.F);
  c.flips = s.report.flips;
  return c;
}

void report(const std::string& name, const CadRun& flat, const CadRun& bounded) {
  MESSAGE(name << ": guards + flat flips: <30 " << flat.simplified.share_below_30 << " -> "
               << flat.improved.share_below_30 << ", RR " << flat.improved.radius_ratio_mean
               << ", H " << flat.h_simplified << " -> " << flat.h_improved << "; error-bounded ("
               << bounded.flips << " flips): <30 " << bounded.simplified.share_below_30 << " -> "
               << bounded.improved.share_below_30 << ", RR " << bounded.improved.radius_ratio_mean
               << ", H " << bounded.h_simplified << " -> " << bounded.h_improved);
}

}  // namespace

TEST_CASE("improve: CAD fixtures with error-bounded flips (box, capped cylinder, beveled box)") {
  // Issue #5's targets after improve against the simplifier's output: the
  // share under 30 degrees halved, a high mean radius ratio, no flipped face,
  // the two-sided distance at most 10% above the simplifier's own.
  const Eigen::Matrix3d S = Eigen::Vector3d(2.0, 1.0, 0.5).asDiagonal();
  const VF box = fixtures::transformed(fixtures::corner_cube(12), S);
  const VF cylinder = fixtures::capped_cylinder(0.5, 2.0, 64, 32, 12);
  // chamfer strips 0.24 wide between sharp creases, sides 1 to 4 long
  const VF beveled = fixtures::beveled_box(24, Eigen::Vector3d(2.0, 1.0, 0.5), 4.0 / 24);
  for (double ratio : {0.05, 0.2}) {
    CAPTURE(ratio);
    auto common = [](const CadRun& c) {
      CHECK(c.flipped == 0);
      CHECK(c.h_improved <= 1.1 * c.h_simplified + 1e-5);
    };
    {
      // flat faces only: the simplifier's error is zero, so the error-bounded
      // flips are the flat ones
      const CadRun flat = cad_run(box, ratio, 1, 0), bounded = cad_run(box, ratio, 30, 1);
      report("box", flat, bounded);
      for (const CadRun* c : {&flat, &bounded}) {
        common(*c);
        CHECK(c->improved.share_below_30 <= 0.5 * c->simplified.share_below_30);
        CHECK(c->improved.radius_ratio_mean >= 0.78);
        CHECK(c->h_simplified < 1e-9);
      }
      CHECK(bounded.improved.share_below_30 == doctest::Approx(flat.improved.share_below_30));
    }
    {
      // the side's anisotropic QEM strips: only the flips that reach curved
      // faces fix them, within the decimation's own error
      const CadRun flat = cad_run(cylinder, ratio, 1, 0), bounded = cad_run(cylinder, ratio, 30, 1);
      report("capped cylinder", flat, bounded);
      common(flat);
      common(bounded);
      CHECK(bounded.flips > flat.flips);
      CHECK(bounded.h_simplified <= 1.1 * flat.h_simplified);
      CHECK(bounded.simplified.share_below_30 < 0.75 * flat.simplified.share_below_30);
      CHECK(bounded.improved.share_below_30 <= 0.5 * bounded.simplified.share_below_30);
      CHECK(bounded.improved.share_below_30 <= 0.5 * flat.improved.share_below_30);
      CHECK(bounded.improved.radius_ratio_mean >= (ratio < 0.1 ? 0.78 : 0.85));
      // what the flat flips leave (the solve alone: RR < 0.7; polished 0.71-0.73)
      CHECK(flat.improved.radius_ratio_mean < bounded.improved.radius_ratio_mean - 0.08);
      CHECK(cad_run(cylinder, ratio, 1, 0, false, false).improved.radius_ratio_mean < 0.7);
    }
    {
      // narrow flat strips from crease to crease: zero error and no curved
      // faces, so the flips change little; the crease vertices are spaced
      // by the collapse order, not by the strip width, and improve cannot
      // fatten a strip's triangles (known limit, docs/benchmarks/improve.md)
      const CadRun flat = cad_run(beveled, ratio, 1, 0), bounded = cad_run(beveled, ratio, 30, 1);
      report("beveled box", flat, bounded);
      const CadRun refined = cad_run(beveled, ratio, 30, 1, true);
      report("beveled box, crease refinement", flat, refined);
      common(refined);
      // the guards stop the compensating collapses a few faces short (5%: 354
      // for 346), and the pass costs distance on the curved corners (5%: H
      // 0.0070 -> 0.0096 of the diagonal; docs/simplify-improve.md)
      CHECK(refined.simplified.triangles <= 1.05 * bounded.simplified.triangles);
      CHECK(refined.h_simplified <= 1.4 * bounded.h_simplified + 1e-9);
      if (ratio < 0.1) {  // measured: <30 0.321 -> 0.155, RR 0.739 -> 0.815
        CHECK(refined.improved.share_below_30 <= 0.6 * bounded.improved.share_below_30);
        CHECK(refined.improved.radius_ratio_mean >= bounded.improved.radius_ratio_mean + 0.05);
      } else {
        // the solve alone: the refinement gains 0.02 of RR (measured 0.679 ->
        // 0.697); polished, both reach 0.788-0.789
        const CadRun b0 = cad_run(beveled, ratio, 30, 1, false, false),
                     r0 = cad_run(beveled, ratio, 30, 1, true, false);
        MESSAGE("beveled box, solve alone: RR " << b0.improved.radius_ratio_mean << " -> "
                                                << r0.improved.radius_ratio_mean);
        CHECK(r0.improved.share_below_30 <= b0.improved.share_below_30);
        CHECK(r0.improved.radius_ratio_mean >= b0.improved.radius_ratio_mean + 0.01);
        CHECK(refined.improved.radius_ratio_mean >= bounded.improved.radius_ratio_mean - 0.005);
      }
      for (const CadRun* c : {&flat, &bounded}) {
        common(*c);
        CHECK(c->improved.share_below_30 <= 0.8 * c->simplified.share_below_30);
        CHECK(c->improved.radius_ratio_mean >= 0.65);
        CHECK(c->improved.radius_ratio_mean > c->simplified.radius_ratio_mean + 0.03);
      }
    }
  }
}

TEST_CASE("improve: the polish rounds the worst triangles within the error bound") {
  // A capped cylinder decimated with the flat flips only: QEM's anisotropic
  // strips on the side, which the uniform Laplacian keeps (a stretched
  // regular grid is its own equilibrium). The polish moves the vertices of
  // the worst triangles on their own: rounder triangles, the same distance,
  // no flipped face, rim vertices on their rims.
  const VF dense = fixtures::capped_cylinder(0.5, 2.0, 64, 32, 12);
  SimplifyOptions so{.ratio = 0.2, .min_angle = 15, .max_valence = 8, .flip_angle = 1};
  const SimplifyResult s = simplify(dense.V, dense.F, so);
  const ReferenceSurface reference(dense.V, dense.F);
  const ImproveResult off = improve(s.V, s.F, {.polish = false}, {}, &reference);
  const ImproveResult none = improve(s.V, s.F, {.polish_sweeps = 0}, {}, &reference);
  const ImproveResult on = improve(s.V, s.F, {}, {}, &reference);
  const TriangleQuality q_s = quality(s.V, s.F), q_off = quality(off.V, s.F),
                        q_on = quality(on.V, s.F);
  const TriMesh original = make_trimesh(dense.V, dense.F);
  const DistanceOptions sd{.edge_midpoints = true, .face_centroids = true};
  const double h_s = surface_distance(original, make_trimesh(s.V, s.F), sd).hausdorff;
  const double h_on = surface_distance(original, make_trimesh(on.V, s.F), sd).hausdorff;
  MESSAGE("capped cylinder 20%: <30 "
          << q_s.share_below_30 << " -> " << q_off.share_below_30 << " (solve) -> "
          << q_on.share_below_30 << " (polished), RR " << q_s.radius_ratio_mean << " -> "
          << q_off.radius_ratio_mean << " -> " << q_on.radius_ratio_mean << ", H " << h_s << " -> "
          << h_on << ", " << on.report.polished_vertices << " polished, " << on.report.polish_undone
          << " undone");
  CHECK(off.report.polished_vertices == 0);
  CHECK(off.V == none.V);  // no sweep is no polish
  // without a projection nothing is moved onto the surface, so no polish either
  CHECK(improve(s.V, s.F, {.projection = Projection::none}, {}, &reference)
            .report.polished_vertices == 0);
  CHECK(on.report.polished_vertices > 20);
  CHECK(on.report.polish_undone < on.report.polished_vertices);
  CHECK(q_on.radius_ratio_mean >= q_off.radius_ratio_mean + 0.02);
  CHECK(q_on.share_below_30 <= 0.8 * q_off.share_below_30);
  CHECK(q_on.min_angle_mean > q_off.min_angle_mean);
  CHECK(flips(s.V, on.V, s.F) == 0);
  // the error bound holds: improve's own two-sided measure and a denser one
  CHECK(on.report.output_error <= on.report.error_bound * (1 + 1e-12));
  CHECK(h_on <= 1.1 * h_s);
  // every vertex is on the cylinder or a cap; rim vertices stay on their rim
  // plane (curve vertices move along the simplified rim polygon)
  int rim = 0;
  for (Eigen::Index i = 0; i < on.V.rows(); ++i) {
    const Eigen::RowVector3d p = on.V.row(i), p0 = s.V.row(i);
    const double r = std::hypot(p.x(), p.y()), z = p.z();
    const bool on_side = std::abs(r - 0.5) < 2 * h_s,
               on_cap = std::abs(z) < 1e-9 || std::abs(z - 2.0) < 1e-9;
    CHECK((on_side || on_cap));
    const bool was_rim = std::abs(std::hypot(p0.x(), p0.y()) - 0.5) < 1e-9 &&
                         (std::abs(p0.z()) < 1e-9 || std::abs(p0.z() - 2.0) < 1e-9);
    if (was_rim) {
      ++rim;
      CHECK(std::abs(z - p0.z()) < 1e-9);
    }
  }
  CHECK(rim > 8);
  // without a reference the polish bounds the distance to the input surface
  const ImproveResult own = improve(s.V, s.F, {.max_deviation = 0.002});
  CHECK(own.report.polished_vertices > 0);
  CHECK(own.report.output_error <= own.report.error_bound * (1 + 1e-12));
  CHECK(quality(own.V, s.F).radius_ratio_mean >
        quality(improve(s.V, s.F, {.max_deviation = 0.002, .polish = false}).V, s.F)
            .radius_ratio_mean);
}
