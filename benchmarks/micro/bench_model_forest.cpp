// SPDX-License-Identifier: MIT
// RandomForest on Mountain Car at 1k, 10k and 100k stored experiences: batch update (10, 100),
// predict, sample, copy, and memory per experience (issue 3); and beside it the M5 model trees'
// forest (M5Forest, `--model m5tree`) on the same experiences (issue 30).
#include <algorithm>
#include <cstddef>
#include <map>
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>

#include <rtmba/env/mountain_car.hpp>
#include <rtmba/model/m5_forest.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/util/random.hpp>

namespace {

using rtmba::Experience;
using rtmba::M5Forest;
using rtmba::RandomForest;

constexpr std::size_t kBuildBatch = 100;     // batch size used to grow the base models
constexpr std::size_t kStreamBatches = 200;  // distinct batches an update benchmark cycles over

std::vector<Experience> transitions(std::size_t n, std::uint64_t seed) {
  rtmba::MountainCar env;
  rtmba::Rng rng = rtmba::make_rng(seed);
  const rtmba::FeatureBounds b = env.bounds();
  std::vector<Experience> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    rtmba::State s(2);
    s[0] = rtmba::uniform(rng, b.min[0], b.max[0]);
    s[1] = rtmba::uniform(rng, b.min[1], b.max[1]);
    const auto a = static_cast<rtmba::Action>(rtmba::uniform_index(rng, 3));
    env.set_state(s);
    const double r = env.apply(a);
    out.push_back(Experience{s, a, r, env.sensation(), env.terminal()});
  }
  return out;
}

// The base model with n experiences, built once per process (the 100k one takes a while): both
// models in batches of kBuildBatch, so the M5 trees are grown as a running agent grows them
// (incrementally: leaves refitted and rebuilt, subtrees rebuilt when they grew 4x).
template <class M>
const M& base_model(std::size_t n) {
  static std::map<std::size_t, std::unique_ptr<M>> cache;
  auto& slot = cache[n];
  if (!slot) {
    rtmba::MountainCar env;
    slot = std::make_unique<M>(2, 3, env.bounds(), env.reward_range());
    const auto data = transitions(n, 1);
    const std::size_t step = kBuildBatch;
    for (std::size_t i = 0; i < n; i += step) {
      slot->update(std::span<const Experience>(data).subspan(i, std::min(step, n - i)));
    }
  }
  return *slot;
}

template <class M>
void add_size_counters(benchmark::State& state, const M& m) {
  const rtmba::Stats s = m.stats();
  state.counters["experiences"] = s.at("model_experiences");
  state.counters["nodes"] = s.at("model_nodes");
  state.counters["bytes_per_exp"] = s.at("model_bytes") / s.at("model_experiences");
}

// Adds one batch (of range(1) experiences) to a model holding range(0): consecutive fresh
// batches until the model has grown by about 10% (at most kStreamBatches), then restarts from a
// copy of the base model (untimed). The mean thus includes the occasional larger rebuild while
// the model stays near its nominal size.
template <class M>
void BM_Update(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const auto batch = static_cast<std::size_t>(state.range(1));
  const M& base = base_model<M>(n);
  const std::size_t cycle = std::clamp<std::size_t>(n / 10 / batch, 1, kStreamBatches);
  const auto stream = transitions(batch * cycle, 2);
  M m = base;
  std::size_t k = 0;
  for (auto _ : state) {
    if (k == cycle) {
      state.PauseTiming();
      m = base;
      k = 0;
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(
        m.update(std::span<const Experience>(stream).subspan(k * batch, batch)));
    ++k;
  }
  state.counters["exp_per_s"] = benchmark::Counter(static_cast<double>(state.iterations() * batch),
                                                   benchmark::Counter::kIsRate);
  add_size_counters(state, base);
}

template <class M>
void BM_Predict(benchmark::State& state) {
  const M& m = base_model<M>(static_cast<std::size_t>(state.range(0)));
  const auto probes = transitions(1024, 3);
  std::size_t k = 0;
  double outcomes = 0.0;
  for (auto _ : state) {
    const Experience& e = probes[k++ & 1023U];
    const rtmba::Prediction p = m.predict(e.state, e.action);
    outcomes += static_cast<double>(p.outcomes.size());
    benchmark::DoNotOptimize(p);
  }
  state.counters["outcomes"] = outcomes / static_cast<double>(state.iterations());
}

template <class M>
void BM_Sample(benchmark::State& state) {
  const M& m = base_model<M>(static_cast<std::size_t>(state.range(0)));
  const auto probes = transitions(1024, 4);
  rtmba::Rng rng = rtmba::make_rng(5);
  std::size_t k = 0;
  for (auto _ : state) {
    const Experience& e = probes[k++ & 1023U];
    benchmark::DoNotOptimize(m.sample(e.state, e.action, rng));
  }
}

template <class M>
void BM_Copy(benchmark::State& state) {
  const M& m = base_model<M>(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) {
    M copy = m;
    benchmark::DoNotOptimize(copy);
  }
  add_size_counters(state, m);
}

}  // namespace

BENCHMARK_TEMPLATE(BM_Update, RandomForest)
    ->ArgsProduct({{1000, 10000, 100000}, {10, 100}})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Update, M5Forest)
    ->ArgsProduct({{1000, 10000, 100000}, {10, 100}})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Predict, RandomForest)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(BM_Predict, M5Forest)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(BM_Sample, RandomForest)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(BM_Sample, M5Forest)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(BM_Copy, RandomForest)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Copy, M5Forest)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kMicrosecond);
