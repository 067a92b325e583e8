#pragma once
// Mesh types used for processing: OpenMesh halfedge meshes with double-precision
// points. Stages work on a welded TriMesh (see weld.hpp); subdivision cages may be
// PolyMesh. Include order matters for OpenMesh: IO before the kernels.

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross(): without it Eigen fails at link time
#include <Eigen/SparseCore>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

namespace fairmesh {

struct MeshTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
  using TexCoord2D = OpenMesh::Vec2d;
  VertexAttributes(OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Status);
  EdgeAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::PrevHalfedge);
};

/// Triangle mesh used by every stage (double precision, status flags for decimation).
using TriMesh = OpenMesh::TriMesh_ArrayKernelT<MeshTraits>;
/// Polygon mesh (subdivision cages with quads and n-gons).
using PolyMesh = OpenMesh::PolyMesh_ArrayKernelT<MeshTraits>;

/// Vertex positions, #V by 3 (one row per vertex).
using Positions = Eigen::Matrix<double, Eigen::Dynamic, 3>;
/// Triangles, #F by 3 vertex indices (counter-clockwise seen from outside).
using Triangles = Eigen::Matrix<int, Eigen::Dynamic, 3>;
/// Compressed sparse row matrix used for operators (Laplacians, stencils).
using SparseMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;

/// The TriMesh's vertex positions, #V by 3.
Positions positions(const TriMesh& mesh);
/// The TriMesh's faces as vertex index triples, #F by 3 (deleted faces skipped).
Triangles triangles(const TriMesh& mesh);
/// Sets every vertex position from `V` (#V by 3, same vertex count).
void set_positions(TriMesh& mesh, const Positions& V);
/// Builds a TriMesh from positions and triangles. Faces OpenMesh cannot hold
/// (non-manifold) are skipped and counted in `skipped_faces` if given; use
/// weld() for lossless handling of non-manifold input.
TriMesh make_trimesh(const Positions& V, const Triangles& F, std::size_t* skipped_faces = nullptr);

}  // namespace fairmesh
