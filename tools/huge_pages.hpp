#pragma once
// Start-up helper of fairmesh's executables (the CLI and the benchmarks; not
// part of the library).
//
// glibc's malloc backs every block with 4 KiB pages, and the first touch of each
// page is a page fault. fairmesh's large solves allocate and fill hundreds of
// megabytes (the normal matrix, its factor, the CG vectors, the welded mesh),
// and on virtual machines a page fault is expensive: on the 2-core VM the
// benchmarks run on, assembling a 1M-vertex system spent three quarters of its
// time in the kernel clearing 4 KiB pages (see docs/benchmarks/solver.md).
// glibc 2.35+ can ask the kernel for transparent huge pages (2 MiB) for its
// heap and large blocks (tunable glibc.malloc.hugetlb=1), but tunables are read
// only at process start; so, when the kernel offers transparent huge pages and
// the tunable is not set, the executable re-executes itself once with it set.
// Then the process keeps the memory it frees (no mmap for large blocks, no
// trimming) so that later phases reuse pages instead of having the kernel map
// and clear new ones: a run of fairmesh is one job whose peak memory is needed
// anyway. FAIRMESH_HUGE_PAGES=0 turns both off. The output does not depend on it.

#include <gnu/libc-version.h>
#include <malloc.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

namespace fairmesh::tools {

inline void tune_malloc(char** argv) {
  if (const char* opt = std::getenv("FAIRMESH_HUGE_PAGES"); opt && std::strcmp(opt, "0") == 0)
    return;
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 64 << 20);
  const char* old = std::getenv("GLIBC_TUNABLES");
  std::string tunables = old ? old : "";
  if (tunables.find("glibc.malloc.hugetlb") != std::string::npos) return;  // set, or re-executed
  int major = 0, minor = 0;
  if (std::sscanf(gnu_get_libc_version(), "%d.%d", &major, &minor) != 2 ||
      major * 1000 + minor < 2035)
    return;  // the tunable does not exist before glibc 2.35
  std::ifstream thp("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string mode;
  if (!std::getline(thp, mode) ||
      (mode.find("[madvise]") == std::string::npos && mode.find("[always]") == std::string::npos))
    return;
  const std::string saved = tunables;
  tunables += (tunables.empty() ? "" : ":");
  tunables += "glibc.malloc.hugetlb=1";
  if (setenv("GLIBC_TUNABLES", tunables.c_str(), 1) != 0) return;
  execv("/proc/self/exe", argv);
  // exec failed (no /proc, ...): carry on with ordinary pages
  if (old)
    setenv("GLIBC_TUNABLES", saved.c_str(), 1);
  else
    unsetenv("GLIBC_TUNABLES");
}

}  // namespace fairmesh::tools
