#pragma once
// Steps of the topology analysis that can be checked on their own (see topology.cpp).

namespace fairmesh::detail {

/// Whether the triangle (a, b, c) (3 doubles each) has (near) zero area: twice its
/// area <= 1e-12 * (longest edge)^2 — TopologyReport::degenerate_faces.
bool degenerate_triangle(const double* a, const double* b, const double* c);

}  // namespace fairmesh::detail
