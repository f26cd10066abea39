// SPDX-License-Identifier: MIT
#include <memory>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/experiment/runner.hpp>
#include <rtmba/model/experience_memory.hpp>
#include <rtmba/model/no_model.hpp>
#include <rtmba/planner/dyna.hpp>
#include <rtmba/planner/q_learning.hpp>

#include "experiment/chain_env.hpp"
#include "support/support.hpp"

// Checks both the exception's type and its message (Catch2 v2 has no single macro for that).
using namespace rtmba;
using rtmba::test::ChainEnv;

namespace {

using Log = std::vector<std::string>;

// A model that logs its updates and reports "changed" only for positive rewards.
struct LoggingModel {
  explicit LoggingModel(std::shared_ptr<Log> l) : log(std::move(l)) {}

  std::shared_ptr<Log> log;
  int learned = 0;

  bool update(std::span<const Experience> batch) {
    bool changed = false;
    for (const Experience& e : batch) {
      log->push_back("update r=" + std::to_string(static_cast<int>(e.reward)) +
                     (e.terminal ? " terminal" : ""));
      changed = changed || e.reward > 0;
      ++learned;
    }
    return changed;
  }

  Prediction predict(const State&, Action) const { return {}; }

  Outcome sample(const State& s, Action, Rng&) const { return {s, 0.0, false}; }

  Stats stats() const { return {{"learned", learned}}; }
};

// A planner that logs every call and the size of each snapshot it is given.
struct LoggingPlanner {
  explicit LoggingPlanner(std::shared_ptr<Log> l) : log(std::move(l)) {}

  std::shared_ptr<Log> log;
  std::shared_ptr<const LoggingModel> snapshot;
  int snapshot_learned_at_set = 0;

  void set_model(std::shared_ptr<const LoggingModel> m) {
    snapshot = std::move(m);
    snapshot_learned_at_set = snapshot->learned;
    log->push_back("set_model " + std::to_string(snapshot->learned));
  }

  void plan_step(const State&, Rng&) {}

  PlanReport plan(const State& s, const Budget& b, Rng&) {
    log->push_back("plan " + std::to_string(static_cast<int>(s[0])));
    return PlanReport{b.iterations.value_or(3), false};
  }

  Action best_action(const State&) const { return 1; }

  Action select_action(const State& s, Rng&) const {
    log->push_back("select " + std::to_string(static_cast<int>(s[0])));
    return 1;
  }

  void observe(const Experience& e) {
    log->push_back("observe " + std::to_string(static_cast<int>(e.state[0])) + "->" +
                   std::to_string(static_cast<int>(e.next[0])));
  }

  Stats stats() const { return {{"calls", static_cast<double>(log->size())}}; }
};

static_assert(Agent<SequentialAgent<LoggingModel, LoggingPlanner>>);

State st(double x) {
  return ChainEnv::at(static_cast<int>(x));
}

}  // namespace

TEST_CASE("SequentialAgent: updates the model then observes then plans then acts",
          "[agent][sequential]") {
  auto log = std::make_shared<Log>();
  SequentialAgent<LoggingModel, LoggingPlanner> agent(LoggingModel{log}, LoggingPlanner{log},
                                                      {1, 2, Budget{}, 1});
  CHECK(*log == Log{"set_model 0"});
  log->clear();
  const std::vector<Experience> seeds{{st(3), 1, 5.0, st(4), true}};
  agent.seed(seeds);
  CHECK(*log == Log{"update r=5 terminal", "set_model 1", "observe 3->4"});
  log->clear();
  CHECK(agent.first_action(st(0)) == 1);
  CHECK(*log == Log{"plan 0", "select 0"});
  log->clear();
  agent.next_action(-1.0, st(1));  // unchanged model: no new snapshot
  CHECK(*log == Log{"update r=-1", "observe 0->1", "plan 1", "select 1"});
  log->clear();
  agent.next_action(2.0, st(2));  // changed: the planner gets the new snapshot
  CHECK(*log == Log{"update r=2", "set_model 3", "observe 1->2", "plan 2", "select 2"});
  log->clear();
  agent.last_action(-1.0);  // terminal experience: next = previous state
  CHECK(*log == Log{"update r=-1 terminal", "observe 2->2"});
  CHECK_FALSE(agent.in_episode());

  const Stats s = agent.stats();
  CHECK(s.at("act_calls") == 3.0);
  CHECK(s.at("experiences_learned") == 4.0);
  CHECK(s.at("model_versions") == 2.0);
  CHECK(s.at("plan_steps") == 9.0);
  CHECK(s.at("model.learned") == 4.0);
  CHECK(s.count("planner.calls") == 1);
  // Every act call is timed: a positive mean of the three, no more than the largest, and a total
  // that is the mean times the calls (a step left untimed or counted twice breaks one of these).
  CHECK(s.at("step_seconds_mean") > 0.0);
  CHECK(s.at("step_seconds_mean") <= s.at("step_seconds_max"));
  CHECK(s.at("step_seconds_max") <= s.at("step_seconds_total"));
  CHECK(s.at("step_seconds_total") == Approx(s.at("step_seconds_mean") * s.at("act_calls")));
}

