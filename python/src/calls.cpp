// The progress bridge of long calls (calls.hpp).

#include "calls.hpp"

#include <string>

namespace fairmesh::python {

PythonProgress::PythonProgress(py::object callback) : callback_(std::move(callback)) {
  if (!callback_.is_none() && !PyCallable_Check(callback_.ptr()))
    throw py::type_error("progress must be a callable progress(phase, fraction) or None");
  progress_.on_progress = [this](std::string_view phase, double fraction) {
    report(phase, fraction);
  };
}

void PythonProgress::report(std::string_view phase, double fraction) {
  py::gil_scoped_acquire gil;
  if (error_) return;  // cancelled already; the library stops at its next check
  try {
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    if (!callback_.is_none() && callback_(std::string(phase), fraction).equal(py::bool_(true)))
      progress_.cancel.cancel();
  } catch (py::error_already_set& e) {
    error_ = std::move(e);
    progress_.cancel.cancel();
  }
}

void PythonProgress::rethrow_python_error() {
  if (!error_) return;
  py::error_already_set e = std::move(*error_);
  error_.reset();
  throw e;
}

}  // namespace fairmesh::python
