// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Fake models and planners for the ThreadedRTMBA plumbing and stress tests, and their
/// shared config and timing helpers. Each experience the tests produce carries its sequence
/// number as its reward, so a model or planner can check cheaply that it sees every experience
/// exactly once and in order.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <future>
#include <memory>
#include <mutex>
#include <span>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <rtmba/agent/threaded_rtmba.hpp>
#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/random.hpp>

#include "support/support.hpp"

using rtmba::test::st;

namespace rtmba::test {

/// @brief How long a test waits for the background threads before it fails (a timeout only).
inline constexpr auto kWait = std::chrono::seconds(30);
/// @brief The agent's target for stop(), the destructor and act() during an update is 50 ms
/// (stop() waits kStopWait = 20 ms at most). Tests allow 200 ms so that a loaded machine or a
/// sanitizer does not fail them, which still fails any implementation that waits for the
/// 400-500 ms updates of the plumbing tests; the measured figures are in the benchmarks.
inline constexpr double kPromptMs = 200.0;

/// @brief The tests' agent config: one feature, three actions.
inline ThreadedConfig config(int planner_threads = 1, std::uint64_t seed = 7) {
  ThreadedConfig c;
  c.num_features = 1;
  c.num_actions = 3;
  c.seed = seed;
  c.planner_threads = planner_threads;
  return c;
}

/// @brief Milliseconds since `t0`.
inline double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

/// @brief Behaviour shared by every copy of a FakeModel (update calls are counted across copies).
struct Probe {
  std::chrono::microseconds update_time{0};  // each update sleeps this long
  int spin_iterations = 0;                   // and then burns this much CPU
  int throw_every = 0;                       // the k-th, 2k-th... update call throws (0: never)
  bool always_throw = false;

  std::mutex mu;
  std::condition_variable cv;
  int calls = 0;           // guarded by mu
  bool in_update = false;  // guarded by mu
  bool hold = false;       // guarded by mu: while set, an update that starts waits at the gate
  int held = 0;            // guarded by mu: updates waiting at the gate now

  /// Closes the gate: every update that starts from now on waits until release().
  void close_gate() {
    std::lock_guard lk(mu);
    hold = true;
  }

  /// Opens the gate and lets the updates waiting at it go on.
  void release() {
    {
      std::lock_guard lk(mu);
      hold = false;
    }
    cv.notify_all();
  }

  /// Waits until an update is waiting at the closed gate (so it is certainly in progress).
  bool wait_held(std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    std::unique_lock lk(mu);
    return cv.wait_for(lk, timeout, [&] { return held > 0; });
  }

  /// Waits until `calls >= n` (or the timeout); returns whether it happened.
  bool wait_calls(int n, std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    std::unique_lock lk(mu);
    return cv.wait_for(lk, timeout, [&] { return calls >= n; });
  }

  /// The number of update calls so far.
  int calls_now() {
    std::lock_guard lk(mu);
    return calls;
  }

  /// Waits until an update is in progress.
  bool wait_in_update(std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    std::unique_lock lk(mu);
    return cv.wait_for(lk, timeout, [&] { return in_update; });
  }
};

/// @brief Counts experiences and checks their order through their rewards (0, 1, 2, ...).
struct FakeModel {
  std::shared_ptr<Probe> probe = std::make_shared<Probe>();
  std::uint64_t count = 0;         // experiences learned
  std::uint64_t order_errors = 0;  // experiences whose reward was not `count`
  std::uint64_t updates = 0;       // successful updates of this lineage
  bool keep_log = false;
  std::vector<Experience> log;  // every experience, if keep_log
  /// Shared by every copy; its deleter runs when the last copy is gone (see released_signal).
  std::shared_ptr<void> lifetime;

