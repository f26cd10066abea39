// SPDX-License-Identifier: MIT
#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/car_velocity.hpp>

#include "support/support.hpp"

using namespace rtmba;
using Catch::Matchers::Contains;
using rtmba::test::car_state;

namespace {

// A state of `n` features whose whole inline buffer is initialized (g++ -O3 otherwise warns
// about the unused coefficients of a short state on paths where the size check has thrown).
State wrong_size(int n) {
  State s = State::Zero(kMaxFeatures);
  s.resize(n);
  return s;
}

struct Step {
  Action action;
  double reward;
  double velocity;
  double throttle;
  double brake;
};

// Expected values computed independently (a Python one-off of the
// docs/reference.md#car-velocity-control formulas with dt = 1/hz and rounding quantization, double
// precision) and pasted as literals.
void check_trajectory(double hz, const std::vector<Step>& steps) {
  CarVelocity env({.control_hz = hz});
  env.set_state(car_state(7.0, 2.0, 0.0, 0.0));
  for (std::size_t i = 0; i < steps.size(); ++i) {
    CAPTURE(hz, i);
    const Step& st = steps[i];
    CHECK(env.apply(st.action) == Approx(st.reward).margin(1e-9));
    const State s = env.sensation();
    CHECK(s[0] == 7.0);
    CHECK(s[1] == Approx(st.velocity).margin(1e-9));
    CHECK(s[2] == Approx(st.throttle).margin(1e-12));
    CHECK(s[3] == Approx(st.brake).margin(1e-12));
  }
}

}  // namespace

TEST_CASE("CarVelocity: acceleration formula with dt equal to the control period", "[env][car]") {
  CarVelocity env;  // 20 Hz
  env.set_state(car_state(7.0, 2.0, 0.2, 0.0));
  // accel = 0.0961 + 9.81*0.2 - 0.01*4 = 2.0181; v = 2 + 2.0181/20
  REQUIRE(env.apply(CarVelocity::kNothing) == Approx(-50.0));
  REQUIRE(env.sensation()[1] == Approx(2.100905).margin(1e-12));
  REQUIRE(env.true_throttle() == 0.2);

  env.set_state(car_state(2.0, 7.0, 0.0, 0.5));
  // accel = 0.0961 - 9.81*0.5 - 0.01*49 = -5.2989; v = 7 - 5.2989/20
  REQUIRE(env.apply(CarVelocity::kNothing) == Approx(-50.0));
  REQUIRE(env.sensation()[1] == Approx(6.735055).margin(1e-12));
  REQUIRE(env.true_brake() == 0.5);

  CarVelocity ten({.control_hz = 10.0});
  ten.set_state(car_state(7.0, 2.0, 0.2, 0.0));
  ten.apply(CarVelocity::kNothing);
  REQUIRE(ten.sensation()[1] == Approx(2.20181).margin(1e-12));
}

TEST_CASE("CarVelocity: pinned trajectory at 20 Hz", "[env][car]") {
  check_trajectory(20.0, {{1, -50.0, 2.002805, 0.1, 0.0},
                          {1, -49.97194999999999, 2.0546543860659874, 0.2, 0.0},
                          {1, -49.453456139340126, 2.1554485837428974, 0.3, 0.0},
                          {0, -48.44551416257103, 2.305080604444318, 0.3, 0.0},
                          {3, -46.94919395555682, 2.4543789061478254, 0.0, 0.1},
                          {3, -45.45621093852175, 2.4071219182403536, 0.0, 0.2},
                          {4, -45.92878081759647, 2.310929800275717, 0.0, 0.1},
                          {2, -46.89070199724283, 2.2640146020048157, 0.0, 0.0}});
}

TEST_CASE("CarVelocity: pinned trajectory at 10 Hz", "[env][car]") {
  check_trajectory(10.0, {{1, -50.0, 2.00561, 0.1, 0.0},
                          {1, -49.9439, 2.1092975285279, 0.2, 0.0},
                          {1, -48.907024714721, 2.310658392464046, 0.3, 0.0},
                          {0, -46.893416075359546, 2.609229250257381, 0.3, 0.0},
                          {3, -43.90770749742619, 2.9063311729769823, 0.0, 0.1},
                          {3, -40.93668827023018, 2.8093944120899645, 0.0, 0.2},
                          {4, -41.90605587910035, 2.614911715127282, 0.0, 0.1},
                          {2, -43.85088284872718, 2.519583951849372, 0.0, 0.0}});
}

TEST_CASE("CarVelocity: the reward comes from the state before the step", "[env][car]") {
  CarVelocity env;
  env.set_state(car_state(5.0, 3.0, 0.4, 0.0));
  REQUIRE(env.apply(CarVelocity::kNothing) == -20.0);
  REQUIRE(env.sensation()[1] > 3.0);
  const double v = env.sensation()[1];
  REQUIRE(env.apply(CarVelocity::kNothing) == Approx(-10.0 * (5.0 - v)).margin(1e-12));
}

