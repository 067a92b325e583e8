// simplify()'s distance cap (SimplifyOptions::max_distance), the error target
// held as measured, and the fold count: on low-poly props, CAD-like slivers and
// smooth meshes generated here.

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "algorithms/simplify/simplify_steps.hpp"
#include "fairmesh/algorithms/simplify.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fixtures.hpp"

using namespace fairmesh;

namespace {

using fixtures::matrices;
using fixtures::VF;

// The two-sided distance as `fairmesh compare` samples it, relative to the
// input's diagonal, with another random stream than simplify's own measure.
double measured(const VF& in, const SimplifyResult& r) {
  const SurfaceDistance d =
      surface_distance(make_trimesh(in.V, in.F), make_trimesh(r.V, r.F),
                       {.seed = 12345, .edge_midpoints = true, .face_centroids = true});
  return d.hausdorff_relative;
}

std::size_t count_containing(const SimplifyReport& r, const std::string& text) {
  return static_cast<std::size_t>(
      std::count_if(r.warnings.begin(), r.warnings.end(),
                    [&](const std::string& w) { return w.find(text) != std::string::npos; }));
}

}  // namespace

TEST_CASE("simplify cap: a 16-segment cylinder at 10 % stops at the cap and says so") {
  // 64 faces: 32 on the side, two 16-triangle centre fans
  const VF cyl = fixtures::capped_cylinder(1.0, 2.0, 16, 1, 1);
  REQUIRE(cyl.F.rows() == 64);
  const SimplifyResult r = simplify(cyl.V, cyl.F, {.ratio = 0.1});
  const SimplifyReport& rep = r.report;
  MESSAGE("faces " << rep.output_faces << ", H " << rep.hausdorff_relative << ", attempts "
                   << rep.attempts << ", warnings " << rep.warnings.size());
  CHECK(rep.target_faces == 6);
  CHECK(rep.output_faces > 6);
  CHECK_FALSE(rep.target_reached);
  CHECK(rep.distance_limited);
  CHECK(rep.attempts >= 2);
  CHECK(rep.attempts <= 8);
  CHECK(rep.hausdorff_relative <= 0.01);
  CHECK(measured(cyl, r) <= 0.0125);
  CHECK(rep.folds == 0);
  REQUIRE(rep.warnings.size() == 1);
  const std::string& w = rep.warnings[0];
  CHECK(w.find("stopped at " + std::to_string(rep.output_faces) + " faces instead of 6") == 0);
  CHECK(w.find("distance cap of 1 % of the diagonal") != std::string::npos);
  CHECK(count_containing(rep, "not reached") == 0);

  // no cap: today's behaviour, the face target reached far from the input
  const SimplifyResult plain = simplify(cyl.V, cyl.F, {.ratio = 0.1, .max_distance = 0.0});
  CHECK(plain.report.target_reached);
  CHECK_FALSE(plain.report.distance_limited);
  CHECK(plain.report.attempts == 1);
  CHECK(plain.report.output_faces <= 8);
  CHECK(plain.report.hausdorff_relative > 0.05);
  CHECK(plain.report.warnings.empty());
  // a looser cap keeps fewer faces
  const SimplifyResult loose = simplify(cyl.V, cyl.F, {.ratio = 0.1, .max_distance = 0.1});
  CHECK(loose.report.hausdorff_relative <= 0.1);
  CHECK(loose.report.output_faces <= rep.output_faces);
}

TEST_CASE("simplify cap: a 12-triangle box keeps its shape") {
  const VF box = fixtures::corner_cube(1);
  REQUIRE(box.F.rows() == 12);
  for (const SimplifyOptions& o : {SimplifyOptions{.ratio = 0.1},
                                   SimplifyOptions{.target = SimplifyTarget::faces, .faces = 4}}) {
    const SimplifyResult r = simplify(box.V, box.F, o);
    CHECK(r.report.hausdorff_relative <= 0.01);
    CHECK(r.report.folds == 0);
    CHECK(r.report.output_faces == 12);  // any collapse cuts a corner off
    CHECK_FALSE(r.report.target_reached);
    CHECK(count_containing(r.report, "stopped at 12 faces instead of") == 1);
    CHECK(r.report.warnings.size() == 1);
  }
}

TEST_CASE("simplify cap: smooth meshes where the cap does not bind are simplified as before") {
  const VF s = fixtures::icosphere(4);  // 5120 faces
  const SimplifyResult capped = simplify(s.V, s.F, {.ratio = 0.1});
  const SimplifyResult plain = simplify(s.V, s.F, {.ratio = 0.1, .max_distance = 0.0});
  CHECK(capped.report.attempts == 1);
  CHECK(capped.report.target_reached);
  CHECK_FALSE(capped.report.distance_limited);
  CHECK(capped.report.folds == 0);
  CHECK(capped.F == plain.F);
  CHECK(capped.report.hausdorff_relative == plain.report.hausdorff_relative);
  CHECK(capped.report.warnings.empty());
  // a tight cap binds: more faces, within the cap
  const SimplifyResult tight = simplify(s.V, s.F, {.ratio = 0.1, .max_distance = 0.001});
  CHECK(tight.report.distance_limited);
  CHECK(tight.report.output_faces > 512);
  CHECK(tight.report.hausdorff_relative <= 0.001);
  CHECK(measured(s, tight) <= 0.00125);
  // the search is bounded and ends near the smallest face count within the cap
  CHECK(tight.report.attempts <= 8);
  const SimplifyResult less = simplify(
      s.V, s.F,
      {.target = SimplifyTarget::faces,
       .faces = static_cast<std::size_t>(0.8 * static_cast<double>(tight.report.output_faces)),
       .max_distance = 0.0});
  MESSAGE("tight cap: " << tight.report.output_faces << " faces, H "
                        << tight.report.hausdorff_relative << "; 80 % of them: H "
                        << less.report.hausdorff_relative);
  CHECK(less.report.hausdorff_relative > 0.001);
  // the faces target and a loose cap: reached
  const SimplifyResult faces =
      simplify(s.V, s.F, {.target = SimplifyTarget::faces, .faces = 1000, .max_distance = 0.05});
  CHECK(faces.report.target_reached);
  CHECK(faces.report.output_faces <= 1000);
}

