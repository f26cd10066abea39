// SPDX-License-Identifier: MIT
#include <cstdint>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/planner/value_table.hpp>
#include <rtmba/util/striped_locks.hpp>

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
  CHECK(a.allocated_cells() == 2 * ValueTable::kPageCells);
  CHECK(a.best_action(7000) == 0);
  const ValueTableConfig other{0.0, 0.01, 43, 1};
  CHECK(ValueTable(grid(100), 3, other).value(9999, 2) != a.value(9999, 2));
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
  CHECK(moved.allocated_cells() == 16);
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
  CHECK_THROWS_AS(ValueTable(StateSpace(std::vector<Axis>(4, Axis{0.0, 1.0, 1000})), 2),
                  std::invalid_argument);  // 10^12 cells: more pages than the table allows
  CHECK(t.allocated_cells() == 0);
}
