// SPDX-License-Identifier: MIT
// --explore, --v / --n, --epsilon and --combo on runs of the command: recorded, built into the
// model-based agents, and resumed from a checkpoint (the refusals: explore_option_test.cpp).
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"

using rtmba::test::check_usage_error;
using rtmba::test::read_json_lines;
using rtmba::test::ScratchDir;

TEST_CASE("cli: --explore and its weights reach the agent and are recorded", "[cli]") {
  ScratchDir dir("explore");
  const std::string run =
      "run --agent texplore --planner uct --rollouts 5 --env mcar --deterministic --episodes 1 "
      "--seed 3 --nstates 10 --out ";
  REQUIRE(dir.run(run + "d.jsonl").exit_code == 0);
  REQUIRE(dir.run(run + "v0.jsonl --explore variancenovelty").exit_code == 0);
  REQUIRE(dir.run(run + "v.jsonl --explore variancenovelty --v 1 --n 2 --save v.ckpt").exit_code ==
          0);
  REQUIRE(dir.run(run + "e.jsonl --explore epsilongreedy --epsilon 0.5").exit_code == 0);
  REQUIRE(dir.run(run + "s.jsonl --combo separate").exit_code == 0);
  const auto d = read_json_lines(dir.path() / "d.jsonl");
  const auto v0 = read_json_lines(dir.path() / "v0.jsonl");
  const auto v = read_json_lines(dir.path() / "v.jsonl");
  const auto e = read_json_lines(dir.path() / "e.jsonl");
  const auto s = read_json_lines(dir.path() / "s.jsonl");
  CHECK(d[0].at("explore") == "greedy");
  CHECK(d[0].at("combo") == "average");
  CHECK_FALSE(d[0].contains("v"));
  // variancenovelty without weights is today's greedy agent.
  CHECK(v0[1].at("steps") == d[1].at("steps"));
  CHECK(d[0].at("settings").at("agent").at("type") == "SequentialAgent<RandomForest, UCT>");
  CHECK(v[0].at("v") == 1.0);
  CHECK(v[0].at("n") == 2.0);
  CHECK(v[0].at("settings").at("agent").at("type") ==
        "SequentialAgent<Exploration<RandomForest>, UCT>");
  CHECK(e[0].at("epsilon") == 0.5);
  CHECK(s[0].at("settings").at("agent").at("combo") == "separate");
  CHECK(s[1].at("steps") != d[1].at("steps"));
  // The exploring agent's checkpoint resumes, and only with the same weights.
  CHECK(dir.run(run + "v2.jsonl --explore variancenovelty --v 1 --n 2 --load v.ckpt").exit_code ==
        0);
  check_usage_error(dir, run + "v3.jsonl --explore variancenovelty --v 1 --n 3 --load v.ckpt",
                    "n is 2.0 in the checkpoint but 3.0 in this run");
}

TEST_CASE("cli: --epsilon reaches the delayed UCT agents", "[cli]") {
  ScratchDir dir("explore_delayed");
  const std::string run =
      "run --agent texplore --planner delayed-uct --history 1 --rollouts 5 --env mcar "
      "--deterministic --episodes 1 --seed 3 --nstates 10 --out ";
  REQUIRE(dir.run(run + "g.jsonl").exit_code == 0);
  REQUIRE(dir.run(run + "e.jsonl --explore epsilongreedy --epsilon 1").exit_code == 0);
  const auto g = read_json_lines(dir.path() / "g.jsonl");
  const auto e = read_json_lines(dir.path() / "e.jsonl");
  CHECK(e[0].at("epsilon") == 1.0);
  // Every action of the second run is a uniformly random one, the first's the planner's.
  CHECK(e[1].at("return") != g[1].at("return"));
}
