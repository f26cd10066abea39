// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Stocks: owning sectors of stocks whose rises spread within a sector
/// (docs/reference.md#stocks), deterministic or stochastic, with any number of sectors and
/// stocks within limits.

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/reference_random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Options of Stocks.
struct StocksConfig {
  /// @brief Each stock rises with probability 0.1 + 0.8 (the fraction of its sector that rose
  /// on the last step) (the reference's `--stochastic`, its runner's default). false: all of a
  /// sector rise iff that probability is above 0.5.
  bool stochastic = false;
  /// @brief Sectors (the reference's `--nsectors`, default 3), in limits::kStockSectors.
  int sectors = 3;
  /// @brief Stocks per sector (the reference's `--nstocks`, default 3), in
  /// limits::kStocksPerSector; sectors x (stocks_per_sector + 1) must be in
  /// limits::kStockFeatures.
  int stocks_per_sector = 3;
  /// @brief The episode cap of the experiment protocol (the reference runner's 1000): the task
  /// never ends by itself.
  int max_steps = 1000;
  /// @brief Which generator the start states and the rises draw from.
  EnvRng rng = EnvRng::kRtmba;
  /// @brief Seed of the environment's own generator.
  std::uint64_t seed = 1;
};

/// @brief The stocks domain exactly as the reference implementation of Hester, Quinlan & Stone
/// (ICRA 2012) simulates it (docs/reference.md#stocks).
///
/// State: `sectors` ownership bits, then `stocks_per_sector` rising bits per sector, sector by
/// sector (all 0 or 1). Actions 0 .. sectors - 1 toggle the ownership of that sector; action
/// `sectors` does nothing. One step: the toggle; the reward, +1 per rising and -1 per falling
/// stock of every owned sector; then every stock's next rise from its sector's current
/// fraction f of rising stocks, with probability 0.1 + 0.8 f. Never terminal.
///
/// @par Thread safety
/// Single-thread.
///
/// @code
/// Stocks env({.stochastic = true, .seed = 7});
/// double r = env.apply(0);  // buy (or sell) sector 0
/// @endcode
class Stocks {
 public:
  static constexpr double kBaseRise = 0.1;    ///< the rise probability of a sector that all fell
  static constexpr double kRiseSpread = 0.8;  ///< added per fraction of the sector that rose
  static constexpr double kRiseThreshold =
      0.5;  ///< deterministic: rise iff the probability is above

  /// @brief Builds the task and starts the first episode (draws a start state).
  /// @throws std::invalid_argument if sectors, stocks_per_sector, their features or max_steps
  /// is outside its limit, or the seed is outside the reference generator's range with
  /// EnvRng::kReference.
  explicit Stocks(StocksConfig cfg = {}) : cfg_(check(cfg)), rng_(cfg.rng, cfg.seed) {
    state_.assign(static_cast<std::size_t>(num_features()), 0);
    reset();
  }

  /// @brief Checks the configuration's sizes (what the constructor checks first).
  /// @throws std::invalid_argument naming the value and its limit.
  static StocksConfig check(const StocksConfig& cfg) {
    detail::check_limit(cfg.sectors, limits::kStockSectors, "sectors", "Stocks");
    detail::check_limit(cfg.stocks_per_sector, limits::kStocksPerSector, "stocks_per_sector",
                        "Stocks");
    detail::check_limit(features_of(cfg), limits::kStockFeatures,
                        "sectors x (stocks_per_sector + 1)", "Stocks");
    detail::check_limit(cfg.max_steps, limits::kEpisodeSteps, "max_steps", "Stocks");
    return cfg;
  }

  /// @brief The number of features of a configuration: sectors x (stocks_per_sector + 1).
  [[nodiscard]] static std::int64_t features_of(const StocksConfig& cfg) {
    return static_cast<std::int64_t>(cfg.sectors) * (cfg.stocks_per_sector + 1);
  }

  /// @brief The current observation (ownership bits, then rising bits), as 0 and 1.
  [[nodiscard]] State sensation() const {
    State s(num_features());
    for (int i = 0; i < num_features(); ++i) {
      s[i] = state_[static_cast<std::size_t>(i)];
    }
    return s;
  }

  /// @brief Toggles sector `a` (a < sectors; a == sectors does nothing), returns the reward of
  /// the owned sectors' current rises, then draws the next rises.
  /// @throws std::out_of_range if a is outside [0, sectors + 1).
  double apply(Action a) {
    detail::check_action(a, num_actions(), "Stocks::apply");
    if (a < cfg_.sectors) {
      auto& owned = state_[static_cast<std::size_t>(a)];
      owned = owned != 0 ? 0 : 1;
    }
    const double r = reward();
    next_rises();
    return r;
  }

  /// @brief false: the task never ends (episodes end at max_steps()).
  [[nodiscard]] bool terminal() const { return false; }

  /// @brief Starts a new episode: every feature 0 or 1 with probability 1/2, in order.
  void reset() {
    for (auto& x : state_) {
      x = rng_.uniform_discrete(0, 1);
    }
  }

  /// @brief sectors + 1.
  [[nodiscard]] int num_actions() const { return cfg_.sectors + 1; }

  /// @brief The number of features, sectors x (stocks_per_sector + 1).
  [[nodiscard]] int num_features() const { return static_cast<int>(features_of(cfg_)); }

  /// @brief Every feature in [0, 1].
  [[nodiscard]] FeatureBounds bounds() const {
    return FeatureBounds{State::Zero(num_features()), State::Constant(num_features(), 1.0)};
  }

