#pragma once
// Helpers of cage_fitting.cpp shared with the fit stage (stage_fit.cpp) and the tests.

#include <cstddef>

#include "fairmesh/core/mesh.hpp"

namespace fairmesh::detail {

/// Total area of the triangles F (#F by 3, indices checked by the caller) over V.
/// A fitting target needs a positive one.
double target_area(const Positions& V, const Triangles& F);

/// The target -> fit samples of cage fitting: the vertices of V with faces (every
/// k-th when there are more than max_samples, 0 = no limit), each weighted by its
/// vertex area (a third of its triangles'), the weights normalised to sum 1.
struct TargetSamples {
  Positions points;
  Eigen::VectorXd weights;
};
TargetSamples target_samples(const Positions& V, const Triangles& F, std::size_t max_samples);

}  // namespace fairmesh::detail
