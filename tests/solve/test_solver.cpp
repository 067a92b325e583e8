#include <doctest/doctest.h>

#include <Eigen/Dense>
#include <cmath>

#include "fairmesh/core/error.hpp"
#include "fairmesh/solve/laplacian.hpp"
#include "fairmesh/solve/solver.hpp"
#include "fixtures.hpp"

using namespace fairmesh;

namespace {

// Independent evaluation of E(X) straight from the definitions in constraints.hpp.
double energy(const Problem& p, const Targets& t, const Positions& X) {
  const Positions& R = t.reference;
  double e = 0.0;
  if (p.laplacian.rows() > 0) {
    const Positions LX = p.laplacian * X;
    for (int i = 0; i < p.vertex_count; ++i) {
      const double w = p.laplacian_weights.size() ? p.laplacian_weights(i) : 1.0;
      Eigen::RowVector3d d = LX.row(i);
      if (t.laplacian_targets.rows()) d -= t.laplacian_targets.row(i);
      e += w * w * d.squaredNorm();
    }
  }
  for (std::size_t k = 0; k < p.vertices.size(); ++k) {
    const auto& c = p.vertices[k];
    const Eigen::RowVector3d target = t.vertex_targets.rows()
                                          ? Eigen::RowVector3d(t.vertex_targets.row(k))
                                          : Eigen::RowVector3d(R.row(c.vertex));
    e += c.weight * c.weight * (X.row(c.vertex) - target).squaredNorm();
  }
  for (const auto& c : p.faces) {
    const auto [a, b, d] = c.vertices;
    e += c.weight * c.weight *
         ((X.row(a) + X.row(b) + X.row(d)) - (R.row(a) + R.row(b) + R.row(d))).squaredNorm();
  }
  for (const auto& c : p.edges) {
    const auto [a, b] = c.vertices;
    e += c.weight * c.weight *
         (0.5 * (X.row(a) + X.row(b)) - 0.5 * (R.row(a) + R.row(b))).squaredNorm();
  }
  for (const auto& c : p.rings) {
    Eigen::RowVector3d sx = Eigen::RowVector3d::Zero(), sr = Eigen::RowVector3d::Zero();
    int d = 0;
    for (SparseMatrix::InnerIterator it(p.laplacian, c.vertex); it; ++it)
      if (it.col() != c.vertex) {
        sx += X.row(it.col());
        sr += R.row(it.col());
        ++d;
      }
    e += c.weight * c.weight * ((sx - sr) / d).squaredNorm();
  }
  for (const auto& c : p.rows) {
    Eigen::RowVector3d s = -c.target;
    for (const auto& [v, a] : c.terms) s += a * X.row(v);
    if (c.relative)
      for (const auto& [v, a] : c.terms) s -= a * R.row(v);
    e += c.weight * c.weight * s.squaredNorm();
  }
  return e;
}

double bbox_diagonal(const Positions& V) {
  return (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
}

Problem fairing_problem(const fixtures::VF& m, double lambda,
                        LaplacianWeights w = LaplacianWeights::uniform) {
  Problem p;
  p.vertex_count = static_cast<int>(m.V.rows());
  p.laplacian = laplacian(m.V, m.F, {.weights = w});
  add_face_constraints(p, m.F, lambda);
  return p;
}

}  // namespace

TEST_CASE("vertex constraints on every vertex give the closed-form low-pass filter") {
  const auto m = fixtures::icosphere(2);
  const Positions X0 = fixtures::noisy(m.V, 0.02, 1);
  for (double mu : {0.3, 1.0, 3.0}) {
    Problem p;
    p.vertex_count = static_cast<int>(m.V.rows());
    p.laplacian = laplacian(m.V, m.F);
    for (int i = 0; i < p.vertex_count; ++i) p.vertices.push_back({i, mu});
    const SolveResult r = optimize(p, {.reference = X0}, {.backend = SolverBackend::cholmod});
    const Eigen::MatrixXd L(p.laplacian);
    const Eigen::MatrixXd A =
        Eigen::MatrixXd::Identity(L.rows(), L.cols()) + (L.transpose() * L) / (mu * mu);
    const Eigen::MatrixXd expected = A.ldlt().solve(Eigen::MatrixXd(X0));
    CHECK((r.positions - expected).cwiseAbs().maxCoeff() < 1e-9);
    CHECK(r.residual < 1e-10);
  }
}

TEST_CASE("the solution minimises the energy: random perturbations never lower it") {
  const auto m = fixtures::icosphere(2);
  Problem p = fairing_problem(m, 0.4, LaplacianWeights::cotangent);
  p.vertices.push_back({5, 3.0});
  p.edges.push_back({{0, 11}, 2.0});
  p.rings.push_back({20, 1.5});
  p.rows.push_back(
      {{{1, 0.5}, {2, -0.25}, {3, 0.75}}, 2.0, Eigen::RowVector3d(0.1, 0.2, 0.3), false});
  p.pinned = {7, 8};
  Targets t{.reference = fixtures::noisy(m.V, 0.05, 3)};
  t.laplacian_targets = Positions::Constant(m.V.rows(), 3, 0.01);
  const SolveResult r = optimize(p, t);
  const double e0 = energy(p, t, r.positions);
  CHECK(r.energy_after.total() == doctest::Approx(e0).epsilon(1e-9));
  CHECK(r.energy_before.total() == doctest::Approx(energy(p, t, t.reference)).epsilon(1e-9));
  CHECK(r.energy_after.total() < r.energy_before.total());
  fixtures::Normal g(11);
  for (int trial = 0; trial < 50; ++trial) {
    Positions D(m.V.rows(), 3);
    for (Eigen::Index i = 0; i < D.rows(); ++i)
      for (int c = 0; c < 3; ++c) D(i, c) = 1e-4 * g();
    for (int v : p.pinned) D.row(v).setZero();  // pins are not free
    CHECK(energy(p, t, r.positions + D) >= e0);
  }
}

TEST_CASE("planes stay planar: a flat grid with fixed boundary stays in its plane") {
  auto m = fixtures::grid(20, 20);
  fixtures::Normal g(5);
  Positions X0 = m.V;
  Problem p;
  p.vertex_count = static_cast<int>(m.V.rows());
  p.laplacian = laplacian(m.V, m.F);
  const auto boundary = boundary_vertex_mask(p.vertex_count, m.F);
  p.laplacian_weights = Eigen::VectorXd::Ones(p.vertex_count);
  for (int i = 0; i < p.vertex_count; ++i)
    if (boundary[static_cast<std::size_t>(i)])
      p.laplacian_weights(i) = 0.0;  // harmonic: interior rows only
  for (Eigen::Index i = 0; i < X0.rows(); ++i) {
    if (boundary[static_cast<std::size_t>(i)]) continue;
    X0(i, 0) += 0.01 * g();
    X0(i, 1) += 0.01 * g();
    X0(i, 2) += 0.01 * g();  // off the plane too: fairing must bring it back
  }
  for (int i = 0; i < p.vertex_count; ++i)
    if (boundary[static_cast<std::size_t>(i)]) p.pinned.push_back(i);
  const SolveResult r = optimize(p, {.reference = X0});
  CHECK(r.positions.col(2).cwiseAbs().maxCoeff() < 1e-12);
  // Without any fidelity term the uniform Laplacian restores the regular grid
  // (it is harmonic for this triangulation). L^T L squares the condition number.
  double worst = 0.0;
  for (Eigen::Index i = 0; i < X0.rows(); ++i)
    if (!boundary[static_cast<std::size_t>(i)])
      worst = std::max(worst, (r.positions.row(i) - m.V.row(i)).norm());
  CHECK(worst < 1e-10);
}

TEST_CASE("hard pins are met exactly and soft pins approach their targets as mu grows") {
  const auto m = fixtures::icosphere(2);
  Problem p = fairing_problem(m, 0.3);
  p.pinned = {0, 10, 40};
  Targets t{.reference = m.V};
  t.pin_targets = Positions::Zero(3, 3);
  t.pin_targets.row(0) << 0.3, 1.7, -0.2;
  t.pin_targets.row(1) << -1.1, 0.25, 0.5;
  t.pin_targets.row(2) = m.V.row(40) * 1.2;
  const SolveResult r = optimize(p, t);
  for (int k = 0; k < 3; ++k)
    CHECK((r.positions.row(p.pinned[k]) - t.pin_targets.row(k)).norm() == 0.0);

  double previous = 1e30;
  const Eigen::RowVector3d target(0.0, 0.0, 2.0);
  for (double mu : {1.0, 10.0, 100.0, 1000.0, 1e4}) {
    Problem q = fairing_problem(m, 0.3);
    q.vertices.push_back({3, mu});
    Targets tq{.reference = m.V};
    tq.vertex_targets = target;
    const SolveResult rq = optimize(q, tq);
    const double d = (rq.positions.row(3) - target).norm();
    CHECK(d < previous);
    previous = d;
  }
  CHECK(previous < 1e-3);
}

TEST_CASE(
    "face barycenter constraints keep a noisy sphere's volume; explicit smoothing shrinks it") {
  const auto m = fixtures::icosphere(4);
  double mean_edge = 0.0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    mean_edge += (m.V.row(m.F(f, 0)) - m.V.row(m.F(f, 1))).norm();
  mean_edge /= static_cast<double>(m.F.rows());
  const Positions X0 = fixtures::noisy(m.V, 0.3 * mean_edge, 42);
  const double v0 = fixtures::volume(X0, m.F);
  Problem p = fairing_problem(m, 0.3);
  const SolveResult r = optimize(p, {.reference = X0});
  const double v_global = fixtures::volume(r.positions, m.F);
  const SparseMatrix L = laplacian(m.V, m.F);
  const double rough_global = (L * r.positions).norm();
  CHECK(rough_global < 0.5 * (L * X0).norm());
  CHECK(std::abs(v_global - v0) / v0 < 0.01);
  // Explicit umbrella smoothing until it is as smooth as the global result.
  Positions X = X0;
  int iterations = 0;
  while ((L * X).norm() > rough_global && iterations < 1000) {
    X = X - 0.5 * (L * X);
    ++iterations;
  }
  const double v_explicit = fixtures::volume(X, m.F);
  CHECK(std::abs(v_explicit - v0) / v0 > 3.0 * std::abs(v_global - v0) / v0);
  // and the global result is closer to the clean sphere
  double err_global = 0.0, err_noisy = 0.0;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    err_global += std::pow(r.positions.row(i).norm() - 1.0, 2);
    err_noisy += std::pow(X0.row(i).norm() - 1.0, 2);
  }
  CHECK(err_global < 0.5 * err_noisy);
}

