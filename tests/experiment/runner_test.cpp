// SPDX-License-Identifier: MIT
#include <chrono>
#include <cstdint>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/experiment/runner.hpp>

#include "experiment/chain_env.hpp"
#include "experiment/fake_time.hpp"
#include "support/support.hpp"

// Checks both the exception's type and its message (Catch2 v2 has no single macro for that).
using namespace rtmba;
using rtmba::test::ChainEnv;

namespace {

// An agent that always goes right (or always left) and logs the protocol calls.
struct ScriptedAgent {
  Action action = 1;
  std::vector<std::string> calls;
  int seeds = 0;

  void seed(std::span<const Experience> s) {
    seeds += static_cast<int>(s.size());
    calls.push_back("seed");
  }

  Action first_action(const State& s) {
    calls.push_back("first " + std::to_string(static_cast<int>(s[0])));
    return action;
  }

  Action next_action(double r, const State& s) {
    calls.push_back("next " + std::to_string(static_cast<int>(r)) + " " +
                    std::to_string(static_cast<int>(s[0])));
    return action;
  }

  void last_action(double r) { calls.push_back("last " + std::to_string(static_cast<int>(r))); }

  Stats stats() const { return {{"calls", static_cast<double>(calls.size())}}; }
};

static_assert(Agent<ScriptedAgent>);

struct RecordingObserver {
  std::vector<StepRecord> steps;
  std::vector<EpisodeRecord> episodes;
  std::vector<int> starts;

  void on_episode_start(int /*trial*/, int episode) { starts.push_back(episode); }

  void on_step(const StepRecord& r) { steps.push_back(r); }

  void on_episode_end(const EpisodeRecord& r) { episodes.push_back(r); }
};

struct EndOnlyObserver {
  int ends = 0;

  void on_episode_end(const EpisodeRecord& /*r*/) { ++ends; }
};

struct CountingClock {
  int* starts;
  int* ticks;

  void start_episode() { ++*starts; }

  void tick() { ++*ticks; }
};

static_assert(ClockPolicy<CountingClock>);

// An observer that reports through pointers, so a temporary of it can be checked afterwards.
struct CountingObserverRef {
  int* steps;
  int* ends;

  void on_step(const StepRecord& /*r*/) { ++*steps; }

  void on_episode_end(const EpisodeRecord& /*r*/) { ++*ends; }
};

// Always goes right; each decision "takes" the next of `delays` on a fake clock (0 once they run
// out), so a FixedRate over that clock misses exactly the deadlines the test chooses.
struct SlowAgent {
  std::chrono::steady_clock::duration* now;
  std::vector<std::chrono::milliseconds> delays;
  std::size_t decisions = 0;

  void seed(std::span<const Experience> /*s*/) {}

  Action decide() {
    if (decisions < delays.size()) {
      *now += delays[decisions];
    }
    ++decisions;
    return 1;
  }

  Action first_action(const State& /*s*/) { return decide(); }

  Action next_action(double /*r*/, const State& /*s*/) { return decide(); }

  void last_action(double /*r*/) {}

  Stats stats() const { return {}; }
};

static_assert(Agent<SlowAgent>);

// A ChainEnv whose every sensation() takes at least `sense` of wall time (a slow sensor).
class SlowSensorEnv : public ChainEnv {
 public:
  SlowSensorEnv(int length, int max_steps, std::chrono::milliseconds sense)
      : ChainEnv(length, max_steps), sense_(sense) {}

  [[nodiscard]] State sensation() const {
    std::this_thread::sleep_for(sense_);
    return ChainEnv::sensation();
  }

 private:
  std::chrono::milliseconds sense_;
};

static_assert(Environment<SlowSensorEnv>);

}  // namespace

