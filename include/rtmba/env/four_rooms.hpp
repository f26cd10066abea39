// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief FourRooms: the reference's four-room grid world (docs/reference.md#four-rooms),
/// deterministic and stochastic variants.

#include <cstdint>
#include <string>
#include <string_view>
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

/// @brief Options of FourRooms.
struct FourRoomsConfig {
  /// @brief Slipping moves, 0.8 as intended and 0.1 to each side (the reference's
  /// `--stochastic`, its runner's default). false: deterministic moves.
  bool stochastic = false;
  /// @brief The episode cap of the experiment protocol (the reference runner's 1000).
  int max_steps = 1000;
  /// @brief The generator: rtmba's stream of `seed`, or the reference's seeded 1 + seed
  /// (docs/reference.md#random-numbers).
  EnvRng rng = EnvRng::kRtmba;
  /// @brief Seed of the environment's own generator (start states, slips).
  std::uint64_t seed = 1;
};

/// @brief The four-room grid world of the reference implementation of Hester, Quinlan & Stone
/// (ICRA 2012), exactly as its runner builds it (docs/reference.md#four-rooms).
///
/// State [row, column] on an 11 x 11 grid (row 0 south, column 0 west). Column 5 is a wall
/// with doorways at rows 1 and 8; the left half is split at row 5 with a doorway at column 1,
/// the right half at row 4 with a doorway at column 8. Actions 0-3 move north, south, east,
/// west. The goal is (1, 10) in the south-east room; an episode starts uniformly in the
/// north-west room (rows 6-10, columns 0-4). A step pays 0 on reaching the goal, which ends the
/// episode, else -1. No seed experiences.
///
/// @par Thread safety
/// Single-thread.
///
/// @code
/// FourRooms env({.stochastic = true, .seed = 7});
/// double r = env.apply(1);
/// @endcode
class FourRooms {
 public:
  static constexpr int kNumActions = 4;        ///< north, south, east, west
  static constexpr int kSize = 11;             ///< rows and columns
  static constexpr int kWallColumn = 5;        ///< the north-south wall's column
  static constexpr int kGoalRow = 1;           ///< the goal cell's row
  static constexpr int kGoalColumn = 10;       ///< the goal cell's column
  static constexpr int kStartMinRow = 6;       ///< starts: rows 6-10
  static constexpr int kStartMaxColumn = 4;    ///< starts: columns 0-4
  static constexpr double kStepReward = -1.0;  ///< a step that does not reach the goal
  static constexpr double kGoalReward = 0.0;   ///< the step reaching the goal

  /// @brief Builds the task and starts the first episode (which draws from the generator).
  /// @throws std::invalid_argument if max_steps is outside limits::kEpisodeSteps, or the
  /// reference's generator is asked for with a seed above 2147483645.
  explicit FourRooms(FourRoomsConfig cfg = {}) : cfg_(cfg), rng_(cfg.rng, cfg.seed) {
    detail::check_limit(cfg_.max_steps, limits::kEpisodeSteps, "max_steps", "FourRooms");
    reset();
  }

  /// @brief The reference's map (docs/reference.md#four-rooms), shared by EnergyRooms.
  [[nodiscard]] static GridMap map() {
    GridMap m(kSize, kSize);
    // The north-south wall: column 5 walled off on both sides but in rows 1 and 8, and each of
    // those doorway cells walled above and below.
    for (int row = 0; row < kSize; ++row) {
      if (row == 1 || row == 8) {
        continue;
      }
      m.add_wall_between_columns(row, kWallColumn - 1);
      m.add_wall_between_columns(row, kWallColumn);
    }
    for (const int row : {0, 1, 7, 8}) {
      m.add_wall_between_rows(kWallColumn, row);
    }
    // The west half's east-west wall: row 5 of columns 0-5 walled above and below but at
    // column 1, whose doorway cell is walled on both sides.
    for (int column = 0; column <= kWallColumn; ++column) {
      if (column == 1) {
        continue;
      }
      m.add_wall_between_rows(column, 4);
      m.add_wall_between_rows(column, 5);
    }
    m.add_wall_between_columns(5, 0);
    m.add_wall_between_columns(5, 1);
    // The east half's: row 4 of columns 5-10 but at column 8.
    for (int column = kWallColumn; column < kSize; ++column) {
      if (column == 8) {
        continue;
      }
      m.add_wall_between_rows(column, 3);
      m.add_wall_between_rows(column, 4);
    }
    m.add_wall_between_columns(4, 7);
    m.add_wall_between_columns(4, 8);
    return m;
  }

