// SPDX-License-Identifier: MIT
#include "cli/trial.hpp"

#include <rtmba/agent/texplore.hpp>

#include "cli/faults.hpp"
#include "cli/registry.hpp"

namespace rtmba::cli {

std::uint64_t env_seed_of(const RunConfig& cfg, std::uint64_t seed, int trial) {
  return cfg.flag("--reference-rng") ? seed + static_cast<std::uint64_t>(trial)
                                     : trial_seeds(seed, trial).env;
}

Trial make_trial(const Registry& registry, const RunConfig& cfg, int trial) {
  validate(registry, cfg);
  const FamilyEntry& family = *registry.family(cfg.agent);
  const EnvEntry& env_entry = *registry.env(cfg.env);
  const TrialSeeds seeds = trial_seeds(static_cast<std::uint64_t>(cfg.seed), trial);
  const std::uint64_t env_seed = env_seed_of(cfg, static_cast<std::uint64_t>(cfg.seed), trial);
  BuiltEnv env = env_entry.build(cfg, env_seed);
  env.clock = choose_clock(registry, cfg);
  add_faults(cfg, env, env_seed);
  nlohmann::ordered_json settings = {
      {"env_seed", env_seed}, {"agent_seed", seeds.agent}, {"env", env.settings}};
  return family.build(cfg, std::move(env), seeds.agent, trial, std::move(settings));
}

}  // namespace rtmba::cli
