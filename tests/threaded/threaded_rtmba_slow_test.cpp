// SPDX-License-Identifier: MIT
// Stress tests of ThreadedRTMBA (run under ThreadSanitizer in CI): many act() calls against busy
// background threads, start/stop cycles, a failing model, several planning threads.

#include <atomic>
#include <chrono>
#include <string>
#include <thread>

#include <catch2/catch.hpp>

#include <rtmba/agent/threaded_rtmba.hpp>

#include <threaded/fakes.hpp>

namespace {

using rtmba::ThreadedConfig;
using rtmba::ThreadedRTMBA;
using rtmba::test::FakeModel;
using rtmba::test::kPromptMs;
using rtmba::test::kWait;
using rtmba::test::ms_since;
using rtmba::test::ParallelPlanner;
using rtmba::test::SerialPlanner;
using rtmba::test::st;
using Clock = std::chrono::steady_clock;

// The stress tests' seed.
constexpr std::uint64_t kSeed = 11;

ThreadedConfig config(int planner_threads = 1) {
  return rtmba::test::config(planner_threads, kSeed);
}

}  // namespace

TEST_CASE("ThreadedRTMBA stress: 100000 act calls against busy background threads",
          "[threaded][agent][slow]") {
  FakeModel model;
  model.probe->spin_iterations = 20000;  // each update burns CPU
  SerialPlanner planner;
  ThreadedRTMBA<FakeModel, SerialPlanner> agent(model, planner, config());
  std::uint64_t reward = 0;
  // Two halves, each learned before going on, so that at least two updates are published
  // however the threads were scheduled (a model thread that first runs after all 100000 calls
  // learns them in one batch).
  std::uint64_t appended = rtmba::test::drive(agent, 50000, 1000, &reward);
  REQUIRE(agent.wait_learned(kWait));
  appended += rtmba::test::drive(agent, 50000, 1000, &reward);
  REQUIRE(agent.wait_learned(kWait));
  CHECK(rtmba::test::wait_stat(agent, "plan_steps", 1.0));
  const auto stats = agent.stats();
  CHECK(stats.at("act_calls") == 100000.0);
  CHECK(stats.at("experiences_learned") == static_cast<double>(appended));
  CHECK(stats.at("background_errors") == 0.0);
  CHECK(stats.at("model_versions") >= 2.0);
  CHECK(agent.model()->count == appended);
  CHECK(agent.model()->order_errors == 0);
  agent.inspect_planner([&](const SerialPlanner& p) {
    CHECK(p.observed == appended);
    CHECK(p.observe_order_errors == 0);
    CHECK(p.model == agent.model());
  });
}

TEST_CASE("ThreadedRTMBA stress: 100000 act calls with a concurrent planner",
          "[threaded][agent][slow]") {
  FakeModel model;
  model.probe->spin_iterations = 20000;
  ThreadedRTMBA<FakeModel, ParallelPlanner> agent(model, ParallelPlanner{}, config(2));
  std::uint64_t reward = 0;
  const std::uint64_t appended = rtmba::test::drive(agent, 100000, 1000, &reward);
  REQUIRE(agent.wait_learned(kWait));
  CHECK(rtmba::test::wait_stat(agent, "plan_steps", 1.0));
  CHECK(agent.stats().at("act_calls") == 100000.0);
  CHECK(agent.model()->count == appended);
  CHECK(agent.model()->order_errors == 0);
}

TEST_CASE("ThreadedRTMBA stress: 200 start and stop cycles including stops during an update",
          "[threaded][agent][slow]") {
  FakeModel model;
  model.probe->update_time = std::chrono::milliseconds(5);
  auto probe = model.probe;
  ThreadedRTMBA<FakeModel, SerialPlanner> agent(model, SerialPlanner{}, config(2));
  std::uint64_t reward = 0;
  std::uint64_t appended = 0;
  double worst_stop_ms = 0.0;
  int stops_mid_update = 0;
  for (int cycle = 0; cycle < 200; ++cycle) {
    const bool gated = cycle % 2 == 0;  // half the cycles stop while an update is held open
    if (gated) {
      probe->close_gate();
    }
    agent.start();
    appended += rtmba::test::drive(agent, 4, 4, &reward);
    if (gated) {
      REQUIRE(probe->wait_held());
    }
    bool mid = false;
    {
      std::lock_guard lk(probe->mu);
      mid = probe->in_update;
    }
    stops_mid_update += gated && mid ? 1 : 0;
    const auto t0 = Clock::now();
    agent.stop();
    worst_stop_ms = std::max(worst_stop_ms, ms_since(t0));
    if (gated) {
      probe->release();  // the detached update finishes; the next start() waits for it
    }
    appended += rtmba::test::drive(agent, 3, 3, &reward);  // while stopped
  }
  agent.start();
  REQUIRE(agent.wait_learned(kWait));
  CHECK(stops_mid_update == 100);  // every gated cycle stopped during its update
  CHECK(worst_stop_ms < kPromptMs);
  CHECK(agent.model()->count == appended);
  CHECK(agent.model()->order_errors == 0);
  CHECK(agent.stats().at("experiences_learned") == static_cast<double>(appended));
  agent.inspect_planner([&](const SerialPlanner& p) {
    CHECK(p.observed == appended);
    CHECK(p.observe_order_errors == 0);
  });
}

