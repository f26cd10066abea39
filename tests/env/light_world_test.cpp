// SPDX-License-Identifier: MIT
#include <array>
#include <cstdint>
#include <cstring>
#include <map>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/light_world.hpp>
#include <rtmba/util/binary_io.hpp>

using namespace rtmba;
using Catch::Matchers::Contains;

namespace {

using Features = std::array<int, 17>;

State lw_state(const Features& f) {
  State s(17);
  for (int i = 0; i < 17; ++i) {
    s[i] = f[static_cast<std::size_t>(i)];
  }
  return s;
}

// Position, key, door and room of the current state.
std::array<int, 5> head(const LightWorld& env) {
  const State s = env.sensation();
  return {static_cast<int>(s[0]), static_cast<int>(s[1]), static_cast<int>(s[2]),
          static_cast<int>(s[3]), static_cast<int>(s[4])};
}

std::vector<std::uint8_t> saved(const LightWorld& env) {
  BinaryWriter w;
  env.save(w);
  return w.take();
}

void load_all(LightWorld& env, const std::vector<std::uint8_t>& bytes) {
  BinaryReader r(bytes, "test");
  env.load(r);
  r.expect_end("environment");
}

// Room 0 (8 x 7, lock at (2, 6), door at (5, 6)) with the agent at (3, 3) and the key at (3, 1):
// key N 10 (same row), E 0, W 10 - 2, S 10; lock N 0 (south of the agent), E 10 - 3, W 0,
// S 10 - 1; the door dark (shut).
constexpr Features kStart{3, 3, 0, 0, 0, 10, 0, 8, 10, 0, 7, 0, 9, 0, 0, 0, 0};

}  // namespace

// Worked by hand from docs/reference.md#light-world.
TEST_CASE("LightWorld: key, lock and door take the agent into the next room",
          "[env][light_world]") {
  LightWorld env;
  env.set_state(lw_state(kStart));
  CHECK(env.sensation() == lw_state(kStart));
  CHECK(env.apply(LightWorld::kWest) == 0.0);
  CHECK(env.sensation() == lw_state({3, 2, 0, 0, 0, 10, 0, 9, 10, 0, 6, 0, 9, 0, 0, 0, 0}));
  env.apply(LightWorld::kPickUp);  // not on the key: nothing
  CHECK(head(env) == std::array<int, 5>{3, 2, 0, 0, 0});
  env.apply(LightWorld::kWest);
  CHECK(env.sensation() == lw_state({3, 1, 0, 0, 0, 10, 10, 10, 10, 0, 5, 0, 9, 0, 0, 0, 0}));
  env.apply(LightWorld::kWest);  // the west wall
  CHECK(head(env) == std::array<int, 5>{3, 1, 0, 0, 0});
  env.apply(LightWorld::kPress);  // not on the lock: nothing
  CHECK(head(env) == std::array<int, 5>{3, 1, 0, 0, 0});
  env.apply(LightWorld::kPickUp);
  CHECK(env.sensation() == lw_state({3, 1, 1, 0, 0, 0, 0, 0, 0, 0, 5, 0, 9, 0, 0, 0, 0}));
  for (int i = 0; i < 5; ++i) {
    env.apply(LightWorld::kEast);
  }
  // Column 5 is the last inside column; the wall cell (3, 6) holds neither lock nor door.
  CHECK(head(env) == std::array<int, 5>{3, 5, 1, 0, 0});
  env.apply(LightWorld::kSouth);
  env.apply(LightWorld::kEast);  // onto the lock in the wall
  CHECK(head(env) == std::array<int, 5>{2, 6, 1, 0, 0});
  CHECK(env.apply(LightWorld::kPress) == 0.0);
  // The door (5, 6) lights up: N 10 - 3, E 10, W 10, S 0.
  CHECK(env.sensation() == lw_state({2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}));
  env.apply(LightWorld::kNorth);  // no moving along the wall
  CHECK(head(env) == std::array<int, 5>{2, 6, 1, 1, 0});
  env.apply(LightWorld::kWest);
  for (int i = 0; i < 3; ++i) {
    env.apply(LightWorld::kNorth);
  }
  env.apply(LightWorld::kNorth);  // row 6 is the last inside row
  CHECK(head(env) == std::array<int, 5>{6, 5, 1, 1, 0});
  env.apply(LightWorld::kSouth);
  CHECK(env.apply(LightWorld::kEast) == 0.0);  // into the open door
  CHECK(head(env) == std::array<int, 5>{5, 6, 1, 1, 0});
  // Through it: reward 10, room 1 at (3, 0) (the reference's entry row), no key, door shut.
  CHECK(env.apply(LightWorld::kEast) == 10.0);
  CHECK(head(env) == std::array<int, 5>{3, 0, 0, 0, 1});
  CHECK_FALSE(env.terminal());
}

