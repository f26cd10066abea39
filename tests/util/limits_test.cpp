// SPDX-License-Identifier: MIT
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include <catch2/catch.hpp>

#include <rtmba/util/limits.hpp>
#include <rtmba/util/validate.hpp>

using rtmba::describe;
using rtmba::format_number;
using rtmba::Limit;
using rtmba::limit_message;
namespace limits = rtmba::limits;

TEST_CASE("limits: numbers print in full or in their shortest exact form", "[util][limits]") {
  CHECK(format_number(std::numeric_limits<std::uint64_t>::max()) == "18446744073709551615");
  CHECK(format_number(std::numeric_limits<std::int64_t>::min()) == "-9223372036854775808");
  CHECK(format_number(100000.0) == "100000");
  CHECK(format_number(-1e12) == "-1000000000000");
  CHECK(format_number(0.99) == "0.99");
  CHECK(format_number(1e-12) == "1e-12");
  CHECK(format_number(1e300) == "1e+300");
  // A value next to a bound prints apart from it.
  CHECK(format_number(std::nextafter(1.0, 0.0)) == "0.9999999999999999");
  CHECK(format_number(std::nextafter(1.0, 2.0)) == "1.0000000000000002");
  CHECK(format_number(std::numeric_limits<double>::quiet_NaN()) == "nan");
  CHECK(format_number(-std::numeric_limits<double>::infinity()) == "-inf");
}

TEST_CASE("limits: a limit contains its closed ends only, never NaN", "[util][limits]") {
  const Limit<double> half_open{0.0, 1.0, false, true};
  CHECK(half_open.contains(0.0));
  CHECK(half_open.contains(std::nextafter(1.0, 0.0)));
  CHECK_FALSE(half_open.contains(1.0));
  CHECK_FALSE(half_open.contains(-0.1));
  CHECK_FALSE(half_open.contains(std::numeric_limits<double>::quiet_NaN()));
  const Limit<double> open_low{0.0, 1.0, true, false};
  CHECK_FALSE(open_low.contains(0.0));
  CHECK(open_low.contains(1.0));
  CHECK(describe(half_open) == "[0, 1)");
  CHECK(describe(open_low) == "(0, 1]");
  CHECK(describe(limits::kSeed) == "[0, 18446744073709551615]");
  CHECK(limits::kSeed.contains(std::numeric_limits<std::uint64_t>::max()));
}

TEST_CASE("limits: one message form for every check", "[util][limits]") {
  CHECK(limit_message("gamma", 1.0, limits::kDiscountBelowOne) ==
        "gamma is 1, expected a value in [0, 1)");
  CHECK_THROWS_WITH(rtmba::detail::check_limit(1.0, limits::kDiscountBelowOne, "gamma", "VI"),
                    "VI: gamma is 1, expected a value in [0, 1)");
  // An int converts to an int64 limit.
  const int delay = 10001;
  CHECK_THROWS_WITH(rtmba::detail::check_limit(delay, limits::kObservationDelay, "delay", "M"),
                    "M: delay is 10001, expected a value in [0, 10000]");
  CHECK_NOTHROW(rtmba::detail::check_limit(10000, limits::kObservationDelay, "delay", "M"));
  // check_range (limits that depend on other settings) says the same.
  CHECK_THROWS_WITH(rtmba::detail::check_range(1.5, 0.0, 1.0, "p", "W"),
                    "W: p is 1.5, expected a value in [0, 1]");
  CHECK_THROWS_AS(rtmba::detail::check_range(1.5, 0.0, 1.0, "p", "W"), std::invalid_argument);
}

TEST_CASE("limits: the table's entries agree with each other", "[util][limits]") {
  // A step's planning time is one tick of a clock the table accepts, and fits a Budget.
  CHECK(limits::kSecondsPerStep.lo == 1.0 / limits::kClockHz.hi);
  CHECK(limits::kSecondsPerStep.hi == 1.0 / limits::kClockHz.lo);
  CHECK(limits::kSecondsPerStep.hi <= rtmba::Budget::kMaxSeconds);
  CHECK(limits::kActRate.lo == limits::kClockHz.lo);
  CHECK(limits::kActRate.hi == limits::kClockHz.hi);
  // The longest tick fits the nanoseconds of a clock's duration.
  CHECK(1.0 / limits::kClockHz.lo * 1e9 <
        static_cast<double>(std::numeric_limits<std::int64_t>::max()));
  // A car episode of 10 s at the slowest --hz has a step; the fastest is a rate the clock takes.
  CHECK(10.0 * limits::kCarControlHz.lo >= 1.0);
  CHECK(limits::kCarControlHz.hi <= limits::kClockHz.hi);
  CHECK(limits::kRunEpisodes.hi <= limits::kEpisodes.hi);
  CHECK(limits::kEpisodeSteps.hi == std::numeric_limits<int>::max());
  CHECK(limits::kDiscount.contains(1.0));
  CHECK_FALSE(limits::kDiscountBelowOne.contains(1.0));
}

TEST_CASE("Budget::seconds refuses a time its nanoseconds cannot hold", "[util][limits]") {
  CHECK(rtmba::Budget::seconds(100.0).time == std::chrono::seconds(100));
  CHECK(rtmba::Budget::seconds(1e9).time == std::chrono::seconds(1'000'000'000));
  CHECK_THROWS_WITH(rtmba::Budget::seconds(1e12),
                    "Budget::seconds: seconds is 1e+12, expected a value in [0, 1000000000]");
  CHECK_THROWS_AS(rtmba::Budget::seconds(-1.0), std::invalid_argument);
  CHECK_THROWS_AS(rtmba::Budget::seconds(std::numeric_limits<double>::quiet_NaN()),
                  std::invalid_argument);
}
