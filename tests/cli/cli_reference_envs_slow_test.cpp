// SPDX-License-Identifier: MIT
// The reference's domains of envs_reference.cpp in `rtmba run`, whole episodes under every
// learning family (label slow: about 15 s in Release, two minutes in the Debug builds; the fast
// cli_every_domain_test.cpp runs a few steps of each domain under every family).
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"

using rtmba::test::run_ok;
using rtmba::test::ScratchDir;

TEST_CASE("cli reference envs: each runs with every learning family", "[cli]") {
  ScratchDir dir("reference_envs");
  // texplore runs threaded; a lockstep clock keeps the test's time bounded. modelbased sweeps
  // its grid with forest predictions to convergence every step: on fuel world's own grid
  // (40,362 cells x 8 actions) an episode takes about 2 minutes, so here it runs on a coarser
  // one (light world's 1000 steps on its own 11,664 cells take about 14 s).
  const std::vector<std::string> agents{"qlearner", "dyna", "rmax", "texplore --clock lockstep",
                                        "modelbased"};
  for (const std::string env :
       {"fuelworld --deterministic", "cartpole", "stocks --nsectors 2 --nstocks 1", "lightworld"}) {
    for (const std::string& agent : agents) {
      const std::string coarse =
          agent == "modelbased" && env.starts_with("fuelworld") ? " --nstates 4" : "";
      const std::vector<nlohmann::json> lines =
          run_ok(dir, "--agent " + agent + " --env " + env + coarse + " --episodes 1 --seed 3");
      REQUIRE(lines.size() == 2);
      CHECK(lines[1]["type"] == "episode");
      CHECK(lines[1]["steps"].get<int>() >= 1);
      CHECK(lines[1]["stats"]["states_out_of_bounds"] == 0.0);
      CHECK(lines[1]["stats"]["rewards_out_of_range"] == 0.0);
    }
  }
}
