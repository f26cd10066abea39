// SPDX-License-Identifier: MIT
// Both model-based stacks of the sequential agent (the forest and the tabular model, each with
// UCT) take the most extreme finite states and rewards without being poisoned: every later plan
// step and act works and every planner value stays finite (docs/models.md#bounded-models).
#include <cfloat>
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/texplore.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/model/tabular_model.hpp>

#include "support/support.hpp"

using namespace rtmba;
using rtmba::test::st;

namespace {

const std::vector<double> kExtremes{DBL_MAX,  -DBL_MAX,     1e308,  -1e308, DBL_MIN,
                                    -DBL_MIN, DBL_TRUE_MIN, 1e-310, -1e-310};

// Feeds `agent` episodes whose states and rewards take every extreme value in every feature,
// then plays 60 ordinary steps of Mountain Car; checks every answer and planner value.
template <class A>
void abuse_then_play(A& agent) {
  MountainCar env(MountainCarConfig{.stochastic = false, .seed = 3});
  agent.seed(env.seed_experiences());
  for (const double x : kExtremes) {
    Action a = agent.first_action(st(x, 0.0));
    CHECK(a >= 0);
    a = agent.next_action(x, st(-x, 0.0));
    a = agent.next_action(-1.0, st(0.0, x));
    a = agent.next_action(x, st(x, -x));
    a = agent.next_action(-x, st(-0.5, 0.0));
    CHECK(a < 3);
    agent.last_action(x);
  }
  Action a = agent.first_action(env.sensation());
  for (int i = 0; i < 60; ++i) {
    const double r = env.apply(a);
    a = agent.next_action(r, env.sensation());
    REQUIRE(a >= 0);
    REQUIRE(a < 3);
  }
  for (const double x : kExtremes) {
    for (const State& s : {st(x, 0.0), st(0.0, x), env.sensation()}) {
      for (const double v : agent.planner().values(s)) {
        CHECK(std::isfinite(v));
      }
    }
  }
  const Stats stats = agent.stats();
  CHECK(stats.at("experiences_learned") > 0.0);
  CHECK(stats.at("model.model_clamped_rewards") > 0.0);
}

}  // namespace

TEST_CASE("bounded agents: the sequential forest + UCT agent survives extreme inputs",
          "[agent][bounded]") {
  const MountainCar env;
  auto agent = make_texplore_sequential(describe_task(env), TexploreOptions{.seed = 5},
                                        Budget::iterations_only(10));
  abuse_then_play(agent);
  CHECK(agent.stats().at("model.model_clamped_states") > 0.0);
}

TEST_CASE("bounded agents: the sequential tabular + UCT agent survives extreme inputs",
          "[agent][bounded]") {
  const MountainCar env;
  const TaskDescription task = describe_task(env);
  const TexploreOptions options{.seed = 5};
  TabularModelConfig tc;
  tc.max_experiences = 50;
  auto agent = assemble_sequential(TabularModel(task.grid, task.num_actions, task.rewards, tc),
                                   make_texplore_planner<TabularModel>(task, options), task,
                                   options.seed, Budget::iterations_only(10));
  abuse_then_play(agent);
  CHECK(agent.stats().at("model.model_experiences") <= 50.0);
}
