// SPDX-License-Identifier: MIT
// Planners on Mountain Car with a 100 x 100 grid (issue 4): UCT rollouts per second, copying a
// planned UCT, one value iteration sweep, value iteration to convergence, and re-planning after
// one new experience.
// Each on an exact deterministic Mountain Car model (docs/reference.md#mountain-car written as a
// Model) and on a RandomForest learned from 5000 random transitions.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <benchmark/benchmark.h>

#include <rtmba/concepts.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/planner/value_iteration.hpp>
#include <rtmba/util/random.hpp>

namespace {

using rtmba::Action;
using rtmba::Experience;
using rtmba::State;

constexpr int kBins = 100;               // the paper's 100 x 100 discretization
constexpr std::size_t kTraining = 5000;  // random transitions the forest learns from

// The deterministic Mountain Car dynamics (docs/reference.md#mountain-car) as an exact model.
struct ExactMountainCar {
  static rtmba::Outcome step(const State& s, Action a) {
    double vel = s[1] + 0.001 * (a - 1) - 0.0025 * std::cos(3.0 * s[0]);
    vel = std::clamp(vel, -0.07, 0.07);
    double pos = s[0] + vel;
    if (pos < -1.2 && vel < 0.0) {
      vel = 0.0;
    }
    pos = std::clamp(pos, -1.2, 0.6);
    State n(2);
    n << pos, vel;
    const bool goal = pos >= 0.6;
    return {n, goal ? 0.0 : -1.0, goal};
  }

  bool update(std::span<const Experience> /*batch*/) { return false; }

  rtmba::Prediction predict(const State& s, Action a) const {
    const rtmba::Outcome o = step(s, a);
    rtmba::Prediction p;
    p.known = true;
    p.confidence = 1.0;
    p.reward = o.reward;
    p.termination = o.terminal ? 1.0 : 0.0;
    if (!o.terminal) {
      p.outcomes.push_back({o.next, 1.0});
    }
    return p;
  }

  rtmba::Outcome sample(const State& s, Action a, rtmba::Rng& /*rng*/) const { return step(s, a); }

  rtmba::Stats stats() const { return {}; }
};

static_assert(rtmba::Model<ExactMountainCar>);

State start() {
  State s(2);
  s << -0.5, 0.0;
  return s;
}

std::vector<Experience> random_transitions(std::size_t n, std::uint64_t seed) {
  rtmba::Rng rng = rtmba::make_rng(seed);
  std::vector<Experience> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    State s(2);
    s << rtmba::uniform(rng, -1.2, 0.6), rtmba::uniform(rng, -0.07, 0.07);
    const auto a = static_cast<Action>(rtmba::uniform_index(rng, 3));
    const rtmba::Outcome o = ExactMountainCar::step(s, a);
    out.push_back(Experience{s, a, o.reward, o.next, o.terminal});
  }
  return out;
}

const rtmba::RandomForest& learned_forest() {
  static const rtmba::RandomForest forest = [] {
    rtmba::MountainCar env;
    rtmba::RandomForest f(2, 3, env.bounds(), env.reward_range());
    const auto data = random_transitions(kTraining, 1);
    f.update(data);
    return f;
  }();
  return forest;
}

template <class M>
std::shared_ptr<const M> model();

template <>
std::shared_ptr<const ExactMountainCar> model<ExactMountainCar>() {
  return std::make_shared<const ExactMountainCar>();
}

template <>
std::shared_ptr<const rtmba::RandomForest> model<rtmba::RandomForest>() {
  return std::make_shared<const rtmba::RandomForest>(learned_forest());
}

rtmba::StateSpace grid() {
  return rtmba::MountainCar().state_space(kBins);
}

template <class M>
void BM_UCT_Rollouts(benchmark::State& state) {
  rtmba::MountainCar env;
  rtmba::UCT<M> uct(grid(), 3, env.reward_range(), rtmba::UCTConfig{});
  uct.set_model(model<M>());
  rtmba::Rng rng = rtmba::make_rng(7);
  const State s = start();
  for (auto _ : state) {
    uct.plan_step(s, rng);
  }
  const rtmba::Stats st = uct.stats();
  state.counters["rollouts"] = benchmark::Counter(st.at("rollouts"), benchmark::Counter::kIsRate);
  state.counters["model_samples"] =
      benchmark::Counter(st.at("rollout_steps"), benchmark::Counter::kIsRate);
  state.counters["steps_per_rollout"] = st.at("rollout_steps") / st.at("rollouts");
  state.counters["table_cells"] = st.at("table_cells");
}

