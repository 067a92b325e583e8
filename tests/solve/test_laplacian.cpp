#include <doctest/doctest.h>

#include <cmath>

#include "fairmesh/core/error.hpp"
#include "fairmesh/solve/laplacian.hpp"
#include "fixtures.hpp"

using namespace fairmesh;

namespace {

const LaplacianWeights all_schemes[] = {LaplacianWeights::uniform, LaplacianWeights::cotangent,
                                        LaplacianWeights::inverse_distance,
                                        LaplacianWeights::mean_value};

double max_abs(const Eigen::MatrixXd& M) {
  return M.size() ? M.cwiseAbs().maxCoeff() : 0.0;
}

}  // namespace

TEST_CASE("constant vectors are in the null space of every scheme, at every scale") {
  const auto sphere = fixtures::icosphere(2);
  const auto grid = fixtures::grid(7, 5, 2.0, 1.0);
  for (double scale : {1.0, 1e-6, 1e6}) {
    for (const auto* m : {&sphere, &grid}) {
      for (auto scheme : all_schemes) {
        CAPTURE(scale);
        CAPTURE(static_cast<int>(scheme));
        LaplacianStats st;
        const SparseMatrix L = laplacian(Positions(scale * m->V), m->F, {.weights = scheme}, &st);
        REQUIRE(L.rows() == m->V.rows());
        const Eigen::VectorXd ones = Eigen::VectorXd::Ones(L.cols());
        CHECK(max_abs(L * ones) < 1e-14);
        for (int i = 0; i < L.rows(); ++i) CHECK(L.coeff(i, i) == 1.0);
        const Eigen::MatrixXd Ld(L);
        CHECK(Ld.allFinite());
        CHECK(st.uniform_fallback_rows == 0);
      }
    }
  }
}

TEST_CASE("every scheme is scale invariant after row normalisation") {
  const auto m = fixtures::icosphere(2);
  for (auto scheme : all_schemes) {
    const Eigen::MatrixXd L1(laplacian(m.V, m.F, {.weights = scheme}));
    for (double scale : {1e-6, 1e6}) {
      const Eigen::MatrixXd Ls(laplacian(Positions(scale * m.V), m.F, {.weights = scheme}));
      CHECK(max_abs(L1 - Ls) < 1e-12);
    }
  }
}

TEST_CASE("uniform and cotangent weights on a regular grid match the analytic values") {
  // Cells split along the (i,j)-(i+1,j+1) diagonal: every triangle is right
  // isosceles, so axis edges have cot 45 + cot 45 and diagonals cot 90 + cot 90.
  const int n = 6;
  const auto m = fixtures::grid(n, n);
  const int c = 3 * (n + 1) + 3;  // an interior vertex
  const int right = c + 1, left = c - 1, up = c + n + 1, down = c - n - 1;
  const int diag_up = c + n + 2, diag_down = c - n - 2;
  for (double scale : {1.0, 1e-6, 1e6}) {
    const Positions V = scale * m.V;
    const SparseMatrix U = laplacian(V, m.F, {.weights = LaplacianWeights::uniform});
    for (int j : {right, left, up, down, diag_up, diag_down})
      CHECK(U.coeff(c, j) == doctest::Approx(-1.0 / 6.0));
    CHECK(U.row(c).nonZeros() == 7);
    const SparseMatrix C = laplacian(V, m.F, {.weights = LaplacianWeights::cotangent});
    for (int j : {right, left, up, down})
      CHECK(C.coeff(c, j) == doctest::Approx(-0.25).epsilon(1e-12));
    for (int j : {diag_up, diag_down}) CHECK(std::abs(C.coeff(c, j)) < 1e-12);
  }
}

