// SPDX-License-Identifier: MIT
// lower_thread_priority() on a thread of its own (so the test runner keeps its priority).

#include <string>
#include <thread>

#include <catch2/catch.hpp>

#include <rtmba/util/thread_priority.hpp>

#if defined(__linux__)
#include <pthread.h>
#include <sched.h>
#endif

TEST_CASE("thread priority: lowering moves only the calling thread to SCHED_BATCH and nice 10",
          "[threaded][util]") {
  const int before = rtmba::thread_nice();
  rtmba::PriorityResult result;
  int nice_after = -100;
  int policy_after = -1;
  std::thread worker([&] {
    result = rtmba::lower_thread_priority(10, rtmba::BackgroundPolicy::kBatch);
    nice_after = rtmba::thread_nice();
#if defined(__linux__)
    sched_param param{};
    pthread_getschedparam(pthread_self(), &policy_after, &param);
#endif
  });
  worker.join();
  INFO(result.error);
  REQUIRE(static_cast<bool>(result));
  CHECK(result.error.empty());
  CHECK(nice_after == std::max(10, before));
#if defined(__linux__)
  CHECK(policy_after == SCHED_BATCH);
#endif
  CHECK(rtmba::thread_nice() == before);
}

TEST_CASE("thread priority: a nice value out of range is reported, not thrown",
          "[threaded][util]") {
  rtmba::PriorityResult result;
  std::thread worker([&] { result = rtmba::lower_thread_priority(25); });
  worker.join();
  CHECK_FALSE(static_cast<bool>(result));
  CHECK(result.error == "lower_thread_priority: nice 25 is outside [0, 19]");
}
