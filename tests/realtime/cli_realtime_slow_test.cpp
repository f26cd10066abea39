// SPDX-License-Identifier: MIT
// The rtmba command's threaded agent against the real clock: RTMBA answers on the world's
// thread in microseconds, so no tick of the car finds it without an answer. A stall of the
// world's own thread (a loaded machine, a sanitizer) would hold a tick too, so, like the
// in-process version (threaded_deadlines_slow_test.cpp), it runs alone (RUN_SERIAL) and in the
// Release test run only.
#include <string>

#include <catch2/catch.hpp>

#include "cli/cli_helpers.hpp"

using rtmba::test::CliResult;
using rtmba::test::read_json_lines;
using rtmba::test::ScratchDir;

TEST_CASE("cli: RTMBA misses no tick of the car under real time", "[realtime][slow][cli]") {
  ScratchDir dir("realtime_rtmba");
  // At --hz 10 --speedup 2 the car ticks every 50 ms (100 ticks, 5 s): a miss would take a call
  // of 50 ms, and the sequential UCT agent's misses on this clock are cli_test.cpp's.
  const CliResult rt =
      dir.run("run --agent texplore --env car2to7 --hz 10 --speedup 2 --episodes 1 --out r.jsonl");
  REQUIRE(rt.exit_code == 0);
  const auto r = read_json_lines(dir.path() / "r.jsonl");
  REQUIRE(r.size() == 2);
  CHECK(r[0].at("threaded") == true);
  CHECK(r[0].at("clock") == "realtime");
  CHECK(r[1].at("steps") == 100);
  CHECK(r[1].at("deadline_misses") == 0);
  CHECK(r[1].at("held_steps") == 0);
}
