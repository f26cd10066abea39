// SPDX-License-Identifier: MIT
#include "cli/faults.hpp"

#include <string>
#include <utility>

#include <rtmba/env/faults.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>

#include "cli/any_environment.hpp"
#include "cli/registry.hpp"

namespace rtmba::cli {
namespace {

constexpr const char* kFaultOptions[] = {"--sensor-noise", "--obs-delay", "--drop-rate",
                                         "--period-jitter"};

}  // namespace

void add_fault_options(Registry& registry) {
  registry.add_options(
      {OptionSpec{.name = "--sensor-noise",
                  .kind = OptionKind::kReal,
                  .group = "Faults",
                  .help = "Gaussian noise on every observed feature, its standard deviation this "
                          "fraction of the feature's range (clamped to the bounds; "
                          "docs/faults.md)",
                  .default_real = 0.0,
                  .limit = limits::kSensorNoise},
       OptionSpec{.name = "--obs-delay",
                  .kind = OptionKind::kInt,
                  .group = "Faults",
                  .help = "the agent sees the reading of this many ticks ago, for every "
                          "environment (unlike mcar's own --delay, which delays the car's state "
                          "inside the simulation; docs/faults.md)",
                  .default_integer = 0,
                  .limit = limits::kObservationDelay},
       OptionSpec{.name = "--drop-rate",
                  .kind = OptionKind::kReal,
                  .group = "Faults",
                  .help = "probability that a tick's reading is lost: the agent sees the last "
                          "one again; counted as dropped_readings in each episode line",
                  .default_real = 0.0,
                  .limit = limits::kDropRate},
       OptionSpec{.name = "--period-jitter",
                  .kind = OptionKind::kReal,
                  .group = "Faults",
                  .help = "under --clock realtime, each control period is drawn uniformly "
                          "within this fraction of the nominal one; the episode line records "
                          "the largest as max_period_jitter",
                  .default_real = 0.0,
                  .limit = limits::kPeriodJitter}});
  for (EnvEntry& e : registry.envs) {
    for (const char* o : kFaultOptions) {
      e.options.push_back({o, {}, {}});
    }
  }
}

void add_faults(const RunConfig& cfg, BuiltEnv& env, std::uint64_t env_seed) {
  FaultConfig fc;
  fc.noise_fraction = cfg.real("--sensor-noise");
  fc.delay = cfg.int32("--obs-delay");
  fc.drop_rate = cfg.real("--drop-rate");
  fc.seed = derive_seed(env_seed, kFaultSeedStream);
  const double jitter = cfg.real("--period-jitter");
  env.clock.period_jitter = jitter;
  env.clock.jitter_seed = derive_seed(env_seed, kJitterSeedStream);
  if (!fc.any() && jitter == 0.0) {
    return;
  }
  env.settings["faults"] = {{"sensor_noise", fc.noise_fraction},
                            {"obs_delay", fc.delay},
                            {"drop_rate", fc.drop_rate},
                            {"period_jitter", jitter},
                            {"seed", fc.seed},
                            {"jitter_seed", env.clock.jitter_seed}};
  if (fc.any()) {
    env.env = AnyEnvironment(Faulty<AnyEnvironment>(std::move(env.env), std::move(fc)));
  }
}

void write_fault_fields(const RunConfig& cfg, nlohmann::ordered_json& j) {
  write_options(cfg, kFaultOptions, j);
}

}  // namespace rtmba::cli
