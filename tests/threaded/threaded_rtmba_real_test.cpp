// SPDX-License-Identifier: MIT
// ThreadedRTMBA with the library's real models and planners on deterministic Mountain Car.

#include <chrono>
#include <thread>

#include <catch2/catch.hpp>

#include <rtmba/agent/threaded_rtmba.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/model/experience_memory.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/planner/dyna.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/util/state_space.hpp>

#include <threaded/fakes.hpp>

namespace {

using rtmba::MountainCar;
using rtmba::ThreadedConfig;
using rtmba::ThreadedRTMBA;

static_assert(rtmba::Agent<ThreadedRTMBA<rtmba::ExperienceMemory, rtmba::Dyna>>);
static_assert(rtmba::Agent<ThreadedRTMBA<rtmba::RandomForest, rtmba::UCT<rtmba::RandomForest>>>);

ThreadedConfig config(int planner_threads) {
  ThreadedConfig c;
  c.num_features = 2;
  c.num_actions = MountainCar::kNumActions;
  c.seed = 3;
  c.planner_threads = planner_threads;
  return c;
}

// Runs `steps` agent steps on `env` at about 1 kHz (so the background threads get time) and
// returns the number of experiences given to the agent (seeds included).
template <class A>
std::uint64_t run(A& agent, MountainCar& env, int steps) {
  const auto seeds = env.seed_experiences();
  agent.seed(seeds);
  std::uint64_t experiences = seeds.size();
  rtmba::Action a = agent.first_action(env.sensation());
  for (int t = 0; t < steps; ++t) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const double r = env.apply(a);
    ++experiences;
    if (env.terminal()) {
      agent.last_action(r);
      env.reset();
      a = agent.first_action(env.sensation());
    } else {
      a = agent.next_action(r, env.sensation());
    }
  }
  return experiences;
}

}  // namespace

TEST_CASE("ThreadedRTMBA: Dyna on an experience memory runs 300 Mountain Car steps",
          "[threaded][agent]") {
  MountainCar env;
  const auto space = rtmba::StateSpace::uniform(env.bounds(), 100);
  ThreadedRTMBA<rtmba::ExperienceMemory, rtmba::Dyna> agent(
      rtmba::ExperienceMemory(2, MountainCar::kNumActions),
      rtmba::Dyna(space, MountainCar::kNumActions), config(1));
  const std::uint64_t experiences = run(agent, env, 300);
  REQUIRE(agent.wait_learned(std::chrono::seconds(30)));
  CHECK(rtmba::test::wait_stat(agent, "plan_steps", 1.0));  // the planners ran
  agent.stop();
  const auto stats = agent.stats();
  CHECK(stats.at("experiences_learned") == static_cast<double>(experiences));
  CHECK(stats.at("act_calls") >= 300.0);
  CHECK(stats.at("background_errors") == 0.0);
}

TEST_CASE("ThreadedRTMBA: UCT on a random forest runs 300 Mountain Car steps with 2 planners",
          "[threaded][agent]") {
  MountainCar env;
  const auto space = rtmba::StateSpace::uniform(env.bounds(), 100);
  ThreadedRTMBA<rtmba::RandomForest, rtmba::UCT<rtmba::RandomForest>> agent(
      rtmba::RandomForest(2, MountainCar::kNumActions, env.bounds(), env.reward_range()),
      rtmba::UCT<rtmba::RandomForest>(space, MountainCar::kNumActions, env.reward_range()),
      config(2));
  const std::uint64_t experiences = run(agent, env, 300);
  REQUIRE(agent.wait_learned(std::chrono::seconds(30)));
  CHECK(rtmba::test::wait_stat(agent, "plan_steps", 1.0));  // the planners ran
  agent.stop();
  const auto stats = agent.stats();
  CHECK(stats.at("experiences_learned") == static_cast<double>(experiences));
  CHECK(stats.at("model_versions") >= 2.0);
  CHECK(stats.at("background_errors") == 0.0);
  CHECK(agent.model()->stats().size() > 0);
}
