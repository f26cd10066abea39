// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Exploration: any model whose predictions carry the reference's exploration rewards
/// (`--explore unknown` and `--explore variancenovelty`, TEXPLORE-VANIR's bonuses for
/// state-actions where the trees disagree and for novel state-actions;
/// docs/reference.md#exploration).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/checkpoint_settings.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Which exploration reward an Exploration model adds.
enum class ExplorationBonus {
  /// @brief `--explore unknown` (R-Max style): a state-action the model does not know yet is
  /// a terminal step worth `unknown_value`.
  kUnknown,
  /// @brief `--explore variancenovelty` (TEXPLORE-VANIR): every step's reward gains
  /// `variance_bonus * (1 - confidence)` and `novelty_bonus * novelty`.
  kVarianceNovelty,
};

/// @brief Settings of an Exploration model.
struct ExplorationConfig {
  /// @brief Which bonus.
  ExplorationBonus bonus = ExplorationBonus::kVarianceNovelty;
  /// @brief v: the weight of the trees' disagreement, 1 - the model's confidence (the
  /// reference's `--v`, alias `--b`), in limits::kExplorationBonus.
  double variance_bonus = 0.0;
  /// @brief n: the weight of the novelty (the reference's `--n`), in limits::kExplorationBonus.
  double novelty_bonus = 0.0;
  /// @brief kUnknown: the value of an unknown state-action (the reference's qmax, the largest
  /// reward / (1 - gamma)), finite.
  double unknown_value = 0.0;
};

/// @brief A model `M` whose predict() and sample() add an exploration reward (the reference's
/// ExplorationModel).
///
/// With ExplorationBonus::kUnknown a state-action whose prediction is not `known` is a
/// terminal step with reward `unknown_value` (for the forest that is only before every forest
/// has data: its trees predict everywhere once they have any). With kVarianceNovelty the reward
/// of (s, a) gains `v * (1 - confidence(s, a)) + n * novelty(s, a)`: the confidence is the
/// inner model's (the forest's agreement of its trees, RandomForest::confidence()), and the
/// novelty is the L1 distance from s, each feature divided by its range, to the nearest state
/// in which `a` was taken (0 for a state-action already taken; at most the number of features,
/// its value before `a` was ever taken). Only the bonuses with a positive weight are computed.
///
/// The inner model still learns everything; the exploration state is the set of visited
/// state-actions (kept only when n > 0), shared between copies and copied on the update that
/// adds to it. An update that adds a state-action counts as a change of the model everywhere
/// (the novelty of every state may have dropped), as the reference's does.
///
/// @par Thread safety
/// As M's: const members may run concurrently, update() and load() need exclusive access.
template <Model M>
class Exploration {
 public:
  /// @brief Wraps `inner` for a task with `num_actions` actions and states within `bounds`.
  /// @throws std::invalid_argument naming the value and the limit on a bad setting.
  Exploration(M inner, ExplorationConfig cfg, FeatureBounds bounds, int num_actions)
      : inner_(std::move(inner)),
        cfg_(cfg),
        bounds_(std::move(bounds)),
        num_actions_(num_actions),
        visited_(std::make_shared<const Visited>(static_cast<std::size_t>(num_actions))) {
    constexpr const char* kWhere = "Exploration";
    detail::check_limit(cfg_.variance_bonus, limits::kExplorationBonus, "variance_bonus", kWhere);
    detail::check_limit(cfg_.novelty_bonus, limits::kExplorationBonus, "novelty_bonus", kWhere);
    detail::check_finite(cfg_.unknown_value, "unknown_value", kWhere);
    if (num_actions_ < 1) {
      throw std::invalid_argument("Exploration: num_actions is " + std::to_string(num_actions_) +
                                  ", expected at least 1");
    }
    if (bounds_.min.size() != bounds_.max.size() || bounds_.min.size() < 1) {
      throw std::invalid_argument("Exploration: bounds have " + std::to_string(bounds_.min.size()) +
                                  "/" + std::to_string(bounds_.max.size()) + " features");
    }
    for (State::Index i = 0; i < bounds_.min.size(); ++i) {
      if (!(bounds_.max[i] > bounds_.min[i])) {
        throw std::invalid_argument("Exploration: feature " + std::to_string(i) +
                                    " has max <= min");
      }
    }
  }

  /// @brief The inner model's update; records the state-actions (when n > 0).
  /// @return true if the inner model changed or a state-action was taken for the first time.
  bool update(std::span<const Experience> batch) {
    const bool changed = inner_.update(batch);
    bool added = false;
    if (tracks_visits() && std::any_of(batch.begin(), batch.end(), [&](const Experience& e) {
          return !visited_->contains(e.state, e.action);
        })) {
      auto next = std::make_shared<Visited>(*visited_);  // copy only when something is new
      for (const Experience& e : batch) {
        added = next->add(e.state, e.action) || added;
      }
      visited_ = std::move(next);
    }
    if (changed || added) {
      ++version_;
      // A new visit changes everywhere (the novelty of every state may have dropped), as does a
      // model that does not report where it changed.
      if constexpr (ReportsChanges<M>) {
        changes_ = added ? ChangeSet{} : inner_.last_changes();
      } else {
        changes_ = ChangeSet{};
      }
    }
    return changed || added;
  }

