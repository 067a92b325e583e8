// Benchmark of the global solve: Laplacian construction, assembly of A^T A,
// analysis, factorization, solve, and an extra right-hand side with a reused
// factorization, per backend, for generated grids of growing size (and for mesh
// files given on the command line). Prints the table and writes it to
// docs/benchmarks/solver.md (or --out FILE).
//
//   bench_solver [--runs N] [--max-vertices N] [--backends LIST] [--out FILE] [MESH...]
//
// --backends: comma-separated subset of cholmod, conjugate_gradient, eigen_ldlt
// (default: all; eigen_ldlt only up to 120k vertices). The 4M-vertex grid is
// included with --max-vertices 4100000 (one run).

#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/solve/laplacian.hpp"
#include "fairmesh/solve/solver.hpp"
#include "fairmesh/scene/weld.hpp"
#include "huge_pages.hpp"

using namespace fairmesh;
using namespace fairmesh::bench;

namespace {

struct BenchMesh {
  std::string name;
  Positions V;
  Triangles F;
};

BenchMesh grid(int n) {
  BenchMesh m;
  m.name = "grid " + std::to_string((n + 1) * (n + 1) / 1000) + "k";
  m.V.resize((n + 1) * (n + 1), 3);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      // a gently curved sheet so cotangent weights are not trivial
      const double x = double(i) / n, y = double(j) / n;
      m.V.row(j * (n + 1) + i) << x, y, 0.1 * std::sin(6 * x) * std::cos(5 * y);
    }
  m.F.resize(2 * n * n, 3);
  int f = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      m.F.row(f++) << a, b, d;
      m.F.row(f++) << a, d, c;
    }
  return m;
}

struct Row {
  std::string mesh, problem, backend;
  int vertices = 0;
  double laplacian = 0, assembly = 0, analysis = 0, factor = 0, solve = 0, extra = 0;
  double residual = 0;
  int iterations = 0;
  std::size_t nnz_system = 0, nnz_factor = 0, memory = 0;
};

enum class Kind { denoise, mu_all };

Problem make_problem(const BenchMesh& m, Kind kind, LaplacianWeights w, double* laplacian_seconds) {
  Problem p;
  p.vertex_count = static_cast<int>(m.V.rows());
  auto t0 = Clock::now();
  p.laplacian = laplacian(m.V, m.F, {.weights = w});
  *laplacian_seconds = seconds_since(t0);
  if (kind == Kind::denoise) {
    add_face_constraints(p, m.F, 0.5);
  } else {
    p.vertices.reserve(static_cast<std::size_t>(p.vertex_count));
    for (int i = 0; i < p.vertex_count; ++i) p.vertices.push_back({i, 1.0});
  }
  p.free_components = FreeComponents::anchor;  // scans have isolated vertices
  return p;
}

Row run(const BenchMesh& m, Kind kind, SolverBackend backend, int runs) {
  std::vector<double> lap, as, an, fa, so, ex;
  Row row;
  row.mesh = m.name;
  row.vertices = static_cast<int>(m.V.rows());
  row.problem = kind == Kind::denoise ? "L + faces (λ=0.5)" : "L + μ=1 all";
  row.backend = to_string(backend);
  Positions V2 = m.V;
  V2.col(2) *= 1.01;
  for (int r = 0; r < runs; ++r) {
    double lap_s = 0;
    Problem p = make_problem(m, kind, LaplacianWeights::uniform, &lap_s);
    Optimizer opt(std::move(p), {.backend = backend, .cg_tolerance = 1e-10});
    const auto& rep = opt.precompute();
    const SolveResult s1 = opt.solve({.reference = m.V});
    auto t0 = Clock::now();
    const SolveResult s2 = opt.solve({.reference = V2});
    const double extra = seconds_since(t0);
    lap.push_back(lap_s);
    as.push_back(rep.assembly_seconds);
    an.push_back(rep.analysis_seconds);
    fa.push_back(rep.factorization_seconds);
    so.push_back(s1.rhs_seconds + s1.solve_seconds);
    ex.push_back(extra);
    row.residual = std::max(s1.residual, s2.residual);
    row.iterations = s1.iterations;
    row.nnz_system = rep.nnz_system;
    row.nnz_factor = rep.nnz_factor;
    row.memory = rep.peak_memory_bytes;
  }
  row.laplacian = median(lap);
  row.assembly = median(as);
  row.analysis = median(an);
  row.factor = median(fa);
  row.solve = median(so);
  row.extra = median(ex);
  return row;
}

std::string fmt(double s) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(s < 0.1 ? 3 : 2) << s;
  return o.str();
}

}  // namespace

