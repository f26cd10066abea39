// SPDX-License-Identifier: MIT
// The grid domains of the reference (docs/reference.md#grid-worlds): taxi, tworooms, fourrooms,
// energy. Registered after mcar, whose --stochastic, --deterministic and --delay they share.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <rtmba/env/energy_rooms.hpp>
#include <rtmba/env/four_rooms.hpp>
#include <rtmba/env/taxi.hpp>
#include <rtmba/env/two_rooms.hpp>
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

// The options every grid domain takes.
std::vector<EntryOption> grid_options() {
  return {{"--deterministic", {}, {}}, {"--stochastic", {}, {}}, {"--reference-rng", {}, {}}};
}

// The fields every grid domain writes on the config line.
void grid_fields(const RunConfig& cfg, nlohmann::ordered_json& j) {
  j["stochastic"] = stochastic(cfg);
  j["reference_rng"] = cfg.flag("--reference-rng");
}

// A built grid domain `env` of config `c` (stochastic, rng) and its settings, `extra` added
// after the type.
template <class E, class C>
BuiltEnv built(E env, const C& c, const char* type, nlohmann::ordered_json extra = {}) {
  nlohmann::ordered_json settings = {{"type", type}, {"stochastic", c.stochastic}};
  for (const auto& [k, v] : extra.items()) {
    settings[k] = v;
  }
  settings["reference_rng"] = c.rng == EnvRng::kReference;
  settings["max_steps"] = env.max_steps();
  return BuiltEnv{AnyEnvironment(std::move(env)), std::move(settings), std::nullopt};
}

void add_taxi(Registry& r) {
  EnvEntry e;
  e.name = "taxi";
  e.help = "Dietterich's taxi on the reference's 5 x 5 map";
  e.options = grid_options();
  e.config_fields = grid_fields;
  e.build = [](const RunConfig& cfg, std::uint64_t seed) {
    TaxiConfig c;
    c.stochastic = stochastic(cfg);
    c.rng = env_rng(cfg);
    c.seed = seed;
    return built(Taxi(c), c, "Taxi");
  };
  r.add_env(std::move(e));
}

void add_two_rooms(Registry& r) {
  EnvEntry e;
  e.name = "tworooms";
  e.help = "the reference's two rooms joined by a doorway (--delay: action delay)";
  e.options = grid_options();
  e.options.push_back({"--delay", {}, {}});
  e.config_fields = [](const RunConfig& cfg, nlohmann::ordered_json& j) {
    grid_fields(cfg, j);
    j["delay"] = cfg.int32("--delay");
  };
  e.build = [](const RunConfig& cfg, std::uint64_t seed) {
    TwoRoomsConfig c;
    c.stochastic = stochastic(cfg);
    c.delay = cfg.int32("--delay");
    c.rng = env_rng(cfg);
    c.seed = seed;
    return built(TwoRooms(c), c, "TwoRooms", {{"delay", c.delay}});
  };
  r.add_env(std::move(e));
}

void add_four_rooms(Registry& r) {
  EnvEntry e;
  e.name = "fourrooms";
  e.help = "the reference's four rooms";
  e.options = grid_options();
  e.config_fields = grid_fields;
  e.build = [](const RunConfig& cfg, std::uint64_t seed) {
    FourRoomsConfig c;
    c.stochastic = stochastic(cfg);
    c.rng = env_rng(cfg);
    c.seed = seed;
    return built(FourRooms(c), c, "FourRooms");
  };
  r.add_env(std::move(e));
}

void add_energy_rooms(Registry& r) {
  EnvEntry e;
  e.name = "energy";
  e.help = "the reference's four rooms with an energy level and recharging cells";
  e.options = grid_options();
  e.config_fields = grid_fields;
  e.build = [](const RunConfig& cfg, std::uint64_t seed) {
    EnergyRoomsConfig c;
    c.stochastic = stochastic(cfg);
    c.rng = env_rng(cfg);
    c.seed = seed;
    return built(EnergyRooms(c), c, "EnergyRooms");
  };
  r.add_env(std::move(e));
}

}  // namespace

void add_grid_envs(Registry& registry) {
  add_taxi(registry);
  add_two_rooms(registry);
  add_four_rooms(registry);
  add_energy_rooms(registry);
}

}  // namespace rtmba::cli
