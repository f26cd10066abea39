// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief EnergyRooms: the reference's four rooms with an energy level and recharging cells
/// (docs/reference.md#energy-rooms), deterministic and stochastic variants.

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/env/four_rooms.hpp>
#include <rtmba/env/gridworld.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/reference_random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Options of EnergyRooms.
struct EnergyRoomsConfig {
  /// @brief A step uses energy with probability 0.8 (else 1) and moves slip, 0.8 as intended
  /// and 0.1 to each side (the reference's `--stochastic`, its runner's default).
  bool stochastic = false;
  /// @brief The episode cap of the experiment protocol (the reference runner's 1000).
  int max_steps = 1000;
  /// @brief The generator: rtmba's stream of `seed`, or the reference's seeded 1 + seed
  /// (docs/reference.md#random-numbers).
  EnvRng rng = EnvRng::kRtmba;
  /// @brief Seed of the environment's own generator (start states, energy use, slips).
  std::uint64_t seed = 1;
};

/// @brief The energy-rooms domain of the reference implementation of Hester, Quinlan & Stone
/// (ICRA 2012), exactly as its runner builds it (docs/reference.md#energy-rooms).
///
/// FourRooms' map, start room and goal (1, 10), with an energy level: state [row, column,
/// energy]. An episode starts with energy 10. Each step first uses one unit of energy (with
/// probability 0.8 when stochastic), then sets it to 10 if the agent stands on a recharging
/// cell — (7, 3), (7, 7), (3, 3) or (3, 7), tested before the move — and keeps it at least 0,
/// then moves. The reward: 0 on reaching the goal (which ends the episode), else -2 with no
/// energy left, else -1. No seed experiences.
///
/// @par Thread safety
/// Single-thread.
///
/// @code
/// EnergyRooms env({.stochastic = true, .seed = 7});
/// double r = env.apply(1);
/// @endcode
class EnergyRooms {
 public:
  static constexpr int kNumActions = 4;           ///< north, south, east, west
  static constexpr int kSize = FourRooms::kSize;  ///< rows and columns
  static constexpr int kStartEnergy = 10;         ///< the energy of a start, and of a recharge
  /// @brief The upper bound the reference reports for the energy (reachable: 0-10).
  static constexpr int kReportedMaxEnergy = 20;
  /// @brief The probability that a stochastic step uses energy.
  static constexpr double kUseProbability = 0.8;
  static constexpr double kStepReward = -1.0;   ///< a step with energy left
  static constexpr double kEmptyReward = -2.0;  ///< a step with no energy left
  static constexpr double kGoalReward = 0.0;    ///< the step reaching the goal
  /// @brief The reward range the reference reports, [-10, 1] (reachable: -2 to 0): agents see
  /// this span (UCT's exploration constant depends on it).
  static constexpr RewardRange kReportedRewards{-10.0, 1.0};
  /// @brief The recharging cells as (row, column).
  static constexpr std::array<std::pair<int, int>, 4> kChargers{{{7, 3}, {7, 7}, {3, 3}, {3, 7}}};

  /// @brief Builds the task and starts the first episode (which draws from the generator).
  /// @throws std::invalid_argument if max_steps is outside limits::kEpisodeSteps, or the
  /// reference's generator is asked for with a seed above 2147483645.
  explicit EnergyRooms(EnergyRoomsConfig cfg = {}) : cfg_(cfg), rng_(cfg.rng, cfg.seed) {
    detail::check_limit(cfg_.max_steps, limits::kEpisodeSteps, "max_steps", "EnergyRooms");
    reset();
  }

  /// @brief [row, column, energy].
  [[nodiscard]] State sensation() const {
    State s(3);
    s << row_, column_, energy_;
    return s;
  }

  /// @brief Takes action `a` and returns the reward: 0 at the goal, else -2 with no energy
  /// left, else -1 (the energy is updated before the move, docs/reference.md#energy-rooms).
  /// @throws std::out_of_range if a is outside [0, 4).
  double apply(Action a) {
    detail::check_action(a, kNumActions, "EnergyRooms::apply");
    if (!cfg_.stochastic || rng_.bernoulli(kUseProbability)) {
      --energy_;
    }
    for (const auto& [row, column] : kChargers) {
      if (row_ == row && column_ == column) {
        energy_ = kStartEnergy;
      }
    }
    if (energy_ < 0) {
      energy_ = 0;
    }
    auto move = static_cast<GridMove>(a);
    if (cfg_.stochastic) {
      move = slip(move, rng_);
    }
    map_.step(row_, column_, move);
    if (terminal()) {
      return kGoalReward;
    }
    return energy_ <= 0 ? kEmptyReward : kStepReward;
  }

