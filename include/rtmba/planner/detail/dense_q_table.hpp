// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief DenseQTable: the dense table of Q values of the model-free learners (QLearning, Sarsa):
/// one double per StateSpace cell and action, its greedy and epsilon-greedy choices, the one-step
/// Q-learning backup and the values' part of a checkpoint.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba::detail {

/// @brief Q(s, a) for every cell of a StateSpace and every action, row-major (cell * actions +
/// action), allocated whole at construction.
///
/// Thread-compatible: the const members may run concurrently with each other, not with a
/// mutating one. Copies are independent tables.
class DenseQTable {
 public:
  /// @brief The largest table (cells x actions) allocated: 2^27 doubles (1 GiB).
  static constexpr std::int64_t kMaxEntries = std::int64_t{1} << 27;

  /// @brief The largest reward magnitude a backup uses: a reward beyond it (any finite value is
  /// accepted) is clamped to it, so that no value can overflow to infinity
  /// (docs/models.md#bounded-models).
  static constexpr double kMaxBackupReward = 1e100;

  /// @brief A table over `space` for `num_actions` actions, every value `initial_value`; `name`
  /// (a string literal) starts the messages of the errors thrown here.
  /// @throws std::invalid_argument if num_actions < 1 or the table would exceed kMaxEntries.
  DenseQTable(const char* name, StateSpace space, int num_actions, double initial_value)
      : space_(std::move(space)), num_actions_(num_actions) {
    if (num_actions < 1) {
      throw std::invalid_argument(std::string(name) + ": num_actions is " +
                                  std::to_string(num_actions) + ", expected at least 1");
    }
    if (space_.size() > kMaxEntries / num_actions) {
      throw std::invalid_argument(std::string(name) + ": " + std::to_string(space_.size()) +
                                  " cells x " + std::to_string(num_actions) +
                                  " actions exceed the table limit " + std::to_string(kMaxEntries));
    }
    q_.assign(static_cast<std::size_t>(space_.size() * num_actions), initial_value);
  }

  /// @brief The discretization of the table.
  [[nodiscard]] const StateSpace& space() const { return space_; }

  /// @brief The number of actions.
  [[nodiscard]] int num_actions() const { return num_actions_; }

  /// @brief The number of entries (cells x actions).
  [[nodiscard]] std::size_t size() const { return q_.size(); }

  /// @brief The first entry of the row of `s`'s cell.
  /// @throws std::invalid_argument on a state of the wrong size or with a non-finite feature.
  [[nodiscard]] std::size_t row(const State& s) const { return row_of(space_.index(s)); }

  /// @brief The entry `key` (row + action).
  [[nodiscard]] double& at(std::size_t key) { return q_[key]; }

  /// @brief See at().
  [[nodiscard]] double at(std::size_t key) const { return q_[key]; }

  /// @brief Q(s, a), checking the action (naming `where`).
  /// @throws std::invalid_argument on a bad state, std::out_of_range on a bad action.
  [[nodiscard]] double value(const State& s, Action a, const char* where) const {
    check_action(a, num_actions_, where);
    return q_[row(s) + static_cast<std::size_t>(a)];
  }

  /// @brief Q(s, .) for every action.
  /// @throws std::invalid_argument on a bad state.
  [[nodiscard]] std::span<const double> values(const State& s) const {
    return {q_.data() + row(s), static_cast<std::size_t>(num_actions_)};
  }

  /// @brief The greedy action of the row at `row`; ties go to the lowest index.
  [[nodiscard]] Action greedy(std::size_t row) const {
    Action best = 0;
    for (Action a = 1; a < num_actions_; ++a) {
      if (q_[row + static_cast<std::size_t>(a)] > q_[row + static_cast<std::size_t>(best)]) {
        best = a;
      }
    }
    return best;
  }

  /// @brief Uniform with probability epsilon, else greedy with a uniform tie-break among exactly
  /// equal maxima (as the reference).
  [[nodiscard]] Action epsilon_greedy(std::size_t row, double epsilon, Rng& rng) const {
    if (epsilon > 0.0 && bernoulli(rng, epsilon)) {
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

  /// @brief One Q-learning backup of a checked experience, Q(s, a) += alpha (target - Q(s, a)),
  /// target = r (terminal) or r + gamma max Q(s'), with r the reward clamped to
  /// [-kMaxBackupReward, kMaxBackupReward].
  void q_backup(const Experience& e, double alpha, double gamma) {
    const std::size_t r = row_of(space_.index_unchecked(e.state));
    double target = clamped_reward(e.reward);
    if (!e.terminal) {
      target += gamma * max_value(row_of(space_.index_unchecked(e.next)));
    }
    double& q = q_[r + static_cast<std::size_t>(e.action)];
    q += alpha * (target - q);
  }

  /// @brief `reward` clamped to [-kMaxBackupReward, kMaxBackupReward].
  [[nodiscard]] static double clamped_reward(double reward) {
    return std::clamp(reward, -kMaxBackupReward, kMaxBackupReward);
  }

  /// @brief Writes the entries' count and every entry.
  void save(BinaryWriter& w) const {
    w.size(q_.size());
    w.f64s(q_);
  }

  /// @brief Parses what save() wrote into a table of this one's size, refusing a non-finite
  /// value; `name` (a string literal, the learner's) starts the fields' names. Changes nothing.
  /// @throws CheckpointError on a wrong count or a non-finite value.
  [[nodiscard]] std::vector<double> read(BinaryReader& r, const char* name) const {
    const std::string field = std::string(name) + " values";
    r.expect_count(field, q_.size());
    std::vector<double> q;
    r.f64s(field, q_.size(), q);
    for (const double v : q) {
      if (!std::isfinite(v)) {
        r.fail(std::string(name) + " value is not finite");
      }
    }
    return q;
  }

  /// @brief Installs what read() returned.
  void replace(std::vector<double>&& q) noexcept { q_ = std::move(q); }

 private:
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
  std::vector<double> q_;  // row-major: cell * num_actions + action
};

}  // namespace rtmba::detail
