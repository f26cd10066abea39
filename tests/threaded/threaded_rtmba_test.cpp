// SPDX-License-Identifier: MIT
// Plumbing tests of ThreadedRTMBA with the fake model and planners of fakes.hpp.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <future>
#include <memory>
#include <semaphore>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/threaded_rtmba.hpp>
#include <rtmba/planner/uct.hpp>

#include <planner/test_models.hpp>
#include <planner/uct_support.hpp>
#include <threaded/blocked.hpp>
#include <threaded/fakes.hpp>

namespace {

using rtmba::Experience;
using rtmba::State;
using rtmba::ThreadedConfig;
using rtmba::ThreadedRTMBA;
using rtmba::test::config;
using rtmba::test::FakeModel;
using rtmba::test::kPromptMs;
using rtmba::test::kWait;
using rtmba::test::ms_since;
using rtmba::test::ParallelPlanner;
using rtmba::test::SerialPlanner;
using rtmba::test::st;
using Clock = std::chrono::steady_clock;

static_assert(rtmba::Agent<ThreadedRTMBA<FakeModel, SerialPlanner>>);
static_assert(rtmba::Agent<ThreadedRTMBA<FakeModel, ParallelPlanner>>);

std::vector<Experience> seeds(int n) {
  std::vector<Experience> out;
  for (int i = 0; i < n; ++i) {
    out.push_back(Experience{st(i), 1, static_cast<double>(i), st(i + 1), i == n - 1});
  }
  return out;
}

}  // namespace

TEST_CASE("ThreadedRTMBA: seeds are learned synchronously before the first action",
          "[threaded][agent]") {
  FakeModel model;
  model.keep_log = true;
  ThreadedRTMBA<FakeModel, SerialPlanner> agent(model, SerialPlanner{}, config());
  const auto s = seeds(4);
  agent.seed(s);
  CHECK_FALSE(agent.running());
  REQUIRE(agent.model()->count == 4);
  CHECK(agent.model()->order_errors == 0);
  CHECK(agent.model()->log.back().terminal);
  CHECK(agent.stats().at("experiences_learned") == 4.0);
  CHECK(agent.stats().at("model_versions") == 1.0);
  agent.inspect_planner([&](const SerialPlanner& p) {
    CHECK(p.observed == 4);
    CHECK(p.steps == 0);
    CHECK(p.model == agent.model());
    CHECK(p.seen_counts == std::vector<std::uint64_t>{0, 4});
  });
  agent.first_action(st(0.0));
  CHECK(agent.running());
}

TEST_CASE("ThreadedRTMBA: every experience reaches the model once and in order",
          "[threaded][agent]") {
  FakeModel model;
  model.keep_log = true;
  ThreadedRTMBA<FakeModel, SerialPlanner> agent(model, SerialPlanner{}, config());
  agent.seed(seeds(2));
  std::uint64_t reward = 2;
  const std::uint64_t appended = rtmba::test::drive(agent, 500, 50, &reward);
  REQUIRE(agent.wait_learned(kWait));
  const auto learned = agent.model();
  CHECK(learned->count == appended + 2);
  CHECK(learned->order_errors == 0);
  // The experiences are <prev, a, r, s>; the terminal one repeats the previous state.
  const Experience& e = learned->log[3];
  CHECK(e.state[0] == 1.0);
  CHECK(e.next[0] == 2.0);
  CHECK_FALSE(e.terminal);
  CHECK(e.action == static_cast<int>(1.0) % 3);
  const Experience& t = learned->log[2 + 49];
  CHECK(t.terminal);
  CHECK(t.next[0] == t.state[0]);
  const auto stats = agent.stats();
  CHECK(stats.at("act_calls") == 500.0);
  CHECK(stats.at("background_errors") == 0.0);
  CHECK(stats.at("planner_threads") == 1.0);
  CHECK(stats.at("model.experiences") == static_cast<double>(appended + 2));
}

