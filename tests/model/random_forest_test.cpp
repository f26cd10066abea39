// SPDX-License-Identifier: MIT
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/concepts.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/util/random.hpp>

#include "support/support.hpp"
#include "support/transitions.hpp"

using rtmba::test::mountain_car_transitions;
using rtmba::test::st;

namespace {

using rtmba::Action;
using rtmba::Experience;
using rtmba::Prediction;
using rtmba::RandomForest;
using rtmba::State;

RandomForest mountain_car_forest(rtmba::RandomForestConfig cfg = {}) {
  rtmba::MountainCar env;
  return RandomForest(2, 3, env.bounds(), env.reward_range(), cfg);
}

// Exact (bitwise) equality of two predictions.
bool identical(const Prediction& x, const Prediction& y) {
  if (x.outcomes.size() != y.outcomes.size() || x.reward != y.reward ||
      x.termination != y.termination || x.confidence != y.confidence || x.known != y.known) {
    return false;
  }
  for (std::size_t i = 0; i < x.outcomes.size(); ++i) {
    if (x.outcomes[i].probability != y.outcomes[i].probability ||
        x.outcomes[i].next != y.outcomes[i].next) {
      return false;
    }
  }
  return true;
}

std::vector<Prediction> predictions(const RandomForest& m, const std::vector<Experience>& probes) {
  std::vector<Prediction> out;
  for (const Experience& e : probes) {
    out.push_back(m.predict(e.state, e.action));
  }
  return out;
}

bool all_identical(const std::vector<Prediction>& x, const std::vector<Prediction>& y) {
  if (x.size() != y.size()) {
    return false;
  }
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!identical(x[i], y[i])) {
      return false;
    }
  }
  return true;
}

}  // namespace

static_assert(rtmba::Model<RandomForest>);
static_assert(rtmba::ReportsChanges<RandomForest>);

TEST_CASE("RandomForest: an empty model predicts no change and reward 0 and is not known",
          "[model][forest]") {
  const RandomForest m = mountain_car_forest();
  const Prediction p = m.predict(st(-0.5, 0.01), 2);
  CHECK_FALSE(p.known);
  REQUIRE(p.outcomes.size() == 1);
  CHECK(p.outcomes[0].next == st(-0.5, 0.01));
  CHECK(p.outcomes[0].probability == 1.0);
  CHECK(p.reward == 0.0);
  CHECK(p.termination == 0.0);
  rtmba::Rng rng = rtmba::make_rng(3);
  const rtmba::Outcome o = m.sample(st(-0.5, 0.01), 1, rng);
  CHECK(o.next == st(-0.5, 0.01));
  CHECK_FALSE(o.terminal);
  CHECK(m.version() == 0);
  CHECK(m.stats().at("model_experiences") == 0.0);
}

TEST_CASE("RandomForest: one experience is learned by at least one tree of every forest",
          "[model][forest]") {
  RandomForest m = mountain_car_forest();
  const Experience e{st(-0.5, 0.0), 2, -1.0, st(-0.499, 0.001), false};
  REQUIRE(m.update(std::span<const Experience>(&e, 1)));
  for (int l = 0; l < 4; ++l) {
    int nonempty = 0;
    for (int t = 0; t < 5; ++t) {
      nonempty += m.tree(l, t).empty() ? 0 : 1;
    }
    CHECK(nonempty >= 1);
  }
  const Prediction p = m.predict(st(0.1, 0.05), 0);  // generalizes everywhere
  CHECK(p.known);
  REQUIRE(p.outcomes.size() == 1);
  CHECK(p.outcomes[0].next[0] == Approx(0.1 + 0.001));
  CHECK(p.outcomes[0].next[1] == Approx(0.05 + 0.001));
  CHECK(p.reward == -1.0);
  CHECK(p.termination == 0.0);
  CHECK(p.confidence == 1.0);
  CHECK(m.version() == 1);
  CHECK(m.last_changes().all);
}

TEST_CASE("RandomForest: feature forests ignore terminal experiences", "[model][forest]") {
  RandomForest m = mountain_car_forest();
  const Experience e{st(0.55, 0.06), 2, 0.0, State(), true};  // next left empty
  REQUIRE(m.update(std::span<const Experience>(&e, 1)));
  for (int t = 0; t < 5; ++t) {
    CHECK(m.tree(0, t).empty());
    CHECK(m.tree(1, t).empty());
  }
  const Prediction p = m.predict(st(0.55, 0.06), 2);
  CHECK(p.termination == 1.0);
  CHECK(p.reward == 0.0);
  CHECK_FALSE(p.known);  // nothing is known about the next state yet
}

