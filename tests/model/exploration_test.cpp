// SPDX-License-Identifier: MIT
// The exploration rewards (--explore unknown and variancenovelty) and the forest's ways of
// combining its trees (--combo), on cases small enough to work out by hand.
#include <cmath>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/concepts.hpp>
#include <rtmba/model/exploration.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/random.hpp>

#include "support/support.hpp"

using rtmba::test::st;

namespace {

using rtmba::Experience;
using rtmba::Exploration;
using rtmba::ExplorationBonus;
using rtmba::ExplorationConfig;
using rtmba::ForestCombo;
using rtmba::RandomForest;
using rtmba::RandomForestConfig;

static_assert(rtmba::Model<Exploration<RandomForest>>);
static_assert(rtmba::ReportsChanges<Exploration<RandomForest>>);

// One feature in [0, 1], one action, rewards in [0, 1]: the reward forest is learner 1.
constexpr int kReward = 1;

RandomForest one_state_forest(ForestCombo combo, double instance_probability, std::uint64_t seed) {
  RandomForestConfig c;
  c.num_trees = 2;
  c.instance_probability = instance_probability;  // 0: each experience goes to one tree
  c.combo = combo;
  c.seed = seed;
  return RandomForest(1, 1, rtmba::FeatureBounds{st(0.0), st(1.0)}, rtmba::RewardRange{0.0, 1.0},
                      c);
}

// A step at the one state 0.5 with reward r that stays there.
Experience step(double r) {
  return Experience{st(0.5), 0, r, st(0.5), false};
}

// The mean reward tree t of the reward forest predicts at 0.5 (-1 if it is empty).
double tree_reward(const RandomForest& m, int t) {
  const auto* leaf = m.tree(kReward, t).leaf(st(0.5), 0);
  if (leaf == nullptr) {
    return -1.0;
  }
  double sum = 0.0;
  for (const auto& vc : leaf->hist) {
    sum += vc.value * vc.count;
  }
  return sum / leaf->count;
}

// Learns rewards 0 then 1, one update each, on a forest whose two reward trees got one each
// (seed 1 sends them to different trees; the test checks that it does).
RandomForest disagreeing(ForestCombo combo) {
  RandomForest m = one_state_forest(combo, 0.0, 1);
  const std::vector<Experience> a{step(0.0)};
  const std::vector<Experience> b{step(1.0)};
  m.update(a);
  m.update(b);
  return m;
}

}  // namespace

TEST_CASE("Exploration: the variance bonus of two disagreeing trees", "[model][explore]") {
  const RandomForest m = disagreeing(ForestCombo::kAverage);
  // One reward tree says 0, the other 1.
  REQUIRE(((tree_reward(m, 0) == 0.0 && tree_reward(m, 1) == 1.0) ||
           (tree_reward(m, 0) == 1.0 && tree_reward(m, 1) == 0.0)));
  // Reward forest: KL(p0 || p1) = 1 ln(1 / 0.01) = ln 100 both ways, so agreement 1 - 1 = 0;
  // the feature forest (every change 0) and the termination forest (every target 0) agree: 1.
  // The confidence is the mean over the 3 forests, 2 / 3.
  CHECK(m.confidence(st(0.5), 0) == Approx(2.0 / 3.0));
  CHECK(m.predict(st(0.5), 0).confidence == Approx(2.0 / 3.0));
  const Exploration<RandomForest> e(
      m, ExplorationConfig{ExplorationBonus::kVarianceNovelty, 3.0, 0.0, 0.0},
      rtmba::FeatureBounds{st(0.0), st(1.0)}, 1);
  // v (1 - 2/3) = 1 on top of the averaged reward 0.5.
  CHECK(e.bonus(st(0.5), 0) == Approx(1.0));
  CHECK(e.predict(st(0.5), 0).reward == Approx(1.5));
  rtmba::Rng rng = rtmba::make_rng(1);
  for (int i = 0; i < 20; ++i) {
    const double r = e.sample(st(0.5), 0, rng).reward;
    CHECK((r == Approx(1.0) || r == Approx(2.0)));  // 0 or 1, plus 1
  }
}

