// One-primitive meshes from arrays and surfaces back to arrays (mesh_arrays.hpp).

#include "mesh_arrays.hpp"

#include "fairmesh/core/error.hpp"

namespace fairmesh::python {

Mesh mesh_from_arrays(std::vector<double> points, Faces faces, std::string name) {
  AttributeStream position;
  position.name = "POSITION";
  position.components = 3;
  position.component_type = ComponentType::f32;  // storage only; values stay double
  position.values = std::move(points);
  Primitive p;
  p.mode = PrimitiveMode::triangles;
  p.attributes.push_back(std::move(position));
  if (!faces.triangles()) p.face_sizes = std::move(faces.sizes);
  p.indices = std::move(faces.indices);
  p.source_primitive = 0;
  Mesh mesh;
  mesh.name = std::move(name);
  mesh.source_mesh = 0;
  mesh.primitives.push_back(std::move(p));
  return mesh;
}

Scene scene_from_arrays(const py::handle& V, const py::handle& F, const std::string& what,
                        const std::string& name) {
  const std::string v_what = what + " positions", f_what = what + " faces";
  std::vector<double> points = read_points(V, v_what.c_str());
  Faces faces = read_faces(F, points.size() / 3, f_what.c_str());
  if (faces.sizes.empty()) throw InvalidArgument(what + ": the mesh has no faces");
  Scene scene;
  scene.meshes.push_back(mesh_from_arrays(std::move(points), std::move(faces), name));
  return scene;
}

SurfaceArrays surface_arrays(const Mesh& mesh) {
  SurfaceArrays out;
  for (const Primitive& p : mesh.primitives) {
    const AttributeStream* position = p.find("POSITION");
    if (!p.is_surface() || !position) continue;
    const auto offset = static_cast<std::uint32_t>(out.points.size() / 3);
    out.points.insert(out.points.end(), position->values.begin(), position->values.end());
    for (std::uint32_t v : p.indices) out.indices.push_back(v + offset);
    if (p.face_sizes.empty())
      out.sizes.insert(out.sizes.end(), p.indices.size() / 3, 3u);
    else
      out.sizes.insert(out.sizes.end(), p.face_sizes.begin(), p.face_sizes.end());
  }
  return out;
}

}  // namespace fairmesh::python