TEST_CASE("LightWorld: a shut door and a lock without the key hold the agent",
          "[env][light_world]") {
  LightWorld env;
  // At the lock (2, 6) without the key: pressing does nothing.
  env.set_state(lw_state({2, 5, 0, 0, 0, 9, 0, 6, 0, 10, 9, 0, 10, 0, 0, 0, 0}));
  env.apply(LightWorld::kEast);
  env.apply(LightWorld::kPress);
  CHECK(head(env) == std::array<int, 5>{2, 6, 0, 0, 0});
  // In the doorway (5, 6) with the door shut: east goes nowhere.
  env.set_state(lw_state({5, 6, 1, 0, 0, 0, 0, 0, 0, 0, 10, 10, 7, 0, 0, 0, 0}));
  CHECK(env.apply(LightWorld::kEast) == 0.0);
  CHECK(head(env) == std::array<int, 5>{5, 6, 1, 0, 0});
}

TEST_CASE("LightWorld: the stochastic actions slip 5 % to each side or fail 10 %",
          "[env][light_world]") {
  for (const EnvRng kind : {EnvRng::kRtmba, EnvRng::kReference}) {
    LightWorld env({.stochastic = true, .rng = kind, .seed = 13});
    std::map<std::array<int, 5>, int> moves;
    constexpr int kDraws = 10000;
    for (int i = 0; i < kDraws; ++i) {
      env.set_state(lw_state(kStart));
      env.apply(LightWorld::kNorth);
      ++moves[head(env)];
    }
    REQUIRE(moves.size() == 3);
    CHECK(moves[{4, 3, 0, 0, 0}] == Approx(9000).margin(150));
    CHECK(moves[{3, 4, 0, 0, 0}] == Approx(500).margin(80));
    CHECK(moves[{3, 2, 0, 0, 0}] == Approx(500).margin(80));
    int picked = 0;
    for (int i = 0; i < kDraws; ++i) {
      env.set_state(lw_state({3, 1, 0, 0, 0, 10, 10, 10, 10, 0, 5, 0, 9, 0, 0, 0, 0}));
      env.apply(LightWorld::kPickUp);
      picked += head(env)[2];
    }
    CHECK(picked == Approx(9000).margin(150));
  }
}

TEST_CASE("LightWorld: starts and keys are drawn inside room 0", "[env][light_world]") {
  LightWorld env({.seed = 2});
  std::map<std::pair<int, int>, int> cells;
  for (int i = 0; i < 6000; ++i) {
    env.reset();
    const State s = env.sensation();
    REQUIRE(head(env)[4] == 0);
    REQUIRE(head(env)[2] == 0);
    REQUIRE(head(env)[3] == 0);
    ++cells[{static_cast<int>(s[0]), static_cast<int>(s[1])}];
  }
  CHECK(cells.size() == 30);  // rows 1..6 x columns 1..5
  CHECK(cells.begin()->first == std::pair<int, int>{1, 1});
  CHECK(cells.rbegin()->first == std::pair<int, int>{6, 5});
  CHECK(env.seed_experiences().empty());
  const StateSpace space = env.state_space();
  CHECK(space.size() == 11664);
  // The key's N and E sensors: 0, 1..9 and 10 in three bins.
  for (const int axis : {5, 6}) {
    CHECK(space.bin(axis, 0.0) == 0);
    CHECK(space.bin(axis, 3.0) == 1);
    CHECK(space.bin(axis, 9.0) == 1);
    CHECK(space.bin(axis, 10.0) == 2);
  }
  CHECK(space.bin(0, 8.0) == 8);
  CHECK(space.bin(4, 3.0) == 3);
}

