// SPDX-License-Identifier: MIT
// Which agent runs in which environment. To add an agent family: a make_<family>() function
// template below (it builds the model and planner for any environment and describes its
// settings; bind_agent() runs them sequentially or threaded), one line in make_for_env(), its
// name in agent_names() and its options in main.cpp and validate(). The model-based families
// live in trial_model_based.cpp (a translation unit of their own: they are heavy to compile).
#include "cli/trial.hpp"

#include <string>
#include <type_traits>

#include <rtmba/agent/pid_controller.hpp>
#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/agent/threaded_rtmba.hpp>
#include <rtmba/env/car_velocity.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/model/experience_memory.hpp>
#include <rtmba/model/no_model.hpp>
#include <rtmba/planner/dyna.hpp>
#include <rtmba/planner/q_learning.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>

#include "cli/bind_agent.hpp"

namespace rtmba::cli {

nlohmann::ordered_json describe(const StateSpace& space) {
  nlohmann::ordered_json axes = nlohmann::ordered_json::array();
  for (int i = 0; i < space.num_features(); ++i) {
    const Axis& a = space.axis(i);
    axes.push_back({{"lo", a.lo}, {"hi", a.hi}, {"bins", a.bins}});
  }
  return axes;
}

StateSpace planning_space(const RunConfig& cfg, const MountainCar& env) {
  return env.state_space(cfg.nstates.value_or(kDefaultMcarBins));
}

StateSpace planning_space(const RunConfig& cfg, const CarVelocity& env) {
  return cfg.nstates ? StateSpace::uniform(env.bounds(), *cfg.nstates) : env.state_space();
}

std::optional<double> clock_rate(const RunConfig& cfg) {
  if (cfg.runs_threaded()) {
    return cfg.actrate;
  }
  return std::nullopt;
}

namespace {

QLearningConfig q_config(const RunConfig& cfg) {
  return QLearningConfig{cfg.alpha, cfg.epsilon, cfg.gamma, cfg.initial_value};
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
  StateSpace space = planning_space(cfg, env);
  settings["agent"] = q_settings(cfg, space);
  const int actions = env.num_actions();
  return bind_agent(cfg, std::move(env), NoModel{},
                    QLearning(std::move(space), actions, q_config(cfg)), seed, trial,
                    std::move(settings), "NoModel, QLearning");
}

template <Environment E>
Trial make_dyna(
    const RunConfig& cfg, E env, std::uint64_t seed, int trial, nlohmann::ordered_json settings) {
  StateSpace space = planning_space(cfg, env);
  settings["agent"] = q_settings(cfg, space);
  settings["agent"]["k"] = cfg.k;
  const int features = env.bounds().num_features();
  const int actions = env.num_actions();
  return bind_agent(
      cfg, std::move(env), ExperienceMemory(features, actions),
      Dyna(std::move(space), actions, DynaConfig{q_config(cfg), cfg.k, kDefaultDynaBatch}), seed,
      trial, std::move(settings), "ExperienceMemory, Dyna");
}

Trial make_pid(const RunConfig& cfg, CarVelocity env, int trial, nlohmann::ordered_json settings) {
  const PidConfig pid;
  settings["agent"] = {
      {"type", "PidController"},    {"kp", pid.kp},        {"ki", pid.ki}, {"kd", pid.kd},
      {"tolerance", pid.tolerance}, {"control_hz", cfg.hz}};
  auto agent = std::make_shared<PidController>(pid, cfg.hz);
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
  if (cfg.is_model_based()) {
    return make_model_based(cfg, std::move(env), agent_seed, trial, std::move(settings));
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
