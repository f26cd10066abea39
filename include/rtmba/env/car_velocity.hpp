// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief CarVelocity: the autonomous car's velocity-control task (Hester, Quinlan & Stone,
/// ICRA 2012, section IV-B; docs/reference.md#car-velocity-control).

#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Which velocities an episode starts at and aims for (CarVelocityConfig::start_velocity
/// and target_velocity override them).
enum class CarTask {
  kUp2to7,    ///< `car2to7`: from 2 m/s to a target of 7 m/s
  kDown7to2,  ///< `car7to2`: from 7 m/s to a target of 2 m/s
  kRandom,    ///< `carrandom`: start and target each an integer drawn from 0..11 m/s
};

/// @brief Options of CarVelocity.
struct CarVelocityConfig {
  /// @brief Start and target velocities.
  CarTask task = CarTask::kUp2to7;
  /// @brief If set, every episode starts at this velocity (m/s, in [0, 11]) instead of the
  /// task's. For CarTask::kRandom the target stays random: both velocities are still drawn, so
  /// the targets follow the same sequence as without the override.
  std::optional<double> start_velocity = std::nullopt;
  /// @brief If set, every episode aims for this velocity (m/s, in [0, 11]) instead of the task's;
  /// for CarTask::kRandom the start stays random (drawn as without the override). With both set
  /// the task only names the run.
  std::optional<double> target_velocity = std::nullopt;
  /// @brief Actions per second; each apply() simulates 1/control_hz seconds
  /// (docs/reference.md#car-velocity-control, change 2: 20 Hz as in the paper; the reference
  /// simulates 10 Hz).
  double control_hz = kDefaultCarHz;
  /// @brief Simulated seconds per episode; max_steps() = round(episode_seconds * control_hz).
  double episode_seconds = 10.0;
  /// @brief Model the brake actuator's lag (second-order response) instead of an instant brake.
  bool brake_lag = false;
  /// @brief Observe the brake actuator's position as a fifth state feature, after the brake
  /// target. The paper's car senses "the current position of the brake and accelerator pedals"
  /// (Hester, Quinlan & Stone, ICRA 2012, section V-B); the reference simulation reports the
  /// targets, which with brake_lag hide where the brake is
  /// (docs/reference.md#car-velocity-control). The dynamics, the episodes and the reward are the
  /// same either way.
  bool observe_brake_position = false;
  /// @brief With observe_brake_position, also observe the brake actuator's velocity
  /// (brake_velocity()) as a sixth feature: with both, the observation is the actuator's whole
  /// state, so the lagged brake's next position is a function of what is observed
  /// (docs/reference.md#car-velocity-control). Needs observe_brake_position and control_hz >= 3.
  bool observe_brake_velocity = false;
  /// @brief Seed of the environment's own generator (start states, seeds).
  std::uint64_t seed = 1;
};

/// @brief The simulated velocity-control task of the autonomous car of Hester, Quinlan & Stone
/// (ICRA 2012), as the reference implementation simulates it
/// (docs/reference.md#car-velocity-control), with the two changes described there: pedal targets
/// are quantized by rounding (so the brake can hold 0.7) and the control period is a parameter.
///
/// Observed state [target velocity, current velocity, throttle target, brake target] (and, with
/// CarVelocityConfig::observe_brake_position, the brake's position, and with
/// CarVelocityConfig::observe_brake_velocity also its actuator's velocity); hidden the true pedal
/// positions (and the brake actuator's velocity when lagging, unless observed). Actions 0 NOTHING,
/// 1 THROTTLE_UP, 2 THROTTLE_DOWN, 3 BRAKE_UP, 4 BRAKE_DOWN. One apply(), in this order:
/// the reward -10 |v - v*| is taken from the state before the step; the true pedals move to
/// their targets (the brake with lag if configured); the velocity integrates
/// `accel = 0.0961 + 9.81 throttle - 9.81 brake - 0.01 v^2` over dt = 1/control_hz and is clipped
/// to [0, 12]; then the action changes the targets (one 0.1 step; pressing one pedal releases the
/// other), which take effect on the next apply(). The task never terminates; episodes end at
/// max_steps().
///
/// @par Thread safety
/// Single-thread.
class CarVelocity {
 public:
  static constexpr int kNumActions = 5;  ///< the five pedal actions
  /// @brief The features every observation starts with: [target, velocity, throttle target,
  /// brake target] (CarVelocityConfig::observe_brake_position adds a fifth,
  /// CarVelocityConfig::observe_brake_velocity a sixth).
  static constexpr int kBaseFeatures = 4;
  /// @brief The most features an observation has: the base ones, the brake's position and its
  /// velocity.
  static constexpr int kFullFeatures = kBaseFeatures + 2;
  static constexpr Action kNothing = 0;       ///< leave both targets
  static constexpr Action kThrottleUp = 1;    ///< release the brake, throttle +0.1
  static constexpr Action kThrottleDown = 2;  ///< release the brake, throttle -0.1
  static constexpr Action kBrakeUp = 3;       ///< release the throttle, brake +0.1
  static constexpr Action kBrakeDown = 4;     ///< release the throttle, brake -0.1

