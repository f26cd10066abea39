// SPDX-License-Identifier: MIT
// The MuJoCo pendulum swing-up at 50 Hz in real time (the world does not wait for the agent):
// RTMBA (threaded forest + UCT, the paper's TEXPLORE) learning on-line to swing a pendulum whose
// motor cannot lift it directly up from hanging and hold it, beside the energy swing-up with LQR
// balance a control engineer would write (docs/mujoco.md). Built with the MuJoCo component.
//
//   example_mujoco_pendulum [EPISODES] [DATA_DIR]
//     EPISODES  10-s episodes (default 10): each one's return, deadline misses and act() times
//     DATA_DIR  the directory of pendulum.xml and pendulum.json (default: the project's
//               data/mujoco, RTMBA_MUJOCO_DATA_DIR)
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>

#include <rtmba/mujoco/baselines.hpp>
#include <rtmba/mujoco/mujoco_env.hpp>
#include <rtmba/rtmba.hpp>

namespace {

using namespace rtmba;

constexpr std::uint64_t kSeed = 1;
constexpr int kMaxEpisodes = 10'000;

}  // namespace

int main(int argc, char** argv) {
  const int episodes = argc > 1 ? std::atoi(argv[1]) : 10;
  if (episodes < 1 || episodes > kMaxEpisodes) {
    std::fprintf(stderr,
                 "example_mujoco_pendulum: EPISODES is '%s', expected an integer in [1, %d]\n",
                 argc > 1 ? argv[1] : "", kMaxEpisodes);
    return 2;
  }
  const std::filesystem::path dir =
      argc > 2 ? std::filesystem::path(argv[2]) : std::filesystem::path(RTMBA_MUJOCO_DATA_DIR);
  try {
    const TrialSeeds seeds = trial_seeds(kSeed, 0);
    const MujocoEnvConfig cfg{
        .model = dir / "pendulum.xml", .description = dir / "pendulum.json", .seed = seeds.env};

    // RTMBA: act() answers at once from the planner's latest values; the model learns and UCT
    // plans in background threads. The real-time clock ticks at the task's 50 Hz whether or not
    // the agent has answered (a late answer is a deadline miss; the last action is held).
    MujocoEnv env(cfg);
    TexploreOptions options = TexploreOptions::paper();
    options.seed = seeds.agent;
    auto agent = make_texplore_threaded(describe_task(env), options);
    const auto learned = run_episodes(env, agent, RunnerConfig{.episodes = episodes}, NoObserver{},
                                      RealTime(env.control_hz()));

    // The baseline on the same starts (lockstep: a control law needs no wall time).
    MujocoEnv base_env(cfg);
    PendulumSwingUp baseline;
    const auto controlled = run_episodes(base_env, baseline, RunnerConfig{.episodes = episodes});

    std::printf(
        "episode  rtmba_return  deadline_misses  act_p99_us  act_max_us  baseline_return\n");
    for (std::size_t i = 0; i < learned.size(); ++i) {
      std::printf("%7zu  %12.1f  %15llu  %10.1f  %10.1f  %15.1f\n", i + 1,
                  learned[i].episode_return,
                  static_cast<unsigned long long>(learned[i].deadline_misses),
                  learned[i].act_latency.p99 * 1e6, learned[i].act_latency.max * 1e6,
                  controlled[i].episode_return);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "example_mujoco_pendulum: %s\n", e.what());
    return 1;
  }
  return 0;
}
