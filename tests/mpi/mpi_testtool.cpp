// Helper of the fairmesh-mpi tests (tests/mpi/CMakeLists.txt):
//
//   mpi_testtool mesh OUT.off N ridge|smooth
//                                     a noisy (N+1)^2-vertex height field with an
//                                     open border: ridge has a crease, a fold crease
//                                     meeting it in a corner; smooth has none
//   mpi_testtool ply OUT.ply N ridge|smooth [CUT]
//                                     the same mesh as binary little-endian PLY:
//                                     double x y z, a float `quality` (skipped by
//                                     the reader), uchar+int triangles; CUT bytes
//                                     cut off the end (a truncated file)
//   mpi_testtool fair IN OUT [--weights W] [--boundary B] [--lambda L] [--mu M] [--ring R]
//                                     the single-process reference of
//                                     `fairmesh-mpi fair`: make_problem +
//                                     face/vertex/one-ring rows, solved by CHOLMOD
//   mpi_testtool denoise IN OUT [--weights W] [--no-adaptive-lambda]
//                                     the library's denoise() (Mesh level, as
//                                     `fairmesh denoise`) with the steps after the
//                                     solve off and a direct (CHOLMOD) solve: the
//                                     exact reference for meshes above the CLI's
//                                     direct-solve limit (the Stanford dragon)
//   mpi_testtool compare A B TOL      max vertex distance / bounding-box diagonal of
//                                     A; exit 1 when above TOL or the meshes differ
//                                     in size

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "fairmesh/algorithms/denoise.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/scene/weld.hpp"
#include "fairmesh/solve/constraints.hpp"
#include "fairmesh/solve/solver.hpp"
#include "fixtures.hpp"

namespace {

using namespace fairmesh;

fixtures::VF test_mesh(int n, const std::string& shape) {
  fixtures::VF m = fixtures::grid(n, n);
  const bool ridge = shape == "ridge";
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    const double x = m.V(i, 0), y = m.V(i, 1);
    // ridge: a crease along x = 0.5, a fold along y = 0.7 on one side (a corner
    // where they meet); smooth: a bump without creases
    m.V(i, 2) = ridge ? -std::abs(x - 0.5) + (x < 0.5 ? 2.0 * std::max(0.0, y - 0.7) : 0.0)
                      : 0.2 * std::sin(3.0 * x) * std::cos(2.0 * y);
  }
  m.V = fixtures::noisy(m.V, (ridge ? 0.05 : 0.2) / n, 25);
  return m;
}

int write_mesh(const std::string& path, int n, const std::string& shape) {
  const fixtures::VF m = test_mesh(n, shape);
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return 2;
  std::fprintf(f, "OFF\n%d %d 0\n", static_cast<int>(m.V.rows()), static_cast<int>(m.F.rows()));
  for (Eigen::Index i = 0; i < m.V.rows(); ++i)
    std::fprintf(f, "%.17g %.17g %.17g\n", m.V(i, 0), m.V(i, 1), m.V(i, 2));
  for (Eigen::Index i = 0; i < m.F.rows(); ++i)
    std::fprintf(f, "3 %d %d %d\n", m.F(i, 0), m.F(i, 1), m.F(i, 2));
  return std::fclose(f) == 0 ? 0 : 2;
}

int write_ply(const std::string& path, int n, const std::string& shape, long cut) {
  const fixtures::VF m = test_mesh(n, shape);
  std::string out = "ply\nformat binary_little_endian 1.0\ncomment mpi_testtool\nelement vertex " +
                    std::to_string(m.V.rows()) +
                    "\nproperty double x\nproperty double y\nproperty double z\n"
                    "property float quality\nelement face " +
                    std::to_string(m.F.rows()) +
                    "\nproperty list uchar int vertex_indices\nend_header\n";
  auto put = [&out](const auto& v) { out.append(reinterpret_cast<const char*>(&v), sizeof(v)); };
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    for (int k = 0; k < 3; ++k) put(static_cast<double>(m.V(i, k)));
    put(static_cast<float>(i % 7));
  }
  for (Eigen::Index i = 0; i < m.F.rows(); ++i) {
    put(static_cast<unsigned char>(3));
    for (int k = 0; k < 3; ++k) put(static_cast<std::int32_t>(m.F(i, k)));
  }
  out.resize(out.size() - static_cast<std::size_t>(cut));
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 2;
  const bool ok = std::fwrite(out.data(), 1, out.size(), f) == out.size();
  return std::fclose(f) == 0 && ok ? 0 : 2;
}

std::string flag_value(const std::vector<std::string>& a, const std::string& flag,
                       const std::string& fallback) {
  for (std::size_t i = 0; i + 1 < a.size(); ++i)
    if (a[i] == flag) return a[i + 1];
  return fallback;
}

