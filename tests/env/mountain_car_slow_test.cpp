// SPDX-License-Identifier: MIT
#include <optional>

#include <catch2/catch.hpp>

#include <rtmba/env/mountain_car.hpp>

using namespace rtmba;

namespace {

constexpr Action kLeft = 0;
constexpr Action kRight = 2;
constexpr int kMaxSwitches = 3;
constexpr int kHorizon = 200;

// Depth-first search over bang-bang sequences (full left / full right) with at most
// kMaxSwitches switches; returns the fewest steps to the goal (pruned by the best so far).
void search(MountainCar& env, const State& s, int t, Action dir, int switches, int& best) {
  State cur = s;
  while (t < best) {
    if (switches < kMaxSwitches) {
      search(env, cur, t, dir == kLeft ? kRight : kLeft, switches + 1, best);
    }
    env.set_state(cur);
    env.apply(dir);
    ++t;
    if (env.terminal()) {
      best = std::min(best, t);
      return;
    }
    cur = env.sensation();
  }
}

int fastest(double x, double v) {
  MountainCar env;
  State s(2);
  s << x, v;
  int best = kHorizon;
  search(env, s, 0, kLeft, 0, best);
  search(env, s, 0, kRight, 0, best);
  return best;
}

}  // namespace

TEST_CASE("MountainCar: fastest bang-bang episode takes 73 steps from (0 0) and 106 from (-0.5 0)",
          "[env][mountain_car][slow]") {
  REQUIRE(fastest(0.0, 0.0) == 73);
  REQUIRE(fastest(-0.5, 0.0) == 106);
}
