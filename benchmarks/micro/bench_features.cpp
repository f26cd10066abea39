// SPDX-License-Identifier: MIT
// What TEXPLORE's parts cost as the state grows: at 2, 4, 6, 10 and 14 features (the planar arm
// of benchmarks/features/arm.hpp with 1, 2, 3, 5 and 7 joints, 2J + 1 actions, the default grid
// of default_grid_bins()), over a random forest learned from kTraining random transitions:
//   BM_PlanStep:    one UCT rollout (UCT::plan_step from the arm's start), and the value table's
//                   memory per cell held after kRollouts rollouts, from the planner's own
//                   counters (table_bytes less an empty table's, over table_cells).
//   BM_ModelUpdate: one model update as the model thread does it: copy the forest and learn one
//                   new experience.
//   BM_ThreadedAct: act() of ThreadedRTMBA (next_action) while its model and planning threads
//                   run, `calls` calls at 1 kHz on the arm; p50_us, p99_us, max_us and the ratio
//                   p99 / p99 at 2 features of the same run (p99_vs_2f).
// benchmarks/features/scaling.sh runs the table (benchmarks/features/results/scaling.md); the
// smoke test runs only the short act() runs. Timings are never pass/fail.
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>

#include <rtmba/agent/texplore.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/stats.hpp>

#include "../features/arm.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using Forest = rtmba::RandomForest;
using Planner = rtmba::UCT<Forest>;

constexpr std::size_t kTraining = 2000;   // random transitions the forest learns from
constexpr std::int64_t kRollouts = 2000;  // rollouts of BM_PlanStep
constexpr std::uint64_t kSeed = 1;

features::Arm arm(int nf) {
  return features::Arm(features::ArmConfig{.joints = nf / 2, .seed = kSeed});
}

rtmba::TaskDescription task(const features::Arm& env) {
  const int nf = env.bounds().num_features();
  return rtmba::describe_task(
      env, rtmba::StateSpace::uniform(env.bounds(), rtmba::default_grid_bins(nf)));
}

// A transition from a uniformly random state of the arm's bounds.
rtmba::Experience random_transition(const features::Arm& env, rtmba::Rng& rng) {
  const rtmba::FeatureBounds b = env.bounds();
  rtmba::State s(b.num_features());
  for (int f = 0; f < b.num_features(); ++f) {
    s[f] = rtmba::uniform(rng, b.min[f], b.max[f]);
  }
  const auto a = static_cast<rtmba::Action>(rtmba::uniform_index(rng, env.num_actions()));
  rtmba::State n = features::Arm::step(s, a, env.joints());
  const bool goal = env.distance(n) <= features::Arm::kGoalRadius;
  return rtmba::Experience{s, a, -1.0, n, goal};
}

Forest learned_forest(const features::Arm& env, const rtmba::TaskDescription& t) {
  Forest f = rtmba::make_texplore_model(t, rtmba::TexploreOptions::paper());
  rtmba::Rng rng = rtmba::make_rng(kSeed);
  std::vector<rtmba::Experience> data;
  data.reserve(kTraining);
  for (std::size_t i = 0; i < kTraining; ++i) {
    data.push_back(random_transition(env, rng));
  }
  f.update(data);
  return f;
}

void BM_PlanStep(benchmark::State& st) {
  const int nf = static_cast<int>(st.range(0));
  features::Arm env = arm(nf);
  const rtmba::TaskDescription t = task(env);
  const auto model = std::make_shared<const Forest>(learned_forest(env, t));
  const Planner empty = rtmba::make_texplore_planner<Forest>(t, rtmba::TexploreOptions::paper());
  Planner uct = rtmba::make_texplore_planner<Forest>(t, rtmba::TexploreOptions::paper());
  uct.set_model(model);
  rtmba::Rng rng = rtmba::make_rng(kSeed);
  const rtmba::State from = env.sensation();
  for (auto _ : st) {
    uct.plan_step(from, rng);
  }
  const rtmba::Stats s = uct.stats();
  const double cells = s.at("table_cells");
  st.counters["table_cells"] = cells;
  st.counters["bytes_per_cell"] =
      cells > 0 ? (s.at("table_bytes") - empty.stats().at("table_bytes")) / cells : 0.0;
  st.counters["bins"] = rtmba::default_grid_bins(nf);
  st.counters["actions"] = env.num_actions();
}

