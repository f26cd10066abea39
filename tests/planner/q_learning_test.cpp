// SPDX-License-Identifier: MIT
#include <array>
#include <string>

#include <catch2/catch.hpp>

#include <rtmba/model/no_model.hpp>
#include <rtmba/planner/q_learning.hpp>

#include "support/support.hpp"

using namespace rtmba;
using rtmba::test::st;

namespace {

// Two cells: [0, 1) and [1, 2).
StateSpace two_cells() {
  return StateSpace({Axis{0.0, 2.0, 2}});
}

}  // namespace

TEST_CASE("QLearning: defaults are the reference's alpha 0.3 epsilon 0.1 gamma 0.99 Q0 0",
          "[planner][qlearning]") {
  const QLearningConfig cfg;
  CHECK(cfg.alpha == 0.3);
  CHECK(cfg.epsilon == 0.1);
  CHECK(cfg.gamma == 0.99);
  CHECK(cfg.initial_value == 0.0);
  const QLearning q(two_cells(), 3);
  CHECK(q.value(st(0.5), 2) == 0.0);
  CHECK(q.value(st(1.5), 0) == 0.0);
}

TEST_CASE("QLearning: backups match a hand-computed sequence and terminal backups use r only",
          "[planner][qlearning]") {
  QLearning q(two_cells(), 2, QLearningConfig{0.5, 0.0, 0.9, 0.0});
  // Q(0,1) = 0 + 0.5 (-1 + 0.9 * 0 - 0) = -0.5
  q.observe(Experience{st(0.5), 1, -1.0, st(1.5), false});
  CHECK(q.value(st(0.5), 1) == Approx(-0.5).epsilon(1e-15));
  // Terminal: Q(1,0) = 0.5 * 2 = 1 (the next state's values are ignored)
  q.observe(Experience{st(1.5), 0, 2.0, st(1.5), true});
  CHECK(q.value(st(1.5), 0) == Approx(1.0).epsilon(1e-15));
  // Q(0,1) = -0.5 + 0.5 (-1 + 0.9 * max(1, 0) + 0.5) = -0.3
  q.observe(Experience{st(0.5), 1, -1.0, st(1.5), false});
  CHECK(q.value(st(0.5), 1) == Approx(-0.3).epsilon(1e-14));
  // Terminal from cell 0 with next = cell 1 (Q = 1 there): Q(0,0) = 0.5 * 5 = 2.5, not 2.95
  q.observe(Experience{st(0.5), 0, 5.0, st(1.5), true});
  CHECK(q.value(st(0.5), 0) == Approx(2.5).epsilon(1e-15));
  CHECK(q.value(st(1.5), 1) == 0.0);
  CHECK(q.stats().at("q_backups") == 4.0);
  // Values are per cell: any state in [0, 1) shares them.
  CHECK(q.value(st(0.01), 0) == q.value(st(0.99), 0));
  CHECK(q.best_action(st(0.5)) == 0);
}

TEST_CASE("QLearning: select_action breaks exact ties uniformly and never picks a lower value",
          "[planner][qlearning]") {
  QLearning q(two_cells(), 3, QLearningConfig{1.0, 0.0, 0.9, 0.0});
  q.observe(Experience{st(0.5), 0, 1.0, st(0.5), true});
  q.observe(Experience{st(0.5), 1, 1.0, st(0.5), true});
  Rng rng = make_rng(7);
  std::array<int, 3> counts{};
  constexpr int kDraws = 20000;
  for (int i = 0; i < kDraws; ++i) {
    ++counts[static_cast<std::size_t>(q.select_action(st(0.5), rng))];
  }
  CHECK(counts[2] == 0);
  // Binomial(20000, 0.5): sd ~ 71; allow 5 sd.
  CHECK(std::abs(counts[0] - kDraws / 2) < 355);
  CHECK(q.best_action(st(0.5)) == 0);  // greedy query: lowest index among ties
}

