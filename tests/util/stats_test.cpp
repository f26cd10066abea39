// SPDX-License-Identifier: MIT
#include <numeric>

#include <catch2/catch.hpp>

#include <rtmba/util/stats.hpp>

using namespace rtmba;

TEST_CASE("stats: nearest-rank percentiles of 1 to 1000", "[util][stats]") {
  std::vector<double> xs(1000);
  std::iota(xs.begin(), xs.end(), 1.0);
  std::reverse(xs.begin(), xs.end());
  const LatencySummary s = summarize_latencies(xs);
  REQUIRE(s.count == 1000);
  REQUIRE(s.p50 == 500.0);
  REQUIRE(s.p99 == 990.0);
  REQUIRE(s.p999 == 999.0);
  REQUIRE(s.max == 1000.0);
}

TEST_CASE("stats: no samples summarize to zeros and one sample to itself", "[util][stats]") {
  std::vector<double> none;
  REQUIRE(summarize_latencies(none).max == 0.0);
  std::vector<double> one{0.25};
  const LatencySummary s = summarize_latencies(one);
  REQUIRE(s.p50 == 0.25);
  REQUIRE(s.p999 == 0.25);
  REQUIRE(s.max == 0.25);
}
