// SPDX-License-Identifier: MIT
// Learning of the paper's sequential model-based agents on deterministic Mountain Car (start
// (0, 0), the reference's 4 seed transitions, the paper's 100 x 100 planning grid), issue 4.
// Every run has an iteration budget (or none: VI to convergence), so it is bit-for-bit
// reproducible from its seed. Seeds derive from the experiment seed s: environment
// derive_seed(s, 0), agent derive_seed(s, 1), model derive_seed(s, 2), planner derive_seed(s, 3).
// The optimal episode is 73 steps; the target is 1.3 x 73 = 94.9 steps averaged over episodes
// 16-20 (1-based). Thresholds come from a 10-seed study (seeds 1-10, Release) of these runs:
//  forest + VI (to convergence): first episode 169..242 steps, mean of episodes 16-20
//    87.2..89.4 (VI plans on the model queried at the 100 x 100 cell centres; UCT rolls out
//    on the real-valued state and gets closer to the optimum);
//  forest + UCT (300 rollouts per step): first episode 170..197, mean of episodes 16-20
//    79.0..79.2 on all 10 seeds;
//  R-Max (M = 1, enough for a deterministic task; with the reference's M = 5 seed 1 first
//    reaches the goal in episode 35 and needs ~100 episodes to improve): on seeds 1-10, mean
//    of episodes 1-5 934..1000 (the cap is 1000), first goal in episode 4..17, best episode
//    100..215, 4..9 goal-reaching episodes among episodes 16-25.
// Each case runs one seed (seed 1) to stay within the CI time limit.
#include <algorithm>
#include <cstdint>
#include <numeric>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/experiment/runner.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/model/tabular_model.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/planner/value_iteration.hpp>

using namespace rtmba;

namespace {

constexpr int kBins = 100;              // the paper's grid
constexpr double kOptimalSteps = 73.0;  // the optimal episode from (0, 0)
constexpr double kTarget = 1.3 * kOptimalSteps;
constexpr std::int64_t kUctRollouts = 300;  // UCT rollouts per step
constexpr int kRMaxKnown = 1;  // R-Max's M: one visit determines a deterministic transition
constexpr int kRMaxEpisodes = 25;
constexpr double kRMaxEarlyAtLeast = 900.0;  // mean of episodes 1-5
constexpr int kRMaxBestAtMost = 250;         // the best episode
constexpr int kRMaxLateGoalsAtLeast = 3;     // goal-reaching episodes among episodes 16-25

MountainCar deterministic_car(std::uint64_t seed) {
  MountainCarConfig cfg;
  cfg.stochastic = false;
  cfg.seed = derive_seed(seed, 0);
  return MountainCar(cfg);
}

SequentialAgentConfig agent_config(std::uint64_t seed, Budget budget) {
  return SequentialAgentConfig{2, MountainCar::kNumActions, budget, derive_seed(seed, 1)};
}

RandomForest forest(const MountainCar& env, std::uint64_t seed) {
  RandomForestConfig cfg;
  cfg.seed = derive_seed(seed, 2);
  return RandomForest(2, MountainCar::kNumActions, env.bounds(), env.reward_range(), cfg);
}

template <class AgentT>
std::vector<int> episode_steps(MountainCar& env, AgentT& agent, int episodes) {
  std::vector<int> steps;
  for (const EpisodeRecord& r : run_episodes(env, agent, RunnerConfig{episodes, 0, {}, true})) {
    steps.push_back(r.steps);
  }
  return steps;
}

std::vector<int> forest_vi_steps(std::uint64_t seed, int episodes) {
  MountainCar env = deterministic_car(seed);
  ValueIterationConfig vi;
  vi.seed = derive_seed(seed, 3);
  SequentialAgent<RandomForest, ValueIteration<RandomForest>> agent(
      forest(env, seed),
      ValueIteration<RandomForest>(env.state_space(kBins), MountainCar::kNumActions, vi),
      agent_config(seed, Budget{}));
  return episode_steps(env, agent, episodes);
}

std::vector<int> forest_uct_steps(std::uint64_t seed, int episodes) {
  MountainCar env = deterministic_car(seed);
  UCTConfig uct;
  uct.seed = derive_seed(seed, 3);
  SequentialAgent<RandomForest, UCT<RandomForest>> agent(
      forest(env, seed),
      UCT<RandomForest>(env.state_space(kBins), MountainCar::kNumActions, env.reward_range(), uct),
      agent_config(seed, Budget::iterations_only(kUctRollouts)));
  return episode_steps(env, agent, episodes);
}

std::vector<int> rmax_steps(std::uint64_t seed, int episodes) {
  MountainCar env = deterministic_car(seed);
  TabularModelConfig tab;
  tab.known_threshold = kRMaxKnown;
  ValueIterationConfig vi;
  vi.seed = derive_seed(seed, 3);
  SequentialAgent<TabularModel, ValueIteration<TabularModel>> agent(
      TabularModel(env.state_space(kBins), MountainCar::kNumActions, env.reward_range(), tab),
      ValueIteration<TabularModel>(env.state_space(kBins), MountainCar::kNumActions, vi),
      agent_config(seed, Budget{}));
  return episode_steps(env, agent, episodes);
}

// The mean of episodes [from, to) (0-based).
double mean(const std::vector<int>& v, std::size_t from, std::size_t to) {
  return std::accumulate(v.begin() + static_cast<std::ptrdiff_t>(from),
                         v.begin() + static_cast<std::ptrdiff_t>(to), 0.0) /
         static_cast<double>(to - from);
}

}  // namespace

TEST_CASE(
    "Forest and value iteration: episodes 16-20 on deterministic Mountain Car average at most "
    "1.3 x the optimal 73 steps",
    "[agent][modelbased][vi][slow]") {
  const std::uint64_t seed = 1;
  const std::vector<int> steps = forest_vi_steps(seed, 20);
  const double late = mean(steps, 15, 20);
  CAPTURE(seed, steps, late);
  CHECK(steps.front() > kTarget);  // the first episode explores: there is something to learn
  CHECK(late <= kTarget);
}

TEST_CASE(
    "Forest and UCT with 300 rollouts per step: episodes 16-20 on deterministic Mountain Car "
    "average at most 1.3 x the optimal 73 steps",
    "[agent][modelbased][uct][slow]") {
  const std::uint64_t seed = 1;
  const std::vector<int> steps = forest_uct_steps(seed, 20);
  const double late = mean(steps, 15, 20);
  CAPTURE(seed, steps, late);
  CHECK(steps.front() > kTarget);
  CHECK(late <= kTarget);
}

TEST_CASE(
    "R-Max with value iteration: explores first and then reaches the goal in far fewer steps on "
    "deterministic Mountain Car",
    "[agent][modelbased][rmax][slow]") {
  const std::uint64_t seed = 1;
  const std::vector<int> steps = rmax_steps(seed, kRMaxEpisodes);
  const double early = mean(steps, 0, 5);
  const auto late_goals = std::count_if(steps.end() - 10, steps.end(),
                                        [](int n) { return n < MountainCarConfig{}.max_steps; });
  const int best = *std::min_element(steps.begin(), steps.end());
  CAPTURE(seed, steps, early, best, late_goals);
  CHECK(early >= kRMaxEarlyAtLeast);           // optimism: it explores before it finds the goal
  CHECK(best <= kRMaxBestAtMost);              // it reaches the goal, once nearly optimally
  CHECK(late_goals >= kRMaxLateGoalsAtLeast);  // and then reaches it again and again
}
