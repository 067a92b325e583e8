// fairmesh::Error and its subclasses mapped to Python exception classes of the same names.

#include "errors.hpp"

#include <new>

#include "bindings.hpp"
#include "fairmesh/core/error.hpp"

namespace py = pybind11;

namespace fairmesh::python {

namespace {

/// A new exception class fairmesh.NAME deriving from `bases` (a tuple of classes).
py::object exception_class(py::module_& m, const char* name, const char* doc, py::tuple bases) {
  const std::string qualified = std::string("fairmesh.") + name;
  PyObject* type = PyErr_NewExceptionWithDoc(qualified.c_str(), doc, bases.ptr(), nullptr);
  if (!type) throw py::error_already_set();
  py::object cls = py::reinterpret_steal<py::object>(type);
  m.attr(name) = cls;
  return cls;
}

struct Classes {
  py::object error, invalid_argument, input_error, output_error, processing_error, solver_error,
      cancelled;
};

// The classes live as long as the interpreter (the module holds them too).
Classes* classes = nullptr;

void translate(std::exception_ptr p) {
  const Classes& c = *classes;
  try {
    std::rethrow_exception(p);
  } catch (const Cancelled& e) {
    PyErr_SetString(c.cancelled.ptr(), e.what());
  } catch (const InvalidArgument& e) {
    PyErr_SetString(c.invalid_argument.ptr(), e.what());
  } catch (const InputError& e) {
    PyErr_SetString(c.input_error.ptr(), e.what());
  } catch (const OutputError& e) {
    PyErr_SetString(c.output_error.ptr(), e.what());
  } catch (const SolverError& e) {
    PyErr_SetString(c.solver_error.ptr(), e.what());
  } catch (const ProcessingError& e) {
    PyErr_SetString(c.processing_error.ptr(), e.what());
  } catch (const Error& e) {
    PyErr_SetString(c.error.ptr(), e.what());
  }
}

}  // namespace

void bind_errors(py::module_& m) {
  classes = new Classes;
  Classes& c = *classes;
  c.error = exception_class(m, "Error", "Base of every fairmesh error.",
                            py::make_tuple(py::handle(PyExc_RuntimeError)));
  c.invalid_argument = exception_class(
      m, "InvalidArgument",
      "An option or argument is out of range or inconsistent (also a ValueError); the message "
      "names the option and what it accepts.",
      py::make_tuple(c.error, py::handle(PyExc_ValueError)));
  c.input_error = exception_class(
      m, "InputError",
      "An input file or array is missing, unreadable, malformed or unusable (also an OSError).",
      py::make_tuple(c.error, py::handle(PyExc_OSError)));
  c.output_error =
      exception_class(m, "OutputError",
                      "The output could not be written; no partial file is left (also an OSError).",
                      py::make_tuple(c.error, py::handle(PyExc_OSError)));
  c.processing_error =
      exception_class(m, "ProcessingError",
                      "Processing failed: a singular system, a component without constraints, ...",
                      py::make_tuple(c.error));
  c.solver_error = exception_class(m, "SolverError", "The linear solver failed.",
                                   py::make_tuple(c.processing_error));
  c.cancelled = exception_class(
      m, "Cancelled", "The call was cancelled by its progress callback (it returned True).",
      py::make_tuple(c.error));
  py::register_exception_translator(&translate);
}

}  // namespace fairmesh::python
