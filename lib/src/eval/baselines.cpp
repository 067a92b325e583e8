#include "fairmesh/eval/baselines.hpp"

#include <omp.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "fairmesh/core/error.hpp"

namespace fairmesh {

namespace {

// One-ring neighbours of the moving vertices in compressed rows.
struct Stencil {
  std::vector<std::int32_t> vertex;  // moving vertex indices
  std::vector<std::int32_t> offset;  // size vertex.size() + 1
  std::vector<std::int32_t> neighbour;
};

Stencil build_stencil(const TriMesh& mesh, SmoothingBoundary boundary) {
  Stencil s;
  s.offset.push_back(0);
  for (const auto vh : mesh.vertices()) {
    if (mesh.is_isolated(vh)) continue;
    const bool on_boundary = mesh.is_boundary(vh);
    if (on_boundary && boundary == SmoothingBoundary::fixed) continue;
    const std::size_t before = s.neighbour.size();
    for (const auto h : mesh.voh_range(vh)) {
      if (on_boundary && !mesh.is_boundary(mesh.edge_handle(h))) continue;
      s.neighbour.push_back(mesh.to_vertex_handle(h).idx());
    }
    if (s.neighbour.size() == before) continue;
    s.vertex.push_back(vh.idx());
    s.offset.push_back(static_cast<std::int32_t>(s.neighbour.size()));
  }
  return s;
}

int resolve_threads(int threads, const char* what) {
  if (threads < 0) throw InvalidArgument(std::string(what) + ": threads must be >= 0");
  return threads > 0 ? threads : omp_get_max_threads();
}

// x_i += factor * U(x_i) for all moving vertices, from the positions in `x`.
// `next` must hold the same positions as `x` for the vertices that do not move.
void umbrella_step(const Stencil& s, std::vector<double>& x, std::vector<double>& next,
                   double factor, int threads) {
  const auto n = static_cast<std::int64_t>(s.vertex.size());
#pragma omp parallel for schedule(static) num_threads(threads) if (n > 8192)
  for (std::int64_t k = 0; k < n; ++k) {
    const auto i = static_cast<std::size_t>(s.vertex[static_cast<std::size_t>(k)]);
    double avg[3] = {0.0, 0.0, 0.0};
    const std::int32_t b = s.offset[static_cast<std::size_t>(k)];
    const std::int32_t e = s.offset[static_cast<std::size_t>(k) + 1];
    for (std::int32_t j = b; j < e; ++j) {
      const auto nb = static_cast<std::size_t>(s.neighbour[static_cast<std::size_t>(j)]);
      for (int d = 0; d < 3; ++d) avg[d] += x[3 * nb + d];
    }
    const double inv = 1.0 / static_cast<double>(e - b);
    for (int d = 0; d < 3; ++d)
      next[3 * i + d] = x[3 * i + d] + factor * (avg[d] * inv - x[3 * i + d]);
  }
  x.swap(next);
}

SmoothingResult run(TriMesh& mesh, const double* factors, int nfactors, int iterations,
                    SmoothingBoundary boundary, int threads, const Progress& progress,
                    const char* phase) {
  const auto t0 = std::chrono::steady_clock::now();
  const Stencil s = build_stencil(mesh, boundary);
  std::vector<double> x(3 * mesh.n_vertices()), next;
  for (std::size_t i = 0; i < mesh.n_vertices(); ++i) {
    const auto& p = mesh.point(mesh.vertex_handle(static_cast<int>(i)));
    for (int d = 0; d < 3; ++d) x[3 * i + d] = p[d];
  }
  const std::vector<double> x0 = x;
  next = x;
  SmoothingResult r;
  r.moving_vertices = s.vertex.size();
  auto write_back = [&] {
    for (const std::int32_t v : s.vertex) {
      const auto i = static_cast<std::size_t>(v);
      mesh.set_point(mesh.vertex_handle(v), TriMesh::Point(x[3 * i], x[3 * i + 1], x[3 * i + 2]));
    }
  };
  for (int it = 0; it < iterations; ++it) {
    if (progress.cancel.cancelled()) {
      write_back();
      throw Cancelled();
    }
    for (int f = 0; f < nfactors; ++f) {
      umbrella_step(s, x, next, factors[f], threads);
      ++r.steps;
    }
    progress.report(phase, static_cast<double>(it + 1) / iterations);
  }
  write_back();
  for (const std::int32_t v : s.vertex) {
    const auto i = static_cast<std::size_t>(v);
    const double dx = x[3 * i] - x0[3 * i], dy = x[3 * i + 1] - x0[3 * i + 1],
                 dz = x[3 * i + 2] - x0[3 * i + 2];
    r.max_displacement = std::max(r.max_displacement, std::sqrt(dx * dx + dy * dy + dz * dz));
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace

SmoothingResult laplacian_smooth(TriMesh& mesh, const LaplacianSmoothingOptions& options,
                                 const Progress& progress) {
  if (!(options.lambda > 0.0 && options.lambda <= 1.0))
    throw InvalidArgument("laplacian smoothing: lambda must be in (0, 1], got " +
                          std::to_string(options.lambda));
  if (options.iterations < 0) throw InvalidArgument("laplacian smoothing: iterations must be >= 0");
  const int threads = resolve_threads(options.threads, "laplacian smoothing");
  const double f[1] = {options.lambda};
  return run(mesh, f, 1, options.iterations, options.boundary, threads, progress,
             "laplacian smoothing");
}

SmoothingResult taubin_smooth(TriMesh& mesh, const TaubinOptions& options,
                              const Progress& progress) {
  if (!(options.lambda > 0.0 && options.lambda <= 1.0))
    throw InvalidArgument("taubin smoothing: lambda must be in (0, 1], got " +
                          std::to_string(options.lambda));
  if (!(options.mu < -options.lambda && options.mu >= -1.0))
    throw InvalidArgument("taubin smoothing: mu must be in [-1, -lambda), got " +
                          std::to_string(options.mu));
  if (options.iterations < 0) throw InvalidArgument("taubin smoothing: iterations must be >= 0");
  const int threads = resolve_threads(options.threads, "taubin smoothing");
  const double f[2] = {options.lambda, options.mu};
  return run(mesh, f, 2, options.iterations, options.boundary, threads, progress,
             "taubin smoothing");
}

}  // namespace fairmesh
