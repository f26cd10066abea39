// SPDX-License-Identifier: MIT
#pragma once
// The type-erased edge of the CLI (docs/architecture.md#type-erasure-at-the-edges): one trial of
// any (environment, agent) pair behind a std::function, so main() never names an agent or
// environment type.

#include <functional>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include <rtmba/concepts.hpp>
#include <rtmba/env/car_velocity.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/experiment/runner.hpp>
#include <rtmba/util/state_space.hpp>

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

/// Wraps an environment (moved in) and an agent (shared, since a threaded agent cannot move) into
/// a Trial running `episodes` episodes: in lockstep, or at `rate_hz` steps per second
/// (FixedRate) when given.
template <Environment E, Agent A>
Trial bind_trial(E env,
                 std::shared_ptr<A> agent,
                 int trial,
                 int episodes,
                 nlohmann::ordered_json settings,
                 std::optional<double> rate_hz = std::nullopt) {
  struct Pair {
    E env;
    std::shared_ptr<A> agent;
  };

  auto pair = std::make_shared<Pair>(Pair{std::move(env), std::move(agent)});
  Trial t;
  t.settings = std::move(settings);
  t.run = [pair, trial, episodes, rate_hz](const TrialHooks& hooks) {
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
    auto run = [&](auto& obs) {
      if (rate_hz) {
        return run_episodes(pair->env, *pair->agent, rc, obs, FixedRate(*rate_hz));
      }
      return run_episodes(pair->env, *pair->agent, rc, obs, Lockstep{});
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

/// The agent seed streams a trial's components draw from (derive_seed(agent seed, stream)).
enum AgentStream : std::uint64_t { kAgentStream = 0, kModelStream = 1, kPlannerStream = 2 };

/// Builds a model-based agent (texplore, modelbased, rmax) for `env`; defined in
/// trial_model_based.cpp.
Trial make_model_based(const RunConfig& cfg,
                       MountainCar env,
                       std::uint64_t seed,
                       int trial,
                       nlohmann::ordered_json settings);

/// The same for the car.
Trial make_model_based(const RunConfig& cfg,
                       CarVelocity env,
                       std::uint64_t seed,
                       int trial,
                       nlohmann::ordered_json settings);

/// The grid of the tabular learners and planners: --nstates N bins per feature, else the
/// environment's own (100 per feature on Mountain Car as in the paper; the car's per-feature
/// grid of 0.5 m/s, 0.1 m/s and pedal levels).
StateSpace planning_space(const RunConfig& cfg, const MountainCar& env);

/// The same for the car.
StateSpace planning_space(const RunConfig& cfg, const CarVelocity& env);

/// The JSON description of a grid (its axes).
nlohmann::ordered_json describe(const StateSpace& space);

/// The rate a trial runs at: --actrate for threaded agents (FixedRate), none (lockstep) else.
std::optional<double> clock_rate(const RunConfig& cfg);

/// Builds trial `trial` of `cfg` (environment seed derive_seed(seed, 2 trial), agent seed
/// derive_seed(seed, 2 trial + 1)). Throws UsageError or std::invalid_argument on bad settings.
Trial make_trial(const RunConfig& cfg, int trial);

}  // namespace rtmba::cli
