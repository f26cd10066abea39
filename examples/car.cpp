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
  const CarVelocityConfig car{.task = CarTask::kUp2to7, .control_hz = kHz, .seed = kSeed};

  CarVelocity env(car);
  RandomForestConfig forest;
  forest.seed = derive_seed(kSeed, 1);
  RandomForest model(4, env.num_actions(), env.bounds(), env.reward_range(), forest);
  UCTConfig uct;
  uct.seed = derive_seed(kSeed, 2);
  UCT<RandomForest> planner(env.state_space(), env.num_actions(), env.reward_range(), uct);
  ThreadedConfig config;
  config.num_features = 4;
  config.num_actions = env.num_actions();
  config.seed = derive_seed(kSeed, 3);
  ThreadedRTMBA<RandomForest, UCT<RandomForest>> agent(std::move(model), std::move(planner),
                                                       config);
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
