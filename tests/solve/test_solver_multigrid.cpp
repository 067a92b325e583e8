// Tests of the multigrid-preconditioned CG (SolverBackend::multigrid) on the
// systems of subdivision modelling: it must give CHOLMOD's solution, in few
// iterations, bit-identically for any thread count, with pins on any level.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "fairmesh/algorithms/fair_subdivision.hpp"
#include "fairmesh/algorithms/subdivision.hpp"
#include "fairmesh/core/error.hpp"
#include "fixtures.hpp"

using namespace fairmesh;

namespace {

// A bumpy triangle cage: an icosphere (2 subdivisions, 162 vertices) with
// radially displaced vertices.
Cage bumpy_triangle_cage() {
  const TriMesh m = fixtures::icosphere(2).mesh();
  Cage c;
  c.name = "bumpy icosphere";
  c.positions.resize(static_cast<Eigen::Index>(m.n_vertices()), 3);
  for (const auto v : m.vertices()) {
    const auto p = m.point(v);
    const double s = 1.0 + 0.15 * std::sin(3.0 * p[0] + 2.0 * p[1]) * std::cos(4.0 * p[2]);
    c.positions.row(v.idx()) << s * p[0], s * p[1], s * p[2];
  }
  for (const auto f : m.faces()) {
    c.face_sizes.push_back(3);
    for (const auto v : m.fv_range(f))
      c.face_indices.push_back(static_cast<std::uint32_t>(v.idx()));
  }
  return c;
}

// A cube of 6 quads, skewed, with three infinitely sharp edges (feature lines
// solved first, then held in the surface solve on every level).
Cage creased_cube() {
  Cage c;
  c.name = "creased cube";
  c.positions.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    c.positions.row(i) << (i & 1 ? 1.0 : -1.0) + 0.2 * (i & 4 ? 1 : 0), (i & 2 ? 1.3 : -1.0),
        (i & 4 ? 0.8 : -1.1);
  c.face_sizes = {4, 4, 4, 4, 4, 4};
  c.face_indices = {0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5};
  c.creases = {{0, 1, infinitely_sharp}, {1, 3, infinitely_sharp}, {1, 5, infinitely_sharp}};
  return c;
}

double diagonal(const Positions& P) {
  return (P.colwise().maxCoeff() - P.colwise().minCoeff()).norm();
}

FairSubdivisionResult solve_with(const Cage& c, const SubdivisionResult& r,
                                 FairSubdivisionMode mode, SolverBackend backend, int threads = 0) {
  FairSubdivisionOptions o;
  o.mode = mode;
  o.solver.backend = backend;
  o.solver.threads = threads;
  return fair_subdivision(c, r, o);
}

}  // namespace

TEST_CASE("multigrid gives the direct solution of the subdivision systems in few iterations") {
  struct Case {
    Cage cage;
    SubdivisionScheme scheme;
    int levels;
  };
  const Case cases[] = {{bumpy_triangle_cage(), SubdivisionScheme::loop, 4},
                        {creased_cube(), SubdivisionScheme::catmark, 5}};
  for (const auto& tc : cases) {
    const SubdivisionResult r = subdivide(tc.cage, {.scheme = tc.scheme, .levels = tc.levels});
    REQUIRE(r.level_refinement.size() == static_cast<std::size_t>(tc.levels));
    REQUIRE(r.level_vertex_child.size() == static_cast<std::size_t>(tc.levels));
    const double diag = diagonal(tc.cage.positions);
    for (auto mode : {FairSubdivisionMode::interpolate, FairSubdivisionMode::approximate}) {
      CAPTURE(tc.cage.name);
      CAPTURE(static_cast<int>(mode));
      const auto direct = solve_with(tc.cage, r, mode, SolverBackend::cholmod);
      const auto mg = solve_with(tc.cage, r, mode, SolverBackend::multigrid);
      CHECK(mg.precompute.backend == SolverBackend::multigrid);
      CHECK(mg.precompute.unknowns == direct.precompute.unknowns);
      CHECK(mg.iterations > 0);
      CHECK(mg.iterations <= 25);
      CHECK(mg.residual <= 1e-9);
      const double diff = (mg.positions - direct.positions).rowwise().norm().maxCoeff();
      CHECK(diff <= 1e-8 * diag);
      if (mode == FairSubdivisionMode::interpolate) CHECK(mg.max_control_error <= 1e-12 * diag);
    }
  }
}

