// SPDX-License-Identifier: MIT
// The model-free agent families (qlearner, dyna, sarsa) and the car's PID baseline. To add a
// family: one registry.add_family() call (its options, config fields and build function) and its
// tests.
#include <array>
#include <string>
#include <string_view>
#include <utility>

#include <rtmba/agent/pid_controller.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/model/experience_memory.hpp>
#include <rtmba/model/no_model.hpp>
#include <rtmba/planner/dyna.hpp>
#include <rtmba/planner/q_learning.hpp>
#include <rtmba/planner/sarsa.hpp>

#include "cli/bind_agent.hpp"
#include "cli/registry.hpp"

namespace rtmba::cli {

nlohmann::ordered_json describe(const StateSpace& space) {
  nlohmann::ordered_json axes = nlohmann::ordered_json::array();
  for (int i = 0; i < space.num_features(); ++i) {
    const Axis& a = space.axis(i);
    axes.push_back({{"lo", a.lo}, {"hi", a.hi}, {"bins", a.bins}});
  }
  return axes;
}

namespace {

// Dyna's options beyond Q-learning's, on its config line and in its settings.
constexpr std::array<std::string_view, 2> kDynaOptions{"--k", "--max-experiences"};

bool tabular_threaded(const RunConfig& cfg) {
  return cfg.flag("--threaded");
}

QLearningConfig q_config(const RunConfig& cfg) {
  return QLearningConfig{cfg.real("--alpha"), cfg.real("--epsilon"), cfg.real("--gamma"),
                         cfg.real("--initialvalue")};
}

// The options, config fields and settings qlearner and dyna share.
std::vector<EntryOption> tabular_options() {
  std::vector<EntryOption> o = learning_options(tabular_threaded);
  o.push_back({"--alpha", {}, {}});
  o.push_back({"--epsilon", {}, {}});
  o.push_back({"--initialvalue", {}, {}});
  o.push_back({"--actrate", tabular_threaded, "UCT planners and threaded agents"});
  return o;
}

void tabular_fields(const RunConfig& cfg, nlohmann::ordered_json& j) {
  write_options(cfg,
                std::array<std::string_view, 5>{"--nstates", "--alpha", "--epsilon", "--gamma",
                                                "--initialvalue"},
                j);
}

nlohmann::ordered_json q_settings(const RunConfig& cfg, const StateSpace& space) {
  return {{"alpha", cfg.real("--alpha")},
          {"epsilon", cfg.real("--epsilon")},
          {"gamma", cfg.real("--gamma")},
          {"initial_value", cfg.real("--initialvalue")},
          {"state_space", describe(space)}};
}

void add_qlearner(Registry& r) {
  FamilyEntry f;
  f.name = "qlearner";
  f.help = "tabular Q-learning";
  f.options = tabular_options();
  f.threaded = tabular_threaded;
  f.config_fields = tabular_fields;
  f.build = [](const RunConfig& cfg, BuiltEnv env, std::uint64_t seed, int trial,
               nlohmann::ordered_json settings) {
    const TaskDescription task = planning_task(cfg, env.env);
    settings["agent"] = q_settings(cfg, task.grid);
    QLearning planner(task.grid, task.num_actions, q_config(cfg));
    return bind_agent(cfg, AgentRun{tabular_threaded(cfg), Budget{}, nullptr, seed, trial},
                      std::move(env), task, NoModel{}, std::move(planner), std::move(settings),
                      "NoModel, QLearning");
  };
  r.add_family(std::move(f), {OptionSpec{.name = "--alpha",
                                         .kind = OptionKind::kReal,
                                         .group = "Agent",
                                         .help = "step size",
                                         .default_real = kDefaultQAlpha,
                                         .limit = limits::kStepSize},
                              OptionSpec{.name = "--epsilon",
                                         .kind = OptionKind::kReal,
                                         .group = "Agent",
                                         .help = "exploration rate",
                                         .default_real = kDefaultQEpsilon,
                                         .limit = limits::kProbability},
                              OptionSpec{.name = "--initialvalue",
                                         .kind = OptionKind::kReal,
                                         .group = "Agent",
                                         .help = "initial Q value",
                                         .default_real = kDefaultQInitialValue,
                                         .limit = limits::kInitialValue}});
}

void add_dyna(Registry& r) {
  FamilyEntry f;
  f.name = "dyna";
  f.help = "Dyna-Q: Q-learning plus --k replayed backups per step";
  f.options = tabular_options();
  for (std::string_view o : kDynaOptions) {
    f.options.push_back({std::string(o), {}, {}});
  }
  f.threaded = tabular_threaded;
  f.config_fields = [](const RunConfig& cfg, nlohmann::ordered_json& j) {
    tabular_fields(cfg, j);
    write_options(cfg, kDynaOptions, j);
  };
  f.build = [](const RunConfig& cfg, BuiltEnv env, std::uint64_t seed, int trial,
               nlohmann::ordered_json settings) {
    const TaskDescription task = planning_task(cfg, env.env);
    settings["agent"] = q_settings(cfg, task.grid);
    write_options(cfg, kDynaOptions, settings["agent"]);
    const auto cap = static_cast<std::size_t>(cfg.integer("--max-experiences"));
    Dyna planner(task.grid, task.num_actions,
                 DynaConfig{q_config(cfg), cfg.integer("--k"), kDefaultDynaBatch});
    return bind_agent(cfg, AgentRun{tabular_threaded(cfg), Budget{}, nullptr, seed, trial},
                      std::move(env), task,
                      ExperienceMemory(task.num_features(), task.num_actions, cap),
                      std::move(planner), std::move(settings), "ExperienceMemory, Dyna");
  };
  r.add_family(std::move(f), {OptionSpec{.name = "--k",
                                         .kind = OptionKind::kInt64,
                                         .group = "Agent",
                                         .help = "replayed backups per step",
                                         .default_integer = kDefaultDynaBackups,
                                         .limit = limits::kDynaBackups}});
}

// Sarsa runs sequentially only: it chooses its next action in plan(), which a threaded agent's
// acting thread never calls.
void add_sarsa(Registry& r) {
  FamilyEntry f;
  f.name = "sarsa";
  f.help = "tabular Sarsa(lambda) with replacing eligibility traces (sequential)";
  f.options = {{"--nstates", {}, {}}, {"--gamma", {}, {}},        {"--alpha", {}, {}},
               {"--epsilon", {}, {}}, {"--initialvalue", {}, {}}, {"--lambda", {}, {}}};
  f.config_fields = [](const RunConfig& cfg, nlohmann::ordered_json& j) {
    tabular_fields(cfg, j);
    write_options(cfg, std::array<std::string_view, 1>{"--lambda"}, j);
  };
  f.build = [](const RunConfig& cfg, BuiltEnv env, std::uint64_t seed, int trial,
               nlohmann::ordered_json settings) {
    const TaskDescription task = planning_task(cfg, env.env);
    settings["agent"] = q_settings(cfg, task.grid);
    settings["agent"]["lambda"] = cfg.real("--lambda");
    Sarsa planner(task.grid, task.num_actions,
                  SarsaConfig{cfg.real("--alpha"), cfg.real("--epsilon"), cfg.real("--gamma"),
                              cfg.real("--initialvalue"), cfg.real("--lambda")});
    return bind_agent(cfg, AgentRun{false, Budget{}, nullptr, seed, trial}, std::move(env), task,
                      NoModel{}, std::move(planner), std::move(settings), "NoModel, Sarsa");
  };
  r.add_family(std::move(f));
}

void add_pid(Registry& r) {
  FamilyEntry f;
  f.name = "pid";
  f.help = "the car's PID baseline";
  f.requires_trait = "car-velocity";
  f.requirement = "the car's PID baseline";
  f.config_fields = [](const RunConfig&, nlohmann::ordered_json&) {};
  f.build = [](const RunConfig& cfg, BuiltEnv env, std::uint64_t, int trial,
               nlohmann::ordered_json settings) {
    const PidConfig pid;
    if (!env.control_hz) {
      throw UsageError("--agent pid needs an environment with a control rate, got --env " +
                       cfg.env);
    }
    const double hz = *env.control_hz;
    settings["agent"] = {
        {"type", "PidController"},    {"kp", pid.kp},    {"ki", pid.ki}, {"kd", pid.kd},
        {"tolerance", pid.tolerance}, {"control_hz", hz}};
    return bind_trial(
        std::move(env.env), [&] { return PidController(pid, hz); }, trial, cfg.episodes,
        std::move(settings), env.clock);
  };
  r.add_family(std::move(f));
}

}  // namespace

void add_builtin_families(Registry& registry) {
  add_qlearner(registry);
  add_dyna(registry);
}

void add_sarsa_family(Registry& registry) {
  add_sarsa(registry);
}

void add_pid_family(Registry& registry) {
  add_pid(registry);
}

}  // namespace rtmba::cli
