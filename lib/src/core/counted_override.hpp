#pragma once
// Private: a process-wide setting changed while any scope needs it, shared by
// concurrent scopes (pipeline threads). A per-scope save/restore would let one
// scope restore the setting under another still running, so the scopes share
// one count under a mutex: the first one in applies the override (saving the
// old value), the last one out restores it.
//
//   struct Policy { using Saved = ...; static Saved apply(); static void restore(Saved); };
//   const CountedOverride<Policy> scope;

#include <mutex>

namespace fairmesh::detail {

template <class Policy>
class CountedOverride {
 public:
  CountedOverride() {
    State& s = state();
    const std::lock_guard lock(s.mutex);
    if (s.active++ == 0) s.saved = Policy::apply();
  }
  ~CountedOverride() {
    State& s = state();
    const std::lock_guard lock(s.mutex);
    if (--s.active == 0) Policy::restore(s.saved);
  }
  CountedOverride(const CountedOverride&) = delete;
  CountedOverride& operator=(const CountedOverride&) = delete;

 private:
  struct State {
    std::mutex mutex;
    int active = 0;
    typename Policy::Saved saved{};
  };
  static State& state() {
    static State s;
    return s;
  }
};

}  // namespace fairmesh::detail