  /// @brief [row, column].
  [[nodiscard]] State sensation() const {
    State s(2);
    s << row_, column_;
    return s;
  }

  /// @brief Takes action `a` (slipping when stochastic) and returns the reward: 0 at the goal,
  /// else -1.
  /// @throws std::out_of_range if a is outside [0, 4).
  double apply(Action a) {
    detail::check_action(a, kNumActions, "FourRooms::apply");
    auto move = static_cast<GridMove>(a);
    if (cfg_.stochastic) {
      move = slip(move, rng_);
    }
    map_.step(row_, column_, move);
    return terminal() ? kGoalReward : kStepReward;
  }

  /// @brief true at the goal (1, 10).
  [[nodiscard]] bool terminal() const { return row_ == kGoalRow && column_ == kGoalColumn; }

  /// @brief Starts a new episode uniformly in the north-west room.
  void reset() {
    row_ = rng_.uniform_discrete(kStartMinRow, kSize - 1);
    column_ = rng_.uniform_discrete(0, kStartMaxColumn);
  }

  /// @brief 4.
  [[nodiscard]] int num_actions() const { return kNumActions; }

  /// @brief [0, 0] .. [10, 10].
  [[nodiscard]] FeatureBounds bounds() const {
    FeatureBounds b{State(2), State(2)};
    b.min << 0, 0;
    b.max << kSize - 1, kSize - 1;
    return b;
  }

  /// @brief [-1, 0].
  [[nodiscard]] RewardRange reward_range() const { return RewardRange{kStepReward, kGoalReward}; }

  /// @brief The episode cap (config().max_steps).
  [[nodiscard]] int max_steps() const { return cfg_.max_steps; }

  /// @brief None: the reference's FourRooms has no getSeedings().
  std::vector<Experience> seed_experiences() { return {}; }

  /// @brief Puts the agent at `s` = [row, column] (tests, debugging).
  /// @throws std::invalid_argument if s is not 2 whole numbers in [0, 10].
  void set_state(const State& s) {
    constexpr std::string_view where = "FourRooms::set_state";
    detail::check_state(s, 2, where);
    const int row = detail::grid_feature(s, 0, 0, kSize - 1, "row", where);
    const int column = detail::grid_feature(s, 1, 0, kSize - 1, "column", where);
    row_ = row;
    column_ = column;
  }

  /// @brief One bin per cell: 11 x 11 = 121 cells.
  [[nodiscard]] StateSpace state_space() const { return detail::integer_state_space(bounds()); }

  /// @brief The configuration.
  [[nodiscard]] const FourRoomsConfig& config() const { return cfg_; }

  /// @brief The name of save()'s section in a checkpoint.
  static constexpr std::string_view kCheckpointName = "FourRooms";

  /// @brief Writes the configuration (compared by load()), the generator and the cell, so that
  /// a loaded copy goes on exactly as this one would (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    w.boolean(cfg_.stochastic);
    w.i64(cfg_.max_steps);
    w.u64(cfg_.seed);
    rng_.save(w);
    w.i64(row_);
    w.i64(column_);
  }

  /// @brief Reads what save() wrote; all or nothing (a throwing load leaves the task as it was).
  /// @throws CheckpointError if a setting differs from this task's (naming both values), the
  /// generator is of the other kind, or the cell is off the grid.
  void load(BinaryReader& r) {
    detail::same_env_setting(r, "FourRooms stochastic", r.boolean("FourRooms stochastic") ? 1 : 0,
                             cfg_.stochastic ? 1 : 0);
    detail::same_env_setting(r, "FourRooms max_steps", r.i64("FourRooms max_steps"),
                             cfg_.max_steps);
    detail::same_env_seed(r, "FourRooms seed", r.u64("FourRooms seed"), cfg_.seed);
    EnvRandom rng = rng_;
    rng.load(r, "FourRooms generator");
    const auto row = static_cast<int>(r.i64_in("FourRooms row", 0, kSize - 1));
    const auto column = static_cast<int>(r.i64_in("FourRooms column", 0, kSize - 1));
    rng_ = rng;
    row_ = row;
    column_ = column;
  }

 private:
  FourRoomsConfig cfg_;
  EnvRandom rng_;
  GridMap map_ = map();
  int row_ = 0;
  int column_ = 0;
};

static_assert(Environment<FourRooms>, "FourRooms must satisfy rtmba::Environment");

}  // namespace rtmba
