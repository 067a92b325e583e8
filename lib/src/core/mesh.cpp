#include "fairmesh/core/mesh.hpp"

#include <string>
#include <vector>

#include "fairmesh/core/error.hpp"
#include "core/openmesh_quiet.hpp"

namespace fairmesh {

Positions positions(const TriMesh& mesh) {
  Positions V(static_cast<Eigen::Index>(mesh.n_vertices()), 3);
  for (auto v : mesh.vertices()) {
    const auto& p = mesh.point(v);
    V.row(v.idx()) << p[0], p[1], p[2];
  }
  return V;
}

Triangles triangles(const TriMesh& mesh) {
  Triangles F(static_cast<Eigen::Index>(mesh.n_faces()), 3);
  Eigen::Index row = 0;
  for (auto f : mesh.faces()) {
    int k = 0;
    for (auto v : mesh.fv_range(f)) {
      if (k < 3) F(row, k) = v.idx();
      ++k;
    }
    if (k != 3)
      throw InvalidArgument("triangles(): face " + std::to_string(f.idx()) + " has " +
                            std::to_string(k) + " corners");
    ++row;
  }
  F.conservativeResize(row, 3);
  return F;
}

void set_positions(TriMesh& mesh, const Positions& V) {
  if (V.rows() != static_cast<Eigen::Index>(mesh.n_vertices()))
    throw InvalidArgument("set_positions(): " + std::to_string(V.rows()) + " positions for " +
                          std::to_string(mesh.n_vertices()) + " vertices");
  for (auto v : mesh.vertices()) {
    const auto r = V.row(v.idx());
    mesh.set_point(v, TriMesh::Point(r(0), r(1), r(2)));
  }
}

TriMesh make_trimesh(const Positions& V, const Triangles& F, std::size_t* skipped_faces) {
  TriMesh mesh;
  mesh.reserve(static_cast<std::size_t>(V.rows()), static_cast<std::size_t>(3 * F.rows()),
               static_cast<std::size_t>(F.rows()));
  std::vector<TriMesh::VertexHandle> handles;
  handles.reserve(static_cast<std::size_t>(V.rows()));
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    handles.push_back(mesh.add_vertex(TriMesh::Point(V(i, 0), V(i, 1), V(i, 2))));
  std::size_t skipped = 0;
  // OpenMesh reports non-manifold faces on std::cerr; silence it while adding.
  const detail::QuietOpenMesh quiet;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int a = F(f, 0), b = F(f, 1), c = F(f, 2);
    if (a < 0 || b < 0 || c < 0 || a >= V.rows() || b >= V.rows() || c >= V.rows()) {
      throw InvalidArgument("make_trimesh(): face " + std::to_string(f) +
                            " references a vertex out of range");
    }
    if (a == b || b == c || a == c ||
        !mesh.add_face(handles[static_cast<std::size_t>(a)], handles[static_cast<std::size_t>(b)],
                       handles[static_cast<std::size_t>(c)])
             .is_valid())
      ++skipped;
  }
  if (skipped_faces) *skipped_faces = skipped;
  return mesh;
}

}  // namespace fairmesh
