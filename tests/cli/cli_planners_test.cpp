// SPDX-License-Identifier: MIT
// The exact planners behind --planner: value iteration's siblings policy iteration and
// prioritized sweeping (docs/reference.md#policy-iteration, #prioritized-sweeping); and delayed
// UCT, UCT over the state and the last --history actions (docs/reference.md#delayed-uct).
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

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

namespace {

// The episode lines of `file` without wall times and latencies.
std::vector<nlohmann::json> episode_results(const std::filesystem::path& file) {
  std::vector<nlohmann::json> out;
  for (const std::string& line : read_lines(file)) {
    const auto j = nlohmann::json::parse(line);
    if (j["type"] == "episode") {
      out.push_back({j["return"], j["steps"], j["stats"]["planner.rollout_steps"]});
    }
  }
  return out;
}

// The car at 2 Hz (20-step episodes) on a coarse grid, with an iteration budget: the delayed-UCT
// runs' common options.
constexpr const char* kSmallCar =
    " --agent texplore --env carrandom --hz 2 --clock lockstep --nstates 4 --nmodels 1 "
    "--rollouts 20 --max-depth 10 --episodes 2 --seed 4";

}  // namespace

TEST_CASE("cli: delayed UCT plans over the extended state, with --history 0 plain UCT", "[cli]") {
  ScratchDir dir("delayed_uct");
  const std::string common = kSmallCar;
  REQUIRE(dir.run("run --planner uct" + common + " --out plain.jsonl").exit_code == 0);
  REQUIRE(
      dir.run("run --planner delayed-uct --history 0" + common + " --out zero.jsonl").exit_code ==
      0);
  CHECK(episode_results(dir.path() / "zero.jsonl") == episode_results(dir.path() / "plain.jsonl"));

  const CliResult r = dir.run("run --planner delayeduct --history 2" + common + " --out two.jsonl");
  REQUIRE(r.exit_code == 0);
  const auto config = nlohmann::json::parse(read_lines(dir.path() / "two.jsonl").front());
  CHECK(config["planner"] == "delayed-uct");
  CHECK(config["history"] == 2);
  const auto& agent = config["settings"]["agent"];
  CHECK(agent["type"] == "ActionHistoryAgent<SequentialAgent<History<RandomForest>, UCT>>");
  CHECK(agent["history"] == 2);
  // The car's four features on 4 bins, then per slot a bin per action (5) and one for "none".
  REQUIRE(agent["state_space"].size() == 6);
  CHECK(agent["state_space"][4] == nlohmann::json{{"lo", -1.5}, {"hi", 4.5}, {"bins", 6}});
  CHECK(episode_results(dir.path() / "two.jsonl") != episode_results(dir.path() / "plain.jsonl"));

  const CliResult threaded = dir.run(
      "run --agent texplore --env carrandom --hz 2 --clock lockstep --nstates 4 "
      "--nmodels 1 --planner delayed-parallel-uct --history 1 --episodes 1 "
      "--out threaded.jsonl");
  REQUIRE(threaded.exit_code == 0);
  const auto tconfig = nlohmann::json::parse(read_lines(dir.path() / "threaded.jsonl").front());
  CHECK(tconfig["settings"]["agent"]["type"] ==
        "ActionHistoryAgent<ThreadedRTMBA<History<RandomForest>, UCT>>");
  CHECK(read_lines(dir.path() / "threaded.jsonl").size() == 2);

  const CliResult plain = dir.run("run --agent texplore --env mcar --planner uct --history 2");
  CHECK(plain.exit_code == 2);
  CHECK_THAT(plain.err, Catch::Contains("--history applies only to the UCT planners (--planner "
                                        "delayed-uct or delayed-parallel-uct)"));
  const CliResult vi = dir.run("run --agent rmax --env mcar --history 1");
  CHECK(vi.exit_code == 2);
  CHECK_THAT(vi.err, Catch::Contains("--history applies only"));
  const CliResult big =
      dir.run("run --agent texplore --env mcar --planner delayed-uct --history 11");
  CHECK(big.exit_code == 2);
  CHECK_THAT(big.err, Catch::Contains("--history is 11, expected a value in [0, 10]"));
}

