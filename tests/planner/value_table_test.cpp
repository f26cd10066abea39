// SPDX-License-Identifier: MIT
#include <algorithm>
#include <bit>
#include <cstdint>
#include <memory>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/planner/value_table.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/striped_locks.hpp>

#include "support/support.hpp"

using namespace rtmba;

namespace {

StateSpace grid(int bins) {
  return StateSpace({Axis{0.0, 1.0, bins}, Axis{0.0, 1.0, bins}});
}

}  // namespace

TEST_CASE("StripedLocks: keys spread over all 64 stripes", "[planner][value_table]") {
  StripedLocks locks;
  std::set<std::size_t> used;
  for (std::uint64_t k = 0; k < 1000; ++k) {
    const std::size_t s = StripedLocks::stripe(k);
    REQUIRE(s < StripedLocks::kStripes);
    used.insert(s);
  }
  CHECK(used.size() == StripedLocks::kStripes);
  CHECK(&locks.mutex_for(7) == &locks.mutex_for(7));
  CHECK(StripedLocks::stripe(1) != StripedLocks::stripe(2));
}

TEST_CASE("ValueTable: untouched cells read their deterministic initial values without allocating",
          "[planner][value_table]") {
  const ValueTableConfig cfg{0.0, 0.01, 42, 1};
  ValueTable a(grid(100), 3, cfg);
  ValueTable b(grid(100), 3, cfg);
  CHECK(a.size() == 10000);
  CHECK(a.value(9999, 2) == b.value(9999, 2));
  CHECK(a.value(5, 0) != a.value(5, 1));
  CHECK(a.value(5, 0) >= 0.0);
  CHECK(a.value(5, 0) < 0.01);
  CHECK(a.allocated_cells() == 0);
  // Touching another cell first (in a different order) does not change a cell's initial value.
  const double before = b.value(1234, 1);
  a.update(7000, [](CellView c) { c.q[0] = 5.0; });
  a.update(1234, [](CellView c) { c.q[2] = 1.0; });
  CHECK(a.value(1234, 1) == before);
  CHECK(a.value(7000, 0) == 5.0);
  CHECK(a.allocated_cells() == 2);  // only the cells written
  CHECK(a.best_action(7000) == 0);
  const ValueTableConfig other{0.0, 0.01, 43, 1};
  CHECK(ValueTable(grid(100), 3, other).value(9999, 2) != a.value(9999, 2));
}

TEST_CASE("ValueTable: a cell prior offsets every initial value by its value at the cell's centre",
          "[planner][value_table]") {
  ValueTableConfig cfg{0.0, 0.01, 42, 1};
  const ValueTable plain(grid(10), 3, cfg);
  cfg.cell_prior = [](const State& s) { return -100.0 * s[0] - s[1]; };
  ValueTable table(grid(10), 3, cfg);
  const State centre = table.space().center(23);
  const double base = -100.0 * centre[0] - centre[1];
  CHECK(base < -1.0);
  for (Action a = 0; a < 3; ++a) {
    CHECK(table.value(23, a) == Approx(base + plain.value(23, a)).epsilon(1e-15));
    CHECK(table.initial_value(23, a) == table.value(23, a));
  }
  CHECK(table.best_action(23) == plain.best_action(23));
  CHECK(table.max_value(23) == Approx(base + plain.max_value(23)).epsilon(1e-15));
  CHECK(table.allocated_cells() == 0);
  // An update leaves the initial values of the cells it did not touch, and a save writes only
  // the touched cell (the others compare equal to their initial values).
  const double before = table.value(24, 1);
  table.update(23, [](CellView c) { c.q[0] = 5.0; });
  CHECK(table.value(24, 1) == before);
  CHECK(table.best_action(24) == plain.best_action(24));
  BinaryWriter w;
  table.save(w);
  const std::vector<std::uint8_t> bytes = w.take();
  BinaryReader r(bytes, "test");
  const ValueTable back = table.loaded(r);
  CHECK(back.value(23, 0) == 5.0);
  CHECK(back.value(24, 1) == before);
  BinaryWriter plain_w;
  ValueTable touched(grid(10), 3, ValueTableConfig{0.0, 0.01, 42, 1});
  touched.update(23, [](CellView c) { c.q[0] = 5.0; });
  touched.save(plain_w);
  CHECK(plain_w.take().size() == bytes.size());  // one changed cell in both
}

