#pragma once
// Start-up helper of the fairmesh CLI (not part of the library).
//
// OpenBLAS starts its worker threads when it is loaded, and after each call
// that wakes them (openblas_set_num_threads included) they spin on
// sched_yield for about a tenth of a second before they sleep. The library runs
// BLAS single-threaded during every factorization and solve and restores the
// host's setting afterwards (solve/solver_backends.cpp: results must not depend
// on thread counts), so in the CLI the workers never do work; but each restore
// woke them, and on a 2-core machine the spinning worker took a core from the
// stage's own threads: denoise of a 10k-vertex scan spent 17 % of its samples
// there (perf), 0.37 -> 0.22 s end to end with one BLAS thread. The CLI therefore
// asks for one BLAS thread before anything loads it: OPENBLAS_NUM_THREADS=1
// unless the user set it (it takes effect when tune_malloc() re-executes the
// process), and openblas_set_num_threads(1) for the case without re-execution.
// The outputs do not depend on it.

#include <dlfcn.h>

#include <cstdlib>

namespace fairmesh::tools {

inline void single_blas_thread() {
  if (std::getenv("OPENBLAS_NUM_THREADS")) return;  // the user's choice
  setenv("OPENBLAS_NUM_THREADS", "1", 0);
  using SetThreads = void (*)(int);
  if (auto* fn = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads")))
    fn(1);
}

}  // namespace fairmesh::tools
