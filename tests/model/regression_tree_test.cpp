// SPDX-License-Identifier: MIT
#include <cstdint>
#include <numeric>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/model/regression_tree.hpp>
#include <rtmba/util/random.hpp>

namespace {

using rtmba::RegressionTree;
using rtmba::SampleStore;
using rtmba::State;

// One feature in [0, 1], two actions, one target.
struct Fixture {
  SampleStore store{1, 1};
  rtmba::RegressionTreeConfig cfg;
  std::vector<rtmba::Region> changes;

  Fixture() {
    cfg.split_drop_fraction = 0.0;
    cfg.tolerance = 1e-9;
  }

  std::vector<std::uint32_t> add(const std::vector<std::array<double, 3>>& rows) {
    std::vector<double> flat;
    std::vector<std::uint32_t> ids;
    for (const auto& r : rows) {
      ids.push_back(store.size() + static_cast<std::uint32_t>(ids.size()));
      flat.insert(flat.end(), r.begin(), r.end());
    }
    store.append(flat);
    return ids;
  }

  RegressionTree::Context ctx() {
    RegressionTree::Context c;
    c.store = &store;
    c.target = 0;
    c.num_features = 1;
    c.num_actions = 2;
    c.config = &cfg;
    c.bounds = rtmba::Region{State::Constant(1, 0.0), State::Constant(1, 1.0)};
    c.changes = &changes;
    return c;
  }
};

State x1(double x) {
  return State::Constant(1, x);
}

double leaf_value(const RegressionTree& t, double x, rtmba::Action a) {
  const RegressionTree::Node* leaf = t.leaf(x1(x), a);
  REQUIRE(leaf != nullptr);
  REQUIRE(leaf->hist.size() == 1);
  return leaf->hist[0].value;
}

}  // namespace

TEST_CASE("SampleStore: appends across chunks and copies never see later rows", "[model][tree]") {
  SampleStore store(1, 1);
  std::vector<double> rows;
  for (std::uint32_t i = 0; i < 300; ++i) {
    rows.insert(rows.end(), {static_cast<double>(i), static_cast<double>(i % 2), -1.0 * i});
  }
  store.append(std::span<const double>(rows).first(3 * 100));
  const SampleStore copy = store;
  store.append(std::span<const double>(rows).subspan(3 * 100));
  CHECK(store.size() == 300);
  CHECK(copy.size() == 100);
  CHECK(store.feature(299, 0) == 299.0);
  CHECK(store.action(257) == 1);
  CHECK(store.target(258, 0) == -258.0);
  CHECK(copy.feature(99, 0) == 99.0);
  CHECK(copy.bytes() < store.bytes());
}

TEST_CASE("RegressionTree: finds a step on the feature and a split on the action",
          "[model][tree]") {
  Fixture f;
  std::vector<std::array<double, 3>> rows;
  for (int i = 0; i < 40; ++i) {
    const double x = (i + 0.5) / 40.0;
    const int a = i % 2;
    rows.push_back({x, static_cast<double>(a), (x < 0.3 ? 1.0 : 2.0) + 10.0 * a});
  }
  RegressionTree t(1);
  REQUIRE(t.update(f.ctx(), f.add(rows)));
  CHECK(leaf_value(t, 0.1, 0) == 1.0);
  CHECK(leaf_value(t, 0.9, 0) == 2.0);
  CHECK(leaf_value(t, 0.1, 1) == 11.0);
  CHECK(leaf_value(t, 0.9, 1) == 12.0);
  CHECK(t.num_leaves() == 4);  // pure leaves and nothing more
  CHECK(t.num_nodes() == 7);
  CHECK(t.count() == 40);
  // Action 0's samples next to the step are 0.2625 and 0.3125: the split is half-way.
  CHECK(leaf_value(t, 0.2874, 0) == 1.0);
  CHECK(leaf_value(t, 0.2876, 0) == 2.0);
}

