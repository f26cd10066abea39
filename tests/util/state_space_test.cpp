// SPDX-License-Identifier: MIT
#include <cmath>
#include <limits>

#include <catch2/catch.hpp>

#include <rtmba/util/state_space.hpp>

using namespace rtmba;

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
