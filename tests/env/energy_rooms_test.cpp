// SPDX-License-Identifier: MIT
#include <array>
#include <cstdint>
#include <cstring>
#include <map>
#include <stdexcept>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/energy_rooms.hpp>
#include <rtmba/util/binary_io.hpp>

using namespace rtmba;
using Catch::Matchers::Contains;

namespace {

State at(int row, int column, int energy) {
  State s(3);
  s << row, column, energy;
  return s;
}

constexpr Action kNorth = 0;
constexpr Action kSouth = 1;
constexpr Action kEast = 2;
constexpr Action kWest = 3;

std::vector<std::uint8_t> saved(const EnergyRooms& env) {
  BinaryWriter w;
  env.save(w);
  return w.take();
}

void load_all(EnergyRooms& env, const std::vector<std::uint8_t>& bytes) {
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

TEST_CASE("EnergyRooms: each step uses one unit and pays -1 then -2 once empty",
          "[env][energy_rooms]") {
  EnergyRooms env;
  CHECK(env.sensation()[2] == 10.0);
  env.set_state(at(8, 0, 2));
  CHECK(env.apply(kEast) == -1.0);
  CHECK(env.sensation() == at(8, 1, 1));
  CHECK(env.apply(kEast) == -2.0);  // the energy reaches 0 on this step
  CHECK(env.sensation() == at(8, 2, 0));
  CHECK(env.apply(kWest) == -2.0);  // and stays at 0
  CHECK(env.sensation() == at(8, 1, 0));
  // The goal pays 0 whatever the energy.
  env.set_state(at(2, 10, 0));
  CHECK(env.apply(kSouth) == 0.0);
  CHECK(env.sensation() == at(1, 10, 0));
  CHECK(env.terminal());
  // A move into a wall uses energy too, and a charger refills also when the move is blocked.
  env.set_state(at(6, 2, 5));
  CHECK(env.apply(kSouth) == -1.0);
  CHECK(env.sensation() == at(6, 2, 4));
  env.set_state(at(3, 7, 1));
  CHECK(env.apply(kNorth) == -1.0);  // the east half's wall row above (3, 7)
  CHECK(env.sensation() == at(3, 7, 10));
}

TEST_CASE("EnergyRooms: the four chargers refill to 10 when stepped off, tested before the move",
          "[env][energy_rooms]") {
  EnergyRooms env;
  for (const auto& [row, column] : EnergyRooms::kChargers) {
    CAPTURE(row, column);
    env.set_state(at(row, column, 0));
    CHECK(env.apply(kWest) == -1.0);
    CHECK(env.sensation() == at(row, column - 1, 10));
  }
  // Stepping onto a charger does not refill: the next step off it does.
  env.set_state(at(7, 2, 3));
  CHECK(env.apply(kEast) == -1.0);
  CHECK(env.sensation() == at(7, 3, 2));
  CHECK(env.apply(kEast) == -1.0);
  CHECK(env.sensation() == at(7, 4, 10));
  // A charger sets the energy to 10, also from above (only set_state gets there).
  env.set_state(at(3, 3, 12));
  CHECK(env.apply(kWest) == -1.0);
  CHECK(env.sensation() == at(3, 2, 10));
}

TEST_CASE("EnergyRooms: starts are uniform over the north-west room with energy 10",
          "[env][energy_rooms]") {
  EnergyRooms env({.stochastic = true, .seed = 5});
  constexpr int kN = 25'000;
  std::map<std::pair<int, int>, int> starts;
  for (int i = 0; i < kN; ++i) {
    env.reset();
    const State s = env.sensation();
    REQUIRE(s[2] == 10.0);
    ++starts[{static_cast<int>(s[0]), static_cast<int>(s[1])}];
  }
  REQUIRE(starts.size() == 25);
  for (const auto& [c, n] : starts) {
    CAPTURE(c.first, c.second);
    CHECK(c.first >= 6);
    CHECK(c.second <= 4);
    CHECK(n == Approx(kN / 25.0).epsilon(0.12));
  }
}

TEST_CASE("EnergyRooms: a stochastic step uses energy 80 percent and slips 10 to each side",
          "[env][energy_rooms]") {
  EnergyRooms env({.stochastic = true, .seed = 3});
  constexpr int kN = 10'000;
  int used = 0;
  std::map<std::pair<int, int>, int> north;
  for (int i = 0; i < kN; ++i) {
    env.set_state(at(8, 2, 5));
    env.apply(kNorth);
    const State s = env.sensation();
    used += s[2] == 4.0 ? 1 : 0;
    ++north[{static_cast<int>(s[0]), static_cast<int>(s[1])}];
  }
  CHECK(used / double(kN) == Approx(0.8).margin(0.015));
  REQUIRE(north.size() == 3);
  CHECK(north[{9, 2}] / double(kN) == Approx(0.8).margin(0.015));
  CHECK(north[{8, 3}] / double(kN) == Approx(0.1).margin(0.01));
  CHECK(north[{8, 1}] / double(kN) == Approx(0.1).margin(0.01));
}

TEST_CASE("EnergyRooms: with the reference's generator episodes are the reference's",
          "[env][energy_rooms]") {
  // The reference's own energyrooms.cc and Random.h, compiled and run with Random(1 + 7) and
  // `EnergyRooms(rng, true, true, false)` (the runner's stochastic task): two episodes of the
  // walk to the goal (the second from a charger's cell), the first from the constructor's
  // start, the second after reset() (starts marked 9). Rows: row, column, energy, reward.
  const std::vector<std::array<int, 4>> expected{
      {6, 1, 10, 9},  {7, 1, 9, -1},  {8, 1, 8, -1},  {9, 1, 7, -1}, {8, 1, 6, -1},  {8, 2, 6, -1},
      {7, 2, 5, -1},  {8, 2, 4, -1},  {8, 3, 3, -1},  {8, 4, 2, -1}, {8, 5, 1, -1},  {8, 6, 0, -2},
      {8, 7, 0, -2},  {8, 8, 0, -2},  {7, 8, 0, -2},  {6, 8, 0, -2}, {5, 8, 0, -2},  {4, 8, 0, -2},
      {3, 8, 0, -2},  {2, 8, 0, -2},  {3, 8, 0, -2},  {3, 9, 0, -2}, {3, 10, 0, -2}, {2, 10, 0, -2},
      {1, 10, 0, 0},  {7, 3, 10, 9},  {8, 3, 10, -1}, {8, 4, 9, -1}, {7, 4, 9, -1},  {8, 4, 9, -1},
      {7, 4, 8, -1},  {8, 4, 7, -1},  {7, 4, 6, -1},  {8, 4, 5, -1}, {7, 4, 5, -1},  {8, 4, 4, -1},
      {8, 5, 3, -1},  {8, 6, 2, -1},  {8, 7, 1, -1},  {8, 8, 0, -2}, {7, 8, 0, -2},  {6, 8, 0, -2},
      {5, 8, 0, -2},  {4, 8, 0, -2},  {3, 8, 0, -2},  {4, 8, 0, -2}, {3, 8, 0, -2},  {3, 9, 0, -2},
      {3, 10, 0, -2}, {2, 10, 0, -2}, {1, 10, 0, 0},
  };
  EnergyRooms env({.stochastic = true, .rng = EnvRng::kReference, .seed = 7});
  std::size_t k = 0;
  for (int episode = 0; episode < 2; ++episode) {
    CAPTURE(episode);
    if (episode > 0) {
      env.reset();
    }
    REQUIRE(expected[k][3] == 9);
    CHECK(env.sensation() == at(expected[k][0], expected[k][1], expected[k][2]));
    ++k;
    while (!env.terminal()) {
      CAPTURE(k);
      REQUIRE(k < expected.size());
      CHECK(env.apply(walk(env.sensation())) == expected[k][3]);
      CHECK(env.sensation() == at(expected[k][0], expected[k][1], expected[k][2]));
      ++k;
    }
  }
  CHECK(k == expected.size());
}

TEST_CASE("EnergyRooms: no seeds and the reference's bounds rewards and state space",
          "[env][energy_rooms]") {
  EnergyRooms env;
  CHECK(env.seed_experiences().empty());
  CHECK(env.num_actions() == 4);
  CHECK(env.bounds().min == at(0, 0, 0));
  CHECK(env.bounds().max == at(10, 10, 20));  // the reference's 20 (reachable: 0-10)
  CHECK(env.reward_range().min == -10.0);     // the reference's [-10, 1] (reachable: -2 to 0)
  CHECK(env.reward_range().max == 1.0);
  CHECK(env.max_steps() == 1000);
  const StateSpace space = env.state_space();
  CHECK(space.size() == 11 * 11 * 21);
  CHECK(space.center(space.index(at(1, 10, 7))) == at(1, 10, 7));
}

TEST_CASE("EnergyRooms: bad actions states and configs are refused", "[env][energy_rooms]") {
  EnergyRooms env;
  CHECK_THROWS_WITH(env.apply(4), Contains("action 4 is outside [0, 4)"));
  const State before = env.sensation();
  CHECK_THROWS_WITH(env.set_state(at(11, 0, 1)), Contains("row is 11"));
  CHECK_THROWS_WITH(env.set_state(at(0, 0, 21)), Contains("energy is 21"));
  CHECK_THROWS_WITH(env.set_state(at(0, 0, -1)), Contains("energy is -1"));
  State half = at(1, 1, 1);
  half[2] = 0.5;
  CHECK_THROWS_WITH(env.set_state(half), Contains("expected a whole number"));
  CHECK(env.sensation() == before);
  CHECK_THROWS_WITH(EnergyRooms({.max_steps = 0}), Contains("max_steps is 0"));
}

TEST_CASE("EnergyRooms: a loaded copy goes on exactly and a wrong checkpoint is refused",
          "[env][energy_rooms]") {
  for (const EnvRng kind : {EnvRng::kRtmba, EnvRng::kReference}) {
    const EnergyRoomsConfig cfg{.stochastic = true, .rng = kind, .seed = 13};
    EnergyRooms env(cfg);
    env.apply(kEast);
    const std::vector<std::uint8_t> bytes = saved(env);
    EnergyRooms copy(cfg);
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
  EnergyRooms env({.stochastic = true, .seed = 3});
  const std::vector<std::uint8_t> bytes = saved(env);
  EnergyRooms deterministic({.stochastic = false, .seed = 3});
  CHECK_THROWS_WITH(load_all(deterministic, bytes),
                    Contains("EnergyRooms stochastic is 1 in the checkpoint but 0"));
  EnergyRooms same({.stochastic = true, .seed = 3});
  same.apply(kSouth);
  const std::vector<std::uint8_t> same_before = saved(same);
  std::vector<std::uint8_t> bad = bytes;
  const std::int64_t energy = 21;  // the last field
  std::memcpy(bad.data() + bad.size() - sizeof energy, &energy, sizeof energy);
  CHECK_THROWS_WITH(load_all(same, bad), Contains("EnergyRooms energy"));
  for (std::size_t n = 0; n < bytes.size(); n += 11) {
    const std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<long>(n));
    CHECK_THROWS_AS(load_all(same, cut), CheckpointError);
  }
  CHECK(saved(same) == same_before);
}
