// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief KnownReward: any model whose predicted rewards are replaced by the task's own reward
/// function, for tasks whose reward the designer knows (the car's -10 |v - v*|;
/// docs/models.md#known-reward).

#include <functional>
#include <span>
#include <stdexcept>
#include <string_view>
#include <utility>

#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/random.hpp>

namespace rtmba {

/// @brief The reward of action `a` in state `s`, as the task defines it.
using RewardFunction = std::function<double(const State& s, Action a)>;

/// @brief An upper bound on the discounted return (discount the second argument) from a state
/// under any policy: a pure function, safe to call concurrently, that does not throw for states
/// of the task's size and discounts in [0, 1).
using ReturnBound = std::function<double(const State& s, double gamma)>;

/// @brief A model `M` that learns everything but the reward: predict() and sample() return the
/// inner model's outcomes with the reward `reward(s, a)` of the task instead of the learned one.
/// The inner model still learns the reward from its experiences (so its stats and its confidence
/// are the same); only what planners see changes. An empty function passes the learned reward
/// through unchanged.
///
/// @par Thread safety
/// As M's; the reward function is called from const methods and must be safe to call
/// concurrently (a pure function of its arguments is).
template <Model M>
class KnownReward {
 public:
  /// @brief Wraps `inner`; `reward` empty = the learned reward.
  explicit KnownReward(M inner, RewardFunction reward = {})
      : inner_(std::move(inner)), reward_(std::move(reward)) {}

  /// @brief The inner model's update.
  bool update(std::span<const Experience> batch) { return inner_.update(batch); }

  /// @brief The inner model's prediction with the task's reward.
  [[nodiscard]] Prediction predict(const State& s, Action a) const {
    Prediction p = inner_.predict(s, a);
    if (reward_) {
      p.reward = reward_(s, a);
    }
    return p;
  }

  /// @brief The inner model's sample with the task's reward.
  [[nodiscard]] Outcome sample(const State& s, Action a, Rng& rng) const {
    Outcome o = inner_.sample(s, a, rng);
    if (reward_) {
      o.reward = reward_(s, a);
    }
    return o;
  }

  /// @brief The inner model's confidence at (s, a) (when it computes one on its own).
  [[nodiscard]] double confidence(const State& s, Action a) const requires requires(const M& m) {
    m.confidence(s, a);
  }

  { return inner_.confidence(s, a); }

  /// @brief Whether the inner model knows (s, a) (when it says so on its own).
  [[nodiscard]] bool known(const State& s, Action a) const requires requires(const M& m) {
    m.known(s, a);
  }

  { return inner_.known(s, a); }

  /// @brief The inner model's stats.
  [[nodiscard]] Stats stats() const { return inner_.stats(); }

  /// @brief The inner model's update count (when it reports changes).
  [[nodiscard]] auto version() const requires ReportsChanges<M> { return inner_.version(); }

  /// @brief Where the inner model's last update changed predictions (when it reports changes).
  [[nodiscard]] decltype(auto) last_changes() const requires ReportsChanges<M> {
    return inner_.last_changes();
  }

  /// @brief The inner model's state size (when it declares one).
  [[nodiscard]] int num_features() const requires requires(const M& m) { m.num_features(); }

  { return static_cast<int>(inner_.num_features()); }

  /// @brief The inner model's action count (when it declares one).
  [[nodiscard]] int num_actions() const requires requires(const M& m) { m.num_actions(); }

  { return static_cast<int>(inner_.num_actions()); }

  /// @brief The inner model's checkpoint type: the reward function is the task's, not learned
  /// state, so a checkpoint of the inner model loads with or without it (docs/checkpoints.md).
  static constexpr std::string_view kCheckpointType = M::kCheckpointType;

  /// @brief Writes the inner model (its save()).
  void save(BinaryWriter& w) const { inner_.save(w); }

  /// @brief Replaces the inner model's learned state (its load(): all or nothing).
  void load(BinaryReader& r) { inner_.load(r); }

  /// @brief Whether the task's reward replaces the learned one.
  [[nodiscard]] bool knows_reward() const { return static_cast<bool>(reward_); }

  /// @brief The wrapped model.
  [[nodiscard]] const M& inner() const { return inner_; }

 private:
  M inner_;
  RewardFunction reward_;
};

}  // namespace rtmba
