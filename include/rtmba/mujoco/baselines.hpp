// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief The baselines a control engineer would write for the MuJoCo tasks (docs/mujoco.md#
/// baselines): an energy-based swing-up with an LQR balance for the pendulum, the cart-pole and
/// the acrobot, and a PD reacher. Each is an Agent that computes a control law on the state and
/// sends the discrete action whose levels are nearest it (carrying the rounding error into the next
/// tick: error diffusion), through the same actuators as the learners.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <rtmba/types.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

namespace detail {

// The action of `levels` (per actuator, the first changing fastest, as MujocoEnv's "levels"
// mode numbers them) whose levels are nearest the controls `u`.
inline Action nearest_levels_action(const std::vector<std::vector<double>>& levels,
                                    std::span<const double> u) {
  Action a = 0;
  Action radix = 1;
  for (std::size_t i = 0; i < levels.size(); ++i) {
    std::size_t best = 0;
    for (std::size_t k = 1; k < levels[i].size(); ++k) {
      if (std::fabs(levels[i][k] - u[i]) < std::fabs(levels[i][best] - u[i])) {
        best = k;
      }
    }
    a += static_cast<Action>(best) * radix;
    radix *= static_cast<Action>(levels[i].size());
  }
  return a;
}

// Error diffusion (sigma-delta modulation) onto the levels: each actuator's quantization error
// is carried into its next control, so that over a few ticks the levels average to the
// control law's output even where it lies between them (a balance needs forces below the
// smallest level). The carried error is clipped to the actuator's largest level.
class LevelModulator {
 public:
  explicit LevelModulator(std::vector<std::vector<double>> levels)
      : levels_(std::move(levels)), error_(levels_.size(), 0.0) {}

  // The action for the controls `u`; updates the carried errors.
  Action action(std::span<const double> u) {
    std::vector<double> want(u.size());
    for (std::size_t i = 0; i < u.size(); ++i) {
      want[i] = u[i] + error_[i];
    }
    const Action a = nearest_levels_action(levels_, want);
    Action rest = a;
    for (std::size_t i = 0; i < levels_.size(); ++i) {
      const auto n = static_cast<Action>(levels_[i].size());
      const double level = levels_[i][static_cast<std::size_t>(rest % n)];
      rest /= n;
      double bound = 0.0;
      for (const double x : levels_[i]) {
        bound = std::max(bound, std::fabs(x));
      }
      error_[i] = std::clamp(want[i] - level, -bound, bound);
    }
    return a;
  }

  // Forgets the carried errors (a new episode).
  void reset() { std::fill(error_.begin(), error_.end(), 0.0); }

  [[nodiscard]] const std::vector<std::vector<double>>& levels() const { return levels_; }

 private:
  std::vector<std::vector<double>> levels_;
  std::vector<double> error_;
};

inline void check_levels(const std::vector<std::vector<double>>& levels,
                         std::size_t actuators,
                         std::string_view where) {
  if (levels.size() != actuators) {
    throw std::invalid_argument(std::string(where) + ": " + std::to_string(levels.size()) +
                                " actuators' levels, expected " + std::to_string(actuators));
  }
  for (const auto& l : levels) {
    if (l.empty()) {
      throw std::invalid_argument(std::string(where) + ": an actuator has no levels");
    }
    for (const double x : l) {
      detail::check_finite(x, "level", where);
    }
  }
}

inline double wrap_pi(double x) {
  constexpr double kPi = std::numbers::pi;
  const double y = std::fmod(x + kPi, 2.0 * kPi);
  return (y < 0.0 ? y + 2.0 * kPi : y) - kPi;
}

// The Agent calls every baseline shares: each tick the control law of `Derived` on the state,
// sent as the nearest levels (error diffusion, LevelModulator). `Derived` provides kFeatures,
// kFirstAction and kNextAction (the names in its errors) and
// `Action choose(const State&, LevelModulator&)`, and sets its levels in its constructor.
template <class Derived>
class BaselineAgent {
 public:
  static constexpr bool kAnswersAtOnce = true;  ///< one control law per call, never blocks

