// SPDX-License-Identifier: MIT
#include <cstdint>
#include <initializer_list>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/stocks.hpp>
#include <rtmba/util/binary_io.hpp>

using namespace rtmba;
using Catch::Matchers::Contains;

namespace {

State st_state(std::initializer_list<double> values) {
  State s(static_cast<State::Index>(values.size()));
  int i = 0;
  for (const double v : values) {
    s[i++] = v;
  }
  return s;
}

std::vector<std::uint8_t> saved(const Stocks& env) {
  BinaryWriter w;
  env.save(w);
  return w.take();
}

void load_all(Stocks& env, const std::vector<std::uint8_t>& bytes) {
  BinaryReader r(bytes, "test");
  env.load(r);
  r.expect_end("environment");
}

}  // namespace

// Layout of the default 3 x 3 market: owned 0..2, then sector 0's stocks 3..5, sector 1's 6..8,
// sector 2's 9..11. Expected values are worked by hand from docs/reference.md#stocks.
TEST_CASE("Stocks: toggles, rewards and the deterministic sector dynamics", "[env][stocks]") {
  Stocks env;
  REQUIRE(env.num_features() == 12);
  REQUIRE(env.num_actions() == 4);
  CHECK_FALSE(env.terminal());
  // Own sector 0 (2 of 3 rising), sector 1 not (3 rising), sector 2 (0 rising).
  env.set_state(st_state({1, 0, 1, 1, 1, 0, 1, 1, 1, 0, 0, 0}));
  // Do nothing: the reward counts the owned sectors' stocks now: (+1 +1 -1) + (-1 -1 -1) = -2.
  // Then each sector moves: 2/3 rising -> p = 0.633 > 0.5, all rise; 3/3 -> 0.9, all rise;
  // 0/3 -> 0.1, all fall.
  CHECK(env.apply(3) == -2.0);
  CHECK(env.sensation() == st_state({1, 0, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0}));
  // Sell sector 2 before the reward: +3 from sector 0 alone.
  CHECK(env.apply(2) == 3.0);
  CHECK(env.sensation() == st_state({1, 0, 0, 1, 1, 1, 1, 1, 1, 0, 0, 0}));
  // Buy sector 1: +3 +3.
  CHECK(env.apply(1) == 6.0);
  CHECK(env.sensation() == st_state({1, 1, 0, 1, 1, 1, 1, 1, 1, 0, 0, 0}));
  // 1 of 3 rising: p = 0.367, the sector falls.
  env.set_state(st_state({0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0}));
  CHECK(env.apply(3) == -1.0);
  CHECK(env.sensation() == st_state({0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0}));
  // Half rising (2 of 4) gives p = 0.5, which is not above 0.5: the sector falls.
  Stocks even({.sectors = 1, .stocks_per_sector = 4});
  even.set_state(st_state({1, 1, 1, 0, 0}));
  CHECK(even.apply(1) == 0.0);
  CHECK(even.sensation() == st_state({1, 0, 0, 0, 0}));
  CHECK(even.reward_range().min == -4.0);
  CHECK(even.reward_range().max == 4.0);
}

TEST_CASE("Stocks: a stock rises with 0.1 + 0.8 of its sector's fraction", "[env][stocks]") {
  for (const EnvRng kind : {EnvRng::kRtmba, EnvRng::kReference}) {
    Stocks env({.stochastic = true, .rng = kind, .seed = 21});
    // Sector 0: 1 of 3 rising (p = 0.1 + 0.8 / 3); sector 1: 3 of 3 (0.9); sector 2: 0 (0.1).
    const State start = st_state({0, 0, 0, 1, 0, 0, 1, 1, 1, 0, 0, 0});
    std::vector<int> rises(12, 0);
    constexpr int kDraws = 10000;
    for (int i = 0; i < kDraws; ++i) {
      env.set_state(start);
      CHECK(env.apply(3) == 0.0);  // nothing owned
      const State s = env.sensation();
      for (int k = 0; k < 12; ++k) {
        rises[static_cast<std::size_t>(k)] += s[k] != 0.0 ? 1 : 0;
      }
    }
    for (int k = 0; k < 3; ++k) {
      CHECK(rises[static_cast<std::size_t>(k)] == 0);  // ownership does not move
    }
    for (int k = 3; k < 6; ++k) {
      CAPTURE(k);
      CHECK(rises[static_cast<std::size_t>(k)] == Approx(kDraws * (0.1 + 0.8 / 3)).margin(150));
    }
    for (int k = 6; k < 9; ++k) {
      CAPTURE(k);
      CHECK(rises[static_cast<std::size_t>(k)] == Approx(kDraws * 0.9).margin(100));
    }
    for (int k = 9; k < 12; ++k) {
      CAPTURE(k);
      CHECK(rises[static_cast<std::size_t>(k)] == Approx(kDraws * 0.1).margin(100));
    }
  }
}

TEST_CASE("Stocks: starts draw every feature fairly", "[env][stocks]") {
  Stocks env({.sectors = 2, .stocks_per_sector = 2, .seed = 8});
  std::vector<int> ones(6, 0);
  constexpr int kResets = 10000;
  for (int i = 0; i < kResets; ++i) {
    env.reset();
    const State s = env.sensation();
    for (int k = 0; k < 6; ++k) {
      REQUIRE((s[k] == 0.0 || s[k] == 1.0));
      ones[static_cast<std::size_t>(k)] += s[k] != 0.0 ? 1 : 0;
    }
  }
  for (int k = 0; k < 6; ++k) {
    CAPTURE(k);
    CHECK(ones[static_cast<std::size_t>(k)] == Approx(kResets / 2).margin(200));
  }
  CHECK(env.seed_experiences().empty());
}

