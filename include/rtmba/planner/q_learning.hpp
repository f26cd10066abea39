// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief QLearning: tabular Q-learning over a discretized state space (the paper's model-free
/// baseline).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/checkpoint_settings.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Parameters of QLearning; the defaults are the reference's (docs/reference.md#q-learning).
struct QLearningConfig {
  double alpha = kDefaultQAlpha;                 ///< step size, in (0, 1]
  double epsilon = kDefaultQEpsilon;             ///< exploration rate, in [0, 1]
  double gamma = kDefaultGamma;                  ///< discount factor, in [0, 1]
  double initial_value = kDefaultQInitialValue;  ///< Q0, finite
};

/// @brief Tabular Q-learning (Watkins 1989) over the cells of a StateSpace: the paper's
/// model-free baseline (Hester, Quinlan & Stone, ICRA 2012, section IV-A;
/// docs/reference.md#q-learning).
///
/// Q-learning (docs/architecture.md#composition) is a planner that learns only from `observe()`:
/// every real step <s, a, r, s'> moves Q(s, a) by alpha toward r + gamma * max_a' Q(s', a') (toward
/// r alone when the step terminated). `plan()` and `plan_step()` do nothing, so its model is
/// NoModel (any model is accepted and ignored). The behaviour policy `select_action()` is
/// epsilon-greedy: with probability epsilon a uniformly random action, otherwise a greedy one with
/// a uniform tie-break among exactly equal maxima (as the reference). `best_action()` is greedy
/// with ties going to the lowest index.
///
/// States are mapped to cells by the StateSpace (the paper: 100 x 100 on Mountain Car; the
/// reference's `--nstates`); the table is dense, one double per cell and action, and refused when
/// it would exceed kMaxTableEntries. Backups are exact, so a fixed sequence of experiences gives
/// fixed values.
///
/// @par Thread safety
/// Thread-compatible: const members (best_action, select_action, value, stats) may run
/// concurrently with each other, but not with observe()/backup(). Copies are independent planners
/// with the same table, counters and settings.
///
/// @code
/// QLearning q(StateSpace::uniform(env.bounds(), 100), env.num_actions());
/// q.observe(Experience{s, a, r, s2, false});
/// Action next = q.select_action(s2, rng);
/// @endcode
class QLearning {
 public:
  /// @brief The largest table (cells x actions) QLearning allocates: 2^27 doubles (1 GiB).
  static constexpr std::int64_t kMaxTableEntries = std::int64_t{1} << 27;

  /// @brief A table over `space` for `num_actions` actions, every value `cfg.initial_value`.
  /// @throws std::invalid_argument if num_actions < 1, a parameter is outside its range (named
  /// with the limit), or the table would exceed kMaxTableEntries.
  QLearning(StateSpace space, int num_actions, QLearningConfig cfg = {})
      : space_(std::move(space)), num_actions_(num_actions), cfg_(cfg) {
    if (num_actions < 1) {
      throw std::invalid_argument("QLearning: num_actions is " + std::to_string(num_actions) +
                                  ", expected at least 1");
    }
    detail::check_limit(cfg.alpha, limits::kStepSize, "alpha", "QLearning");
    detail::check_limit(cfg.epsilon, limits::kProbability, "epsilon", "QLearning");
    detail::check_limit(cfg.gamma, limits::kDiscount, "gamma", "QLearning");
    detail::check_limit(cfg.initial_value, limits::kInitialValue, "initial_value", "QLearning");
    if (space_.size() > kMaxTableEntries / num_actions) {
      throw std::invalid_argument("QLearning: " + std::to_string(space_.size()) + " cells x " +
                                  std::to_string(num_actions) + " actions exceed the table limit " +
                                  std::to_string(kMaxTableEntries));
    }
    q_.assign(static_cast<std::size_t>(space_.size() * num_actions), cfg.initial_value);
  }

  /// @brief Accepts (and ignores) any model snapshot: Q-learning learns from observe() only.
  template <Model M>
  void set_model(std::shared_ptr<const M> /*snapshot*/) {}

  /// @brief Learns from one real step: one Q-learning backup of `e`.
  /// @throws std::invalid_argument / std::out_of_range on a bad state, reward or action (the
  /// table is then unchanged).
  void observe(const Experience& e) {
    detail::check_experience(e, space_.num_features(), num_actions_, "QLearning::observe");
    backup_unchecked(e);
  }

  /// @brief The largest reward magnitude a backup uses: a reward beyond it (any finite value is
  /// accepted) is clamped to it, so that no value can overflow to infinity
  /// (docs/models.md#bounded-models).
  static constexpr double kMaxBackupReward = 1e100;

  /// @brief One backup Q(s,a) += alpha (target - Q(s,a)), target = r (terminal) or
  /// r + gamma max Q(s'), r clamped to [-kMaxBackupReward, kMaxBackupReward]. No input checks:
  /// for replaying experiences already checked (Dyna).
  void backup_unchecked(const Experience& e) {
    const std::size_t row = row_of(space_.index_unchecked(e.state));
    double target = std::clamp(e.reward, -kMaxBackupReward, kMaxBackupReward);
    if (!e.terminal) {
      target += cfg_.gamma * max_value(row_of(space_.index_unchecked(e.next)));
    }
    double& q = q_[row + static_cast<std::size_t>(e.action)];
    q += cfg_.alpha * (target - q);
    ++backups_;
  }

  /// @brief Does nothing (Q-learning does not plan).
  void plan_step(const State& /*from*/, Rng& /*rng*/) {}