TEST_CASE("ValueTable: a save evaluates the cell prior once per cell held",
          "[planner][value_table]") {
  ValueTableConfig cfg{0.0, 0.01, 42, 1};
  auto calls = std::make_shared<std::int64_t>(0);
  cfg.cell_prior = [calls](const State& s) {
    ++*calls;
    return -s[0];
  };
  ValueTable table(grid(10), 5, cfg);
  table.update(3, [](CellView c) { c.q[1] = 1.0; });
  table.update(97, [](CellView c) { c.q[1] = 1.0; });
  *calls = 0;
  BinaryWriter w;
  table.save(w);
  CHECK(*calls == 2);  // once per cell held, not once per action
}

TEST_CASE("ValueTable: storage never exceeds the grid", "[planner][value_table]") {
  ValueTable t(grid(10), 2);
  for (std::int64_t id = 0; id < t.size(); ++id) {
    t.update(id, [](CellView c) { ++c.visits; });
  }
  CHECK(t.allocated_cells() == 100);
  CHECK(t.memory_bytes() < 100000);
}

TEST_CASE("ValueTable: greedy picks the lowest index and select_action splits near ties",
          "[planner][value_table]") {
  ValueTable t(grid(2), 3);
  t.update(0, [](CellView c) {
    c.q[0] = 1.0;
    c.q[1] = 2.0;
    c.q[2] = 2.0 - 0.5e-4;
  });
  CHECK(t.best_action(0) == 1);
  CHECK(t.max_value(0) == 2.0);
  Rng rng = make_rng(1);
  int picks[3] = {0, 0, 0};
  for (int i = 0; i < 300; ++i) {
    ++picks[t.select_action(0, rng)];
  }
  CHECK(picks[0] == 0);
  CHECK(picks[1] > 100);
  CHECK(picks[2] > 100);
  std::vector<double> q(3);
  t.read_values(0, q);
  CHECK(q == std::vector<double>{1.0, 2.0, 2.0 - 0.5e-4});
}

TEST_CASE("ValueTable: a moved table keeps its values", "[planner][value_table]") {
  ValueTable t(grid(4), 2, ValueTableConfig{0.0, 0.0, 0, 3});
  t.update(5, [](CellView c) { c.q[1] = 4.0; });
  ValueTable moved(std::move(t));
  CHECK(moved.value(5, 1) == 4.0);
  CHECK(moved.inspect(6, [](const ConstCellView& c) { return c.visits; }) == 3);
  CHECK(moved.allocated_cells() == 1);
}

TEST_CASE("ValueTable: refuses bad ids and actions and settings", "[planner][value_table]") {
  ValueTable t(grid(4), 2);
  CHECK_THROWS_AS(t.value(16, 0), std::out_of_range);
  CHECK_THROWS_AS(t.value(-1, 0), std::out_of_range);
  CHECK_THROWS_AS(t.value(0, 2), std::out_of_range);
  CHECK_THROWS_AS(t.update(16, [](CellView) {}), std::out_of_range);
  std::vector<double> wrong(3);
  CHECK_THROWS_AS(t.read_values(0, wrong), std::invalid_argument);
  CHECK_THROWS_AS(ValueTable(grid(4), 0), std::invalid_argument);
  CHECK_THROWS_AS(ValueTable(grid(4), ValueTable::kMaxActions + 1), std::invalid_argument);
  CHECK_THROWS_AS(ValueTable(grid(4), 2, ValueTableConfig{1.0, 0.0, 0, 1}), std::invalid_argument);
  CHECK_THROWS_AS(ValueTable(grid(4), 2, ValueTableConfig{0.0, 0.0, 0, 0}), std::invalid_argument);
  CHECK_THROWS_TYPE_WITH(ValueTable(grid(4), 2, ValueTableConfig{.max_cells = -1}),
                         std::invalid_argument, Catch::Contains("max_cells"));
  CHECK(t.allocated_cells() == 0);
}

