// SPDX-License-Identifier: MIT
#include <cmath>
#include <limits>
#include <stdexcept>

#include <catch2/catch.hpp>

#include <rtmba/agent/pid_controller.hpp>
#include <rtmba/env/car_velocity.hpp>

#include "support/support.hpp"

using namespace rtmba;
using rtmba::test::car_state;

namespace {

// A state of `n` features whose whole inline buffer is initialized (g++ -O3 otherwise warns
// about the unused coefficients of a short state on paths where the size check has thrown).
State wrong_size(int n) {
  State s = State::Zero(kMaxFeatures);
  s.resize(n);
  return s;
}

PidController gains(double kp, double ki, double kd, double hz = 20.0) {
  PidConfig c;
  c.kp = kp;
  c.ki = ki;
  c.kd = kd;
  return PidController(c, hz);
}

using P = std::pair<double, double>;

}  // namespace

TEST_CASE("PidController: the output maps to a throttle or a brake position", "[env][pid]") {
  auto pid = gains(0.05, 0.0, 0.0);
  REQUIRE(pid.pedals(car_state(7.0, 2.0, 0.0, 0.0)) == P{0.25, 0.0});
  REQUIRE(pid.pedals(car_state(11.0, 0.0, 0.0, 0.0)) == P{0.4, 0.0});  // capped at 0.4
  auto brake = gains(0.1, 0.0, 0.0);
  const P b = brake.pedals(car_state(2.0, 7.0, 0.0, 0.0));
  REQUIRE(b.first == 0.0);
  REQUIRE(b.second == Approx(0.5));
  REQUIRE(brake.pedals(car_state(0.0, 12.0, 0.0, 0.0)) == P{0.0, 1.0});  // capped at 1
  REQUIRE(brake.pedals(car_state(5.0, 5.0, 0.0, 0.0)) == P{0.0, 0.0});
}

TEST_CASE("PidController: integral and derivative terms use dt of the control period",
          "[env][pid]") {
  auto pi = gains(0.0, 1.0, 0.0);  // 20 Hz: dt = 0.05
  REQUIRE(pi.pedals(car_state(3.0, 2.0, 0.0, 0.0)).first == Approx(0.05));
  REQUIRE(pi.pedals(car_state(3.0, 2.0, 0.0, 0.0)).first == Approx(0.10));
  REQUIRE(pi.stats().at("pid_integral") == Approx(0.10));
  auto pi10 = gains(0.0, 1.0, 0.0, 10.0);  // dt = 0.1
  REQUIRE(pi10.pedals(car_state(3.0, 2.0, 0.0, 0.0)).first == Approx(0.1));

  auto pd = gains(0.1, 0.0, 0.01);
  // First tick: no derivative yet. e = 5 -> u = 0.5 -> throttle 0.4.
  REQUIRE(pd.pedals(car_state(7.0, 2.0, 0.0, 0.0)) == P{0.4, 0.0});
  // e = 4: u = 0.4 + 0.01 * (4 - 5) / 0.05 = 0.2.
  REQUIRE(pd.pedals(car_state(7.0, 3.0, 0.0, 0.0)).first == Approx(0.2));
  REQUIRE(pd.stats().at("pid_output") == Approx(0.2));
  pd.reset();
  REQUIRE(pd.pedals(car_state(7.0, 3.0, 0.0, 0.0)).first == Approx(0.4));  // memory cleared
}

TEST_CASE("PidController: anti-windup freezes the integral while a pedal saturates", "[env][pid]") {
  auto pid = gains(1.0, 1.0, 0.0);
  for (int i = 0; i < 100; ++i) {
    pid.pedals(car_state(7.0, 2.0, 0.0, 0.0));  // u = 5: throttle saturated
  }
  REQUIRE(pid.stats().at("pid_integral") == 0.0);
  pid.pedals(car_state(7.0, 6.8, 0.0, 0.0));  // e = 0.2: u = 0.2 + 0.01, unsaturated
  REQUIRE(pid.stats().at("pid_integral") == Approx(0.01));
  for (int i = 0; i < 100; ++i) {
    pid.pedals(car_state(0.0, 10.0, 0.0, 0.0));  // braking saturated: integral frozen too
  }
  REQUIRE(pid.stats().at("pid_integral") == Approx(0.01));
}