// The expected states were produced by compiling the reference's LightWorld.cc with its Random.h
// (g++ 12) and running LightWorld(Random(1 + 1), true, 4), then these actions.
TEST_CASE("LightWorld: with the reference's generator an episode is the reference's",
          "[env][light_world]") {
  LightWorld env({.stochastic = true, .rng = EnvRng::kReference, .seed = 1});
  CHECK(env.sensation() == lw_state({6, 1, 0, 0, 0, 0, 7, 0, 5, 0, 5, 0, 6, 0, 0, 0, 0}));

  struct Step {
    Action a;
    double reward;
    Features next;
  };

  const std::vector<Step> steps{
      {3, 0, {5, 1, 0, 0, 0, 0, 7, 0, 6, 0, 5, 0, 7, 0, 0, 0, 0}},
      {3, 0, {4, 1, 0, 0, 0, 0, 7, 0, 7, 0, 5, 0, 8, 0, 0, 0, 0}},
      {3, 0, {3, 1, 0, 0, 0, 0, 7, 0, 8, 0, 5, 0, 9, 0, 0, 0, 0}},
      {3, 0, {2, 1, 0, 0, 0, 0, 7, 0, 9, 10, 5, 0, 10, 0, 0, 0, 0}},
      {3, 0, {1, 1, 0, 0, 0, 10, 7, 0, 10, 9, 5, 0, 0, 0, 0, 0, 0}},
      {4, 0, {1, 1, 0, 0, 0, 10, 7, 0, 10, 9, 5, 0, 0, 0, 0, 0, 0}},
      {1, 0, {1, 2, 0, 0, 0, 10, 8, 0, 10, 9, 6, 0, 0, 0, 0, 0, 0}},
      {1, 0, {1, 3, 0, 0, 0, 10, 9, 0, 10, 9, 7, 0, 0, 0, 0, 0, 0}},
      {1, 0, {1, 4, 0, 0, 0, 10, 10, 10, 10, 9, 8, 0, 0, 0, 0, 0, 0}},
      {4, 0, {1, 4, 1, 0, 0, 0, 0, 0, 0, 9, 8, 0, 0, 0, 0, 0, 0}},
      {5, 0, {1, 4, 1, 0, 0, 0, 0, 0, 0, 9, 8, 0, 0, 0, 0, 0, 0}},
      {3, 0, {1, 4, 1, 0, 0, 0, 0, 0, 0, 9, 8, 0, 0, 0, 0, 0, 0}},
      {0, 0, {2, 4, 1, 0, 0, 0, 0, 0, 0, 10, 8, 0, 10, 0, 0, 0, 0}},
      {1, 0, {2, 5, 1, 0, 0, 0, 0, 0, 0, 10, 9, 0, 10, 0, 0, 0, 0}},
      {1, 0, {2, 6, 1, 0, 0, 0, 0, 0, 0, 10, 10, 10, 10, 0, 0, 0, 0}},
      {5, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {0, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {0, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {2, 0, {2, 5, 1, 1, 0, 0, 0, 0, 0, 10, 9, 0, 10, 7, 9, 0, 0}},
      {1, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {0, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {1, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {5, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {0, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {1, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {3, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {0, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {0, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {0, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {0, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {0, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {0, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {0, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {4, 0, {2, 6, 1, 1, 0, 0, 0, 0, 0, 10, 10, 10, 10, 7, 10, 10, 0}},
      {0, 0, {2, 5, 1, 1, 0, 0, 0, 0, 0, 10, 9, 0, 10, 7, 9, 0, 0}},
      {0, 0, {3, 5, 1, 1, 0, 0, 0, 0, 0, 0, 9, 0, 9, 8, 9, 0, 0}},
      {0, 0, {3, 5, 1, 1, 0, 0, 0, 0, 0, 0, 9, 0, 9, 8, 9, 0, 0}},
      {1, 0, {3, 5, 1, 1, 0, 0, 0, 0, 0, 0, 9, 0, 9, 8, 9, 0, 0}},
      {5, 0, {3, 5, 1, 1, 0, 0, 0, 0, 0, 0, 9, 0, 9, 8, 9, 0, 0}},
      {0, 0, {4, 5, 1, 1, 0, 0, 0, 0, 0, 0, 9, 0, 8, 9, 9, 0, 0}},
      {0, 0, {5, 5, 1, 1, 0, 0, 0, 0, 0, 0, 9, 0, 7, 10, 9, 0, 10}},
      {1, 0, {5, 6, 1, 1, 0, 0, 0, 0, 0, 0, 10, 10, 7, 10, 10, 10, 10}},
      {0, 0, {5, 6, 1, 1, 0, 0, 0, 0, 0, 0, 10, 10, 7, 10, 10, 10, 10}},
      {3, 0, {5, 6, 1, 1, 0, 0, 0, 0, 0, 0, 10, 10, 7, 10, 10, 10, 10}},
      {3, 0, {5, 6, 1, 1, 0, 0, 0, 0, 0, 0, 10, 10, 7, 10, 10, 10, 10}},
      {0, 0, {5, 6, 1, 1, 0, 0, 0, 0, 0, 0, 10, 10, 7, 10, 10, 10, 10}},
      {3, 0, {5, 5, 1, 1, 0, 0, 0, 0, 0, 0, 9, 0, 7, 10, 9, 0, 10}},
      {1, 0, {5, 6, 1, 1, 0, 0, 0, 0, 0, 0, 10, 10, 7, 10, 10, 10, 10}},
      {0, 0, {5, 6, 1, 1, 0, 0, 0, 0, 0, 0, 10, 10, 7, 10, 10, 10, 10}},
      {3, 0, {5, 6, 1, 1, 0, 0, 0, 0, 0, 0, 10, 10, 7, 10, 10, 10, 10}},
      {1, 10, {3, 0, 0, 0, 1, 0, 7, 0, 9, 0, 7, 0, 7, 0, 0, 0, 0}},
      {3, 0, {3, 0, 0, 0, 1, 0, 7, 0, 9, 0, 7, 0, 7, 0, 0, 0, 0}},
  };
  for (std::size_t t = 0; t < steps.size(); ++t) {
    CAPTURE(t);
    CHECK(env.apply(steps[t].a) == steps[t].reward);
    CHECK(env.sensation() == lw_state(steps[t].next));
  }
}

TEST_CASE("LightWorld: set_state refuses what is not a state", "[env][light_world]") {
  LightWorld env;
  const State before = env.sensation();
  CHECK_THROWS_WITH(env.set_state(State(16)), Contains("state has 16 features, expected 17"));
  Features f = kStart;
  f[4] = 4;
  CHECK_THROWS_WITH(env.set_state(lw_state(f)),
                    "LightWorld::set_state: room is 4, expected a value in [0, 3]");
  // Room 1 is 6 high.
  CHECK_THROWS_WITH(env.set_state(lw_state({6, 1, 1, 0, 1, 0, 0, 0, 0, 4, 8, 0, 4, 0, 0, 0, 0})),
                    "LightWorld::set_state: row is 6, expected a value in [0, 5]");
  // A lock sensor that does not match the position.
  f = kStart;
  f[10] = 6;
  CHECK_THROWS_WITH(env.set_state(lw_state(f)),
                    "LightWorld::set_state: sensor 10 is 6, expected 7 in that state");
  // Key sensors placing the key in the wall.
  f = kStart;
  f[7] = 7;
  CHECK_THROWS_WITH(env.set_state(lw_state(f)), Contains("the key's column is 0"));
  State half = lw_state(kStart);
  half[0] = 2.5;
  CHECK_THROWS_WITH(env.set_state(half), Contains("expected an integer"));
  CHECK(env.sensation() == before);
  CHECK_THROWS_AS(env.apply(6), std::out_of_range);
  CHECK_THROWS_WITH(LightWorld({.max_steps = 0}), Contains("max_steps is 0"));
}

TEST_CASE("LightWorld: a loaded copy goes on exactly; another configuration is refused",
          "[env][light_world]") {
  for (const EnvRng kind : {EnvRng::kRtmba, EnvRng::kReference}) {
    const LightWorldConfig cfg{.stochastic = true, .rng = kind, .seed = 4};
    LightWorld env(cfg);
    // Through the first door (the steps of the first test) so that room 1's key is drawn.
    env.set_state(lw_state({5, 6, 1, 1, 0, 0, 0, 0, 0, 0, 10, 10, 7, 10, 10, 10, 10}));
    for (int t = 0; t < 20 && head(env)[4] == 0; ++t) {
      env.apply(LightWorld::kEast);
    }
    REQUIRE(head(env)[4] == 1);
    const std::vector<std::uint8_t> bytes = saved(env);
    LightWorld copy(cfg);
    load_all(copy, bytes);
    CHECK(saved(copy) == bytes);
    for (int t = 0; t < 500; ++t) {
      const Action a = (t / 3 + t % 5) % 6;
      REQUIRE(env.apply(a) == copy.apply(a));
      REQUIRE(env.sensation() == copy.sensation());
    }
  }
  LightWorld env({.stochastic = true, .seed = 3});
  const std::vector<std::uint8_t> bytes = saved(env);
  LightWorld other({.stochastic = true, .seed = 4});
  const std::vector<std::uint8_t> before = saved(other);
  CHECK_THROWS_WITH(load_all(other, bytes),
                    Contains("LightWorld seed is 3 in the checkpoint but 4 in the environment"));
  CHECK(saved(other) == before);
  // A key in room 3's wall (the last field, column 0) is refused and changes nothing.
  std::vector<std::uint8_t> bad = bytes;
  const std::int64_t column = 0;
  std::memcpy(bad.data() + bad.size() - sizeof column, &column, sizeof column);
  LightWorld same({.stochastic = true, .seed = 3});
  same.apply(0);
  const std::vector<std::uint8_t> kept = saved(same);
  CHECK_THROWS_WITH(load_all(same, bad), Contains("LightWorld key column"));
  CHECK(saved(same) == kept);
}
