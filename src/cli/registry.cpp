// SPDX-License-Identifier: MIT
#include "cli/registry.hpp"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <utility>
#include <variant>

#include "cli/clock_choice.hpp"
#include "cli/faults.hpp"
#include "cli/text.hpp"

namespace rtmba::cli {
namespace {

template <class Entry>
const Entry* find_entry(const std::vector<Entry>& entries, const std::string& name) {
  const auto it =
      std::find_if(entries.begin(), entries.end(), [&](const Entry& e) { return e.name == name; });
  return it == entries.end() ? nullptr : &*it;
}

template <class Entry>
const EntryOption* find_option(const Entry& entry, const std::string& name) {
  const auto it = std::find_if(entry.options.begin(), entry.options.end(),
                               [&](const EntryOption& o) { return o.name == name; });
  return it == entry.options.end() ? nullptr : &*it;
}

template <class Entry>
std::vector<std::string> accepting(const std::vector<Entry>& entries, const std::string& option) {
  std::vector<std::string> names;
  for (const Entry& e : entries) {
    if (find_option(e, option) != nullptr) {
      names.push_back(e.name);
    }
  }
  return names;
}

// The options every run of a learning family shares, declared once here.
std::vector<OptionSpec> shared_learning_specs() {
  return {
      OptionSpec{.name = "--nstates",
                 .kind = OptionKind::kInt,
                 .group = "Agent",
                 .help = "bins per state feature of the tabular/planning grid: one number for "
                         "every feature, or a comma-separated list of one per feature (10,20,8) "
                         "(default: the environment's own grid: 100 per feature on mcar as in "
                         "the paper; the car's grid of 0.5 m/s, 0.1 m/s and pedal levels); the "
                         "planners hold only the cells visited, so a fine grid of many features "
                         "costs memory by the cells visited, not by the grid",
                 .optional = true,
                 .limit = limits::kGridBins,
                 .list = true},
      OptionSpec{.name = "--gamma",
                 .aliases = ",--discountfactor",
                 .kind = OptionKind::kReal,
                 .group = "Agent",
                 .help = "discount factor",
                 .default_real = kDefaultGamma,
                 .limit = limits::kDiscount},
      OptionSpec{.name = "--actrate",
                 .kind = OptionKind::kReal,
                 .group = "Model-based",
                 .help = "Hz: a sequential UCT agent plans 1/actrate s per step; a paced clock "
                         "(--clock fixed or realtime; a threaded agent's default: fixed) ticks at "
                         "this rate on an environment without a control rate of its own (mcar; "
                         "the car ticks at --hz)",
                 .default_real = kDefaultActRate,
                 .limit = limits::kActRate},
      OptionSpec{.name = "--threaded",
                 .kind = OptionKind::kFlag,
                 .group = "Model-based",
                 .help = "run the agent as ThreadedRTMBA (act at once; learn and plan in "
                         "background threads), at --actrate Hz on mcar, at the car's --hz on the "
                         "car"},
      OptionSpec{.name = "--planner-threads",
                 .kind = OptionKind::kInt,
                 .group = "Model-based",
                 .help = "threaded agents: planning threads",
                 .default_integer = kDefaultPlannerThreads,
                 .limit = limits::kPlannerThreads},
      OptionSpec{.name = "--max-experiences",
                 .kind = OptionKind::kInt64,
                 .group = "Agent",
                 .help = "the most experiences the model (forest, tabular; Dyna's memory) keeps, "
                         "0: all, as in the paper; beyond, the oldest are forgotten down to 15/16 "
                         "of it (docs/models.md#bounded-memory)",
                 .default_integer = 0,
                 .limit = limits::kMaxExperiences},
  };
}

}  // namespace

std::vector<EntryOption> learning_options(const std::function<bool(const RunConfig&)>& threaded) {
  return {{"--nstates", {}, {}},
          {"--gamma", {}, {}},
          {"--threaded", {}, {}},
          {"--planner-threads", threaded, "threaded agents (--threaded or parallel-uct)"}};
}

namespace {

// Every numeric option has a limit of its kind that holds its default (a kInt one fits an int).
void check_limit_declared(const OptionSpec& s) {
  const auto fail = [&](const std::string& what) {
    throw std::logic_error("rtmba registry: option " + s.name + " " + what);
  };
  switch (s.kind) {
    case OptionKind::kInt:
    case OptionKind::kInt64: {
      const auto* l = std::get_if<Limit<std::int64_t>>(&s.limit);
      if (l == nullptr) {
        fail("is an integer without an integer limit");
      } else if (s.kind == OptionKind::kInt && (l->lo < std::numeric_limits<int>::min() ||
                                                l->hi > std::numeric_limits<int>::max())) {
        fail("is an int with a limit of " + describe(*l) + " beyond an int");
      } else if (!s.optional && !l->contains(s.default_integer)) {
        fail("has its default outside its limit " + describe(*l));
      }
      return;
    }
    case OptionKind::kReal: {
      const auto* l = std::get_if<Limit<double>>(&s.limit);
      if (l == nullptr) {
        fail("is a real without a real limit");
      } else if (!s.optional && !l->contains(s.default_real)) {
        fail("has its default outside its limit " + describe(*l));
      }
      return;
    }
    case OptionKind::kFlag:
    case OptionKind::kText:
      if (!std::holds_alternative<std::monostate>(s.limit)) {
        fail("is not a number but has a limit");
      }
      return;
  }
}

}  // namespace

void Registry::add_options(std::vector<OptionSpec> new_options) {
  for (OptionSpec& s : new_options) {
    if (option(s.name) != nullptr) {
      throw std::logic_error("rtmba registry: option " + s.name + " is declared twice");
    }
    check_limit_declared(s);
    options.push_back(std::move(s));
  }
}

void Registry::check_declared(const std::vector<EntryOption>& accepted,
                              const std::string& who) const {
  for (const EntryOption& o : accepted) {
    if (option(o.name) == nullptr) {
      throw std::logic_error("rtmba registry: " + who + " accepts " + o.name +
                             ", which no entry declares");
    }
  }
}

std::string Registry::narrower_limits(const std::string& option) const {
  // Entries with the same tighter limit are listed together: (prefix, interval) -> names.
  struct Group {
    std::string prefix;
    std::string interval;
    std::vector<std::string> names;
  };

  std::vector<Group> groups;
  const auto collect = [&](const std::string& prefix, const auto& entries) {
    for (const auto& e : entries) {
      const EntryOption* o = find_option(e, option);
      if (o == nullptr || std::holds_alternative<std::monostate>(o->limit)) {
        continue;
      }
      const std::string interval = describe_limit(o->limit);
      auto it = std::find_if(groups.begin(), groups.end(), [&](const Group& g) {
        return g.prefix == prefix && g.interval == interval;
      });
      if (it == groups.end()) {
        groups.push_back({prefix, interval, {}});
        it = groups.end() - 1;
      }
      it->names.push_back(e.name);
    }
  };
  collect("--agent", families);
  collect("--env", envs);
  std::vector<std::string> parts;
  parts.reserve(groups.size());
  for (const Group& g : groups) {
    parts.push_back(g.prefix + " " + join_or(g.names) + ": " + g.interval);
  }
  return join(parts, "; ");
}

void Registry::add_env(EnvEntry entry, std::vector<OptionSpec> new_options) {
  if (env(entry.name) != nullptr) {
    throw std::logic_error("rtmba registry: environment " + entry.name + " is registered twice");
  }
  add_options(std::move(new_options));
  check_declared(entry.options, "--env " + entry.name);
  envs.push_back(std::move(entry));
}

void Registry::add_family(FamilyEntry entry, std::vector<OptionSpec> new_options) {
  if (family(entry.name) != nullptr) {
    throw std::logic_error("rtmba registry: agent family " + entry.name + " is registered twice");
  }
  add_options(std::move(new_options));
  check_declared(entry.options, "--agent " + entry.name);
  families.push_back(std::move(entry));
}

const FamilyEntry* Registry::family(const std::string& name) const {
  return find_entry(families, name);
}

const EnvEntry* Registry::env(const std::string& name) const {
  return find_entry(envs, name);
}

const OptionSpec* Registry::option(const std::string& name) const {
  const auto it = std::find_if(options.begin(), options.end(),
                               [&](const OptionSpec& s) { return s.name == name; });
  return it == options.end() ? nullptr : &*it;
}

std::vector<std::string> Registry::family_names() const {
  std::vector<std::string> names;
  for (const FamilyEntry& f : families) {
    names.push_back(f.name);
  }
  return names;
}

std::vector<std::string> Registry::env_names() const {
  std::vector<std::string> names;
  for (const EnvEntry& e : envs) {
    names.push_back(e.name);
  }
  return names;
}

std::string Registry::accepted_by(const std::string& option) const {
  std::vector<std::string> parts;
  const auto fams = accepting(families, option);
  if (!fams.empty()) {
    parts.push_back("--agent " + join_or(fams));
  }
  const auto es = accepting(envs, option);
  if (!es.empty()) {
    parts.push_back("--env " + join_or(es));
  }
  return join_or(parts);
}

Registry builtin_registry() {
  Registry r;
  add_builtin_envs(r);
  add_fault_options(r);  // every environment above accepts the faults
  add_clock_options(r);  // and the world thread's priority
  r.add_options(shared_learning_specs());
  add_builtin_families(r);
  add_model_based_families(r);
  add_sarsa_family(r);
  add_pid_family(r);
  add_saved_policy_family(r);
#ifdef RTMBA_HAVE_MUJOCO
  add_mujoco_families(r);
#endif
  add_builtin_presets(r);
  return r;
}

namespace {

// Sets `text` (a PresetValue's) as the value of `spec` in `cfg`; throws UsageError naming the
// option if it is not a valid value of it.
void set_value(const OptionSpec& spec, const std::string& text, RunConfig& cfg) {
  OptionValue& v = cfg.values.at(spec.name);
  const auto mark = [&](bool on) {
    if (on) {
      cfg.given.insert(spec.name);
    } else {
      cfg.given.erase(spec.name);
    }
  };
  switch (spec.kind) {
    case OptionKind::kFlag:
      if (text != "true" && text != "false") {
        throw UsageError(spec.name + " is '" + text + "', expected true or false");
      }
      v.flag = text == "true";
      mark(v.flag);
      return;
    case OptionKind::kInt:
    case OptionKind::kInt64:
    case OptionKind::kReal:
      if (text.empty()) {
        if (!spec.optional) {
          throw UsageError(spec.name + " has a default and cannot be left unset");
        }
        mark(false);
        return;
      }
      parse_option(spec, text, v);
      mark(true);
      check_value(cfg, spec);
      return;
    case OptionKind::kText:
      v.text = text;
      mark(true);
      check_value(cfg, spec);
      return;
  }
}

}  // namespace

void Registry::add_preset(Preset p) {
  if (preset(p.name) != nullptr) {
    throw std::logic_error("rtmba registry: preset " + p.name + " is registered twice");
  }
  RunConfig scratch = default_config(options);
  for (const PresetValue& v : p.values) {
    const OptionSpec* spec = option(v.option);
    if (spec == nullptr) {
      throw std::logic_error("rtmba registry: preset " + p.name + " sets " + v.option +
                             ", which no entry declares");
    }
    try {
      set_value(*spec, v.text, scratch);
    } catch (const UsageError& e) {
      throw std::logic_error("rtmba registry: preset " + p.name + ": " + e.what());
    }
  }
  presets.push_back(std::move(p));
}

const Preset* Registry::preset(const std::string& name) const {
  return find_entry(presets, name);
}

std::vector<std::string> Registry::preset_names() const {
  std::vector<std::string> names;
  for (const Preset& p : presets) {
    names.push_back(p.name);
  }
  return names;
}

std::string option_key(std::string_view option) {
  std::string k(option.substr(0, 2) == "--" ? option.substr(2) : option);
  std::replace(k.begin(), k.end(), '-', '_');
  return k;
}

nlohmann::ordered_json option_json(const RunConfig& cfg, std::string_view option) {
  const std::string name(option);
  const OptionValue& v = cfg.value(name);
  if (v.optional && !cfg.has(name)) {
    return nullptr;
  }
  switch (v.kind) {
    case OptionKind::kFlag:
      return cfg.flag(name);
    case OptionKind::kInt:
    case OptionKind::kInt64:
      if (!v.integers.empty()) {
        return v.integers;
      }
      return v.integer;
    case OptionKind::kReal:
      return v.real;
    case OptionKind::kText:
      return v.text;
  }
  return nullptr;
}

void apply_preset(const Registry& registry, RunConfig& cfg, PresetScope scope) {
  const FamilyEntry* family = registry.family(cfg.agent);
  const EnvEntry* env = registry.env(cfg.env);
  const Preset* chosen = nullptr;
  if (!cfg.preset.empty()) {
    chosen = registry.preset(cfg.preset);
    if (chosen == nullptr) {
      throw UsageError("--preset is '" + cfg.preset + "', expected one of " +
                       join(registry.preset_names()));
    }
  } else if (!registry.presets.empty()) {
    chosen = &registry.presets.front();
    for (const Preset& p : registry.presets) {
      if (p.is_default && p.is_default(registry, cfg)) {
        chosen = &p;
        break;
      }
    }
  }
  if (chosen == nullptr) {
    return;
  }
  cfg.preset = chosen->name;
  for (const PresetValue& pv : chosen->values) {
    if (cfg.explicit_options.count(pv.option) > 0 || cfg.has(pv.option) ||
        std::find(cfg.preset_options.begin(), cfg.preset_options.end(), pv.option) !=
            cfg.preset_options.end()) {
      continue;
    }
    const EntryOption* o = nullptr;
    if (scope != PresetScope::kEnv && family != nullptr) {
      o = find_option(*family, pv.option);
    }
    if (o == nullptr && scope != PresetScope::kAgent && env != nullptr) {
      o = find_option(*env, pv.option);
    }
    if (o == nullptr || (o->applies && !o->applies(cfg)) ||
        (pv.applies && !pv.applies(registry, cfg))) {
      continue;
    }
    set_value(*registry.option(pv.option), pv.text, cfg);
    cfg.preset_options.push_back(pv.option);
  }
}

nlohmann::ordered_json preset_values_json(const Registry& /*registry*/, const RunConfig& cfg) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  write_options(cfg, cfg.preset_options, j);
  return j;
}

