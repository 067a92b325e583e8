#pragma once
// The library's typed errors as Python exceptions: fairmesh.Error (a RuntimeError) and its
// subclasses InvalidArgument (also a ValueError), InputError and OutputError (also OSError),
// ProcessingError, SolverError and Cancelled.

#include <pybind11/pybind11.h>

namespace fairmesh::python {

void bind_errors(pybind11::module_& m);

}  // namespace fairmesh::python
