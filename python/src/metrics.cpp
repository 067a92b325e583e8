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
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/scene/weld.hpp"
#include "mesh_arrays.hpp"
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

bool has_surface(const Mesh& mesh) {
  for (const auto& p : mesh.primitives)
    if (p.is_surface()) return true;
  return false;
}

void append(TriMesh& dst, const TriMesh& src) {
  std::vector<TriMesh::VertexHandle> map(src.n_vertices());
  for (const auto vh : src.vertices())
    map[static_cast<std::size_t>(vh.idx())] = dst.add_vertex(src.point(vh));
  for (const auto fh : src.faces()) {
    std::vector<TriMesh::VertexHandle> f;
    for (const auto vh : src.fv_range(fh)) f.push_back(map[static_cast<std::size_t>(vh.idx())]);
    dst.add_face(f);
  }
}

struct Surface {
  std::string name;
  TriMesh mesh;
};

/// The welded surfaces compared (one per mesh with a surface, or all merged), as the CLI.
std::vector<Surface> surfaces(const Scene& scene, const std::string& what, bool merge) {
  std::vector<Surface> out;
  for (const auto& mesh : scene.meshes) {
    if (!has_surface(mesh)) continue;
    WeldedMesh w = weld(mesh);
    if (merge) {
      if (out.empty()) out.push_back({"(all meshes)", TriMesh{}});
      append(out.front().mesh, w.mesh);
    } else {
      out.push_back({mesh.name, std::move(w.mesh)});
    }
  }
  if (out.empty()) throw InputError(what + ": no triangle surface to compare");
  return out;
}

json measures_json(const MeshMeasures& m, const TriangleQuality& q) {
  return {{"vertices", m.vertices},
          {"faces", m.faces},
          {"closed", m.closed},
          {"area", m.area},
          {"volume", m.closed ? json(m.volume) : json(nullptr)},
          {"bbox_min", {m.bbox_min.x(), m.bbox_min.y(), m.bbox_min.z()}},
          {"bbox_max", {m.bbox_max.x(), m.bbox_max.y(), m.bbox_max.z()}},
          {"bbox_diagonal", m.bbox_diagonal},
          {"mean_edge_length", m.mean_edge_length},
          {"quality",
           {{"triangles", q.triangles},
            {"degenerate", q.degenerate},
            {"min_angle_mean_deg", q.min_angle_mean},
            {"min_angle_min_deg", q.min_angle_min},
            {"max_angle_max_deg", q.max_angle_max},
            {"radius_ratio_mean", q.radius_ratio_mean},
            {"radius_ratio_min", q.radius_ratio_min},
            {"share_min_angle_below_20", q.share_below_20},
            {"share_min_angle_below_30", q.share_below_30},
            {"histogram_bin_deg", q.histogram_bin_degrees},
            {"min_angle_histogram", q.min_angle_histogram}}}};
}

json one_sided_json(const OneSidedDistance& d) {
  return {{"samples", d.samples}, {"max", d.max}, {"mean", d.mean}, {"rms", d.rms}};
}

json distance_json(const SurfaceDistance& d) {
  return {{"diagonal", d.diagonal},
          {"hausdorff", d.hausdorff},
          {"hausdorff_relative", d.hausdorff_relative},
          {"mean", d.mean},
          {"mean_relative", d.mean_relative},
          {"rms", d.rms},
          {"rms_relative", d.rms_relative},
          {"a_to_b", one_sided_json(d.a_to_b)},
          {"b_to_a", one_sided_json(d.b_to_a)}};
}

json connectivity_json(const SameConnectivityComparison& sc) {
  return {{"normal_error_mean_deg", sc.normal_error_mean},
          {"normal_error_max_deg", sc.normal_error_max},
          {"displacement_mean", sc.displacement_mean},
          {"displacement_rms", sc.displacement_rms},
          {"displacement_max", sc.displacement_max},
          {"displacement_mean_relative", sc.displacement_mean_relative},
          {"displacement_rms_relative", sc.displacement_rms_relative},
          {"displacement_max_relative", sc.displacement_max_relative},
          {"vertex_error", sc.vertex_error},
          {"vertex_error_relative", sc.vertex_error_relative},
          {"flipped_triangles", sc.flips.flipped},
          {"flipped_input_folds", sc.flips.flipped_input_folds},
          {"collapsed_triangles", sc.flips.collapsed}};
}

/// One pair of surfaces, as one entry of the CLI's "meshes".
json compare_pair(std::size_t index, const Surface& a, const Surface& b, const CompareOptions& o) {
  const MeshMeasures qa = measure(a.mesh), qb = measure(b.mesh);
  const ClosestPointTree tree_a(a.mesh), tree_b(b.mesh);
  // the maximum also at edge midpoints and face centroids, as the CLI samples it
  const SurfaceDistance d = surface_distance(a.mesh, tree_a, b.mesh, tree_b,
                                             {.random_samples = o.samples,
                                              .seed = o.seed,
                                              .edge_midpoints = true,
                                              .face_centroids = true,
                                              .threads = o.threads});
  std::optional<double> volume_change;
  if (qa.closed && qb.closed && qa.volume != 0.0)
    volume_change = 100.0 * (qb.volume - qa.volume) / qa.volume;
  const bool same = same_connectivity(a.mesh, b.mesh);
  json j = {{"index", index},
            {"name_a", a.name},
            {"name_b", b.name},
            {"a", measures_json(qa, triangle_quality(a.mesh))},
            {"b", measures_json(qb, triangle_quality(b.mesh))},
            {"volume_change_percent", volume_change ? json(*volume_change) : nullptr},
            {"distance", distance_json(d)},
            {"same_connectivity", same},
            {"connectivity", nullptr}};
  if (same)
    j["connectivity"] =
        connectivity_json(compare_same_connectivity(a.mesh, b.mesh, {.threads = o.threads}));
  return j;
}

json compare_scenes(const Side& a, const Side& b, const CompareOptions& o) {
  const std::string name_a = a.label.is_null() ? "A" : a.label.get<std::string>();
  const std::string name_b = b.label.is_null() ? "B" : b.label.get<std::string>();
  const std::vector<Surface> A = surfaces(a.scene, name_a, o.merge);
  const std::vector<Surface> B = surfaces(b.scene, name_b, o.merge);
  if (A.size() != B.size())
    throw InputError(name_a + " has " + std::to_string(A.size()) + " surface mesh(es), " + name_b +
                     " has " + std::to_string(B.size()) +
                     ": they cannot be paired (merge=True compares all surfaces at once)");
  json report = {{"a", a.label}, {"b", b.label}, {"meshes", json::array()}};
  for (std::size_t i = 0; i < A.size(); ++i)
    report["meshes"].push_back(compare_pair(i, A[i], B[i], o));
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