TEST_CASE(
    "RegressionTree: agreeing data joins its leaf and contradicting data rebuilds only its "
    "leaf",
    "[model][tree]") {
  Fixture f;
  f.cfg.rebuild_growth_factor = 0.0;  // only BUILD_ON_ERROR
  std::vector<std::array<double, 3>> rows;
  for (int i = 0; i < 20; ++i) {
    const double x = (i + 0.5) / 20.0;
    rows.push_back({x, 0.0, x < 0.5 ? 0.0 : 1.0});
  }
  RegressionTree t(2);
  t.update(f.ctx(), f.add(rows));
  const auto rebuilt = t.rebuilt_nodes();
  const std::uint32_t right_count = t.leaf(x1(0.9), 0)->count;

  // Agrees with its (pure) leaf: no rebuild, predictions unchanged, no change reported.
  f.changes.clear();
  CHECK_FALSE(t.update(f.ctx(), f.add({{0.8, 0.0, 1.0}})));
  CHECK(t.rebuilt_nodes() == rebuilt);
  CHECK(f.changes.empty());
  CHECK(t.leaf(x1(0.9), 0)->count == right_count + 1);

  // Contradicts the left leaf: that leaf alone is rebuilt, the right one stays shared and the
  // root is only path-copied.
  // (The tree keeps this node alive: only the left subtree and the root are replaced.)
  const RegressionTree::Node* right_before = t.leaf(x1(0.9), 0);
  CHECK(t.update(f.ctx(), f.add({{0.1, 0.0, 5.0}})));
  CHECK(t.num_nodes() > 3);
  CHECK(t.rebuilt_nodes() - rebuilt == t.num_nodes() - 2);
  CHECK(t.leaf(x1(0.9), 0) == right_before);
  CHECK(leaf_value(t, 0.1, 0) == 5.0);
  CHECK(leaf_value(t, 0.3, 0) == 0.0);
  REQUIRE(f.changes.size() == 1);
  CHECK(f.changes[0].lo[0] == 0.0);
  CHECK(f.changes[0].hi[0] == Approx(0.5));
}

TEST_CASE("RegressionTree: a copy shares its nodes and is unaffected by the original's updates",
          "[model][tree]") {
  Fixture f;
  std::vector<std::array<double, 3>> rows;
  rtmba::Rng rng = rtmba::make_rng(3);
  for (int i = 0; i < 200; ++i) {
    const double x = rtmba::uniform01(rng);
    rows.push_back({x, static_cast<double>(i % 2), x * x});
  }
  RegressionTree t(4);
  t.update(f.ctx(), f.add(rows));
  const RegressionTree copy = t;
  CHECK(copy.root() == t.root());
  const double before = leaf_value(copy, 0.5, 0);
  t.update(f.ctx(), f.add({{0.5, 0.0, 100.0}, {0.51, 0.0, 100.0}}));
  CHECK(copy.root() != t.root());
  CHECK(leaf_value(copy, 0.5, 0) == before);
  CHECK(copy.count() == 200);
  CHECK(t.count() == 202);
}

TEST_CASE("RegressionTree: identical inputs with different targets give a distribution leaf",
          "[model][tree]") {
  Fixture f;
  RegressionTree t(5);
  t.update(f.ctx(), f.add({{0.5, 1.0, 1.0}, {0.5, 1.0, 2.0}, {0.5, 1.0, 2.0}, {0.5, 1.0, 2.0}}));
  const RegressionTree::Node* leaf = t.leaf(x1(0.5), 1);
  REQUIRE(leaf != nullptr);
  REQUIRE(leaf->hist.size() == 2);
  CHECK(leaf->hist[0].value == 1.0);
  CHECK(leaf->hist[0].count == 1);
  CHECK(leaf->hist[1].count == 3);
  CHECK(t.num_nodes() == 1);
}

TEST_CASE("RegressionTree: the growth rule rebuilds a subtree that doubled", "[model][tree]") {
  Fixture f;
  f.cfg.min_growth_rebuild = 8;
  f.cfg.rebuild_growth_factor = 2.0;
  std::vector<std::array<double, 3>> rows;
  for (int i = 0; i < 8; ++i) {
    rows.push_back({i / 8.0, 0.0, static_cast<double>(i)});
  }
  RegressionTree t(6);
  t.update(f.ctx(), f.add(rows));
  REQUIRE(t.root()->built_count == 8);
  rows.clear();
  for (int i = 0; i < 9; ++i) {
    rows.push_back({(i + 0.3) / 9.0, 0.0, 100.0 + i});
  }
  f.changes.clear();
  t.update(f.ctx(), f.add(rows));
  CHECK(t.root()->built_count == 17);  // 17 > 2 * 8: rebuilt from the root
  CHECK(f.changes.size() == 1);
  CHECK(t.num_leaves() == 17);
}