  bool update(std::span<const Experience> batch) {
    int call = 0;
    {
      std::lock_guard lk(probe->mu);
      call = ++probe->calls;
      probe->in_update = true;
    }
    probe->cv.notify_all();
    {
      std::unique_lock lk(probe->mu);
      if (probe->hold) {
        ++probe->held;
        probe->cv.notify_all();
        probe->cv.wait(lk, [&] { return !probe->hold; });
        --probe->held;
      }
    }
    if (probe->update_time.count() > 0) {
      std::this_thread::sleep_for(probe->update_time);
    }
    volatile double sink = 0.0;
    for (int i = 0; i < probe->spin_iterations; ++i) {
      sink = sink + static_cast<double>(i);
    }
    {
      std::lock_guard lk(probe->mu);
      probe->in_update = false;
    }
    if (probe->always_throw || (probe->throw_every > 0 && call % probe->throw_every == 0)) {
      throw std::runtime_error("FakeModel: update " + std::to_string(call) + " fails");
    }
    for (const Experience& e : batch) {
      if (e.reward != static_cast<double>(count)) {
        ++order_errors;
      }
      ++count;
      if (keep_log) {
        log.push_back(e);
      }
    }
    ++updates;
    return true;
  }

  [[nodiscard]] Prediction predict(const State& s, Action /*a*/) const {
    return Prediction{{Transition{s, 1.0}}, 0.0, 0.0, 1.0, true};
  }

  [[nodiscard]] Outcome sample(const State& s, Action /*a*/, Rng& /*rng*/) const {
    return Outcome{s, 0.0, false};
  }

  [[nodiscard]] Stats stats() const { return {{"experiences", static_cast<double>(count)}}; }
};

static_assert(Model<FakeModel>);

/// @brief Gives `model` a lifetime token and returns a future that becomes ready when the last
/// copy of `model` (the test's, the agent's, every published snapshot) has been destroyed.
inline std::future<void> released_signal(FakeModel& model) {
  auto done = std::make_shared<std::promise<void>>();
  std::future<void> f = done->get_future();
  model.lifetime = std::shared_ptr<void>(nullptr, [done](void*) { done->set_value(); });
  return f;
}

/// @brief Counts plan steps across every copy of a planner, for tests that wait for progress.
struct StepSignal {
  std::mutex mu;
  std::condition_variable cv;
  std::uint64_t steps = 0;  // guarded by mu

  void add() {
    {
      std::lock_guard lk(mu);
      ++steps;
    }
    cv.notify_all();
  }

  /// Waits until `steps >= n` (or the timeout); returns whether it happened.
  bool wait_steps(std::uint64_t n, std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    std::unique_lock lk(mu);
    return cv.wait_for(lk, timeout, [&] { return steps >= n; });
  }
};

/// @brief A rendezvous of `parties` plan steps: the first `parties` callers wait inside their
/// step until all of them have arrived (or kWait has passed), so steps that can overlap must.
struct Rendezvous {
  explicit Rendezvous(int n) : parties(n) {}

  const int parties;
  std::mutex mu;
  std::condition_variable cv;
  int arrived = 0;  // guarded by mu

  void arrive() {
    std::unique_lock lk(mu);
    if (arrived >= parties) {
      return;
    }
    ++arrived;
    cv.notify_all();
    cv.wait_for(lk, kWait, [&] { return arrived >= parties; });
  }

