// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Lowering the calling thread's OS scheduling priority, so that background learning and
/// planning threads yield the CPU to the control loop (Hester, Quinlan & Stone, ICRA 2012,
/// section III: the action thread must answer in real time even on a machine with fewer cores
/// than threads).

#include <string>
#include <system_error>

#if defined(__linux__)
#include <cerrno>

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>
#endif

namespace rtmba {

/// @brief The nice value background threads move to by default (0 is normal, 19 the lowest).
inline constexpr int kBackgroundNice = 10;

/// @brief The largest nice value Linux accepts.
inline constexpr int kMaxNice = 19;

/// @brief Which Linux scheduling class a background thread moves to.
enum class BackgroundPolicy {
  kNiceOnly,  ///< stay in SCHED_OTHER, only raise the nice value
  kBatch,     ///< SCHED_BATCH (CPU-bound, never preempts on wake-up) plus the nice value
  kIdle,      ///< SCHED_IDLE: runs only when nothing else wants the CPU
};

/// @brief The outcome of lower_thread_priority(): `lowered` or an `error` saying why not.
struct PriorityResult {
  bool lowered = false;
  std::string error;  ///< empty when lowered

  /// @brief true iff the priority was lowered.
  explicit operator bool() const { return lowered; }
};

/// @brief The calling thread's nice value (Linux per-thread nice); 0 elsewhere.
[[nodiscard]] inline int thread_nice() {
#if defined(__linux__)
  errno = 0;
  const int nice = getpriority(PRIO_PROCESS, static_cast<id_t>(gettid()));
  return errno == 0 ? nice : 0;
#else
  return 0;
#endif
}

/// @brief Lowers the calling thread's priority: scheduling class `policy` and nice value `nice`
/// (kept if the thread is already nicer). Never throws; a failure is returned as text, and the
/// caller decides what to do with it (the threaded agent reports it through stats and health).
/// @par Thread safety
/// Thread-safe: it changes only the calling thread.
[[nodiscard]] inline PriorityResult lower_thread_priority(
    int nice = kBackgroundNice, BackgroundPolicy policy = BackgroundPolicy::kBatch) noexcept {
  try {
    if (nice < 0 || nice > kMaxNice) {
      return {false, "lower_thread_priority: nice " + std::to_string(nice) + " is outside [0, " +
                         std::to_string(kMaxNice) + "]"};
    }
#if defined(__linux__)
    if (policy != BackgroundPolicy::kNiceOnly) {
      sched_param param{};
      param.sched_priority = 0;
      const int klass = policy == BackgroundPolicy::kIdle ? SCHED_IDLE : SCHED_BATCH;
      if (const int rc = pthread_setschedparam(pthread_self(), klass, &param); rc != 0) {
        return {false, "pthread_setschedparam: " + std::generic_category().message(rc)};
      }
    }
    if (thread_nice() < nice && setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), nice) != 0) {
      return {false, "setpriority(" + std::to_string(nice) +
                         "): " + std::generic_category().message(errno)};
    }
    return {true, {}};
#else
    static_cast<void>(policy);
    return {false, "lower_thread_priority: not supported on this platform"};
#endif
  } catch (...) {  // std::string allocation failed
    return {false, "lower_thread_priority: out of memory"};
  }
}

}  // namespace rtmba
