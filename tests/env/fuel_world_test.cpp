// SPDX-License-Identifier: MIT
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/fuel_world.hpp>
#include <rtmba/util/binary_io.hpp>

using namespace rtmba;
using Catch::Matchers::Contains;

namespace {

State fw_state(double row, double column, double energy) {
  State s(3);
  s << row, column, energy;
  return s;
}

// One step from (row, column, energy) with action `a`: requires the reward and the next state.
void require_step(FuelWorld& env,
                  std::array<int, 3> from,
                  Action a,
                  double reward,
                  std::array<int, 3> to,
                  bool terminal = false) {
  CAPTURE(from[0], from[1], from[2], a);
  env.set_state(fw_state(from[0], from[1], from[2]));
  CHECK(env.apply(a) == reward);
  CHECK(env.sensation() == fw_state(to[0], to[1], to[2]));
  CHECK(env.terminal() == terminal);
}

std::vector<std::uint8_t> saved(const FuelWorld& env) {
  BinaryWriter w;
  env.save(w);
  return w.take();
}

void load_all(FuelWorld& env, const std::vector<std::uint8_t>& bytes) {
  BinaryReader r(bytes, "test");
  env.load(r);
  r.expect_end("environment");
}

}  // namespace

// Expected values below follow the rules of docs/reference.md#fuel-world, worked by hand.
TEST_CASE("FuelWorld: moves, walls and the costs off the stations", "[env][fuel_world]") {
  FuelWorld env;
  require_step(env, {10, 5, 30}, FuelWorld::kNorth, -1.0, {11, 5, 29});
  require_step(env, {10, 5, 30}, FuelWorld::kNorthEast, -1.4, {11, 6, 29});
  require_step(env, {10, 5, 30}, FuelWorld::kEast, -1.0, {10, 6, 29});
  require_step(env, {10, 5, 30}, FuelWorld::kSouthEast, -1.4, {9, 6, 29});
  require_step(env, {10, 5, 30}, FuelWorld::kSouth, -1.0, {9, 5, 29});
  require_step(env, {10, 5, 30}, FuelWorld::kSouthWest, -1.4, {9, 4, 29});
  require_step(env, {10, 5, 30}, FuelWorld::kWest, -1.0, {10, 4, 29});
  require_step(env, {10, 5, 30}, FuelWorld::kNorthWest, -1.4, {11, 4, 29});
  // Walls: the blocked axis stays, the other moves; the cost is the direction's.
  require_step(env, {15, 30, 30}, FuelWorld::kEast, -1.0, {15, 30, 29});
  require_step(env, {15, 30, 30}, FuelWorld::kNorthEast, -1.4, {16, 30, 29});
  require_step(env, {7, 0, 30}, FuelWorld::kSouthWest, -1.4, {6, 0, 29});
}

TEST_CASE("FuelWorld: fuel stations refuel and cost by column", "[env][fuel_world]") {
  FuelWorld low;
  // Row 0: 21 + column mod 5; the step refuels 20 after using 1.
  require_step(low, {0, 8, 30}, FuelWorld::kNorth, -24.0, {1, 8, 49});
  require_step(low, {0, 10, 30}, FuelWorld::kNorthEast, -21.0, {1, 11, 49});
  // Row 20: 18 + column mod 5; north stays on the row. The tank holds 60.
  require_step(low, {20, 8, 30}, FuelWorld::kNorth, -21.0, {20, 8, 49});
  require_step(low, {20, 3, 55}, FuelWorld::kWest, -21.0, {20, 2, 60});
  // Stepping onto a station costs the move; the station's cost comes on the next step.
  require_step(low, {1, 8, 30}, FuelWorld::kSouth, -1.0, {0, 8, 29});
  FuelWorld high({.high_variation = true});
  // Row 0: 13 + 5 (column mod 5); row 20: 10 + 5 (column mod 5).
  require_step(high, {0, 8, 30}, FuelWorld::kNorth, -28.0, {1, 8, 49});
  require_step(high, {0, 5, 30}, FuelWorld::kNorth, -13.0, {1, 5, 49});
  require_step(high, {20, 9, 30}, FuelWorld::kSouth, -30.0, {19, 9, 49});
  // A station with an empty tank refuels before the test for -400.
  require_step(high, {20, 9, 0}, FuelWorld::kSouth, -30.0, {19, 9, 19});
}

TEST_CASE("FuelWorld: the goal and an empty tank end the episode", "[env][fuel_world]") {
  FuelWorld env;
  // The step onto the goal costs the move, as any other.
  require_step(env, {11, 23, 10}, FuelWorld::kEast, -1.0, {11, 24, 9}, true);
  // A terminal state is left as it is, with reward 0.
  CHECK(env.apply(FuelWorld::kWest) == 0.0);
  CHECK(env.sensation() == fw_state(11, 24, 9));
  // Energy 0 to -1: -400, the move still happens.
  require_step(env, {5, 5, 0}, FuelWorld::kWest, -400.0, {5, 4, -1}, true);
  CHECK(env.apply(FuelWorld::kWest) == 0.0);
  CHECK(env.sensation() == fw_state(5, 4, -1));
  // Energy 1 leaves 0: not terminal yet.
  require_step(env, {5, 5, 1}, FuelWorld::kWest, -1.0, {5, 4, 0}, false);
}

TEST_CASE("FuelWorld: starts cover the start ranges uniformly", "[env][fuel_world]") {
  FuelWorld env({.seed = 5});
  std::map<int, int> rows;
  std::map<int, int> columns;
  std::map<int, int> energies;
  constexpr int kResets = 6000;
  for (int i = 0; i < kResets; ++i) {
    env.reset();
    const State s = env.sensation();
    ++rows[static_cast<int>(s[0])];
    ++columns[static_cast<int>(s[1])];
    ++energies[static_cast<int>(s[2])];
    REQUIRE_FALSE(env.terminal());
  }
  REQUIRE(rows.size() == 6);
  REQUIRE(rows.begin()->first == 7);
  REQUIRE(rows.rbegin()->first == 12);
  REQUIRE(columns.size() == 5);
  REQUIRE(columns.begin()->first == 0);
  REQUIRE(columns.rbegin()->first == 4);
  REQUIRE(energies.size() == 5);
  REQUIRE(energies.begin()->first == 14);
  REQUIRE(energies.rbegin()->first == 18);
  for (const auto& [row, n] : rows) {
    CAPTURE(row);
    CHECK(n == Approx(kResets / 6.0).epsilon(0.1));
  }
}

TEST_CASE("FuelWorld: the stochastic move goes sideways 10 % each way", "[env][fuel_world]") {
  for (const EnvRng kind : {EnvRng::kRtmba, EnvRng::kReference}) {
    FuelWorld env({.stochastic = true, .rng = kind, .seed = 17});
    std::map<std::pair<int, int>, int> outcomes;
    constexpr int kDraws = 10000;
    for (int i = 0; i < kDraws; ++i) {
      env.set_state(fw_state(10, 10, 50));
      const double r = env.apply(FuelWorld::kNorth);
      const State s = env.sensation();
      const std::pair<int, int> cell{static_cast<int>(s[0]), static_cast<int>(s[1])};
      ++outcomes[cell];
      // The cost is that of the direction taken: N costs 1, the diagonals 1.4.
      CHECK(r == (cell.second == 10 ? -1.0 : -1.4));
    }
    REQUIRE(outcomes.size() == 3);
    // N with 0.8, NE (the next) and NW (the previous, wrapping from 0 to 7) with 0.1 each.
    CHECK(outcomes[{11, 10}] == Approx(8000).margin(150));
    CHECK(outcomes[{11, 11}] == Approx(1000).margin(100));
    CHECK(outcomes[{11, 9}] == Approx(1000).margin(100));
  }
  // The deterministic variant never slips.
  FuelWorld env;
  for (int i = 0; i < 100; ++i) {
    require_step(env, {10, 10, 50}, FuelWorld::kNorthWest, -1.4, {11, 9, 49});
  }
}

TEST_CASE("FuelWorld: seed experiences show the goal, both fuel rows and an empty tank",
          "[env][fuel_world]") {
  FuelWorld env({.seed = 9});
  const std::vector<Experience> seeds = env.seed_experiences();
  REQUIRE(seeds.size() == 4);
  CHECK(seeds[0].state[0] == FuelWorld::kGoalRow);
  CHECK(seeds[0].state[1] == FuelWorld::kGoalColumn);
  CHECK(seeds[0].reward == 0.0);
  CHECK(seeds[0].terminal);
  CHECK(seeds[0].next == seeds[0].state);
  CHECK(seeds[1].state[0] == 0);
  CHECK(seeds[2].state[0] == FuelWorld::kMaxRow);
  for (int i = 1; i <= 2; ++i) {
    CAPTURE(i);
    CHECK(seeds[i].reward <= -18.0);
    CHECK(seeds[i].next[2] == std::min(seeds[i].state[2] + 19.0, 60.0));
    CHECK_FALSE(seeds[i].terminal);
  }
  CHECK(seeds[3].state[2] == 0);
  CHECK(seeds[3].reward == -400.0);
  CHECK(seeds[3].terminal);
  // Left at a fresh start.
  CHECK_FALSE(env.terminal());
  CHECK(env.sensation()[0] >= 7);
  CHECK(env.sensation()[0] <= 12);
}

// The expected states were produced by compiling the reference's FuelRooms.cc with its Random.h
// (g++ 12) and running `FuelRooms(Random(1 + 1), false, true)`, getSeedings(), then these actions.
TEST_CASE("FuelWorld: with the reference's generator an episode is the reference's",
          "[env][fuel_world]") {
  FuelWorld env({.stochastic = true, .rng = EnvRng::kReference, .seed = 1});
  CHECK(env.sensation() == fw_state(12, 0, 14));
  const std::vector<Experience> seeds = env.seed_experiences();
  REQUIRE(seeds.size() == 4);
  const std::array<std::array<double, 8>, 4> expected_seeds{{
      {11, 24, 29, 5, 0, 11, 24, 29},
      {0, 26, 32, 0, -22, 1, 27, 51},
      {20, 11, 15, 0, -19, 20, 11, 34},
      {15, 18, 0, 1, -400, 16, 19, -1},
  }};
  for (std::size_t i = 0; i < seeds.size(); ++i) {
    CAPTURE(i);
    const auto& x = expected_seeds[i];
    CHECK(seeds[i].state == fw_state(x[0], x[1], x[2]));
    CHECK(seeds[i].action == static_cast<Action>(x[3]));
    CHECK(seeds[i].reward == x[4]);
    CHECK(seeds[i].next == fw_state(x[5], x[6], x[7]));
  }
  CHECK(env.sensation() == fw_state(10, 3, 15));
  const std::vector<Action> actions{0, 1, 2, 3, 4, 5, 6, 7, 0, 0, 0, 0, 0, 0, 0, 0};
  const std::vector<std::array<int, 3>> states{{11, 3, 14}, {11, 4, 13}, {11, 5, 12}, {10, 6, 11},
                                               {9, 7, 10},  {8, 7, 9},   {8, 6, 8},   {9, 5, 7},
                                               {10, 5, 6},  {11, 5, 5},  {12, 5, 4},  {13, 5, 3},
                                               {14, 6, 2},  {15, 6, 1},  {16, 6, 0},  {17, 5, -1}};
  const std::vector<double> rewards{-1, -1, -1, -1.4, -1.4, -1, -1, -1.4,
                                    -1, -1, -1, -1,   -1.4, -1, -1, -400};
  for (std::size_t t = 0; t < actions.size(); ++t) {
    CAPTURE(t);
    CHECK(env.apply(actions[t]) == rewards[t]);
    CHECK(env.sensation() == fw_state(states[t][0], states[t][1], states[t][2]));
    CHECK(env.terminal() == (t + 1 == actions.size()));
  }
  env.reset();
  CHECK(env.sensation() == fw_state(11, 4, 15));
}

TEST_CASE("FuelWorld: set_state refuses what is not a state", "[env][fuel_world]") {
  FuelWorld env;
  const State before = env.sensation();
  CHECK_THROWS_WITH(env.set_state(State(2)), Contains("state has 2 features, expected 3"));
  CHECK_THROWS_WITH(env.set_state(fw_state(21, 0, 10)),
                    "FuelWorld::set_state: row is 21, expected a value in [0, 20]");
  CHECK_THROWS_WITH(env.set_state(fw_state(3, 31, 10)),
                    "FuelWorld::set_state: column is 31, expected a value in [0, 30]");
  CHECK_THROWS_WITH(env.set_state(fw_state(3, 3, -2)),
                    "FuelWorld::set_state: energy is -2, expected a value in [-1, 60]");
  CHECK_THROWS_WITH(env.set_state(fw_state(3, 2.5, 10)), Contains("column is 2.5"));
  CHECK_THROWS_WITH(env.set_state(fw_state(3, 2.5, 10)), Contains("expected an integer"));
  CHECK_THROWS_AS(env.set_state(fw_state(std::numeric_limits<double>::quiet_NaN(), 0, 10)),
                  std::invalid_argument);
  CHECK(env.sensation() == before);
  CHECK_THROWS_AS(env.apply(8), std::out_of_range);
  CHECK_THROWS_AS(env.apply(-1), std::out_of_range);
  CHECK_THROWS_WITH(FuelWorld({.max_steps = 0}), Contains("max_steps is 0"));
}

TEST_CASE("FuelWorld: the state space has one cell per state", "[env][fuel_world]") {
  const FuelWorld env;
  const StateSpace space = env.state_space();
  REQUIRE(space.num_features() == 3);
  CHECK(space.axis(0).bins == 21);
  CHECK(space.axis(1).bins == 31);
  CHECK(space.axis(2).bins == 62);
  CHECK(space.bin(0, 0.0) == 0);
  CHECK(space.bin(0, 20.0) == 20);
  CHECK(space.bin(2, -1.0) == 0);
  CHECK(space.bin(2, 60.0) == 61);
}

TEST_CASE("FuelWorld: a loaded copy goes on exactly; another configuration is refused",
          "[env][fuel_world]") {
  for (const EnvRng kind : {EnvRng::kRtmba, EnvRng::kReference}) {
    const FuelWorldConfig cfg{.stochastic = true, .high_variation = true, .rng = kind, .seed = 4};
    FuelWorld env(cfg);
    static_cast<void>(env.seed_experiences());
    for (int t = 0; t < 7; ++t) {
      env.apply(t % 8);
    }
    const std::vector<std::uint8_t> bytes = saved(env);
    FuelWorld copy(cfg);
    copy.apply(3);
    load_all(copy, bytes);
    CHECK(saved(copy) == bytes);
    for (int t = 0; t < 500; ++t) {
      if (env.terminal()) {
        env.reset();
        copy.reset();
      }
      const Action a = (t / 3) % 8;
      REQUIRE(env.apply(a) == copy.apply(a));
      REQUIRE(env.sensation() == copy.sensation());
    }
  }
  FuelWorld env({.stochastic = true, .seed = 3});
  const std::vector<std::uint8_t> bytes = saved(env);
  FuelWorld other({.stochastic = true, .seed = 4});
  const std::vector<std::uint8_t> before = saved(other);
  CHECK_THROWS_WITH(load_all(other, bytes),
                    Contains("FuelWorld seed is 3 in the checkpoint but 4 in the environment"));
  CHECK(saved(other) == before);
  FuelWorld high({.stochastic = true, .high_variation = true, .seed = 3});
  CHECK_THROWS_WITH(load_all(high, bytes),
                    Contains("FuelWorld high_variation is 0 in the checkpoint but 1"));
  FuelWorld reference({.stochastic = true, .rng = EnvRng::kReference, .seed = 3});
  CHECK_THROWS_WITH(load_all(reference, bytes), Contains("generator"));
  // An energy past the tank's capacity (the last field) is refused and changes nothing.
  std::vector<std::uint8_t> bad = bytes;
  const std::int64_t energy = 61;
  std::memcpy(bad.data() + bad.size() - sizeof energy, &energy, sizeof energy);
  FuelWorld same({.stochastic = true, .seed = 3});
  same.apply(0);
  const std::vector<std::uint8_t> kept = saved(same);
  CHECK_THROWS_WITH(load_all(same, bad), Contains("FuelWorld energy"));
  CHECK(saved(same) == kept);
}