TEST_CASE("cli: --history-key none keys the value table on the state's cell alone", "[cli]") {
  ScratchDir dir("history_key");
  const std::string common = std::string(kSmallCar) + " --planner delayed-uct --history 2";
  REQUIRE(dir.run("run" + common + " --out full.jsonl").exit_code == 0);
  REQUIRE(dir.run("run" + common + " --history-key full --out full2.jsonl").exit_code == 0);
  CHECK(episode_results(dir.path() / "full2.jsonl") == episode_results(dir.path() / "full.jsonl"));
  REQUIRE(dir.run("run" + common + " --history-key none --out none.jsonl").exit_code == 0);
  const auto config = nlohmann::json::parse(read_lines(dir.path() / "none.jsonl").front());
  const auto& agent = config["settings"]["agent"];
  CHECK(agent["history"] == 2);
  CHECK(agent["history_key"] == "none");
  // Each slot's axis is one bin: the table's cells are the car's 4^4.
  REQUIRE(agent["state_space"].size() == 6);
  CHECK(agent["state_space"][4] == nlohmann::json{{"lo", -1.5}, {"hi", 4.5}, {"bins", 1}});
  CHECK(agent["state_space"][5] == nlohmann::json{{"lo", -1.5}, {"hi", 4.5}, {"bins", 1}});
  CHECK(episode_results(dir.path() / "none.jsonl") != episode_results(dir.path() / "full.jsonl"));

  const CliResult center = dir.run("run" + common + " --history-key none --uct-query center");
  CHECK(center.exit_code == 2);
  CHECK_THAT(center.err, Catch::Contains("--history-key none with --uct-query center"));
  const CliResult bad = dir.run("run" + common + " --history-key some");
  CHECK(bad.exit_code == 2);
  CHECK_THAT(bad.err, Catch::Contains("--history-key"));
  const CliResult plain =
      dir.run("run --agent texplore --env mcar --planner uct --history-key none");
  CHECK(plain.exit_code == 2);
  CHECK_THAT(plain.err, Catch::Contains("--history-key applies only"));
}

TEST_CASE("cli: --out-of-bounds clamp clamps UCT's rollouts to the bounds, recorded", "[cli]") {
  ScratchDir dir("out_of_bounds");
  const std::string common =
      " --agent texplore --env mcar --deterministic --planner uct --clock lockstep --rollouts 30 "
      "--max-depth 20 --episodes 1 --seed 5";
  REQUIRE(dir.run("run" + common + " --out loop.jsonl").exit_code == 0);
  const auto loop = nlohmann::json::parse(read_lines(dir.path() / "loop.jsonl").front());
  CHECK(loop["out_of_bounds"] == "selfloop");
  CHECK(loop["settings"]["agent"]["out_of_bounds"] == "selfloop");
  REQUIRE(dir.run("run" + common + " --out-of-bounds clamp --out clamp.jsonl").exit_code == 0);
  const auto clamp = nlohmann::json::parse(read_lines(dir.path() / "clamp.jsonl").front());
  CHECK(clamp["out_of_bounds"] == "clamp");
  CHECK(clamp["settings"]["agent"]["out_of_bounds"] == "clamp");
  CHECK(episode_results(dir.path() / "clamp.jsonl") != episode_results(dir.path() / "loop.jsonl"));

  const CliResult bad = dir.run("run" + common + " --out-of-bounds wrap");
  CHECK(bad.exit_code == 2);
  CHECK_THAT(bad.err, Catch::Contains("--out-of-bounds"));
  const CliResult vi = dir.run("run --agent rmax --env mcar --out-of-bounds clamp");
  CHECK(vi.exit_code == 2);
  CHECK_THAT(vi.err, Catch::Contains("--out-of-bounds applies only"));
}