TEST_CASE(
    "backends agree, a reused factorization equals a fresh one, threads do not change results") {
  const auto m = fixtures::icosphere(3);
  Problem p = fairing_problem(m, 0.5, LaplacianWeights::cotangent);
  p.vertices.push_back({0, 2.0});
  const Positions X1 = fixtures::noisy(m.V, 0.02, 1), X2 = fixtures::noisy(m.V, 0.02, 2);
  const double diag = bbox_diagonal(m.V);

  std::vector<Positions> results;
  for (auto backend :
       {SolverBackend::cholmod, SolverBackend::eigen_ldlt, SolverBackend::conjugate_gradient}) {
    CAPTURE(to_string(backend));
    const SolveResult r =
        optimize(p, {.reference = X1}, {.backend = backend, .cg_tolerance = 1e-13});
    CHECK(r.residual < 1e-10);
    CHECK(r.converged);
    results.push_back(r.positions);
  }
  CHECK((results[0] - results[1]).cwiseAbs().maxCoeff() < 1e-8 * diag);
  CHECK((results[0] - results[2]).cwiseAbs().maxCoeff() < 1e-8 * diag);

  Optimizer opt(p, {.backend = SolverBackend::cholmod});
  opt.precompute();
  const Positions a1 = opt.solve({.reference = X1}).positions;
  const Positions a2 = opt.solve({.reference = X2}).positions;
  const Positions f2 =
      optimize(p, {.reference = X2}, {.backend = SolverBackend::cholmod}).positions;
  CHECK((a1 - results[0]).cwiseAbs().maxCoeff() == 0.0);
  CHECK((a2 - f2).cwiseAbs().maxCoeff() == 0.0);

  // batched right-hand sides equal separate solves
  const auto batch = opt.solve(std::vector<Targets>{{.reference = X1}, {.reference = X2}});
  REQUIRE(batch.size() == 2);
  CHECK((batch[0].positions - a1).cwiseAbs().maxCoeff() < 1e-13 * diag);
  CHECK((batch[1].positions - a2).cwiseAbs().maxCoeff() < 1e-13 * diag);

  for (auto backend : {SolverBackend::cholmod, SolverBackend::conjugate_gradient}) {
    CAPTURE(to_string(backend));
    const Positions t1 =
        optimize(p, {.reference = X1}, {.backend = backend, .threads = 1}).positions;
    const Positions t2 =
        optimize(p, {.reference = X1}, {.backend = backend, .threads = 2}).positions;
    CHECK((t1 - t2).cwiseAbs().maxCoeff() == 0.0);
  }
}

