// SPDX-License-Identifier: MIT
// The robot's faults on the command line (--sensor-noise, --obs-delay, --drop-rate,
// --period-jitter): accepted by every environment, recorded on the config line and in each
// episode line, refused outside their limits, and off by default.
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"

using rtmba::test::check_usage_error;
using rtmba::test::read_json_lines;
using rtmba::test::ScratchDir;

TEST_CASE("cli: the faults are recorded on the config line and in each episode line",
          "[cli][faults]") {
  ScratchDir dir("faults");
  const std::string run =
      "run --agent qlearner --env mcar --deterministic --episodes 2 --seed 3 --trace t.jsonl";
  REQUIRE(dir.run(run + " --out clean.jsonl").exit_code == 0);
  REQUIRE(dir.run(run + " --sensor-noise 0.01 --obs-delay 2 --drop-rate 0.05 --out f.jsonl")
              .exit_code == 0);
  const auto clean = read_json_lines(dir.path() / "clean.jsonl");
  const auto faulty = read_json_lines(dir.path() / "f.jsonl");
  REQUIRE(clean.size() == 3);
  REQUIRE(faulty.size() == 3);
  // Off by default: recorded as 0, with no counts in the episode lines.
  CHECK(clean[0].at("sensor_noise") == 0.0);
  CHECK(clean[0].at("obs_delay") == 0);
  CHECK(clean[0].at("drop_rate") == 0.0);
  CHECK(clean[0].at("period_jitter") == 0.0);
  CHECK_FALSE(clean[0].at("settings").at("env").contains("faults"));
  CHECK_FALSE(clean[1].contains("dropped_readings"));
  CHECK(faulty[0].at("sensor_noise") == 0.01);
  CHECK(faulty[0].at("obs_delay") == 2);
  CHECK(faulty[0].at("drop_rate") == 0.05);
  const nlohmann::json& f = faulty[0].at("settings").at("env").at("faults");
  CHECK(f.at("obs_delay") == 2);
  CHECK(f.at("seed").is_number_unsigned());
  std::uint64_t dropped = 0;
  for (std::size_t i = 1; i < faulty.size(); ++i) {
    REQUIRE(faulty[i].contains("dropped_readings"));
    const auto n = faulty[i].at("dropped_readings").get<std::uint64_t>();
    const auto steps = faulty[i].at("steps").get<std::uint64_t>();
    CHECK(n < steps / 5);  // 5 % of the steps, far below 20 %
    dropped += n;
    CHECK_FALSE(faulty[i].contains("max_period_jitter"));
  }
  CHECK(dropped > 0);
  // The same seed, the same faulty run.
  REQUIRE(dir.run(run + " --sensor-noise 0.01 --obs-delay 2 --drop-rate 0.05 --out g.jsonl")
              .exit_code == 0);
  const auto again = read_json_lines(dir.path() / "g.jsonl");
  for (std::size_t i = 1; i < faulty.size(); ++i) {
    CHECK(again[i].at("return") == faulty[i].at("return"));
    CHECK(again[i].at("dropped_readings") == faulty[i].at("dropped_readings"));
  }
}

TEST_CASE("cli: the period jitter runs under the real-time clock and is recorded",
          "[cli][faults]") {
  ScratchDir dir("faults_jitter");
  REQUIRE(dir.run("run --agent pid --env car2to7 --episodes 1 --speedup 50 --period-jitter 0.2 "
                  "--out j.jsonl")
              .exit_code == 0);
  const auto lines = read_json_lines(dir.path() / "j.jsonl");
  REQUIRE(lines.size() == 2);
  CHECK(lines[0].at("period_jitter") == 0.2);
  const double j = lines[1].at("max_period_jitter").get<double>();
  CHECK(j > 0.1);
  CHECK(j <= 0.2);
}

TEST_CASE("cli: faults outside their limits are refused with the limit", "[cli][faults]") {
  ScratchDir dir("faults_bad");
  const std::string run = "run --agent qlearner --env mcar --episodes 1 --out x.jsonl";
  check_usage_error(dir, run + " --drop-rate 1", "--drop-rate is 1, expected a value in [0, 1)");
  check_usage_error(dir, run + " --sensor-noise 2",
                    "--sensor-noise is 2, expected a value in [0, 1]");
  check_usage_error(dir, run + " --obs-delay -1",
                    "--obs-delay is -1, expected a value in [0, 10000]");
  check_usage_error(dir, run + " --period-jitter 0.1",
                    "--period-jitter 0.1 applies only to --clock realtime");
  // Every environment takes them, the grid worlds too.
  CHECK(dir.run("run --agent qlearner --env taxi --episodes 1 --obs-delay 1 --drop-rate 0.1 "
                "--out t.jsonl")
            .exit_code == 0);
}
