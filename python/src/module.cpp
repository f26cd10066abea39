// SPDX-License-Identifier: MIT
// The Python module `rtmba`: the environments and agent families of the `rtmba run` registry
// (with the same option names, defaults and checks), the agents' protocol calls, and rtmba.run(),
// which runs episodes of an agent in a built-in environment or in any Python object with the
// Gymnasium API, under the CLI's three clock policies, and returns the CLI's episode records.
//
// The GIL: every call that does work in C++ (an agent's calls, its construction, a run) releases
// it; the agents' background threads never see a Python object; a Python environment is called
// on the thread that called rtmba.run(), which takes the GIL for each call (py_env.hpp).
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include <rtmba/agent/checkpoint.hpp>
#include <rtmba/agent/texplore.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/experiment/runner.hpp>
#include <rtmba/version.hpp>

#include "cli/faults.hpp"
#include "cli/output.hpp"
#include "cli/registry.hpp"
#include "cli/text.hpp"
#include "cli/trial.hpp"
#include "py_env.hpp"
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

namespace rtmba::python {
namespace {

using Json = nlohmann::ordered_json;

/// The name a Python environment has in the registry (validation and messages).
constexpr const char* kPythonEnvName = "python";
/// The keyword of make_env and make_agent that names a preset (`rtmba run --preset`).
constexpr const char* kPresetKeyword = "preset";

// An environment that only describes a task (a Python environment's spaces) to the registry's
// agent builders; nothing ever steps it.
class DescribedEnv {
 public:
  explicit DescribedEnv(PyEnvSpec spec) : spec_(std::move(spec)) {}

  [[nodiscard]] State sensation() const { return spec_.bounds.min; }

  double apply(Action /*a*/) {
    throw std::logic_error("rtmba: a described environment is never stepped");
  }

  [[nodiscard]] bool terminal() const { return false; }

  void reset() {}

  [[nodiscard]] int num_actions() const { return spec_.num_actions; }

  [[nodiscard]] FeatureBounds bounds() const { return spec_.bounds; }

  [[nodiscard]] RewardRange reward_range() const { return spec_.rewards; }

  [[nodiscard]] int max_steps() const { return kNoStepCap; }

  std::vector<Experience> seed_experiences() { return {}; }

