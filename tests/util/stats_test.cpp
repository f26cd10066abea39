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

TEST_CASE("LatencyLog: exact below its capacity, bounded above it with exact count and max",
          "[util][stats]") {
  LatencyLog small(1000);
  for (int i = 1; i <= 1000; ++i) {
    small.add(static_cast<double>(i));
  }
  LatencySummary s = small.summarize();
  CHECK(s.count == 1000);
  CHECK(s.p50 == 500.0);  // the same nearest-rank figures as summarize_latencies
  CHECK(s.p99 == 990.0);
  CHECK(s.max == 1000.0);

  // 100,000 samples 1..100000 into 1,000 slots: the count and the maximum stay exact, the
  // percentiles come from a uniform sample (the median of 1,000 uniform draws of 1..100000 is
  // within 10 % of 50,000 with overwhelming probability, and the generator is fixed: this is one
  // deterministic outcome).
  LatencyLog bounded(1000);
  for (int i = 1; i <= 100000; ++i) {
    bounded.add(static_cast<double>(i));
  }
  CHECK(bounded.count() == 100000);
  s = bounded.summarize();
  CHECK(s.count == 100000);
  CHECK(s.max == 100000.0);
  CHECK(s.p50 > 45000.0);
  CHECK(s.p50 < 55000.0);
  CHECK(s.p99 > 95000.0);
  bounded.clear();
  CHECK(bounded.count() == 0);
  CHECK(bounded.summarize().count == 0);
  bounded.add(3.0);
  CHECK(bounded.summarize().max == 3.0);
}