TEST_CASE("SequentialAgent: the planner's snapshot is never modified by later updates",
          "[agent][sequential]") {
  auto log = std::make_shared<Log>();
  SequentialAgent<LoggingModel, LoggingPlanner> agent(LoggingModel{log}, LoggingPlanner{log},
                                                      {1, 2, Budget{}, 1});
  agent.first_action(st(0));
  agent.next_action(3.0, st(1));  // changed -> snapshot with 1 experience
  const auto& planner = agent.planner();
  REQUIRE(planner.snapshot_learned_at_set == 1);
  for (int i = 0; i < 5; ++i) {
    agent.next_action(-1.0, st(1));  // unchanged: the agent updates a copy
  }
  CHECK(planner.snapshot->learned == 1);
  CHECK(agent.model().learned == 6);
}

TEST_CASE("SequentialAgent: passes its budget to the planner", "[agent][sequential]") {
  auto log = std::make_shared<Log>();
  SequentialAgent<LoggingModel, LoggingPlanner> agent(LoggingModel{log}, LoggingPlanner{log},
                                                      {1, 2, Budget::iterations_only(11), 1});
  agent.first_action(st(0));
  agent.next_action(-1.0, st(1));
  CHECK(agent.stats().at("plan_steps") == 22.0);
}

TEST_CASE("SequentialAgent: refuses bad states and rewards and stays unchanged",
          "[agent][sequential]") {
  auto log = std::make_shared<Log>();
  SequentialAgent<LoggingModel, LoggingPlanner> agent(LoggingModel{log}, LoggingPlanner{log},
                                                      {1, 2, Budget{}, 1});
  CHECK_THROWS_AS(agent.next_action(-1.0, st(0)), std::logic_error);
  CHECK_THROWS_AS(agent.last_action(-1.0), std::logic_error);
  State wrong(2);
  wrong << 0.0, 0.0;
  CHECK_THROWS_TYPE_WITH(agent.first_action(wrong), std::invalid_argument,
                         Catch::Matchers::Contains("2 features, expected 1"));
  agent.first_action(st(0));
  State nan_state(1);
  nan_state[0] = std::nan("");
  CHECK_THROWS_TYPE_WITH(
      agent.next_action(-1.0, nan_state), std::invalid_argument,
      Catch::Matchers::Contains("nan") && Catch::Matchers::Contains("expected a finite number"));
  CHECK_THROWS_TYPE_WITH(agent.next_action(std::nan(""), st(1)), std::invalid_argument,
                         Catch::Matchers::Contains("reward"));
  CHECK(agent.stats().at("act_calls") == 1.0);
  CHECK(agent.model().learned == 0);
  CHECK(agent.in_episode());
  const std::vector<Experience> bad_seed{{st(0), 2, 0.0, st(1), false}};
  CHECK_THROWS_TYPE_WITH(agent.seed(bad_seed), std::out_of_range,
                         Catch::Matchers::Contains("action 2"));
  CHECK_THROWS_TYPE_WITH((SequentialAgent<LoggingModel, LoggingPlanner>(
                             LoggingModel{log}, LoggingPlanner{log}, {0, 2, Budget{}, 1})),
                         std::invalid_argument, Catch::Matchers::Contains("num_features is 0"));
  CHECK_THROWS_AS((SequentialAgent<LoggingModel, LoggingPlanner>(
                      LoggingModel{log}, LoggingPlanner{log}, {1, 0, Budget{}, 1})),
                  std::invalid_argument);
}

TEST_CASE("SequentialAgent: Q-learning and Dyna learn the chain and are reproducible",
          "[agent][sequential]") {
  const auto run = [](auto make_agent, std::uint64_t seed) {
    ChainEnv env(6, 60);
    auto agent = make_agent(env, seed);
    return run_episodes(env, agent, RunnerConfig{40, 0, std::nullopt, true});
  };
  const auto q_agent = [](const ChainEnv& env, std::uint64_t seed) {
    return SequentialAgent<NoModel, QLearning>(NoModel{}, QLearning(env.state_space(), 2),
                                               {1, 2, Budget{}, seed});
  };
  const auto dyna_agent = [](const ChainEnv& env, std::uint64_t seed) {
    return SequentialAgent<ExperienceMemory, Dyna>(
        ExperienceMemory(1, 2), Dyna(env.state_space(), 2, DynaConfig{QLearningConfig{}, 200, 64}),
        {1, 2, Budget{}, seed});
  };
  for (std::uint64_t seed : {1U, 2U, 3U}) {
    CAPTURE(seed);
    const auto q1 = run(q_agent, seed);
    const auto q2 = run(q_agent, seed);
    const auto d1 = run(dyna_agent, seed);
    const auto d2 = run(dyna_agent, seed);
    for (std::size_t i = 0; i < q1.size(); ++i) {
      REQUIRE(q1[i].steps == q2[i].steps);
      REQUIRE(d1[i].steps == d2[i].steps);
    }
    // Optimal: 5 steps. Epsilon 0.1 costs a little; the last 10 episodes average under 8 steps.
    double q_late = 0;
    double d_late = 0;
    for (std::size_t i = 30; i < 40; ++i) {
      q_late += q1[i].steps / 10.0;
      d_late += d1[i].steps / 10.0;
    }
    CHECK(q_late < 8.0);
    CHECK(d_late < 8.0);
    CHECK(d1.back().agent_stats.at("model.experiences") ==
          d1.back().agent_stats.at("experiences_learned"));
  }
}