TEST_CASE("CarVelocity: each action moves its pedal target one step and releases the other",
          "[env][car]") {
  CarVelocity env;

  struct Case {
    Action a;
    double thr0, brk0, thr1, brk1;
  };

  const std::vector<Case> cases{
      {CarVelocity::kNothing, 0.2, 0.0, 0.2, 0.0},
      {CarVelocity::kNothing, 0.0, 0.6, 0.0, 0.6},
      {CarVelocity::kThrottleUp, 0.2, 0.0, 0.3, 0.0},
      {CarVelocity::kThrottleUp, 0.0, 0.5, 0.1, 0.0},
      {CarVelocity::kThrottleUp, 0.4, 0.0, 0.4, 0.0},
      {CarVelocity::kThrottleDown, 0.2, 0.0, 0.1, 0.0},
      {CarVelocity::kThrottleDown, 0.0, 0.5, 0.0, 0.0},
      {CarVelocity::kBrakeUp, 0.3, 0.0, 0.0, 0.1},
      {CarVelocity::kBrakeUp, 0.0, 0.6, 0.0, 0.7},
      {CarVelocity::kBrakeUp, 0.0, 1.0, 0.0, 1.0},
      {CarVelocity::kBrakeDown, 0.0, 1.0, 0.0, 0.9},
      {CarVelocity::kBrakeDown, 0.3, 0.0, 0.0, 0.0},
  };
  for (const Case& c : cases) {
    CAPTURE(c.a, c.thr0, c.brk0);
    env.set_state(car_state(7.0, 5.0, c.thr0, c.brk0));
    env.apply(c.a);
    // The new targets take effect on the next step; this one drove with the old ones.
    REQUIRE(env.true_throttle() == c.thr0);
    REQUIRE(env.true_brake() == c.brk0);
    REQUIRE(env.sensation()[2] == Approx(c.thr1).margin(1e-12));
    REQUIRE(env.sensation()[3] == Approx(c.brk1).margin(1e-12));
  }
}

TEST_CASE("CarVelocity: rounding quantization lets the brake hold 0.7 and step down by 0.1",
          "[env][car]") {
  CarVelocity env;
  env.set_state(car_state(0.0, 10.0, 0.0, 0.0));
  for (int i = 0; i < 7; ++i) {
    env.apply(CarVelocity::kBrakeUp);
  }
  REQUIRE(env.sensation()[3] == Approx(0.7).margin(1e-12));
  for (int i = 0; i < 5; ++i) {
    env.apply(CarVelocity::kNothing);
    REQUIRE(env.sensation()[3] == Approx(0.7).margin(1e-12));
  }
  REQUIRE(env.true_brake() == Approx(0.7).margin(1e-12));
  env.apply(CarVelocity::kBrakeUp);
  env.apply(CarVelocity::kBrakeUp);
  env.apply(CarVelocity::kBrakeUp);
  REQUIRE(env.sensation()[3] == 1.0);
  const std::vector<double> down{0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1, 0.0, 0.0};
  for (const double b : down) {
    env.apply(CarVelocity::kBrakeDown);
    REQUIRE(env.sensation()[3] == Approx(b).margin(1e-12));
  }
  // Throttle levels too: 0 -> 0.4 in four steps, capped, and back.
  for (const double t : {0.1, 0.2, 0.3, 0.4, 0.4}) {
    env.apply(CarVelocity::kThrottleUp);
    REQUIRE(env.sensation()[2] == Approx(t).margin(1e-12));
  }
  for (const double t : {0.3, 0.2, 0.1, 0.0, 0.0}) {
    env.apply(CarVelocity::kThrottleDown);
    REQUIRE(env.sensation()[2] == Approx(t).margin(1e-12));
  }
}

TEST_CASE("CarVelocity: velocity stays within 0 and 12", "[env][car]") {
  CarVelocity env;
  env.set_state(car_state(0.0, 0.1, 0.0, 1.0));
  env.apply(CarVelocity::kNothing);
  REQUIRE(env.sensation()[1] == 0.0);
  env.set_state(car_state(0.0, 11.99, 0.4, 0.0));
  env.apply(CarVelocity::kNothing);
  REQUIRE(env.sensation()[1] == 12.0);
}

