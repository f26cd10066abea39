// SPDX-License-Identifier: MIT
// The components' config checks use the table of rtmba/util/limits.hpp: each refuses the value
// one past its limit with "<component>: <field> is <x>, expected a value in <interval>" and
// accepts the limit itself.
#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>

#include <catch2/catch.hpp>

#include <rtmba/env/car_velocity.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/model/tabular_model.hpp>
#include <rtmba/planner/dyna.hpp>
#include <rtmba/planner/q_learning.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/planner/value_iteration.hpp>
#include <rtmba/util/limits.hpp>

using namespace rtmba;

namespace {

StateSpace grid() {
  return StateSpace::uniform(FeatureBounds{State::Zero(1), State::Constant(1, 1.0)}, 4);
}

template <class F>
std::string error_of(F&& make) {
  try {
    make();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("config limits: value iteration and UCT refuse a discount of 1 (they need one below 1)",
          "[planner][limits]") {
  ValueIterationConfig vc;
  vc.gamma = 1.0;
  CHECK(error_of([&] { ValueIteration<TabularModel>(grid(), 2, vc); }) ==
        "ValueIteration: gamma is 1, expected a value in [0, 1)");
  vc.gamma = 0.9999999999999999;
  CHECK(error_of([&] { ValueIteration<TabularModel>(grid(), 2, vc); }).empty());

  UCTConfig uc;
  uc.gamma = 1.0;
  const RewardRange rewards{-1.0, 0.0};
  CHECK(error_of([&] { UCT<TabularModel>(grid(), 2, rewards, uc); }) ==
        "UCT: gamma is 1, expected a value in [0, 1)");
  // With an explicit exploration constant UCT does not divide by 1 - gamma.
  uc.ucb_constant = 3.0;
  CHECK(error_of([&] { UCT<TabularModel>(grid(), 2, rewards, uc); }).empty());
  uc.gamma = 1.5;
  CHECK(error_of([&] { UCT<TabularModel>(grid(), 2, rewards, uc); }) ==
        "UCT: gamma is 1.5, expected a value in [0, 1]");

  TabularModelConfig tc;
  tc.gamma = 1.0;
  CHECK(error_of([&] { TabularModel(grid(), 2, rewards, tc); }) ==
        "TabularModel: gamma is 1, expected a value in [0, 1)");
  // Q-learning and Dyna finish with gamma 1.
  QLearningConfig qc;
  qc.gamma = 1.0;
  CHECK(error_of([&] { QLearning(grid(), 2, qc); }).empty());
  qc.gamma = 1.0000000000000002;
  CHECK(error_of([&] { QLearning(grid(), 2, qc); }) ==
        "QLearning: gamma is 1.0000000000000002, expected a value in [0, 1]");
}

TEST_CASE("config limits: work per step is bounded so that a step finishes", "[planner][limits]") {
  const RewardRange rewards{-1.0, 0.0};
  UCTConfig uc;
  uc.max_depth = 100000;
  CHECK(error_of([&] { UCT<TabularModel>(grid(), 2, rewards, uc); }).empty());
  uc.max_depth = 100001;
  CHECK(error_of([&] { UCT<TabularModel>(grid(), 2, rewards, uc); }) ==
        "UCT: max_depth is 100001, expected a value in [0, 100000]");
  uc = UCTConfig{};
  uc.root_tries = 1'000'000;
  CHECK(error_of([&] { UCT<TabularModel>(grid(), 2, rewards, uc); }).empty());
  uc.root_tries = 1'000'001;
  CHECK(error_of([&] { UCT<TabularModel>(grid(), 2, rewards, uc); }) ==
        "UCT: root_tries is 1000001, expected a value in [0, 1000000]");
  uc.root_tries = -1;
  CHECK(error_of([&] { UCT<TabularModel>(grid(), 2, rewards, uc); }) ==
        "UCT: root_tries is -1, expected a value in [0, 1000000]");
  uc.root_tries = 0;
  uc.root_min_rollouts = 1'000'000;
  CHECK(error_of([&] { UCT<TabularModel>(grid(), 2, rewards, uc); }).empty());
  uc.root_min_rollouts = 1'000'001;
  CHECK(error_of([&] { UCT<TabularModel>(grid(), 2, rewards, uc); }) ==
        "UCT: root_min_rollouts is 1000001, expected a value in [0, 1000000]");
  uc.root_min_rollouts = -1;
  CHECK(error_of([&] { UCT<TabularModel>(grid(), 2, rewards, uc); }) ==
        "UCT: root_min_rollouts is -1, expected a value in [0, 1000000]");
  uc = UCTConfig{};
  uc.max_new_cells = 1'000'000;
  CHECK(error_of([&] { UCT<TabularModel>(grid(), 2, rewards, uc); }).empty());
  uc.max_new_cells = -1;
  CHECK(error_of([&] { UCT<TabularModel>(grid(), 2, rewards, uc); }) ==
        "UCT: max_new_cells is -1, expected a value in [0, 1000000]");
  uc = UCTConfig{};
  uc.max_rollouts_per_plan = 10'000'001;
  CHECK(error_of([&] { UCT<TabularModel>(grid(), 2, rewards, uc); }) ==
        "UCT: max_rollouts_per_plan is 10000001, expected a value in [1, 10000000]");
  uc = UCTConfig{};
  uc.default_plan_time = std::chrono::seconds(101);
  CHECK(error_of([&] { UCT<TabularModel>(grid(), 2, rewards, uc); }) ==
        "UCT: default_plan_time (s) is 101, expected a value in [0, 100]");

  DynaConfig dc;
  dc.backups = 10'000'000;
  CHECK(error_of([&] { Dyna(grid(), 2, dc); }).empty());
  dc.backups = 10'000'001;
  CHECK(error_of([&] { Dyna(grid(), 2, dc); }) ==
        "Dyna: backups (k) is 10000001, expected a value in [0, 10000000]");
  dc.backups = INT64_MAX;
  CHECK(error_of([&] { Dyna(grid(), 2, dc); }) ==
        "Dyna: backups (k) is 9223372036854775807, expected a value in [0, 10000000]");

  ValueIterationConfig vc;
  vc.max_sweeps = 1'000'000'001;
  CHECK(error_of([&] { ValueIteration<TabularModel>(grid(), 2, vc); }) ==
        "ValueIteration: max_sweeps is 1000000001, expected a value in [1, 1000000000]");

  QLearningConfig qc;
  qc.alpha = 0.0;
  CHECK(error_of([&] { QLearning(grid(), 2, qc); }) ==
        "QLearning: alpha is 0, expected a value in (0, 1]");
  qc = QLearningConfig{};
  qc.initial_value = 1e13;
  CHECK(error_of([&] { QLearning(grid(), 2, qc); }) ==
        "QLearning: initial_value is 10000000000000, expected a value in [-1000000000000, "
        "1000000000000]");

  TabularModelConfig tc;
  tc.known_threshold = 0;
  CHECK(error_of([&] { TabularModel(grid(), 2, rewards, tc); }) ==
        "TabularModel: known_threshold is 0, expected a value in [1, 1000000000]");
}

TEST_CASE("config limits: the environments bound their delay and episode length",
          "[planner][limits]") {
  MountainCarConfig mc;
  mc.delay = 10000;
  CHECK(error_of([&] { MountainCar{mc}; }).empty());
  mc.delay = 2147483647;  // allocated its buffer and died with std::bad_alloc
  CHECK(error_of([&] { MountainCar{mc}; }) ==
        "MountainCar: delay is 2147483647, expected a value in [0, 10000]");
  mc = MountainCarConfig{};
  mc.max_steps = 0;
  CHECK(error_of([&] { MountainCar{mc}; }) ==
        "MountainCar: max_steps is 0, expected a value in [1, 2147483647]");

  CarVelocityConfig cc;
  cc.start_velocity = 11.5;
  CHECK(error_of([&] { CarVelocity{cc}; }) ==
        "CarVelocity: start_velocity is 11.5, expected a value in [0, 11]");
  cc = CarVelocityConfig{};
  cc.control_hz = 1e9;
  cc.episode_seconds = 10.0;
  CHECK(error_of([&] { CarVelocity{cc}; }) ==
        "CarVelocity: episode_seconds * control_hz (steps) is 10000000000, expected a value in "
        "[1, 2147483647]");
}