  /// Waits until every party has arrived (or the timeout); returns whether it happened.
  bool wait_met(std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    std::unique_lock lk(mu);
    return cv.wait_for(lk, timeout, [&] { return arrived >= parties; });
  }
};

/// @brief A planner without concurrency traits: every call is serialized by the agent, so plain
/// fields are enough and ThreadSanitizer flags any call the agent fails to serialize.
struct SerialPlanner {
  int num_actions = 3;
  std::chrono::microseconds step_time{0};
  std::shared_ptr<const FakeModel> model;
  std::vector<std::uint64_t> seen_counts;  // model->count of every snapshot received
  std::uint64_t observed = 0;
  std::uint64_t observe_order_errors = 0;
  std::uint64_t steps = 0;
  std::uint64_t attempts = 0;  // plan_step calls, successful or not
  bool throw_in_plan_step = false;
  std::uint64_t steps_without_model = 0;
  std::uint64_t steps_without_state = 0;  // plan steps from a state that is not one feature
  double checksum = 0.0;
  std::shared_ptr<StepSignal> signal = std::make_shared<StepSignal>();
  std::shared_ptr<std::atomic<int>> inside = std::make_shared<std::atomic<int>>(0);
  std::shared_ptr<std::atomic<int>> max_inside = std::make_shared<std::atomic<int>>(0);
  /// When set, each plan step waits at this gate while it is closed (Probe::close_gate()).
  std::shared_ptr<Probe> step_gate;

  void set_model(std::shared_ptr<const FakeModel> m) {
    seen_counts.push_back(m->count);
    model = std::move(m);
  }

  void plan_step(const State& from, Rng& rng) {
    ++attempts;
    if (throw_in_plan_step) {
      throw std::runtime_error("SerialPlanner: plan_step fails");
    }
    const int now = inside->fetch_add(1) + 1;
    int prev = max_inside->load();
    while (now > prev && !max_inside->compare_exchange_weak(prev, now)) {
    }
    if (!model) {
      ++steps_without_model;
    }
    if (step_time.count() > 0) {
      std::this_thread::sleep_for(step_time);
    }
    if (step_gate) {
      std::unique_lock lk(step_gate->mu);
      if (step_gate->hold) {
        ++step_gate->held;
        step_gate->cv.notify_all();
        step_gate->cv.wait(lk, [&] { return !step_gate->hold; });
        --step_gate->held;
      }
    }
    if (from.size() != 1) {
      ++steps_without_state;
    } else {
      checksum += from[0] * uniform01(rng);
    }
    ++steps;
    inside->fetch_sub(1);
    signal->add();
  }

  PlanReport plan(const State& from, const Budget& budget, Rng& rng) {
    const std::int64_t n = budget.iterations.value_or(1);
    for (std::int64_t i = 0; i < n; ++i) {
      plan_step(from, rng);
    }
    return {n, false};
  }

  [[nodiscard]] Action best_action(const State& s) const {
    return static_cast<Action>(static_cast<std::int64_t>(std::abs(s[0])) % num_actions);
  }

  [[nodiscard]] Action select_action(const State& s, Rng& /*rng*/) const { return best_action(s); }

  void observe(const Experience& e) {
    if (e.reward != static_cast<double>(observed)) {
      ++observe_order_errors;
    }
    ++observed;
  }

  [[nodiscard]] Stats stats() const { return {{"steps", static_cast<double>(steps)}}; }
};

static_assert(PlannerFor<SerialPlanner, FakeModel>);
static_assert(!kConcurrentPlanner<SerialPlanner>);

/// @brief A planner declaring kConcurrentQueries and kParallelPlanSteps: per-state locks over a
/// small value table and atomics for its counters.
struct ParallelPlanner {
  static constexpr bool kConcurrentQueries = true;
  static constexpr bool kParallelPlanSteps = true;
  static constexpr int kStates = 16;
  static constexpr int kActions = 3;

  struct Cell {
    std::mutex mu;
    double q[kActions] = {0.0, 0.0, 0.0};  // guarded by mu
  };

  std::chrono::microseconds step_time{0};
  std::shared_ptr<Cell[]> table{new Cell[kStates]};
  std::shared_ptr<const FakeModel> model;  // written by set_model only (exclusive)
  std::uint64_t observed = 0;              // written by observe only (exclusive)
  std::uint64_t observe_order_errors = 0;
  std::shared_ptr<std::atomic<std::uint64_t>> steps =
      std::make_shared<std::atomic<std::uint64_t>>(0);
  std::shared_ptr<std::atomic<int>> inside = std::make_shared<std::atomic<int>>(0);
  std::shared_ptr<std::atomic<int>> max_inside = std::make_shared<std::atomic<int>>(0);
  std::shared_ptr<Rendezvous> meet;  // if set, the first meet->parties steps wait for each other

