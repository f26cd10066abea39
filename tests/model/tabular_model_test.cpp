// SPDX-License-Identifier: MIT
#include <algorithm>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/concepts.hpp>
#include <rtmba/model/tabular_model.hpp>
#include <rtmba/util/random.hpp>

#include "support/support.hpp"

using rtmba::test::st;

namespace {

using rtmba::Experience;
using rtmba::State;
using rtmba::TabularModel;

// A 3-cell line [0, 3) (cells [0,1), [1,2), [2,3]) with 2 actions, rewards in [-1, 0].
TabularModel line_model(rtmba::TabularModelConfig cfg = {}) {
  return TabularModel(rtmba::StateSpace({rtmba::Axis{0.0, 3.0, 3}}), 2,
                      rtmba::RewardRange{-1.0, 0.0}, cfg);
}

}  // namespace

static_assert(rtmba::Model<TabularModel>);
static_assert(rtmba::ReportsChanges<TabularModel>);

TEST_CASE("TabularModel: counts and the known switch are exact on a tiny MDP", "[model][tabular]") {
  rtmba::TabularModelConfig cfg;
  cfg.known_threshold = 5;
  cfg.gamma = 0.9;
  TabularModel m = line_model(cfg);
  // Cell 0, action 0, one visit at a time: four non-terminal visits (next cell 1 three times,
  // cell 2 once) and one terminal visit.
  const std::vector<Experience> visits{
      {st(0.2), 0, -1.0, st(1.1), false}, {st(0.7), 0, -1.0, st(1.9), false},
      {st(0.5), 0, -0.5, st(2.5), false}, {st(0.1), 0, -1.0, st(1.5), false},
      {st(0.9), 0, 0.0, State(), true},
  };
  for (std::size_t i = 0; i < visits.size(); ++i) {
    const rtmba::Prediction before = m.predict(st(0.5), 0);
    CHECK_FALSE(before.known);
    CHECK(before.reward == Approx(0.0 / (1.0 - 0.9)));  // rmax = reward max = 0
    CHECK(before.termination == 1.0);
    CHECK(before.outcomes.empty());
    CHECK(m.update(std::span<const Experience>(&visits[i], 1)));
    CHECK(m.visits(st(0.3), 0) == static_cast<int>(i + 1));
    CHECK(m.version() == i + 1);
  }
  REQUIRE(m.known(st(0.5), 0));
  const rtmba::Prediction p = m.predict(st(0.5), 0);
  CHECK(p.known);
  CHECK(p.reward == Approx(-3.5 / 5.0));
  CHECK(p.termination == Approx(0.2));
  REQUIRE(p.outcomes.size() == 2);
  CHECK(p.outcomes[0].next[0] == 1.5);  // centre of cell 1
  CHECK(p.outcomes[0].probability == Approx(0.75));
  CHECK(p.outcomes[1].next[0] == 2.5);
  CHECK(p.outcomes[1].probability == Approx(0.25));
  // The other action and the other cells are untouched.
  CHECK(m.visits(st(0.5), 1) == 0);
  CHECK_FALSE(m.predict(st(1.5), 0).known);
  const rtmba::Stats st = m.stats();
  CHECK(st.at("model_experiences") == 5.0);
  CHECK(st.at("model_state_actions") == 1.0);
  CHECK(st.at("model_known") == 1.0);
  // The last update changed only cell 0, box [0, 1].
  REQUIRE_FALSE(m.last_changes().all);
  REQUIRE(m.last_changes().regions.size() == 1);
  CHECK(m.last_changes().regions[0].lo[0] == 0.0);
  CHECK(m.last_changes().regions[0].hi[0] == 1.0);
}

