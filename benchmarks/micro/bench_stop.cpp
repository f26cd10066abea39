// SPDX-License-Identifier: MIT
//
// How long ThreadedRTMBA::stop() and the destructor take when the background is busy, against
// the 50 ms target (the agent's kStopWait, then detach, documented in threaded_rtmba.hpp):
//   MidUpdate:   the model thread is inside an update() that sleeps 300 ms (it cannot be
//                interrupted, so stop() must detach it rather than wait);
//   MidPlanStep: the planning thread is inside a plan_step() that sleeps 100 ms (the detach
//                path for a planner).
// Each benchmark is one run (Iterations(1)) of `runs` fresh agents: start, wait until the slow
// call is in progress (a condition variable, no sleep), then time stop() (what = 0) or the
// destructor (what = 1). Counters, in milliseconds: p50_ms, p99_ms, max_ms (the library's
// nearest-rank rule, rtmba::summarize_latencies), target_ms = 50 and over_target (runs slower
// than the target). Before it returns, each benchmark waits for the detached calls to finish,
// so one benchmark's stragglers do not load the next.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>

#include <rtmba/agent/threaded_rtmba.hpp>
#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/stats.hpp>

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kTargetMs = 50.0;
constexpr auto kUpdateTime = std::chrono::milliseconds(300);
constexpr auto kPlanStepTime = std::chrono::milliseconds(100);
constexpr auto kFastPlanStep = std::chrono::microseconds(200);

// What the slow calls report, shared by every copy of the model and planner of one agent (and
// outliving the agent: detached calls finish after it is gone).
struct Probe {
  std::mutex mu;
  std::condition_variable cv;
  int in_progress = 0;  // guarded by mu: slow calls running now
  int started = 0;      // guarded by mu: slow calls begun

  void begin() {
    {
      std::lock_guard lk(mu);
      ++in_progress;
      ++started;
    }
    cv.notify_all();
  }

  void end() {
    {
      std::lock_guard lk(mu);
      --in_progress;
    }
    cv.notify_all();
  }

  // Blocks until a slow call has begun.
  void wait_started() {
    std::unique_lock lk(mu);
    cv.wait(lk, [&] { return started > 0; });
  }

  // Blocks until no slow call runs.
  void wait_idle() {
    std::unique_lock lk(mu);
    cv.wait(lk, [&] { return in_progress == 0; });
  }
};

// A model whose update() sleeps kUpdateTime when `slow`.
struct SleepyModel {
  std::shared_ptr<Probe> probe;
  bool slow = false;

  bool update(std::span<const rtmba::Experience> /*batch*/) {
    if (slow) {
      probe->begin();
      std::this_thread::sleep_for(kUpdateTime);
      probe->end();
    }
    return true;
  }

  [[nodiscard]] rtmba::Prediction predict(const rtmba::State& s, rtmba::Action /*a*/) const {
    return rtmba::Prediction{{rtmba::Transition{s, 1.0}}, 0.0, 0.0, 1.0, true};
  }

  [[nodiscard]] rtmba::Outcome sample(const rtmba::State& s,
                                      rtmba::Action /*a*/,
                                      rtmba::Rng& /*rng*/) const {
    return rtmba::Outcome{s, 0.0, false};
  }

  [[nodiscard]] rtmba::Stats stats() const { return {}; }
};

static_assert(rtmba::Model<SleepyModel>);

// A planner whose plan_step() sleeps kPlanStepTime when `slow`, else kFastPlanStep (so an idle
// planning thread does not take a core from the model thread).
struct SleepyPlanner {
  std::shared_ptr<Probe> probe;
  bool slow = false;
  std::shared_ptr<const SleepyModel> model;

  void set_model(std::shared_ptr<const SleepyModel> m) { model = std::move(m); }

  void plan_step(const rtmba::State& /*from*/, rtmba::Rng& /*rng*/) {
    if (slow) {
      probe->begin();
      std::this_thread::sleep_for(kPlanStepTime);
      probe->end();
    } else {
      std::this_thread::sleep_for(kFastPlanStep);
    }
  }

