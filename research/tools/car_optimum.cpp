// SPDX-License-Identifier: MIT
//
// rtmba-car-optimum: the optimal-control reference of the car's velocity tasks
// (research/docs/car_study.md#the-optimum). For the episodes `rtmba run --env ENV --seed S` plays
// (the same environment seed, the same seed experiences drawn, so the same start and target
// velocities and start throttle), the best return found by solve_car_optimum() over CarVelocity's
// own dynamics, written as `rtmba run` JSON lines (a config line, then one episode line per
// episode, with `agent` "optimum"), so benchmarks/paper/plot.py and paperstats.py read it as one
// more series.
// --refine also solves every episode with all cells halved and records that return too (and the
// largest relative change seen on stderr): the check that the cells are fine enough.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <rtmba/agent/texplore.hpp>
#include <rtmba/env/car_velocity.hpp>
#include <rtmba/version.hpp>

#include <rtmba_build_info.hpp>
#include <rtmba_research/car_optimum.hpp>

namespace {

using rtmba::CarTask;
using rtmba::CarVelocityConfig;
using rtmba::research::CarOptimumConfig;

struct Options {
  std::string env = "carrandom";
  int episodes = 1;
  int trials = 1;
  std::uint64_t seed = 1;
  double hz = rtmba::kDefaultCarHz;
  bool lag = false;
  bool refine = false;
  std::string out;
  CarOptimumConfig cells;
};

CarTask task_of(const std::string& env) {
  if (env == "car2to7") {
    return CarTask::kUp2to7;
  }
  if (env == "car7to2") {
    return CarTask::kDown7to2;
  }
  return CarTask::kRandom;
}

CarOptimumConfig halved(const CarOptimumConfig& c) {
  CarOptimumConfig h = c;
  h.velocity_cell /= 2.0;
  h.brake_cell /= 2.0;
  h.brake_velocity_cell /= 2.0;
  h.max_states *= 2;
  return h;
}

int run(int argc, char** argv) {
  Options opt;
  CLI::App app{
      "The best return of each episode rtmba run plays on a car velocity task, by dynamic "
      "programming over the task's dynamics; writes rtmba run JSON lines"};
  app.add_option("--env", opt.env, "car task")
      ->check(CLI::IsMember({"carrandom", "car2to7", "car7to2"}));
  app.add_option("--episodes", opt.episodes, "episodes per trial")->check(CLI::Range(1, 1000000));
  app.add_option("--trials", opt.trials, "trials (trial t: the environment seed of rtmba run's)")
      ->check(CLI::Range(1, 1000));
  app.add_option("--seed", opt.seed, "experiment seed, as rtmba run's --seed");
  app.add_option("--hz", opt.hz, "control rate (Hz); an episode is 10 s")
      ->check(CLI::Range(0.1, 10000.0));
  app.add_flag("--lag", opt.lag, "the brake actuator's lag (as rtmba run --lag)");
  app.add_option("--velocity-cell", opt.cells.velocity_cell, "dedup cell of the velocity (m/s)")
      ->check(CLI::Range(1e-5, 1.0));
  app.add_option("--brake-cell", opt.cells.brake_cell, "lag: dedup cell of the true brake")
      ->check(CLI::Range(1e-5, 1.0));
  app.add_option("--brake-velocity-cell", opt.cells.brake_velocity_cell,
                 "lag: dedup cell of the brake actuator's velocity (1/s)")
      ->check(CLI::Range(1e-5, 1.0));
  app.add_option("--max-states", opt.cells.max_states,
                 "beam: at most this many states per step (0 = all)");
  app.add_flag("--refine", opt.refine,
               "also solve with every cell halved (and the beam doubled); records refined_return");
  app.add_option("--out", opt.out, "JSON lines file (default: stdout)");
  CLI11_PARSE(app, argc, argv);

  std::ofstream file;
  if (!opt.out.empty()) {
    file.open(opt.out);
    if (!file) {
      throw std::runtime_error("cannot open " + opt.out + " for writing");
    }
  }
  std::ostream& out = opt.out.empty() ? std::cout : file;
  const nlohmann::ordered_json config = {
      {"type", "config"},
      {"version", rtmba::kVersion},
      {"commit", rtmba::build_info::kCommit},  // provenance, as rtmba run's config line
      {"dirty", rtmba::build_info::kDirty},
      {"command", "car-optimum"},
      {"agent", "optimum"},
      {"env", opt.env},
      {"episodes", opt.episodes},
      {"trials", opt.trials},
      {"seed", opt.seed},
      {"seeds", "trial t: env derive_seed(seed, 2t), as rtmba run"},
      {"lag", opt.lag},
      {"hz", opt.hz},
      {"velocity_cell", opt.cells.velocity_cell},
      {"brake_cell", opt.cells.brake_cell},
      {"brake_velocity_cell", opt.cells.brake_velocity_cell},
      {"max_states", opt.cells.max_states},
      {"refine", opt.refine}};
  out << config.dump() << '\n';
  double worst_change = 0.0;
  for (int trial = 0; trial < opt.trials; ++trial) {
    CarVelocityConfig cc;
    cc.task = task_of(opt.env);
    cc.control_hz = opt.hz;
    cc.brake_lag = opt.lag;
    cc.seed = rtmba::trial_seeds(opt.seed, trial).env;
    const auto starts = rtmba::research::car_episode_starts(cc, opt.episodes);
    for (int e = 0; e < opt.episodes; ++e) {
      const rtmba::CarVelocity& env = starts[static_cast<std::size_t>(e)];
      const auto t0 = std::chrono::steady_clock::now();
      const rtmba::research::CarOptimum best =
          rtmba::research::solve_car_optimum(env, env.max_steps(), opt.cells);
      const double secs =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const rtmba::State s = env.sensation();
      nlohmann::ordered_json rec = {{"type", "episode"},
                                    {"trial", trial},
                                    {"episode", e},
                                    {"return", best.episode_return},
                                    {"steps", env.max_steps()},
                                    {"terminal", false},
                                    {"wall_seconds", secs},
                                    {"target_velocity", s[0]},
                                    {"start_velocity", s[1]},
                                    {"start_throttle", s[2]},
                                    {"max_states", best.max_states},
                                    {"expansions", best.expansions}};
      if (opt.refine) {
        const rtmba::research::CarOptimum fine =
            rtmba::research::solve_car_optimum(env, env.max_steps(), halved(opt.cells));
        rec["refined_return"] = fine.episode_return;
        const double scale = std::max(1.0, std::abs(fine.episode_return));
        worst_change =
            std::max(worst_change, std::abs(fine.episode_return - best.episode_return) / scale);
      }
      out << rec.dump() << '\n';
      out.flush();
    }
  }
  if (opt.refine) {
    std::cerr << "rtmba-car-optimum: halving the cells changed a return by at most "
              << 100.0 * worst_change << " %\n";
  }
  return 0;
}

}  // namespace

// Everything, the command line's set-up included, may throw; main() reports it and exits with 2.
int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "rtmba-car-optimum: " << e.what() << '\n';
  } catch (...) {
    std::cerr << "rtmba-car-optimum: unknown error\n";
  }
  return 2;
}
