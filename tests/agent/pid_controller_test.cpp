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

TEST_CASE("PidController: a short episode matches a hand computation of the PID and the car",
          "[env][pid]") {
  // An independent check of the tuned controller (the mean returns of
  // pid_controller_slow_test.cpp are pinned from the project's own tuning tool): three ticks at
  // 20 Hz (dt = 0.05) with the default gains kp = 1, ki = 1.8253119, kd = 0.0193939, from
  // (target, v, throttle, brake) = (7, 6.95, 0.2, 0), through the car dynamics of
  // include/rtmba/env/car_velocity.hpp (reward -10 |v - 7| of the pre-step state, then
  // v += (0.0961 + 9.81 thr - 9.81 brk - 0.01 v^2) dt with the pedals at their targets, then the
  // action moves the targets) and the PID of docs/pid.md (u = kp e + ki I + kd de/dt; u > 0 a
  // throttle, u < 0 a brake position; the action whose targets get nearest it in L1, NOTHING
  // within 0.05; brake actions first when braking).
  //
  // tick 0: e = 0.05, I = 0.0025, no derivative yet: u = 0.05 + 1.8253 * 0.0025 = 0.054563.
  //   From throttle 0.2: NOTHING is 0.1454 away, THROTTLE_DOWN (0.1) 0.0454, BRAKE_DOWN (0)
  //   0.0546 -> THROTTLE_DOWN. Reward -10 * 0.05 = -0.5; accel = 0.0961 + 1.962 - 0.483025
  //   = 1.575075, v = 6.95 + 0.07875375 = 7.02875375; throttle target 0.1.
  // tick 1: e = -0.02875375, de/dt = (e - 0.05) / 0.05 = -1.575075, I = 0.0025 - 0.00143769 =
  //   0.00106231: u = -0.02875375 + 0.00193904 - 0.03054691 = -0.0573616, a brake of 0.0574.
  //   From (0.1, 0): BRAKE_UP (0, 0.1) is 0.0426 away, BRAKE_DOWN (0, 0) 0.0574 -> BRAKE_UP.
  //   Reward -0.2875375; accel = 0.0961 + 0.981 - 0.49403384 = 0.58306616,
  //   v = 7.02875375 + 0.02915331 = 7.05790706; targets (0, 0.1).
  // tick 2: e = -0.05790706, de/dt = -0.58306621, I = -0.00183304: u = -0.05790706 - 0.00334587
  //   - 0.01130795 = -0.0725609. The brake target 0.1 is 0.0274 away, within 0.05 -> NOTHING.
  //   Reward -0.5790706; accel = 0.0961 - 0.981 - 0.49814052 = -1.38304052,
  //   v = 7.05790706 - 0.06915203 = 6.98875503.
  CarVelocity env({.task = CarTask::kUp2to7, .seed = 3});
  env.set_state(car_state(7.0, 6.95, 0.2, 0.0));
  PidController pid;
  Action a = pid.first_action(env.sensation());
  CHECK(pid.stats().at("pid_output") == Approx(0.054563279857).margin(1e-9));
  CHECK(a == CarVelocity::kThrottleDown);
  CHECK(env.apply(a) == Approx(-0.5).margin(1e-9));
  CHECK(env.sensation()[1] == Approx(7.02875375).margin(1e-9));
  CHECK(env.sensation()[2] == Approx(0.1).margin(1e-12));

  a = pid.next_action(-0.5, env.sensation());
  CHECK(pid.stats().at("pid_integral") == Approx(0.0010623125).margin(1e-12));
  CHECK(pid.stats().at("pid_output") == Approx(-0.0573616074).margin(1e-9));
  CHECK(a == CarVelocity::kBrakeUp);
  CHECK(env.apply(a) == Approx(-0.2875375).margin(1e-9));
  CHECK(env.sensation()[1] == Approx(7.05790706036).margin(1e-9));
  CHECK(env.sensation()[2] == 0.0);
  CHECK(env.sensation()[3] == Approx(0.1).margin(1e-12));

  a = pid.next_action(-0.2875375, env.sensation());
  CHECK(pid.stats().at("pid_output") == Approx(-0.0725608818).margin(1e-9));
  CHECK(a == CarVelocity::kNothing);
  CHECK(env.apply(a) == Approx(-0.5790706036).margin(1e-9));
  CHECK(env.sensation()[1] == Approx(6.98875503432).margin(1e-9));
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

TEST_CASE(
    "PidController: ignores the brake position and velocity of a five- or six-feature car "
    "state",
    "[env][pid]") {
  const bool velocity = GENERATE(false, true);
  CAPTURE(velocity);
  PidController four;
  PidController five;
  CarVelocity car({.task = CarTask::kDown7to2,
                   .brake_lag = true,
                   .observe_brake_position = true,
                   .observe_brake_velocity = velocity});
  const auto base = [](const State& s) { return car_state(s[0], s[1], s[2], s[3]); };
  State s = car.sensation();
  REQUIRE(s.size() == (velocity ? 6 : 5));
  Action a = five.first_action(s);
  REQUIRE(a == four.first_action(base(s)));
  for (int t = 0; t < 40; ++t) {
    CAPTURE(t);
    const double r = car.apply(a);
    s = car.sensation();
    a = five.next_action(r, s);
    REQUIRE(a == four.next_action(r, base(s)));
  }
  REQUIRE(five.stats() == four.stats());
}

TEST_CASE("PidController: bad states and configs are refused", "[env][pid]") {
  PidController pid;
  REQUIRE_THROWS_AS(pid.first_action(wrong_size(2)), std::invalid_argument);
  REQUIRE_THROWS_AS(
      pid.next_action(0.0, car_state(std::numeric_limits<double>::quiet_NaN(), 1.0, 0.0, 0.0)),
      std::invalid_argument);
  REQUIRE_THROWS_AS(pid.pedals(wrong_size(7)), std::invalid_argument);
  REQUIRE_THROWS_AS(pid.pedals(wrong_size(3)), std::invalid_argument);
  REQUIRE_THROWS_AS(PidController(PidConfig{}, 0.0), std::invalid_argument);
  PidConfig bad;
  bad.kp = std::numeric_limits<double>::infinity();
  REQUIRE_THROWS_AS(PidController(bad), std::invalid_argument);
  bad = PidConfig{};
  bad.tolerance = -0.1;
  REQUIRE_THROWS_AS(PidController(bad), std::invalid_argument);
}