TEST_CASE("TabularModel: unknown pairs value rmax over one minus gamma under a VI backup",
          "[model][tabular]") {
  rtmba::TabularModelConfig cfg;
  cfg.rmax = 2.0;
  cfg.gamma = 0.95;
  cfg.known_threshold = 1;
  TabularModel m = line_model(cfg);
  CHECK(m.qmax() == Approx(40.0));
  // One visit makes (cell 1, action 0) known: reward -1, next cell 2, not terminal.
  const std::vector<Experience> visit{{st(1.5), 0, -1.0, st(2.5), false}};
  REQUIRE(m.update(visit));

  // Value iteration's backup Q(s, a) = R + gamma (1 - term) sum_s' P(s') V(s').
  const auto backup = [&](const rtmba::Prediction& p, const std::vector<double>& v) {
    double succ = 0.0;
    for (const rtmba::Transition& t : p.outcomes) {
      succ += t.probability * v[static_cast<std::size_t>(t.next[0])];  // cell of the centre
    }
    return p.reward + cfg.gamma * (1.0 - p.termination) * succ;
  };

  // An unknown pair predicts termination with probability 1 and reward qmax, so its backup is
  // qmax = rmax / (1 - gamma) whatever the successor values are (here nonzero everywhere).
  const rtmba::Prediction u = m.predict(st(2.5), 1);
  CHECK_FALSE(u.known);
  CHECK(u.termination == 1.0);
  CHECK(u.outcomes.empty());
  CHECK(u.reward == Approx(40.0));
  for (const std::vector<double>& v :
       {std::vector<double>{7.0, 7.0, 7.0}, std::vector<double>{-100.0, 3.0, 1e6}}) {
    CHECK(backup(u, v) == Approx(2.0 / (1.0 - 0.95)));
  }

  // One sweep from V = 0: every pair of cells 0 and 2 is unknown (Q = 40), so V(2) = 40 and
  // the known pair backs up the optimistic successor: Q(1, 0) = -1 + 0.95 * 40 = 37.
  const std::vector<double> zero{0.0, 0.0, 0.0};
  std::vector<double> v(3, 0.0);
  for (int c = 0; c < 3; ++c) {
    const State s = st(c + 0.5);
    v[static_cast<std::size_t>(c)] =
        std::max(backup(m.predict(s, 0), zero), backup(m.predict(s, 1), zero));
  }
  CHECK(v[0] == Approx(40.0));
  CHECK(v[2] == Approx(40.0));
  const rtmba::Prediction k = m.predict(st(1.5), 0);
  REQUIRE(k.known);
  CHECK(k.termination == 0.0);
  REQUIRE(k.outcomes.size() == 1);
  CHECK(k.outcomes[0].next[0] == 2.5);
  CHECK(backup(k, v) == Approx(-1.0 + 0.95 * 40.0));
  // The unknown pair's value stays qmax under the new successor values: the fixed point.
  CHECK(backup(u, v) == Approx(40.0));

  rtmba::Rng rng = rtmba::make_rng(1);
  const rtmba::Outcome o = m.sample(st(2.5), 1, rng);
  CHECK(o.terminal);
  CHECK(o.reward == Approx(40.0));
}

