// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief ThreadedConfig and ThreadedHealth: the settings of a ThreadedRTMBA
/// (agent/threaded_rtmba.hpp) and its report of what went wrong in the background.

#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include <rtmba/defaults.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/thread_priority.hpp>

namespace rtmba {

/// @brief Consecutive failed updates of one batch after which it is dropped (see ThreadedRTMBA).
inline constexpr int kDefaultMaxUpdateAttempts = 3;
/// @brief How long stop() waits for the background threads to finish before it leaves the
/// stragglers (a model update in flight, a thread the OS has not yet scheduled) to finish alone.
inline constexpr std::chrono::milliseconds kStopWait{20};
/// @brief The default experiment seed of a ThreadedRTMBA.
inline constexpr std::uint64_t kDefaultThreadedSeed = kDefaultExperimentSeed;

/// @brief Configuration of a ThreadedRTMBA.
struct ThreadedConfig {
  int num_features = 0;  ///< state size, in [1, kMaxFeatures]; 0: the model's or planner's
  int num_actions = 0;   ///< actions are in [0, num_actions); 0: the model's or planner's
  std::uint64_t seed = kDefaultThreadedSeed;     ///< action thread: stream 0; planner i: 1 + i
  int planner_threads = kDefaultPlannerThreads;  ///< in [1, kMaxPlannerThreads]
  bool lower_priority = true;                    ///< lower background threads' OS priority
  int background_nice = kBackgroundNice;         ///< their nice value, in [0, 19]
  BackgroundPolicy background_policy = BackgroundPolicy::kBatch;  ///< their scheduling class
  int max_update_attempts = kDefaultMaxUpdateAttempts;            ///< at least 1
  /// Called on a background thread, outside every lock, with each background error's message.
  /// It must not call start(), stop() or destroy the agent; exceptions it throws are ignored.
  std::function<void(const std::string&)> on_error;
  std::optional<FeatureBounds> bounds;      ///< if set, states outside are counted (or refused)
  std::optional<RewardRange> reward_range;  ///< if set, rewards outside are counted (or refused)
  bool strict_bounds = false;               ///< refuse (std::invalid_argument) instead of counting
  /// Epsilon-greedy (`--explore epsilongreedy`): after the planner's action, with this
  /// probability the action thread takes a uniformly random action instead (the reference's
  /// ModelBasedAgent); 0 (the default) draws nothing. In limits::kProbability.
  double epsilon = 0.0;
  /// Plan from where the action taken leads (`--plan-ahead`): the planning threads' rollouts
  /// start at the state act() was given with the action it returned, and back up from the
  /// model's next state on, so the values the next act() reads are those of the states the model
  /// expects there, not of the state before (docs/models.md#many-features). Needs a planner with
  /// plan_step_after() (UCT; the agent's constructor refuses it with any other); false (the
  /// default) plans from the state, as the paper.
  bool plan_ahead = false;
};

/// @brief What went wrong in the background, if anything (ThreadedRTMBA::health()).
struct ThreadedHealth {
  bool running = false;
  std::uint64_t background_errors = 0;    ///< exceptions from update, plan_step or observe
  std::uint64_t experiences_dropped = 0;  ///< in batches that failed max_update_attempts times
  std::string last_error;                 ///< the latest error message, empty if none
  std::string priority_error;             ///< why a thread's priority was not lowered, if so

  /// @brief true iff no background error happened.
  [[nodiscard]] bool ok() const { return background_errors == 0; }
};

}  // namespace rtmba
