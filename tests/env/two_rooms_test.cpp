// SPDX-License-Identifier: MIT
#include <array>
#include <cstdint>
#include <cstring>
#include <map>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/two_rooms.hpp>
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

// The cells reachable from the right room (breadth-first over the map's moves).
std::set<std::pair<int, int>> reachable(const GridMap& map) {
  std::set<std::pair<int, int>> seen{{0, 6}};
  std::vector<std::pair<int, int>> todo{{0, 6}};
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

std::vector<std::uint8_t> saved(const TwoRooms& env) {
  BinaryWriter w;
  env.save(w);
  return w.take();
}

void load_all(TwoRooms& env, const std::vector<std::uint8_t>& bytes) {
  BinaryReader r(bytes, "test");
  env.load(r);
  r.expect_end("environment");
}

// The scripted walk of the reference-episode test: to the doorway row, west through the door,
// then to the goal (1, 1).
Action walk(const State& s) {
  const auto row = static_cast<int>(s[0]);
  const auto column = static_cast<int>(s[1]);
  if (column >= 5) {
    return row < 2 ? kNorth : (row > 2 ? kSouth : kWest);
  }
  if (column > 1) {
    return kWest;
  }
  return row > 1 ? kSouth : (row < 1 ? kNorth : kWest);
}

}  // namespace

TEST_CASE("TwoRooms: the map joins the rooms only through the doorway (2 5)", "[env][two_rooms]") {
  const GridMap map = TwoRooms::map();
  for (int row = 0; row < 5; ++row) {
    CAPTURE(row);
    CHECK(map.wall(row, 4, GridMove::kEast) == (row != 2));
    CHECK(map.wall(row, 6, GridMove::kWest) == (row != 2));
  }
  CHECK(map.wall(2, 5, GridMove::kNorth));
  CHECK(map.wall(2, 5, GridMove::kSouth));
  CHECK_FALSE(map.wall(0, 5, GridMove::kNorth));  // the two unreachable cells below the door
  const auto cells = reachable(map);
  CHECK(cells.size() == 5 * 11 - 4);
  for (const int row : {0, 1, 3, 4}) {
    CHECK(cells.count({row, 5}) == 0);
  }
  CHECK(cells.count({1, 1}) == 1);
}

TEST_CASE("TwoRooms: moves pay -1 and reaching the goal pays 0 and ends the episode",
          "[env][two_rooms]") {
  TwoRooms env;
  env.set_state(cell(2, 6));
  CHECK(env.apply(kWest) == -1.0);
  CHECK(env.sensation() == cell(2, 5));
  CHECK(env.apply(kNorth) == -1.0);  // the doorway's walls
  CHECK(env.sensation() == cell(2, 5));
  CHECK(env.apply(kWest) == -1.0);
  CHECK(env.apply(kWest) == -1.0);
  CHECK(env.apply(kWest) == -1.0);
  CHECK(env.sensation() == cell(2, 2));
  CHECK(env.apply(kWest) == -1.0);
  CHECK_FALSE(env.terminal());
  CHECK(env.apply(kSouth) == 0.0);
  CHECK(env.sensation() == cell(1, 1));
  CHECK(env.terminal());
  env.set_state(cell(3, 4));
  CHECK(env.apply(kEast) == -1.0);  // the wall between the rooms
  CHECK(env.sensation() == cell(3, 4));
  env.set_state(cell(4, 10));
  CHECK(env.apply(kNorth) == -1.0);
  CHECK(env.apply(kEast) == -1.0);
  CHECK(env.sensation() == cell(4, 10));
}

TEST_CASE("TwoRooms: starts are uniform over the right room", "[env][two_rooms]") {
  TwoRooms env({.stochastic = true, .seed = 5});
  constexpr int kN = 25'000;
  std::map<std::pair<int, int>, int> starts;
  for (int i = 0; i < kN; ++i) {
    env.reset();
    ++starts[{static_cast<int>(env.sensation()[0]), static_cast<int>(env.sensation()[1])}];
  }
  REQUIRE(starts.size() == 25);
  for (const auto& [c, n] : starts) {
    CAPTURE(c.first, c.second);
    CHECK(c.second >= 6);
    CHECK(n == Approx(kN / 25.0).epsilon(0.12));
  }
}

TEST_CASE("TwoRooms: a stochastic move goes as intended 80 percent and 10 to each side",
          "[env][two_rooms]") {
  TwoRooms env({.stochastic = true, .seed = 3});
  constexpr int kN = 10'000;
  std::map<std::pair<int, int>, int> east;
  for (int i = 0; i < kN; ++i) {
    env.set_state(cell(2, 8));
    env.apply(kEast);
    ++east[{static_cast<int>(env.sensation()[0]), static_cast<int>(env.sensation()[1])}];
  }
  REQUIRE(east.size() == 3);
  CHECK(east[{2, 9}] / double(kN) == Approx(0.8).margin(0.015));
  CHECK(east[{3, 8}] / double(kN) == Approx(0.1).margin(0.01));
  CHECK(east[{1, 8}] / double(kN) == Approx(0.1).margin(0.01));
}

