// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief TwoRooms: the reference's two-room grid world with an optional action delay
/// (docs/reference.md#two-rooms), deterministic and stochastic variants.

#include <cstdint>
#include <deque>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/env/gridworld.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/reference_random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Options of TwoRooms.
struct TwoRoomsConfig {
  /// @brief Slipping moves, 0.8 as intended and 0.1 to each side (the reference's
  /// `--stochastic`, its runner's default). false: deterministic moves.
  bool stochastic = false;
  /// @brief Action delay in steps (the reference's `--delay k`): each step applies the action
  /// chosen `delay` steps before; the first `delay` steps of an episode apply none and pay 0
  /// (the reference's quirk, reproduced). 0 turns it off.
  int delay = 0;
  /// @brief The episode cap of the experiment protocol (the reference runner's 1000).
  int max_steps = 1000;
  /// @brief The generator: rtmba's stream of `seed`, or the reference's seeded 1 + seed
  /// (docs/reference.md#random-numbers).
  EnvRng rng = EnvRng::kRtmba;
  /// @brief Seed of the environment's own generator (start states, slips, seeds).
  std::uint64_t seed = 1;
};

/// @brief The two-room grid world of the reference implementation of Hester, Quinlan & Stone
/// (ICRA 2012), exactly as it simulates it (docs/reference.md#two-rooms).
///
/// State [row, column] on a 5 x 11 grid (row 0 south, column 0 west): the left room is columns
/// 0-4, the right room columns 6-10, joined by the doorway (2, 5). Actions 0-3 move north,
/// south, east, west. The goal is (1, 1) in the left room; an episode starts uniformly in the
/// right room. A step pays 0 on reaching the goal, which ends the episode, else -1. The
/// reference seeds its agents with two transitions: one into the goal and one through the
/// doorway.
///
/// @par Thread safety
/// Single-thread.
///
/// @code
/// TwoRooms env({.stochastic = true, .delay = 2, .seed = 7});
/// double r = env.apply(3);   // 0: the first two steps apply no action
/// @endcode
class TwoRooms {
 public:
  static constexpr int kNumActions = 4;  ///< north, south, east, west
  static constexpr int kHeight = 5;      ///< rows
  static constexpr int kWidth = 11;      ///< columns
  /// @brief The leftmost column of the right room, where episodes start.
  static constexpr int kStartColumn = 6;
  static constexpr int kGoalRow = 1;              ///< the goal cell's row
  static constexpr int kGoalColumn = 1;           ///< the goal cell's column
  static constexpr int kDoorRow = 2;              ///< the doorway's row
  static constexpr int kDoorColumn = 5;           ///< the doorway's column
  static constexpr double kStepReward = -1.0;     ///< a step that does not reach the goal
  static constexpr double kGoalReward = 0.0;      ///< the step reaching the goal
  static constexpr double kNoActionReward = 0.0;  ///< a delayed step with no action yet
  /// @brief The upper bound the reference reports for the row (one above the last row).
  static constexpr int kReportedMaxRow = 5;

  /// @brief Builds the task and starts the first episode (which draws from the generator).
  /// @throws std::invalid_argument if delay or max_steps is outside limits::kObservationDelay
  /// ([0, 10000]) or limits::kEpisodeSteps, or the reference's generator is asked for with a
  /// seed above 2147483645.
  explicit TwoRooms(TwoRoomsConfig cfg = {}) : cfg_(cfg), rng_(cfg.rng, cfg.seed) {
    detail::check_limit(cfg_.delay, limits::kObservationDelay, "delay", "TwoRooms");
    detail::check_limit(cfg_.max_steps, limits::kEpisodeSteps, "max_steps", "TwoRooms");
    reset();
  }