TEST_CASE("conjugate gradient runs on A^T (A p) without forming A^T A, and agrees with CHOLMOD") {
  // denoise's pass 1: uniform Laplacian rows, face barycenter rows (lambda
  // 0.12), two pins; 10242 unknowns
  const auto m = fixtures::icosphere(5);
  Problem p = fairing_problem(m, 0.12);
  p.pinned = {0, 5000};
  const Positions X0 = fixtures::noisy(m.V, 0.01, 4);
  const double diag = bbox_diagonal(m.V);
  Optimizer direct(p, {.backend = SolverBackend::cholmod});
  const PrecomputeReport& dr = direct.precompute();
  CHECK(dr.nnz_system > 18 * static_cast<std::size_t>(dr.unknowns));  // two-ring pattern
  const Positions exact = direct.solve({.reference = X0}).positions;
  for (double tol : {1e-6, 1e-10}) {
    CAPTURE(tol);
    Optimizer cg(p, {.backend = SolverBackend::conjugate_gradient, .cg_tolerance = tol});
    const PrecomputeReport& cr = cg.precompute();
    CHECK(cr.backend == SolverBackend::conjugate_gradient);
    CHECK(cr.nnz_system == 0);  // never formed
    CHECK(cr.nnz_a == dr.nnz_a);
    const SolveResult r = cg.solve({.reference = X0});
    // the reported residual is |A^T A x - A^T b| / |A^T b| computed matrix-free
    CHECK(r.converged);
    CHECK(r.residual <= tol);
    CHECK(r.residual > 0.0);
    CHECK(r.iterations > 1);
    const double dev = (r.positions - exact).rowwise().norm().maxCoeff() / diag;
    MESSAGE("tolerance " << tol << ": " << r.iterations << " iterations, deviation " << dev
                         << " of the diagonal");
    CHECK(dev < (tol < 1e-8 ? 1e-9 : 1e-5));  // measured 2.6e-11, 2.3e-7
    CHECK((r.positions.row(5000) - X0.row(5000)).norm() == 0.0);
  }
  // new weights: the matrix-free operator follows the rebuilt rows
  Optimizer cg(p, {.backend = SolverBackend::conjugate_gradient, .cg_tolerance = 1e-11});
  cg.precompute();
  Problem q = fairing_problem(m, 0.3);
  q.pinned = p.pinned;
  cg.update_weights(q);
  const SolveResult updated = cg.solve({.reference = X0});
  const Positions fresh =
      optimize(q, {.reference = X0}, {.backend = SolverBackend::cholmod}).positions;
  CHECK((updated.positions - fresh).rowwise().norm().maxCoeff() < 1e-9 * diag);
  // and so does the Jacobi preconditioner (the diagonal of the new A_F^T A_F):
  // the same iterates as a CG built for the new weights
  Optimizer cg_new(q, {.backend = SolverBackend::conjugate_gradient, .cg_tolerance = 1e-11});
  const SolveResult direct_new = cg_new.solve({.reference = X0});
  CHECK(updated.iterations == direct_new.iterations);
  CHECK(updated.positions == direct_new.positions);
}

TEST_CASE("matrix-free CG: pins, every term, repeated columns and anchored components") {
  // every row kind (pinned columns are skipped in A_F, a linear row names
  // vertex 1 twice, so the diagonal of A_F^T A_F sums before squaring), and a
  // second sphere that only weak anchor rows hold
  const auto a = fixtures::icosphere(2);
  const auto n = a.V.rows();
  fixtures::VF m;
  m.V.resize(2 * n, 3);
  m.V << a.V, (a.V.rowwise() + Eigen::RowVector3d(3, 0, 0));
  m.F.resize(2 * a.F.rows(), 3);
  m.F << a.F, (a.F.array() + static_cast<int>(n)).matrix();
  Problem p;
  p.vertex_count = static_cast<int>(m.V.rows());
  p.laplacian = laplacian(m.V, m.F, {.weights = LaplacianWeights::cotangent});
  add_face_constraints(p, a.F, 0.4);
  p.vertices.push_back({5, 3.0});
  p.edges.push_back({{0, 11}, 2.0});
  p.rings.push_back({20, 1.5});
  p.rows.push_back(
      {{{1, 0.5}, {2, -0.25}, {1, 0.75}, {7, 1.0}}, 2.0, Eigen::RowVector3d(0.1, 0.2, 0.3), false});
  p.pinned = {7, 8};
  p.free_components = FreeComponents::anchor;
  Targets t{.reference = fixtures::noisy(m.V, 0.05, 3)};
  t.laplacian_targets = Positions::Constant(m.V.rows(), 3, 0.01);
  Optimizer direct(p, {.backend = SolverBackend::cholmod});
  CHECK(direct.precompute().anchored_components == 1);
  const SolveResult exact = direct.solve(t);
  Optimizer cg(p, {.backend = SolverBackend::conjugate_gradient,
                   .cg_tolerance = 1e-13,
                   .cg_max_iterations = 20000});
  const PrecomputeReport& cr = cg.precompute();
  CHECK(cr.nnz_system == 0);
  CHECK(cr.anchored_components == 1);
  const SolveResult r = cg.solve(t);
  CHECK(r.converged);
  // the residual reported for both comes from the same product, formed or not
  CHECK(exact.residual < 1e-10);
  CHECK(r.residual <= 1e-13);
  // the first sphere (well posed) to rounding; the anchored one only as well
  // as its weak anchor rows condition it
  const double dev = (r.positions - exact.positions).topRows(n).cwiseAbs().maxCoeff();
  const double dev_anchored = (r.positions - exact.positions).bottomRows(n).cwiseAbs().maxCoeff();
  MESSAGE(r.iterations << " iterations, deviation " << dev << ", anchored sphere " << dev_anchored);
  CHECK(dev < 1e-9);
  CHECK(dev_anchored < 1e-6);
  CHECK(r.energy_after.total() == doctest::Approx(exact.energy_after.total()).epsilon(1e-9));
  for (int v : p.pinned) CHECK(r.positions.row(v) == t.reference.row(v));
}