TEST_CASE("CarVelocity: brake lag changes the trajectory as the second-order model says",
          "[env][car]") {
  const std::vector<Action> actions{3, 3, 3, 3, 0, 0, 0, 0, 4, 4};
  const std::vector<double> v_nolag{6.980305,          6.911697671053488, 6.7945168887054646,
                                    6.629089158830013, 6.415721747292154, 6.203746004522815,
                                    5.993107772278498, 5.783754101893425, 5.575633196137841,
                                    5.417744353368904};
  const std::vector<double> v_lag{6.980305,          6.960747671053488, 6.940223041983449,
                                  6.91669573779721,  6.887371866582579, 6.8488658524839074,
                                  6.798462637570779, 6.734092286322306, 6.654293053919099,
                                  6.558165229055618};
  const std::vector<double> b_lag{0.0,
                                  0.0,
                                  0.00225,
                                  0.0086625,
                                  0.0208125,
                                  0.03994509375,
                                  0.0647395171875,
                                  0.0939160125,
                                  0.12625939437890626,
                                  0.16063815869472658};
  CarVelocity plain;
  CarVelocity lag({.brake_lag = true});
  plain.set_state(car_state(2.0, 7.0, 0.0, 0.0));
  lag.set_state(car_state(2.0, 7.0, 0.0, 0.0));
  for (std::size_t i = 0; i < actions.size(); ++i) {
    CAPTURE(i);
    plain.apply(actions[i]);
    lag.apply(actions[i]);
    CHECK(plain.sensation()[1] == Approx(v_nolag[i]).margin(1e-9));
    CHECK(lag.sensation()[1] == Approx(v_lag[i]).margin(1e-9));
    CHECK(lag.true_brake() == Approx(b_lag[i]).margin(1e-12));
    // The observed targets are the same either way.
    CHECK(lag.sensation()[3] == plain.sensation()[3]);
  }
}

TEST_CASE("CarVelocity: the brake's position as a fifth feature trails the target with lag",
          "[env][car]") {
  const std::vector<Action> actions{3, 3, 3, 3, 0, 0, 0, 0, 4, 4};
  CarVelocity lag({.brake_lag = true});
  CarVelocity sensed({.brake_lag = true, .observe_brake_position = true});
  REQUIRE(lag.num_features() == 4);
  REQUIRE(sensed.num_features() == 5);
  REQUIRE(sensed.sensation().size() == 5);
  const FeatureBounds b = sensed.bounds();
  REQUIRE(b.min.size() == 5);
  REQUIRE(b.min[4] == 0.0);
  REQUIRE(b.max[4] == 1.0);
  // A four-feature state puts the brake at its target, as without the sensor.
  lag.set_state(car_state(2.0, 7.0, 0.0, 0.0));
  sensed.set_state(car_state(2.0, 7.0, 0.0, 0.0));
  bool trails = false;
  for (std::size_t i = 0; i < actions.size(); ++i) {
    CAPTURE(i);
    const double r_lag = lag.apply(actions[i]);
    REQUIRE(sensed.apply(actions[i]) == r_lag);  // the same dynamics and reward
    const State s = sensed.sensation();
    for (int f = 0; f < 4; ++f) {
      REQUIRE(s[f] == lag.sensation()[f]);
    }
    REQUIRE(s[4] == sensed.true_brake());
    REQUIRE(s[4] == lag.true_brake());
    trails = trails || s[4] < s[3] - 0.05;
  }
  REQUIRE(trails);  // the target is well ahead of the lagging position while braking
  // Without lag the position the last step drove with is the target before the action.
  CarVelocity instant({.observe_brake_position = true});
  instant.set_state(car_state(2.0, 7.0, 0.0, 0.5));
  instant.apply(CarVelocity::kBrakeUp);
  REQUIRE(instant.sensation()[3] == Approx(0.6).margin(1e-12));
  REQUIRE(instant.sensation()[4] == Approx(0.5).margin(1e-12));
  // A five-feature state sets the position (the actuator at rest there).
  State five(5);
  five << 2.0, 7.0, 0.0, 0.5, 0.2;
  sensed.set_state(five);
  REQUIRE(sensed.true_brake() == 0.2);
  REQUIRE(sensed.brake_velocity() == 0.0);
  REQUIRE(sensed.sensation() == five);
  five[4] = 1.5;
  REQUIRE_THROWS_WITH(sensed.set_state(five), Contains("brake position"));
  REQUIRE_THROWS_WITH(lag.set_state(five), Contains("expected 4"));
  // Its seeds and grid have the fifth feature; the seeds start with the brake at its target.
  for (const Experience& e : sensed.seed_experiences()) {
    REQUIRE(e.state.size() == 5);
    REQUIRE(e.next.size() == 5);
    REQUIRE(e.state[4] == e.state[3]);
  }
  const StateSpace space = sensed.state_space();
  REQUIRE(space.size() == 25 * 121 * 5 * 11 * 11);
  five[4] = 0.3;
  State other = five;
  other[4] = 0.4;
  REQUIRE(space.index(five) != space.index(other));
}