TEST_CASE("ThreadedRTMBA: the published snapshot is what the planner sees next",
          "[threaded][agent]") {
  ThreadedRTMBA<FakeModel, SerialPlanner> agent(FakeModel{}, SerialPlanner{}, config());
  std::uint64_t reward = 0;
  for (int round = 0; round < 20; ++round) {
    rtmba::test::drive(agent, 10, 10, &reward);
    REQUIRE(agent.wait_learned(kWait));
    agent.inspect_planner([&](const SerialPlanner& p) {
      CHECK(p.model == agent.model());
      CHECK(p.observed == reward);
      CHECK(p.observe_order_errors == 0);
      CHECK(p.seen_counts.back() == reward);
      for (std::size_t i = 1; i < p.seen_counts.size(); ++i) {
        CHECK(p.seen_counts[i] > p.seen_counts[i - 1]);
      }
    });
  }
  CHECK(agent.stats().at("model_versions") ==
        Approx(agent.inspect_planner(
            [](const SerialPlanner& p) { return static_cast<double>(p.seen_counts.size() - 1); })));
}

TEST_CASE("ThreadedRTMBA: experiences appended while stopped are learned after start",
          "[threaded][agent]") {
  ThreadedRTMBA<FakeModel, SerialPlanner> agent(FakeModel{}, SerialPlanner{}, config());
  std::uint64_t reward = 0;
  rtmba::test::drive(agent, 30, 10, &reward);
  REQUIRE(agent.wait_learned(kWait));
  agent.first_action(st(100.0));
  agent.stop();
  CHECK_FALSE(agent.running());
  // An episode continued after stop(): next_action and last_action queue, never restart.
  for (int i = 0; i < 5; ++i) {
    agent.next_action(static_cast<double>(reward++), st(101.0 + i));
  }
  agent.last_action(static_cast<double>(reward++));
  CHECK_FALSE(agent.running());
  CHECK(agent.model()->count == 30);
  CHECK_FALSE(agent.wait_learned(std::chrono::milliseconds(20)));  // nothing can learn them
  agent.start();
  REQUIRE(agent.wait_learned(kWait));
  CHECK(agent.model()->count == 36);
  CHECK(agent.model()->order_errors == 0);
}

TEST_CASE("ThreadedRTMBA: first_action after stop() restarts the threads, which learn the queue",
          "[threaded][agent]") {
  ThreadedRTMBA<FakeModel, SerialPlanner> agent(FakeModel{}, SerialPlanner{}, config());
  std::uint64_t reward = 0;
  rtmba::test::drive(agent, 30, 10, &reward);
  REQUIRE(agent.wait_learned(kWait));
  for (int cycle = 0; cycle < 3; ++cycle) {
    agent.first_action(st(200.0 + cycle));
    agent.next_action(static_cast<double>(reward++), st(300.0 + cycle));
    agent.stop();
    CHECK_FALSE(agent.running());
    agent.last_action(static_cast<double>(reward++));  // queued while stopped
    // A refused first_action starts nothing.
    CHECK_THROWS_AS(agent.first_action(State()), std::invalid_argument);
    CHECK_FALSE(agent.running());
    agent.first_action(st(400.0 + cycle));  // restarts
    CHECK(agent.running());
    agent.last_action(static_cast<double>(reward++));
    REQUIRE(agent.wait_learned(kWait));
    CHECK(agent.model()->count == static_cast<std::uint64_t>(30 + 3 * (cycle + 1)));
  }
  CHECK(agent.model()->order_errors == 0);
  CHECK(agent.stats().at("background_errors") == 0.0);
}

TEST_CASE("ThreadedRTMBA: planning threads wait for the first state and then plan",
          "[threaded][agent]") {
  SerialPlanner planner;
  auto signal = planner.signal;
  ThreadedRTMBA<FakeModel, SerialPlanner> agent(FakeModel{}, planner, config(2));
  agent.start();
  CHECK(agent.stats().at("plan_steps") == 0.0);
  agent.first_action(st(1.0));
  REQUIRE(signal->wait_steps(100));
  // The planner signals inside plan_step, the agent counts the step after it returns.
  CHECK(rtmba::test::wait_stat(agent, "plan_steps", 100.0));
  agent.stop();
  agent.inspect_planner([](const SerialPlanner& p) {
    // A planning thread that ran before the first state would plan from an empty state.
    CHECK(p.steps_without_state == 0);
    CHECK(p.steps_without_model == 0);
    CHECK(*p.max_inside == 1);  // no kParallelPlanSteps: the two threads take turns
  });
}

