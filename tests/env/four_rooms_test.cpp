// SPDX-License-Identifier: MIT
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <map>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/four_rooms.hpp>
#include <rtmba/util/binary_io.hpp>

using namespace rtmba;
using Catch::Matchers::Contains;

namespace {

State cell(int row, int column) {
  State s(2);
  s << row, column;
  return s;
}

constexpr Action kNorth = 0;
constexpr Action kSouth = 1;
constexpr Action kEast = 2;
constexpr Action kWest = 3;

// The cells reachable from (row, column) over the map's moves.
std::set<std::pair<int, int>> reachable(const GridMap& map, int row0, int column0) {
  std::set<std::pair<int, int>> seen{{row0, column0}};
  std::vector<std::pair<int, int>> todo{{row0, column0}};
  while (!todo.empty()) {
    const auto [r, c] = todo.back();
    todo.pop_back();
    for (int m = 0; m < 4; ++m) {
      int row = r;
      int column = c;
      if (map.step(row, column, static_cast<GridMove>(m)) && seen.insert({row, column}).second) {
        todo.emplace_back(row, column);
      }
    }
  }
  return seen;
}

// The fewest deterministic steps from (row, column) to the goal (breadth-first).
int shortest(const GridMap& map, int row0, int column0) {
  std::map<std::pair<int, int>, int> dist{{{row0, column0}, 0}};
  std::vector<std::pair<int, int>> frontier{{row0, column0}};
  while (!frontier.empty()) {
    std::vector<std::pair<int, int>> next;
    for (const auto& [r, c] : frontier) {
      if (r == FourRooms::kGoalRow && c == FourRooms::kGoalColumn) {
        return dist[{r, c}];
      }
      for (int m = 0; m < 4; ++m) {
        int row = r;
        int column = c;
        if (map.step(row, column, static_cast<GridMove>(m)) && !dist.count({row, column})) {
          dist[{row, column}] = dist[{r, c}] + 1;
          next.emplace_back(row, column);
        }
      }
    }
    frontier = std::move(next);
  }
  return -1;
}

std::vector<std::uint8_t> saved(const FourRooms& env) {
  BinaryWriter w;
  env.save(w);
  return w.take();
}

void load_all(FourRooms& env, const std::vector<std::uint8_t>& bytes) {
  BinaryReader r(bytes, "test");
  env.load(r);
  r.expect_end("environment");
}

// The scripted walk of the reference-episode test: to row 8, east through the doorway (8, 5),
// south through (4, 8), then east and south to the goal (1, 10).
Action walk(const State& s) {
  const auto row = static_cast<int>(s[0]);
  const auto column = static_cast<int>(s[1]);
  if (column < 5) {
    return row < 8 ? kNorth : (row > 8 ? kSouth : kEast);
  }
  if (column == 5) {
    return kEast;
  }
  if (row >= 5) {
    return column < 8 ? kEast : (column > 8 ? kWest : kSouth);
  }
  if (row == 4) {
    return kSouth;
  }
  if (column < 10) {
    return kEast;
  }
  return row > 1 ? kSouth : kNorth;
}

}  // namespace

TEST_CASE("FourRooms: the map has four rooms joined by four doorways", "[env][four_rooms]") {
  const GridMap map = FourRooms::map();
  // The doorways and the walls beside them.
  CHECK_FALSE(map.wall(1, 4, GridMove::kEast));
  CHECK_FALSE(map.wall(1, 5, GridMove::kEast));
  CHECK(map.wall(1, 5, GridMove::kNorth));
  CHECK(map.wall(1, 5, GridMove::kSouth));
  CHECK_FALSE(map.wall(8, 4, GridMove::kEast));
  CHECK(map.wall(8, 5, GridMove::kNorth));
  CHECK_FALSE(map.wall(4, 1, GridMove::kNorth));
  CHECK_FALSE(map.wall(5, 1, GridMove::kNorth));
  CHECK(map.wall(5, 1, GridMove::kEast));
  CHECK(map.wall(5, 1, GridMove::kWest));
  CHECK_FALSE(map.wall(3, 8, GridMove::kNorth));
  CHECK_FALSE(map.wall(4, 8, GridMove::kNorth));
  CHECK(map.wall(4, 8, GridMove::kEast));
  CHECK(map.wall(4, 8, GridMove::kWest));
  // Elsewhere the walls hold.
  CHECK(map.wall(3, 4, GridMove::kEast));
  CHECK(map.wall(4, 0, GridMove::kNorth));
  CHECK(map.wall(3, 9, GridMove::kNorth));
  // Rooms of 25, 25, 20 and 30 cells and 4 doorways; the rest of the wall column and rows
  // (11 + 6 + 6 - 4 - 1 cells, counting (4, 5) and (5, 5) once) is out of reach.
  const auto cells = reachable(map, 10, 0);
  CHECK(cells.size() == 25 + 25 + 20 + 30 + 4);
  CHECK(cells.count({FourRooms::kGoalRow, FourRooms::kGoalColumn}) == 1);
  CHECK(cells.count({0, 5}) == 0);
  CHECK(cells.count({5, 0}) == 0);
  CHECK(cells.count({4, 10}) == 0);
  // Shortest paths (counted by hand): from (6, 4) through (8, 5) and (4, 8), 2 + 4 + 7 + 2;
  // from (6, 1) through (5, 1) and (1, 5), 2 + 3 + 9; from (10, 0) either way, 19.
  CHECK(shortest(map, 6, 4) == 15);
  CHECK(shortest(map, 6, 1) == 14);
  CHECK(shortest(map, 10, 0) == 19);
  int fewest = 1000;
  int most = 0;
  for (int row = 6; row <= 10; ++row) {
    for (int column = 0; column <= 4; ++column) {
      fewest = std::min(fewest, shortest(map, row, column));
      most = std::max(most, shortest(map, row, column));
    }
  }
  CHECK(fewest == 13);  // from (8, 4), beside the doorway (8, 5); docs/reference.md#four-rooms
  CHECK(most == 19);
}

