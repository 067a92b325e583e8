#pragma once
// The definition of the opaque fairmesh::SourceDocument as far as the mesh-file
// readers and writers need it. The glTF module owns the full definition (JSON,
// buffers, images); when both are merged, its struct gains the `mesh_file`
// member below and this header includes the glTF one instead.

#include <memory>

#include "fairmesh/scene.hpp"

namespace fairmesh {

namespace detail {
struct MeshFileSource;
}

struct SourceDocument {
  FileFormat format = FileFormat::gltf;
  /// OBJ / PLY / OFF / STL: what the file held beyond the scene model (null for glTF).
  std::shared_ptr<const detail::MeshFileSource> mesh_file;
};

}  // namespace fairmesh
