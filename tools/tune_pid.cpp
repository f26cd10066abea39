// SPDX-License-Identifier: MIT
//
// rtmba-tune-pid: the reproducible gain search behind PidConfig's defaults (docs/pid.md).
//
// Evaluates PID gains on the simulated random-velocities task (carrandom) with a fixed
// environment seed, so every candidate sees the same episodes (common random numbers). Search:
// a coarse grid over (kp, ki, kd), then a pattern search (each gain scaled up and down by a
// factor that halves towards 1 when no move helps). Prints one JSON line per stage and mode,
// and the best gains re-evaluated on 10000 held-out episodes (seed + 1000).

#include <array>
#include <cstdint>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <rtmba/agent/pid_controller.hpp>
#include <rtmba/env/car_velocity.hpp>

namespace {

using rtmba::CarTask;
using rtmba::CarVelocity;
using rtmba::PidConfig;
using rtmba::PidController;

constexpr std::uint64_t kHoldoutSeedOffset = 1000;  // held-out episodes: seed + this
constexpr int kHoldoutEpisodes = 10000;             // ... this many of them
constexpr double kInitialFactor = 2.0;              // pattern search: first scale factor
constexpr double kFinalFactor = 1.02;               // ... stops below this
constexpr double kZeroKick = 0.002;                 // a zero gain moves to this first

struct Gains {
  double kp = 0.0;
  double ki = 0.0;
  double kd = 0.0;
};

struct Options {
  int episodes = 1000;
  std::uint64_t seed = 1;
  double hz = 20.0;
  bool direct = false;
  bool both = false;
};

// Mean return per episode of `g` over `episodes` carrandom episodes from `seed`.
double evaluate(const Gains& g, bool direct, const Options& opt, std::uint64_t seed) {
  CarVelocity env({.task = CarTask::kRandom, .control_hz = opt.hz, .seed = seed});
  PidConfig cfg;
  cfg.kp = g.kp;
  cfg.ki = g.ki;
  cfg.kd = g.kd;
  cfg.direct = direct;
  PidController pid(cfg, opt.hz);
  double total = 0.0;
  for (int ep = 0; ep < opt.episodes; ++ep) {
    env.reset();
    double ret = 0.0;
    if (direct) {
      pid.reset();
      for (int t = 0; t < env.max_steps(); ++t) {
        const auto [thr, brk] = pid.pedals(env.sensation());
        ret += env.apply_pedals(thr, brk);
      }
    } else {
      rtmba::Action a = pid.first_action(env.sensation());
      for (int t = 0; t < env.max_steps(); ++t) {
        const double r = env.apply(a);
        ret += r;
        if (t + 1 < env.max_steps()) {
          a = pid.next_action(r, env.sensation());
        }
      }
      pid.last_action(0.0);
    }
    total += ret;
  }
  return total / opt.episodes;
}

nlohmann::json line(const std::string& stage,
                    bool direct,
                    const Gains& g,
                    double mean,
                    int evaluations,
                    const Options& opt) {
  return nlohmann::json{{"stage", stage},
                        {"mode", direct ? "direct" : "actions"},
                        {"kp", g.kp},
                        {"ki", g.ki},
                        {"kd", g.kd},
                        {"mean_return", mean},
                        {"evaluations", evaluations},
                        {"episodes", opt.episodes},
                        {"seed", opt.seed},
                        {"hz", opt.hz},
                        {"task", "carrandom"}};
}

void tune(bool direct, const Options& opt) {
  const std::vector<double> kps{0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0};
  const std::vector<double> kis{0.0, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0};
  const std::vector<double> kds{0.0, 0.003, 0.01, 0.03, 0.1, 0.3};
  Gains best;
  double best_mean = -1e300;
  int evals = 0;
  for (const double kp : kps) {
    for (const double ki : kis) {
      for (const double kd : kds) {
        const Gains g{kp, ki, kd};
        const double m = evaluate(g, direct, opt, opt.seed);
        ++evals;
        if (m > best_mean) {
          best_mean = m;
          best = g;
        }
      }
    }
  }
  std::cout << line("grid", direct, best, best_mean, evals, opt).dump() << '\n';

  for (double factor = kInitialFactor; factor > kFinalFactor;) {
    bool moved = false;
    for (int k = 0; k < 3; ++k) {
      for (const bool up : {true, false}) {
        Gains g = best;
        std::array<double*, 3> field{&g.kp, &g.ki, &g.kd};
        double& x = *field[static_cast<std::size_t>(k)];
        if (x == 0.0) {
          if (!up) {
            continue;
          }
          x = kZeroKick;
        } else {
          x = up ? x * factor : x / factor;
        }
        const double m = evaluate(g, direct, opt, opt.seed);
        ++evals;
        if (m > best_mean) {
          best_mean = m;
          best = g;
          moved = true;
        }
      }
    }
    if (!moved) {
      factor = 1.0 + (factor - 1.0) / 2.0;
    }
  }
  std::cout << line("refined", direct, best, best_mean, evals, opt).dump() << '\n';
  Options held = opt;
  held.episodes = kHoldoutEpisodes;
  held.seed = opt.seed + kHoldoutSeedOffset;
  const double holdout = evaluate(best, direct, held, held.seed);
  const nlohmann::json h = line("holdout", direct, best, holdout, evals, held);
  std::cout << h.dump() << '\n';
}

}  // namespace

static int run(int argc, char** argv) {
  Options opt;
  CLI::App app{"Tune the PID velocity controller's gains on the simulated random-velocities task"};
  app.add_option("--episodes", opt.episodes, "episodes per evaluation")
      ->check(CLI::Range(1, 1000000));
  app.add_option("--seed", opt.seed, "environment seed of the tuning episodes");
  app.add_option("--hz", opt.hz, "control rate (Hz); episodes last 10 s")
      ->check(CLI::Range(0.1, 10000.0));
  app.add_flag("--direct", opt.direct, "tune the direct pedal-command variant instead");
  app.add_flag("--both", opt.both, "tune both variants (pedal actions, then direct)");
  CLI11_PARSE(app, argc, argv);
  if (opt.both || !opt.direct) {
    tune(false, opt);
  }
  if (opt.both || opt.direct) {
    tune(true, opt);
  }
  return 0;
}

// Everything, the command line's set-up included, may throw; main() reports it and exits with 2.
int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "rtmba-tune-pid: " << e.what() << '\n';
  } catch (...) {
    std::cerr << "rtmba-tune-pid: unknown error\n";
  }
  return 2;
}
