// SPDX-License-Identifier: MIT
#pragma once
// The registry of `rtmba run`: one entry per agent family and per environment, each with its
// name, the options it accepts (declared once, with default and range, in the registry's option
// list), what it writes on the config line and how to build it. The help text, the validation,
// the config line and the settings are all driven from here.
//
// To add an environment: one EnvEntry (registry.add_env(...), in envs.cpp for a built-in one);
// to add an agent family: one FamilyEntry (families.cpp, families_model_based.cpp); a model or
// planner of the model-based families: one choice in families_model_based.cpp. New options go
// into the same call (add_env/add_family take the options the entry introduces).

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include <rtmba/model/known_reward.hpp>

#include "cli/any_environment.hpp"
#include "cli/clock_choice.hpp"
#include "cli/run_config.hpp"
#include "cli/trial.hpp"

namespace rtmba {
struct TexploreOptions;
}

namespace rtmba::cli {

/// An option an entry accepts. `applies` (empty: always) says whether it applies to the whole
/// configuration (e.g. --lambda only with a UCT planner); if not, the option is refused with
/// "<option> applies only to <where>". `limit`, if set, is a tighter limit than the option's own
/// for this entry (--gamma below 1 for the model-based families).
struct EntryOption {
  std::string name;
  std::function<bool(const RunConfig&)> applies;
  std::string where;
  OptionLimit limit{};
};

/// An environment, built.
struct BuiltEnv {
  AnyEnvironment env;
  nlohmann::ordered_json settings;   ///< its effective parameters (the "env" of "settings")
  std::optional<double> control_hz;  ///< its control rate, for controllers that need it
  ClockChoice clock{};               ///< the clock the run uses (choose_clock)
  /// The task's own reward function, where the task knows it (the car); empty otherwise.
  /// --known-reward makes the model-based agents plan with it instead of the learned reward.
  RewardFunction known_reward{};
  /// An upper bound on the return from a state (TaskDescription::return_bound), where the task
  /// gives one (the car); empty otherwise. --initial-values bound starts UCT's cells at it.
  ReturnBound return_bound{};
};

/// One environment of `--env`.
struct EnvEntry {
  std::string name;  ///< its --env name
  std::string help;  ///< one line for the help text
  /// What agents may rely on beyond the Environment concept, e.g. "car-velocity": the car's
  /// state layout [target, velocity, throttle, brake] and pedal actions, which the PID needs.
  std::vector<std::string> traits;
  std::vector<EntryOption> options;  ///< the options it accepts
  /// Adds its fields to the config line (every option it takes, given or default).
  std::function<void(const RunConfig&, nlohmann::ordered_json&)> config_fields;
  /// Its control rate in Hz, if it has one of its own (the car's --hz): a paced clock then ticks
  /// at that rate. Empty: none (Mountain Car; a paced clock ticks at --actrate).
  std::function<std::optional<double>(const RunConfig&)> control_hz;
  /// Builds it with its own generator seeded by `seed`.
  std::function<BuiltEnv(const RunConfig&, std::uint64_t seed)> build;
};

/// One agent family of `--agent`.
struct FamilyEntry {
  std::string name;                  ///< its --agent name
  std::string help;                  ///< one line for the help text
  std::vector<EntryOption> options;  ///< the options it accepts
  std::string requires_trait;        ///< an environment trait it needs; empty: any environment
  std::string requirement;           ///< what it is, for the refusal: "the car's PID baseline"
  /// true if this configuration runs the agent as ThreadedRTMBA at --actrate Hz; empty: never.
  std::function<bool(const RunConfig&)> threaded;
  /// Whether this configuration explores with the --explore mode of that name (a preset sets
  /// --explore only there); empty: the family takes no --explore.
  std::function<bool(const RunConfig&, const std::string& explore)> explores;
  /// Adds its fields to the config line.
  std::function<void(const RunConfig&, nlohmann::ordered_json&)> config_fields;
  /// Builds trial `trial` in `env`, agent seed `seed` (split into streams as
  /// rtmba/agent/texplore.hpp documents); `settings` has "env" filled in and gets "agent".
  std::function<Trial(
      const RunConfig&, BuiltEnv env, std::uint64_t seed, int trial, nlohmann::ordered_json)>
      build;
};

struct Registry;

/// One value a preset sets: an option and its value as the command line writes it ("10",
/// "bound"); a flag's is "true" or "false", an optional option's "" leaves it unset.
struct PresetValue {
  std::string option;
  std::string text;
  /// Where the preset sets it, beyond where the option applies (empty: wherever it applies).
  std::function<bool(const Registry&, const RunConfig&)> applies{};
};

/// A named set of option values (`rtmba run --preset NAME`, Python's preset="NAME"). A preset
/// sets only the options the configuration accepts (where they apply), and an option the caller
/// sets itself keeps its value.
struct Preset {
  std::string name;
  std::string help;  ///< one line for the help text
  std::vector<PresetValue> values;
  /// Whether it is the best measured preset for this configuration, which then runs with it
  /// unless told --preset; the first preset that says so wins, else the first preset.
  std::function<bool(const Registry&, const RunConfig&)> is_default;
};

/// The agent families, environments and options of `rtmba run`.
struct Registry {
  std::vector<OptionSpec> options;  ///< every option an entry accepts, in help order
  std::vector<FamilyEntry> families;
  std::vector<EnvEntry> envs;
  std::vector<Preset> presets;  ///< the first is the fallback (paper)