TEST_CASE("RandomForest: splits on the action separate per-action outcomes", "[model][forest]") {
  rtmba::RandomForestConfig cfg;
  cfg.split_drop_fraction = 0.0;
  cfg.instance_probability = 1.0;
  RandomForest m = mountain_car_forest(cfg);
  std::vector<Experience> batch;
  for (int i = 0; i < 20; ++i) {
    const double x = -1.0 + 0.05 * i;
    for (Action a = 0; a < 3; ++a) {
      batch.push_back(Experience{st(x, 0.0), a, -1.0, st(x, 0.001 * (a - 1)), false});
    }
  }
  m.update(batch);
  for (Action a = 0; a < 3; ++a) {
    const Prediction p = m.predict(st(-0.33, 0.0), a);
    REQUIRE(p.outcomes.size() == 1);
    CHECK(p.outcomes[0].next[1] == Approx(0.001 * (a - 1)));
    CHECK(p.outcomes[0].next[0] == Approx(-0.33));
  }
}

TEST_CASE(
    "RandomForest: a stochastic leaf predicts the empirical distribution and sample matches "
    "predict",
    "[model][forest]") {
  rtmba::RandomForestConfig cfg;
  cfg.instance_probability = 1.0;  // every tree sees every experience: exact 1:3 leaves
  RandomForest m = mountain_car_forest(cfg);
  std::vector<Experience> batch;
  // Same input, velocity change +0.002 three times out of four, -0.002 once.
  for (int i = 0; i < 40; ++i) {
    const double dv = i % 4 == 0 ? -0.002 : 0.002;
    batch.push_back(Experience{st(-0.5, 0.0), 1, -1.0, st(-0.5, dv), false});
  }
  m.update(batch);
  const Prediction p = m.predict(st(-0.5, 0.0), 1);
  REQUIRE(p.outcomes.size() == 2);
  CHECK(p.outcomes[0].next[1] == Approx(-0.002));
  CHECK(p.outcomes[0].probability == Approx(0.25).margin(1e-12));
  CHECK(p.outcomes[1].probability == Approx(0.75).margin(1e-12));
  CHECK(p.confidence == Approx(1.0));  // every tree saw a 1:3 mix

  // Sample frequencies: 20000 draws, binomial sd ~0.003; tolerance 0.015 (5 sd).
  rtmba::Rng rng = rtmba::make_rng(5);
  int up = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const rtmba::Outcome o = m.sample(st(-0.5, 0.0), 1, rng);
    CHECK_FALSE(o.terminal);
    up += o.next[1] > 0.0 ? 1 : 0;
  }
  CHECK(static_cast<double>(up) / n == Approx(0.75).margin(0.015));
}

TEST_CASE("RandomForest: sample frequencies match predict on learned Mountain Car",
          "[model][forest]") {
  // Stochastic Mountain Car: several outcomes per leaf and disagreeing trees.
  rtmba::MountainCarConfig ec;
  ec.stochastic = true;
  rtmba::MountainCar env(ec);
  RandomForest m = mountain_car_forest();
  std::vector<Experience> batch;
  for (int i = 0; i < 300; ++i) {
    env.set_state(st(-0.5, 0.0));
    const double r = env.apply(2);
    batch.push_back(Experience{st(-0.5, 0.0), 2, r, env.sensation(), env.terminal()});
  }
  m.update(batch);
  const Prediction p = m.predict(st(-0.5, 0.0), 2);
  REQUIRE(p.outcomes.size() > 1);
  REQUIRE(p.outcomes.size() <= 64);
  // Compare the expected next velocity and its spread under both.
  double mean = 0.0;
  double sq = 0.0;
  for (const auto& t : p.outcomes) {
    mean += t.probability * t.next[1];
    sq += t.probability * t.next[1] * t.next[1];
  }
  const double sd = std::sqrt(sq - mean * mean);
  rtmba::Rng rng = rtmba::make_rng(9);
  const int n = 20000;
  double smean = 0.0;
  for (int i = 0; i < n; ++i) {
    smean += m.sample(st(-0.5, 0.0), 2, rng).next[1];
  }
  smean /= n;
  // Standard error sd/sqrt(n) ~ sd/141; tolerance 5 standard errors. (predict merged values to
  // stay within max_outcomes, which keeps the mean exactly.)
  CHECK(smean == Approx(mean).margin(5.0 * sd / std::sqrt(static_cast<double>(n))));
  CHECK(sd > 0.0);
}

