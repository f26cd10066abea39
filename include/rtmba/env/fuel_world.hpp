// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief FuelWorld: a 21 x 31 grid with fuel stations along its top and bottom rows and a goal
/// beyond the fuel of the start (docs/reference.md#fuel-world), deterministic or stochastic, with
/// the reference's cost variants.

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/reference_random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Options of FuelWorld.
struct FuelWorldConfig {
  /// @brief Each move goes where it was meant with probability 0.8 and to either neighbouring
  /// direction (of the eight, in compass order) with 0.1 each (the reference's `--stochastic`,
  /// its runner's default). false: every move goes where it was meant.
  bool stochastic = false;
  /// @brief The reference's `--highvar`: the fuel stations' costs vary five times as much along
  /// a row (a step on a station costs 10 or 13 plus 0, 5, ..., 20, instead of 18 or 21 plus 0 to
  /// 4).
  bool high_variation = false;
  /// @brief The episode cap of the experiment protocol (the reference runner's 1000).
  int max_steps = 1000;
  /// @brief Which generator the start states, the noise and the seeds draw from.
  EnvRng rng = EnvRng::kRtmba;
  /// @brief Seed of the environment's own generator.
  std::uint64_t seed = 1;
};

/// @brief Fuel World exactly as the reference implementation of Hester, Quinlan & Stone
/// (ICRA 2012) simulates it (Hester & Stone, ICDL 2010; docs/reference.md#fuel-world).
///
/// State [row, column, energy] with row 0..20 (0 = south), column 0..30 and energy -1..60, all
/// integers. Actions 0..7 are the compass directions N, NE, E, SE, S, SW, W, NW (N = row + 1,
/// E = column + 1); a move into the border stays on that axis. One step, in the reference's
/// order: energy - 1, +20 if the agent stands on a fuel row (row 0 or 20), capped at 60; then the
/// noise picks the direction taken; the reward is computed from the state before the move (-400
/// if the energy is now below 0; on a fuel row the station's cost; else -1 for a straight move
/// taken, -1.4 for a diagonal one); then the move. The episode ends at the goal (11, 24) or when
/// the energy is below 0. Starts: row 7..12, column 0..4, energy 14..18, uniform.
///
/// @par Thread safety
/// Single-thread.
///
/// @code
/// FuelWorld env({.stochastic = true, .seed = 7});
/// while (!env.terminal()) env.apply(FuelWorld::kEast);
/// @endcode
class FuelWorld {
 public:
  static constexpr int kNumActions = 8;       ///< the eight compass directions
  static constexpr Action kNorth = 0;         ///< row + 1
  static constexpr Action kNorthEast = 1;     ///< row + 1, column + 1
  static constexpr Action kEast = 2;          ///< column + 1
  static constexpr Action kSouthEast = 3;     ///< row - 1, column + 1
  static constexpr Action kSouth = 4;         ///< row - 1
  static constexpr Action kSouthWest = 5;     ///< row - 1, column - 1
  static constexpr Action kWest = 6;          ///< column - 1
  static constexpr Action kNorthWest = 7;     ///< row + 1, column - 1
  static constexpr int kMaxRow = 20;          ///< rows 0..kMaxRow; 0 and kMaxRow are fuel rows
  static constexpr int kMaxColumn = 30;       ///< columns 0..kMaxColumn
  static constexpr int kGoalRow = 11;         ///< the goal cell (kGoalRow, kGoalColumn)
  static constexpr int kGoalColumn = 24;      ///< see kGoalRow
  static constexpr int kMinEnergy = -1;       ///< energy below 0 ends the episode
  static constexpr int kMaxEnergy = 60;       ///< the tank's capacity
  static constexpr int kRefuel = 20;          ///< energy gained by a step taken on a fuel row
  static constexpr int kMinStartRow = 7;      ///< start rows kMinStartRow..kMaxStartRow
  static constexpr int kMaxStartRow = 12;     ///< see kMinStartRow
  static constexpr int kMaxStartColumn = 4;   ///< start columns 0..kMaxStartColumn
  static constexpr int kMinStartEnergy = 14;  ///< start energy kMinStartEnergy..kMaxStartEnergy
  static constexpr int kMaxStartEnergy = 18;  ///< see kMinStartEnergy
  static constexpr double kSlip = 0.8;        ///< probability the intended direction is taken
  static constexpr double kStraightReward = -1.0;  ///< a N, E, S or W move taken off the stations
  static constexpr double kDiagonalReward = -1.4;  ///< a diagonal move taken off the stations
  static constexpr double kEmptyReward = -400.0;   ///< the step that empties the tank
  /// @brief Base cost of a step on row 0 (kSouthStationCost) or row 20 (kNorthStationCost); the
  /// normal variant adds kLowVariationExtra to it and 1 per column mod 5, the high-variation one
  /// 5 per column mod 5.
  static constexpr double kSouthStationCost = 13.0;
  static constexpr double kNorthStationCost = 10.0;       ///< see kSouthStationCost
  static constexpr double kLowVariationExtra = 8.0;       ///< see kSouthStationCost
  static constexpr double kLowVariationPerColumn = 1.0;   ///< see kSouthStationCost
  static constexpr double kHighVariationPerColumn = 5.0;  ///< see kSouthStationCost
  static constexpr int kStationPeriod = 5;                ///< costs repeat every 5 columns