 private:
  PyEnvSpec spec_;
};

// The registry of `rtmba run` plus an entry for Python environments (no options of its own, no
// control rate: a paced clock ticks at --actrate or rtmba.run(hz=...)).
const cli::Registry& registry() {
  static const cli::Registry r = [] {
    cli::Registry reg = cli::builtin_registry();
    cli::EnvEntry e;
    e.name = kPythonEnvName;
    e.help = "a Python environment with the Gymnasium API";
    e.config_fields = [](const cli::RunConfig&, Json&) {};
    e.build = [](const cli::RunConfig&, std::uint64_t) -> cli::BuiltEnv {
      throw std::logic_error("rtmba: a Python environment is built in Python");
    };
    reg.add_env(std::move(e));
    return reg;
  }();
  return r;
}

py::object to_python(const Json& j) {
  switch (j.type()) {
    case Json::value_t::null:
      return py::none();
    case Json::value_t::boolean:
      return py::bool_(j.get<bool>());
    case Json::value_t::number_integer:
      return py::int_(j.get<std::int64_t>());
    case Json::value_t::number_unsigned:
      return py::int_(j.get<std::uint64_t>());
    case Json::value_t::number_float:
      return py::float_(j.get<double>());
    case Json::value_t::string:
      return py::str(j.get<std::string>());
    case Json::value_t::array: {
      py::list l;
      for (const Json& x : j) {
        l.append(to_python(x));
      }
      return l;
    }
    case Json::value_t::object: {
      py::dict d;
      for (const auto& [k, v] : j.items()) {
        d[py::str(k)] = to_python(v);
      }
      return d;
    }
    case Json::value_t::binary:
    case Json::value_t::discarded:
      break;
  }
  return py::none();
}

py::dict stats_dict(const Stats& s) {
  py::dict d;
  for (const auto& [k, v] : s) {
    d[py::str(k)] = v;
  }
  return d;
}

std::string option_name(const std::string& keyword) {
  std::string n = "--" + keyword;
  for (char& c : n) {
    c = c == '_' ? '-' : c;
  }
  return n;
}

// The keyword of an option: its config-line key ("--max-depth" -> "max_depth").
std::string keyword_name(const std::string& option) {
  return cli::option_key(option);
}

bool entry_takes(const std::vector<cli::EntryOption>& accepted, const std::string& option) {
  for (const cli::EntryOption& o : accepted) {
    if (o.name == option) {
      return true;
    }
  }
  return false;
}

// Sets the keyword options `kwargs` on `cfg`, each one an option `entry` accepts; `who` names
// the call in messages. Throws std::invalid_argument naming the keyword and the limit.
void set_options(cli::RunConfig& cfg,
                 const std::string& entry_name,
                 const std::vector<cli::EntryOption>& accepted,
                 const py::kwargs& kwargs,
                 const std::string& who) {
  const cli::Registry& reg = registry();
  for (const auto& [key, value] : kwargs) {
    const auto keyword = key.cast<std::string>();
    if (keyword == kPresetKeyword) {
      continue;  // take_preset()
    }
    const std::string name = option_name(keyword);
    const cli::OptionSpec* spec = reg.option(name);
    if (spec == nullptr) {
      std::string known;
      for (const cli::EntryOption& o : accepted) {
        known += (known.empty() ? "" : ", ") + keyword_name(o.name);
      }
      throw std::invalid_argument(who + ": unknown option " + keyword + " (" + name +
                                  "), expected one of " + known);
    }
    if (!entry_takes(accepted, name)) {
      throw std::invalid_argument(who + ": " + keyword + " (" + name + ") applies only to " +
                                  reg.accepted_by(name) + ", not to " + entry_name);
    }
    cli::OptionValue& v = cfg.values.at(name);
    cfg.explicit_options.insert(name);
    const std::string got = std::string(py::repr(value));
    const auto refuse = [&](const char* expected) {
      return std::invalid_argument(who + ": " + keyword + " is " + got + ", expected " + expected);
    };
    switch (spec->kind) {
      case cli::OptionKind::kFlag:
        if (!py::isinstance<py::bool_>(value)) {
          throw refuse("True or False");
        }
        v.flag = value.cast<bool>();
        if (v.flag) {
          cfg.given.insert(name);
        } else {
          cfg.given.erase(name);
        }
        continue;
      case cli::OptionKind::kInt:
      case cli::OptionKind::kInt64:
        v.integers.clear();
        if (spec->list && (py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value))) {
          // One value per feature (nstates=[10, 20, 8]); each checked as a single value.
          std::vector<std::int64_t> values;
          for (const py::handle item : value) {
            if (py::isinstance<py::bool_>(item) || !py::isinstance<py::int_>(item)) {
              throw refuse("an int or a list of ints");
            }
            try {
              v.integer = item.cast<std::int64_t>();
            } catch (const py::cast_error&) {
              throw refuse("ints that fit 64 bits");
            }
            cfg.given.insert(name);
            cli::check_value(cfg, *spec);
            values.push_back(v.integer);
          }
          if (values.empty()) {
            throw refuse("an int or a non-empty list of ints");
          }
          v.integer = values.front();
          if (values.size() > 1) {
            v.integers = std::move(values);
          }
          break;
        }
        if (py::isinstance<py::bool_>(value) || !py::isinstance<py::int_>(value)) {
          throw refuse(spec->list ? "an int or a list of ints" : "an int");
        }
        try {
          v.integer = value.cast<std::int64_t>();
        } catch (const py::cast_error&) {
          throw refuse("an int that fits 64 bits");
        }
        break;
      case cli::OptionKind::kReal:
        if (py::isinstance<py::bool_>(value) ||
            !(py::isinstance<py::float_>(value) || py::isinstance<py::int_>(value))) {
          throw refuse("a number");
        }
        v.real = value.cast<double>();
        break;
      case cli::OptionKind::kText:
        if (!py::isinstance<py::str>(value)) {
          throw refuse("a str");
        }
        v.text = value.cast<std::string>();
        break;
    }
    cfg.given.insert(name);
    cli::check_value(cfg, *spec);
  }
  for (const cli::OptionSpec& spec : reg.options) {
    if (!spec.excludes.empty() && cfg.has(spec.name) && cfg.has(spec.excludes)) {
      throw std::invalid_argument(who + ": " + keyword_name(spec.name) + " and " +
                                  keyword_name(spec.excludes) + " exclude each other");
    }
  }
}

// The preset="NAME" keyword of make_env and make_agent, if given; throws unless it is a str.
std::optional<std::string> take_preset(const py::kwargs& kwargs, const std::string& who) {
  if (!kwargs.contains(kPresetKeyword)) {
    return std::nullopt;
  }
  const py::object value = kwargs[kPresetKeyword];
  if (!py::isinstance<py::str>(value)) {
    throw std::invalid_argument(who + ": preset is " + std::string(py::repr(value)) +
                                ", expected a str, one of " + cli::join(registry().preset_names()));
  }
  return value.cast<std::string>();
}

// Applies cfg.preset (cli::apply_preset) to the options of `scope`; its UsageError becomes a
// ValueError starting with `who`.
void apply_preset(cli::RunConfig& cfg, cli::PresetScope scope, const std::string& who) {
  try {
    cli::apply_preset(registry(), cfg, scope);
  } catch (const cli::UsageError& e) {
    throw std::invalid_argument(who + ": " + e.what());
  }
}

std::uint64_t checked_seed(long long seed, int trial, const std::string& who) {
  if (seed < 0) {
    throw std::invalid_argument(who + ": seed is " + std::to_string(seed) + ", expected >= 0");
  }
  if (trial < 0) {
    throw std::invalid_argument(who + ": trial is " + std::to_string(trial) + ", expected >= 0");
  }
  return static_cast<std::uint64_t>(seed);
}

// ---- environments -------------------------------------------------------------------------------

/// A built-in environment (Mountain Car, the car tasks) with a Gymnasium-style API of its own.
struct BuiltinEnv {
  std::string name;
  cli::RunConfig cfg;  // its options (cfg.env = name)
  std::uint64_t seed = 0;
  int trial = 0;
  std::shared_ptr<cli::AnyEnvironment> env;
  Json settings;
  std::optional<double> control_hz;
  int steps = 0;  // steps of the episode in progress