  void seed(std::span<const Experience> /*seeds*/) {}

  /// @brief Starts an episode (forgets the carried quantization error).
  Action first_action(const State& s) {
    mod_.reset();
    return act(s, Derived::kFirstAction);
  }

  Action next_action(double /*reward*/, const State& s) { return act(s, Derived::kNextAction); }

  void last_action(double /*reward*/) {}

  [[nodiscard]] Stats stats() const { return {}; }

 protected:
  void set_levels(std::vector<std::vector<double>> levels) {
    mod_ = LevelModulator(std::move(levels));
  }

 private:
  Action act(const State& s, std::string_view where) {
    check_state(s, Derived::kFeatures, where);
    return static_cast<Derived&>(*this).choose(s, mod_);
  }

  LevelModulator mod_{{}};
};

}  // namespace detail

/// @brief Parameters of PendulumSwingUp; the defaults fit data/mujoco/pendulum.xml at 50 Hz.
struct PendulumSwingUpConfig {
  double mass = 1.0;      ///< the tip mass, kg
  double length = 0.5;    ///< pivot to mass, m
  double gravity = 9.81;  ///< m/s^2
  /// Energy gain: the swing-up torque is energy_gain x (energy deficit, J) x angular velocity,
  /// saturated by the levels.
  double energy_gain = 4.0;
  /// The balance law u = -(k_angle angle + k_velocity velocity): the discrete LQR of the
  /// linearized pendulum at 50 Hz with Q = diag(10, 1), R = 1 (docs/mujoco.md#baselines).
  double k_angle = 10.191222185838107;
  double k_velocity = 2.339484750099666;
  /// Balance once |angle| < balance_angle (rad) ...
  double balance_angle = 0.5;
  /// ... and the energy is within balance_energy of the upright's (J).
  double balance_energy = 1.0;
  /// The torque levels of the actions (MujocoEnv's "levels" of the one actuator).
  std::vector<double> levels = {-2.0, -1.0, 0.0, 1.0, 2.0};
};

/// @brief Energy-based swing-up (Astrom & Furuta, Automatica 2000) with an LQR balance for a
/// pendulum whose state is [angle (0 upright, wrapped), angular velocity].
///
/// The energy E = 1/2 m l^2 w^2 + m g l (cos angle - 1) is 0 upright at rest; its rate is the
/// torque times w, so the torque energy_gain (-E) w pumps energy in until E reaches 0. Near the
/// top (both thresholds) the LQR law takes over. The action is the level nearest the torque.
///
/// @par Thread safety
/// Single-thread.
class PendulumSwingUp : public detail::BaselineAgent<PendulumSwingUp> {
 public:
  /// @throws std::invalid_argument for non-finite or non-positive physical parameters or no
  /// levels.
  explicit PendulumSwingUp(PendulumSwingUpConfig cfg = {}) : cfg_(std::move(cfg)) {
    constexpr std::string_view where = "PendulumSwingUp";
    for (const double x : {cfg_.mass, cfg_.length, cfg_.gravity}) {
      if (!(std::isfinite(x) && x > 0.0)) {
        throw std::invalid_argument(std::string(where) +
                                    ": mass, length and gravity must be "
                                    "positive and finite, got " +
                                    std::to_string(x));
      }
    }
    detail::check_levels({cfg_.levels}, 1, where);
    set_levels({cfg_.levels});
  }

  /// @brief The torque for state `s` = [angle, angular velocity].
  [[nodiscard]] double torque(const State& s) const {
    const double th = detail::wrap_pi(s[0]);
    const double w = s[1];
    const double m = cfg_.mass;
    const double l = cfg_.length;
    const double e = 0.5 * m * l * l * w * w + m * cfg_.gravity * l * (std::cos(th) - 1.0);
    if (std::fabs(th) < cfg_.balance_angle && std::fabs(e) < cfg_.balance_energy) {
      return -(cfg_.k_angle * th + cfg_.k_velocity * w);
    }
    // From rest at the bottom, w = 0: push to start the swing.
    const double pump = std::fabs(w) < 1e-3 ? 1.0 : w;
    return cfg_.energy_gain * (-e) * pump;
  }