int reference_fair(const std::vector<std::string>& a) {
  Scene scene = read_scene(a[0]);
  Mesh& mesh = scene.meshes.at(0);
  WeldedMesh welded = weld(mesh);
  const Positions V = positions(welded.mesh);
  const Triangles F = triangles(welded.mesh);
  LaplacianOptions lo;
  const std::string w = flag_value(a, "--weights", "uniform");
  lo.weights = w == "cotangent" ? LaplacianWeights::cotangent : LaplacianWeights::uniform;
  const std::string b = flag_value(a, "--boundary", "fixed");
  const BoundaryMode mode = b == "free"     ? BoundaryMode::free
                            : b == "smooth" ? BoundaryMode::smooth
                                            : BoundaryMode::fixed;
  Problem p = make_problem(V, F, lo, mode);
  add_face_constraints(p, F, std::stod(flag_value(a, "--lambda", "0.5")));
  const double mu = std::stod(flag_value(a, "--mu", "0"));
  if (mu > 0)
    for (int v = 0; v < p.vertex_count; ++v) p.vertices.push_back({v, mu});
  const double rho = std::stod(flag_value(a, "--ring", "0"));
  if (rho > 0)
    for (int v = 0; v < p.vertex_count; ++v) p.rings.push_back({v, rho});
  SolverOptions so;
  so.backend = SolverBackend::cholmod;
  const SolveResult r = optimize(p, {.reference = V}, so);
  set_positions(welded.mesh, r.positions);
  unweld_positions(welded, mesh);
  write_scene(scene, a[1]);
  return 0;
}

int reference_denoise(const std::vector<std::string>& a) {
  Scene scene = read_scene(a[0]);
  DenoiseOptions o;
  o.weights = flag_value(a, "--weights", "uniform") == "cotangent" ? LaplacianWeights::cotangent
                                                                   : LaplacianWeights::uniform;
  o.normal_guided = NormalGuidedMode::off;
  o.preserve_volume = false;
  o.adaptive_lambda = std::find(a.begin(), a.end(), "--no-adaptive-lambda") == a.end();
  o.noise_budget = 0.0;
  o.normal_displacement = false;
  o.fold_guard = false;
  o.solver.backend = SolverBackend::cholmod;
  for (Mesh& m : scene.meshes) denoise(m, o);
  write_scene(scene, a[1]);
  return 0;
}

Positions all_positions(const Scene& s) {
  std::vector<double> v;
  for (const auto& m : s.meshes)
    for (const auto& p : m.primitives)
      if (const AttributeStream* a = p.find("POSITION"))
        v.insert(v.end(), a->values.begin(), a->values.end());
  Positions X(static_cast<Eigen::Index>(v.size() / 3), 3);
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    for (int k = 0; k < 3; ++k) X(i, k) = v[static_cast<std::size_t>(3 * i + k)];
  return X;
}

int compare(const std::string& pa, const std::string& pb, double tol) {
  const Positions A = all_positions(read_scene(pa)), B = all_positions(read_scene(pb));
  if (A.rows() != B.rows() || A.rows() == 0) {
    std::cout << "vertex counts differ: " << A.rows() << " and " << B.rows() << "\n";
    return 1;
  }
  const double diag = (A.colwise().maxCoeff() - A.colwise().minCoeff()).norm();
  const double d = (A - B).rowwise().norm().maxCoeff() / diag;
  const double moved = (A - B).rowwise().norm().mean() / diag;
  std::cout << "max vertex distance / bbox diagonal = " << d << " (mean " << moved << ", tolerance "
            << tol << ", " << A.rows() << " vertices)\n";
  return d <= tol ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> a(argv + 1, argv + argc);
  try {
    if (a.size() == 4 && a[0] == "mesh") return write_mesh(a[1], std::stoi(a[2]), a[3]);
    if ((a.size() == 4 || a.size() == 5) && a[0] == "ply")
      return write_ply(a[1], std::stoi(a[2]), a[3], a.size() == 5 ? std::stol(a[4]) : 0);
    if (a.size() >= 3 && a[0] == "fair") return reference_fair({a.begin() + 1, a.end()});
    if (a.size() >= 3 && a[0] == "denoise") return reference_denoise({a.begin() + 1, a.end()});
    if (a.size() == 4 && a[0] == "compare") return compare(a[1], a[2], std::stod(a[3]));
  } catch (const std::exception& e) {
    std::cerr << "mpi_testtool: " << e.what() << "\n";
    return 2;
  }
  std::cerr << "usage: mpi_testtool mesh OUT N ridge|smooth | ply OUT N ridge|smooth [CUT] | fair "
               "IN OUT [flags] | denoise IN OUT "
               "[flags] | "
               "compare A B TOL\n";
  return 1;
}