  /// @brief Does nothing; reports 0 iterations, converged.
  PlanReport plan(const State& /*from*/, const Budget& /*budget*/, Rng& /*rng*/) {
    return PlanReport{0, true};
  }

  /// @brief The greedy action at `s`; ties go to the lowest index.
  /// @throws std::invalid_argument on a state of the wrong size or with a non-finite feature.
  [[nodiscard]] Action best_action(const State& s) const {
    const std::size_t row = row_of(space_.index(s));
    Action best = 0;
    for (Action a = 1; a < num_actions_; ++a) {
      if (q_[row + static_cast<std::size_t>(a)] > q_[row + static_cast<std::size_t>(best)]) {
        best = a;
      }
    }
    return best;
  }

  /// @brief The epsilon-greedy action at `s`: uniform with probability epsilon, else greedy with a
  /// uniform tie-break among exactly equal maxima.
  /// @throws std::invalid_argument on a bad state.
  [[nodiscard]] Action select_action(const State& s, Rng& rng) const {
    const std::size_t row = row_of(space_.index(s));
    if (cfg_.epsilon > 0.0 && bernoulli(rng, cfg_.epsilon)) {
      return static_cast<Action>(uniform_index(rng, static_cast<std::uint64_t>(num_actions_)));
    }
    const double best = max_value(row);
    std::uint64_t ties = 0;
    for (Action a = 0; a < num_actions_; ++a) {
      ties += q_[row + static_cast<std::size_t>(a)] == best ? 1U : 0U;
    }
    std::uint64_t pick = ties > 1 ? uniform_index(rng, ties) : 0;
    for (Action a = 0; a < num_actions_; ++a) {
      if (q_[row + static_cast<std::size_t>(a)] == best && pick-- == 0) {
        return a;
      }
    }
    return 0;  // unreachable: some action attains the maximum
  }

  /// @brief Q(s, a).
  /// @throws std::invalid_argument on a bad state, std::out_of_range on a bad action.
  [[nodiscard]] double value(const State& s, Action a) const {
    detail::check_action(a, num_actions_, "QLearning::value");
    return q_[row_of(space_.index(s)) + static_cast<std::size_t>(a)];
  }

  /// @brief Q(s, .) for every action.
  /// @throws std::invalid_argument on a bad state.
  [[nodiscard]] std::span<const double> values(const State& s) const {
    return {q_.data() + row_of(space_.index(s)), static_cast<std::size_t>(num_actions_)};
  }

  /// @brief {"q_backups": backups done so far, "q_cells": cells in the table}.
  [[nodiscard]] Stats stats() const {
    return Stats{{"q_backups", static_cast<double>(backups_)},
                 {"q_cells", static_cast<double>(space_.size())}};
  }

  /// @brief The discretization of the table.
  /// @brief The name of this planner type in checkpoints.
  static constexpr std::string_view kCheckpointType = "QLearning";

  /// @brief Writes the settings (checked on load), every Q-value and the backup count
  /// (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    SettingsCoder settings_out("QLearning", w);
    settings(settings_out);
    w.size(q_.size());
    w.f64s(q_);
    w.i64(backups_);
  }

  /// @brief Replaces the Q-values and the backup count with what save() wrote; the settings
  /// must equal this learner's.
  /// @throws CheckpointError naming both values on a mismatch; then this learner is unchanged.
  void load(BinaryReader& r) {
    SettingsCoder settings_in("QLearning", r);
    settings(settings_in);
    r.expect_count("QLearning values", q_.size());
    std::vector<double> q;
    r.f64s("QLearning values", q_.size(), q);
    for (const double v : q) {
      if (!std::isfinite(v)) {
        r.fail("QLearning value is not finite");
      }
    }
    const std::int64_t backups =
        r.i64_in("QLearning backups", 0, std::numeric_limits<std::int64_t>::max());
    q_ = std::move(q);
    backups_ = backups;
  }

  /// @brief Sets the model snapshot after loading a checkpoint (Q-learning has none).
  template <Model M>
  void adopt_model(std::shared_ptr<const M> /*snapshot*/) {}

  [[nodiscard]] const StateSpace& space() const { return space_; }

  /// @brief The number of state features (the grid's axes).
  [[nodiscard]] int num_features() const { return space_.num_features(); }

  /// @brief The number of actions.
  [[nodiscard]] int num_actions() const { return num_actions_; }

  /// @brief The parameters.
  [[nodiscard]] const QLearningConfig& config() const { return cfg_; }

 private:
  void settings(SettingsCoder& s) const {
    s.grid(space_, num_actions_);
    s.f64("alpha", cfg_.alpha);
    s.f64("epsilon", cfg_.epsilon);
    s.f64("gamma", cfg_.gamma);
    s.f64("initial_value", cfg_.initial_value);
  }

  [[nodiscard]] std::size_t row_of(std::int64_t cell) const {
    return static_cast<std::size_t>(cell) * static_cast<std::size_t>(num_actions_);
  }

  [[nodiscard]] double max_value(std::size_t row) const {
    double best = q_[row];
    for (std::size_t a = 1; a < static_cast<std::size_t>(num_actions_); ++a) {
      best = q_[row + a] > best ? q_[row + a] : best;
    }
    return best;
  }

  StateSpace space_;
  int num_actions_;
  QLearningConfig cfg_;
  std::vector<double> q_;  // row-major: cell * num_actions + action
  std::int64_t backups_ = 0;
};

}  // namespace rtmba
