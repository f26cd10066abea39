// SPDX-License-Identifier: MIT
// RTMBA on Mountain Car: the paper's TEXPLORE random forest and UCT(lambda), threaded, acting at
// 25 Hz while the model thread learns and the planning thread plans in the background.
//
//   example_mountain_car [episodes] [hz]
#include <cstdio>
#include <cstdlib>

#include <rtmba/rtmba.hpp>

int main(int argc, char** argv) {
  using namespace rtmba;
  const int episodes = argc > 1 ? std::atoi(argv[1]) : 10;
  const double hz = argc > 2 ? std::atof(argv[2]) : 25.0;
  constexpr std::uint64_t kSeed = 1;

  // Trial 0 of experiment seed kSeed, by the seed layout of rtmba/agent/texplore.hpp.
  const TrialSeeds seeds = trial_seeds(kSeed, 0);
  MountainCar env(MountainCarConfig{.stochastic = false, .seed = seeds.env});
  auto agent = make_texplore_threaded(describe_task(env), TexploreOptions{.seed = seeds.agent});

  NoObserver observer;
  const auto records =
      run_episodes(env, agent, RunnerConfig{.episodes = episodes}, observer, FixedRate(hz));
  std::printf("episode  steps  wall_s  act_p50_us  act_max_us  model_versions  rollouts\n");
  for (const EpisodeRecord& r : records) {
    std::printf("%7d  %5d  %6.2f  %10.1f  %10.1f  %14.0f  %8.0f\n", r.episode + 1, r.steps,
                r.wall_seconds, r.act_latency.p50 * 1e6, r.act_latency.max * 1e6,
                r.agent_stats.at("model_versions"), r.agent_stats.at("planner.rollouts"));
  }
  return 0;
}