// Copying a UCT after 2000 rollouts from the start (its table cell by cell, each under its stripe).
void BM_UCT_Copy(benchmark::State& state) {
  rtmba::MountainCar env;
  rtmba::UCT<ExactMountainCar> uct(grid(), 3, env.reward_range(), rtmba::UCTConfig{});
  uct.set_model(model<ExactMountainCar>());
  rtmba::Rng rng = rtmba::make_rng(7);
  uct.plan(start(), rtmba::Budget::iterations_only(2000), rng);
  for (auto _ : state) {
    rtmba::UCT<ExactMountainCar> copy(uct);
    benchmark::DoNotOptimize(copy);
  }
  state.counters["table_cells"] = uct.stats().at("table_cells");
}

// One sweep over the states reachable from the start, with the predictions already cached.
template <class M>
void BM_VI_Sweep(benchmark::State& state) {
  rtmba::ValueIteration<M> vi(grid(), 3);
  vi.set_model(model<M>());
  rtmba::Rng rng = rtmba::make_rng(7);
  const State s = start();
  vi.plan_step(s, rng);  // queries the model at every reachable cell once
  for (auto _ : state) {
    vi.plan_step(s, rng);
  }
  const rtmba::Stats st = vi.stats();
  state.counters["states"] = st.at("states");
  state.counters["sweeps"] = benchmark::Counter(st.at("sweeps"), benchmark::Counter::kIsRate);
}

// Value iteration from scratch to convergence (tolerance 1e-4), model queries included.
template <class M>
void BM_VI_Converge(benchmark::State& state) {
  const auto m = model<M>();
  const State s = start();
  double sweeps = 0.0;
  double queries = 0.0;
  double states = 0.0;
  for (auto _ : state) {
    rtmba::ValueIteration<M> vi(grid(), 3);
    vi.set_model(m);
    rtmba::Rng rng = rtmba::make_rng(7);
    const rtmba::PlanReport r = vi.plan(s, rtmba::Budget::iterations_only(500000), rng);
    benchmark::DoNotOptimize(r);
    const rtmba::Stats st = vi.stats();
    sweeps = st.at("sweeps");
    queries = st.at("model_queries");
    states = st.at("states");
  }
  state.counters["sweeps"] = sweeps;
  state.counters["model_queries"] = queries;
  state.counters["states"] = states;
}

// A converged planner gets a forest that learned one more experience: the time to re-plan to
// convergence (re-querying only the cells the update changed), without the model update itself.
void BM_VI_ReplanAfterOneExperience_Forest(benchmark::State& state) {
  const rtmba::RandomForest& base = learned_forest();
  rtmba::ValueIteration<rtmba::RandomForest> vi(grid(), 3);
  rtmba::Rng rng = rtmba::make_rng(7);
  const State s = start();
  vi.set_model(std::make_shared<const rtmba::RandomForest>(base));
  vi.plan(s, rtmba::Budget::iterations_only(500000), rng);
  auto current = std::make_shared<rtmba::RandomForest>(base);
  const auto extra = random_transitions(100000, 2);
  std::size_t next = 0;
  double queries_before = vi.stats().at("model_queries");
  double requeried = 0.0;
  double sweeps = 0.0;
  std::int64_t replans = 0;
  for (auto _ : state) {
    state.PauseTiming();
    auto updated = std::make_shared<rtmba::RandomForest>(*current);
    updated->update(std::span<const Experience>(&extra[next++ % extra.size()], 1));
    current = updated;
    const double sweeps_before = vi.stats().at("sweeps");
    state.ResumeTiming();
    vi.set_model(updated);
    vi.plan(s, rtmba::Budget::iterations_only(500000), rng);
    state.PauseTiming();
    const rtmba::Stats st = vi.stats();
    requeried += st.at("model_queries") - queries_before;
    queries_before = st.at("model_queries");
    sweeps += st.at("sweeps") - sweeps_before;
    ++replans;
    state.ResumeTiming();
  }
  state.counters["requeried_per_replan"] = requeried / static_cast<double>(replans);
  state.counters["sweeps_per_replan"] = sweeps / static_cast<double>(replans);
  state.counters["states"] = vi.stats().at("states");
}

}  // namespace

BENCHMARK_TEMPLATE(BM_UCT_Rollouts, ExactMountainCar)->Name("UCT_Rollouts/exact");
BENCHMARK_TEMPLATE(BM_UCT_Rollouts, rtmba::RandomForest)->Name("UCT_Rollouts/forest");
BENCHMARK(BM_UCT_Copy)->Name("UCT_Copy/exact")->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_VI_Sweep, ExactMountainCar)
    ->Name("VI_Sweep/exact")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_VI_Sweep, rtmba::RandomForest)
    ->Name("VI_Sweep/forest")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_VI_Converge, ExactMountainCar)
    ->Name("VI_Converge/exact")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_VI_Converge, rtmba::RandomForest)
    ->Name("VI_Converge/forest")
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_VI_ReplanAfterOneExperience_Forest)
    ->Name("VI_ReplanAfterOneExperience/forest")
    ->Unit(benchmark::kMillisecond);
