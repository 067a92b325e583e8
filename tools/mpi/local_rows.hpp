#pragma once
// A rank's rows of the least-squares system A X = b (METHOD.md §2), built from
// its submesh (local_mesh.hpp) with the library's Laplacian:
//
//   Laplacian rows      of the owned vertices (curve rows along creases, as
//                       denoise does; fair drops the rows of pinned boundary
//                       vertices, as make_problem does)
//   face rows           lambda (x_a + x_b + x_c), of the faces whose smallest
//                       distributed vertex index is owned (each face once)
//   vertex rows         denoise: 10 mu on unpinned corners, mu on crease
//                       vertices, boundary_weight on smooth boundaries;
//                       fair: mu on every vertex
//   edge rows           denoise: eta (x_a + x_b) / 2 along crease edges
//   one-ring rows       fair: rho (1/d) sum of the Laplacian row's neighbours
//   pins                owned vertices held exactly (unused vertices, fixed
//                       boundaries, pinned corners)
//
// The same rows, the same weights and the same targets as the single-process
// Problem of `fairmesh denoise` (algorithms/denoise, build_problem) and of
// make_problem + add_face_constraints (fair): only their distribution differs.

#include <array>
#include <string>
#include <vector>

#include "local_mesh.hpp"
#include "options.hpp"

namespace fairmesh::mpi {

struct LocalRows {
  /// CSR over distributed column indices.
  std::vector<int> outer{0}, cols;
  std::vector<double> values;
  /// Target of every row, 3 per row (x, y, z).
  std::vector<double> targets;
  /// Owned pinned vertices (distributed indices), and their targets (3 each).
  std::vector<int> pinned;
  std::vector<double> pin_targets;
  /// Counts over the owned vertices.
  int boundary_vertices = 0, crease_vertices = 0, corners = 0;
  int uniform_fallback_rows = 0;

  [[nodiscard]] int rows() const { return static_cast<int>(outer.size()) - 1; }
  /// Frees the rows and targets (keeps the pins and the counts).
  void release_rows();
  /// Appends row sum_k coef_k x_{col_k} with target t.
  void add(const std::vector<std::pair<int, double>>& terms, const std::array<double, 3>& t);
};

/// The rows this rank owns. Throws InvalidArgument for bad weights.
LocalRows build_local_rows(const LocalMesh& mesh, const ProblemSettings& settings);

}  // namespace fairmesh::mpi
