// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief StripedLocks: a fixed array of mutexes, one per stripe of keys, for per-state locking.

#include <array>
#include <cstddef>
#include <cstdint>
#include <mutex>

#include <rtmba/util/random.hpp>

namespace rtmba {

/// @brief 64 mutexes; key `k` maps to stripe `splitmix64(k) & 63`.
///
/// The per-state locks of the RTMBA value function (Hester, Quinlan & Stone, ICRA 2012, Table I:
/// "one small lock per state"): instead of one mutex per state (the reference's 2 per state, which
/// grow without bound) a planner keeps 64 and hashes each state id to one of them, so two threads
/// contend only when they touch states of the same stripe. Keys are mixed with SplitMix64, so
/// neighbouring grid cells land in unrelated stripes.
///
/// @par Thread safety
/// Thread-safe: `stripe()` and `mutex_for()` may be called from any thread; the returned mutex is
/// an ordinary std::mutex. Moving creates fresh, unlocked mutexes and is allowed only while no
/// thread holds or waits on any of the source's mutexes.
///
/// @code
/// StripedLocks locks;
/// { std::lock_guard lk(locks.mutex_for(state_id)); /* read or write that state's values */ }
/// @endcode
class StripedLocks {
 public:
  /// @brief The number of stripes (a power of two).
  static constexpr std::size_t kStripes = 64;

  StripedLocks() = default;

  /// @brief Not copyable: a mutex has no value to copy.
  StripedLocks(const StripedLocks&) = delete;
  StripedLocks& operator=(const StripedLocks&) = delete;

  /// @brief A "move" yields fresh unlocked mutexes (mutexes hold no data); see the class note.
  StripedLocks(StripedLocks&& /*other*/) noexcept {}

  StripedLocks& operator=(StripedLocks&& /*other*/) noexcept { return *this; }

  ~StripedLocks() = default;

  /// @brief The stripe of `key`, in [0, kStripes).
  [[nodiscard]] static constexpr std::size_t stripe(std::uint64_t key) noexcept {
    return static_cast<std::size_t>(splitmix64(key) & (kStripes - 1U));
  }

  /// @brief The mutex guarding `key`'s stripe.
  [[nodiscard]] std::mutex& mutex_for(std::uint64_t key) const noexcept {
    return mutexes_[stripe(key)];
  }

 private:
  // Locking a mutex does not change the data it guards, so const readers may lock it.
  mutable std::array<std::mutex, kStripes> mutexes_;
};

}  // namespace rtmba
