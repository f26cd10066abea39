// SPDX-License-Identifier: MIT
// The car's velocity control from 2 to 7 m/s at 20 Hz: RTMBA (threaded forest + UCT) learning
// on-line, beside the tuned PID baseline, episode by episode.
//
//   example_car [episodes]
#include <cstdio>
#include <cstdlib>

#include <rtmba/rtmba.hpp>

int main(int argc, char** argv) {
  using namespace rtmba;
  const int episodes = argc > 1 ? std::atoi(argv[1]) : 20;
  constexpr std::uint64_t kSeed = 1;
  constexpr double kHz = 20.0;
  const TrialSeeds seeds = trial_seeds(kSeed, 0);
  const CarVelocityConfig car{.task = CarTask::kUp2to7, .control_hz = kHz, .seed = seeds.env};

  CarVelocity env(car);
  auto agent = make_texplore_threaded(describe_task(env), TexploreOptions{.seed = seeds.agent});
  NoObserver observer;
  const auto learned =
      run_episodes(env, agent, RunnerConfig{.episodes = episodes}, observer, FixedRate(kHz));

  CarVelocity pid_env(car);
  PidController pid(PidConfig{}, kHz);
  const auto baseline = run_episodes(pid_env, pid, RunnerConfig{.episodes = episodes});

  std::printf("episode  rtmba_return  pid_return\n");
  for (std::size_t i = 0; i < learned.size(); ++i) {
    std::printf("%7zu  %12.1f  %10.1f\n", i + 1, learned[i].episode_return,
                baseline[i].episode_return);
  }
  return 0;
}