TEST_CASE("run_episodes: a terminal episode ends with last_action as the reference loop",
          "[experiment][runner]") {
  ChainEnv env(4, 10);
  ScriptedAgent agent;
  RecordingObserver obs;
  const auto records = run_episodes(env, agent, RunnerConfig{2, 3, std::nullopt, true}, obs);
  const std::vector<std::string> episode{"first 0", "next -1 1", "next -1 2", "last 0"};
  std::vector<std::string> expected{"seed"};
  expected.insert(expected.end(), episode.begin(), episode.end());
  expected.insert(expected.end(), episode.begin(), episode.end());
  CHECK(agent.calls == expected);
  CHECK(agent.seeds == 1);
  REQUIRE(records.size() == 2);
  CHECK(records[0].trial == 3);
  CHECK(records[1].episode == 1);
  CHECK(records[0].steps == 3);
  CHECK(records[0].episode_return == -2.0);
  CHECK(records[0].terminal);
  // The episode's wall time includes each timed act call.
  CHECK(records[0].act_latency.max > 0.0);
  CHECK(records[0].act_latency.max <= records[0].wall_seconds);
  CHECK(records[0].agent_stats.at("calls") == 5.0);  // seed + 4 calls of episode 0
  CHECK(obs.starts == std::vector<int>{0, 1});
  REQUIRE(obs.steps.size() == 6);
  CHECK(obs.steps[2].step == 2);
  CHECK(obs.steps[2].state[0] == 2.0);
  CHECK(obs.steps[2].action == 1);
  CHECK(obs.steps[2].next_state[0] == 3.0);
  CHECK(obs.steps[2].reward == 0.0);
  CHECK(obs.steps[2].terminal);
  CHECK_FALSE(obs.steps[1].terminal);
  CHECK(obs.steps[3].episode == 1);
  CHECK(obs.steps[3].trial == 3);
  REQUIRE(obs.episodes.size() == 2);
  CHECK(obs.episodes[1].episode_return == -2.0);
  CHECK(env.resets() == 3);  // once by seed_experiences, once per episode
}

TEST_CASE("run_episodes: an episode at the step cap ends with a discarded next_action",
          "[experiment][runner]") {
  ChainEnv env(4, 3);
  ScriptedAgent agent{0, {}, 0};  // always left: never reaches the goal
  EndOnlyObserver obs;
  int starts = 0;
  int ticks = 0;
  const auto records = run_episodes(env, agent, RunnerConfig{1, 0, std::nullopt, false}, obs,
                                    CountingClock{&starts, &ticks});
  CHECK(agent.calls == std::vector<std::string>{"first 0", "next -1 0", "next -1 0", "next -1 0"});
  REQUIRE(records.size() == 1);
  CHECK(records[0].steps == 3);
  CHECK_FALSE(records[0].terminal);
  CHECK(records[0].episode_return == -3.0);
  CHECK(obs.ends == 1);
  CHECK(starts == 1);
  CHECK(ticks == 3);
  // A cap from the config overrides the environment's.
  ScriptedAgent again{0, {}, 0};
  const auto capped = run_episodes(env, again, RunnerConfig{1, 0, 2, false});
  CHECK(capped[0].steps == 2);
}

TEST_CASE("run_episodes: a stop ends the episode after its current step, with no final call",
          "[experiment][runner]") {
  // A stop requested during step 2 of episode 0 (of 3): the episode ends after that step,
  // recorded as stopped, with no discarded next_action (a sequential agent would plan once more),
  // and no other episode starts.
  ChainEnv env(4, 50);
  ScriptedAgent agent{0, {}, 0};  // always left: never terminal
  std::stop_source stop;

  struct StopAtStep {
    std::stop_source* stop;
    std::vector<EpisodeRecord>* ends;

    void on_step(const StepRecord& r) const {
      if (r.step == 1) {
        stop->request_stop();
      }
    }

    void on_episode_end(const EpisodeRecord& r) const { ends->push_back(r); }
  };

  std::vector<EpisodeRecord> ends;
  RunnerConfig cfg{3, 0, std::nullopt, false};
  cfg.stop = stop.get_token();
  const auto records = run_episodes(env, agent, cfg, StopAtStep{&stop, &ends});
  CHECK(agent.calls == std::vector<std::string>{"first 0", "next -1 0"});
  REQUIRE(records.size() == 1);
  CHECK(records[0].steps == 2);
  CHECK(records[0].stopped);
  CHECK_FALSE(records[0].terminal);
  REQUIRE(ends.size() == 1);  // the partial episode still reaches the observer
  CHECK(ends[0].stopped);
  // A stop requested before the run starts runs no episode.
  ScriptedAgent idle{0, {}, 0};
  CHECK(run_episodes(env, idle, cfg).empty());
  CHECK(idle.calls.empty());
}

