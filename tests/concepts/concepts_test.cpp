// SPDX-License-Identifier: MIT
// Negative concept tests: types that break one requirement each must not satisfy the concept.
#include <catch2/catch.hpp>

#include <rtmba/concepts.hpp>

using namespace rtmba;

namespace {

struct GoodModel {
  bool update(std::span<const Experience>) { return false; }

  Prediction predict(const State&, Action) const { return {}; }

  Outcome sample(const State&, Action, Rng&) const { return {}; }

  Stats stats() const { return {}; }
};

struct MutatingQuery {  // predict() is not const

  bool update(std::span<const Experience>) { return false; }

  Prediction predict(const State&, Action) { return {}; }

  Outcome sample(const State&, Action, Rng&) const { return {}; }

  Stats stats() const { return {}; }
};

struct NotCopyable : GoodModel {
  NotCopyable() = default;
  NotCopyable(const NotCopyable&) = delete;
  NotCopyable& operator=(const NotCopyable&) = delete;
};

struct GoodPlanner {
  void set_model(std::shared_ptr<const GoodModel>) {}

  void plan_step(const State&, Rng&) {}

  PlanReport plan(const State&, const Budget&, Rng&) { return {}; }

  Action best_action(const State&) const { return 0; }

  Action select_action(const State&, Rng&) const { return 0; }

  void observe(const Experience&) {}

  Stats stats() const { return {}; }
};

struct PlannerWithoutPlanStep {
  void set_model(std::shared_ptr<const GoodModel>) {}

  PlanReport plan(const State&, const Budget&, Rng&) { return {}; }

  Action best_action(const State&) const { return 0; }

  Action select_action(const State&, Rng&) const { return 0; }

  void observe(const Experience&) {}

  Stats stats() const { return {}; }
};

struct ConcurrentPlanner : GoodPlanner {
  static constexpr bool kConcurrentQueries = true;
  static constexpr bool kParallelPlanSteps = true;
};

struct GoodEnv {
  State sensation() const { return State::Zero(2); }

  double apply(Action) { return 0.0; }

  bool terminal() const { return false; }

  void reset() {}

  int num_actions() const { return 3; }

  FeatureBounds bounds() const { return {}; }

  RewardRange reward_range() const { return {}; }

  int max_steps() const { return 10; }

  std::vector<Experience> seed_experiences() { return {}; }
};

struct EnvWithFloatReward : GoodEnv {  // apply() must return double

  float apply(Action) { return 0.0F; }
};

struct GoodAgent {
  void seed(std::span<const Experience>) {}

  Action first_action(const State&) { return 0; }

  Action next_action(double, const State&) { return 0; }

  void last_action(double) {}

  Stats stats() const { return {}; }
};

struct AgentWithoutLastAction {
  void seed(std::span<const Experience>) {}

  Action first_action(const State&) { return 0; }

  Action next_action(double, const State&) { return 0; }

  Stats stats() const { return {}; }
};

}  // namespace

TEST_CASE("concepts: each concept accepts a minimal type and refuses a broken one", "[concepts]") {
  STATIC_REQUIRE(Model<GoodModel>);
  STATIC_REQUIRE_FALSE(Model<MutatingQuery>);
  STATIC_REQUIRE_FALSE(Model<NotCopyable>);
  STATIC_REQUIRE(PlannerFor<GoodPlanner, GoodModel>);
  STATIC_REQUIRE_FALSE(PlannerFor<PlannerWithoutPlanStep, GoodModel>);
  STATIC_REQUIRE_FALSE(PlannerFor<GoodPlanner, MutatingQuery>);
  STATIC_REQUIRE(Environment<GoodEnv>);
  STATIC_REQUIRE_FALSE(Environment<EnvWithFloatReward>);
  STATIC_REQUIRE(Agent<GoodAgent>);
  STATIC_REQUIRE_FALSE(Agent<AgentWithoutLastAction>);
  STATIC_REQUIRE(kConcurrentPlanner<ConcurrentPlanner>);
  STATIC_REQUIRE_FALSE(kConcurrentPlanner<GoodPlanner>);
  STATIC_REQUIRE(kParallelPlanner<ConcurrentPlanner>);
  STATIC_REQUIRE_FALSE(kParallelPlanner<GoodPlanner>);
}

TEST_CASE("types: Budget", "[concepts][types]") {
  REQUIRE_THROWS_AS(Budget{}.iterations.value(), std::bad_optional_access);
  REQUIRE(Budget::seconds(0.1).time->count() == 100000000);
}
