#pragma once
// Synthetic Gaussian noise for denoising experiments, reproducible from a seed on
// every platform and compiler (fairmesh::Random, never std::normal_distribution).

#include <cstddef>
#include <cstdint>

#include "fairmesh/core/mesh.hpp"

namespace fairmesh {

/// Direction of the displacement.
enum class NoiseMode {
  normal,    ///< along the unit area-weighted vertex normal: x += sigma * g * n
  isotropic  ///< independently per axis: x += sigma * (gx, gy, gz)
};

/// Unit of NoiseOptions::sigma.
enum class NoiseScale {
  mean_edge_length,  ///< sigma is a multiple of the mesh's mean edge length
  absolute           ///< sigma is in mesh units
};

struct NoiseOptions {
  /// Standard deviation of the Gaussian (per axis for isotropic noise), in the
  /// unit given by `scale`. >= 0.
  double sigma = 0.1;
  NoiseScale scale = NoiseScale::mean_edge_length;
  NoiseMode mode = NoiseMode::normal;
  /// Seed and stream of fairmesh::Random (use one stream per mesh of a scene).
  std::uint64_t seed = 1;
  std::uint64_t stream = 0;
  /// Also displace boundary vertices (false keeps open borders exact).
  bool displace_boundary = true;
};

struct NoiseResult {
  double sigma = 0.0;             ///< standard deviation applied, absolute
  double mean_edge_length = 0.0;  ///< of the mesh before noise
  std::size_t displaced = 0;      ///< vertices moved
  /// Vertices left in place: isolated ones, boundary ones when
  /// displace_boundary is false, and (normal mode) those without a normal.
  std::size_t skipped = 0;
  double rms_displacement = 0.0;  ///< RMS over displaced vertices of |dx|, absolute
};

/// Adds Gaussian noise to the vertex positions in place. Deviates are drawn per
/// non-deleted vertex in index order (one for normal mode, x/y/z for isotropic),
/// also for skipped vertices, so a vertex's noise does not depend on which other
/// vertices are skipped. Throws InvalidArgument for a negative or non-finite sigma.
NoiseResult add_noise(TriMesh& mesh, const NoiseOptions& options = {});

}  // namespace fairmesh
