// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Vocabulary types shared by every component: states, actions, experiences, predictions,
/// planning budgets and statistics.

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace rtmba {

/// @brief The largest number of state features a State can hold without touching the heap.
inline constexpr int kMaxFeatures = 8;

/// @brief A state: a small column vector of real-valued features with inline storage.
///
/// The size is dynamic (2 for Mountain Car, 4 for the car) but bounded by kMaxFeatures, so the
/// coefficients live inside the object: copying or creating a State never allocates.
using State = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxFeatures, 1>;

/// @brief An action: an integer in [0, num_actions).
using Action = int;

/// @brief One real transition <s, a, r, s', terminal>.
///
/// For a terminal transition `next` holds whatever the environment reports (the reference stores
/// the previous state there); feature learners never learn from terminal transitions.
struct Experience {
  State state;
  Action action = 0;
  double reward = 0.0;
  State next;
  bool terminal = false;
};

/// @brief One possible non-terminal successor and its probability.
struct Transition {
  State next;
  double probability = 0.0;
};

/// @brief What a model predicts for one (state, action).
///
/// `outcomes` is the distribution over next states *given that the step does not terminate*; its
/// probabilities sum to 1 (or it is empty when the model knows nothing). `termination` is the
/// probability that the step terminates, `reward` the expected reward, `confidence` in [0, 1] how
/// much the model's parts agree, and `known` false where the model has no data for the input.
struct Prediction {
  std::vector<Transition> outcomes;
  double reward = 0.0;
  double termination = 0.0;
  double confidence = 0.0;
  bool known = false;
};

/// @brief One sampled step of a model: a next state, a reward and whether the step terminated.
struct Outcome {
  State next;
  double reward = 0.0;
  bool terminal = false;
};

/// @brief Per-feature bounds of an environment's state space.
struct FeatureBounds {
  State min;
  State max;

  /// @brief The number of features.
  [[nodiscard]] int num_features() const { return static_cast<int>(min.size()); }
};

/// @brief The smallest and largest one-step reward of an environment.
struct RewardRange {
  double min = 0.0;
  double max = 0.0;

  /// @brief max - min.
  [[nodiscard]] double span() const { return max - min; }
};

/// @brief How much work a planner's `plan()` may do.
///
/// Either limit, or both, may be set; planning stops at the first one reached. `iterations` counts
/// the planner's own unit (UCT: rollouts, value iteration: sweeps, Dyna: backups). A planner that
/// can converge (value iteration) also stops when converged. An iteration budget with no time
/// limit makes a run reproducible bit for bit.
struct Budget {
  std::optional<std::chrono::nanoseconds> time;
  std::optional<std::int64_t> iterations;

  /// @brief A budget of `n` iterations and no time limit.
  static Budget iterations_only(std::int64_t n) { return Budget{std::nullopt, n}; }

  /// @brief A budget of `seconds` of wall time and no iteration limit.
  static Budget seconds(double s) {
    return Budget{
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(s)),
        std::nullopt};
  }
};

/// @brief What one call of `plan()` did.
struct PlanReport {
  std::int64_t iterations = 0;
  bool converged = false;
};

/// @brief Named counters a component reports (planner work, model size, latencies...).
///
/// Ordered by name so that JSON output is stable.
using Stats = std::map<std::string, double, std::less<>>;

/// @brief An axis-aligned box of states, both ends inclusive.
struct Region {
  State lo;
  State hi;
};

/// @brief Where the inputs are whose predictions the last `update()` of a model may have changed.
///
/// `all` means "anywhere" (the safe answer); otherwise only predictions for states inside one of
/// the `regions` (for any action) can differ from before the update.
struct ChangeSet {
  bool all = true;
  std::vector<Region> regions;
};

}  // namespace rtmba
