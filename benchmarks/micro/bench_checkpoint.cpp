// SPDX-License-Identifier: MIT
// Checkpoints of the forest + UCT sequential agent at 1k, 10k and 100k stored experiences: the
// time to save (checkpoint_bytes) and load (load_checkpoint_bytes into a fresh agent), the file
// size and the model's estimated in-memory bytes (issue 10: targets at 100k are save < 0.5 s,
// load < 1 s, file < 2x the model's bytes). And the threaded agent while it runs: act() latency
// (p50/p99/max) with checkpoints taken after every act - whole on the action thread, or captured
// there and serialized on a saver thread - against none, and the action thread's checkpoint time,
// at 1k and 10k experiences, the world paced at 100 Hz.
#include <algorithm>
#include <chrono>
#include <cstddef>
#include <future>
#include <map>
#include <memory>
#include <span>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>

#include <rtmba/agent/checkpoint.hpp>
#include <rtmba/agent/texplore.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/stats.hpp>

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
// Seeds `agent` with n random Mountain Car transitions, in batches of `batch_size`.
template <class A>
void seed_random(A& agent, std::size_t n, std::size_t batch_size = kBatch) {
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
    if (batch.size() == batch_size || i + 1 == n) {
      agent.seed(batch);
      batch.clear();
    }
  }
}

const Agent& trained(std::size_t n) {
  static std::map<std::size_t, std::unique_ptr<Agent>> cache;
  auto& slot = cache[n];
  if (!slot) {
    slot = std::make_unique<Agent>(fresh_agent());
    seed_random(*slot, n);
    rtmba::MountainCar env;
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

// The threaded agent at 100 Hz for kPacedActs acts: range(0) experiences seeded before the
// threads start; range(1) 0: no checkpoint, 1: checkpoint_bytes(agent) on the action thread after
// every act, 2: capture_checkpoint() on the action thread after every act whenever the previous
// cut has been serialized, checkpoint_bytes(cut) on a saver thread. Reports act() latency and
// the action thread's checkpoint time (the whole checkpoint, or the capture) in microseconds.
constexpr int kPacedActs = 300;
constexpr std::chrono::milliseconds kPacedPeriod{10};

void BM_ThreadedActDuringCheckpoints(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const auto mode = state.range(1);
  using Clock = std::chrono::steady_clock;
  std::vector<double> act_us;
  std::vector<double> ckpt_us;
  std::size_t bytes = 0;
  for (auto _ : state) {
    rtmba::MountainCar env;
    auto agent = rtmba::make_texplore_threaded(rtmba::describe_task(env), rtmba::TexploreOptions{});
    seed_random(agent, n, n);  // one batch, learned at once: the threads start on first_action
    env.reset();
    std::future<std::size_t> saving;
    auto next_tick = Clock::now();
    rtmba::Action a = agent.first_action(env.sensation());
    for (int i = 0; i < kPacedActs; ++i) {
      next_tick += kPacedPeriod;
      const auto c0 = Clock::now();
      if (mode == 1) {
        const std::vector<std::uint8_t> b = rtmba::checkpoint_bytes(agent);
        bytes = b.size();
        ckpt_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - c0).count());
      } else if (mode == 2 && (!saving.valid() || saving.wait_for(std::chrono::seconds(0)) ==
                                                      std::future_status::ready)) {
        if (saving.valid()) {
          bytes = saving.get();
        }
        auto cut = std::make_shared<
            const rtmba::ThreadedCheckpoint<rtmba::RandomForest, rtmba::UCT<rtmba::RandomForest>>>(
            agent.capture_checkpoint());
        ckpt_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - c0).count());
        saving =
            std::async(std::launch::async, [cut] { return rtmba::checkpoint_bytes(*cut).size(); });
      }
      std::this_thread::sleep_until(next_tick);
      const double r = env.apply(a);
      if (env.terminal()) {
        agent.last_action(r);
        env.reset();
        const auto t0 = Clock::now();
        a = agent.first_action(env.sensation());
        act_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
        continue;
      }
      const auto t0 = Clock::now();
      a = agent.next_action(r, env.sensation());
      act_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    }
    if (saving.valid()) {
      bytes = saving.get();
    }
    agent.stop();
  }
  state.counters["experiences"] = static_cast<double>(n);
  state.counters["act_p50_us"] = rtmba::quantile_in_place(act_us, 0.5);
  state.counters["act_p99_us"] = rtmba::quantile_in_place(act_us, 0.99);
  state.counters["act_max_us"] = *std::max_element(act_us.begin(), act_us.end());
  if (mode != 0) {
    state.counters["checkpoints"] = static_cast<double>(ckpt_us.size());
    state.counters["ckpt_p50_us"] = rtmba::quantile_in_place(ckpt_us, 0.5);
    state.counters["ckpt_p99_us"] = rtmba::quantile_in_place(ckpt_us, 0.99);
    state.counters["ckpt_max_us"] = *std::max_element(ckpt_us.begin(), ckpt_us.end());
    state.counters["file_bytes"] = static_cast<double>(bytes);
  }
}

}  // namespace

BENCHMARK(BM_ThreadedActDuringCheckpoints)
    ->ArgsProduct({{1000, 10000}, {0, 1, 2}})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Save)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Load)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
