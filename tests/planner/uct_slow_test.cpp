// SPDX-License-Identifier: MIT
// UCT convergence on the hand-made chain (20,000 rollouts each, over a second in Debug).
#include <catch2/catch.hpp>

#include <rtmba/planner/uct.hpp>

#include "planner/test_models.hpp"
#include "planner/uct_support.hpp"

using namespace rtmba;
using rtmba::test::ChainModel;
using rtmba::test::ChainValues;
using rtmba::test::st;

namespace {

constexpr double kGamma = rtmba::test::kUctGamma;

UCT<ChainModel> planner_for(ChainModel model) {
  return rtmba::test::uct_for(model);
}

}  // namespace

TEST_CASE(
    "UCT: deterministic chain values of the greedy actions approach the hand-computed Q values",
    "[planner][uct][slow]") {
  auto uct = planner_for(ChainModel{});
  Rng rng = make_rng(9);
  uct.plan(st(0.5), Budget::iterations_only(20000), rng);
  const ChainValues want(kGamma, 1.0);
  // With lambda 0.1 a backup mostly bootstraps from the successor's max Q, so Q(s, right) settles
  // near Q*; the 10% Monte Carlo part follows exploratory UCB actions (c = 20 here), which biases
  // it down (0.776 at cell 0 after 3000 rollouts, 0.801 after 20000).
  for (int c = 0; c < 3; ++c) {
    CAPTURE(c);
    CHECK(uct.value(st(c + 0.5), 0) == Approx(want.right(c)).margin(0.015));
    CHECK(uct.best_action(st(c + 0.5)) == 0);
    // As in the reference, a repeated cell on a path is not backed up, so its counts and its UCB
    // choice stay the same: a rollout that picks the deterministic self-loop "stay" stays until
    // the depth limit, and Q(s, stay) is the value of staying 201 steps, gamma^201 max Q ~ 0.
    CHECK(uct.value(st(c + 0.5), 1) < 1e-8);
  }
}

TEST_CASE("UCT: stochastic chain values of the greedy actions approach the hand-computed Q values",
          "[planner][uct][slow]") {
  auto uct = planner_for(ChainModel{0.8, 1.0});
  Rng rng = make_rng(9);
  uct.plan(st(0.5), Budget::iterations_only(20000), rng);
  const ChainValues want(kGamma, 0.8);
  // Besides the exploration bias above, a terminal step is backed up even when its cell repeats
  // on the path (as the reference), which pulls Q(2, right) slightly up (0.980 vs 0.976).
  for (int c = 0; c < 3; ++c) {
    CAPTURE(c);
    CHECK(uct.value(st(c + 0.5), 0) == Approx(want.right(c)).margin(0.03));
    CHECK(uct.best_action(st(c + 0.5)) == 0);
  }
}
