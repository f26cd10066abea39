// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief What an experiment records: one StepRecord per step, one EpisodeRecord per episode,
/// and a summary of returns.
///
/// These are plain data; writing them is up to the caller. The `rtmba` CLI writes them as JSON
/// lines (src/cli, with nlohmann-json), so the header-only library itself depends on no JSON
/// library.

#include <cstdint>
#include <optional>
#include <span>

#include <rtmba/types.hpp>
#include <rtmba/util/stats.hpp>

namespace rtmba {

/// @brief One step of an episode, as the trace shows it.
struct StepRecord {
  int trial = 0;    ///< 0-based trial index
  int episode = 0;  ///< 0-based episode index within the trial
  int step = 0;     ///< 0-based step index within the episode
  State state;      ///< the state the action was chosen in
  Action action = 0;
  double reward = 0.0;    ///< the reward the environment returned for the action
  State next_state;       ///< the state after the action
  bool terminal = false;  ///< true if the action ended the episode
  /// true if the agent had not answered by this tick (RealTime), so the held action was applied
  bool held = false;
};

/// @brief One episode.
struct EpisodeRecord {
  int trial = 0;               ///< 0-based trial index
  int episode = 0;             ///< 0-based episode index within the trial
  double episode_return = 0;   ///< sum of the rewards (undiscounted)
  int steps = 0;               ///< actions applied to the environment
  bool terminal = false;       ///< true if it ended in a terminal state, false at the step cap
  double wall_seconds = 0;     ///< wall time from the first action to the end of the episode
  LatencySummary act_latency;  ///< seconds per first_action/next_action call (the agent's answer)
  Stats agent_stats;           ///< the agent's stats() at the end of the episode (cumulative)
  bool stopped = false;        ///< true if RunnerConfig::stop ended it early
  /// Ticks of this episode that found the agent past its deadline (a clock with `overruns()`,
  /// e.g. FixedRate, where the world then waited); under RealTime, ticks the world itself ran
  /// more than a period late (the machine could not keep up); always 0 under Lockstep.
  std::uint64_t clock_overruns = 0;
  /// RealTime: ticks on which the agent, asked before the tick, had not answered (0 under
  /// Lockstep and FixedRate, where the world waits for the answer).
  std::uint64_t deadline_misses = 0;
  /// RealTime: steps that applied the held action rather than a fresh answer: every deadline
  /// miss, and the ticks a late world thread ran before it had even asked the agent (also counted
  /// in clock_overruns); 0 under the other clocks.
  std::uint64_t held_steps = 0;
  /// RealTime: decisions answered after their deadline, the tick after the state they were asked
  /// in (under FixedRate the late answers are its clock_overruns; Lockstep has no deadlines).
  std::uint64_t late_answers = 0;
  /// The worst lateness of an answer past its deadline in this episode, in seconds of wall time
  /// (0 if none was late).
  double max_lateness_seconds = 0;
  /// Readings the sensors lost in this episode (an environment with dropped readings, Faulty;
  /// docs/faults.md); nothing for one without the fault.
  std::optional<std::uint64_t> dropped_readings{};
  /// RealTime with period jitter: the largest |period / nominal period - 1| of this episode's
  /// ticks (docs/faults.md); nothing without jitter.
  std::optional<double> max_period_jitter{};
};

/// @brief Mean, minimum and maximum of the returns of some episodes.
struct ReturnSummary {
  std::int64_t episodes = 0;
  double mean = 0.0;
  double min = 0.0;
  double max = 0.0;
};

/// @brief Summarizes the returns of `records` (all zero when empty).
[[nodiscard]] inline ReturnSummary summarize_returns(std::span<const EpisodeRecord> records) {
  ReturnSummary s;
  for (const EpisodeRecord& r : records) {
    if (s.episodes == 0) {
      s.min = s.max = r.episode_return;
    }
    s.min = r.episode_return < s.min ? r.episode_return : s.min;
    s.max = r.episode_return > s.max ? r.episode_return : s.max;
    s.mean += r.episode_return;
    ++s.episodes;
  }
  if (s.episodes > 0) {
    s.mean /= static_cast<double>(s.episodes);
  }
  return s;
}

}  // namespace rtmba
