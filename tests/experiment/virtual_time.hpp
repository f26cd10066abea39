// SPDX-License-Identifier: MIT
#pragma once
// A time source for BasicRealTime whose time moves only when both threads wait on it. The
// world's sleep_until(t) first lets an agent call that "works" until some t' <= t finish and post
// its answer (the runner's agent_called()/agent_answered() hooks tell it when a call is in
// flight), then jumps to t. A test's agent takes time with work(d). So which ticks an agent
// misses is decided by the test, never by the machine's load.

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>

namespace rtmba::test {

class VirtualTime {
 public:
  using Clock = std::chrono::steady_clock;

  VirtualTime() : s_(std::make_shared<Shared>()) {}

  [[nodiscard]] Clock::time_point now() const {
    std::lock_guard lock(s_->mutex);
    return Clock::time_point(s_->now);
  }

  // The world's thread: wait until the agent's call (if any) has answered or works past `t`,
  // letting it finish first if it works until `t` or earlier.
  void sleep_until(Clock::time_point t) {
    std::unique_lock lock(s_->mutex);
    for (;;) {
      s_->changed.wait(lock, [&] { return !s_->in_call || s_->working; });
      if (s_->in_call && s_->working && s_->work_end <= t.time_since_epoch()) {
        s_->now = std::max(s_->now, s_->work_end);
        s_->working = false;
        s_->changed.notify_all();
        continue;
      }
      break;
    }
    s_->now = std::max(s_->now, t.time_since_epoch());
  }

  void agent_called() {
    std::lock_guard lock(s_->mutex);
    s_->in_call = true;
  }

  void agent_answered() {
    {
      std::lock_guard lock(s_->mutex);
      s_->in_call = false;
    }
    s_->changed.notify_all();
  }

  // The agent's thread: "compute" for `d` of virtual time.
  void work(Clock::duration d) {
    std::unique_lock lock(s_->mutex);
    s_->working = true;
    s_->work_end = s_->now + d;
    s_->changed.notify_all();
    s_->changed.wait(lock, [&] { return !s_->working; });
  }

 private:
  struct Shared {
    mutable std::mutex mutex;
    std::condition_variable changed;  // any field below changed; all guarded by mutex
    Clock::duration now{};
    Clock::duration work_end{};
    bool in_call = false;
    bool working = false;
  };

  std::shared_ptr<Shared> s_;  // copies share one time (the clock holds one, the agent another)
};

}  // namespace rtmba::test
