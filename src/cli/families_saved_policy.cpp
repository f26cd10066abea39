// SPDX-License-Identifier: MIT
// `--agent savedpolicy --filename FILE` (the reference's SavedPolicy agent, with rtmba's
// checkpoints): the agent of an `rtmba run --save` checkpoint, rebuilt from the options the
// checkpoint records and loaded, acting greedily (its planner's best_action) and learning
// nothing (docs/checkpoints.md#saved-policies).
#include <array>
#include <cstdint>
#include <exception>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include <rtmba/agent/checkpoint.hpp>
#include <rtmba/agent/texplore.hpp>
#include <rtmba/util/binary_io.hpp>

#include "cli/registry.hpp"
#include "cli/run_checkpoint.hpp"
#include "cli/text.hpp"
#include "cli/trial.hpp"

namespace rtmba::cli {
namespace {

// A trained agent, frozen: every action is its planner's greedy one, and nothing it is told
// (seeds, rewards, states) reaches it.
class FrozenPolicy {
 public:
  explicit FrozenPolicy(std::shared_ptr<const AnyAgent> trained) : trained_(std::move(trained)) {}

  void seed(std::span<const Experience> /*seeds*/) {}

  Action first_action(const State& s) { return act(s); }

  Action next_action(double /*reward*/, const State& s) { return act(s); }

  void last_action(double /*reward*/) {}

  [[nodiscard]] Stats stats() const {
    return Stats{{"greedy_actions", static_cast<double>(actions_)}};
  }

 private:
  Action act(const State& s) {
    const Action a = trained_->greedy_action(s);
    ++actions_;
    return a;
  }

