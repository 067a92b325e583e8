#pragma once
// Private helpers shared by simplify.cpp (decimation, flips, crease refinement)
// and simplify_remesh.cpp (the remeshing post-pass over the input vertices).

#include <array>
#include <cstddef>
#include <span>
#include <vector>

#include "fairmesh/core/mesh.hpp"  // before the OpenMesh headers of decimate_modules.hpp
//
#include "algorithms/simplify/decimate_modules.hpp"
#include "fairmesh/core/progress.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "geometry/mesh_topology.hpp"
#include "geometry/polygon.hpp"

namespace fairmesh::detail {

/// Smallest angle of triangle (p, q, r), radians (0 for degenerate ones):
/// geometry/polygon.hpp's triangle_min_angle_rad() on OpenMesh points.
inline double smallest_angle(const TriMesh::Point& p, const TriMesh::Point& q,
                             const TriMesh::Point& r) {
  auto e = [](const TriMesh::Point& x) { return Eigen::Vector3d(x[0], x[1], x[2]); };
  return triangle_min_angle_rad(e(p), e(q), e(r));
}

/// The input vertices strictly between a and c on an input crease chain from a
/// to c (through vertices of crease degree 2 only, at most max_length long), in
/// order from a; empty when there is none. nbrs: the input crease graph.
std::vector<int> crease_path(const std::vector<std::vector<int>>& nbrs, const Positions& V, int a,
                             int c, double max_length);

/// Largest distance to the input of a few points of triangle (a, b, c): its
/// centroid and edge midpoints (its corners are input vertices).
double triangle_error(const ClosestPointTree& input, const TriMesh::Point& a,
                      const TriMesh::Point& b, const TriMesh::Point& c);

/// After an edge flip: the corners of new face f take the wedges their
/// vertices had before it (vertex vs[j] had wedge[j]; the flip's quad).
void set_flipped_wedges(TriMesh& m, const DecimateState& s, TriMesh::FaceHandle f,
                        const std::array<TriMesh::VertexHandle, 4>& vs,
                        const std::array<int, 4>& wedge);

/// The attribute id of input vertex p on the side of normal n: its corner in
/// the incident input face (faces_of_p) best aligned with n; -1 if none.
int input_wedge_toward(const Positions& V, const Triangles& F, const Triangles& corner_wedges,
                       std::span<const int> faces_of_p, int p, const TriMesh::Point& n);

/// The corner wedges of face f made by splitting an edge at vm: vm takes
/// w_new, the other corners theirs in `old` (the split face on f's side).
CornerWedges split_face_wedges(const TriMesh& m, TriMesh::FaceHandle f, TriMesh::VertexHandle vm,
                               int w_new, const CornerWedges& old);

/// What the remeshing post-pass (SimplifyOptions::remesh_iterations) needs of
/// the input besides the decimated TriMesh (whose vertex i is input vertex i
/// until it is moved: origin).
struct RemeshInput {
  const Positions& V;
  const Triangles& F;
  const Triangles* corner_wedges;               // null without wedges
  const std::vector<int>* face_groups;          // null without groups
  const std::vector<std::vector<int>>& crease;  // input crease graph
  const VertexFaces& vertex_faces;              // input faces of every vertex
  const std::vector<char>& movable;  // input vertices a free vertex may move to / be split at
  const ClosestPointTree& tree;      // over the input
  double error_bound;                // estimated distance of every new face to the input
  double cos_crease;                 // cos of crease_angle
  double crease_aspect;              // ModCreaseT's rule for crease collapses
  double max_normal_deviation;       // degrees, of every operation's faces
  int max_valence;                   // 0 = off
};

struct RemeshStats {
  std::size_t splits = 0, collapses = 0, flips = 0, moves = 0;
};

/// Remeshes the decimated mesh over the input's vertices toward edges of one
/// length at the face count `goal` (see SimplifyOptions::remesh_iterations).
/// origin[v]: the input vertex that TriMesh vertex v stands for (identity at
/// first; changed by the moves). face_input grows with new faces.
RemeshStats remesh_over_input(DecimationMesh& m, DecimateState& s, const RemeshInput& in,
                              const std::vector<TriMesh::VertexHandle>& vh,
                              std::vector<int>& origin, std::vector<int>& face_input,
                              std::size_t goal, int iterations, const Progress& progress);

}  // namespace fairmesh::detail
