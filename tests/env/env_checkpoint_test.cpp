// SPDX-License-Identifier: MIT
// The environments' save()/load(): a loaded copy goes on exactly as the original (generator,
// episode state, hidden state), a checkpoint of another configuration is refused naming both
// values, a corrupt one is refused and leaves the environment as it was.
#include <cstdint>
#include <cstring>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/car_velocity.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/util/binary_io.hpp>

using namespace rtmba;
using Catch::Matchers::Contains;

namespace {

template <class E>
std::vector<std::uint8_t> saved(const E& env) {
  BinaryWriter w;
  env.save(w);
  return w.take();
}

template <class E>
void load_all(E& env, const std::vector<std::uint8_t>& bytes) {
  BinaryReader r(bytes, "test");
  env.load(r);
  r.expect_end("environment");
}

// Steps both with the same actions over `episodes` episodes of `steps` steps (resets between)
// and requires the same rewards and states.
template <class E>
void require_same_future(E& a, E& b, int episodes, int steps) {
  for (int e = 0; e < episodes; ++e) {
    for (int t = 0; t < steps && !a.terminal(); ++t) {
      const Action act = (t / 7 + e) % a.num_actions();
      REQUIRE(a.apply(act) == b.apply(act));
      REQUIRE(a.sensation() == b.sensation());
      REQUIRE(a.terminal() == b.terminal());
    }
    a.reset();
    b.reset();
    REQUIRE(a.sensation() == b.sensation());
  }
}

}  // namespace

TEST_CASE("MountainCar: a loaded copy goes on exactly (stochastic, with a delay)", "[env]") {
  const MountainCarConfig cfg{.stochastic = true, .delay = 3, .max_steps = 1000, .seed = 11};
  MountainCar env(cfg);
  static_cast<void>(env.seed_experiences());
  for (int t = 0; t < 50; ++t) {
    env.apply(t % 3);
  }
  const std::vector<std::uint8_t> bytes = saved(env);
  MountainCar copy(cfg);  // a fresh one: another generator position and state
  load_all(copy, bytes);
  CHECK(saved(copy) == bytes);
  require_same_future(env, copy, 3, 200);
}

TEST_CASE("MountainCar: a checkpoint of another configuration or out of range is refused",
          "[env]") {
  MountainCar env({.stochastic = true, .seed = 3});
  env.apply(2);
  const std::vector<std::uint8_t> bytes = saved(env);
  MountainCar other({.stochastic = true, .seed = 4});
  const std::vector<std::uint8_t> before = saved(other);
  CHECK_THROWS_WITH(load_all(other, bytes),
                    Contains("MountainCar seed is 3 in the checkpoint but 4 in the environment"));
  CHECK(saved(other) == before);  // unchanged
  MountainCar deterministic({.stochastic = false, .seed = 3});
  CHECK_THROWS_WITH(load_all(deterministic, bytes),
                    Contains("MountainCar stochastic is 1 in the checkpoint but 0"));
  // A position beyond the goal (the position follows the 4 settings and the generator).
  std::vector<std::uint8_t> bad = bytes;
  const std::size_t pos = 1 + 8 + 8 + 8 + kRngStateWords * 8;
  const double far = 5.0;
  std::memcpy(bad.data() + pos, &far, sizeof far);
  MountainCar same({.stochastic = true, .seed = 3});
  const std::vector<std::uint8_t> same_before = saved(same);
  CHECK_THROWS_AS(load_all(same, bad), CheckpointError);
  CHECK(saved(same) == same_before);
  // Every truncation is refused.
  for (std::size_t n = 0; n < bytes.size(); n += 97) {
    const std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<long>(n));
    CHECK_THROWS_AS(load_all(same, cut), CheckpointError);
  }
  CHECK(saved(same) == same_before);
}

TEST_CASE("CarVelocity: a loaded copy goes on exactly (random task, brake lag)", "[env][car]") {
  const CarVelocityConfig cfg{.task = CarTask::kRandom, .brake_lag = true, .seed = 5};
  CarVelocity env(cfg);
  static_cast<void>(env.seed_experiences());
  for (int t = 0; t < 37; ++t) {
    env.apply(t % 5);
  }
  const std::vector<std::uint8_t> bytes = saved(env);
  CarVelocity copy(cfg);
  load_all(copy, bytes);
  CHECK(saved(copy) == bytes);
  CHECK(copy.true_brake() == env.true_brake());
  CHECK(copy.brake_velocity() == env.brake_velocity());
  require_same_future(env, copy, 3, env.max_steps());
}

TEST_CASE("CarVelocity: a checkpoint of another task or seed is refused, naming both values",
          "[env][car]") {
  CarVelocity env({.task = CarTask::kRandom, .seed = 5});
  const std::vector<std::uint8_t> bytes = saved(env);
  CarVelocity up({.task = CarTask::kUp2to7, .seed = 5});
  CHECK_THROWS_WITH(load_all(up, bytes), Contains("CarVelocity task is 2 in the checkpoint but 0"));
  CarVelocity seed({.task = CarTask::kRandom, .seed = 6});
  CHECK_THROWS_WITH(load_all(seed, bytes),
                    Contains("CarVelocity seed is 5 in the checkpoint but 6"));
  CarVelocity lag({.task = CarTask::kRandom, .brake_lag = true, .seed = 5});
  CHECK_THROWS_WITH(load_all(lag, bytes), Contains("CarVelocity brake_lag is 0 in the checkpoint"));
  const std::vector<std::uint8_t> cut(bytes.begin(), bytes.end() - 8);
  CarVelocity same({.task = CarTask::kRandom, .seed = 5});
  same.apply(1);
  const std::vector<std::uint8_t> before = saved(same);
  CHECK_THROWS_AS(load_all(same, cut), CheckpointError);
  CHECK(saved(same) == before);
}