TEST_CASE("Exploration: the novelty bonus of a novel state-action", "[model][explore]") {
  // Two features with ranges 10 and 1, two actions.
  const rtmba::FeatureBounds bounds{st(0.0, 0.0), st(10.0, 1.0)};
  RandomForest inner(2, 2, bounds, rtmba::RewardRange{-1.0, 0.0});
  Exploration<RandomForest> e(
      inner, ExplorationConfig{ExplorationBonus::kVarianceNovelty, 0.0, 2.0, 0.0}, bounds, 2);
  // Before any experience every state-action is as novel as can be: the number of features.
  CHECK(e.novelty(st(1.0, 0.5), 0) == 2.0);
  const std::vector<Experience> batch{{st(1.0, 0.5), 0, -1.0, st(1.5, 0.5), false},
                                      {st(1.0, 0.5), 0, -1.0, st(1.5, 0.5), false}};
  CHECK(e.update(batch));
  CHECK(e.visited() == 1);  // the same state-action twice counts once
  CHECK(e.novelty(st(1.0, 0.5), 0) == 0.0);
  // |3 - 1| / 10 + |0.75 - 0.5| / 1 = 0.2 + 0.25.
  CHECK(e.novelty(st(3.0, 0.75), 0) == Approx(0.45));
  CHECK(e.bonus(st(3.0, 0.75), 0) == Approx(0.9));  // n = 2
  CHECK(e.predict(st(3.0, 0.75), 0).reward ==
        Approx(e.inner().predict(st(3.0, 0.75), 0).reward + 0.9));
  // Action 1 was never taken.
  CHECK(e.novelty(st(1.0, 0.5), 1) == 2.0);
  CHECK(e.bonus(st(1.0, 0.5), 1) == Approx(4.0));
  // Learning a known state-action again changes only what the forest changes.
  const std::uint64_t v = e.version();
  const std::uint64_t inner_v = e.inner().version();
  const std::vector<Experience> again{{st(1.0, 0.5), 0, -1.0, st(1.5, 0.5), false}};
  e.update(again);
  CHECK(e.visited() == 1);
  CHECK(e.version() - v == e.inner().version() - inner_v);

  // The visited set round-trips through a checkpoint.
  rtmba::BinaryWriter w;
  e.save(w);
  Exploration<RandomForest> loaded(
      RandomForest(2, 2, bounds, rtmba::RewardRange{-1.0, 0.0}),
      ExplorationConfig{ExplorationBonus::kVarianceNovelty, 0.0, 2.0, 0.0}, bounds, 2);
  rtmba::BinaryReader r(w.data(), "test");
  loaded.load(r);
  CHECK(loaded.visited() == 1);
  CHECK(loaded.novelty(st(3.0, 0.75), 0) == Approx(0.45));
  CHECK(loaded.predict(st(3.0, 0.75), 0).reward == e.predict(st(3.0, 0.75), 0).reward);
  // Another weight is another model.
  Exploration<RandomForest> other(
      RandomForest(2, 2, bounds, rtmba::RewardRange{-1.0, 0.0}),
      ExplorationConfig{ExplorationBonus::kVarianceNovelty, 0.0, 3.0, 0.0}, bounds, 2);
  rtmba::BinaryReader r2(w.data(), "test");
  CHECK_THROWS_AS(other.load(r2), rtmba::CheckpointError);
}

TEST_CASE("Exploration: the unknown bonus makes an unknown state-action a terminal step worth qmax",
          "[model][explore]") {
  const rtmba::FeatureBounds bounds{st(0.0), st(1.0)};
  // qmax of rewards up to 1 and gamma 0.9: 1 / (1 - 0.9) = 10.
  Exploration<RandomForest> e(one_state_forest(ForestCombo::kAverage, 1.0, 1),
                              ExplorationConfig{ExplorationBonus::kUnknown, 0.0, 0.0, 10.0}, bounds,
                              1);
  rtmba::Rng rng = rtmba::make_rng(2);
  const rtmba::Prediction p = e.predict(st(0.5), 0);
  CHECK_FALSE(p.known);
  CHECK(p.reward == 10.0);
  CHECK(p.termination == 1.0);
  const rtmba::Outcome o = e.sample(st(0.5), 0, rng);
  CHECK(o.reward == 10.0);
  CHECK(o.terminal);
  // Once every forest has data the forest knows every state-action: its own predictions.
  const std::vector<Experience> batch{step(0.25)};
  e.update(batch);
  const rtmba::Prediction q = e.predict(st(0.9), 0);
  CHECK(q.known);
  CHECK(q.reward == Approx(0.25));
  CHECK(q.termination == 0.0);
  CHECK_FALSE(e.sample(st(0.9), 0, rng).terminal);
}

TEST_CASE("Exploration: exploration weights out of range are refused with the limit",
          "[model][explore]") {
  const rtmba::FeatureBounds bounds{st(0.0), st(1.0)};
  CHECK_THROWS_WITH(
      Exploration<RandomForest>(
          one_state_forest(ForestCombo::kAverage, 1.0, 1),
          ExplorationConfig{ExplorationBonus::kVarianceNovelty, -1.0, 0.0, 0.0}, bounds, 1),
      Catch::Contains("variance_bonus") && Catch::Contains("-1"));
}