  /// @brief true at the goal (1, 10).
  [[nodiscard]] bool terminal() const {
    return row_ == FourRooms::kGoalRow && column_ == FourRooms::kGoalColumn;
  }

  /// @brief Starts a new episode uniformly in the north-west room with energy 10.
  void reset() {
    row_ = rng_.uniform_discrete(FourRooms::kStartMinRow, kSize - 1);
    column_ = rng_.uniform_discrete(0, FourRooms::kStartMaxColumn);
    energy_ = kStartEnergy;
  }

  /// @brief 4.
  [[nodiscard]] int num_actions() const { return kNumActions; }

  /// @brief [0, 0, 0] .. [10, 10, 20]: the reference's bounds (the energy stays within 0-10;
  /// the reference reports 20, which agents see as the feature's range).
  [[nodiscard]] FeatureBounds bounds() const {
    FeatureBounds b{State(3), State(3)};
    b.min << 0, 0, 0;
    b.max << kSize - 1, kSize - 1, kReportedMaxEnergy;
    return b;
  }

  /// @brief [-10, 1], the reference's (kReportedRewards).
  [[nodiscard]] RewardRange reward_range() const { return kReportedRewards; }

  /// @brief The episode cap (config().max_steps).
  [[nodiscard]] int max_steps() const { return cfg_.max_steps; }

  /// @brief None: the reference's EnergyRooms has no getSeedings().
  std::vector<Experience> seed_experiences() { return {}; }

  /// @brief Puts the task in `s` = [row, column, energy] (tests, debugging).
  /// @throws std::invalid_argument if s is not 3 whole numbers inside bounds().
  void set_state(const State& s) {
    constexpr std::string_view where = "EnergyRooms::set_state";
    detail::check_state(s, 3, where);
    const int row = detail::grid_feature(s, 0, 0, kSize - 1, "row", where);
    const int column = detail::grid_feature(s, 1, 0, kSize - 1, "column", where);
    const int energy = detail::grid_feature(s, 2, 0, kReportedMaxEnergy, "energy", where);
    row_ = row;
    column_ = column;
    energy_ = energy;
  }

  /// @brief One bin per value of each feature over bounds(): 11 x 11 x 21 = 2541 cells.
  [[nodiscard]] StateSpace state_space() const { return detail::integer_state_space(bounds()); }

  /// @brief The configuration.
  [[nodiscard]] const EnergyRoomsConfig& config() const { return cfg_; }

  /// @brief The name of save()'s section in a checkpoint.
  static constexpr std::string_view kCheckpointName = "EnergyRooms";

  /// @brief Writes the configuration (compared by load()), the generator, the cell and the
  /// energy, so that a loaded copy goes on exactly as this one would (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    w.boolean(cfg_.stochastic);
    w.i64(cfg_.max_steps);
    w.u64(cfg_.seed);
    rng_.save(w);
    w.i64(row_);
    w.i64(column_);
    w.i64(energy_);
  }

  /// @brief Reads what save() wrote; all or nothing (a throwing load leaves the task as it was).
  /// @throws CheckpointError if a setting differs from this task's (naming both values), the
  /// generator is of the other kind, or a feature is outside bounds().
  void load(BinaryReader& r) {
    detail::same_env_setting(r, "EnergyRooms stochastic",
                             r.boolean("EnergyRooms stochastic") ? 1 : 0, cfg_.stochastic ? 1 : 0);
    detail::same_env_setting(r, "EnergyRooms max_steps", r.i64("EnergyRooms max_steps"),
                             cfg_.max_steps);
    detail::same_env_seed(r, "EnergyRooms seed", r.u64("EnergyRooms seed"), cfg_.seed);
    EnvRandom rng = rng_;
    rng.load(r, "EnergyRooms generator");
    const auto row = static_cast<int>(r.i64_in("EnergyRooms row", 0, kSize - 1));
    const auto column = static_cast<int>(r.i64_in("EnergyRooms column", 0, kSize - 1));
    const auto energy = static_cast<int>(r.i64_in("EnergyRooms energy", 0, kReportedMaxEnergy));
    rng_ = rng;
    row_ = row;
    column_ = column;
    energy_ = energy;
  }

 private:
  EnergyRoomsConfig cfg_;
  EnvRandom rng_;
  GridMap map_ = FourRooms::map();
  int row_ = 0;
  int column_ = 0;
  int energy_ = kStartEnergy;
};

static_assert(Environment<EnergyRooms>, "EnergyRooms must satisfy rtmba::Environment");

}  // namespace rtmba
