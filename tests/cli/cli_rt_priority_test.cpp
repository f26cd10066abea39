// SPDX-License-Identifier: MIT
// --rt-priority: the real-time world's thread under SCHED_FIFO
// (docs/latency.md#real-time-priority), recorded on the config line, refused outside [0, 99] or
// without the real-time clock, and the OS's refusal reported with a non-zero exit and no output
// file.
#include <filesystem>
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"
#include "support/sched_fifo.hpp"

using rtmba::test::check_usage_error;
using rtmba::test::fifo_allowed;
using rtmba::test::read_json_lines;
using rtmba::test::ScratchDir;

TEST_CASE("cli: --rt-priority is recorded and runs the real-time world, or says why not",
          "[cli][realtime]") {
  ScratchDir dir("rt_priority");
  const std::string run = "run --agent pid --env car2to7 --episodes 1 --speedup 50";
  REQUIRE(dir.run(run + " --out plain.jsonl").exit_code == 0);
  CHECK(read_json_lines(dir.path() / "plain.jsonl")[0].at("rt_priority") == 0);
  const auto r = dir.run(run + " --rt-priority 20 --out rt.jsonl");
  if (fifo_allowed(20)) {
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const auto lines = read_json_lines(dir.path() / "rt.jsonl");
    REQUIRE(lines.size() == 2);
    CHECK(lines[0].at("rt_priority") == 20);
    CHECK(lines[1].at("steps").get<int>() > 0);
  } else {
    CHECK(r.exit_code == 1);
    CHECK(r.err.find("SCHED_FIFO priority 20 refused") != std::string::npos);
    CHECK_FALSE(std::filesystem::exists(dir.path() / "rt.jsonl"));
  }
}

TEST_CASE("cli: --rt-priority outside 0 to 99 or without the real-time clock is refused",
          "[cli][realtime]") {
  ScratchDir dir("rt_priority_bad");
  check_usage_error(dir, "run --agent pid --env car2to7 --episodes 1 --rt-priority 100 --out x",
                    "--rt-priority is 100, expected a value in [0, 99]");
  check_usage_error(dir, "run --agent qlearner --env mcar --episodes 1 --rt-priority 5 --out x",
                    "--rt-priority 5 applies only to --clock realtime (the world's thread), got "
                    "--clock lockstep");
}