  void build(std::uint64_t experiment_seed) {
    const cli::EnvEntry& entry = *registry().env(name);
    seed = experiment_seed;
    const std::uint64_t env_seed = cli::env_seed_of(cfg, seed, trial);
    cli::BuiltEnv b = entry.build(cfg, env_seed);
    cli::add_faults(cfg, b, env_seed);  // sensor_noise, obs_delay, drop_rate (docs/faults.md)
    env = std::make_shared<cli::AnyEnvironment>(std::move(b.env));
    settings = std::move(b.settings);
    control_hz = b.control_hz;
    steps = 0;
  }
};

BuiltinEnv make_env(const std::string& name, long long seed, int trial, const py::kwargs& kwargs) {
  const cli::Registry& reg = registry();
  const cli::EnvEntry* entry = reg.env(name);
  if (entry == nullptr || name == kPythonEnvName) {
    std::vector<std::string> names = reg.env_names();
    names.pop_back();  // the Python entry, registered last
    throw std::invalid_argument("make_env: environment is '" + name + "', expected one of " +
                                cli::join(names));
  }
  BuiltinEnv e;
  e.name = name;
  e.cfg = cli::default_config(reg.options);
  e.cfg.env = name;
  e.trial = trial;
  set_options(e.cfg, name, entry->options, kwargs, "make_env");
  // A preset given here sets the environment's part (the car's brake position); make_agent
  // applies the agent's part of the same preset.
  if (const auto preset = take_preset(kwargs, "make_env")) {
    e.cfg.preset = *preset;
    apply_preset(e.cfg, cli::PresetScope::kEnv, "make_env");
  }
  const py::gil_scoped_release nogil;
  e.build(checked_seed(seed, trial, "make_env"));
  return e;
}

// ---- agents -------------------------------------------------------------------------------------

/// An agent of a family of the registry.
struct PyAgent {
  std::string family;
  cli::RunConfig cfg;  // its options (cfg.agent = family; cfg.env = what it was made for)
  std::shared_ptr<cli::AnyAgent> agent;
  Json settings;
  bool threaded = false;
  PyEnvSpec spec;   // the task it was made for
  std::mutex busy;  // held by the protocol calls and runs: one at a time (see lock())

  /// Holds `busy` for a call; throws if another thread's call or a run holds it.
  [[nodiscard]] std::unique_lock<std::mutex> lock(const char* what) {
    std::unique_lock<std::mutex> l(busy, std::try_to_lock);
    if (!l) {
      throw std::runtime_error(std::string("rtmba.Agent.") + what +
                               ": the agent is busy in another call (another thread or "
                               "rtmba.run); an agent takes one call at a time");
    }
    return l;
  }

