// SPDX-License-Identifier: MIT
#include <cstddef>
#include <set>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/pid_controller.hpp>
#include <rtmba/env/car_velocity.hpp>
#include <rtmba/experiment/runner.hpp>

#include "support/support.hpp"
#include <rtmba_research/car_optimum.hpp>

using namespace rtmba;
using namespace rtmba::research;
using Catch::Matchers::Contains;
using rtmba::test::car_state;

namespace {

constexpr double kShortEpisode = 2.0;  // s: 40 steps at 20 Hz, fast in every build
// Cells coarse enough for a debug build (the lag model's hidden actuator multiplies the states).
constexpr CarOptimumConfig kCoarse{
    .velocity_cell = 0.02, .brake_cell = 0.05, .brake_velocity_cell = 0.1, .max_states = 3000};

CarVelocity car_at(State s, bool lag, CarTask task = CarTask::kUp2to7) {
  CarVelocity env({.task = task, .episode_seconds = kShortEpisode, .brake_lag = lag});
  env.set_state(s);
  return env;
}

// The return of `actions` from `start`, replayed on a copy.
double replay(const CarVelocity& start, const std::vector<Action>& actions) {
  CarVelocity env = start;
  double ret = 0.0;
  for (const Action a : actions) {
    ret += env.apply(a);
  }
  return ret;
}

// The return of the PID controller from `start` over `steps` steps.
double pid_return(const CarVelocity& start, int steps) {
  CarVelocity env = start;
  PidController pid;
  double ret = 0.0;
  Action a = pid.first_action(env.sensation());
  for (int t = 0; t < steps; ++t) {
    const double r = env.apply(a);
    ret += r;
    a = pid.next_action(r, env.sensation());
  }
  return ret;
}

}  // namespace

TEST_CASE("car optimum: at the target with the pedals at rest, doing nothing is optimal (0)",
          "[env][car][optimum]") {
  // With no throttle and no brake, accel = 0.0961 - 0.01 v^2 = 0 at v = 3.1 m/s.
  for (const bool lag : {false, true}) {
    CAPTURE(lag);
    const CarVelocity env = car_at(car_state(3.1, 3.1, 0.0, 0.0), lag);
    const CarOptimum best = solve_car_optimum(env, env.max_steps(), kCoarse);
    CHECK(best.episode_return <= 0.0);
    CHECK(best.episode_return == Approx(0.0).margin(1e-9));
    CHECK(best.actions.size() == static_cast<std::size_t>(env.max_steps()));
  }
}

TEST_CASE("car optimum: a pure acceleration is full throttle as soon as possible",
          "[env][car][optimum]") {
  // From 0 to a target of 11 m/s in 2 s the car stays below the target, so every step's reward
  // grows with the velocity, which grows with the throttle: the best is THROTTLE_UP until the
  // 0.4 bound. By hand (the formula of CarVelocity's documentation): the throttle of step t is
  // min(0.1 t, 0.4), v' = v + (0.0961 + 9.81 throttle - 0.01 v^2) / 20, reward -10 (11 - v).
  double v = 0.0;
  double expected = 0.0;
  constexpr int kSteps = 40;
  for (int t = 0; t < kSteps; ++t) {
    expected += -10.0 * (11.0 - v);
    const double thr = t < 4 ? 0.1 * t : 0.4;
    v += (0.0961 + 9.81 * thr - 0.01 * v * v) / 20.0;
  }
  REQUIRE(v < 11.0);
  for (const bool lag : {false, true}) {
    CAPTURE(lag);
    const CarVelocity env = car_at(car_state(11.0, 0.0, 0.0, 0.0), lag);
    REQUIRE(env.max_steps() == kSteps);
    const CarOptimum best = solve_car_optimum(env, kSteps, kCoarse);
    CHECK(best.episode_return == Approx(expected).epsilon(1e-12));
    for (std::size_t t = 0; t < 4; ++t) {
      CHECK(best.actions[t] == CarVelocity::kThrottleUp);
    }
  }
}

