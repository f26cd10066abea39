// SPDX-License-Identifier: MIT
//
// act() latency of ThreadedRTMBA<RandomForest, UCT> on deterministic Mountain Car while its model
// thread and planning thread(s) run flat out, beside the step time of SequentialAgent with the
// same model and planner (model update + UCT for 1/100 s + act). Each benchmark is one run
// (Iterations(1)); every call's latency is recorded and the percentiles are counters in
// microseconds: p50_us, p99_us, p999_us, max_us.
//   Threaded/unpaced: 100,000 calls back to back.
//   Threaded/paced:   2,000 calls at 100 Hz (20 s of wall time); 1,000 calls at 100 Hz with the
//                     background threads not lowered and with SCHED_IDLE, for comparison.
//   NoiseFloor:       the same loop around a call that does nothing (the machine's own jitter),
//                     alone and (load:1) beside a ThreadedRTMBA planning in the background.
//   Sequential:       300 steps, each planning for 0.01 s (the 100 Hz budget).

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <optional>
#include <span>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>

#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/agent/threaded_rtmba.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/stats.hpp>

namespace {

using Clock = std::chrono::steady_clock;

// The pacing period of a benchmark argument in Hz (0: unpaced).
Clock::duration period_of(std::int64_t hz) {
  return hz > 0 ? std::chrono::duration_cast<Clock::duration>(
                      std::chrono::duration<double>(1.0 / static_cast<double>(hz)))
                : Clock::duration::zero();
}

using Forest = rtmba::RandomForest;
using Planner = rtmba::UCT<Forest>;

constexpr int kBins = 100;          // the paper's 100 x 100 Mountain Car grid
constexpr std::uint64_t kSeed = 1;  // agent, forest and UCT seed

Forest make_forest(const rtmba::MountainCar& env) {
  rtmba::RandomForestConfig cfg;
  cfg.seed = kSeed;
  return Forest(2, rtmba::MountainCar::kNumActions, env.bounds(), env.reward_range(), cfg);
}

Planner make_uct(const rtmba::MountainCar& env) {
  rtmba::UCTConfig cfg;
  cfg.seed = kSeed;
  return Planner(rtmba::StateSpace::uniform(env.bounds(), kBins), rtmba::MountainCar::kNumActions,
                 env.reward_range(), cfg);
}

// Drives `agent` on `env` for `calls` actions, one every `period` (zero: back to back, with
// `untimed_work` of busy time between calls), and returns each call's latency in nanoseconds.
template <class A>
std::vector<double> drive(A& agent,
                          rtmba::MountainCar& env,
                          int calls,
                          Clock::duration period,
                          Clock::duration untimed_work = Clock::duration::zero()) {
  std::vector<double> latency;
  latency.reserve(static_cast<std::size_t>(calls));
  agent.seed(env.seed_experiences());
  auto next_tick = Clock::now();
  bool in_episode = false;
  int episode_steps = 0;
  rtmba::Action a = 0;
  for (int i = 0; i < calls; ++i) {
    if (period.count() > 0) {
      next_tick += period;
      std::this_thread::sleep_until(next_tick);
    }
    for (const auto until = Clock::now() + untimed_work; Clock::now() < until;) {
    }
    double reward = 0.0;
    bool terminal = false;
    if (in_episode) {  // the world's step is not part of the agent's latency
      reward = env.apply(a);
      terminal = env.terminal();
      ++episode_steps;
    }
    // Only the agent's calls are timed, not the world's reset and sensation (read before the
    // clock starts, as the runner does).
    Clock::duration spent{};
    if (terminal) {  // one sample: last_action + the next episode's first_action
      const auto t0 = Clock::now();
      agent.last_action(reward);
      spent = Clock::now() - t0;
      env.reset();
      in_episode = false;
      episode_steps = 0;
    }
    const rtmba::State s = env.sensation();
    const auto t0 = Clock::now();
    a = in_episode ? agent.next_action(reward, s) : agent.first_action(s);
    spent += Clock::now() - t0;
    in_episode = true;
    latency.push_back(std::chrono::duration<double, std::nano>(spent).count());
    if (episode_steps >= env.max_steps()) {  // the episode cap: start afresh
      env.reset();
      in_episode = false;
      episode_steps = 0;
    }
  }
  return latency;
}

// The percentiles by the library's rule (rtmba::summarize_latencies, nearest rank), so the
// benchmark's figures and the agents' own latency stats mean the same thing.
void report(benchmark::State& state, std::vector<double> latency) {
  const rtmba::LatencySummary s = rtmba::summarize_latencies(latency);
  state.counters["calls"] = static_cast<double>(s.count);
  state.counters["p50_us"] = s.p50 / 1e3;
  state.counters["p99_us"] = s.p99 / 1e3;
  state.counters["p999_us"] = s.p999 / 1e3;
  state.counters["max_us"] = s.max / 1e3;
}

void BM_ThreadedAct(benchmark::State& state) {
  const int calls = static_cast<int>(state.range(0));
  const auto hz = state.range(1);
  const Clock::duration period = period_of(hz);
  for (auto _ : state) {
    rtmba::MountainCar env;
    rtmba::ThreadedConfig cfg;
    cfg.num_features = 2;
    cfg.num_actions = rtmba::MountainCar::kNumActions;
    cfg.seed = kSeed;
    cfg.planner_threads = static_cast<int>(state.range(2));
    cfg.lower_priority = state.range(3) != 0;
    cfg.background_policy =
        state.range(3) == 2 ? rtmba::BackgroundPolicy::kIdle : rtmba::BackgroundPolicy::kBatch;
    rtmba::ThreadedRTMBA<Forest, Planner> agent(make_forest(env), make_uct(env), cfg);
    std::vector<double> latency = drive(agent, env, calls, period);
    const rtmba::Stats stats = agent.stats();
    // Let the model thread catch up before the next benchmark (an unpaced run queues a lot).
    const auto t0 = Clock::now();
    const bool caught_up = agent.wait_learned(std::chrono::seconds(120));
    state.counters["catch_up_s"] = std::chrono::duration<double>(Clock::now() - t0).count();
    state.counters["caught_up"] = caught_up ? 1.0 : 0.0;
    agent.stop();
    report(state, std::move(latency));
    state.counters["plan_steps"] = stats.at("plan_steps");
    state.counters["model_versions"] = stats.at("model_versions");
    state.counters["experiences_learned"] = stats.at("experiences_learned");
    state.counters["priority_lowered"] = stats.at("priority_lowered");
  }
}

// priority: 0 = background threads not lowered, 1 = SCHED_BATCH + nice 10 (the default),
// 2 = SCHED_IDLE.
BENCHMARK(BM_ThreadedAct)
    ->ArgNames({"calls", "hz", "planners", "priority"})
    ->Args({100000, 0, 1, 1})
    ->Args({2000, 100, 1, 1})
    ->Args({1000, 100, 1, 0})
    ->Args({1000, 100, 1, 2})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

// The machine's noise floor: the same loop and clock reads around a call that does nothing. The
// unpaced variant spends 5 us between calls, as the unpaced threaded run does (100,000 calls in
// about 0.5 s), so that it runs as long and meets the same preemptions of a busy thread.
struct NullAgent {
  void seed(std::span<const rtmba::Experience> /*seeds*/) {}