TEST_CASE("ThreadedRTMBA: UCT takes its root tries from each new state the agent plans from",
          "[threaded][agent]") {
  // As uct_test's two-armed case: greedy UCB1 (constant 0) from values of 2 above both rewards
  // tries arm 1 (reward 0.5) once and then only arm 0 (reward 1), unless root_tries turns
  // re-try it: 3 per new root, and none from the same root. The agent tells UCT nothing; UCT
  // notices the new root from the states its plan steps are given.
  rtmba::UCTConfig cfg = rtmba::test::uct_config();
  cfg.ucb_constant = 0.0;
  cfg.q_init_lo = 2.0;
  cfg.q_init_hi = 2.0;
  cfg.root_tries = 3;
  using TwoArm = rtmba::test::TwoArmModel;
  ThreadedConfig tc = config();
  tc.num_actions = 2;
  ThreadedRTMBA<TwoArm, rtmba::UCT<TwoArm>> agent(TwoArm{1.0, 0.5},
                                                  rtmba::test::uct_for(TwoArm{1.0, 0.5}, cfg), tc);
  const auto arm1 = [&] {
    return agent.inspect_planner(
        [](const rtmba::UCT<TwoArm>& p) { return p.action_visits(st(0.5), 1); });
  };
  // One planning thread, states of the only cell: N(s, 1) starts at 1 and gains 3 per root.
  agent.first_action(st(0.5));
  REQUIRE(rtmba::test::wait_stat(agent, "plan_steps", 20.0));
  CHECK(arm1() == 4);
  agent.next_action(0.0, st(0.25));
  REQUIRE(rtmba::test::wait_until([&] { return arm1() == 7; }));
  const double steps = agent.stats().at("plan_steps");
  REQUIRE(rtmba::test::wait_stat(agent, "plan_steps", steps + 20.0));
  CHECK(arm1() == 7);  // no turn from the same root
  agent.next_action(0.0, st(0.5));
  REQUIRE(rtmba::test::wait_until([&] { return arm1() == 10; }));
  agent.stop();
  CHECK(arm1() == 10);
}

TEST_CASE("ThreadedRTMBA: act does not wait for a slow model update", "[threaded][agent]") {
  FakeModel model;
  auto probe = model.probe;
  probe->close_gate();  // the first update lasts until the test releases it
  ThreadedRTMBA<FakeModel, ParallelPlanner> agent(model, ParallelPlanner{}, config());
  agent.first_action(st(0.0));
  agent.next_action(0.0, st(1.0));
  REQUIRE(probe->wait_held());
  double worst = 0.0;
  for (int i = 2; i < 200; ++i) {
    const auto t0 = Clock::now();
    agent.next_action(static_cast<double>(i - 1), st(i));
    worst = std::max(worst, ms_since(t0));
  }
  CHECK(worst < kPromptMs);  // the update is still running: act did not wait for it
  CHECK(agent.stats().at("experiences_learned") == 0.0);
  probe->release();
  REQUIRE(agent.wait_learned(kWait));
  CHECK(agent.stats().at("experiences_learned") == 199.0);
  CHECK(agent.model()->order_errors == 0);
}

TEST_CASE("ThreadedRTMBA: stop returns promptly during a model update and start resumes in order",
          "[threaded][agent]") {
  FakeModel model;
  auto probe = model.probe;
  probe->close_gate();  // the update lasts until the test releases it
  ThreadedRTMBA<FakeModel, SerialPlanner> agent(model, SerialPlanner{}, config());
  std::uint64_t reward = 0;
  rtmba::test::drive(agent, 5, 5, &reward);
  REQUIRE(probe->wait_held());
  const auto t0 = Clock::now();
  agent.stop();
  CHECK(ms_since(t0) < kPromptMs);
  CHECK_FALSE(agent.running());
  probe->release();
  rtmba::test::drive(agent, 5, 5, &reward);
  agent.start();  // the new model thread waits for the detached update, then learns the rest
  REQUIRE(agent.wait_learned(kWait));
  CHECK(agent.model()->count == 10);
  CHECK(agent.model()->order_errors == 0);
  CHECK(agent.stats().at("experiences_learned") == 10.0);
}

