// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief InputCheck: the checks both agents run on the states, rewards and seed experiences
/// they are given - size and finiteness always, the declared bounds and reward range when the
/// config gives them - and the counts of inputs outside those.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include <rtmba/types.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba::detail {

/// @brief Inputs of one call found outside the bounds (counted by InputCheck::commit()).
struct Outside {
  std::uint64_t states = 0;   ///< states with a feature outside its bounds
  std::uint64_t rewards = 0;  ///< rewards outside the reward range
};

/// @brief Checks an agent's inputs. A check throws std::invalid_argument (naming the value and
/// the limit) on a state of the wrong size, a non-finite feature or reward, and - with
/// `strict` - a feature outside its bounds or a reward outside the range; otherwise it only
/// notes such inputs in an Outside, which the caller commits once the whole call is accepted
/// (so a refused call changes no count).
///
/// @par Thread safety
/// The checks are const and may run on any thread; commit() on one thread at a time; the
/// counts may be read from any thread.
class InputCheck {
 public:
  /// @throws std::invalid_argument if the bounds do not have `features` features, a bound is
  /// not finite or a minimum exceeds its maximum.
  InputCheck(int features,
             std::optional<FeatureBounds> bounds,
             std::optional<RewardRange> reward_range,
             bool strict,
             std::string_view who)
      : features_(features), bounds_(std::move(bounds)), rewards_(reward_range), strict_(strict) {
    const std::string name(who);
    if (bounds_) {
      for (const State* side : {&bounds_->min, &bounds_->max}) {
        if (side->size() != features) {
          throw std::invalid_argument(name + ": config.bounds has " + std::to_string(side->size()) +
                                      " features, expected " + std::to_string(features));
        }
      }
      for (int i = 0; i < features; ++i) {
        check_finite(bounds_->min[i], "config.bounds.min[" + std::to_string(i) + "]", name);
        check_finite(bounds_->max[i], "config.bounds.max[" + std::to_string(i) + "]", name);
        if (bounds_->min[i] > bounds_->max[i]) {
          std::ostringstream os;
          os << name << ": config.bounds of feature " << i << " are [" << bounds_->min[i] << ", "
             << bounds_->max[i] << "], expected min <= max";
          throw std::invalid_argument(os.str());
        }
      }
    }
    if (rewards_) {
      check_finite(rewards_->min, "config.reward_range.min", name);
      check_finite(rewards_->max, "config.reward_range.max", name);
      if (rewards_->min > rewards_->max) {
        std::ostringstream os;
        os << name << ": config.reward_range is [" << rewards_->min << ", " << rewards_->max
           << "], expected min <= max";
        throw std::invalid_argument(os.str());
      }
    }
  }

  InputCheck(const InputCheck& other)
      : features_(other.features_),
        bounds_(other.bounds_),
        rewards_(other.rewards_),
        strict_(other.strict_),
        states_out_(other.states_out_.load()),
        rewards_out_(other.rewards_out_.load()) {}

  InputCheck(InputCheck&& other) noexcept
      : features_(other.features_),
        bounds_(std::move(other.bounds_)),
        rewards_(other.rewards_),
        strict_(other.strict_),
        states_out_(other.states_out_.load()),
        rewards_out_(other.rewards_out_.load()) {}

  InputCheck& operator=(InputCheck other) noexcept {
    features_ = other.features_;
    bounds_ = std::move(other.bounds_);
    rewards_ = other.rewards_;
    strict_ = other.strict_;
    states_out_.store(other.states_out_.load());
    rewards_out_.store(other.rewards_out_.load());
    return *this;
  }

  ~InputCheck() = default;

  /// @brief Checks a state given to `where` (the caller's name, first in a message:
  /// "ThreadedRTMBA::next_action"). Allocates nothing unless it throws.
  void state(const State& s, std::string_view where, Outside& out) const {
    check_state(s, features_, where);
    if (!bounds_) {
      return;
    }
    for (int i = 0; i < features_; ++i) {
      if (s[i] < bounds_->min[i] || s[i] > bounds_->max[i]) {
        if (strict_) {
          std::ostringstream os;
          os << where << ": state feature " << i << " is " << s[i] << ", outside its bounds ["
             << bounds_->min[i] << ", " << bounds_->max[i] << "]";
          throw std::invalid_argument(os.str());
        }
        ++out.states;
        return;
      }
    }
  }

  /// @brief Checks a reward given to `where`.
  void reward(double r, std::string_view where, Outside& out) const {
    check_finite(r, "reward", where);
    if (!rewards_ || (r >= rewards_->min && r <= rewards_->max)) {
      return;
    }
    if (strict_) {
      std::ostringstream os;
      os << where << ": reward is " << r << ", outside the reward range [" << rewards_->min << ", "
         << rewards_->max << "]";
      throw std::invalid_argument(os.str());
    }
    ++out.rewards;
  }

  /// @brief Checks a seed experience: both states (the next state of a terminal one may be
  /// empty), the action (std::out_of_range outside [0, num_actions)) and the reward.
  void experience(const Experience& e,
                  int num_actions,
                  std::string_view where,
                  Outside& out) const {
    check_experience(e, features_, num_actions, where);
    state(e.state, where, out);
    if (!e.terminal || e.next.size() != 0) {
      state(e.next, where, out);
    }
    reward(e.reward, where, out);
  }

  /// @brief Counts the inputs of an accepted call.
  void commit(const Outside& out) {
    if (out.states != 0) {
      states_out_.fetch_add(out.states, std::memory_order_relaxed);
    }
    if (out.rewards != 0) {
      rewards_out_.fetch_add(out.rewards, std::memory_order_relaxed);
    }
  }

  /// @brief Accepted states with a feature outside the bounds.
  [[nodiscard]] std::uint64_t states_out_of_bounds() const { return states_out_.load(); }

  /// @brief Accepted rewards outside the reward range.
  [[nodiscard]] std::uint64_t rewards_out_of_range() const { return rewards_out_.load(); }

  // Checkpoints: the two counters (the bounds are configuration).
  [[nodiscard]] std::pair<std::uint64_t, std::uint64_t> counts() const {
    return {states_out_.load(), rewards_out_.load()};
  }

  void restore_counts(std::uint64_t states, std::uint64_t rewards) {
    states_out_.store(states);
    rewards_out_.store(rewards);
  }

  /// @brief Adds states_out_of_bounds and rewards_out_of_range to `stats`.
  void add_stats(Stats& stats) const {
    stats["states_out_of_bounds"] = static_cast<double>(states_out_of_bounds());
    stats["rewards_out_of_range"] = static_cast<double>(rewards_out_of_range());
  }

 private:
  int features_;
  std::optional<FeatureBounds> bounds_;
  std::optional<RewardRange> rewards_;
  bool strict_;
  std::atomic<std::uint64_t> states_out_{0};   // atomic: written by the caller, read by any
  std::atomic<std::uint64_t> rewards_out_{0};  // atomic: written by the caller, read by any
};

}  // namespace rtmba::detail