  /// @brief The reference's map: a wall between columns 4|5 and 5|6 in every row but the
  /// doorway's (2), and walls above and below the doorway cell, so column 5 holds the doorway
  /// and four cells that cannot be reached.
  [[nodiscard]] static GridMap map() {
    GridMap m(kHeight, kWidth);
    for (int row = 0; row < kHeight; ++row) {
      if (row == kDoorRow) {
        continue;
      }
      m.add_wall_between_columns(row, kDoorColumn - 1);
      m.add_wall_between_columns(row, kDoorColumn);
    }
    m.add_wall_between_rows(kDoorColumn, kDoorRow - 1);
    m.add_wall_between_rows(kDoorColumn, kDoorRow);
    return m;
  }

  /// @brief [row, column].
  [[nodiscard]] State sensation() const {
    State s(2);
    s << row_, column_;
    return s;
  }

  /// @brief Takes action `a` (with a delay: applies the one chosen `delay` steps before) and
  /// returns the reward: 0 at the goal, else -1; 0 for a delayed step with no action yet.
  /// @throws std::out_of_range if a is outside [0, 4).
  double apply(Action a) {
    detail::check_action(a, kNumActions, "TwoRooms::apply");
    Action used = a;
    if (cfg_.delay > 0) {
      used = pending_.front();
      pending_.push_back(a);
      pending_.pop_front();
    }
    if (used < 0) {
      return kNoActionReward;
    }
    auto move = static_cast<GridMove>(used);
    if (cfg_.stochastic) {
      move = slip(move, rng_);
    }
    map_.step(row_, column_, move);
    return terminal() ? kGoalReward : kStepReward;
  }

  /// @brief true at the goal (1, 1).
  [[nodiscard]] bool terminal() const { return row_ == kGoalRow && column_ == kGoalColumn; }

  /// @brief Starts a new episode uniformly in the right room (rows 0-4, columns 6-10), with no
  /// delayed action pending.
  void reset() {
    row_ = rng_.uniform_discrete(0, kHeight - 1);
    column_ = rng_.uniform_discrete(kStartColumn, kWidth - 1);
    pending_.assign(static_cast<std::size_t>(cfg_.delay), kNoAction);
  }

  /// @brief 4.
  [[nodiscard]] int num_actions() const { return kNumActions; }

  /// @brief [0, 0] .. [5, 10]: the reference's bounds (the rows are 0-4; the reference reports
  /// 5, which agents see as the feature's range).
  [[nodiscard]] FeatureBounds bounds() const {
    FeatureBounds b{State(2), State(2)};
    b.min << 0, 0;
    b.max << kReportedMaxRow, kWidth - 1;
    return b;
  }

  /// @brief [-1, 0].
  [[nodiscard]] RewardRange reward_range() const { return RewardRange{kStepReward, kGoalReward}; }

  /// @brief The episode cap (config().max_steps).
  [[nodiscard]] int max_steps() const { return cfg_.max_steps; }

  /// @brief The reference's 2 seed transitions (docs/reference.md#two-rooms): south from (2, 1)
  /// into the goal, then west from (2, 6) into the doorway, each applied as a step (so the
  /// stochastic variant may slip) with the delay's queue full of that action, each followed by
  /// a reset, and the environment reset once more at the end.
  std::vector<Experience> seed_experiences() {
    std::vector<Experience> seeds;
    seeds.push_back(experience_from(kDoorRow, kGoalColumn, static_cast<Action>(GridMove::kSouth)));
    seeds.push_back(experience_from(kDoorRow, kStartColumn, static_cast<Action>(GridMove::kWest)));
    reset();
    return seeds;
  }

  /// @brief Puts the agent at `s` = [row, column] (tests, debugging); delayed actions stay
  /// pending.
  /// @throws std::invalid_argument if s is not 2 whole numbers on the grid (rows 0-4,
  /// columns 0-10).
  void set_state(const State& s) {
    constexpr std::string_view where = "TwoRooms::set_state";
    detail::check_state(s, 2, where);
    const int row = detail::grid_feature(s, 0, 0, kHeight - 1, "row", where);
    const int column = detail::grid_feature(s, 1, 0, kWidth - 1, "column", where);
    row_ = row;
    column_ = column;
  }

