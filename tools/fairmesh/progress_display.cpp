#include "progress_display.hpp"

#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <iostream>

namespace fairmesh::cli {

namespace {

// The token the SIGINT handler cancels. CancelToken::cancel() is a relaxed
// store to a lock-free atomic, which is async-signal-safe.
CancelToken* g_cancel = nullptr;

extern "C" void on_sigint(int) {
  if (g_cancel) g_cancel->cancel();
  std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C kills at once
}

std::string clock_text(double seconds) {
  const long s = static_cast<long>(seconds + 0.5);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%ld:%02ld", s / 60, s % 60);
  return buf;
}

}  // namespace

ProgressDisplay::ProgressDisplay(bool quiet)
    : quiet_(quiet), tty_(::isatty(STDERR_FILENO) != 0), start_(std::chrono::steady_clock::now()) {
  g_cancel = &cancel_;
  std::signal(SIGINT, on_sigint);
}

ProgressDisplay::~ProgressDisplay() {
  finish();
  std::signal(SIGINT, SIG_DFL);
  g_cancel = nullptr;
}

Progress ProgressDisplay::hooks() {
  Progress p;
  p.cancel = cancel_;
  if (!quiet_) p.on_progress = [this](std::string_view phase, double f) { update(phase, f); };
  return p;
}

void ProgressDisplay::update(std::string_view phase, double fraction) {
  std::lock_guard lock(mutex_);
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  if (tty_) {
    if (drawn_ && now - last_draw_ < std::chrono::milliseconds(100) && fraction < 1.0) return;
    last_draw_ = now;
    const int width = 24;
    const int filled = static_cast<int>(fraction * width + 0.5);
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.resize(width, '.');
    std::string eta = fraction > 0.02 && fraction < 1.0
                          ? " ~" + clock_text(elapsed * (1.0 - fraction) / fraction) + " left"
                          : "";
    std::string text(phase);
    if (text.size() > 60) text = text.substr(0, 57) + "...";
    std::fprintf(stderr, "\r\033[K[%s] %3d%% %s  %s%s", bar.c_str(),
                 static_cast<int>(fraction * 100 + 0.5), text.c_str(), clock_text(elapsed).c_str(),
                 eta.c_str());
    std::fflush(stderr);
    drawn_ = true;
  } else {
    // plain lines (logs, CI): when a (mesh, stage) starts and at every further
    // 10% of the whole run; sub-phases within a stage print no lines of their own
    std::string prefix(phase);
    if (auto p = prefix.rfind(": "); p != std::string::npos) prefix = prefix.substr(0, p);
    // and, as a heartbeat, at a change of sub-phase 2 s or more after the last line
    const int decile = static_cast<int>(fraction * 10);
    const bool heartbeat = phase != last_phase_ && now - last_line_ >= std::chrono::seconds(2);
    last_phase_ = std::string(phase);
    if (seen_phases_.insert(prefix).second || decile > last_decile_ || heartbeat) {
      last_line_ = now;
      std::fprintf(stderr, "fairmesh: %3d%% %s (%s)\n", static_cast<int>(fraction * 100 + 0.5),
                   std::string(phase).c_str(), clock_text(elapsed).c_str());
      last_decile_ = std::max(last_decile_, decile);
    }
  }
}

void ProgressDisplay::log(std::string_view line) {
  if (quiet_) return;
  std::lock_guard lock(mutex_);
  if (tty_ && drawn_) std::fprintf(stderr, "\r\033[K");
  std::fprintf(stderr, "%s\n", std::string(line).c_str());
  drawn_ = false;
}

void ProgressDisplay::finish() {
  std::lock_guard lock(mutex_);
  if (tty_ && drawn_) std::fprintf(stderr, "\n");
  drawn_ = false;
}

}  // namespace fairmesh::cli
