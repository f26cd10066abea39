// SPDX-License-Identifier: MIT
// The MuJoCo environments of `rtmba run` (docs/mujoco.md): the tasks and a user's own model
// under the baselines and a learner, and the refusals.
#include <string>

#include <catch2/catch.hpp>

#include "../cli/cli_helpers.hpp"

namespace {

using rtmba::test::check_usage_error;
using rtmba::test::ScratchDir;

}  // namespace

TEST_CASE("mujoco cli: the baselines run the tasks, a learner the user's own model", "[mujoco]") {
  const ScratchDir dir("mujoco_cli");
  const auto r = dir.run(
      "run --agent mjcontrol --env mujoco-pendulum --episodes 2 --clock lockstep --seed 3 --out "
      "p.jsonl");
  CAPTURE(r.err);
  REQUIRE(r.exit_code == 0);
  const auto lines = rtmba::test::read_json_lines(dir.path() / "p.jsonl");
  int episodes = 0;
  for (const auto& j : lines) {
    if (j["type"] == "episode") {
      ++episodes;
      CHECK(j["steps"] == 500);
      CHECK(j["return"].get<double>() > 350.0);  // swung up and held
    }
    if (j["type"] == "config") {
      CHECK(j.dump().find("PendulumSwingUp") != std::string::npos);
    }
  }
  CHECK(episodes == 2);
  const std::string desc = std::string(RTMBA_MUJOCO_DATA_DIR) + "/reacher.json";
  const auto q = dir.run("run --agent qlearner --env mujoco --mjdesc '" + desc +
                         "' --episodes 2 --clock lockstep --out q.jsonl");
  CAPTURE(q.err);
  REQUIRE(q.exit_code == 0);
  int q_episodes = 0;
  for (const auto& j : rtmba::test::read_json_lines(dir.path() / "q.jsonl")) {
    q_episodes += j["type"] == "episode" ? 1 : 0;
  }
  CHECK(q_episodes == 2);
}

TEST_CASE("mujoco cli: bad MuJoCo options are refused", "[mujoco]") {
  const ScratchDir dir("mujoco_cli_bad");
  const auto none = dir.run("run --agent qlearner --env mujoco --episodes 1 --clock lockstep");
  CHECK(none.exit_code != 0);
  CHECK(none.err.find("--env mujoco needs --mjdesc FILE") != std::string::npos);
  const auto missing = dir.run(
      "run --agent qlearner --env mujoco --mjdesc nosuch.json --episodes 1 --clock lockstep");
  CHECK(missing.exit_code != 0);
  CHECK(missing.err.find("cannot read the description nosuch.json") != std::string::npos);
  // A user's own model has no baseline.
  const std::string desc = std::string(RTMBA_MUJOCO_DATA_DIR) + "/pendulum.json";
  check_usage_error(dir, "run --agent mjcontrol --env mujoco --mjdesc '" + desc + "' --episodes 1",
                    "mjcontrol");
  check_usage_error(dir, "run --agent qlearner --env mujoco-pendulum --mjdesc x.json", "--mjdesc");
}
