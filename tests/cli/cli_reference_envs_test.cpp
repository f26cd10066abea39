// SPDX-License-Identifier: MIT
// The reference's domains of envs_reference.cpp in `rtmba run`: each runs with every learning
// family, records its options on the config line, and refuses sizes outside its limits
// (docs/limits.md) with the option's name and the limit.
#include <string>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"

using rtmba::test::check_usage_error;
using rtmba::test::CliResult;
using rtmba::test::run_ok;
using rtmba::test::ScratchDir;

TEST_CASE("cli reference envs: the config line and settings record the options", "[cli]") {
  ScratchDir dir("reference_envs_config");
  auto lines =
      run_ok(dir, "--agent qlearner --env fuelworld --highvar --reference-rng --episodes 1");
  CHECK(lines[0]["stochastic"] == true);
  CHECK(lines[0]["highvar"] == true);
  CHECK(lines[0]["reference_rng"] == true);
  CHECK(lines[0]["settings"]["env"]["type"] == "FuelWorld");
  CHECK(lines[0]["settings"]["env"]["high_variation"] == true);
  lines = run_ok(dir, "--agent qlearner --env cartpole --deterministic --episodes 1");
  CHECK(lines[0]["stochastic"] == false);
  CHECK(lines[0]["settings"]["env"]["type"] == "CartPole");
  // Balanced upright with no noise, a push per step: the episode ends before the cap.
  CHECK(lines[1]["steps"].get<int>() < 1000);
  lines = run_ok(dir, "--agent qlearner --env lightworld --episodes 1");
  CHECK(lines[0]["settings"]["env"]["type"] == "LightWorld");
  CHECK(lines[1]["steps"] == 1000);  // never terminal: the 1000-step cap
  lines = run_ok(dir, "--agent qlearner --env stocks --episodes 1");
  CHECK(lines[0]["nsectors"] == 3);
  CHECK(lines[0]["nstocks"] == 3);
  CHECK(lines[0]["settings"]["env"]["sectors"] == 3);
  CHECK(lines[1]["steps"] == 1000);  // never terminal: the 1000-step cap
}

TEST_CASE("cli reference envs: stocks' sizes are bounded so that a run finishes", "[cli]") {
  ScratchDir dir("reference_envs_limits");
  const std::string q = "--agent qlearner --env stocks --episodes 1";
  const std::vector<std::pair<std::string, std::string>> refused{
      {q + " --nsectors 0", "--nsectors is 0, expected a value in [1, 4]"},
      {q + " --nsectors 5 --nstocks 1", "--nsectors is 5, expected a value in [1, 4]"},
      {q + " --nstocks 0", "--nstocks is 0, expected a value in [1, 15]"},
      {q + " --nsectors 1 --nstocks 16", "--nstocks is 16, expected a value in [1, 15]"},
      {q + " --nsectors 4 --nstocks 4",
       "--nsectors 4 x (--nstocks 4 + 1) is 20 state features, expected a value in [2, 16]"},
      {q + " --nsectors 3 --nstocks 5",
       "--nsectors 3 x (--nstocks 5 + 1) is 18 state features, expected a value in [2, 16]"},
      {q + " --nstocks 2147483648", "--nstocks is 2147483648, expected a value in [1, 15]"},
      {"--agent qlearner --env mcar --episodes 1 --nstocks 3",
       "--nstocks applies only to --env stocks"},
      {"--agent qlearner --env cartpole --episodes 1 --highvar",
       "--highvar applies only to --env fuelworld"},
  };
  for (const auto& [args, message] : refused) {
    const CliResult r = check_usage_error(dir, "run " + args + " --out refused.jsonl", message);
    CHECK(r.out.empty());
  }
  // The bounds themselves run.
  for (const std::string sizes :
       {"--nsectors 4 --nstocks 3", "--nsectors 1 --nstocks 15", "--nsectors 1 --nstocks 1"}) {
    const auto lines = run_ok(dir, q + " " + sizes);
    CHECK(lines.size() == 2);
  }
}
