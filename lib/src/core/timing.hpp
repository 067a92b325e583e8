#pragma once
// Private: wall-clock timing of the phases that reports carry (seconds as double).

#include <chrono>

namespace fairmesh::detail {

/// Seconds of steady-clock time since t0.
inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace fairmesh::detail