  static constexpr double kGravity = 9.81;       ///< g, m/s^2, scales both pedals
  static constexpr double kIdleAccel = 0.0961;   ///< idle minus rolling resistance, m/s^2
  static constexpr double kDragCoeff = 0.01;     ///< drag: kDragCoeff * v^2
  static constexpr double kMaxVelocity = 12.0;   ///< velocity bound (m/s), both features
  static constexpr double kMaxThrottle = 0.4;    ///< throttle bound
  static constexpr double kMaxBrake = 1.0;       ///< brake bound
  static constexpr double kPedalStep = 0.1;      ///< one action's change, and the quantum
  static constexpr double kRewardScale = -10.0;  ///< reward = kRewardScale * |v - v*|
  static constexpr double kMinReward = -120.0;   ///< reward_range().min
  /// @brief Lag model: the brake actuator's target velocity is kBrakeVelocityGain * error...
  static constexpr double kBrakeVelocityGain = 3.0;
  /// @brief ... and its velocity tracks that target at kBrakeVelocityRate per second.
  static constexpr double kBrakeVelocityRate = 3.0;
  /// @brief The brake actuator's velocity stays within +-kMaxBrakeVelocity (1/s): its target is
  /// within it (the error is at most 1) and, at kBrakeVelocityRate / control_hz <= 1, each step
  /// moves it only part of the way there.
  static constexpr double kMaxBrakeVelocity = kBrakeVelocityGain * kMaxBrake;
  /// @brief observe_brake_velocity needs at least this control rate (Hz), where the bound above
  /// holds (kBrakeVelocityRate / control_hz <= 1).
  static constexpr double kMinBrakeVelocityHz = kBrakeVelocityRate;
  /// @brief return_bound() sums at most this many steps (at 20 Hz the error closes in at most
  /// about 60).
  static constexpr int kReturnBoundSteps = 1000;
  static constexpr int kMaxStartVelocity = 11;  ///< carrandom draws integers 0..11 m/s
  /// @brief Configured start/target velocities are in [0, 11] m/s (limits::kCarVelocity).
  static constexpr double kMaxTaskVelocity = limits::kCarVelocity.hi;
  static constexpr int kNumSeeds = 25;              ///< seed_experiences() size
  static constexpr double kMaxSeedVelocity = 11.0;  ///< seeds' velocity U(0, 11)
  static constexpr int kMaxSeedBrakeSteps = 9;      ///< seeds' brake 0..0.9
  static constexpr double kUpStart = 2.0;           ///< car2to7 start (and car7to2 target)
  static constexpr double kUpTarget = 7.0;          ///< car2to7 target (and car7to2 start)

