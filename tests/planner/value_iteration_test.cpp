// SPDX-License-Identifier: MIT
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/planner/value_iteration.hpp>

#include "planner/test_models.hpp"

using namespace rtmba;
using rtmba::test::ChainModel;
using rtmba::test::ChainValues;
using rtmba::test::st;
using rtmba::test::TwoArmModel;

namespace {

constexpr double kGamma = 0.9;
constexpr double kExact = 1e-3;

ValueIterationConfig config() {
  ValueIterationConfig cfg;
  cfg.gamma = kGamma;
  cfg.tolerance = 1e-7;
  cfg.seed = 3;
  return cfg;
}

template <class M>
ValueIteration<M> planner_for(M model) {
  ValueIteration<M> vi(M::space(), M::kActions, config());
  vi.set_model(std::make_shared<const M>(model));
  return vi;
}

// A chain model that reports where its last change was, for the re-query tests.
struct ReportingChain : ChainModel {
  std::uint64_t version_ = 0;
  ChangeSet changes_;

  std::uint64_t version() const { return version_; }

  const ChangeSet& last_changes() const { return changes_; }
};

static_assert(Model<ReportingChain> && ReportsChanges<ReportingChain>);

// One cell over [0, 1) whose only action moves far out of bounds with reward 1.
struct EscapingModel {
  static StateSpace space() { return StateSpace({Axis{0.0, 1.0, 1}}); }

  static constexpr int kActions = 1;

  bool update(std::span<const Experience>) { return false; }

  Prediction predict(const State&, Action) const {
    Prediction p;
    p.reward = 1.0;
    p.outcomes.push_back({st(5.0), 1.0});
    return p;
  }

  Outcome sample(const State&, Action, Rng&) const { return {st(5.0), 1.0, false}; }

  Stats stats() const { return {}; }
};

static_assert(Model<EscapingModel>);

}  // namespace

static_assert(PlannerFor<ValueIteration<ChainModel>, ChainModel>);
static_assert(kConcurrentPlanner<ValueIteration<ChainModel>>);
static_assert(!kParallelPlanner<ValueIteration<ChainModel>>);

TEST_CASE("ValueIteration: reaches the hand-computed Q values of the deterministic chain",
          "[planner][vi]") {
  auto vi = planner_for(ChainModel{});
  Rng rng = make_rng(1);
  const PlanReport r = vi.plan(st(0.5), Budget::iterations_only(1000), rng);
  REQUIRE(r.converged);
  const ChainValues want(kGamma, 1.0);
  for (int c = 0; c < 3; ++c) {
    CAPTURE(c);
    CHECK(vi.value(st(c + 0.5), 0) == Approx(want.right(c)).margin(kExact));
    CHECK(vi.value(st(c + 0.5), 1) == Approx(want.stay(kGamma, c)).margin(kExact));
    CHECK(vi.best_action(st(c + 0.5)) == 0);
  }
  CHECK(vi.value(st(0.5), 0) == Approx(0.81).margin(kExact));
  CHECK(vi.value(st(0.5), 1) == Approx(0.729).margin(kExact));
  CHECK(vi.stats().at("states") == 3.0);
}

TEST_CASE("ValueIteration: reaches the hand-computed Q values of the stochastic chain",
          "[planner][vi]") {
  auto vi = planner_for(ChainModel{0.8, 1.0});
  Rng rng = make_rng(1);
  REQUIRE(vi.plan(st(0.5), Budget::iterations_only(1000), rng).converged);
  const ChainValues want(kGamma, 0.8);
  CHECK(want.v[2] == Approx(0.8 / 0.82));
  for (int c = 0; c < 3; ++c) {
    CAPTURE(c);
    CHECK(vi.value(st(c + 0.5), 0) == Approx(want.right(c)).margin(kExact));
    CHECK(vi.value(st(c + 0.5), 1) == Approx(want.stay(kGamma, c)).margin(kExact));
  }
}

TEST_CASE("ValueIteration: two-armed choice values are the expected rewards", "[planner][vi]") {
  auto vi = planner_for(TwoArmModel{0.6, 0.5});
  Rng rng = make_rng(1);
  REQUIRE(vi.plan(st(0.5), Budget::iterations_only(100), rng).converged);
  CHECK(vi.value(st(0.5), 0) == Approx(0.6).margin(kExact));
  CHECK(vi.value(st(0.5), 1) == Approx(0.5).margin(kExact));
  CHECK(vi.best_action(st(0.5)) == 0);
  CHECK(vi.values(st(0.2)) == vi.values(st(0.7)));
}