TEST_CASE("CarVelocity: the brake's velocity as a sixth feature makes the lagged brake Markov",
          "[env][car]") {
  const CarVelocityConfig cfg{
      .brake_lag = true, .observe_brake_position = true, .observe_brake_velocity = true};
  CarVelocity env(cfg);
  REQUIRE(env.num_features() == 6);
  const FeatureBounds b = env.bounds();
  REQUIRE(b.min[5] == -3.0);
  REQUIRE(b.max[5] == 3.0);
  State s(6);
  s << 2.0, 7.0, 0.0, 0.0, 0.0, 0.0;
  env.set_state(s);
  const double hz = cfg.control_hz;
  // Brake hard, release, brake again: the next position and velocity follow from the observed
  // target, position and velocity alone (the lag model: the velocity moves towards 3 x error at
  // 3/s; the position moves by the velocity).
  const std::vector<Action> actions{3, 3, 3, 3, 3, 0, 0, 4, 4, 4, 4, 0, 0, 3, 3, 0, 0, 0};
  bool moving = false;
  for (std::size_t i = 0; i < actions.size(); ++i) {
    CAPTURE(i);
    const State before = env.sensation();
    const double pos = before[4];
    const double vel = before[5];
    const double want_pos = std::clamp(pos + vel / hz, 0.0, 1.0);
    const double want_vel = vel + (3.0 * (before[3] - pos) - vel) * 3.0 / hz;
    // A copy set from the six features goes on exactly as the original.
    CarVelocity copy(cfg);
    copy.set_state(before);
    REQUIRE(copy.apply(actions[i]) == env.apply(actions[i]));
    const State after = env.sensation();
    REQUIRE(copy.sensation() == after);
    REQUIRE(after[4] == Approx(want_pos).margin(1e-12));
    REQUIRE(after[5] == Approx(want_vel).margin(1e-12));
    REQUIRE(std::abs(after[5]) <= 3.0);
    moving = moving || std::abs(after[5]) > 0.5;
  }
  REQUIRE(moving);
  // The five-feature copy (the actuator at rest) does not go on as the original while it moves.
  const auto first_five = [](const State& x) {
    State y(5);
    for (int i = 0; i < 5; ++i) {
      y[i] = x[i];
    }
    return y;
  };
  CarVelocity five({.brake_lag = true, .observe_brake_position = true});
  env.set_state(s);
  five.set_state(first_five(s));
  for (int i = 0; i < 3; ++i) {
    env.apply(CarVelocity::kBrakeUp);
    five.apply(CarVelocity::kBrakeUp);
  }
  const State from_six = env.sensation();
  five.set_state(first_five(from_six));
  env.apply(CarVelocity::kNothing);
  five.apply(CarVelocity::kNothing);
  REQUIRE(five.sensation()[4] != env.sensation()[4]);
  // Grid: one bin on the velocity (the value table does not split on it); seeds start with the
  // brake at rest.
  const StateSpace space = env.state_space();
  REQUIRE(space.size() == 25 * 121 * 5 * 11 * 11);
  State slow = from_six;
  slow[5] = -2.5;
  State fast = from_six;
  fast[5] = 2.5;
  REQUIRE(space.index(slow) == space.index(fast));
  for (const Experience& e : env.seed_experiences()) {
    REQUIRE(e.state.size() == 6);
    REQUIRE(e.state[5] == 0.0);
  }
  // Without lag the feature is always 0.
  CarVelocity instant({.observe_brake_position = true, .observe_brake_velocity = true});
  instant.apply(CarVelocity::kBrakeUp);
  instant.apply(CarVelocity::kBrakeUp);
  REQUIRE(instant.sensation()[5] == 0.0);
  // Refused: out of bounds, a sixth feature without the fifth, and below 3 Hz.
  s[5] = 3.5;
  REQUIRE_THROWS_WITH(env.set_state(s), Contains("brake velocity"));
  REQUIRE_THROWS_WITH(CarVelocity({.observe_brake_velocity = true}),
                      Contains("needs observe_brake_position"));
  REQUIRE_THROWS_WITH(CarVelocity({.control_hz = 2.0,
                                   .brake_lag = true,
                                   .observe_brake_position = true,
                                   .observe_brake_velocity = true}),
                      Contains("control_hz >= 3"));
  REQUIRE(CarVelocity(
              {.control_hz = 3.0, .observe_brake_position = true, .observe_brake_velocity = true})
              .num_features() == 6);
}

TEST_CASE("CarVelocity: episode length is 200 steps at 20 Hz and 100 at 10 Hz", "[env][car]") {
  REQUIRE(CarVelocity().max_steps() == 200);
  REQUIRE(CarVelocity({.control_hz = 10.0}).max_steps() == 100);
  REQUIRE(CarVelocity({.control_hz = 25.0, .episode_seconds = 4.0}).max_steps() == 100);
  CarVelocity env;
  for (int i = 0; i < 1000; ++i) {
    env.apply(i % 5);
    REQUIRE_FALSE(env.terminal());
  }
  REQUIRE(env.num_actions() == 5);
  REQUIRE(env.reward_range().min == -120.0);
  REQUIRE(env.reward_range().max == 0.0);
  const FeatureBounds b = env.bounds();
  REQUIRE(b.min == car_state(0.0, 0.0, 0.0, 0.0));
  REQUIRE(b.max == car_state(12.0, 12.0, 0.4, 1.0));
}

