// Scenes: read(path) -> Scene, its meshes' arrays, run(pipeline, scene) and write(scene, path)
// over the library's io and pipeline (the same calls as the CLI: glTF extensions, extras,
// materials and everything else of the source survive as they do there).

#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <memory>
#include <shared_mutex>

#include "bindings.hpp"
#include "calls.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "mesh_arrays.hpp"
#include "options.hpp"
#include "scene_handle.hpp"

namespace fairmesh::python {

namespace {

/// A mesh of a scene (a view: it reads the scene's current state).
struct MeshView {
  std::shared_ptr<SceneHandle> scene;
  std::size_t index = 0;

  template <class F>
  auto read(F&& body) const {
    return scene->read([&](const Scene& s) {
      if (index >= s.meshes.size()) throw InvalidArgument("the scene no longer has this mesh");
      return body(s.meshes[index]);
    });
  }
};

py::object mesh_positions(const MeshView& v) {
  return points_array(v.read([](const Mesh& m) { return surface_arrays(m).points; }));
}

py::object mesh_faces(const MeshView& v) {
  SurfaceArrays s = v.read([](const Mesh& m) { return surface_arrays(m); });
  return faces_object(s.sizes, std::move(s.indices));
}

/// Replaces the POSITION values of the surface primitives, in surface_arrays' order.
void set_mesh_positions(const MeshView& v, const py::handle& V) {
  const std::vector<double> points = read_points(V, "positions");
  v.scene->write([&](Scene& s) {
    Mesh& mesh = s.meshes.at(v.index);
    const std::size_t expected = surface_arrays(mesh).points.size();
    if (points.size() != expected)
      throw InvalidArgument("positions: mesh '" + mesh.name + "' has " +
                            std::to_string(expected / 3) + " surface vertices, got " +
                            std::to_string(points.size() / 3));
    std::size_t at = 0;
    for (Primitive& p : mesh.primitives) {
      AttributeStream* position = p.find("POSITION");
      if (!p.is_surface() || !position) continue;
      std::copy_n(points.begin() + static_cast<std::ptrdiff_t>(at), position->values.size(),
                  position->values.begin());
      at += position->values.size();
    }
  });
}

std::shared_ptr<SceneHandle> read_file(const std::filesystem::path& path) {
  py::gil_scoped_release release;
  return std::make_shared<SceneHandle>(read_scene(path));
}

void write_file(const SceneHandle& scene, const std::filesystem::path& path, bool embed_buffers,
                bool binary, bool allow_overwrite_input) {
  WriteOptions o;
  o.embed_buffers = embed_buffers;
  o.binary = binary;
  o.allow_overwrite_input = allow_overwrite_input;
  scene.read_released([&](const Scene& s) { write_scene(s, path, o); });
}

/// A pipeline from JSON text, a dict (as the JSON), or a path to a pipeline file.
PipelineSpec pipeline_spec(const py::handle& pipeline) {
  if (py::isinstance<py::dict>(pipeline) || py::isinstance<py::list>(pipeline)) {
    const std::string json =
        py::module_::import("json").attr("dumps")(pipeline).cast<std::string>();
    return parse_pipeline(json, registry(), "pipeline");
  }
  if (py::isinstance<py::str>(pipeline)) {
    const auto text = pipeline.cast<std::string>();
    return parse_pipeline(text, registry(), "pipeline");
  }
  if (py::hasattr(pipeline, "__fspath__")) {
    const auto path = pipeline.cast<std::filesystem::path>();
    const std::string text = py::module_::import("pathlib")
                                 .attr("Path")(pipeline)
                                 .attr("read_text")()
                                 .cast<std::string>();
    return parse_pipeline(text, registry(), path.string());
  }
  throw InvalidArgument("pipeline must be JSON text, a dict or a path to a pipeline file");
}

py::object run(const py::handle& pipeline, SceneHandle& scene, const py::object& progress,
               int threads, const std::vector<std::string>& meshes) {
  const PipelineSpec spec = pipeline_spec(pipeline);
  if (threads < 0) throw InvalidArgument("threads must be 0 (all cores) or positive");
  PipelineOptions po;
  po.threads = threads;
  po.meshes = meshes;
  const std::string json = released(progress, [&](const Progress& p) {
    return scene.write_without_gil(
        [&](Scene& s) { return run_pipeline(s, spec, registry(), po, p).to_json(); });
  });
  return py::module_::import("json").attr("loads")(json);
}

void bind_mesh(py::module_& m) {
  py::class_<MeshView>(m, "Mesh",
                       "A mesh of a Scene: its surface primitives (triangles or polygons) as "
                       "arrays. Reads and writes go to the scene.")
      .def_property_readonly(
          "name", [](const MeshView& v) { return v.read([](const Mesh& x) { return x.name; }); },
          "The mesh's name.")
      .def_property("positions", &mesh_positions, &set_mesh_positions,
                    "Positions of the surface primitives' vertices, concatenated: (n, 3) float64 "
                    "(a copy). Assigning an (n, 3) array sets them (normals and every other "
                    "attribute stay as they are: stages run with fairmesh.run rebuild them).")
      .def_property_readonly("triangles", &mesh_faces,
                             "Faces of the surface primitives over `positions`: (m, 3) int32 "
                             "for triangles ((m, k) or a list of arrays for polygons).")
      .def_property_readonly(
          "primitive_count",
          [](const MeshView& v) {
            return v.read([](const Mesh& x) { return x.primitives.size(); });
          },
          "Number of primitives (surfaces and others such as lines or points).")
      .def("__repr__", [](const MeshView& v) {
        return v.read([](const Mesh& x) {
          return "<fairmesh.Mesh '" + x.name + "': " + std::to_string(x.primitives.size()) +
                 " primitive(s)>";
        });
      });
}

void bind_scene_class(py::module_& m) {
  py::class_<SceneHandle, std::shared_ptr<SceneHandle>>(
      m, "Scene",
      "A scene read from a glTF/GLB/OBJ/PLY/OFF/STL file (fairmesh.read), or built from arrays "
      "(Scene.from_arrays). Safe to share between threads (calls are serialised).")
      .def_static(
          "from_arrays",
          [](const py::handle& V, const py::handle& F, const std::string& name) {
            Scene s = scene_from_arrays(V, F, "Scene.from_arrays", name);
            return std::make_shared<SceneHandle>(std::move(s));
          },
          py::arg("V"), py::arg("F"), py::arg("name") = "mesh",
          "A scene of one mesh from positions (n, 3) and faces ((m, k) or a list of polygons).")
      .def_property_readonly(
          "meshes",
          [](const std::shared_ptr<SceneHandle>& s) {
            const std::size_t n = s->read([](const Scene& x) { return x.meshes.size(); });
            std::vector<MeshView> out;
            for (std::size_t i = 0; i < n; ++i) out.push_back({s, i});
            return out;
          },
          "The meshes (views into the scene).")
      .def_property_readonly(
          "warnings",
          [](const SceneHandle& s) { return s.read([](const Scene& x) { return x.warnings; }); },
          "Non-fatal problems found when reading, one line each.")
      .def("__len__", [](const SceneHandle& s) {
        return s.read([](const Scene& x) { return x.meshes.size(); });
      });
}

}  // namespace

void bind_scene(py::module_& m) {
  bind_mesh(m);
  bind_scene_class(m);
  m.def("read", &read_file, py::arg("path"),
        "read(path) -> Scene\n\nReads a glTF 2.0 (.gltf, .glb), OBJ, PLY, OFF or STL file. "
        "Raises fairmesh.InputError naming the file and the problem.");
  m.def("write", &write_file, py::arg("scene"), py::arg("path"), py::kw_only(),
        py::arg("embed_buffers") = false, py::arg("binary") = true,
        py::arg("allow_overwrite_input") = false,
        "write(scene, path)\n\nWrites the scene as the CLI does (format from the extension; "
        "glTF: the source document's JSON edited, unknown extensions and extras kept), "
        "atomically (no partial file). Raises fairmesh.OutputError.");
  m.def("run", &run, py::arg("pipeline"), py::arg("scene"), py::kw_only(),
        py::arg("progress") = py::none(), py::arg("threads") = 0,
        py::arg("meshes") = std::vector<std::string>{},
        "run(pipeline, scene) -> report\n\nRuns a pipeline ({'stages': [{'stage': 'denoise', "
        "...}, ...]} as a dict, JSON text or a path to a pipeline file) over the scene's "
        "meshes in place, as `fairmesh run` does, and returns the report (the JSON of "
        "docs/pipelines.md as a dict). meshes: names or indices to restrict it to. On an "
        "error the scene is unchanged. Releases the GIL; progress as for the stages.");
}

}  // namespace fairmesh::python