TEST_CASE("RandomForest: predict bounds the joint outcomes at max_outcomes", "[model][forest]") {
  rtmba::RandomForestConfig cfg;
  cfg.max_outcomes = 4;
  RandomForest m = mountain_car_forest(cfg);
  std::vector<Experience> batch;
  for (int i = 0; i < 60; ++i) {
    // Three equally likely position changes and velocity changes: 9 joint outcomes unbounded.
    const double dx = 0.01 * (i % 3);
    const double dv = 0.001 * ((i / 3) % 3);
    batch.push_back(Experience{st(0.0, 0.0), 0, -1.0, st(dx, dv), false});
  }
  m.update(batch);
  const Prediction p = m.predict(st(0.0, 0.0), 0);
  CHECK(p.outcomes.size() <= 4);
  double total = 0.0;
  for (const auto& t : p.outcomes) {
    total += t.probability;
  }
  CHECK(total == Approx(1.0));
  cfg.max_outcomes = 64;
  RandomForest full = mountain_car_forest(cfg);
  full.update(batch);
  CHECK(full.predict(st(0.0, 0.0), 0).outcomes.size() == 9);
}

TEST_CASE("RandomForest: same seed and same data give identical predictions", "[model][forest]") {
  const auto data = mountain_car_transitions(600, 1);
  const auto probes = mountain_car_transitions(100, 2);
  RandomForest a = mountain_car_forest();
  RandomForest b = mountain_car_forest();
  for (std::size_t i = 0; i < data.size(); i += 50) {
    a.update(std::span<const Experience>(data).subspan(i, 50));
    b.update(std::span<const Experience>(data).subspan(i, 50));
  }
  CHECK(all_identical(predictions(a, probes), predictions(b, probes)));
  CHECK(a.stats() == b.stats());
  rtmba::Rng ra = rtmba::make_rng(4);
  rtmba::Rng rb = rtmba::make_rng(4);
  for (const Experience& e : probes) {
    const auto oa = a.sample(e.state, e.action, ra);
    const auto ob = b.sample(e.state, e.action, rb);
    CHECK((oa.next == ob.next && oa.reward == ob.reward && oa.terminal == ob.terminal));
  }
  rtmba::RandomForestConfig other;
  other.seed = 2;
  RandomForest c = mountain_car_forest(other);
  c.update(data);
  CHECK_FALSE(all_identical(predictions(a, probes), predictions(c, probes)));
}

TEST_CASE("RandomForest: updating a copy leaves the original bit-identical", "[model][forest]") {
  const auto data = mountain_car_transitions(800, 3);
  const auto probes = mountain_car_transitions(200, 4);
  RandomForest original = mountain_car_forest();
  original.update(std::span<const Experience>(data).first(400));
  const auto before = predictions(original, probes);
  const auto stats_before = original.stats();
  RandomForest copy = original;
  copy.update(std::span<const Experience>(data).subspan(400));
  CHECK(all_identical(predictions(original, probes), before));
  CHECK(original.stats() == stats_before);
  CHECK_FALSE(all_identical(predictions(copy, probes), before));
  // The original can still learn on its own, independent of the copy.
  RandomForest replay = mountain_car_forest();
  replay.update(std::span<const Experience>(data).first(400));
  replay.update(std::span<const Experience>(data).subspan(400));
  original.update(std::span<const Experience>(data).subspan(400));
  CHECK(all_identical(predictions(original, probes), predictions(replay, probes)));
  CHECK(all_identical(predictions(copy, probes), predictions(replay, probes)));
}

TEST_CASE("RandomForest: a batch with one bad experience is refused and changes nothing",
          "[model][forest]") {
  const auto data = mountain_car_transitions(300, 5);
  const auto probes = mountain_car_transitions(100, 6);
  RandomForest m = mountain_car_forest();
  m.update(std::span<const Experience>(data).first(200));
  const auto before = predictions(m, probes);
  const auto stats_before = m.stats();
  const auto version_before = m.version();

  auto refused = [&](Experience bad) {
    std::vector<Experience> batch(data.begin() + 200, data.begin() + 250);
    batch.insert(batch.begin() + 25, bad);
    return batch;
  };
  Experience nan_state = data[0];
  nan_state.state[1] = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(m.update(refused(nan_state)), std::invalid_argument);
  Experience inf_next = data[0];
  inf_next.terminal = false;
  inf_next.next[0] = std::numeric_limits<double>::infinity();
  CHECK_THROWS_AS(m.update(refused(inf_next)), std::invalid_argument);
  Experience inf_reward = data[0];
  inf_reward.reward = -std::numeric_limits<double>::infinity();
  CHECK_THROWS_AS(m.update(refused(inf_reward)), std::invalid_argument);
  Experience wrong_size = data[0];
  wrong_size.state = State::Zero(3);
  CHECK_THROWS_AS(m.update(refused(wrong_size)), std::invalid_argument);
  Experience bad_action = data[0];
  bad_action.action = 3;
  CHECK_THROWS_AS(m.update(refused(bad_action)), std::out_of_range);
  bad_action.action = -1;
  CHECK_THROWS_WITH(m.update(refused(bad_action)), Catch::Contains("action -1"));

  CHECK(all_identical(predictions(m, probes), before));
  CHECK(m.stats() == stats_before);
  CHECK(m.version() == version_before);
  // ...and the refused batch did not advance any generator: learning the good part now gives
  // the same model as a twin that never saw the bad batches.
  RandomForest twin = mountain_car_forest();
  twin.update(std::span<const Experience>(data).first(200));
  m.update(std::span<const Experience>(data).subspan(200, 50));
  twin.update(std::span<const Experience>(data).subspan(200, 50));
  CHECK(all_identical(predictions(m, probes), predictions(twin, probes)));
}