  rtmba::PlanReport plan(const rtmba::State& from, const rtmba::Budget& budget, rtmba::Rng& rng) {
    const std::int64_t n = budget.iterations.value_or(1);
    for (std::int64_t i = 0; i < n; ++i) {
      plan_step(from, rng);
    }
    return {n, false};
  }

  [[nodiscard]] rtmba::Action best_action(const rtmba::State& /*s*/) const { return 0; }

  [[nodiscard]] rtmba::Action select_action(const rtmba::State& /*s*/, rtmba::Rng& /*rng*/) const {
    return 0;
  }

  void observe(const rtmba::Experience& /*e*/) {}

  [[nodiscard]] rtmba::Stats stats() const { return {}; }
};

static_assert(rtmba::PlannerFor<SleepyPlanner, SleepyModel>);

using Agent = rtmba::ThreadedRTMBA<SleepyModel, SleepyPlanner>;

rtmba::State state_at(double x) {
  rtmba::State s(1);
  s[0] = x;
  return s;
}

// One run: a fresh agent whose model (slow_update) or planner (!slow_update) is slow; waits
// until the slow call has begun, then returns the milliseconds stop() (or, with destroy, the
// destructor) took. The detached slow call may still be running when it returns: `probe` tells
// when it is done.
double one_run(bool slow_update, bool destroy, const std::shared_ptr<Probe>& probe) {
  rtmba::ThreadedConfig cfg;
  cfg.num_features = 1;
  cfg.num_actions = 1;
  cfg.planner_threads = 1;
  std::optional<Agent> agent;
  agent.emplace(SleepyModel{probe, slow_update}, SleepyPlanner{probe, !slow_update, nullptr}, cfg);
  agent->first_action(state_at(0.0));  // starts the threads
  if (slow_update) {
    agent->next_action(-1.0, state_at(1.0));  // one experience: the model thread updates
  }
  probe->wait_started();
  const auto t0 = Clock::now();
  if (destroy) {
    agent.reset();
  } else {
    agent->stop();
  }
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  agent.reset();  // after stop() the threads are gone or detached: quick, and untimed
  return ms;
}

void BM_Stop(benchmark::State& state, bool slow_update) {
  const int runs = static_cast<int>(state.range(0));
  const bool destroy = state.range(1) != 0;
  for (auto _ : state) {
    std::vector<double> ms;
    std::vector<std::shared_ptr<Probe>> probes;
    for (int i = 0; i < runs; ++i) {
      probes.push_back(std::make_shared<Probe>());
      ms.push_back(one_run(slow_update, destroy, probes.back()));
    }
    for (const auto& p : probes) {  // the detached calls finish (they sleep: no CPU meanwhile)
      p->wait_idle();
    }
    int over = 0;
    for (const double m : ms) {
      over += m > kTargetMs ? 1 : 0;
    }
    const rtmba::LatencySummary s = rtmba::summarize_latencies(ms);
    state.counters["runs"] = static_cast<double>(s.count);
    state.counters["p50_ms"] = s.p50;
    state.counters["p99_ms"] = s.p99;
    state.counters["max_ms"] = s.max;
    state.counters["target_ms"] = kTargetMs;
    state.counters["over_target"] = over;
  }
}

void BM_StopMidUpdate(benchmark::State& state) {
  BM_Stop(state, true);
}

void BM_StopMidPlanStep(benchmark::State& state) {
  BM_Stop(state, false);
}

// what: 0 = stop(), 1 = the destructor.
BENCHMARK(BM_StopMidUpdate)
    ->ArgNames({"runs", "what"})
    ->Args({20, 0})
    ->Args({20, 1})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

BENCHMARK(BM_StopMidPlanStep)
    ->ArgNames({"runs", "what"})
    ->Args({20, 0})
    ->Args({20, 1})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace
