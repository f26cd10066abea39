// SPDX-License-Identifier: MIT
// Jitter of the real-time clock's period (BasicRealTime::set_period_jitter), on a virtual time
// source so the periods are exact.
#include <chrono>
#include <cstdint>
#include <optional>
#include <set>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/experiment/runner.hpp>

#include "experiment/chain_env.hpp"
#include "experiment/virtual_time.hpp"

using namespace rtmba;
using rtmba::test::ChainEnv;
using rtmba::test::VirtualTime;

namespace {

using VirtualRealTime = BasicRealTime<VirtualTime>;

// Answers at once (on the world's thread), always right.
struct InstantAgent {
  static constexpr bool kAnswersAtOnce = true;

  void seed(std::span<const Experience> /*s*/) {}

  Action first_action(const State& /*s*/) { return 1; }

  Action next_action(double /*r*/, const State& /*s*/) { return 1; }

  void last_action(double /*r*/) {}

  [[nodiscard]] Stats stats() const { return {}; }
};

// The virtual time of every step.
struct TickLog {
  VirtualTime time;
  std::vector<VirtualTime::Clock::time_point> at;

  void on_step(const StepRecord& /*r*/) { at.push_back(time.now()); }
};

}  // namespace

TEST_CASE("clock: period jitter draws each period within the fraction of the nominal one",
          "[experiment][clock]") {
  VirtualRealTime clock(20.0, 1.0, VirtualTime{});
  const auto nominal = clock.period();
  CHECK(clock.next_period() == nominal);  // off by default: nothing drawn
  CHECK_FALSE(clock.max_period_jitter().has_value());
  clock.set_period_jitter(0.2, 7);
  double lo = 2.0;
  double hi = 0.0;
  double sum = 0.0;
  constexpr int kN = 5000;
  for (int i = 0; i < kN; ++i) {
    const double ratio = std::chrono::duration<double>(clock.next_period()).count() /
                         std::chrono::duration<double>(nominal).count();
    lo = std::min(lo, ratio);
    hi = std::max(hi, ratio);
    sum += ratio;
  }
  CHECK(lo >= 0.8);
  CHECK(hi < 1.2);
  CHECK(lo < 0.81);  // uniform: both ends are reached
  CHECK(hi > 1.19);
  CHECK(sum / kN == Approx(1.0).margin(0.005));
  REQUIRE(clock.max_period_jitter().has_value());
  CHECK(*clock.max_period_jitter() <= 0.2);
  CHECK(*clock.max_period_jitter() > 0.19);
  CHECK_THROWS_WITH(clock.set_period_jitter(1.0, 7),
                    "RealTime: period_jitter is 1, expected a value in [0, 1)");
}

TEST_CASE("clock: the real-time runner ticks on the jittered periods and records the largest",
          "[experiment][clock]") {
  const auto run = [](double jitter, std::uint64_t seed) {
    VirtualTime time;
    VirtualRealTime clock(20.0, 1.0, time);
    if (jitter > 0.0) {
      clock.set_period_jitter(jitter, seed);
    }
    ChainEnv env(100, 30);
    InstantAgent agent;
    TickLog log{time, {}};
    const auto recs = run_episodes(env, agent, RunnerConfig{1, 0, std::nullopt, false}, log, clock);
    std::vector<double> periods_ms;
    for (std::size_t i = 1; i < log.at.size(); ++i) {
      periods_ms.push_back(
          std::chrono::duration<double, std::milli>(log.at[i] - log.at[i - 1]).count());
    }
    return std::make_pair(recs.front(), periods_ms);
  };
  const auto [clean, clean_periods] = run(0.0, 0);
  CHECK_FALSE(clean.max_period_jitter.has_value());
  for (const double p : clean_periods) {
    CHECK(p == Approx(50.0));
  }
  const auto [jittered, periods] = run(0.1, 3);
  REQUIRE(periods.size() == 29);
  std::set<double> distinct;
  for (const double p : periods) {
    CHECK(p >= 45.0 - 1e-6);
    CHECK(p <= 55.0 + 1e-6);
    distinct.insert(p);
  }
  CHECK(distinct.size() > 20);
  REQUIRE(jittered.max_period_jitter.has_value());
  CHECK(*jittered.max_period_jitter > 0.0);
  CHECK(*jittered.max_period_jitter <= 0.1);
  CHECK(jittered.steps == 30);
  // The same seed, the same periods.
  CHECK(run(0.1, 3).second == periods);
}