TEST_CASE("CarVelocity: resets of the three tasks", "[env][car]") {
  std::set<double> throttles;
  CarVelocity up({.task = CarTask::kUp2to7, .seed = 2});
  CarVelocity down({.task = CarTask::kDown7to2, .seed = 2});
  for (int i = 0; i < 200; ++i) {
    up.apply(CarVelocity::kBrakeUp);
    up.reset();
    down.reset();
    const State s = up.sensation();
    REQUIRE(s[0] == 7.0);
    REQUIRE(s[1] == 2.0);
    REQUIRE(s[3] == 0.0);
    REQUIRE(up.true_brake() == 0.0);
    REQUIRE(up.true_throttle() == s[2]);
    throttles.insert(std::round(s[2] * 10.0));
    REQUIRE(std::abs(s[2] * 10.0 - std::round(s[2] * 10.0)) < 1e-12);
    REQUIRE(down.sensation()[0] == 2.0);
    REQUIRE(down.sensation()[1] == 7.0);
  }
  REQUIRE(throttles == std::set<double>{0.0, 1.0, 2.0, 3.0, 4.0});

  CarVelocity rnd({.task = CarTask::kRandom, .seed = 2});
  std::set<double> targets;
  std::set<double> starts;
  int equal = 0;
  for (int i = 0; i < 500; ++i) {
    rnd.reset();
    const State s = rnd.sensation();
    targets.insert(s[0]);
    starts.insert(s[1]);
    equal += s[0] == s[1] ? 1 : 0;
  }
  std::set<double> all;
  for (int v = 0; v <= 11; ++v) {
    all.insert(v);
  }
  REQUIRE(targets == all);
  REQUIRE(starts == all);
  REQUIRE(equal > 10);  // drawn independently: about 1 in 12 are equal
  REQUIRE(equal < 90);
}

TEST_CASE("CarVelocity: random resets are reproducible from the seed and differ by seed",
          "[env][car]") {
  auto starts = [](std::uint64_t seed) {
    CarVelocity env({.task = CarTask::kRandom, .seed = seed});
    std::vector<double> xs;
    for (int i = 0; i < 20; ++i) {
      env.reset();
      for (int k = 0; k < 4; ++k) {
        xs.push_back(env.sensation()[k]);
      }
    }
    return xs;
  };
  REQUIRE(starts(3) == starts(3));
  REQUIRE(starts(3) != starts(4));
}

TEST_CASE("CarVelocity: 25 seed experiences as the reference", "[env][car]") {
  for (const CarTask task : {CarTask::kUp2to7, CarTask::kRandom}) {
    CarVelocity env({.task = task, .seed = 8});
    const auto seeds = env.seed_experiences();
    REQUIRE(seeds.size() == 25);
    int braking = 0;
    for (std::size_t i = 0; i < seeds.size(); ++i) {
      CAPTURE(i);
      const Experience& e = seeds[i];
      REQUIRE(e.action == static_cast<Action>(i % 5));
      REQUIRE_FALSE(e.terminal);
      if (task == CarTask::kUp2to7) {
        REQUIRE(e.state[0] == 7.0);
      }
      REQUIRE(e.state[0] == std::round(e.state[0]));
      REQUIRE(e.state[1] >= 0.0);
      REQUIRE(e.state[1] < 11.0);
      REQUIRE((e.state[2] == 0.0 || e.state[3] == 0.0));
      REQUIRE(e.state[2] <= 0.4 + 1e-12);
      REQUIRE(e.state[3] <= 0.9 + 1e-12);
      braking += e.state[3] > 0.0 ? 1 : 0;
      REQUIRE(e.reward == Approx(-10.0 * std::abs(e.state[1] - e.state[0])));
      CarVelocity check({.task = task});
      check.set_state(e.state);
      check.apply(e.action);
      REQUIRE(check.sensation() == e.next);
    }
    REQUIRE(braking > 3);
    REQUIRE(braking < 22);
    if (task == CarTask::kUp2to7) {
      REQUIRE(env.sensation()[0] == 7.0);  // left reset
      REQUIRE(env.sensation()[1] == 2.0);
    }
  }
}

TEST_CASE("CarVelocity: direct pedal commands set the targets for the next step", "[env][car]") {
  CarVelocity env;
  env.set_state(car_state(7.0, 2.0, 0.0, 0.0));
  REQUIRE(env.apply_pedals(0.4, 0.0) == -50.0);
  REQUIRE(env.sensation()[2] == 0.4);
  REQUIRE(env.true_throttle() == 0.0);
  env.apply_pedals(0.0, 0.73);
  REQUIRE(env.true_throttle() == 0.4);
  REQUIRE(env.sensation()[2] == 0.0);
  REQUIRE(env.sensation()[3] == Approx(0.7).margin(1e-12));  // quantized by rounding
  env.apply_pedals(0.0, 0.76);
  REQUIRE(env.sensation()[3] == Approx(0.8).margin(1e-12));
  REQUIRE_THROWS_AS(env.apply_pedals(0.5, 0.0), std::invalid_argument);
  REQUIRE_THROWS_AS(env.apply_pedals(0.0, -0.1), std::invalid_argument);
  REQUIRE_THROWS_AS(env.apply_pedals(std::numeric_limits<double>::quiet_NaN(), 0.0),
                    std::invalid_argument);
}

