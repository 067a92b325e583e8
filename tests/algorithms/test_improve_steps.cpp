// The steps of improve() on their own (lib/src/algorithms/improve/improve_steps.hpp):
// the error measurement, the classification, the curve projection, the operator
// and the face checks, on tiny meshes built in code.

#include <doctest/doctest.h>

#include <cmath>
#include <cstddef>
#include <vector>

#include "algorithms/improve/improve_steps.hpp"
#include "fairmesh/algorithms/improve.hpp"
#include "fixtures.hpp"

using namespace fairmesh;
using namespace fairmesh::improve_steps;

namespace {

std::size_t count_kind(const Classification& features, VertexKind kind) {
  std::size_t count = 0;
  for (VertexKind k : features.kind) count += k == kind ? 1 : 0;
  return count;
}

std::size_t count_marked(const std::vector<bool>& mark) {
  std::size_t count = 0;
  for (bool m : mark) count += m ? 1 : 0;
  return count;
}

}  // namespace

TEST_CASE("improve steps: the measure of a unit square lifted by h is h, both ways") {
  const double h = 0.25;
  const fixtures::VF flat = fixtures::grid(1, 1);
  fixtures::VF lifted = flat;
  lifted.V.col(2).setConstant(h);

  const ReferenceSurface surface(flat.V, flat.F);
  ErrorMeasure measure(surface, lifted.F, static_cast<int>(lifted.V.rows()), 1);
  // spacing: the mean of four unit edges and a diagonal; each face then has a
  // grid of 2 (three edge midpoints) plus its centroid
  CHECK(measure.sample_spacing() == doctest::Approx((4.0 + std::sqrt(2.0)) / 5.0));
  CHECK(measure.reference_samples().rows() == 4 + 2 * 4);
  CHECK(samples_per_face(2) == 4);
  CHECK(measure.measure(lifted.V, 0.0, nullptr) == doctest::Approx(h).epsilon(1e-12));
  CHECK(measure.cache().valid);

  // the reference on top, the flat square measured against it: the same h
  const ReferenceSurface above(lifted.V, lifted.F);
  ErrorMeasure down(above, flat.F, static_cast<int>(flat.V.rows()), 1);
  CHECK(down.measure(flat.V, 0.0, nullptr) == doctest::Approx(h).epsilon(1e-12));

  // the square against itself: 0
  ErrorMeasure self(surface, flat.F, static_cast<int>(flat.V.rows()), 1);
  CHECK(self.measure(flat.V, 0.0, nullptr) < 1e-12);
}

TEST_CASE("improve steps: a triangle and its subdivided copy are 0 apart") {
  fixtures::VF one;
  one.V.resize(3, 3);
  one.V << 0, 0, 0, 2, 0, 0, 0, 2, 0;
  one.F.resize(1, 3);
  one.F << 0, 1, 2;
  fixtures::VF four;  // midpoint subdivision: corners 0..2, midpoints 3 (01), 4 (12), 5 (20)
  four.V.resize(6, 3);
  four.V << 0, 0, 0, 2, 0, 0, 0, 2, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  four.F.resize(4, 3);
  four.F << 0, 3, 5, 3, 1, 4, 5, 4, 2, 3, 4, 5;

  const ReferenceSurface coarse(one.V, one.F);
  ErrorMeasure fine_to_coarse(coarse, four.F, 6, 1);
  CHECK(fine_to_coarse.measure(four.V, 0.0, nullptr) < 1e-12);

  const ReferenceSurface fine(four.V, four.F);
  ErrorMeasure coarse_to_fine(fine, one.F, 3, 1);
  CHECK(coarse_to_fine.measure(one.V, 0.0, nullptr) < 1e-12);
}

TEST_CASE("improve steps: the measure blames the vertices next to a violation, and caches") {
  const double h = 0.1;
  const fixtures::VF flat = fixtures::grid(4, 4);  // 5 x 5 vertices, 12 in the middle
  fixtures::VF bumped = flat;
  bumped.V(12, 2) = h;
  const int n = static_cast<int>(flat.V.rows());
  const ReferenceSurface surface(flat.V, flat.F);
  ErrorMeasure measure(surface, bumped.F, n, 1);

  std::vector<bool> mark(static_cast<std::size_t>(n), false);
  const double exact = measure.measure(bumped.V, 0.5 * h, &mark);
  CHECK(exact == doctest::Approx(h).epsilon(1e-12));  // at the lifted vertex itself
  CHECK(mark[12]);
  CHECK_FALSE(mark[0]);   // a corner of the square, far from the bump
  CHECK_FALSE(mark[24]);  // the opposite corner
  CHECK(count_marked(mark) < 10);

  // Nothing moved and the bound is far above: every sample is skipped and the
  // cached distances (upper bounds) come back; `exact` measures everything.
  const double cached = measure.measure(bumped.V, 10 * h, nullptr);
  CHECK(cached == doctest::Approx(h).epsilon(1e-6));
  CHECK(measure.measure(bumped.V, 10 * h, nullptr, false, true) ==
        doctest::Approx(exact).epsilon(1e-12));

  // a bound above the distance marks nothing
  std::vector<bool> none(static_cast<std::size_t>(n), false);
  measure.measure(bumped.V, 2 * h, &none, true);
  CHECK(count_marked(none) == 0);
}