  /// @brief The inner prediction with the exploration reward.
  [[nodiscard]] Prediction predict(const State& s, Action a) const {
    Prediction p = inner_.predict(s, a);
    if (cfg_.bonus == ExplorationBonus::kUnknown) {
      if (!p.known) {
        p.reward = cfg_.unknown_value;
        p.termination = 1.0;
      }
      return p;
    }
    double b = 0.0;
    if (cfg_.variance_bonus > 0.0) {
      b += cfg_.variance_bonus * (1.0 - p.confidence);
    }
    if (cfg_.novelty_bonus > 0.0) {
      b += cfg_.novelty_bonus * novelty(s, a);
    }
    p.reward += b;
    return p;
  }

  /// @brief The inner sample with the exploration reward (the inner model draws as it would).
  [[nodiscard]] Outcome sample(const State& s, Action a, Rng& rng) const {
    Outcome o = inner_.sample(s, a, rng);
    if (cfg_.bonus == ExplorationBonus::kUnknown) {
      if (!known(s, a)) {
        o.reward = cfg_.unknown_value;
        o.terminal = true;
      }
      return o;
    }
    o.reward += bonus(s, a);
    return o;
  }

  /// @brief The kVarianceNovelty bonus of (s, a): v (1 - confidence) + n novelty (0 for
  /// kUnknown).
  [[nodiscard]] double bonus(const State& s, Action a) const {
    if (cfg_.bonus != ExplorationBonus::kVarianceNovelty) {
      return 0.0;
    }
    double b = 0.0;
    if (cfg_.variance_bonus > 0.0) {
      b += cfg_.variance_bonus * (1.0 - confidence(s, a));
    }
    if (cfg_.novelty_bonus > 0.0) {
      b += cfg_.novelty_bonus * novelty(s, a);
    }
    return b;
  }

  /// @brief The inner model's confidence at (s, a) (its `confidence()` when it has one, else its
  /// prediction's).
  [[nodiscard]] double confidence(const State& s, Action a) const {
    if constexpr (requires(const M& m) {
                    { m.confidence(s, a) } -> std::convertible_to<double>;
                  }) {
      return inner_.confidence(s, a);
    } else {
      return inner_.predict(s, a).confidence;
    }
  }

  /// @brief Whether the inner model knows (s, a) (its `known()` when it has one, else its
  /// prediction's).
  [[nodiscard]] bool known(const State& s, Action a) const {
    if constexpr (requires(const M& m) {
                    { m.known(s, a) } -> std::convertible_to<bool>;
                  }) {
      return inner_.known(s, a);
    } else {
      return inner_.predict(s, a).known;
    }
  }

  /// @brief The L1 distance, each feature divided by its range, from s to the nearest state in
  /// which `a` was taken, at most the number of features (0 if (s, a) was taken; the number of
  /// features if `a` never was). Always the number of features when n is 0 (nothing recorded).
  /// @throws std::out_of_range on a bad action, std::invalid_argument on a state of the wrong
  /// size.
  [[nodiscard]] double novelty(const State& s, Action a) const {
    detail::check_action(a, num_actions_, "Exploration::novelty");
    const auto nf = static_cast<std::size_t>(bounds_.min.size());
    if (static_cast<std::size_t>(s.size()) != nf) {
      throw std::invalid_argument("Exploration::novelty: the state has " +
                                  std::to_string(s.size()) + " features, expected " +
                                  std::to_string(nf));
    }
    const std::vector<double>& rows = visited_->rows[static_cast<std::size_t>(a)];
    auto best = static_cast<double>(nf);
    for (std::size_t r = 0; r + nf <= rows.size(); r += nf) {
      double d = 0.0;
      for (std::size_t j = 0; j < nf && d < best; ++j) {
        const auto i = static_cast<State::Index>(j);
        d += std::abs(s[i] - rows[r + j]) / (bounds_.max[i] - bounds_.min[i]);
      }
      best = std::min(best, d);
    }
    return best;
  }

  /// @brief The number of distinct state-actions recorded (0 when n is 0).
  [[nodiscard]] std::size_t visited() const {
    std::size_t n = 0;
    const auto nf = static_cast<std::size_t>(bounds_.min.size());
    for (const auto& r : visited_->rows) {
      n += r.size() / nf;
    }
    return n;
  }

  /// @brief The inner model's stats and explore_visited (distinct state-actions recorded).
  [[nodiscard]] Stats stats() const {
    Stats st = inner_.stats();
    st["explore_visited"] = static_cast<double>(visited());
    return st;
  }

  /// @brief Counts the inner model's changes and the updates that recorded a new state-action.
  [[nodiscard]] std::uint64_t version() const { return version_; }

