// SPDX-License-Identifier: MIT
// --instance-probability, the forest's bagging probability (RandomForestConfig::
// instance_probability): declared once, it is validated, recorded on the config line and in the
// agent's settings, reaches the forest, and is refused where no forest is built.
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <rtmba/model/random_forest.hpp>

#include "cli/cli_helpers.hpp"

using rtmba::test::check_usage_error;
using rtmba::test::read_json_lines;
using rtmba::test::ScratchDir;

TEST_CASE("cli: --instance-probability sets the forest's bagging and is recorded", "[cli]") {
  ScratchDir dir("instance_probability");
  const std::string run =
      "run --agent texplore --planner uct --rollouts 20 --env mcar --deterministic --episodes 1 "
      "--seed 3 --nstates 10 --preset paper --out ";
  REQUIRE(dir.run(run + "d.jsonl").exit_code == 0);
  REQUIRE(dir.run(run + "a.jsonl --instance-probability 1").exit_code == 0);
  const auto d = read_json_lines(dir.path() / "d.jsonl");
  const auto a = read_json_lines(dir.path() / "a.jsonl");
  REQUIRE(d.size() == 2);
  REQUIRE(a.size() == 2);
  CHECK(d[0].at("instance_probability") == rtmba::kDefaultInstanceProbability);
  CHECK(a[0].at("instance_probability") == 1.0);
  CHECK(a[0].at("settings").at("agent").at("instance_probability") == 1.0);
  // Every tree learns every experience: the forest, and with it the episode, differs.
  CHECK(a[1].at("steps") != d[1].at("steps"));
  check_usage_error(dir, "run --agent texplore --env mcar --episodes 1 --instance-probability 1.5",
                    "--instance-probability is 1.5, expected a value in [0, 1]");
  check_usage_error(dir, "run --agent rmax --env mcar --episodes 1 --instance-probability 0.5",
                    "--instance-probability applies only to --model forest");
}