namespace {

// The reference answers for cell `id` from its values: (first maximum, greedy mask).
std::pair<Action, std::uint64_t> from_values(const ValueTable& t, std::int64_t id) {
  std::vector<double> q(static_cast<std::size_t>(t.num_actions()));
  t.read_values(id, q);
  const double best = *std::max_element(q.begin(), q.end());
  std::uint64_t mask = 0;
  for (std::size_t a = 0; a < q.size(); ++a) {
    if (q[a] >= best - ValueTable::kTieTolerance) {
      mask |= std::uint64_t{1} << a;
    }
  }
  return {static_cast<Action>(std::max_element(q.begin(), q.end()) - q.begin()), mask};
}

}  // namespace

TEST_CASE("ValueTable: best_action and select_action agree with the values after random updates",
          "[planner][value_table]") {
  for (const int na : {1, 2, 3, 7, 64}) {
    ValueTable t(grid(40), na, ValueTableConfig{0.0, 0.01, 5, 1});
    Rng gen = make_rng(11, static_cast<std::uint64_t>(na));
    Rng r1 = make_rng(3);
    Rng r2 = make_rng(3);
    std::int64_t mismatches = 0;
    std::int64_t tie_cells = 0;
    for (int step = 0; step < 4000; ++step) {
      const std::int64_t id = uniform_int(gen, 0, 39);  // a few cells, updated many times
      const auto a = static_cast<std::size_t>(uniform_index(gen, static_cast<std::uint64_t>(na)));
      // Values on a grid of 0.5e-4 steps near the initial ones (in [0, 0.01)): exact ties, ties
      // within 1e-4 and just outside it.
      const double v = 0.0098 + 0.5e-4 * static_cast<double>(uniform_int(gen, 0, 6));
      t.update(id, [&](CellView c) { c.q[a] = v; });
      const std::int64_t probe = step % 2 == 0 ? id : uniform_int(gen, 0, t.size() - 1);
      const auto [first, mask] = from_values(t, probe);
      tie_cells += std::popcount(mask) > 1 ? 1 : 0;
      std::vector<double> q(static_cast<std::size_t>(na));
      t.read_values(probe, q);
      const Action expected = ValueTable::random_max(q, ValueTable::kTieTolerance, r1);
      mismatches += t.best_action(probe) != first ? 1 : 0;
      mismatches += t.greedy_mask(probe) != mask ? 1 : 0;
      mismatches += t.select_action(probe, r2) != expected ? 1 : 0;
    }
    CHECK(mismatches == 0);
    CHECK(r1() == r2());  // the same number of draws
    if (na > 1) {
      CHECK(tie_cells > 100);
    }
  }
}

TEST_CASE("ValueTable: the greedy mask counts values within 1e-4 of the maximum and not beyond",
          "[planner][value_table]") {
  ValueTable t(grid(2), 4);
  t.update(1, [](CellView c) {
    c.q[0] = 3.0 - 1.5e-4;  // outside the tolerance
    c.q[1] = 3.0 - 0.9e-4;  // inside
    c.q[2] = 3.0;
    c.q[3] = 3.0;  // an exact tie: best_action takes the lower index
  });
  CHECK(t.greedy_mask(1) == 0b1110U);
  CHECK(t.best_action(1) == 2);
  // A later update that breaks the tie is seen at once.
  t.update(1, [](CellView c) { c.q[3] = 3.5; });
  CHECK(t.greedy_mask(1) == 0b1000U);
  CHECK(t.best_action(1) == 3);
  Rng rng = make_rng(1);
  Rng copy = rng;
  CHECK(t.select_action(1, rng) == 3);
  CHECK(rng() == copy());  // no tie: no draw
  // The 64th action is bit 63.
  ValueTable wide(grid(2), 64);
  wide.update(0, [](CellView c) { c.q[63] = 1.0; });
  CHECK(wide.greedy_mask(0) == std::uint64_t{1} << 63U);
  CHECK(wide.best_action(0) == 63);
  CHECK(wide.select_action(0, rng) == 63);
}

