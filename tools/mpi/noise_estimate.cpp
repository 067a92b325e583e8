// The distributed noise estimate (noise_estimate.hpp).

#include "noise_estimate.hpp"

#include <petscvec.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <set>
#include <vector>

#include "fairmesh/algorithms/denoise.hpp"
#include "fairmesh/solve/solver.hpp"

namespace fairmesh::mpi {

namespace {

/// Owned values (bs per vertex) in, owned + ghost values out: a ghosted PETSc
/// vector over the local mesh's distributed numbering.
std::vector<double> with_ghosts(const Session& s, const LocalMesh& m,
                                const std::vector<double>& own, int bs) {
  std::vector<PetscInt> ghosts(m.global.begin() + m.owned(), m.global.end());
  Vec v;
  check_petsc(VecCreateGhostBlock(s.comm(), bs, bs * m.owned(), PETSC_DECIDE,
                                  static_cast<PetscInt>(ghosts.size()), ghosts.data(), &v),
              "VecCreateGhostBlock");
  PetscScalar* a = nullptr;
  VecGetArray(v, &a);
  std::copy(own.begin(), own.end(), a);
  VecRestoreArray(v, &a);
  VecGhostUpdateBegin(v, INSERT_VALUES, SCATTER_FORWARD);
  VecGhostUpdateEnd(v, INSERT_VALUES, SCATTER_FORWARD);
  Vec local;
  VecGhostGetLocalForm(v, &local);
  const PetscScalar* b = nullptr;
  VecGetArrayRead(local, &b);
  std::vector<double> out(b, b + bs * m.global.size());
  VecRestoreArrayRead(local, &b);
  VecGhostRestoreLocalForm(v, &local);
  VecDestroy(&v);
  return out;
}

/// Per owned vertex: unique neighbours and interior flag (exact: all its faces are local).
struct Rings {
  std::vector<std::vector<int>> nb;
  std::vector<char> interior;
};

Rings rings(const LocalMesh& m) {
  Rings r{std::vector<std::vector<int>>(static_cast<std::size_t>(m.owned())),
          std::vector<char>(static_cast<std::size_t>(m.owned()), 1)};
  std::vector<std::vector<int>> edge_faces(static_cast<std::size_t>(m.owned()));
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = m.F(f, k), b = m.F(f, (k + 1) % 3);
      if (a < m.owned()) edge_faces[static_cast<std::size_t>(a)].push_back(b);
      if (b < m.owned()) edge_faces[static_cast<std::size_t>(b)].push_back(a);
    }
  for (int v = 0; v < m.owned(); ++v) {
    auto& e = edge_faces[static_cast<std::size_t>(v)];
    std::sort(e.begin(), e.end());
    auto& nb = r.nb[static_cast<std::size_t>(v)];
    for (std::size_t i = 0; i < e.size();) {
      std::size_t j = i;
      while (j < e.size() && e[j] == e[i]) ++j;
      if (j - i != 2) r.interior[static_cast<std::size_t>(v)] = 0;  // boundary / non-manifold
      nb.push_back(e[i]);
      i = j;
    }
  }
  return r;
}

}  // namespace

NoiseEstimate estimate_noise_distributed(const Session& s, const LocalMesh& m) {
  const int no = m.owned();
  const Rings r = rings(m);
  // one-ring (doubled-area) normals of the owned vertices, then of the ghosts
  std::vector<double> n1(static_cast<std::size_t>(3 * no), 0.0);
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::RowVector3d fn =
        (m.V.row(m.F(f, 1)) - m.V.row(m.F(f, 0))).cross(m.V.row(m.F(f, 2)) - m.V.row(m.F(f, 0)));
    for (int k = 0; k < 3; ++k)
      if (m.F(f, k) < no)
        for (int c = 0; c < 3; ++c) n1[static_cast<std::size_t>(3 * m.F(f, k) + c)] += fn[c];
  }
  const std::vector<double> N = with_ghosts(s, m, n1, 3);
  // umbrella heights of the interior owned vertices: (h, degree, ok) per vertex
  std::vector<double> hdo(static_cast<std::size_t>(3 * no), 0.0);
  std::array<double, 6> mom{};  // m0, a0, c0, m1, a1, c1
  for (int v = 0; v < no; ++v) {
    const auto& nb = r.nb[static_cast<std::size_t>(v)];
    const auto d = static_cast<double>(nb.size());
    Eigen::RowVector3d n2(N[static_cast<std::size_t>(3 * v)],
                          N[static_cast<std::size_t>(3 * v + 1)],
                          N[static_cast<std::size_t>(3 * v + 2)]);
    Eigen::RowVector3d S = Eigen::RowVector3d::Zero();
    for (int j : nb) {
      S += m.V.row(j);
      for (int c = 0; c < 3; ++c) n2[c] += N[static_cast<std::size_t>(3 * j + c)];
    }
    hdo[static_cast<std::size_t>(3 * v + 1)] = d;
    const double len = n2.norm();
    if (!r.interior[static_cast<std::size_t>(v)] || nb.size() < 3 || !(len > 0.0)) continue;
    const double h = n2.dot(m.V.row(v) - S / d) / len;
    hdo[static_cast<std::size_t>(3 * v)] = h;
    hdo[static_cast<std::size_t>(3 * v + 2)] = 1.0;
    mom[0] += h * h;
    mom[1] += 1.0 + 1.0 / d;
    mom[2] += 1.0;
  }
  const std::vector<double> H = with_ghosts(s, m, hdo, 3);
  // edges between interior vertices, each counted by the rank owning its smaller index
  for (int v = 0; v < no; ++v)
    for (int j : r.nb[static_cast<std::size_t>(v)]) {
      const int gv = m.global[static_cast<std::size_t>(v)],
                gj = m.global[static_cast<std::size_t>(j)];
      if (gj < gv) continue;  // counted from the smaller end (here or on its owner)
      const auto a = static_cast<std::size_t>(3 * v), b = static_cast<std::size_t>(3 * j);
      if (H[a + 2] == 0.0 || H[b + 2] == 0.0) continue;
      mom[3] += H[a] * H[b];
      mom[4] += 2.0 / (H[a + 1] * H[b + 1]) - 1.0 / H[a + 1] - 1.0 / H[b + 1];
      mom[5] += 1.0;
    }
  std::array<double, 6> sum{};
  MPI_Allreduce(mom.data(), sum.data(), 6, MPI_DOUBLE, MPI_SUM, s.comm());
  if (sum[2] == 0.0 || sum[5] == 0.0) return {};
  const double m0 = sum[0] / sum[2], a0 = sum[1] / sum[2], m1 = sum[3] / sum[5],
               a1 = sum[4] / sum[5];
  const double sigma2 = std::max(0.0, (m0 - m1) / (a0 - a1));
  const double s2 = std::max(0.0, m0 - a0 * sigma2);
  return {std::sqrt(sigma2), std::sqrt(s2)};
}

double adaptive_lambda(const NoiseEstimate& e, double strength, int vertices) {
  const double wiener = e.sigma > 0.0 ? 0.5 * e.signal / e.sigma : 1.0;
  double lambda = std::clamp(wiener * std::pow(10.0, -1.3 * (strength - 0.7)), 0.02, 1.0);
  if (vertices > SolverOptions{}.auto_direct_limit)
    lambda = std::max(lambda, lambda_for_strength(strength));
  return lambda;
}

}  // namespace fairmesh::mpi
