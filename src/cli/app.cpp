// SPDX-License-Identifier: MIT
// The `rtmba` command. `rtmba run` runs an agent in an environment and writes JSON lines; see
// `rtmba --help`. Flag names follow the authors' reference runner; the agent families,
// environments and their options come from the registry.
#include "cli/app.hpp"

#include <csignal>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <stop_token>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/version.hpp>

#include "cli/output.hpp"
#include "cli/output_file.hpp"
#include "cli/run_checkpoint.hpp"
#include "cli/stop_signals.hpp"
#include "cli/text.hpp"
#include "cli/trial.hpp"
#include <unistd.h>

namespace rtmba::cli {
namespace {

std::string entry_list(const std::vector<std::pair<std::string, std::string>>& entries) {
  std::string out;
  for (const auto& [name, help] : entries) {
    out += out.empty() ? "" : "; ";
    out += name;
    out += ": ";
    out += help;
  }
  return out;
}

// The help section of the study's knobs (OptionSpec::study), shown by --help-all only.
constexpr const char* kStudyGroup =
    "Study options (knobs of the car study that the presets set where they help; shown by "
    "--help-all only)";

// The text of each numeric option as given (or its default), parsed strictly after CLI11 has
// read the command line (CLI11's own conversion accepts hex, octal and leading spaces).
using RawNumbers = std::map<std::string, std::string>;

void add_experiment_options(CLI::App& run,
                            const Registry& registry,
                            RunConfig& cfg,
                            RawNumbers& raw) {
  std::vector<std::pair<std::string, std::string>> families;
  for (const FamilyEntry& f : registry.families) {
    families.emplace_back(f.name, f.help);
  }
  std::vector<std::pair<std::string, std::string>> envs;
  for (const EnvEntry& e : registry.envs) {
    envs.emplace_back(e.name, e.help);
  }
  run.add_option("--agent", cfg.agent,
                 "Agent: " + join(registry.family_names(), "|") + " (" + entry_list(families) + ")")
      ->required()
      ->group("Experiment");
  run.add_option("--env", cfg.env,
                 "Environment: " + join(registry.env_names(), "|") + " (" + entry_list(envs) + ")")
      ->required()
      ->group("Experiment");
  raw["--episodes"] = format_number(cfg.episodes);
  run.add_option("--episodes,--nepisodes", raw["--episodes"],
                 "Episodes per trial, in " + describe(limits::kRunEpisodes))
      ->type_name("INT")
      ->capture_default_str()
      ->group("Experiment");
  raw["--trials"] = format_number(cfg.trials);
  run.add_option(
         "--trials", raw["--trials"],
         "Independent trials (fresh environment and agent each), in " + describe(limits::kTrials))
      ->type_name("INT")
      ->capture_default_str()
      ->group("Experiment");
  raw["--seed"] = format_number(cfg.seed);
  run.add_option("--seed", raw["--seed"],
                 "Experiment seed, any 64-bit value in " + describe(limits::kSeed) +
                     "; trial t uses derive_seed(seed, 2t) for the environment and "
                     "derive_seed(seed, 2t+1) for the agent (docs/seeds.md)")
      ->type_name("UINT")
      ->capture_default_str()
      ->group("Experiment");
  run.add_option("--out", cfg.out,
                 "JSON-lines output: a config line, then one line per episode; - = stdout. "
                 "Replaced only when the run ends (or is stopped by a signal)")
      ->capture_default_str()
      ->group("Experiment");
  run.add_option("--clock", cfg.clock,
                 std::string("When the world advances: ") + kClockNames +
                     ". lockstep: it waits for every answer; fixed: it waits, but ticks no "
                     "faster than the rate; realtime: it ticks at the rate whether or not the "
                     "agent has answered, applying the held action meanwhile (deadline misses). "
                     "Rate: the car's --hz, else --actrate. Default: realtime on the car; on mcar "
                     "fixed for threaded agents, lockstep for sequential ones")
      ->group("Experiment");
  raw["--speedup"] = format_number(cfg.speedup);
  run.add_option("--speedup", raw["--speedup"],
                 "Run a paced world this many times faster than wall time, in " +
                     describe(limits::kSpeedup) +
                     " (a 20 Hz car at --speedup 5 ticks every 10 ms); the agent's computation is "
                     "not scaled")
      ->type_name("FLOAT")
      ->capture_default_str()
      ->group("Experiment");
  run.add_option("--save", cfg.save,
                 "Write a checkpoint of the run (agent, environment, episodes done) to this file "
                 "when the run ends, also when a signal stops it; atomically replaced "
                 "(docs/checkpoints.md#rtmba-run)")
      ->type_name("FILE")
      ->group("Checkpoints");
  raw["--checkpoint-every"] = "";
  run.add_option("--checkpoint-every", raw["--checkpoint-every"],
                 "Also write the --save checkpoint after every N-th episode (counted from the "
                 "run's first, loaded ones included), in " +
                     describe(limits::kCheckpointEvery))
      ->type_name("N")
      ->group("Checkpoints");
  run.add_option("--load", cfg.load,
                 "Resume the run checkpointed in this file: give the same options (a checkpoint "
                 "of another agent, environment, seed or setting is refused); episodes go on "
                 "from the checkpoint's, --episodes more")
      ->type_name("FILE")
      ->group("Checkpoints");
  std::vector<std::pair<std::string, std::string>> presets;
  for (const Preset& p : registry.presets) {
    presets.emplace_back(p.name, p.help);
  }
  run.add_option("--preset", cfg.preset,
                 "Preset: " + join(registry.preset_names(), "|") +
                     ", a named set of option values (" + entry_list(presets) +
                     "). It sets only the options the run accepts; an option given on the "
                     "command line keeps its value. The config line records \"preset\" and, in "
                     "\"preset_values\", every value it set (an option given leaves it out)")
      ->type_name("NAME")
      ->group("Experiment");
  run.add_option("--trace", cfg.trace,
                 "Also write one JSON line per step (trial, episode, step, state, action, reward, "
                 "next_state, terminal, held) to this file")
      ->group("Experiment");
}

// Registers every option of the registry on `run`, bound to cfg.values; returns them by name
// so that the given ones can be recorded after parsing.
std::vector<std::pair<std::string, CLI::Option*>> add_registry_options(
    CLI::App& run, const Registry& registry, RunConfig& cfg, RawNumbers& raw, bool help_all) {
  std::vector<std::pair<std::string, CLI::Option*>> opts;
  for (const OptionSpec& spec : registry.options) {
    OptionValue& v = cfg.values.at(spec.name);
    const std::string names = spec.name + spec.aliases;
    std::string help = spec.help;
    if (const std::string interval = describe_limit(spec.limit); !interval.empty()) {
      help += ", in " + interval;
      if (const std::string narrower = registry.narrower_limits(spec.name); !narrower.empty()) {
        help += " (" + narrower + ")";
      }
    }
    help += " [" + registry.accepted_by(spec.name) + "]";
    CLI::Option* o = nullptr;
    switch (spec.kind) {
      case OptionKind::kFlag:
        o = run.add_flag(names, v.flag, help);
        break;
      case OptionKind::kInt:
      case OptionKind::kInt64:
        raw[spec.name] = spec.optional ? "" : format_number(v.integer);
        o = run.add_option(names, raw[spec.name], help)->type_name("INT");
        break;
      case OptionKind::kReal:
        raw[spec.name] = spec.optional ? "" : format_number(v.real);
        o = run.add_option(names, raw[spec.name], help)->type_name("FLOAT");
        break;
      case OptionKind::kText:
        o = run.add_option(names, v.text, help);
        break;
    }
    if (spec.kind != OptionKind::kFlag && !spec.optional &&
        !(spec.kind == OptionKind::kText && spec.default_text.empty())) {
      o->capture_default_str();
    }
    // An empty group hides the option from the help (CLI11); it is still accepted.
    o->group(!spec.study ? spec.group : help_all ? kStudyGroup : "");
    opts.emplace_back(spec.name, o);
  }
  for (const OptionSpec& spec : registry.options) {
    if (!spec.excludes.empty()) {
      const auto find = [&](const std::string& n) {
        for (const auto& [name, o] : opts) {
          if (name == n) {
            return o;
          }
        }
        throw std::logic_error("rtmba registry: " + spec.name + " excludes undeclared " + n);
      };
      find(spec.name)->excludes(find(spec.excludes));
    }
  }
  return opts;
}

// What a run has written, for the message of a stopped run.
struct RunReport {
  int signal = 0;                     ///< the signal that stopped it
  std::int64_t episodes = 0;          ///< episode lines written
  std::optional<EpisodeRecord> last;  ///< the last episode written (its agent stats dropped)
  std::string out;                    ///< --out as given
  std::string save;                   ///< --save as given; empty = none
  std::int64_t saved_episodes = 0;    ///< the episodes done in the checkpoint written last
};

// The end of a run a signal stopped: called once, after the last record (the partial episode,
// if one was in progress) is written and the checkpoint of --save taken, before the trial in
// progress is destroyed (its agent's threads joined) and the outputs are committed. Returns the
// one-line message for stderr.
std::string stopped_run(const RunReport& r) {
  std::string msg =
      std::string("rtmba run: stopped by ") + (r.signal == SIGINT ? "SIGINT" : "SIGTERM") + ": ";
  if (!r.last) {
    msg += "before the first episode ended";
  } else if (r.last->stopped) {
    msg += "trial " + std::to_string(r.last->trial) + ", episode " +
           std::to_string(r.last->episode) + " ended after " + std::to_string(r.last->steps) +
           " steps and is written as a partial episode (\"stopped\": true)";
  } else {
    msg += "after trial " + std::to_string(r.last->trial) + ", episode " +
           std::to_string(r.last->episode);
  }
  msg += "; " + std::to_string(r.episodes) + " episode line" + (r.episodes == 1 ? "" : "s") +
         " in --out " + r.out;
  if (!r.save.empty()) {
    msg += "; checkpoint of " + std::to_string(r.saved_episodes) + " episodes in --save " + r.save;
  }
  return msg;
}

// The temporary file rtmba::atomic_write_file writes beside `path` (removed by a second signal).
std::string checkpoint_temp(const std::string& path) {
  return path + ".tmp." + std::to_string(static_cast<long>(::getpid()));
}

// Why `trial` cannot be checkpointed, or empty if it can.
std::string not_checkpointable(const RunConfig& cfg, const Trial& trial) {
  if (!trial.agent->checkpointable()) {
    std::string type;
    if (const auto agent = trial.settings.find("agent");
        agent != trial.settings.end() && agent->contains("type") && agent->at("type").is_string()) {
      type = " (" + agent->at("type").get<std::string>() + ")";
    }
    return "--agent " + cfg.agent + type +
           " cannot be checkpointed (docs/checkpoints.md lists the agents that can)";
  }
  if (trial.env->checkpoint_name().empty()) {
    return "--env " + cfg.env + " cannot be checkpointed (its state cannot be saved)";
  }
  return {};
}

// Converts the given numeric options strictly (parse_integer); the experiment's own are also
// checked against their limits here, as their fields may not hold every value given.
void parse_numbers(const Registry& registry, const RawNumbers& raw, RunConfig& cfg) {
  const auto int_field = [&](const std::string& option, const Limit<std::int64_t>& limit) {
    const std::int64_t x = parse_integer(option, raw.at(option), limit);
    check_limit(option, x, limit);
    return static_cast<int>(x);
  };
  cfg.episodes = int_field("--episodes", limits::kRunEpisodes);
  cfg.trials = int_field("--trials", limits::kTrials);
  cfg.seed = parse_unsigned("--seed", raw.at("--seed"), limits::kSeed);
  cfg.speedup = parse_real("--speedup", raw.at("--speedup"), limits::kSpeedup);
  if (const std::string& every = raw.at("--checkpoint-every"); !every.empty()) {
    cfg.checkpoint_every = int_field("--checkpoint-every", limits::kCheckpointEvery);
  }
  for (const OptionSpec& spec : registry.options) {
    if (cfg.has(spec.name) && (spec.kind == OptionKind::kInt || spec.kind == OptionKind::kInt64 ||
                               spec.kind == OptionKind::kReal)) {
      parse_option(spec, raw.at(spec.name), cfg.values.at(spec.name));
    }
  }
}

// A checkpoint written before an option existed lacks its field (on the config line and in the
// agent's settings): a run that leaves the option at its default resumes it, as if the
// checkpoint recorded the default. `now` is this run's identity, `old` the checkpoint's.
void accept_new_defaults(const Registry& registry,
                         const RunConfig& cfg,
                         const nlohmann::ordered_json& now,
                         nlohmann::ordered_json& old) {
  const auto fill = [](const nlohmann::ordered_json& from, nlohmann::ordered_json& to,
                       const std::string& key) {
    if (from.is_object() && to.is_object() && from.contains(key) && !to.contains(key)) {
      to[key] = from.at(key);
    }
  };
  for (const OptionSpec& spec : registry.options) {
    if (cfg.has(spec.name)) {
      continue;
    }
    const std::string key = option_key(spec.name);
    fill(now, old, key);
    if (now.contains("settings") && now.at("settings").contains("agent") &&
        old.contains("settings") && old.at("settings").contains("agent")) {
      fill(now.at("settings").at("agent"), old["settings"]["agent"], key);
    }
  }
}

int run_command(const Registry& registry, const RunConfig& cfg) {
  // Validate and build trial 0 before anything is opened, so a refused run writes nothing.
  Trial current;
  try {
    current = make_trial(registry, cfg, 0);
  } catch (const std::invalid_argument& e) {
    std::cerr << "rtmba run: " << e.what() << '\n';
    return kExitUsage;
  } catch (const std::out_of_range& e) {
    std::cerr << "rtmba run: " << e.what() << '\n';
    return kExitUsage;
  }
  const bool checkpoints = !cfg.save.empty() || !cfg.load.empty();
  if (checkpoints) {
    if (const std::string why = not_checkpointable(cfg, current); !why.empty()) {
      std::cerr << "rtmba run: " << (cfg.save.empty() ? "--load" : "--save") << ": " << why << '\n';
      return kExitUsage;
    }
  }
  nlohmann::ordered_json config = config_json(registry, cfg, current.settings);
  const nlohmann::ordered_json identity = run_identity(config);
  // --load: the checkpoint is read, checked against this run and loaded into trial 0 before any
  // output is opened, so a refused one writes nothing.
  std::int64_t first_episode = 0;
  if (!cfg.load.empty()) {
    const std::string context = "--load " + cfg.load;
    try {
      const std::vector<std::uint8_t> bytes = read_file(cfg.load, kMaxCheckpointBytes);
      RunCheckpoint loaded = decode(bytes, context);
      accept_new_defaults(registry, cfg, identity, loaded.identity);
      restore(current, loaded, identity, context);
      first_episode = loaded.episodes;
      config["loaded_from"] = {
          {"path", cfg.load}, {"episodes", loaded.episodes}, {"crc32", loaded.payload_crc}};
    } catch (const std::exception& e) {  // CheckpointError, or the file cannot be read
      const std::string what = e.what();
      std::cerr << "rtmba run: " << (what.rfind(context, 0) == 0 ? "" : context + ": ") << what
                << '\n';
      return kExitUsage;
    }
    if (first_episode + cfg.episodes > std::numeric_limits<int>::max()) {
      std::cerr << "rtmba run: --load " << cfg.load << " holds " << first_episode << " episodes; "
                << cfg.episodes << " more would number beyond " << std::numeric_limits<int>::max()
                << '\n';
      return kExitUsage;
    }
  }
  config["save"] =
      cfg.save.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(cfg.save);
  config["checkpoint_every"] = cfg.checkpoint_every == 0
                                   ? nlohmann::ordered_json(nullptr)
                                   : nlohmann::ordered_json(cfg.checkpoint_every);
  if (!config.contains("loaded_from")) {
    config["loaded_from"] = nullptr;
  }
  // Every output is resolved, told apart from the others and opened (a temporary file beside
  // each target) before any is written: a failure here leaves every existing file as it was.
  std::vector<OutputTarget> targets;
  std::optional<OutputTarget> save_target;
  try {
    targets.push_back(resolve_output("--out", cfg.out));
    if (!cfg.trace.empty()) {
      targets.push_back(resolve_output("--trace", cfg.trace));
    }
    std::vector<OutputTarget> all = targets;
    if (!cfg.save.empty()) {
      save_target = resolve_output("--save", cfg.save);
      if (save_target->stream) {
        throw OutputError("cannot write --save " + cfg.save +
                          ": a checkpoint must be a regular file (it is replaced by a rename), "
                          "not stdout, a device or a FIFO");
      }
      all.push_back(*save_target);
    }
    check_distinct(all);
  } catch (const OutputError& e) {
    std::cerr << "rtmba run: " << e.what() << '\n';
    return kExitUsage;
  }
  // Declared before the outputs, so it outlives them: a second signal while they are committed
  // still removes their temporaries.
  std::stop_source stop;
  std::optional<StopSignals> signals;
  std::optional<OutputFile> out;
  std::optional<OutputFile> trace;
  try {
    signals.emplace(stop);
  } catch (const std::exception& e) {
    std::cerr << "rtmba run: cannot install the SIGINT/SIGTERM handlers: " << e.what() << '\n';
    return kExitFailure;
  }
  try {
    out.emplace(targets[0]);
    if (targets.size() > 1) {
      trace.emplace(targets[1]);
    }
  } catch (const OutputError& e) {
    std::cerr << "rtmba run: " << e.what() << '\n';
    return kExitUsage;
  }
  std::vector<std::string> discard{out->temp_path()};
  if (trace) {
    discard.push_back(trace->temp_path());
  }
  if (save_target) {
    discard.push_back(checkpoint_temp(save_target->path));
  }
  signals->discard_on_exit(std::move(discard));
  RunReport report;
  report.out = cfg.out;
  report.save = cfg.save;
  // Writes the checkpoint of the trial in progress after `done` episodes (between episodes:
  // the runner has reset the environment and made the agent's last call of the episode).
  std::int64_t saved = -1;
  const auto save = [&](std::int64_t done) {
    if (!save_target || done == saved) {
      return;
    }
    RunCheckpoint c = capture(current, identity, done, 0);
    atomic_write_file(save_target->path, encode(c));
    saved = done;
    report.saved_episodes = done;
  };
  try {
    out->write_line(json_line(config));
    Progress progress(cfg.trials, cfg.episodes);
    TrialHooks hooks;
    hooks.stop = stop.get_token();
    const auto offset = static_cast<int>(first_episode);
    hooks.on_episode_end = [&](const EpisodeRecord& r) {
      EpisodeRecord numbered = r;
      numbered.episode += offset;
      out->write_line(json_line(episode_json(numbered)));
      ++report.episodes;
      report.last = numbered;
      report.last->agent_stats.clear();
      progress.episode_done(numbered);
      const std::int64_t done = first_episode + report.episodes;
      if (cfg.checkpoint_every > 0 && done % cfg.checkpoint_every == 0) {
        save(done);
      }
    };
    if (trace) {
      hooks.on_step = [&](const StepRecord& r) {
        if (offset == 0) {
          trace->write_line(json_line(step_json(r)));
        } else {
          StepRecord numbered = r;
          numbered.episode += offset;
          trace->write_line(json_line(step_json(numbered)));
        }
      };
    }
    for (int t = 0;;) {
      // Trial 0 was built (and loaded) before any output was opened; a loaded agent has learned
      // the environment's seed experiences already.
      RunnerConfig rc{cfg.episodes, t, std::nullopt, cfg.load.empty()};
      rc.stop = hooks.stop;
      current.agent->run(*current.env, rc, hooks, current.clock);
      progress.trial_done();
      if (save_target) {
        save(first_episode + report.episodes);  // one trial (check_experiment)
      }
      if (++t == cfg.trials || stop.stop_requested()) {
        break;
      }
      current = Trial{};  // the finished trial's agent goes (its threads joined) first
      current = make_trial(registry, cfg, t);
    }
    std::string stop_message;
    report.signal = StopSignals::signal();
    if (report.signal != 0) {
      stop_message = stopped_run(report);
    }
    current = Trial{};
    if (trace) {
      trace->commit();
    }
    out->commit();
    if (report.signal != 0) {
      std::cerr << stop_message << '\n';
      return StopSignals::exit_code(report.signal);
    }
  } catch (const std::exception& e) {
    std::cerr << "rtmba run: " << e.what() << '\n';
    return kExitFailure;
  }
  return 0;
}

// `rtmba checkpoint-info FILE`: the header of a run checkpoint as one JSON line, after checking
// it whole (both checksums).
int checkpoint_info_command(const std::string& path) {
  try {
    const std::vector<std::uint8_t> bytes = read_file(path, kMaxCheckpointBytes);
    const RunCheckpoint c = decode(bytes, "checkpoint " + path);
    nlohmann::ordered_json j = checkpoint_json(c);
    j["path"] = path;
    j["bytes"] = bytes.size();
    std::cout << json_line(j) << '\n';
  } catch (const std::exception& e) {
    std::cerr << "rtmba checkpoint-info: " << e.what() << '\n';
    return kExitUsage;
  }
  return 0;
}

// The `rtmba` command line: the CLI11 app, bound to a configuration.
struct Command {
  CLI::App app;
  RunConfig cfg;
  RawNumbers raw;
  CLI::App* run = nullptr;
  CLI::App* info = nullptr;
  std::string info_path;
  std::vector<std::pair<std::string, CLI::Option*>> opts;