TEST_CASE("RandomForest: --combo average, best and separate on two trees", "[model][explore]") {
  SECTION("average: the mean of the two trees' distributions") {
    const RandomForest m = disagreeing(ForestCombo::kAverage);
    CHECK(m.predict(st(0.5), 0).reward == Approx(0.5));
  }
  SECTION("best: the tree that predicted the outcomes best") {
    // Rewards 0, 0, 1, one per update, each to one tree: with seed 2 the zeros go to tree 0 and
    // the one to tree 1 (checked). Before each update a tree scores 1 if it gave the outcome
    // more than half its mass: experience 1 finds both trees empty (0, 0); experience 2 (0):
    // tree 0 says 0, right, tree 1 is empty (1/2, 0); experience 3 (1): tree 0 says 0, wrong,
    // tree 1 still empty (1/3, 0).
    RandomForest m = one_state_forest(ForestCombo::kBest, 0.0, 2);
    m.update(std::vector<Experience>{step(0.0)});
    CHECK(m.tree_accuracy(kReward, 0) == 0.0);
    CHECK(m.tree_accuracy(kReward, 1) == 0.0);
    m.update(std::vector<Experience>{step(0.0)});
    REQUIRE(tree_reward(m, 0) == 0.0);
    REQUIRE(tree_reward(m, 1) == -1.0);
    CHECK(m.tree_accuracy(kReward, 0) == Approx(0.5));
    CHECK(m.tree_accuracy(kReward, 1) == 0.0);
    m.update(std::vector<Experience>{step(1.0)});
    REQUIRE(tree_reward(m, 1) == 1.0);
    CHECK(m.tree_accuracy(kReward, 0) == Approx(1.0 / 3.0));
    CHECK(m.tree_accuracy(kReward, 1) == 0.0);
    // Tree 0 predicts alone (the average would say 0.5), but the agreement is still both trees'.
    CHECK(m.predict(st(0.5), 0).reward == 0.0);
    rtmba::Rng rng = rtmba::make_rng(4);
    for (int i = 0; i < 20; ++i) {
      CHECK(m.sample(st(0.5), 0, rng).reward == 0.0);
    }
    CHECK(m.confidence(st(0.5), 0) == Approx(2.0 / 3.0));
    // The accuracies are in the checkpoint.
    rtmba::BinaryWriter w;
    m.save(w);
    RandomForest loaded = one_state_forest(ForestCombo::kBest, 0.0, 2);
    rtmba::BinaryReader r(w.data(), "test");
    loaded.load(r);
    CHECK(loaded.tree_accuracy(kReward, 0) == m.tree_accuracy(kReward, 0));
    CHECK(loaded.predict(st(0.5), 0).reward == 0.0);
  }
  SECTION("separate: one tree of every experience predicts, the bagged ones measure") {
    RandomForest m = one_state_forest(ForestCombo::kSeparate, 0.0, 3);
    const std::vector<Experience> batch{step(0.0), step(0.0), step(0.0), step(1.0)};
    m.update(batch);
    // The plan tree holds all four rewards: 0 with 3/4, 1 with 1/4.
    CHECK(m.predict(st(0.5), 0).reward == Approx(0.25));
    rtmba::Rng rng = rtmba::make_rng(5);
    int ones = 0;
    for (int i = 0; i < 400; ++i) {
      ones += m.sample(st(0.5), 0, rng).reward == 1.0 ? 1 : 0;
    }
    CHECK(ones > 60);  // 100 expected
    CHECK(ones < 140);
    // The confidence is the bagged trees' agreement, as under the average.
    RandomForest avg = one_state_forest(ForestCombo::kAverage, 0.0, 3);
    avg.update(batch);
    CHECK(m.confidence(st(0.5), 0) == avg.confidence(st(0.5), 0));
    // Checkpoints carry the plan trees.
    rtmba::BinaryWriter w;
    m.save(w);
    RandomForest loaded = one_state_forest(ForestCombo::kSeparate, 0.0, 3);
    rtmba::BinaryReader r(w.data(), "test");
    loaded.load(r);
    CHECK(loaded.predict(st(0.5), 0).reward == Approx(0.25));
    RandomForest average = one_state_forest(ForestCombo::kAverage, 0.0, 3);
    rtmba::BinaryReader r2(w.data(), "test");
    CHECK_THROWS_AS(average.load(r2), rtmba::CheckpointError);
  }
}
