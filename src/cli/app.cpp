// SPDX-License-Identifier: MIT
// The `rtmba` command. `rtmba run` runs an agent in an environment and writes JSON lines; see
// `rtmba --help`. Flag names follow the authors' reference runner; the agent families,
// environments and their options come from the registry.
#include "cli/app.hpp"

#include <csignal>
#include <cstdint>
#include <exception>
#include <iostream>
#include <map>
#include <optional>
#include <stop_token>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include <rtmba/util/limits.hpp>
#include <rtmba/version.hpp>

#include "cli/output.hpp"
#include "cli/output_file.hpp"
#include "cli/stop_signals.hpp"
#include "cli/text.hpp"
#include "cli/trial.hpp"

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
  run.add_option("--trace", cfg.trace,
                 "Also write one JSON line per step (trial, episode, step, state, action, reward, "
                 "next_state, terminal, held) to this file")
      ->group("Experiment");
}

// Registers every option of the registry on `run`, bound to cfg.values; returns them by name
// so that the given ones can be recorded after parsing.
std::vector<std::pair<std::string, CLI::Option*>> add_registry_options(CLI::App& run,
                                                                       const Registry& registry,
                                                                       RunConfig& cfg,
                                                                       RawNumbers& raw) {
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
    o->group(spec.group);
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
};

// The end of a run a signal stopped: called once, after the last record (the partial episode,
// if one was in progress) is written and before the trial in progress is destroyed (its agent's
// threads joined) and the outputs are committed: whatever else a stopped run must still do
// with that trial (a checkpoint of its agent) belongs at its call. Returns the one-line message
// for stderr.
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
  return msg;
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
  for (const OptionSpec& spec : registry.options) {
    if (cfg.has(spec.name) && (spec.kind == OptionKind::kInt || spec.kind == OptionKind::kInt64 ||
                               spec.kind == OptionKind::kReal)) {
      parse_option(spec, raw.at(spec.name), cfg.values.at(spec.name));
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
  // Every output is resolved, told apart from the others and opened (a temporary file beside
  // each target) before any is written: a failure here leaves every existing file as it was.
  std::vector<OutputTarget> targets;
  try {
    targets.push_back(resolve_output("--out", cfg.out));
    if (!cfg.trace.empty()) {
      targets.push_back(resolve_output("--trace", cfg.trace));
    }
    check_distinct(targets);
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
  signals->discard_on_exit(trace ? std::vector<std::string>{out->temp_path(), trace->temp_path()}
                                 : std::vector<std::string>{out->temp_path()});
  RunReport report;
  report.out = cfg.out;
  try {
    out->write_line(json_line(config_json(registry, cfg, current.settings)));
    Progress progress(cfg.trials, cfg.episodes);
    TrialHooks hooks;
    hooks.stop = stop.get_token();
    hooks.on_episode_end = [&](const EpisodeRecord& r) {
      out->write_line(json_line(episode_json(r)));
      ++report.episodes;
      report.last = r;
      report.last->agent_stats.clear();
      progress.episode_done(r);
    };
    if (trace) {
      hooks.on_step = [&](const StepRecord& r) { trace->write_line(json_line(step_json(r))); };
    }
    for (int t = 0;;) {
      current.run(hooks);  // trial 0 was built before any output was opened
      progress.trial_done();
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

}  // namespace

int run_main(const Registry& registry, int argc, const char* const* argv) {
  CLI::App app{
      "rtmba " + std::string(kVersion) +
      ": real-time model-based reinforcement learning (Hester, Quinlan & Stone, "
      "ICRA 2012). Exit codes: 0 ok, 2 bad input (nothing written), 1 run failed (existing "
      "output files unchanged), 130 / 143 stopped by SIGINT / SIGTERM."};
  app.name("rtmba");
  app.set_version_flag("--version", std::string(kVersion));
  app.require_subcommand(1);
  RunConfig cfg = default_config(registry.options);
  RawNumbers raw;
  CLI::App* run = app.add_subcommand(
      "run",
      "Run an agent in an environment for N episodes and write JSON lines, under the clock of "
      "--clock (the car runs real time at its control rate)");
  add_experiment_options(*run, registry, cfg, raw);
  const auto opts = add_registry_options(*run, registry, cfg, raw);
  run->footer(
      "Defaults follow the authors' reference runner for the paper (Hester, Quinlan & Stone, "
      "ICRA 2012): --env mcar is the stochastic task unless --deterministic is given (the "
      "paper's experiments use --deterministic); the car runs at the paper's 20 Hz for 10 s "
      "episodes. Each option names, in brackets, the agents or environments it applies to; "
      "others are refused. Output: the first JSON line is the configuration (type \"config\", "
      "with version, the clock and the settings actually built), then one line per episode "
      "(type \"episode\": trial, episode, return, steps, terminal, stopped, wall_seconds, "
      "act_latency, "
      "deadline_misses, held_steps, late_answers, max_lateness, clock_overruns, and stats, the "
      "agent's cumulative counters). Trials and episodes count from 0. --out and --trace are "
      "written to a temporary file beside each and renamed into place when the run ends, so a "
      "refused or failed run leaves existing files as they were (stdout, devices and FIFOs are "
      "written as they come); each line is written whole. SIGINT or SIGTERM ends the run after "
      "its current step: the episode in progress is written with \"stopped\": true, the files "
      "are put in place, and the exit code is 130 / 143; a second signal exits at once, "
      "discarding the outputs. A progress bar is drawn on stderr when it is a terminal. Seeds: "
      "docs/seeds.md.\n\nExample:\n  rtmba run --agent "
      "dyna --env mcar --deterministic --episodes 200 --seed 1 --out d.jsonl");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    // `rtmba --help` lists the options of every command; `rtmba run --help` those of run.
    std::cout << (run->parsed() ? run->help() : app.help("", CLI::AppFormatMode::All));
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::CallForVersion&) {
    std::cout << kVersion << '\n';
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << "rtmba: " << e.what() << "\nRun 'rtmba --help' for the options.\n";
    return kExitUsage;
  }
  for (const auto& [name, opt] : opts) {
    if (opt->count() > 0) {
      cfg.given.insert(name);
    }
  }
  cfg.speedup_given = run->count("--speedup") > 0;
  try {
    parse_numbers(registry, raw, cfg);
  } catch (const UsageError& e) {
    std::cerr << "rtmba run: " << e.what() << '\n';
    return kExitUsage;
  }
  return run_command(registry, cfg);
}

}  // namespace rtmba::cli
