// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Taxi: Dietterich's 5 x 5 taxi domain as the reference implements it
/// (docs/reference.md#taxi), deterministic and stochastic variants.

#include <array>
#include <cstdint>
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

/// @brief Options of Taxi.
struct TaxiConfig {
  /// @brief Slipping moves (0.8 as intended, 0.1 to each side) and the fickle passenger, who
  /// changes destination with probability 0.3 on the taxi's first move after the pickup (the
  /// reference's `--stochastic`, its runner's default). false: deterministic moves.
  bool stochastic = false;
  /// @brief The episode cap of the experiment protocol (the reference runner's 1000).
  int max_steps = 1000;
  /// @brief The generator: rtmba's stream of `seed`, or the reference's seeded 1 + seed
  /// (docs/reference.md#random-numbers).
  EnvRng rng = EnvRng::kRtmba;
  /// @brief Seed of the environment's own generator (start states, slips, the passenger).
  std::uint64_t seed = 1;
};

/// @brief The taxi domain of Dietterich (ICML 1998) exactly as the reference implementation of
/// Hester, Quinlan & Stone simulates it (docs/reference.md#taxi).
///
/// State [row, column, passenger, destination]: the taxi's cell on a 5 x 5 grid (row 0 south,
/// column 0 west), the passenger's place (0-3 = waiting at a landmark, 4 = in the taxi) and the
/// destination landmark (0-3). The landmarks are (4, 0), (0, 3), (4, 4) and (0, 0). Actions
/// 0-3 move north, south, east, west (-1; a wall leaves the taxi where it is), 4 picks up (-1 at
/// the passenger's landmark with the passenger waiting, else -10), 5 puts down (+20 at the
/// destination with the passenger aboard, which ends the episode, else -10). A start is uniform
/// over cells, passenger landmarks and the other three destinations. The reference gives its
/// agents no seed experiences.
///
/// @par Thread safety
/// Single-thread.
///
/// @code
/// Taxi env({.stochastic = true, .seed = 7});
/// double r = env.apply(Taxi::kPickup);
/// @endcode
class Taxi {
 public:
  static constexpr int kNumActions = 6;              ///< north, south, east, west, pickup, putdown
  static constexpr Action kPickup = 4;               ///< the pickup action
  static constexpr Action kPutdown = 5;              ///< the putdown action
  static constexpr int kSize = 5;                    ///< rows and columns
  static constexpr int kLandmarks = 4;               ///< the four pickup and drop-off places
  static constexpr int kInTaxi = 4;                  ///< the passenger feature while aboard
  static constexpr double kMoveReward = -1.0;        ///< a move, or a legal pickup
  static constexpr double kIllegalReward = -10.0;    ///< a pickup or putdown in the wrong place
  static constexpr double kDeliverReward = 20.0;     ///< the putdown at the destination
  static constexpr double kFickleProbability = 0.3;  ///< the passenger changes destination

  /// @brief The landmarks as (row, column), in the reference's order.
  static constexpr std::array<std::pair<int, int>, kLandmarks> kLandmarkCells{
      {{4, 0}, {0, 3}, {4, 4}, {0, 0}}};

  /// @brief Builds the task and starts the first episode (which draws from the generator).
  /// @throws std::invalid_argument if max_steps is outside limits::kEpisodeSteps, or the
  /// reference's generator is asked for with a seed above 2147483645.
  explicit Taxi(TaxiConfig cfg = {}) : cfg_(cfg), rng_(cfg.rng, cfg.seed) {
    detail::check_limit(cfg_.max_steps, limits::kEpisodeSteps, "max_steps", "Taxi");
    reset();
  }

  /// @brief The reference's map: walls between columns 0|1 and 2|3 in rows 0 and 1, and between
  /// columns 1|2 in rows 3 and 4.
  [[nodiscard]] static GridMap map() {
    GridMap m(kSize, kSize);
    m.add_wall_between_columns(0, 0);
    m.add_wall_between_columns(0, 2);
    m.add_wall_between_columns(1, 0);
    m.add_wall_between_columns(1, 2);
    m.add_wall_between_columns(3, 1);
    m.add_wall_between_columns(4, 1);
    return m;
  }

  /// @brief [row, column, passenger, destination].
  [[nodiscard]] State sensation() const {
    State s(4);
    s << row_, column_, passenger_, destination_;
    return s;
  }

  /// @brief Takes action `a` and returns its reward (docs/reference.md#taxi). Stochastic: a move
  /// slips (GridMove slip()), and the first move after a pickup that changes the cell may
  /// change the destination.
  /// @throws std::out_of_range if a is outside [0, 6).
  double apply(Action a) {
    detail::check_action(a, kNumActions, "Taxi::apply");
    if (a == kPickup) {
      if (passenger_ < kLandmarks && at(passenger_)) {
        passenger_ = kInTaxi;
        fickle_ = cfg_.stochastic;
        return kMoveReward;
      }
      return kIllegalReward;
    }
    if (a == kPutdown) {
      if (passenger_ == kInTaxi && at(destination_)) {
        passenger_ = destination_;
        return kDeliverReward;
      }
      return kIllegalReward;
    }
    auto move = static_cast<GridMove>(a);
    if (cfg_.stochastic) {
      move = slip(move, rng_);
    }
    if (map_.step(row_, column_, move)) {
      fickle_passenger();
    }
    return kMoveReward;
  }

  /// @brief true once the passenger is delivered (passenger == destination).
  [[nodiscard]] bool terminal() const { return passenger_ == destination_; }

