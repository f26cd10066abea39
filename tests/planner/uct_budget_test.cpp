// SPDX-License-Identifier: MIT
// UCT's time budget from above: plan(s, Budget::seconds(t), rng) returns within t plus one
// rollout plus scheduling slack, and a larger budget buys more rollouts.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <span>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/concepts.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>

#include "support/support.hpp"

using namespace rtmba;
using rtmba::test::st;

namespace {

using Clock = std::chrono::steady_clock;

// A random walk on [0, 1] that never ends, with reward s: every rollout runs the full
// max_depth + 1 samples, so rollouts cost about the same and are long enough to time.
struct EndlessWalk {
  static constexpr int kActions = 2;

  static StateSpace space() { return StateSpace({Axis{0.0, 1.0, 50}}); }

  static RewardRange rewards() { return {0.0, 1.0}; }

  bool update(std::span<const Experience> /*batch*/) { return false; }

  Prediction predict(const State& s, Action /*a*/) const {
    Prediction p;
    p.known = true;
    p.confidence = 1.0;
    p.reward = s[0];
    p.outcomes.push_back({s, 1.0});
    return p;
  }

  Outcome sample(const State& s, Action a, Rng& rng) const {
    const double step = (a == 0 ? 0.01 : -0.01) + uniform(rng, -0.05, 0.05);
    return {st(std::clamp(s[0] + step, 0.0, 1.0)), s[0], false};
  }

  Stats stats() const { return {}; }
};

static_assert(Model<EndlessWalk>);

UCT<EndlessWalk> walk_planner(std::int64_t max_rollouts) {
  UCTConfig cfg;
  cfg.gamma = 0.95;
  cfg.seed = 3;
  cfg.max_rollouts_per_plan = max_rollouts;
  UCT<EndlessWalk> uct(EndlessWalk::space(), EndlessWalk::kActions, EndlessWalk::rewards(), cfg);
  uct.set_model(std::make_shared<const EndlessWalk>());
  return uct;
}

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The rollout time on this machine and build (Debug, sanitizers, a loaded machine all change
// it): {worst, median} of 200 single-rollout plans of a fresh planner (the first rollouts also
// grow the table, so the worst is pessimistic).
std::pair<double, double> rollout_seconds() {
  auto probe = walk_planner(1);
  Rng rng = make_rng(1);
  std::vector<double> rollout;
  for (int i = 0; i < 200; ++i) {
    const auto t0 = Clock::now();
    REQUIRE(probe.plan(st(0.5), Budget::iterations_only(1), rng).iterations == 1);
    rollout.push_back(seconds_since(t0));
  }
  std::sort(rollout.begin(), rollout.end());
  return {rollout.back(), rollout[rollout.size() / 2]};
}

}  // namespace

TEST_CASE("UCT: plan() with a time budget returns within the budget plus one rollout",
          "[planner][uct]") {
  const auto [worst_rollout, median_rollout] = rollout_seconds();

  // The bound. plan() reads the clock after each rollout and stops once t has elapsed, so it
  // overshoots t by at most the rollout in progress (worst_rollout) plus the time its thread is
  // not running: on a shared 2-core machine under a sanitizer a thread can wait for the CPU for
  // several scheduler slices, for which 250 ms is generous. A UCT that ignored the time limit
  // would run the rollout cap, set here to 10 times the bound's worth of median rollouts, so it
  // would overshoot by far more than the margin (and stop there, so the test ends).
  constexpr double kBudget = 0.05;
  constexpr double kSchedulingSlack = 0.25;
  const double bound = kBudget + worst_rollout + kSchedulingSlack;
  const auto cap = static_cast<std::int64_t>(std::ceil(10.0 * bound / median_rollout)) + 1000;
  CAPTURE(worst_rollout, median_rollout, bound, cap);

  auto uct = walk_planner(cap);
  Rng rng = make_rng(2);
  for (int run = 0; run < 3; ++run) {
    CAPTURE(run);
    const auto t0 = Clock::now();
    const PlanReport r = uct.plan(st(0.5), Budget::seconds(kBudget), rng);
    const double elapsed = seconds_since(t0);
    CAPTURE(elapsed, r.iterations);
    REQUIRE(elapsed < bound);
    CHECK(elapsed >= kBudget);  // it used the budget: it stopped on time, not on the cap
    CHECK(r.iterations >= 1);
    CHECK(r.iterations < cap);
  }
}

TEST_CASE("UCT: a larger time budget does more rollouts", "[planner][uct]") {
  // 5 times the time: the larger budget does fewer rollouts only if its thread lost more than
  // 200 ms of its 250 ms to other work while the smaller one lost nothing. The cap (10 times
  // the larger budget's worth of median rollouts) is out of reach of a UCT that keeps to its
  // budgets; one that ignored them would do the cap twice and fail here.
  const double median_rollout = rollout_seconds().second;
  const auto cap = static_cast<std::int64_t>(std::ceil(10.0 * 0.25 / median_rollout)) + 1000;
  CAPTURE(median_rollout, cap);
  auto uct = walk_planner(cap);
  Rng rng = make_rng(4);
  const PlanReport small = uct.plan(st(0.5), Budget::seconds(0.05), rng);
  const PlanReport large = uct.plan(st(0.5), Budget::seconds(0.25), rng);
  CAPTURE(small.iterations, large.iterations);
  CHECK(small.iterations >= 1);
  CHECK(large.iterations > small.iterations);
  CHECK(large.iterations < cap);
  CHECK(uct.stats().at("rollouts") == static_cast<double>(small.iterations + large.iterations));
}
