// SPDX-License-Identifier: MIT
// Bounded models (docs/models.md): extreme finite inputs are clamped into the declared bounds so
// no prediction becomes non-finite, and a max_experiences cap forgets the oldest experiences,
// keeping each model consistent and deterministic.
#include <cfloat>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/mountain_car.hpp>
#include <rtmba/model/experience_memory.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/model/tabular_model.hpp>
#include <rtmba/util/random.hpp>

#include "support/support.hpp"

using rtmba::Experience;
using rtmba::ExperienceMemory;
using rtmba::Prediction;
using rtmba::RandomForest;
using rtmba::RandomForestConfig;
using rtmba::State;
using rtmba::TabularModel;
using rtmba::TabularModelConfig;
using rtmba::test::st;

namespace {

// Every extreme finite double: the largest, the smallest normal and subnormal, both signs.
const std::vector<double> kExtremes{DBL_MAX, -DBL_MAX,     1e308,        -1e308,
                                    DBL_MIN, -DBL_MIN,     DBL_TRUE_MIN, -DBL_TRUE_MIN,
                                    0.0,     5e-324 * 3.0, 1e-310,       -1e-310};

RandomForest forest(RandomForestConfig cfg = {}) {
  const rtmba::MountainCar env;
  return RandomForest(2, 3, env.bounds(), env.reward_range(), cfg);
}

bool finite(const Prediction& p) {
  if (!std::isfinite(p.reward) || !std::isfinite(p.termination) || !std::isfinite(p.confidence)) {
    return false;
  }
  for (const rtmba::Transition& t : p.outcomes) {
    if (!std::isfinite(t.probability)) {
      return false;
    }
    for (State::Index i = 0; i < t.next.size(); ++i) {
      if (!std::isfinite(t.next[i])) {
        return false;
      }
    }
  }
  return true;
}

// Experiences with an extreme value in each feature of the state, of the next state, and in
// the reward, one at a time, with every action.
std::vector<Experience> extreme_experiences() {
  std::vector<Experience> out;
  for (const double x : kExtremes) {
    for (int a = 0; a < 3; ++a) {
      out.push_back(Experience{st(x, 0.0), a, -1.0, st(-x, 0.0), false});
      out.push_back(Experience{st(0.0, x), a, -1.0, st(0.0, -x), false});
      out.push_back(Experience{st(-0.5, 0.0), a, -1.0, st(x, x), false});
      out.push_back(Experience{st(-0.5, 0.0), a, x, st(-0.4, 0.01), false});
      out.push_back(Experience{st(x, -x), a, -x, st(x, -x), true});
    }
  }
  return out;
}

// Queries at every extreme state, every action.
std::vector<State> extreme_queries() {
  std::vector<State> out{st(-0.5, 0.0)};
  for (const double x : kExtremes) {
    out.push_back(st(x, 0.0));
    out.push_back(st(0.0, x));
    out.push_back(st(x, -x));
  }
  return out;
}

}  // namespace

TEST_CASE(
    "bounded: the forest learns extreme features, deltas and rewards clamped, and every "
    "prediction and sample stays finite",
    "[model][forest][bounded]") {
  for (const bool relative : {true, false}) {
    RandomForestConfig cfg;
    cfg.relative = relative;
    RandomForest m = forest(cfg);
    const auto batch = extreme_experiences();
    // One at a time (leaf updates) and then all at once (a rebuild from scratch).
    for (const Experience& e : batch) {
      m.update(std::span<const Experience>(&e, 1));
    }
    RandomForest whole = forest(cfg);
    whole.update(batch);
    rtmba::Rng rng(7);
    for (const RandomForest* model : {&m, &whole}) {
      for (const State& s : extreme_queries()) {
        for (int a = 0; a < 3; ++a) {
          const Prediction p = model->predict(s, a);
          CHECK(finite(p));
          CHECK(p.reward >= -2.0);  // rewards in [-1, 0] widened by their width
          CHECK(p.reward <= 1.0);
          for (int k = 0; k < 4; ++k) {
            const rtmba::Outcome o = model->sample(s, a, rng);
            CHECK(std::isfinite(o.reward));
            CHECK(std::isfinite(o.next[0]));
            CHECK(std::isfinite(o.next[1]));
          }
        }
      }
      const rtmba::Stats stats = model->stats();
      CHECK(stats.at("model_clamped_states") > 0.0);
      CHECK(stats.at("model_clamped_rewards") > 0.0);
      CHECK(stats.at("model_experiences") == static_cast<double>(batch.size()));
    }
  }
}

