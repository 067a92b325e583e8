// The flat-array decimater of simplify()'s fast path (flat_decimater.hpp,
// simplify_flat.cpp) on meshes generated here: face targets reached, no folds,
// the measured distance within the cap, locked borders and seams kept, a
// manifold result, and a distance no worse than the OpenMesh path's.

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <utility>

#include "algorithms/simplify/simplify_steps.hpp"
#include "fairmesh/algorithms/simplify.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fixtures.hpp"

using namespace fairmesh;

namespace {

// A bumpy sphere: QEM has real choices to make (a round sphere is too easy).
fixtures::VF bumpy_sphere(int level) {
  fixtures::VF m = fixtures::icosphere(level);
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    const Eigen::Vector3d p = m.V.row(i).transpose();
    const double r = 1.0 + 0.08 * std::sin(5 * p.x()) * std::cos(4 * p.y()) + 0.04 * p.z() * p.z();
    m.V.row(i) = r * p.transpose();
  }
  return m;
}

// A wavy grid (a sheet with a border).
fixtures::VF wavy_grid(int n) {
  fixtures::VF g = fixtures::grid(n, n);
  for (Eigen::Index i = 0; i < g.V.rows(); ++i)
    g.V(i, 2) = 0.05 * std::sin(6 * g.V(i, 0)) * std::cos(5 * g.V(i, 1));
  return g;
}

// The two-sided distance as `fairmesh compare` samples it (another random
// stream than simplify's own), relative to the input's diagonal.
double measured(const fixtures::VF& in, const SimplifyResult& r) {
  return surface_distance(make_trimesh(in.V, in.F), make_trimesh(r.V, r.F),
                          {.seed = 777, .edge_midpoints = true, .face_centroids = true})
      .hausdorff_relative;
}

// Every directed edge once, every undirected edge in at most two faces, no
// face with repeated corners.
bool manifold(const Triangles& F) {
  std::set<std::pair<int, int>> directed;
  std::map<std::pair<int, int>, int> undirected;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      if (a == b || !directed.insert({a, b}).second) return false;
      if (++undirected[std::minmax(a, b)] > 2) return false;
    }
  return true;
}

}  // namespace

TEST_CASE("flat decimater: the defaults take the fast path, the other options OpenMesh's") {
  SimplifyOptions o;
  CHECK(detail::fast_path_supported(o));
  o.target = SimplifyTarget::faces;
  CHECK(detail::fast_path_supported(o));
  for (auto set : {+[](SimplifyOptions& x) { x.target = SimplifyTarget::error; },
                   +[](SimplifyOptions& x) { x.min_angle = 15; },
                   +[](SimplifyOptions& x) { x.max_valence = 8; },
                   +[](SimplifyOptions& x) { x.flip_angle = 30; },
                   +[](SimplifyOptions& x) { x.crease_refine = true; },
                   +[](SimplifyOptions& x) { x.remesh_iterations = 5; }}) {
    SimplifyOptions q;
    set(q);
    CHECK_FALSE(detail::fast_path_supported(q));
  }
}

TEST_CASE("flat decimater: a closed surface reaches its face target, unfolded, within the cap") {
  const fixtures::VF in = bumpy_sphere(4);  // 5120 faces
  for (double ratio : {0.5, 0.1, 0.02}) {
    CAPTURE(ratio);
    SimplifyOptions o;
    o.ratio = ratio;
    o.max_distance = 0;  // the face target alone
    const SimplifyResult r = simplify(in.V, in.F, o);
    const auto target = static_cast<std::size_t>(std::llround(ratio * 5120));
    CHECK(r.report.output_faces <= target);
    CHECK(r.report.output_faces + 2 >= target);  // a collapse removes two faces
    CHECK(r.report.collapses == (5120 - r.report.output_faces) / 2);
    CHECK(r.report.folds == 0);
    CHECK(manifold(r.F));
    // a closed genus-0 surface stays one: V - E + F = 2 with E = 3F/2
    CHECK(static_cast<Eigen::Index>(r.V.rows()) - r.F.rows() / 2 == 2);
    CHECK(r.report.hausdorff_relative == doctest::Approx(measured(in, r)).epsilon(0.1));
  }
  // with the default cap: the measured distance holds it
  SimplifyOptions o;
  o.ratio = 0.01;
  const SimplifyResult r = simplify(in.V, in.F, o);
  CHECK(r.report.hausdorff_relative <= o.max_distance);
  CHECK(measured(in, r) <= 1.1 * o.max_distance);
  CHECK(r.report.folds == 0);
  CHECK(r.report.distance_limited);
  CHECK(r.report.output_faces > 51);
}

