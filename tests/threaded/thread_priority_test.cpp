// SPDX-License-Identifier: MIT
// lower_thread_priority() and RealtimePriority on threads of their own (so the test runner keeps
// its priority), the workers' drop of an inherited real-time policy and the real-time runner's
// world priority (BasicRealTime::set_thread_priority).

#include <atomic>
#include <chrono>
#include <span>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/detail/workers.hpp>
#include <rtmba/experiment/runner.hpp>
#include <rtmba/util/thread_priority.hpp>

#include "experiment/chain_env.hpp"
#include "support/sched_fifo.hpp"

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

#if defined(__linux__)
using rtmba::test::fifo_allowed;

namespace {

// The calling thread's scheduling policy.
int current_policy() {
  int policy = -1;
  sched_param param{};
  pthread_getschedparam(pthread_self(), &policy, &param);
  return policy;
}

// Answers at once on the world's thread; records the policy it was called under and when its
// start() came.
struct PolicyAgent {
  static constexpr bool kAnswersAtOnce = true;
  int start_calls = 0;
  bool started_before_first_action = false;
  std::vector<int> policies;

  void start() { ++start_calls; }

  void seed(std::span<const rtmba::Experience> /*s*/) {}

  rtmba::Action first_action(const rtmba::State& /*s*/) {
    started_before_first_action = start_calls > 0;
    policies.push_back(current_policy());
    return 1;
  }

  rtmba::Action next_action(double /*r*/, const rtmba::State& /*s*/) {
    policies.push_back(current_policy());
    return 1;
  }

  void last_action(double /*r*/) {}

  [[nodiscard]] rtmba::Stats stats() const { return {}; }
};

}  // namespace

TEST_CASE("thread priority: RealtimePriority runs the thread under SCHED_FIFO and restores it",
          "[threaded][util]") {
  const bool allowed = fifo_allowed(10);
  int policy_inside = -1;
  int priority_inside = -1;
  int policy_after = -1;
  int policy_before = -1;
  std::string error;
  std::thread worker([&] {
    policy_before = current_policy();
    try {
      const rtmba::RealtimePriority raised(10);
      sched_param param{};
      pthread_getschedparam(pthread_self(), &policy_inside, &param);
      priority_inside = param.sched_priority;
    } catch (const std::runtime_error& e) {
      error = e.what();
    }
    policy_after = current_policy();
  });
  worker.join();
  CHECK(policy_after == policy_before);
  if (allowed) {
    INFO(error);
    CHECK(error.empty());
    CHECK(policy_inside == SCHED_FIFO);
    CHECK(priority_inside == 10);
  } else {
    CHECK(error.find("SCHED_FIFO priority 10 refused") != std::string::npos);
    CHECK(error.find("CAP_SYS_NICE") != std::string::npos);
  }
}

TEST_CASE("thread priority: RealtimePriority and the clock refuse priorities outside 1 to 99",
          "[threaded][util]") {
  CHECK_THROWS_WITH(rtmba::RealtimePriority(0),
                    "RealtimePriority: priority is 0, expected an integer in [1, 99]");
  CHECK_THROWS_WITH(rtmba::RealtimePriority(100),
                    "RealtimePriority: priority is 100, expected an integer in [1, 99]");
  rtmba::RealTime clock(100.0);
  CHECK_THROWS_AS(clock.set_thread_priority(100), std::invalid_argument);
  CHECK_THROWS_AS(clock.set_thread_priority(-1), std::invalid_argument);
  CHECK(clock.thread_priority() == 0);
  clock.set_thread_priority(99);
  CHECK(clock.thread_priority() == 99);
}

TEST_CASE("thread priority: a worker started under SCHED_FIFO drops it", "[threaded][util]") {
  if (!fifo_allowed(5)) {
    SUCCEED("SCHED_FIFO is not allowed here: nothing to inherit");
    return;
  }
  int inherited = -1;
  int in_worker = -1;
  std::thread world([&] {
    const rtmba::RealtimePriority raised(5);
    std::thread plain([&] { inherited = current_policy(); });
    plain.join();
    rtmba::detail::Workers workers(std::chrono::seconds(5));
    std::atomic<bool> done{false};
    workers.start(1, [&](const std::stop_token& /*st*/, int /*i*/) {
      in_worker = current_policy();
      done.store(true);
      done.notify_one();
    });
    done.wait(false);  // blocks: a SCHED_FIFO thread must not spin
    workers.stop();
  });
  world.join();
  CHECK(inherited == SCHED_FIFO);  // what a thread gets by default
  CHECK(in_worker == SCHED_OTHER);
}

TEST_CASE("thread priority: run_episodes runs the real-time world under the clock's priority",
          "[threaded][experiment]") {
  const bool allowed = fifo_allowed(10);
  rtmba::test::ChainEnv env(4, 20);
  PolicyAgent agent;
  rtmba::RealTime clock(1000.0);
  clock.set_thread_priority(10);
  int policy_before = -1;
  int policy_after = -1;
  std::string error;
  std::vector<rtmba::EpisodeRecord> records;
  std::thread caller([&] {
    policy_before = current_policy();
    try {
      records = rtmba::run_episodes(env, agent, rtmba::RunnerConfig{.episodes = 2},
                                    rtmba::NoObserver{}, clock);
    } catch (const std::runtime_error& e) {
      error = e.what();
    }
    policy_after = current_policy();
  });
  caller.join();
  CHECK(policy_after == policy_before);
  CHECK(agent.start_calls == 1);
  if (allowed) {
    INFO(error);
    REQUIRE(error.empty());
    REQUIRE(records.size() == 2);
    CHECK(agent.started_before_first_action);
    REQUIRE_FALSE(agent.policies.empty());
    for (const int p : agent.policies) {
      CHECK(p == SCHED_FIFO);
    }
  } else {
    CHECK(error.find("SCHED_FIFO priority 10 refused") != std::string::npos);
    CHECK(agent.policies.empty());  // refused before the first tick
  }
}

TEST_CASE("thread priority: without a priority the real-time world keeps its policy",
          "[threaded][experiment]") {
  rtmba::test::ChainEnv env(4, 20);
  PolicyAgent agent;
  const auto records = rtmba::run_episodes(env, agent, rtmba::RunnerConfig{.episodes = 1},
                                           rtmba::NoObserver{}, rtmba::RealTime(1000.0));
  REQUIRE(records.size() == 1);
  CHECK(agent.started_before_first_action);
  REQUIRE_FALSE(agent.policies.empty());
  for (const int p : agent.policies) {
    CHECK(p == current_policy());
  }
}
#endif