TEST_CASE("car optimum: its actions achieve its return, which beats the PID and every beam",
          "[env][car][optimum]") {
  for (const bool lag : {false, true}) {
    CAPTURE(lag);
    // 7 -> 2 m/s needs the brake; 2 -> 6.5 the throttle and then holding.
    for (const State& s : {car_state(2.0, 7.0, 0.2, 0.0), car_state(6.5, 2.0, 0.0, 0.0)}) {
      const CarVelocity env = car_at(s, lag);
      const int steps = env.max_steps();
      const CarOptimum best = solve_car_optimum(env, steps, kCoarse);
      CHECK(replay(env, best.actions) == best.episode_return);
      CHECK(best.episode_return >= pid_return(env, steps));
      CHECK(best.episode_return > replay(env, std::vector<Action>(40, CarVelocity::kNothing)));
      const CarOptimum narrow = solve_car_optimum(env, steps, {.max_states = 4});
      CHECK(narrow.max_states <= 4);
      CHECK(narrow.episode_return <= best.episode_return);
      CHECK(replay(env, narrow.actions) == narrow.episode_return);
    }
  }
}

TEST_CASE("car optimum: lossy cells never end below the first pass nor lose every state",
          "[env][car][optimum]") {
  // Cells of 1 m/s merge states whose futures differ widely: the state a cell keeps (the best
  // return so far) can have a worse future than one it displaced, so the full pass alone may
  // end below the beam-256 first pass or prune away every state (a 200-episode lag run crashed
  // on such an episode). The first pass's trajectory is then the answer.
  const CarOptimumConfig lossy{.velocity_cell = 1.0, .brake_cell = 1.0, .brake_velocity_cell = 1.0};
  CarOptimumConfig first = lossy;
  first.max_states = kCarOptimumFirstPass;
  int solved = 0;
  for (const bool lag : {false, true}) {
    CAPTURE(lag);
    const auto starts = car_episode_starts(
        {.task = CarTask::kRandom, .episode_seconds = kShortEpisode, .brake_lag = lag, .seed = 3},
        6);
    for (const CarVelocity& env : starts) {
      CAPTURE(env.sensation());
      const int steps = env.max_steps();
      const CarOptimum best = solve_car_optimum(env, steps, lossy);
      REQUIRE(best.actions.size() == static_cast<std::size_t>(steps));
      CHECK(replay(env, best.actions) == best.episode_return);
      CHECK(best.episode_return >= solve_car_optimum(env, steps, first).episode_return);
      ++solved;
    }
  }
  CHECK(solved == 12);
}

TEST_CASE("car optimum: the episode starts are those run_episodes plays", "[env][car][optimum]") {
  for (const bool lag : {false, true}) {
    CAPTURE(lag);
    const CarVelocityConfig cfg{
        .task = CarTask::kRandom, .episode_seconds = 0.5, .brake_lag = lag, .seed = 17};
    constexpr int kEpisodes = 6;
    const std::vector<CarVelocity> starts = car_episode_starts(cfg, kEpisodes);
    REQUIRE(starts.size() == kEpisodes);

    struct FirstStates {
      std::vector<State> states;

      void on_step(const StepRecord& r) {
        if (r.step == 0) {
          states.push_back(r.state);
        }
      }
    } seen;

    CarVelocity env(cfg);
    PidController pid;
    static_cast<void>(run_episodes(env, pid, RunnerConfig{.episodes = kEpisodes}, seen));
    REQUIRE(seen.states.size() == kEpisodes);
    std::vector<double> targets;
    for (int e = 0; e < kEpisodes; ++e) {
      CAPTURE(e);
      const State s = starts[static_cast<std::size_t>(e)].sensation();
      CHECK(s == seen.states[static_cast<std::size_t>(e)]);
      targets.push_back(s[0]);
    }
    CHECK(std::set<double>(targets.begin(), targets.end()).size() > 1);  // really drawn
  }
}

TEST_CASE("car optimum: bad arguments are refused with the value and the limit",
          "[env][car][optimum]") {
  const CarVelocity env;
  CHECK_THROWS_WITH(solve_car_optimum(env, -1), Contains("steps is -1") && Contains("at least 0"));
  CHECK_THROWS_WITH(solve_car_optimum(env, 1, {.velocity_cell = 0.0}),
                    Contains("velocity_cell is 0") && Contains("[1e-05, 1]"));
  CHECK_THROWS_WITH(car_episode_starts({}, -2), Contains("episodes is -2"));
  CarVelocity lagging({.brake_lag = true});
  CHECK_THROWS_WITH(lagging.set_brake_actuator(1.5, 0.0),
                    Contains("brake position is 1.5") && Contains("[0, 1]"));
  const CarOptimum none = solve_car_optimum(env, 0);
  CHECK(none.episode_return == 0.0);
  CHECK(none.actions.empty());
}