TEST_CASE("FourRooms: moves pay -1 and reaching the goal pays 0 and ends the episode",
          "[env][four_rooms]") {
  FourRooms env;
  env.set_state(cell(8, 4));
  CHECK(env.apply(kEast) == -1.0);
  CHECK(env.sensation() == cell(8, 5));
  CHECK(env.apply(kSouth) == -1.0);  // the doorway's walls
  CHECK(env.sensation() == cell(8, 5));
  env.set_state(cell(2, 10));
  CHECK_FALSE(env.terminal());
  CHECK(env.apply(kSouth) == 0.0);
  CHECK(env.sensation() == cell(1, 10));
  CHECK(env.terminal());
  env.set_state(cell(6, 2));
  CHECK(env.apply(kSouth) == -1.0);  // the west half's wall row
  CHECK(env.sensation() == cell(6, 2));
  // The deterministic walk from (6, 1) through the north doors takes 2 + 7 + 7 + 2 steps (the
  // reference's own deterministic run of it takes as many).
  env.set_state(cell(6, 1));
  int steps = 0;
  double total = 0.0;
  while (!env.terminal() && steps < 100) {
    total += env.apply(walk(env.sensation()));
    ++steps;
  }
  CHECK(steps == 18);
  CHECK(total == -17.0);
}

TEST_CASE("FourRooms: starts are uniform over the north-west room", "[env][four_rooms]") {
  FourRooms env({.stochastic = true, .seed = 5});
  constexpr int kN = 25'000;
  std::map<std::pair<int, int>, int> starts;
  for (int i = 0; i < kN; ++i) {
    env.reset();
    ++starts[{static_cast<int>(env.sensation()[0]), static_cast<int>(env.sensation()[1])}];
  }
  REQUIRE(starts.size() == 25);
  for (const auto& [c, n] : starts) {
    CAPTURE(c.first, c.second);
    CHECK(c.first >= 6);
    CHECK(c.second <= 4);
    CHECK(n == Approx(kN / 25.0).epsilon(0.12));
  }
}

TEST_CASE("FourRooms: a stochastic move goes as intended 80 percent and 10 to each side",
          "[env][four_rooms]") {
  FourRooms env({.stochastic = true, .seed = 3});
  constexpr int kN = 10'000;
  std::map<std::pair<int, int>, int> south;
  for (int i = 0; i < kN; ++i) {
    env.set_state(cell(8, 2));
    env.apply(kSouth);
    ++south[{static_cast<int>(env.sensation()[0]), static_cast<int>(env.sensation()[1])}];
  }
  REQUIRE(south.size() == 3);
  CHECK(south[{7, 2}] / double(kN) == Approx(0.8).margin(0.015));
  CHECK(south[{8, 3}] / double(kN) == Approx(0.1).margin(0.01));
  CHECK(south[{8, 1}] / double(kN) == Approx(0.1).margin(0.01));
}