  /// @brief Builds the task and starts the first episode.
  /// @throws std::invalid_argument if control_hz or episode_seconds is not positive and finite,
  /// the episode is shorter than one step, a configured start or target velocity is outside
  /// [0, 11] or not finite, or observe_brake_velocity is set without observe_brake_position or
  /// below kMinBrakeVelocityHz.
  explicit CarVelocity(CarVelocityConfig cfg = {}) : cfg_(cfg), rng_(make_rng(cfg.seed)) {
    if (cfg_.start_velocity) {
      detail::check_limit(*cfg_.start_velocity, limits::kCarVelocity, "start_velocity",
                          "CarVelocity");
    }
    if (cfg_.target_velocity) {
      detail::check_limit(*cfg_.target_velocity, limits::kCarVelocity, "target_velocity",
                          "CarVelocity");
    }
    if (!(std::isfinite(cfg_.control_hz) && cfg_.control_hz > 0.0)) {
      throw std::invalid_argument("CarVelocity: control_hz is " + std::to_string(cfg_.control_hz) +
                                  ", expected a positive finite number");
    }
    if (cfg_.observe_brake_velocity && !cfg_.observe_brake_position) {
      throw std::invalid_argument(
          "CarVelocity: observe_brake_velocity needs observe_brake_position (the velocity is the "
          "sixth feature, after the position)");
    }
    if (cfg_.observe_brake_velocity && cfg_.control_hz < kMinBrakeVelocityHz) {
      // Appended piece by piece: g++ 12 at -O3 reports a false -Wrestrict for `"x" + string&&`.
      std::string m("CarVelocity: observe_brake_velocity needs control_hz >= ");
      m += format_number(kMinBrakeVelocityHz);
      m += " (where the brake velocity stays within +-";
      m += format_number(kMaxBrakeVelocity);
      m += " /s), got ";
      m += format_number(cfg_.control_hz);
      throw std::invalid_argument(m);
    }
    if (!(std::isfinite(cfg_.episode_seconds) && cfg_.episode_seconds > 0.0)) {
      throw std::invalid_argument("CarVelocity: episode_seconds is " +
                                  std::to_string(cfg_.episode_seconds) +
                                  ", expected a positive finite number");
    }
    const double steps = std::round(cfg_.episode_seconds * cfg_.control_hz);
    const Limit<double> steps_limit{static_cast<double>(limits::kEpisodeSteps.lo),
                                    static_cast<double>(limits::kEpisodeSteps.hi)};
    detail::check_limit(steps, steps_limit, "episode_seconds * control_hz (steps)", "CarVelocity");
    max_steps_ = static_cast<int>(steps);
    reset();
  }

  /// @brief [target velocity, current velocity, throttle target, brake target], and with
  /// observe_brake_position the brake position the last step drove with (true_brake()), and with
  /// observe_brake_velocity the actuator's velocity after it (brake_velocity()).
  [[nodiscard]] State sensation() const {
    // The clip only trims rounding: at control_hz >= kMinBrakeVelocityHz the velocity is within
    // the bound.
    return observation(target_, vel_, throttle_target_, brake_target_, true_brake_,
                       clip(brake_velocity_, -kMaxBrakeVelocity, kMaxBrakeVelocity));
  }

  /// @brief The size of sensation(): 4, 5 with observe_brake_position, 6 with
  /// observe_brake_velocity too.
  [[nodiscard]] int num_features() const {
    return kBaseFeatures + (cfg_.observe_brake_position ? 1 : 0) +
           (cfg_.observe_brake_velocity ? 1 : 0);
  }

  /// @brief One control period with pedal action `a`; returns -10 |v - v*| of the pre-step
  /// state.
  /// @throws std::out_of_range if a is outside [0, 5).
  double apply(Action a) {
    detail::check_action(a, kNumActions, "CarVelocity::apply");
    const double r = simulate();
    switch (a) {
      case kThrottleUp:
        brake_target_ = 0.0;
        if (throttle_target_ < kMaxThrottle) {
          throttle_target_ += kPedalStep;
        }
        break;
      case kThrottleDown:
        brake_target_ = 0.0;
        if (throttle_target_ > 0.0) {
          throttle_target_ -= kPedalStep;
        }
        break;
      case kBrakeUp:
        throttle_target_ = 0.0;
        if (brake_target_ < kMaxBrake) {
          brake_target_ += kPedalStep;
        }
        break;
      case kBrakeDown:
        throttle_target_ = 0.0;
        if (brake_target_ > 0.0) {
          brake_target_ -= kPedalStep;
        }
        break;
      default:  // kNothing
        break;
    }
    quantize_targets();
    return r;
  }

  /// @brief The direct-command variant: one control period like apply(), after which the pedal
  /// targets are set to the commanded positions (quantized to 0.1 like the actions' targets, so
  /// only the rate limit differs); they take effect on the next step.
  /// @returns the reward of the pre-step state.
  /// @throws std::invalid_argument if throttle is outside [0, 0.4] or brake outside [0, 1].
  double apply_pedals(double throttle_target, double brake_target) {
    detail::check_range(throttle_target, 0.0, kMaxThrottle, "throttle target",
                        "CarVelocity::apply_pedals");
    detail::check_range(brake_target, 0.0, kMaxBrake, "brake target", "CarVelocity::apply_pedals");
    const double r = simulate();
    throttle_target_ = throttle_target;
    brake_target_ = brake_target;
    quantize_targets();
    return r;
  }

