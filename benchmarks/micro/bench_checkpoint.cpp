// SPDX-License-Identifier: MIT
// Checkpoints of the forest + UCT sequential agent at 1k, 10k and 100k stored experiences: the
// time to save (checkpoint_bytes) and load (load_checkpoint_bytes into a fresh agent), the file
// size and the model's estimated in-memory bytes (issue 10: targets at 100k are save < 0.5 s,
// load < 1 s, file < 2x the model's bytes).
#include <algorithm>
#include <cstddef>
#include <map>
#include <memory>
#include <span>
#include <vector>

#include <benchmark/benchmark.h>

#include <rtmba/agent/checkpoint.hpp>
#include <rtmba/agent/texplore.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/util/random.hpp>

namespace {

using rtmba::Experience;
using Agent = rtmba::SequentialAgent<rtmba::RandomForest, rtmba::UCT<rtmba::RandomForest>>;

constexpr std::size_t kBatch = 100;

Agent fresh_agent() {
  const rtmba::MountainCar env;
  return rtmba::make_texplore_sequential(rtmba::describe_task(env), rtmba::TexploreOptions{},
                                         rtmba::Budget::iterations_only(10));
}

// An agent that has learned n random Mountain Car transitions and planned from a few states,
// built once per process.
const Agent& trained(std::size_t n) {
  static std::map<std::size_t, std::unique_ptr<Agent>> cache;
  auto& slot = cache[n];
  if (!slot) {
    slot = std::make_unique<Agent>(fresh_agent());
    rtmba::MountainCar env;
    rtmba::Rng rng = rtmba::make_rng(1);
    const rtmba::FeatureBounds b = env.bounds();
    std::vector<Experience> batch;
    for (std::size_t i = 0; i < n; ++i) {
      rtmba::State s(2);
      s[0] = rtmba::uniform(rng, b.min[0], b.max[0]);
      s[1] = rtmba::uniform(rng, b.min[1], b.max[1]);
      const auto a = static_cast<rtmba::Action>(rtmba::uniform_index(rng, 3));
      env.set_state(s);
      const double r = env.apply(a);
      batch.push_back(Experience{s, a, r, env.sensation(), env.terminal()});
      if (batch.size() == kBatch || i + 1 == n) {
        slot->seed(batch);
        batch.clear();
      }
    }
    env.reset();
    rtmba::Action act = slot->first_action(env.sensation());
    for (int i = 0; i < 200; ++i) {
      act = slot->next_action(env.apply(act), env.sensation());
    }
  }
  return *slot;
}

void counters(benchmark::State& state, const Agent& agent, std::size_t bytes) {
  const double model_bytes = agent.model().stats().at("model_bytes");
  state.counters["experiences"] = static_cast<double>(state.range(0));
  state.counters["file_bytes"] = static_cast<double>(bytes);
  state.counters["model_bytes"] = model_bytes;
  state.counters["file_over_model"] = static_cast<double>(bytes) / model_bytes;
}

void BM_Save(benchmark::State& state) {
  const Agent& agent = trained(static_cast<std::size_t>(state.range(0)));
  std::size_t bytes = 0;
  for (auto _ : state) {
    const std::vector<std::uint8_t> b = rtmba::checkpoint_bytes(agent);
    bytes = b.size();
    benchmark::DoNotOptimize(b.data());
  }
  counters(state, agent, bytes);
}

void BM_Load(benchmark::State& state) {
  const Agent& agent = trained(static_cast<std::size_t>(state.range(0)));
  const std::vector<std::uint8_t> b = rtmba::checkpoint_bytes(agent);
  Agent target = fresh_agent();
  for (auto _ : state) {
    rtmba::load_checkpoint_bytes(target, b);
    benchmark::DoNotOptimize(&target);
  }
  counters(state, agent, b.size());
}

}  // namespace

BENCHMARK(BM_Save)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Load)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
