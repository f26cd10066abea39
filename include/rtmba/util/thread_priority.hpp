// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Lowering the calling thread's OS scheduling priority, so that background learning and
/// planning threads yield the CPU to the control loop (Hester, Quinlan & Stone, ICRA 2012,
/// section III: the action thread must answer in real time even on a machine with fewer cores
/// than threads), and raising the control loop's own thread to a real-time policy
/// (docs/latency.md#real-time-priority).

#include <stdexcept>
#include <string>
#include <system_error>

#include <rtmba/util/limits.hpp>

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

/// @brief Moves the calling thread from a real-time policy (SCHED_FIFO or SCHED_RR, inherited
/// from the thread that created it) to SCHED_OTHER; other policies are kept. Background workers
/// call it first, so that a thread started by a control loop running under RealtimePriority
/// never competes with it at its priority. Never throws; returns false if the policy could not be
/// changed.
/// @par Thread safety
/// Thread-safe: it changes only the calling thread.
inline bool drop_realtime_policy() noexcept {
#if defined(__linux__)
  int policy = 0;
  sched_param param{};
  if (pthread_getschedparam(pthread_self(), &policy, &param) != 0) {
    return false;
  }
  if (policy != SCHED_FIFO && policy != SCHED_RR) {
    return true;
  }
  param.sched_priority = 0;
  return pthread_setschedparam(pthread_self(), SCHED_OTHER, &param) == 0;
#else
  return true;
#endif
}

/// @brief While alive, the calling thread runs under SCHED_FIFO at `priority` (1 lowest, 99
/// highest): the scheduling a robot's control loop gets, so that no ordinary thread of the
/// machine (builds, the agent's own planning) delays a tick. The destructor restores the
/// thread's previous policy and priority. run_episodes() holds one on the world's thread when
/// the RealTime clock asks for it (BasicRealTime::set_thread_priority()).
///
/// A thread under SCHED_FIFO runs until it blocks: hold it only on a thread that sleeps between
/// its ticks, as the real-time runner's world does. Threads created meanwhile inherit the policy;
/// the threaded agent's workers drop it (drop_realtime_policy()).
///
/// @par Thread safety
/// Changes only the thread that constructs it; construct and destroy it on the same thread.
class RealtimePriority {
 public:
  /// @throws std::invalid_argument unless priority is within limits::kRealtimePriority's
  /// [1, 99] (0 is "off" for the clock, not a FIFO priority); std::runtime_error naming the
  /// priority and the OS's reason if the policy cannot be set (Linux needs CAP_SYS_NICE or an
  /// RLIMIT_RTPRIO of at least `priority`, `ulimit -r`), or on other platforms.
  explicit RealtimePriority(int priority) {
    if (priority < 1 || !limits::kRealtimePriority.contains(priority)) {
      throw std::invalid_argument("RealtimePriority: priority is " + std::to_string(priority) +
                                  ", expected an integer in [1, " +
                                  std::to_string(limits::kRealtimePriority.hi) + "]");
    }
#if defined(__linux__)
    if (const int rc = pthread_getschedparam(pthread_self(), &old_policy_, &old_param_); rc != 0) {
      throw std::runtime_error("RealtimePriority: pthread_getschedparam: " +
                               std::generic_category().message(rc));
    }
    sched_param param{};
    param.sched_priority = priority;
    if (const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param); rc != 0) {
      throw std::runtime_error("RealtimePriority: SCHED_FIFO priority " + std::to_string(priority) +
                               " refused: " + std::generic_category().message(rc) +
                               " (it needs CAP_SYS_NICE, or an RLIMIT_RTPRIO of at least " +
                               std::to_string(priority) + ": see `ulimit -r`)");
    }
#else
    throw std::runtime_error("RealtimePriority: not supported on this platform");
#endif
  }

  /// @brief Restores the policy and priority the thread had before (best effort: lowering a
  /// thread's priority is always allowed).
  ~RealtimePriority() {
#if defined(__linux__)
    static_cast<void>(pthread_setschedparam(pthread_self(), old_policy_, &old_param_));
#endif
  }

  RealtimePriority(const RealtimePriority&) = delete;
  RealtimePriority& operator=(const RealtimePriority&) = delete;
  RealtimePriority(RealtimePriority&&) = delete;
  RealtimePriority& operator=(RealtimePriority&&) = delete;

 private:
#if defined(__linux__)
  int old_policy_ = SCHED_OTHER;
  sched_param old_param_{};
#endif
};

}  // namespace rtmba