  /// @brief Builds the task and starts the first episode (draws a start state).
  /// @throws std::invalid_argument if max_steps is outside limits::kEpisodeSteps, or the seed
  /// is outside the reference generator's range with EnvRng::kReference.
  explicit FuelWorld(FuelWorldConfig cfg = {}) : cfg_(cfg), rng_(cfg.rng, cfg.seed) {
    detail::check_limit(cfg_.max_steps, limits::kEpisodeSteps, "max_steps", "FuelWorld");
    reset();
  }

  /// @brief The current observation [row, column, energy].
  [[nodiscard]] State sensation() const {
    State s(3);
    s << row_, column_, energy_;
    return s;
  }

  /// @brief Advances one step with action `a` and returns its reward. At a terminal state it
  /// changes nothing and returns 0 (the reference's behaviour).
  /// @throws std::out_of_range if a is outside [0, 8).
  double apply(Action a) {
    detail::check_action(a, kNumActions, "FuelWorld::apply");
    if (terminal()) {
      return 0.0;
    }
    --energy_;
    if (on_fuel_row()) {
      energy_ += kRefuel;
    }
    if (energy_ > kMaxEnergy) {
      energy_ = kMaxEnergy;
    }
    const Action taken = cfg_.stochastic ? add_noise(a) : a;
    const double r = reward(taken);
    move(taken);
    return r;
  }

  /// @brief true at the goal or once the energy is below 0.
  [[nodiscard]] bool terminal() const {
    return (row_ == kGoalRow && column_ == kGoalColumn) || energy_ < 0;
  }

  /// @brief Starts a new episode: row, column and energy uniform over the start ranges, drawn
  /// in that order.
  void reset() {
    row_ = rng_.uniform_discrete(kMinStartRow, kMaxStartRow);
    column_ = rng_.uniform_discrete(0, kMaxStartColumn);
    energy_ = rng_.uniform_discrete(kMinStartEnergy, kMaxStartEnergy);
  }

  /// @brief 8.
  [[nodiscard]] int num_actions() const { return kNumActions; }

  /// @brief [0, 0, -1] .. [20, 30, 60] (the reference's).
  [[nodiscard]] FeatureBounds bounds() const {
    FeatureBounds b{State(3), State(3)};
    b.min << 0, 0, kMinEnergy;
    b.max << kMaxRow, kMaxColumn, kMaxEnergy;
    return b;
  }

