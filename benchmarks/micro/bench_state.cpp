// SPDX-License-Identifier: MIT
//
// The cost of rtmba::State, the value every model, planner and agent passes around: construct,
// copy-construct, copy-assign (same size), move, and read every feature by index, at 2 features
// (Mountain Car), 4 (the car), 14 (a 7-joint arm's angles and velocities: still inline) and 20
// (past the inline capacity: on the heap). BM_StateVectorCopy copies a std::vector of 64 states,
// as a model's experience store or a planner's rollout path does.

#include <utility>
#include <vector>

#include <benchmark/benchmark.h>

#include <rtmba/types.hpp>

namespace {

using rtmba::State;

// A state of `n` features with distinct values, so that nothing folds them into a constant.
State make_state(State::Index n) {
  State s(n);
  for (State::Index i = 0; i < n; ++i) {
    s[i] = 0.25 * static_cast<double>(i) - 1.0;
  }
  return s;
}

void BM_StateConstruct(benchmark::State& state) {
  const auto n = static_cast<State::Index>(state.range(0));
  benchmark::DoNotOptimize(n);
  for (auto _ : state) {
    State s(n);
    benchmark::DoNotOptimize(s.data());
    benchmark::ClobberMemory();
  }
}

void BM_StateCopy(benchmark::State& state) {
  const State src = make_state(state.range(0));
  for (auto _ : state) {
    benchmark::DoNotOptimize(src.data());
    State copy(src);
    benchmark::DoNotOptimize(copy.data());
    benchmark::ClobberMemory();
  }
}

void BM_StateCopyAssign(benchmark::State& state) {
  const State src = make_state(state.range(0));
  State dst(state.range(0));
  for (auto _ : state) {
    benchmark::DoNotOptimize(src.data());
    dst = src;
    benchmark::DoNotOptimize(dst.data());
    benchmark::ClobberMemory();
  }
}

void BM_StateMove(benchmark::State& state) {
  State a = make_state(state.range(0));
  for (auto _ : state) {
    State b(std::move(a));
    benchmark::DoNotOptimize(b.data());
    a = std::move(b);
    benchmark::DoNotOptimize(a.data());
    benchmark::ClobberMemory();
  }
}

void BM_StateIndex(benchmark::State& state) {
  const State s = make_state(state.range(0));
  for (auto _ : state) {
    benchmark::DoNotOptimize(s.data());
    double sum = 0.0;
    for (State::Index i = 0; i < s.size(); ++i) {
      sum += s[i];
    }
    benchmark::DoNotOptimize(sum);
  }
}

void BM_StateVectorCopy(benchmark::State& state) {
  const std::vector<State> src(64, make_state(state.range(0)));
  for (auto _ : state) {
    std::vector<State> copy(src);
    benchmark::DoNotOptimize(copy.data());
    benchmark::ClobberMemory();
  }
}

void features(benchmark::internal::Benchmark* b) {
  b->ArgName("features")->Arg(2)->Arg(4)->Arg(14)->Arg(20);
}

BENCHMARK(BM_StateConstruct)->Apply(features);
BENCHMARK(BM_StateCopy)->Apply(features);
BENCHMARK(BM_StateCopyAssign)->Apply(features);
BENCHMARK(BM_StateMove)->Apply(features);
BENCHMARK(BM_StateIndex)->Apply(features);
BENCHMARK(BM_StateVectorCopy)->Apply(features);

}  // namespace
