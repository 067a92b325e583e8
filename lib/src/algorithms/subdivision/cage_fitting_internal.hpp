#pragma once
// Helpers of cage_fitting.cpp shared with the fit stage (stage_fit.cpp).

#include "fairmesh/core/mesh.hpp"

namespace fairmesh::detail {

/// Total area of the triangles F (#F by 3, indices checked by the caller) over V.
/// A fitting target needs a positive one.
double target_area(const Positions& V, const Triangles& F);

}  // namespace fairmesh::detail