void validate(const Registry& registry, const RunConfig& cfg) {
  const FamilyEntry* family = registry.family(cfg.agent);
  if (family == nullptr) {
    throw UsageError("--agent is '" + cfg.agent + "', expected one of " +
                     join(registry.family_names()));
  }
  const EnvEntry* env = registry.env(cfg.env);
  if (env == nullptr) {
    throw UsageError("--env is '" + cfg.env + "', expected one of " + join(registry.env_names()));
  }
  if (!family->requires_trait.empty() && std::find(env->traits.begin(), env->traits.end(),
                                                   family->requires_trait) == env->traits.end()) {
    std::vector<std::string> able;
    for (const EnvEntry& e : registry.envs) {
      if (std::find(e.traits.begin(), e.traits.end(), family->requires_trait) != e.traits.end()) {
        able.push_back(e.name);
      }
    }
    throw UsageError("--agent " + family->name + " is " + family->requirement +
                     ": expected --env " + join_or(able) + ", got --env " + env->name);
  }
  // Choices first: the other checks depend on the model and planner chosen.
  for (const OptionSpec& spec : registry.options) {
    if (spec.kind == OptionKind::kText && find_option(*family, spec.name) != nullptr) {
      check_value(cfg, spec);
    }
  }
  // Every value within its limit (the entry's tighter one where it sets one) before the checks
  // that combine them: the clock's tick rate is the product of two.
  for (const OptionSpec& spec : registry.options) {
    const EntryOption* o = find_option(*family, spec.name);
    if (o == nullptr) {
      o = find_option(*env, spec.name);
    }
    check_value(cfg, spec, o != nullptr ? o->limit : OptionLimit{});
  }
  const ClockChoice clock = choose_clock(registry, cfg);
  // A paced clock on an environment without a control rate of its own ticks at --actrate, for
  // every agent.
  const bool actrate_paces = clock.kind != ClockChoice::Kind::kLockstep && !env->control_hz;
  for (const OptionSpec& spec : registry.options) {
    // An option set off (--flag=false) is refused where it does not apply, as one set on.
    const bool set = cfg.has(spec.name) || cfg.explicit_options.count(spec.name) > 0;
    if (!set || (spec.name == "--actrate" && actrate_paces)) {
      continue;
    }
    const EntryOption* o = find_option(*family, spec.name);
    if (o == nullptr) {
      o = find_option(*env, spec.name);
    }
    if (o == nullptr) {
      throw UsageError(spec.name + " applies only to " + registry.accepted_by(spec.name) +
                       " (got --agent " + cfg.agent + " --env " + cfg.env + ")");
    }
    if (o->applies && !o->applies(cfg)) {
      throw UsageError(spec.name + " applies only to " + o->where + " (got --agent " + cfg.agent +
                       " --env " + cfg.env + ")");
    }
  }
  check_experiment(cfg);
}

}  // namespace rtmba::cli
