// SPDX-License-Identifier: MIT
// Which agent runs in which environment. To add an agent family: a make_<family>() function
// template below (it builds the agent for any environment and describes its settings), one line
// in make_for_env(), its name in agent_names() and its options in main.cpp and validate().
#include "cli/trial.hpp"

#include <string>
#include <type_traits>

#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/env/car_velocity.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/env/pid_controller.hpp>
#include <rtmba/model/experience_memory.hpp>
#include <rtmba/model/no_model.hpp>
#include <rtmba/planner/dyna.hpp>
#include <rtmba/planner/q_learning.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>

namespace rtmba::cli {
namespace {

nlohmann::ordered_json describe(const StateSpace& space) {
  nlohmann::ordered_json axes = nlohmann::ordered_json::array();
  for (int i = 0; i < space.num_features(); ++i) {
    const Axis& a = space.axis(i);
    axes.push_back({{"lo", a.lo}, {"hi", a.hi}, {"bins", a.bins}});
  }
  return axes;
}

// The tabular learners' grid: --nstates N bins per feature, else the environment's own (100 per
// feature on Mountain Car as in the paper; the car's per-feature grid).
template <Environment E>
StateSpace tabular_space(const RunConfig& cfg, const E& env) {
  if (cfg.nstates) {
    return StateSpace::uniform(env.bounds(), *cfg.nstates);
  }
  if constexpr (std::is_same_v<E, MountainCar>) {
    return env.state_space(kDefaultMcarBins);
  } else {
    return env.state_space();
  }
}

QLearningConfig q_config(const RunConfig& cfg) {
  return QLearningConfig{cfg.alpha, cfg.epsilon, cfg.gamma, cfg.initial_value};
}

SequentialAgentConfig agent_config(const Environment auto& env, std::uint64_t seed) {
  return SequentialAgentConfig{env.bounds().num_features(), env.num_actions(), Budget{}, seed};
}

nlohmann::ordered_json q_settings(const RunConfig& cfg, const StateSpace& space) {
  return {{"alpha", cfg.alpha},
          {"epsilon", cfg.epsilon},
          {"gamma", cfg.gamma},
          {"initial_value", cfg.initial_value},
          {"state_space", describe(space)}};
}

// ---- agent families ---------------------------------------------------------------------------

template <Environment E>
Trial make_qlearner(
    const RunConfig& cfg, E env, std::uint64_t seed, int trial, nlohmann::ordered_json settings) {
  StateSpace space = tabular_space(cfg, env);
  settings["agent"] = q_settings(cfg, space);
  settings["agent"]["type"] = "SequentialAgent<NoModel, QLearning>";
  SequentialAgent<NoModel, QLearning> agent(
      agent_config(env, seed), NoModel{},
      QLearning(std::move(space), env.num_actions(), q_config(cfg)));
  return bind_trial(std::move(env), std::move(agent), trial, cfg.episodes, std::move(settings));
}

template <Environment E>
Trial make_dyna(
    const RunConfig& cfg, E env, std::uint64_t seed, int trial, nlohmann::ordered_json settings) {
  StateSpace space = tabular_space(cfg, env);
  settings["agent"] = q_settings(cfg, space);
  settings["agent"]["type"] = "SequentialAgent<ExperienceMemory, Dyna>";
  settings["agent"]["k"] = cfg.k;
  const int features = env.bounds().num_features();
  SequentialAgent<ExperienceMemory, Dyna> agent(
      agent_config(env, seed), ExperienceMemory(features, env.num_actions()),
      Dyna(std::move(space), env.num_actions(),
           DynaConfig{q_config(cfg), cfg.k, kDefaultDynaBatch}));
  return bind_trial(std::move(env), std::move(agent), trial, cfg.episodes, std::move(settings));
}

Trial make_pid(const RunConfig& cfg, CarVelocity env, int trial, nlohmann::ordered_json settings) {
  const PidConfig pid;
  settings["agent"] = {
      {"type", "PidController"},    {"kp", pid.kp},        {"ki", pid.ki}, {"kd", pid.kd},
      {"tolerance", pid.tolerance}, {"control_hz", cfg.hz}};
  PidController agent(pid, cfg.hz);
  return bind_trial(std::move(env), std::move(agent), trial, cfg.episodes, std::move(settings));
}

template <Environment E>
Trial make_for_env(const RunConfig& cfg,
                   E env,
                   std::uint64_t agent_seed,
                   int trial,
                   nlohmann::ordered_json settings) {
  if (cfg.agent == "qlearner") {
    return make_qlearner(cfg, std::move(env), agent_seed, trial, std::move(settings));
  }
  if (cfg.agent == "dyna") {
    return make_dyna(cfg, std::move(env), agent_seed, trial, std::move(settings));
  }
  if constexpr (std::is_same_v<E, CarVelocity>) {
    if (cfg.agent == "pid") {
      return make_pid(cfg, std::move(env), trial, std::move(settings));
    }
  }
  throw UsageError("--agent " + cfg.agent + " cannot run in --env " + cfg.env);
}

}  // namespace

Trial make_trial(const RunConfig& cfg, int trial) {
  validate(cfg);
  const auto t = static_cast<std::uint64_t>(trial);
  const std::uint64_t env_seed = derive_seed(static_cast<std::uint64_t>(cfg.seed), 2 * t);
  const std::uint64_t agent_seed = derive_seed(static_cast<std::uint64_t>(cfg.seed), 2 * t + 1);
  nlohmann::ordered_json settings = {{"env_seed", env_seed}, {"agent_seed", agent_seed}};
  if (!cfg.is_car()) {
    MountainCarConfig mc;
    mc.stochastic = cfg.stochastic;
    mc.delay = cfg.delay;
    mc.seed = env_seed;
    MountainCar env(mc);
    settings["env"] = {{"type", "MountainCar"},
                       {"stochastic", mc.stochastic},
                       {"delay", mc.delay},
                       {"max_steps", env.max_steps()}};
    return make_for_env(cfg, std::move(env), agent_seed, trial, std::move(settings));
  }
  CarVelocityConfig cc;
  cc.task = cfg.env == "car2to7"   ? CarTask::kUp2to7
            : cfg.env == "car7to2" ? CarTask::kDown7to2
                                   : CarTask::kRandom;
  cc.control_hz = cfg.hz;
  cc.brake_lag = cfg.lag;
  cc.seed = env_seed;
  CarVelocity env(cc);
  settings["env"] = {{"type", "CarVelocity"},       {"task", cfg.env},
                     {"control_hz", cc.control_hz}, {"episode_seconds", cc.episode_seconds},
                     {"brake_lag", cc.brake_lag},   {"max_steps", env.max_steps()}};
  return make_for_env(cfg, std::move(env), agent_seed, trial, std::move(settings));
}

}  // namespace rtmba::cli
