#pragma once
// Private: silences OpenMesh's error stream while meshes are built. omerr() is
// one process-wide object (created on first use) that add_face() reports
// non-manifold faces to; pipeline threads build meshes concurrently, so
// toggling it per call raced (a crash in its lazy construction was caught by
// the CI). One mutex and a count of the active guards: the first guard
// disables the stream, the last one restores it.

#include <OpenMesh/Core/System/omstream.hh>
#include <mutex>

namespace fairmesh::detail {

class QuietOpenMesh {
 public:
  QuietOpenMesh() {
    const std::lock_guard lock(mutex());
    if (active()++ == 0) {
      was_enabled() = ::omerr().is_enabled();
      ::omerr().disable();
    }
  }
  ~QuietOpenMesh() {
    const std::lock_guard lock(mutex());
    if (--active() == 0 && was_enabled()) ::omerr().enable();
  }
  QuietOpenMesh(const QuietOpenMesh&) = delete;
  QuietOpenMesh& operator=(const QuietOpenMesh&) = delete;

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  static int& active() {
    static int n = 0;
    return n;
  }
  static bool& was_enabled() {
    static bool b = true;
    return b;
  }
};

}  // namespace fairmesh::detail