TEST_CASE("CarVelocity: the state space has bins centred on the pedal and velocity levels",
          "[env][car]") {
  const StateSpace space = CarVelocity().state_space();
  REQUIRE(space.size() == 25 * 121 * 5 * 11);
  const State s = car_state(7.0, 2.3, 0.3, 0.0);
  const State c = space.center(space.index(s));
  for (int i = 0; i < 4; ++i) {
    CAPTURE(i);
    REQUIRE(c[i] == Approx(s[i]).margin(1e-9));
  }
  REQUIRE(space.index(car_state(7.0, 2.3, 0.0, 0.7)) != space.index(car_state(7.0, 2.3, 0.0, 0.6)));
  REQUIRE(space.index(car_state(7.2, 2.3, 0.0, 0.7)) == space.index(car_state(7.0, 2.3, 0.0, 0.7)));
}

TEST_CASE("CarVelocity: bad actions states and configs are refused", "[env][car]") {
  CarVelocity env;
  const State before = env.sensation();
  REQUIRE_THROWS_AS(env.apply(5), std::out_of_range);
  REQUIRE_THROWS_AS(env.apply(-1), std::out_of_range);
  REQUIRE_THROWS_WITH(env.apply(5), Contains("action 5") && Contains("[0, 5)"));
  REQUIRE(env.sensation() == before);
  REQUIRE_THROWS_AS(env.set_state(wrong_size(2)), std::invalid_argument);
  REQUIRE_THROWS_AS(env.set_state(car_state(7.0, 13.0, 0.0, 0.0)), std::invalid_argument);
  REQUIRE_THROWS_WITH(env.set_state(car_state(7.0, 2.0, 0.5, 0.0)), Contains("throttle target"));
  REQUIRE_THROWS_AS(env.set_state(car_state(7.0, std::numeric_limits<double>::infinity(), 0, 0)),
                    std::invalid_argument);
  REQUIRE(env.sensation() == before);
  REQUIRE_THROWS_AS(CarVelocity({.control_hz = 0.0}), std::invalid_argument);
  REQUIRE_THROWS_AS(CarVelocity({.control_hz = -5.0}), std::invalid_argument);
  REQUIRE_THROWS_AS(CarVelocity({.episode_seconds = 0.0}), std::invalid_argument);
  REQUIRE_THROWS_AS(CarVelocity({.control_hz = 1.0, .episode_seconds = 0.2}),
                    std::invalid_argument);
}

TEST_CASE("CarVelocity: configured start and target velocities override the task's", "[env][car]") {
  // The paper's physical-car run: 2 -> 5 m/s.
  CarVelocity up({.task = CarTask::kUp2to7, .start_velocity = 2.0, .target_velocity = 5.0});
  CarVelocity down({.task = CarTask::kDown7to2, .target_velocity = 5.5});
  CarVelocity start_only({.task = CarTask::kUp2to7, .start_velocity = 0.0});
  for (int i = 0; i < 20; ++i) {
    CAPTURE(i);
    up.apply(CarVelocity::kThrottleUp);
    up.reset();
    down.reset();
    start_only.reset();
    CHECK(up.sensation()[0] == 5.0);
    CHECK(up.sensation()[1] == 2.0);
    CHECK(down.sensation()[0] == 5.5);
    CHECK(down.sensation()[1] == 7.0);  // the task's start
    CHECK(start_only.sensation()[0] == 7.0);
    CHECK(start_only.sensation()[1] == 0.0);
  }
  // The effective velocities: the configured one, else the task's, nothing where drawn.
  CHECK(CarVelocity::fixed_start_velocity({.task = CarTask::kUp2to7}) == 2.0);
  CHECK(CarVelocity::fixed_target_velocity({.task = CarTask::kUp2to7}) == 7.0);
  CHECK(CarVelocity::fixed_start_velocity({.task = CarTask::kDown7to2}) == 7.0);
  CHECK(CarVelocity::fixed_target_velocity({.task = CarTask::kDown7to2}) == 2.0);
  CHECK_FALSE(CarVelocity::fixed_start_velocity({.task = CarTask::kRandom}).has_value());
  CHECK_FALSE(CarVelocity::fixed_target_velocity({.task = CarTask::kRandom}).has_value());
  CHECK(CarVelocity::fixed_target_velocity(down.config()) == 5.5);
  CHECK(CarVelocity::fixed_start_velocity(down.config()) == 7.0);

  // Only the velocities change: the pedal draws (and so the whole run) follow the same generator
  // sequence as the task's own.
  CarVelocity plain({.task = CarTask::kUp2to7, .seed = 6});
  CarVelocity moved({.task = CarTask::kUp2to7, .start_velocity = 3.5, .seed = 6});
  for (int i = 0; i < 50; ++i) {
    CAPTURE(i);
    plain.reset();
    moved.reset();
    CHECK(moved.sensation()[2] == plain.sensation()[2]);
  }
}

