// SPDX-License-Identifier: MIT
// ThreadedConfig::plan_ahead: the planning threads plan from where the action taken leads, so
// the values they write are those of the next state's cell, not of the state's own.

#include <memory>
#include <span>

#include <catch2/catch.hpp>

#include <rtmba/agent/threaded_rtmba.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/util/state_space.hpp>

#include <planner/test_models.hpp>
#include <threaded/fakes.hpp>

namespace {

// Every step moves +1 with reward 0.5, and a state at or beyond 2.5 ends the episode with reward 1
// (one action over [0, 3) in cells of width 1).
using StepRightModel = rtmba::test::StepModel;

using Planner = rtmba::UCT<StepRightModel>;
using Agent = rtmba::ThreadedRTMBA<StepRightModel, Planner>;

// An agent whose rollouts add one cell per root (max_new_cells 1) and start every cell at 0.
Agent agent_with(bool plan_ahead) {
  rtmba::UCTConfig cfg;
  cfg.gamma = 0.9;
  cfg.q_init_lo = cfg.q_init_hi = 0.0;
  cfg.rollout = rtmba::RolloutState::kDiscrete;
  cfg.max_new_cells = 1;
  rtmba::ThreadedConfig config;
  config.num_features = 1;
  config.num_actions = 1;
  config.seed = 5;
  config.planner_threads = 2;
  config.plan_ahead = plan_ahead;
  return Agent(StepRightModel{.step = 1.0, .learns = true},
               Planner(StepRightModel::space(), 1, StepRightModel::rewards(), cfg),
               std::move(config));
}

// The value of the only action at `x`, read through the policy.
double value_at(const Agent& agent, double x) {
  return agent.inspect_planner([&](const Planner& p) { return p.value(st(x), 0); });
}

}  // namespace

TEST_CASE("ThreadedRTMBA: with plan_ahead the planners write the next state's cell",
          "[threaded][agent]") {
  for (const bool ahead : {false, true}) {
    CAPTURE(ahead);
    Agent agent = agent_with(ahead);
    CHECK(agent.config().plan_ahead == ahead);
    CHECK(agent.first_action(st(0.25)) == 0);
    REQUIRE(rtmba::test::wait_stat(agent, "plan_steps", 20.0));
    agent.stop();
    // From 0.25 (cell 0) the root's rollouts may add one cell: plain planning adds the root's,
    // planning ahead the cell the action leads to (cell 1), and neither writes the other.
    if (ahead) {
      CHECK(value_at(agent, 0.5) == 0.0);
      CHECK(value_at(agent, 1.5) > 0.0);
    } else {
      CHECK(value_at(agent, 0.5) > 0.0);
      CHECK(value_at(agent, 1.5) == 0.0);
    }
    CHECK(agent.health().ok());
  }
}

TEST_CASE("ThreadedRTMBA: plan_ahead is refused with a planner that cannot plan ahead",
          "[threaded][agent]") {
  rtmba::ThreadedConfig c = rtmba::test::config();
  c.plan_ahead = true;
  using Serial = rtmba::ThreadedRTMBA<rtmba::test::FakeModel, rtmba::test::SerialPlanner>;
  CHECK_THROWS_WITH(Serial(rtmba::test::FakeModel{}, rtmba::test::SerialPlanner{}, c),
                    Catch::Contains("plan_ahead needs a planner that plans from an action taken"));
  c.plan_ahead = false;
  CHECK_NOTHROW(Serial(rtmba::test::FakeModel{}, rtmba::test::SerialPlanner{}, c));
}
