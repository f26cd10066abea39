// SPDX-License-Identifier: MIT
// `--nstates` as one bin count or a list of one per feature, and `--max-cells` and
// `--max-new-cells`, the bounds on UCT's value table, with its counters in the episode lines
// (docs/cli.md, docs/models.md#planning-memory).
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"

using rtmba::test::check_usage_error;
using rtmba::test::read_json_lines;
using rtmba::test::ScratchDir;

TEST_CASE("cli sparse: --nstates takes one count for every feature or one per feature", "[cli]") {
  const ScratchDir dir("sparse_nstates");

  struct Case {
    std::string nstates;
    std::vector<int> bins;
    nlohmann::json recorded;
  };

  const std::vector<Case> cases{
      {"10,20,8", {10, 20, 8}, nlohmann::json::array({10, 20, 8})},
      {"7", {7, 7, 7}, 7},
  };
  for (const Case& c : cases) {
    CAPTURE(c.nstates);
    const auto r = dir.run(
        "run --agent qlearner --env energy --episodes 1 --seed 3 --out o.jsonl "
        "--nstates " +
        c.nstates);
    CAPTURE(r.err);
    REQUIRE(r.exit_code == 0);
    const auto lines = read_json_lines(dir.path() / "o.jsonl");
    REQUIRE(lines.size() == 2);
    CHECK(lines[0].at("nstates") == c.recorded);
    const nlohmann::json& grid = lines[0].at("settings").at("agent").at("state_space");
    REQUIRE(grid.size() == c.bins.size());
    for (std::size_t i = 0; i < c.bins.size(); ++i) {
      CHECK(grid[i].at("bins") == c.bins[i]);
    }
  }
  check_usage_error(dir, "run --agent qlearner --env energy --episodes 1 --nstates 10,20",
                    "--nstates has 2 bin counts, expected 1 or 3 (one per feature of --env "
                    "energy)");
  check_usage_error(dir, "run --agent rmax --env mcar --episodes 1 --nstates 10,20,30",
                    "--nstates has 3 bin counts, expected 1 or 2");
  check_usage_error(dir, "run --agent qlearner --env energy --episodes 1 --nstates 10,0,8",
                    "--nstates is 0");
  check_usage_error(dir, "run --agent qlearner --env energy --episodes 1 --nstates 10,,8",
                    "--nstates");
}

TEST_CASE("cli sparse: --max-cells caps UCT's table and the episode lines count it", "[cli]") {
  const ScratchDir dir("sparse_cap");
  const std::string base =
      "run --agent texplore --env mcar --deterministic --planner uct --rollouts 10 --max-depth 20 "
      "--episodes 2 --seed 1";
  const auto r = dir.run(base + " --out o.jsonl --max-cells 40");
  CAPTURE(r.err);
  REQUIRE(r.exit_code == 0);
  const auto lines = read_json_lines(dir.path() / "o.jsonl");
  REQUIRE(lines.size() == 3);
  CHECK(lines[0].at("max_cells") == 40);
  double evicted = 0.0;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const nlohmann::json& stats = lines[i].at("stats");
    CHECK(stats.at("planner.table_cells").get<double>() <= 40.0);
    CHECK(stats.at("planner.table_evicted").get<double>() >= evicted);
    evicted = stats.at("planner.table_evicted").get<double>();
  }
  CHECK(evicted > 0.0);
  // Uncapped: nothing evicted, more cells held.
  const auto u = dir.run(base + " --out u.jsonl");
  REQUIRE(u.exit_code == 0);
  const auto uncapped = read_json_lines(dir.path() / "u.jsonl");
  REQUIRE(uncapped.size() == 3);
  CHECK(uncapped[0].at("max_cells") == 0);
  CHECK(uncapped[2].at("stats").at("planner.table_evicted") == 0.0);
  CHECK(uncapped[2].at("stats").at("planner.table_cells").get<double>() > 40.0);
  check_usage_error(dir, base + " --max-cells -1", "--max-cells");
  check_usage_error(dir, base + " --max-cells 2000000000000", "--max-cells");
  check_usage_error(dir, "run --agent qlearner --env mcar --episodes 1 --max-cells 10",
                    "--max-cells");
}

TEST_CASE("cli sparse: --max-new-cells bounds the cells UCT adds per step", "[cli]") {
  const ScratchDir dir("sparse_new_cells");
  const std::string base =
      "run --agent texplore --env mcar --deterministic --planner uct --rollouts 10 --max-depth 20 "
      "--episodes 2 --seed 1";
  const auto r = dir.run(base + " --out o.jsonl --max-new-cells 3");
  CAPTURE(r.err);
  REQUIRE(r.exit_code == 0);
  const auto lines = read_json_lines(dir.path() / "o.jsonl");
  REQUIRE(lines.size() == 3);
  CHECK(lines[0].at("max_new_cells") == 3);
  double steps = 0.0;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    steps += lines[i].at("steps").get<double>();
    const double cells = lines[i].at("stats").at("planner.table_cells").get<double>();
    CHECK(cells <= 3.0 * steps);
    CHECK(cells >= 1.0);
    CHECK(lines[i].at("stats").at("planner.table_evicted") == 0.0);
  }
  check_usage_error(dir, base + " --max-new-cells -1", "--max-new-cells");
  check_usage_error(dir, base + " --max-new-cells 1000001", "--max-new-cells");
  check_usage_error(dir, "run --agent qlearner --env mcar --episodes 1 --max-new-cells 10",
                    "--max-new-cells");
}