TEST_CASE("automatic: above auto_direct_limit CG is chosen and runs matrix-free") {
  const auto m = fixtures::icosphere(4);  // 2562 unknowns
  const Problem p = fairing_problem(m, 0.3);
  const Positions X0 = fixtures::noisy(m.V, 0.01, 9);
  Optimizer a(p, {.auto_direct_limit = 1000, .cg_tolerance = 1e-12});
  const PrecomputeReport& ar = a.precompute();
  REQUIRE(ar.backend == SolverBackend::conjugate_gradient);
  CHECK(ar.nnz_system == 0);
  const SolveResult r = a.solve({.reference = X0});
  const SolveResult exact = optimize(p, {.reference = X0}, {.backend = SolverBackend::cholmod});
  CHECK(r.converged);
  CHECK((r.positions - exact.positions).cwiseAbs().maxCoeff() < 1e-9);
  // below the limit: CHOLMOD on the assembled normal matrix
  Optimizer d(p, {.auto_direct_limit = 5000});
  const PrecomputeReport& dr = d.precompute();
  CHECK(dr.backend == SolverBackend::cholmod);
  CHECK(dr.nnz_system > 0);
}

TEST_CASE("the METIS ordering (fairmesh's call, 1 refinement pass) equals the other orderings") {
  // a pinned cotangent bi-Laplacian, the pattern of subdivision interpolation
  const auto m = fixtures::icosphere(5);  // 10242 vertices
  Problem p;
  p.vertex_count = static_cast<int>(m.V.rows());
  p.laplacian = laplacian(m.V, m.F, {.weights = LaplacianWeights::cotangent});
  for (int v = 0; v < p.vertex_count; v += 97) p.pinned.push_back(v);
  const Positions X0 = fixtures::noisy(m.V, 0.05, 7);
  const double diag = bbox_diagonal(m.V);
  std::vector<Positions> results;
  std::vector<std::size_t> fill;
  for (auto ordering : {Ordering::metis, Ordering::amd, Ordering::automatic}) {
    Optimizer opt(p, {.backend = SolverBackend::cholmod, .ordering = ordering});
    const PrecomputeReport& rep = opt.precompute();
    const SolveResult r = opt.solve({.reference = X0});
    CHECK(r.residual < 1e-10);
    results.push_back(r.positions);
    fill.push_back(rep.nnz_factor);
  }
  CHECK((results[0] - results[1]).rowwise().norm().maxCoeff() < 1e-9 * diag);
  CHECK((results[0] - results[2]).rowwise().norm().maxCoeff() < 1e-9 * diag);
  // nested dissection beats minimum degree on a 10k-vertex surface; a wrong
  // permutation convention would give several times the fill
  CHECK(fill[0] < fill[1]);
  CHECK(static_cast<double>(fill[0]) <= 1.1 * static_cast<double>(fill[2]));
  // deterministic: the same factor and solution again
  Optimizer again(p, {.backend = SolverBackend::cholmod});
  CHECK(again.precompute().nnz_factor == fill[0]);
  CHECK((again.solve({.reference = X0}).positions - results[0]).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("update_weights refactors and matches a fresh optimizer") {
  const auto m = fixtures::icosphere(2);
  Problem p = fairing_problem(m, 0.5);
  const Positions X0 = fixtures::noisy(m.V, 0.02, 9);
  Optimizer opt(p);
  opt.precompute();
  Problem q = p;
  for (auto& f : q.faces) f.weight = 0.2;
  opt.update_weights(q);
  const Positions a = opt.solve({.reference = X0}).positions;
  const Positions b = optimize(q, {.reference = X0}).positions;
  CHECK((a - b).cwiseAbs().maxCoeff() < 1e-12);
  Problem bad = p;
  bad.faces.pop_back();
  CHECK_THROWS_AS(opt.update_weights(bad), InvalidArgument);
}

TEST_CASE("unconstrained components give the documented error, or weak anchors on request") {
  // two spheres, only the first constrained, plus an isolated vertex
  const auto a = fixtures::icosphere(1);
  fixtures::VF m;
  const auto n = a.V.rows();
  m.V.resize(2 * n + 1, 3);
  m.V << a.V, (a.V.rowwise() + Eigen::RowVector3d(3, 0, 0)), Eigen::RowVector3d(9, 9, 9);
  m.F.resize(2 * a.F.rows(), 3);
  m.F << a.F, (a.F.array() + static_cast<int>(n)).matrix();
  Problem p;
  p.vertex_count = static_cast<int>(m.V.rows());
  p.laplacian = laplacian(m.V, m.F);
  add_face_constraints(p, a.F, 0.5);
  try {
    optimize(p, {.reference = m.V});
    FAIL("expected a ProcessingError");
  } catch (const ProcessingError& e) {
    const std::string msg = e.what();
    CHECK(msg.find("2 of 3 connected components carry no constraint") != std::string::npos);
  }
  p.free_components = FreeComponents::anchor;
  Optimizer opt(p);
  const auto& rep = opt.precompute();
  CHECK(rep.components == 3);
  CHECK(rep.anchored_components == 2);
  CHECK(rep.warnings.size() == 1);
  const SolveResult r = opt.solve({.reference = m.V});
  CHECK(r.positions.allFinite());
  // the weakly anchored sphere and the isolated vertex keep their place (no other term pulls them)
  CHECK((r.positions.row(2 * n) - m.V.row(2 * n)).norm() < 1e-12);
  // the anchors fix its translation only: it may contract, but stays where it was
  CHECK((r.positions.bottomRows(n + 1).colwise().mean() - m.V.bottomRows(n + 1).colwise().mean())
            .norm() < 1e-6);
}

TEST_CASE("degenerate input gives no NaN") {
  Positions V(6, 3);
  V << 0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0, 1, 0, 0, 1, 1, 0;
  Triangles F(4, 3);
  F << 0, 1, 2, 0, 1, 3, 1, 4, 5, 1, 5, 3;
  for (auto w :
       {LaplacianWeights::uniform, LaplacianWeights::cotangent, LaplacianWeights::mean_value}) {
    Problem p;
    p.vertex_count = 6;
    p.laplacian = laplacian(V, F, {.weights = w});
    add_face_constraints(p, F, 0.5);
    const SolveResult r = optimize(p, {.reference = V});
    CHECK(r.positions.allFinite());
    CHECK(r.residual < 1e-10);
  }
}

TEST_CASE("invalid problems and targets are rejected with InvalidArgument") {
  const auto m = fixtures::icosphere(1);
  Problem p = fairing_problem(m, 0.5);
  Problem bad = p;
  bad.vertices.push_back({static_cast<int>(m.V.rows()), 1.0});
  CHECK_THROWS_AS(Optimizer{bad}, InvalidArgument);
  bad = p;
  bad.faces[0].weight = -1.0;
  CHECK_THROWS_AS(Optimizer{bad}, InvalidArgument);
  bad = p;
  bad.pinned = {1, 1};
  CHECK_THROWS_AS(Optimizer{bad}, InvalidArgument);
  bad = p;
  bad.laplacian_weights = Eigen::VectorXd::Ones(3);
  CHECK_THROWS_AS(Optimizer{bad}, InvalidArgument);
  Optimizer opt(p);
  CHECK_THROWS_AS(opt.solve({.reference = Positions::Zero(3, 3)}), InvalidArgument);
  Positions nan = m.V;
  nan(0, 0) = std::nan("");
  CHECK_THROWS_AS(opt.solve({.reference = nan}), InvalidArgument);
  CHECK_THROWS_AS((Optimizer{p, {.threads = -1}}), InvalidArgument);
}

TEST_CASE("cancellation stops the solve with Cancelled") {
  const auto m = fixtures::icosphere(2);
  Progress progress;
  progress.cancel.cancel();
  CHECK_THROWS_AS(optimize(fairing_problem(m, 0.5), {.reference = m.V}, {}, progress), Cancelled);
  int calls = 0;
  Progress counting;
  counting.on_progress = [&](std::string_view, double f) {
    CHECK(f >= 0.0);
    CHECK(f <= 1.0);
    ++calls;
  };
  optimize(fairing_problem(m, 0.5), {.reference = m.V}, {}, counting);
  CHECK(calls >= 4);
}

TEST_CASE(
    "boundary modes: fixed pins the boundary, smooth fairs it as a curve, free lets it contract") {
  auto m = fixtures::grid(12, 12);
  const Positions X0 = fixtures::noisy(m.V, 0.01, 17);
  const auto mask = boundary_vertex_mask(static_cast<int>(m.V.rows()), m.F);
  auto boundary_shift = [&](const Positions& X) {
    double s = 0.0;
    for (Eigen::Index i = 0; i < X.rows(); ++i)
      if (mask[static_cast<std::size_t>(i)]) s = std::max(s, (X.row(i) - X0.row(i)).norm());
    return s;
  };
  auto solve = [&](BoundaryMode mode) {
    Problem p = make_problem(m.V, m.F, {}, mode);
    add_face_constraints(p, m.F, 0.3);
    return optimize(p, {.reference = X0}).positions;
  };
  const Positions fixed = solve(BoundaryMode::fixed), free = solve(BoundaryMode::free),
                  smooth = solve(BoundaryMode::smooth);
  CHECK(boundary_shift(fixed) == 0.0);
  CHECK(boundary_shift(free) > 0.0);
  CHECK(boundary_shift(smooth) > 0.0);
  // the smoothed boundary is a smoother curve than the noisy input: its
  // curve Laplacian shrinks
  const SparseMatrix Lc = laplacian(m.V, m.F, {.boundary = BoundaryRows::curve});
  auto curve_roughness = [&](const Positions& X) {
    const Positions LX = Lc * X;
    double s = 0.0;
    for (Eigen::Index i = 0; i < X.rows(); ++i)
      if (mask[static_cast<std::size_t>(i)]) s += LX.row(i).squaredNorm();
    return s;
  };
  CHECK(curve_roughness(smooth) < 0.5 * curve_roughness(X0));
  Problem pf = make_problem(m.V, m.F, {}, BoundaryMode::fixed);
  CHECK(pf.pinned.size() == 48);
}

TEST_CASE("solve_normal_equations: an assembled SPD system by every backend that takes one") {
  // M = L^T L + I on an icosphere (the shape of a fit step's normal equations), 3 columns
  const auto m = fixtures::icosphere(2);
  const Eigen::SparseMatrix<double> L(laplacian(m.V, m.F));
  Eigen::SparseMatrix<double> I(L.rows(), L.cols());
  I.setIdentity();
  const Eigen::SparseMatrix<double> M = Eigen::SparseMatrix<double>(L.transpose() * L) + I;
  const Eigen::MatrixXd B = fixtures::noisy(m.V, 0.05, 3);
  const Eigen::MatrixXd expected = Eigen::MatrixXd(M).ldlt().solve(B);
  for (SolverBackend b : {SolverBackend::automatic, SolverBackend::cholmod,
                          SolverBackend::eigen_ldlt, SolverBackend::conjugate_gradient}) {
    CAPTURE(to_string(b));
    Eigen::MatrixXd X = Eigen::MatrixXd::Zero(B.rows(), B.cols());
    const PrecomputeReport r =
        solve_normal_equations(M, B, X, {.backend = b, .cg_tolerance = 1e-12});
    CHECK((X - expected).cwiseAbs().maxCoeff() < 1e-8);
    CHECK((M * X - B).norm() / B.norm() < 1e-9);
    CHECK(r.unknowns == M.rows());
    CHECK(r.nnz_system == static_cast<std::size_t>(M.nonZeros()));
    CHECK(r.backend == (b == SolverBackend::automatic ? SolverBackend::cholmod : b));
    if (b == SolverBackend::cholmod || b == SolverBackend::eigen_ldlt) CHECK(r.nnz_factor > 0);
  }
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(B.rows(), B.cols());
  CHECK_THROWS_AS(solve_normal_equations(M, B, X, {.backend = SolverBackend::multigrid}),
                  InvalidArgument);
  Eigen::MatrixXd wrong = Eigen::MatrixXd::Zero(B.rows() - 1, 3);
  CHECK_THROWS_AS(solve_normal_equations(M, B, wrong), InvalidArgument);
}