TEST_CASE("CarVelocity: carrandom with one velocity fixed keeps the other random", "[env][car]") {
  CarVelocity plain({.task = CarTask::kRandom, .seed = 4});
  CarVelocity fixed_target({.task = CarTask::kRandom, .target_velocity = 5.5, .seed = 4});
  CarVelocity fixed_start({.task = CarTask::kRandom, .start_velocity = 2.0, .seed = 4});
  std::set<double> starts;
  std::set<double> targets;
  for (int i = 0; i < 300; ++i) {
    CAPTURE(i);
    plain.reset();
    fixed_target.reset();
    fixed_start.reset();
    const State p = plain.sensation();
    const State t = fixed_target.sensation();
    const State s = fixed_start.sensation();
    CHECK(t[0] == 5.5);
    CHECK(s[1] == 2.0);
    // Both velocities are still drawn: the random one is the plain task's, step for step, and so
    // is the throttle.
    CHECK(t[1] == p[1]);
    CHECK(s[0] == p[0]);
    CHECK(t[2] == p[2]);
    CHECK(s[2] == p[2]);
    starts.insert(t[1]);
    targets.insert(s[0]);
  }
  std::set<double> all;
  for (int v = 0; v <= 11; ++v) {
    all.insert(v);
  }
  CHECK(starts == all);
  CHECK(targets == all);
}

TEST_CASE("CarVelocity: start and target velocities outside 0-11 m/s are refused", "[env][car]") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const double v : {-0.1, 11.5, 12.0, nan, inf, -inf}) {
    CAPTURE(v);
    REQUIRE_THROWS_AS(CarVelocity({.start_velocity = v}), std::invalid_argument);
    REQUIRE_THROWS_AS(CarVelocity({.task = CarTask::kRandom, .target_velocity = v}),
                      std::invalid_argument);
  }
  REQUIRE_THROWS_WITH(CarVelocity({.start_velocity = 11.5}),
                      Contains("start_velocity is 11.5") && Contains("[0, 11]"));
  REQUIRE_THROWS_WITH(CarVelocity({.target_velocity = -0.1}),
                      Contains("target_velocity is -0.1") && Contains("[0, 11]"));
  REQUIRE_THROWS_WITH(CarVelocity({.target_velocity = nan}),
                      Contains("target_velocity is nan") && Contains("[0, 11]"));
  // The bounds themselves are accepted.
  CarVelocity low({.start_velocity = 0.0, .target_velocity = 11.0});
  REQUIRE(low.sensation()[0] == 11.0);
  REQUIRE(low.sensation()[1] == 0.0);
  CarVelocity high({.start_velocity = 11.0, .target_velocity = 0.0});
  REQUIRE(high.sensation()[0] == 0.0);
  REQUIRE(high.sensation()[1] == 11.0);
}

TEST_CASE("CarVelocity: a non-integer target gives consistent seeds, rewards and grid cells",
          "[env][car]") {
  CarVelocity env(
      {.task = CarTask::kUp2to7, .start_velocity = 2.0, .target_velocity = 5.5, .seed = 8});
  const auto seeds = env.seed_experiences();
  REQUIRE(seeds.size() == 25);
  for (std::size_t i = 0; i < seeds.size(); ++i) {
    CAPTURE(i);
    const Experience& e = seeds[i];
    REQUIRE(e.state[0] == 5.5);
    REQUIRE(e.next[0] == 5.5);
    REQUIRE(e.reward == Approx(-10.0 * std::abs(e.state[1] - 5.5)));
    CarVelocity check;
    check.set_state(e.state);
    check.apply(e.action);
    REQUIRE(check.sensation() == e.next);
  }
  REQUIRE(env.sensation()[0] == 5.5);  // left reset
  REQUIRE(env.sensation()[1] == 2.0);

  // On the target the reward is 0, and the grid has a cell whose centre is exactly there.
  env.set_state(car_state(5.5, 5.5, 0.0, 0.0));
  REQUIRE(env.apply(CarVelocity::kNothing) == 0.0);
  const StateSpace space = env.state_space();
  const State on_target = car_state(5.5, 5.5, 0.0, 0.0);
  const State c = space.center(space.index(on_target));
  for (int i = 0; i < 4; ++i) {
    CAPTURE(i);
    REQUIRE(c[i] == Approx(on_target[i]).margin(1e-9));
  }
  // 5.5 has a bin of its own on the target axis; 5.3 shares it (the nearest multiple of 0.5).
  REQUIRE(space.index(car_state(5.5, 5.5, 0.0, 0.0)) != space.index(car_state(5.0, 5.5, 0.0, 0.0)));
  REQUIRE(space.index(car_state(5.5, 5.5, 0.0, 0.0)) != space.index(car_state(6.0, 5.5, 0.0, 0.0)));
  REQUIRE(space.index(car_state(5.3, 5.5, 0.0, 0.0)) == space.index(car_state(5.5, 5.5, 0.0, 0.0)));
  // The velocity bins around the target separate 0.1 m/s steps on either side.
  REQUIRE(space.index(car_state(5.5, 5.4, 0.0, 0.0)) != space.index(on_target));
  REQUIRE(space.index(car_state(5.5, 5.6, 0.0, 0.0)) != space.index(on_target));
}

