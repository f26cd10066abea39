// SPDX-License-Identifier: MIT
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"

using rtmba::test::read_lines;
using rtmba::test::ScratchDir;

TEST_CASE("cli: dyna on deterministic mcar for 200 episodes writes 201 JSON lines", "[cli][slow]") {
  ScratchDir dir("dyna200");
  const auto r =
      dir.run("run --agent dyna --env mcar --deterministic --episodes 200 --seed 1 --out d.jsonl");
  REQUIRE(r.exit_code == 0);
  const auto lines = read_lines(dir.path() / "d.jsonl");
  REQUIRE(lines.size() == 201);
  CHECK(nlohmann::json::parse(lines[0]).at("type") == "config");
  double last_ten = 0;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const auto e = nlohmann::json::parse(lines[i]);
    CHECK(e.at("episode") == static_cast<int>(i - 1));
    if (i > 190) {
      last_ten += e.at("steps").get<double>() / 10.0;
    }
  }
  // Seed 1 learns: its episodes 190-199 average well under the 1000-step cap.
  CHECK(last_ten < 500.0);
}