TEST_CASE("bounded: the forest clamps only beyond its bounds widened by their width",
          "[model][forest][bounded]") {
  RandomForest m = forest();
  // Mountain Car: x in [-1.2, 0.6], v in [-0.07, 0.07], rewards in [-1, 0]; a little outside
  // (within one width) is learned as it is.
  const std::vector<Experience> batch{{st(-0.5, 0.0), 0, -1.0, st(-0.51, -0.001), false},
                                      {st(0.6, 0.07), 2, -1.5, st(0.65, 0.08), false},
                                      {st(0.5, 0.07), 2, -1.0, st(0.5, 0.07), true}};
  m.update(batch);
  CHECK(m.stats().at("model_clamped_states") == 0.0);
  CHECK(m.stats().at("model_clamped_rewards") == 0.0);
  CHECK(m.predict(st(0.6, 0.07), 2).reward < -1.0);
  const std::vector<Experience> far{{st(0.5, 0.07), 2, -2.5, st(2.5, 0.0), false}};
  m.update(far);
  CHECK(m.stats().at("model_clamped_states") == 1.0);
  CHECK(m.stats().at("model_clamped_rewards") == 1.0);
}

TEST_CASE("bounded: declared bounds or rewards beyond 1e100 are refused, naming the limit",
          "[model][bounded]") {
  const rtmba::FeatureBounds huge{st(-1e200, 0.0), st(1.0, 1.0)};
  const rtmba::FeatureBounds ok{st(0.0, 0.0), st(1.0, 1.0)};
  CHECK_THROWS_TYPE_WITH(RandomForest(2, 3, huge, rtmba::RewardRange{-1.0, 0.0}),
                         std::invalid_argument, Catch::Contains("bounds.min is -1e+200"));
  CHECK_THROWS_TYPE_WITH(RandomForest(2, 3, ok, rtmba::RewardRange{-1.0, DBL_MAX}),
                         std::invalid_argument, Catch::Contains("1e+100"));
  CHECK_THROWS_TYPE_WITH(
      TabularModel(rtmba::StateSpace({rtmba::Axis{0.0, 1.0, 2}}), 2, rtmba::RewardRange{-1e308, 0}),
      std::invalid_argument, Catch::Contains("rewards.min is -1e+308"));
}

TEST_CASE("bounded: the tabular model clamps extreme rewards and stays finite",
          "[model][tabular][bounded]") {
  TabularModelConfig cfg;
  cfg.known_threshold = 1;
  TabularModel m(rtmba::StateSpace({rtmba::Axis{0.0, 3.0, 3}}), 2, rtmba::RewardRange{-1.0, 0.0},
                 cfg);
  for (const double x : kExtremes) {
    const std::vector<Experience> batch{{st(x), 0, x, st(-x), false}, {st(-x), 1, -x, st(x), true}};
    m.update(batch);
  }
  rtmba::Rng rng(3);
  for (const double x : kExtremes) {
    for (int a = 0; a < 2; ++a) {
      const Prediction p = m.predict(st(x), a);
      CHECK(finite(p));
      CHECK(p.reward >= -2.0);  // rewards in [-1, 0] widened by their width
      CHECK(p.reward <= 1.0);
      const rtmba::Outcome o = m.sample(st(x), a, rng);
      CHECK(std::isfinite(o.reward));
      CHECK(std::isfinite(o.next[0]));
    }
  }
  CHECK(m.stats().at("model_clamped_rewards") > 0.0);
}

TEST_CASE("bounded: the experience memory's mean reward stays finite for extreme rewards",
          "[model][memory][bounded]") {
  ExperienceMemory m(1, 2);
  const std::vector<Experience> batch{{st(0.0), 0, DBL_MAX, st(1.0), false},
                                      {st(0.0), 0, DBL_MAX, st(1.0), false},
                                      {st(0.0), 0, DBL_MAX, st(1.0), true}};
  m.update(batch);
  const Prediction p = m.predict(st(0.0), 0);
  CHECK(finite(p));
  CHECK(p.reward == Approx(DBL_MAX));
}

TEST_CASE("bounded: a capped experience memory keeps the newest, oldest forgotten first",
          "[model][memory][bounded]") {
  for (const std::size_t cap : {std::size_t{10}, std::size_t{600}}) {
    ExperienceMemory m(1, 2, cap);
    const std::size_t keep = cap - cap / 16;
    std::size_t learned = 0;
    for (int i = 0; i < 2000; ++i) {
      const Experience e{st(static_cast<double>(i)), i % 2, 0.0, st(i + 1.0), false};
      m.update(std::span<const Experience>(&e, 1));
      ++learned;
      REQUIRE(m.size() <= cap);
      REQUIRE(m.size() + m.forgotten() == learned);
      // Oldest first: what is held is exactly the newest size() experiences, in order.
      REQUIRE(m[0].state[0] == static_cast<double>(learned - m.size()));
      REQUIRE(m[m.size() - 1].state[0] == static_cast<double>(i));
    }
    CHECK(m.size() >= keep);
    // A copy shares chunks; forgetting in the original leaves the copy intact.
    const ExperienceMemory copy = m;
    std::vector<Experience> more;
    for (int i = 0; i < 700; ++i) {
      more.push_back(Experience{st(-1.0), 0, 0.0, st(-1.0), false});
    }
    m.update(more);
    CHECK(m.size() <= cap);
    CHECK(m[m.size() - 1].state[0] == -1.0);
    CHECK(copy[copy.size() - 1].state[0] == 1999.0);
    CHECK(copy[0].state[0] == static_cast<double>(2000 - copy.size()));
    CHECK(m.stats().at("forgotten") == static_cast<double>(m.forgotten()));
  }
}

