// SPDX-License-Identifier: MIT
// Learning-accuracy tests of RandomForest on transitions of the real environments (issue 3).
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/car_velocity.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/util/random.hpp>

#include "support/transitions.hpp"

namespace {

using rtmba::Action;
using rtmba::Experience;
using rtmba::State;
using rtmba::test::mountain_car_transitions;

// Random car states with the pedals as the environment leaves them (one pedal pressed, in 0.1
// steps), random actions, one step each.
std::vector<Experience> car_transitions(int n, std::uint64_t seed) {
  rtmba::CarVelocity env;
  rtmba::Rng rng = rtmba::make_rng(seed);
  std::vector<Experience> out;
  for (int i = 0; i < n; ++i) {
    State s(4);
    s[0] = rtmba::uniform(rng, 0.0, 12.0);
    s[1] = rtmba::uniform(rng, 0.0, 12.0);
    if (rtmba::bernoulli(rng, 0.5)) {
      s[2] = 0.1 * static_cast<double>(rtmba::uniform_int(rng, 0, 4));
      s[3] = 0.0;
    } else {
      s[2] = 0.0;
      s[3] = 0.1 * static_cast<double>(rtmba::uniform_int(rng, 0, 10));
    }
    const auto a = static_cast<Action>(rtmba::uniform_index(rng, 5));
    env.set_state(s);
    Experience e;
    e.state = s;
    e.action = a;
    e.reward = env.apply(a);
    e.next = env.sensation();
    e.terminal = env.terminal();
    out.push_back(e);
  }
  return out;
}

State expected_next(const rtmba::Prediction& p) {
  State m = State::Zero(p.outcomes.front().next.size());
  for (const auto& t : p.outcomes) {
    m += t.probability * t.next;
  }
  return m;
}

}  // namespace

TEST_CASE("RandomForest: learns Mountain Car to one planning bin from 2000 random transitions",
          "[model][forest][slow]") {
  rtmba::MountainCar env;
  const auto train = mountain_car_transitions(2000, 11);
  const auto test = mountain_car_transitions(1000, 12);
  rtmba::RandomForest model(2, 3, env.bounds(), env.reward_range());
  model.update(train);
  const rtmba::FeatureBounds b = env.bounds();
  const double bin_x = (b.max[0] - b.min[0]) / 100.0;
  const double bin_v = (b.max[1] - b.min[1]) / 100.0;
  int next_ok = 0;
  int non_terminal = 0;
  int reward_ok = 0;
  int term_ok = 0;
  for (const Experience& e : test) {
    const rtmba::Prediction p = model.predict(e.state, e.action);
    REQUIRE(p.known);
    reward_ok += std::abs(p.reward - e.reward) < 0.5 ? 1 : 0;
    term_ok += (p.termination >= 0.5) == e.terminal ? 1 : 0;
    if (!e.terminal) {
      ++non_terminal;
      const State m = expected_next(p);
      next_ok +=
          (std::abs(m[0] - e.next[0]) <= bin_x && std::abs(m[1] - e.next[1]) <= bin_v) ? 1 : 0;
    }
  }
  CAPTURE(next_ok, non_terminal, reward_ok, term_ok);
  CHECK(next_ok >= 0.95 * non_terminal);
  CHECK(reward_ok >= 990);
  CHECK(term_ok >= 990);
}

TEST_CASE("RandomForest: learns Mountain Car to one planning bin when fed 10 experiences at a time",
          "[model][forest][slow]") {
  rtmba::MountainCar env;
  const auto train = mountain_car_transitions(2000, 11);
  const auto test = mountain_car_transitions(1000, 12);
  rtmba::RandomForest model(2, 3, env.bounds(), env.reward_range());
  for (std::size_t i = 0; i < train.size(); i += 10) {
    model.update(std::span<const Experience>(train).subspan(i, 10));
  }
  const rtmba::FeatureBounds b = env.bounds();
  int next_ok = 0;
  int non_terminal = 0;
  int reward_ok = 0;
  int term_ok = 0;
  for (const Experience& e : test) {
    const rtmba::Prediction p = model.predict(e.state, e.action);
    reward_ok += std::abs(p.reward - e.reward) < 0.5 ? 1 : 0;
    term_ok += (p.termination >= 0.5) == e.terminal ? 1 : 0;
    if (!e.terminal) {
      ++non_terminal;
      const State m = expected_next(p);
      next_ok += (std::abs(m[0] - e.next[0]) <= (b.max[0] - b.min[0]) / 100.0 &&
                  std::abs(m[1] - e.next[1]) <= (b.max[1] - b.min[1]) / 100.0)
                     ? 1
                     : 0;
    }
  }
  CAPTURE(next_ok, non_terminal, reward_ok, term_ok);
  CHECK(next_ok >= 0.95 * non_terminal);
  CHECK(reward_ok >= 990);
  CHECK(term_ok >= 990);
}

TEST_CASE("RandomForest: learns the car's velocity change to 0.1 m/s", "[model][forest][slow]") {
  rtmba::CarVelocity env;
  const auto train = car_transitions(2000, 21);
  const auto test = car_transitions(1000, 22);
  rtmba::RandomForest model(4, 5, env.bounds(), env.reward_range());
  model.update(train);
  int ok = 0;
  for (const Experience& e : test) {
    const rtmba::Prediction p = model.predict(e.state, e.action);
    const State m = expected_next(p);
    ok += std::abs(m[1] - e.next[1]) <= 0.1 ? 1 : 0;
  }
  CAPTURE(ok);
  CHECK(ok >= 950);
}
