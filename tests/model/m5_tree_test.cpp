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

namespace {

// The leaf of `t` that (s, a) reaches and the splits on its path.
const rtmba::M5Tree::Node* leaf_of(const rtmba::M5Tree& t,
                                   const State& s,
                                   int a,
                                   std::vector<std::pair<int, double>>& path) {
  const rtmba::M5Tree::Node* n = t.root();
  path.clear();
  const auto nf = static_cast<int>(s.size());
  while (!n->is_leaf()) {
    path.emplace_back(n->feature, n->threshold);
    const double x = n->feature < nf ? s[n->feature] : (n->feature - nf == a ? 1.0 : 0.0);
    n = x <= n->threshold ? n->left.get() : n->right.get();
  }
  return n;
}

}  // namespace

namespace {

// For each probe where the trees route it along the same splits to leaves holding the same
// instances, checks that they predict the same; returns how many probes were compared.
std::size_t compare_agreeing_leaves(const rtmba::M5Tree& tb,
                                    const rtmba::M5Tree& ti,
                                    const std::vector<Experience>& probes) {
  std::size_t agree = 0;
  for (const Experience& e : probes) {
    std::vector<std::pair<int, double>> pb;
    std::vector<std::pair<int, double>> pi;
    const auto* lb = leaf_of(tb, e.state, e.action, pb);
    const auto* li = leaf_of(ti, e.state, e.action, pi);
    if (pb != pi || *lb->ids != *li->ids) {
      continue;
    }
    ++agree;
    CHECK(ti.predict(e.state, e.action, 0.0) == tb.predict(e.state, e.action, 0.0));
  }
  return agree;
}

}  // namespace

TEST_CASE(
    "M5Forest: learned 10 at a time, a leaf reached by the batch tree's splits with the "
    "batch leaf's instances predicts what the batch tree does",
    "[model][m5]") {
  // One tree (no split points dropped, so a build depends on its instances alone). A leaf
  // rebuilt or refitted incrementally sums its statistics over its instances in increasing id
  // order, as the batch build does: where both trees route a probe along the same splits to a
  // leaf holding the same instances, the predictions agree bit for bit.
  M5ForestConfig cfg;
  cfg.num_trees = 1;
  // The car's reward shape -10 |x - 1.5| at 400 random points (random order): two planes.
  rtmba::Rng rng = rtmba::make_rng(33);
  std::vector<double> xs;
  for (int i = 0; i < 400; ++i) {
    xs.push_back(rtmba::uniform(rng, 0.0, 3.0));
  }
  const auto v = [](double x, int /*a*/) { return -10.0 * std::abs(x - 1.5); };
  const auto vdata = reward_data(xs, 1, v);
  M5Forest vb = one_tree(1);
  M5Forest vi = one_tree(1);
  vb.update(vdata);
  for (std::size_t i = 0; i < vdata.size(); i += 10) {
    vi.update(std::span<const Experience>(vdata).subspan(i, 10));
  }
  REQUIRE(vi.tree(kReward, 0).builds() > 1);  // grown by partial rebuilds, not one build
  std::vector<Experience> vprobes;
  for (int i = 0; i < 300; ++i) {
    vprobes.push_back(Experience{st(0.01 * i), 0, 0.0, st(0.01 * i), false});
  }
  std::size_t agree = compare_agreeing_leaves(vb.tree(kReward, 0), vi.tree(kReward, 0), vprobes);
  // Mountain Car transitions: every forest.
  const auto data = mountain_car_transitions(1500, 31);
  const auto probes = mountain_car_transitions(300, 32);
  M5Forest batch = mountain_car_m5(cfg);
  M5Forest inc = mountain_car_m5(cfg);
  batch.update(data);
  for (std::size_t i = 0; i < data.size(); i += 10) {
    inc.update(std::span<const Experience>(data).subspan(i, 10));
  }
  for (int l = 0; l < 4; ++l) {
    REQUIRE(batch.tree(l, 0).count() == inc.tree(l, 0).count());
    agree += compare_agreeing_leaves(batch.tree(l, 0), inc.tree(l, 0), probes);
  }
  // The comparison is not vacuous: the trees agree on many probes.
  CHECK(agree >= 300);
  // Elsewhere the splits differ (an incremental tree's upper splits were chosen on the
  // instances of its last rebuild), and the trees are equally good: on the V, both are exact
  // away from the vertex; on Mountain Car, the incremental trees' held-out mean absolute error
  // is within 10% of the batch trees' (measured: 0.98 and 0.91 of it).
  const rtmba::M5Tree& tvi = vi.tree(kReward, 0);
  CHECK(tvi.num_linear_leaves() >= 2);
  for (const Experience& e : vprobes) {
    if (std::abs(e.state[0] - 1.5) >= 0.1) {
      CHECK(tvi.predict(e.state, 0, 0.0) == Approx(v(e.state[0], 0)).margin(1e-9));
      CHECK(vb.tree(kReward, 0).predict(e.state, 0, 0.0) == Approx(v(e.state[0], 0)).margin(1e-9));
    }
  }
  for (int l = 0; l < 2; ++l) {
    double eb = 0.0;
    double ei = 0.0;
    for (const Experience& e : probes) {
      const double y = e.terminal ? 0.0 : e.next[l] - e.state[l];
      eb += std::abs(batch.tree(l, 0).predict(e.state, e.action, 0.0) - y);
      ei += std::abs(inc.tree(l, 0).predict(e.state, e.action, 0.0) - y);
    }
    CHECK(ei <= 1.1 * eb);
  }
}