TEST_CASE("run_episodes: refuses a negative episode count or a step cap below 1",
          "[experiment][runner]") {
  ChainEnv env;
  ScriptedAgent agent;
  CHECK_THROWS_TYPE_WITH(run_episodes(env, agent, RunnerConfig{-1, 0, std::nullopt, true}),
                         std::invalid_argument, Catch::Matchers::Contains("episodes is -1"));
  CHECK_THROWS_TYPE_WITH(run_episodes(env, agent, RunnerConfig{1, 0, 0, true}),
                         std::invalid_argument, Catch::Matchers::Contains("max_steps is 0"));
  CHECK(agent.calls.empty());
}

TEST_CASE("summarize_returns: mean, min and max", "[experiment][results]") {
  std::vector<EpisodeRecord> rs(3);
  rs[0].episode_return = -10;
  rs[1].episode_return = -4;
  rs[2].episode_return = -1;
  const ReturnSummary s = summarize_returns(rs);
  CHECK(s.episodes == 3);
  CHECK(s.mean == -5.0);
  CHECK(s.min == -10.0);
  CHECK(s.max == -1.0);
  CHECK(summarize_returns({}).episodes == 0);
}

TEST_CASE("run_episodes: takes a temporary observer and calls its hooks", "[experiment][runner]") {
  ChainEnv env(4, 10);
  ScriptedAgent agent;
  int steps = 0;
  int ends = 0;
  const auto records = run_episodes(env, agent, RunnerConfig{2, 0, std::nullopt, true},
                                    CountingObserverRef{&steps, &ends});
  REQUIRE(records.size() == 2);
  CHECK(steps == 6);  // 3 steps per episode
  CHECK(ends == 2);
  // The no-op observer and clock as temporaries.
  const auto quiet =
      run_episodes(env, agent, RunnerConfig{1, 0, std::nullopt, false}, NoObserver{}, Lockstep{});
  CHECK(quiet.size() == 1);
  CHECK(quiet[0].clock_overruns == 0);
}

TEST_CASE("run_episodes: records each episode's clock overruns, and the clock is readable after",
          "[experiment][runner]") {
  using namespace std::chrono_literals;
  std::chrono::steady_clock::duration now{};
  int sleeps = 0;
  // 3 decisions per episode at 10 Hz (100 ms): episode 0 is late once, episode 1 on every step,
  // episode 2 never (each late decision takes 150 ms).
  const std::vector<std::chrono::milliseconds> delays{0ms,   150ms, 0ms, 150ms, 150ms,
                                                      150ms, 0ms,   0ms, 0ms};
  ChainEnv env(4, 10);
  SlowAgent agent{&now, delays};
  BasicFixedRate<test::FakeTime> clock(10.0, test::FakeTime{&now, &sleeps});
  const auto records =
      run_episodes(env, agent, RunnerConfig{3, 0, std::nullopt, false}, NoObserver{}, clock);
  REQUIRE(records.size() == 3);
  CHECK(records[0].clock_overruns == 1);
  CHECK(records[1].clock_overruns == 3);
  CHECK(records[2].clock_overruns == 0);
  CHECK(clock.overruns() == 4);  // the caller's clock, used in place
  CHECK(sleeps == 5);            // every tick that was on time slept to its deadline
  CHECK(agent.decisions == 9);

  // A temporary clock still works, and its overruns still reach the records.
  ChainEnv env2(4, 10);
  SlowAgent late{&now, {150ms, 150ms, 150ms}};
  const auto again =
      run_episodes(env2, late, RunnerConfig{1, 0, std::nullopt, false}, NoObserver{},
                   BasicFixedRate<test::FakeTime>(10.0, test::FakeTime{&now, &sleeps}));
  REQUIRE(again.size() == 1);
  CHECK(again[0].clock_overruns == 3);
}

TEST_CASE("run_episodes: the act latency is the agent's call alone, not the sensation",
          "[experiment][runner]") {
  // Every sensation sleeps 100 ms and the agent answers at once, so each timed call is far
  // shorter than the sensor; the median of the 3 calls is checked, so one call preempted for
  // 50 ms cannot decide.
  using namespace std::chrono_literals;
  SlowSensorEnv env(4, 10, 100ms);
  ScriptedAgent agent;
  const auto records = run_episodes(env, agent, RunnerConfig{1, 0, std::nullopt, false});
  REQUIRE(records.size() == 1);
  REQUIRE(records[0].act_latency.count == 3);  // first_action + 2 next_action
  CHECK(records[0].act_latency.p50 < 0.05);
  // The sensor's time is the world's: it is part of the episode's wall time.
  CHECK(records[0].wall_seconds >= 0.3);
}
