// SPDX-License-Identifier: MIT
// The grid domains of the reference (docs/reference.md#grid-worlds): taxi. Registered after
// mcar, whose --stochastic, --deterministic and --delay they share.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include <rtmba/env/taxi.hpp>
#include <rtmba/util/reference_random.hpp>

#include "cli/registry.hpp"

namespace rtmba::cli {
namespace {

// The reference's runner is stochastic unless told --deterministic.
bool stochastic(const RunConfig& cfg) {
  return !cfg.flag("--deterministic");
}

EnvRng env_rng(const RunConfig& cfg) {
  return cfg.flag("--reference-rng") ? EnvRng::kReference : EnvRng::kRtmba;
}

void add_taxi(Registry& r) {
  EnvEntry e;
  e.name = "taxi";
  e.help = "Dietterich's taxi on the reference's 5 x 5 map";
  e.options = {{"--deterministic", {}, {}}, {"--stochastic", {}, {}}, {"--reference-rng", {}, {}}};
  e.config_fields = [](const RunConfig& cfg, nlohmann::ordered_json& j) {
    j["stochastic"] = stochastic(cfg);
    j["reference_rng"] = cfg.flag("--reference-rng");
  };
  e.build = [](const RunConfig& cfg, std::uint64_t seed) {
    TaxiConfig tc;
    tc.stochastic = stochastic(cfg);
    tc.rng = env_rng(cfg);
    tc.seed = seed;
    Taxi env(tc);
    nlohmann::ordered_json settings = {{"type", "Taxi"},
                                       {"stochastic", tc.stochastic},
                                       {"reference_rng", tc.rng == EnvRng::kReference},
                                       {"max_steps", env.max_steps()}};
    return BuiltEnv{AnyEnvironment(std::move(env)), std::move(settings), std::nullopt};
  };
  r.add_env(std::move(e));
}

}  // namespace

void add_grid_envs(Registry& registry) {
  add_taxi(registry);
}

}  // namespace rtmba::cli
