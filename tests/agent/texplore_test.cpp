// SPDX-License-Identifier: MIT
// The TEXPLORE factory: both variants for Mountain Car and the car, sizes derived from the task,
// the documented seed layout, and the same seed giving the same sequential run bit for bit.
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/texplore.hpp>
#include <rtmba/env/car_velocity.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/util/random.hpp>

#include "support/support.hpp"

using namespace rtmba;
using rtmba::test::st;

namespace {

// The actions and stats of `steps` steps of the sequential agent on deterministic Mountain Car.
struct Run {
  std::vector<Action> actions;
  Stats stats;
};

Run sequential_run(std::uint64_t seed, int steps) {
  MountainCar env(MountainCarConfig{.stochastic = false, .seed = 3});
  auto agent = make_texplore_sequential(describe_task(env), TexploreOptions{.seed = seed},
                                        Budget::iterations_only(20));
  agent.seed(env.seed_experiences());
  Run run;
  run.actions.push_back(agent.first_action(env.sensation()));
  for (int i = 0; i < steps; ++i) {
    const double r = env.apply(run.actions.back());
    run.actions.push_back(agent.next_action(r, env.sensation()));
  }
  for (const auto& [name, value] : agent.stats()) {
    if (name.find("seconds") == std::string::npos) {  // wall time differs from run to run
      run.stats.emplace(name, value);
    }
  }
  return run;
}

}  // namespace

TEST_CASE("texplore: describe_task takes the environment's bounds, rewards, actions and grid",
          "[agent]") {
  const MountainCar mcar;
  const TaskDescription m = describe_task(mcar);
  CHECK(m.num_features() == 2);
  CHECK(m.num_actions == 3);
  CHECK(m.rewards.min == mcar.reward_range().min);
  CHECK(m.grid.size() == 100 * 100);  // the paper's grid
  const CarVelocity car;
  const TaskDescription c = describe_task(car);
  CHECK(c.num_features() == 4);
  CHECK(c.num_actions == 5);
  CHECK(c.grid.size() == car.state_space().size());
  CHECK(describe_task(car, StateSpace::uniform(car.bounds(), 3)).grid.size() == 81);
}

TEST_CASE("texplore: the seed layout: trial t gets streams 2t and 2t+1, components 0, 1 and 2",
          "[agent]") {
  const TrialSeeds s = trial_seeds(9, 3);
  CHECK(s.env == derive_seed(9, 6));
  CHECK(s.agent == derive_seed(9, 7));
  CHECK(kAgentSeedStream == 0);
  CHECK(kModelSeedStream == 1);
  CHECK(kPlannerSeedStream == 2);
  CHECK_THROWS_TYPE_WITH(trial_seeds(9, -1), std::invalid_argument,
                         Catch::Contains("trial is -1, expected at least 0"));
}

TEST_CASE("texplore: both variants build for Mountain Car and the car with their sizes derived",
          "[agent]") {
  MountainCar mcar;
  CarVelocity car;
  const TaskDescription tm = describe_task(mcar);
  const TaskDescription tc = describe_task(car);

  auto seq_m = make_texplore_sequential(tm, {}, Budget::iterations_only(5));
  auto seq_c = make_texplore_sequential(tc, {}, Budget::iterations_only(5));
  const Action am = seq_m.first_action(mcar.sensation());
  CHECK(am >= 0);
  CHECK(am < 3);
  const Action ac = seq_c.first_action(car.sensation());
  CHECK(ac >= 0);
  CHECK(ac < 5);
  // A state of the other task's size is refused: the sizes come from the task.
  CHECK_THROWS_AS(seq_m.first_action(car.sensation()), std::invalid_argument);
  CHECK_THROWS_AS(seq_c.first_action(mcar.sensation()), std::invalid_argument);

  // The threaded variant refuses a state of the other size before it starts a thread (the
  // threaded run is in tests/threaded/texplore_threaded_test.cpp).
  TexploreOptions two;
  two.planner_threads = 2;
  auto thr_m = make_texplore_threaded(tm, two);
  auto thr_c = make_texplore_threaded(tc, {});
  CHECK_THROWS_AS(thr_m.first_action(car.sensation()), std::invalid_argument);
  CHECK_THROWS_AS(thr_c.first_action(st(0.0, 0.0)), std::invalid_argument);
  CHECK_FALSE(thr_m.running());
  CHECK_FALSE(thr_c.running());
}

TEST_CASE("texplore: the same seed gives the same sequential run bit for bit", "[agent]") {
  const Run a = sequential_run(11, 40);
  const Run b = sequential_run(11, 40);
  CHECK(a.actions == b.actions);
  CHECK(a.stats == b.stats);
  CHECK(a.stats.at("planner.rollouts") >= 20.0 * 41);
  // Another seed draws another forest and other initial values: the runs differ somewhere.
  const Run c = sequential_run(12, 40);
  CHECK((c.actions != a.actions || c.stats != a.stats));
}

