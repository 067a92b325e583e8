// Closest-point tree benchmark: build time and query throughput on a generated
// 1M-triangle mesh and on a real scan, for near-surface queries (the projection
// use case) and for random queries in the bounding box, with 1 and 2 threads.
// Also verifies a sample of answers against brute force.
//
//   bench_closest_point [--scan PATH] [--out docs/benchmarks/closest_point.md]
//
// Without --scan, $FAIRMESH_BENCH_DATA/scan/bunny00.off is used if present.

#include <omp.h>
#include <cstdlib>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "fairmesh/core/mesh.hpp"
#include "fairmesh/core/random.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "huge_pages.hpp"

using namespace fairmesh;
using Clock = std::chrono::steady_clock;

namespace {

// Process CPU time (all threads): for single-threaded phases it measures the work
// itself, much less disturbed than wall-clock time by other jobs on the cores.
double cpu_seconds() {
  return static_cast<double>(std::clock()) / CLOCKS_PER_SEC;
}

using bench::median;
using bench::seconds_since;

// A bumpy torus: nu * nv vertices, 2 nu nv triangles.
void bumpy_torus(int nu, int nv, Positions& V, Triangles& F) {
  V.resize(static_cast<Eigen::Index>(nu) * nv, 3);
  F.resize(2 * static_cast<Eigen::Index>(nu) * nv, 3);
  const double R = 3.0, r = 1.0;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
      const double rr = r * (1.0 + 0.1 * std::sin(7 * u) * std::sin(5 * v));
      V.row(static_cast<Eigen::Index>(i) * nv + j) << (R + rr * std::cos(v)) * std::cos(u),
          (R + rr * std::cos(v)) * std::sin(u), rr * std::sin(v);
    }
  Eigen::Index f = 0;
  auto id = [&](int i, int j) { return (i % nu) * nv + (j % nv); };
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      F.row(f++) << id(i, j), id(i + 1, j), id(i + 1, j + 1);
      F.row(f++) << id(i, j), id(i + 1, j + 1), id(i, j + 1);
    }
}

struct Row {
  std::string mesh;
  std::size_t triangles = 0;
  double build_s = 0, build_cpu_s = 0;
  std::size_t nodes = 0;
  int depth = 0;
  std::string queries;
  std::size_t count = 0;
  double qps1 = 0, qps1_cpu = 0, qps2 = 0;
  int checked = 0, mismatches = 0;
};

void run(const std::string& name, const Positions& V, const Triangles& F, std::vector<Row>& rows) {
  std::vector<double> builds, build_cpu;
  std::unique_ptr<ClosestPointTree> tree;
  for (int rep = 0; rep < 3; ++rep) {
    const auto t0 = Clock::now();
    const double c0 = cpu_seconds();
    tree = std::make_unique<ClosestPointTree>(V, F);
    builds.push_back(seconds_since(t0));
    build_cpu.push_back(cpu_seconds() - c0);
  }
  const double build = median(builds);
  const auto box = tree->bounds();
  const double diag = box.diagonal().norm();
  Random rng(2024);

  const std::size_t nq = 1000000;
  Positions near(static_cast<Eigen::Index>(nq), 3), far(static_cast<Eigen::Index>(nq), 3);
  for (std::size_t i = 0; i < nq; ++i) {
    // near-surface: a random vertex moved by ~0.2% of the diagonal
    const auto v = static_cast<Eigen::Index>(rng.below(static_cast<std::uint64_t>(V.rows())));
    near.row(static_cast<Eigen::Index>(i)) =
        V.row(v) + 0.002 * diag * Eigen::RowVector3d(rng.normal(), rng.normal(), rng.normal());
    for (int k = 0; k < 3; ++k)
      far(static_cast<Eigen::Index>(i), k) = rng.uniform(box.min()[k], box.max()[k]);
  }
  for (const auto& [label, P] : {std::pair<const char*, const Positions*>{"near surface", &near},
                                 std::pair<const char*, const Positions*>{"random in box", &far}}) {
    Row row;
    row.mesh = name;
    row.triangles = tree->triangle_count();
    row.build_s = build;
    row.build_cpu_s = median(build_cpu);
    row.nodes = tree->node_count();
    row.depth = tree->depth();
    row.queries = label;
    row.count = nq;
    std::vector<ClosestPoint> r1, r2;
    {
      const auto t0 = Clock::now();
      const double c0 = cpu_seconds();
      r1 = tree->closest_batch(*P, {.threads = 1});
      row.qps1 = static_cast<double>(nq) / seconds_since(t0);
      row.qps1_cpu = static_cast<double>(nq) / (cpu_seconds() - c0);
    }
    {
      const auto t0 = Clock::now();
      r2 = tree->closest_batch(*P, {.threads = 2});
      row.qps2 = static_cast<double>(nq) / seconds_since(t0);
    }
    // determinism and a brute-force spot check
    for (std::size_t i = 0; i < nq; ++i)
      if (r1[i].face != r2[i].face || r1[i].squared_distance != r2[i].squared_distance) {
        std::cerr << "thread-count mismatch at query " << i << "\n";
        std::exit(1);
      }
    for (int s = 0; s < 20; ++s) {
      const auto i = static_cast<Eigen::Index>(rng.below(nq));
      const Eigen::Vector3d p = P->row(i).transpose();
      double best = std::numeric_limits<double>::infinity();
      for (Eigen::Index f = 0; f < F.rows(); ++f)
        best = std::min(
            best, closest_point_on_triangle(p, V.row(F(f, 0)).transpose(),
                                            V.row(F(f, 1)).transpose(), V.row(F(f, 2)).transpose())
                      .squared_distance);
      ++row.checked;
      if (std::abs(best - r1[static_cast<std::size_t>(i)].squared_distance) > 1e-12 * diag * diag)
        ++row.mismatches;
    }
    std::printf(
        "%-28s %9zu tris  build %.3f s  %-14s 1 thread %.3g q/s  2 threads %.3g q/s  (%d/%d "
        "brute-force checks ok)\n",
        name.c_str(), row.triangles, build, label, row.qps1, row.qps2, row.checked - row.mismatches,
        row.checked);
    rows.push_back(row);
  }
}

}  // namespace