  [[nodiscard]] const PendulumSwingUpConfig& config() const { return cfg_; }

 private:
  friend class detail::BaselineAgent<PendulumSwingUp>;
  static constexpr int kFeatures = 2;
  static constexpr std::string_view kFirstAction = "PendulumSwingUp::first_action";
  static constexpr std::string_view kNextAction = "PendulumSwingUp::next_action";

  Action choose(const State& s, detail::LevelModulator& mod) const {
    const double u = torque(s);
    return mod.action(std::span<const double>(&u, 1));
  }

  PendulumSwingUpConfig cfg_;
};

/// @brief Parameters of CartPoleSwingUp; the defaults fit data/mujoco/cartpole.xml at 50 Hz.
struct CartPoleSwingUpConfig {
  double pole_mass = 0.1;          ///< kg
  double pole_com = 0.5;           ///< pivot to the pole's centre of mass, m
  double pole_inertia = 0.033333;  ///< about the pivot, kg m^2
  double gravity = 9.81;           ///< m/s^2
  /// Swing-up force per J of energy deficit (N/J), its sign the one that pumps energy in.
  double energy_gain = 25.0;
  /// Centring during the swing-up: -(k_centre x + k_centre_velocity v) N.
  double k_centre = 4.0;
  double k_centre_velocity = 4.0;
  /// The balance law F = k . [x, v, angle, w]: the discrete LQR of the linearized cart-pole at
  /// 50 Hz with Q = diag(1, 1, 10, 1), R = 1 (docs/mujoco.md#baselines).
  double k_x = 0.9069704623697866;
  double k_v = 2.1095722850978245;
  double k_angle = 30.410015490430943;
  double k_w = 7.757770300804069;
  double balance_angle = 0.4;  ///< balance once |angle| < this (rad)
  /// The force levels of the actions.
  std::vector<double> levels = {-10.0, -5.0, 0.0, 5.0, 10.0};
};

/// @brief Energy-based swing-up with an LQR balance for a cart-pole whose state is [cart
/// position, cart velocity, pole angle (0 upright, wrapped), pole angular velocity]. On the
/// balance task (the pole starts upright) it is the LQR alone.
///
/// The pole's energy E = 1/2 J w^2 + m g l (cos angle - 1) changes at -m l a w cos(angle) with
/// the cart's acceleration a, so a force energy_gain E sign(w cos angle) pumps energy in while
/// E < 0 (Astrom & Furuta, Automatica 2000); a PD term keeps the cart near the middle.
///
/// @par Thread safety
/// Single-thread.
class CartPoleSwingUp : public detail::BaselineAgent<CartPoleSwingUp> {
 public:
  /// @throws std::invalid_argument for non-positive physical parameters or no levels.
  explicit CartPoleSwingUp(CartPoleSwingUpConfig cfg = {}) : cfg_(std::move(cfg)) {
    constexpr std::string_view where = "CartPoleSwingUp";
    for (const double x : {cfg_.pole_mass, cfg_.pole_com, cfg_.pole_inertia, cfg_.gravity}) {
      if (!(std::isfinite(x) && x > 0.0)) {
        throw std::invalid_argument(std::string(where) +
                                    ": the pole's mass, centre, inertia "
                                    "and gravity must be positive and finite, got " +
                                    std::to_string(x));
      }
    }
    detail::check_levels({cfg_.levels}, 1, where);
    set_levels({cfg_.levels});
  }