TEST_CASE("ValueTable: untouched cells report the greedy actions of their initial values",
          "[planner][value_table]") {
  const ValueTableConfig cfg{0.0, 0.01, 42, 1};
  ValueTable t(grid(50), 5, cfg);
  ValueTable touched(grid(50), 5, cfg);
  touched.update(0, [](CellView) {});  // allocates the page holding every cell below
  for (std::int64_t id = 0; id < 200; ++id) {
    const auto [first, mask] = from_values(t, id);
    REQUIRE(t.best_action(id) == first);
    REQUIRE(t.greedy_mask(id) == mask);
    REQUIRE(touched.best_action(id) == first);
    REQUIRE(touched.greedy_mask(id) == mask);
  }
  CHECK(t.allocated_cells() == 0);  // the policy reads never allocate
  ValueTable flat(grid(2), 3);      // constant initial values: all tied
  CHECK(flat.greedy_mask(2) == 0b111U);
  CHECK(flat.best_action(2) == 0);
}

TEST_CASE("ValueTable: an update whose callback throws still republishes the greedy actions",
          "[planner][value_table]") {
  ValueTable t(grid(2), 2);
  CHECK_THROWS_AS(t.update(0,
                           [](CellView c) {
                             c.q[1] = 1.0;
                             throw std::runtime_error("callback failed");
                           }),
                  std::runtime_error);
  CHECK(t.value(0, 1) == 1.0);
  CHECK(t.best_action(0) == 1);
  CHECK(t.greedy_mask(0) == 0b10U);
  CHECK_THROWS_AS(t.best_action(4), std::out_of_range);
  CHECK_THROWS_AS(t.greedy_mask(-1), std::out_of_range);
  Rng rng = make_rng(1);
  CHECK_THROWS_AS(t.select_action(4, rng), std::out_of_range);
}

TEST_CASE("ValueTable: pick_from_mask matches random_max draw for draw", "[planner][value_table]") {
  Rng gen = make_rng(8);
  Rng r1 = make_rng(9);
  Rng r2 = make_rng(9);
  int mismatches = 0;
  for (int i = 0; i < 2000; ++i) {
    std::vector<double> v(static_cast<std::size_t>(uniform_int(gen, 1, 64)));
    for (double& x : v) {
      x = static_cast<double>(uniform_int(gen, 0, 2));
    }
    const std::uint64_t mask = ValueTable::max_mask(v, 0.0);
    mismatches += ValueTable::pick_from_mask(mask, r2) != ValueTable::random_max(v, 0.0, r1);
  }
  CHECK(mismatches == 0);
  CHECK(r1() == r2());
}

