// SPDX-License-Identifier: MIT
#include <catch2/catch.hpp>

#include <rtmba/agent/pid_controller.hpp>
#include <rtmba/env/car_velocity.hpp>

using namespace rtmba;

namespace {

// The evaluation of tools/tune_pid.cpp: mean return over `episodes` carrandom episodes.
double mean_return(const PidConfig& cfg, int episodes, std::uint64_t seed) {
  CarVelocity env({.task = CarTask::kRandom, .control_hz = 20.0, .seed = seed});
  PidController pid(cfg, 20.0);
  double total = 0.0;
  for (int ep = 0; ep < episodes; ++ep) {
    env.reset();
    if (cfg.direct) {
      pid.reset();
      for (int t = 0; t < env.max_steps(); ++t) {
        const auto [thr, brk] = pid.pedals(env.sensation());
        total += env.apply_pedals(thr, brk);
      }
    } else {
      Action a = pid.first_action(env.sensation());
      for (int t = 0; t < env.max_steps(); ++t) {
        const double r = env.apply(a);
        total += r;
        if (t + 1 < env.max_steps()) {
          a = pid.next_action(r, env.sensation());
        }
      }
    }
  }
  return total / episodes;
}

}  // namespace

TEST_CASE("PidController: default gains reproduce the tuned mean return of docs/pid.md",
          "[env][pid][slow]") {
  // A regression pin, not an independent check: these values are what the project's own tuning
  // tool printed (rtmba-tune-pid --both: 1000 episodes, seed 1, 20 Hz, its refined stage, the
  // same evaluation as mean_return above), so they catch any change of the controller, the car
  // or the seeds, but they would also have pinned a wrong controller. The independent check is
  // the hand-computed episode in pid_controller_test.cpp.
  CHECK(mean_return(PidConfig{}, 1000, 1) == Approx(-576.7881479665872).margin(1e-6));
  CHECK(mean_return(PidConfig::tuned_direct(), 1000, 1) == Approx(-489.8890810376169).margin(1e-6));
}
