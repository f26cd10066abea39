// SPDX-License-Identifier: MIT
// The fault wrapper (rtmba/env/faults.hpp): sensor noise, an observation delay and dropped
// readings over any Environment, with fixed seeds.
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/faults.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/experiment/runner.hpp>
#include <rtmba/util/binary_io.hpp>

#include "experiment/chain_env.hpp"

using namespace rtmba;
using rtmba::test::ChainEnv;

namespace {

// Two features that never change, (1, -2), within [-10, 10] and [-4, 0]; never terminal.
struct ConstantEnv {
  [[nodiscard]] State sensation() const {
    State s(2);
    s << 1.0, -2.0;
    return s;
  }

  double apply(Action /*a*/) { return 0.0; }

  [[nodiscard]] bool terminal() const { return false; }

  void reset() {}

  [[nodiscard]] int num_actions() const { return 1; }

  [[nodiscard]] FeatureBounds bounds() const {
    FeatureBounds b{State(2), State(2)};
    b.min << -10.0, -4.0;
    b.max << 10.0, 0.0;
    return b;
  }

  [[nodiscard]] RewardRange reward_range() const { return {0.0, 0.0}; }

  [[nodiscard]] int max_steps() const { return 100; }

  std::vector<Experience> seed_experiences() { return {}; }
};

static_assert(Environment<Faulty<ConstantEnv>>);
static_assert(Environment<Faulty<MountainCar>>);

// Right at every step.
struct RightAgent {
  void seed(std::span<const Experience> /*s*/) {}

  Action first_action(const State& /*s*/) { return 1; }

  Action next_action(double /*r*/, const State& /*s*/) { return 1; }

  void last_action(double /*r*/) {}

  [[nodiscard]] Stats stats() const { return {}; }
};

}  // namespace

TEST_CASE("faults: sensor noise has the standard deviation asked for, per feature",
          "[env][faults]") {
  // 0.05 of the ranges 20 and 4: sigma 1 and 0.2.
  Faulty env(ConstantEnv{}, FaultConfig{.noise_fraction = 0.05, .seed = 3});
  constexpr int kN = 20000;
  double sum[2] = {0, 0};
  double sq[2] = {0, 0};
  double hi = -1e9;
  for (int i = 0; i < kN; ++i) {
    static_cast<void>(env.apply(0));
    const State s = env.sensation();
    for (int f = 0; f < 2; ++f) {
      sum[f] += s[f];
      sq[f] += s[f] * s[f];
    }
    hi = std::max(hi, s[1]);
  }
  const double mean0 = sum[0] / kN;
  const double mean1 = sum[1] / kN;
  CHECK(mean0 == Approx(1.0).margin(0.03));
  CHECK(mean1 == Approx(-2.0).margin(0.006));
  CHECK(std::sqrt(sq[0] / kN - mean0 * mean0) == Approx(1.0).epsilon(0.03));
  CHECK(std::sqrt(sq[1] / kN - mean1 * mean1) == Approx(0.2).epsilon(0.03));
  CHECK(hi < -1.0);

  // A reading beyond the bounds saturates there, as a real sensor's does.
  Faulty loud(ConstantEnv{}, FaultConfig{.noise_fraction = 1.0, .seed = 3});
  int at_bound = 0;
  for (int i = 0; i < 200; ++i) {
    static_cast<void>(loud.apply(0));
    const State s = loud.sensation();
    CHECK(s[1] >= -4.0);
    CHECK(s[1] <= 0.0);
    at_bound += s[1] == 0.0 || s[1] == -4.0 ? 1 : 0;
  }
  CHECK(at_bound > 50);  // sigma 4 around -2: most readings are past a bound

  // Per-feature sigmas: the first feature exact, the second noisy.
  Faulty per(ConstantEnv{}, FaultConfig{.noise_sigma = {0.0, 0.5}, .seed = 3});
  static_cast<void>(per.apply(0));
  CHECK(per.sensation()[0] == 1.0);
  CHECK(per.sensation()[1] != -2.0);

  // The same seed gives the same readings; another seed others.
  Faulty a(ConstantEnv{}, FaultConfig{.noise_fraction = 0.05, .seed = 3});
  Faulty b(ConstantEnv{}, FaultConfig{.noise_fraction = 0.05, .seed = 4});
  Faulty a2(ConstantEnv{}, FaultConfig{.noise_fraction = 0.05, .seed = 3});
  static_cast<void>(a.apply(0));
  static_cast<void>(b.apply(0));
  static_cast<void>(a2.apply(0));
  CHECK(a.sensation() == a2.sensation());
  CHECK(a.sensation() != b.sensation());
}

TEST_CASE("faults: an observation delay of k shows the state of exactly k ticks ago",
          "[env][faults]") {
  for (const int k : {0, 1, 3}) {
    CAPTURE(k);
    Faulty env(ChainEnv(100, 50), FaultConfig{.delay = k});
    CHECK(env.sensation()[0] == 0.0);
    for (int t = 1; t <= 20; ++t) {
      CHECK(env.apply(1) == -1.0);  // rewards are the true ones
      CHECK(env.inner().sensation()[0] == t);
      CHECK(env.sensation()[0] == std::max(0, t - k));
    }
    env.reset();  // the line is refilled with the start state
    static_cast<void>(env.apply(1));
    CHECK(env.sensation()[0] == (k == 0 ? 1.0 : 0.0));
    CHECK(env.dropped_readings() == 0);
  }
  // terminal() is the world's, not the delayed reading's.
  Faulty short_chain(ChainEnv(3, 50), FaultConfig{.delay = 2});
  static_cast<void>(short_chain.apply(1));
  CHECK(short_chain.apply(1) == 0.0);
  CHECK(short_chain.terminal());
  CHECK(short_chain.sensation()[0] == 0.0);
}

