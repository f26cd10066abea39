// SPDX-License-Identifier: MIT
// The environments of `rtmba run`: Mountain Car and the car's three velocity-control tasks. To
// add one: one registry.add_env() call below (or anywhere, e.g. in a test).
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include <rtmba/defaults.hpp>
#include <rtmba/env/car_velocity.hpp>
#include <rtmba/env/mountain_car.hpp>

#include "cli/registry.hpp"
#include "cli/text.hpp"

namespace rtmba::cli {
namespace {

/// The reference's car runs at 10 Hz (100 steps per 10-s episode), the paper's at 20 Hz.
constexpr double kReferenceCarHz = 10.0;

void add_mountain_car(Registry& r) {
  EnvEntry e;
  e.name = "mcar";
  e.help = "Mountain Car";
  e.options = {{"--deterministic", {}, {}}, {"--stochastic", {}, {}}, {"--delay", {}, {}}};
  // The reference's runner is stochastic unless told --deterministic.
  e.config_fields = [](const RunConfig& cfg, nlohmann::ordered_json& j) {
    j["stochastic"] = !cfg.flag("--deterministic");
    j["delay"] = cfg.int32("--delay");
  };
  e.build = [](const RunConfig& cfg, std::uint64_t seed) {
    MountainCarConfig mc;
    mc.stochastic = !cfg.flag("--deterministic");
    mc.delay = cfg.int32("--delay");
    mc.seed = seed;
    MountainCar env(mc);
    nlohmann::ordered_json settings = {{"type", "MountainCar"},
                                       {"stochastic", mc.stochastic},
                                       {"delay", mc.delay},
                                       {"max_steps", env.max_steps()}};
    return BuiltEnv{AnyEnvironment(std::move(env)), std::move(settings), std::nullopt};
  };
  r.add_env(std::move(e),
            {OptionSpec{.name = "--deterministic",
                        .kind = OptionKind::kFlag,
                        .group = "Environment",
                        .help = "the deterministic variant (mcar: no action noise, start "
                                "at (0, 0); the other domains: no noise, docs/reference.md)",
                        .excludes = "--stochastic"},
             OptionSpec{.name = "--stochastic",
                        .kind = OptionKind::kFlag,
                        .group = "Environment",
                        .help = "the stochastic variant, the reference's default and "
                                "rtmba's (mcar: action noise U(-0.5, 0.5) and random "
                                "starts; the other domains: their noise, docs/reference.md)"},
             OptionSpec{.name = "--delay",
                        .kind = OptionKind::kInt,
                        .group = "Environment",
                        .help = "delay in steps (mcar: observation; tworooms: action)",
                        .limit = limits::kObservationDelay}});
}

// The value of an optional real option, or nothing if it was not given.
std::optional<double> maybe_real(const RunConfig& cfg, const std::string& option) {
  return cfg.has(option) ? std::optional<double>(cfg.real(option)) : std::nullopt;
}

// A fixed velocity, or null where it is drawn.
nlohmann::ordered_json velocity_json(std::optional<double> v) {
  return v ? nlohmann::ordered_json(*v) : nlohmann::ordered_json(nullptr);
}

void add_car(Registry& r, const std::string& name, CarTask task, const std::string& help) {
  EnvEntry e;
  e.name = name;
  e.help = help;
  e.traits = {"car-velocity"};
  e.options = {{"--lag", {}, {}},
               {"--nolag", {}, {}},
               {"--brake-position", {}, {}},
               {"--brake-velocity", {}, {}},
               {"--hz", {}, {}},
               {"--reference-timing", {}, {}},
               {"--start-velocity", {}, {}},
               {"--target-velocity", {}, {}}};
  const auto hz = [](const RunConfig& cfg) {
    return cfg.flag("--reference-timing") ? kReferenceCarHz : cfg.real("--hz");
  };
  const auto car_config = [hz, task](const RunConfig& cfg) {
    CarVelocityConfig cc;
    cc.task = task;
    cc.start_velocity = maybe_real(cfg, "--start-velocity");
    cc.target_velocity = maybe_real(cfg, "--target-velocity");
    cc.control_hz = hz(cfg);
    cc.brake_lag = cfg.flag("--lag");
    cc.observe_brake_position = cfg.flag("--brake-position");
    cc.observe_brake_velocity = cfg.flag("--brake-velocity");
    if (cc.observe_brake_velocity && !cc.observe_brake_position) {
      throw std::invalid_argument(
          "--brake-velocity needs --brake-position (the velocity is the sixth feature, after the "
          "position)");
    }
    if (cc.observe_brake_velocity && cc.control_hz < CarVelocity::kMinBrakeVelocityHz) {
      throw std::invalid_argument(
          "--brake-velocity needs --hz >= " + str(CarVelocity::kMinBrakeVelocityHz) + ", got " +
          str(cc.control_hz));
    }
    return cc;
  };
  e.control_hz = [hz](const RunConfig& cfg) { return std::optional<double>(hz(cfg)); };
  e.config_fields = [car_config](const RunConfig& cfg, nlohmann::ordered_json& j) {
    const CarVelocityConfig cc = car_config(cfg);
    j["lag"] = cc.brake_lag;
    j["brake_position"] = cc.observe_brake_position;
    j["brake_velocity"] = cc.observe_brake_velocity;
    j["hz"] = cc.control_hz;
    j["start_velocity"] = velocity_json(CarVelocity::fixed_start_velocity(cc));
    j["target_velocity"] = velocity_json(CarVelocity::fixed_target_velocity(cc));
  };
  e.build = [car_config, name](const RunConfig& cfg, std::uint64_t seed) {
    CarVelocityConfig cc = car_config(cfg);
    cc.seed = seed;
    CarVelocity env(cc);
    nlohmann::ordered_json settings = {
        {"type", "CarVelocity"},
        {"task", name},
        {"start_velocity", velocity_json(CarVelocity::fixed_start_velocity(cc))},
        {"target_velocity", velocity_json(CarVelocity::fixed_target_velocity(cc))},
        {"control_hz", cc.control_hz},
        {"episode_seconds", cc.episode_seconds},
        {"brake_lag", cc.brake_lag},
        {"observe_brake_position", cc.observe_brake_position},
        {"observe_brake_velocity", cc.observe_brake_velocity},
        {"max_steps", env.max_steps()}};
    BuiltEnv built{AnyEnvironment(env), std::move(settings), cc.control_hz};
    built.known_reward = [](const State& s, Action /*a*/) { return CarVelocity::reward_of(s); };
    built.return_bound = [cc](const State& s, double gamma) {
      return CarVelocity::return_bound(cc, s, gamma);
    };
    return built;
  };
  std::vector<OptionSpec> specs;
  if (r.option("--hz") == nullptr) {  // the three car tasks share their options
    const std::string fixed =
        " of every episode in m/s (default: the task's; on carrandom the other velocity stays "
        "random)";
    specs = {
        OptionSpec{.name = "--lag",
                   .kind = OptionKind::kFlag,
                   .group = "Environment",
                   .help = "model the brake actuator's lag",
                   .excludes = "--nolag"},
        OptionSpec{.name = "--nolag",
                   .kind = OptionKind::kFlag,
                   .group = "Environment",
                   .help = "instant brake (default)"},
        OptionSpec{.name = "--brake-position",
                   .kind = OptionKind::kFlag,
                   .group = "Environment",
                   .help = "observe the brake's position as a fifth state feature (the paper's "
                           "car senses its pedals; with --lag it trails the brake target; "
                           "--preset car-lag sets it)"},
        OptionSpec{.name = "--brake-velocity",
                   .kind = OptionKind::kFlag,
                   .group = "Environment",
                   .help = "with --brake-position, also observe the brake actuator's velocity as "
                           "a sixth feature (with --lag the actuator's whole state)",
                   .study = true},
        OptionSpec{.name = "--hz",
                   .kind = OptionKind::kReal,
                   .group = "Environment",
                   .help = "control rate in Hz; an episode is 10 s (default 20 Hz = 200 steps, as "
                           "in the paper)",
                   .default_real = kDefaultCarHz,
                   .limit = limits::kCarControlHz,
                   .excludes = "--reference-timing"},
        OptionSpec{.name = "--reference-timing",
                   .kind = OptionKind::kFlag,
                   .group = "Environment",
                   .help = "the reference's 10 Hz (100 steps per episode)"},
        OptionSpec{.name = "--start-velocity",
                   .kind = OptionKind::kReal,
                   .group = "Environment",
                   .help = "the start velocity" + fixed,
                   .optional = true,
                   .limit = limits::kCarVelocity},
        OptionSpec{.name = "--target-velocity",
                   .kind = OptionKind::kReal,
                   .group = "Environment",
                   .help = "the target velocity" + fixed,
                   .optional = true,
                   .limit = limits::kCarVelocity},
    };
  }
  r.add_env(std::move(e), std::move(specs));
}

}  // namespace

void add_builtin_envs(Registry& registry) {
  // Shared by the environments ported from the reference, which list it in their options.
  registry.add_options({OptionSpec{
      .name = "--reference-rng",
      .kind = OptionKind::kFlag,
      .group = "Environment",
      .help = "draw from the reference's generator seeded 1 + --seed + trial (its runner's "
              "seeding, one trial per seed), so that an episode is the reference's; default: "
              "rtmba's stream of the environment's seed (docs/reference.md#random-numbers)"}});
  add_mountain_car(registry);
  add_car(registry, "car2to7", CarTask::kUp2to7, "car velocity control from 2 to 7 m/s");
  add_car(registry, "car7to2", CarTask::kDown7to2, "car velocity control from 7 to 2 m/s");
  add_car(registry, "carrandom", CarTask::kRandom,
          "car velocity control between random velocities in 0..11 m/s");
  add_grid_envs(registry);
  add_reference_envs(registry);
#ifdef RTMBA_HAVE_MUJOCO
  add_mujoco_envs(registry);
#endif
}

}  // namespace rtmba::cli
