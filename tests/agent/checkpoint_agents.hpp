// SPDX-License-Identifier: MIT
#pragma once

// Small sequential agents of every family for the checkpoint tests: iteration budgets, so that
// every run is reproducible bit for bit.

#include <cstddef>
#include <cstdint>
#include <functional>

#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/agent/texplore.hpp>
#include <rtmba/agent/threaded_rtmba.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/model/experience_memory.hpp>
#include <rtmba/model/no_model.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/model/tabular_model.hpp>
#include <rtmba/planner/dyna.hpp>
#include <rtmba/planner/q_learning.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/planner/value_iteration.hpp>
#include <rtmba/util/state_space.hpp>

namespace rtmba::test {

inline TaskDescription small_task(const MountainCar& env) {
  return describe_task(env, StateSpace::uniform(env.bounds(), 20));
}

inline SequentialAgent<RandomForest, UCT<RandomForest>> forest_uct(
    const MountainCar& env,
    std::uint64_t seed = 7,
    std::size_t max_experiences = 0,
    std::function<double(const State&)> state_prior = {},
    ForestCombo combo = ForestCombo::kAverage) {
  const TaskDescription task = small_task(env);
  TexploreOptions o;
  o.seed = seed;
  o.forest.num_trees = 2;
  o.forest.max_experiences = max_experiences;
  o.forest.combo = combo;
  UCTConfig uc;
  uc.max_depth = 15;
  uc.seed = derive_seed(seed, kPlannerSeedStream);
  uc.state_prior = std::move(state_prior);
  return assemble_sequential(make_texplore_model(task, o),
                             UCT<RandomForest>(task.grid, task.num_actions, task.rewards, uc), task,
                             seed, Budget::iterations_only(4));
}

inline SequentialAgent<RandomForest, ValueIteration<RandomForest>> forest_vi(
    const MountainCar& env) {
  const TaskDescription task = small_task(env);
  TexploreOptions o;
  o.seed = 7;
  o.forest.num_trees = 2;
  ValueIterationConfig vc;
  vc.max_steps_away = 2;
  vc.seed = 5;
  return assemble_sequential(make_texplore_model(task, o),
                             ValueIteration<RandomForest>(task.grid, task.num_actions, vc), task, 7,
                             Budget::iterations_only(2));
}

inline SequentialAgent<TabularModel, ValueIteration<TabularModel>> rmax(
    const MountainCar& env, std::size_t max_experiences = 0) {
  const TaskDescription task = small_task(env);
  ValueIterationConfig vc;
  vc.seed = 5;
  TabularModelConfig tc;
  tc.max_experiences = max_experiences;
  return assemble_sequential(TabularModel(task.grid, task.num_actions, task.rewards, tc),
                             ValueIteration<TabularModel>(task.grid, task.num_actions, vc), task, 7,
                             Budget::iterations_only(5));
}

inline SequentialAgent<NoModel, QLearning> qlearner(const MountainCar& env) {
  const TaskDescription task = small_task(env);
  return assemble_sequential(NoModel{}, QLearning(task.grid, task.num_actions), task, 7,
                             Budget::iterations_only(1));
}

inline SequentialAgent<ExperienceMemory, Dyna> dyna(const MountainCar& env,
                                                    std::size_t max_experiences = 0) {
  const TaskDescription task = small_task(env);
  return assemble_sequential(
      ExperienceMemory(task.num_features(), task.num_actions, max_experiences),
      Dyna(task.grid, task.num_actions), task, 7, Budget::iterations_only(20));
}

// The threaded forest + UCT agent (real time: not reproducible; for cut and load tests).
inline ThreadedRTMBA<RandomForest, UCT<RandomForest>> threaded_forest_uct(const MountainCar& env,
                                                                          std::uint64_t seed = 7,
                                                                          int planner_threads = 1) {
  const TaskDescription task = small_task(env);
  TexploreOptions o;
  o.seed = seed;
  o.forest.num_trees = 2;
  UCTConfig uc;
  uc.max_depth = 15;
  uc.seed = derive_seed(seed, kPlannerSeedStream);
  ThreadedConfig c;
  c.planner_threads = planner_threads;
  c.lower_priority = false;
  return assemble_threaded(make_texplore_model(task, o),
                           UCT<RandomForest>(task.grid, task.num_actions, task.rewards, uc), task,
                           seed, c);
}

}  // namespace rtmba::test
