// SPDX-License-Identifier: MIT
// The Agent contract, run over both agents with the same model and planner: protocol errors,
// refused inputs that change nothing, counters, seeds, moves, derived sizes and bounds. It
// starts threads (ThreadedRTMBA), so it lives in the threaded area.

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/agent/threaded_rtmba.hpp>

#include <threaded/fakes.hpp>

namespace {

using rtmba::Experience;
using rtmba::FeatureBounds;
using rtmba::RewardRange;
using rtmba::SequentialAgent;
using rtmba::SequentialAgentConfig;
using rtmba::State;
using rtmba::ThreadedConfig;
using rtmba::ThreadedRTMBA;
using rtmba::test::FakeModel;
using rtmba::test::kWait;
using rtmba::test::SerialPlanner;
using rtmba::test::st;

// Parts that declare their sizes.
struct SizedModel : FakeModel {
  int features = 1;
  int actions = 3;

  [[nodiscard]] int num_features() const { return features; }

  [[nodiscard]] int num_actions() const { return actions; }
};

struct SizedPlanner : SerialPlanner {
  int features = 1;

  [[nodiscard]] int num_features() const { return features; }

  [[nodiscard]] int num_actions() const { return SerialPlanner::num_actions; }
};

static_assert(rtmba::Model<SizedModel> && rtmba::PlannerFor<SizedPlanner, SizedModel>);

// What differs between the agents, for the template cases: the config type and reading the model.
template <template <class, class> class A>
struct Kind {
  template <class M, class P>
  using Agent = A<M, P>;
};

using Sequential = Kind<SequentialAgent>;
using Threaded = Kind<ThreadedRTMBA>;

template <class K>
using ConfigOf =
    std::conditional_t<std::is_same_v<K, Threaded>, ThreadedConfig, SequentialAgentConfig>;

template <class K>
ConfigOf<K> config(int features = 1, int actions = 3) {
  ConfigOf<K> c;
  c.num_features = features;
  c.num_actions = actions;
  c.seed = 5;
  return c;
}

// The model's experience count once everything is learned.
template <class A>
std::uint64_t learned_count(const A& agent) {
  REQUIRE(agent.wait_learned(kWait));
  if constexpr (requires { agent.model()->count; }) {
    return agent.model()->count;
  } else {
    return agent.model().count;
  }
}

template <class K, class M = FakeModel, class P = SerialPlanner>
typename K::template Agent<M, P> make(ConfigOf<K> c = config<K>(), M m = M{}, P p = P{}) {
  return typename K::template Agent<M, P>(std::move(m), std::move(p), std::move(c));
}

std::vector<Experience> seeds(int n) {
  std::vector<Experience> out;
  for (int i = 0; i < n; ++i) {
    out.push_back(Experience{st(i), 1, static_cast<double>(i), st(i + 1), false});
  }
  return out;
}

}  // namespace

TEMPLATE_TEST_CASE("Agent contract: protocol errors outside an episode",
                   "[threaded][contract]",
                   Sequential,
                   Threaded) {
  auto agent = make<TestType>();
  static_assert(rtmba::Agent<decltype(agent)>);
  CHECK_THROWS_AS(agent.next_action(0.0, st(0.0)), std::logic_error);
  CHECK_THROWS_AS(agent.last_action(0.0), std::logic_error);
  agent.first_action(st(0.0));
  agent.last_action(0.0);
  CHECK_THROWS_AS(agent.next_action(1.0, st(1.0)), std::logic_error);
  CHECK_THROWS_AS(agent.last_action(1.0), std::logic_error);
  CHECK(agent.stats().at("act_calls") == 1.0);
  CHECK(learned_count(agent) == 1);
}

