// The session and the collective error protocol (mpi_session.hpp).

#include "mpi_session.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <cstdlib>
#include <iostream>
#include <new>
#include <string>
#include <vector>

#include "fairmesh/core/error.hpp"

namespace fairmesh::mpi {

namespace {

/// The CLI's mapping from exception to exit code and message (tools/fairmesh/common.cpp).
int classify(const std::exception_ptr& error, std::string& message) {
  try {
    std::rethrow_exception(error);
  } catch (const RankFailure& e) {
    message = e.what();
    return e.code();
  } catch (const InvalidArgument& e) {
    message = e.what();
    return exit_usage;
  } catch (const InputError& e) {
    message = e.what();
    return exit_input;
  } catch (const OutputError& e) {
    message = e.what();
    return exit_output;
  } catch (const Cancelled&) {
    message = "cancelled";
    return exit_cancelled;
  } catch (const Error& e) {
    message = e.what();
    return exit_processing;
  } catch (const std::bad_alloc&) {
    message = "out of memory";
    return exit_processing;
  } catch (const std::exception& e) {
    message = std::string("internal error: ") + e.what();
    return exit_processing;
  }
}

/// Fault injection for the tests of the protocol: FAIRMESH_MPI_FAIL=RANK:STEP
/// makes rank RANK throw a ProcessingError in the step named STEP.
void injected_fault(int rank, const char* what) {
  const char* spec = std::getenv("FAIRMESH_MPI_FAIL");
  if (!spec) return;
  const std::string s = spec;
  const auto colon = s.find(':');
  if (colon == std::string::npos) return;
  if (std::atoi(s.substr(0, colon).c_str()) == rank && s.substr(colon + 1) == what)
    throw ProcessingError("rank " + std::to_string(rank) + ": injected failure in step '" +
                          std::string(what) + "' (FAIRMESH_MPI_FAIL)");
}

}  // namespace

Session::Session(int* argc, char*** argv) {
  // PETSc's own option parsing stays off the command line: fairmesh-mpi has its
  // own flags (an unknown flag must be a usage error, not a PETSc option).
  int one = 1;
  char* name = (*argv)[0];
  char** args = &name;
  if (PetscInitialize(&one, &args, nullptr, nullptr) != 0) std::exit(exit_processing);
  (void)argc;
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank_);
  MPI_Comm_size(PETSC_COMM_WORLD, &size_);
}

Session::~Session() {
  PetscFinalize();
}

void collective(const Session& session, const char* what, const std::function<void()>& step) {
  int code = exit_ok;
  std::string message;
  try {
    injected_fault(session.rank(), what);
    step();
  } catch (...) {
    code = classify(std::current_exception(), message);
    if (code == exit_ok) code = exit_processing;
  }
  // the largest code, and the lowest rank that failed with it
  int worst = code;
  MPI_Allreduce(&code, &worst, 1, MPI_INT, MPI_MAX, session.comm());
  if (worst == exit_ok) return;
  int mine = code == worst ? session.rank() : session.size();
  int reporter = 0;
  MPI_Allreduce(&mine, &reporter, 1, MPI_INT, MPI_MIN, session.comm());
  int length = static_cast<int>(message.size());
  MPI_Bcast(&length, 1, MPI_INT, reporter, session.comm());
  std::vector<char> text(static_cast<std::size_t>(length));
  if (session.rank() == reporter) std::copy(message.begin(), message.end(), text.begin());
  MPI_Bcast(text.data(), length, MPI_CHAR, reporter, session.comm());
  throw RankFailure(worst, std::string(text.begin(), text.end()));
}

void communicating(const Session& session, const char* what, const std::function<void()>& step) {
  int code = exit_ok;
  std::string message;
  try {
    injected_fault(session.rank(), what);
    step();
  } catch (...) {
    code = classify(std::current_exception(), message);
    if (code == exit_ok) code = exit_processing;
  }
  if (code == exit_ok) return;
  std::cerr << "fairmesh-mpi: error: rank " << session.rank() << ": " << what << ": " << message
            << std::endl;
  MPI_Abort(session.comm(), code);
}

void check_petsc(PetscErrorCode code, const char* what) {
  if (code != 0)
    throw ProcessingError(std::string("PETSc: ") + what + " failed (error " +
                          std::to_string(static_cast<int>(code)) + ")");
}

double peak_rss_bytes() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) * 1024.0;  // Linux: kilobytes
}

}  // namespace fairmesh::mpi
