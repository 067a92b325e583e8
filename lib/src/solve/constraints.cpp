#include "fairmesh/solve/constraints.hpp"

#include "fairmesh/core/error.hpp"

namespace fairmesh {

Problem make_problem(const Positions& V, const Triangles& F,
                     const LaplacianOptions& laplacian_options, BoundaryMode boundary) {
  Problem p;
  p.vertex_count = static_cast<int>(V.rows());
  LaplacianOptions lo = laplacian_options;
  lo.boundary = boundary == BoundaryMode::smooth ? BoundaryRows::curve : BoundaryRows::one_ring;
  p.laplacian = laplacian(V, F, lo);
  if (boundary == BoundaryMode::fixed) {
    const std::vector<bool> mask = boundary_vertex_mask(p.vertex_count, F);
    p.laplacian_weights = Eigen::VectorXd::Ones(p.vertex_count);
    for (int i = 0; i < p.vertex_count; ++i)
      if (mask[static_cast<std::size_t>(i)]) {
        p.pinned.push_back(i);
        p.laplacian_weights(i) = 0.0;
      }
  }
  return p;
}

void add_face_constraints(Problem& problem, const Triangles& F, double lambda) {
  problem.faces.reserve(problem.faces.size() + static_cast<std::size_t>(F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    problem.faces.push_back({{F(f, 0), F(f, 1), F(f, 2)}, lambda});
}

void add_vertex_constraints(Problem& problem, const std::vector<int>& vertices, double mu) {
  problem.vertices.reserve(problem.vertices.size() + vertices.size());
  for (int v : vertices) problem.vertices.push_back({v, mu});
}

}  // namespace fairmesh
