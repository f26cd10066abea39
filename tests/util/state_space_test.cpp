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

TEST_CASE("StateSpace: the 2^63 - 1 cell limit is checked before the product can overflow",
          "[util][state_space]") {
  constexpr int k2p31m1 = std::numeric_limits<int>::max();  // 2^31 - 1
  // (2^31 - 1)^2 * 2 < 2^63: accepted, and its last cell is reachable.
  const StateSpace at({Axis{0.0, 1.0, 2}, Axis{0.0, 1.0, k2p31m1}, Axis{0.0, 1.0, k2p31m1}});
  const std::int64_t n = std::int64_t{2} * k2p31m1 * k2p31m1;
  CHECK(at.size() == n);
  CHECK(at.index(at.center(n - 1)) == n - 1);
  // 14 features of 20 bins (20^14 = 1.6e18 cells) fit.
  const StateSpace fourteen(std::vector<Axis>(14, Axis{0.0, 1.0, 20}));
  CHECK(fourteen.size() == 1'638'400'000'000'000'000);
  State top = State::Constant(14, 1.0);
  CHECK(fourteen.index(top) == fourteen.size() - 1);
  // 2^62 fits, 2^63 does not.
  CHECK(StateSpace(std::vector<Axis>(62, Axis{0.0, 1.0, 2})).size() == std::int64_t{1} << 62);
  CHECK_THROWS_TYPE_WITH(StateSpace(std::vector<Axis>(63, Axis{0.0, 1.0, 2})),
                         std::invalid_argument, Catch::Contains("more than 2^63 - 1 cells"));
  // Products that overflow int64 if multiplied first.
  CHECK_THROWS_TYPE_WITH(
      StateSpace({Axis{0.0, 1.0, 5}, Axis{0.0, 1.0, k2p31m1}, Axis{0.0, 1.0, k2p31m1}}),
      std::invalid_argument, Catch::Contains("axis 0 with 5 bins"));
  CHECK_THROWS_AS(
      StateSpace({Axis{0.0, 1.0, k2p31m1}, Axis{0.0, 1.0, k2p31m1}, Axis{0.0, 1.0, k2p31m1}}),
      std::invalid_argument);
}

TEST_CASE("StateSpace: per_feature takes one bin count per feature or one for all",
          "[util][state_space]") {
  FeatureBounds b;
  b.min = State::Zero(3);
  b.max = State::Constant(3, 1.0);
  const StateSpace each = StateSpace::per_feature(b, {10, 20, 8});
  CHECK(each.size() == 10 * 20 * 8);
  CHECK(each.axis(1).bins == 20);
  CHECK(StateSpace::per_feature(b, {7}).size() == 343);
  CHECK_THROWS_TYPE_WITH(StateSpace::per_feature(b, {10, 20}), std::invalid_argument,
                         Catch::Contains("2 bin counts given for 3 features, expected 1 or 3"));
  CHECK_THROWS_TYPE_WITH(StateSpace::per_feature(b, {10, 0, 8}), std::invalid_argument,
                         Catch::Contains("axis 1 has 0 bins"));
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