  /// @brief The reward apply() returns in observed state `s` (whatever the action):
  /// -10 |v - v*| = kRewardScale * |s[1] - s[0]|. The task's reward is known to whoever sets the
  /// target, so planners may use it instead of a learned one (KnownReward).
  [[nodiscard]] static double reward_of(const State& s) {
    return kRewardScale * std::abs(s[1] - s[0]);
  }

  /// @brief An upper bound on the discounted return from observed state `s` under any policy:
  /// the return if |v - v*| closed as fast as the pedals could close it, so no policy does
  /// better. Each step's closing rate is the acceleration (or deceleration) with the throttle
  /// and brake as far as their rate limits let them be by that step: a target moves 0.1 per
  /// action and acts from the next step; the lagged brake's position (observed with
  /// observe_brake_position, else taken as anywhere in [0, 1]) moves at most kMaxBrakeVelocity
  /// per second; drag is counted only where it helps (slowing down: at the bound's own velocity,
  /// which is at most the car's). 0 at the target, more negative the further from it; the sum stops
  /// after kReturnBoundSteps steps (the rest, all negative, left out keeps it a bound). UCT can
  /// start the cells it has not visited at it (TexploreOptions::initial_values,
  /// docs/reference.md#uct-options-rtmba-adds).
  /// @throws std::invalid_argument if gamma is outside [0, 1) or `s` has not num_features()
  /// features.
  [[nodiscard]] double return_bound(const State& s, double gamma) const {
    return return_bound(cfg_, s, gamma);
  }

  /// @brief return_bound() of a car configured by `cfg` (the same checks).
  [[nodiscard]] static double return_bound(const CarVelocityConfig& cfg,
                                           const State& s,
                                           double gamma) {
    constexpr const char* kWhere = "CarVelocity::return_bound";
    detail::check_limit(gamma, limits::kDiscountBelowOne, "gamma", kWhere);
    const int features =
        kBaseFeatures + (cfg.observe_brake_position ? 1 : 0) + (cfg.observe_brake_velocity ? 1 : 0);
    if (s.size() != features) {
      throw std::invalid_argument(std::string(kWhere) + ": the state has " +
                                  std::to_string(s.size()) + " features, expected " +
                                  std::to_string(features));
    }
    const double hz = cfg.control_hz;
    const double target = s[0];
    const bool speed_up = s[1] < target;
    const double throttle0 = s[2];
    const double brake0 = s[3];
    // The brake position step k (0: the next) drives with: at most `hi`, at least `lo`.
    const bool rate_limited =
        cfg.brake_lag && cfg.observe_brake_position && hz >= kMinBrakeVelocityHz;
    const auto brake_reach = [&](int k, bool hi) {
      if (!cfg.brake_lag) {
        return hi ? std::min(kMaxBrake, brake0 + kPedalStep * k) : (k == 0 ? brake0 : 0.0);
      }
      if (!rate_limited) {
        return hi ? kMaxBrake : 0.0;
      }
      const double moved = kMaxBrakeVelocity * (k + 1) / hz;
      return hi ? std::min(kMaxBrake, s[4] + moved) : std::max(0.0, s[4] - moved);
    };
    double error = std::abs(s[1] - target);
    double sum = 0.0;
    double discount = 1.0;
    for (int k = 0; k < kReturnBoundSteps && error > 0.0; ++k) {
      sum += discount * kRewardScale * error;
      discount *= gamma;
      double rate = 0.0;  // the most |v - v*| can shrink by per second in step k
      if (speed_up) {
        const double throttle = std::min(kMaxThrottle, throttle0 + kPedalStep * k);
        rate = kIdleAccel + kGravity * (throttle - brake_reach(k, false));
      } else {
        const double throttle = k == 0 ? throttle0 : 0.0;
        // Drag at the bound's velocity keeps the bound below the car's error as long as a step's
        // change of it is less than the error (the map e -> e - drag(e) / hz increases): above
        // 2 kDragCoeff kMaxVelocity Hz; below, drag at the top velocity.
        const double v = hz > 2.0 * kDragCoeff * kMaxVelocity ? target + error : kMaxVelocity;
        rate = kGravity * (brake_reach(k, true) - throttle) + kDragCoeff * v * v - kIdleAccel;
      }
      error -= std::max(0.0, rate) / hz;
    }
    return sum;
  }

