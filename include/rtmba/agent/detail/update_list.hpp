// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief UpdateList: the "update list" of the paper's Table I - experiences appended by the
/// action thread and taken whole by the model thread - with its wake signal, the failed-batch
/// retry bookkeeping and wait_learned().
///
/// The action thread wakes the model thread without a system call: it bumps an atomic counter,
/// which the planning threads check between steps and relay to the sleeping model thread
/// (std::atomic::notify_all). Measured on 2 loaded cores (bench_agent_latency):
/// condition_variable_any::notify_all() takes an internal mutex that the waking, lower-priority
/// waiter holds, and stalled act() for up to 8 ms; a futex wake on the action path cost 2.6 us at
/// the median, 20 us at p99.
///
/// Lock order: mu_ is the only lock, and no function calls out of this class while holding it.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <span>
#include <stdexcept>
#include <stop_token>
#include <string>
#include <utility>
#include <vector>

#include <rtmba/types.hpp>

namespace rtmba::detail {

/// @brief The experiences waiting to be learned, kept in chunks so that appending never copies
/// or faults in a big vector, plus the counts behind wait_learned().
///
/// The action thread appends (a short mutex, then an atomic increment: no system call); the
/// model thread sleeps on the atomic signal until there is work, takes the whole list and a
/// failed batch left by its predecessor (take()), learns it with no lock held and reports the
/// outcome (finish()). A failed batch is carried over and retried first, together with the next
/// experiences; after `max_attempts` consecutive failures it is dropped and counted. Only one
/// batch is out at a time, so batches are learned in order even when a detached model thread
/// still finishes the previous one.
///
/// @par Thread safety
/// Thread-safe. take()/finish() pairs belong to one model thread at a time (take() waits while
/// a batch is out).
class UpdateList {
 public:
  /// @brief The model thread's batch: taken by take(), handed back to finish().
  struct Batch {
    std::vector<Experience> items;  ///< the carried-over failed batch first, then the list
    std::vector<std::vector<Experience>> chunks;  ///< the list's chunks, recycled by finish()
  };

  /// @param max_attempts consecutive failed updates of a batch after which it is dropped (>= 1).
  explicit UpdateList(int max_attempts) : max_attempts_(max_attempts) {}

  /// @brief Appends one experience and signals the model thread without a system call (see
  /// relay()). Action thread.
  void append(Experience e) {
    {
      std::lock_guard lk(mu_);
      if (pending_.empty() || pending_.back().size() >= kChunk) {
        if (spare_.empty()) {
          pending_.emplace_back().reserve(kChunk);
        } else {
          pending_.push_back(std::move(spare_.back()));
          spare_.pop_back();
        }
      }
      pending_.back().push_back(std::move(e));
      ++appended_;
    }
    signal();
  }

  /// @brief Appends a span as one chunk and wakes the model thread.
  void append(std::span<const Experience> batch) {
    if (batch.empty()) {
      return;
    }
    {
      std::lock_guard lk(mu_);
      pending_.emplace_back(batch.begin(), batch.end());
      appended_ += batch.size();
    }
    wake();
  }

  /// @brief If no batch is out, pending or carried over, reserves the model for a synchronous
  /// update by the caller (then call end_direct()) and returns true.
  bool begin_direct() {
    std::lock_guard lk(mu_);
    if (updating_ || !pending_.empty() || !carry_.empty()) {
      return false;
    }
    updating_ = true;
    return true;
  }

  /// @brief Ends a begin_direct() update that learned `learned` experiences (0 if it failed).
  void end_direct(std::size_t learned) {
    {
      std::lock_guard lk(mu_);
      updating_ = false;
      appended_ += learned;
      learned_.fetch_add(learned, std::memory_order_acq_rel);
    }
    wake();
    cv_.notify_all();
  }

