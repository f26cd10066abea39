// SPDX-License-Identifier: MIT
//
// Wall time of the FIRST episode of the paper's sequential model-based agents on deterministic
// Mountain Car (start (0, 0), the 100 x 100 grid, the reference's 4 seed transitions), issue 4:
//   SequentialVI:  RandomForest + ValueIteration to convergence on every step (the paper's
//                  "VI" agent; the reference takes 1,541 s for its first episode).
//   SequentialUCT: RandomForest + UCT for 0.1 s on every step (Budget::seconds(0.1); the
//                  reference takes 142 s).
// Each benchmark is one episode (Iterations(1)), capped at kMaxSteps steps (the reference's
// episode cap); counters: steps, seconds_per_step, goal (1 if the episode reached the goal),
// plan_iterations (VI sweeps or UCT rollouts over the episode) and model_updates.
#include <cstdint>
#include <vector>

#include <benchmark/benchmark.h>

#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/experiment/runner.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/planner/value_iteration.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/random.hpp>

namespace {

using Forest = rtmba::RandomForest;

constexpr int kBins = 100;               // the paper's 100 x 100 Mountain Car grid
constexpr std::uint64_t kSeed = 1;       // experiment seed (environment, agent, forest, planner)
constexpr int kMaxSteps = 1000;          // the reference runner's episode cap
constexpr double kUctStepSeconds = 0.1;  // the paper's 10 Hz action rate

rtmba::MountainCar make_env() {
  rtmba::MountainCarConfig cfg;
  cfg.stochastic = false;
  cfg.max_steps = kMaxSteps;
  cfg.seed = rtmba::derive_seed(kSeed, 0);
  return rtmba::MountainCar(cfg);
}

Forest make_forest(const rtmba::MountainCar& env) {
  rtmba::RandomForestConfig cfg;
  cfg.seed = rtmba::derive_seed(kSeed, 2);
  return Forest(2, rtmba::MountainCar::kNumActions, env.bounds(), env.reward_range(), cfg);
}

// Runs one episode and reports it through the state's counters.
template <class AgentT>
void first_episode(benchmark::State& state, rtmba::MountainCar& env, AgentT& agent) {
  std::vector<rtmba::EpisodeRecord> records;
  for (auto _ : state) {
    records = rtmba::run_episodes(env, agent, rtmba::RunnerConfig{1, 0, kMaxSteps, true});
  }
  const rtmba::EpisodeRecord& r = records.front();
  const rtmba::Stats stats = agent.stats();
  state.counters["steps"] = static_cast<double>(r.steps);
  state.counters["goal"] = r.terminal ? 1.0 : 0.0;
  state.counters["seconds_per_step"] = r.wall_seconds / static_cast<double>(r.steps);
  state.counters["plan_iterations"] = stats.at("plan_steps");
  state.counters["model_updates"] = stats.at("model_versions");
}

void BM_SequentialVIFirstEpisode(benchmark::State& state) {
  rtmba::MountainCar env = make_env();
  rtmba::ValueIterationConfig vi;
  vi.seed = rtmba::derive_seed(kSeed, 3);
  rtmba::SequentialAgent<Forest, rtmba::ValueIteration<Forest>> agent(
      make_forest(env),
      rtmba::ValueIteration<Forest>(env.state_space(kBins), rtmba::MountainCar::kNumActions, vi),
      rtmba::SequentialAgentConfig{2, rtmba::MountainCar::kNumActions, rtmba::Budget{},
                                   rtmba::derive_seed(kSeed, 1)});
  first_episode(state, env, agent);
  state.counters["model_queries"] = agent.stats().at("planner.model_queries");
}

BENCHMARK(BM_SequentialVIFirstEpisode)->Iterations(1)->UseRealTime()->Unit(benchmark::kSecond);

void BM_SequentialUCTFirstEpisode(benchmark::State& state) {
  rtmba::MountainCar env = make_env();
  rtmba::UCTConfig uct;
  uct.seed = rtmba::derive_seed(kSeed, 3);
  rtmba::SequentialAgent<Forest, rtmba::UCT<Forest>> agent(
      make_forest(env),
      rtmba::UCT<Forest>(env.state_space(kBins), rtmba::MountainCar::kNumActions,
                         env.reward_range(), uct),
      rtmba::SequentialAgentConfig{2, rtmba::MountainCar::kNumActions,
                                   rtmba::Budget::seconds(kUctStepSeconds),
                                   rtmba::derive_seed(kSeed, 1)});
  first_episode(state, env, agent);
  state.counters["rollout_steps"] = agent.stats().at("planner.rollout_steps");
}

BENCHMARK(BM_SequentialUCTFirstEpisode)->Iterations(1)->UseRealTime()->Unit(benchmark::kSecond);

}  // namespace
