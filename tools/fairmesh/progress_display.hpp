#pragma once
// Progress on stderr for the CLI: a redrawn bar when stderr is a terminal, plain
// log lines otherwise, nothing with --quiet. Also installs the Ctrl-C handler
// that cancels the running job cleanly.

#include <chrono>
#include <mutex>
#include <set>
#include <string>
#include <string_view>

#include "fairmesh/core/progress.hpp"

namespace fairmesh::cli {

class ProgressDisplay {
 public:
  explicit ProgressDisplay(bool quiet);
  ~ProgressDisplay();
  ProgressDisplay(const ProgressDisplay&) = delete;
  ProgressDisplay& operator=(const ProgressDisplay&) = delete;

  /// Hooks to pass to library calls: on_progress draws, cancel is set by Ctrl-C.
  [[nodiscard]] Progress hooks();
  /// Prints a log line (above the bar on a terminal).
  void log(std::string_view line);
  /// Ends the bar's line.
  void finish();

 private:
  void update(std::string_view phase, double fraction);

  bool quiet_;
  bool tty_;
  std::mutex mutex_;
  std::chrono::steady_clock::time_point start_, last_draw_, last_line_;
  std::set<std::string> seen_phases_;  // (mesh, stage) prefixes already logged
  int last_decile_ = -1;
  std::string last_phase_;  // the phase of the last update (plain lines' heartbeat)
  bool drawn_ = false;
  CancelToken cancel_;
};

}  // namespace fairmesh::cli
