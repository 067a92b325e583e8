// libFuzzer entry point; FAIRMESH_FUZZ_TARGET names the target body
// (fuzz_targets.hpp). Anything but a clean outcome aborts, so libFuzzer keeps
// the input: a sanitizer report, an exception that is not the reader's
// fairmesh::Error, or an OracleFailure (output that does not read back, ...).

#include <cstdio>
#include <cstdlib>
#include <exception>

#include "fuzz_targets.hpp"

#ifndef FAIRMESH_FUZZ_TARGET
#error "FAIRMESH_FUZZ_TARGET must name the target"
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    fairmesh::fuzz::run_target(FAIRMESH_FUZZ_TARGET, data, size);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz target " FAIRMESH_FUZZ_TARGET ": %s\n", e.what());
    std::abort();
  }
  return 0;
}