TEST_CASE("simplify cap: the error target holds its bound as measured on CAD slivers") {
  // a 64-segment cylinder in one ring (long side slivers) with centre fans,
  // as CAD exporters write it
  const VF cyl = fixtures::capped_cylinder(1.0, 4.0, 64, 1, 1);
  for (double e : {0.002, 0.01, 0.03}) {
    CAPTURE(e);
    const SimplifyResult r =
        simplify(cyl.V, cyl.F, {.target = SimplifyTarget::error, .max_error = e});
    MESSAGE("error " << e << ": " << r.report.output_faces << " faces, H "
                     << r.report.hausdorff_relative << ", attempts " << r.report.attempts);
    CHECK(r.report.output_faces < 256);
    CHECK(r.report.hausdorff_relative <= e);
    CHECK(measured(cyl, r) <= 1.25 * e);
    CHECK(r.report.folds == 0);
    CHECK(count_containing(r.report, "error bound not held") == 0);
    CHECK(r.report.target_reached);
  }
  // not measured by request: the error target measures anyway
  const SimplifyResult rn = simplify(
      cyl.V, cyl.F, {.target = SimplifyTarget::error, .max_error = 0.01, .measure_error = false});
  CHECK(rn.report.hausdorff_relative >= 0);
  CHECK(rn.report.hausdorff_relative <= 0.01);
}

TEST_CASE("simplify cap: folds are counted against the input surface") {
  const VF s = fixtures::icosphere(2);
  const Positions& V = s.V;
  const detail::InputSurface in(V, s.F);
  std::vector<int> origin(static_cast<std::size_t>(s.F.rows()));
  for (std::size_t f = 0; f < origin.size(); ++f) origin[f] = static_cast<int>(f);
  CHECK(detail::count_folds(in, V, s.F, V, s.F, origin) == 0);
  Triangles turned = s.F;
  for (Eigen::Index f : {0, 7, 33}) std::swap(turned(f, 1), turned(f, 2));
  CHECK(detail::count_folds(in, V, s.F, V, turned, origin) == 3);
  // a double-sided input (every face twice, both ways): nothing is folded
  Triangles both(2 * s.F.rows(), 3);
  both << s.F, s.F.col(0), s.F.col(2), s.F.col(1);
  std::vector<int> origin2(static_cast<std::size_t>(both.rows()));
  for (std::size_t f = 0; f < origin2.size(); ++f) origin2[f] = static_cast<int>(f);
  const detail::InputSurface in2(V, both);
  CHECK(detail::count_folds(in2, V, both, V, both, origin2) == 0);
  // the result reports them: 0 for a plain simplification
  const SimplifyResult r = simplify(s.V, s.F, {.ratio = 0.25, .max_distance = 0.0});
  CHECK(r.report.folds == 0);
  const SimplifyResult rn =
      simplify(s.V, s.F, {.ratio = 0.25, .max_distance = 0.0, .measure_error = false});
  CHECK(rn.report.folds == -1);
}

TEST_CASE("simplify cap: bad max_distance is InvalidArgument") {
  const VF s = fixtures::icosphere(1);
  CHECK_THROWS_AS(simplify(s.V, s.F, {.max_distance = -0.1}), InvalidArgument);
  CHECK_THROWS_AS(simplify(s.V, s.F, {.max_distance = std::nan("")}), InvalidArgument);
}

TEST_CASE("simplify cap: the fold guard keeps a rough surface unfolded at the first attempt") {
  // a rough sphere (noise along the radius) decimated to 10 %: quadric collapses
  // turn faces over in the rough parts unless the guard checks every surviving
  // face against its input normal
  VF s = fixtures::icosphere(4);
  for (Eigen::Index i = 0; i < s.V.rows(); ++i)
    s.V.row(i) *= 1.0 + 0.15 * std::sin(1e4 * std::sin(12.9898 * static_cast<double>(i)));
  const SimplifyResult plain = simplify(s.V, s.F, {.ratio = 0.1, .max_distance = 0.0});
  const SimplifyResult guarded = simplify(s.V, s.F, {.ratio = 0.1, .max_distance = 1.0});
  MESSAGE("folds without the guard " << plain.report.folds << ", with it " << guarded.report.folds
                                     << " (" << guarded.report.output_faces << " faces, H "
                                     << guarded.report.hausdorff_relative << ")");
  CHECK(plain.report.folds > 0);  // measured: 2
  CHECK(guarded.report.folds == 0);
  CHECK(guarded.report.attempts == 1);
  CHECK(guarded.report.target_reached);
}
