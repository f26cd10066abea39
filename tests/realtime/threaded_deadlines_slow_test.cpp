// SPDX-License-Identifier: MIT
// The threaded agent against the real clock, tick by tick: it answers on the world's thread in
// microseconds, so no tick of a 20 Hz world finds it without an answer. A 50-ms stall of the
// world's own thread would also hold a tick, so, like the other tests here, it runs alone
// (RUN_SERIAL) and in the Release test run only.
#include <catch2/catch.hpp>

#include <rtmba/agent/texplore.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/experiment/runner.hpp>

using namespace rtmba;

TEST_CASE("RealTime: a ThreadedRTMBA at 20 Hz misses no tick on the real clock",
          "[realtime][slow][threaded]") {
  static_assert(answers_at_once_v<ThreadedRTMBA<RandomForest, UCT<RandomForest>>>);
  MountainCarConfig mc;
  mc.stochastic = false;
  MountainCar env(mc);
  TexploreOptions o;
  o.seed = 7;
  auto agent = make_texplore_threaded(describe_task(env), o);
  // 2 episodes of 30 ticks (1.5 s each). Each call is answered on the world's thread in
  // microseconds; a miss would take a call of more than 50 ms.
  const auto records =
      run_episodes(env, agent, RunnerConfig{2, 0, 30, true}, NoObserver{}, RealTime(20.0));
  REQUIRE(records.size() == 2);
  for (const EpisodeRecord& r : records) {
    CHECK(r.steps == 30);
    CHECK(r.deadline_misses == 0);
    CHECK(r.held_steps == 0);
    CHECK(r.act_latency.count == 30);
    // 30 ticks of 50 ms on the real clock: never shorter; the upper bound only catches a hang.
    CHECK(r.wall_seconds >= 1.5 - 1e-3);
    CHECK(r.wall_seconds < 60.0);
  }
}
