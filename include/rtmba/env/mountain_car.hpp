// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief MountainCar: the classic under-powered car task (docs/reference.md#mountain-car),
/// deterministic, stochastic and observation-delay variants.

#include <cmath>
#include <cstdint>
#include <deque>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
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

/// @brief Options of MountainCar.
struct MountainCarConfig {
  /// @brief Action noise U(-0.5, 0.5) on the engine term and a random start
  /// U(-1.2, 0.59) x U(-0.07, 0.07) (the reference's `--stochastic`, its default). false: no
  /// noise and the start (0, 0).
  bool stochastic = false;
  /// @brief Observation-delay variant (the reference's `--delay k`,
  /// docs/reference.md#mountain-car): after each physics step the state becomes the one `delay`
  /// steps old, and the next step starts from it (the reference's FIFO quirk, reproduced). 0 turns
  /// it off.
  int delay = 0;
  /// @brief The episode cap of the experiment protocol (the reference runner's 1000).
  int max_steps = 1000;
  /// @brief Seed of the environment's own generator (start states, action noise, seeds).
  std::uint64_t seed = 1;
};

/// @brief Mountain Car exactly as the reference implementation of Hester, Quinlan & Stone
/// (ICRA 2012) simulates it (docs/reference.md#mountain-car).
///
/// State [position, velocity]; actions 0 = reverse, 1 = coast, 2 = forward. One step:
/// `v' = clip(v + 0.001 (a - 1 [+ U(-0.5, 0.5)]) - 0.0025 cos(3 x), -0.07, 0.07)`,
/// `x' = x + v'`; if the unclipped `x' < -1.2` and `v' < 0` the left wall stops the car
/// (`v' = 0`), then `x'` is clipped to [-1.2, 0.6]. The episode ends when `x' >= 0.6`; the reward
/// is 0 on that step and -1 on every other. The paper seeds its agents with one transition that
/// reaches the goal; seed_experiences() returns it plus one random transition per action.
///
/// @par Thread safety
/// Single-thread.
///
/// @code
/// MountainCar env({.stochastic = true, .seed = 7});
/// while (!env.terminal()) env.apply(2);
/// @endcode
class MountainCar {
 public:
  /// @brief The number of actions (reverse, coast, forward).
  static constexpr int kNumActions = 3;
  /// @brief Engine acceleration per unit of action.
  static constexpr double kPower = 0.001;
  /// @brief Gravity coefficient of the cos(3x) term.
  static constexpr double kGravity = 0.0025;
  /// @brief Frequency factor of the hill, cos(kHillFrequency * x).
  static constexpr double kHillFrequency = 3.0;
  /// @brief Half-width of the stochastic action noise U(-kNoise, kNoise).
  static constexpr double kNoise = 0.5;
  static constexpr double kMinPosition = -1.2;  ///< left wall
  static constexpr double kMaxPosition = 0.6;   ///< right bound, also the goal
  static constexpr double kGoalPosition = 0.6;  ///< terminal when x >= kGoalPosition
  static constexpr double kMaxSpeed = 0.07;     ///< |v| <= kMaxSpeed
  /// @brief Upper end of the stochastic start position U(kMinPosition, kMaxStartPosition).
  static constexpr double kMaxStartPosition = 0.59;
  /// @brief The state of the goal seed transition, (kGoalSeedPosition, kGoalSeedVelocity).
  static constexpr double kGoalSeedPosition = 0.58;
  static constexpr double kGoalSeedVelocity = 0.03;  ///< see kGoalSeedPosition
  static constexpr double kStepReward = -1.0;        ///< reward of a non-goal step
  static constexpr double kGoalReward = 0.0;         ///< reward of the step reaching the goal

  /// @brief Builds the task and starts the first episode (a stochastic start draws from the
  /// generator).
  /// @throws std::invalid_argument if delay or max_steps is outside limits::kObservationDelay
  /// ([0, 10000]) or limits::kEpisodeSteps.
  explicit MountainCar(MountainCarConfig cfg = {}) : cfg_(cfg), rng_(make_rng(cfg.seed)) {
    detail::check_limit(cfg_.delay, limits::kObservationDelay, "delay", "MountainCar");
    detail::check_limit(cfg_.max_steps, limits::kEpisodeSteps, "max_steps", "MountainCar");
    reset();
  }

  /// @brief The current observation [position, velocity].
  [[nodiscard]] State sensation() const {
    State s(2);
    s << pos_, vel_;
    return s;
  }