  std::shared_ptr<const AnyAgent> trained_;
  std::int64_t actions_ = 0;
};

// The configuration the checkpoint's run had: this run's, with the agent family and every
// option the checkpoint's configuration line records.
RunConfig trained_config(const Registry& registry,
                         const RunConfig& now,
                         const nlohmann::ordered_json& identity,
                         const std::string& context) {
  RunConfig cfg = now;
  cfg.agent = identity.value("agent", std::string());
  cfg.given.clear();
  cfg.explicit_options.clear();
  for (const OptionSpec& spec : registry.options) {
    const std::string key = option_key(spec.name);
    if (!identity.contains(key) || identity.at(key).is_null()) {
      continue;
    }
    const nlohmann::ordered_json& v = identity.at(key);
    OptionValue& value = cfg.values.at(spec.name);
    const bool ok = spec.kind == OptionKind::kFlag   ? v.is_boolean()
                    : spec.kind == OptionKind::kText ? v.is_string()
                    : spec.kind == OptionKind::kReal ? v.is_number()
                                                     : v.is_number_integer();
    if (!ok) {
      std::string message = context;
      message += ": its " + key + " is " + v.dump() + ", not a value of " + spec.name;
      throw UsageError(message);
    }
    switch (spec.kind) {
      case OptionKind::kFlag:
        value.flag = v.get<bool>();
        if (value.flag) {
          cfg.given.insert(spec.name);
        }
        continue;
      case OptionKind::kInt:
      case OptionKind::kInt64:
        value.integer = v.get<std::int64_t>();
        break;
      case OptionKind::kReal:
        value.real = v.get<double>();
        break;
      case OptionKind::kText:
        value.text = v.get<std::string>();
        break;
    }
    cfg.given.insert(spec.name);
  }
  return cfg;
}

Trial build_saved_policy(const RunConfig& cfg,
                         BuiltEnv env,
                         std::uint64_t /*seed*/,
                         int trial,
                         nlohmann::ordered_json settings) {
  const std::string& file = cfg.text("--filename");
  if (file.empty()) {
    throw UsageError(
        "--agent savedpolicy needs --filename FILE, a checkpoint `rtmba run --save` "
        "wrote");
  }
  const std::string context = "--filename " + file;
  RunCheckpoint saved;
  CheckpointInfo info;
  try {
    saved = decode(read_file(file, kMaxCheckpointBytes), context);
    info = checkpoint_info(saved.agent, context + ": agent checkpoint");
  } catch (const std::exception& e) {  // CheckpointError, or the file cannot be read
    const std::string what = e.what();
    throw UsageError(what.rfind(context, 0) == 0 ? what : context + ": " + what);
  }
  const std::string trained_env = saved.identity.value("env", std::string());
  if (trained_env != cfg.env) {
    throw UsageError(context + " is a checkpoint of --env " + trained_env +
                     ", but this run is --env " + cfg.env + " (act in the environment it learned)");
  }
  const std::string family = saved.identity.value("agent", std::string());
  const Registry registry = builtin_registry();
  const FamilyEntry* entry = registry.family(family);
  if (entry == nullptr || family == "savedpolicy" || family == "pid") {
    throw UsageError(context + " is a checkpoint of --agent '" + family +
                     "', expected a learning agent (" + join(registry.family_names(), ", ") +
                     " but savedpolicy and pid)");
  }
  const RunConfig trained = trained_config(registry, cfg, saved.identity, context);
  nlohmann::ordered_json inner_settings = settings;
  const ClockChoice clock = env.clock;
  // The agent seed the checkpoint's trial was built with (the checkpoint refuses any other).
  const std::uint64_t trained_seed =
      trial_seeds(saved.identity.value("seed", std::uint64_t{0}), static_cast<int>(saved.trial))
          .agent;
  Trial inner =
      entry->build(trained, std::move(env), trained_seed, trial, std::move(inner_settings));
  if (!inner.agent->has_greedy_policy()) {
    throw UsageError(context + " holds a " + info.agent + " agent of --planner " +
                     saved.identity.value("planner", std::string()) +
                     ", whose states carry its action history; savedpolicy acts from a planner "
                     "over the environment's own states (train without --planner delayed-uct "
                     "or delayed-parallel-uct)");
  }
  try {
    inner.agent->restore(saved.agent, context);
  } catch (const std::exception& e) {
    throw UsageError(e.what());
  }
  settings["agent"] = {{"type", "FrozenPolicy"},
                       {"filename", file},
                       {"trained_agent", family},
                       {"trained_episodes", saved.episodes},
                       {"trained", inner.settings.at("agent")}};
  Trial t;
  t.env = inner.env;
  auto make_frozen = [trained = std::shared_ptr<const AnyAgent>(inner.agent)] {
    return FrozenPolicy(trained);
  };
  t.agent = std::make_shared<AgentBox<FrozenPolicy>>(make_frozen);
  t.clock = clock;
  t.settings = std::move(settings);
  t.run = [env_ptr = t.env, agent = t.agent, trial, episodes = cfg.episodes,
           clock](const TrialHooks& hooks) {
    RunnerConfig rc{episodes, trial, std::nullopt, true};
    rc.stop = hooks.stop;
    return agent->run(*env_ptr, rc, hooks, clock);
  };
  return t;
}

}  // namespace

void add_saved_policy_family(Registry& registry) {
  FamilyEntry f;
  f.name = "savedpolicy";
  f.help = "act greedily from the agent of a --save checkpoint (--filename), learning nothing";
  f.options = {{"--filename", {}, {}}};
  f.config_fields = [](const RunConfig& cfg, nlohmann::ordered_json& j) {
    write_options(cfg, std::array<std::string_view, 1>{"--filename"}, j);
  };
  f.build = build_saved_policy;
  registry.add_family(std::move(f),
                      {OptionSpec{.name = "--filename",
                                  .aliases = ",--policy",
                                  .kind = OptionKind::kText,
                                  .group = "Agent",
                                  .help = "savedpolicy: the `rtmba run --save` checkpoint whose "
                                          "agent it acts from"}});
}

}  // namespace rtmba::cli
