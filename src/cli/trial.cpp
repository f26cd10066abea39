// SPDX-License-Identifier: MIT
#include "cli/trial.hpp"

#include <rtmba/agent/texplore.hpp>

#include "cli/registry.hpp"

namespace rtmba::cli {

Trial make_trial(const Registry& registry, const RunConfig& cfg, int trial) {
  validate(registry, cfg);
  const FamilyEntry& family = *registry.family(cfg.agent);
  const EnvEntry& env_entry = *registry.env(cfg.env);
  const TrialSeeds seeds = trial_seeds(static_cast<std::uint64_t>(cfg.seed), trial);
  BuiltEnv env = env_entry.build(cfg, seeds.env);
  env.clock = choose_clock(registry, cfg);
  nlohmann::ordered_json settings = {
      {"env_seed", seeds.env}, {"agent_seed", seeds.agent}, {"env", env.settings}};
  return family.build(cfg, std::move(env), seeds.agent, trial, std::move(settings));
}

}  // namespace rtmba::cli