  /// Adds an environment and the options it introduces.
  /// @throws std::logic_error if the name is taken, or an option it accepts is not declared.
  void add_env(EnvEntry entry, std::vector<OptionSpec> new_options = {});
  /// Adds an agent family and the options it introduces (as add_env).
  void add_family(FamilyEntry entry, std::vector<OptionSpec> new_options = {});

  /// nullptr if none.
  [[nodiscard]] const FamilyEntry* family(const std::string& name) const;
  [[nodiscard]] const EnvEntry* env(const std::string& name) const;
  [[nodiscard]] const OptionSpec* option(const std::string& name) const;
  [[nodiscard]] std::vector<std::string> family_names() const;
  [[nodiscard]] std::vector<std::string> env_names() const;
  /// The families and environments that accept `option` ("--agent qlearner or dyna").
  [[nodiscard]] std::string accepted_by(const std::string& option) const;
  /// The tighter limits entries set on `option`, for the help: "--agent texplore, rmax or
  /// modelbased: [0, 1)"; empty if none.
  [[nodiscard]] std::string narrower_limits(const std::string& option) const;

  /// Adds a preset. @throws std::logic_error if its name is taken, or a value names an
  /// undeclared option or is not a valid value of it.
  void add_preset(Preset preset);
  [[nodiscard]] const Preset* preset(const std::string& name) const;
  [[nodiscard]] std::vector<std::string> preset_names() const;

  /// Declares options that several entries share (before the entries that accept them).
  /// @throws std::logic_error if one is declared already, or a numeric option has no limit of
  /// its kind (a kInt one: within int), or its default is outside it.
  void add_options(std::vector<OptionSpec> new_options);

