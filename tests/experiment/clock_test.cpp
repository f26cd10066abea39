// SPDX-License-Identifier: MIT
#include <chrono>
#include <thread>

#include <catch2/catch.hpp>

#include <rtmba/experiment/clock.hpp>

using namespace rtmba;
using namespace std::chrono_literals;

TEST_CASE("FixedRate: ticks are one period apart when the agent answers at once",
          "[experiment][clock]") {
  FixedRate clock(200.0);  // 5 ms
  clock.start_episode();
  const auto t0 = FixedRate::Clock::now();
  for (int i = 0; i < 10; ++i) {
    clock.tick();
  }
  const double elapsed = std::chrono::duration<double>(FixedRate::Clock::now() - t0).count();
  // 10 ticks of 5 ms: never earlier than the schedule; a loaded machine may be late, not 100x.
  REQUIRE(elapsed >= 0.050 - 1e-4);
  REQUIRE(elapsed < 5.0);
}

TEST_CASE("FixedRate: a late step restarts the schedule instead of bursting",
          "[experiment][clock]") {
  FixedRate clock(1000.0);  // 1 ms
  clock.start_episode();
  std::this_thread::sleep_for(20ms);  // the agent overran by ~19 periods
  const auto t0 = FixedRate::Clock::now();
  clock.tick();
  REQUIRE(clock.overruns() >= 1);
  // A catching-up clock would return at once for the ~19 missed deadlines; this one keeps a full
  // period between ticks from the late one on (more time may pass on a loaded machine, never less).
  for (int i = 0; i < 5; ++i) {
    clock.tick();
  }
  const double elapsed = std::chrono::duration<double>(FixedRate::Clock::now() - t0).count();
  REQUIRE(elapsed >= 0.005 - 1e-4);
}

TEST_CASE("FixedRate: refuses a rate that is not positive", "[experiment][clock]") {
  REQUIRE_THROWS_WITH(FixedRate(0.0), Catch::Contains("hz is 0"));
  REQUIRE_THROWS_AS(FixedRate(-5.0), std::invalid_argument);
  REQUIRE_THROWS_AS(FixedRate(1e9), std::invalid_argument);
}