TEST_CASE("FourRooms: with the reference's generator episodes are the reference's",
          "[env][four_rooms]") {
  // The reference's own fourrooms.cc and Random.h, compiled and run with Random(1 + 7) and
  // `FourRooms(rng, true, true, false)` (the runner's stochastic task): three episodes of the
  // walk above, the first from the constructor's start, the others after reset() (starts
  // marked 9). Rows: row, column, reward.
  const std::vector<std::array<int, 3>> expected{
      {6, 1, 9},  {7, 1, -1}, {8, 1, -1},  {8, 2, -1},  {8, 3, -1},  {8, 4, -1},  {9, 4, -1},
      {8, 4, -1}, {8, 5, -1}, {8, 5, -1},  {8, 6, -1},  {7, 6, -1},  {7, 7, -1},  {7, 8, -1},
      {6, 8, -1}, {5, 8, -1}, {4, 8, -1},  {3, 8, -1},  {3, 9, -1},  {3, 10, -1}, {2, 10, -1},
      {1, 10, 0}, {6, 1, 9},  {7, 1, -1},  {8, 1, -1},  {8, 2, -1},  {8, 3, -1},  {7, 3, -1},
      {8, 3, -1}, {8, 4, -1}, {8, 5, -1},  {8, 6, -1},  {8, 7, -1},  {8, 8, -1},  {7, 8, -1},
      {7, 7, -1}, {7, 8, -1}, {7, 9, -1},  {7, 8, -1},  {6, 8, -1},  {5, 8, -1},  {4, 8, -1},
      {3, 8, -1}, {3, 9, -1}, {3, 10, -1}, {2, 10, -1}, {1, 10, 0},  {9, 3, 9},   {8, 3, -1},
      {8, 4, -1}, {8, 5, -1}, {8, 5, -1},  {8, 6, -1},  {9, 6, -1},  {9, 7, -1},  {8, 7, -1},
      {8, 8, -1}, {7, 8, -1}, {6, 8, -1},  {6, 7, -1},  {6, 8, -1},  {5, 8, -1},  {5, 7, -1},
      {5, 8, -1}, {4, 8, -1}, {3, 8, -1},  {3, 9, -1},  {3, 10, -1}, {2, 10, -1}, {1, 10, 0},
  };
  FourRooms env({.stochastic = true, .rng = EnvRng::kReference, .seed = 7});
  std::size_t k = 0;
  for (int episode = 0; episode < 3; ++episode) {
    CAPTURE(episode);
    if (episode > 0) {
      env.reset();
    }
    REQUIRE(expected[k][2] == 9);
    CHECK(env.sensation() == cell(expected[k][0], expected[k][1]));
    ++k;
    while (!env.terminal()) {
      CAPTURE(k);
      REQUIRE(k < expected.size());
      CHECK(env.apply(walk(env.sensation())) == expected[k][2]);
      CHECK(env.sensation() == cell(expected[k][0], expected[k][1]));
      ++k;
    }
  }
  CHECK(k == expected.size());
}

TEST_CASE("FourRooms: no seeds and the reference's bounds rewards and state space",
          "[env][four_rooms]") {
  FourRooms env;
  CHECK(env.seed_experiences().empty());
  CHECK(env.num_actions() == 4);
  CHECK(env.bounds().min == cell(0, 0));
  CHECK(env.bounds().max == cell(10, 10));
  CHECK(env.reward_range().min == -1.0);
  CHECK(env.reward_range().max == 0.0);
  CHECK(env.max_steps() == 1000);
  const StateSpace space = env.state_space();
  CHECK(space.size() == 121);
  CHECK(space.center(space.index(cell(1, 10))) == cell(1, 10));
}

TEST_CASE("FourRooms: bad actions states and configs are refused", "[env][four_rooms]") {
  FourRooms env;
  CHECK_THROWS_WITH(env.apply(-1), Contains("action -1 is outside [0, 4)"));
  const State before = env.sensation();
  CHECK_THROWS_WITH(env.set_state(cell(11, 0)), Contains("row is 11"));
  CHECK_THROWS_WITH(env.set_state(cell(0, -1)), Contains("column is -1"));
  State half = cell(1, 1);
  half[0] = 0.5;
  CHECK_THROWS_WITH(env.set_state(half), Contains("expected a whole number"));
  CHECK(env.sensation() == before);
  CHECK_THROWS_WITH(FourRooms({.max_steps = -5}), Contains("max_steps is -5"));
}

TEST_CASE("FourRooms: a loaded copy goes on exactly and a wrong checkpoint is refused",
          "[env][four_rooms]") {
  for (const EnvRng kind : {EnvRng::kRtmba, EnvRng::kReference}) {
    const FourRoomsConfig cfg{.stochastic = true, .rng = kind, .seed = 13};
    FourRooms env(cfg);
    env.apply(kEast);
    const std::vector<std::uint8_t> bytes = saved(env);
    FourRooms copy(cfg);
    load_all(copy, bytes);
    CHECK(saved(copy) == bytes);
    for (int t = 0; t < 400; ++t) {
      const Action a = walk(env.sensation());
      REQUIRE(env.apply(a) == copy.apply(a));
      REQUIRE(env.sensation() == copy.sensation());
      if (env.terminal()) {
        env.reset();
        copy.reset();
      }
    }
  }
  FourRooms env({.stochastic = true, .seed = 3});
  const std::vector<std::uint8_t> bytes = saved(env);
  FourRooms reference({.stochastic = true, .rng = EnvRng::kReference, .seed = 3});
  const std::vector<std::uint8_t> before = saved(reference);
  CHECK_THROWS_WITH(load_all(reference, bytes),
                    Contains("the rtmba generator in the checkpoint but the reference's"));
  CHECK(saved(reference) == before);
  FourRooms same({.stochastic = true, .seed = 3});
  same.apply(kSouth);
  const std::vector<std::uint8_t> same_before = saved(same);
  std::vector<std::uint8_t> bad = bytes;
  const std::int64_t twelve = 12;  // the last field: the column
  std::memcpy(bad.data() + bad.size() - sizeof twelve, &twelve, sizeof twelve);
  CHECK_THROWS_WITH(load_all(same, bad), Contains("FourRooms column"));
  for (std::size_t n = 0; n < bytes.size(); n += 11) {
    const std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<long>(n));
    CHECK_THROWS_AS(load_all(same, cut), CheckpointError);
  }
  CHECK(saved(same) == same_before);
}
