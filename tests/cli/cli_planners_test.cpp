// SPDX-License-Identifier: MIT
// The exact planners behind --planner: value iteration's siblings policy iteration and
// prioritized sweeping (docs/reference.md#policy-iteration, #prioritized-sweeping).
#include <string>
#include <utility>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"

using namespace rtmba::test;

TEST_CASE("cli: rmax runs with policy iteration and prioritized sweeping", "[cli]") {
  ScratchDir dir("exact_planners");

  struct Case {
    std::string planner;    // as given
    std::string canonical;  // as recorded
    std::string type;       // the planner's type in the agent's settings
    std::string counter;    // a work counter the planner reports
  };

  for (const Case& c : {Case{"pi", "pi", "PolicyIteration", "planner.evaluation_sweeps"},
                        Case{"sweeping", "sweeping", "PrioritizedSweeping", "planner.pops"}}) {
    CAPTURE(c.planner);
    const std::string out = c.planner + ".jsonl";
    const CliResult r = dir.run("run --agent rmax --planner " + c.planner +
                                " --env mcar --episodes 2 --out " + out);
    REQUIRE(r.exit_code == 0);
    const auto lines = read_lines(dir.path() / out);
    REQUIRE(lines.size() == 3);
    const auto config = nlohmann::json::parse(lines.front());
    CHECK(config["planner"] == c.canonical);
    CHECK(config["settings"]["agent"]["planner"] == c.canonical);
    CHECK(config["settings"]["agent"]["type"] == "SequentialAgent<TabularModel, " + c.type + ">");
    const auto ep = nlohmann::json::parse(lines[2]);
    CHECK(ep["steps"].get<int>() > 0);
    CHECK(ep["stats"][c.counter].get<double>() > 0.0);
  }
}

TEST_CASE("cli: the exact planners' aliases record the reference's names", "[cli]") {
  ScratchDir dir("exact_planner_aliases");
  for (const auto& [alias, name] : {std::pair<std::string, std::string>{"policyiteration", "pi"},
                                    {"policy-iteration", "pi"},
                                    {"prioritizedsweeping", "sweeping"},
                                    {"prioritized-sweeping", "sweeping"}}) {
    CAPTURE(alias);
    const CliResult r = dir.run("run --agent rmax --planner " + alias +
                                " --env mcar --nstates 10 --episodes 1 --out a.jsonl");
    REQUIRE(r.exit_code == 0);
    const auto config = nlohmann::json::parse(read_lines(dir.path() / "a.jsonl").front());
    CHECK(config["planner"] == name);
    CHECK(config["settings"]["agent"]["planner"] == name);
  }
}

TEST_CASE("cli: the exact planners run with the forest and refuse the UCT options", "[cli]") {
  ScratchDir dir("exact_planners_forest");
  for (const std::string p : {"pi", "sweeping"}) {
    CAPTURE(p);
    const CliResult r = dir.run("run --agent modelbased --planner " + p +
                                " --env mcar --deterministic --nstates 10 --episodes 1 "
                                "--out f.jsonl");
    REQUIRE(r.exit_code == 0);
    const auto config = nlohmann::json::parse(read_lines(dir.path() / "f.jsonl").front());
    CHECK(config["planner"] == p);
    const CliResult bad = dir.run("run --agent rmax --planner " + p + " --env mcar --lambda 0.5");
    CHECK(bad.exit_code == 2);
    CHECK_THAT(bad.err, Catch::Contains("--lambda applies only to the UCT planners"));
  }
}