TEST_CASE("TwoRooms: an action delay applies each action delay steps later and pays 0 before",
          "[env][two_rooms]") {
  TwoRooms env({.stochastic = false, .delay = 2, .seed = 1});
  env.set_state(cell(2, 8));
  CHECK(env.apply(kWest) == 0.0);  // nothing applied yet
  CHECK(env.sensation() == cell(2, 8));
  CHECK(env.apply(kNorth) == 0.0);
  CHECK(env.sensation() == cell(2, 8));
  CHECK(env.apply(kEast) == -1.0);  // applies the west of two steps ago
  CHECK(env.sensation() == cell(2, 7));
  CHECK(env.apply(kEast) == -1.0);  // the north
  CHECK(env.sensation() == cell(3, 7));
  CHECK(env.apply(kEast) == -1.0);
  CHECK(env.sensation() == cell(3, 8));
  env.reset();  // the queue empties again
  const State start = env.sensation();
  CHECK(env.apply(kWest) == 0.0);
  CHECK(env.sensation() == start);
  // set_state keeps the queue [none, west]: the west applies on the second step after it.
  env.set_state(cell(2, 2));
  CHECK(env.apply(kSouth) == 0.0);
  CHECK(env.sensation() == cell(2, 2));
  CHECK(env.apply(kSouth) == -1.0);
  CHECK(env.sensation() == cell(2, 1));
  CHECK(env.apply(kSouth) == 0.0);  // the first south reaches the goal
  CHECK(env.sensation() == cell(1, 1));
  CHECK(env.terminal());
}

TEST_CASE("TwoRooms: two seed experiences as the reference with the env reset after",
          "[env][two_rooms]") {
  TwoRooms env({.stochastic = false, .delay = 3, .seed = 2});
  const std::vector<Experience> seeds = env.seed_experiences();
  REQUIRE(seeds.size() == 2);
  CHECK(seeds[0].state == cell(2, 1));
  CHECK(seeds[0].action == kSouth);
  CHECK(seeds[0].reward == 0.0);
  CHECK(seeds[0].terminal);
  CHECK(seeds[0].next == cell(1, 1));
  CHECK(seeds[1].state == cell(2, 6));
  CHECK(seeds[1].action == kWest);
  CHECK(seeds[1].reward == -1.0);
  CHECK_FALSE(seeds[1].terminal);
  CHECK(seeds[1].next == cell(2, 5));
  // Reset after, with the queue of no actions: the first 3 steps pay 0.
  CHECK(env.sensation()[1] >= 6);
  const State start = env.sensation();
  for (int i = 0; i < 3; ++i) {
    CHECK(env.apply(kWest) == 0.0);
  }
  CHECK(env.sensation() == start);
}

TEST_CASE("TwoRooms: with the reference's generator seeds and an episode are the reference's",
          "[env][two_rooms]") {
  // The reference's own tworooms.cc and Random.h, compiled and run with Random(1 + 7) and
  // `TwoRooms(rng, true, true, 2, false)` (stochastic, delay 2): the start (0, 7), the two
  // seeds (neither slipped), then 60 steps of the walk above from the state after the seeds,
  // with a reset on reaching the goal (marked 9). Rows: row, column, reward.
  const std::vector<std::array<int, 3>> expected{
      {0, 6, 0},   {0, 6, 0},   {0, 6, 0},  {1, 6, -1}, {1, 7, -1}, {2, 7, -1}, {2, 6, -1},
      {3, 6, -1},  {3, 6, -1},  {3, 6, -1}, {2, 6, -1}, {1, 6, -1}, {0, 6, -1}, {0, 6, -1},
      {1, 6, -1},  {2, 6, -1},  {3, 6, -1}, {4, 6, -1}, {4, 6, -1}, {3, 6, -1}, {2, 6, -1},
      {1, 6, -1},  {0, 6, -1},  {0, 6, -1}, {1, 6, -1}, {2, 6, -1}, {3, 6, -1}, {4, 6, -1},
      {4, 6, -1},  {3, 6, -1},  {2, 6, -1}, {2, 5, -1}, {2, 5, -1}, {2, 5, -1}, {2, 4, -1},
      {2, 3, -1},  {2, 2, -1},  {2, 1, -1}, {2, 0, -1}, {2, 0, -1}, {1, 0, -1}, {0, 0, -1},
      {0, 0, -1},  {0, 0, -1},  {1, 0, -1}, {2, 0, -1}, {3, 0, -1}, {3, 0, -1}, {3, 0, -1},
      {2, 0, -1},  {2, 1, -1},  {1, 1, 0},  {4, 10, 9}, {4, 10, 0}, {4, 10, 0}, {3, 10, -1},
      {2, 10, -1}, {1, 10, -1}, {1, 9, -1}, {1, 8, -1}, {2, 8, -1}, {2, 7, -1}};
  TwoRooms env({.stochastic = true, .delay = 2, .rng = EnvRng::kReference, .seed = 7});
  CHECK(env.sensation() == cell(0, 7));
  const std::vector<Experience> seeds = env.seed_experiences();
  REQUIRE(seeds.size() == 2);
  CHECK(seeds[0].next == cell(1, 1));
  CHECK(seeds[0].terminal);
  CHECK(seeds[1].next == cell(2, 5));
  std::size_t k = 0;
  CHECK(env.sensation() == cell(expected[k][0], expected[k][1]));
  ++k;
  for (int step = 0; step < 60; ++step) {
    CAPTURE(step, k);
    const double r = env.apply(walk(env.sensation()));
    CHECK(r == expected[k][2]);
    CHECK(env.sensation() == cell(expected[k][0], expected[k][1]));
    ++k;
    if (env.terminal()) {
      env.reset();
      CHECK(expected[k][2] == 9);
      CHECK(env.sensation() == cell(expected[k][0], expected[k][1]));
      ++k;
    }
  }
  CHECK(k == expected.size());
}

