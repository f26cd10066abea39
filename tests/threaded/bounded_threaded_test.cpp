// SPDX-License-Identifier: MIT
// The threaded TEXPLORE agent (ThreadedRTMBA<RandomForest, UCT>) takes the most extreme finite
// states and rewards without being poisoned: its background threads report no error, every later
// act works and every planner value stays finite (docs/models.md#bounded-models); and a capped
// forest under it stays within its cap.
#include <cfloat>
#include <chrono>
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/texplore.hpp>
#include <rtmba/env/mountain_car.hpp>

#include "support/support.hpp"

using namespace rtmba;
using rtmba::test::st;

TEST_CASE("bounded threaded: extreme inputs poison neither the model nor the planner",
          "[threaded][bounded]") {
  const std::vector<double> extremes{DBL_MAX, -DBL_MAX,     1e308,  -1e308,
                                     DBL_MIN, DBL_TRUE_MIN, 1e-310, -1e-310};
  MountainCar env(MountainCarConfig{.stochastic = false, .seed = 3});
  TexploreOptions options{.seed = 9};
  options.forest.max_experiences = 64;
  auto agent = make_texplore_threaded(describe_task(env), options);
  agent.seed(env.seed_experiences());
  for (const double x : extremes) {
    agent.first_action(st(x, 0.0));
    agent.next_action(x, st(-x, 0.0));
    agent.next_action(-1.0, st(0.0, x));
    agent.next_action(-x, st(x, -x));
    agent.last_action(x);
    REQUIRE(agent.wait_learned(std::chrono::seconds(30)));
  }
  Action a = agent.first_action(env.sensation());
  for (int i = 0; i < 100; ++i) {
    const double r = env.apply(a);
    a = agent.next_action(r, env.sensation());
    REQUIRE(a >= 0);
    REQUIRE(a < 3);
  }
  REQUIRE(agent.wait_learned(std::chrono::seconds(30)));
  agent.stop();
  const ThreadedHealth h = agent.health();
  CHECK(h.background_errors == 0);
  CHECK(h.last_error.empty());
  agent.inspect_planner([&](const UCT<RandomForest>& p) {
    for (const double x : extremes) {
      for (const State& s : {st(x, 0.0), st(0.0, x), env.sensation()}) {
        for (const double v : p.values(s)) {
          CHECK(std::isfinite(v));
        }
      }
    }
  });
  const Stats stats = agent.stats();
  CHECK(stats.at("model.model_clamped_states") > 0.0);
  CHECK(stats.at("model.model_clamped_rewards") > 0.0);
  CHECK(stats.at("model.model_experiences") <= 64.0);
  CHECK(stats.at("model.model_forgotten") > 0.0);
}
