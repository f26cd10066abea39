// SPDX-License-Identifier: MIT
#pragma once
// A tiny deterministic test environment: a corridor of cells 0..length-1 (one feature, the
// cell's integer position), start at 0, actions 0 = left and 1 = right, reward -1 per step and
// 0 on the step that reaches the last cell, which is terminal. One seed experience: the goal
// transition from length - 2. Used by the agent, planner and runner tests while (and besides)
// the real environments.

#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba::test {

class ChainEnv {
 public:
  explicit ChainEnv(int length = 5, int max_steps = 50) : length_(length), max_steps_(max_steps) {}

  [[nodiscard]] State sensation() const { return at(pos_); }

  double apply(Action a) {
    detail::check_action(a, 2, "ChainEnv::apply");
    pos_ = a == 1 ? pos_ + 1 : (pos_ > 0 ? pos_ - 1 : 0);
    return terminal() ? 0.0 : -1.0;
  }

  [[nodiscard]] bool terminal() const { return pos_ == length_ - 1; }

  void reset() {
    pos_ = 0;
    ++resets_;
  }

  [[nodiscard]] int num_actions() const { return 2; }

  [[nodiscard]] FeatureBounds bounds() const { return {at(0), at(length_ - 1)}; }

  [[nodiscard]] RewardRange reward_range() const { return {-1.0, 0.0}; }

  [[nodiscard]] int max_steps() const { return max_steps_; }

  std::vector<Experience> seed_experiences() {
    reset();
    return {Experience{at(length_ - 2), 1, 0.0, at(length_ - 1), true}};
  }

  /// One cell per position: bins centred on the integers 0..length-1.
  [[nodiscard]] StateSpace state_space() const {
    return StateSpace({Axis{-0.5, length_ - 0.5, length_}});
  }

  [[nodiscard]] static State at(int pos) {
    State s(1);
    s[0] = pos;
    return s;
  }

  [[nodiscard]] int resets() const { return resets_; }

 private:
  int length_;
  int max_steps_;
  int pos_ = 0;
  int resets_ = 0;
};

static_assert(Environment<ChainEnv>);

}  // namespace rtmba::test