  [[nodiscard]] State state(const py::handle& obs, const char* what) const {
    State s = to_state(obs, what);
    if (s.size() != spec.bounds.min.size()) {
      throw std::invalid_argument(std::string("rtmba.Agent.") + what + ": the observation has " +
                                  std::to_string(s.size()) + " features, expected " +
                                  std::to_string(spec.bounds.min.size()));
    }
    return s;
  }
};

std::unique_ptr<PyAgent> make_agent(const std::string& family,
                                    const py::object& env,
                                    long long seed,
                                    int trial,
                                    const py::object& reward_range,
                                    const py::kwargs& kwargs) {
  const cli::Registry& reg = registry();
  const cli::FamilyEntry* entry = reg.family(family);
  if (entry == nullptr) {
    throw std::invalid_argument("make_agent: agent family is '" + family + "', expected one of " +
                                cli::join(reg.family_names()));
  }
  const std::uint64_t experiment_seed = checked_seed(seed, trial, "make_agent");
  auto a = std::make_unique<PyAgent>();
  a->family = family;
  std::optional<cli::BuiltEnv> built;
  if (py::isinstance<BuiltinEnv>(env)) {
    const auto& b = env.cast<const BuiltinEnv&>();
    if (!reward_range.is_none()) {
      throw std::invalid_argument(
          "make_agent: reward_range applies only to a Python "
          "environment; " +
          b.name + " has its own");
    }
    a->cfg = b.cfg;
    set_options(a->cfg, family, entry->options, kwargs, "make_agent");
    a->cfg.agent = family;
    if (const auto preset = take_preset(kwargs, "make_agent")) {
      a->cfg.preset = *preset;
    }
    apply_preset(a->cfg, cli::PresetScope::kAgent, "make_agent");
    cli::validate(reg, a->cfg);
    // A twin of the environment (same options and seed) for the builder, which keeps it.
    built = reg.env(b.name)->build(a->cfg, cli::env_seed_of(b.cfg, b.seed, b.trial));
    a->spec = PyEnvSpec{built->env.bounds(), built->env.reward_range(), built->env.num_actions()};
  } else {
    a->spec = describe_py_env(env, reward_range);
    a->cfg = cli::default_config(reg.options);
    a->cfg.env = kPythonEnvName;
    set_options(a->cfg, family, entry->options, kwargs, "make_agent");
    a->cfg.agent = family;
    a->cfg.preset = take_preset(kwargs, "make_agent").value_or("");
    apply_preset(a->cfg, cli::PresetScope::kAgent, "make_agent");
    cli::validate(reg, a->cfg);
    built = cli::BuiltEnv{cli::AnyEnvironment(DescribedEnv(a->spec)), Json::object(), std::nullopt};
  }
  a->threaded = entry->threaded && entry->threaded(a->cfg);
  const TrialSeeds seeds = trial_seeds(experiment_seed, trial);
  Json settings = {{"agent_seed", seeds.agent}};
  {
    const py::gil_scoped_release nogil;
    cli::Trial t = entry->build(a->cfg, std::move(*built), seeds.agent, trial, std::move(settings));
    a->agent = t.agent;
    a->settings = std::move(t.settings["agent"]);
  }
  return a;
}

py::dict health_dict(const PyAgent& a) {
  const std::optional<ThreadedHealth> h = a.agent->health();
  py::dict d;
  d["threaded"] = a.threaded;
  if (!h) {
    d["ok"] = true;
    d["running"] = false;
    return d;
  }
  d["ok"] = h->ok();
  d["running"] = h->running;
  d["background_errors"] = h->background_errors;
  d["experiences_dropped"] = h->experiences_dropped;
  d["last_error"] = h->last_error;
  d["priority_error"] = h->priority_error;
  return d;
}

std::vector<Experience> experiences(const PyAgent& a, const py::iterable& items) {
  std::vector<Experience> out;
  for (const py::handle item : items) {
    const auto t = py::reinterpret_borrow<py::tuple>(item);
    if (!py::isinstance<py::tuple>(item) || t.size() != 5) {
      throw std::invalid_argument("rtmba.Agent.seed: an experience is " +
                                  std::string(py::repr(item)) +
                                  ", expected (state, action, reward, next_state, terminal)");
    }
    Experience e;
    e.state = a.state(t[0], "seed");
    e.action = t[1].cast<Action>();
    e.reward = t[2].cast<double>();
    e.next = a.state(t[3], "seed");
    e.terminal = t[4].cast<bool>();
    out.push_back(std::move(e));
  }
  return out;
}

// ---- checkpoints --------------------------------------------------------------------------------

/// A file that cannot be read or written (rtmba::read_file, rtmba::atomic_write_file): OSError.
class FileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Runs the file operation `f`; its std::runtime_error (not a CheckpointError) becomes FileError.
template <class F>
auto file_op(F&& f) {
  try {
    return std::forward<F>(f)();
  } catch (const CheckpointError&) {
    throw;
  } catch (const std::runtime_error& e) {
    throw FileError(e.what());
  }
}

/// Throws TypeError (as pickle does for an object it cannot pickle) unless `a` can be
/// checkpointed.
void require_checkpointable(const PyAgent& a, const char* what) {
  if (!a.agent->checkpointable()) {
    throw py::type_error(std::string("rtmba.Agent.") + what + ": a " +
                         (a.threaded ? "threaded " : "") + a.family + " agent (" +
                         a.settings.value("type", std::string("?")) +
                         ") cannot be checkpointed (see docs/checkpoints.md for the agents that "
                         "can)");
  }
}

/// The bytes of a bytes-like object (bytes, bytearray, a contiguous memoryview), copied so that
/// the GIL can be released while they are read.
std::vector<std::uint8_t> buffer_bytes(const py::buffer& b, const char* what) {
  const py::buffer_info info = b.request();
  if (info.itemsize != 1 || info.ndim != 1 || (info.size > 1 && info.strides[0] != 1)) {
    throw std::invalid_argument(std::string(what) + ": the checkpoint is a buffer of " +
                                std::to_string(info.ndim) + " dimensions and " +
                                std::to_string(info.itemsize) +
                                "-byte items, expected bytes (a contiguous buffer of bytes)");
  }
  const auto* p = static_cast<const std::uint8_t*>(info.ptr);
  return {p, p + info.size};
}

py::dict info_dict(const CheckpointInfo& i) {
  py::dict d;
  d["format_version"] = i.format_version;
  d["library_version"] = i.library_version;
  d["agent"] = i.agent;
  d["model"] = i.model;
  d["planner"] = i.planner;
  d["num_features"] = i.num_features;
  d["num_actions"] = i.num_actions;
  d["payload_bytes"] = i.payload_bytes;
  return d;
}

// ---- rtmba.run ----------------------------------------------------------------------------------

// The clock of a run: the CLI's choice (choose_clock) for the agent's options in this
// environment, with rtmba.run's clock, speedup and hz.
cli::ClockChoice run_clock(const PyAgent& agent,
                           const BuiltinEnv* builtin,
                           const std::optional<std::string>& clock,
                           const std::optional<double>& speedup,
                           const std::optional<double>& hz) {
  const cli::Registry& reg = registry();
  cli::RunConfig cfg = agent.cfg;
  cfg.env = builtin != nullptr ? builtin->name : kPythonEnvName;
  if (builtin != nullptr) {
    for (const cli::EntryOption& o : reg.env(builtin->name)->options) {
      cfg.values[o.name] = builtin->cfg.value(o.name);
      if (builtin->cfg.has(o.name)) {
        cfg.given.insert(o.name);
      } else {
        cfg.given.erase(o.name);
      }
    }
  }
  cfg.clock = clock.value_or("");
  if (speedup) {
    cfg.speedup = *speedup;
    cfg.speedup_given = true;
  }
  cli::ClockChoice c = cli::choose_clock(reg, cfg);
  if (builtin != nullptr) {  // make_env's period_jitter, from a stream of its seed
    c.jitter_seed = rtmba::derive_seed(
        cli::env_seed_of(builtin->cfg, builtin->seed, builtin->trial), cli::kJitterSeedStream);
  }
  if (hz) {
    if (c.kind == cli::ClockChoice::Kind::kLockstep) {
      throw std::invalid_argument(
          "run: hz applies only to a paced clock (fixed or realtime), "
          "got clock lockstep");
    }
    if (builtin != nullptr && builtin->control_hz) {
      throw std::invalid_argument(
          "run: hz applies only to an environment without a control "
          "rate of its own; " +
          builtin->name + " runs at its hz option (" + cli::str(*builtin->control_hz) + " Hz)");
    }
    if (!(*hz > 0.0 && *hz * c.speedup <= kMaxClockHz)) {
      throw std::invalid_argument("run: hz is " + cli::str(*hz) + " at speedup " +
                                  cli::str(c.speedup) +
                                  ", expected 0 < hz * speedup <= " + cli::str(kMaxClockHz));
    }
    c.hz = *hz;
  }
  return c;
}

py::dict record_dict(const EpisodeRecord& r, bool truncated) {
  py::dict d = to_python(cli::episode_json(r));
  d["truncated"] = truncated;
  d["stopped"] = r.stopped && !truncated;
  return d;
}

py::list run(const py::object& env,
             PyAgent& agent,
             int episodes,
             const std::optional<std::string>& clock,
             const std::optional<double>& speedup,
             const std::optional<double>& hz,
             const std::optional<int>& max_steps,
             const py::object& seed,
             int trial,
             bool seed_agent,
             const py::object& on_episode) {
  if (episodes < 0) {
    throw std::invalid_argument("run: episodes is " + std::to_string(episodes) + ", expected >= 0");
  }
  if (max_steps && *max_steps < 1) {
    throw std::invalid_argument("run: max_steps is " + std::to_string(*max_steps) +
                                ", expected >= 1");
  }
  if (trial < 0) {
    throw std::invalid_argument("run: trial is " + std::to_string(trial) + ", expected >= 0");
  }
  BuiltinEnv* builtin = py::isinstance<BuiltinEnv>(env) ? &env.cast<BuiltinEnv&>() : nullptr;
  if (builtin != nullptr && !seed.is_none()) {
    throw std::invalid_argument(
        "run: seed applies only to a Python environment (a built-in "
        "one is seeded by make_env, or by its reset(seed=...))");
  }
  const cli::ClockChoice clock_choice = run_clock(agent, builtin, clock, speedup, hz);
  RunControl control;
  std::optional<cli::AnyEnvironment> world;
  if (builtin != nullptr) {
    if (builtin->env->num_actions() != agent.spec.num_actions ||
        builtin->env->bounds().num_features() != agent.spec.bounds.num_features()) {
      throw std::invalid_argument("run: " + builtin->name + " has " +
                                  std::to_string(builtin->env->bounds().num_features()) +
                                  " features and " + std::to_string(builtin->env->num_actions()) +
                                  " actions, but the agent was made for " +
                                  std::to_string(agent.spec.bounds.num_features()) + " and " +
                                  std::to_string(agent.spec.num_actions));
    }
    if (builtin->steps != 0) {  // mid-episode after step(): start a fresh one
      builtin->env->reset();
      builtin->steps = 0;
    }
    world.emplace(
        BuiltinRunEnv(*builtin->env, control, max_steps.value_or(builtin->env->max_steps())));
  } else {
    py::tuple rr = py::make_tuple(agent.spec.rewards.min, agent.spec.rewards.max);
    PyEnvSpec spec = describe_py_env(env, rr);
    if (spec.num_actions != agent.spec.num_actions ||
        spec.bounds.num_features() != agent.spec.bounds.num_features()) {
      throw std::invalid_argument("run: the environment has " +
                                  std::to_string(spec.bounds.num_features()) + " features and " +
                                  std::to_string(spec.num_actions) +
                                  " actions, but the agent was made for " +
                                  std::to_string(agent.spec.bounds.num_features()) + " and " +
                                  std::to_string(agent.spec.num_actions));
    }
    PyEnvironment pe(env, std::move(spec), control, max_steps.value_or(kNoStepCap));
    pe.start(seed);
    world.emplace(std::move(pe));
  }
  py::list out;
  for (int i = 0; i < episodes; ++i) {
    RunnerConfig rc;
    rc.episodes = 1;
    rc.trial = trial;
    rc.max_steps = max_steps;
    rc.seed_agent = seed_agent && i == 0;
    rc.stop = control.next_episode();
    rc.final_call_on_stop = true;  // `truncated` ends the episode as a step cap does
    // One episode per call: each gets its own stream of the period jitter.
    cli::ClockChoice c = clock_choice;
    c.jitter_seed = rtmba::derive_seed(clock_choice.jitter_seed, static_cast<std::uint64_t>(i));
    std::vector<EpisodeRecord> recs;
    {
      // Held for the episode, not across on_episode (which may call agent.stats()).
      const auto lock = agent.lock("run");
      const py::gil_scoped_release nogil;
      recs = agent.agent->run(*world, rc, cli::TrialHooks{}, c);
    }
    if (recs.size() == 1) {
      recs.front().episode = i;
      py::dict d = record_dict(recs.front(), control.truncated());
      out.append(d);
      if (!on_episode.is_none()) {
        on_episode(d);
      }
    }
    if (control.interrupted()) {
      control.rethrow_interrupt();
    }
  }
  return out;
}

}  // namespace
}  // namespace rtmba::python