  /// @brief The force for state `s`.
  [[nodiscard]] double force(const State& s) const {
    const double x = s[0];
    const double v = s[1];
    const double th = detail::wrap_pi(s[2]);
    const double w = s[3];
    if (std::fabs(th) < cfg_.balance_angle) {
      return cfg_.k_x * x + cfg_.k_v * v + cfg_.k_angle * th + cfg_.k_w * w;
    }
    const double e = 0.5 * cfg_.pole_inertia * w * w +
                     cfg_.pole_mass * cfg_.gravity * cfg_.pole_com * (std::cos(th) - 1.0);
    const double c = w * std::cos(th);
    const double dir = std::fabs(c) < 1e-3 ? 1.0 : (c > 0.0 ? 1.0 : -1.0);
    return cfg_.energy_gain * e * dir - (cfg_.k_centre * x + cfg_.k_centre_velocity * v);
  }

  [[nodiscard]] const CartPoleSwingUpConfig& config() const { return cfg_; }

 private:
  friend class detail::BaselineAgent<CartPoleSwingUp>;
  static constexpr int kFeatures = 4;
  static constexpr std::string_view kFirstAction = "CartPoleSwingUp::first_action";
  static constexpr std::string_view kNextAction = "CartPoleSwingUp::next_action";

  Action choose(const State& s, detail::LevelModulator& mod) const {
    const double u = force(s);
    return mod.action(std::span<const double>(&u, 1));
  }

  CartPoleSwingUpConfig cfg_;
};

/// @brief Parameters of AcrobotSwingUp; the defaults fit data/mujoco/acrobot.xml at 50 Hz.
struct AcrobotSwingUpConfig {
  double mass_upper = 1.0;        ///< kg
  double mass_lower = 1.0;        ///< kg
  double length_upper = 1.0;      ///< shoulder to elbow, m
  double com_upper = 0.5;         ///< shoulder to the upper link's centre of mass, m
  double com_lower = 0.5;         ///< elbow to the lower link's centre of mass, m
  double inertia_upper = 0.0833;  ///< about its centre of mass, kg m^2
  double inertia_lower = 0.0833;  ///< about its centre of mass, kg m^2
  double gravity = 9.81;          ///< m/s^2
  /// The swing-up torque: -pump_torque x sign(shoulder velocity), until the energy reaches the
  /// upright's less energy_margin (J).
  double pump_torque = 4.0;
  double energy_margin = 0.0;
  /// Then the elbow is straightened: -(k_elbow elbow + k_elbow_velocity elbow velocity).
  double k_elbow = 10.0;
  double k_elbow_velocity = 2.0;
  /// The balance law u = k . [shoulder, elbow, their velocities]: the discrete LQR of the
  /// acrobot linearized upright, at 50 Hz, Q = I, R = 1 (docs/mujoco.md#baselines).
  double k_shoulder = 224.04185945416248;
  double k_elbow_angle = 55.307356807819275;
  double k_shoulder_w = 81.858725502181;
  double k_elbow_w = 24.02311132378911;
  /// Balance while the LQR's torque is below this (N m): near the top, where the law is not
  /// far beyond the motor's limit.
  double balance_torque = 8.0;
  /// The torque levels of the actions.
  std::vector<double> levels = {-4.0, 0.0, 4.0};
};

