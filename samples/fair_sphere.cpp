// Example: the core API on its own. Builds a noisy sphere in code, fairs it with
// one global solve (uniform Laplacian + face barycenter rows), then re-solves
// for a second noisy copy reusing the factorization, and prints what changed.
//
//   build/release/samples/fair_sphere

#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include "fairmesh/solve/constraints.hpp"
#include "fairmesh/solve/solver.hpp"

using namespace fairmesh;

namespace {

// An octahedron refined k times and projected onto the unit sphere.
void sphere(int k, Positions& V, Triangles& F) {
  std::vector<Eigen::Vector3d> v = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                    {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
  std::vector<std::array<int, 3>> f = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                                       {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  for (int l = 0; l < k; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto m = [&](int a, int b) {
      auto key = std::minmax(a, b);
      if (auto it = mid.find(key); it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<std::array<int, 3>> g;
    for (auto [a, b, c] : f) {
      const int ab = m(a, b), bc = m(b, c), ca = m(c, a);
      g.insert(g.end(), {{a, ab, ca}, {b, bc, ab}, {c, ca, bc}, {ab, bc, ca}});
    }
    f = g;
  }
  V.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (std::size_t i = 0; i < v.size(); ++i) V.row(static_cast<Eigen::Index>(i)) = v[i].transpose();
  F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (std::size_t i = 0; i < f.size(); ++i)
    F.row(static_cast<Eigen::Index>(i)) << f[i][0], f[i][1], f[i][2];
}

double radius_error(const Positions& X) {
  double s = 0;
  for (Eigen::Index i = 0; i < X.rows(); ++i) s += std::pow(X.row(i).norm() - 1.0, 2);
  return std::sqrt(s / static_cast<double>(X.rows()));
}

}  // namespace

int main() {
  Positions V;
  Triangles F;
  sphere(5, V, F);
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 0.01);
  auto noisy = [&] {
    Positions X = V;
    for (Eigen::Index i = 0; i < X.rows(); ++i) X.row(i) += X.row(i) * noise(rng);
    return X;
  };
  const Positions X1 = noisy(), X2 = noisy();

  // fairness: uniform Laplacian; fidelity: one barycenter row per face (lambda = 0.3)
  Problem problem = make_problem(V, F, {.weights = LaplacianWeights::uniform});
  add_face_constraints(problem, F, 0.3);

  Optimizer optimizer(problem, {.backend = SolverBackend::cholmod});
  const PrecomputeReport& pre = optimizer.precompute();
  const SolveResult a = optimizer.solve({.reference = X1});
  const SolveResult b = optimizer.solve({.reference = X2});  // no refactorization

  std::printf("%d vertices, %zu non-zeros in A^T A, %zu in the factor\n", pre.unknowns,
              pre.nnz_system, pre.nnz_factor);
  std::printf("assembly %.3f s, analysis %.3f s, factorization %.3f s; solves %.4f s and %.4f s\n",
              pre.assembly_seconds, pre.analysis_seconds, pre.factorization_seconds,
              a.solve_seconds, b.solve_seconds);
  std::printf("RMS radius error: noisy %.5f -> faired %.5f (second copy %.5f -> %.5f)\n",
              radius_error(X1), radius_error(a.positions), radius_error(X2),
              radius_error(b.positions));
  std::printf("residual %.2e, energy %.4g -> %.4g\n", a.residual, a.energy_before.total(),
              a.energy_after.total());
  return a.residual < 1e-10 && radius_error(a.positions) < radius_error(X1) ? 0 : 1;
}