int main(int argc, char** argv) {
  fairmesh::tools::tune_malloc(argv);
  int runs = 3;
  int max_vertices = 1100000;
  std::string out = "docs/benchmarks/solver.md";
  std::vector<std::string> files;
  std::vector<SolverBackend> chosen = {SolverBackend::cholmod, SolverBackend::conjugate_gradient,
                                       SolverBackend::eigen_ldlt};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc)
      runs = std::atoi(argv[++i]);
    else if (a == "--max-vertices" && i + 1 < argc)
      max_vertices = std::atoi(argv[++i]);
    else if (a == "--out" && i + 1 < argc)
      out = argv[++i];
    else if (a == "--backends" && i + 1 < argc) {
      chosen.clear();
      std::stringstream list(argv[++i]);
      for (std::string b; std::getline(list, b, ',');) {
        if (b == "cholmod")
          chosen.push_back(SolverBackend::cholmod);
        else if (b == "conjugate_gradient" || b == "cg")
          chosen.push_back(SolverBackend::conjugate_gradient);
        else if (b == "eigen_ldlt")
          chosen.push_back(SolverBackend::eigen_ldlt);
        else {
          std::cerr << "bench_solver: unknown backend '" << b << "'\n";
          return 1;
        }
      }
    } else
      files.push_back(a);
  }
  std::vector<BenchMesh> meshes;
  for (int n : {99, 315, 999, 1999})
    if ((n + 1) * (n + 1) <= max_vertices) meshes.push_back(grid(n));
  for (const auto& f : files) {
    try {
      Scene s = read_scene(f);
      WeldedMesh w = weld(s.meshes.at(0));
      BenchMesh m;
      m.name = std::filesystem::path(f).filename().string();
      m.V = positions(w.mesh);
      m.F = triangles(w.mesh);
      meshes.push_back(std::move(m));
    } catch (const std::exception& e) {
      std::cerr << "bench_solver: skipping " << f << ": " << e.what() << "\n";
    }
  }
  std::vector<Row> rows;
  for (const auto& m : meshes) {
    for (Kind kind : {Kind::denoise, Kind::mu_all}) {
      for (auto b : chosen) {
        if (b == SolverBackend::eigen_ldlt && m.V.rows() > 120000) continue;
        const int r = m.V.rows() > 1500000 ? 1 : runs;
        Row row = run(m, kind, b, r);
        std::cout << row.mesh << " | " << row.problem << " | " << row.backend << " | lap "
                  << fmt(row.laplacian) << " asm " << fmt(row.assembly) << " an "
                  << fmt(row.analysis) << " fac " << fmt(row.factor) << " solve " << fmt(row.solve)
                  << " extra " << fmt(row.extra) << " res " << row.residual << " it "
                  << row.iterations << std::endl;
        rows.push_back(row);
      }
    }
  }
  std::ofstream md(out);
  md << "# Solver benchmark\n\n"
     << "Generated by `build/release/tools/bench/bench_solver";
  for (int i = 1; i < argc; ++i) md << " " << argv[i];
  md << "` on " << today() << ".\n\n"
     << "Machine: " << machine_description() << "; malloc "
     << (std::getenv("GLIBC_TUNABLES") &&
                 std::string(std::getenv("GLIBC_TUNABLES")).find("hugetlb=1") != std::string::npos
             ? "with transparent huge pages (tools/huge_pages.hpp)"
             : "with 4 KiB pages (FAIRMESH_HUGE_PAGES=0)")
     << ". Times in seconds, medians of " << runs
     << " runs (1 run above 1.5M vertices). The machine is shared: compare ratios within this "
        "table.\n\n"
     << "Problem rows: uniform Laplacian plus either a face-barycenter row per triangle (λ = 0.5, "
        "the "
        "denoise system) or a positional row on every vertex (μ = 1). *solve* is the first solve "
        "including the right-hand side (x, y, z together); *extra rhs* is a second solve with new "
        "targets reusing the factorization. Memory is the optimizer's estimate (system + "
        "factor).\n\n"
     << "| mesh | vertices | problem | backend | Laplacian | assembly | analysis | factorization | "
        "solve | extra rhs | "
        "CG iterations | nnz(AᵀA) | nnz(factor) | memory MB | residual |\n"
     << "|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& r : rows)
    md << "| " << r.mesh << " | " << r.vertices << " | " << r.problem << " | " << r.backend << " | "
       << fmt(r.laplacian) << " | " << fmt(r.assembly) << " | " << fmt(r.analysis) << " | "
       << fmt(r.factor) << " | " << fmt(r.solve) << " | " << fmt(r.extra) << " | " << r.iterations
       << " | " << r.nnz_system << " | " << r.nnz_factor << " | " << r.memory / 1000000 << " | "
       << std::scientific << std::setprecision(1) << r.residual << std::defaultfloat << " |\n";
  std::cout << "wrote " << out << "\n";
  return 0;
}