TEST_CASE("TabularModel: sample frequencies match predict", "[model][tabular]") {
  rtmba::TabularModelConfig cfg;
  cfg.known_threshold = 1;
  TabularModel m = line_model(cfg);
  std::vector<Experience> batch;
  for (int i = 0; i < 10; ++i) {
    // 5 to cell 2, 3 to cell 0, 2 terminal.
    if (i < 5) {
      batch.push_back({st(1.5), 1, -1.0, st(2.2), false});
    } else if (i < 8) {
      batch.push_back({st(1.5), 1, -1.0, st(0.2), false});
    } else {
      batch.push_back({st(1.5), 1, 0.0, st(1.5), true});
    }
  }
  m.update(batch);
  const rtmba::Prediction p = m.predict(st(1.2), 1);
  CHECK(p.termination == Approx(0.2));
  CHECK(p.reward == Approx(-0.8));
  REQUIRE(p.outcomes.size() == 2);
  CHECK(p.outcomes[0].next[0] == 0.5);
  CHECK(p.outcomes[0].probability == Approx(3.0 / 8.0));
  rtmba::Rng rng = rtmba::make_rng(2);
  const int n = 20000;
  int terminal = 0;
  int low = 0;
  for (int i = 0; i < n; ++i) {
    const rtmba::Outcome o = m.sample(st(1.2), 1, rng);
    terminal += o.terminal ? 1 : 0;
    low += (!o.terminal && o.next[0] == 0.5) ? 1 : 0;
    CHECK(o.reward == Approx(-0.8));
  }
  // Binomial standard deviations ~0.003; tolerance 0.015 (5 sd).
  CHECK(static_cast<double>(terminal) / n == Approx(0.2).margin(0.015));
  CHECK(static_cast<double>(low) / n == Approx(0.8 * 3.0 / 8.0).margin(0.015));
}

TEST_CASE("TabularModel: a batch with one bad experience is refused and changes nothing",
          "[model][tabular]") {
  TabularModel m = line_model();
  const std::vector<Experience> good{{st(0.5), 0, -1.0, st(1.5), false},
                                     {st(1.5), 1, -1.0, st(2.5), false}};
  m.update(good);
  std::vector<Experience> bad = good;
  bad.push_back({st(0.5), 2, -1.0, st(1.5), false});
  CHECK_THROWS_AS(m.update(bad), std::out_of_range);
  bad.back() = {st(std::numeric_limits<double>::quiet_NaN()), 0, -1.0, st(1.5), false};
  CHECK_THROWS_AS(m.update(bad), std::invalid_argument);
  bad.back() = {st(0.5), 0, -1.0, State::Zero(2), false};
  CHECK_THROWS_AS(m.update(bad), std::invalid_argument);
  CHECK(m.visits(st(0.5), 0) == 1);
  CHECK(m.visits(st(1.5), 1) == 1);
  CHECK(m.version() == 1);
  CHECK(m.stats().at("model_experiences") == 2.0);
  CHECK_THROWS_AS(m.predict(st(0.5), 2), std::out_of_range);
  CHECK_THROWS_AS(line_model(rtmba::TabularModelConfig{0, std::nullopt, 0.99}),
                  std::invalid_argument);
  CHECK_THROWS_AS(line_model(rtmba::TabularModelConfig{5, std::nullopt, 1.0}),
                  std::invalid_argument);
}

TEST_CASE("TabularModel: a table whose entry keys would overflow 64 bits is refused",
          "[model][tabular]") {
  // 2^40 cells (the StateSpace maximum) x 2^23 actions = 2^63 keys: one too many.
  const rtmba::StateSpace big({{0.0, 1.0, 1 << 20}, {0.0, 1.0, 1 << 20}});
  REQUIRE(big.size() == std::int64_t{1} << 40);
  const auto make = [&](int actions) {
    return TabularModel(big, actions, rtmba::RewardRange{-1.0, 0.0});
  };
  try {
    (void)make(1 << 23);
    FAIL("expected std::invalid_argument");
  } catch (const std::invalid_argument& e) {
    CHECK_THAT(e.what(), Catch::Contains("1099511627776 cells x 8388608 actions") &&
                             Catch::Contains("at most 1099511627775 cells"));
  }
  CHECK(make((1 << 23) - 1).stats().at("model_experiences") == 0.0);
}

TEST_CASE("TabularModel: copies are independent", "[model][tabular]") {
  TabularModel m = line_model();
  const Experience e{st(0.5), 0, -1.0, st(1.5), false};
  m.update(std::span<const Experience>(&e, 1));
  TabularModel copy = m;
  copy.update(std::span<const Experience>(&e, 1));
  CHECK(m.visits(st(0.5), 0) == 1);
  CHECK(copy.visits(st(0.5), 0) == 2);
}