TEMPLATE_TEST_CASE("Agent contract: bad states and rewards are refused and change nothing",
                   "[threaded][contract]",
                   Sequential,
                   Threaded) {
  auto agent = make<TestType>();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  CHECK_THROWS_TYPE_WITH(agent.first_action(st(1.0, 2.0)), std::invalid_argument,
                         Catch::Contains("2 features, expected 1"));
  CHECK_THROWS_TYPE_WITH(agent.first_action(st(nan)), std::invalid_argument,
                         Catch::Contains("feature 0 is nan"));
  CHECK(agent.stats().at("act_calls") == 0.0);
  agent.first_action(st(0.0));
  CHECK_THROWS_TYPE_WITH(agent.next_action(0.0, State(2)), std::invalid_argument,
                         Catch::Contains("expected 1"));
  CHECK_THROWS_TYPE_WITH(agent.next_action(0.0, st(inf)), std::invalid_argument,
                         Catch::Contains("feature 0 is inf"));
  CHECK_THROWS_TYPE_WITH(agent.next_action(nan, st(1.0)), std::invalid_argument,
                         Catch::Contains("reward is nan"));
  CHECK_THROWS_TYPE_WITH(agent.last_action(-inf), std::invalid_argument,
                         Catch::Contains("reward is -inf"));
  std::vector<Experience> bad = seeds(2);
  bad[1].reward = nan;
  CHECK_THROWS_AS(agent.seed(bad), std::invalid_argument);
  CHECK(agent.stats().at("act_calls") == 1.0);
  CHECK(agent.stats().at("experiences_learned") == 0.0);
  // The episode goes on from where it was: rewards 0, 1 in order (FakeModel checks the order).
  agent.next_action(0.0, st(1.0));
  agent.last_action(1.0);
  CHECK(learned_count(agent) == 2);
  CHECK(agent.stats().at("experiences_learned") == 2.0);
}

TEMPLATE_TEST_CASE("Agent contract: counters and seeds after a known sequence",
                   "[threaded][contract]",
                   Sequential,
                   Threaded) {
  FakeModel model;
  model.keep_log = true;
  auto agent = make<TestType>(config<TestType>(), model);
  agent.seed(seeds(3));
  CHECK(learned_count(agent) == 3);  // seeds are learned before the first action
  CHECK(agent.stats().at("experiences_learned") == 3.0);
  CHECK(agent.stats().at("model_versions") >= 1.0);
  agent.first_action(st(0.0));
  for (int i = 1; i <= 4; ++i) {
    agent.next_action(static_cast<double>(2 + i), st(i));
  }
  agent.last_action(7.0);
  CHECK(learned_count(agent) == 8);
  const auto stats = agent.stats();
  CHECK(stats.at("act_calls") == 5.0);
  CHECK(stats.at("experiences_learned") == 8.0);
  CHECK(stats.at("states_out_of_bounds") == 0.0);
  CHECK(stats.at("rewards_out_of_range") == 0.0);
  CHECK(stats.at("model.experiences") >= 3.0);
  CHECK(stats.count("plan_steps") == 1);
  CHECK(stats.count("model_versions") == 1);
}

TEMPLATE_TEST_CASE("Agent contract: a moved agent keeps working",
                   "[threaded][contract]",
                   Sequential,
                   Threaded) {
  auto first = make<TestType>();
  first.first_action(st(0.0));
  first.next_action(0.0, st(1.0));
  auto moved = std::move(first);  // moved in mid-episode (the threaded one is running)
  moved.next_action(1.0, st(2.0));
  moved.last_action(2.0);
  CHECK(learned_count(moved) == 3);
  auto other = make<TestType>();
  other.first_action(st(5.0));
  other = std::move(moved);  // the target's own work is shut down first
  CHECK(other.stats().at("act_calls") == 3.0);
  other.first_action(st(3.0));
  other.last_action(3.0);
  CHECK(learned_count(other) == 4);
  static_assert(!std::is_copy_constructible_v<decltype(other)>);
  static_assert(!std::is_copy_assignable_v<decltype(other)>);
}

