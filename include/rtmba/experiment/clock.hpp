// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Clock policies of the experiment runner: when the world advances relative to the agent.

#include <concepts>

namespace rtmba {

/// @brief What the runner asks of a clock policy.
///
/// `start_episode()` is called once before an episode's first action; `tick()` once per agent
/// decision, after the agent has returned its action and before the environment applies it. A
/// paced policy (DESIGN.md's `FixedRate{hz}`) sleeps in `tick()` until the next tick of its
/// period, which gives a threaded agent's background threads 1/hz seconds per action.
template <class C>
concept ClockPolicy = requires(C& c) {
  { c.start_episode() } -> std::same_as<void>;
  { c.tick() } -> std::same_as<void>;
};

/// @brief The world waits for the agent: every step starts as soon as the agent has answered.
///
/// The paper's simulated Mountain Car runs of the sequential methods work this way (Hester,
/// Quinlan & Stone, ICRA 2012, section V), as does the reference runner (SPEC B.5: it has no
/// clock at all).
///
/// @par Thread safety
/// Thread-compatible (no state).
///
/// @code
/// auto records = run_episodes(env, agent, cfg, observer, Lockstep{});
/// @endcode
struct Lockstep {
  /// @brief Does nothing.
  void start_episode() {}

  /// @brief Does nothing: the next step starts at once.
  void tick() {}
};

static_assert(ClockPolicy<Lockstep>, "Lockstep must satisfy ClockPolicy");

}  // namespace rtmba
