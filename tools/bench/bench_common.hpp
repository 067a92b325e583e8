#pragma once
// Shared helpers of the benchmark programs: timing, medians, machine info, and
// Markdown table output.

#include <algorithm>
#include <chrono>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fairmesh::bench {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

inline double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// "model name, N cores, M GiB" from /proc.
inline std::string machine_description() {
  std::ifstream cpu("/proc/cpuinfo");
  std::string line, model;
  int cores = 0;
  while (std::getline(cpu, line)) {
    if (line.rfind("model name", 0) == 0 && model.empty()) model = line.substr(line.find(':') + 2);
    if (line.rfind("processor", 0) == 0) ++cores;
  }
  std::ifstream mem("/proc/meminfo");
  double gib = 0;
  while (std::getline(mem, line))
    if (line.rfind("MemTotal:", 0) == 0) {
      std::istringstream s(line.substr(9));
      double kb = 0;
      s >> kb;
      gib = kb / 1048576.0;
    }
  std::ostringstream out;
  out << (model.empty() ? "unknown CPU" : model) << ", " << cores << " logical cores, "
      << static_cast<int>(gib + 0.5) << " GiB RAM";
  return out.str();
}

/// Peak resident set size of this process in bytes (VmHWM).
inline std::size_t peak_rss_bytes() {
  std::ifstream st("/proc/self/status");
  std::string line;
  while (std::getline(st, line))
    if (line.rfind("VmHWM:", 0) == 0) {
      std::istringstream s(line.substr(6));
      std::size_t kb = 0;
      s >> kb;
      return kb * 1024;
    }
  return 0;
}

inline std::string today() {
  std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d", std::gmtime(&t));
  return buf;
}

}  // namespace fairmesh::bench
