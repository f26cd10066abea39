// SPDX-License-Identifier: MIT
#pragma once
// A time source for BasicFixedRate whose time moves only when told to: `sleep_until` jumps to the
// deadline at once and `advance` is how a test's agent "takes time". So which deadlines are missed
// is decided by the test, not by the machine's load.

#include <chrono>

namespace rtmba::test {

struct FakeTime {
  using Clock = std::chrono::steady_clock;

  Clock::duration* now_since_epoch;  // the shared fake time, owned by the test
  int* sleeps;                       // how many times a tick slept

  [[nodiscard]] Clock::time_point now() const { return Clock::time_point(*now_since_epoch); }

  void sleep_until(Clock::time_point t) {
    ++*sleeps;
    if (t.time_since_epoch() > *now_since_epoch) {
      *now_since_epoch = t.time_since_epoch();
    }
  }
};

}  // namespace rtmba::test
