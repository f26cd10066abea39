// SPDX-License-Identifier: MIT
#include <cmath>
#include <span>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/concepts.hpp>
#include <rtmba/env/car_velocity.hpp>
#include <rtmba/model/known_reward.hpp>
#include <rtmba/model/random_forest.hpp>

#include "support/support.hpp"

using namespace rtmba;
using rtmba::test::car_state;

namespace {

// The car's reward: -10 |v - v*| of the state before the step.
double car_reward(const State& s, Action /*a*/) {
  return -10.0 * std::abs(s[1] - s[0]);
}

}  // namespace

static_assert(Model<KnownReward<RandomForest>>);
static_assert(ReportsChanges<KnownReward<RandomForest>>);

TEST_CASE("KnownReward: planners see the task's reward, the rest is the learned model's",
          "[model][known-reward]") {
  const CarVelocity env;
  RandomForest learned(4, CarVelocity::kNumActions, env.bounds(), env.reward_range(),
                       RandomForestConfig{.seed = 3});
  // Experiences whose learned reward is far from the true one: every reward is -1.
  std::vector<Experience> batch;
  for (int i = 0; i < 20; ++i) {
    Experience e;
    e.state = car_state(7.0, 0.5 * i, 0.0, 0.0);
    e.action = i % CarVelocity::kNumActions;
    e.reward = -1.0;
    e.next = car_state(7.0, 0.5 * i + 0.1, 0.0, 0.0);
    batch.push_back(e);
  }
  RandomForest same = learned;
  KnownReward<RandomForest> known(learned, car_reward);
  KnownReward<RandomForest> passthrough(same);
  REQUIRE(known.knows_reward());
  REQUIRE_FALSE(passthrough.knows_reward());
  CHECK(known.update(batch) == same.update(batch));
  CHECK(passthrough.update(batch));
  CHECK(known.version() == same.version());
  const State s = car_state(7.0, 3.0, 0.0, 0.0);
  const Prediction p = known.predict(s, CarVelocity::kNothing);
  const Prediction q = same.predict(s, CarVelocity::kNothing);
  CHECK(p.reward == -40.0);
  CHECK(q.reward == Approx(-1.0));
  CHECK(passthrough.predict(s, CarVelocity::kNothing).reward == q.reward);
  REQUIRE(p.outcomes.size() == q.outcomes.size());
  for (std::size_t i = 0; i < p.outcomes.size(); ++i) {
    CHECK(p.outcomes[i].next == q.outcomes[i].next);
  }
  CHECK(p.confidence == q.confidence);
  Rng a = make_rng(5);
  Rng b = make_rng(5);
  const Outcome o = known.sample(s, CarVelocity::kThrottleUp, a);
  const Outcome o2 = same.sample(s, CarVelocity::kThrottleUp, b);
  CHECK(o.reward == -40.0);
  CHECK(o.next == o2.next);
  CHECK(known.stats() == same.stats());
}
