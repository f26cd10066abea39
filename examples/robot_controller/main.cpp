// SPDX-License-Identifier: MIT
// A 20 Hz control loop that asks RTMBA for an action every tick and never waits for learning or
// planning. The "robot" is the car simulator; on a real robot, read the sensors and command the
// actuators where the comments say. Prints the worst act() latency and the return per episode.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include <rtmba/rtmba.hpp>

int main(int argc, char** argv) {
  using namespace rtmba;
  using Clock = std::chrono::steady_clock;
  constexpr double kHz = 20.0;
  const int episodes = argc > 1 ? std::atoi(argv[1]) : 5;

  CarVelocity robot(CarVelocityConfig{.task = CarTask::kUp2to7, .control_hz = kHz, .seed = 7});
  // The paper's forest + UCT in a ThreadedRTMBA, sized from the robot's description.
  auto agent = make_texplore_threaded(describe_task(robot), TexploreOptions{.seed = 7});
  agent.seed(robot.seed_experiences());

  const auto period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / kHz));
  for (int episode = 0; episode < episodes; ++episode) {
    double total = 0.0;
    double worst_us = 0.0;
    auto tick = Clock::now();
    Action a = agent.first_action(robot.sensation());  // sensors -> state
    for (int step = 0; step < robot.max_steps(); ++step) {
      const double reward = robot.apply(a);  // actuators <- action; reward of the step
      total += reward;
      tick += period;
      std::this_thread::sleep_until(tick);  // the control loop's own clock
      const auto t0 = Clock::now();
      a = agent.next_action(reward, robot.sensation());
      worst_us =
          std::max(worst_us, std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    }
    robot.reset();
    std::printf("episode %d: return %.1f, worst act() %.1f us\n", episode + 1, total, worst_us);
  }
  agent.stop();
  return 0;
}