TEMPLATE_TEST_CASE("Agent contract: sizes are derived from the parts, disagreements refused",
                   "[threaded][contract]",
                   Sequential,
                   Threaded) {
  const char* name = std::is_same_v<TestType, Threaded> ? "ThreadedRTMBA" : "SequentialAgent";
  CAPTURE(name);
  auto derived = make<TestType, SizedModel, SizedPlanner>(config<TestType>(0, 0));
  derived.first_action(st(0.0));
  CHECK_THROWS_WITH(derived.first_action(st(0.0, 1.0)), Catch::Contains("expected 1"));
  derived.last_action(0.0);
  CHECK(learned_count(derived) == 1);

  CHECK_THROWS_TYPE_WITH(
      (make<TestType, SizedModel, SizedPlanner>(config<TestType>(3, 0))), std::invalid_argument,
      Catch::Equals(std::string(name) + ": config.num_features is 3 but the model has 1 features"));
  CHECK_THROWS_TYPE_WITH((make<TestType, SizedModel, SizedPlanner>(config<TestType>(0, 5))),
                         std::invalid_argument,
                         Catch::Contains("config.num_actions is 5 but the model has 3 actions"));
  SizedPlanner two;
  two.features = 2;
  CHECK_THROWS_TYPE_WITH(
      (make<TestType, SizedModel, SizedPlanner>(config<TestType>(0, 0), SizedModel{}, two)),
      std::invalid_argument, Catch::Contains("the model has 1 features but the planner has 2"));
  SizedModel actions4;
  actions4.actions = 4;
  CHECK_THROWS_TYPE_WITH(
      (make<TestType, SizedModel, SizedPlanner>(config<TestType>(0, 0), actions4)),
      std::invalid_argument, Catch::Contains("the model has 4 actions but the planner has 3"));
  // Parts without the members still need the config's sizes.
  CHECK_THROWS_TYPE_WITH(make<TestType>(config<TestType>(0, 3)), std::invalid_argument,
                         Catch::Contains("num_features is 0"));
}

TEMPLATE_TEST_CASE("Agent contract: inputs outside the bounds are counted, or refused if strict",
                   "[threaded][contract]",
                   Sequential,
                   Threaded) {
  auto c = config<TestType>();
  c.bounds = FeatureBounds{st(-1.0), st(1.0)};
  c.reward_range = RewardRange{-1.0, 0.0};
  SECTION("counted") {
    auto agent = make<TestType>(c);
    agent.first_action(st(2.0));       // out
    agent.next_action(-0.5, st(0.5));  // in, in
    agent.next_action(3.0, st(-1.5));  // out, out
    agent.last_action(-2.0);           // out
    const auto stats = agent.stats();
    CHECK(stats.at("states_out_of_bounds") == 2.0);
    CHECK(stats.at("rewards_out_of_range") == 2.0);
    CHECK(learned_count(agent) == 3);
  }
  SECTION("refused when strict") {
    c.strict_bounds = true;
    auto agent = make<TestType>(c);
    CHECK_THROWS_TYPE_WITH(agent.first_action(st(2.0)), std::invalid_argument,
                           Catch::Contains("state feature 0 is 2, outside its bounds [-1, 1]"));
    agent.first_action(st(0.0));
    CHECK_THROWS_TYPE_WITH(agent.next_action(0.5, st(0.5)), std::invalid_argument,
                           Catch::Contains("reward is 0.5, outside the reward range [-1, 0]"));
    CHECK_THROWS_AS(agent.next_action(0.0, st(-3.0)), std::invalid_argument);
    CHECK_THROWS_AS(agent.last_action(-7.0), std::invalid_argument);
    std::vector<Experience> out_of_bounds{Experience{st(0.0), 0, 0.0, st(9.0), false}};
    CHECK_THROWS_AS(agent.seed(out_of_bounds), std::invalid_argument);
    const auto stats = agent.stats();
    CHECK(stats.at("act_calls") == 1.0);
    CHECK(stats.at("states_out_of_bounds") == 0.0);
    CHECK(stats.at("rewards_out_of_range") == 0.0);
    agent.next_action(0.0, st(0.5));  // the episode goes on from the accepted state
    agent.last_action(0.0);
    CHECK(learned_count(agent) == 2);
  }
  SECTION("malformed bounds are refused at construction") {
    c.bounds = FeatureBounds{st(-1.0, 0.0), st(1.0, 1.0)};
    CHECK_THROWS_TYPE_WITH(make<TestType>(c), std::invalid_argument,
                           Catch::Contains("config.bounds has 2 features, expected 1"));
    c.bounds = FeatureBounds{st(1.0), st(-1.0)};
    CHECK_THROWS_WITH(make<TestType>(c), Catch::Contains("expected min <= max"));
    c.bounds.reset();
    c.reward_range = RewardRange{1.0, 0.0};
    CHECK_THROWS_WITH(make<TestType>(c), Catch::Contains("config.reward_range is [1, 0]"));
  }
}
