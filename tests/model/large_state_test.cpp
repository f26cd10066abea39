// SPDX-License-Identifier: MIT
// Every model over 20- and 64-feature states: the forest learns a toy task, TabularModel and
// ExperienceMemory count and replay such states, mis-sized inputs are refused, and each model
// reports its sizes.
#include <concepts>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/model/experience_memory.hpp>
#include <rtmba/model/no_model.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/model/tabular_model.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>

#include "support/support.hpp"

using namespace rtmba;

namespace {

constexpr int kActions = 2;
constexpr double kDelta = 0.05;  // action 1 moves feature 0 up by kDelta, action 0 down

// The toy task: features in [0, 1]; an action moves feature 0 by -kDelta or +kDelta, every other
// feature stays; the reward is +1 for action 1 and -1 for action 0; nothing terminates.
Experience toy_step(const State& s, Action a) {
  State next = s;
  next[0] += a == 1 ? kDelta : -kDelta;
  return Experience{s, a, a == 1 ? 1.0 : -1.0, next, false};
}

State random_state(int features, Rng& rng) {
  State s(features);
  for (double& x : s) {
    x = uniform(rng, 0.0, 1.0);
  }
  return s;
}

std::vector<Experience> toy_batch(int features, int n, std::uint64_t seed) {
  Rng rng = make_rng(seed);
  std::vector<Experience> out;
  out.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const State s = random_state(features, rng);
    out.push_back(toy_step(s, static_cast<Action>(uniform_index(rng, kActions))));
  }
  return out;
}

FeatureBounds unit_bounds(int features) {
  return FeatureBounds{State::Zero(features), State::Constant(features, 1.0)};
}

template <class M>
constexpr bool kHasSizes = requires(const M& m) {
  { m.num_features() } -> std::same_as<int>;
  { m.num_actions() } -> std::same_as<int>;
};

}  // namespace

TEST_CASE("models: every model but NoModel reports its sizes", "[model][large]") {
  STATIC_REQUIRE(kHasSizes<RandomForest>);
  STATIC_REQUIRE(kHasSizes<TabularModel>);
  STATIC_REQUIRE(kHasSizes<ExperienceMemory>);
  STATIC_REQUIRE_FALSE(kHasSizes<NoModel>);
  const RandomForest forest(20, 3, unit_bounds(20), RewardRange{-1.0, 1.0});
  CHECK(forest.num_features() == 20);
  CHECK(forest.num_actions() == 3);
  const TabularModel tab(StateSpace::uniform(unit_bounds(64), 1), 4, RewardRange{-1.0, 1.0});
  CHECK(tab.num_features() == 64);
  CHECK(tab.num_actions() == 4);
  const ExperienceMemory mem(64, 5);
  CHECK(mem.num_features() == 64);
  CHECK(mem.num_actions() == 5);
}

TEST_CASE("RandomForest: learns a toy task over 20 and 64 features", "[model][large][forest]") {
  for (const int nf : {20, 64}) {
    CAPTURE(nf);
    RandomForestConfig cfg;
    cfg.seed = 7;
    RandomForest m(nf, kActions, unit_bounds(nf), RewardRange{-1.0, 1.0}, cfg);
    REQUIRE(m.update(toy_batch(nf, 200, 1)));
    CHECK(m.size() == 200);
    Rng rng = make_rng(3);
    Rng probe_rng = make_rng(2);
    for (int k = 0; k < 20; ++k) {
      const State s = random_state(nf, probe_rng);
      for (Action a = 0; a < kActions; ++a) {
        const Experience want = toy_step(s, a);
        const Prediction p = m.predict(s, a);
        REQUIRE(p.known);
        REQUIRE(p.outcomes.size() == 1);  // every tree agrees on every feature's change
        const State& next = p.outcomes[0].next;
        REQUIRE(next.size() == nf);
        CHECK(next[0] == Approx(want.next[0]).margin(1e-9));
        for (int f = 1; f < nf; ++f) {
          REQUIRE(next[f] == s[f]);  // a change of exactly 0 is learned exactly
        }
        CHECK(p.reward == Approx(want.reward));
        CHECK(p.termination == 0.0);
        CHECK(p.confidence == Approx(1.0));
        const Outcome o = m.sample(s, a, rng);
        REQUIRE(o.next.size() == nf);
        CHECK(o.next[0] == Approx(want.next[0]).margin(1e-9));
        CHECK(o.next[nf - 1] == s[nf - 1]);
        CHECK(o.reward == Approx(want.reward));
        CHECK_FALSE(o.terminal);
      }
    }
  }
}

