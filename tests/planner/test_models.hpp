// SPDX-License-Identifier: MIT
#pragma once

// Tiny exact models for the planner tests, with Q values computable by hand.

#include <cmath>
#include <cstdint>
#include <span>

#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>

#include "support/support.hpp"

using rtmba::test::st;

namespace rtmba::test {

/// A 3-cell chain over [0, 3) (cells 0, 1, 2 of width 1). Action 0 ("right") moves one cell right
/// with probability `success` (else stays); in cell 2 it ends the episode with reward
/// `goal_reward` with probability `success`. Action 1 ("stay") stays with reward 0.
struct ChainModel {
  double success = 1.0;
  double goal_reward = 1.0;

  static constexpr int kActions = 2;

  static StateSpace space() { return StateSpace({Axis{0.0, 3.0, 3}}); }

  static RewardRange rewards() { return {0.0, 1.0}; }

  bool update(std::span<const Experience> /*batch*/) { return false; }

  Prediction predict(const State& s, Action a) const {
    Prediction p;
    p.known = true;
    p.confidence = 1.0;
    const double cell = std::floor(s[0]);
    if (a == 0 && cell >= 2.0) {
      p.termination = success;
      p.reward = success * goal_reward;
      p.outcomes.push_back({s, 1.0});
    } else if (a == 0) {
      p.outcomes.push_back({st(s[0] + 1.0), success});
      if (success < 1.0) {
        p.outcomes.push_back({s, 1.0 - success});
      }
    } else {
      p.outcomes.push_back({s, 1.0});
    }
    return p;
  }

  Outcome sample(const State& s, Action a, Rng& rng) const {
    const double cell = std::floor(s[0]);
    if (a == 0 && bernoulli(rng, success)) {
      if (cell >= 2.0) {
        return {s, goal_reward, true};
      }
      return {st(s[0] + 1.0), 0.0, false};
    }
    return {s, 0.0, false};
  }

  Stats stats() const { return {}; }
};

static_assert(Model<ChainModel>);

/// Hand-computed optimal values of ChainModel for discount `g`: v[c] = max_a Q(c, a), and
/// Q(c, stay) = g * v[c].
struct ChainValues {
  double v[3];

  ChainValues(double g, double p, double goal = 1.0) {
    // v2 = p*goal + g*(1-p)*v2;  v1 = g*(p*v2 + (1-p)*v1);  v0 likewise.
    v[2] = p * goal / (1.0 - g * (1.0 - p));
    v[1] = g * p * v[2] / (1.0 - g * (1.0 - p));
    v[0] = g * p * v[1] / (1.0 - g * (1.0 - p));
  }

  double right(int c) const { return v[c]; }

  double stay(double g, int c) const { return g * v[c]; }
};

/// One state over [0, 1), two arms, each ends the episode: arm 0 pays 1 with probability `p0`
/// (else 0), arm 1 pays `r1`.
struct TwoArmModel {
  double p0 = 1.0;
  double r1 = 0.5;

  static constexpr int kActions = 2;

  static StateSpace space() { return StateSpace({Axis{0.0, 1.0, 1}}); }

  static RewardRange rewards() { return {0.0, 1.0}; }

  bool update(std::span<const Experience> /*batch*/) { return false; }

  Prediction predict(const State& s, Action a) const {
    Prediction p;
    p.known = true;
    p.termination = 1.0;
    p.reward = a == 0 ? p0 : r1;
    p.outcomes.push_back({s, 1.0});
    return p;
  }

  Outcome sample(const State& s, Action a, Rng& rng) const {
    if (a == 0) {
      return {s, bernoulli(rng, p0) ? 1.0 : 0.0, true};
    }
    return {s, r1, true};
  }

  Stats stats() const { return {}; }
};

static_assert(Model<TwoArmModel>);

/// One action over [0, 3) (cells of width 1): a state at or beyond 2.5 ends the episode with
/// reward 1; otherwise the state moves `step` right with reward 0.5. update() reports a change
/// when `learns` is set (so a threaded agent hands its planners the model).
struct StepModel {
  double step = 0.5;
  bool learns = false;

  static constexpr int kActions = 1;

  static StateSpace space() { return StateSpace({Axis{0.0, 3.0, 3}}); }

  static RewardRange rewards() { return {0.0, 1.0}; }

  bool update(std::span<const Experience> /*batch*/) { return learns; }

  Prediction predict(const State& s, Action /*a*/) const {
    Prediction p;
    if (s[0] >= 2.5) {
      p.termination = 1.0;
      p.reward = 1.0;
    } else {
      p.reward = 0.5;
      p.outcomes.push_back({st(s[0] + step), 1.0});
    }
    return p;
  }

  Outcome sample(const State& s, Action /*a*/, Rng& /*rng*/) const {
    if (s[0] >= 2.5) {
      return {s, 1.0, true};
    }
    return {st(s[0] + step), 0.5, false};
  }

  static Stats stats() { return {}; }
};

static_assert(Model<StepModel>);

}  // namespace rtmba::test
