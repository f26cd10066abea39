// SPDX-License-Identifier: MIT
// The reference's domains of `rtmba run` that are not built on its grid world: fuel world and
// cart-pole (docs/reference.md#fuel-world, #cart-pole).
#include <cstdint>
#include <optional>
#include <utility>

#include <rtmba/env/cart_pole.hpp>
#include <rtmba/env/fuel_world.hpp>
#include <rtmba/util/reference_random.hpp>

#include "cli/registry.hpp"

namespace rtmba::cli {
namespace {

// The generator of a ported domain: the reference's with --reference-rng, else rtmba's.
EnvRng env_rng(const RunConfig& cfg) {
  return cfg.flag("--reference-rng") ? EnvRng::kReference : EnvRng::kRtmba;
}

void add_fuel_world(Registry& r) {
  EnvEntry e;
  e.name = "fuelworld";
  e.help = "Fuel World: reach the goal before the fuel runs out, refuelling at costly stations";
  e.options = {{"--deterministic", {}, {}},
               {"--stochastic", {}, {}},
               {"--highvar", {}, {}},
               {"--reference-rng", {}, {}}};
  // The reference's runner is stochastic unless told --deterministic.
  e.config_fields = [](const RunConfig& cfg, nlohmann::ordered_json& j) {
    j["stochastic"] = !cfg.flag("--deterministic");
    j["highvar"] = cfg.flag("--highvar");
    j["reference_rng"] = cfg.flag("--reference-rng");
  };
  e.build = [](const RunConfig& cfg, std::uint64_t seed) {
    FuelWorldConfig fc;
    fc.stochastic = !cfg.flag("--deterministic");
    fc.high_variation = cfg.flag("--highvar");
    fc.rng = env_rng(cfg);
    fc.seed = seed;
    FuelWorld env(fc);
    nlohmann::ordered_json settings = {{"type", "FuelWorld"},
                                       {"stochastic", fc.stochastic},
                                       {"high_variation", fc.high_variation},
                                       {"reference_rng", fc.rng == EnvRng::kReference},
                                       {"max_steps", env.max_steps()}};
    return BuiltEnv{AnyEnvironment(std::move(env)), std::move(settings), std::nullopt};
  };
  r.add_env(std::move(e),
            {OptionSpec{.name = "--highvar",
                        .kind = OptionKind::kFlag,
                        .group = "Environment",
                        .help = "fuel world's station costs vary five times as much along a row "
                                "(10 or 13 plus 0 to 20, instead of 18 or 21 plus 0 to 4)"}});
}

void add_cart_pole(Registry& r) {
  EnvEntry e;
  e.name = "cartpole";
  e.help = "Cart-Pole: keep a pole upright on a cart by pushing it left or right";
  e.options = {{"--deterministic", {}, {}}, {"--stochastic", {}, {}}, {"--reference-rng", {}, {}}};
  // The reference's runner is stochastic unless told --deterministic.
  e.config_fields = [](const RunConfig& cfg, nlohmann::ordered_json& j) {
    j["stochastic"] = !cfg.flag("--deterministic");
    j["reference_rng"] = cfg.flag("--reference-rng");
  };
  e.build = [](const RunConfig& cfg, std::uint64_t seed) {
    CartPoleConfig cc;
    cc.stochastic = !cfg.flag("--deterministic");
    cc.rng = env_rng(cfg);
    cc.seed = seed;
    CartPole env(cc);
    nlohmann::ordered_json settings = {{"type", "CartPole"},
                                       {"stochastic", cc.stochastic},
                                       {"reference_rng", cc.rng == EnvRng::kReference},
                                       {"max_steps", env.max_steps()}};
    return BuiltEnv{AnyEnvironment(std::move(env)), std::move(settings), std::nullopt};
  };
  r.add_env(std::move(e));
}

}  // namespace

void add_reference_envs(Registry& registry) {
  add_fuel_world(registry);
  add_cart_pole(registry);
}

}  // namespace rtmba::cli
