#pragma once
// The steps of the low-level denoise() and the state they share. denoise()
// (denoise.cpp) runs them in this order:
//
//   check_shapes        the extra shapes' sizes and values
//   analyse_topology    adjacency, boundary and non-manifold vertices, closedness, volume
//   find_features       detected and user-given creases and corners, then choose_lambda:
//                       the noise estimate (estimate_noise) and the adaptive lambda
//   solve_pass1         classify_vertices (corners, creases, curve rows), build_problem
//                       (Laplacian, face rows, pins and positional rows: the constraints),
//                       factor once and solve every shape
//   normal_guided_pass  filtered normals, the edge/face problem, re-solves toward the
//                       normals' planes (when on)
//   write_back          the solved positions into the result, preserve_volume,
//                       remove_tangential_drift (normal_displacement), guard_result
//                       (distance budget, fold guard), the displacement measures
//
// Each step reads and writes the DenoiseState; a test can run a prefix of them.

#include <chrono>
#include <cstddef>
#include <vector>

#include "core/timing.hpp"
#include "fairmesh/algorithms/denoise.hpp"
#include "geometry/mesh_topology.hpp"

namespace fairmesh::detail {

/// Everything the steps of denoise() share, in the order the steps fill it.
struct DenoiseState {
  DenoiseState(const Positions& V, const Triangles& F, const DenoiseOptions& options,
               const DenoiseConstraints& constraints, const Progress& progress,
               const std::vector<Positions>& shapes);
  DenoiseState(const DenoiseState&) = delete;
  DenoiseState& operator=(const DenoiseState&) = delete;

  // --- the call's arguments
  const Positions& V;
  const Triangles& F;
  const DenoiseOptions& o;
  const DenoiseConstraints& constraints;
  const Progress& progress;
  const std::vector<Positions>& shapes;
  int n = 0;  ///< vertices
  std::chrono::steady_clock::time_point t_total;

  /// The result: positions and shapes start as the input's, report.lambda and
  /// report.mu as the options say (choose_lambda may change lambda).
  DenoiseResult out;

  // --- analyse_topology()
  Topology topo;
  std::vector<char> on_boundary;  ///< boundary or non-manifold vertex
  std::vector<char> used;         ///< vertex of a face

  // --- detect_features()
  Features feat;  ///< detected + user-given

  // --- classify_vertices()
  std::vector<char> is_corner, is_crease;
  std::vector<char> user_corner;        ///< DenoiseConstraints::corners
  std::vector<std::vector<int>> curve;  ///< curve-row neighbours of crease-chain vertices

  // --- build_problem(), solve_pass1()
  std::vector<int> pass1_pins;  ///< pinned vertices of pass 1 (also of pass 2)
  std::vector<Positions> X;     ///< solved positions of the base and every shape
};

/// Seconds since t0 (steady clock).

/// Throws InvalidArgument unless every shape has V's rows and finite values.
void check_shapes(const Positions& V, const std::vector<Positions>& shapes);

void analyse_topology(DenoiseState& s);
void find_features(DenoiseState& s);
void choose_lambda(DenoiseState& s);
void classify_vertices(DenoiseState& s);
/// Pass 1's problem: the (curve-row) Laplacian, face barycenter rows of weight
/// lambda, pins (unused vertices, fixed boundaries, pinned corners) and the
/// positional rows of corners, creases and smooth boundaries, crease edge rows.
/// Sets pass1_pins and report.pinned_vertices.
Problem build_problem(DenoiseState& s);
void solve_pass1(DenoiseState& s);
void normal_guided_pass(DenoiseState& s);
void write_back(DenoiseState& s);

/// Method-of-moments estimate of the noise along the normals (sigma) and of
/// the noise-free surface's umbrella length (signal); see estimate_noise in
/// denoise_steps.cpp. {0, 0} when there are no interior vertices and edges.
struct NoiseEstimate {
  double sigma = 0, signal = 0;
};
NoiseEstimate estimate_noise(const Positions& V, const Triangles& F, const Topology& topo,
                             const std::vector<char>& on_boundary);

/// Robust estimate of the noise along the normals (standard deviation, mesh
/// units) from the edges' bending residuals; about 0 on clean meshes whatever
/// their creases, slivers and curvature. See estimate_noise_robust in
/// denoise_steps.cpp.
double estimate_noise_robust(const Positions& V, const Triangles& F, const Topology& topo);

/// DenoiseOptions::normal_displacement: the tangential part of the moved
/// vertices' displacements removed (the base and every shape).
void remove_tangential_drift(DenoiseState& s);

/// The distance budget and the fold guard (guard.hpp) on the base result
/// (and with the same blend factors on the shapes): DenoiseOptions::noise_budget,
/// fold_guard; fills the report's guard fields and its warning.
void guard_result(DenoiseState& s);

/// Signed volume of a closed mesh (relative to the centroid).
double signed_volume(const Positions& V, const Triangles& F);

}  // namespace fairmesh::detail
