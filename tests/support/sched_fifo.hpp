// SPDX-License-Identifier: MIT
#pragma once
// Whether this process may run a thread under SCHED_FIFO (root, CAP_SYS_NICE or an RLIMIT_RTPRIO
// that allows it): the tests of RealtimePriority and --rt-priority check the raised policy where
// it is allowed, and the system's refusal, named, where it is not.

#include <thread>

#include <pthread.h>
#include <sched.h>

namespace rtmba::test {

/// @brief true if a thread of this process may take SCHED_FIFO at `priority`, tried on a
/// thread of its own (a child process inherits the same capabilities and limits).
inline bool fifo_allowed(int priority) {
  bool ok = false;
  std::thread probe([&] {
    sched_param param{};
    param.sched_priority = priority;
    ok = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param) == 0;
  });
  probe.join();
  return ok;
}

}  // namespace rtmba::test