  /// @brief Advances one step with action `a` and returns its reward (0 on reaching the goal,
  /// else -1).
  /// @throws std::out_of_range if a is outside [0, 3).
  double apply(Action a) {
    detail::check_action(a, kNumActions, "MountainCar::apply");
    auto act = static_cast<double>(a - 1);
    if (cfg_.stochastic) {
      act += uniform(rng_, -kNoise, kNoise);
    }
    double v = vel_ + kPower * act - kGravity * std::cos(kHillFrequency * pos_);
    v = clip(v, -kMaxSpeed, kMaxSpeed);
    double x = pos_ + v;
    if (x < kMinPosition && v < 0.0) {  // the wall test uses the unclipped position
      v = 0.0;
    }
    x = clip(x, kMinPosition, kMaxPosition);
    pos_ = x;
    vel_ = v;
    if (delay_ > 0) {
      pos_history_.push_back(pos_);
      vel_history_.push_back(vel_);
      pos_ = pos_history_.front();
      vel_ = vel_history_.front();
      pos_history_.pop_front();
      vel_history_.pop_front();
    }
    return terminal() ? kGoalReward : kStepReward;
  }

  /// @brief true once the car is at the goal (x >= 0.6).
  [[nodiscard]] bool terminal() const { return pos_ >= kGoalPosition; }

  /// @brief Starts a new episode: (0, 0), or a uniform random start when stochastic. With a
  /// delay the history is refilled with the start state.
  void reset() {
    if (cfg_.stochastic) {
      pos_ = uniform(rng_, kMinPosition, kMaxStartPosition);
      vel_ = uniform(rng_, -kMaxSpeed, kMaxSpeed);
    } else {
      pos_ = 0.0;
      vel_ = 0.0;
    }
    delay_ = cfg_.delay;
    fill_history();
  }

  /// @brief 3.
  [[nodiscard]] int num_actions() const { return kNumActions; }

  /// @brief The action before a real-time agent's first answer of an episode: coast (no force).
  /// A later unanswered tick repeats the last action (the motor keeps pushing), RealTime's
  /// default.
  [[nodiscard]] static Action idle_action() { return 1; }

  /// @brief [-1.2, -0.07] .. [0.6, 0.07].
  [[nodiscard]] FeatureBounds bounds() const {
    FeatureBounds b{State(2), State(2)};
    b.min << kMinPosition, -kMaxSpeed;
    b.max << kMaxPosition, kMaxSpeed;
    return b;
  }

  /// @brief [-1, 0].
  [[nodiscard]] RewardRange reward_range() const { return RewardRange{kStepReward, kGoalReward}; }

  /// @brief The episode cap (config().max_steps).
  [[nodiscard]] int max_steps() const { return cfg_.max_steps; }

  /// @brief The reference's 4 seed transitions (docs/reference.md#mountain-car), drawn from the
  /// environment's own generator with the delay off: one from (0.58, 0.03) with action 2, which
  /// reaches the goal, then one for each action 0, 1, 2 from a state uniform over the bounds. The
  /// environment is reset after each seed and once more at the end.
  std::vector<Experience> seed_experiences() {
    std::vector<Experience> seeds;
    seeds.reserve(1 + kNumActions);
    delay_ = 0;
    seeds.push_back(experience_from(kGoalSeedPosition, kGoalSeedVelocity, 2));
    for (Action a = 0; a < kNumActions; ++a) {
      const double x = uniform(rng_, kMinPosition, kMaxPosition);
      const double v = uniform(rng_, -kMaxSpeed, kMaxSpeed);
      seeds.push_back(experience_from(x, v, a));
    }
    reset();
    return seeds;
  }

  /// @brief Puts the car at `s` = [position, velocity] (tests, debugging); with a delay the
  /// history is refilled with `s`.
  /// @throws std::invalid_argument if s is not 2 finite features inside bounds().
  void set_state(const State& s) {
    detail::check_state(s, 2, "MountainCar::set_state");
    detail::check_range(s[0], kMinPosition, kMaxPosition, "position", "MountainCar::set_state");
    detail::check_range(s[1], -kMaxSpeed, kMaxSpeed, "velocity", "MountainCar::set_state");
    pos_ = s[0];
    vel_ = s[1];
    fill_history();
  }

  /// @brief A grid of `bins` bins per feature over bounds() (the paper uses 100).
  [[nodiscard]] StateSpace state_space(int bins = kDefaultBins) const {
    return StateSpace::uniform(bounds(), bins);
  }

