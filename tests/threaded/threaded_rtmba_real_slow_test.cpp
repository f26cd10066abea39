// SPDX-License-Identifier: MIT
// ThreadedRTMBA<RandomForest, UCT> with 4 planning threads on Mountain Car: the real planner's
// kParallelPlanSteps under ThreadSanitizer.

#include <chrono>
#include <thread>

#include <catch2/catch.hpp>

#include <rtmba/agent/threaded_rtmba.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/util/state_space.hpp>

#include <threaded/fakes.hpp>

TEST_CASE("ThreadedRTMBA stress: UCT on a random forest with 4 planning threads for 2000 steps",
          "[threaded][agent][slow]") {
  using Agent = rtmba::ThreadedRTMBA<rtmba::RandomForest, rtmba::UCT<rtmba::RandomForest>>;
  rtmba::MountainCar env;
  rtmba::ThreadedConfig cfg;
  cfg.num_features = 2;
  cfg.num_actions = rtmba::MountainCar::kNumActions;
  cfg.seed = 5;
  cfg.planner_threads = 4;
  Agent agent(rtmba::RandomForest(2, cfg.num_actions, env.bounds(), env.reward_range()),
              rtmba::UCT<rtmba::RandomForest>(rtmba::StateSpace::uniform(env.bounds(), 100),
                                              cfg.num_actions, env.reward_range()),
              cfg);
  const auto seeds = env.seed_experiences();
  agent.seed(seeds);
  std::uint64_t experiences = seeds.size();
  int episodes = 0;
  rtmba::Action a = agent.first_action(env.sensation());
  for (int t = 0; t < 2000; ++t) {
    std::this_thread::sleep_for(std::chrono::microseconds(500));
    const double r = env.apply(a);
    ++experiences;
    if (env.terminal()) {
      agent.last_action(r);
      env.reset();
      ++episodes;
      a = agent.first_action(env.sensation());
    } else {
      a = agent.next_action(r, env.sensation());
    }
    if (t == 1000) {  // a restart in the middle
      agent.stop();
      agent.start();
    }
  }
  REQUIRE(agent.wait_learned(std::chrono::seconds(60)));
  CHECK(rtmba::test::wait_stat(agent, "plan_steps", 1.0));  // the planners ran
  agent.stop();
  const auto stats = agent.stats();
  CAPTURE(episodes);
  CHECK(stats.at("experiences_learned") == static_cast<double>(experiences));
  CHECK(stats.at("background_errors") == 0.0);
  CHECK(stats.at("model_versions") >= 2.0);  // the seeds' snapshot and at least one background one
}
