// SPDX-License-Identifier: MIT
// The graceful stop's latency in a Release build, measured: ten threaded runs interrupted
// mid-episode by SIGINT, each checked as in cli_signal_test.cpp (exit 130, the partial episode
// written, files whole). The target is 100 ms from the signal to the exit (one 40 ms tick to end
// the step in progress, the agent's threads joined, the files renamed into place); the figures are
// printed, and only a stop 10 times slower than the target fails, since a loaded machine may
// delay any one run. Not run under the sanitizers (label cli-slow).
#include <algorithm>
#include <csignal>
#include <cstddef>
#include <iostream>
#include <vector>

#include <catch2/catch.hpp>

#include "cli/cli_child.hpp"

TEST_CASE(
    "cli signals: ten threaded runs interrupted mid-episode by SIGINT, and the median stop latency "
    "is printed against the 100 ms target",
    "[cli]") {
  std::vector<double> latencies;
  for (int i = 0; i < 10; ++i) {
    latencies.push_back(rtmba::test::check_graceful_stop(SIGINT, 130, "SIGINT"));
  }
  std::sort(latencies.begin(), latencies.end());
  const double median = (latencies[4] + latencies[5]) / 2.0;
  std::cout << "SIGINT to exit over 10 runs: median " << median * 1e3 << " ms, min "
            << latencies.front() * 1e3 << " ms, max " << latencies.back() * 1e3
            << " ms (target 100 ms)\n";
  CAPTURE(latencies);
  CHECK(median < 1.0);
}