TEST_CASE("flat decimater: locked borders keep every border vertex where it was") {
  const fixtures::VF in = wavy_grid(24);  // 1152 faces, 96 border vertices
  SimplifyOptions o;
  o.ratio = 0.1;
  o.max_distance = 0;
  const SimplifyResult r = simplify(in.V, in.F, o);
  CHECK(r.report.locked_vertices == 96);
  CHECK(r.report.folds == 0);
  CHECK(manifold(r.F));
  const auto border_kept = [&](const SimplifyResult& x) {
    const std::set<int> kept(x.vertex_origin.begin(), x.vertex_origin.end());
    int n = 0;
    for (Eigen::Index i = 0; i < in.V.rows(); ++i) {
      const double px = in.V(i, 0), py = in.V(i, 1);
      if (px == 0 || px == 1 || py == 0 || py == 1) n += kept.count(static_cast<int>(i)) ? 1 : 0;
    }
    return n;
  };
  CHECK(border_kept(r) == 96);
  int moved = 0;  // kept vertices do not move
  for (std::size_t i = 0; i < r.vertex_origin.size(); ++i)
    moved += r.V.row(static_cast<Eigen::Index>(i)) == in.V.row(r.vertex_origin[i]) ? 0 : 1;
  CHECK(moved == 0);
  // unlocked: the border is simplified along itself (its corners stay)
  o.lock_border = false;
  const SimplifyResult u = simplify(in.V, in.F, o);
  CHECK(border_kept(u) < 96);
  CHECK(border_kept(u) >= 4);
  CHECK(u.report.output_faces <= 115);
  CHECK(u.report.folds == 0);
  CHECK(manifold(u.F));
}

TEST_CASE("flat decimater: a UV seam keeps its wedges on their sides") {
  // the seam at x = 0.5 (column 12 of 24): corners left of it (face centroid
  // x < 0.5) carry wedge 2 v, right of it 2 v + 1 on the seam's vertices
  const fixtures::VF in = wavy_grid(24);
  const auto on_seam = [&](int v) { return std::abs(in.V(v, 0) - 0.5) < 1e-12; };
  SimplifyConstraints c;
  c.corner_wedges.resize(in.F.rows(), 3);
  int seam_vertices = 0;
  for (Eigen::Index i = 0; i < in.V.rows(); ++i) seam_vertices += on_seam(static_cast<int>(i));
  for (Eigen::Index f = 0; f < in.F.rows(); ++f) {
    const double cx = (in.V(in.F(f, 0), 0) + in.V(in.F(f, 1), 0) + in.V(in.F(f, 2), 0)) / 3;
    for (int k = 0; k < 3; ++k) {
      const int v = in.F(f, k);
      c.corner_wedges(f, k) = 2 * v + (on_seam(v) && cx > 0.5 ? 1 : 0);
    }
  }
  SimplifyOptions o;
  o.ratio = 0.1;
  o.max_distance = 0;
  const SimplifyResult r = simplify(in.V, in.F, o, c);
  CHECK(r.report.seam_edges == 24);
  CHECK(r.report.folds == 0);
  CHECK(manifold(r.F));
  std::map<int, std::set<int>> wedges_of;  // output vertex -> its wedges
  int foreign = 0, wrong_side = 0;
  for (Eigen::Index f = 0; f < r.F.rows(); ++f) {
    const double cx = (r.V(r.F(f, 0), 0) + r.V(r.F(f, 1), 0) + r.V(r.F(f, 2), 0)) / 3;
    for (int k = 0; k < 3; ++k) {
      const int v = r.vertex_origin[static_cast<std::size_t>(r.F(f, k))];
      const int w = r.corner_wedges(f, k);
      foreign += w / 2 != v ? 1 : 0;  // a corner's wedge is its own vertex's
      wrong_side += w != 2 * v + (on_seam(v) && cx > 0.5 ? 1 : 0) ? 1 : 0;
      wedges_of[v].insert(w);
    }
  }
  CHECK(foreign == 0);
  CHECK(wrong_side == 0);
  // the seam is still there: its vertices keep two wedges, its ends and some of it remain
  int split = 0;
  for (const auto& [v, ws] : wedges_of) split += ws.size() == 2 ? 1 : 0;
  CHECK(split >= 2);
  CHECK(split < seam_vertices);  // collapsed along the seam
}

TEST_CASE("flat decimater: as close to the input as the OpenMesh path") {
  // one ratio's maximum is a tie-breaking lottery (measured per ratio: 0.8x to
  // 1.2x either way); over a sweep the two agree
  const fixtures::VF in = bumpy_sphere(4);
  double h_flat = 0, h_om = 0, rms_flat = 0, rms_om = 0;
  for (double ratio : {0.2, 0.1, 0.05, 0.02}) {
    CAPTURE(ratio);
    SimplifyOptions o;
    o.ratio = ratio;
    o.max_distance = 0;
    const Progress progress;
    const SimplifyResult flat =
        detail::simplify_held(in.V, in.F, o, {}, progress, detail::Decimator::automatic);
    const SimplifyResult om =
        detail::simplify_held(in.V, in.F, o, {}, progress, detail::Decimator::openmesh);
    CHECK(flat.report.output_faces == om.report.output_faces);
    CHECK(flat.report.folds == 0);
    h_flat += measured(in, flat);
    h_om += measured(in, om);
    rms_flat += flat.report.rms_relative;
    rms_om += om.report.rms_relative;
  }
  MESSAGE("Hausdorff sums: flat " << h_flat << ", OpenMesh " << h_om << "; RMS sums " << rms_flat
                                  << ", " << rms_om);
  CHECK(h_flat <= 1.05 * h_om);
  CHECK(rms_flat <= 1.05 * rms_om);
}
