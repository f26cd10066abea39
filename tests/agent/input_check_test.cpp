// SPDX-License-Identifier: MIT
// Unit tests of the agents' shared input checks and size derivation (agent/detail/).

#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>

#include <catch2/catch.hpp>

#include <rtmba/agent/detail/input_check.hpp>
#include <rtmba/agent/detail/part_sizes.hpp>

#include "support/support.hpp"

namespace {

using rtmba::Experience;
using rtmba::FeatureBounds;
using rtmba::RewardRange;
using rtmba::detail::derive_sizes;
using rtmba::detail::InputCheck;
using rtmba::detail::Outside;
using rtmba::test::st;

struct Plain {};

struct Sized {
  int f = 2;
  int a = 3;

  [[nodiscard]] int num_features() const { return f; }

  [[nodiscard]] int num_actions() const { return a; }
};

struct FeaturesOnly {
  [[nodiscard]] int num_features() const { return 2; }
};

InputCheck bounded(bool strict) {
  return InputCheck(2, FeatureBounds{st(-1.0, 0.0), st(1.0, 10.0)}, RewardRange{-1.0, 0.0}, strict,
                    "Agent");
}

}  // namespace

TEST_CASE("InputCheck: without bounds only size and finiteness are checked", "[agent][input]") {
  InputCheck check(2, std::nullopt, std::nullopt, true, "Agent");
  Outside out;
  check.state(st(100.0, -100.0), "Agent::act", out);
  check.reward(1e9, "Agent::act", out);
  CHECK(out.states == 0);
  CHECK(out.rewards == 0);
  CHECK_THROWS_TYPE_WITH(check.state(st(1.0), "Agent::act", out), std::invalid_argument,
                         Catch::Equals("Agent::act: state has 1 features, expected 2"));
  CHECK_THROWS_TYPE_WITH(check.reward(std::numeric_limits<double>::infinity(), "Agent::act", out),
                         std::invalid_argument, Catch::Contains("Agent::act: reward is inf"));
}

TEST_CASE("InputCheck: inputs outside are noted, and counted only on commit", "[agent][input]") {
  InputCheck check = bounded(false);
  Outside out;
  check.state(st(0.0, 5.0), "Agent::act", out);  // inside (bounds are inclusive)
  check.state(st(1.0, 10.0), "Agent::act", out);
  check.reward(0.0, "Agent::act", out);
  CHECK(out.states == 0);
  CHECK(out.rewards == 0);
  check.state(st(0.0, 10.5), "Agent::act", out);
  check.state(st(-2.0, 11.0), "Agent::act", out);  // one state, two features out: counted once
  check.reward(-1.5, "Agent::act", out);
  CHECK(out.states == 2);
  CHECK(out.rewards == 1);
  CHECK(check.states_out_of_bounds() == 0);
  check.commit(out);
  CHECK(check.states_out_of_bounds() == 2);
  CHECK(check.rewards_out_of_range() == 1);
  rtmba::Stats stats;
  check.add_stats(stats);
  CHECK(stats.at("states_out_of_bounds") == 2.0);
  CHECK(stats.at("rewards_out_of_range") == 1.0);
  const InputCheck copy = check;
  CHECK(copy.states_out_of_bounds() == 2);
}

TEST_CASE("InputCheck: strict refuses naming the feature, the value and the bound",
          "[agent][input]") {
  const InputCheck check = bounded(true);
  Outside out;
  CHECK_THROWS_TYPE_WITH(
      check.state(st(0.0, 12.5), "Agent::act", out), std::invalid_argument,
      Catch::Equals("Agent::act: state feature 1 is 12.5, outside its bounds [0, 10]"));
  CHECK_THROWS_TYPE_WITH(
      check.reward(0.25, "Agent::act", out), std::invalid_argument,
      Catch::Equals("Agent::act: reward is 0.25, outside the reward range [-1, 0]"));
  const Experience e{st(0.0, 1.0), 1, -0.5, st(0.0, -1.0), false};
  CHECK_THROWS_WITH(check.experience(e, 3, "Agent::seed", out),
                    Catch::Contains("feature 1 is -1, outside its bounds [0, 10]"));
  const Experience terminal{st(0.0, 1.0), 1, -0.5, rtmba::State(), true};
  CHECK_NOTHROW(check.experience(terminal, 3, "Agent::seed", out));
  const Experience bad_action{st(0.0, 1.0), 3, -0.5, st(0.0, 1.0), false};
  CHECK_THROWS_AS(check.experience(bad_action, 3, "Agent::seed", out), std::out_of_range);
  CHECK(out.states == 0);
  CHECK(out.rewards == 0);
}

TEST_CASE("InputCheck: malformed bounds are refused", "[agent][input]") {
  CHECK_THROWS_TYPE_WITH(
      InputCheck(1, FeatureBounds{st(0.0, 0.0), st(1.0, 1.0)}, std::nullopt, false, "Agent"),
      std::invalid_argument, Catch::Equals("Agent: config.bounds has 2 features, expected 1"));
  CHECK_THROWS_WITH(
      InputCheck(1, FeatureBounds{st(2.0), st(1.0)}, std::nullopt, false, "Agent"),
      Catch::Equals("Agent: config.bounds of feature 0 are [2, 1], expected min <= max"));
  CHECK_THROWS_WITH(
      InputCheck(1, FeatureBounds{st(std::nan("")), st(1.0)}, std::nullopt, false, "Agent"),
      Catch::Contains("config.bounds.min[0] is nan"));
  CHECK_THROWS_WITH(InputCheck(1, std::nullopt, RewardRange{0.0, -1.0}, false, "Agent"),
                    Catch::Equals("Agent: config.reward_range is [0, -1], expected min <= max"));
}

TEST_CASE("derive_sizes: config, model and planner agree or are refused", "[agent][input]") {
  const Plain plain;
  const Sized sized;
  CHECK(derive_sizes(4, 5, plain, plain, "A").num_features == 4);
  // Nothing to derive from and nothing configured: the range check refuses it.
  CHECK_THROWS_TYPE_WITH(derive_sizes(0, 0, plain, plain, "A"), std::invalid_argument,
                         Catch::Contains("A: num_features is 0, expected a value in [1, "));
  CHECK_THROWS_WITH(derive_sizes(2, 0, plain, plain, "A"),
                    Catch::Equals("A: num_actions is 0, expected at least 1"));
  const auto from_model = derive_sizes(0, 0, sized, plain, "A");
  CHECK(from_model.num_features == 2);
  CHECK(from_model.num_actions == 3);
  const auto from_planner = derive_sizes(0, 0, plain, sized, "A");
  CHECK(from_planner.num_features == 2);
  CHECK(from_planner.num_actions == 3);
  CHECK(derive_sizes(2, 3, sized, sized, "A").num_actions == 3);
  CHECK(derive_sizes(0, 7, FeaturesOnly{}, plain, "A").num_actions == 7);
  CHECK_THROWS_TYPE_WITH(derive_sizes(3, 0, sized, plain, "A"), std::invalid_argument,
                         Catch::Equals("A: config.num_features is 3 but the model has 2 features"));
  CHECK_THROWS_WITH(derive_sizes(0, 5, plain, sized, "A"),
                    Catch::Equals("A: config.num_actions is 5 but the planner has 3 actions"));
  const Sized other{2, 4};
  CHECK_THROWS_WITH(derive_sizes(0, 0, sized, other, "A"),
                    Catch::Equals("A: the model has 3 actions but the planner has 4 actions"));
}