  static int index(const State& s) {
    return static_cast<int>(static_cast<std::int64_t>(std::abs(s[0])) % kStates);
  }

  void set_model(std::shared_ptr<const FakeModel> m) { model = std::move(m); }

  void plan_step(const State& from, Rng& rng) {
    const int now = inside->fetch_add(1) + 1;
    int prev = max_inside->load();
    while (now > prev && !max_inside->compare_exchange_weak(prev, now)) {
    }
    if (meet) {
      meet->arrive();
    }
    if (step_time.count() > 0) {
      std::this_thread::sleep_for(step_time);
    }
    Cell& c = table[static_cast<std::size_t>(index(from))];
    const auto a = static_cast<std::size_t>(uniform_index(rng, kActions));
    {
      std::lock_guard lk(c.mu);
      c.q[a] += model ? 1.0 : 0.0;  // reading model here is safe: set_model is exclusive
    }
    steps->fetch_add(1);
    inside->fetch_sub(1);
  }

  PlanReport plan(const State& from, const Budget& budget, Rng& rng) {
    const std::int64_t n = budget.iterations.value_or(1);
    for (std::int64_t i = 0; i < n; ++i) {
      plan_step(from, rng);
    }
    return {n, false};
  }

  [[nodiscard]] Action best_action(const State& s) const {
    Cell& c = table[static_cast<std::size_t>(index(s))];
    std::lock_guard lk(c.mu);
    int best = 0;
    for (int a = 1; a < kActions; ++a) {
      if (c.q[a] > c.q[best]) {
        best = a;
      }
    }
    return best;
  }

  [[nodiscard]] Action select_action(const State& s, Rng& /*rng*/) const { return best_action(s); }

  void observe(const Experience& e) {
    if (e.reward != static_cast<double>(observed)) {
      ++observe_order_errors;
    }
    ++observed;
  }

  [[nodiscard]] Stats stats() const { return {{"steps", static_cast<double>(steps->load())}}; }
};

static_assert(PlannerFor<ParallelPlanner, FakeModel>);
static_assert(kConcurrentPlanner<ParallelPlanner> && kParallelPlanner<ParallelPlanner>);

/// @brief Drives an agent through `steps` actions in episodes of `episode` steps, with rewards
/// 0, 1, 2... continuing from `*next_reward`; returns the number of experiences appended.
template <class A>
std::uint64_t drive(A& agent, int steps, int episode, std::uint64_t* next_reward) {
  std::uint64_t appended = 0;
  int t = 0;
  while (t < steps) {
    agent.first_action(st(static_cast<double>(t)));
    ++t;
    for (int k = 1; k < episode && t < steps; ++k, ++t) {
      agent.next_action(static_cast<double>((*next_reward)++), st(static_cast<double>(t)));
      ++appended;
    }
    agent.last_action(static_cast<double>((*next_reward)++));
    ++appended;
  }
  return appended;
}

/// @brief Polls `holds()` every millisecond until it is true or kWait has passed; returns its
/// last value. For outcomes that depend on scheduling: on a loaded machine a background thread
/// may not have run at all by the time the action thread is done, so a test that checks that it
/// worked waits for the work rather than assuming it happened.
template <class Predicate>
bool wait_until(Predicate holds) {
  const auto deadline = std::chrono::steady_clock::now() + kWait;
  while (!holds()) {
    if (std::chrono::steady_clock::now() > deadline) {
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

/// @brief Waits (wait_until) until the agent's statistic `key` reaches `at_least`.
template <class A>
bool wait_stat(const A& agent, const std::string& key, double at_least) {
  return wait_until([&] { return agent.stats().at(key) >= at_least; });
}

}  // namespace rtmba::test