void BM_ModelUpdate(benchmark::State& st) {
  const int nf = static_cast<int>(st.range(0));
  features::Arm env = arm(nf);
  const rtmba::TaskDescription t = task(env);
  const Forest base = learned_forest(env, t);
  rtmba::Rng rng = rtmba::make_rng(kSeed + 1);
  for (auto _ : st) {
    const rtmba::Experience e = random_transition(env, rng);
    Forest next = base;  // the model thread's copy of the published snapshot
    benchmark::DoNotOptimize(next.update(std::span<const rtmba::Experience>(&e, 1)));
  }
  st.counters["experiences"] = static_cast<double>(kTraining);
}

// The p99 of the 2-feature run, per call count, for the ratio (the runs go in argument order,
// 2 features first).
std::map<std::int64_t, double>& p99_at_2() {
  static std::map<std::int64_t, double> m;
  return m;
}

void BM_ThreadedAct(benchmark::State& st) {
  const int nf = static_cast<int>(st.range(0));
  const int calls = static_cast<int>(st.range(1));
  const auto period = std::chrono::microseconds(1000);
  for (auto _ : st) {
    features::Arm env = arm(nf);
    const rtmba::TaskDescription t = task(env);
    rtmba::TexploreOptions o = rtmba::TexploreOptions::paper();
    o.seed = kSeed;
    auto agent = rtmba::make_texplore_threaded(t, o);
    std::vector<double> latency;
    latency.reserve(static_cast<std::size_t>(calls));
    bool in_episode = false;
    int steps = 0;
    rtmba::Action a = 0;
    auto next_tick = Clock::now();
    for (int i = 0; i < calls; ++i) {
      next_tick += period;
      std::this_thread::sleep_until(next_tick);
      double reward = 0.0;
      if (in_episode) {  // the world's step is not part of the agent's latency
        reward = env.apply(a);
        ++steps;
      }
      if (in_episode && (env.terminal() || steps >= env.max_steps())) {
        if (env.terminal()) {
          agent.last_action(reward);
        }
        env.reset();
        in_episode = false;
        steps = 0;
      }
      const rtmba::State s = env.sensation();
      const auto t0 = Clock::now();
      a = in_episode ? agent.next_action(reward, s) : agent.first_action(s);
      latency.push_back(std::chrono::duration<double, std::nano>(Clock::now() - t0).count());
      in_episode = true;
    }
    const rtmba::Stats stats = agent.stats();
    agent.stop();
    const rtmba::LatencySummary l = rtmba::summarize_latencies(latency);
    st.counters["p50_us"] = l.p50 / 1e3;
    st.counters["p99_us"] = l.p99 / 1e3;
    st.counters["max_us"] = l.max / 1e3;
    st.counters["plan_steps"] = stats.at("plan_steps");
    st.counters["model_versions"] = stats.at("model_versions");
    if (nf == 2) {
      p99_at_2()[calls] = l.p99;
    }
    const auto it = p99_at_2().find(calls);
    st.counters["p99_vs_2f"] = it != p99_at_2().end() && it->second > 0 ? l.p99 / it->second : 0;
  }
}

void features_list(benchmark::internal::Benchmark* b) {
  for (const int f : {2, 4, 6, 10, 14}) {
    b->Arg(f);
  }
}

}  // namespace

BENCHMARK(BM_PlanStep)->Apply(features_list)->Iterations(kRollouts)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ModelUpdate)->Apply(features_list)->Iterations(50)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ThreadedAct)
    ->ArgNames({"features", "calls"})
    ->ArgsProduct({{2, 4, 6, 10, 14}, {300, 5000}})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);
