// SPDX-License-Identifier: MIT
#include <array>
#include <cstdint>
#include <cstring>
#include <map>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/taxi.hpp>
#include <rtmba/util/binary_io.hpp>

using namespace rtmba;
using Catch::Matchers::Contains;

namespace {

State taxi_state(int row, int column, int passenger, int destination) {
  State s(4);
  s << row, column, passenger, destination;
  return s;
}

void require_state(const Taxi& env, int row, int column, int passenger, int destination) {
  CHECK(env.sensation() == taxi_state(row, column, passenger, destination));
}

constexpr Action kNorth = 0;
constexpr Action kSouth = 1;
constexpr Action kEast = 2;
constexpr Action kWest = 3;

std::vector<std::uint8_t> saved(const Taxi& env) {
  BinaryWriter w;
  env.save(w);
  return w.take();
}

void load_all(Taxi& env, const std::vector<std::uint8_t>& bytes) {
  BinaryReader r(bytes, "test");
  env.load(r);
  r.expect_end("environment");
}

}  // namespace

TEST_CASE("Taxi: the reference's map blocks exactly its six interior walls and the edge",
          "[env][taxi]") {
  const GridMap map = Taxi::map();
  // Interior walls between columns 0|1 and 2|3 in rows 0-1, and 1|2 in rows 3-4.
  for (const auto& [row, column] :
       std::vector<std::pair<int, int>>{{0, 0}, {0, 2}, {1, 0}, {1, 2}, {3, 1}, {4, 1}}) {
    CAPTURE(row, column);
    CHECK(map.wall(row, column, GridMove::kEast));
    CHECK(map.wall(row, column + 1, GridMove::kWest));
  }
  int blocked_inside = 0;
  for (int row = 0; row < 5; ++row) {
    for (int column = 0; column < 5; ++column) {
      CHECK(map.wall(row, column, GridMove::kNorth) == (row == 4));
      CHECK(map.wall(row, column, GridMove::kSouth) == (row == 0));
      blocked_inside += (column < 4 && map.wall(row, column, GridMove::kEast)) ? 1 : 0;
      CHECK(map.wall(row, 0, GridMove::kWest));
      CHECK(map.wall(row, 4, GridMove::kEast));
    }
  }
  CHECK(blocked_inside == 6);
}

TEST_CASE("Taxi: moves cost -1 and a wall leaves the taxi in its cell", "[env][taxi]") {
  Taxi env;
  env.set_state(taxi_state(0, 0, 1, 2));
  CHECK(env.apply(kEast) == -1.0);  // the wall between columns 0 and 1
  require_state(env, 0, 0, 1, 2);
  CHECK(env.apply(kNorth) == -1.0);
  require_state(env, 1, 0, 1, 2);
  CHECK(env.apply(kNorth) == -1.0);
  CHECK(env.apply(kEast) == -1.0);  // row 2 has no walls
  require_state(env, 2, 1, 1, 2);
  CHECK(env.apply(kNorth) == -1.0);
  CHECK(env.apply(kEast) == -1.0);  // the wall between columns 1 and 2 in row 3
  require_state(env, 3, 1, 1, 2);
  CHECK(env.apply(kWest) == -1.0);
  CHECK(env.apply(kWest) == -1.0);  // the west edge
  require_state(env, 3, 0, 1, 2);
  env.set_state(taxi_state(4, 4, 1, 2));
  CHECK(env.apply(kNorth) == -1.0);
  CHECK(env.apply(kEast) == -1.0);
  require_state(env, 4, 4, 1, 2);
  CHECK(env.apply(kSouth) == -1.0);
  require_state(env, 3, 4, 1, 2);
  CHECK_FALSE(env.terminal());
}

TEST_CASE("Taxi: pickup and putdown pay -1 and +20 in the right place and -10 elsewhere",
          "[env][taxi]") {
  Taxi env;
  // The passenger waits at landmark 1 (0, 3) for destination 2 (4, 4).
  env.set_state(taxi_state(0, 2, 1, 2));
  CHECK(env.apply(Taxi::kPickup) == -10.0);   // not at the passenger's landmark
  CHECK(env.apply(Taxi::kPutdown) == -10.0);  // no passenger aboard
  require_state(env, 0, 2, 1, 2);
  env.set_state(taxi_state(0, 3, 1, 2));
  CHECK(env.apply(Taxi::kPutdown) == -10.0);  // at a landmark, passenger not aboard
  CHECK(env.apply(Taxi::kPickup) == -1.0);
  require_state(env, 0, 3, 4, 2);
  CHECK(env.apply(Taxi::kPickup) == -10.0);   // already aboard
  CHECK(env.apply(Taxi::kPutdown) == -10.0);  // not the destination
  require_state(env, 0, 3, 4, 2);
  CHECK_FALSE(env.terminal());
  env.set_state(taxi_state(4, 4, 4, 2));
  CHECK(env.apply(Taxi::kPutdown) == 20.0);
  require_state(env, 4, 4, 2, 2);
  CHECK(env.terminal());
  // Landmarks 0 and 3 are (4, 0) and (0, 0).
  env.set_state(taxi_state(4, 0, 0, 3));
  CHECK(env.apply(Taxi::kPickup) == -1.0);
  env.set_state(taxi_state(0, 0, 4, 3));
  CHECK(env.apply(Taxi::kPutdown) == 20.0);
  CHECK(env.terminal());
}

TEST_CASE("Taxi: the deterministic variant never slips and keeps the destination", "[env][taxi]") {
  Taxi env({.stochastic = false, .seed = 5});
  for (int i = 0; i < 200; ++i) {
    env.set_state(taxi_state(4, 0, 0, 1));
    REQUIRE(env.apply(Taxi::kPickup) == -1.0);
    REQUIRE(env.apply(kSouth) == -1.0);
    REQUIRE(env.sensation() == taxi_state(3, 0, 4, 1));
  }
}

TEST_CASE("Taxi: starts are uniform over cells and landmarks with another destination",
          "[env][taxi]") {
  Taxi env({.stochastic = true, .seed = 11});
  constexpr int kN = 20'000;
  std::map<int, int> cells;
  std::array<int, 4> passengers{};
  std::map<std::pair<int, int>, int> pairs;
  for (int i = 0; i < kN; ++i) {
    env.reset();
    const State s = env.sensation();
    REQUIRE(s[2] != s[3]);
    REQUIRE_FALSE(env.terminal());
    ++cells[static_cast<int>(s[0]) * 5 + static_cast<int>(s[1])];
    ++passengers[static_cast<std::size_t>(s[2])];
    ++pairs[{static_cast<int>(s[2]), static_cast<int>(s[3])}];
  }
  REQUIRE(cells.size() == 25);
  for (const auto& [cell, n] : cells) {
    CAPTURE(cell);
    CHECK(n == Approx(kN / 25.0).epsilon(0.15));
  }
  for (const int n : passengers) {
    CHECK(n == Approx(kN / 4.0).epsilon(0.05));
  }
  REQUIRE(pairs.size() == 12);
  for (const auto& [pair, n] : pairs) {
    CHECK(n == Approx(kN / 12.0).epsilon(0.1));
  }
}

TEST_CASE("Taxi: a stochastic move goes as intended 80 percent and 10 to each side",
          "[env][taxi]") {
  Taxi env({.stochastic = true, .seed = 3});
  constexpr int kN = 10'000;
  std::map<std::pair<int, int>, int> north;
  std::map<std::pair<int, int>, int> west;
  for (int i = 0; i < kN; ++i) {
    env.set_state(taxi_state(2, 2, 0, 1));
    env.apply(kNorth);
    ++north[{static_cast<int>(env.sensation()[0]), static_cast<int>(env.sensation()[1])}];
    env.set_state(taxi_state(2, 2, 0, 1));
    env.apply(kWest);
    ++west[{static_cast<int>(env.sensation()[0]), static_cast<int>(env.sensation()[1])}];
  }
  REQUIRE(north.size() == 3);
  CHECK(north[{3, 2}] / double(kN) == Approx(0.8).margin(0.015));
  CHECK(north[{2, 3}] / double(kN) == Approx(0.1).margin(0.01));
  CHECK(north[{2, 1}] / double(kN) == Approx(0.1).margin(0.01));
  REQUIRE(west.size() == 3);
  CHECK(west[{2, 1}] / double(kN) == Approx(0.8).margin(0.015));
  CHECK(west[{3, 2}] / double(kN) == Approx(0.1).margin(0.01));
  CHECK(west[{1, 2}] / double(kN) == Approx(0.1).margin(0.01));
}

TEST_CASE("Taxi: the fickle passenger changes destination on 30 percent of first moves",
          "[env][taxi]") {
  Taxi env({.stochastic = true, .seed = 9});
  constexpr int kN = 10'000;
  std::array<int, 4> destinations{};
  for (int i = 0; i < kN; ++i) {
    env.set_state(taxi_state(4, 4, 2, 0));  // at landmark 2, the passenger's
    REQUIRE(env.apply(Taxi::kPickup) == -1.0);
    env.apply(kSouth);
    const State after_first = env.sensation();
    ++destinations[static_cast<std::size_t>(after_first[3])];
    // Only the first move draws: a second one never changes the destination.
    if (after_first[0] != 4 || after_first[1] != 4) {
      env.apply(kNorth);
      REQUIRE(env.sensation()[3] == after_first[3]);
    }
  }
  // South from (4, 4) moves (to (3, 4)) unless it slips east into the edge (10 percent): then
  // the change stays pending. So 0.9 x 0.3 = 27 percent of first moves change it here.
  CHECK(destinations[0] / double(kN) == Approx(0.73).margin(0.015));
  for (int d = 1; d < 4; ++d) {
    CAPTURE(d);
    CHECK(destinations[static_cast<std::size_t>(d)] / double(kN) == Approx(0.09).margin(0.01));
  }
}

TEST_CASE("Taxi: a move into a wall keeps the destination change pending", "[env][taxi]") {
  // Pickups at (4, 0), then west: into the edge unless it slips south.
  Taxi env({.stochastic = true, .seed = 21});
  constexpr int kN = 10'000;
  int changed = 0;
  int bumped = 0;
  for (int i = 0; i < kN; ++i) {
    env.set_state(taxi_state(4, 0, 0, 1));
    REQUIRE(env.apply(Taxi::kPickup) == -1.0);
    env.apply(kWest);
    if (env.sensation() == taxi_state(4, 0, 4, 1)) {  // it bumped (west or the north edge)
      ++bumped;
      env.apply(kSouth);  // now a move that changes the cell draws, if it moves
      if (env.sensation()[3] != 1) {
        ++changed;
      }
    }
  }
  // West and a slip north both bump (0.8 + 0.1); the slip south moves.
  CHECK(bumped / double(kN) == Approx(0.9).margin(0.015));
  // After the bump, south moves unless it slips west into the edge (a slip east reaches
  // (4, 1)): it moves 0.9 of the time, and the pending change happens with 0.3.
  CHECK(changed / double(bumped) == Approx(0.9 * 0.3).margin(0.015));
}

TEST_CASE("Taxi: with the reference's generator an episode is the reference's", "[env][taxi]") {
  // The reference's own taxi.cc and Random.h, compiled and run with Random(1 + 7) and
  // `Taxi(rng, true)`: six rounds of reset, setSensation to the passenger's landmark, then
  // pickup, north, east, south, west, south, putdown. Rows: row, column, passenger,
  // destination, reward (the first of each round is the start state).
  const std::vector<std::array<int, 5>> expected{
      {0, 1, 0, 1, 0},   {4, 0, 4, 1, -1},  {4, 0, 4, 1, -1},  {4, 1, 4, 1, -1},  {3, 1, 4, 1, -1},
      {3, 0, 4, 1, -1},  {2, 0, 4, 1, -1},  {2, 0, 4, 1, -10}, {4, 0, 3, 2, 0},   {0, 0, 4, 2, -1},
      {1, 0, 4, 1, -1},  {1, 0, 4, 1, -1},  {0, 0, 4, 1, -1},  {0, 0, 4, 1, -1},  {0, 0, 4, 1, -1},
      {0, 0, 4, 1, -10}, {2, 3, 0, 1, 0},   {4, 0, 4, 1, -1},  {4, 0, 4, 1, -1},  {4, 1, 4, 1, -1},
      {3, 1, 4, 1, -1},  {2, 1, 4, 1, -1},  {1, 1, 4, 1, -1},  {1, 1, 4, 1, -10}, {0, 0, 0, 2, 0},
      {4, 0, 4, 2, -1},  {4, 0, 4, 2, -1},  {3, 0, 4, 2, -1},  {3, 1, 4, 2, -1},  {3, 0, 4, 2, -1},
      {2, 0, 4, 2, -1},  {2, 0, 4, 2, -10}, {1, 1, 0, 2, 0},   {4, 0, 4, 2, -1},  {4, 0, 4, 2, -1},
      {4, 1, 4, 2, -1},  {3, 1, 4, 2, -1},  {3, 0, 4, 2, -1},  {2, 0, 4, 2, -1},  {2, 0, 4, 2, -10},
      {2, 0, 3, 1, 0},   {0, 0, 4, 1, -1},  {1, 0, 4, 1, -1},  {2, 0, 4, 1, -1},  {1, 0, 4, 1, -1},
      {1, 0, 4, 1, -1},  {1, 0, 4, 1, -1},  {1, 0, 4, 1, -10}};
  Taxi env({.stochastic = true, .rng = EnvRng::kReference, .seed = 7});
  const std::array<Action, 7> actions{Taxi::kPickup, kNorth, kEast,         kSouth,
                                      kWest,         kSouth, Taxi::kPutdown};
  std::size_t k = 0;
  for (int round = 0; round < 6; ++round) {
    CAPTURE(round);
    if (round > 0) {
      env.reset();
    }
    const auto& start = expected[k++];
    require_state(env, start[0], start[1], start[2], start[3]);
    const auto passenger = static_cast<std::size_t>(start[2]);
    const auto& cell = Taxi::kLandmarkCells[passenger];
    env.set_state(taxi_state(cell.first, cell.second, start[2], start[3]));
    for (const Action a : actions) {
      CAPTURE(k, a);
      const auto& row = expected[k++];
      CHECK(env.apply(a) == row[4]);
      require_state(env, row[0], row[1], row[2], row[3]);
    }
  }
  CHECK(k == expected.size());
}

TEST_CASE("Taxi: no seed experiences, as the reference, and no draws for them", "[env][taxi]") {
  Taxi env({.stochastic = true, .seed = 4});
  Taxi twin({.stochastic = true, .seed = 4});
  CHECK(env.seed_experiences().empty());
  env.reset();
  twin.reset();
  CHECK(env.sensation() == twin.sensation());
}

TEST_CASE("Taxi: bounds rewards actions and state space", "[env][taxi]") {
  const Taxi env;
  CHECK(env.num_actions() == 6);
  const FeatureBounds b = env.bounds();
  CHECK(b.min == taxi_state(0, 0, 0, 0));
  CHECK(b.max == taxi_state(4, 4, 4, 3));
  CHECK(env.reward_range().min == -10.0);
  CHECK(env.reward_range().max == 20.0);
  CHECK(env.max_steps() == 1000);
  const StateSpace space = env.state_space();
  CHECK(space.size() == 5 * 5 * 5 * 4);
  CHECK(space.index(taxi_state(0, 0, 0, 0)) == 0);
  CHECK(space.index(taxi_state(4, 4, 4, 3)) == space.size() - 1);
  CHECK(space.index(taxi_state(0, 0, 0, 1)) == 1);
  CHECK(space.center(space.index(taxi_state(3, 2, 4, 1))) == taxi_state(3, 2, 4, 1));
}

