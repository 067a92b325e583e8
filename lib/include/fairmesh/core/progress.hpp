#pragma once
// Progress reporting and cooperative cancellation, shared by the solver, the
// stages and the pipeline. A CLI progress bar and a DCC host both plug in here.

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "fairmesh/core/error.hpp"

namespace fairmesh {

/// A thread-safe cancellation flag that can be shared between a host and a job.
class CancelToken {
 public:
  void cancel() noexcept { flag_->store(true, std::memory_order_relaxed); }
  [[nodiscard]] bool cancelled() const noexcept { return flag_->load(std::memory_order_relaxed); }
  void reset() noexcept { flag_->store(false, std::memory_order_relaxed); }

 private:
  std::shared_ptr<std::atomic<bool>> flag_ = std::make_shared<std::atomic<bool>>(false);
};

/// Hooks passed to long-running operations. Both members are optional.
struct Progress {
  /// Called with a phase name ("assembly", "factorization", "mesh 3/12: denoise", ...)
  /// and a fraction in [0, 1] of that phase. May be called from worker threads, but
  /// never concurrently for the same Progress object.
  std::function<void(std::string_view phase, double fraction)> on_progress;
  /// Checked between phases and inside long loops; when it reports true the
  /// operation stops by throwing fairmesh::Cancelled.
  CancelToken cancel;

  void report(std::string_view phase, double fraction) const {
    if (on_progress) on_progress(phase, fraction);
  }
  /// Throws Cancelled if cancellation was requested.
  void check() const {
    if (cancel.cancelled()) throw Cancelled();
  }
};

}  // namespace fairmesh