  /// @brief Always false: episodes end at max_steps().
  [[nodiscard]] bool terminal() const { return false; }

  /// @brief Starts an episode: the start and target velocities (the configured ones, else the
  /// task's), a throttle drawn from {0, 0.1, .., 0.4}, no brake, true pedals at their targets.
  void reset() {
    double target = 0.0;
    double start = 0.0;
    if (cfg_.task == CarTask::kRandom) {
      // Both are drawn even when one is configured, so the other follows the same sequence.
      target = static_cast<double>(uniform_int(rng_, 0, kMaxStartVelocity));
      start = static_cast<double>(uniform_int(rng_, 0, kMaxStartVelocity));
    }
    target_ = fixed_target_velocity(cfg_).value_or(target);
    vel_ = fixed_start_velocity(cfg_).value_or(start);
    throttle_target_ = pedal_level(uniform_int(rng_, 0, 4));
    brake_target_ = 0.0;
    true_throttle_ = throttle_target_;
    true_brake_ = 0.0;
    brake_velocity_ = 0.0;
  }

  /// @brief 5.
  [[nodiscard]] int num_actions() const { return kNumActions; }

  /// @brief The action before a real-time agent's first answer of an episode: NOTHING.
  [[nodiscard]] static Action idle_action() { return kNothing; }

  /// @brief The action on a tick a real-time agent has not answered: NOTHING, whatever came
  /// before, since the actuators hold the pedal targets the last action set (Hester, Quinlan &
  /// Stone, ICRA 2012, section IV-B: a sequential agent thinking leaves the pedals where they
  /// were).
  [[nodiscard]] static Action held_action(Action /*last*/) { return kNothing; }

  /// @brief [0, 0, 0, 0] .. [12, 12, 0.4, 1] (with observe_brake_position a fifth, 0 .. 1; with
  /// observe_brake_velocity a sixth, -3 .. 3).
  [[nodiscard]] FeatureBounds bounds() const {
    return FeatureBounds{observation(0.0, 0.0, 0.0, 0.0, 0.0, -kMaxBrakeVelocity),
                         observation(kMaxVelocity, kMaxVelocity, kMaxThrottle, kMaxBrake, kMaxBrake,
                                     kMaxBrakeVelocity)};
  }

  /// @brief [-120, 0].
  [[nodiscard]] RewardRange reward_range() const { return RewardRange{kMinReward, 0.0}; }

  /// @brief round(episode_seconds * control_hz): 200 by default, 100 at 10 Hz.
  [[nodiscard]] int max_steps() const { return max_steps_; }

  /// @brief The reference's 25 seed transitions (docs/reference.md#car-velocity-control): each
  /// from the current episode's target, a velocity U(0, 11), and with probability 1/2 a throttle
  /// in {0, .., 0.4} and no brake, otherwise no throttle and a brake in {0, .., 0.9}; action
  /// i mod 5; the environment is reset after each and once more at the end.
  std::vector<Experience> seed_experiences() {
    std::vector<Experience> seeds;
    seeds.reserve(kNumSeeds);
    reset();
    for (int i = 0; i < kNumSeeds; ++i) {
      const double v = uniform(rng_, 0.0, kMaxSeedVelocity);
      double thr = 0.0;
      double brk = 0.0;
      if (bernoulli(rng_, 0.5)) {
        thr = pedal_level(uniform_int(rng_, 0, 4));
      } else {
        brk = pedal_level(uniform_int(rng_, 0, kMaxSeedBrakeSteps));
      }
      const State s = observation(target_, v, thr, brk, brk, 0.0);
      set_state(s);
      Experience e;
      e.state = s;
      e.action = i % kNumActions;
      e.reward = apply(e.action);
      e.terminal = terminal();
      e.next = sensation();
      seeds.push_back(std::move(e));
      reset();
    }
    reset();
    return seeds;
  }