// The expected states were produced by compiling the reference's stocks.cc with its Random.h
// (g++ 12) and running Stocks(Random(1 + 1), true, 3, 3), then these actions.
TEST_CASE("Stocks: with the reference's generator an episode is the reference's", "[env][stocks]") {
  Stocks env({.stochastic = true, .rng = EnvRng::kReference, .seed = 1});
  CHECK(env.sensation() == st_state({1, 0, 0, 1, 1, 0, 1, 1, 1, 0, 0, 0}));

  struct Step {
    Action a;
    double reward;
    State next;
  };

  const std::vector<Step> steps{
      {0, 0, st_state({0, 0, 0, 1, 1, 1, 1, 1, 1, 0, 0, 0})},
      {1, 3, st_state({0, 1, 0, 1, 1, 1, 1, 1, 0, 0, 0, 0})},
      {3, 1, st_state({0, 1, 0, 1, 1, 1, 1, 0, 1, 0, 0, 0})},
      {2, -2, st_state({0, 1, 1, 1, 0, 0, 0, 0, 1, 0, 1, 1})},
      {0, -1, st_state({1, 1, 1, 1, 0, 0, 1, 1, 0, 0, 0, 0})},
      {3, -3, st_state({1, 1, 1, 0, 0, 0, 1, 0, 1, 0, 0, 0})},
      {3, -5, st_state({1, 1, 1, 1, 0, 0, 1, 1, 0, 0, 0, 0})},
      {1, -4, st_state({1, 0, 1, 1, 1, 0, 1, 0, 0, 0, 0, 0})},
  };
  for (std::size_t t = 0; t < steps.size(); ++t) {
    CAPTURE(t);
    CHECK(env.apply(steps[t].a) == steps[t].reward);
    CHECK(env.sensation() == steps[t].next);
  }
  env.reset();
  CHECK(env.sensation() == st_state({1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 1, 0}));
}

TEST_CASE("Stocks: sizes outside the limits and bad states are refused", "[env][stocks]") {
  CHECK_THROWS_WITH(Stocks({.sectors = 0}), "Stocks: sectors is 0, expected a value in [1, 4]");
  CHECK_THROWS_WITH(Stocks({.sectors = 5, .stocks_per_sector = 1}),
                    "Stocks: sectors is 5, expected a value in [1, 4]");
  CHECK_THROWS_WITH(Stocks({.stocks_per_sector = 16}),
                    "Stocks: stocks_per_sector is 16, expected a value in [1, 15]");
  CHECK_THROWS_WITH(Stocks({.sectors = 4, .stocks_per_sector = 4}),
                    "Stocks: sectors x (stocks_per_sector + 1) is 20, expected a value in [2, 16]");
  CHECK_THROWS_WITH(Stocks({.max_steps = 0}), Contains("max_steps is 0"));
  // The largest accepted markets.
  CHECK(Stocks({.sectors = 4, .stocks_per_sector = 3}).state_space().size() == 65536);
  CHECK(Stocks({.sectors = 1, .stocks_per_sector = 15}).state_space().size() == 65536);
  CHECK(Stocks({.sectors = 4, .stocks_per_sector = 3}).num_actions() == 5);
  Stocks env;
  CHECK(env.state_space().size() == 4096);
  CHECK_THROWS_WITH(env.set_state(State(11)), Contains("state has 11 features, expected 12"));
  CHECK_THROWS_WITH(env.set_state(st_state({0, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 0, 0})),
                    "Stocks::set_state: feature 5 is 0.500000, expected 0 or 1");
  CHECK_THROWS_AS(env.apply(4), std::out_of_range);
  CHECK_THROWS_AS(env.apply(-1), std::out_of_range);
}

TEST_CASE("Stocks: a loaded copy goes on exactly; another configuration is refused",
          "[env][stocks]") {
  for (const EnvRng kind : {EnvRng::kRtmba, EnvRng::kReference}) {
    const StocksConfig cfg{
        .stochastic = true, .sectors = 2, .stocks_per_sector = 4, .rng = kind, .seed = 4};
    Stocks env(cfg);
    for (int t = 0; t < 5; ++t) {
      env.apply(t % 3);
    }
    const std::vector<std::uint8_t> bytes = saved(env);
    Stocks copy(cfg);
    load_all(copy, bytes);
    CHECK(saved(copy) == bytes);
    for (int t = 0; t < 300; ++t) {
      const Action a = (t / 3) % 3;
      REQUIRE(env.apply(a) == copy.apply(a));
      REQUIRE(env.sensation() == copy.sensation());
    }
  }
  Stocks env({.stochastic = true, .seed = 3});
  const std::vector<std::uint8_t> bytes = saved(env);
  Stocks other({.stochastic = true, .sectors = 2, .seed = 3});
  const std::vector<std::uint8_t> before = saved(other);
  CHECK_THROWS_WITH(load_all(other, bytes),
                    Contains("Stocks sectors is 3 in the checkpoint but 2 in the environment"));
  CHECK(saved(other) == before);
  // A feature that is not a bool (the last byte) is refused and changes nothing.
  std::vector<std::uint8_t> bad = bytes;
  bad.back() = 2;
  Stocks same({.stochastic = true, .seed = 3});
  same.apply(0);
  const std::vector<std::uint8_t> kept = saved(same);
  CHECK_THROWS_WITH(load_all(same, bad), Contains("Stocks feature"));
  CHECK(saved(same) == kept);
}