 private:
  void check_declared(const std::vector<EntryOption>& options, const std::string& who) const;
};

/// The built-in registry: families qlearner, dyna, texplore, rmax, modelbased, sarsa, pid,
/// savedpolicy;
/// environments mcar, car2to7, car7to2, carrandom.
Registry builtin_registry();

/// Adds the built-in environments (envs.cpp).
void add_builtin_envs(Registry& registry);
/// Adds the reference's grid domains taxi, tworooms, fourrooms, energy (envs_grid.cpp); called
/// by add_builtin_envs after mcar, whose options they share.
void add_grid_envs(Registry& registry);
/// Adds the reference's domains not built on its grid world (envs_reference.cpp), after mcar,
/// whose --stochastic and --deterministic they share.
void add_reference_envs(Registry& registry);
/// Adds the MuJoCo tasks and --env mujoco (envs_mujoco.cpp, built with the MuJoCo component
/// only); called by add_builtin_envs last.
void add_mujoco_envs(Registry& registry);
/// Adds the MuJoCo tasks' control baselines, --agent mjcontrol (envs_mujoco.cpp, with the MuJoCo
/// component only).
void add_mujoco_families(Registry& registry);
/// Adds the model-free families and the PID (families.cpp).
void add_builtin_families(Registry& registry);
/// Adds texplore, rmax and modelbased (families_model_based.cpp).
void add_model_based_families(Registry& registry);
/// Adds sarsa (families.cpp), after the model-based families, whose --lambda it shares.
void add_sarsa_family(Registry& registry);
/// Adds the car's PID baseline (families.cpp).
void add_pid_family(Registry& registry);
/// Adds savedpolicy (families_saved_policy.cpp): a --save checkpoint's agent, frozen.
void add_saved_policy_family(Registry& registry);
/// Adds the presets paper, car, car-lag and many-features (presets.cpp).
void add_builtin_presets(Registry& registry);

/// The values of a preset built on the library's TexploreOptions `o` (presets.cpp). Every such
/// preset sets the same options, the known reward, the brake's position and UCT's, so that the
/// config line's preset_values shows what each one pins (paper: the reference's values). The
/// exploration is the exception: a preset whose mode is not the default (greedy) sets --explore
/// and that mode's options (--v and --n, or --epsilon) only where the family says the
/// configuration explores that way (FamilyEntry::explores: not the tabular model's), and
/// the others leave the agent's own default (greedy for the forests, forest and m5tree; unknown
/// for the tabular model).
std::vector<PresetValue> texplore_preset_values(bool known_reward,
                                                bool brake_position,
                                                const TexploreOptions& o);

/// Which options apply_preset() may set: all, or only the environment's or the agent's (Python
/// builds the environment before the agent).
enum class PresetScope { kAll, kEnv, kAgent };

/// Applies cfg.preset (empty: the best measured one for this configuration, Preset::is_default)
/// to every option of it that the configuration accepts and that the caller did not set
/// (cfg.explicit_options, cfg.given); records the preset's name in cfg.preset and what it set in
/// cfg.preset_options. Unknown agent or environment names are left to validate().
/// @throws UsageError naming the value and the presets if cfg.preset names none.
void apply_preset(const Registry& registry, RunConfig& cfg, PresetScope scope = PresetScope::kAll);

/// The config-line key of an option, also its Python keyword and, where the agent's settings
/// record it, its settings key: "--max-depth" -> "max_depth".
std::string option_key(std::string_view option);

/// The value of `option` as the config line and the settings write it: a flag as a boolean, an
/// unset optional option as null, else its number or text.
nlohmann::ordered_json option_json(const RunConfig& cfg, std::string_view option);

/// Writes option_json() of each of `options` under its option_key() into `j`, in their order.
template <class Names>
void write_options(const RunConfig& cfg, const Names& options, nlohmann::ordered_json& j) {
  for (const auto& o : options) {
    j[option_key(o)] = option_json(cfg, o);
  }
}

/// {key: value} of the options the preset set (cfg.preset_options), as the config line writes
/// them (a flag as a boolean, an unset optional option as null).
nlohmann::ordered_json preset_values_json(const Registry& registry, const RunConfig& cfg);

/// The options every learning family shares (--nstates, --gamma, --threaded, ...), declared once
/// by builtin_registry(); `threaded` says whether the family runs threaded.
std::vector<EntryOption> learning_options(const std::function<bool(const RunConfig&)>& threaded);

/// Throws UsageError naming the value and the limit for anything out of range or inconsistent:
/// unknown names, a family that cannot run in the environment, an option given to an entry that
/// does not take it (or where it does not apply), a value out of range.
void validate(const Registry& registry, const RunConfig& cfg);

}  // namespace rtmba::cli