/// @brief Energy-pumping swing-up with an LQR balance for an acrobot (a two-link arm, the
/// shoulder passive, the elbow driven) whose state is [shoulder angle (0 upright), elbow angle
/// (relative, 0 straight), shoulder velocity, elbow velocity].
///
/// The elbow's torque cannot hold the lower link level (m g l_c = 4.9 N m > 4 N m on the task),
/// so the swing-up pumps: the torque against the shoulder's velocity, at full strength, raises
/// the energy E = 1/2 w' D(q) w + g ((m1 lc1 + m2 l1) cos q1 + m2 lc2 cos(q1 + q2)) swing by swing
/// until it reaches the upright's, g (m1 lc1 + m2 (l1 + lc2)); then a PD law keeps the elbow
/// straight, so that the arm coasts towards the top, and the LQR takes over where its torque is
/// within balance_torque. The LQR's capture region under a 4 N m motor is small (about 0.02 rad
/// of the shoulder at rest), so the catch does not happen on every approach
/// (docs/mujoco.md#baselines gives its record). Outside the balance the action is the level
/// nearest the torque; in the balance the rounding error is carried into the next tick.
///
/// @par Thread safety
/// Single-thread.
class AcrobotSwingUp : public detail::BaselineAgent<AcrobotSwingUp> {
 public:
  /// @throws std::invalid_argument for non-finite or non-positive physical parameters or no
  /// levels.
  explicit AcrobotSwingUp(AcrobotSwingUpConfig cfg = {}) : cfg_(std::move(cfg)) {
    constexpr std::string_view where = "AcrobotSwingUp";
    for (const double x : {cfg_.mass_upper, cfg_.mass_lower, cfg_.length_upper, cfg_.com_upper,
                           cfg_.com_lower, cfg_.inertia_upper, cfg_.inertia_lower, cfg_.gravity}) {
      if (!(std::isfinite(x) && x > 0.0)) {
        throw std::invalid_argument(std::string(where) +
                                    ": the links' masses, lengths, centres, inertias and "
                                    "gravity must be positive and finite, got " +
                                    std::to_string(x));
      }
    }
    detail::check_levels({cfg_.levels}, 1, where);
    set_levels({cfg_.levels});
  }

  /// @brief The mechanical energy of state `s` (J; the shoulder's height is 0).
  [[nodiscard]] double energy(const State& s) const {
    const double q1 = s[0];
    const double q2 = s[1];
    const double w1 = s[2];
    const double w2 = s[3];
    const double m1 = cfg_.mass_upper;
    const double m2 = cfg_.mass_lower;
    const double l1 = cfg_.length_upper;
    const double c1 = cfg_.com_upper;
    const double c2 = cfg_.com_lower;
    const double d11 = m1 * c1 * c1 + m2 * (l1 * l1 + c2 * c2 + 2.0 * l1 * c2 * std::cos(q2)) +
                       cfg_.inertia_upper + cfg_.inertia_lower;
    const double d12 = m2 * (c2 * c2 + l1 * c2 * std::cos(q2)) + cfg_.inertia_lower;
    const double d22 = m2 * c2 * c2 + cfg_.inertia_lower;
    const double kinetic = 0.5 * (d11 * w1 * w1 + 2.0 * d12 * w1 * w2 + d22 * w2 * w2);
    return kinetic +
           cfg_.gravity * ((m1 * c1 + m2 * l1) * std::cos(q1) + m2 * c2 * std::cos(q1 + q2));
  }

  /// @brief The energy of the arm at rest upright (J).
  [[nodiscard]] double upright_energy() const {
    return cfg_.gravity * (cfg_.mass_upper * cfg_.com_upper +
                           cfg_.mass_lower * (cfg_.length_upper + cfg_.com_lower));
  }

  /// @brief The LQR's torque for state `s` (the angles wrapped).
  [[nodiscard]] double balance(const State& s) const {
    return cfg_.k_shoulder * detail::wrap_pi(s[0]) + cfg_.k_elbow_angle * detail::wrap_pi(s[1]) +
           cfg_.k_shoulder_w * s[2] + cfg_.k_elbow_w * s[3];
  }

  /// @brief Whether the LQR is in charge at state `s`.
  [[nodiscard]] bool balancing(const State& s) const {
    return std::fabs(balance(s)) < cfg_.balance_torque;
  }

  /// @brief The elbow torque for state `s`.
  [[nodiscard]] double torque(const State& s) const {
    if (balancing(s)) {
      return balance(s);
    }
    if (energy(s) < upright_energy() - cfg_.energy_margin) {
      return s[2] <= 0.0 ? cfg_.pump_torque : -cfg_.pump_torque;
    }
    return -(cfg_.k_elbow * detail::wrap_pi(s[1]) + cfg_.k_elbow_velocity * s[3]);
  }

  [[nodiscard]] const AcrobotSwingUpConfig& config() const { return cfg_; }

