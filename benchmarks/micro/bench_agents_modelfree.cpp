// SPDX-License-Identifier: MIT
// Model-free agents on Mountain Car (100 x 100 grid): Q-learning updates per second, and the time
// one Dyna step takes at k = 1000 (model update = append + copy of the ExperienceMemory, the real
// backup, 1000 replayed backups, epsilon-greedy action) for memories of various sizes.
#include <cstdint>
#include <vector>

#include <benchmark/benchmark.h>

#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/model/experience_memory.hpp>
#include <rtmba/model/no_model.hpp>
#include <rtmba/planner/dyna.hpp>
#include <rtmba/planner/q_learning.hpp>

namespace {

using namespace rtmba;

// `n` transitions of Mountain Car from uniformly random states and actions.
std::vector<Experience> random_transitions(std::size_t n, std::uint64_t seed) {
  MountainCar env(MountainCarConfig{});
  Rng rng = make_rng(seed);
  const FeatureBounds b = env.bounds();
  std::vector<Experience> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    State s(2);
    s << uniform(rng, b.min[0], b.max[0] - 0.01), uniform(rng, b.min[1], b.max[1]);
    env.set_state(s);
    const auto a = static_cast<Action>(uniform_index(rng, 3));
    const double r = env.apply(a);
    out.push_back(Experience{s, a, r, env.sensation(), env.terminal()});
  }
  return out;
}

void BM_QLearningObserve(benchmark::State& state) {
  const std::vector<Experience> es = random_transitions(4096, 1);
  QLearning q(MountainCar().state_space(100), 3);
  std::size_t i = 0;
  for (auto _ : state) {
    q.observe(es[i]);
    i = (i + 1) & 4095U;
  }
  benchmark::DoNotOptimize(q.value(es[0].state, 0));
  state.counters["updates"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_QLearningObserve);

// A full agent step (model update, observe, plan, act) plus the environment step.
template <class A>
void run_agent_steps(benchmark::State& state, A& agent, MountainCar& env) {
  Action a = agent.first_action(env.sensation());
  for (auto _ : state) {
    const double r = env.apply(a);
    if (env.terminal()) {
      agent.last_action(r);
      env.reset();
      a = agent.first_action(env.sensation());
    } else {
      a = agent.next_action(r, env.sensation());
    }
  }
  state.counters["steps"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_QLearningAgentStep(benchmark::State& state) {
  MountainCar env(MountainCarConfig{});
  SequentialAgent<NoModel, QLearning> agent(NoModel{}, QLearning(env.state_space(100), 3),
                                            {2, 3, Budget{}, 1});
  agent.seed(env.seed_experiences());
  run_agent_steps(state, agent, env);
}

BENCHMARK(BM_QLearningAgentStep);

// Dyna at k = 1000 with a memory pre-filled with range(0) random transitions.
void BM_DynaAgentStep(benchmark::State& state) {
  MountainCar env(MountainCarConfig{});
  SequentialAgent<ExperienceMemory, Dyna> agent(ExperienceMemory(2, 3),
                                                Dyna(env.state_space(100), 3), {2, 3, Budget{}, 1});
  agent.seed(random_transitions(static_cast<std::size_t>(state.range(0)), 2));
  run_agent_steps(state, agent, env);
  state.counters["backups"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * static_cast<double>(kDefaultDynaBackups),
      benchmark::Counter::kIsRate);
}

BENCHMARK(BM_DynaAgentStep)->Arg(1000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMicrosecond);

// What the threaded agent pays per model update: copying the memory.
void BM_ExperienceMemoryCopy(benchmark::State& state) {
  ExperienceMemory m(2, 3);
  m.update(random_transitions(static_cast<std::size_t>(state.range(0)), 3));
  for (auto _ : state) {
    ExperienceMemory copy = m;
    benchmark::DoNotOptimize(copy.size());
  }
}

BENCHMARK(BM_ExperienceMemoryCopy)->Arg(1000)->Arg(1000000)->Unit(benchmark::kMicrosecond);

}  // namespace