PYBIND11_MODULE(rtmba, m) {
  namespace py = pybind11;
  using namespace rtmba::python;  // NOLINT(google-build-using-namespace)
  m.doc() =
      "rtmba: real-time model-based reinforcement learning (RTMBA, Hester, Quinlan & Stone, "
      "ICRA 2012). Environments and agent families as `rtmba run` names them, their protocol "
      "calls, and rtmba.run() for any environment with the Gymnasium API.";
  m.attr("__version__") = std::string(rtmba::kVersion);

  // Bad input of the C++ side arrives as ValueError (std::invalid_argument, length_error and
  // out_of_range: an action outside the environment's range, for one).
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) {
        std::rethrow_exception(p);
      }
    } catch (const std::out_of_range& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const FileError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    }
  });
  // A checkpoint that does not fit the agent or is corrupt (registered after the translator
  // above, so it is tried first).
  py::register_exception<rtmba::CheckpointError>(m, "CheckpointError", PyExc_ValueError);

  py::class_<BuiltinEnv>(m, "Env",
                         "A built-in environment (make_env). It has the Gymnasium API "
                         "(reset, step, action_space.n, observation_space.low/high), so a "
                         "Python loop can drive it; rtmba.run() drives it in C++.")
      .def_readonly("name", &BuiltinEnv::name)
      .def_readonly("seed", &BuiltinEnv::seed, "the experiment seed (as rtmba run --seed)")
      .def_readonly("trial", &BuiltinEnv::trial)
      .def_property_readonly("num_actions",
                             [](const BuiltinEnv& e) { return e.env->num_actions(); })
      .def_property_readonly("max_steps", [](const BuiltinEnv& e) { return e.env->max_steps(); })
      .def_property_readonly(
          "control_hz", [](const BuiltinEnv& e) { return e.control_hz; },
          "its control rate in Hz (the car), or None (Mountain Car)")
      .def_property_readonly("reward_range",
                             [](const BuiltinEnv& e) {
                               const rtmba::RewardRange r = e.env->reward_range();
                               return py::make_tuple(r.min, r.max);
                             })
      .def_property_readonly("action_space",
                             [](const BuiltinEnv& e) {
                               return py::module_::import("types").attr("SimpleNamespace")(
                                   py::arg("n") = e.env->num_actions());
                             })
      .def_property_readonly("observation_space",
                             [](const BuiltinEnv& e) {
                               const rtmba::FeatureBounds b = e.env->bounds();
                               return py::module_::import("types").attr("SimpleNamespace")(
                                   py::arg("low") = to_array(b.min),
                                   py::arg("high") = to_array(b.max));
                             })
      .def_property_readonly("settings", [](const BuiltinEnv& e) { return to_python(e.settings); })
      .def_property_readonly(
          "preset",
          [](const BuiltinEnv& e) {
            return e.cfg.preset.empty() ? py::object(py::none())
                                        : py::object(py::str(e.cfg.preset));
          },
          "the preset make_env applied (preset=...), else None")
      .def_property_readonly("observation",
                             [](const BuiltinEnv& e) { return to_array(e.env->sensation()); })
      .def(
          "reset",
          [](BuiltinEnv& e, const py::object& seed) {
            if (!seed.is_none()) {
              const auto s = seed.cast<long long>();
              const std::uint64_t checked = checked_seed(s, e.trial, "Env.reset");
              const py::gil_scoped_release nogil;
              e.build(checked);
            } else if (e.steps != 0) {
              e.env->reset();
              e.steps = 0;
            }
            return py::make_tuple(to_array(e.env->sensation()), py::dict());
          },
          py::arg("seed") = py::none(),
          "Starts an episode; with a seed, rebuilds the environment with that experiment seed. "
          "Returns (observation, info).")
      .def(
          "step",
          [](BuiltinEnv& e, rtmba::Action a) {
            const double r = e.env->apply(a);
            ++e.steps;
            const bool terminated = e.env->terminal();
            const bool truncated = !terminated && e.steps >= e.env->max_steps();
            return py::make_tuple(to_array(e.env->sensation()), r, terminated, truncated,
                                  py::dict());
          },
          py::arg("action"),
          "Applies an action. Returns (observation, reward, terminated, truncated, info); "
          "truncated at max_steps.")
      .def("__repr__", [](const BuiltinEnv& e) {
        return "rtmba.Env('" + e.name + "', seed=" + std::to_string(e.seed) + ")";
      });

  py::class_<PyAgent>(m, "Agent",
                      "An agent of a family of the registry (make_agent). Its calls release the "
                      "GIL; it takes one call at a time.")
      .def_readonly("family", &PyAgent::family)
      .def_readonly("threaded", &PyAgent::threaded,
                    "True if it runs as ThreadedRTMBA (learning and planning in threads)")
      .def_property_readonly("num_actions", [](const PyAgent& a) { return a.spec.num_actions; })
      .def_property_readonly("num_features",
                             [](const PyAgent& a) { return a.spec.bounds.num_features(); })
      .def_property_readonly(
          "settings", [](const PyAgent& a) { return to_python(a.settings); },
          "what it was built with (the \"agent\" of the CLI's settings)")
      .def_property_readonly(
          "options",
          [](const PyAgent& a) {
            Json j = Json::object();
            registry().family(a.family)->config_fields(a.cfg, j);
            j["threaded"] = a.threaded;
            j["preset"] = a.cfg.preset;
            j["preset_values"] = rtmba::cli::preset_values_json(registry(), a.cfg);
            return to_python(j);
          },
          "its effective options, as the CLI's config line writes them, with the preset it "
          "runs and the values that preset set (make_env's preset sets the environment's)")
      .def(
          "first_action",
          [](PyAgent& a, const py::handle& obs) {
            const rtmba::State s = a.state(obs, "first_action");
            const auto l = a.lock("first_action");
            const py::gil_scoped_release nogil;
            return a.agent->first_action(s);
          },
          py::arg("observation"), "Starts an episode in `observation`; returns the action.")
      .def(
          "next_action",
          [](PyAgent& a, double reward, const py::handle& obs) {
            const rtmba::State s = a.state(obs, "next_action");
            const auto l = a.lock("next_action");
            const py::gil_scoped_release nogil;
            return a.agent->next_action(reward, s);
          },
          py::arg("reward"), py::arg("observation"),
          "The reward of the last action and the new observation; returns the next action.")
      .def(
          "last_action",
          [](PyAgent& a, double reward) {
            const auto l = a.lock("last_action");
            const py::gil_scoped_release nogil;
            a.agent->last_action(reward);
          },
          py::arg("reward"), "Ends an episode on a terminal step with its reward.")
      .def(
          "seed",
          [](PyAgent& a, const py::iterable& items) {
            const std::vector<rtmba::Experience> e = experiences(a, items);
            const auto l = a.lock("seed");
            const py::gil_scoped_release nogil;
            a.agent->seed(e);
          },
          py::arg("experiences"),
          "Learns (state, action, reward, next_state, terminal) transitions before acting.")
      .def(
          "stats",
          [](PyAgent& a) {
            rtmba::Stats s;
            {
              const auto l = a.lock("stats");
              const py::gil_scoped_release nogil;
              s = a.agent->stats();
            }
            return stats_dict(s);
          },
          "Its work counters (the \"stats\" of the CLI's episode records), as a dict.")
      .def(
          "health", [](PyAgent& a) { return health_dict(a); },
          "What went wrong in its background threads (ok, running, background_errors, ...).")
      .def_property_readonly(
          "checkpointable", [](const PyAgent& a) { return a.agent->checkpointable(); },
          "True if save/load and checkpoint/restore work for it (docs/checkpoints.md)")
      .def(
          "checkpoint",
          [](PyAgent& a) {
            require_checkpointable(a, "checkpoint");
            std::vector<std::uint8_t> b;
            {
              const auto l = a.lock("checkpoint");
              const py::gil_scoped_release nogil;
              b = a.agent->checkpoint();
            }
            return py::bytes(reinterpret_cast<const char*>(b.data()),  // NOLINT: byte view
                             b.size());
          },
          "Its checkpoint as bytes (what save() writes): everything it learned and needs to "
          "continue exactly where it is.")
      .def(
          "restore",
          [](PyAgent& a, const py::buffer& data) {
            require_checkpointable(a, "restore");
            const std::vector<std::uint8_t> b = buffer_bytes(data, "rtmba.Agent.restore");
            const auto l = a.lock("restore");
            const py::gil_scoped_release nogil;
            a.agent->restore(b, "checkpoint");
          },
          py::arg("data"),
          "Loads checkpoint bytes (checkpoint()) into this agent, which must have been made with "
          "the same family, task and options; all or nothing. Raises rtmba.CheckpointError (a "
          "ValueError) naming both values on a mismatch, or the value and the limit on a "
          "corrupt checkpoint; the agent is then unchanged.")
      .def(
          "save",
          [](PyAgent& a, const std::filesystem::path& path) {
            require_checkpointable(a, "save");
            const auto l = a.lock("save");
            const py::gil_scoped_release nogil;
            const std::vector<std::uint8_t> b = a.agent->checkpoint();
            file_op([&] { rtmba::atomic_write_file(path, b); });
          },
          py::arg("path"),
          "Saves its checkpoint to `path` crash-safely (a temporary file in the same directory, "
          "flushed to disk, renamed over `path`: a kill at any moment leaves the old file or the "
          "new one, whole). Raises OSError if the file cannot be written.")
      .def(
          "load",
          [](PyAgent& a, const std::filesystem::path& path) {
            require_checkpointable(a, "load");
            const auto l = a.lock("load");
            const py::gil_scoped_release nogil;
            const std::vector<std::uint8_t> b =
                file_op([&] { return rtmba::read_file(path, rtmba::kMaxCheckpointBytes); });
            a.agent->restore(b, "checkpoint '" + path.string() + "'");
          },
          py::arg("path"),
          "Loads checkpoint file `path` (save()) into this agent, as restore() does. Raises "
          "OSError if the file cannot be read, rtmba.CheckpointError (a ValueError) if it does "
          "not fit this agent or is corrupt; the agent is then unchanged.")
      .def("__repr__", [](const PyAgent& a) {
        return "rtmba.Agent('" + a.family + "'" + (a.threaded ? ", threaded" : "") + ")";
      });

  m.def(
      "make_env",
      [](const std::string& name, long long seed, int trial, const py::kwargs& kwargs) {
        return make_env(name, seed, trial, kwargs);
      },
      py::arg("name"), py::arg("seed") = 0, py::arg("trial") = 0,
      "A built-in environment by its `rtmba run --env` name (mcar, car2to7, car7to2, "
      "carrandom), seeded as trial `trial` of the experiment seed `seed` is by the CLI; keyword "
      "options are the CLI's environment options without the dashes (deterministic=True, "
      "delay=2, hz=10.0, lag=True, start_velocity=3.0, ...). preset='NAME' (paper, car, car-lag, "
      "many-features: "
      "`rtmba run --preset`) sets the environment's part of a preset (car-lag: "
      "brake_position=True); an option given keeps its value.");
  m.def(
      "make_agent",
      [](const std::string& family, const py::object& env, long long seed, int trial,
         const py::object& reward_range, const py::kwargs& kwargs) {
        return make_agent(family, env, seed, trial, reward_range, kwargs);
      },
      py::arg("family"), py::arg("env"), py::arg("seed") = 0, py::arg("trial") = 0,
      py::arg("reward_range") = py::none(),
      "An agent of a family as `rtmba run --agent` names it (texplore, modelbased, rmax, "
      "qlearner, dyna, sarsa, pid) for `env` (a make_env environment, or a Python one with the "
      "Gymnasium API; its reward range from `reward_range` or env.reward_range, its planning grid "
      "nstates bins per feature, default 100), seeded as trial "
      "`trial` of the experiment seed `seed` is by the CLI. Keyword options are the CLI's agent "
      "options with _ for - (planner='uct', rollouts=100, planner_threads=2, threaded=True, "
      "nstates=20, gamma=0.99, ...), with the same defaults and checks. preset='NAME' (paper, "
      "car, car-lag) sets the agent's part of a preset, an option given keeping its value; "
      "without it, the environment's preset (make_env's preset=...), else the CLI's default: car "
      "or car-lag for texplore on a car task (without or with lag), paper otherwise. The "
      "environment's part (car-lag observes the brake's position) is make_env's: pass the same "
      "preset to both for the whole of it. agent.options shows preset and preset_values.");
  m.def("run", &run, py::arg("env"), py::arg("agent"), py::arg("episodes"),
        py::arg("clock") = py::none(), py::arg("speedup") = py::none(), py::arg("hz") = py::none(),
        py::arg("max_steps") = py::none(), py::arg("seed") = py::none(), py::arg("trial") = 0,
        py::arg("seed_agent") = true, py::arg("on_episode") = py::none(),
        "Runs `episodes` episodes of `agent` in `env` (make_env's, or any Python object with "
        "the Gymnasium API) under clock 'lockstep', 'fixed' or 'realtime' (default: the CLI's "
        "for this agent and environment; paced at the environment's control rate, else `hz`, "
        "else the agent's actrate; `speedup` as the CLI's --speedup). Returns one dict per "
        "episode, the CLI's episode record plus 'truncated' and 'stopped'; `on_episode(record)` "
        "is called after each. A Python environment is reset with `seed` first, then without; "
        "`terminated` ends an episode through last_action, `truncated` without a terminal "
        "transition; episodes are capped at `max_steps` (default: a built-in environment's own "
        "cap, none for a Python one). Ctrl-C ends the episode in progress (the agent stays "
        "usable) and raises KeyboardInterrupt.");
  m.def(
      "trial_seeds",
      [](long long seed, int trial) {
        const rtmba::TrialSeeds s =
            rtmba::trial_seeds(checked_seed(seed, trial, "trial_seeds"), trial);
        return py::make_tuple(s.env, s.agent);
      },
      py::arg("seed"), py::arg("trial") = 0,
      "(env seed, agent seed) of trial `trial` of the experiment seed `seed`, as the CLI's.");
  m.def(
      "checkpoint_info",
      [](const py::object& source) {
        rtmba::CheckpointInfo info;
        if (py::isinstance<py::buffer>(source)) {
          const std::vector<std::uint8_t> b =
              buffer_bytes(source.cast<py::buffer>(), "rtmba.checkpoint_info");
          const py::gil_scoped_release nogil;
          info = rtmba::checkpoint_info(b);
        } else {
          std::filesystem::path path;
          try {
            path = source.cast<std::filesystem::path>();
          } catch (const py::cast_error&) {
            throw py::type_error("rtmba.checkpoint_info: source is " +
                                 std::string(py::repr(source)) +
                                 ", expected a path (str or os.PathLike) or bytes");
          }
          const py::gil_scoped_release nogil;
          info = file_op([&] { return rtmba::read_checkpoint_info(path); });
        }
        return info_dict(info);
      },
      py::arg("source"),
      "The header of a checkpoint (a file path, or bytes from Agent.checkpoint()), its checksum "
      "checked: format_version, library_version, agent, model, planner, num_features, "
      "num_actions, payload_bytes. Raises rtmba.CheckpointError if it is not a whole "
      "checkpoint of a format this library reads, OSError if the file cannot be read.");
  m.def(
      "families", [] { return registry().family_names(); }, "The agent families.");
  m.def(
      "envs",
      [] {
        std::vector<std::string> names = registry().env_names();
        names.pop_back();
        return names;
      },
      "The built-in environments.");
}
