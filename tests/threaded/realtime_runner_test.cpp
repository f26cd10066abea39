// SPDX-License-Identifier: MIT
// The RealTime clock policy of run_episodes(): the world ticks whether or not the agent has
// answered. Agents that "take" a known time do so on a virtual time source (virtual_time.hpp), so
// which ticks they miss is exact; the real clock is used only where the claim is about it (the
// threaded agent on the real clock is in tests/realtime/, which runs alone).
#include <chrono>
#include <optional>
#include <stdexcept>
#include <stop_token>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/car_velocity.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/experiment/runner.hpp>

#include "experiment/chain_env.hpp"
#include "experiment/virtual_time.hpp"
#include "support/support.hpp"

using namespace rtmba;
using namespace std::chrono_literals;
using rtmba::test::ChainEnv;
using rtmba::test::VirtualTime;

namespace {

using VirtualRealTime = BasicRealTime<VirtualTime>;

// Goes right after thinking `think` of virtual time per call; logs each call with its virtual
// time in milliseconds.
struct ThinkingAgent {
  VirtualTime time;
  VirtualTime::Clock::duration think;
  std::vector<std::string> calls;

  void seed(std::span<const Experience> /*s*/) {}

  [[nodiscard]] long at_ms() const {
    return static_cast<long>(
        std::chrono::duration_cast<std::chrono::milliseconds>(time.now().time_since_epoch())
            .count());
  }

  Action first_action(const State& s) {
    calls.push_back("first " + std::to_string(static_cast<int>(s[0])) + " @" +
                    std::to_string(at_ms()));
    time.work(think);
    return 1;
  }

  Action next_action(double r, const State& s) {
    calls.push_back("next " + std::to_string(static_cast<int>(r)) + " " +
                    std::to_string(static_cast<int>(s[0])) + " @" + std::to_string(at_ms()));
    time.work(think);
    return 1;
  }

  void last_action(double r) {
    calls.push_back("last " + std::to_string(static_cast<int>(r)) + " @" + std::to_string(at_ms()));
  }

  Stats stats() const { return {}; }
};

static_assert(Agent<ThinkingAgent>);
static_assert(!answers_at_once_v<ThinkingAgent>);

struct StepLog {
  std::vector<StepRecord> steps;

  void on_step(const StepRecord& r) { steps.push_back(r); }
};

// A chain whose actuators hold nothing: an unanswered tick goes left (0), the first ones right.
struct HoldingChain : ChainEnv {
  using ChainEnv::ChainEnv;

  [[nodiscard]] static Action held_action(Action /*last*/) { return 0; }

  [[nodiscard]] static Action idle_action() { return 1; }
};

struct ThrowingAgent {
  void seed(std::span<const Experience> /*s*/) {}

  Action first_action(const State& /*s*/) { return 1; }

  Action next_action(double /*r*/, const State& /*s*/) {
    throw std::runtime_error("agent failed on its thread");
  }

  void last_action(double /*r*/) {}

  Stats stats() const { return {}; }
};

}  // namespace