TEST_CASE("ThreadedRTMBA: the destructor returns promptly during a model update",
          "[threaded][agent]") {
  std::future<void> released;
  std::shared_ptr<rtmba::test::Probe> probe;
  std::unique_ptr<ThreadedRTMBA<FakeModel, SerialPlanner>> agent;
  {
    FakeModel model;
    probe = model.probe;
    released = rtmba::test::released_signal(model);
    probe->close_gate();  // the update lasts until the test releases it
    agent = std::make_unique<ThreadedRTMBA<FakeModel, SerialPlanner>>(std::move(model),
                                                                      SerialPlanner{}, config());
  }
  std::uint64_t reward = 0;
  rtmba::test::drive(*agent, 5, 5, &reward);
  REQUIRE(probe->wait_held());
  const auto t0 = Clock::now();
  agent.reset();
  CHECK(ms_since(t0) < kPromptMs);
  // The update is still running, so the shared state and its models are still alive.
  CHECK(released.wait_for(std::chrono::seconds(0)) == std::future_status::timeout);
  // Released, the detached update finishes on its own and frees the shared state: the last copy
  // of the model (in the shared state, in every snapshot) is destroyed.
  probe->release();
  REQUIRE(released.wait_for(kWait) == std::future_status::ready);
}

TEST_CASE("ThreadedRTMBA: stop and the destructor return promptly during a slow plan_step",
          "[threaded][agent]") {
  FakeModel model;
  std::future<void> released = rtmba::test::released_signal(model);
  SerialPlanner planner;
  auto gate = std::make_shared<rtmba::test::Probe>();
  planner.step_gate = gate;
  const auto signal = planner.signal;
  auto agent = std::make_unique<ThreadedRTMBA<FakeModel, SerialPlanner>>(
      std::move(model), std::move(planner), config());
  agent->first_action(st(0.5));
  gate->close_gate();          // the next plan step cannot finish until the test releases it
  REQUIRE(gate->wait_held());  // a planning thread is inside plan_step
  const auto t0 = Clock::now();
  agent->stop();  // the planning thread cannot leave its step: it is detached
  CHECK(ms_since(t0) < kPromptMs);
  CHECK_FALSE(agent->running());
  gate->release();  // the detached thread finishes its step alone and leaves
  std::uint64_t before = 0;
  {
    std::lock_guard lk(signal->mu);
    before = signal->steps;
  }
  agent->start();
  REQUIRE(signal->wait_steps(before + 5, kWait));  // planning resumes after the restart

  gate->close_gate();
  REQUIRE(gate->wait_held());
  const auto t1 = Clock::now();
  agent.reset();  // the destructor, with a plan step in progress
  CHECK(ms_since(t1) < kPromptMs);
  // The step still runs, so the shared state (and the model it co-owns) is still alive...
  CHECK(released.wait_for(std::chrono::seconds(0)) == std::future_status::timeout);
  gate->release();
  // ...and once the step ends the detached thread frees it: the last model copy is destroyed.
  REQUIRE(released.wait_for(kWait) == std::future_status::ready);
}

TEST_CASE("ThreadedRTMBA: bad states and rewards are refused with the value and the limit",
          "[threaded][agent]") {
  ThreadedRTMBA<FakeModel, SerialPlanner> agent(FakeModel{}, SerialPlanner{}, config());
  State two(2);
  two << 1.0, 2.0;
  CHECK_THROWS_WITH(agent.first_action(two), Catch::Contains("2 features, expected 1"));
  CHECK_FALSE(agent.running());
  CHECK_THROWS_AS(agent.next_action(0.0, st(0.0)), std::logic_error);
  agent.first_action(st(0.0));
  CHECK_THROWS_WITH(agent.next_action(0.0, st(std::nan(""))), Catch::Contains("feature 0 is nan"));
  CHECK_THROWS_WITH(agent.next_action(std::numeric_limits<double>::infinity(), st(1.0)),
                    Catch::Contains("reward is inf"));
  CHECK(agent.stats().at("act_calls") == 1.0);
  agent.last_action(0.0);
  CHECK_THROWS_AS(agent.last_action(0.0), std::logic_error);
  REQUIRE(agent.wait_learned(kWait));
  CHECK(agent.model()->count == 1);
  ThreadedConfig bad = config();
  bad.planner_threads = 0;
  CHECK_THROWS_WITH((ThreadedRTMBA<FakeModel, SerialPlanner>(FakeModel{}, SerialPlanner{}, bad)),
                    Catch::Contains("planner_threads is 0"));
}