  /// @brief [-400, 0] (the reference's).
  [[nodiscard]] RewardRange reward_range() const { return RewardRange{kEmptyReward, 0.0}; }

  /// @brief The episode cap (config().max_steps).
  [[nodiscard]] int max_steps() const { return cfg_.max_steps; }

  /// @brief The reference's 4 seed transitions (docs/reference.md#fuel-world): from the goal
  /// (energy 2..40), from a random column 1..29 of each fuel row (energy 2..40), and one that
  /// empties the tank (energy 0, row 1..19, column 1..22), each with a random action; then a
  /// reset. The draws are in the reference's order, which evaluates a call's arguments last to
  /// first (as GCC does): the action first, then the energy, the column, the row.
  std::vector<Experience> seed_experiences() {
    std::vector<Experience> seeds;
    seeds.reserve(4);
    {
      const Action a = rng_.uniform_discrete(0, kNumActions - 1);
      const int e = rng_.uniform_discrete(2, 40);
      seeds.push_back(experience_from(kGoalRow, kGoalColumn, e, a));
    }
    for (const int row : {0, kMaxRow}) {
      const Action a = rng_.uniform_discrete(0, kNumActions - 1);
      const int e = rng_.uniform_discrete(2, 40);
      const int c = rng_.uniform_discrete(1, kMaxColumn - 1);
      seeds.push_back(experience_from(row, c, e, a));
    }
    {
      const Action a = rng_.uniform_discrete(0, kNumActions - 1);
      const int c = rng_.uniform_discrete(1, 22);
      const int row = rng_.uniform_discrete(1, kMaxRow - 1);
      seeds.push_back(experience_from(row, c, 0, a));
    }
    reset();
    return seeds;
  }

  /// @brief Puts the agent at `s` = [row, column, energy] (tests, debugging).
  /// @throws std::invalid_argument if s is not 3 integers inside bounds().
  void set_state(const State& s) {
    constexpr std::string_view where = "FuelWorld::set_state";
    detail::check_state(s, 3, where);
    const int row = integer_in(s[0], 0, kMaxRow, "row", where);
    const int column = integer_in(s[1], 0, kMaxColumn, "column", where);
    const int energy = integer_in(s[2], kMinEnergy, kMaxEnergy, "energy", where);
    row_ = row;
    column_ = column;
    energy_ = energy;
  }

  /// @brief One bin per integer value of each feature: 21 x 31 x 62 cells.
  [[nodiscard]] StateSpace state_space() const {
    return StateSpace({Axis{-0.5, kMaxRow + 0.5, kMaxRow + 1},
                       Axis{-0.5, kMaxColumn + 0.5, kMaxColumn + 1},
                       Axis{kMinEnergy - 0.5, kMaxEnergy + 0.5, kMaxEnergy - kMinEnergy + 1}});
  }

  /// @brief The configuration.
  [[nodiscard]] const FuelWorldConfig& config() const { return cfg_; }

  /// @brief The name of save()'s section in a checkpoint.
  static constexpr std::string_view kCheckpointName = "FuelWorld";

