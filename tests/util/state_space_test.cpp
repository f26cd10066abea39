// SPDX-License-Identifier: MIT
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/util/state_space.hpp>

#include "support/support.hpp"

using namespace rtmba;
using rtmba::test::st;

namespace {

FeatureBounds mcar_bounds() {
  FeatureBounds b{State(2), State(2)};
  b.min << -1.2, -0.07;
  b.max << 0.6, 0.07;
  return b;
}

State make_state(double x, double v) {
  State s(2);
  s << x, v;
  return s;
}

}  // namespace

TEST_CASE("StateSpace: 100 bins per feature give 10000 dense ids", "[util][state_space]") {
  const auto space = StateSpace::uniform(mcar_bounds(), 100);
  REQUIRE(space.size() == 10000);
  REQUIRE(space.index(make_state(-1.2, -0.07)) == 0);
  REQUIRE(space.index(make_state(0.6, 0.07)) == 9999);
  // The last feature varies fastest.
  REQUIRE(space.index(make_state(-1.2, -0.07 + 0.0014 * 1.5)) == 1);
  REQUIRE(space.index(make_state(-1.2 + 0.018 * 1.5, -0.07)) == 100);
}

TEST_CASE("StateSpace: center maps back into the same cell", "[util][state_space]") {
  const auto space = StateSpace::uniform(mcar_bounds(), 100);
  for (std::int64_t id = 0; id < space.size(); id += 37) {
    const State c = space.center(id);
    REQUIRE(space.index(c) == id);
  }
  const State c0 = space.center(0);
  REQUIRE(c0[0] == Approx(-1.2 + 0.009));
  REQUIRE(c0[1] == Approx(-0.07 + 0.0007));
  REQUIRE_THROWS_AS(space.center(10000), std::out_of_range);
  REQUIRE_THROWS_AS(space.center(-1), std::out_of_range);
}

TEST_CASE("StateSpace: values outside the bounds are clamped to the edge bins",
          "[util][state_space]") {
  const auto space = StateSpace::uniform(mcar_bounds(), 10);
  REQUIRE(space.index(make_state(-5.0, 0.0)) == space.index(make_state(-1.2, 0.0)));
  REQUIRE(space.index(make_state(5.0, 1.0)) == space.size() - 1);
  REQUIRE_FALSE(space.contains(make_state(0.61, 0.0)));
  REQUIRE(space.contains(make_state(0.61, 0.0), 0.02));
}

TEST_CASE("StateSpace: per-feature axes, as the car needs", "[util][state_space]") {
  // Bins centred on the car's pedal values 0, 0.1, ..., 0.4.
  const StateSpace space({Axis{-0.25, 12.25, 25}, Axis{-0.05, 0.45, 5}});
  REQUIRE(space.size() == 125);
  for (int k = 0; k <= 4; ++k) {
    State s(2);
    s << 7.0, 0.1 * k;
    REQUIRE(space.bin(1, s[1]) == k);
    REQUIRE(space.center(space.index(s))[1] == Approx(0.1 * k));
  }
}

TEST_CASE("StateSpace: bad input is refused with the value and the limit", "[util][state_space]") {
  const auto space = StateSpace::uniform(mcar_bounds(), 10);
  REQUIRE_THROWS_WITH(space.index(State::Zero(3)), Catch::Contains("3 features, expected 2"));
  REQUIRE_THROWS_WITH(space.index(make_state(std::nan(""), 0.0)),
                      Catch::Contains("feature 0 is nan"));
  REQUIRE_THROWS_WITH(StateSpace::uniform(mcar_bounds(), 0), Catch::Contains("0 bins"));
  REQUIRE_THROWS_AS(StateSpace({Axis{1.0, 1.0, 3}}), std::invalid_argument);
}

TEST_CASE("StateSpace: the axis count is 1 to kMaxFeatures", "[util][state_space]") {
  CHECK_THROWS_TYPE_WITH(StateSpace(std::vector<Axis>{}), std::invalid_argument,
                         Catch::Contains("0 axes given, expected 1 to 1024"));
  const std::vector<Axis> most(static_cast<std::size_t>(kMaxFeatures), Axis{0.0, 1.0, 1});
  const StateSpace widest(most);
  CHECK(widest.num_features() == kMaxFeatures);
  CHECK(widest.size() == 1);
  CHECK(widest.index(State::Constant(kMaxFeatures, 0.5)) == 0);
  std::vector<Axis> too_many = most;
  too_many.push_back(Axis{0.0, 1.0, 1});
  CHECK_THROWS_TYPE_WITH(StateSpace(too_many), std::invalid_argument,
                         Catch::Contains("1025 axes given, expected 1 to 1024"));
}