TEST_CASE("RealTime: an agent taking 120 ms at 20 Hz misses exactly two ticks per decision",
          "[threaded][realtime]") {
  VirtualTime time;
  ChainEnv env(100, 12);  // never terminal within the 12-tick cap
  ThinkingAgent agent{time, 120ms, {}};
  StepLog log;
  const auto records = run_episodes(env, agent, RunnerConfig{1, 0, std::nullopt, false}, log,
                                    VirtualRealTime(20.0, 1.0, time));
  REQUIRE(records.size() == 1);
  const EpisodeRecord& r = records[0];
  // Ticks every 50 ms; asked at 0 the agent answers at 120, applied on the tick at 150; asked at
  // 150 it answers at 270, applied at 300; and so on: ticks 3, 6, 9 and 12 apply fresh answers.
  CHECK(r.steps == 12);
  CHECK(r.deadline_misses == 8);
  CHECK(r.held_steps == 8);
  CHECK(r.late_answers == 4);
  CHECK(r.max_lateness_seconds == Approx(0.070));
  CHECK(r.clock_overruns == 0);
  CHECK(r.episode_return == -12.0);  // every tick's reward, held or not
  CHECK_FALSE(r.terminal);
  REQUIRE(log.steps.size() == 12);
  std::vector<int> held;
  std::vector<int> actions;
  std::vector<int> positions;
  for (const StepRecord& s : log.steps) {
    held.push_back(s.held ? 1 : 0);
    actions.push_back(s.action);
    positions.push_back(static_cast<int>(s.next_state[0]));
  }
  CHECK(held == std::vector<int>{1, 1, 0, 1, 1, 0, 1, 1, 0, 1, 1, 0});
  // Before the first answer the idle action (ChainEnv has none: action 0, left at the wall);
  // later unanswered ticks repeat the last action.
  CHECK(actions == std::vector<int>{0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1});
  CHECK(positions == std::vector<int>{0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10});
  // The agent learns what really happened: from the state it decided in to the tick its answer
  // took effect, with the rewards of every tick in between.
  CHECK(agent.calls == std::vector<std::string>{"first 0 @0", "next -3 1 @150", "next -3 4 @300",
                                                "next -3 7 @450", "next -3 10 @600"});
}

TEST_CASE("RealTime: an agent answering at once misses no tick and sees the lockstep trajectory",
          "[threaded][realtime]") {
  VirtualTime time;
  ChainEnv env(5, 50);
  ThinkingAgent agent{time, 0ms, {}};
  const auto records = run_episodes(env, agent, RunnerConfig{2, 0, std::nullopt, false},
                                    NoObserver{}, VirtualRealTime(20.0, 1.0, time));
  REQUIRE(records.size() == 2);
  for (const EpisodeRecord& r : records) {
    CHECK(r.steps == 4);
    CHECK(r.terminal);
    CHECK(r.deadline_misses == 0);
    CHECK(r.held_steps == 0);
    CHECK(r.late_answers == 0);
    CHECK(r.max_lateness_seconds == 0.0);
  }
  // The calls of the lockstep runner, one tick (50 ms) apart; the world waits for the episode's
  // last call at the next tick boundary, so the second episode starts on it.
  CHECK(agent.calls == std::vector<std::string>{"first 0 @0", "next -1 1 @50", "next -1 2 @100",
                                                "next -1 3 @150", "last 0 @200", "first 0 @250",
                                                "next -1 1 @300", "next -1 2 @350",
                                                "next -1 3 @400", "last 0 @450"});
}

TEST_CASE("RealTime: an episode ending during a call waits for it and ends with last_action",
          "[threaded][realtime]") {
  VirtualTime time;
  HoldingChain env(4, 50);  // terminal at cell 3
  ThinkingAgent agent{time, 120ms, {}};
  StepLog log;
  const auto records = run_episodes(env, agent, RunnerConfig{1, 0, std::nullopt, false}, log,
                                    VirtualRealTime(20.0, 1.0, time));
  REQUIRE(records.size() == 1);
  // Idle action right (50 -> 1, 100 -> 2), the answer at 150 (-> 3, terminal): the episode ends
  // with no call in progress.
  CHECK(records[0].steps == 3);
  CHECK(records[0].terminal);
  CHECK(records[0].deadline_misses == 2);
  CHECK(agent.calls == std::vector<std::string>{"first 0 @0", "last -2 @150"});

  // A world that ends the episode while the agent still thinks (idle right twice: cell 2 is
  // terminal on the second tick) waits for the call, discards its answer, then last_action gets
  // the rewards of both ticks.
  HoldingChain far(3, 7);
  ThinkingAgent slow{time, 120ms, {}};
  const auto capped = run_episodes(far, slow, RunnerConfig{1, 0, std::nullopt, false}, log,
                                   VirtualRealTime(20.0, 1.0, time));
  REQUIRE(capped.size() == 1);
  CHECK(capped[0].steps == 2);
  CHECK(capped[0].terminal);
  CHECK(capped[0].deadline_misses == 2);
  CHECK(capped[0].late_answers == 1);  // the call in progress was waited for (answer at +120)
  REQUIRE(slow.calls.size() == 2);
  CHECK(slow.calls[1].rfind("last -1 @", 0) == 0);
}

