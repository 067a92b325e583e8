// The fairmesh Python module: numpy arrays in and out over the C++ library (docs/python.md).

#include <pybind11/pybind11.h>

#include "bindings.hpp"
#include "fairmesh/core/version.hpp"

PYBIND11_MODULE(fairmesh, m) {
  m.doc() =
      "fairmesh: non-iterative global mesh optimization (denoise, simplify, improve, "
      "subdivide, fit) on numpy arrays and glTF/OBJ/PLY/OFF/STL scenes.\n\n"
      "Positions are float64 arrays of shape (n, 3), triangles integer arrays of shape (m, 3); "
      "polygon cages are (m, k) arrays or lists of index lists. Stage options are the stages' "
      "own names and defaults (fairmesh.stages() lists them), the same as the CLI's flags.";
  m.attr("__version__") = fairmesh::version_string;
  fairmesh::python::bind_errors(m);
  fairmesh::python::bind_stages(m);
  fairmesh::python::bind_core(m);
  fairmesh::python::bind_scene(m);
  fairmesh::python::bind_metrics(m);
}
