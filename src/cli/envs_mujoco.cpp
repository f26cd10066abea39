// SPDX-License-Identifier: MIT
// The MuJoCo environments of `rtmba run` (docs/mujoco.md): the project's tasks mujoco-pendulum,
// mujoco-cartpole, mujoco-cartpole-swingup, mujoco-acrobot and mujoco-reacher, a user's own
// model with `--env mujoco --mjcf FILE --mjdesc FILE`, and the tasks' control baselines
// (`--agent mjcontrol`). Built only with the MuJoCo component (RTMBA_WITH_MUJOCO).
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include <rtmba/mujoco/baselines.hpp>
#include <rtmba/mujoco/mujoco_env.hpp>

#include "cli/bind_agent.hpp"
#include "cli/registry.hpp"

namespace rtmba::cli {
namespace {

namespace fs = std::filesystem;

// The trait of the tasks that have a control baseline.
constexpr const char* kBaselineTrait = "mujoco-baseline";

// The directories the project's MJCF models and descriptions are looked up in, in order:
// $RTMBA_MUJOCO_DATA, <prefix>/share/rtmba/mujoco beside an installed executable, the source
// tree's data/mujoco (a build tree), the install prefix's.
std::vector<fs::path> data_dirs() {
  std::vector<fs::path> dirs;
  // NOLINTNEXTLINE(concurrency-mt-unsafe): read while the registry is built, before any thread
  if (const char* env = std::getenv("RTMBA_MUJOCO_DATA"); env != nullptr && *env != '\0') {
    dirs.emplace_back(env);
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    dirs.push_back(exe.parent_path().parent_path() / "share" / "rtmba" / "mujoco");
  }
  dirs.emplace_back(RTMBA_MUJOCO_DATA_DIR);
  dirs.emplace_back(RTMBA_MUJOCO_INSTALL_DATA_DIR);
  return dirs;
}

fs::path data_file(const std::string& name) {
  std::string tried;
  for (const fs::path& d : data_dirs()) {
    std::error_code ec;
    if (fs::is_regular_file(d / name, ec)) {
      return d / name;
    }
    tried += (tried.empty() ? "" : ", ") + d.string();
  }
  throw std::invalid_argument("cannot find the MuJoCo task file " + name + " in " + tried +
                              " (set RTMBA_MUJOCO_DATA to the directory of the installed "
                              "share/rtmba/mujoco)");
}

// The (model, description) of a configuration: a task's files, or --mjcf and --mjdesc.
std::pair<fs::path, fs::path> files_of(const RunConfig& cfg, const std::string& description) {
  if (!description.empty()) {
    const fs::path d = data_file(description);
    return {mujoco_model_of(d), d};
  }
  const std::string& desc = cfg.text("--mjdesc");
  if (desc.empty()) {
    throw std::invalid_argument(
        "--env mujoco needs --mjdesc FILE (the JSON description of the model, docs/mujoco.md)");
  }
  return {mujoco_model_of(desc, cfg.text("--mjcf")), fs::path(desc)};
}

MujocoEnv make(const RunConfig& cfg, const std::string& description, std::uint64_t seed) {
  auto [model, desc] = files_of(cfg, description);
  return MujocoEnv(MujocoEnvConfig{.model = model, .description = desc, .seed = seed});
}

void add_task(Registry& r,
              const std::string& name,
              const std::string& description,
              const std::string& help,
              bool baseline) {
  EnvEntry e;
  e.name = name;
  e.help = help;
  if (baseline) {
    e.traits = {kBaselineTrait};
  }
  if (description.empty()) {
    e.options = {{"--mjcf", {}, {}}, {"--mjdesc", {}, {}}};
    e.config_fields = [](const RunConfig& cfg, nlohmann::ordered_json& j) {
      write_options(cfg, std::vector<std::string>{"--mjcf", "--mjdesc"}, j);
    };
  } else {
    e.config_fields = [](const RunConfig&, nlohmann::ordered_json&) {};
  }
  e.control_hz = [description](const RunConfig& cfg) {
    return std::optional<double>(make(cfg, description, 1).control_hz());
  };
  e.build = [name, description](const RunConfig& cfg, std::uint64_t seed) {
    MujocoEnv env = make(cfg, description, seed);
    nlohmann::ordered_json settings = {{"type", "MujocoEnv"},
                                       {"task", name},
                                       {"model", env.config().model.string()},
                                       {"description", env.config().description.string()},
                                       {"control_hz", env.control_hz()},
                                       {"substeps", env.substeps()},
                                       {"timestep", env.model().opt.timestep},
                                       {"actions", env.num_actions()},
                                       {"features", env.bounds().num_features()},
                                       {"reward_min", env.reward_range().min},
                                       {"reward_max", env.reward_range().max},
                                       {"max_steps", env.max_steps()}};
    const double hz = env.control_hz();
    return BuiltEnv{AnyEnvironment(std::move(env)), std::move(settings), hz};
  };
  std::vector<OptionSpec> specs;
  if (description.empty()) {
    specs = {OptionSpec{.name = "--mjcf",
                        .kind = OptionKind::kText,
                        .group = "Environment",
                        .help = "the MJCF model file of --env mujoco (default: the description's "
                                "\"model\", relative to the description)"},
             OptionSpec{.name = "--mjdesc",
                        .kind = OptionKind::kText,
                        .group = "Environment",
                        .help = "the JSON description of --env mujoco: actions, state, start, "
                                "reward, termination (docs/mujoco.md)"}};
  }
  r.add_env(std::move(e), std::move(specs));
}

void add_baseline(Registry& r) {
  FamilyEntry f;
  f.name = "mjcontrol";
  f.help =
      "the MuJoCo tasks' control baselines: energy swing-up with LQR balance (pendulum, "
      "cart-pole, acrobot), PD reacher";
  f.requires_trait = kBaselineTrait;
  f.requirement = "the MuJoCo tasks' control baselines";
  f.config_fields = [](const RunConfig&, nlohmann::ordered_json&) {};
  f.build = [](const RunConfig& cfg, BuiltEnv env, std::uint64_t, int trial,
               nlohmann::ordered_json settings) {
    if (cfg.env == "mujoco-pendulum") {
      const PendulumSwingUpConfig c;
      settings["agent"] = {{"type", "PendulumSwingUp"},
                           {"energy_gain", c.energy_gain},
                           {"k_angle", c.k_angle},
                           {"k_velocity", c.k_velocity},
                           {"balance_angle", c.balance_angle},
                           {"balance_energy", c.balance_energy}};
      return bind_trial(
          std::move(env.env), [&] { return PendulumSwingUp(c); }, trial, cfg.episodes,
          std::move(settings), env.clock);
    }
    if (cfg.env == "mujoco-cartpole" || cfg.env == "mujoco-cartpole-swingup") {
      CartPoleSwingUpConfig c;
      if (cfg.env == "mujoco-cartpole") {
        c.levels = {-10.0, 0.0, 10.0};  // the balance task's actions
      }
      settings["agent"] = {{"type", "CartPoleSwingUp"},
                           {"energy_gain", c.energy_gain},
                           {"k_x", c.k_x},
                           {"k_v", c.k_v},
                           {"k_angle", c.k_angle},
                           {"k_w", c.k_w},
                           {"balance_angle", c.balance_angle}};
      return bind_trial(
          std::move(env.env), [&] { return CartPoleSwingUp(c); }, trial, cfg.episodes,
          std::move(settings), env.clock);
    }
    if (cfg.env == "mujoco-acrobot") {
      const AcrobotSwingUpConfig c;
      settings["agent"] = {{"type", "AcrobotSwingUp"},
                           {"pump_torque", c.pump_torque},
                           {"k_elbow", c.k_elbow},
                           {"k_elbow_velocity", c.k_elbow_velocity},
                           {"k_shoulder", c.k_shoulder},
                           {"k_elbow_angle", c.k_elbow_angle},
                           {"k_shoulder_w", c.k_shoulder_w},
                           {"k_elbow_w", c.k_elbow_w},
                           {"balance_torque", c.balance_torque}};
      return bind_trial(
          std::move(env.env), [&] { return AcrobotSwingUp(c); }, trial, cfg.episodes,
          std::move(settings), env.clock);
    }
    const ReacherPdConfig c;
    settings["agent"] = {{"type", "ReacherPd"}, {"kp", c.kp}, {"kd", c.kd}};
    return bind_trial(
        std::move(env.env), [&] { return ReacherPd(c); }, trial, cfg.episodes, std::move(settings),
        env.clock);
  };
  r.add_family(std::move(f));
}

}  // namespace

void add_mujoco_envs(Registry& registry) {
  add_task(registry, "mujoco-pendulum", "pendulum.json",
           "MuJoCo pendulum swing-up: swing a pole up from hanging and hold it, 2 N m < m g l",
           true);
  add_task(registry, "mujoco-cartpole", "cartpole.json",
           "MuJoCo cart-pole balance: keep the pole within 0.2 rad and the cart within 2.4 m",
           true);
  add_task(registry, "mujoco-cartpole-swingup", "cartpole_swingup.json",
           "MuJoCo cart-pole swing-up: swing the pole up from hanging and balance it", true);
  add_task(registry, "mujoco-acrobot", "acrobot.json",
           "MuJoCo acrobot swing-up: raise the tip of a two-link arm driven at the elbow", true);
  add_task(registry, "mujoco-reacher", "reacher.json",
           "MuJoCo reacher: bring a 2-joint arm's fingertip to a random target", true);
  add_task(registry, "mujoco", "",
           "a user's own MuJoCo model: --mjcf FILE --mjdesc FILE (docs/mujoco.md)", false);
}

void add_mujoco_families(Registry& registry) {
  add_baseline(registry);
}

}  // namespace rtmba::cli