  /// @brief Model thread: sleeps (no spin) until there is work and no other batch is out, then
  /// moves the carried-over batch and the whole list into `b` and returns true; returns false
  /// once `st` is stopped.
  bool take(const std::stop_token& st, Batch& b) {
    const std::stop_callback on_stop(st, [this] { wake(); });
    for (;;) {
      const std::uint32_t seen = signal_.load(std::memory_order_acquire);
      {
        std::unique_lock lk(mu_);
        if (st.stop_requested()) {
          return false;
        }
        if (!updating_ && !pending_.empty()) {
          b.chunks.swap(pending_);
          out_carry_.swap(carry_);
          out_ = &b;
          updating_ = true;
          break;
        }
      }
      signal_.wait(seen, std::memory_order_acquire);
    }
    // Flatten outside the lock. out_carry_ and b.chunks are only read until finish(), so a
    // checkpoint may read them too (unlearned()); b.items is this thread's alone.
    b.items.assign(out_carry_.begin(), out_carry_.end());
    for (const auto& c : b.chunks) {
      b.items.insert(b.items.end(), c.begin(), c.end());
    }
    return true;
  }

  /// @brief Model thread: ends the batch of take(), learned iff `ok`. A failed batch is kept
  /// for a retry unless it failed max_attempts times in a row; returns the number of
  /// experiences dropped (0 unless this failure dropped the batch). Leaves `b` empty.
  std::size_t finish(Batch& b, bool ok) {
    std::size_t dropped = 0;
    {
      std::lock_guard lk(mu_);
      updating_ = false;
      out_ = nullptr;
      out_carry_.clear();
      for (auto& c : b.chunks) {  // recycle: the action thread reuses their memory
        if (spare_.size() < kSpareChunks) {
          c.clear();
          spare_.push_back(std::move(c));
        }
      }
      b.chunks.clear();
      if (ok) {
        failures_ = 0;
        learned_.fetch_add(b.items.size(), std::memory_order_acq_rel);
      } else if (++failures_ >= max_attempts_) {
        dropped = b.items.size();
        dropped_.fetch_add(dropped, std::memory_order_acq_rel);
        failures_ = 0;
      } else {
        carry_.swap(b.items);  // retried first by whichever model thread runs next
      }
      b.items.clear();
    }
    wake();  // a successor model thread may wait for this batch
    cv_.notify_all();
    return dropped;
  }

  /// @brief What a checkpoint records of the list (see unlearned()).
  struct Unlearned {
    std::vector<Experience> items;  ///< in learning order
    std::uint64_t dropped = 0;      ///< experiences dropped so far
  };

  /// @brief Copies, in the order they will be learned, the experiences not yet in a model
  /// that has learned `given` experiences (the planner's: the caller reads `given` where the
  /// planner gets its models, and holds that guard across this call): the batch out, unless
  /// `given` already counts it (its update was published but finish() has not run yet), then
  /// the failed batch carried over, then the list. Holds mu_ for the copy.
  /// @throws std::logic_error if `given` is neither the learned count nor that plus the batch
  /// out (a caller that does not hold the planner's guard).
  Unlearned unlearned(std::uint64_t given) const {
    Unlearned u;
    std::lock_guard lk(mu_);
    const std::uint64_t learned = learned_.load(std::memory_order_acquire);
    std::size_t out_size = 0;
    if (out_ != nullptr) {
      out_size = out_carry_.size();
      for (const auto& c : out_->chunks) {
        out_size += c.size();
      }
    }
    if (given != learned && given != learned + out_size) {
      throw std::logic_error("UpdateList::unlearned: the model has learned " +
                             std::to_string(given) + " experiences, expected " +
                             std::to_string(learned) + " or " + std::to_string(learned + out_size));
    }
    std::size_t total = carry_.size() + (given == learned ? out_size : 0);
    for (const auto& c : pending_) {
      total += c.size();
    }
    u.items.reserve(total);
    if (out_ != nullptr && given == learned) {
      u.items.insert(u.items.end(), out_carry_.begin(), out_carry_.end());
      for (const auto& c : out_->chunks) {
        u.items.insert(u.items.end(), c.begin(), c.end());
      }
    }
    u.items.insert(u.items.end(), carry_.begin(), carry_.end());
    for (const auto& c : pending_) {
      u.items.insert(u.items.end(), c.begin(), c.end());
    }
    u.dropped = dropped_.load(std::memory_order_acquire);
    return u;
  }