  /// @brief One bin per value of each feature over bounds(): 6 x 11 = 66 cells.
  [[nodiscard]] StateSpace state_space() const { return detail::integer_state_space(bounds()); }

  /// @brief The configuration.
  [[nodiscard]] const TwoRoomsConfig& config() const { return cfg_; }

  /// @brief The name of save()'s section in a checkpoint.
  static constexpr std::string_view kCheckpointName = "TwoRooms";

  /// @brief Writes the configuration (compared by load()), the generator and the episode state
  /// (the cell and the delayed actions), so that a loaded copy goes on exactly as this one
  /// would (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    w.boolean(cfg_.stochastic);
    w.i64(cfg_.delay);
    w.i64(cfg_.max_steps);
    w.u64(cfg_.seed);
    rng_.save(w);
    w.i64(row_);
    w.i64(column_);
    w.size(pending_.size());
    for (const Action a : pending_) {
      w.i64(a);
    }
  }

  /// @brief Reads what save() wrote; all or nothing (a throwing load leaves the task as it was).
  /// @throws CheckpointError if a setting differs from this task's (naming both values), the
  /// generator is of the other kind, the cell is off the grid, or the delayed actions are not
  /// `delay` actions in [-1, 4) (-1: none).
  void load(BinaryReader& r) {
    detail::same_env_setting(r, "TwoRooms stochastic", r.boolean("TwoRooms stochastic") ? 1 : 0,
                             cfg_.stochastic ? 1 : 0);
    detail::same_env_setting(r, "TwoRooms delay", r.i64("TwoRooms delay"), cfg_.delay);
    detail::same_env_setting(r, "TwoRooms max_steps", r.i64("TwoRooms max_steps"), cfg_.max_steps);
    detail::same_env_seed(r, "TwoRooms seed", r.u64("TwoRooms seed"), cfg_.seed);
    EnvRandom rng = rng_;
    rng.load(r, "TwoRooms generator");
    const auto row = static_cast<int>(r.i64_in("TwoRooms row", 0, kHeight - 1));
    const auto column = static_cast<int>(r.i64_in("TwoRooms column", 0, kWidth - 1));
    const std::size_t n = r.count("TwoRooms delayed actions",
                                  static_cast<std::uint64_t>(cfg_.delay), sizeof(std::int64_t));
    if (n != static_cast<std::size_t>(cfg_.delay)) {
      r.fail("TwoRooms delayed actions are " + std::to_string(n) + ", expected the delay " +
             std::to_string(cfg_.delay));
    }
    std::deque<Action> pending;
    for (std::size_t i = 0; i < n; ++i) {
      pending.push_back(
          static_cast<Action>(r.i64_in("TwoRooms delayed action", kNoAction, kNumActions - 1)));
    }
    rng_ = rng;
    row_ = row;
    column_ = column;
    pending_ = std::move(pending);
  }

 private:
  static constexpr Action kNoAction = -1;  // a delayed step before any action

  // The reference's getExp: the state, the delay's queue full of `a`, one step, then a reset.
  Experience experience_from(int row, int column, Action a) {
    row_ = row;
    column_ = column;
    pending_.assign(static_cast<std::size_t>(cfg_.delay), a);
    Experience e;
    e.state = sensation();
    e.action = a;
    e.reward = apply(a);
    e.terminal = terminal();
    e.next = sensation();
    reset();
    return e;
  }

  TwoRoomsConfig cfg_;
  EnvRandom rng_;
  GridMap map_ = map();
  int row_ = 0;
  int column_ = 0;
  std::deque<Action> pending_;  // the delayed actions, oldest first (kNoAction: none yet)
};

static_assert(Environment<TwoRooms>, "TwoRooms must satisfy rtmba::Environment");

}  // namespace rtmba
