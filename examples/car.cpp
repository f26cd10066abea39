// SPDX-License-Identifier: MIT
// The car's velocity control from 2 to 7 m/s at 20 Hz in real time (the world does not wait for
// the agent): RTMBA (threaded forest + UCT) learning on-line, beside the tuned PID baseline.
//
//   example_car [EPISODES]          episodes of 10 s (default 20): each one's return and misses
//   example_car --forever [SECONDS] one continuing task with no step cap, until Ctrl-C (or
//                                   SECONDS), with the agent's statistics every 5 s
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <stop_token>
#include <string_view>

#include <rtmba/rtmba.hpp>

namespace {

using namespace rtmba;
using WallClock = std::chrono::steady_clock;

constexpr std::uint64_t kSeed = 1;
constexpr double kHz = 20.0;
constexpr std::chrono::seconds kReportEvery{5};

std::atomic<bool> interrupted{false};  // set by Ctrl-C; lock-free, so signal-safe
static_assert(std::atomic<bool>::is_always_lock_free);

extern "C" void on_interrupt(int /*signal*/) {
  interrupted = true;
}

// Reports every kReportEvery of wall time and asks the runner to stop on Ctrl-C or at the limit.
// Runs on the world's thread, after each tick.
template <class A>
struct Monitor {
  A* agent;
  std::stop_source* stop;
  WallClock::time_point start = WallClock::now();
  WallClock::time_point deadline = WallClock::time_point::max();
  WallClock::time_point next_report = start + kReportEvery;
  double reward = 0.0;
  long ticks = 0;
  long held = 0;

  void on_step(const StepRecord& r) {
    reward += r.reward;
    ++ticks;
    held += r.held ? 1 : 0;
    const auto now = WallClock::now();
    if (now >= next_report) {
      next_report += kReportEvery;
      const Stats s = agent->stats();
      std::printf(
          "%6.0f s  ticks %7ld  held %4ld  mean reward %8.2f  experiences %8.0f  plan "
          "steps %9.0f  velocity %5.2f -> %5.2f\n",
          std::chrono::duration<double>(now - start).count(), ticks, held,
          reward / static_cast<double>(ticks), s.at("experiences_learned"), s.at("plan_steps"),
          r.next_state[1], r.next_state[0]);
      std::fflush(stdout);
    }
    if (interrupted || now >= deadline) {
      stop->request_stop();
    }
  }
};

int run_forever(double seconds) {
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  const TrialSeeds seeds = trial_seeds(kSeed, 0);
  CarVelocity env(
      CarVelocityConfig{.task = CarTask::kUp2to7, .control_hz = kHz, .seed = seeds.env});
  auto agent = make_texplore_threaded(describe_task(env), TexploreOptions{.seed = seeds.agent});
  std::stop_source stop;
  Monitor<decltype(agent)> monitor{.agent = &agent, .stop = &stop};
  if (seconds > 0) {
    monitor.deadline = monitor.start + std::chrono::duration_cast<WallClock::duration>(
                                           std::chrono::duration<double>(seconds));
  }
  RunnerConfig cfg{.episodes = 1, .max_steps = kNoStepCap};
  cfg.stop = stop.get_token();
  const auto records = run_episodes(env, agent, cfg, monitor, RealTime(kHz));
  const EpisodeRecord& r = records.at(0);
  std::printf(
      "stopped after %d ticks (%.1f s): return %.1f, deadline misses %llu, act() p50 %.1f "
      "us, p99 %.1f us, max %.1f us\n",
      r.steps, r.wall_seconds, r.episode_return, static_cast<unsigned long long>(r.deadline_misses),
      r.act_latency.p50 * 1e6, r.act_latency.p99 * 1e6, r.act_latency.max * 1e6);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::string_view(argv[1]) == "--forever") {
    return run_forever(argc > 2 ? std::atof(argv[2]) : 0.0);
  }
  const int episodes = argc > 1 ? std::atoi(argv[1]) : 20;
  const TrialSeeds seeds = trial_seeds(kSeed, 0);
  const CarVelocityConfig car{.task = CarTask::kUp2to7, .control_hz = kHz, .seed = seeds.env};

  CarVelocity env(car);
  auto agent = make_texplore_threaded(describe_task(env), TexploreOptions{.seed = seeds.agent});
  const auto learned =
      run_episodes(env, agent, RunnerConfig{.episodes = episodes}, NoObserver{}, RealTime(kHz));

  CarVelocity pid_env(car);
  PidController pid(PidConfig{}, kHz);
  const auto baseline = run_episodes(pid_env, pid, RunnerConfig{.episodes = episodes});

  std::printf("episode  rtmba_return  deadline_misses  pid_return\n");
  for (std::size_t i = 0; i < learned.size(); ++i) {
    std::printf("%7zu  %12.1f  %15llu  %10.1f\n", i + 1, learned[i].episode_return,
                static_cast<unsigned long long>(learned[i].deadline_misses),
                baseline[i].episode_return);
  }
  return 0;
}
