#pragma once
// Typed exceptions. Every fairmesh failure is a fairmesh::Error; the subclass says
// whose fault it is, and the CLI maps each to its documented exit code:
//   InvalidArgument -> 1 (usage), InputError -> 2, ProcessingError -> 3, OutputError -> 4.
// Messages name the file, mesh or primitive and the problem, on one line.

#include <stdexcept>
#include <string>

namespace fairmesh {

/// Base of all fairmesh exceptions.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An option or argument is out of range or inconsistent (a caller's mistake).
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

/// An input file is missing, unreadable, malformed or holds unusable data.
class InputError : public Error {
 public:
  using Error::Error;
};

/// The output could not be written (no partial file is ever left behind).
class OutputError : public Error {
 public:
  using Error::Error;
};

/// Processing failed: a singular system, a component without constraints, a
/// factorization that ran out of memory, ...
class ProcessingError : public Error {
 public:
  using Error::Error;
};

/// The linear solver failed (subclass of ProcessingError).
class SolverError : public ProcessingError {
 public:
  using ProcessingError::ProcessingError;
};

/// The operation was cancelled through a progress/cancel hook.
class Cancelled : public Error {
 public:
  Cancelled() : Error("cancelled") {}
  using Error::Error;
};

}  // namespace fairmesh
