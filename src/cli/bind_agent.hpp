// SPDX-License-Identifier: MIT
#pragma once
// bind_agent(): a model and a planner, assembled by the one factory of rtmba/agent/texplore.hpp
// (sizes from the task, seeds from the agent seed's streams) and run as the configuration asks:
// a SequentialAgent or a ThreadedRTMBA, under the run's clock (choose_clock).

#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include <nlohmann/json.hpp>

#include <rtmba/agent/texplore.hpp>
#include <rtmba/concepts.hpp>

#include "cli/registry.hpp"
#include "cli/run_config.hpp"
#include "cli/trial.hpp"

namespace rtmba::cli {

/// How a family runs its agent.
struct AgentRun {
  bool threaded = false;  ///< ThreadedRTMBA, else SequentialAgent
  Budget budget{};        ///< the sequential agent's plan() budget per step
  nlohmann::ordered_json
      budget_settings;     ///< its description ("budget" of the settings); null: none
  std::uint64_t seed = 0;  ///< the agent seed
  int trial = 0;
  double epsilon = 0.0;     ///< epsilon-greedy's probability of a random action (0: greedy)
  bool plan_ahead = false;  ///< threaded: ThreadedConfig::plan_ahead
};

/// Runs `model` and `planner` (type names in `name`, "RandomForest, UCT") in `env`.
template <Model M, PlannerFor<M> P>
Trial bind_agent(const RunConfig& cfg,
                 const AgentRun& run,
                 BuiltEnv env,
                 const TaskDescription& task,
                 M model,
                 P planner,
                 nlohmann::ordered_json settings,
                 const std::string& name) {
  if (run.threaded) {
    const int threads = cfg.int32("--planner-threads");
    settings["agent"]["type"] = "ThreadedRTMBA<" + name + ">";
    settings["agent"]["planner_threads"] = threads;
    return bind_trial(
        std::move(env.env),
        [&] {
          ThreadedConfig tc;
          tc.planner_threads = threads;
          tc.epsilon = run.epsilon;
          tc.plan_ahead = run.plan_ahead;
          return assemble_threaded(std::move(model), std::move(planner), task, run.seed, tc);
        },
        run.trial, cfg.episodes, std::move(settings), env.clock);
  }
  settings["agent"]["type"] = "SequentialAgent<" + name + ">";
  if (!run.budget_settings.is_null()) {
    settings["agent"]["budget"] = run.budget_settings;
  }
  return bind_trial(
      std::move(env.env),
      [&] {
        return assemble_sequential(std::move(model), std::move(planner), task, run.seed, run.budget,
                                   run.epsilon);
      },
      run.trial, cfg.episodes, std::move(settings), env.clock);
}

/// The description of `env` with the grid of --nstates (N bins per feature, or a list of one
/// count per feature), else its own grid (describe_task's default when it has none).
/// @throws UsageError if a list does not have one count per feature of `env`.
inline TaskDescription planning_task(const RunConfig& cfg, const AnyEnvironment& env) {
  if (const auto n = cfg.maybe_integer("--nstates")) {
    const std::vector<std::int64_t>& list = cfg.value("--nstates").integers;
    if (list.empty()) {
      return describe_task(env, StateSpace::uniform(env.bounds(), static_cast<int>(*n)));
    }
    const int features = env.bounds().num_features();
    if (list.size() != static_cast<std::size_t>(features)) {
      throw UsageError("--nstates has " + std::to_string(list.size()) +
                       " bin counts, expected 1 or " + std::to_string(features) +
                       " (one per feature of --env " + cfg.env + ")");
    }
    std::vector<int> bins;
    bins.reserve(list.size());
    for (const std::int64_t b : list) {
      bins.push_back(static_cast<int>(b));  // each within limits::kGridBins (parse_option)
    }
    return describe_task(env, StateSpace::per_feature(env.bounds(), bins));
  }
  if (env.own_grid()) {
    return describe_task(env, *env.own_grid());
  }
  return describe_task(env);
}

/// The JSON description of a grid (its axes).
nlohmann::ordered_json describe(const StateSpace& space);

}  // namespace rtmba::cli