  /// @brief Starts a new episode: a uniform cell, passenger landmark and (other) destination,
  /// drawn as the reference draws them.
  void reset() {
    row_ = rng_.uniform_discrete(1, kSize) - 1;
    column_ = rng_.uniform_discrete(1, kSize) - 1;
    passenger_ = rng_.uniform_discrete(1, kLandmarks) - 1;
    do {
      destination_ = rng_.uniform_discrete(1, kLandmarks) - 1;
    } while (destination_ == passenger_);
    fickle_ = false;
  }

  /// @brief 6.
  [[nodiscard]] int num_actions() const { return kNumActions; }

  /// @brief [0, 0, 0, 0] .. [4, 4, 4, 3].
  [[nodiscard]] FeatureBounds bounds() const {
    FeatureBounds b{State(4), State(4)};
    b.min << 0, 0, 0, 0;
    b.max << kSize - 1, kSize - 1, kInTaxi, kLandmarks - 1;
    return b;
  }

  /// @brief [-10, 20].
  [[nodiscard]] RewardRange reward_range() const {
    return RewardRange{kIllegalReward, kDeliverReward};
  }

  /// @brief The episode cap (config().max_steps).
  [[nodiscard]] int max_steps() const { return cfg_.max_steps; }

  /// @brief None: the reference's getSeedings() returns before building its seeds.
  std::vector<Experience> seed_experiences() { return {}; }

  /// @brief Puts the task in `s` = [row, column, passenger, destination] (tests, debugging);
  /// no destination change is pending.
  /// @throws std::invalid_argument if s is not 4 whole numbers inside bounds().
  void set_state(const State& s) {
    constexpr std::string_view where = "Taxi::set_state";
    detail::check_state(s, 4, where);
    const int row = detail::grid_feature(s, 0, 0, kSize - 1, "row", where);
    const int column = detail::grid_feature(s, 1, 0, kSize - 1, "column", where);
    const int passenger = detail::grid_feature(s, 2, 0, kInTaxi, "passenger", where);
    const int destination = detail::grid_feature(s, 3, 0, kLandmarks - 1, "destination", where);
    row_ = row;
    column_ = column;
    passenger_ = passenger;
    destination_ = destination;
    fickle_ = false;
  }

  /// @brief One bin per value of each feature: 5 x 5 x 5 x 4 = 500 cells.
  [[nodiscard]] StateSpace state_space() const { return detail::integer_state_space(bounds()); }

  /// @brief The configuration.
  [[nodiscard]] const TaxiConfig& config() const { return cfg_; }

  /// @brief The name of save()'s section in a checkpoint.
  static constexpr std::string_view kCheckpointName = "Taxi";

  /// @brief Writes the configuration (compared by load()), the generator and the episode state
  /// (the four features and whether a destination change is pending), so that a loaded copy
  /// goes on exactly as this one would (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    w.boolean(cfg_.stochastic);
    w.i64(cfg_.max_steps);
    w.u64(cfg_.seed);
    rng_.save(w);
    w.i64(row_);
    w.i64(column_);
    w.i64(passenger_);
    w.i64(destination_);
    w.boolean(fickle_);
  }

  /// @brief Reads what save() wrote; all or nothing (a throwing load leaves the task as it was).
  /// @throws CheckpointError if a setting differs from this task's (naming both values), the
  /// generator is of the other kind, or a feature is outside bounds().
  void load(BinaryReader& r) {
    detail::same_env_setting(r, "Taxi stochastic", r.boolean("Taxi stochastic") ? 1 : 0,
                             cfg_.stochastic ? 1 : 0);
    detail::same_env_setting(r, "Taxi max_steps", r.i64("Taxi max_steps"), cfg_.max_steps);
    detail::same_env_seed(r, "Taxi seed", r.u64("Taxi seed"), cfg_.seed);
    EnvRandom rng = rng_;
    rng.load(r, "Taxi generator");
    const auto row = static_cast<int>(r.i64_in("Taxi row", 0, kSize - 1));
    const auto column = static_cast<int>(r.i64_in("Taxi column", 0, kSize - 1));
    const auto passenger = static_cast<int>(r.i64_in("Taxi passenger", 0, kInTaxi));
    const auto destination = static_cast<int>(r.i64_in("Taxi destination", 0, kLandmarks - 1));
    const bool fickle = r.boolean("Taxi pending destination change");
    rng_ = rng;
    row_ = row;
    column_ = column;
    passenger_ = passenger;
    destination_ = destination;
    fickle_ = fickle;
  }

 private:
  [[nodiscard]] bool at(int landmark) const {
    const auto& cell = kLandmarkCells[static_cast<std::size_t>(landmark)];
    return row_ == cell.first && column_ == cell.second;
  }

  // The reference's fickle passenger: on the first move after a stochastic pickup (one that
  // changes the cell; a move into a wall keeps the change pending), the destination moves to
  // one of the other three landmarks with probability 0.3.
  void fickle_passenger() {
    if (!fickle_) {
      return;
    }
    fickle_ = false;
    if (rng_.bernoulli(kFickleProbability)) {
      destination_ = (destination_ + rng_.uniform_discrete(1, kLandmarks - 1)) % kLandmarks;
    }
  }

  TaxiConfig cfg_;
  EnvRandom rng_;
  GridMap map_ = map();
  int row_ = 0;
  int column_ = 0;
  int passenger_ = 0;
  int destination_ = 1;
  bool fickle_ = false;  // a stochastic pickup's destination change is pending
};

static_assert(Environment<Taxi>, "Taxi must satisfy rtmba::Environment");

}  // namespace rtmba
