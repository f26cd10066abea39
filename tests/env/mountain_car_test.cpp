// SPDX-License-Identifier: MIT
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/mountain_car.hpp>

using namespace rtmba;
using Catch::Matchers::Contains;

namespace {

// A state of `n` features whose whole inline buffer is initialized (g++ -O3 otherwise warns
// about the unused coefficients of a short state on paths where the size check has thrown).
State wrong_size(int n) {
  State s = State::Zero(kMaxFeatures);
  s.resize(n);
  return s;
}

State mc_state(double x, double v) {
  State s(2);
  s << x, v;
  return s;
}

// Expected values below were computed independently (a Python one-off of the
// docs/reference.md#mountain-car formulas in double precision) and pasted as literals.
void require_state(const MountainCar& env, double x, double v) {
  const State s = env.sensation();
  REQUIRE(s.size() == 2);
  CHECK(s[0] == Approx(x).margin(1e-9));
  CHECK(s[1] == Approx(v).margin(1e-9));
}

}  // namespace

TEST_CASE("MountainCar: deterministic trajectory from (0 0) matches the formulas",
          "[env][mountain_car]") {
  MountainCar env;
  require_state(env, 0.0, 0.0);
  const std::vector<Action> actions{2, 2, 0, 0, 1};
  const std::vector<std::pair<double, double>> expected{
      {-0.0015, -0.0015},
      {-0.004499974687542715, -0.002999974687542715},
      {-0.010999721568608112, -0.006499746881065398},
      {-0.020998107392100854, -0.009998385823492743},
      {-0.033491534499935534, -0.012493427107834682}};
  for (std::size_t i = 0; i < actions.size(); ++i) {
    CAPTURE(i);
    REQUIRE(env.apply(actions[i]) == -1.0);
    REQUIRE_FALSE(env.terminal());
    require_state(env, expected[i].first, expected[i].second);
  }
}

TEST_CASE("MountainCar: full reverse from (-0.5 0) matches the formulas", "[env][mountain_car]") {
  MountainCar env;
  env.set_state(mc_state(-0.5, 0.0));
  env.apply(0);
  require_state(env, -0.5011768430041692, -0.0011768430041692573);
  env.apply(0);
  require_state(env, -0.5035217237161822, -0.0023448807120130134);
  env.apply(0);
  require_state(env, -0.5070170912896111, -0.0034953675734289112);
}

TEST_CASE("MountainCar: the left wall stops the car and zeroes its velocity",
          "[env][mountain_car]") {
  MountainCar env;
  env.set_state(mc_state(-1.19, -0.05));
  REQUIRE(env.apply(0) == -1.0);
  require_state(env, -1.2, 0.0);
  // At the wall the slope (cos(-3.6) < 0) pushes harder than full reverse, so it rolls back.
  env.apply(0);
  require_state(env, -1.1987581039591646, 0.0012418960408353682);
  // Going left fast past the wall with v < 0: stopped again.
  env.set_state(mc_state(-1.15, -0.07));
  env.apply(0);
  require_state(env, -1.2, 0.0);
}

TEST_CASE("MountainCar: velocity is clipped to 0.07 in magnitude", "[env][mountain_car]") {
  MountainCar env;
  env.set_state(mc_state(-0.5, -0.07));
  env.apply(0);
  require_state(env, -0.5700000000000001, -0.07);
}

TEST_CASE("MountainCar: reaching x 0.6 ends the episode with reward 0", "[env][mountain_car]") {
  MountainCar env;
  env.set_state(mc_state(0.5, 0.01));
  REQUIRE(env.apply(2) == -1.0);
  REQUIRE_FALSE(env.terminal());
  require_state(env, 0.5108231569958307, 0.010823156995830741);

  env.set_state(mc_state(0.58, 0.03));
  REQUIRE(env.apply(2) == 0.0);
  REQUIRE(env.terminal());
  require_state(env, 0.6, 0.03142099361987269);  // the position is clipped to the goal
}