  // `help_all`: list the study options (rtmba run --help-all).
  Command(const Registry& registry, bool help_all)
      : app("rtmba " + std::string(kVersion) +
            ": real-time model-based reinforcement learning (Hester, Quinlan & Stone, "
            "ICRA 2012). Exit codes: 0 ok, 2 bad input (nothing written), 1 run failed (existing "
            "output files unchanged), 130 / 143 stopped by SIGINT / SIGTERM."),
        cfg(default_config(registry.options)) {
    app.name("rtmba");
    app.set_version_flag("--version", std::string(kVersion));
    app.require_subcommand(1);
    run = app.add_subcommand(
        "run",
        "Run an agent in an environment for N episodes and write JSON lines, under the clock of "
        "--clock (the car runs real time at its control rate)");
    run->set_help_all_flag("--help-all", "Print this help with the study options too and exit");
    add_experiment_options(*run, registry, cfg, raw);
    opts = add_registry_options(*run, registry, cfg, raw, help_all);
    info = app.add_subcommand(
        "checkpoint-info",
        "Check a checkpoint of `rtmba run --save` whole (both checksums) and print its header as "
        "one JSON line: format, library version, episodes done, environment, the agent's kind, "
        "model, planner and sizes, and the run it continues; exit 2 if it is refused");
    info->add_option("FILE", info_path, "The checkpoint file")->required();
    run->footer(
        "Presets: unless --preset is given, a run uses the best measured preset for its task "
        "(car-lag for texplore on a car task with --lag, car for texplore on a car task without, "
        "paper elsewhere); the paper's figures run --preset paper, whose values are the "
        "reference's. "
        "Defaults follow the authors' reference runner for the paper (Hester, Quinlan & Stone, "
        "ICRA 2012): --env mcar is the stochastic task unless --deterministic is given (the "
        "paper's experiments use --deterministic); the car runs at the paper's 20 Hz for 10 s "
        "episodes. Each option names, in brackets, the agents or environments it applies to; "
        "others are refused. Output: the first JSON line is the configuration (type \"config\", "
        "with version, the clock, the preset and the settings actually built), then one line per "
        "episode (type \"episode\": trial, episode, return, steps, terminal, stopped, "
        "wall_seconds, act_latency, "
        "deadline_misses, held_steps, late_answers, max_lateness, clock_overruns, and stats, the "
        "agent's cumulative counters). Trials and episodes count from 0. --out and --trace are "
        "written to a temporary file beside each and renamed into place when the run ends, so a "
        "refused or failed run leaves existing files as they were (stdout, devices and FIFOs are "
        "written as they come); each line is written whole. SIGINT or SIGTERM ends the run after "
        "its current step: the episode in progress is written with \"stopped\": true, the files "
        "are put in place, and the exit code is 130 / 143; a second signal exits at once, "
        "discarding the outputs. --save F writes a checkpoint when the run ends (also when a "
        "signal stops it, after the stopped episode) and with --checkpoint-every N after every "
        "N-th episode, each time replacing F atomically; --load F resumes: the same options, "
        "episodes numbered on from the checkpoint's, the config line's \"loaded_from\" naming "
        "it (docs/checkpoints.md). A progress bar is drawn on stderr when it is a terminal. Seeds: "
        "docs/seeds.md. --help-all also lists the study options.\n\nExample:\n  rtmba run --agent "
        "dyna --env mcar --deterministic --episodes 200 --seed 1 --out d.jsonl");
  }

