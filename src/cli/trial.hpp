// SPDX-License-Identifier: MIT
#pragma once
// One trial of any (environment, agent) pair of the registry behind a std::function, so the
// command never names an agent or environment type.

#include <functional>
#include <memory>
#include <optional>
#include <stop_token>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include <rtmba/concepts.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/experiment/results.hpp>
#include <rtmba/experiment/runner.hpp>

#include "cli/any_environment.hpp"
#include "cli/clock_choice.hpp"
#include "cli/run_config.hpp"

namespace rtmba::cli {

struct Registry;

/// What the command wants to hear about while a trial runs (either hook may be empty), and the
/// token that stops it (RunnerConfig::stop: the episode in progress ends after its current step,
/// recorded with `stopped`, and no other starts).
struct TrialHooks {
  std::function<void(const StepRecord&)> on_step;
  std::function<void(const EpisodeRecord&)> on_episode_end;
  std::stop_token stop;
};

/// One trial, ready to run: environment and agent are built (so construction errors surface
/// before any output is opened) and `settings` describes what they were built with.
// bugprone-exception-escape flags the implicit moves of std::function and the JSON value, which
// it cannot see to be non-throwing; nothing here declares them noexcept.
struct Trial {  // NOLINT(bugprone-exception-escape)
  std::function<std::vector<EpisodeRecord>(const TrialHooks&)> run;
  nlohmann::ordered_json settings;  ///< effective environment and agent parameters
};

/// Runs `env` and the agent `make_agent()` returns (constructed in place: a threaded agent cannot
/// move) as a Trial of `episodes` episodes under `clock`.
template <class MakeAgent>
Trial bind_trial(AnyEnvironment env,
                 MakeAgent make_agent,
                 int trial,
                 int episodes,
                 nlohmann::ordered_json settings,
                 const ClockChoice& clock) {
  using A = decltype(make_agent());
  static_assert(Agent<A>);

  struct Pair {
    AnyEnvironment env;
    A agent;
  };

  // `new` with a prvalue initializer builds the agent in place; make_shared would move it.
  std::shared_ptr<Pair> pair(new Pair{std::move(env), make_agent()});
  Trial t;
  t.settings = std::move(settings);
  t.run = [pair, trial, episodes, clock](const TrialHooks& hooks) {
    RunnerConfig rc{episodes, trial, std::nullopt, true};
    rc.stop = hooks.stop;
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
    auto run = [&](auto& obs) {
      switch (clock.kind) {
        case ClockChoice::Kind::kFixed:
          return run_episodes(pair->env, pair->agent, rc, obs, FixedRate(clock.hz * clock.speedup));
        case ClockChoice::Kind::kRealTime:
          return run_episodes(pair->env, pair->agent, rc, obs, RealTime(clock.hz, clock.speedup));
        case ClockChoice::Kind::kLockstep:
          break;
      }
      return run_episodes(pair->env, pair->agent, rc, obs, Lockstep{});
    };
    if (hooks.on_step) {
      StepObserver obs{{&hooks}};
      return run(obs);
    }
    EndObserver obs{&hooks};
    return run(obs);
  };
  return t;
}

/// Builds trial `trial` of `cfg` from the registry's entries for cfg.agent and cfg.env, with the
/// seeds of rtmba::trial_seeds(cfg.seed, trial). Validates `cfg` first. Throws UsageError or
/// std::invalid_argument on bad settings.
Trial make_trial(const Registry& registry, const RunConfig& cfg, int trial);

}  // namespace rtmba::cli
