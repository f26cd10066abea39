// SPDX-License-Identifier: MIT
// Learning on deterministic Mountain Car (start (0, 0), 100 x 100 grid, the paper's defaults).
// Margins come from 20 seeds (1..20) of the same runs through `rtmba run` (Release):
//  Q-learning, mean steps per episode over episodes 0-19: 966..1000 (12 seeds never reach the
//    goal in that window); over episodes 480-499: 327..631.
//  Dyna (k = 1000), episodes 0-9: 842..1000; episodes 40-49: 145..384, while Q-learning's
//    episodes 40-49 are 862..1000 on the same seeds.
// Seeds derive as in the CLI's trial 0 (environment derive_seed(s, 0), agent derive_seed(s, 1)).
#include <numeric>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/experiment/runner.hpp>
#include <rtmba/model/experience_memory.hpp>
#include <rtmba/model/no_model.hpp>
#include <rtmba/planner/dyna.hpp>
#include <rtmba/planner/q_learning.hpp>

using namespace rtmba;

namespace {

MountainCar deterministic_car(std::uint64_t seed) {
  MountainCarConfig cfg;
  cfg.stochastic = false;
  cfg.seed = derive_seed(seed, 0);
  return MountainCar(cfg);
}

SequentialAgentConfig agent_config(std::uint64_t seed) {
  return SequentialAgentConfig{2, MountainCar::kNumActions, Budget{}, derive_seed(seed, 1)};
}

std::vector<int> q_learning_steps(std::uint64_t seed, int episodes) {
  MountainCar env = deterministic_car(seed);
  SequentialAgent<NoModel, QLearning> agent(NoModel{}, QLearning(env.state_space(100), 3),
                                            agent_config(seed));
  std::vector<int> steps;
  for (const EpisodeRecord& r : run_episodes(env, agent, RunnerConfig{episodes, 0, {}, true})) {
    steps.push_back(r.steps);
  }
  return steps;
}

std::vector<int> dyna_steps(std::uint64_t seed, int episodes) {
  MountainCar env = deterministic_car(seed);
  SequentialAgent<ExperienceMemory, Dyna> agent(ExperienceMemory(2, 3),
                                                Dyna(env.state_space(100), 3), agent_config(seed));
  std::vector<int> steps;
  for (const EpisodeRecord& r : run_episodes(env, agent, RunnerConfig{episodes, 0, {}, true})) {
    steps.push_back(r.steps);
  }
  return steps;
}

double mean(const std::vector<int>& v, std::size_t from, std::size_t to) {
  return std::accumulate(v.begin() + static_cast<std::ptrdiff_t>(from),
                         v.begin() + static_cast<std::ptrdiff_t>(to), 0.0) /
         static_cast<double>(to - from);
}

}  // namespace

TEST_CASE("Q-learning: clearly improves on deterministic Mountain Car within 500 episodes",
          "[agent][qlearning][slow]") {
  for (std::uint64_t seed : {1U, 2U, 3U}) {
    CAPTURE(seed);
    const std::vector<int> steps = q_learning_steps(seed, 500);
    const double early = mean(steps, 0, 20);
    const double late = mean(steps, 480, 500);
    CAPTURE(early, late);
    CHECK(early >= 900.0);
    CHECK(late <= 750.0);
  }
}

TEST_CASE(
    "Dyna: clearly improves on deterministic Mountain Car within 50 episodes and faster "
    "per episode than Q-learning",
    "[agent][dyna][slow]") {
  for (std::uint64_t seed : {1U, 2U}) {
    CAPTURE(seed);
    const std::vector<int> dyna = dyna_steps(seed, 50);
    const std::vector<int> q = q_learning_steps(seed, 50);
    const double early = mean(dyna, 0, 10);
    const double late = mean(dyna, 40, 50);
    const double q_late = mean(q, 40, 50);
    CAPTURE(early, late, q_late);
    CHECK(early >= 800.0);
    CHECK(late <= 500.0);
    CHECK(late < 0.6 * q_late);
  }
}