TEST_CASE("cotangent and mean-value Laplacians reproduce linear functions on planar meshes") {
  // Linear precision: on a planar mesh, interior rows of L applied to the
  // positions vanish (for cotangent only without clamping negative weights).
  auto m = fixtures::grid(9, 9);
  fixtures::Normal g(7);
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    const double x = m.V(i, 0), y = m.V(i, 1);
    if (x > 0 && x < 1 && y > 0 && y < 1) {
      m.V(i, 0) += 0.02 * g();
      m.V(i, 1) += 0.02 * g();
    }
  }
  const auto boundary = boundary_vertex_mask(static_cast<int>(m.V.rows()), m.F);
  for (auto scheme : {LaplacianWeights::cotangent, LaplacianWeights::mean_value}) {
    const SparseMatrix L = laplacian(m.V, m.F, {.weights = scheme, .clamp_negative = false});
    const Positions LV = L * m.V;
    double worst = 0.0;
    for (Eigen::Index i = 0; i < m.V.rows(); ++i)
      if (!boundary[static_cast<std::size_t>(i)]) worst = std::max(worst, LV.row(i).norm());
    CHECK(worst < 1e-12);
  }
  // The uniform Laplacian does not (it is what regularises triangle shapes).
  const Positions LU = laplacian(m.V, m.F) * m.V;
  double worst = 0.0;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i)
    if (!boundary[static_cast<std::size_t>(i)]) worst = std::max(worst, LU.row(i).norm());
  CHECK(worst > 1e-4);
}

TEST_CASE("cotangent weights on a sphere point along the normal") {
  const auto m = fixtures::icosphere(3);
  const Positions LV = laplacian(m.V, m.F, {.weights = LaplacianWeights::cotangent}) * m.V;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    const Eigen::RowVector3d n = m.V.row(i).normalized();
    const double tangential = (LV.row(i) - LV.row(i).dot(n) * n).norm();
    CHECK(tangential < 0.05 * LV.row(i).norm());
    CHECK(LV.row(i).dot(n) > 0.0);  // v_i - average of the ring points outwards on a convex surface
  }
}

TEST_CASE("degenerate triangles and isolated vertices give finite Laplacians") {
  Positions V(7, 3);
  V << 0, 0, 0,  //
      1, 0, 0,   //
      2, 0, 0,   // collinear with 0 and 1
      0, 1, 0,   //
      1, 0, 0,   // coincident with 1
      1, 1, 0,   //
      5, 5, 5;   // isolated
  Triangles F(4, 3);
  F << 0, 1, 2,  // zero area
      0, 1, 3,   //
      1, 4, 5,   // zero-length edge
      1, 5, 3;
  for (auto scheme : all_schemes) {
    LaplacianStats st;
    const Eigen::MatrixXd L(laplacian(V, F, {.weights = scheme}, &st));
    CHECK(L.allFinite());
    CHECK(L.row(6).cwiseAbs().sum() == 0.0);
    CHECK(st.isolated_vertices == 1);
    CHECK(max_abs(L * Eigen::VectorXd::Ones(7)) < 1e-14);
    if (scheme == LaplacianWeights::cotangent || scheme == LaplacianWeights::mean_value)
      CHECK(st.degenerate_corners >= 6);
  }
}

TEST_CASE("boundary rows along the curve use only the two boundary neighbours") {
  const int n = 4;
  const auto m = fixtures::grid(n, n);
  const SparseMatrix L = laplacian(m.V, m.F, {.boundary = BoundaryRows::curve});
  const int b = 2;  // on the bottom edge, neighbours 1 and 3 along it
  CHECK(L.row(b).nonZeros() == 3);
  CHECK(L.coeff(b, 1) == doctest::Approx(-0.5));
  CHECK(L.coeff(b, 3) == doctest::Approx(-0.5));
  const auto mask = boundary_vertex_mask(static_cast<int>(m.V.rows()), m.F);
  int count = 0;
  for (bool x : mask) count += x;
  CHECK(count == 4 * n);
  CHECK(unique_edges(m.F).size() == static_cast<std::size_t>(3 * n * n + 2 * n));
}

TEST_CASE("uniform Laplacian from an edge list matches the triangle version") {
  const auto m = fixtures::icosphere(1);
  const Eigen::MatrixXd A(uniform_laplacian(static_cast<int>(m.V.rows()), unique_edges(m.F)));
  const Eigen::MatrixXd B(laplacian(m.V, m.F));
  CHECK(max_abs(A - B) < 1e-15);
  CHECK_THROWS_AS(uniform_laplacian(3, {{0, 5}}), InvalidArgument);
}