  /// @brief Sets the observed state and puts the true pedals at the targets with the brake at
  /// rest (as the reference's getExp does). `s` is the four base features, or num_features():
  /// with observe_brake_position also the brake's position (which then replaces the target's),
  /// with observe_brake_velocity also its velocity (which then replaces rest; without lag the
  /// next step puts the brake at its target whatever it is).
  /// @throws std::invalid_argument if s is not 4 (or num_features()) finite features inside
  /// bounds().
  void set_state(const State& s) {
    const bool full = s.size() == num_features();
    const bool with_position = full && cfg_.observe_brake_position;
    const bool with_velocity = full && cfg_.observe_brake_velocity;
    detail::check_state(s, full ? num_features() : kBaseFeatures, "CarVelocity::set_state");
    const FeatureBounds b = bounds();
    static constexpr std::array<const char*, kFullFeatures> kNames{
        "target velocity", "current velocity", "throttle target",
        "brake target",    "brake position",   "brake velocity"};
    for (int i = 0; i < s.size(); ++i) {
      detail::check_range(s[i], b.min[i], b.max[i], kNames.at(static_cast<std::size_t>(i)),
                          "CarVelocity::set_state");
    }
    target_ = s[0];
    vel_ = s[1];
    throttle_target_ = s[2];
    brake_target_ = s[3];
    true_throttle_ = throttle_target_;
    true_brake_ = with_position ? s[kBaseFeatures] : brake_target_;
    brake_velocity_ = with_velocity && cfg_.brake_lag ? s[kBaseFeatures + 1] : 0.0;
  }

  /// @brief The throttle position the last step drove with.
  [[nodiscard]] double true_throttle() const { return true_throttle_; }

  /// @brief The brake position the last step drove with.
  [[nodiscard]] double true_brake() const { return true_brake_; }

  /// @brief The brake actuator's velocity (position per second) of the lag model; always 0
  /// without lag.
  [[nodiscard]] double brake_velocity() const { return brake_velocity_; }

  /// @brief Sets the hidden brake actuator: its true position and its velocity (lag model), so
  /// that a state read with sensation(), true_brake() and brake_velocity() can be restored exactly
  /// (set_state() first, which puts the brake at rest at its target, then this). Without lag the
  /// next step puts the brake at its target whatever this sets.
  /// @throws std::invalid_argument if position is outside [0, 1] or velocity is not finite.
  void set_brake_actuator(double position, double velocity) {
    detail::check_range(position, 0.0, kMaxBrake, "brake position",
                        "CarVelocity::set_brake_actuator");
    detail::check_finite(velocity, "brake velocity", "CarVelocity::set_brake_actuator");
    true_brake_ = position;
    brake_velocity_ = cfg_.brake_lag ? velocity : 0.0;
  }

  /// @brief The planners' grid: bins centred on the target velocity every 0.5 m/s, the current
  /// velocity every 0.1 m/s and each pedal level (5 throttle, 11 brake values; an observed brake
  /// position as the target), and one bin for an observed brake velocity. A configured
  /// target that is not a multiple of 0.5 (5.3) shares the bin of the nearest one (5.5), whose
  /// centre the planners may query the model at; every experience of such a run has the same
  /// target, so the model cannot tell the two apart and predicts for the true one.
  [[nodiscard]] StateSpace state_space() const {
    constexpr double kTargetBin = 0.5;
    constexpr double kVelocityBin = 0.1;
    std::vector<Axis> axes{
        centred_axis(kMaxVelocity, kTargetBin), centred_axis(kMaxVelocity, kVelocityBin),
        centred_axis(kMaxThrottle, kPedalStep), centred_axis(kMaxBrake, kPedalStep)};
    if (cfg_.observe_brake_position) {
      axes.push_back(centred_axis(kMaxBrake, kPedalStep));  // the position, as the target
    }
    if (cfg_.observe_brake_velocity) {
      // One bin: the model learns from the velocity and the rollouts carry it, but the value
      // table does not split on it (13 bins of 0.5 /s made the real-time agent explore about
      // twice as long: docs/reference.md#car-velocity-control).
      axes.push_back(Axis{-kMaxBrakeVelocity, kMaxBrakeVelocity, 1});
    }
    return StateSpace(std::move(axes));
  }

  /// @brief The configuration.
  [[nodiscard]] const CarVelocityConfig& config() const { return cfg_; }

  /// @brief The name of save()'s section in a checkpoint.
  static constexpr std::string_view kCheckpointName = "CarVelocity";