 private:
  friend class detail::BaselineAgent<AcrobotSwingUp>;
  static constexpr int kFeatures = 4;
  static constexpr std::string_view kFirstAction = "AcrobotSwingUp::first_action";
  static constexpr std::string_view kNextAction = "AcrobotSwingUp::next_action";

  Action choose(const State& s, detail::LevelModulator& mod) const {
    if (!balancing(s)) {
      mod.reset();  // the swing-up's torques sit on the levels or need no averaging
    }
    const double u = torque(s);
    return mod.action(std::span<const double>(&u, 1));
  }

  AcrobotSwingUpConfig cfg_;
};

/// @brief Parameters of ReacherPd; the defaults fit data/mujoco/reacher.xml at 50 Hz.
struct ReacherPdConfig {
  double upper = 0.1;  ///< shoulder to elbow, m
  double lower = 0.1;  ///< elbow to fingertip, m
  double kp = 4.0;     ///< control per rad of joint error
  double kd = 0.4;     ///< control per rad/s of joint velocity
  /// Per actuator (shoulder, elbow), the control levels of the actions.
  std::vector<std::vector<double>> levels = {{-1.0, 0.0, 1.0}, {-1.0, 0.0, 1.0}};
};

/// @brief A PD reacher for a planar 2-link arm whose state is [shoulder, elbow (wrapped), their
/// velocities, target x, target y]: inverse kinematics gives the joint angles that put the
/// fingertip on the target (the elbow solution nearer the current one), and a PD law per joint
/// drives them there; each actuator takes the level nearest its control.
///
/// @par Thread safety
/// Single-thread.
class ReacherPd : public detail::BaselineAgent<ReacherPd> {
 public:
  /// @throws std::invalid_argument for non-positive links or levels not for 2 actuators.
  explicit ReacherPd(ReacherPdConfig cfg = {}) : cfg_(std::move(cfg)) {
    if (!(cfg_.upper > 0.0 && cfg_.lower > 0.0 && std::isfinite(cfg_.upper) &&
          std::isfinite(cfg_.lower))) {
      throw std::invalid_argument("ReacherPd: the links must be positive and finite, got " +
                                  std::to_string(cfg_.upper) + " and " +
                                  std::to_string(cfg_.lower));
    }
    detail::check_levels(cfg_.levels, 2, "ReacherPd");
    set_levels(cfg_.levels);
  }

  /// @brief The joint angles that reach the target of `s` (the target clamped into reach).
  [[nodiscard]] std::pair<double, double> joint_targets(const State& s) const {
    const double l1 = cfg_.upper;
    const double l2 = cfg_.lower;
    const double tx = s[4];
    const double ty = s[5];
    const double d2 = tx * tx + ty * ty;
    const double c2 = std::clamp((d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2), -1.0, 1.0);
    double q2 = std::acos(c2);
    if (detail::wrap_pi(s[1]) < 0.0) {
      q2 = -q2;  // keep the elbow on the side it is on
    }
    const double q1 = std::atan2(ty, tx) - std::atan2(l2 * std::sin(q2), l1 + l2 * std::cos(q2));
    return {q1, q2};
  }

  /// @brief The controls (shoulder, elbow) for state `s`.
  [[nodiscard]] std::vector<double> controls(const State& s) const {
    const auto [q1, q2] = joint_targets(s);
    return {cfg_.kp * detail::wrap_pi(q1 - s[0]) - cfg_.kd * s[2],
            cfg_.kp * detail::wrap_pi(q2 - s[1]) - cfg_.kd * s[3]};
  }

  [[nodiscard]] const ReacherPdConfig& config() const { return cfg_; }

 private:
  friend class detail::BaselineAgent<ReacherPd>;
  static constexpr int kFeatures = 6;
  static constexpr std::string_view kFirstAction = "ReacherPd::first_action";
  static constexpr std::string_view kNextAction = "ReacherPd::next_action";

  Action choose(const State& s, detail::LevelModulator& mod) const {
    const std::vector<double> u = controls(s);
    return mod.action(u);
  }

  ReacherPdConfig cfg_;
};

}  // namespace rtmba
