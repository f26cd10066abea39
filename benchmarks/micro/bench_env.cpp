// SPDX-License-Identifier: MIT
//
// Environment steps per second: Mountain Car (deterministic, stochastic) and the car (pedal
// actions with and without brake lag, and the direct pedal command), plus the PID controller
// closing the loop on the car.

#include <cstdint>

#include <benchmark/benchmark.h>

#include <rtmba/agent/pid_controller.hpp>
#include <rtmba/env/car_velocity.hpp>
#include <rtmba/env/mountain_car.hpp>

namespace {

using rtmba::Action;

void BM_MountainCarStep(benchmark::State& state) {
  rtmba::MountainCar env({.stochastic = state.range(0) != 0, .seed = 1});
  std::int64_t steps = 0;
  double total = 0.0;
  for (auto _ : state) {
    total += env.apply(static_cast<Action>(steps % 3));
    if (env.terminal()) {
      env.reset();
    }
    ++steps;
  }
  benchmark::DoNotOptimize(total);
  state.counters["steps"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_MountainCarStep)->ArgName("stochastic")->Arg(0)->Arg(1);

void BM_MountainCarStepAndSense(benchmark::State& state) {
  rtmba::MountainCar env({.stochastic = true, .seed = 1});
  std::int64_t steps = 0;
  for (auto _ : state) {
    env.apply(static_cast<Action>(steps % 3));
    rtmba::State s = env.sensation();
    benchmark::DoNotOptimize(s);
    if (env.terminal()) {
      env.reset();
    }
    ++steps;
  }
  state.counters["steps"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_MountainCarStepAndSense);

void BM_CarStep(benchmark::State& state) {
  rtmba::CarVelocity env({.task = rtmba::CarTask::kRandom, .brake_lag = state.range(0) != 0});
  std::int64_t steps = 0;
  double total = 0.0;
  for (auto _ : state) {
    total += env.apply(static_cast<Action>(steps % 5));
    if (++steps % env.max_steps() == 0) {
      env.reset();
    }
  }
  benchmark::DoNotOptimize(total);
  state.counters["steps"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_CarStep)->ArgName("lag")->Arg(0)->Arg(1);

void BM_CarPidClosedLoop(benchmark::State& state) {
  const bool direct = state.range(0) != 0;
  rtmba::CarVelocity env({.task = rtmba::CarTask::kRandom});
  rtmba::PidController pid(direct ? rtmba::PidConfig::tuned_direct() : rtmba::PidConfig{});
  std::int64_t steps = 0;
  double total = 0.0;
  Action a = pid.first_action(env.sensation());
  for (auto _ : state) {
    if (direct) {
      const auto [thr, brk] = pid.pedals(env.sensation());
      total += env.apply_pedals(thr, brk);
    } else {
      total += env.apply(a);
      a = pid.next_action(0.0, env.sensation());
    }
    if (++steps % env.max_steps() == 0) {
      env.reset();
      a = pid.first_action(env.sensation());
    }
  }
  benchmark::DoNotOptimize(total);
  state.counters["steps"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_CarPidClosedLoop)->ArgName("direct")->Arg(0)->Arg(1);

}  // namespace
