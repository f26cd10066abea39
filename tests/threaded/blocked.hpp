// SPDX-License-Identifier: MIT
// Forced interleavings for the threaded tests: a thread announces that it is about to take a lock
// (or call something that may wait for one), and the test waits until that thread is either past
// the call or asleep in the kernel (Linux: state S in /proc/self/task/<tid>/stat). A thread that
// only computes, spins or yields stays runnable (R), so once it sleeps after its announcement it
// is waiting for the lock: the test knows the other side is blocked without sleeping for a while
// and hoping.
#pragma once

#include <atomic>
#include <chrono>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>

#include <sys/syscall.h>
#include <sys/types.h>
#include <unistd.h>

namespace rtmba::test {

/// @brief The kernel's id of the calling thread (for thread_sleeping()).
inline pid_t this_thread_tid() {
  return static_cast<pid_t>(::syscall(SYS_gettid));
}

/// @brief Whether thread `tid` of this process sleeps in the kernel now (a futex wait: a lock,
/// a condition variable, a semaphore). False for a running or runnable thread and for one that
/// has exited.
inline bool thread_sleeping(pid_t tid) {
  std::ifstream in("/proc/self/task/" + std::to_string(tid) + "/stat");
  const std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // "tid (name) S ...": the state follows the last ')' (the name may hold parentheses).
  const std::size_t paren = stat.rfind(')');
  return paren != std::string::npos && paren + 2 < stat.size() && stat[paren + 2] == 'S';
}

/// @brief A thread that announces a call that may block: the thread sets its tid and `calling`
/// just before the call and `past` after it; other threads ask whether it is blocked in it.
struct Announced {
  std::atomic<pid_t> tid{0};
  std::atomic<bool> calling{false};  // set just before the call
  std::atomic<bool> past{false};     // set once the call returned

  /// @brief On the announcing thread, just before the call.
  void announce() {
    tid.store(this_thread_tid());
    calling.store(true);
  }

  /// @brief Whether the thread is in the call and asleep there (waiting for a lock).
  [[nodiscard]] bool blocked() const {
    return calling.load() && !past.load() && thread_sleeping(tid.load());
  }

  /// @brief Waits until the thread is past the call (true) or blocked in it (false), or
  /// `timeout` has passed (false: a test then fails on what it expected, it does not hang).
  [[nodiscard]] bool wait_past_or_blocked(
      std::chrono::milliseconds timeout = std::chrono::seconds(30)) const {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      if (past.load()) {
        return true;
      }
      if (blocked()) {
        return past.load();
      }
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    return past.load();
  }
};

}  // namespace rtmba::test