  Command(const Command&) = delete;
  Command& operator=(const Command&) = delete;
  Command(Command&&) = delete;
  Command& operator=(Command&&) = delete;
  ~Command() = default;

  // After a parse of `run`: records the options given, parses the numbers strictly and applies
  // the preset. @throws UsageError.
  void finish(const Registry& registry) {
    for (const auto& [name, opt] : opts) {
      if (opt->count() > 0) {
        cfg.explicit_options.insert(name);
        // A flag given as --flag=false is off (RunConfig::flag is "given"), and a preset
        // leaves it off (explicit_options).
        if (cfg.values.at(name).kind != OptionKind::kFlag || cfg.values.at(name).flag) {
          cfg.given.insert(name);
        }
      }
    }
    cfg.speedup_given = run->count("--speedup") > 0;
    parse_numbers(registry, raw, cfg);
    apply_preset(registry, cfg);
  }
};

bool wants_help_all(int argc, const char* const* argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::string_view(argv[i]) == "--help-all") {  // NOLINT(*-pointer-arithmetic)
      return true;
    }
  }
  return false;
}

}  // namespace

RunConfig parse_run_config(const Registry& registry, const std::vector<std::string>& args) {
  std::vector<const char*> argv{"rtmba", "run"};
  for (const std::string& a : args) {
    argv.push_back(a.c_str());
  }
  Command c(registry, false);
  try {
    c.app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::ParseError& e) {
    throw UsageError(e.what());
  }
  c.finish(registry);
  return c.cfg;
}

int run_main(const Registry& registry, int argc, const char* const* argv) {
  Command c(registry, wants_help_all(argc, argv));
  try {
    c.app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    // `rtmba --help` lists the options of every command; `rtmba run --help` those of run.
    std::cout << (c.run->parsed() ? c.run->help() : c.app.help("", CLI::AppFormatMode::All));
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << (c.run->parsed() ? c.run->help() : c.app.help("", CLI::AppFormatMode::All));
    return 0;
  } catch (const CLI::CallForVersion&) {
    std::cout << kVersion << '\n';
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << "rtmba: " << e.what() << "\nRun 'rtmba --help' for the options.\n";
    return kExitUsage;
  }
  if (c.info->parsed()) {
    return checkpoint_info_command(c.info_path);
  }
  try {
    c.finish(registry);
  } catch (const UsageError& e) {
    std::cerr << "rtmba run: " << e.what() << '\n';
    return kExitUsage;
  }
  return run_command(registry, c.cfg);
}

}  // namespace rtmba::cli