TEST_CASE("ValueTable: a copy holds the same cells and summaries and is independent",
          "[planner][value_table][copy]") {
  const ValueTableConfig cfg{0.0, 0.01, 9, 1};
  ValueTable t(grid(40), 3, cfg);  // 1600 cells: two pages
  Rng rng = make_rng(2);
  for (std::int64_t id : {std::int64_t{3}, std::int64_t{1500}}) {
    t.update(id, [&](CellView c) {
      c.q[0] = 1.0;
      c.q[1] = 2.0;
      c.q[2] = 2.0 - 0.5e-4;  // tied with action 1
      c.action_visits[1] = 7;
      c.visits = 12;
      c.epoch = 4;
    });
  }
  const auto cell = [](const ValueTable& table, std::int64_t id) {
    return table.inspect(id, [](const ConstCellView& c) {
      return std::make_pair(
          std::vector<double>(c.q.begin(), c.q.end()),
          std::vector<std::int32_t>{c.action_visits[0], c.action_visits[1], c.action_visits[2],
                                    c.visits, static_cast<std::int32_t>(c.epoch)});
    });
  };
  const ValueTable copy(t);
  CHECK(copy.allocated_cells() == t.allocated_cells());
  CHECK(copy.memory_bytes() == t.memory_bytes());
  for (std::int64_t id : {std::int64_t{3}, std::int64_t{4}, std::int64_t{1500}, std::int64_t{0}}) {
    CAPTURE(id);
    CHECK(cell(copy, id) == cell(t, id));
    CHECK(copy.greedy_mask(id) == t.greedy_mask(id));
    CHECK(copy.best_action(id) == t.best_action(id));
  }
  CHECK(copy.greedy_mask(3) == 0b110U);
  CHECK(cell(copy, 1500).second == std::vector<std::int32_t>{1, 7, 1, 12, 4});

  // Writes to the original do not reach the copy, nor the other way round.
  t.update(3, [](CellView c) { c.q[0] = 5.0; });
  CHECK(copy.value(3, 0) == 1.0);
  CHECK(copy.best_action(3) == 1);
  ValueTable other(copy);
  other.update(1000, [](CellView c) { c.q[2] = 9.0; });
  CHECK(copy.value(1000, 2) == t.value(1000, 2));
  CHECK(other.best_action(1000) == 2);

  // Assignment: a copy or a move of another table of another size.
  ValueTable assigned(grid(2), 1);
  assigned = t;
  CHECK(assigned.size() == 1600);
  CHECK(assigned.num_actions() == 3);
  CHECK(cell(assigned, 3) == cell(t, 3));
  CHECK(assigned.select_action(3, rng) == 0);
  ValueTable moved(grid(2), 1);
  moved = std::move(assigned);
  CHECK(cell(moved, 1500) == cell(t, 1500));
  CHECK(moved.allocated_cells() == t.allocated_cells());
  // An untouched table copies to an untouched table.
  const ValueTable fresh(grid(10), 2, cfg);
  const ValueTable fresh_copy(fresh);
  CHECK(fresh_copy.allocated_cells() == 0);
  CHECK(fresh_copy.value(7, 1) == fresh.value(7, 1));
}

TEST_CASE("ValueTable: a 14-feature grid of 20 bins holds only the cells written",
          "[planner][value_table]") {
  const StateSpace space(std::vector<Axis>(14, Axis{0.0, 1.0, 20}));
  REQUIRE(space.size() == 1'638'400'000'000'000'000);
  const ValueTableConfig cfg{0.0, 0.01, 9, 1};
  ValueTable t(space, 29, cfg);
  const ValueTable same(space, 29, cfg);
  const std::int64_t last = space.size() - 1;
  CHECK(t.value(last, 28) == same.value(last, 28));
  CHECK(t.best_action(last) == same.best_action(last));
  const std::size_t empty_bytes = t.memory_bytes();
  Rng rng = make_rng(3);
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 5000; ++i) {
    ids.push_back(static_cast<std::int64_t>(rng() % static_cast<std::uint64_t>(space.size())));
  }
  for (std::size_t i = 0; i < ids.size(); ++i) {
    t.update(ids[i], [&](CellView c) {
      c.q[i % 29] = 1.0 + static_cast<double>(i);
      ++c.visits;
    });
  }
  const std::set<std::int64_t> distinct(ids.begin(), ids.end());
  CHECK(t.allocated_cells() == static_cast<std::int64_t>(distinct.size()));
  for (std::size_t i = 0; i < ids.size(); ++i) {
    CHECK(t.best_action(ids[i]) == static_cast<Action>(i % 29));
  }
  // Proportional to the cells held: a record of 29 actions and its index slots, well under 1 KB
  // a cell (a page of 1,024 cells per written cell would be ~360 KB each).
  const double per_cell = static_cast<double>(t.memory_bytes() - empty_bytes) / 5000.0;
  CHECK(per_cell > 29 * 12);
  CHECK(per_cell < 1024);
  CHECK(t.value(last, 28) == same.value(last, 28));  // untouched cells keep their initial values
  CHECK(t.evicted_cells() == 0);
}

