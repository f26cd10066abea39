// SPDX-License-Identifier: MIT
// A consumer of an installed rtmba: find_package(rtmba CONFIG REQUIRED), the umbrella header, and
// a few steps of a sequential model-based agent on Mountain Car.
#include <iostream>

#include <rtmba/rtmba.hpp>

int main() {
  using namespace rtmba;
  MountainCar env(MountainCarConfig{.stochastic = false});
  TabularModel model(env.state_space(20), env.num_actions(), env.reward_range());
  ValueIteration<TabularModel> planner(env.state_space(20), env.num_actions());
  SequentialAgent<TabularModel, ValueIteration<TabularModel>> agent(
      std::move(model), std::move(planner),
      SequentialAgentConfig{2, env.num_actions(), Budget{}, 1});
  const auto records = run_episodes(env, agent, RunnerConfig{.episodes = 1, .max_steps = 50});
  std::cout << "rtmba " << kVersion << ": " << records.size() << " episode of "
            << records.front().steps << " steps\n";
  return records.size() == 1 && records.front().steps == 50 ? 0 : 1;
}
