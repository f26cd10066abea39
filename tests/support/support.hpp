// SPDX-License-Identifier: MIT
#pragma once
// Helpers shared by the test programs: exception checks and state builders.

#include <catch2/catch.hpp>

#include <rtmba/types.hpp>

/// Checks that `expr` throws an exception of `type` whose message matches `matcher`.
#define CHECK_THROWS_TYPE_WITH(expr, type, matcher) \
  do {                                              \
    CHECK_THROWS_AS(expr, type);                    \
    CHECK_THROWS_WITH(expr, matcher);               \
  } while (false)

namespace rtmba::test {

/// A state with the given features, in order: st(0.5) has one feature, st(0.1, 0.2) two.
template <class... X>
State st(X... x) {
  State s(static_cast<int>(sizeof...(X)));
  int i = 0;
  ((s[i++] = static_cast<double>(x)), ...);
  return s;
}

/// A car state: target velocity, velocity, throttle target, brake target.
inline State car_state(double target, double v, double thr, double brk) {
  return st(target, v, thr, brk);
}

}  // namespace rtmba::test
