// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief ErrorSink: where the background threads report what went wrong - the error count, the
/// last message, the user's on_error callback and the priority status.
///
/// Lock order: mu_ is the only lock; the callback runs outside it.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>

namespace rtmba::detail {

/// @brief Counts background errors, keeps the latest message and calls the user's callback
/// with each one, outside every lock. close() (the agent's destructor) waits for the callbacks
/// that run and lets no new one start, so no callback runs after the agent is gone even if a
/// detached thread reports later.
///
/// @par Thread safety
/// Thread-safe.
class ErrorSink {
 public:
  /// @param on_error called with each message; may be empty. Its exceptions are swallowed.
  explicit ErrorSink(std::function<void(const std::string&)> on_error)
      : on_error_(std::move(on_error)) {}

  /// @brief Counts an error, records "where: what" as the last error and calls the callback
  /// (unless closed).
  void report(std::string_view where, std::string_view what) {
    errors_.fetch_add(1, std::memory_order_acq_rel);
    std::string message = std::string(where) + ": " + std::string(what);
    {
      std::lock_guard lk(mu_);
      last_error_ = message;
      if (closed_ || !on_error_) {
        return;
      }
      ++callbacks_running_;
    }
    try {
      on_error_(message);
    } catch (...) {  // the callback's failure must not end the reporting thread
    }
    {
      std::lock_guard lk(mu_);
      --callbacks_running_;
    }
    cv_.notify_all();
  }

  /// @brief Records a thread's priority outcome: lowered, or not with `error` saying why.
  void note_priority(bool lowered, std::string error) {
    if (lowered) {
      priority_lowered_.fetch_add(1, std::memory_order_acq_rel);
      return;
    }
    priority_failures_.fetch_add(1, std::memory_order_acq_rel);
    std::lock_guard lk(mu_);
    priority_error_ = std::move(error);
  }

  /// @brief Stops calling the callback and waits for the calls in progress to return.
  void close() {
    std::unique_lock lk(mu_);
    closed_ = true;
    cv_.wait(lk, [&] { return callbacks_running_ == 0; });
  }

  /// @brief The number of errors reported.
  [[nodiscard]] std::uint64_t errors() const { return errors_.load(std::memory_order_acquire); }

  /// @brief The latest message, empty if none.
  [[nodiscard]] std::string last_error() const {
    std::lock_guard lk(mu_);
    return last_error_;
  }

  /// @brief Why a thread's priority was not lowered, empty if it always was.
  [[nodiscard]] std::string priority_error() const {
    std::lock_guard lk(mu_);
    return priority_error_;
  }

  /// @brief Threads whose priority was lowered.
  [[nodiscard]] int priority_lowered() const { return priority_lowered_.load(); }

  /// @brief Threads whose priority could not be lowered.
  [[nodiscard]] int priority_failures() const { return priority_failures_.load(); }

  /// @brief The message of the exception being handled (never empty). Call inside a catch.
  static std::string current_error() {
    try {
      throw;
    } catch (const std::exception& e) {
      return e.what()[0] != '\0' ? e.what() : "exception";
    } catch (...) {
      return "unknown exception";
    }
  }

 private:
  const std::function<void(const std::string&)> on_error_;  // immutable
  mutable std::mutex mu_;
  std::condition_variable cv_;             // waits on mu_: close() waits for callbacks_running_
  std::string last_error_;                 // guarded by mu_
  std::string priority_error_;             // guarded by mu_
  bool closed_ = false;                    // guarded by mu_: no callback starts once set
  int callbacks_running_ = 0;              // guarded by mu_
  std::atomic<std::uint64_t> errors_{0};   // atomic
  std::atomic<int> priority_lowered_{0};   // atomic
  std::atomic<int> priority_failures_{0};  // atomic
};

}  // namespace rtmba::detail