  rtmba::Action first_action(const rtmba::State& s) { return benchmark::DoNotOptimize(s), 0; }

  rtmba::Action next_action(double /*r*/, const rtmba::State& s) {
    return benchmark::DoNotOptimize(s), 0;
  }

  void last_action(double /*r*/) {}
};

void BM_NoiseFloor(benchmark::State& state) {
  const auto hz = state.range(1);
  const Clock::duration period = period_of(hz);
  for (auto _ : state) {
    rtmba::MountainCar env;
    // load: a ThreadedRTMBA planning flat out (and learning) in the background meanwhile.
    std::optional<rtmba::ThreadedRTMBA<Forest, Planner>> background;
    if (state.range(2) != 0) {
      rtmba::MountainCar other;
      rtmba::ThreadedConfig cfg;
      cfg.num_features = 2;
      cfg.num_actions = rtmba::MountainCar::kNumActions;
      cfg.seed = kSeed;
      background.emplace(make_forest(other), make_uct(other), cfg);
      background->seed(other.seed_experiences());
      background->first_action(other.sensation());
    }
    NullAgent agent;
    const auto work =
        hz > 0 ? Clock::duration::zero()
               : std::chrono::duration_cast<Clock::duration>(std::chrono::microseconds(5));
    report(state, drive(agent, env, static_cast<int>(state.range(0)), period, work));
  }
}

BENCHMARK(BM_NoiseFloor)
    ->ArgNames({"calls", "hz", "load"})
    ->Args({100000, 0, 0})
    ->Args({100000, 0, 1})
    ->Args({1000, 100, 0})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

void BM_SequentialStep(benchmark::State& state) {
  const int calls = static_cast<int>(state.range(0));
  for (auto _ : state) {
    rtmba::MountainCar env;
    rtmba::SequentialAgent<Forest, Planner> agent(
        make_forest(env), make_uct(env),
        rtmba::SequentialAgentConfig{2, rtmba::MountainCar::kNumActions,
                                     rtmba::Budget::seconds(0.01), kSeed});
    report(state, drive(agent, env, calls, Clock::duration::zero()));
  }
}

BENCHMARK(BM_SequentialStep)
    ->ArgNames({"calls"})
    ->Arg(300)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace
