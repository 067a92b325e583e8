#pragma once
// Long calls: the GIL is released while the library works, and a fairmesh::Progress bridges
// its reports back to Python. Every report takes the GIL briefly to
//   - check for signals (Ctrl-C in the main thread: KeyboardInterrupt),
//   - call the user's progress(phase, fraction) callable, if any;
// a pending signal, an exception raised by the callable or a callable returning True cancels
// the library's work (its CancelToken), which stops at its next check by throwing
// fairmesh::Cancelled. The call then re-raises the Python exception (KeyboardInterrupt, or
// whatever the callable raised) or, for a True return, fairmesh.Cancelled.
//
//   return released(progress, [&](const Progress& p) { return run_pipeline(..., p); });

#include <pybind11/pybind11.h>

#include <optional>
#include <string_view>
#include <type_traits>
#include <utility>

#include "fairmesh/core/error.hpp"
#include "fairmesh/core/progress.hpp"

namespace fairmesh::python {

namespace py = pybind11;

/// A Progress whose reports reach a Python callable (None: only the signal check).
class PythonProgress {
 public:
  explicit PythonProgress(py::object callback);
  PythonProgress(const PythonProgress&) = delete;
  PythonProgress& operator=(const PythonProgress&) = delete;

  [[nodiscard]] const Progress& progress() const { return progress_; }
  /// With the GIL held, after the call: re-raises what stopped it, if Python stopped it.
  void rethrow_python_error();

 private:
  void report(std::string_view phase, double fraction);  // called without the GIL

  py::object callback_;
  Progress progress_;
  std::optional<py::error_already_set> error_;
};

/// Runs body(progress) with the GIL released and returns its result (a value); see the file
/// comment for cancellation. A Python error seen after the last check (the work finished) is
/// raised all the same: a KeyboardInterrupt is never lost.
template <class Body>
auto released(const py::object& callback, Body&& body) {
  PythonProgress bridge(callback);
  std::optional<std::decay_t<decltype(body(bridge.progress()))>> result;
  try {
    py::gil_scoped_release release;
    result.emplace(body(bridge.progress()));
  } catch (const Cancelled&) {
    bridge.rethrow_python_error();
    throw;
  }
  bridge.rethrow_python_error();
  return std::move(*result);
}

}  // namespace fairmesh::python
