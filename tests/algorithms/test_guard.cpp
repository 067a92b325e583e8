// The do-no-harm guard (guard.hpp) and its use in denoise (issue 21): the fold
// guard and the distance budget on generated meshes, a clean sliver-fan CAD
// cylinder that denoise must leave (nearly) unchanged, a noisy one it must
// still denoise, and the robust noise estimate.

#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

#include "algorithms/denoise/denoise_steps.hpp"
#include "fairmesh/algorithms/denoise.hpp"
#include "fairmesh/algorithms/guard.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/eval/noise.hpp"
#include "fixtures.hpp"

using namespace fairmesh;

namespace {

/// A closed CAD-style cylinder as STL/CAD exporters tessellate it: `segments`
/// long side strips (two slivers each, height `height` against a chord of
/// 2 pi r / segments) and caps fanned from one rim vertex (more slivers).
fixtures::VF cad_cylinder(int segments, double r = 1.0, double height = 4.0) {
  fixtures::VF m;
  const int n = segments;
  m.V.resize(2 * n, 3);
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * std::numbers::pi * i / n;
    m.V.row(i) << r * std::cos(a), r * std::sin(a), 0.0;
    m.V.row(n + i) << r * std::cos(a), r * std::sin(a), height;
  }
  m.F.resize(2 * n + 2 * (n - 2), 3);
  int f = 0;
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    m.F.row(f++) << i, j, n + j;
    m.F.row(f++) << i, n + j, n + i;
  }
  for (int i = 1; i + 1 < n; ++i) {
    m.F.row(f++) << 0, i + 1, i;          // bottom, facing -z
    m.F.row(f++) << n, n + i, n + i + 1;  // top, facing +z
  }
  return m;
}

double mean_edge(const Positions& V, const Triangles& F) {
  double s = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) s += (V.row(F(f, k)) - V.row(F(f, (k + 1) % 3))).norm();
  return s / (3.0 * static_cast<double>(F.rows()));
}

double max_move(const Positions& A, const Positions& B) {
  return (A - B).rowwise().norm().maxCoeff();
}

double rms_move(const Positions& A, const Positions& B) {
  return std::sqrt((A - B).rowwise().squaredNorm().mean());
}

/// Noise of sigma mean edge lengths along the vertex normals (the eval's noise).
Positions normal_noise(const fixtures::VF& m, double sigma, std::uint64_t seed) {
  TriMesh tm = make_trimesh(m.V, m.F);
  add_noise(tm, {.sigma = sigma, .seed = seed});
  return positions(tm);
}

}  // namespace

TEST_CASE("guard: the fold guard leaves no triangle turned over; the budget holds") {
  const fixtures::VF g = fixtures::grid(6, 6);
  Positions X = g.V;
  // vertex (3, 3) pushed two cells to the right: its ring turns over
  X(3 * 7 + 3, 0) += 0.4;
  const GuardReport before = [&] {
    Positions Y = X;
    return guard_positions(g.V, Y, g.F, {.folds = false});
  }();
  CHECK(before.folded_before > 0);
  CHECK(before.folded_after == before.folded_before);
  Positions Y = X;
  const GuardReport r = guard_positions(g.V, Y, g.F);
  CHECK(r.folded_before == before.folded_before);
  CHECK(r.folded_after == 0);
  CHECK(folded_faces(g.V, Y, g.F).empty());
  CHECK(r.fold_limited == 1);
  CHECK(r.limited == 1);
  CHECK(r.t[3 * 7 + 3] < 0.5);  // pulled back at least halfway
  CHECK(r.t[3 * 7 + 3] > 0.0);  // ... but not all the way to the input
  CHECK(r.rounds >= 1);

  // budget: every vertex moved by 0.3, the budget is 0.1
  const Positions Z0 = g.V.rowwise() + Eigen::RowVector3d(0.0, 0.0, 0.3);
  Positions Z = Z0;
  const GuardReport b = guard_positions(g.V, Z, g.F, {.max_displacement = 0.1});
  CHECK(b.budget_limited == static_cast<std::size_t>(g.V.rows()));
  CHECK(b.max_displacement_before == doctest::Approx(0.3));
  CHECK(b.max_displacement_after == doctest::Approx(0.1));
  CHECK(max_move(Z, g.V) <= 0.1 + 1e-12);
  // budget 0: the input comes back
  Z = Z0;
  guard_positions(g.V, Z, g.F, {.max_displacement = 0.0});
  CHECK(max_move(Z, g.V) == 0.0);
  CHECK_THROWS_AS(guard_positions(g.V, Z, g.F, {.max_normal_change = 0.0}), InvalidArgument);
}

