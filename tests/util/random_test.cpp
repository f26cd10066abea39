// SPDX-License-Identifier: MIT
#include <set>

#include <catch2/catch.hpp>

#include <rtmba/util/random.hpp>

using namespace rtmba;

TEST_CASE("random: the same seed and stream give the same sequence", "[util][random]") {
  Rng a = make_rng(42, 3);
  Rng b = make_rng(42, 3);
  for (int i = 0; i < 100; ++i) {
    REQUIRE(a() == b());
  }
}

TEST_CASE("random: different streams of one seed differ", "[util][random]") {
  std::set<std::uint64_t> firsts;
  for (std::uint64_t stream = 0; stream < 64; ++stream) {
    Rng r = make_rng(7, stream);
    firsts.insert(r());
  }
  REQUIRE(firsts.size() == 64);
}

TEST_CASE("random: uniform_index stays below n and hits every value", "[util][random]") {
  Rng rng = make_rng(1);
  for (std::uint64_t n : {1ULL, 2ULL, 3ULL, 7ULL, 1000ULL}) {
    std::set<std::uint64_t> seen;
    for (int i = 0; i < 20000; ++i) {
      const auto x = uniform_index(rng, n);
      REQUIRE(x < n);
      seen.insert(x);
    }
    REQUIRE(seen.size() == n);
  }
  REQUIRE_THROWS_AS(uniform_index(rng, 0), std::invalid_argument);
}

TEST_CASE("random: uniform never returns its upper bound", "[util][random]") {
  Rng rng = make_rng(2);
  double lo = 1.0;
  double hi = 0.0;
  for (int i = 0; i < 100000; ++i) {
    const double x = uniform(rng, -0.5, 0.5);
    REQUIRE(x >= -0.5);
    REQUIRE(x < 0.5);
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  REQUIRE(lo < -0.49);
  REQUIRE(hi > 0.49);
}

TEST_CASE("random: uniform_int is inclusive and rejects an empty range", "[util][random]") {
  Rng rng = make_rng(3);
  std::set<std::int64_t> seen;
  for (int i = 0; i < 5000; ++i) {
    seen.insert(uniform_int(rng, 0, 11));
  }
  REQUIRE(seen.size() == 12);
  REQUIRE(*seen.begin() == 0);
  REQUIRE(*seen.rbegin() == 11);
  REQUIRE_THROWS_WITH(uniform_int(rng, 3, 2), Catch::Contains("hi (2) < lo (3)"));
}