TEST_CASE("PidController: takes the one pedal action that moves toward the desired position",
          "[env][pid]") {
  const auto pid = gains(1.0, 0.0, 0.0);
  // (state targets, desired position) -> action
  REQUIRE(pid.action_toward(car_state(7, 2, 0.0, 0.0), {0.25, 0.0}) == CarVelocity::kThrottleUp);
  REQUIRE(pid.action_toward(car_state(7, 2, 0.3, 0.0), {0.33, 0.0}) == CarVelocity::kNothing);
  REQUIRE(pid.action_toward(car_state(7, 2, 0.3, 0.0), {0.36, 0.0}) == CarVelocity::kThrottleUp);
  REQUIRE(pid.action_toward(car_state(7, 2, 0.4, 0.0), {0.4, 0.0}) == CarVelocity::kNothing);
  REQUIRE(pid.action_toward(car_state(7, 2, 0.3, 0.0), {0.1, 0.0}) == CarVelocity::kThrottleDown);
  // Brake applied while throttle is wanted: THROTTLE_UP releases it and adds throttle...
  REQUIRE(pid.action_toward(car_state(7, 2, 0.0, 0.5), {0.3, 0.0}) == CarVelocity::kThrottleUp);
  // ...THROTTLE_DOWN only releases it when hardly any throttle is wanted.
  REQUIRE(pid.action_toward(car_state(7, 2, 0.0, 0.5), {0.02, 0.0}) == CarVelocity::kThrottleDown);
  // Throttle applied while braking is wanted: BRAKE_UP cuts it and brakes.
  REQUIRE(pid.action_toward(car_state(2, 7, 0.3, 0.0), {0.0, 0.5}) == CarVelocity::kBrakeUp);
  REQUIRE(pid.action_toward(car_state(2, 7, 0.0, 0.7), {0.0, 0.3}) == CarVelocity::kBrakeDown);
  REQUIRE(pid.action_toward(car_state(2, 7, 0.0, 0.7), {0.0, 0.74}) == CarVelocity::kNothing);
  REQUIRE(pid.action_toward(car_state(2, 7, 0.0, 0.7), {0.0, 0.76}) == CarVelocity::kBrakeUp);
  // No pedal wanted with throttle on: BRAKE_DOWN zeroes the throttle in one step.
  REQUIRE(pid.action_toward(car_state(7, 7, 0.3, 0.0), {0.0, 0.0}) == CarVelocity::kBrakeDown);
}

TEST_CASE("PidController: drives the car from 2 to 7 m/s and holds it", "[env][pid]") {
  CarVelocity env({.task = CarTask::kUp2to7, .seed = 3});
  PidController pid;
  Action a = pid.first_action(env.sensation());
  double ret = 0.0;
  double worst_late = 0.0;
  for (int t = 0; t < env.max_steps(); ++t) {
    const double r = env.apply(a);
    ret += r;
    a = pid.next_action(r, env.sensation());
    if (t >= env.max_steps() / 2) {
      worst_late = std::max(worst_late, std::abs(env.sensation()[1] - 7.0));
    }
  }
  CAPTURE(ret, worst_late);
  REQUIRE(worst_late < 0.3);  // holds 7 m/s over the last 5 s
  // 5 m/s of error at the start closes in about 1.5 s at full throttle: about -750 at 20 Hz.
  REQUIRE(ret > -800.0);
}

TEST_CASE("PidController: direct variant brakes from 7 to 2 m/s through apply_pedals",
          "[env][pid]") {
  CarVelocity env({.task = CarTask::kDown7to2, .seed = 3});
  PidController pid(PidConfig::tuned_direct());
  REQUIRE(pid.config().direct);
  pid.reset();
  for (int t = 0; t < env.max_steps(); ++t) {
    const auto [thr, brk] = pid.pedals(env.sensation());
    env.apply_pedals(thr, brk);
  }
  REQUIRE(std::abs(env.sensation()[1] - 2.0) < 0.2);
}

TEST_CASE("PidController: first_action clears the memory of the last episode", "[env][pid]") {
  PidController a;
  PidController b;
  const State s = car_state(5.0, 4.9, 0.2, 0.0);
  for (int i = 0; i < 50; ++i) {
    a.next_action(0.0, car_state(7.0, 6.95, 0.0, 0.0));
  }
  REQUIRE(a.stats().at("pid_integral") != 0.0);
  REQUIRE(a.first_action(s) == b.first_action(s));
  REQUIRE(a.stats() == b.stats());
  a.seed({});
  a.last_action(0.0);
}

TEST_CASE("PidController: bad states and configs are refused", "[env][pid]") {
  PidController pid;
  REQUIRE_THROWS_AS(pid.first_action(wrong_size(2)), std::invalid_argument);
  REQUIRE_THROWS_AS(
      pid.next_action(0.0, car_state(std::numeric_limits<double>::quiet_NaN(), 1.0, 0.0, 0.0)),
      std::invalid_argument);
  REQUIRE_THROWS_AS(pid.pedals(wrong_size(5)), std::invalid_argument);
  REQUIRE_THROWS_AS(PidController(PidConfig{}, 0.0), std::invalid_argument);
  PidConfig bad;
  bad.kp = std::numeric_limits<double>::infinity();
  REQUIRE_THROWS_AS(PidController(bad), std::invalid_argument);
  bad = PidConfig{};
  bad.tolerance = -0.1;
  REQUIRE_THROWS_AS(PidController(bad), std::invalid_argument);
}
