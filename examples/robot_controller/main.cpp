// SPDX-License-Identifier: MIT
// A 20 Hz control loop that asks RTMBA for an action every tick and never waits for learning or
// planning. The "robot" is the car simulator; on a real robot, read the sensors and command the
// actuators where the comments say.
//   robot_controller [EPISODES]             episodes of 10 s (default 5): return and worst act()
//   robot_controller --continuing [SECONDS]  one continuing task until Ctrl-C (or SECONDS),
//                                            with statistics every 5 s
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string_view>
#include <thread>

#include <rtmba/rtmba.hpp>

namespace {

using namespace rtmba;
using Clock = std::chrono::steady_clock;
using RobotAgent = ThreadedRTMBA<RandomForest, UCT<RandomForest>>;

constexpr double kHz = 20.0;                      // the robot's control rate
constexpr std::chrono::milliseconds kPeriod{50};  // 1/kHz: one tick
constexpr std::chrono::seconds kReportEvery{5};   // statistics interval of a continuing task

std::atomic<bool> stop_requested{false};  // set by Ctrl-C; lock-free, so signal-safe
static_assert(std::atomic<bool>::is_always_lock_free);

extern "C" void request_stop(int /*signal*/) {
  stop_requested = true;
}

double micros_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
}

// One episode: act every tick until the task ends (then last_action: there is no next state to
// act in) or the episode's time is up (then the last next_action still learns the last step; its
// action is not applied). Returns the episode's return.
double run_episode(CarVelocity& robot, RobotAgent& agent, double& worst_us) {
  double total = 0.0;
  auto tick = Clock::now();
  Action a = agent.first_action(robot.sensation());  // sensors -> state -> action
  for (int step = 1;; ++step) {
    const double reward = robot.apply(a);  // actuators <- action; the step's reward
    total += reward;
    if (robot.terminal()) {
      agent.last_action(reward);  // a terminal step ends the episode
      break;
    }
    tick += kPeriod;
    std::this_thread::sleep_until(tick);  // the control loop's own clock: one tick, 50 ms
    const auto t0 = Clock::now();
    a = agent.next_action(reward, robot.sensation());  // returns at once
    worst_us = std::max(worst_us, micros_since(t0));
    if (step == robot.max_steps()) {
      break;  // the episode's 10 s are up
    }
  }
  robot.reset();
  return total;
}

// A continuing task: one first_action, then next_action every tick until stopped; no episodes,
// no last_action. Prints the mean reward, the worst act() and learning progress every 5 s.
void run_continuing(CarVelocity& robot, RobotAgent& agent, double seconds) {
  const auto start = Clock::now();
  auto tick = start;
  auto next_report = start + kReportEvery;
  double reward_sum = 0.0;
  int steps = 0;
  double worst_us = 0.0;
  Action a = agent.first_action(robot.sensation());
  while (!stop_requested &&
         (seconds <= 0.0 || Clock::now() - start < std::chrono::duration<double>(seconds))) {
    const double reward = robot.apply(a);
    reward_sum += reward;
    ++steps;
    tick += kPeriod;
    std::this_thread::sleep_until(tick);
    const auto t0 = Clock::now();
    a = agent.next_action(reward, robot.sensation());
    worst_us = std::max(worst_us, micros_since(t0));
    if (Clock::now() >= next_report) {
      std::printf("%d steps: mean reward %.2f, worst act() %.1f us;", steps, reward_sum / steps,
                  worst_us);
      const Stats stats = agent.stats();
      for (const char* name : {"experiences_learned", "model_versions", "plan_steps"}) {
        if (const auto it = stats.find(name); it != stats.end()) {
          std::printf(" %s %.0f", name, it->second);
        }
      }
      std::printf("\n");
      reward_sum = 0.0;
      steps = 0;
      worst_us = 0.0;
      next_report += kReportEvery;
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const bool continuing = argc > 1 && std::string_view(argv[1]) == "--continuing";
  const int arg = continuing ? 2 : 1;
  const double count = argc > arg ? std::atof(argv[arg]) : (continuing ? 0.0 : 5.0);

  CarVelocity robot(CarVelocityConfig{.task = CarTask::kUp2to7, .control_hz = kHz, .seed = 7});
  // The paper's forest + UCT in a ThreadedRTMBA, sized from the robot's description.
  auto agent = make_texplore_threaded(describe_task(robot), TexploreOptions{.seed = 7});
  agent.seed(robot.seed_experiences());

  if (continuing) {
    std::signal(SIGINT, request_stop);
    run_continuing(robot, agent, count);
  } else {
    for (int episode = 1; episode <= static_cast<int>(count); ++episode) {
      double worst_us = 0.0;
      const double total = run_episode(robot, agent, worst_us);
      std::printf("episode %d: return %.1f, worst act() %.1f us\n", episode, total, worst_us);
    }
  }
  agent.stop();
  return 0;
}