TEST_CASE("improve steps: classification of a cube: 12 crease edges, 8 corners") {
  const fixtures::VF cube = fixtures::cube(1);
  const ImproveOptions options;  // feature_angle 45, min_crease_edges 4, corner_angle 30
  const Classification f = classify(cube.V, cube.F, options, {}, nullptr);
  CHECK(f.topo.edges.size() == 18);  // 12 cube edges and 6 face diagonals
  CHECK(f.crease_edges == 12);
  CHECK(f.pinned == 8);
  CHECK(f.curve_vertices == 0);
  CHECK(count_kind(f, VertexKind::pinned) == 8);
  for (const auto& c : f.curve) CHECK(c.size() == 3);

  // each cube edge in two: its midpoints slide along it, the face centres are free
  const fixtures::VF cube2 = fixtures::cube(2);
  const Classification f2 = classify(cube2.V, cube2.F, options, {}, nullptr);
  CHECK(cube2.V.rows() == 26);
  CHECK(f2.crease_edges == 24);
  CHECK(f2.pinned == 8);
  CHECK(f2.curve_vertices == 12);
  CHECK(count_kind(f2, VertexKind::free) == 6);

  // no crease detection: every vertex is free
  ImproveOptions smooth;
  smooth.feature_angle = 0;
  const Classification f3 = classify(cube2.V, cube2.F, smooth, {}, nullptr);
  CHECK(f3.crease_edges == 0);
  CHECK(count_kind(f3, VertexKind::free) == 26);

  // curves off: the midpoints are pinned too; a user pin pins a face centre
  ImproveOptions pinned_curves;
  pinned_curves.slide_curves = false;
  ImproveConstraints constraints;
  constraints.pinned.assign(26, false);
  for (std::size_t i = 0; i < 26; ++i)
    if (f2.kind[i] == VertexKind::free) {
      constraints.pinned[i] = true;
      break;
    }
  const Classification f4 = classify(cube2.V, cube2.F, pinned_curves, constraints, nullptr);
  CHECK(f4.pinned == 21);
  CHECK(f4.curve_vertices == 0);
}

TEST_CASE("improve steps: a flat grid's border is a curve, lock_border pins it") {
  const fixtures::VF g = fixtures::grid(2, 2);  // 3 x 3 vertices, 4 in the middle
  ImproveOptions options;
  const Classification locked = classify(g.V, g.F, options, {}, nullptr);
  CHECK(locked.pinned == 8);
  CHECK(locked.kind[4] == VertexKind::free);
  for (int i = 0; i < 9; ++i) CHECK(locked.on_boundary[static_cast<std::size_t>(i)] == (i != 4));

  // the operator: one free vertex with its positional row, eight pins, and no
  // shape target on a flat grid
  const Operator op = build_operator(g.V, g.F, options, locked);
  CHECK(op.constrained == std::vector<int>{4});
  CHECK(op.problem.pinned.size() == 8);
  CHECK(op.problem.vertices.size() == 1);
  CHECK(op.problem.vertices[0].weight == options.fidelity);
  CHECK(op.delta.norm() == 0.0);

  // sliding borders: the side midpoints slide, the corners turn by 90 degrees
  options.lock_border = false;
  const Classification sliding = classify(g.V, g.F, options, {}, nullptr);
  CHECK(sliding.pinned == 4);
  CHECK(sliding.curve_vertices == 4);
}

TEST_CASE("improve steps: onto_curve finds the nearest point of the polyline nearby") {
  Positions V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 2, 1, 0, 3, 1, 0;
  const std::vector<std::vector<int>> curve = {{1}, {0, 2}, {1, 3}, {2}};
  const Eigen::Vector3d a = onto_curve(V, curve, 1, Eigen::Vector3d(0.5, 0.3, 0.2));
  CHECK((a - Eigen::Vector3d(0.5, 0, 0)).norm() < 1e-15);
  // beyond the end of segment (1, 2): its end point
  const Eigen::Vector3d b = onto_curve(V, curve, 1, Eigen::Vector3d(1.5, 2.0, 0));
  CHECK((b - Eigen::Vector3d(2, 1, 0)).norm() < 1e-15);
  // a segment of its neighbour, not of vertex 1 itself
  const Eigen::Vector3d c = onto_curve(V, curve, 1, Eigen::Vector3d(2.5, 3, 0));
  CHECK((c - Eigen::Vector3d(2.5, 1, 0)).norm() < 1e-15);
}

TEST_CASE("improve steps: face checks find flipped and degenerate faces") {
  const fixtures::VF g = fixtures::grid(1, 1);  // faces (0, 1, 3) and (0, 3, 2)
  const ImproveOptions options;
  const Classification features = classify(g.V, g.F, options, {}, nullptr);
  const FaceChecks checks(g.V, g.F, features.face_normals, options);
  CHECK(checks.bad_faces(g.V).empty());
  Positions flipped = g.V;
  flipped.row(1) << 0.5, 1.5, 0;  // across the diagonal: face 0 turns over
  CHECK(checks.bad_faces(flipped) == std::vector<int>{0});
  Positions flat = g.V;
  flat.row(2) << 0.5, 0.5, 0;  // onto the diagonal: face 1 collapses to a segment
  CHECK(checks.bad_faces(flat) == std::vector<int>{1});
}