TEST_CASE("guard: faces folded or degenerate in the input are exempt") {
  fixtures::VF g = fixtures::grid(4, 4);
  // input: vertex (2, 2) pushed across its ring (noise that folded triangles)
  g.V(2 * 5 + 2, 0) += 0.4;
  Positions X = fixtures::grid(4, 4).V;  // the solve unfolds them
  Positions Y = X;
  const GuardReport r = guard_positions(g.V, Y, g.F);
  CHECK(r.input_folds > 0);
  CHECK(r.folded_before == 0);
  CHECK(r.limited == 0);
  CHECK(max_move(Y, X) == 0.0);
}

TEST_CASE("denoise: a clean sliver-fan CAD cylinder comes back unchanged") {
  const fixtures::VF m = cad_cylinder(48);
  const double e = mean_edge(m.V, m.F);
  const DenoiseResult r = denoise(m.V, m.F);
  MESSAGE("clean CAD cylinder: robust noise "
          << r.report.noise_sigma_robust / e << " mean edges, moments " << r.report.noise_sigma / e
          << ", unguarded move " << r.report.max_displacement_unguarded / e);
  CHECK(r.report.noise_sigma_robust < 1e-6 * e);
  CHECK(r.report.budget);
  CHECK(max_move(r.positions, m.V) <= 0.5 * e);
  CHECK(r.report.max_displacement <= 1e-6 * e);
  CHECK(r.report.folds == 0);
  CHECK(folded_faces(m.V, r.positions, m.F).empty());
  if (r.report.limited_vertices > 0) {
    REQUIRE(!r.report.warnings.empty());
    CHECK(r.report.warnings.back().find("guard limited") != std::string::npos);
  }
  // without the budget the solve moves the clean part (what issue 21 reports)
  const DenoiseResult u = denoise(m.V, m.F, {.noise_budget = 0.0, .fold_guard = false});
  CHECK(u.report.max_displacement > 0.05 * e);
}

TEST_CASE("denoise: the fold guard catches a solve that folds; a noisy mesh is still denoised") {
  const fixtures::VF m = cad_cylinder(32, 1.0, 1.0);
  const double e = mean_edge(m.V, m.F);
  const Positions N = normal_noise(m, 0.2, 7);
  const double noise_rms = rms_move(N, m.V);
  const DenoiseResult r = denoise(N, m.F);
  const double after = rms_move(r.positions, m.V);
  MESSAGE("noisy CAD cylinder: robust noise "
          << r.report.noise_sigma_robust / e << ", budget noise " << r.report.budget_sigma / e
          << " mean edges; RMS to clean " << noise_rms / e << " -> " << after / e
          << "; folds unguarded " << r.report.folds_unguarded << ", limited "
          << r.report.fold_limited);
  CHECK(r.report.folds_unguarded > 0);  // the solve alone folds (3 triangles)
  CHECK(r.report.fold_limited > 0);
  CHECK(r.report.folds == 0);
  CHECK(folded_faces(N, r.positions, m.F).empty());
  CHECK(r.report.budget_sigma > 0.05 * e);
  CHECK(after < noise_rms);
  CHECK(r.report.max_displacement <= r.report.displacement_budget * (1 + 1e-9));

  // a fold: no budget, a strong solve; the guard leaves none and says so
  const DenoiseResult f = denoise(N, m.F, {.strength = 1.0, .noise_budget = 0.0});
  MESSAGE("unbudgeted strong solve: folds unguarded " << f.report.folds_unguarded << ", limited "
                                                      << f.report.fold_limited);
  CHECK(f.report.folds == 0);
  CHECK(folded_faces(N, f.positions, m.F).empty());
  CHECK(f.report.folds_unguarded > 0);
  CHECK(f.report.fold_limited > 0);
}

