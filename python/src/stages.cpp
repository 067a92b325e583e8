// The stages on arrays: denoise, simplify, improve, subdivide and fit. Each builds a one-mesh
// scene, runs the stage through the pipeline (as the CLI does, so the results are the CLI's
// bit for bit) with the GIL released, and returns the new arrays (and the stage's report).

#include <pybind11/stl.h>

#include "bindings.hpp"
#include "calls.hpp"
#include "mesh_arrays.hpp"
#include "options.hpp"

namespace fairmesh::python {

namespace {

/// What every stage function takes besides the stage's options.
struct CallOptions {
  py::object progress = py::none();
  int threads = 0;
  bool return_report = false;
};

/// Removes `name` from kwargs and returns it (or `fallback`).
py::object take(py::dict& kwargs, const char* name, py::object fallback = py::none()) {
  return kwargs.attr("pop")(name, fallback);
}

CallOptions take_call_options(py::dict& kwargs) {
  CallOptions c;
  c.progress = take(kwargs, "progress");
  c.threads = take(kwargs, "threads", py::int_(0)).cast<int>();
  c.return_report = take(kwargs, "return_report", py::bool_(false)).cast<bool>();
  if (c.threads < 0) throw InvalidArgument("threads must be 0 (all cores) or positive");
  return c;
}

py::dict report_dict(const StageReport& r) {
  py::dict metrics, notes;
  for (const auto& [name, value] : r.metrics) metrics[name.c_str()] = value;
  for (const auto& [name, value] : r.notes) notes[name.c_str()] = value;
  py::dict d;
  d["stage"] = r.stage;
  d["metrics"] = metrics;
  d["notes"] = notes;
  d["warnings"] = r.warnings;
  d["seconds"] = r.seconds;
  return d;
}

/// Runs one stage over the scene's mesh (reference: the pipeline's initial reference).
StageReport run_stage(const std::string& stage, StageOptions options, Scene& scene,
                      const Scene* reference, const CallOptions& call) {
  PipelineSpec spec;
  spec.steps.push_back({stage, std::move(options)});
  PipelineOptions po;
  po.threads = call.threads;
  po.reference = reference;
  PipelineReport report = released(call.progress, [&](const Progress& p) {
    return run_pipeline(scene, spec, registry(), po, p);
  });
  if (report.meshes.empty() || report.meshes[0].stages.empty())
    throw InvalidArgument(stage + ": the mesh has no surface faces to process");
  return report.meshes[0].stages[0];
}

/// The result: positions, with the faces when `with_faces`, and the report when asked.
py::object result(const Scene& scene, const StageReport& report, const CallOptions& call,
                  bool with_faces) {
  SurfaceArrays s = surface_arrays(scene.meshes[0]);
  py::object V = points_array(std::move(s.points));
  py::object out = V;
  if (with_faces) out = py::make_tuple(V, faces_object(s.sizes, std::move(s.indices)));
  if (call.return_report) return py::make_tuple(out, report_dict(report));
  return out;
}

/// A stage function of one mesh: stage(V, F, **options).
py::object run_on_arrays(const std::string& stage, const py::handle& V, const py::handle& F,
                         py::dict kwargs, const Scene* reference, bool with_faces) {
  const CallOptions call = take_call_options(kwargs);
  StageOptions options = stage_options(stage, kwargs);
  Scene scene = scene_from_arrays(V, F, stage);
  const StageReport report = run_stage(stage, std::move(options), scene, reference, call);
  return result(scene, report, call, with_faces);
}

py::object denoise(const py::handle& V, const py::handle& F, const py::kwargs& kwargs) {
  return run_on_arrays("denoise", V, F, kwargs, nullptr, false);
}

/// ratio=, faces= or error= (the CLI's --ratio, --faces, --error): exactly one.
void check_simplify_target(py::dict& kwargs) {
  if (kwargs.contains("error")) {
    if (kwargs.contains("max_error"))
      throw InvalidArgument("simplify: give error= or max_error=, not both");
    kwargs["max_error"] = take(kwargs, "error");
  }
  const int targets = static_cast<int>(kwargs.contains("ratio")) +
                      static_cast<int>(kwargs.contains("faces")) +
                      static_cast<int>(kwargs.contains("max_error"));
  if (targets != 1)
    throw InvalidArgument("simplify: give exactly one target: ratio=R, faces=N or error=E");
}

py::object simplify(const py::handle& V, const py::handle& F, const py::kwargs& kwargs) {
  py::dict options(kwargs);
  check_simplify_target(options);
  return run_on_arrays("simplify", V, F, options, nullptr, true);
}

py::object improve(const py::handle& V, const py::handle& F, const py::kwargs& kwargs) {
  py::dict options(kwargs);
  const py::object ref = take(options, "reference");
  if (ref.is_none()) return run_on_arrays("improve", V, F, options, nullptr, false);
  if (!(py::isinstance<py::tuple>(ref) || py::isinstance<py::list>(ref)) || py::len(ref) != 2)
    throw InvalidArgument("improve: reference must be a tuple (V0, F0)");
  const auto pair = py::reinterpret_borrow<py::sequence>(ref);
  const Scene reference = scene_from_arrays(pair[0], pair[1], "improve reference");
  return run_on_arrays("improve", V, F, options, &reference, false);
}

py::object subdivide(const py::handle& V, const py::handle& faces, const py::kwargs& kwargs) {
  return run_on_arrays("subdivide", V, faces, kwargs, nullptr, true);
}

py::object fit(const py::handle& cage_V, const py::handle& cage_faces, const py::handle& target_V,
               const py::handle& target_F, const py::kwargs& kwargs) {
  const Scene target = scene_from_arrays(target_V, target_F, "fit target");
  return run_on_arrays("fit", cage_V, cage_faces, kwargs, &target, true);
}

constexpr const char* call_doc =
    "Keyword arguments besides the stage's options: progress=callable(phase: str, fraction: "
    "float) called during the work (return True to cancel: fairmesh.Cancelled; an exception "
    "it raises stops the call and propagates; Ctrl-C raises KeyboardInterrupt), threads=0 "
    "(all cores; the result does not depend on it), return_report=False (True: also return "
    "the stage's report dict {stage, metrics, notes, warnings, seconds}). The GIL is released "
    "while the stage runs. Bad options raise fairmesh.InvalidArgument (a ValueError) naming "
    "the option and its range; fairmesh.stages()[STAGE] lists them with their defaults.";

std::string doc(const char* head) {
  return std::string(head) + "\n\n" + call_doc;
}

}  // namespace

void bind_stages(py::module_& m) {
  m.def("stages", &stage_specs,
        "The options of every stage: {stage: {option: {type, default, help, min, max, "
        "min_exclusive, choices}}}, from the same table as the CLI's flags.");
  m.def("denoise", &denoise, py::arg("V"), py::arg("F"),
        doc("denoise(V, F, **options) -> V2\n\nFeature-preserving denoising of the triangle "
            "mesh (V (n, 3) float64, F (m, 3) int): one global least-squares solve. Returns "
            "the new positions (n, 3), same vertex order and faces.")
            .c_str());
  m.def("simplify", &simplify, py::arg("V"), py::arg("F"),
        doc("simplify(V, F, ratio=R | faces=N | error=E, **options) -> (V2, F2)\n\nDecimates "
            "the triangle mesh to a share `ratio` of its faces, to `faces` faces, or while the "
            "error stays below `error` (relative to the bounding-box diagonal; the stage option "
            "max_error). Exactly one target. Returns new positions and triangles (int32).")
            .c_str());
  m.def("improve", &improve, py::arg("V"), py::arg("F"),
        doc("improve(V, F, reference=(V0, F0), **options) -> V2\n\nImproves the triangle "
            "shapes of a (simplified) mesh with its connectivity kept, projecting onto the "
            "reference surface (V0, F0), e.g. the dense mesh before simplify; without a "
            "reference onto the input itself. Returns the new positions (n, 3).")
            .c_str());
  m.def("subdivide", &subdivide, py::arg("V"), py::arg("faces"),
        doc("subdivide(V, faces, levels=2, mode=..., **options) -> (V2, faces2)\n\nRefines a "
            "cage (faces: (m, k) array or a list of polygons) `levels` times. mode: limit or "
            "refined (OpenSubdiv), interpolate or approximate (a fair global solve through / "
            "near the cage). Returns fine positions and faces ((m, k) int32 when every face "
            "has k corners, else a list of arrays).")
            .c_str());
  m.def("fit", &fit, py::arg("cage_V"), py::arg("cage_faces"), py::arg("target_V"),
        py::arg("target_F"),
        doc("fit(cage_V, cage_faces, target_V, target_F, levels=3, **options) -> (V2, faces2)"
            "\n\nMoves the cage's vertices so that its subdivision surface fits the target "
            "triangle mesh. Returns the fitted cage (or its surface with output='surface').")
            .c_str());
}

}  // namespace fairmesh::python
