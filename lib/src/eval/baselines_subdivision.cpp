// OpenMesh's uniform subdividers as baselines (OpenMeshTools, private dependency).

#include "fairmesh/eval/baselines_subdivision.hpp"

#include <OpenMesh/Tools/Subdivider/Uniform/LoopT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/ModifiedButterFlyT.hh>
#include <string>

#include "fairmesh/core/error.hpp"

namespace fairmesh {

namespace {

std::string label(const Cage& cage) {
  return cage.name.empty() ? std::string("cage") : "cage '" + cage.name + "'";
}

void check_levels(int levels) {
  if (levels < 0 || levels > 8)
    throw InvalidArgument("baseline subdivision levels must be in 0..8 (got " +
                          std::to_string(levels) + ")");
}

}  // namespace

void subdivide_baseline(TriMesh& mesh, BaselineSubdivision scheme, int levels) {
  check_levels(levels);
  if (levels == 0 || mesh.n_faces() == 0) return;
  for (auto f : mesh.faces())
    if (mesh.valence(f) != 3)
      throw InvalidArgument("baseline subdivision needs a triangle mesh (face " +
                            std::to_string(f.idx()) + " has " + std::to_string(mesh.valence(f)) +
                            " corners)");
  bool ok = false;
  if (scheme == BaselineSubdivision::modified_butterfly) {
    OpenMesh::Subdivider::Uniform::ModifiedButterflyT<TriMesh, double> sub;
    sub.attach(mesh);
    ok = sub(static_cast<std::size_t>(levels));
    sub.detach();
  } else {
    OpenMesh::Subdivider::Uniform::LoopT<TriMesh, double> sub;
    sub.attach(mesh);
    ok = sub(static_cast<std::size_t>(levels));
    sub.detach();
  }
  if (!ok) throw ProcessingError("OpenMesh baseline subdivision failed");
}

BaselineSubdivisionResult subdivide_baseline(const Cage& cage, BaselineSubdivision scheme,
                                             int levels) {
  check_levels(levels);
  const std::string who = label(cage);
  if (!cage.positions.allFinite()) throw InvalidArgument(who + ": positions contain NaN or Inf");
  const std::size_t nv = cage.vertex_count();
  std::size_t corners = 0;
  for (std::size_t f = 0; f < cage.face_sizes.size(); ++f) {
    if (cage.face_sizes[f] != 3)
      throw InvalidArgument(who + ": baseline subdivision needs an all-triangle cage, but face " +
                            std::to_string(f) + " has " + std::to_string(cage.face_sizes[f]) +
                            " corners");
    corners += 3;
  }
  if (corners != cage.face_indices.size())
    throw InvalidArgument(who + ": face sizes do not match the number of face indices");
  TriMesh mesh;
  for (std::size_t v = 0; v < nv; ++v)
    mesh.add_vertex(TriMesh::Point(cage.positions(static_cast<Eigen::Index>(v), 0),
                                   cage.positions(static_cast<Eigen::Index>(v), 1),
                                   cage.positions(static_cast<Eigen::Index>(v), 2)));
  // OpenMesh prints "complex edge/vertex" to its log and returns an invalid handle
  // for faces a halfedge structure cannot hold.
  for (std::size_t f = 0; f < cage.face_sizes.size(); ++f) {
    TriMesh::VertexHandle vh[3];
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t i = cage.face_indices[3 * f + static_cast<std::size_t>(k)];
      if (i >= nv)
        throw InvalidArgument(who + ": face " + std::to_string(f) + " refers to vertex " +
                              std::to_string(i) + " of " + std::to_string(nv));
      vh[k] = TriMesh::VertexHandle(static_cast<int>(i));
    }
    if (vh[0] == vh[1] || vh[1] == vh[2] || vh[0] == vh[2])
      throw InvalidArgument(who + ": face " + std::to_string(f) + " repeats a vertex");
    if (!mesh.add_face(vh[0], vh[1], vh[2]).is_valid())
      throw InvalidArgument(who + ": face " + std::to_string(f) +
                            " makes the cage non-manifold (OpenMesh's subdividers need a "
                            "manifold triangle mesh)");
  }
  BaselineSubdivisionResult r;
  r.levels.push_back({mesh.n_vertices(), mesh.n_edges(), mesh.n_faces()});
  for (int l = 0; l < levels; ++l) {
    subdivide_baseline(mesh, scheme, 1);
    r.levels.push_back({mesh.n_vertices(), mesh.n_edges(), mesh.n_faces()});
  }
  r.positions.resize(static_cast<Eigen::Index>(mesh.n_vertices()), 3);
  for (auto v : mesh.vertices()) {
    const auto& p = mesh.point(v);
    r.positions.row(v.idx()) << p[0], p[1], p[2];
  }
  r.triangles.reserve(3 * mesh.n_faces());
  for (auto f : mesh.faces())
    for (auto v : mesh.fv_range(f)) r.triangles.push_back(static_cast<std::uint32_t>(v.idx()));
  return r;
}

}  // namespace fairmesh
