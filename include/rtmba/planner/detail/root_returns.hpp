// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief RootReturns: each action's mean rollout return from the one real-valued state a
/// planner plans from now, beside its cell's values (UCTConfig::root_min_rollouts).

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cstdint>
#include <mutex>
#include <span>
#include <utility>

#include <rtmba/types.hpp>
#include <rtmba/util/random.hpp>

namespace rtmba::detail {

// The returns of the rollouts from the latest root, per root action, and the root cell's values
// after the latest of them. A planner's value table holds one Q(s, a) per grid cell, shared by
// every state of the cell; these means are the root's own, so an agent can act on them at the
// one state it is in (the root node of a tree search). As RootTurns, a root is new when a
// rollout's `from` differs from the root of the rollout begun before it (any thread's); then
// every mean starts again from no returns.
//
// Thread-safe: begin(), add() and reset() may run on several threads at once (they take
// mutex_); values() is wait-free (atomics only, no lock, no retry), so the action thread never
// waits for a planning thread. A values() that overlaps a change of root reports nothing; one
// that overlaps an add() may pair an action's sum with its count from before that add (one
// return off) or mix two rollouts' cell values. Copies take the source's root and returns under its
// lock (the lock is fresh); assigning and moving need exclusive access to both.
template <int kMaxActions>
class RootReturns {
  static constexpr auto kSize = static_cast<std::size_t>(kMaxActions);

 public:
  RootReturns() = default;

  RootReturns(const RootReturns& other) {
    const std::lock_guard lock(other.mutex_);
    root_ = other.root_;
    copy_atomics(other);
  }

  RootReturns(RootReturns&& other) noexcept : root_(std::move(other.root_)) { copy_atomics(other); }

  RootReturns& operator=(const RootReturns& other) {
    if (this != &other) {
      RootReturns copy(other);
      *this = std::move(copy);
    }
    return *this;
  }

  RootReturns& operator=(RootReturns&& other) noexcept {
    if (this != &other) {
      root_ = std::move(other.root_);
      copy_atomics(other);
    }
    return *this;
  }

  ~RootReturns() = default;

  // A rollout from `from` begins: a new root forgets the returns. Returns the root's
  // generation, for add().
  std::uint64_t begin(const State& from) {
    const std::lock_guard lock(mutex_);
    std::uint64_t g = generation_.load(std::memory_order_relaxed);
    if (g != 0 && root_ == from) {
      return g;
    }
    // Odd: the root is changing. The stores after it are releases, so a values() that reads any
    // of them (with an acquire) then reads this or a later generation.
    generation_.store(g + 1, std::memory_order_relaxed);
    for (std::size_t a = 0; a < kSize; ++a) {
      sum_[a].store(0.0, std::memory_order_release);
      count_[a].store(0, std::memory_order_release);
    }
    filled_.store(false, std::memory_order_release);
    root_ = from;
    hash_.store(hash(from), std::memory_order_release);
    g += 2;
    generation_.store(g, std::memory_order_release);
    return g;
  }

  // The return `ret` of a rollout whose root action was `a`, begun at `generation`, and the root
  // cell's values after it (cell_q, one per action): dropped if the root has changed since.
  void add(std::uint64_t generation, Action a, double ret, std::span<const double> cell_q) {
    const std::lock_guard lock(mutex_);
    if (generation != generation_.load(std::memory_order_relaxed)) {
      return;
    }
    const auto i = static_cast<std::size_t>(a);
    sum_[i].store(sum_[i].load(std::memory_order_relaxed) + ret, std::memory_order_release);
    count_[i].store(count_[i].load(std::memory_order_relaxed) + 1, std::memory_order_release);
    for (std::size_t k = 0; k < cell_q.size() && k < kSize; ++k) {
      q_[k].store(cell_q[k], std::memory_order_release);
    }
    filled_.store(true, std::memory_order_release);
  }