  /// @brief Sets a fresh list (no batch out, nothing appended since construction) to what a
  /// checkpoint recorded: `learned` experiences learned, `dropped` dropped and `queued` waiting,
  /// learned first by the next take() (or direct updates once they are taken).
  void restore(std::vector<Experience> queued, std::uint64_t learned, std::uint64_t dropped) {
    std::lock_guard lk(mu_);
    appended_ = learned + dropped + queued.size();
    learned_.store(learned, std::memory_order_release);
    dropped_.store(dropped, std::memory_order_release);
    pending_.clear();
    if (!queued.empty()) {
      pending_.push_back(std::move(queued));
    }
  }

  /// @brief Bumps the signal without a system call; a relay() or the next wake() passes it on.
  void signal() { signal_.fetch_add(1, std::memory_order_release); }

  /// @brief Bumps the signal and wakes a sleeping model thread (a futex wake if it sleeps).
  void wake() {
    signal_.fetch_add(1, std::memory_order_release);
    signal_.notify_all();
  }

  /// @brief Passes a signal() on to the model thread if it changed since `relayed` (a planning
  /// thread's copy, updated here). Called between plan steps.
  void relay(std::uint32_t& relayed) {
    const std::uint32_t now = signal_.load(std::memory_order_acquire);
    if (now != relayed) {
      relayed = now;
      signal_.notify_all();
    }
  }

  /// @brief Waits until every appended experience is learned or dropped; false on timeout.
  bool wait_learned(std::chrono::nanoseconds timeout) {
    std::unique_lock lk(mu_);
    return cv_.wait_for(lk, timeout, [&] {
      return learned_.load(std::memory_order_acquire) + dropped_.load(std::memory_order_acquire) ==
             appended_;
    });
  }

  /// @brief Experiences learned so far.
  [[nodiscard]] std::uint64_t learned() const { return learned_.load(std::memory_order_acquire); }

  /// @brief Experiences dropped with batches that failed max_attempts times.
  [[nodiscard]] std::uint64_t dropped() const { return dropped_.load(std::memory_order_acquire); }

  /// @brief Experiences appended (including those learned by begin_direct()/end_direct()).
  [[nodiscard]] std::uint64_t appended() const {
    std::lock_guard lk(mu_);
    return appended_;
  }

  /// @brief The consecutive-failure limit.
  [[nodiscard]] int max_attempts() const { return max_attempts_; }

 private:
  using Chunk = std::vector<Experience>;
  static constexpr std::size_t kChunk = 256;      // experiences per chunk
  static constexpr std::size_t kSpareChunks = 8;  // empty chunks kept for reuse

  const int max_attempts_;
  mutable std::mutex mu_;
  std::condition_variable cv_;     // waits on mu_: wait_learned()
  std::vector<Chunk> pending_;     // guarded by mu_; no empty chunk
  std::vector<Chunk> spare_;       // guarded by mu_; empty, reserved
  std::vector<Experience> carry_;  // guarded by mu_: a failed batch, retried first
  // The batch out (take() to finish()): written under mu_ by those two only; between them the
  // model thread reads them without the lock, and unlearned() under it (reads only).
  const Batch* out_ = nullptr;         // guarded by mu_; the chunks of the batch out
  std::vector<Experience> out_carry_;  // guarded by mu_ (see above): its carried-over part
  bool updating_ = false;              // guarded by mu_: a batch is out (take() or begin_direct())
  int failures_ = 0;                   // guarded by mu_: consecutive failures of carry_
  std::uint64_t appended_ = 0;         // guarded by mu_
  std::atomic<std::uint64_t> learned_{0};  // atomic; written under mu_ (wait_learned's predicate)
  std::atomic<std::uint64_t> dropped_{0};  // atomic; written under mu_ (wait_learned's predicate)
  std::atomic<std::uint32_t> signal_{0};   // atomic: bumped to wake the model thread
};

}  // namespace rtmba::detail
