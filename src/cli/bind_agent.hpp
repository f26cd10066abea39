// SPDX-License-Identifier: MIT
#pragma once
// bind_agent(): a model and a planner, run as the configuration asks (SequentialAgent in
// lockstep, or ThreadedRTMBA at --actrate Hz), behind the type-erased Trial.

#include <memory>
#include <string>
#include <type_traits>
#include <utility>

#include <nlohmann/json.hpp>

#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/agent/threaded_rtmba.hpp>
#include <rtmba/concepts.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/util/random.hpp>

#include "cli/run_config.hpp"
#include "cli/trial.hpp"

namespace rtmba::cli {

// Runs model `M` with planner `P` in the agent the configuration asks for: SequentialAgent in
// lockstep, or ThreadedRTMBA at --actrate Hz.
template <Environment E, Model M, PlannerFor<M> P>
Trial bind_agent(const RunConfig& cfg,
                 E env,
                 M model,
                 P planner,
                 std::uint64_t seed,
                 int trial,
                 nlohmann::ordered_json settings,
                 const std::string& name) {
  const int features = env.bounds().num_features();
  if (cfg.runs_threaded()) {
    ThreadedConfig tc;
    tc.num_features = features;
    tc.num_actions = env.num_actions();
    tc.seed = derive_seed(seed, kAgentStream);
    tc.planner_threads = cfg.planner_threads;
    settings["agent"]["type"] = "ThreadedRTMBA<" + name + ">";
    settings["agent"]["planner_threads"] = cfg.planner_threads;
    auto agent = std::make_shared<ThreadedRTMBA<M, P>>(std::move(model), std::move(planner), tc);
    return bind_trial(std::move(env), std::move(agent), trial, cfg.episodes, std::move(settings),
                      clock_rate(cfg));
  }
  settings["agent"]["type"] = "SequentialAgent<" + name + ">";
  Budget budget;
  if constexpr (std::is_same_v<P, UCT<M>>) {
    budget =
        cfg.rollouts ? Budget::iterations_only(*cfg.rollouts) : Budget::seconds(1.0 / cfg.actrate);
    settings["agent"]["budget"] = cfg.rollouts
                                      ? nlohmann::ordered_json{{"rollouts", *cfg.rollouts}}
                                      : nlohmann::ordered_json{{"seconds", 1.0 / cfg.actrate}};
  }
  const SequentialAgentConfig ac{features, env.num_actions(), budget,
                                 derive_seed(seed, kAgentStream)};
  auto agent = std::make_shared<SequentialAgent<M, P>>(std::move(model), std::move(planner), ac);
  return bind_trial(std::move(env), std::move(agent), trial, cfg.episodes, std::move(settings),
                    clock_rate(cfg));
}

}  // namespace rtmba::cli