TEST_CASE("QLearning: epsilon 1 picks every action uniformly", "[planner][qlearning]") {
  QLearning q(two_cells(), 3, QLearningConfig{1.0, 1.0, 0.9, 0.0});
  q.observe(Experience{st(0.5), 0, 1.0, st(0.5), true});
  Rng rng = make_rng(3);
  std::array<int, 3> counts{};
  constexpr int kDraws = 30000;
  for (int i = 0; i < kDraws; ++i) {
    ++counts[static_cast<std::size_t>(q.select_action(st(0.5), rng))];
  }
  for (int c : counts) {
    CHECK(std::abs(c - kDraws / 3) < 410);  // sd ~ 82; 5 sd
  }
}

TEST_CASE("QLearning: epsilon 0.1 explores about a tenth of the time", "[planner][qlearning]") {
  QLearning q(two_cells(), 2);
  q.observe(Experience{st(0.5), 1, 1.0, st(0.5), true});  // action 1 is greedy
  Rng rng = make_rng(11);
  int non_greedy = 0;
  constexpr int kDraws = 40000;
  for (int i = 0; i < kDraws; ++i) {
    non_greedy += q.select_action(st(0.5), rng) == 0 ? 1 : 0;
  }
  // Expected 0.05 * 40000 = 2000, sd ~ 44.
  CHECK(std::abs(non_greedy - 2000) < 220);
}

TEST_CASE("QLearning: planning does nothing", "[planner][qlearning]") {
  QLearning q(two_cells(), 2);
  Rng rng = make_rng(1);
  q.set_model(std::make_shared<const NoModel>());
  q.plan_step(st(0.5), rng);
  const PlanReport rep = q.plan(st(0.5), Budget::iterations_only(100), rng);
  CHECK(rep.iterations == 0);
  CHECK(q.stats().at("q_backups") == 0.0);
}

TEST_CASE("QLearning: bad input names the value and the limit and leaves the table unchanged",
          "[planner][qlearning]") {
  QLearning q(two_cells(), 2);
  const State wrong = st(0.5, 0.5);
  CHECK_THROWS_TYPE_WITH(q.observe(Experience{wrong, 0, 1.0, st(0.5), false}),
                         std::invalid_argument, Catch::Matchers::Contains("expected 1"));
  CHECK_THROWS_TYPE_WITH(q.observe(Experience{st(std::nan("")), 0, 1.0, st(0.5), false}),
                         std::invalid_argument, Catch::Matchers::Contains("finite"));
  CHECK_THROWS_TYPE_WITH(
      q.observe(Experience{st(0.5), 2, 1.0, st(0.5), false}), std::out_of_range,
      Catch::Matchers::Contains("action 2") && Catch::Matchers::Contains("[0, 2)"));
  CHECK_THROWS_AS(q.observe(Experience{st(0.5), 0, std::nan(""), st(0.5), false}),
                  std::invalid_argument);
  CHECK_THROWS_AS(q.best_action(wrong), std::invalid_argument);
  CHECK(q.value(st(0.5), 0) == 0.0);
  CHECK(q.stats().at("q_backups") == 0.0);

  CHECK_THROWS_TYPE_WITH(
      QLearning(two_cells(), 2, QLearningConfig{0.3, 1.5, 0.99, 0.0}), std::invalid_argument,
      Catch::Matchers::Contains("epsilon is 1.5") && Catch::Matchers::Contains("[0, 1]"));
  CHECK_THROWS_AS(QLearning(two_cells(), 2, QLearningConfig{0.0, 0.1, 0.99, 0.0}),
                  std::invalid_argument);
  CHECK_THROWS_AS(QLearning(two_cells(), 2, QLearningConfig{0.3, 0.1, 1.01, 0.0}),
                  std::invalid_argument);
  CHECK_THROWS_TYPE_WITH(QLearning(two_cells(), 0), std::invalid_argument,
                         Catch::Matchers::Contains("num_actions is 0"));
  CHECK_THROWS_AS(QLearning(StateSpace({Axis{0, 1, 1 << 20}, Axis{0, 1, 1 << 20}}), 2),
                  std::invalid_argument);
}