TEST_CASE(
    "ValueIteration: ties go to the lowest index greedily and to random picks in select_action",
    "[planner][vi]") {
  auto vi = planner_for(TwoArmModel{0.5, 0.5});
  Rng rng = make_rng(1);
  REQUIRE(vi.plan(st(0.5), Budget::iterations_only(100), rng).converged);
  CHECK(vi.best_action(st(0.5)) == 0);
  int picks[2] = {0, 0};
  for (int i = 0; i < 200; ++i) {
    ++picks[vi.select_action(st(0.5), rng)];
  }
  CHECK(picks[0] > 50);
  CHECK(picks[1] > 50);
}

TEST_CASE("ValueIteration: plans only on states reachable from visited ones", "[planner][vi]") {
  auto vi = planner_for(ChainModel{});
  Rng rng = make_rng(1);
  // From cell 2 neither "right" nor "stay" leads back, so cells 0 and 1 are never planned.
  REQUIRE(vi.plan(st(2.5), Budget::iterations_only(1000), rng).converged);
  CHECK(vi.stats().at("states") == 1.0);
  CHECK(vi.value(st(2.5), 0) == Approx(1.0).margin(kExact));
  CHECK(vi.value(st(0.5), 0) < 0.01);  // still its initial value in [0, 0.01)
  // Observing a step from cell 0 makes it (and what it reaches) a planned state.
  vi.observe(Experience{st(0.5), 0, 0.0, st(1.5), false});
  REQUIRE(vi.plan(st(2.5), Budget::iterations_only(1000), rng).converged);
  CHECK(vi.stats().at("states") == 3.0);
  CHECK(vi.value(st(0.5), 0) == Approx(0.81).margin(kExact));
}

TEST_CASE("ValueIteration: a successor out of bounds maps to the state itself", "[planner][vi]") {
  ValueIteration<EscapingModel> vi(EscapingModel::space(), 1, config());
  vi.set_model(std::make_shared<const EscapingModel>());
  Rng rng = make_rng(1);
  REQUIRE(vi.plan(st(0.5), Budget::iterations_only(100000), rng).converged);
  CHECK(vi.value(st(0.5), 0) == Approx(1.0 / (1.0 - kGamma)).margin(kExact));
  CHECK(vi.stats().at("states") == 1.0);
}

TEST_CASE("ValueIteration: re-queries only the cells a one-version change touched",
          "[planner][vi]") {
  ReportingChain m;
  m.version_ = 5;
  ValueIteration<ReportingChain> vi(ReportingChain::space(), 2, config());
  vi.set_model(std::make_shared<const ReportingChain>(m));
  Rng rng = make_rng(1);
  REQUIRE(vi.plan(st(0.5), Budget::iterations_only(1000), rng).converged);
  REQUIRE(vi.stats().at("model_queries") == 6.0);  // 3 cells x 2 actions

  SECTION("same version: nothing is re-queried") {
    vi.set_model(std::make_shared<const ReportingChain>(m));
    REQUIRE(vi.plan(st(0.5), Budget::iterations_only(1000), rng).converged);
    CHECK(vi.stats().at("model_queries") == 6.0);
  }
  SECTION("next version changed near cell 2: only cell 2 is re-queried, values follow") {
    ReportingChain next = m;
    next.version_ = 6;
    next.goal_reward = 2.0;
    next.changes_ = ChangeSet{false, {Region{st(2.2), st(2.4)}}};
    vi.set_model(std::make_shared<const ReportingChain>(next));
    REQUIRE(vi.plan(st(0.5), Budget::iterations_only(1000), rng).converged);
    CHECK(vi.stats().at("model_queries") == 8.0);
    CHECK(vi.value(st(0.5), 0) == Approx(1.62).margin(kExact));
  }
  SECTION("a region on a cell border touches both cells") {
    ReportingChain next = m;
    next.version_ = 6;
    next.changes_ = ChangeSet{false, {Region{st(1.0), st(1.0)}}};
    vi.set_model(std::make_shared<const ReportingChain>(next));
    REQUIRE(vi.plan(st(0.5), Budget::iterations_only(1000), rng).converged);
    CHECK(vi.stats().at("model_queries") == 10.0);
  }
  SECTION("a version jump of two re-queries everything") {
    ReportingChain next = m;
    next.version_ = 7;
    next.changes_ = ChangeSet{false, {}};
    vi.set_model(std::make_shared<const ReportingChain>(next));
    REQUIRE(vi.plan(st(0.5), Budget::iterations_only(1000), rng).converged);
    CHECK(vi.stats().at("model_queries") == 12.0);
  }
  SECTION("a change marked all re-queries everything") {
    ReportingChain next = m;
    next.version_ = 6;
    next.changes_ = ChangeSet{true, {}};
    vi.set_model(std::make_shared<const ReportingChain>(next));
    REQUIRE(vi.plan(st(0.5), Budget::iterations_only(1000), rng).converged);
    CHECK(vi.stats().at("model_queries") == 12.0);
  }
}

