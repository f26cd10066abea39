// SPDX-License-Identifier: MIT
// `rtmba run --env taxi|tworooms|fourrooms|energy` (docs/cli.md, docs/reference.md#grid-worlds):
// the config line and settings record each domain's options, options a domain does not take are
// refused, and a stochastic taxi run saved and resumed goes on exactly.
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"

using rtmba::test::check_usage_error;
using rtmba::test::read_json_lines;
using rtmba::test::ScratchDir;

namespace {

// The episode lines of `file` without wall times and latencies: what a resume reproduces.
std::vector<nlohmann::json> episodes_of(const std::filesystem::path& file) {
  std::vector<nlohmann::json> out;
  for (const nlohmann::json& j : read_json_lines(file)) {
    if (j.at("type") == "episode") {
      out.push_back({{"episode", j.at("episode")},
                     {"return", j.at("return")},
                     {"steps", j.at("steps")},
                     {"terminal", j.at("terminal")}});
    }
  }
  return out;
}

}  // namespace

TEST_CASE("cli grid: each domain records its options and builds its own grid", "[cli]") {
  const ScratchDir dir("grid_config");

  struct Case {
    std::string args;
    std::string type;
    bool stochastic;
    bool reference_rng;
    std::vector<int> bins;
  };

  const std::vector<Case> cases{
      {"--env taxi --reference-rng", "Taxi", true, true, {5, 5, 5, 4}},
      {"--env tworooms --deterministic --delay 3", "TwoRooms", false, false, {6, 11}},
      {"--env fourrooms --stochastic", "FourRooms", true, false, {11, 11}},
      {"--env energy", "EnergyRooms", true, false, {11, 11, 21}},
  };
  for (const Case& c : cases) {
    CAPTURE(c.args);
    const auto r = dir.run("run --agent qlearner --episodes 2 --seed 3 --out o.jsonl " + c.args);
    CAPTURE(r.err);
    REQUIRE(r.exit_code == 0);
    const auto lines = read_json_lines(dir.path() / "o.jsonl");
    REQUIRE(lines.size() == 3);
    const nlohmann::json& config = lines[0];
    CHECK(config.at("stochastic") == c.stochastic);
    CHECK(config.at("reference_rng") == c.reference_rng);
    const nlohmann::json& env = config.at("settings").at("env");
    CHECK(env.at("type") == c.type);
    CHECK(env.at("stochastic") == c.stochastic);
    CHECK(env.at("reference_rng") == c.reference_rng);
    CHECK(env.at("max_steps") == 1000);
    const nlohmann::json& grid = config.at("settings").at("agent").at("state_space");
    REQUIRE(grid.size() == c.bins.size());
    for (std::size_t i = 0; i < c.bins.size(); ++i) {
      CHECK(grid[i].at("bins") == c.bins[i]);
      CHECK(grid[i].at("lo") == -0.5);
    }
    if (c.type == "TwoRooms") {
      CHECK(config.at("delay") == 3);
      CHECK(env.at("delay") == 3);
    } else {
      CHECK_FALSE(config.contains("delay"));
    }
    for (std::size_t i = 1; i < lines.size(); ++i) {
      const int steps = lines[i].at("steps").get<int>();
      CHECK(steps >= 1);
      CHECK(steps <= 1000);
      CHECK(lines[i].at("terminal") == (steps < 1000));
    }
  }
}

TEST_CASE("cli grid: the same seed gives the same taxi run and --reference-rng another", "[cli]") {
  const ScratchDir dir("grid_seed");
  const std::string run = "run --agent qlearner --env taxi --episodes 3 --seed 5";
  REQUIRE(dir.run(run + " --out a.jsonl").exit_code == 0);
  REQUIRE(dir.run(run + " --out b.jsonl").exit_code == 0);
  REQUIRE(dir.run(run + " --reference-rng --out c.jsonl").exit_code == 0);
  const auto a = episodes_of(dir.path() / "a.jsonl");
  CHECK(a == episodes_of(dir.path() / "b.jsonl"));
  CHECK(a != episodes_of(dir.path() / "c.jsonl"));
}

TEST_CASE("cli grid: options a grid domain does not take or values out of range are refused",
          "[cli]") {
  const ScratchDir dir("grid_refused");
  check_usage_error(dir, "run --agent qlearner --env taxi --delay 1",
                    "--delay applies only to --env mcar or tworooms");
  check_usage_error(dir, "run --agent qlearner --env fourrooms --lag",
                    "--lag applies only to --env");
  check_usage_error(dir, "run --agent qlearner --env tworooms --delay 10001",
                    "--delay is 10001, expected a value in [0, 10000]");
  check_usage_error(dir, "run --agent qlearner --env energy --stochastic --deterministic",
                    "--deterministic");
  check_usage_error(dir, "run --agent pid --env taxi", "--agent pid");
}

TEST_CASE("cli grid: a stochastic taxi run saved after 3 episodes and resumed goes on exactly",
          "[cli]") {
  const ScratchDir dir("grid_resume");
  for (const std::string rng : {"", " --reference-rng"}) {
    CAPTURE(rng);
    const std::string run = "run --agent dyna --k 20 --env taxi --seed 2" + rng;
    REQUIRE(dir.run(run + " --episodes 6 --out whole.jsonl").exit_code == 0);
    REQUIRE(dir.run(run + " --episodes 3 --out first.jsonl --save t.ckpt").exit_code == 0);
    const auto second = dir.run(run + " --episodes 3 --out second.jsonl --load t.ckpt");
    CAPTURE(second.err);
    REQUIRE(second.exit_code == 0);
    std::vector<nlohmann::json> resumed = episodes_of(dir.path() / "first.jsonl");
    const auto rest = episodes_of(dir.path() / "second.jsonl");
    resumed.insert(resumed.end(), rest.begin(), rest.end());
    const auto whole = episodes_of(dir.path() / "whole.jsonl");
    REQUIRE(whole.size() == 6);
    CHECK(resumed == whole);
  }
  // A checkpoint of taxi does not load into tworooms.
  const auto other =
      dir.run("run --agent dyna --k 20 --env tworooms --seed 2 --episodes 1 --load t.ckpt");
  CHECK(other.exit_code == 2);
}