TEST_CASE("MountainCar: reset returns the deterministic car to (0 0)", "[env][mountain_car]") {
  MountainCar env;
  env.apply(0);
  env.apply(0);
  env.reset();
  require_state(env, 0.0, 0.0);
  REQUIRE(env.num_actions() == 3);
  REQUIRE(env.max_steps() == 1000);
  REQUIRE(env.reward_range().min == -1.0);
  REQUIRE(env.reward_range().max == 0.0);
  const FeatureBounds b = env.bounds();
  REQUIRE(b.min[0] == -1.2);
  REQUIRE(b.min[1] == -0.07);
  REQUIRE(b.max[0] == 0.6);
  REQUIRE(b.max[1] == 0.07);
  REQUIRE(env.state_space().size() == 10000);
  REQUIRE(env.state_space(10).size() == 100);
}

TEST_CASE("MountainCar: the stochastic variant is reproducible from its seed and differs by seed",
          "[env][mountain_car]") {
  auto run = [](std::uint64_t seed) {
    MountainCar env({.stochastic = true, .seed = seed});
    std::vector<double> xs;
    for (int ep = 0; ep < 3; ++ep) {
      xs.push_back(env.sensation()[0]);
      xs.push_back(env.sensation()[1]);
      for (int t = 0; t < 50 && !env.terminal(); ++t) {
        env.apply(t % 3);
        xs.push_back(env.sensation()[0]);
      }
      env.reset();
    }
    return xs;
  };
  REQUIRE(run(5) == run(5));
  REQUIRE(run(5) != run(6));
}

TEST_CASE("MountainCar: stochastic starts are uniform over U(-1.2 0.59) x U(-0.07 0.07)",
          "[env][mountain_car]") {
  MountainCar env({.stochastic = true, .seed = 3});
  double min_x = 1.0;
  double max_x = -2.0;
  double min_v = 1.0;
  double max_v = -1.0;
  double sum_x = 0.0;
  constexpr int kResets = 2000;
  for (int i = 0; i < kResets; ++i) {
    env.reset();
    const State s = env.sensation();
    REQUIRE(s[0] >= -1.2);
    REQUIRE(s[0] < 0.59);
    REQUIRE(std::abs(s[1]) <= 0.07);
    min_x = std::min(min_x, s[0]);
    max_x = std::max(max_x, s[0]);
    min_v = std::min(min_v, s[1]);
    max_v = std::max(max_v, s[1]);
    sum_x += s[0];
  }
  CHECK(min_x < -1.15);
  CHECK(max_x > 0.54);
  CHECK(min_v < -0.065);
  CHECK(max_v > 0.065);
  CHECK(sum_x / kResets == Approx(-0.305).margin(0.03));  // mean of U(-1.2, 0.59)
}

TEST_CASE("MountainCar: stochastic action noise stays within U(-0.5 0.5) of the action",
          "[env][mountain_car]") {
  MountainCar env({.stochastic = true, .seed = 11});
  bool differs = false;
  for (int i = 0; i < 200; ++i) {
    const State s = mc_state(-0.3, 0.0);
    env.set_state(s);
    const Action a = i % 3;
    env.apply(a);
    const double gravity = -0.0025 * std::cos(3.0 * -0.3);
    const double act = (env.sensation()[1] - gravity) / 0.001;  // a - 1 + noise
    REQUIRE(act >= static_cast<double>(a - 1) - 0.5 - 1e-9);
    REQUIRE(act <= static_cast<double>(a - 1) + 0.5 + 1e-9);
    differs = differs || std::abs(act - static_cast<double>(a - 1)) > 0.01;
  }
  REQUIRE(differs);
}

TEST_CASE("MountainCar: the delay variant reproduces the reference FIFO", "[env][mountain_car]") {
  // delay 1: the state written back is the previous step's result, and the next step starts
  // from it, so each new position appears twice.
  MountainCar one({.delay = 1});
  const std::vector<double> x1{0.0, -0.0015, -0.0015, -0.004499974687542715, -0.004499974687542715};
  for (std::size_t i = 0; i < x1.size(); ++i) {
    CAPTURE(i);
    one.apply(2);
    CHECK(one.sensation()[0] == Approx(x1[i]).margin(1e-12));
  }
  MountainCar two({.delay = 2});
  const std::vector<double> x2{0.0, 0.0, -0.0015, -0.0015, -0.0015};
  for (std::size_t i = 0; i < x2.size(); ++i) {
    CAPTURE(i);
    two.apply(2);
    CHECK(two.sensation()[0] == Approx(x2[i]).margin(1e-12));
  }
  two.reset();
  two.apply(2);
  REQUIRE(two.sensation()[0] == 0.0);  // reset refilled the history with the start
}