  /// @brief Where the latest changing update changed predictions: the inner model's changes, or
  /// everywhere when a state-action was recorded.
  [[nodiscard]] const ChangeSet& last_changes() const { return changes_; }

  /// @brief The inner model's state size (when it declares one).
  [[nodiscard]] int num_features() const requires requires(const M& m) { m.num_features(); }

  { return static_cast<int>(inner_.num_features()); }

  /// @brief The action count.
  [[nodiscard]] int num_actions() const { return num_actions_; }

  /// @brief The name of this model type in checkpoints.
  static constexpr std::string_view kCheckpointType = "Exploration";

  /// @brief Writes the settings (checked on load), the version, the visited state-actions and
  /// the inner model (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    SettingsCoder settings_out("Exploration", w);
    settings(settings_out);
    w.u64(version_);
    write_changes(w, changes_);
    for (const auto& r : visited_->rows) {
      w.size(r.size());
      w.f64s(r);
    }
    inner_.save(w);
  }

  /// @brief Replaces the learned state with what save() wrote (all or nothing).
  /// @throws CheckpointError naming both values on a mismatch, or the value and the limit on
  /// corruption; then this model is unchanged.
  void load(BinaryReader& r) {
    SettingsCoder settings_in("Exploration", r);
    settings(settings_in);
    const std::uint64_t version = r.u64("Exploration version");
    ChangeSet changes = read_changes(r, static_cast<int>(bounds_.min.size()), kMaxChangeRegions);
    auto visited = std::make_shared<Visited>(static_cast<std::size_t>(num_actions_));
    const auto nf = static_cast<std::size_t>(bounds_.min.size());
    for (auto& rows : visited->rows) {
      const std::size_t n = r.count("Exploration visited values", kMaxVisitedValues, 8);
      if (n % nf != 0) {
        r.fail("Exploration visited values are " + std::to_string(n) +
               ", expected a multiple of the " + std::to_string(nf) + " features");
      }
      r.f64s("Exploration visited values", n, rows);
      for (const double v : rows) {
        if (!std::isfinite(v)) {
          r.fail("Exploration visited values hold a non-finite value");
        }
      }
    }
    M inner = inner_;
    inner.load(r);
    inner_ = std::move(inner);
    version_ = version;
    changes_ = std::move(changes);
    visited_ = std::move(visited);
  }

  /// @brief The settings.
  [[nodiscard]] const ExplorationConfig& config() const { return cfg_; }

  /// @brief The wrapped model.
  [[nodiscard]] const M& inner() const { return inner_; }

 private:
  static constexpr std::size_t kMaxChangeRegions = 1U << 20;
  static constexpr std::uint64_t kMaxVisitedValues = std::uint64_t{1} << 36;

  // The states each action was taken in, each distinct state once, flat (num_features values a
  // state), in the order first taken.
  struct Visited {
    explicit Visited(std::size_t actions) : rows(actions) {}

    std::vector<std::vector<double>> rows;

    // Whether (s, a) is recorded.
    [[nodiscard]] bool contains(const State& s, Action a) const {
      const std::vector<double>& r = rows.at(static_cast<std::size_t>(a));
      const auto nf = static_cast<std::size_t>(s.size());
      for (std::size_t i = 0; i + nf <= r.size(); i += nf) {
        bool same = true;
        for (std::size_t j = 0; j < nf && same; ++j) {
          same = r[i + j] == s[static_cast<State::Index>(j)];
        }
        if (same) {
          return true;
        }
      }
      return false;
    }

    // Records (s, a); true if it was new.
    bool add(const State& s, Action a) {
      if (contains(s, a)) {
        return false;
      }
      std::vector<double>& r = rows.at(static_cast<std::size_t>(a));
      const auto nf = static_cast<std::size_t>(s.size());
      for (std::size_t j = 0; j < nf; ++j) {
        r.push_back(s[static_cast<State::Index>(j)]);
      }
      return true;
    }
  };

  [[nodiscard]] bool tracks_visits() const {
    return cfg_.bonus == ExplorationBonus::kVarianceNovelty && cfg_.novelty_bonus > 0.0;
  }

  void settings(SettingsCoder& s) const {
    s.i64("bonus", static_cast<std::int64_t>(cfg_.bonus));
    s.f64("variance_bonus", cfg_.variance_bonus);
    s.f64("novelty_bonus", cfg_.novelty_bonus);
    s.f64("unknown_value", cfg_.unknown_value);
    s.i64("num_actions", num_actions_);
    for (State::Index i = 0; i < bounds_.min.size(); ++i) {
      s.f64("bounds.min", bounds_.min[i]);
      s.f64("bounds.max", bounds_.max[i]);
    }
  }

  M inner_;
  ExplorationConfig cfg_;
  FeatureBounds bounds_;
  int num_actions_;
  // Immutable once shared: update() replaces the pointer (exclusive access), copies share it.
  std::shared_ptr<const Visited> visited_;
  std::uint64_t version_ = 0;
  ChangeSet changes_;
};

}  // namespace rtmba
