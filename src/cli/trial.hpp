// SPDX-License-Identifier: MIT
#pragma once
// The type-erased edge of the CLI (STYLE.md section 3): one trial of any (environment, agent)
// pair behind a std::function, so main() never names an agent or environment type.

#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include <rtmba/concepts.hpp>
#include <rtmba/experiment/runner.hpp>

#include "cli/run_config.hpp"

namespace rtmba::cli {

/// What main() wants to hear about while a trial runs; either may be empty.
struct TrialHooks {
  std::function<void(const StepRecord&)> on_step;
  std::function<void(const EpisodeRecord&)> on_episode_end;
};

/// One trial, ready to run: environment and agent are built (so construction errors surface
/// before any output is opened) and `settings` describes what they were built with.
struct Trial {
  std::function<std::vector<EpisodeRecord>(const TrialHooks&)> run;
  nlohmann::ordered_json settings;  ///< effective environment and agent parameters
};

/// Wraps an environment and an agent (both moved in) into a Trial running `cfg.episodes`
/// episodes with the Lockstep clock.
template <Environment E, Agent A>
Trial bind_trial(E env, A agent, int trial, int episodes, nlohmann::ordered_json settings) {
  struct Pair {
    E env;
    A agent;
  };

  auto pair = std::make_shared<Pair>(Pair{std::move(env), std::move(agent)});
  Trial t;
  t.settings = std::move(settings);
  t.run = [pair, trial, episodes](const TrialHooks& hooks) {
    const RunnerConfig rc{episodes, trial, std::nullopt, true};
    struct EndObserver {
      const TrialHooks* hooks;
      void on_episode_end(const EpisodeRecord& r) const {
        if (hooks->on_episode_end) {
          hooks->on_episode_end(r);
        }
      }
    };
    // The step hook is compiled in only when someone listens: no StepRecord otherwise.
    struct StepObserver : EndObserver {
      void on_step(const StepRecord& r) const { this->hooks->on_step(r); }
    };
    if (hooks.on_step) {
      StepObserver obs{{&hooks}};
      return run_episodes(pair->env, pair->agent, rc, obs);
    }
    EndObserver obs{&hooks};
    return run_episodes(pair->env, pair->agent, rc, obs);
  };
  return t;
}

/// Builds trial `trial` of `cfg` (environment seed derive_seed(seed, 2 trial), agent seed
/// derive_seed(seed, 2 trial + 1)). Throws UsageError or std::invalid_argument on bad settings.
Trial make_trial(const RunConfig& cfg, int trial);

}  // namespace rtmba::cli
