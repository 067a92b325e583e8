// Compiled with -ffp-contract=off (see lib/CMakeLists.txt) so that the displaced
// positions are bit-identical across compilers and targets.
#include "fairmesh/eval/noise.hpp"

#include <cmath>
#include <string>
#include <vector>

#include "fairmesh/core/error.hpp"
#include "fairmesh/core/random.hpp"

namespace fairmesh {

namespace {
// Local copy of metrics' mean edge length so that it, too, is compiled without
// contraction.
double edge_length_mean(const TriMesh& mesh) {
  double sum = 0.0;
  std::size_t n = 0;
  for (const auto eh : mesh.edges()) {
    const auto h = mesh.halfedge_handle(eh, 0);
    sum += (mesh.point(mesh.to_vertex_handle(h)) - mesh.point(mesh.from_vertex_handle(h))).norm();
    ++n;
  }
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
}
}  // namespace

NoiseResult add_noise(TriMesh& mesh, const NoiseOptions& options) {
  if (!(options.sigma >= 0.0) || !std::isfinite(options.sigma))
    throw InvalidArgument("noise: sigma must be finite and >= 0, got " +
                          std::to_string(options.sigma));
  NoiseResult r;
  r.mean_edge_length = edge_length_mean(mesh);
  r.sigma =
      options.scale == NoiseScale::absolute ? options.sigma : options.sigma * r.mean_edge_length;

  // Area-weighted vertex normals, accumulated in face order (deterministic).
  std::vector<double> normal;
  if (options.mode == NoiseMode::normal) {
    normal.assign(3 * mesh.n_vertices(), 0.0);
    for (const auto fh : mesh.faces()) {
      TriMesh::Point p[3];
      int v[3];
      int k = 0;
      for (const auto vh : mesh.fv_range(fh)) {
        if (k == 3) break;
        v[k] = vh.idx();
        p[k++] = mesh.point(vh);
      }
      if (k != 3) continue;
      const TriMesh::Point n = (p[1] - p[0]) % (p[2] - p[0]);
      for (int i = 0; i < 3; ++i)
        for (int d = 0; d < 3; ++d) normal[3 * static_cast<std::size_t>(v[i]) + d] += n[d];
    }
  }

  Random rng(options.seed, options.stream);
  double sum2 = 0.0;
  for (const auto vh : mesh.vertices()) {
    double g[3] = {0.0, 0.0, 0.0};
    if (options.mode == NoiseMode::normal)
      g[0] = rng.normal();
    else
      for (double& x : g) x = rng.normal();
    if (mesh.is_isolated(vh) || (!options.displace_boundary && mesh.is_boundary(vh))) {
      ++r.skipped;
      continue;
    }
    TriMesh::Point delta(0.0, 0.0, 0.0);
    if (options.mode == NoiseMode::normal) {
      const double* n = &normal[3 * static_cast<std::size_t>(vh.idx())];
      const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      if (!(len > 0.0) || !std::isfinite(len)) {
        ++r.skipped;
        continue;
      }
      const double s = r.sigma * g[0] / len;
      delta = TriMesh::Point(s * n[0], s * n[1], s * n[2]);
    } else {
      delta = TriMesh::Point(r.sigma * g[0], r.sigma * g[1], r.sigma * g[2]);
    }
    mesh.set_point(vh, mesh.point(vh) + delta);
    sum2 += delta.sqrnorm();
    ++r.displaced;
  }
  if (r.displaced > 0) r.rms_displacement = std::sqrt(sum2 / static_cast<double>(r.displaced));
  return r;
}

}  // namespace fairmesh
