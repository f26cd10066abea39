// SPDX-License-Identifier: MIT
// The reference's domains of `rtmba run` that are not built on its grid world: fuel world,
// cart-pole, stocks and light world (docs/reference.md#fuel-world, #cart-pole, #stocks,
// #light-world).
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include <rtmba/env/cart_pole.hpp>
#include <rtmba/env/fuel_world.hpp>
#include <rtmba/env/light_world.hpp>
#include <rtmba/env/stocks.hpp>
#include <rtmba/util/limits.hpp>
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
    return BuiltEnv{AnyEnvironment(env), std::move(settings), std::nullopt};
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
    return BuiltEnv{AnyEnvironment(env), std::move(settings), std::nullopt};
  };
  r.add_env(std::move(e));
}

// The stocks configuration of --nsectors and --nstocks; their product with the ownership bits,
// the state's features, is refused past limits::kStockFeatures in the options' own terms.
StocksConfig stocks_config(const RunConfig& cfg) {
  StocksConfig sc;
  sc.stochastic = !cfg.flag("--deterministic");
  sc.sectors = cfg.int32("--nsectors");
  sc.stocks_per_sector = cfg.int32("--nstocks");
  sc.rng = env_rng(cfg);
  const std::int64_t features = Stocks::features_of(sc);
  if (!limits::kStockFeatures.contains(features)) {
    throw std::invalid_argument("--nsectors " + std::to_string(sc.sectors) + " x (--nstocks " +
                                std::to_string(sc.stocks_per_sector) + " + 1) is " +
                                std::to_string(features) + " state features, expected a value in " +
                                describe(limits::kStockFeatures));
  }
  return sc;
}

void add_stocks(Registry& r) {
  EnvEntry e;
  e.name = "stocks";
  e.help = "Stocks: own the sectors whose stocks are rising (never ends; 1000-step episodes)";
  e.options = {{"--deterministic", {}, {}},
               {"--stochastic", {}, {}},
               {"--nsectors", {}, {}},
               {"--nstocks", {}, {}},
               {"--reference-rng", {}, {}}};
  // The reference's runner is stochastic unless told --deterministic.
  e.config_fields = [](const RunConfig& cfg, nlohmann::ordered_json& j) {
    const StocksConfig sc = stocks_config(cfg);
    j["stochastic"] = sc.stochastic;
    j["nsectors"] = sc.sectors;
    j["nstocks"] = sc.stocks_per_sector;
    j["reference_rng"] = sc.rng == EnvRng::kReference;
  };
  e.build = [](const RunConfig& cfg, std::uint64_t seed) {
    StocksConfig sc = stocks_config(cfg);
    sc.seed = seed;
    Stocks env(sc);
    nlohmann::ordered_json settings = {{"type", "Stocks"},
                                       {"stochastic", sc.stochastic},
                                       {"sectors", sc.sectors},
                                       {"stocks_per_sector", sc.stocks_per_sector},
                                       {"reference_rng", sc.rng == EnvRng::kReference},
                                       {"max_steps", env.max_steps()}};
    return BuiltEnv{AnyEnvironment(env), std::move(settings), std::nullopt};
  };
  r.add_env(
      std::move(e),
      {OptionSpec{
           .name = "--nsectors",
           .kind = OptionKind::kInt,
           .group = "Environment",
           .help = "sectors of stocks (one action each, plus one to do nothing; the state has "
                   "--nsectors x (--nstocks + 1) features, at most " +
                   std::to_string(limits::kStockFeatures.hi) + ")",
           .default_integer = StocksConfig{}.sectors,
           .limit = limits::kStockSectors},
       OptionSpec{.name = "--nstocks",
                  .kind = OptionKind::kInt,
                  .group = "Environment",
                  .help = "stocks per sector",
                  .default_integer = StocksConfig{}.stocks_per_sector,
                  .limit = limits::kStocksPerSector}});
}

void add_light_world(Registry& r) {
  EnvEntry e;
  e.name = "lightworld";
  e.help =
      "Light World: find the key, open the lock, leave by the door, room after room "
      "(never ends; 1000-step episodes)";
  e.options = {{"--deterministic", {}, {}}, {"--stochastic", {}, {}}, {"--reference-rng", {}, {}}};
  // The reference's runner is stochastic unless told --deterministic.
  e.config_fields = [](const RunConfig& cfg, nlohmann::ordered_json& j) {
    j["stochastic"] = !cfg.flag("--deterministic");
    j["reference_rng"] = cfg.flag("--reference-rng");
  };
  e.build = [](const RunConfig& cfg, std::uint64_t seed) {
    LightWorldConfig lc;
    lc.stochastic = !cfg.flag("--deterministic");
    lc.rng = env_rng(cfg);
    lc.seed = seed;
    LightWorld env(lc);
    nlohmann::ordered_json settings = {{"type", "LightWorld"},
                                       {"stochastic", lc.stochastic},
                                       {"rooms", LightWorld::kRooms},
                                       {"reference_rng", lc.rng == EnvRng::kReference},
                                       {"max_steps", env.max_steps()}};
    return BuiltEnv{AnyEnvironment(env), std::move(settings), std::nullopt};
  };
  r.add_env(std::move(e));
}

}  // namespace

void add_reference_envs(Registry& registry) {
  add_fuel_world(registry);
  add_cart_pole(registry);
  add_stocks(registry);
  add_light_world(registry);
}

}  // namespace rtmba::cli
