// SPDX-License-Identifier: MIT
// The graceful stop's latency in a Release build: a threaded run interrupted mid-episode exits
// within 100 ms of SIGINT (one 40 ms tick to end the step in progress, the agent's threads
// joined, the files renamed into place). Not run under the sanitizers (label cli-slow).
#include <csignal>

#include <catch2/catch.hpp>

#include "cli/cli_child.hpp"

TEST_CASE("cli signals: a threaded run interrupted mid-episode exits within 100 ms of SIGINT",
          "[cli]") {
  const double latency = rtmba::test::check_graceful_stop(SIGINT, 130, "SIGINT");
  CAPTURE(latency);
  CHECK(latency < 0.1);
}