TEST_CASE("RandomForest: mis-sized states and bounds are refused over 64 features",
          "[model][large][forest]") {
  RandomForest m(64, kActions, unit_bounds(64), RewardRange{-1.0, 1.0});
  m.update(toy_batch(64, 20, 4));
  Rng rng = make_rng(1);
  for (const int bad : {0, 1, 63, 65, 1024}) {
    CAPTURE(bad);
    CHECK_THROWS_TYPE_WITH(
        m.predict(State(bad), 0), std::invalid_argument,
        Catch::Contains("state has " + std::to_string(bad) + " features, expected 64"));
    CHECK_THROWS_AS(m.sample(State(bad), 0, rng), std::invalid_argument);
    std::vector<Experience> batch = toy_batch(64, 3, 5);
    batch[2].next = State(bad);
    CHECK_THROWS_TYPE_WITH(m.update(batch), std::invalid_argument,
                           Catch::Contains("RandomForest::update: state has " +
                                           std::to_string(bad) + " features, expected 64"));
  }
  CHECK(m.size() == 20);  // nothing learned from the refused batches
  CHECK(m.version() == 1);
  CHECK_THROWS_TYPE_WITH(RandomForest(64, 2, unit_bounds(63), RewardRange{-1.0, 1.0}),
                         std::invalid_argument,
                         Catch::Contains("bounds have 63/63 features, expected 64"));
  CHECK_THROWS_TYPE_WITH(RandomForest(kMaxFeatures + 1, 2, unit_bounds(2), RewardRange{-1.0, 1.0}),
                         std::invalid_argument,
                         Catch::Contains("num_features is 1025, expected 1 to 1024"));
  CHECK_NOTHROW(RandomForest(kMaxFeatures, 2, unit_bounds(kMaxFeatures), RewardRange{0.0, 1.0}));
}

TEST_CASE("TabularModel: counts 20- and 64-feature states", "[model][large][tabular]") {
  // 20 features of 2 bins (2^20 cells); 64 features, the first 4 with 8 bins, the rest with 1.
  std::vector<Axis> axes64(64, Axis{0.0, 1.0, 1});
  for (int f = 0; f < 4; ++f) {
    axes64[static_cast<std::size_t>(f)].bins = 8;
  }
  for (StateSpace space : {StateSpace::uniform(unit_bounds(20), 2), StateSpace(axes64)}) {
    const int nf = space.num_features();
    CAPTURE(nf);
    TabularModel m(space, kActions, RewardRange{-1.0, 1.0}, TabularModelConfig{2, {}, 0.9});
    // State 0.3 everywhere: feature 0 moves to 0.35 (same 2-bin cell, same 8-bin cell).
    const State s = State::Constant(nf, 0.3);
    const Experience e = toy_step(s, 1);
    CHECK_FALSE(m.known(s, 1));
    m.update(std::span(&e, 1));
    m.update(std::span(&e, 1));
    CHECK(m.visits(s, 1) == 2);
    REQUIRE(m.known(s, 1));
    CHECK_FALSE(m.known(s, 0));
    const Prediction p = m.predict(s, 1);
    REQUIRE(p.outcomes.size() == 1);
    CHECK(p.outcomes[0].next == space.center(space.index(e.next)));
    CHECK(p.outcomes[0].probability == 1.0);
    CHECK(p.reward == 1.0);
    Rng rng = make_rng(1);
    CHECK(m.sample(s, 1, rng).next.size() == nf);
    CHECK_THROWS_TYPE_WITH(
        m.predict(State(nf - 1), 0), std::invalid_argument,
        Catch::Contains(std::to_string(nf - 1) + " features, expected " + std::to_string(nf)));
    Experience bad = e;
    bad.state = State(nf + 1);
    CHECK_THROWS_TYPE_WITH(m.update(std::span(&bad, 1)), std::invalid_argument,
                           Catch::Contains("TabularModel::update"));
    CHECK(m.visits(s, 1) == 2);
  }
}

TEST_CASE("ExperienceMemory: stores and replays 20- and 64-feature states",
          "[model][large][memory]") {
  for (const int nf : {20, 64}) {
    CAPTURE(nf);
    ExperienceMemory m(nf, kActions);
    const auto batch = toy_batch(nf, 300, 6);  // more than one chunk
    REQUIRE(m.update(batch));
    REQUIRE(m.size() == 300);
    CHECK(m[299].state == batch[299].state);
    CHECK(m[0].next == batch[0].next);
    const ExperienceMemory copy = m;
    CHECK(copy[150].next == batch[150].next);
    const Prediction p = m.predict(batch[7].state, batch[7].action);
    REQUIRE(p.known);
    REQUIRE(p.outcomes.size() == 1);
    CHECK(p.outcomes[0].next == batch[7].next);
    Rng rng = make_rng(2);
    CHECK(m.sample(batch[7].state, batch[7].action, rng).next == batch[7].next);
    std::vector<Experience> bad = toy_batch(nf, 2, 7);
    bad[1].state = State(nf - 1);
    CHECK_THROWS_TYPE_WITH(
        m.update(bad), std::invalid_argument,
        Catch::Contains("ExperienceMemory::update: state has " + std::to_string(nf - 1) +
                        " features, expected " + std::to_string(nf)));
    CHECK(m.size() == 300);
    CHECK_THROWS_TYPE_WITH(m.predict(State(nf + 1), 0), std::invalid_argument,
                           Catch::Contains("ExperienceMemory::predict: state has"));
    CHECK_THROWS_TYPE_WITH(m.sample(State(nf + 1), 0, rng), std::invalid_argument,
                           Catch::Contains("ExperienceMemory::sample: state has"));
    CHECK_THROWS_AS(m.predict(batch[7].state, kActions), std::out_of_range);
  }
  CHECK_THROWS_TYPE_WITH(ExperienceMemory(kMaxFeatures + 1, 2), std::invalid_argument,
                         Catch::Contains("num_features is 1025"));
}