TEST_CASE("M5Forest: an update rebuilds only the leaf that misses, not the whole tree",
          "[model][m5]") {
  // reward = x on [0, 1.4] and 10 - x on (1.5, 3]: two linear leaves. New points on the first
  // arm refit its leaf (no build); a point off the second arm rebuilds that leaf alone, leaving
  // the first leaf's node shared with the tree before the update.
  std::vector<double> xs;
  for (int i = 0; i <= 30; ++i) {
    if (i != 15) {
      xs.push_back(0.1 * i);
    }
  }
  const auto f = [](double x, int /*a*/) { return x < 1.45 ? x : 10.0 - x; };
  M5Forest m = one_tree(1);
  m.update(reward_data(xs, 1, f));
  // (m.tree() is read after each update: an update replaces the forest's trees.)
  REQUIRE_FALSE(m.tree(kReward, 0).root()->is_leaf());
  const std::uint64_t builds = m.tree(kReward, 0).builds();
  m.update(reward_data({0.05, 0.55}, 1, f));
  CHECK(m.tree(kReward, 0).builds() == builds);
  CHECK(m.predict(st(0.3), 0).reward == Approx(0.3).margin(1e-9));
  const rtmba::M5Tree before = m.tree(kReward, 0);
  std::vector<std::pair<int, double>> path;
  const auto* first_leaf = leaf_of(before, st(0.3), 0, path);
  m.update(reward_data({2.55}, 1, [](double, int) { return 0.0; }));
  CHECK(m.tree(kReward, 0).builds() == builds + 1);
  CHECK(leaf_of(m.tree(kReward, 0), st(0.3), 0, path) == first_leaf);
  CHECK(m.predict(st(0.3), 0).reward == Approx(0.3).margin(1e-9));
}

TEST_CASE("M5Tree: a format-version-3 tree (instances, no nodes) loads as the tree they build",
          "[model][m5][checkpoint]") {
  // 40 rows of one feature and one action, target 3 x + 1 for x < 2, else 0: version 3 stored
  // the instance ids, how many the last build used (all), the generator before and after it (no
  // split points dropped: the same) and the build count; the loader rebuilds that tree.
  rtmba::SampleStore store(1, 1);
  std::vector<double> rows;
  for (int i = 0; i < 40; ++i) {
    const double x = 0.1 * i;
    rows.insert(rows.end(), {x, 0.0, x < 2.0 ? 3.0 * x + 1.0 : 0.0});
  }
  store.append(rows);
  rtmba::M5TreeConfig cfg;
  cfg.split_drop_fraction = 0.0;
  cfg.tolerance = 1e-4;
  const rtmba::M5Tree::Context ctx{&store, 0, 1, 1, &cfg};
  std::vector<std::uint32_t> ids(40);
  for (std::uint32_t i = 0; i < 40; ++i) {
    ids[i] = i;
  }
  rtmba::M5Tree built(5);
  built.update(ctx, ids);
  rtmba::BinaryWriter w;
  w.size(ids.size());
  for (std::uint32_t id : ids) {
    w.u32(id);
  }
  w.size(ids.size());
  rtmba::write_rng(w, rtmba::Rng(5));
  rtmba::write_rng(w, rtmba::Rng(5));
  w.u64(1);
  rtmba::BinaryReader r(w.data());
  r.set_format_version(3);
  rtmba::M5Tree loaded;
  loaded.load(r, ctx);
  r.expect_end("M5 tree");
  CHECK(loaded.num_nodes() == built.num_nodes());
  CHECK(loaded.num_linear_leaves() == built.num_linear_leaves());
  CHECK(loaded.builds() == 1);
  for (double x : {0.05, 0.9, 1.95, 2.5, 3.8}) {
    CHECK(loaded.predict(st(x), 0, 0.0) == built.predict(st(x), 0, 0.0));
  }
  // And the version-4 layout round-trips the same tree.
  rtmba::BinaryWriter w4;
  loaded.save(w4);
  rtmba::BinaryReader r4(w4.data());
  rtmba::M5Tree again;
  again.load(r4, ctx);
  r4.expect_end("M5 tree");
  CHECK(again.predict(st(0.9), 0, 0.0) == built.predict(st(0.9), 0, 0.0));
  CHECK(again.num_nodes() == built.num_nodes());
}