TEST_CASE("faults: a dropped reading holds the last value and is counted", "[env][faults]") {
  Faulty env(ChainEnv(1000, 1000), FaultConfig{.drop_rate = 0.3, .seed = 11});
  double last = env.sensation()[0];
  std::uint64_t held = 0;
  for (int t = 1; t <= 400; ++t) {
    static_cast<void>(env.apply(1));
    const double seen = env.sensation()[0];
    if (seen == t) {
      last = seen;
    } else {
      CHECK(seen == last);  // the last reading, not any other
      ++held;
    }
  }
  CHECK(held == env.dropped_readings());
  CHECK(held >= 90);  // 0.3 of 400 = 120, sd 9.2
  CHECK(held <= 150);

  // The runner records each episode's drops; an environment without the fault records none.
  Faulty faulty(ChainEnv(30, 40), FaultConfig{.drop_rate = 0.5, .seed = 5});
  RightAgent agent;
  const auto recs = run_episodes(faulty, agent, RunnerConfig{.episodes = 3});
  REQUIRE(recs.size() == 3);
  std::uint64_t total = 0;
  for (const EpisodeRecord& r : recs) {
    REQUIRE(r.dropped_readings.has_value());
    CHECK(*r.dropped_readings > 0);
    CHECK(*r.dropped_readings < 29);
    CHECK(r.steps == 29);  // the world is not delayed: the agent still reaches the end
    total += *r.dropped_readings;
  }
  CHECK(total == faulty.dropped_readings());
  ChainEnv clean(30, 40);
  const auto plain = run_episodes(clean, agent, RunnerConfig{.episodes = 1});
  CHECK_FALSE(plain.front().dropped_readings.has_value());
}

TEST_CASE("faults: with every fault off the wrapper is the environment", "[env][faults]") {
  MountainCarConfig mc;
  mc.seed = 9;
  MountainCar plain(mc);
  Faulty wrapped(MountainCar(mc), FaultConfig{.seed = 1});
  CHECK_FALSE(wrapped.config().any());
  for (int t = 0; t < 300; ++t) {
    const Action a = t % 3;
    CHECK(wrapped.apply(a) == plain.apply(a));
    REQUIRE(wrapped.sensation() == plain.sensation());
    if (plain.terminal()) {
      plain.reset();
      wrapped.reset();
    }
  }
}

TEST_CASE("faults: a checkpoint goes on exactly, and a different fault is refused",
          "[env][faults]") {
  MountainCarConfig mc;
  mc.seed = 4;
  const FaultConfig fc{.noise_fraction = 0.02, .delay = 2, .drop_rate = 0.2, .seed = 8};
  Faulty env(MountainCar(mc), fc);
  CHECK(env.checkpoint_name() == "Faults+MountainCar");
  for (int t = 0; t < 40; ++t) {
    static_cast<void>(env.apply(2));
  }
  BinaryWriter w;
  env.save(w);
  const std::vector<std::uint8_t> bytes = w.take();
  Faulty copy(MountainCar(mc), fc);
  BinaryReader r(bytes, "test");
  copy.load(r);
  CHECK(copy.dropped_readings() == env.dropped_readings());
  for (int t = 0; t < 40; ++t) {
    CHECK(copy.apply(t % 3) == env.apply(t % 3));
    REQUIRE(copy.sensation() == env.sensation());
  }
  CHECK(copy.dropped_readings() == env.dropped_readings());

  FaultConfig other = fc;
  other.drop_rate = 0.1;
  Faulty different(MountainCar(mc), other);
  BinaryReader r2(bytes, "test");
  CHECK_THROWS_WITH(different.load(r2),
                    Catch::Contains("drop_rate is 0.2 in the checkpoint but 0.1"));
}

TEST_CASE("faults: settings outside their limits are refused with the limit", "[env][faults]") {
  CHECK_THROWS_WITH(Faulty(ConstantEnv{}, FaultConfig{.drop_rate = 1.0}),
                    "Faulty: drop_rate is 1, expected a value in [0, 1)");
  CHECK_THROWS_WITH(Faulty(ConstantEnv{}, FaultConfig{.noise_fraction = -0.1}),
                    "Faulty: noise_fraction is -0.1, expected a value in [0, 1]");
  CHECK_THROWS_WITH(Faulty(ConstantEnv{}, FaultConfig{.delay = 10001}),
                    "Faulty: delay is 10001, expected a value in [0, 10000]");
  CHECK_THROWS_WITH(Faulty(ConstantEnv{}, FaultConfig{.noise_sigma = {1.0}}),
                    Catch::Contains("noise_sigma has 1 entries, expected one per feature: 2"));
  CHECK_THROWS_WITH(Faulty(ConstantEnv{}, FaultConfig{.noise_sigma = {1.0, -1.0}}),
                    Catch::Contains("noise_sigma[1] is -1, expected a finite value >= 0"));
}
