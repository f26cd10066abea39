// SPDX-License-Identifier: MIT
// Every learning family runs an episode of every grid domain (docs/reference.md#grid-worlds):
// sequential and threaded, the episode's return and steps consistent with the domain's rewards.
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"

using rtmba::test::read_json_lines;
using rtmba::test::ScratchDir;

TEST_CASE("cli grid: every learning family runs an episode of every grid domain", "[cli]") {
  const ScratchDir dir("grid_families");
  const std::vector<std::string> envs{"taxi", "tworooms --delay 2", "fourrooms", "energy"};
  const std::vector<std::string> agents{"qlearner",
                                        "dyna",
                                        "rmax",
                                        "modelbased",
                                        "texplore --planner uct --rollouts 5",
                                        "texplore --actrate 1000",
                                        "qlearner --threaded --actrate 1000"};
  for (const std::string& env : envs) {
    for (const std::string& agent : agents) {
      CAPTURE(env, agent);
      const auto r =
          dir.run("run --agent " + agent + " --env " + env + " --episodes 1 --out o.jsonl");
      CAPTURE(r.err);
      REQUIRE(r.exit_code == 0);
      const auto lines = read_json_lines(dir.path() / "o.jsonl");
      REQUIRE(lines.size() == 2);
      const nlohmann::json& e = lines[1];
      const int steps = e.at("steps").get<int>();
      const double ret = e.at("return").get<double>();
      CHECK(steps >= 1);
      CHECK(steps <= 1000);
      CHECK(e.at("terminal") == (steps < 1000));
      CHECK(e.at("stats").at("states_out_of_bounds") == 0.0);
      CHECK(e.at("stats").at("rewards_out_of_range") == 0.0);
      if (env == "taxi") {
        CHECK(ret >= -10.0 * steps);
        CHECK(ret <= 20.0 - static_cast<double>(steps - 1));  // +20 only on the last step
      } else if (env == "energy") {
        CHECK(ret >= -2.0 * steps);
        CHECK(ret <= -static_cast<double>(steps - 1));
      } else if (env == "fourrooms") {
        CHECK(ret == (e.at("terminal").get<bool>() ? -(steps - 1) : -steps));
      } else {
        // -1 a step, 0 on the goal step and on the first 2 steps, which apply nothing.
        CHECK(ret == (e.at("terminal").get<bool>() ? -(steps - 3) : -(steps - 2)));
      }
    }
  }
}
