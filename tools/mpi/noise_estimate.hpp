#pragma once
// The adaptive lambda of denoise (DenoiseOptions::adaptive_lambda), distributed:
// the method-of-moments noise estimate of algorithms/denoise (estimate_noise)
// is a sum over interior vertices and edges of products of umbrella heights
// h_i = n_i . (x_i - mean of the neighbours), n_i the two-ring normal. Each
// rank computes the one-ring normals and h of its owned vertices; a ghost
// exchange (VecCreateGhostBlock) gives it the values of its ghost vertices;
// the six moments are summed with MPI_Allreduce. The result equals the
// single-process estimate up to the order of the sums.

#include "local_mesh.hpp"
#include "mpi_session.hpp"
#include "options.hpp"

namespace fairmesh::mpi {

struct NoiseEstimate {
  double sigma = 0, signal = 0;  ///< DenoiseReport::noise_sigma, signal_umbrella
};

/// Collective. Interior vertices (not on a boundary or non-manifold edge, at
/// least 3 neighbours) and the edges between them.
NoiseEstimate estimate_noise_distributed(const Session& session, const LocalMesh& mesh);

/// denoise's lambda from the estimate (choose_lambda of algorithms/denoise):
/// lambda = 0.5 signal / sigma * 10^(-1.3 (strength - 0.7)) clamped to
/// [0.02, 1], and not below the strength mapping above 200k vertices (the
/// CG-solved meshes of `fairmesh denoise`; CG needs the face rows' weight).
double adaptive_lambda(const NoiseEstimate& e, double strength, int vertices);

}  // namespace fairmesh::mpi
