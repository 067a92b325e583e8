#pragma once
// Raw point-triangle kernels shared by the closest-point tree and the metrics.

namespace fairmesh::detail {

/// True when triangle (a, b, c) is too thin for the face-region formula (sine of
/// its smallest angle below ~1e-8, zero-length edges, coincident corners); the
/// closest point is then searched on its three edges.
bool triangle_is_degenerate(const double* a, const double* b, const double* c);

/// Closest point q on triangle (a, b, c) to p and barycentric weights of
/// (a, b, c); returns the squared distance |p - q|^2.
double triangle_closest(const double* p, const double* a, const double* b, const double* c,
                        bool degenerate, double* q, double* bary);

}  // namespace fairmesh::detail
