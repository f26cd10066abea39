// SPDX-License-Identifier: MIT
#include <chrono>
#include <thread>

#include <catch2/catch.hpp>

#include <rtmba/experiment/clock.hpp>

#include "experiment/fake_time.hpp"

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
  // 10 ticks of 5 ms on the real clock: never earlier than the schedule. The exact schedule is
  // tested on the fake time source below; this bound only catches a tick that hangs, and is 100x
  // the 50 ms so that a loaded CI machine or a sanitizer build cannot fail it.
  REQUIRE(elapsed >= 0.050 - 1e-4);
  REQUIRE(elapsed < 5.0);
}

TEST_CASE("FixedRate: on a controlled time source, ticks are exactly one period apart",
          "[experiment][clock]") {
  std::chrono::steady_clock::duration now{};
  int sleeps = 0;
  BasicFixedRate<test::FakeTime> clock(200.0, test::FakeTime{&now, &sleeps});  // 5 ms
  clock.start_episode();
  for (int i = 0; i < 10; ++i) {
    clock.tick();
    CHECK(now == (i + 1) * 5ms);
  }
  CHECK(sleeps == 10);
  CHECK(clock.overruns() == 0);
}

TEST_CASE("FixedRate: on a controlled time source, a late step restarts the schedule",
          "[experiment][clock]") {
  std::chrono::steady_clock::duration now{};
  int sleeps = 0;
  BasicFixedRate<test::FakeTime> clock(1000.0, test::FakeTime{&now, &sleeps});  // 1 ms
  clock.start_episode();
  now += 20ms;  // the agent overran by 19 periods
  clock.tick();
  CHECK(clock.overruns() == 1);
  CHECK(sleeps == 0);
  CHECK(now == 20ms);
  // A catching-up clock would return at once for the missed deadlines; this one keeps a full
  // period between ticks from the late one on.
  for (int i = 0; i < 5; ++i) {
    clock.tick();
    CHECK(now == 20ms + (i + 1) * 1ms);
  }
  CHECK(sleeps == 5);
  CHECK(clock.overruns() == 1);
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

TEST_CASE("clocks: a rate whose period overflows the clock or never ends is refused",
          "[experiment][clock]") {
  // 1e-12 Hz is a period of 1e21 ns, beyond the clock's int64 nanoseconds (a float-to-integer
  // overflow); 1e-9 Hz is 31 years per tick. The limit is limits::kClockHz, [0.01, 100000].
  CHECK_THROWS_WITH(FixedRate(1e-12), "FixedRate: hz is 1e-12, expected a value in [0.01, 100000]");
  CHECK_THROWS_WITH(FixedRate(0.0099),
                    "FixedRate: hz is 0.0099, expected a value in [0.01, 100000]");
  CHECK_THROWS_WITH(FixedRate(100000.5),
                    "FixedRate: hz is 100000.5, expected a value in [0.01, 100000]");
  CHECK(FixedRate(0.01).hz() == 0.01);
  CHECK(FixedRate(100000.0).hz() == 100000.0);
  CHECK_THROWS_WITH(RealTime(0.02, 0.25),
                    "RealTime: hz is 0.02 at speedup 0.25: hz * speedup is 0.005, expected a value "
                    "in [0.01, 100000]");
  CHECK_THROWS_WITH(RealTime(1e-300), Catch::Contains("hz * speedup is 1e-300"));
  CHECK_THROWS_WITH(RealTime(20.0, 1000.5),
                    "RealTime: speedup is 1000.5, expected a value in [0.01, 1000]");
  CHECK(RealTime(0.01).period() == std::chrono::seconds(100));
}

TEST_CASE("FixedRate: on a controlled time source, sleeps to each deadline and counts late ticks",
          "[experiment][clock]") {
  std::chrono::steady_clock::duration now{};
  int sleeps = 0;
  BasicFixedRate<test::FakeTime> clock(10.0, test::FakeTime{&now, &sleeps});  // 100 ms
  clock.start_episode();                                                      // deadline 100 ms
  clock.tick();  // on time: sleeps to 100 ms, next deadline 200 ms
  CHECK(now == 100ms);
  now += 150ms;  // the agent takes 150 ms: 250 ms > 200 ms
  clock.tick();  // late: no sleep, the schedule restarts, next deadline 350 ms
  CHECK(now == 250ms);
  CHECK(clock.overruns() == 1);
  clock.tick();  // on time again: sleeps a whole period from the late tick
  CHECK(now == 350ms);
  CHECK(sleeps == 2);
  CHECK(clock.overruns() == 1);
  clock.start_episode();  // a new episode keeps the count (it is the clock's whole history)
  now += 101ms;
  clock.tick();
  CHECK(clock.overruns() == 2);
  static_assert(CountsOverruns<BasicFixedRate<test::FakeTime>>);
  static_assert(!CountsOverruns<Lockstep>);
}