TEST_CASE(
    "ValueIteration: a model without change reports is re-queried everywhere on a new snapshot",
    "[planner][vi]") {
  auto vi = planner_for(ChainModel{});
  Rng rng = make_rng(1);
  REQUIRE(vi.plan(st(0.5), Budget::iterations_only(1000), rng).converged);
  REQUIRE(vi.stats().at("model_queries") == 6.0);
  vi.set_model(std::make_shared<const ChainModel>(ChainModel{1.0, 2.0}));
  REQUIRE(vi.plan(st(0.5), Budget::iterations_only(1000), rng).converged);
  CHECK(vi.stats().at("model_queries") == 12.0);
  CHECK(vi.value(st(0.5), 0) == Approx(1.62).margin(kExact));
}

TEST_CASE("ValueIteration: an iteration budget stops before convergence", "[planner][vi]") {
  auto vi = planner_for(ChainModel{0.8, 1.0});
  Rng rng = make_rng(1);
  const PlanReport r = vi.plan(st(0.5), Budget::iterations_only(1), rng);
  CHECK(r.iterations == 1);
  CHECK_FALSE(r.converged);
  CHECK(vi.stats().at("sweeps") == 1.0);
}

TEST_CASE("ValueIteration: plan_step without a model does nothing", "[planner][vi]") {
  ValueIteration<ChainModel> vi(ChainModel::space(), 2, config());
  Rng rng = make_rng(1);
  vi.plan_step(st(0.5), rng);
  CHECK(vi.stats().at("sweeps") == 0.0);
  CHECK_FALSE(vi.plan(st(0.5), Budget::iterations_only(10), rng).converged);
}

TEST_CASE("ValueIteration: refuses bad input", "[planner][vi]") {
  auto vi = planner_for(ChainModel{});
  Rng rng = make_rng(1);
  const State two = st(0.5, 0.5);
  CHECK_THROWS_AS(vi.best_action(two), std::invalid_argument);
  CHECK_THROWS_AS(vi.plan_step(two, rng), std::invalid_argument);
  CHECK_THROWS_AS(vi.plan_step(st(std::numeric_limits<double>::quiet_NaN()), rng),
                  std::invalid_argument);
  CHECK_THROWS_AS(vi.select_action(st(std::numeric_limits<double>::infinity()), rng),
                  std::invalid_argument);
  CHECK_THROWS_AS(vi.value(st(0.5), 2), std::out_of_range);
  CHECK_THROWS_AS(vi.value(st(0.5), -1), std::out_of_range);
  CHECK_THROWS_AS(vi.observe(Experience{st(0.5), 5, 0.0, st(0.5), false}), std::out_of_range);
  CHECK_THROWS_AS(vi.observe(Experience{two, 0, 0.0, two, false}), std::invalid_argument);
  CHECK(vi.stats().at("sweeps") == 0.0);
  ValueIterationConfig bad = config();
  bad.gamma = 1.5;
  CHECK_THROWS_AS(ValueIteration<ChainModel>(ChainModel::space(), 2, bad), std::invalid_argument);
  CHECK_THROWS_AS(ValueIteration<ChainModel>(ChainModel::space(), 0, config()),
                  std::invalid_argument);
}

TEST_CASE("ValueIteration: an empty budget sweeps to convergence and a moved planner keeps going",
          "[planner][vi]") {
  auto vi = planner_for(ChainModel{});
  Rng rng = make_rng(1);
  CHECK(vi.plan(st(0.5), Budget{}, rng).converged);
  ValueIteration<ChainModel> moved(std::move(vi));
  CHECK(moved.value(st(0.5), 0) == Approx(0.81).margin(kExact));
  moved.set_model(std::make_shared<const ChainModel>(ChainModel{1.0, 2.0}));
  CHECK(moved.plan(st(0.5), Budget{}, rng).converged);
  CHECK(moved.value(st(0.5), 0) == Approx(1.62).margin(kExact));
}