TEST_CASE("RealTime: the agent thread's exception reaches the caller", "[threaded][realtime]") {
  ChainEnv env(100, 50);
  ThrowingAgent agent;
  CHECK_THROWS_TYPE_WITH(run_episodes(env, agent, RunnerConfig{1, 0, std::nullopt, false},
                                      NoObserver{}, RealTime(1000.0)),
                         std::runtime_error, Catch::Matchers::Contains("agent failed"));
}

TEST_CASE("RealTime: a stop request ends the episode after its step and starts no other",
          "[threaded][realtime]") {
  VirtualTime time;
  ChainEnv env(100, kNoStepCap);
  ThinkingAgent agent{time, 0ms, {}};
  std::stop_source stop;

  struct StopAt {
    std::stop_source* stop;
    int steps = 0;

    void on_step(const StepRecord& /*r*/) {
      if (++steps == 7) {
        stop->request_stop();
      }
    }
  };

  RunnerConfig cfg{3, 0, kNoStepCap, false};
  cfg.stop = stop.get_token();
  const auto records =
      run_episodes(env, agent, cfg, StopAt{&stop}, VirtualRealTime(20.0, 1.0, time));
  REQUIRE(records.size() == 1);
  CHECK(records[0].steps == 7);
  CHECK(records[0].stopped);
  CHECK_FALSE(records[0].terminal);
  CHECK(agent.calls.size() == 7);  // 7 decisions: a stop makes no final next_action

  // A stop requested before the run plays no episode and starts no background thread.
  struct StartingAgent : ThinkingAgent {
    int starts = 0;

    void start() { ++starts; }
  };

  StartingAgent idle{{time, 0ms, {}}};
  CHECK(run_episodes(env, idle, cfg, NoObserver{}, VirtualRealTime(20.0, 1.0, time)).empty());
  CHECK(idle.starts == 0);
  CHECK(idle.calls.empty());
  // Not stopped, an agent of the same kind is started once, before its first call.
  RunnerConfig once{1, 0, 3, false};
  StartingAgent runs{{time, 0ms, {}}};
  CHECK(run_episodes(env, runs, once, NoObserver{}, VirtualRealTime(20.0, 1.0, time)).size() == 1);
  CHECK(runs.starts == 1);
}

TEST_CASE("RealTime: refuses a rate or speedup out of range", "[threaded][realtime]") {
  CHECK_THROWS_TYPE_WITH(RealTime(0.0), std::invalid_argument,
                         Catch::Matchers::Contains("hz is 0"));
  CHECK_THROWS_TYPE_WITH(RealTime(20.0, 0.0), std::invalid_argument,
                         Catch::Matchers::Contains("speedup is 0"));
  CHECK_THROWS_TYPE_WITH(RealTime(20.0, 5000.0), std::invalid_argument,
                         Catch::Matchers::Contains("expected a value in [0.01, 1000]"));
  CHECK_THROWS_TYPE_WITH(RealTime(1000.0, 1000.0), std::invalid_argument,
                         Catch::Matchers::Contains("at speedup"));
  const RealTime car(20.0, 5.0);
  CHECK(car.period() == 10ms);  // the issue's example: a 20 Hz car at speedup 5
}

TEST_CASE("RealTime: the car holds its pedals and Mountain Car its motor on an unanswered tick",
          "[threaded][realtime]") {
  const CarVelocity car(CarVelocityConfig{});
  CHECK(held_action(car, CarVelocity::kThrottleUp) == CarVelocity::kNothing);
  CHECK(idle_action(car) == CarVelocity::kNothing);
  const MountainCar mcar(MountainCarConfig{});
  CHECK(held_action(mcar, 2) == 2);
  CHECK(idle_action(mcar) == 1);
}
