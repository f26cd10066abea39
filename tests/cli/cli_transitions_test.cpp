// SPDX-License-Identifier: MIT
// --reltrans / --abstrans: whether the forest's feature trees learn each feature's change (the
// default) or its next value; refused without a forest.
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"

using rtmba::test::check_usage_error;
using rtmba::test::read_json_lines;
using rtmba::test::ScratchDir;

namespace {

std::vector<std::string> episodes_of(const ScratchDir& dir, const std::string& file) {
  std::vector<std::string> out;
  for (const nlohmann::json& j : read_json_lines(dir.path() / file)) {
    if (j.at("type") == "episode") {
      out.push_back(std::to_string(j.at("steps").get<int>()) + " " + j.at("return").dump() + " " +
                    j.at("stats").at("model.model_nodes").dump());
    }
  }
  return out;
}

}  // namespace

TEST_CASE("cli transitions: --reltrans is the default, --abstrans another model, both forest only",
          "[cli]") {
  const ScratchDir dir("transitions");
  const std::string run =
      "run --agent texplore --planner uct --rollouts 10 --nmodels 1 --env carrandom --hz 2 "
      "--clock lockstep --episodes 3 --seed 5";
  REQUIRE(dir.run(run + " --out default.jsonl").exit_code == 0);
  REQUIRE(dir.run(run + " --reltrans --out rel.jsonl").exit_code == 0);
  const auto abs = dir.run(run + " --abstrans --out abs.jsonl");
  CAPTURE(abs.err);
  REQUIRE(abs.exit_code == 0);
  CHECK(episodes_of(dir, "rel.jsonl") == episodes_of(dir, "default.jsonl"));
  CHECK(episodes_of(dir, "abs.jsonl") != episodes_of(dir, "default.jsonl"));
  const nlohmann::json config = read_json_lines(dir.path() / "abs.jsonl").at(0);
  CHECK(config.at("abstrans") == true);
  CHECK(config.at("reltrans") == false);
  CHECK(config.at("settings").at("agent").at("abstrans") == true);

  const auto both = dir.run(run + " --reltrans --abstrans --out both.jsonl");
  CHECK(both.exit_code == 2);
  CHECK(both.err.find("--abstrans") != std::string::npos);
  check_usage_error(dir, "run --agent rmax --env mcar --episodes 1 --abstrans",
                    "--abstrans applies only to --model forest");
  check_usage_error(dir, "run --agent texplore --model tabular --env mcar --episodes 1 --reltrans",
                    "--reltrans applies only to --model forest");
  check_usage_error(dir, "run --agent qlearner --env mcar --episodes 1 --reltrans",
                    "--reltrans applies only to --agent");
}