namespace {

// The discounted return of `steps` steps from the car's current state, each action from
// `policy(sensation)`.
template <class Policy>
double discounted_return(CarVelocity& env, double gamma, int steps, Policy policy) {
  double sum = 0.0;
  double discount = 1.0;
  for (int k = 0; k < steps; ++k) {
    sum += discount * env.apply(policy(env.sensation()));
    discount *= gamma;
  }
  return sum;
}

// Pedal to the target as hard as the actions allow: the fastest way to close the error.
Action bang_bang(const State& s) {
  if (std::abs(s[1] - s[0]) < 0.05) {
    return CarVelocity::kNothing;
  }
  return s[1] < s[0] ? CarVelocity::kThrottleUp : CarVelocity::kBrakeUp;
}

}  // namespace

TEST_CASE("CarVelocity: the return bound is above every policy's return and 0 at the target",
          "[env][car]") {
  const std::vector<CarVelocityConfig> configs{
      {},
      {.control_hz = 10.0},
      {.brake_lag = true},
      {.brake_lag = true, .observe_brake_position = true},
      {.brake_lag = true, .observe_brake_position = true, .observe_brake_velocity = true}};
  constexpr double kGamma = 0.95;
  Rng rng = make_rng(11);
  for (std::size_t c = 0; c < configs.size(); ++c) {
    CarVelocityConfig cfg = configs[c];
    cfg.task = CarTask::kRandom;
    cfg.seed = 40 + c;
    CarVelocity env(cfg);
    for (int episode = 0; episode < 40; ++episode) {
      CAPTURE(c, episode);
      env.reset();
      // Random pedals and brake actuator, then the state the policies start from.
      const auto pushes = uniform_int(rng, 0, 30);
      for (std::int64_t k = 0; k < pushes; ++k) {
        env.apply(static_cast<Action>(uniform_int(rng, 0, CarVelocity::kNumActions - 1)));
      }
      const State start = env.sensation();
      const double position = env.true_brake();
      const double velocity = env.brake_velocity();
      const double bound = env.return_bound(start, kGamma);
      CHECK(bound == CarVelocity::return_bound(cfg, start, kGamma));
      CHECK(bound <= 0.0);
      const auto from_start = [&](auto policy) {
        env.set_state(start);
        env.set_brake_actuator(position, velocity);
        return discounted_return(env, kGamma, 200, policy);
      };
      CHECK(from_start(bang_bang) <= bound + 1e-9);
      CHECK(from_start([](const State&) { return CarVelocity::kNothing; }) <= bound + 1e-9);
      Rng policy_rng = make_rng(static_cast<std::uint64_t>(episode));
      CHECK(from_start([&](const State&) {
              return static_cast<Action>(uniform_int(policy_rng, 0, CarVelocity::kNumActions - 1));
            }) <= bound + 1e-9);
    }
  }
  // 0 at the target, lower the further from it, and close to the fastest driving without lag:
  // from rest to 7 m/s bang-bang closes the error as fast as the throttle's ramp allows.
  const CarVelocity car;
  CHECK(car.return_bound(car_state(7.0, 7.0, 0.0, 0.0), kGamma) == 0.0);
  const double near = car.return_bound(car_state(7.0, 6.0, 0.0, 0.0), kGamma);
  const double far = car.return_bound(car_state(7.0, 2.0, 0.0, 0.0), kGamma);
  CHECK(near < 0.0);
  CHECK(far < 2.0 * near);
  CHECK(car.return_bound(car_state(7.0, 2.0, 0.4, 0.0), kGamma) > far);  // the throttle is down
  CarVelocity driven;
  driven.set_state(car_state(7.0, 2.0, 0.0, 0.0));
  const double fastest = discounted_return(driven, kGamma, 200, bang_bang);
  CHECK(fastest <= far);
  CHECK(fastest >= 1.25 * far);
  // Bad discounts and states are refused.
  CHECK_THROWS_WITH(car.return_bound(car_state(7.0, 2.0, 0.0, 0.0), 1.0), Contains("gamma"));
  CHECK_THROWS_WITH(car.return_bound(wrong_size(5), 0.9), Contains("expected 4"));
}

TEST_CASE("CarVelocity: set_brake_actuator restores the lag model's hidden state exactly",
          "[env][car]") {
  CarVelocity a({.brake_lag = true});
  a.set_state(car_state(2.0, 8.0, 0.0, 0.0));
  for (int i = 0; i < 5; ++i) {
    a.apply(CarVelocity::kBrakeUp);
  }
  REQUIRE(a.brake_velocity() != 0.0);
  CarVelocity b({.brake_lag = true});
  b.set_state(a.sensation());
  b.set_brake_actuator(a.true_brake(), a.brake_velocity());
  for (int i = 0; i < 10; ++i) {
    CHECK(a.apply(CarVelocity::kNothing) == b.apply(CarVelocity::kNothing));
    CHECK(a.sensation() == b.sensation());
    CHECK(a.true_brake() == b.true_brake());
  }
}