  /// @brief Writes the configuration (compared by load()), the generator and the state, so that
  /// a loaded copy goes on exactly as this one would (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    w.boolean(cfg_.stochastic);
    w.boolean(cfg_.high_variation);
    w.i64(cfg_.max_steps);
    w.u64(cfg_.seed);
    rng_.save(w);
    w.i64(row_);
    w.i64(column_);
    w.i64(energy_);
  }

  /// @brief Reads what save() wrote; all or nothing (a throwing load leaves the task as it was).
  /// @throws CheckpointError if a setting or the generator's kind differs from this task's
  /// (naming both values) or a value is out of range.
  void load(BinaryReader& r) {
    const auto same = [&](const char* what, auto in_file, auto own) {
      if (in_file != own) {
        r.fail(std::string("FuelWorld ") + what + " is " + std::to_string(in_file) +
               " in the checkpoint but " + std::to_string(own) +
               " in the environment it is loaded into");
      }
    };
    same("stochastic", static_cast<int>(r.boolean("FuelWorld stochastic")),
         static_cast<int>(cfg_.stochastic));
    same("high_variation", static_cast<int>(r.boolean("FuelWorld high_variation")),
         static_cast<int>(cfg_.high_variation));
    same("max_steps", r.i64("FuelWorld max_steps"), static_cast<std::int64_t>(cfg_.max_steps));
    same("seed", r.u64("FuelWorld seed"), cfg_.seed);
    EnvRandom rng = rng_;
    rng.load(r, "FuelWorld generator");
    const auto row = static_cast<int>(r.i64_in("FuelWorld row", 0, kMaxRow));
    const auto column = static_cast<int>(r.i64_in("FuelWorld column", 0, kMaxColumn));
    const auto energy = static_cast<int>(r.i64_in("FuelWorld energy", kMinEnergy, kMaxEnergy));
    rng_ = rng;
    row_ = row;
    column_ = column;
    energy_ = energy;
  }

 private:
  [[nodiscard]] bool on_fuel_row() const { return row_ == 0 || row_ == kMaxRow; }

  // The reference's noise: the intended direction with 0.8, else the next or the previous one
  // with 0.5 each (two draws), wrapping around the compass.
  Action add_noise(Action a) {
    if (rng_.bernoulli(kSlip)) {
      return a;
    }
    const Action b = rng_.bernoulli(0.5) ? a + 1 : a - 1;
    return (b + kNumActions) % kNumActions;
  }

  // The reward of a step taking direction `taken`, from the state before the move and the
  // energy after this step's use and refuelling. (The reference also returns 0 here at the goal,
  // which apply() has already answered.)
  [[nodiscard]] double reward(Action taken) const {
    if (energy_ < 0) {
      return kEmptyReward;
    }
    if (on_fuel_row()) {
      double base = row_ == 0 ? -kSouthStationCost : -kNorthStationCost;
      double per_column = kHighVariationPerColumn;
      if (!cfg_.high_variation) {
        base -= kLowVariationExtra;
        per_column = kLowVariationPerColumn;
      }
      return base - static_cast<double>(column_ % kStationPeriod) * per_column;
    }
    return taken % 2 == 0 ? kStraightReward : kDiagonalReward;
  }

  void move(Action taken) {
    const bool north = taken == kNorth || taken == kNorthEast || taken == kNorthWest;
    const bool south = taken == kSouth || taken == kSouthEast || taken == kSouthWest;
    const bool east = taken == kEast || taken == kNorthEast || taken == kSouthEast;
    const bool west = taken == kWest || taken == kNorthWest || taken == kSouthWest;
    if (north && row_ < kMaxRow) {
      ++row_;
    }
    if (south && row_ > 0) {
      --row_;
    }
    if (east && column_ < kMaxColumn) {
      ++column_;
    }
    if (west && column_ > 0) {
      --column_;
    }
  }

  Experience experience_from(int row, int column, int energy, Action a) {
    row_ = row;
    column_ = column;
    energy_ = energy;
    Experience e;
    e.state = sensation();
    e.action = a;
    e.reward = apply(a);
    e.terminal = terminal();
    e.next = sensation();
    return e;
  }

  static int integer_in(double x, int lo, int hi, std::string_view what, std::string_view where) {
    detail::check_range(x, lo, hi, what, where);
    if (x != std::floor(x)) {
      throw std::invalid_argument(std::string(where) + ": " + std::string(what) + " is " +
                                  std::to_string(x) + ", expected an integer");
    }
    return static_cast<int>(x);
  }

  FuelWorldConfig cfg_;
  EnvRandom rng_;
  int row_ = 0;
  int column_ = 0;
  int energy_ = 0;
};

static_assert(Environment<FuelWorld>, "FuelWorld must satisfy rtmba::Environment");

}  // namespace rtmba
