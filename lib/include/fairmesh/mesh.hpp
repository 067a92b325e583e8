#pragma once
// Mesh types used for processing: OpenMesh halfedge meshes with double-precision
// points. Stages work on a welded TriMesh (see weld.hpp); subdivision cages may be
// PolyMesh. Include order matters for OpenMesh: IO before the kernels.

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

}  // namespace fairmesh
