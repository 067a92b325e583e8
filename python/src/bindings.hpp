#pragma once
// The areas of the fairmesh Python module, each binding its functions into the module:
// errors (the typed exceptions), stages (denoise, simplify, improve, subdivide, fit),
// core (laplacian, Optimizer), scene (read, write, run, Scene) and metrics (compare).

#include <pybind11/pybind11.h>

namespace fairmesh::python {

void bind_errors(pybind11::module_& m);
void bind_stages(pybind11::module_& m);
void bind_core(pybind11::module_& m);
void bind_scene(pybind11::module_& m);
void bind_metrics(pybind11::module_& m);

}  // namespace fairmesh::python
