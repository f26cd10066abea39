// SPDX-License-Identifier: MIT
// The `rtmba` command-line tool. `rtmba run` runs an agent in an environment and writes JSON
// lines; see `rtmba --help`. Flag names follow the reference's runner (SPEC B.5).
#include <exception>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include <rtmba/version.hpp>

#include "cli/output.hpp"
#include "cli/run_config.hpp"
#include "cli/trial.hpp"

namespace rtmba::cli {
namespace {

std::string one_of(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) {
    out += (out.empty() ? "" : "|") + n;
  }
  return out;
}

// Options of `rtmba run`, registered on `run`; returns the options whose presence validate()
// checks against the chosen agent and environment.
std::vector<std::pair<std::string, CLI::Option*>> add_run_options(CLI::App& run, RunConfig& cfg) {
  std::vector<std::pair<std::string, CLI::Option*>> opts;
  const auto keep = [&opts](const std::string& name, CLI::Option* o) {
    opts.emplace_back(name, o);
    return o;
  };
  run.add_option("--agent", cfg.agent,
                 "Agent: " + one_of(agent_names()) + " (pid: the car's PID baseline)")
      ->required()
      ->group("Experiment");
  run.add_option("--env", cfg.env,
                 "Environment: " + one_of(env_names()) +
                     " (Mountain Car; car velocity control 2->7, 7->2 or random 0..11 m/s)")
      ->required()
      ->group("Experiment");
  run.add_option("--episodes,--nepisodes", cfg.episodes, "Episodes per trial, at least 1")
      ->capture_default_str()
      ->group("Experiment");
  run.add_option("--trials", cfg.trials,
                 "Independent trials (fresh environment and agent each), at least 1")
      ->capture_default_str()
      ->group("Experiment");
  run.add_option("--seed", cfg.seed,
                 "Experiment seed; trial t uses derive_seed(seed, 2t) for the environment and "
                 "derive_seed(seed, 2t+1) for the agent")
      ->capture_default_str()
      ->group("Experiment");
  run.add_option("--out", cfg.out,
                 "JSON-lines output: a config line, then one line per episode; - = stdout")
      ->capture_default_str()
      ->group("Experiment");
  run.add_option("--trace", cfg.trace,
                 "Also write one JSON line per step (trial, episode, step, state, action, reward, "
                 "next_state, terminal) to this file")
      ->group("Experiment");

  auto* det = keep("--deterministic", run.add_flag("--deterministic")
                                          ->description("mcar: no action noise, start at (0, 0)")
                                          ->group("Environment"));
  auto* sto = keep("--stochastic",
                   run.add_flag("--stochastic")
                       ->description("mcar: action noise U(-0.5, 0.5) and random starts (the "
                                     "reference's default, and rtmba's)")
                       ->group("Environment"));
  det->excludes(sto);
  keep("--delay", run.add_option("--delay", cfg.delay, "mcar: observation delay in steps, >= 0")
                      ->capture_default_str()
                      ->group("Environment"));
  auto* lag = keep("--lag", run.add_flag("--lag")
                                ->description("car: model the brake actuator's lag")
                                ->group("Environment"));
  auto* nolag = keep(
      "--nolag",
      run.add_flag("--nolag")->description("car: instant brake (default)")->group("Environment"));
  lag->excludes(nolag);
  auto* hz = keep("--hz", run.add_option("--hz", cfg.hz,
                                         "car: control rate in Hz; an episode is 10 s "
                                         "(default 20 Hz = 200 steps, SPEC A.1)")
                              ->capture_default_str()
                              ->group("Environment"));
  auto* ref = keep("--reference-timing",
                   run.add_flag("--reference-timing")
                       ->description("car: the reference's 10 Hz (100 steps per episode)")
                       ->group("Environment"));
  hz->excludes(ref);

  keep("--nstates",
       run.add_option("--nstates", cfg.nstates,
                      "learning agents: bins per state feature of the tabular/planning grid, >= 1 "
                      "(default: 100 on mcar as in "
                      "the paper; the car's own grid of 0.5 m/s, 0.1 m/s and pedal levels)")
           ->group("Agent"));
  keep("--alpha", run.add_option("--alpha", cfg.alpha, "qlearner/dyna: step size, in (0, 1]")
                      ->capture_default_str()
                      ->group("Agent"));
  keep("--epsilon",
       run.add_option("--epsilon", cfg.epsilon, "qlearner/dyna: exploration rate, in [0, 1]")
           ->capture_default_str()
           ->group("Agent"));
  keep("--gamma", run.add_option("--gamma,--discountfactor", cfg.gamma,
                                 "learning agents: discount factor, in [0, 1]")
                      ->capture_default_str()
                      ->group("Agent"));
  keep("--initialvalue",
       run.add_option("--initialvalue", cfg.initial_value, "qlearner/dyna: initial Q value")
           ->capture_default_str()
           ->group("Agent"));
  keep("--k", run.add_option("--k", cfg.k, "dyna: replayed backups per step, >= 0")
                  ->capture_default_str()
                  ->group("Agent"));

  keep("--model", run.add_option("--model", cfg.model,
                                 "texplore/modelbased/rmax: " + one_of(model_names()) +
                                     " (default: tabular for rmax, else the random forest)")
                      ->group("Model-based"));
  keep("--planner",
       run.add_option("--planner", cfg.planner,
                      "texplore/modelbased/rmax: vi (value iteration to convergence every step), "
                      "uct (sequential: model update, then 1/actrate s or --rollouts of UCT), "
                      "parallel-uct (RTMBA: UCT in background threads; aliases paralleluct, "
                      "realtimeuct, realtime-uct); default: parallel-uct for texplore, vi for "
                      "modelbased and rmax")
           ->group("Model-based"));
  keep("--actrate",
       run.add_option("--actrate", cfg.actrate,
                      "Hz: a sequential UCT agent plans 1/actrate s per step; a threaded agent "
                      "runs at this rate (the world waits at most until the next tick: FixedRate)")
           ->capture_default_str()
           ->group("Model-based"));
  keep("--rollouts",
       run.add_option("--rollouts", cfg.rollouts,
                      "sequential UCT: this many rollouts per step instead of 1/actrate s (an "
                      "iteration budget: the run is reproducible bit for bit from --seed), >= 1")
           ->group("Model-based"));
  keep("--lambda", run.add_option("--lambda", cfg.lambda, "UCT eligibility-trace lambda, in [0, 1]")
                       ->capture_default_str()
                       ->group("Model-based"));
  keep("--nmodels",
       run.add_option("--nmodels", cfg.nmodels, "forest: trees per forest, in [1, 100]")
           ->capture_default_str()
           ->group("Model-based"));
  keep("--m",
       run.add_option("--m", cfg.m, "tabular (R-Max): visits before a state-action is known, >= 1")
           ->capture_default_str()
           ->group("Model-based"));
  keep("--threaded",
       run.add_flag("--threaded", cfg.threaded,
                    "run any learning agent as ThreadedRTMBA (act at once; learn and plan in "
                    "background threads) at --actrate Hz")
           ->group("Model-based"));
  keep("--planner-threads", run.add_option("--planner-threads", cfg.planner_threads,
                                           "threaded agents: planning threads, in [1, 64]")
                                ->capture_default_str()
                                ->group("Model-based"));
  return opts;
}

int run_command(RunConfig& cfg) {
  // Validate and build trial 0 before anything is opened, so a refused run writes nothing.
  Trial first;
  try {
    first = make_trial(cfg, 0);
  } catch (const std::invalid_argument& e) {
    std::cerr << "rtmba run: " << e.what() << '\n';
    return kExitUsage;
  } catch (const std::out_of_range& e) {
    std::cerr << "rtmba run: " << e.what() << '\n';
    return kExitUsage;
  }
  std::ofstream out_file;
  std::ostream* out = &std::cout;
  if (cfg.out != "-") {
    out_file.open(cfg.out);
    if (!out_file) {
      std::cerr << "rtmba run: cannot open --out " << cfg.out << " for writing\n";
      return kExitUsage;
    }
    out = &out_file;
  }
  std::ofstream trace;
  if (!cfg.trace.empty()) {
    trace.open(cfg.trace);
    if (!trace) {
      std::cerr << "rtmba run: cannot open --trace " << cfg.trace << " for writing\n";
      return kExitUsage;
    }
  }
  try {
    write_line(*out, config_json(cfg, first.settings));
    out->flush();
    Progress progress(cfg.trials, cfg.episodes);
    TrialHooks hooks;
    hooks.on_episode_end = [&](const EpisodeRecord& r) {
      write_line(*out, episode_json(r));
      out->flush();
      progress.episode_done(r);
    };
    if (trace.is_open()) {
      hooks.on_step = [&](const StepRecord& r) { write_line(trace, step_json(r)); };
    }
    for (int t = 0; t < cfg.trials; ++t) {
      Trial trial = t == 0 ? std::move(first) : make_trial(cfg, t);
      trial.run(hooks);
      progress.trial_done();
    }
    if (!*out || (trace.is_open() && !trace)) {
      std::cerr << "rtmba run: writing " << (!*out ? "--out " + cfg.out : "--trace " + cfg.trace)
                << " failed\n";
      return kExitFailure;
    }
  } catch (const std::exception& e) {
    std::cerr << "rtmba run: " << e.what() << '\n';
    return kExitFailure;
  }
  return 0;
}

int main_impl(int argc, char** argv) {
  CLI::App app{"rtmba " + std::string(kVersion) +
               ": real-time model-based reinforcement learning (Hester, Quinlan & Stone, "
               "ICRA 2012). Exit codes: 0 ok, 2 bad input (nothing written), 1 run failed."};
  app.name("rtmba");
  app.set_version_flag("--version", std::string(kVersion));
  app.require_subcommand(1);
  RunConfig cfg;
  CLI::App* run = app.add_subcommand(
      "run",
      "Run an agent in an environment for N episodes and write JSON lines. Sequential agents run "
      "in lockstep (the environment waits for them); threaded agents at --actrate Hz");
  const auto opts = add_run_options(*run, cfg);
  run->footer(
      "Defaults follow the reference runner (SPEC B.5): --env mcar is the stochastic task unless "
      "--deterministic is given (the paper's and issue examples use --deterministic); the car runs "
      "at 20 Hz for 10 s episodes (SPEC A.1). Options that do not apply to the chosen agent or "
      "environment are refused. Output: the first JSON line is the configuration (type "
      "\"config\", with version and the settings actually built), then one line per episode "
      "(type \"episode\": trial, episode, return, steps, terminal, wall_seconds, and stats, the "
      "agent's cumulative counters). Trials and episodes count from 0. A progress bar is drawn on "
      "stderr when it is a terminal.\n\nExample:\n  rtmba run --agent dyna --env mcar "
      "--deterministic --episodes 200 --seed 1 --out d.jsonl");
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
  if (cfg.has("--deterministic")) {
    cfg.stochastic = false;
  }
  cfg.lag = cfg.has("--lag");
  if (cfg.has("--reference-timing")) {
    cfg.hz = kReferenceCarHz;
  }
  return run_command(cfg);
}

}  // namespace
}  // namespace rtmba::cli

int main(int argc, char** argv) {
  return rtmba::cli::main_impl(argc, argv);
}