TEST_CASE("ValueTable: a full table evicts the least recently written sixteenth",
          "[planner][value_table]") {
  const ValueTableConfig cfg{.q_init_lo = 0.0, .q_init_hi = 0.01, .seed = 4, .max_cells = 64};
  ValueTable t(grid(100), 3, cfg);
  const ValueTable fresh(grid(100), 3, cfg);
  for (std::int64_t id = 0; id < 64; ++id) {
    t.update(id, [](CellView c) { c.q[2] = 7.0; });
  }
  CHECK(t.allocated_cells() == 64);
  // Write cells 0..3 again: 4..7 are now the oldest.
  for (std::int64_t id = 0; id < 4; ++id) {
    t.update(id, [](CellView c) { c.q[1] = 9.0; });
  }
  CHECK_FALSE(t.holds(500));
  CHECK(t.holds(4));
  t.update(500, [](CellView c) { c.q[0] = 3.0; });
  CHECK(t.evicted_cells() == 4);  // 64 / 16
  CHECK(t.allocated_cells() == 61);
  CHECK(t.holds(500));
  CHECK_FALSE(t.holds(4));  // evicted
  CHECK(t.holds(0));
  CHECK_THROWS_AS(t.holds(10000), std::out_of_range);
  for (std::int64_t id = 4; id < 8; ++id) {
    CHECK(t.value(id, 2) == fresh.value(id, 2));  // back to the initial values
    CHECK(t.best_action(id) == fresh.best_action(id));
    CHECK(t.greedy_mask(id) == fresh.greedy_mask(id));
  }
  for (std::int64_t id = 0; id < 4; ++id) {
    CHECK(t.value(id, 1) == 9.0);
    CHECK(t.best_action(id) == 1);
  }
  CHECK(t.value(8, 2) == 7.0);
  CHECK(t.best_action(500) == 0);
  // Writing an evicted cell again brings it back from its initial values.
  t.update(5, [](CellView c) { c.q[0] += 1.0; });
  CHECK(t.value(5, 0) == fresh.value(5, 0) + 1.0);
  CHECK(t.value(5, 2) == fresh.value(5, 2));
  // The memory of a capped table stays flat however many cells are written.
  const std::size_t bytes = t.memory_bytes();
  for (std::int64_t id = 1000; id < 9000; ++id) {
    t.update(id, [](CellView c) { c.q[0] = 1.0; });
  }
  CHECK(t.allocated_cells() <= 64);
  CHECK(t.memory_bytes() <= bytes + 64 * 16 * 4);
  CHECK(t.evicted_cells() > 8000 - 64);
  // A save and load keeps the held cells.
  BinaryWriter w;
  t.save(w);
  const std::vector<std::uint8_t> bytes_saved = w.take();
  BinaryReader r(bytes_saved, "test");
  const ValueTable back = t.loaded(r);
  CHECK(back.allocated_cells() == t.allocated_cells());
  CHECK(back.value(8999, 0) == 1.0);
  CHECK(back.value(5, 0) == fresh.value(5, 0));  // evicted long ago
  // A copy keeps the cells and the cap.
  const ValueTable copy(t);
  CHECK(copy.allocated_cells() == t.allocated_cells());
  CHECK(copy.max_cells() == 64);
  CHECK(copy.value(8990, 0) == 1.0);
}