TEST_CASE("TwoRooms: bounds rewards actions and state space", "[env][two_rooms]") {
  const TwoRooms env;
  CHECK(env.num_actions() == 4);
  CHECK(env.bounds().min == cell(0, 0));
  CHECK(env.bounds().max == cell(5, 10));  // the reference's 5, one above the last row
  CHECK(env.reward_range().min == -1.0);
  CHECK(env.reward_range().max == 0.0);
  CHECK(env.max_steps() == 1000);
  const StateSpace space = env.state_space();
  CHECK(space.size() == 6 * 11);
  CHECK(space.index(cell(0, 1)) == 1);
  CHECK(space.center(space.index(cell(4, 9))) == cell(4, 9));
}

TEST_CASE("TwoRooms: bad actions states and configs are refused", "[env][two_rooms]") {
  TwoRooms env;
  CHECK_THROWS_WITH(env.apply(4), Contains("action 4 is outside [0, 4)"));
  const State before = env.sensation();
  CHECK_THROWS_WITH(env.set_state(cell(5, 0)), Contains("row is 5"));
  CHECK_THROWS_WITH(env.set_state(cell(0, 11)), Contains("column is 11"));
  State half = cell(1, 1);
  half[1] = 1.25;
  CHECK_THROWS_WITH(env.set_state(half), Contains("expected a whole number"));
  CHECK(env.sensation() == before);
  CHECK_THROWS_WITH(TwoRooms({.delay = -1}), Contains("delay is -1"));
  CHECK_THROWS_WITH(TwoRooms({.delay = 10'001}), Contains("delay is 10001"));
  CHECK_THROWS_WITH(TwoRooms({.max_steps = 0}), Contains("max_steps is 0"));
}

TEST_CASE("TwoRooms: a loaded copy goes on exactly and a wrong checkpoint is refused",
          "[env][two_rooms]") {
  for (const EnvRng kind : {EnvRng::kRtmba, EnvRng::kReference}) {
    const TwoRoomsConfig cfg{.stochastic = true, .delay = 3, .rng = kind, .seed = 13};
    TwoRooms env(cfg);
    static_cast<void>(env.seed_experiences());
    env.apply(kWest);
    env.apply(kNorth);  // two of three delayed actions pending
    const std::vector<std::uint8_t> bytes = saved(env);
    TwoRooms copy(cfg);
    load_all(copy, bytes);
    CHECK(saved(copy) == bytes);
    for (int t = 0; t < 400; ++t) {
      const Action a = (t / 3 + t / 11) % 4;
      REQUIRE(env.apply(a) == copy.apply(a));
      REQUIRE(env.sensation() == copy.sensation());
      if (env.terminal()) {
        env.reset();
        copy.reset();
      }
    }
  }
  TwoRooms env({.stochastic = true, .delay = 1, .seed = 3});
  const std::vector<std::uint8_t> bytes = saved(env);
  TwoRooms other({.stochastic = true, .delay = 2, .seed = 3});
  const std::vector<std::uint8_t> before = saved(other);
  CHECK_THROWS_WITH(load_all(other, bytes),
                    Contains("TwoRooms delay is 1 in the checkpoint but 2 in the environment"));
  CHECK(saved(other) == before);
  TwoRooms same({.stochastic = true, .delay = 1, .seed = 3});
  same.apply(kEast);
  const std::vector<std::uint8_t> same_before = saved(same);
  std::vector<std::uint8_t> bad = bytes;
  const std::int64_t five = 5;  // the last field: the one delayed action
  std::memcpy(bad.data() + bad.size() - sizeof five, &five, sizeof five);
  CHECK_THROWS_WITH(load_all(same, bad), Contains("TwoRooms delayed action"));
  for (std::size_t n = 0; n < bytes.size(); n += 11) {
    const std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<long>(n));
    CHECK_THROWS_AS(load_all(same, cut), CheckpointError);
  }
  CHECK(saved(same) == same_before);
}
