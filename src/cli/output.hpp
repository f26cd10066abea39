// SPDX-License-Identifier: MIT
#pragma once
// JSON lines for the CLI (kept out of the header-only library, which depends on no JSON library)
// and the progress bar.

#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include <rtmba/experiment/results.hpp>

#include "cli/registry.hpp"
#include "cli/run_config.hpp"

namespace rtmba::cli {

/// The first line of a run: every option of the experiment, the chosen environment and family
/// (given or default, as their registry entries write them), the version, and the settings the
/// environment and agent of trial 0 were built with.
nlohmann::ordered_json config_json(const Registry& registry,
                                   const RunConfig& cfg,
                                   const nlohmann::ordered_json& settings);

/// One episode: trial, episode, return, steps, terminal, stopped (true for the partial episode a
/// stop ended early), wall_seconds, the deadline counters and stats (the agent's).
nlohmann::ordered_json episode_json(const EpisodeRecord& r);

/// One step of the trace: trial, episode, step, state, action, reward, next_state, terminal.
nlohmann::ordered_json step_json(const StepRecord& r);

/// `j` as one line of text, without the newline. A string that is not valid UTF-8 (a file name
/// in the config line) has its invalid bytes replaced by U+FFFD rather than failing.
std::string json_line(const nlohmann::ordered_json& j);

/// A one-line progress bar on stderr, drawn only when stderr is a terminal.
class Progress {
 public:
  Progress(int trials, int episodes);
  void episode_done(const EpisodeRecord& r);
  void trial_done();

 private:
  bool enabled_;
  int trials_;
  int episodes_;
  double sum_ = 0.0;
  int done_ = 0;
};

}  // namespace rtmba::cli
