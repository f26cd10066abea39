// SPDX-License-Identifier: MIT
// The model-based agent families: texplore, modelbased and rmax
// (docs/reference.md#texplore-defaults): a model (the TEXPLORE random forest or the R-Max tabular
// model) and a planner (value iteration, UCT), sequential or threaded (RTMBA).
#include <string>
#include <utility>

#include <rtmba/model/random_forest.hpp>
#include <rtmba/model/tabular_model.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/planner/value_iteration.hpp>

#include "cli/bind_agent.hpp"
#include "cli/trial.hpp"

namespace rtmba::cli {
namespace {

template <Environment E, Model M>
Trial with_planner(const RunConfig& cfg,
                   E env,
                   M model,
                   std::uint64_t seed,
                   int trial,
                   nlohmann::ordered_json settings,
                   const std::string& model_name) {
  StateSpace space = planning_space(cfg, env);
  const int actions = env.num_actions();
  const std::string planner = cfg.effective_planner();
  settings["agent"]["planner"] = planner;
  settings["agent"]["gamma"] = cfg.gamma;
  settings["agent"]["state_space"] = describe(space);
  if (planner == "vi") {
    ValueIterationConfig vc;
    vc.gamma = cfg.gamma;
    vc.seed = derive_seed(seed, kPlannerStream);
    return bind_agent(cfg, std::move(env), std::move(model),
                      ValueIteration<M>(std::move(space), actions, vc), seed, trial,
                      std::move(settings), model_name + ", ValueIteration");
  }
  UCTConfig uc;
  uc.gamma = cfg.gamma;
  uc.lambda = cfg.lambda;
  uc.seed = derive_seed(seed, kPlannerStream);
  uc.default_plan_time = std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::duration<double>(1.0 / cfg.actrate));
  settings["agent"]["lambda"] = cfg.lambda;
  settings["agent"]["actrate"] = cfg.actrate;
  const RewardRange rewards = env.reward_range();
  return bind_agent(cfg, std::move(env), std::move(model),
                    UCT<M>(std::move(space), actions, rewards, uc), seed, trial,
                    std::move(settings), model_name + ", UCT");
}

template <Environment E>
Trial make(
    const RunConfig& cfg, E env, std::uint64_t seed, int trial, nlohmann::ordered_json settings) {
  settings["agent"] = {{"family", cfg.agent}, {"model", cfg.effective_model()}};
  const int features = env.bounds().num_features();
  const int actions = env.num_actions();
  if (cfg.effective_model() == "tabular") {
    TabularModelConfig tc;
    tc.known_threshold = cfg.m;
    tc.gamma = cfg.gamma;
    settings["agent"]["m"] = cfg.m;
    TabularModel model(planning_space(cfg, env), actions, env.reward_range(), tc);
    return with_planner(cfg, std::move(env), std::move(model), seed, trial, std::move(settings),
                        "TabularModel");
  }
  RandomForestConfig fc;
  fc.num_trees = cfg.nmodels;
  fc.seed = derive_seed(seed, kModelStream);
  settings["agent"]["nmodels"] = cfg.nmodels;
  RandomForest model(features, actions, env.bounds(), env.reward_range(), fc);
  return with_planner(cfg, std::move(env), std::move(model), seed, trial, std::move(settings),
                      "RandomForest");
}

}  // namespace

Trial make_model_based(const RunConfig& cfg,
                       MountainCar env,
                       std::uint64_t seed,
                       int trial,
                       nlohmann::ordered_json settings) {
  return make(cfg, std::move(env), seed, trial, std::move(settings));
}

Trial make_model_based(const RunConfig& cfg,
                       CarVelocity env,
                       std::uint64_t seed,
                       int trial,
                       nlohmann::ordered_json settings) {
  return make(cfg, std::move(env), seed, trial, std::move(settings));
}

}  // namespace rtmba::cli