  /// @brief The configuration.
  [[nodiscard]] const MountainCarConfig& config() const { return cfg_; }

  /// @brief The name of save()'s section in a checkpoint.
  static constexpr std::string_view kCheckpointName = "MountainCar";

  /// @brief Writes the configuration (compared by load()), the generator and the episode state
  /// (position, velocity, the delay in force and its history), so that a loaded copy goes on
  /// exactly as this one would (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    w.boolean(cfg_.stochastic);
    w.i64(cfg_.delay);
    w.i64(cfg_.max_steps);
    w.u64(cfg_.seed);
    write_rng(w, rng_);
    w.f64(pos_);
    w.f64(vel_);
    w.i64(delay_);
    w.size(pos_history_.size());
    for (std::size_t i = 0; i < pos_history_.size(); ++i) {
      w.f64(pos_history_[i]);
      w.f64(vel_history_[i]);
    }
  }

  /// @brief Reads what save() wrote; all or nothing (a throwing load leaves the task as it was).
  /// @throws CheckpointError if a setting differs from this task's (naming both values) or a
  /// value is out of range (a position or velocity outside bounds(), a history of another
  /// length than the delay in force).
  void load(BinaryReader& r) {
    const auto same = [&](const char* what, auto in_file, auto own) {
      if (in_file != own) {
        r.fail(std::string("MountainCar ") + what + " is " + std::to_string(in_file) +
               " in the checkpoint but " + std::to_string(own) +
               " in the environment it is loaded into");
      }
    };
    same("stochastic", static_cast<int>(r.boolean("MountainCar stochastic")),
         static_cast<int>(cfg_.stochastic));
    same("delay", r.i64("MountainCar delay"), static_cast<std::int64_t>(cfg_.delay));
    same("max_steps", r.i64("MountainCar max_steps"), static_cast<std::int64_t>(cfg_.max_steps));
    same("seed", r.u64("MountainCar seed"), cfg_.seed);
    Rng rng = read_rng(r, "MountainCar generator");
    const auto position = [&] {
      const double x = r.finite("MountainCar position");
      if (x < kMinPosition || x > kMaxPosition) {
        r.fail("MountainCar position is " + std::to_string(x) + ", expected -1.2 to 0.6");
      }
      return x;
    };
    const auto velocity = [&] {
      const double v = r.finite("MountainCar velocity");
      if (v < -kMaxSpeed || v > kMaxSpeed) {
        r.fail("MountainCar velocity is " + std::to_string(v) + ", expected -0.07 to 0.07");
      }
      return v;
    };
    const double pos = position();
    const double vel = velocity();
    const auto delay = static_cast<int>(r.i64_in("MountainCar delay in force", 0, cfg_.delay));
    const std::size_t n =
        r.count("MountainCar history", static_cast<std::uint64_t>(delay), 2 * sizeof(double));
    if (n != static_cast<std::size_t>(delay)) {
      r.fail("MountainCar history holds " + std::to_string(n) + " states, expected the delay " +
             std::to_string(delay));
    }
    std::deque<double> pos_history;
    std::deque<double> vel_history;
    for (std::size_t i = 0; i < n; ++i) {
      pos_history.push_back(position());
      vel_history.push_back(velocity());
    }
    rng_ = rng;
    pos_ = pos;
    vel_ = vel;
    delay_ = delay;
    pos_history_ = std::move(pos_history);
    vel_history_ = std::move(vel_history);
  }

  /// @brief The paper's discretization: 100 bins per feature.
  static constexpr int kDefaultBins = kDefaultGridBins;

 private:
  static double clip(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

  void fill_history() {
    pos_history_.assign(static_cast<std::size_t>(delay_), pos_);
    vel_history_.assign(static_cast<std::size_t>(delay_), vel_);
  }

  Experience experience_from(double x, double v, Action a) {
    pos_ = x;
    vel_ = v;
    Experience e;
    e.state = sensation();
    e.action = a;
    e.reward = apply(a);
    e.terminal = terminal();
    e.next = sensation();
    reset();
    delay_ = 0;  // reset() restores the configured delay; seeds are taken without it
    return e;
  }

  MountainCarConfig cfg_;
  Rng rng_;
  double pos_ = 0.0;
  double vel_ = 0.0;
  int delay_ = 0;  // the delay in force (0 while seeding)
  std::deque<double> pos_history_;
  std::deque<double> vel_history_;
};

static_assert(Environment<MountainCar>, "MountainCar must satisfy rtmba::Environment");

}  // namespace rtmba