TEST_CASE("Taxi: bad actions states and configs are refused", "[env][taxi]") {
  Taxi env;
  CHECK_THROWS_AS(env.apply(-1), std::out_of_range);
  CHECK_THROWS_WITH(env.apply(6), Contains("action 6 is outside [0, 6)"));
  const State before = env.sensation();
  CHECK_THROWS_WITH(env.set_state(taxi_state(5, 0, 0, 1)), Contains("row is 5"));
  CHECK_THROWS_WITH(env.set_state(taxi_state(0, -1, 0, 1)), Contains("column is -1"));
  CHECK_THROWS_WITH(env.set_state(taxi_state(0, 0, 5, 1)), Contains("passenger is 5"));
  CHECK_THROWS_WITH(env.set_state(taxi_state(0, 0, 0, 4)), Contains("destination is 4"));
  State half = taxi_state(0, 0, 0, 1);
  half[0] = 0.5;
  CHECK_THROWS_WITH(env.set_state(half), Contains("expected a whole number"));
  State three(3);
  three << 0, 0, 0;
  CHECK_THROWS_WITH(env.set_state(three), Contains("3 features, expected 4"));
  CHECK(env.sensation() == before);
  CHECK_THROWS_WITH(Taxi({.max_steps = 0}), Contains("max_steps is 0"));
  CHECK_THROWS_AS(Taxi({.rng = EnvRng::kReference, .seed = 2147483646}), std::invalid_argument);
}

TEST_CASE("Taxi: a loaded copy goes on exactly and a wrong checkpoint is refused", "[env][taxi]") {
  for (const EnvRng kind : {EnvRng::kRtmba, EnvRng::kReference}) {
    const TaxiConfig cfg{.stochastic = true, .rng = kind, .seed = 13};
    Taxi env(cfg);
    env.set_state(taxi_state(4, 4, 2, 0));
    REQUIRE(env.apply(Taxi::kPickup) == -1.0);  // a destination change pending
    const std::vector<std::uint8_t> bytes = saved(env);
    Taxi copy(cfg);
    load_all(copy, bytes);
    CHECK(saved(copy) == bytes);
    for (int t = 0; t < 300; ++t) {
      const Action a = (t * 7 + t / 5) % 6;
      REQUIRE(env.apply(a) == copy.apply(a));
      REQUIRE(env.sensation() == copy.sensation());
      if (env.terminal()) {
        env.reset();
        copy.reset();
      }
    }
  }
  Taxi env({.stochastic = true, .seed = 3});
  const std::vector<std::uint8_t> bytes = saved(env);
  Taxi other({.stochastic = true, .seed = 4});
  const std::vector<std::uint8_t> before = saved(other);
  CHECK_THROWS_WITH(load_all(other, bytes),
                    Contains("Taxi seed is 3 in the checkpoint but 4 in the environment"));
  Taxi deterministic({.stochastic = false, .seed = 3});
  CHECK_THROWS_WITH(load_all(deterministic, bytes),
                    Contains("Taxi stochastic is 1 in the checkpoint but 0"));
  Taxi reference({.stochastic = true, .rng = EnvRng::kReference, .seed = 3});
  CHECK_THROWS_AS(load_all(reference, bytes), CheckpointError);
  // A row of 7 (the features follow the settings and the generator, so patch the last five
  // fields: row, column, passenger, destination as 8 bytes each, then the pending flag).
  std::vector<std::uint8_t> bad = bytes;
  const std::size_t row_at = bad.size() - 1 - 4 * 8;
  const std::int64_t seven = 7;
  std::memcpy(bad.data() + row_at, &seven, sizeof seven);
  Taxi same({.stochastic = true, .seed = 3});
  same.apply(0);
  const std::vector<std::uint8_t> same_before = saved(same);
  CHECK_THROWS_WITH(load_all(same, bad), Contains("Taxi row"));
  CHECK(saved(same) == same_before);
  for (std::size_t n = 0; n < bytes.size(); n += 13) {
    const std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<long>(n));
    CHECK_THROWS_AS(load_all(same, cut), CheckpointError);
  }
  CHECK(saved(same) == same_before);
  CHECK(saved(other) == before);
}
