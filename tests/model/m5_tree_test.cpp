// SPDX-License-Identifier: MIT
#include <cmath>
#include <limits>
#include <span>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/mountain_car.hpp>
#include <rtmba/model/m5_forest.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/random.hpp>

#include "support/support.hpp"
#include "support/transitions.hpp"

using rtmba::test::mountain_car_transitions;
using rtmba::test::st;

namespace {

using rtmba::Experience;
using rtmba::M5Forest;
using rtmba::M5ForestConfig;
using rtmba::State;

constexpr int kReward = 1;  // the reward forest of a one-feature task

// A one-feature task on [0, 3] whose reward is `reward(x, a)`; the feature never changes.
template <class F>
std::vector<Experience> reward_data(const std::vector<double>& xs, int actions, F reward) {
  std::vector<Experience> out;
  for (double x : xs) {
    for (int a = 0; a < actions; ++a) {
      out.push_back(Experience{st(x), a, reward(x, a), st(x), false});
    }
  }
  return out;
}

M5Forest one_tree(int actions, double smoothing = 0.0) {
  M5ForestConfig cfg;
  cfg.num_trees = 1;
  cfg.smoothing = smoothing;
  return {1, actions, rtmba::FeatureBounds{st(0.0), st(3.0)}, rtmba::RewardRange{-20.0, 20.0}, cfg};
}

bool same_predictions(const M5Forest& a, const M5Forest& b, const std::vector<Experience>& probes) {
  for (const Experience& e : probes) {
    const auto pa = a.predict(e.state, e.action);
    const auto pb = b.predict(e.state, e.action);
    if (pa.reward != pb.reward || pa.termination != pb.termination ||
        pa.confidence != pb.confidence || pa.outcomes.size() != pb.outcomes.size()) {
      return false;
    }
    for (std::size_t i = 0; i < pa.outcomes.size(); ++i) {
      if (pa.outcomes[i].next != pb.outcomes[i].next ||
          pa.outcomes[i].probability != pb.outcomes[i].probability) {
        return false;
      }
    }
  }
  return true;
}

M5Forest mountain_car_m5(M5ForestConfig cfg = {}) {
  rtmba::MountainCar env;
  return {2, 3, env.bounds(), env.reward_range(), cfg};
}

}  // namespace

TEST_CASE("M5Forest: a leaf's least-squares fit reproduces an exact plane", "[model][m5]") {
  // reward = 2 x - 1 + 0.5 [a == 1] on x = 0, 0.5, ..., 3 and both actions: one linear leaf.
  M5Forest m = one_tree(2);
  const auto plane = [](double x, int a) { return 2.0 * x - 1.0 + (a == 1 ? 0.5 : 0.0); };
  m.update(reward_data({0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0}, 2, plane));
  const rtmba::M5Tree& t = m.tree(kReward, 0);
  CHECK(t.num_leaves() == 1);
  CHECK(t.num_linear_leaves() == 1);
  CHECK(t.root()->coef[0] == Approx(2.0).margin(1e-12));
  // The two action indicators sum to 1, collinear with the intercept: the minimum-norm
  // coefficients are -0.25 and 0.25 (their 0.5 step), the intercept -1 + 0.25.
  CHECK(t.root()->coef[1] == Approx(-0.25).margin(1e-12));
  CHECK(t.root()->coef[2] == Approx(0.25).margin(1e-12));
  CHECK(t.root()->constant == Approx(-0.75).margin(1e-12));
  for (double x : {0.25, 1.75, 2.9}) {
    CHECK(m.predict(st(x), 0).reward == Approx(plane(x, 0)).margin(1e-9));
    CHECK(m.predict(st(x), 1).reward == Approx(plane(x, 1)).margin(1e-9));
  }
}

TEST_CASE("M5Forest: a V-shaped target is fitted by one plane on each arm", "[model][m5]") {
  // The car's reward shape: -10 |x - 1.5| on x = 0, 0.1, ..., 3. Cutting a symmetric V at its
  // vertex reduces no standard deviation (both halves hold the same values), so SDR cuts the
  // tails first: the root cuts at x <= 0.5 (6 points of the rising arm); the subtrees are pruned
  // into planes y = 10 x - 15 and y = 15 - 10 x wherever a plane fits exactly, and the few points
  // around the vertex (fewer than 3 per node, or a kink inside) stay in constant leaves.
  std::vector<double> xs;
  for (int i = 0; i <= 30; ++i) {
    xs.push_back(0.1 * i);
  }
  M5Forest m = one_tree(1);
  const auto v = [](double x, int /*a*/) { return -10.0 * std::abs(x - 1.5); };
  m.update(reward_data(xs, 1, v));
  const rtmba::M5Tree& t = m.tree(kReward, 0);
  REQUIRE(t.root() != nullptr);
  REQUIRE_FALSE(t.root()->is_leaf());
  CHECK(t.root()->feature == 0);
  CHECK(t.root()->threshold == Approx(0.5));
  const rtmba::M5Tree::Node& rising = *t.root()->left;
  REQUIRE(rising.is_leaf());
  CHECK(rising.coef[0] == Approx(10.0).margin(1e-9));
  CHECK(rising.constant == Approx(-15.0).margin(1e-9));
  CHECK(t.num_linear_leaves() == 4);
  // Exact on both arms away from the vertex (in linear leaves), at points never seen.
  for (double x : {0.05, 0.73, 2.48, 2.95}) {
    CHECK(m.predict(st(x), 0).reward == Approx(v(x, 0)).margin(1e-9));
  }
}