TEST_CASE("denoise: robust noise estimate is ~0 on clean meshes and right on noisy ones") {
  const fixtures::VF s = fixtures::icosphere(4);
  const double e = mean_edge(s.V, s.F);
  detail::Topology topo = detail::build_topology(static_cast<int>(s.V.rows()), s.F);
  const double clean = detail::estimate_noise_robust(s.V, s.F, topo);
  CHECK(clean < 0.02 * e);
  for (double sigma : {0.1, 0.2}) {
    const Positions N = normal_noise(s, sigma, 3);
    const double est = detail::estimate_noise_robust(N, s.F, topo);
    MESSAGE("icosphere sigma " << sigma << ": robust estimate " << est / e);
    CHECK(est > 0.6 * sigma * e);
    CHECK(est < 1.4 * sigma * e);
  }
  const fixtures::VF c = cad_cylinder(48);
  topo = detail::build_topology(static_cast<int>(c.V.rows()), c.F);
  CHECK(detail::estimate_noise_robust(c.V, c.F, topo) < 1e-9 * mean_edge(c.V, c.F));
}

TEST_CASE("denoise: max_move holds a budget relative to the mesh's diagonal") {
  // a noisy sphere (radius 1, diagonal 2 sqrt 3): the noise budget alone lets
  // vertices move by about the noise; max_move caps them at a share of the diagonal
  const fixtures::VF clean = fixtures::icosphere(3);
  Eigen::Index nv = clean.V.rows();
  double e = 0.0;
  for (Eigen::Index f = 0; f < clean.F.rows(); ++f)
    e += (clean.V.row(clean.F(f, 0)) - clean.V.row(clean.F(f, 1))).norm();
  e /= static_cast<double>(clean.F.rows());
  const Positions noisy = fixtures::noisy(clean.V, 0.3 * e, 4);
  const double diagonal = (noisy.colwise().maxCoeff() - noisy.colwise().minCoeff()).norm();
  auto largest_move = [&](const DenoiseResult& r) {
    double m = 0.0;
    for (Eigen::Index v = 0; v < nv; ++v)
      m = std::max(m, (r.positions.row(v) - noisy.row(v)).norm());
    return m;
  };
  const DenoiseResult free_run = denoise(noisy, clean.F);
  CHECK_FALSE(free_run.report.diagonal_budget);
  const double cap = 0.25 * largest_move(free_run) / diagonal;  // a quarter of what it moved
  DenoiseOptions o;
  o.max_move = cap;
  const DenoiseResult held = denoise(noisy, clean.F, o);
  CHECK(held.report.diagonal_budget);
  CHECK(held.report.displacement_budget == doctest::Approx(cap * diagonal).epsilon(1e-5));
  CHECK(held.report.displacement_budget < cap * diagonal);
  CHECK(largest_move(held) <= cap * diagonal * (1.0 + 1e-9));
  CHECK(held.report.budget_limited > 0);
  bool named = false;
  for (const auto& w : held.report.warnings)
    named = named || w.find("max_move") != std::string::npos;
  CHECK(named);
  // a loose max_move changes nothing: the noise budget is the tighter one
  o.max_move = 0.5;
  const DenoiseResult loose = denoise(noisy, clean.F, o);
  CHECK_FALSE(loose.report.diagonal_budget);
  CHECK(loose.positions == free_run.positions);
  o.max_move = -1.0;
  CHECK_THROWS_AS(denoise(noisy, clean.F, o), InvalidArgument);
}
