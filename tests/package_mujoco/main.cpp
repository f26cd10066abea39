// SPDX-License-Identifier: MIT
// A consumer of an installed rtmba's MuJoCo component: find_package(rtmba COMPONENTS mujoco),
// the installed pendulum (RTMBA_MUJOCO_DATA_DIR is the installed share/rtmba/mujoco) swung up
// by its baseline for one episode.
#include <cmath>
#include <filesystem>
#include <iostream>

#include <rtmba/mujoco/baselines.hpp>
#include <rtmba/mujoco/mujoco_env.hpp>

int main() {
  const std::filesystem::path d = std::filesystem::path(RTMBA_MUJOCO_DATA_DIR) / "pendulum.json";
  rtmba::MujocoEnv env({rtmba::mujoco_model_of(d), d, 1});
  rtmba::PendulumSwingUp agent;
  rtmba::Action a = agent.first_action(env.sensation());
  double ret = 0.0;
  while (env.steps() < env.max_steps()) {
    const double r = env.apply(a);
    ret += r;
    a = agent.next_action(r, env.sensation());
  }
  const double c = std::cos(env.sensation()[0]);
  std::cout << "rtmba::mujoco from " << RTMBA_MUJOCO_DATA_DIR << ": return " << ret
            << ", cos(angle) at the end " << c << "\n";
  return c > 0.99 ? 0 : 1;
}
