// SPDX-License-Identifier: MIT
// The model-based agents through the CLI: the sequential ones are reproducible from the seed
// with an iteration budget; the threaded one runs at --actrate and reports its background work.
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"

using rtmba::test::CliResult;
using rtmba::test::read_lines;
using rtmba::test::ScratchDir;

namespace {

// The episode lines of a JSON-lines file without the fields that measure wall time.
std::vector<nlohmann::json> timeless_episodes(const std::filesystem::path& file) {
  std::vector<nlohmann::json> out;
  for (const std::string& line : read_lines(file)) {
    nlohmann::json j = nlohmann::json::parse(line);
    if (j["type"] != "episode") {
      continue;
    }
    j.erase("wall_seconds");
    j.erase("act_latency");
    nlohmann::json stats = nlohmann::json::object();
    for (const auto& [k, v] : j["stats"].items()) {
      if (k.find("seconds") == std::string::npos) {
        stats[k] = v;
      }
    }
    j["stats"] = stats;
    out.push_back(j);
  }
  return out;
}

}  // namespace

TEST_CASE("cli: sequential texplore with --rollouts is reproducible bit for bit", "[cli][slow]") {
  ScratchDir dir("texplore_uct");
  const std::string args =
      "run --agent texplore --env mcar --deterministic --planner uct --rollouts 30 --episodes 2 "
      "--seed 9";
  REQUIRE(dir.run(args + " --out a.jsonl").exit_code == 0);
  REQUIRE(dir.run(args + " --out b.jsonl").exit_code == 0);
  const auto a = timeless_episodes(dir.path() / "a.jsonl");
  const auto b = timeless_episodes(dir.path() / "b.jsonl");
  REQUIRE(a.size() == 2);
  REQUIRE(a == b);
  REQUIRE(a[0]["stats"]["planner.rollouts"].get<double>() >= 30.0 * a[0]["steps"].get<double>());
  const auto config = nlohmann::json::parse(read_lines(dir.path() / "a.jsonl").front());
  CHECK(config["planner"] == "uct");
  CHECK(config["model"] == "forest");
  CHECK(config["uct_query"] == "actual");  // the default (docs/reference.md#uct-options-rtmba-adds)
  CHECK(config["settings"]["agent"]["uct_query"] == "actual");
  CHECK(config["initial_values"] == "optimistic");  // the reference's
  CHECK(config["settings"]["agent"]["initial_values"] == "optimistic");
  CHECK(config["threaded"] == false);
  CHECK(config["settings"]["agent"]["type"] == "SequentialAgent<RandomForest, UCT>");
}

TEST_CASE("cli: rmax and value iteration run on the car", "[cli][slow]") {
  ScratchDir dir("rmax_car");
  const CliResult r = dir.run(
      "run --agent rmax --env car2to7 --reference-timing --clock lockstep --episodes 2 "
      "--out r.jsonl");
  REQUIRE(r.exit_code == 0);
  const auto lines = read_lines(dir.path() / "r.jsonl");
  REQUIRE(lines.size() == 3);
  const auto ep = nlohmann::json::parse(lines[1]);
  CHECK(ep["steps"] == 100);
  CHECK(ep["stats"]["planner.sweeps"].get<double>() > 0.0);
}

TEST_CASE("cli: texplore runs RTMBA threaded at --actrate by default", "[cli][slow]") {
  ScratchDir dir("texplore_rtmba");
  const CliResult r = dir.run(
      "run --agent texplore --env mcar --deterministic --actrate 100 --episodes 1 "
      "--planner-threads 2 --out t.jsonl");
  REQUIRE(r.exit_code == 0);
  const auto lines = read_lines(dir.path() / "t.jsonl");
  REQUIRE(lines.size() == 2);
  const auto config = nlohmann::json::parse(lines[0]);
  CHECK(config["planner"] == "parallel-uct");
  CHECK(config["threaded"] == true);
  CHECK(config["clock"] == "fixed");
  CHECK(config["clock_hz"] == 100.0);
  CHECK(config["settings"]["agent"]["type"] == "ThreadedRTMBA<RandomForest, UCT>");
  const auto ep = nlohmann::json::parse(lines[1]);
  const double steps = ep["steps"].get<double>();
  // At 100 Hz an episode of n steps takes at least n / 100 s of wall time.
  CHECK(ep["wall_seconds"].get<double>() >= steps / 100.0 - 0.01);
  CHECK(ep["stats"]["plan_steps"].get<double>() > 0.0);
  // The seeds publish version 1; the model thread must have published more during the episode.
  CHECK(ep["stats"]["model_versions"].get<double>() > 1.0);
  const double p50 = ep["act_latency"]["p50"].get<double>();
  const double p99 = ep["act_latency"]["p99"].get<double>();
  CHECK(p50 > 0.0);
  CHECK(p50 <= p99);
  CHECK(p99 <= ep["act_latency"]["max"].get<double>());
}

TEST_CASE("cli: dyna runs threaded with --threaded", "[cli][slow]") {
  ScratchDir dir("dyna_threaded");
  const CliResult r = dir.run(
      "run --agent dyna --env mcar --deterministic --threaded --actrate 500 --episodes 1 "
      "--out d.jsonl");
  REQUIRE(r.exit_code == 0);
  const auto lines = read_lines(dir.path() / "d.jsonl");
  REQUIRE(lines.size() == 2);
  const auto config = nlohmann::json::parse(lines[0]);
  CHECK(config["settings"]["agent"]["type"] == "ThreadedRTMBA<ExperienceMemory, Dyna>");
  const auto ep = nlohmann::json::parse(lines[1]);
  CHECK(ep["stats"]["plan_steps"].get<double>() > 0.0);
}
