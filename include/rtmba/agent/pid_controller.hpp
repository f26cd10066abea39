// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief PidController: the PID velocity controller the paper compares RTMBA with on the car
/// (Hester, Quinlan & Stone, ICRA 2012, section IV-B; docs/pid.md).

#include <array>
#include <cmath>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>

#include <rtmba/concepts.hpp>
#include <rtmba/env/car_velocity.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Gains and options of PidController. The defaults are the gains `rtmba-tune-pid` found
/// on the simulated random-velocities task at 20 Hz (docs/pid.md); tuned_direct() gives the gains
/// tuned for the direct-command variant.
struct PidConfig {
  /// @brief Proportional gain: pedal position per m/s of velocity error.
  double kp = 1.0;
  /// @brief Integral gain: pedal position per m of accumulated error (m/s x s).
  double ki = 1.8253119429590017;
  /// @brief Derivative gain: pedal position per m/s^2 of error rate.
  double kd = 0.019393939393939394;
  /// @brief true: command the pedal positions directly (CarVelocity::apply_pedals, no rate limit)
  /// instead of stepping them with the 5 pedal actions.
  bool direct = false;
  /// @brief NOTHING while the pedal targets are within this (L1 distance over both pedals) of the
  /// desired position; half the pedal step means "round the desired position to the nearest
  /// pedal level".
  double tolerance = 0.05;

  /// @brief The gains tuned for the direct-command variant (direct = true).
  [[nodiscard]] static PidConfig tuned_direct() {
    PidConfig c;
    c.kp = 1.03125;
    c.ki = 1.6732026143790848;
    c.kd = 0.017096585691627014;
    c.direct = true;
    return c;
  }
};

/// @brief A PID controller on the car's velocity error, the hand-tuned baseline of Hester,
/// Quinlan & Stone (ICRA 2012), here tuned on the simulator (docs/pid.md).
///
/// Each tick the PID output `u = kp e + ki integral(e) + kd de/dt` (e = target - current
/// velocity, dt = 1/control_hz) is a desired pedal position: u > 0 means throttle min(u, 0.4)
/// and no brake, u < 0 brake min(-u, 1) and no throttle. The controller then reaches it through
/// the same actuators as the learning agents: it takes the one of the 5 pedal actions whose
/// resulting targets are nearest the desired position (NOTHING while the targets are within
/// `tolerance` of it, or when no action gets closer). Anti-windup by conditional integration: the
/// integral is frozen while the output saturates a pedal in the direction the error pushes. In the
/// direct variant the caller sends pedals(s) to CarVelocity::apply_pedals instead.
///
/// It is an Agent: seed() ignores the seed experiences, first_action() and reset() clear the
/// integral and derivative memory.
///
/// @par Thread safety
/// Single-thread.
class PidController {
 public:
  /// @brief Its calls compute one control law and never block (answers_at_once_v).
  static constexpr bool kAnswersAtOnce = true;

  /// @brief The throttle bound of the car (CarVelocity::kMaxThrottle).
  static constexpr double kMaxThrottle = CarVelocity::kMaxThrottle;
  /// @brief The brake bound of the car (CarVelocity::kMaxBrake).
  static constexpr double kMaxBrake = CarVelocity::kMaxBrake;

  /// @brief A controller ticking at `control_hz`.
  /// @throws std::invalid_argument if a gain is not finite, the tolerance is negative, or
  /// control_hz is not positive and finite.
  explicit PidController(PidConfig cfg = {}, double control_hz = 20.0) : cfg_(cfg) {
    detail::check_finite(cfg_.kp, "kp", "PidController");
    detail::check_finite(cfg_.ki, "ki", "PidController");
    detail::check_finite(cfg_.kd, "kd", "PidController");
    if (!(std::isfinite(cfg_.tolerance) && cfg_.tolerance >= 0.0)) {
      throw std::invalid_argument("PidController: tolerance is " + std::to_string(cfg_.tolerance) +
                                  ", expected a value >= 0");
    }
    if (!(std::isfinite(control_hz) && control_hz > 0.0)) {
      throw std::invalid_argument("PidController: control_hz is " + std::to_string(control_hz) +
                                  ", expected a positive finite number");
    }
    dt_ = 1.0 / control_hz;
  }

  /// @brief Ignores the seed experiences (the PID learns nothing).
  void seed(std::span<const Experience> /*experiences*/) {}

  /// @brief Starts an episode (clears the memory) and returns the first pedal action.
  /// @throws std::invalid_argument unless s is a finite car state (4 features, or 5 with
  /// the brake's position).
  Action first_action(const State& s) {
    check_car_state(s, "PidController::first_action");
    reset();
    return action_toward(s, tick(s));
  }

  /// @brief The pedal action for state `s` (the reward is ignored).
  /// @throws std::invalid_argument unless s is a finite car state (4 features, or 5 with
  /// the brake's position).
  Action next_action(double /*reward*/, const State& s) {
    check_car_state(s, "PidController::next_action");
    return action_toward(s, tick(s));
  }