TEST_CASE("M5Forest: smoothing blends a leaf with its parent's linear model", "[model][m5]") {
  // y = 0 at x = 0, 1 and 10 at x = 2, 3, three times each: the split x <= 1 leaves two
  // constant leaves of 6 instances; the root's least-squares line is y = 4 x - 1 (mean absolute
  // error 2, so pruning keeps the exact subtree). With k = 15 a leaf of 6 predicts
  // (6 leaf + 15 line) / 21.
  std::vector<double> xs;
  for (int r = 0; r < 3; ++r) {
    xs.insert(xs.end(), {0.0, 1.0, 2.0, 3.0});
  }
  const auto step = [](double x, int /*a*/) { return x > 1.5 ? 10.0 : 0.0; };
  M5Forest plain = one_tree(1);
  M5Forest smooth = one_tree(1, 15.0);
  plain.update(reward_data(xs, 1, step));
  smooth.update(reward_data(xs, 1, step));
  const rtmba::M5Tree& t = smooth.tree(kReward, 0);
  REQUIRE_FALSE(t.root()->is_leaf());
  CHECK(t.root()->has_model);
  CHECK(t.root()->coef[0] == Approx(4.0).margin(1e-12));
  CHECK(t.root()->constant == Approx(-1.0).margin(1e-12));
  CHECK(plain.predict(st(0.5), 0).reward == Approx(0.0).margin(1e-12));
  CHECK(plain.predict(st(3.0), 0).reward == Approx(10.0).margin(1e-12));
  CHECK(smooth.predict(st(0.5), 0).reward == Approx(15.0 * 1.0 / 21.0).margin(1e-12));
  CHECK(smooth.predict(st(3.0), 0).reward == Approx((6.0 * 10.0 + 15.0 * 11.0) / 21.0));
  rtmba::Rng rng = rtmba::make_rng(1);
  CHECK(smooth.sample(st(3.0), 0, rng).reward == Approx((6.0 * 10.0 + 15.0 * 11.0) / 21.0));
}

TEST_CASE("M5Forest: save and load give the same model, which then learns the same",
          "[model][m5]") {
  const auto data = mountain_car_transitions(400, 11);
  const auto more = mountain_car_transitions(100, 12);
  const auto probes = mountain_car_transitions(100, 13);
  M5Forest a = mountain_car_m5();
  for (std::size_t i = 0; i < data.size(); i += 100) {
    a.update(std::span<const Experience>(data).subspan(i, 100));
  }
  rtmba::BinaryWriter w;
  a.save(w);
  M5Forest b = mountain_car_m5();
  rtmba::BinaryReader r(w.data());
  b.load(r);
  r.expect_end("M5Forest");
  CHECK(same_predictions(a, b, probes));
  CHECK(a.stats() == b.stats());
  a.update(more);
  b.update(more);
  CHECK(same_predictions(a, b, probes));
  CHECK(a.stats() == b.stats());

  M5ForestConfig other;
  other.num_trees = 3;
  M5Forest c = mountain_car_m5(other);
  rtmba::BinaryReader r2(w.data());
  CHECK_THROWS_AS(c.load(r2), rtmba::CheckpointError);
  CHECK(c.size() == 0);
}

TEST_CASE("M5Forest: the same seed and data give the same forest, another seed another",
          "[model][m5]") {
  const auto data = mountain_car_transitions(300, 21);
  const auto probes = mountain_car_transitions(100, 22);
  M5Forest a = mountain_car_m5();
  M5Forest b = mountain_car_m5();
  a.update(data);
  b.update(data);
  CHECK(same_predictions(a, b, probes));
  rtmba::Rng ra = rtmba::make_rng(4);
  rtmba::Rng rb = rtmba::make_rng(4);
  for (const Experience& e : probes) {
    const auto oa = a.sample(e.state, e.action, ra);
    const auto ob = b.sample(e.state, e.action, rb);
    CHECK((oa.next == ob.next && oa.reward == ob.reward && oa.terminal == ob.terminal));
  }
  M5ForestConfig other;
  other.seed = 2;
  M5Forest c = mountain_car_m5(other);
  c.update(data);
  CHECK_FALSE(same_predictions(a, c, probes));
}

TEST_CASE("M5Forest: bad settings are refused naming the value and the limit", "[model][m5]") {
  M5ForestConfig cfg;
  cfg.smoothing = -1.0;
  CHECK_THROWS_WITH(mountain_car_m5(cfg), Catch::Contains("smoothing"));
  cfg = {};
  cfg.num_trees = 0;
  CHECK_THROWS_WITH(mountain_car_m5(cfg), Catch::Contains("num_trees"));
}

TEST_CASE("M5Forest: a linear leaf queried far outside the bounds predicts finite values",
          "[model][m5]") {
  M5Forest m = one_tree(1);
  m.update(reward_data({0.0, 1.0, 2.0, 3.0}, 1, [](double x, int /*a*/) { return 5.0 * x; }));
  REQUIRE(m.tree(kReward, 0).num_linear_leaves() == 1);
  // Queries are clamped into [0 - 3, 3 + 3] as the experiences are: 5 * 6 = 30.
  CHECK(m.predict(st(std::numeric_limits<double>::max()), 0).reward == Approx(30.0));
  rtmba::Rng rng = rtmba::make_rng(2);
  CHECK(m.sample(st(-std::numeric_limits<double>::max()), 0, rng).reward ==
        Approx(-15.0).margin(1e-9));
}