  /// @brief Writes the configuration (compared by load()), the generator and the whole state
  /// (observed and hidden: true pedals, brake actuator velocity), so that a loaded copy goes on
  /// exactly as this one would (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    w.i64(static_cast<std::int64_t>(cfg_.task));
    w.boolean(cfg_.start_velocity.has_value());
    w.f64(cfg_.start_velocity.value_or(0.0));
    w.boolean(cfg_.target_velocity.has_value());
    w.f64(cfg_.target_velocity.value_or(0.0));
    w.f64(cfg_.control_hz);
    w.f64(cfg_.episode_seconds);
    w.boolean(cfg_.brake_lag);
    w.u64(cfg_.seed);
    write_rng(w, rng_);
    for (const double x : {target_, vel_, throttle_target_, brake_target_, true_throttle_,
                           true_brake_, brake_velocity_}) {
      w.f64(x);
    }
  }

  /// @brief Reads what save() wrote; all or nothing (a throwing load leaves the task as it was).
  /// @throws CheckpointError if a setting differs from this task's (naming both values) or a
  /// value is out of range (a velocity or pedal outside bounds(), a brake outside [0, 1]).
  void load(BinaryReader& r) {
    const auto differs = [&](const char* what, const std::string& in_file, const std::string& own) {
      r.fail(std::string("CarVelocity ") + what + " is " + in_file + " in the checkpoint but " +
             own + " in the environment it is loaded into");
    };
    const auto same_int = [&](const char* what, std::int64_t in_file, std::int64_t own) {
      if (in_file != own) {
        differs(what, std::to_string(in_file), std::to_string(own));
      }
    };
    const auto same_real = [&](const char* what, double in_file, double own) {
      if (std::bit_cast<std::uint64_t>(in_file) != std::bit_cast<std::uint64_t>(own)) {
        differs(what, std::to_string(in_file), std::to_string(own));
      }
    };
    const auto same_optional = [&](const char* what, std::optional<double> own) {
      const bool has = r.boolean(what);
      const double v = r.f64(what);
      same_int(what, has ? 1 : 0, own ? 1 : 0);
      if (has) {
        same_real(what, v, *own);
      }
    };
    same_int("task", r.i64("CarVelocity task"), static_cast<std::int64_t>(cfg_.task));
    same_optional("start_velocity", cfg_.start_velocity);
    same_optional("target_velocity", cfg_.target_velocity);
    same_real("control_hz", r.f64("CarVelocity control_hz"), cfg_.control_hz);
    same_real("episode_seconds", r.f64("CarVelocity episode_seconds"), cfg_.episode_seconds);
    same_int("brake_lag", r.boolean("CarVelocity brake_lag") ? 1 : 0, cfg_.brake_lag ? 1 : 0);
    const std::uint64_t seed = r.u64("CarVelocity seed");
    if (seed != cfg_.seed) {
      differs("seed", std::to_string(seed), std::to_string(cfg_.seed));
    }
    Rng rng = read_rng(r, "CarVelocity generator");
    const auto in = [&](const char* what, double lo, double hi) {
      const double x = r.finite(what);
      if (x < lo || x > hi) {
        r.fail(std::string(what) + " is " + std::to_string(x) + ", expected " + std::to_string(lo) +
               " to " + std::to_string(hi));
      }
      return x;
    };
    const double target = in("CarVelocity target velocity", 0.0, kMaxVelocity);
    const double vel = in("CarVelocity velocity", 0.0, kMaxVelocity);
    const double throttle_target = in("CarVelocity throttle target", 0.0, kMaxThrottle);
    const double brake_target = in("CarVelocity brake target", 0.0, kMaxBrake);
    const double true_throttle = in("CarVelocity true throttle", 0.0, kMaxThrottle);
    const double true_brake = in("CarVelocity true brake", 0.0, kMaxBrake);
    const double brake_velocity = r.finite("CarVelocity brake velocity");
    rng_ = rng;
    target_ = target;
    vel_ = vel;
    throttle_target_ = throttle_target;
    brake_target_ = brake_target;
    true_throttle_ = true_throttle;
    true_brake_ = true_brake;
    brake_velocity_ = brake_velocity;
  }

  /// @brief The velocity every episode of `cfg` starts at: cfg.start_velocity if set, else the
  /// task's (2 m/s for car2to7, 7 for car7to2); nothing if it is drawn (carrandom).
  [[nodiscard]] static std::optional<double> fixed_start_velocity(const CarVelocityConfig& cfg) {
    if (cfg.start_velocity) {
      return cfg.start_velocity;
    }
    switch (cfg.task) {
      case CarTask::kUp2to7:
        return kUpStart;
      case CarTask::kDown7to2:
        return kUpTarget;
      case CarTask::kRandom:
        break;
    }
    return std::nullopt;
  }

  /// @brief The velocity every episode of `cfg` aims for: cfg.target_velocity if set, else the
  /// task's (7 m/s for car2to7, 2 for car7to2); nothing if it is drawn (carrandom).
  [[nodiscard]] static std::optional<double> fixed_target_velocity(const CarVelocityConfig& cfg) {
    if (cfg.target_velocity) {
      return cfg.target_velocity;
    }
    switch (cfg.task) {
      case CarTask::kUp2to7:
        return kUpTarget;
      case CarTask::kDown7to2:
        return kUpStart;
      case CarTask::kRandom:
        break;
    }
    return std::nullopt;
  }

 private:
  static double clip(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

  // Pedal levels are multiples of kPedalStep = 1 / kLevelsPerUnit.
  static constexpr double kLevelsPerUnit = 10.0;

  static double pedal_level(std::int64_t k) { return static_cast<double>(k) / kLevelsPerUnit; }

  // docs/reference.md#car-velocity-control, change 1: round to the nearest level (the reference
  // truncates).
  static double quantize(double x) { return std::round(x * kLevelsPerUnit) / kLevelsPerUnit; }

  // A state of the observation's layout: the four base features, and the brake position and
  // velocity if they are observed.
  [[nodiscard]] State observation(double target,
                                  double vel,
                                  double throttle_target,
                                  double brake_target,
                                  double brake_position,
                                  double brake_velocity) const {
    State s(num_features());
    s[0] = target;
    s[1] = vel;
    s[2] = throttle_target;
    s[3] = brake_target;
    if (cfg_.observe_brake_position) {
      s[kBaseFeatures] = brake_position;
    }
    if (cfg_.observe_brake_velocity) {
      s[kBaseFeatures + 1] = brake_velocity;
    }
    return s;
  }

  static Axis centred_axis(double max, double width) {
    const int bins = static_cast<int>(std::lround(max / width)) + 1;
    return Axis{-width / 2.0, max + width / 2.0, bins};
  }

  void quantize_targets() {
    throttle_target_ = quantize(clip(throttle_target_, 0.0, kMaxThrottle));
    brake_target_ = quantize(clip(brake_target_, 0.0, kMaxBrake));
  }

  // Steps 1-4 of docs/reference.md#car-velocity-control: reward, actuators, dynamics. Returns the
  // reward.
  double simulate() {
    const double r = kRewardScale * std::abs(vel_ - target_);  // reward_of() of the state
    const double hz = cfg_.control_hz;
    if (cfg_.brake_lag) {
      const double step = brake_velocity_ / hz;
      const double velocity_target = kBrakeVelocityGain * (brake_target_ - true_brake_);
      brake_velocity_ += (velocity_target - brake_velocity_) * kBrakeVelocityRate / hz;
      true_brake_ += step;
    } else {
      true_brake_ = brake_target_;
    }
    true_brake_ = clip(true_brake_, 0.0, kMaxBrake);
    true_throttle_ = clip(throttle_target_, 0.0, kMaxThrottle);
    const double accel =
        kIdleAccel + kGravity * true_throttle_ - kGravity * true_brake_ - kDragCoeff * vel_ * vel_;
    vel_ = clip(vel_ + accel / hz, 0.0, kMaxVelocity);
    return r;
  }

  CarVelocityConfig cfg_;
  Rng rng_;
  int max_steps_ = 0;
  double target_ = 0.0;
  double vel_ = 0.0;
  double throttle_target_ = 0.0;
  double brake_target_ = 0.0;
  double true_throttle_ = 0.0;
  double true_brake_ = 0.0;
  double brake_velocity_ = 0.0;  // brake actuator velocity (lag model only)
};

static_assert(Environment<CarVelocity>, "CarVelocity must satisfy rtmba::Environment");

}  // namespace rtmba
