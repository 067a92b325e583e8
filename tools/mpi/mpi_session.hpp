#pragma once
// The MPI/PETSc session of fairmesh-mpi and its error protocol.
//
// Every rank runs the same sequence of steps. A step that fails on some ranks
// (an exception) must not leave the others waiting in a collective call, so
// each step is wrapped in collective(): the step runs on every rank, then all
// ranks agree on the outcome (the largest exit code, the lowest failing
// rank's message). On failure every rank throws RankFailure with that code;
// main() prints the message once, on rank 0, and every rank exits with the
// same code (the CLI's codes, docs/robustness.md).

#include <functional>
#include <stdexcept>
#include <string>

#include <mpi.h>
#include <petscsys.h>

namespace fairmesh::mpi {

/// The CLI's exit codes (docs/robustness.md).
enum ExitCode : int {
  exit_ok = 0,
  exit_usage = 1,
  exit_input = 2,
  exit_processing = 3,
  exit_output = 4,
  exit_cancelled = 130,
};

/// Thrown on every rank once the ranks agreed that a step failed.
class RankFailure : public std::runtime_error {
 public:
  RankFailure(int code, const std::string& message) : std::runtime_error(message), code_(code) {}
  [[nodiscard]] int code() const { return code_; }

 private:
  int code_;
};

/// PETSc initialised for the process's lifetime (PetscInitialize/PetscFinalize).
class Session {
 public:
  Session(int* argc, char*** argv);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  [[nodiscard]] int rank() const { return rank_; }
  [[nodiscard]] int size() const { return size_; }
  [[nodiscard]] bool root() const { return rank_ == 0; }
  [[nodiscard]] MPI_Comm comm() const { return PETSC_COMM_WORLD; }

 private:
  int rank_ = 0, size_ = 1;
};

/// Runs `step` on this rank, then agrees with every rank on the outcome: returns
/// when it succeeded everywhere, throws RankFailure (same code and message on
/// every rank) otherwise. `step` must not communicate (a rank that failed
/// before a collective call would leave the others waiting in it): steps that
/// communicate run under communicating() instead. `what` names the step.
void collective(const Session& session, const char* what, const std::function<void()>& step);

/// Runs a step that communicates inside (partitioning, the solve, the
/// gather). Its preconditions are checked by the collective() steps before it,
/// so a failure here is unexpected (out of memory, a PETSc error): the failing
/// rank prints its one message and ends the job with MPI_Abort and the CLI's
/// exit code, so that no rank waits forever in a collective call.
void communicating(const Session& session, const char* what, const std::function<void()>& step);

/// Throws ProcessingError naming `what` when a PETSc call returned an error.
void check_petsc(PetscErrorCode code, const char* what);

/// Peak resident memory of this process (bytes), from getrusage.
double peak_rss_bytes();

}  // namespace fairmesh::mpi
