// SPDX-License-Identifier: MIT
// The threaded TEXPLORE factory: the agent it builds acts in Mountain Car and in the car, with
// its sizes derived from the task, and learns in the background.
#include <chrono>

#include <catch2/catch.hpp>

#include <rtmba/agent/texplore.hpp>
#include <rtmba/env/car_velocity.hpp>
#include <rtmba/env/mountain_car.hpp>

using namespace rtmba;

namespace {

template <class E>
void act_for(E& env, int planner_threads, int steps) {
  TexploreOptions options;
  options.planner_threads = planner_threads;
  auto agent = make_texplore_threaded(describe_task(env), options);
  Action a = agent.first_action(env.sensation());
  for (int i = 0; i < steps && !env.terminal(); ++i) {
    REQUIRE(a >= 0);
    REQUIRE(a < env.num_actions());
    a = agent.next_action(env.apply(a), env.sensation());
  }
  CHECK(agent.running());
  REQUIRE(agent.wait_learned(std::chrono::seconds(60)));  // a bound for a stuck agent only
  CHECK(agent.stats().at("experiences_learned") >= 1.0);
  agent.stop();
  CHECK(agent.health().ok());
}

}  // namespace

TEST_CASE("texplore: the threaded agent acts in Mountain Car and the car", "[threaded]") {
  MountainCar mcar;
  act_for(mcar, 2, 50);
  CarVelocity car;
  act_for(car, 1, 50);
}
