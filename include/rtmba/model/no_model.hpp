// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief NoModel: the model of the model-free learners, which learns nothing.

#include <span>
#include <string_view>

#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/random.hpp>

namespace rtmba {

/// @brief A model that learns nothing and knows nothing: the partner of the model-free planner
/// QLearning inside an agent.
///
/// rtmba composes every algorithm of the paper (Hester, Quinlan & Stone, ICRA 2012) from a
/// Model and a Planner (docs/architecture.md#composition). Q-learning (Watkins 1989) learns only
/// from the real steps the agent shows it through `observe()`, so its model is this empty one:
/// `update()` ignores its batch and returns false (predictions never change), `predict()` returns
/// an unknown, empty prediction and `sample()` a self-loop with reward 0 that does not terminate.
///
/// Unlike the other models it knows neither the number of state features nor the number of
/// actions, so it has no `num_features()` or `num_actions()`: code that derives these sizes from
/// a model tests for the members with a requires-expression
/// (`requires(const M& m) { m.num_features(); }`) and takes them from elsewhere (the planner or
/// the agent's config) when they are absent.
///
/// @par Thread safety
/// Thread-compatible (it has no state at all).
///
/// @code
/// SequentialAgent<NoModel, QLearning> agent(cfg, NoModel{}, QLearning(space, 3));
/// @endcode
class NoModel {
 public:
  /// @brief Ignores the batch; returns false because nothing can change.
  bool update(std::span<const Experience> /*batch*/) { return false; }

  /// @brief An empty prediction with `known == false`.
  [[nodiscard]] Prediction predict(const State& /*s*/, Action /*a*/) const { return {}; }

  /// @brief A self-loop: next = s, reward 0, not terminal. Draws nothing from `rng`.
  [[nodiscard]] Outcome sample(const State& s, Action /*a*/, Rng& /*rng*/) const {
    return Outcome{s, 0.0, false};
  }

  /// @brief No counters.
  [[nodiscard]] Stats stats() const { return {}; }

  /// @brief The name of this model type in checkpoints.
  static constexpr std::string_view kCheckpointType = "NoModel";

  /// @brief Writes nothing: NoModel has no state.
  void save(BinaryWriter& /*w*/) const {}

  /// @brief Reads nothing.
  void load(BinaryReader& /*r*/) {}
};

static_assert(Model<NoModel>, "NoModel must satisfy the Model concept");

}  // namespace rtmba