  /// @brief [-sectors x stocks_per_sector, +sectors x stocks_per_sector] (the reference's).
  [[nodiscard]] RewardRange reward_range() const {
    const double n = static_cast<double>(cfg_.sectors) * cfg_.stocks_per_sector;
    return RewardRange{-n, n};
  }

  /// @brief The episode cap (config().max_steps).
  [[nodiscard]] int max_steps() const { return cfg_.max_steps; }

  /// @brief None (the reference gives its agents none on this task).
  std::vector<Experience> seed_experiences() { return {}; }

  /// @brief Puts the market at `s` (tests, debugging).
  /// @throws std::invalid_argument if s has not num_features() features, each 0 or 1.
  void set_state(const State& s) {
    constexpr std::string_view where = "Stocks::set_state";
    detail::check_state(s, num_features(), where);
    for (int i = 0; i < num_features(); ++i) {
      if (s[i] != 0.0 && s[i] != 1.0) {
        throw std::invalid_argument(std::string(where) + ": feature " + std::to_string(i) + " is " +
                                    std::to_string(s[i]) + ", expected 0 or 1");
      }
    }
    for (int i = 0; i < num_features(); ++i) {
      state_[static_cast<std::size_t>(i)] = s[i] != 0.0 ? 1 : 0;
    }
  }

  /// @brief One bin per value of each feature: 2^features cells.
  [[nodiscard]] StateSpace state_space() const { return StateSpace::uniform(bounds(), 2); }

  /// @brief The configuration.
  [[nodiscard]] const StocksConfig& config() const { return cfg_; }

  /// @brief The name of save()'s section in a checkpoint.
  static constexpr std::string_view kCheckpointName = "Stocks";

  /// @brief Writes the configuration (compared by load()), the generator and the state, so that
  /// a loaded copy goes on exactly as this one would (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    w.boolean(cfg_.stochastic);
    w.i64(cfg_.sectors);
    w.i64(cfg_.stocks_per_sector);
    w.i64(cfg_.max_steps);
    w.u64(cfg_.seed);
    rng_.save(w);
    for (const int x : state_) {
      w.boolean(x != 0);
    }
  }

  /// @brief Reads what save() wrote; all or nothing (a throwing load leaves the task as it was).
  /// @throws CheckpointError if a setting or the generator's kind differs from this task's
  /// (naming both values) or a feature is not a bool.
  void load(BinaryReader& r) {
    const auto same = [&](const char* what, auto in_file, auto own) {
      if (in_file != own) {
        r.fail(std::string("Stocks ") + what + " is " + std::to_string(in_file) +
               " in the checkpoint but " + std::to_string(own) +
               " in the environment it is loaded into");
      }
    };
    same("stochastic", static_cast<int>(r.boolean("Stocks stochastic")),
         static_cast<int>(cfg_.stochastic));
    same("sectors", r.i64("Stocks sectors"), static_cast<std::int64_t>(cfg_.sectors));
    same("stocks_per_sector", r.i64("Stocks stocks_per_sector"),
         static_cast<std::int64_t>(cfg_.stocks_per_sector));
    same("max_steps", r.i64("Stocks max_steps"), static_cast<std::int64_t>(cfg_.max_steps));
    same("seed", r.u64("Stocks seed"), cfg_.seed);
    EnvRandom rng = rng_;
    rng.load(r, "Stocks generator");
    std::vector<int> state(state_.size());
    for (auto& x : state) {
      x = r.boolean("Stocks feature") ? 1 : 0;
    }
    rng_ = rng;
    state_ = std::move(state);
  }

 private:
  [[nodiscard]] std::size_t rising_index(int sector, int stock) const {
    return static_cast<std::size_t>(cfg_.sectors) +
           static_cast<std::size_t>(sector) * static_cast<std::size_t>(cfg_.stocks_per_sector) +
           static_cast<std::size_t>(stock);
  }

  [[nodiscard]] double reward() const {
    double sum = 0.0;
    for (int i = 0; i < cfg_.sectors; ++i) {
      if (state_[static_cast<std::size_t>(i)] == 0) {
        continue;
      }
      for (int j = 0; j < cfg_.stocks_per_sector; ++j) {
        sum += state_[rising_index(i, j)] != 0 ? 1.0 : -1.0;
      }
    }
    return sum;
  }

  // The reference's update, sector by sector: the rise probability in its mixed precision
  // (the fraction in float, 0.1 + 0.8 f in double, stored as float), then one draw per stock.
  void next_rises() {
    for (int i = 0; i < cfg_.sectors; ++i) {
      float sum = 0.0F;
      for (int j = 0; j < cfg_.stocks_per_sector; ++j) {
        sum += static_cast<float>(state_[rising_index(i, j)]);
      }
      const auto fraction = sum / static_cast<float>(cfg_.stocks_per_sector);
      const auto p = static_cast<float>(kBaseRise + kRiseSpread * static_cast<double>(fraction));
      for (int j = 0; j < cfg_.stocks_per_sector; ++j) {
        const bool rises =
            cfg_.stochastic ? rng_.bernoulli(p) : static_cast<double>(p) > kRiseThreshold;
        state_[rising_index(i, j)] = rises ? 1 : 0;
      }
    }
  }

  StocksConfig cfg_;
  EnvRandom rng_;
  std::vector<int> state_;  // ownership bits, then rising bits sector by sector
};

static_assert(Environment<Stocks>, "Stocks must satisfy rtmba::Environment");

}  // namespace rtmba