TEST_CASE("bounded: a capped tabular model counts only its newest experiences",
          "[model][tabular][bounded]") {
  TabularModelConfig cfg;
  cfg.known_threshold = 2;
  cfg.max_experiences = 4;  // 4 / 16 == 0: exactly the newest 4 are counted
  TabularModel m(rtmba::StateSpace({rtmba::Axis{0.0, 3.0, 3}}), 2, rtmba::RewardRange{-1.0, 0.0},
                 cfg);
  const std::vector<Experience> old{{st(0.5), 0, -1.0, st(1.5), false},
                                    {st(0.5), 0, -1.0, st(2.5), false},
                                    {st(0.5), 0, -1.0, st(0.5), true}};
  m.update(old);
  CHECK(m.visits(st(0.5), 0) == 3);
  const std::vector<Experience> fresh{{st(2.5), 1, 0.0, st(2.5), false},
                                      {st(2.5), 1, 0.0, st(1.5), false},
                                      {st(0.5), 0, 0.0, st(2.5), false}};
  m.update(fresh);
  // The two oldest are forgotten: (0.5, 0) keeps its third (terminal) visit and the new one.
  CHECK(m.visits(st(0.5), 0) == 2);
  CHECK(m.visits(st(2.5), 1) == 2);
  const Prediction p = m.predict(st(0.5), 0);
  REQUIRE(p.known);
  CHECK(p.reward == Approx(-0.5));
  CHECK(p.termination == Approx(0.5));
  REQUIRE(p.outcomes.size() == 1);
  CHECK(p.outcomes[0].next[0] == Approx(2.5));
  CHECK(m.stats().at("model_experiences") == 4.0);
  CHECK(m.stats().at("model_forgotten") == 2.0);
  // Forget everything of (0.5, 0): its entry is gone and it is unknown again.
  const std::vector<Experience> four(4, Experience{st(1.5), 1, 0.0, st(1.5), false});
  m.update(four);
  CHECK(m.visits(st(0.5), 0) == 0);
  CHECK_FALSE(m.predict(st(0.5), 0).known);
  CHECK(m.stats().at("model_state_actions") == 1.0);
  CHECK(m.last_changes().regions.size() == 3);  // cells 0 and 2 (forgotten), 1 (learned)
}

TEST_CASE("bounded: a capped forest forgets the oldest, stays consistent and deterministic",
          "[model][forest][bounded]") {
  RandomForestConfig cfg;
  cfg.max_experiences = 160;
  cfg.seed = 11;
  RandomForest a = forest(cfg);
  RandomForest b = forest(cfg);
  rtmba::Rng rng(5);
  // First regime: reward -1 everywhere; then reward 0: after forgetting, only 0 is predicted.
  for (int phase = 0; phase < 2; ++phase) {
    for (int step = 0; step < 40; ++step) {
      std::vector<Experience> batch;
      for (int k = 0; k < 7; ++k) {
        const double x = -1.2 + 1.7 * rtmba::uniform01(rng);
        const double v = -0.07 + 0.14 * rtmba::uniform01(rng);
        const auto act = static_cast<int>(rtmba::uniform_index(rng, 3));
        batch.push_back(
            Experience{st(x, v), act, phase == 0 ? -1.0 : 0.0, st(x + v, v * 0.9), k == 6});
      }
      a.update(batch);
      b.update(batch);
      REQUIRE(a.size() <= 160);
      for (int l = 0; l < 4; ++l) {
        for (int t = 0; t < cfg.num_trees; ++t) {
          const rtmba::RegressionTree& tree = a.tree(l, t);
          REQUIRE(tree.count() <= 160);
          if (const auto* root = tree.root(); root != nullptr && !root->is_leaf()) {
            REQUIRE(root->count == root->left->count + root->right->count);
          }
        }
      }
    }
  }
  CHECK(a.size() >= 160 - 10);
  CHECK(a.stats().at("model_forgotten") == 80.0 * 7.0 - static_cast<double>(a.size()));
  for (const State& s : {st(-0.5, 0.0), st(0.3, 0.05), st(-1.1, -0.06)}) {
    for (int act = 0; act < 3; ++act) {
      const Prediction pa = a.predict(s, act);
      const Prediction pb = b.predict(s, act);
      CHECK(pa.reward == 0.0);  // every experience of the first regime is forgotten
      CHECK(pa.reward == pb.reward);
      CHECK(pa.termination == pb.termination);
      CHECK(pa.outcomes.size() == pb.outcomes.size());
    }
  }
  CHECK(a.stats().at("model_nodes") == b.stats().at("model_nodes"));
  CHECK(a.stats().at("model_bytes") == b.stats().at("model_bytes"));
}

TEST_CASE("bounded: an uncapped forest keeps every experience (the paper's model)",
          "[model][forest][bounded]") {
  RandomForest m = forest();
  std::vector<Experience> batch(300, Experience{st(-0.5, 0.0), 1, -1.0, st(-0.49, 0.001), false});
  m.update(batch);
  m.update(batch);
  CHECK(m.size() == 600);
  CHECK(m.stats().at("model_forgotten") == 0.0);
}
