// SPDX-License-Identifier: MIT
// `rtmba run --agent sarsa`: the reference's Sarsa(lambda), sequential only, with --lambda.
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"

using rtmba::test::check_usage_error;
using rtmba::test::read_json_lines;
using rtmba::test::ScratchDir;

namespace {

// (steps, return) of each episode line.
std::vector<std::pair<int, double>> episodes_of(const ScratchDir& dir, const std::string& file) {
  std::vector<std::pair<int, double>> out;
  for (const nlohmann::json& j : read_json_lines(dir.path() / file)) {
    if (j.at("type") == "episode") {
      out.emplace_back(j.at("steps").get<int>(), j.at("return").get<double>());
    }
  }
  return out;
}

}  // namespace

TEST_CASE("cli sarsa: runs with the reference's defaults, resumes exactly, refuses what it lacks",
          "[cli]") {
  const ScratchDir dir("sarsa");
  const std::string run = "run --agent sarsa --env mcar --nstates 10 --epsilon 0.2 --seed 4";
  const auto whole = dir.run(run + " --episodes 6 --out whole.jsonl");
  CAPTURE(whole.err);
  REQUIRE(whole.exit_code == 0);
  const nlohmann::json config = read_json_lines(dir.path() / "whole.jsonl").at(0);
  CHECK(config.at("lambda") == 0.1);
  CHECK(config.at("alpha") == 0.3);
  CHECK(config.at("clock") == "lockstep");
  CHECK(config.at("settings").at("agent").at("type") == "SequentialAgent<NoModel, Sarsa>");
  CHECK(config.at("settings").at("agent").at("lambda") == 0.1);

  REQUIRE(dir.run(run + " --episodes 3 --out a.jsonl --save s.ckpt").exit_code == 0);
  const auto second = dir.run(run + " --episodes 3 --out b.jsonl --load s.ckpt");
  CAPTURE(second.err);
  REQUIRE(second.exit_code == 0);
  auto resumed = episodes_of(dir, "a.jsonl");
  const auto rest = episodes_of(dir, "b.jsonl");
  resumed.insert(resumed.end(), rest.begin(), rest.end());
  CHECK(resumed == episodes_of(dir, "whole.jsonl"));
  // Another lambda is another run.
  check_usage_error(dir, run + " --lambda 0.5 --episodes 1 --load s.ckpt --out c.jsonl", "lambda");

  check_usage_error(dir, "run --agent sarsa --env mcar --episodes 1 --lambda 1.5",
                    "--lambda is 1.5, expected a value in [0, 1]");
  check_usage_error(dir, "run --agent sarsa --env mcar --episodes 1 --threaded",
                    "--threaded applies only to");
  check_usage_error(dir, "run --agent sarsa --env mcar --episodes 1 --k 3", "--k");
}
