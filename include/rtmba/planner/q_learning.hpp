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
#include <rtmba/planner/detail/dense_q_table.hpp>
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
  static constexpr std::int64_t kMaxTableEntries = detail::DenseQTable::kMaxEntries;

  /// @brief The largest reward magnitude a backup uses: a reward beyond it (any finite value is
  /// accepted) is clamped to it, so that no value can overflow to infinity
  /// (docs/models.md#bounded-models).
  static constexpr double kMaxBackupReward = detail::DenseQTable::kMaxBackupReward;

  /// @brief A table over `space` for `num_actions` actions, every value `cfg.initial_value`.
  /// @throws std::invalid_argument if num_actions < 1, a parameter is outside its range (named
  /// with the limit), or the table would exceed kMaxTableEntries.
  QLearning(StateSpace space, int num_actions, QLearningConfig cfg = {})
      : table_("QLearning", std::move(space), num_actions, cfg.initial_value), cfg_(cfg) {
    detail::check_limit(cfg.alpha, limits::kStepSize, "alpha", "QLearning");
    detail::check_limit(cfg.epsilon, limits::kProbability, "epsilon", "QLearning");
    detail::check_limit(cfg.gamma, limits::kDiscount, "gamma", "QLearning");
    detail::check_limit(cfg.initial_value, limits::kInitialValue, "initial_value", "QLearning");
  }

  /// @brief Accepts (and ignores) any model snapshot: Q-learning learns from observe() only.
  template <Model M>
  void set_model(std::shared_ptr<const M> /*snapshot*/) {}

  /// @brief Learns from one real step: one Q-learning backup of `e`.
  /// @throws std::invalid_argument / std::out_of_range on a bad state, reward or action (the
  /// table is then unchanged).
  void observe(const Experience& e) {
    detail::check_experience(e, num_features(), num_actions(), "QLearning::observe");
    backup_unchecked(e);
  }

  /// @brief One backup Q(s,a) += alpha (target - Q(s,a)), target = r (terminal) or
  /// r + gamma max Q(s'), r clamped to [-kMaxBackupReward, kMaxBackupReward]. No input checks:
  /// for replaying experiences already checked (Dyna).
  void backup_unchecked(const Experience& e) {
    table_.q_backup(e, cfg_.alpha, cfg_.gamma);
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
  [[nodiscard]] Action best_action(const State& s) const { return table_.greedy(table_.row(s)); }

  /// @brief The epsilon-greedy action at `s`: uniform with probability epsilon, else greedy with a
  /// uniform tie-break among exactly equal maxima.
  /// @throws std::invalid_argument on a bad state.
  [[nodiscard]] Action select_action(const State& s, Rng& rng) const {
    return table_.epsilon_greedy(table_.row(s), cfg_.epsilon, rng);
  }

  /// @brief Q(s, a).
  /// @throws std::invalid_argument on a bad state, std::out_of_range on a bad action.
  [[nodiscard]] double value(const State& s, Action a) const {
    return table_.value(s, a, "QLearning::value");
  }

  /// @brief Q(s, .) for every action.
  /// @throws std::invalid_argument on a bad state.
  [[nodiscard]] std::span<const double> values(const State& s) const { return table_.values(s); }

  /// @brief {"q_backups": backups done so far, "q_cells": cells in the table}.
  [[nodiscard]] Stats stats() const {
    return Stats{{"q_backups", static_cast<double>(backups_)},
                 {"q_cells", static_cast<double>(space().size())}};
  }

  /// @brief The name of this planner type in checkpoints.
  static constexpr std::string_view kCheckpointType = "QLearning";

  /// @brief Writes the settings (checked on load), every Q-value and the backup count
  /// (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    SettingsCoder settings_out("QLearning", w);
    settings(settings_out);
    table_.save(w);
    w.i64(backups_);
  }

  /// @brief Replaces the Q-values and the backup count with what save() wrote; the settings
  /// must equal this learner's.
  /// @throws CheckpointError naming both values on a mismatch; then this learner is unchanged.
  void load(BinaryReader& r) {
    SettingsCoder settings_in("QLearning", r);
    settings(settings_in);
    std::vector<double> q = table_.read(r, "QLearning");
    const std::int64_t backups =
        r.i64_in("QLearning backups", 0, std::numeric_limits<std::int64_t>::max());
    table_.replace(std::move(q));
    backups_ = backups;
  }

  /// @brief Sets the model snapshot after loading a checkpoint (Q-learning has none).
  template <Model M>
  void adopt_model(std::shared_ptr<const M> /*snapshot*/) {}

  /// @brief The discretization of the table.
  [[nodiscard]] const StateSpace& space() const { return table_.space(); }

  /// @brief The number of state features (the grid's axes).
  [[nodiscard]] int num_features() const { return space().num_features(); }

  /// @brief The number of actions.
  [[nodiscard]] int num_actions() const { return table_.num_actions(); }

  /// @brief The parameters.
  [[nodiscard]] const QLearningConfig& config() const { return cfg_; }

 private:
  void settings(SettingsCoder& s) const {
    s.grid(space(), num_actions());
    s.f64("alpha", cfg_.alpha);
    s.f64("epsilon", cfg_.epsilon);
    s.f64("gamma", cfg_.gamma);
    s.f64("initial_value", cfg_.initial_value);
  }

  detail::DenseQTable table_;
  QLearningConfig cfg_;
  std::int64_t backups_ = 0;
};

}  // namespace rtmba