TEST_CASE("multigrid solves are bit-identical for any thread count") {
  const Cage c = bumpy_triangle_cage();
  const SubdivisionResult r = subdivide(c, {.scheme = SubdivisionScheme::loop, .levels = 4});
  const auto one = solve_with(c, r, FairSubdivisionMode::interpolate, SolverBackend::multigrid, 1);
  const auto two = solve_with(c, r, FairSubdivisionMode::interpolate, SolverBackend::multigrid, 2);
  CHECK(one.iterations == two.iterations);
  CHECK((one.positions - two.positions).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("automatic backend picks multigrid for large subdivision systems only") {
  const Cage c = bumpy_triangle_cage();
  const SubdivisionResult r = subdivide(c, {.scheme = SubdivisionScheme::loop, .levels = 4});
  FairSubdivisionOptions o;  // 41k fine vertices, of them 162 pinned
  o.solver.auto_multigrid_min = 1000000;
  CHECK(fair_subdivision(c, r, o).precompute.backend == SolverBackend::cholmod);
  o.solver.auto_multigrid_min = 20000;
  CHECK(fair_subdivision(c, r, o).precompute.backend == SolverBackend::multigrid);
}

TEST_CASE("multigrid refuses a missing or inconsistent hierarchy") {
  // a 1-D chain with fixed ends: fairness rows only
  Problem p;
  p.vertex_count = 9;
  std::vector<std::array<int, 2>> edges;
  for (int i = 0; i + 1 < 9; ++i) edges.push_back({i, i + 1});
  p.laplacian = uniform_laplacian(9, edges);
  p.laplacian_weights = Eigen::VectorXd::Ones(9);
  p.laplacian_weights(0) = p.laplacian_weights(8) = 0.0;  // no one-sided rows at the ends
  p.pinned = {0, 8};
  Targets t;
  t.reference = Positions::Zero(9, 3);
  t.pin_targets = Positions::Zero(2, 3);
  t.pin_targets.row(1) << 8, 1, 0;
  SolverOptions o;
  o.backend = SolverBackend::multigrid;
  CHECK_THROWS_WITH_AS(optimize(p, t, o), doctest::Contains("needs a mesh hierarchy"),
                       InvalidArgument);

  // a two-level hierarchy: 5 coarse vertices (even ones) to 9 (linear interpolation)
  auto h = std::make_shared<MultigridHierarchy>();
  std::vector<Eigen::Triplet<double>> w;
  for (int i = 0; i < 9; ++i) {
    if (i % 2 == 0) {
      w.emplace_back(i, i / 2, 1.0);
    } else {
      w.emplace_back(i, i / 2, 0.5);
      w.emplace_back(i, i / 2 + 1, 0.5);
    }
  }
  SparseMatrix P(9, 5);
  P.setFromTriplets(w.begin(), w.end());
  h->prolongation = {P};
  h->vertex_child = {{0, 2, 4, 6, 8}};
  o.hierarchy = h;
  const SolveResult s = optimize(p, t, o);
  // the fair chain between the pins is the straight line
  for (int i = 0; i < 9; ++i) {
    CHECK(s.positions(i, 0) == doctest::Approx(i).epsilon(1e-9));
    CHECK(s.positions(i, 1) == doctest::Approx(i / 8.0).epsilon(1e-9));
  }

  auto bad = std::make_shared<MultigridHierarchy>(*h);
  bad->vertex_child = {{0, 2, 4, 6, 9}};
  o.hierarchy = bad;
  CHECK_THROWS_WITH_AS(optimize(p, t, o), doctest::Contains("points past its next level"),
                       InvalidArgument);
  bad->vertex_child = {{0, 2, 4, 6}};
  CHECK_THROWS_WITH_AS(optimize(p, t, o), doctest::Contains("does not match"), InvalidArgument);
  p.vertex_count = 10;
  edges.push_back({8, 9});
  p.laplacian = uniform_laplacian(10, edges);
  p.laplacian_weights = Eigen::VectorXd::Ones(10);
  o.hierarchy = h;
  t.reference = Positions::Zero(10, 3);
  CHECK_THROWS_WITH_AS(optimize(p, t, o), doctest::Contains("rows"), InvalidArgument);
}

TEST_CASE("multigrid hands strongly anisotropic systems to CHOLMOD") {
  // a cage of long thin triangles: the cotangent weights of the default
  // fairness are strongly anisotropic, which a point smoother cannot handle
  Cage c = bumpy_triangle_cage();
  c.positions.col(0) *= 60.0;
  const SubdivisionResult r = subdivide(c, {.scheme = SubdivisionScheme::loop, .levels = 4});
  const auto direct = solve_with(c, r, FairSubdivisionMode::interpolate, SolverBackend::cholmod);
  const auto mg = solve_with(c, r, FairSubdivisionMode::interpolate, SolverBackend::multigrid);
  // the slow convergence is detected early, not after hundreds of iterations
  CHECK(mg.iterations >= 5);
  CHECK(mg.iterations <= 30);
  bool warned = false;
  for (const auto& w : mg.warnings)
    warned |= w.find("solved with CHOLMOD instead") != std::string::npos;
  CHECK(warned);
  const double diag = diagonal(c.positions);
  CHECK((mg.positions - direct.positions).rowwise().norm().maxCoeff() <= 1e-8 * diag);
  CHECK(mg.residual <= 1e-9);
}

TEST_CASE("the ordering computed on the coarser level gives CHOLMOD METIS's fill and solution") {
  // SolverOptions::hierarchy_ordering: nested dissection of the next coarser
  // level carried to the fine unknowns. Interpolate pins the cage vertices
  // (their Laplacian rows still couple their neighbours); approximate adds one
  // barycenter row per cage face (couplings the coarse mesh does not have; on
  // the 6-face cube each covers a sixth of the mesh, a dense system either way).
  struct Case {
    Cage cage;
    SubdivisionScheme scheme;
    int levels;
    std::vector<FairSubdivisionMode> modes;
    double max_flops_ratio;  // measured: 1.01 / 0.88 on the icosphere, 1.37 on the cube
  };
  const Case cases[] = {
      {bumpy_triangle_cage(),
       SubdivisionScheme::loop,
       4,
       {FairSubdivisionMode::interpolate, FairSubdivisionMode::approximate},
       1.15},
      {creased_cube(), SubdivisionScheme::catmark, 6, {FairSubdivisionMode::interpolate}, 1.5}};
  for (const auto& tc : cases) {
    const SubdivisionResult r = subdivide(tc.cage, {.scheme = tc.scheme, .levels = tc.levels});
    const double diag = diagonal(tc.cage.positions);
    for (auto mode : tc.modes) {
      CAPTURE(tc.cage.name);
      CAPTURE(static_cast<int>(mode));
      FairSubdivisionOptions o;
      o.mode = mode;
      o.solver.backend = SolverBackend::cholmod;
      o.solver.hierarchy_ordering = false;
      const auto fine = fair_subdivision(tc.cage, r, o);
      o.solver.hierarchy_ordering = true;
      const auto coarse = fair_subdivision(tc.cage, r, o);
      const auto again = fair_subdivision(tc.cage, r, o);
      REQUIRE(coarse.precompute.unknowns >= 20000);  // the size it is used from
      // a different ordering: the factor's size changes, not by much
      CHECK(coarse.precompute.nnz_factor != fine.precompute.nnz_factor);
      CHECK(static_cast<double>(coarse.precompute.nnz_factor) <=
            1.15 * static_cast<double>(fine.precompute.nnz_factor));
      CHECK(coarse.precompute.factor_flops <= tc.max_flops_ratio * fine.precompute.factor_flops);
      CHECK(coarse.residual <= 1e-10);
      CHECK((coarse.positions - fine.positions).rowwise().norm().maxCoeff() <= 1e-9 * diag);
      CHECK((again.positions - coarse.positions).cwiseAbs().maxCoeff() == 0.0);
      CHECK(again.precompute.nnz_factor == coarse.precompute.nnz_factor);
    }
  }
}

TEST_CASE("automatic backend solves strongly coupled subdivision systems directly") {
  // The bumpy icosphere stretched 12x along x: long thin triangles, whose
  // signed cotangent weights couple neighbours strongly; point Gauss-Seidel
  // does not smooth that, and the V-cycle gives way to CHOLMOD when forced.
  Cage c = bumpy_triangle_cage();
  c.positions.col(0) *= 12.0;
  const SubdivisionResult r = subdivide(c, {.scheme = SubdivisionScheme::loop, .levels = 4});
  FairSubdivisionOptions o;
  const auto automatic = fair_subdivision(c, r, o);
  CHECK(automatic.precompute.backend == SolverBackend::cholmod);
  CHECK(automatic.residual <= 1e-10);
  o.solver.backend = SolverBackend::multigrid;
  const auto forced = fair_subdivision(c, r, o);
  CHECK(forced.precompute.backend == SolverBackend::multigrid);
  bool gave_way = false;
  for (const auto& w : forced.warnings)
    gave_way = gave_way || w.find("solved with CHOLMOD") != std::string::npos;
  CHECK(gave_way);
  // with the share allowed, automatic tries multigrid again
  o.solver.backend = SolverBackend::automatic;
  o.solver.auto_multigrid_max_strong = 1.0;
  CHECK(fair_subdivision(c, r, o).precompute.backend == SolverBackend::multigrid);
  o.solver.auto_multigrid_max_strong = -1.0;
  CHECK_THROWS_AS(fair_subdivision(c, r, o), InvalidArgument);
}
