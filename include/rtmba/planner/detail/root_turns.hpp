// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief RootTurns: how many plan steps a planner has taken from the root it plans from now,
/// noticed from the states plan_step() is given (UCTConfig::root_tries).

#include <cstdint>
#include <mutex>
#include <utility>

#include <rtmba/types.hpp>

namespace rtmba::detail {

// Counts plan steps from the latest root. plan_step(from, rng) is not told that an agent moved
// on, so a root is new when `from` differs from the state of the plan step before (any thread's):
// the count restarts at 0. Shared by every thread that plans on one planner, so with several
// planning threads the first turns are spread over them and taken once in all.
//
// Thread-safe: next() and reset() may run on several threads at once. Copies take the source's
// root and count under its lock (the lock is fresh); assigning and moving need exclusive access
// to the target.
class RootTurns {
 public:
  RootTurns() = default;

  RootTurns(const RootTurns& other) {
    const std::lock_guard lock(other.mutex_);
    root_ = other.root_;
    count_ = other.count_;
  }

  RootTurns(RootTurns&& other) noexcept : root_(std::move(other.root_)), count_(other.count_) {}

  RootTurns& operator=(const RootTurns& other) {
    if (this != &other) {
      RootTurns copy(other);
      *this = std::move(copy);
    }
    return *this;
  }

  RootTurns& operator=(RootTurns&& other) noexcept {
    root_ = std::move(other.root_);
    count_ = other.count_;
    return *this;
  }

  ~RootTurns() = default;

  // The number of plan steps taken from `from` since it became the root (0 when it is new), and
  // counts this one.
  std::uint64_t next(const State& from) {
    const std::lock_guard lock(mutex_);
    if (count_ == 0 || !(root_ == from)) {
      root_ = from;
      count_ = 0;
    }
    return count_++;
  }

  // Forgets the root: the next plan step's root is new.
  void reset() {
    const std::lock_guard lock(mutex_);
    count_ = 0;
  }

 private:
  mutable std::mutex mutex_;
  State root_;               // guarded by mutex_: the latest root, meaningful when count_ > 0
  std::uint64_t count_ = 0;  // guarded by mutex_: plan steps taken from root_; 0: no root yet
};

}  // namespace rtmba::detail
