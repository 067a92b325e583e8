#pragma once
// A Scene shared between Python objects (the Scene and its Mesh views) and threads: reads
// share a lock, changes take it alone. The lock is always taken with the GIL released, since
// a thread in a long call (run) holds it while its progress callback waits for the GIL.

#include <pybind11/pybind11.h>

#include <mutex>
#include <shared_mutex>

#include "fairmesh/scene/scene.hpp"

namespace fairmesh::python {

class SceneHandle {
 public:
  explicit SceneHandle(Scene scene) : scene_(std::move(scene)) {}

  /// body(const Scene&) under the shared lock (called with the GIL held; keeps it for body).
  template <class F>
  auto read(F&& body) const {
    std::shared_lock lock(mutex_, std::defer_lock);
    {
      pybind11::gil_scoped_release release;
      lock.lock();
    }
    return body(scene_);
  }
  /// body(const Scene&) under the shared lock with the GIL released (long reads: write).
  template <class F>
  auto read_released(F&& body) const {
    pybind11::gil_scoped_release release;
    std::shared_lock lock(mutex_);
    return body(scene_);
  }
  /// body(Scene&) under the exclusive lock (called with the GIL held; keeps it for body).
  template <class F>
  auto write(F&& body) {
    std::unique_lock lock(mutex_, std::defer_lock);
    {
      pybind11::gil_scoped_release release;
      lock.lock();
    }
    return body(scene_);
  }
  /// body(Scene&) under the exclusive lock, called without the GIL (long changes: run).
  template <class F>
  auto write_without_gil(F&& body) {
    std::unique_lock lock(mutex_);
    return body(scene_);
  }

 private:
  Scene scene_;
  mutable std::shared_mutex mutex_;
};

}  // namespace fairmesh::python
