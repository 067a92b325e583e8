// compare(A, B): the numbers of `fairmesh compare --json`, mesh by mesh, as a dict with the
// same structure (docs/metrics.md): measures and triangle quality of each side, two-sided
// surface distances, and with identical connectivity normal error, displacement, E_v and
// flipped triangles. A and B are files, Scenes or (V, F) pairs.

#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <nlohmann/json.hpp>
#include <optional>

#include "bindings.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "mesh_arrays.hpp"
#include "mesh_comparison.hpp"
#include "scene_handle.hpp"

namespace fairmesh::python {

namespace {

using nlohmann::json;

struct CompareOptions {
  std::int64_t samples = -1;
  std::uint64_t seed = 1;
  bool merge = false;
  int threads = 0;
};

/// One side: a name for the report ("a"/"b": the path, else null) and its scene.
struct Side {
  json label;
  Scene scene;
};

Side side(const py::handle& x, const char* what) {
  if (py::isinstance<SceneHandle>(x))
    return {nullptr, x.cast<const SceneHandle&>().read([](const Scene& s) { return s; })};
  if (py::isinstance<py::tuple>(x) && py::len(x) == 2) {
    const auto t = x.cast<py::tuple>();
    return {nullptr, scene_from_arrays(t[0], t[1], what)};
  }
  if (py::isinstance<py::str>(x) || py::hasattr(x, "__fspath__")) {
    const auto path = x.cast<std::filesystem::path>();
    py::gil_scoped_release release;
    return {path.string(), read_scene(path)};
  }
  throw InvalidArgument(std::string(what) + " must be a path, a fairmesh.Scene or a tuple (V, F)");
}

json compare_scenes(const Side& a, const Side& b, const CompareOptions& o) {
  const std::string name_a = a.label.is_null() ? "A" : a.label.get<std::string>();
  const std::string name_b = b.label.is_null() ? "B" : b.label.get<std::string>();
  const std::vector<cli::ComparedSurface> A = cli::comparison_surfaces(a.scene, name_a, o.merge);
  std::vector<std::size_t> moved;
  const Scene aligned = cli::in_frames_of(a.scene, b.scene, &moved);
  const std::vector<cli::ComparedSurface> B = cli::comparison_surfaces(aligned, name_b, o.merge);
  if (A.size() != B.size())
    throw InputError(name_a + " has " + std::to_string(A.size()) + " surface mesh(es), " + name_b +
                     " has " + std::to_string(B.size()) +
                     ": they cannot be paired (merge=True compares all surfaces at once)");
  json report = {{"a", a.label}, {"b", b.label}, {"meshes", json::array()}};
  if (!moved.empty()) report["b_meshes_in_a_frames"] = moved;
  const cli::PairOptions options{.samples = o.samples, .seed = o.seed, .threads = o.threads};
  for (std::size_t i = 0; i < A.size(); ++i)
    report["meshes"].push_back(
        cli::to_json(cli::compare_pair(i, A[i].name, A[i].mesh, B[i].name, B[i].mesh, options)));
  return report;
}

py::object compare(const py::handle& a, const py::handle& b, std::int64_t samples,
                   std::uint64_t seed, bool merge, int threads) {
  if (samples < -1) throw InvalidArgument("samples must be -1 (automatic) or >= 0");
  if (threads < 0) throw InvalidArgument("threads must be 0 (all cores) or positive");
  const Side sa = side(a, "A"), sb = side(b, "B");
  const CompareOptions o{samples, seed, merge, threads};
  std::string text;
  {
    py::gil_scoped_release release;
    text = compare_scenes(sa, sb, o).dump();
  }
  return py::module_::import("json").attr("loads")(text);
}

}  // namespace

void bind_metrics(py::module_& m) {
  m.def("compare", &compare, py::arg("A"), py::arg("B"), py::kw_only(), py::arg("samples") = -1,
        py::arg("seed") = 1, py::arg("merge") = false, py::arg("threads") = 0,
        R"(compare(A, B, samples=-1, seed=1, merge=False, threads=0) -> dict

The numbers `fairmesh compare A B --json` prints, as a dict of the same structure
(docs/metrics.md): {"a", "b", "meshes": [{"index", "name_a", "name_b", "a": measures, "b":
measures, "volume_change_percent", "distance": {"hausdorff", "mean", "rms", ... relative to
A's diagonal}, "same_connectivity", "connectivity": {normal error, displacement, vertex_error,
flipped_triangles, ...} or None}]}. A and B are paths, fairmesh.Scene objects or (V, F)
tuples; meshes are paired by order (merge=True: all surfaces of each as one). samples:
random surface samples per mesh (-1: max(10000, #faces)); seed: their seed.)");
}

}  // namespace fairmesh::python
