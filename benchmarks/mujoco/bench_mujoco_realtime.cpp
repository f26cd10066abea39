// SPDX-License-Identifier: MIT
// RTMBA's act() under the real-time clock in a MuJoCo run (benchmarks/mujoco/README.md).
//
//   bench_mujoco_realtime latency [SECONDS]  (default 60)
//     RTMBA (TEXPLORE threaded, the paper's options) on the MuJoCo pendulum at its 50 Hz, then
//     on the car (2 to 7 m/s) at the same 50 Hz, in 10-s episodes for SECONDS each, in this
//     build: act() p50, p99 and max of each run and the ratio of the MuJoCo run's p99 to the
//     car's (the aim: at most 1.5).
//   bench_mujoco_realtime 1khz [SECONDS] [PRIORITY]   (defaults 600 and 0)
//     RTMBA on the pendulum at 1,000 Hz (data/mujoco/pendulum_1khz.json: a 1-ms timestep, one
//     mj_step per tick, 10-s episodes) under the real-time clock for SECONDS: the deadline
//     misses, held steps, clock overruns (ticks the world thread itself ran a period late: the
//     machine could not keep up) and act() p99 and max (the aim: 0 misses, max at most 100 us).
//     PRIORITY 1-99 runs the world's thread under SCHED_FIFO at that priority, as a robot's
//     torque loop runs (RealTime::set_thread_priority, docs/latency.md#real-time-priority); 0
//     leaves it an ordinary thread.
//
// p50 and p99 are the medians over the episodes of each episode's (the runner's per-episode
// act() latency), "worst p99" the largest episode's, max the largest single call. The program
// prints what it measured; it does not judge it (the exit status is 0 unless a run fails).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <rtmba/mujoco/mujoco_env.hpp>
#include <rtmba/rtmba.hpp>

namespace {

using namespace rtmba;
namespace fs = std::filesystem;

constexpr std::uint64_t kSeed = 1;
constexpr double kLatencyHz = 50.0;
constexpr double kEpisodeSeconds = 10.0;
constexpr double kMaxSeconds = 86400.0;
// The forest keeps at most this many experiences at 1 kHz (10 s of them): a 10-minute run
// would otherwise learn 600,000 and its trees grow past a gigabyte.
constexpr std::size_t kMaxExperiences1kHz = 10'000;

struct Summary {
  double p50 = 0.0;
  double p99 = 0.0;
  double worst_p99 = 0.0;
  double max = 0.0;
  unsigned long long misses = 0;
  unsigned long long held = 0;
  unsigned long long overruns = 0;  ///< ticks the world itself ran a period late
  long steps = 0;
  double seconds = 0.0;
  int episodes = 0;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n == 0 ? 0.0 : (n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]));
}

Summary summarize(const std::vector<EpisodeRecord>& records) {
  Summary s;
  std::vector<double> p50;
  std::vector<double> p99;
  for (const EpisodeRecord& r : records) {
    p50.push_back(r.act_latency.p50);
    p99.push_back(r.act_latency.p99);
    s.worst_p99 = std::max(s.worst_p99, r.act_latency.p99);
    s.max = std::max(s.max, r.act_latency.max);
    s.misses += r.deadline_misses;
    s.held += r.held_steps;
    s.overruns += r.clock_overruns;
    s.steps += r.steps;
    s.seconds += r.wall_seconds;
  }
  s.p50 = median(p50);
  s.p99 = median(p99);
  s.episodes = static_cast<int>(records.size());
  return s;
}

void print(const char* name, const Summary& s) {
  std::printf(
      "%-22s episodes %4d  steps %8ld  wall %7.1f s  act() p50 %6.2f us  p99 %6.2f us  worst "
      "p99 %7.2f us  max %8.2f us  deadline misses %llu  held steps %llu  clock overruns %llu\n",
      name, s.episodes, s.steps, s.seconds, s.p50 * 1e6, s.p99 * 1e6, s.worst_p99 * 1e6,
      s.max * 1e6, s.misses, s.held, s.overruns);
  std::fflush(stdout);
}