  /// @brief Ends an episode (nothing to learn).
  void last_action(double /*reward*/) {}

  /// @brief One PID tick: the desired (throttle, brake) position for state `s`. The direct
  /// variant sends this to CarVelocity::apply_pedals; call reset() at each episode start.
  /// @throws std::invalid_argument unless s is a finite car state (4 features, or 5 with
  /// the brake's position).
  std::pair<double, double> pedals(const State& s) {
    check_car_state(s, "PidController::pedals");
    return tick(s);
  }

  /// @brief Clears the integral and derivative memory.
  void reset() {
    integral_ = 0.0;
    last_error_ = 0.0;
    has_last_ = false;
    last_output_ = 0.0;
  }

  /// @brief The current PID state: "pid_integral", "pid_output".
  [[nodiscard]] Stats stats() const {
    return Stats{{"pid_integral", integral_}, {"pid_output", last_output_}};
  }

  /// @brief The configuration.
  [[nodiscard]] const PidConfig& config() const { return cfg_; }

  /// @brief The control period (1/control_hz).
  [[nodiscard]] double dt() const { return dt_; }

  /// @brief The pedal action that brings the targets of `s` nearest (throttle, brake) `desired`
  /// (see the class description). Pure.
  [[nodiscard]] Action action_toward(const State& s, std::pair<double, double> desired) const {
    const double thr = s[2];
    const double brk = s[3];
    const double step = CarVelocity::kPedalStep;
    // The targets each action leads to (docs/reference.md#car-velocity-control step 5, with the
    // bounds of step 6).
    const std::array<std::pair<double, double>, CarVelocity::kNumActions> next{{
        {thr, brk},
        {std::min(thr + step, kMaxThrottle), 0.0},
        {std::max(thr - step, 0.0), 0.0},
        {0.0, std::min(brk + step, kMaxBrake)},
        {0.0, std::max(brk - step, 0.0)},
    }};
    auto distance = [&](const std::pair<double, double>& p) {
      return std::abs(p.first - desired.first) + std::abs(p.second - desired.second);
    };
    const double here = distance(next[0]);
    if (here <= cfg_.tolerance + kTieMargin) {
      return CarVelocity::kNothing;
    }
    // On equal distances prefer the actions of the pedal that is wanted (BRAKE_DOWN, not
    // THROTTLE_DOWN, to ease the brake from 0.7 to a desired 0.3).
    static constexpr std::array<Action, 4> kThrottleFirst{1, 2, 3, 4};
    static constexpr std::array<Action, 4> kBrakeFirst{3, 4, 1, 2};
    Action best = CarVelocity::kNothing;
    double best_d = here;
    for (const Action a : desired.second > 0.0 ? kBrakeFirst : kThrottleFirst) {
      const double d = distance(next[static_cast<std::size_t>(a)]);
      if (d < best_d - kTieMargin) {
        best = a;
        best_d = d;
      }
    }
    return best;
  }

 private:
  // The car's observation: its four base features, and optionally the brake position and
  // velocity (CarVelocityConfig::observe_brake_position, observe_brake_velocity), which the
  // control law does not use. Any other size is refused as not the base features'.
  static void check_car_state(const State& s, const char* where) {
    const bool extended =
        s.size() > CarVelocity::kBaseFeatures && s.size() <= CarVelocity::kFullFeatures;
    detail::check_state(s, extended ? static_cast<int>(s.size()) : CarVelocity::kBaseFeatures,
                        where);
  }

  // Distances closer than this count as equal (rounding noise of the 0.1 pedal levels).
  static constexpr double kTieMargin = 1e-9;

  // The desired pedal position of output u.
  static std::pair<double, double> position_of(double u) {
    if (u > 0.0) {
      return {std::min(u, kMaxThrottle), 0.0};
    }
    return {0.0, std::min(-u, kMaxBrake)};
  }

  std::pair<double, double> tick(const State& s) {
    const double e = s[0] - s[1];
    const double derivative = has_last_ ? (e - last_error_) / dt_ : 0.0;
    const double candidate = integral_ + e * dt_;
    const double u_new = cfg_.kp * e + cfg_.ki * candidate + cfg_.kd * derivative;
    // Conditional integration: don't wind up while a pedal is saturated in the error's direction.
    const bool saturated = (u_new > kMaxThrottle && e > 0.0) || (u_new < -kMaxBrake && e < 0.0);
    if (!saturated) {
      integral_ = candidate;
    }
    const double u = cfg_.kp * e + cfg_.ki * integral_ + cfg_.kd * derivative;
    last_error_ = e;
    has_last_ = true;
    last_output_ = u;
    return position_of(u);
  }

  PidConfig cfg_;
  double dt_ = 0.0;
  double integral_ = 0.0;
  double last_error_ = 0.0;
  bool has_last_ = false;
  double last_output_ = 0.0;
};

static_assert(Agent<PidController>, "PidController must satisfy rtmba::Agent");

}  // namespace rtmba