  // Forgets the root: the next rollout's root is new. The generation only grows, so a
  // values() that began before cannot take a later root's values for its own.
  void reset() {
    const std::lock_guard lock(mutex_);
    const std::uint64_t g = generation_.load(std::memory_order_relaxed);
    if (g != 0) {
      generation_.store(g + 1, std::memory_order_relaxed);
      filled_.store(false, std::memory_order_release);
      hash_.store(0, std::memory_order_release);
      root_ = State();  // size 0: no state a rollout begins from equals it
      generation_.store(g + 2, std::memory_order_release);
    }
  }

  // If `s` is the root and a rollout from it has been added: out[a] is action a's mean return
  // from `s` if it has at least `min_count` (>= 1) of them, else the root cell's Q(s, a) after
  // the latest rollout; and true. Else false, and `out` is unspecified. Wait-free.
  bool values(const State& s, std::int64_t min_count, std::span<double> out) const {
    const std::uint64_t g = generation_.load(std::memory_order_acquire);
    if (g == 0 || (g & 1U) != 0 || !filled_.load(std::memory_order_acquire) ||
        hash_.load(std::memory_order_acquire) != hash(s)) {
      return false;
    }
    const std::int64_t least = std::max<std::int64_t>(min_count, 1);
    for (std::size_t a = 0; a < out.size() && a < kSize; ++a) {
      // Acquires (no fence: GCC's ThreadSanitizer does not take one): the generation is read
      // after every value, and sees the change of root behind any value it read.
      const std::int64_t n = count_[a].load(std::memory_order_acquire);
      out[a] = n >= least ? sum_[a].load(std::memory_order_acquire) / static_cast<double>(n)
                          : q_[a].load(std::memory_order_acquire);
    }
    return generation_.load(std::memory_order_relaxed) == g;
  }

 private:
  // A 64-bit digest of the state's features (their bit patterns).
  [[nodiscard]] static std::uint64_t hash(const State& s) {
    std::uint64_t h = splitmix64(static_cast<std::uint64_t>(s.size()));
    for (const double x : s) {
      h = splitmix64(h ^ std::bit_cast<std::uint64_t>(x));
    }
    return h;
  }

  // The atomics of `other` (all but root_); needs the source's lock (or exclusive access to it)
  // and exclusive access to this.
  void copy_atomics(const RootReturns& other) noexcept {
    for (std::size_t a = 0; a < kSize; ++a) {
      sum_[a].store(other.sum_[a].load(std::memory_order_relaxed), std::memory_order_relaxed);
      count_[a].store(other.count_[a].load(std::memory_order_relaxed), std::memory_order_relaxed);
      q_[a].store(other.q_[a].load(std::memory_order_relaxed), std::memory_order_relaxed);
    }
    filled_.store(other.filled_.load(std::memory_order_relaxed), std::memory_order_relaxed);
    hash_.store(other.hash_.load(std::memory_order_relaxed), std::memory_order_relaxed);
    generation_.store(other.generation_.load(std::memory_order_relaxed), std::memory_order_relaxed);
  }

  mutable std::mutex mutex_;  // serialises the writers (begin(), add(), reset())
  State root_;                // guarded by mutex_: the latest root, meaningful when generation_ > 0
  // Atomics, written under mutex_, read by means() without it. generation_: 0 before any root,
  // odd while the root changes, even and > 0 once it holds root_'s returns; hash_: hash(root_).
  std::atomic<std::uint64_t> generation_{0};
  std::atomic<std::uint64_t> hash_{0};
  // Atomics, written under mutex_, read by means() without it: the sum and the number of the
  // returns of the rollouts from root_ whose root action was a.
  std::array<std::atomic<double>, kSize> sum_{};
  std::array<std::atomic<std::int64_t>, kSize> count_{};
  // Atomics, written under mutex_, read by values() without it: the root cell's values after the
  // latest rollout added, and whether one has been (since the root became root_).
  std::array<std::atomic<double>, kSize> q_{};
  std::atomic<bool> filled_{false};
};

}  // namespace rtmba::detail
