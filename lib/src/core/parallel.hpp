#pragma once
// Small helpers around OpenMP. Every parallel loop in fairmesh writes disjoint
// outputs per index or reduces over fixed-size chunks in a fixed order, so
// results are bit-identical for any thread count.

#include <omp.h>

#include <algorithm>
#include <cstddef>
#include <thread>
#include <vector>

namespace fairmesh::detail {

/// Number of threads to use for `requested` (0 = all hardware threads).
inline int resolve_threads(int requested) {
  if (requested > 0) return requested;
  const int hw = static_cast<int>(std::thread::hardware_concurrency());
  return std::max(1, hw);
}

/// Fixed chunk size for deterministic reductions (independent of thread count).
inline constexpr std::ptrdiff_t reduction_chunk = 4096;

/// Loops shorter than this run serially: an OpenMP region costs a barrier, and
/// on a loaded machine (other processes on the cores) a barrier can cost
/// milliseconds.
inline constexpr std::ptrdiff_t parallel_threshold = 32768;

/// Deterministic parallel sum of f(i) over [0, n): partial sums over fixed
/// chunks, added in chunk order.
template <class F>
double deterministic_sum(std::ptrdiff_t n, int threads, F&& f) {
  const std::ptrdiff_t chunks = (n + reduction_chunk - 1) / reduction_chunk;
  std::vector<double> partial(static_cast<std::size_t>(std::max<std::ptrdiff_t>(chunks, 1)), 0.0);
#pragma omp parallel for schedule(static) num_threads(threads) if (n > parallel_threshold)
  for (std::ptrdiff_t c = 0; c < chunks; ++c) {
    double s = 0.0;
    const std::ptrdiff_t end = std::min(n, (c + 1) * reduction_chunk);
    for (std::ptrdiff_t i = c * reduction_chunk; i < end; ++i) s += f(i);
    partial[static_cast<std::size_t>(c)] = s;
  }
  double total = 0.0;
  for (double p : partial) total += p;
  return total;
}

}  // namespace fairmesh::detail
