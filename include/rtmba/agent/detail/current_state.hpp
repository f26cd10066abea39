// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief CurrentState: the "current state" of the paper's Table I - a seqlock of atomics that
/// the action thread writes without ever waiting and the planning threads read.
///
/// Lock order: sleep_mu_ is the only lock; it is held only to sleep in wait_newer() and, by the
/// writer, for an empty critical section before a notify when someone sleeps.

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <stop_token>

#include <rtmba/types.hpp>

namespace rtmba::detail {

/// @brief The latest state of the action thread, any number of features (sized at
/// construction, stored as a heap array of std::atomic<double>).
///
/// publish() bumps a sequence number to odd, stores the features and bumps it to even: it never
/// waits and makes no system call unless a reader sleeps in wait_newer(). read() retries only
/// while a publish() is inside those stores. The version of a state is the number of publishes
/// that produced it (0: none yet).
///
/// @par Thread safety
/// publish() belongs to one writer thread; read(), version() and wait_newer() may run on any
/// threads at once.
class CurrentState {
 public:
  /// @param num_features the state size (at least 1; the agent checks it).
  explicit CurrentState(int num_features)
      : size_(num_features),
        x_(std::make_unique<std::atomic<double>[]>(static_cast<std::size_t>(num_features))) {}

  /// @brief Publishes `s` (which has size() features) and the action taken there (`taken`;
  /// -1: none). The writer thread only; never waits.
  void publish(const State& s, Action taken = -1) {
    const std::uint64_t seq = seq_.load(std::memory_order_relaxed);
    seq_.store(seq + 1, std::memory_order_relaxed);  // odd: being written
    taken_.store(taken, std::memory_order_release);
    for (int i = 0; i < size_; ++i) {
      x_[static_cast<std::size_t>(i)].store(s[i], std::memory_order_release);
    }
    seq_.store(seq + 2, std::memory_order_seq_cst);
    if (sleepers_.load(std::memory_order_seq_cst) > 0) {  // rare: see wait_newer()
      { std::lock_guard lk(sleep_mu_); }
      sleep_cv_.notify_all();
    }
  }

  /// @brief Copies the latest state into `out` (resized to size()) and returns its version
  /// (0: nothing published yet, `out` is then all zeros).
  std::uint64_t read(State& out) const {
    Action taken = -1;
    return read(out, taken);
  }

  /// @brief As read(out), and the action published with the state into `taken`.
  std::uint64_t read(State& out, Action& taken) const {
    out.resize(size_);
    for (;;) {
      const std::uint64_t seq = seq_.load(std::memory_order_acquire);
      taken = taken_.load(std::memory_order_acquire);
      for (int i = 0; i < size_; ++i) {
        out[i] = x_[static_cast<std::size_t>(i)].load(std::memory_order_acquire);
      }
      if ((seq & 1U) == 0 && seq_.load(std::memory_order_relaxed) == seq) {
        return seq / 2;
      }
    }
  }

  /// @brief The version of the latest complete publish.
  [[nodiscard]] std::uint64_t version() const { return seq_.load(std::memory_order_seq_cst) / 2; }

  /// @brief Sleeps (no spin) until a state newer than version `after` is published; returns
  /// false if `st` was stopped first.
  bool wait_newer(std::uint64_t after, const std::stop_token& st) {
    std::unique_lock lk(sleep_mu_);
    sleepers_.fetch_add(1, std::memory_order_seq_cst);
    const bool newer = sleep_cv_.wait(lk, st, [&] { return version() > after; });
    sleepers_.fetch_sub(1, std::memory_order_seq_cst);
    return newer;
  }

  /// @brief The number of features.
  [[nodiscard]] int size() const { return size_; }

 private:
  const int size_;
  std::atomic<std::uint64_t> seq_{0};         // atomic: odd while written; version seq/2
  std::unique_ptr<std::atomic<double>[]> x_;  // atomics: the features (the array is const)
  std::atomic<Action> taken_{-1};             // atomic: the action taken at the state
  std::mutex sleep_mu_;                       // for sleep_cv_ only
  std::condition_variable_any sleep_cv_;      // waits on sleep_mu_: readers in wait_newer
  std::atomic<int> sleepers_{0};              // atomic: readers inside wait_newer()
};

}  // namespace rtmba::detail
