// SPDX-License-Identifier: MIT
// A resumed ThreadedRTMBA carries its skill (issue 10): the threaded forest + UCT agent learns
// deterministic Mountain Car for 10 episodes under a real-time clock, is saved, and then (a) the
// same agent runs 5 more episodes while (b) a new process (fork) loads the file into a freshly
// built agent and runs 5 episodes on a copy of the same environment. Real-time runs are not
// reproducible, so the test compares what real time cannot blur: for each seed both far below a
// fresh agent's 150-250 steps, and over the 3 seeds (15 episodes each) (b)'s mean within 10 % of
// (a)'s. (Per seed, five episodes of one uninterrupted agent already differ by up to 20 steps
// from its previous five: 108 then 88 for seed 3 in one run.)
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/checkpoint.hpp>
#include <rtmba/agent/texplore.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/experiment/runner.hpp>

#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

using namespace rtmba;

namespace {

// The world ticks 25 times per simulated second, run kSpeedup times faster than wall time (a
// wall period of 1 / (25 kSpeedup) s) so that 3 seeds fit the slow-test budget; the agent's
// threads get that much less wall time per step than at 25 Hz.
constexpr double kHz = 25.0;
constexpr double kSpeedup = 4.0;
constexpr double kFreshAgentSteps = 150.0;  // a fresh agent's first episodes take 150-250+

double mean_steps(const std::vector<EpisodeRecord>& records) {
  double sum = 0.0;
  for (const EpisodeRecord& r : records) {
    sum += r.steps;
  }
  return sum / static_cast<double>(records.size());
}

std::vector<EpisodeRecord> run(MountainCar& env,
                               ThreadedRTMBA<RandomForest, UCT<RandomForest>>& agent,
                               int episodes) {
  NoObserver none;
  return run_episodes(env, agent, RunnerConfig{.episodes = episodes, .seed_agent = false}, none,
                      RealTime(kHz, kSpeedup));
}

struct Resume {
  double before = 0.0;  // mean steps of episodes 6-10
  double a = 0.0;       // the same agent, episodes 11-15
  double b = 0.0;       // loaded in a new process, episodes 11-15
};

Resume resume(std::uint64_t seed, const std::filesystem::path& file) {
  const TrialSeeds seeds = trial_seeds(seed, 0);
  MountainCar env(MountainCarConfig{.stochastic = false, .seed = seeds.env});
  const TaskDescription task = describe_task(env);
  auto agent = make_texplore_threaded(task, TexploreOptions{.seed = seeds.agent});
  NoObserver none;
  const auto first =
      run_episodes(env, agent, RunnerConfig{.episodes = 10}, none, RealTime(kHz, kSpeedup));
  REQUIRE(first.size() == 10);
  save_checkpoint(agent, file);  // while the planning threads run
  agent.stop();                  // fork with no thread of the agent planning

  int fds[2];
  REQUIRE(::pipe(fds) == 0);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {  // the new process: a fresh agent, the file, the same environment
    ::close(fds[0]);
    double mean = -1.0;
    try {
      auto fresh = make_texplore_threaded(task, TexploreOptions{.seed = seeds.agent});
      load_checkpoint(fresh, file);
      mean = mean_steps(run(env, fresh, 5));
    } catch (...) {
      mean = -2.0;
    }
    const bool ok = ::write(fds[1], &mean, sizeof mean) == static_cast<ssize_t>(sizeof mean);
    ::_exit(ok ? 0 : 1);
  }
  ::close(fds[1]);
  Resume out;
  out.a = mean_steps(run(env, agent, 5));  // beside the new process, as loaded as it
  double b = -3.0;
  const bool got = ::read(fds[0], &b, sizeof b) == static_cast<ssize_t>(sizeof b);
  ::close(fds[0]);
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  REQUIRE(got);
  REQUIRE(WIFEXITED(status));
  REQUIRE(WEXITSTATUS(status) == 0);
  out.b = b;
  out.before = mean_steps(std::vector<EpisodeRecord>(first.begin() + 5, first.end()));
  return out;
}

}  // namespace

TEST_CASE("RTMBA checkpoint: a resumed agent carries its skill into a new process",
          "[realtime][slow][threaded][checkpoint]") {
  const auto dir =
      std::filesystem::temp_directory_path() / ("rtmba-resume-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto t0 = std::chrono::steady_clock::now();
  double sum_a = 0.0;
  double sum_b = 0.0;
  for (const std::uint64_t seed : {1, 2, 3}) {
    CAPTURE(seed);
    const Resume r = resume(seed, dir / ("seed" + std::to_string(seed) + ".ckpt"));
    std::printf(
        "seed %d: episodes 6-10 %.1f steps, then the same agent %.1f, loaded in a new "
        "process %.1f\n",
        static_cast<int>(seed), r.before, r.a, r.b);
    REQUIRE(r.b > 0.0);             // the child loaded and ran
    CHECK(r.a < kFreshAgentSteps);  // the agent had learned
    CHECK(r.b < kFreshAgentSteps);  // and the loaded one has its skill
    sum_a += r.a;
    sum_b += r.b;
  }
  // Over the 3 seeds (15 episodes each): within 10 %.
  CHECK(std::abs(sum_b - sum_a) <= 0.10 * sum_a);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("threaded resume: 3 seeds in %.1f s (speedup %.0f)\n", seconds, kSpeedup);
  std::filesystem::remove_all(dir);
}