// `seconds` of real time in 10-s episodes (the last one shorter), at most `steps_cap` steps each.
template <class Env>
Summary run_rtmba(Env& env, double hz, double seconds, TexploreOptions options, int priority = 0) {
  auto agent = make_texplore_threaded(describe_task(env), options);
  const long total = std::max(1L, static_cast<long>(seconds * hz + 0.5));
  const long per_episode = static_cast<long>(kEpisodeSeconds * hz + 0.5);
  std::vector<EpisodeRecord> all;
  for (long done = 0; done < total;) {
    const long n = std::min(per_episode, total - done);
    RunnerConfig cfg{.episodes = 1, .max_steps = static_cast<int>(n)};
    cfg.trial = 0;
    RealTime clock(hz);
    clock.set_thread_priority(priority);
    auto records = run_episodes(env, agent, cfg, NoObserver{}, clock);
    all.insert(all.end(), records.begin(), records.end());
    done += n;
  }
  return summarize(all);
}

fs::path data_dir() {
  // NOLINTNEXTLINE(concurrency-mt-unsafe): read before any thread starts
  const char* env = std::getenv("RTMBA_MUJOCO_DATA");
  return (env != nullptr && *env != '\0') ? fs::path(env) : fs::path(RTMBA_MUJOCO_DATA_DIR);
}

double seconds_arg(int argc, char** argv, double fallback) {
  if (argc < 3) {
    return fallback;
  }
  char* end = nullptr;
  const double s = std::strtod(argv[2], &end);
  if (end == argv[2] || *end != '\0' || !(s > 0.0) || s > kMaxSeconds) {
    throw std::invalid_argument(std::string("SECONDS is '") + argv[2] +
                                "', expected a number of seconds in (0, 86400]");
  }
  return s;
}

// PRIORITY, the fourth argument: 0 (the default) or a SCHED_FIFO priority in [1, 99].
int priority_arg(int argc, char** argv) {
  if (argc < 4) {
    return 0;
  }
  char* end = nullptr;
  const long p = std::strtol(argv[3], &end, 10);
  if (end == argv[3] || *end != '\0' || !limits::kRealtimePriority.contains(p)) {
    throw std::invalid_argument(std::string("PRIORITY is '") + argv[3] +
                                "', expected an integer in [0, 99] (0: an ordinary thread)");
  }
  return static_cast<int>(p);
}

int latency(double seconds) {
  const TrialSeeds seeds = trial_seeds(kSeed, 0);
  TexploreOptions options = TexploreOptions::paper();
  options.seed = seeds.agent;
  const fs::path d = data_dir() / "pendulum.json";
  MujocoEnv pendulum({mujoco_model_of(d), d, seeds.env});
  if (pendulum.control_hz() != kLatencyHz) {
    throw std::invalid_argument(d.string() + ": control_hz is not 50");
  }
  const Summary mj = run_rtmba(pendulum, kLatencyHz, seconds, options);
  print("mujoco-pendulum 50 Hz", mj);
  CarVelocity car(
      CarVelocityConfig{.task = CarTask::kUp2to7, .control_hz = kLatencyHz, .seed = seeds.env});
  const Summary cv = run_rtmba(car, kLatencyHz, seconds, options);
  print("car2to7 50 Hz", cv);
  std::printf(
      "act() p99 ratio mujoco / car: %.2f (median episode), %.2f (worst episode); aim <= 1.5\n",
      mj.p99 / cv.p99, mj.worst_p99 / cv.worst_p99);
  return 0;
}

int loop_1khz(double seconds, int priority) {
  const TrialSeeds seeds = trial_seeds(kSeed, 0);
  TexploreOptions options = TexploreOptions::paper();
  options.seed = seeds.agent;
  options.forest.max_experiences = kMaxExperiences1kHz;
  const fs::path d = data_dir() / "pendulum_1khz.json";
  MujocoEnv env({mujoco_model_of(d), d, seeds.env});
  const double hz = env.control_hz();
  const Summary s = run_rtmba(env, hz, seconds, options, priority);
  print("mujoco-pendulum 1 kHz", s);
  std::printf(
      "1 kHz for %.0f s, world thread %s: %llu deadline misses (aim 0), act() max %.1f us (aim "
      "<= 100 us)\n",
      seconds, priority > 0 ? ("SCHED_FIFO " + std::to_string(priority)).c_str() : "ordinary",
      s.misses, s.max * 1e6);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string_view mode = argc > 1 ? argv[1] : "";
  try {
    if (mode == "latency") {
      return latency(seconds_arg(argc, argv, 60.0));
    }
    if (mode == "1khz") {
      return loop_1khz(seconds_arg(argc, argv, 600.0), priority_arg(argc, argv));
    }
    std::fprintf(stderr,
                 "usage: bench_mujoco_realtime latency [SECONDS] | 1khz [SECONDS] [PRIORITY]\n");
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_mujoco_realtime: %s\n", e.what());
    return 1;
  }
}
