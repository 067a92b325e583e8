#pragma once
// Private: silences OpenMesh's error stream while meshes are built. omerr() is
// one process-wide object (created on first use) that add_face() reports
// non-manifold faces to; pipeline threads build meshes concurrently, so
// toggling it per call raced (a crash in its lazy construction was caught by
// the CI). The first active guard disables the stream, the last restores it.

#include <OpenMesh/Core/System/omstream.hh>

#include "core/counted_override.hpp"

namespace fairmesh::detail {

struct OpenMeshErrorsOff {
  using Saved = bool;  // was the stream enabled
  static bool apply() {
    const bool was_enabled = ::omerr().is_enabled();
    ::omerr().disable();
    return was_enabled;
  }
  static void restore(bool was_enabled) {
    if (was_enabled) ::omerr().enable();
  }
};

using QuietOpenMesh = CountedOverride<OpenMeshErrorsOff>;

}  // namespace fairmesh::detail