TEST_CASE("texplore: initial values kLowestReturn start every cell at the lowest return",
          "[agent]") {
  const MountainCar env;
  const TaskDescription task = describe_task(env);
  TexploreOptions plain{.seed = 5};
  plain.uct.gamma = 0.9;
  TexploreOptions options = plain;
  options.initial_values = InitialValues::kLowestReturn;
  const auto planner = make_texplore_planner<RandomForest>(task, options);
  const auto optimistic = make_texplore_planner<RandomForest>(task, plain);
  // Mountain Car's smallest reward is -1: the lowest return at gamma 0.9 is -10, with the same
  // draw above it as the optimistic start, everywhere.
  for (const State& s : {st(-0.5, 0.0), st(0.5, 0.06), st(-1.2, -0.07)}) {
    for (Action a = 0; a < MountainCar::kNumActions; ++a) {
      CHECK(planner.value(s, a) == Approx(-10.0 + optimistic.value(s, a)).epsilon(1e-12));
      CHECK(planner.value(s, a) < -9.98);
    }
  }
  // The preset for many features differs from the paper's options there and in the cells its
  // rollouts add per step only.
  const TexploreOptions many = TexploreOptions::many_features();
  CHECK(many.initial_values == InitialValues::kLowestReturn);
  CHECK(TexploreOptions::paper().initial_values == InitialValues::kOptimistic);
  CHECK(many.uct.max_depth == TexploreOptions::paper().uct.max_depth);
  CHECK(many.uct.max_new_cells == 100);
  CHECK(TexploreOptions::paper().uct.max_new_cells == 0);
  CHECK(many.uct.root_min_rollouts == 0);
  CHECK(many.explore == ExploreMode::kVarianceNovelty);
  CHECK(many.novelty_bonus == 0.05);
  CHECK(many.variance_bonus == 0.0);
  CHECK(needs_exploration_model(many));
  CHECK_FALSE(needs_exploration_model(TexploreOptions::paper()));
  options.uct.gamma = 1.0;
  options.uct.ucb_constant = 10.0;
  CHECK_THROWS_WITH(make_texplore_planner<RandomForest>(task, options), Catch::Contains("gamma"));
}

TEST_CASE("texplore: initial values kReturnBound start the car's cells at its return bound",
          "[agent]") {
  const CarVelocity car;
  TaskDescription task = describe_task(car);
  REQUIRE(task.return_bound);  // describe_task() takes the car's
  TexploreOptions plain{.seed = 5};
  plain.uct.gamma = 0.9;
  TexploreOptions options = plain;
  options.initial_values = InitialValues::kReturnBound;
  const auto planner = make_texplore_planner<RandomForest>(task, options);
  const auto optimistic = make_texplore_planner<RandomForest>(task, plain);
  // A cell starts at the bound of its centre (plus the optimistic draw): below zero off the
  // target, at the draw alone on it.
  const State off = st(7.0, 4.0, 0.0, 0.0);
  const State on = st(7.0, 7.0, 0.0, 0.0);
  const double off_bound = car.return_bound(task.grid.center(task.grid.index(off)), 0.9);
  CHECK(off_bound < -50.0);
  // (the centres are 7 up to rounding)
  CHECK(car.return_bound(task.grid.center(task.grid.index(on)), 0.9) == Approx(0.0).margin(1e-9));
  for (Action a = 0; a < CarVelocity::kNumActions; ++a) {
    CHECK(planner.value(off, a) == Approx(off_bound + optimistic.value(off, a)).epsilon(1e-12));
    CHECK(planner.value(on, a) == Approx(optimistic.value(on, a)).margin(1e-9));
    CHECK(optimistic.value(off, a) >= 0.0);
  }
  task.return_bound = {};
  CHECK_THROWS_WITH(make_texplore_planner<RandomForest>(task, options),
                    Catch::Contains("need the task's return bound"));
}

TEST_CASE("texplore: the exploring factories wrap the forest for options with a bonus", "[agent]") {
  const TaskDescription task = describe_task(MountainCar(MountainCarConfig{.stochastic = false}));
  TexploreOptions many = TexploreOptions::many_features();
  many.seed = 4;
  CHECK_THROWS_WITH(make_texplore_sequential(task, many, Budget::iterations_only(5)),
                    Catch::Contains("make_exploring_texplore_sequential"));
  CHECK_THROWS_WITH(make_texplore_threaded(task, many),
                    Catch::Contains("make_exploring_texplore_threaded"));
  // Greedy options add no exploration reward: the plain factories are theirs.
  CHECK_THROWS_WITH(make_exploring_texplore_threaded(task, TexploreOptions::paper()),
                    Catch::Contains("adds no exploration reward"));
  CHECK_FALSE(make_exploring_texplore_threaded(task, many).running());

  // The sequential agent learns through the wrapper: every state-action it took is recorded,
  // and the same seed gives the same actions.
  const auto run = [&] {
    MountainCar env(MountainCarConfig{.stochastic = false, .seed = 3});
    auto agent = make_exploring_texplore_sequential(task, many, Budget::iterations_only(10));
    std::vector<Action> actions{agent.first_action(env.sensation())};
    State before = env.sensation();
    for (int i = 0; i < 30; ++i) {
      before = env.sensation();
      const double r = env.apply(actions.back());
      actions.push_back(agent.next_action(r, env.sensation()));
    }
    CHECK(agent.stats().at("model.explore_visited") == 30.0);
    CHECK(agent.model().novelty(before, actions[29]) == 0.0);
    CHECK(agent.model().novelty(st(0.4, 0.05), actions[29]) > 0.0);
    return actions;
  };
  CHECK(run() == run());
}