int main(int argc, char** argv) {
  fairmesh::tools::tune_malloc(argv);
  std::string scan = std::getenv("FAIRMESH_BENCH_DATA")
                         ? std::string(std::getenv("FAIRMESH_BENCH_DATA")) + "/scan/bunny00.off"
                         : std::string();
  std::string out;
#ifdef FAIRMESH_SOURCE_DIR
  out = std::string(FAIRMESH_SOURCE_DIR) + "/docs/benchmarks/closest_point.md";
#endif
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--scan")
      scan = argv[i + 1];
    else if (a == "--out")
      out = argv[i + 1];
    else {
      std::cerr << "usage: bench_closest_point [--scan PATH] [--out FILE.md]\n";
      return 1;
    }
  }
  std::vector<Row> rows;
  {
    Positions V;
    Triangles F;
    bumpy_torus(1000, 500, V, F);
    run("bumpy torus (generated)", V, F, rows);
  }
  bool have_scan = std::filesystem::exists(scan);
  if (have_scan) {
    TriMesh mesh;
    if (!OpenMesh::IO::read_mesh(mesh, scan)) {
      std::cerr << "cannot read " << scan << "\n";
      return 2;
    }
    Positions V(static_cast<Eigen::Index>(mesh.n_vertices()), 3);
    for (const auto vh : mesh.vertices()) {
      const auto& p = mesh.point(vh);
      V.row(vh.idx()) << p[0], p[1], p[2];
    }
    Triangles F(static_cast<Eigen::Index>(mesh.n_faces()), 3);
    for (const auto fh : mesh.faces()) {
      int k = 0;
      for (const auto vh : mesh.fv_range(fh)) F(fh.idx(), k++) = vh.idx();
    }
    run(std::filesystem::path(scan).filename().string(), V, F, rows);
  } else {
    std::cerr << "note: " << scan << " not found, skipping the scan\n";
  }

  if (!out.empty()) {
    std::string load = "unknown";
    {
      std::ifstream la("/proc/loadavg");
      double l1 = 0;
      if (la >> l1) load = std::to_string(l1).substr(0, 4);
    }
    std::ostringstream md;
    md << "# Closest-point tree benchmark\n\n"
       << "Produced by `build/release/tools/bench/bench_closest_point` "
          "(tools/bench/bench_closest_point.cpp).\n"
       << "Release build, GCC, " << omp_get_num_procs() << " logical cores; 1-minute load average "
       << load << " when the run ended.\n"
       << "The machine is shared: with a load above the core count, wall-clock numbers are\n"
       << "pessimistic and only indicative (the 2-thread column especially).\n\n"
       << "Build time is the median of 3 builds. Each row runs 1,000,000 queries: *near surface* "
          "=\n"
       << "a random vertex displaced by a Gaussian of 0.2% of the bounding-box diagonal (the\n"
       << "projection use case), *random in box* = uniform in the mesh's bounding box. Results "
          "with\n"
       << "1 and 2 threads were checked to be identical, and 20 queries per row against brute\n"
       << "force. CPU columns use process CPU time (for the single-threaded queries it measures\n"
       << "the work itself, far less disturbed by other jobs than wall-clock time; from 65536\n"
       << "triangles the build runs its subtrees on all cores, so its CPU time is the sum).\n"
       << "Random queries in the torus' box include points in its hole, almost equidistant from a\n"
       << "whole ring of triangles, which the search must all visit: the slowest case.\n\n"
       << "| mesh | triangles | build wall (s) | build CPU (s) | nodes | depth | queries | 1 "
          "thread "
          "wall (q/s) | 1 thread CPU (q/s) | 2 threads wall (q/s) | brute-force checks |\n"
       << "|---|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|\n";
    char buf[512];
    for (const auto& r : rows) {
      std::snprintf(buf, sizeof buf,
                    "| %s | %zu | %.3f | %.3f | %zu | %d | %s | %.3g | %.3g | %.3g | %d/%d |\n",
                    r.mesh.c_str(), r.triangles, r.build_s, r.build_cpu_s, r.nodes, r.depth,
                    r.queries.c_str(), r.qps1, r.qps1_cpu, r.qps2, r.checked - r.mismatches,
                    r.checked);
      md << buf;
    }
    std::ofstream f(out);
    f << md.str();
    if (!f) {
      std::cerr << "cannot write " << out << "\n";
      return 4;
    }
    std::cout << "wrote " << out << "\n";
  }
  return 0;
}
