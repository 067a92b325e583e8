#pragma once
// Scene meshes <-> arrays: a one-primitive Mesh from positions and faces (what the stage
// functions hand to the pipeline), and a mesh's surface primitives as one array pair.

#include <cstdint>
#include <string>
#include <vector>

#include "arrays.hpp"
#include "fairmesh/scene/scene.hpp"

namespace fairmesh::python {

/// Positions and faces of surface primitives, concatenated (indices offset per primitive).
struct SurfaceArrays {
  std::vector<double> points;  ///< vertex-major, 3 per vertex
  std::vector<std::uint32_t> sizes;
  std::vector<std::uint32_t> indices;
};

/// A mesh of one primitive with a POSITION stream and these faces.
Mesh mesh_from_arrays(std::vector<double> points, Faces faces, std::string name);
/// A scene of one such mesh named `name`, from an (n, 3) array and faces (checked; `what`
/// names them in messages).
Scene scene_from_arrays(const py::handle& V, const py::handle& F, const std::string& what,
                        const std::string& name = "mesh");
/// The mesh's surface primitives (triangles or polygons) as one vertex and face list.
SurfaceArrays surface_arrays(const Mesh& mesh);

}  // namespace fairmesh::python
