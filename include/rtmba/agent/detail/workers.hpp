// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Workers: the lifecycle of a set of background threads - start, stop within a bounded
/// wait, detach the stragglers - and the count of a run's threads still alive.
///
/// Lock order: Run::mu is the only lock (one per run); nothing else is called while it is held.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <stop_token>
#include <thread>
#include <utility>
#include <vector>

#include <rtmba/util/thread_priority.hpp>

namespace rtmba::detail {

/// @brief Starts `count` threads running a body and stops them within a bounded wait.
///
/// stop() requests a stop and waits up to `stop_wait` for the run's threads to leave their
/// bodies: if they all do, it joins them (they are only returning); otherwise it detaches them
/// all, and the stragglers finish alone. The bodies must therefore own (co-own) everything they
/// touch. Each run counts its own threads, so a straggler of an earlier run never delays a later
/// stop().
///
/// @par Thread safety
/// running() is thread-safe; start(), stop(), moving and destruction belong to one thread at a
/// time (the owner).
class Workers {
 public:
  /// @param stop_wait how long stop() waits for the threads before detaching them.
  explicit Workers(std::chrono::nanoseconds stop_wait) : stop_wait_(stop_wait) {}

  Workers(const Workers&) = delete;
  Workers& operator=(const Workers&) = delete;

  /// @brief Takes over `other`'s threads; `other` is left stopped.
  Workers(Workers&& other) noexcept
      : stop_wait_(other.stop_wait_),
        run_(std::move(other.run_)),
        threads_(std::move(other.threads_)),
        running_(other.running_.exchange(false)) {
    other.threads_.clear();
  }

  /// @brief Stops this object's threads, then takes over `other`'s.
  Workers& operator=(Workers&& other) noexcept {
    if (this != &other) {
      stop();
      stop_wait_ = other.stop_wait_;
      run_ = std::move(other.run_);
      threads_ = std::move(other.threads_);
      other.threads_.clear();
      running_.store(other.running_.exchange(false));
    }
    return *this;
  }

  /// @brief Stops the threads as stop() does.
  ~Workers() { stop(); }

  /// @brief Starts `count` threads running body(stop_token, index) for index in [0, count)
  /// (no-op if running). `body` is copied into each thread. If a thread cannot be started the
  /// others are stopped and the error is rethrown.
  template <class F>
  void start(int count, const F& body) {
    if (running_.load()) {
      return;
    }
    running_.store(true);
    run_ = std::make_shared<Run>();
    try {
      for (int i = 0; i < count; ++i) {
        run_->enter();
        try {
          threads_.emplace_back([run = run_, body, i](std::stop_token st) {
            const Leave leave(*run);
            // A worker started by a world thread under RealtimePriority inherits SCHED_FIFO: it
            // must not compete with that thread (docs/latency.md#real-time-priority).
            static_cast<void>(drop_realtime_policy());
            body(st, i);
          });
        } catch (...) {
          run_->leave();  // the thread that failed to start
          throw;
        }
      }
    } catch (...) {
      stop();
      throw;
    }
  }

  /// @brief Requests a stop and returns within about stop_wait: true if every thread finished
  /// and was joined, false if some were detached (or none ran).
  bool stop() noexcept {
    if (!running_.load()) {
      return false;
    }
    for (std::jthread& t : threads_) {
      t.request_stop();
    }
    const bool finished = run_->wait_done(stop_wait_);
    for (std::jthread& t : threads_) {
      if (!t.joinable()) {
        continue;
      }
      try {
        if (finished) {
          t.join();  // it has left its body and is only returning
        } else {
          t.detach();
        }
      } catch (...) {  // join/detach fail only on a thread that is not joinable
      }
    }
    threads_.clear();
    running_.store(false);
    return finished;
  }

  /// @brief Whether the threads run (between start() and stop()). Thread-safe.
  [[nodiscard]] bool running() const { return running_.load(); }

  /// @brief Threads of the current (or last) run that have not left their body yet.
  [[nodiscard]] int alive() const { return run_ ? run_->alive_now() : 0; }

 private:
  // One run's threads; co-owned by them, so a detached straggler can still leave().
  class Run {
   public:
    void enter() {
      std::lock_guard lk(mu_);
      ++alive_;
    }

    void leave() {
      {
        std::lock_guard lk(mu_);
        --alive_;
      }
      cv_.notify_all();
    }

    bool wait_done(std::chrono::nanoseconds wait) {
      std::unique_lock lk(mu_);
      return cv_.wait_for(lk, wait, [&] { return alive_ == 0; });
    }

    int alive_now() {
      std::lock_guard lk(mu_);
      return alive_;
    }

   private:
    std::mutex mu_;
    std::condition_variable cv_;  // waits on mu_: wait_done()
    int alive_ = 0;               // guarded by mu_: threads inside their body
  };

  struct Leave {  // leaves the run when the body returns or throws
    Run& run;

    explicit Leave(Run& r) : run(r) {}

    Leave(const Leave&) = delete;
    Leave& operator=(const Leave&) = delete;

    ~Leave() { run.leave(); }
  };

  std::chrono::nanoseconds stop_wait_;  // owner thread only
  std::shared_ptr<Run> run_;            // owner thread only (the Run itself guards its count)
  std::vector<std::jthread> threads_;   // owner thread only
  std::atomic<bool> running_{false};    // atomic: written by the owner, read by any thread
};

}  // namespace rtmba::detail