TEST_CASE("ThreadedRTMBA stress: a model whose update throws every third time",
          "[threaded][agent][slow]") {
  FakeModel model;
  model.probe->throw_every = 3;
  auto probe = model.probe;
  std::atomic<int> callbacks{0};
  ThreadedConfig c = config();
  c.on_error = [&](const std::string& message) {
    if (message.find("update") != std::string::npos) {
      callbacks.fetch_add(1);
    }
  };
  ThreadedRTMBA<FakeModel, SerialPlanner> agent(model, SerialPlanner{}, c);
  std::uint64_t reward = 0;
  std::uint64_t appended = 0;
  for (int round = 0; round < 300; ++round) {
    appended += rtmba::test::drive(agent, 20, 10, &reward);
    if (round % 3 == 0) {
      REQUIRE(probe->wait_calls(probe->calls_now() + 1));  // let batches interleave with failures
    }
  }
  // A failed batch is retried with the next experience, so the last one may need one more.
  if (!agent.wait_learned(std::chrono::seconds(2))) {
    agent.first_action(st(0.0));
    agent.last_action(static_cast<double>(reward++));
    ++appended;
  }
  REQUIRE(agent.wait_learned(kWait));
  const auto health = agent.health();
  CHECK_FALSE(health.ok());
  CHECK(health.background_errors > 0);
  CHECK(health.experiences_dropped == 0);  // every failed batch succeeded on its retry
  CHECK(health.last_error.find("FakeModel: update") != std::string::npos);
  CHECK(callbacks.load() == static_cast<int>(health.background_errors));
  CHECK(agent.model()->count == appended);
  CHECK(agent.model()->order_errors == 0);
  CHECK(agent.stats().at("act_calls") >= 6000.0);
}

TEST_CASE("ThreadedRTMBA stress: a model that always throws cannot wedge the model thread",
          "[threaded][agent][slow]") {
  FakeModel model;
  model.probe->always_throw = true;
  auto probe = model.probe;
  ThreadedRTMBA<FakeModel, SerialPlanner> agent(model, SerialPlanner{}, config());
  const auto initial = agent.model();
  agent.first_action(st(0.0));
  for (int i = 0; i < 9; ++i) {  // three batches of three failed attempts each
    agent.next_action(static_cast<double>(i), st(i + 1));
    REQUIRE(probe->wait_calls(i + 1));
  }
  REQUIRE(agent.wait_learned(kWait));
  const auto health = agent.health();
  CHECK(health.experiences_dropped == 9);
  CHECK(health.background_errors >= 9);
  CHECK(agent.model() == initial);  // the last good model stays in use
  CHECK(agent.stats().at("experiences_learned") == 0.0);
  CHECK(agent.next_action(9.0, st(10.0)) >= 0);
}

TEST_CASE("ThreadedRTMBA stress: 4 planning threads step a parallel planner at once",
          "[threaded][agent][slow]") {
  FakeModel model;
  model.probe->update_time = std::chrono::microseconds(200);
  ParallelPlanner planner;
  planner.step_time = std::chrono::microseconds(500);
  // The first four plan steps wait inside plan_step for each other: only an agent that lets all
  // four threads step at once gets them together (a serializing one leaves them waiting, in vain).
  auto meet = std::make_shared<rtmba::test::Rendezvous>(4);
  planner.meet = meet;
  auto max_inside = planner.max_inside;
  ThreadedRTMBA<FakeModel, ParallelPlanner> agent(model, planner, config(4));
  std::uint64_t reward = 0;
  std::uint64_t appended = 0;
  // A first state and no experience: no model update, so no set_model closes the planner gate.
  agent.first_action(st(0.0));
  REQUIRE(meet->wait_met(kWait));
  CHECK(max_inside->load() == 4);
  agent.last_action(static_cast<double>(reward++));
  ++appended;
  for (int round = 0; round < 200; ++round) {
    appended += rtmba::test::drive(agent, 50, 25, &reward);
  }
  REQUIRE(agent.wait_learned(kWait));
  CHECK(rtmba::test::wait_stat(agent, "plan_steps", 11.0));
  agent.stop();
  CHECK(agent.model()->count == appended);
  CHECK(agent.model()->order_errors == 0);
  agent.inspect_planner([&](const ParallelPlanner& p) {
    CHECK(p.observed == appended);
    CHECK(p.observe_order_errors == 0);
    CHECK(p.model == agent.model());
  });
}

TEST_CASE("ThreadedRTMBA stress: background threads run at lower priority", "[threaded][slow]") {
  ThreadedRTMBA<FakeModel, ParallelPlanner> agent(FakeModel{}, ParallelPlanner{}, config(3));
  agent.first_action(st(0.0));
  const auto t0 = Clock::now();
  while (agent.stats().at("priority_lowered") + agent.stats().at("priority_failures") < 4.0 &&
         Clock::now() - t0 < kWait) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  INFO(agent.health().priority_error);
  CHECK(agent.stats().at("priority_lowered") == 4.0);
  CHECK(agent.health().priority_error.empty());
}