TEST_CASE("ThreadedRTMBA: a throwing plan_step is reported and retried once per new state",
          "[threaded][agent]") {
  SerialPlanner planner;
  planner.throw_in_plan_step = true;
  std::atomic<int> callbacks{0};
  ThreadedConfig c = config(2);
  c.on_error = [&](const std::string& /*message*/) { callbacks.fetch_add(1); };
  ThreadedRTMBA<FakeModel, SerialPlanner> agent(FakeModel{}, planner, c);
  std::uint64_t reward = 0;
  for (int i = 0; i < 20; ++i) {
    rtmba::test::drive(agent, 5, 5, &reward);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  // Learning goes on although the planning threads, which relay wake-ups, keep failing.
  REQUIRE(agent.wait_learned(kWait));
  CHECK(agent.model()->count == reward);
  CHECK(rtmba::test::wait_stat(agent, "background_errors", 1.0));  // the planners ran
  agent.stop();
  // A planning thread that stop() left behind may be between its attempt and its report: wait
  // (at most kWait) until the attempts, the reports and the callbacks agree.
  const auto planner_attempts = [&] {
    return agent.inspect_planner([](const SerialPlanner& p) { return p.attempts; });
  };
  rtmba::test::wait_until([&] {
    const auto a = planner_attempts();
    return agent.health().background_errors == a && callbacks.load() == static_cast<int>(a);
  });
  const auto attempts = planner_attempts();
  CHECK(attempts >= 1);
  CHECK(attempts <= 2 * 100);  // at most one attempt per thread per published state: no spin
  CHECK(agent.health().background_errors == attempts);
  CHECK(callbacks.load() == static_cast<int>(attempts));
  CHECK(agent.health().last_error == "plan_step: SerialPlanner: plan_step fails");
  CHECK(agent.stats().at("plan_steps") == 0.0);
  CHECK(agent.stats().at("act_calls") == 100.0);
}

namespace {

// A serial planner whose plan steps each take a token first: the test hands them out, so it
// decides how many plan steps can finish, and a planning thread waits inside a step until then.
struct TurnstilePlanner : SerialPlanner {
  std::shared_ptr<std::counting_semaphore<>> tokens =
      std::make_shared<std::counting_semaphore<>>(0);
  std::shared_ptr<std::atomic<int>> entered = std::make_shared<std::atomic<int>>(0);

  void plan_step(const State& from, rtmba::Rng& rng) {
    entered->fetch_add(1);
    tokens->acquire();
    SerialPlanner::plan_step(from, rng);
  }
};

static_assert(rtmba::PlannerFor<TurnstilePlanner, FakeModel>);
static_assert(!rtmba::kConcurrentPlanner<TurnstilePlanner>);

}  // namespace

TEST_CASE(
    "ThreadedRTMBA: with a serial planner act called during a plan step waits for that step "
    "and not the next",
    "[threaded][agent]") {
  TurnstilePlanner planner;
  const auto tokens = planner.tokens;
  const auto entered = planner.entered;
  const auto signal = planner.signal;
  ThreadedRTMBA<FakeModel, TurnstilePlanner> agent(FakeModel{}, planner, config(1));
  agent.first_action(st(0.0));
  // The planning thread is inside its first plan step and cannot finish it: no token yet.
  const auto until = Clock::now() + kWait;
  while (entered->load() < 1 && Clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  REQUIRE(entered->load() == 1);
  rtmba::test::Announced act;
  std::thread actor([&] {
    act.announce();
    agent.next_action(0.0, st(1.0));
    act.past.store(true);
  });
  // The serial planner's policy is busy in that step: act waits for it (it sleeps, and has not
  // returned).
  const bool returned_during_the_step = act.wait_past_or_blocked();
  CHECK_FALSE(returned_during_the_step);
  // One token: that step finishes, and no later one can. act must get in before the planning
  // thread's next step (which then waits inside for a token), so it returns with one step done.
  tokens->release(1);
  const bool returned = signal->wait_steps(1, kWait) && [&] {
    const auto deadline = Clock::now() + kWait;
    while (!act.past.load() && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return act.past.load();
  }();
  CHECK(returned);           // with one token given: act did not wait for a second plan step
  tokens->release(1000000);  // the rest of the test plans freely
  actor.join();
  agent.stop();
}