TEST_CASE("StateSpace: the 2^40-cell limit is checked before the product can overflow",
          "[util][state_space]") {
  constexpr int k2p20 = 1 << 20;
  constexpr std::int64_t kLimit = std::int64_t{1} << 40;
  // Just at the limit: accepted, and its last cell is reachable.
  const StateSpace at({Axis{0.0, 1.0, k2p20}, Axis{0.0, 1.0, k2p20}});
  CHECK(at.size() == kLimit);
  CHECK(at.index(st(1.0, 1.0)) == kLimit - 1);
  CHECK(at.index(at.center(kLimit - 1)) == kLimit - 1);
  const StateSpace at3({Axis{0.0, 1.0, 1 << 10}, Axis{0.0, 1.0, 1 << 20}, Axis{0.0, 1.0, 1 << 10}});
  CHECK(at3.size() == kLimit);
  // Just over: refused.
  CHECK_THROWS_TYPE_WITH(StateSpace({Axis{0.0, 1.0, k2p20 + 1}, Axis{0.0, 1.0, k2p20}}),
                         std::invalid_argument, Catch::Contains("more than 2^40 cells"));
  CHECK_THROWS_TYPE_WITH(
      StateSpace({Axis{0.0, 1.0, 2}, Axis{0.0, 1.0, k2p20}, Axis{0.0, 1.0, k2p20}}),
      std::invalid_argument, Catch::Contains("limit 1099511627776"));
  // Products that overflow int64 if multiplied first (INT_MAX * 2^40 wraps to -2^40).
  const int big = std::numeric_limits<int>::max();
  CHECK_THROWS_TYPE_WITH(
      StateSpace({Axis{0.0, 1.0, big}, Axis{0.0, 1.0, k2p20}, Axis{0.0, 1.0, k2p20}}),
      std::invalid_argument, Catch::Contains("axis 0 with 2147483647 bins"));
  CHECK_THROWS_AS(StateSpace({Axis{0.0, 1.0, big}, Axis{0.0, 1.0, big}, Axis{0.0, 1.0, big}}),
                  std::invalid_argument);
  CHECK_THROWS_AS(StateSpace(std::vector<Axis>(64, Axis{0.0, 1.0, 2})), std::invalid_argument);
  const StateSpace forty(std::vector<Axis>(40, Axis{0.0, 1.0, 2}));
  CHECK(forty.size() == kLimit);
  CHECK_THROWS_AS(StateSpace(std::vector<Axis>(41, Axis{0.0, 1.0, 2})), std::invalid_argument);
}

TEST_CASE("StateSpace: index() and contains() with a wrong size or NaN", "[util][state_space]") {
  const auto space = StateSpace::uniform(mcar_bounds(), 10);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_TYPE_WITH(space.index(State(1)), std::invalid_argument,
                         Catch::Contains("StateSpace::index: state has 1 features, expected 2"));
  CHECK_THROWS_TYPE_WITH(space.index(State()), std::invalid_argument,
                         Catch::Contains("0 features, expected 2"));
  CHECK_THROWS_TYPE_WITH(space.index(State::Zero(64)), std::invalid_argument,
                         Catch::Contains("64 features, expected 2"));
  CHECK_THROWS_TYPE_WITH(space.index(make_state(0.0, nan)), std::invalid_argument,
                         Catch::Contains("feature 1 is nan"));
  CHECK_THROWS_TYPE_WITH(space.index(make_state(std::numeric_limits<double>::infinity(), 0.0)),
                         std::invalid_argument, Catch::Contains("feature 0 is inf"));
  CHECK_FALSE(space.contains(State(1)));
  CHECK_FALSE(space.contains(State()));
  CHECK_FALSE(space.contains(State::Zero(3)));
  CHECK_FALSE(space.contains(make_state(nan, 0.0)));
  CHECK_FALSE(space.contains(make_state(0.0, nan)));
  CHECK_FALSE(space.contains(make_state(0.0, 0.0), nan));
  CHECK(space.contains(make_state(0.0, 0.0)));
}

TEST_CASE("StateSpace: a 64-feature space", "[util][state_space]") {
  const auto space =
      StateSpace::uniform(FeatureBounds{State::Constant(64, -1.0), State::Constant(64, 1.0)}, 1);
  CHECK(space.num_features() == 64);
  CHECK(space.size() == 1);
  State s = State::Constant(64, 0.25);
  CHECK(space.contains(s));
  CHECK(space.index(s) == 0);
  CHECK(space.center(0) == State::Zero(64));
  s[63] = 1.5;
  CHECK_FALSE(space.contains(s));
  CHECK(space.contains(s, 0.5));
}