TEST_CASE("MountainCar: four seed experiences as the reference with the env reset after",
          "[env][mountain_car]") {
  for (const bool stochastic : {false, true}) {
    CAPTURE(stochastic);
    MountainCar env({.stochastic = stochastic, .delay = 2, .seed = 9});
    const State start = env.sensation();
    const auto seeds = env.seed_experiences();
    REQUIRE(seeds.size() == 4);
    REQUIRE(seeds[0].state[0] == 0.58);
    REQUIRE(seeds[0].state[1] == 0.03);
    REQUIRE(seeds[0].action == 2);
    REQUIRE(seeds[0].terminal);
    REQUIRE(seeds[0].reward == 0.0);
    REQUIRE(seeds[0].next[0] == 0.6);
    for (int i = 1; i < 4; ++i) {
      CAPTURE(i);
      const Experience& e = seeds[static_cast<std::size_t>(i)];
      REQUIRE(e.action == i - 1);
      REQUIRE(e.state[0] >= -1.2);
      REQUIRE(e.state[0] <= 0.6);
      REQUIRE(std::abs(e.state[1]) <= 0.07);
      REQUIRE(e.reward == (e.terminal ? 0.0 : -1.0));
      if (!stochastic) {
        // No delay while seeding: the next state is one undelayed physics step.
        MountainCar check;
        check.set_state(e.state);
        check.apply(e.action);
        REQUIRE(check.sensation()[0] == e.next[0]);
        REQUIRE(check.sensation()[1] == e.next[1]);
      }
    }
    REQUIRE(seeds[1].state != seeds[2].state);
    if (!stochastic) {
      REQUIRE(env.sensation() == start);  // reset to (0, 0)
    }
    // The delay is back in force after seeding.
    const State before = env.sensation();
    env.apply(2);
    REQUIRE(env.sensation() == before);
  }
  MountainCar a({.seed = 4});
  MountainCar b({.seed = 4});
  MountainCar c({.seed = 5});
  const auto sa = a.seed_experiences();
  const auto sb = b.seed_experiences();
  const auto sc = c.seed_experiences();
  REQUIRE(sa[1].state == sb[1].state);
  REQUIRE(sa[1].state != sc[1].state);
}

TEST_CASE("MountainCar: bad actions states and configs are refused", "[env][mountain_car]") {
  MountainCar env;
  REQUIRE_THROWS_AS(env.apply(3), std::out_of_range);
  REQUIRE_THROWS_AS(env.apply(-1), std::out_of_range);
  REQUIRE_THROWS_WITH(env.apply(3), Contains("action 3") && Contains("[0, 3)"));
  REQUIRE(env.sensation() == mc_state(0.0, 0.0));  // unchanged
  REQUIRE_THROWS_AS(env.set_state(wrong_size(3)), std::invalid_argument);
  REQUIRE_THROWS_AS(env.set_state(mc_state(std::numeric_limits<double>::quiet_NaN(), 0.0)),
                    std::invalid_argument);
  REQUIRE_THROWS_AS(env.set_state(mc_state(0.7, 0.0)), std::invalid_argument);
  REQUIRE_THROWS_AS(env.set_state(mc_state(0.0, 0.08)), std::invalid_argument);
  REQUIRE_THROWS_WITH(env.set_state(mc_state(0.0, 0.08)), Contains("velocity"));
  REQUIRE(env.sensation() == mc_state(0.0, 0.0));
  REQUIRE_THROWS_AS(MountainCar({.delay = -1}), std::invalid_argument);
  REQUIRE_THROWS_AS(MountainCar({.max_steps = 0}), std::invalid_argument);
}