TEST_CASE("RandomForest: predict and sample refuse bad queries", "[model][forest]") {
  const RandomForest m = mountain_car_forest();
  rtmba::Rng rng = rtmba::make_rng(1);
  CHECK_THROWS_AS(m.predict(State::Zero(3), 0), std::invalid_argument);
  CHECK_THROWS_AS(m.predict(st(std::nan(""), 0.0), 0), std::invalid_argument);
  CHECK_THROWS_AS(m.predict(st(0.0, 0.0), 3), std::out_of_range);
  CHECK_THROWS_AS(m.sample(st(0.0, 0.0), -1, rng), std::out_of_range);
}

TEST_CASE("RandomForest: the constructor refuses inconsistent settings", "[model][forest]") {
  rtmba::MountainCar env;
  CHECK_THROWS_AS(RandomForest(3, 3, env.bounds(), env.reward_range()), std::invalid_argument);
  CHECK_THROWS_AS(RandomForest(2, 0, env.bounds(), env.reward_range()), std::invalid_argument);
  rtmba::RandomForestConfig cfg;
  cfg.num_trees = 0;
  CHECK_THROWS_AS(RandomForest(2, 3, env.bounds(), env.reward_range(), cfg), std::invalid_argument);
  cfg = {};
  cfg.instance_probability = 1.5;
  CHECK_THROWS_AS(RandomForest(2, 3, env.bounds(), env.reward_range(), cfg), std::invalid_argument);
}

TEST_CASE("RandomForest: last_changes covers every input whose prediction changed",
          "[model][forest]") {
  const auto data = mountain_car_transitions(1000, 7);
  const auto probes = mountain_car_transitions(250, 8);
  RandomForest m = mountain_car_forest();
  m.update(std::span<const Experience>(data).first(900));
  int local_updates = 0;
  for (std::size_t i = 900; i < 960; i += 5) {
    const auto before = predictions(m, probes);
    const auto v = m.version();
    const bool changed = m.update(std::span<const Experience>(data).subspan(i, 5));
    const auto after = predictions(m, probes);
    if (!changed) {
      CHECK(m.version() == v);
      CHECK(all_identical(before, after));
      continue;
    }
    CHECK(m.version() == v + 1);
    const rtmba::ChangeSet& cs = m.last_changes();
    if (cs.all) {
      continue;
    }
    ++local_updates;
    for (std::size_t k = 0; k < probes.size(); ++k) {
      if (identical(before[k], after[k])) {
        continue;
      }
      bool covered = false;
      for (const rtmba::Region& r : cs.regions) {
        const rtmba::State& x = probes[k].state;
        bool inside = x.size() == r.lo.size() && x.size() == r.hi.size();
        for (rtmba::State::Index f = 0; inside && f < x.size(); ++f) {
          inside = x[f] >= r.lo[f] && x[f] <= r.hi[f];
        }
        covered = covered || inside;
      }
      CHECK(covered);
    }
  }
  CHECK(local_updates > 0);  // the regions are not always the trivial "all"
}

TEST_CASE("RandomForest: stats report experiences, nodes and bytes", "[model][forest]") {
  RandomForest m = mountain_car_forest();
  m.update(mountain_car_transitions(500, 9));
  const rtmba::Stats s = m.stats();
  CHECK(s.at("model_experiences") == 500.0);
  CHECK(s.at("model_trees") == 20.0);
  CHECK(s.at("model_nodes") > s.at("model_leaves"));
  CHECK(s.at("model_leaves") >= 20.0);
  CHECK(s.at("model_bytes") > 500.0 * 7 * 8);
  CHECK(s.at("model_version") == 1.0);
}
