// SPDX-License-Identifier: MIT
// What every planner shares: copies are independent and continue bit for bit, the sizes come
// from the StateSpace and the action count, and any number of axes StateSpace accepts works.
#include <cmath>
#include <cstdint>
#include <memory>
#include <span>
#include <type_traits>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/model/experience_memory.hpp>
#include <rtmba/planner/dyna.hpp>
#include <rtmba/planner/q_learning.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/planner/value_iteration.hpp>

#include "planner/test_models.hpp"
#include "planner/uct_support.hpp"

using namespace rtmba;
using rtmba::test::ChainModel;
using rtmba::test::st;

namespace {

// Q(c, a) and N(c), N(c, a) of every chain cell, to compare planners exactly.
struct UctSnapshot {
  std::vector<std::vector<double>> q;
  std::vector<std::int32_t> visits;
  std::vector<std::int32_t> action_visits;

  explicit UctSnapshot(const UCT<ChainModel>& uct) {
    for (int c = 0; c < 3; ++c) {
      q.push_back(uct.values(st(c + 0.5)));
      visits.push_back(uct.visits(st(c + 0.5)));
      for (Action a = 0; a < 2; ++a) {
        action_visits.push_back(uct.action_visits(st(c + 0.5), a));
      }
    }
  }

  bool operator==(const UctSnapshot&) const = default;
};

template <class P>
std::vector<std::vector<double>> chain_values(const P& planner) {
  std::vector<std::vector<double>> q;
  for (int c = 0; c < 3; ++c) {
    const auto row = planner.values(st(c + 0.5));  // a vector or a span
    q.emplace_back(row.begin(), row.end());
  }
  return q;
}

// ChainModel on feature 0 of a wide state; the other features never change.
struct WideChain {
  bool update(std::span<const Experience> /*batch*/) { return false; }

  Prediction predict(const State& s, Action a) const {
    Prediction p;
    p.known = true;
    if (a == 0 && s[0] >= 2.0) {
      p.termination = 1.0;
      p.reward = 1.0;
      p.outcomes.push_back({s, 1.0});
    } else {
      p.outcomes.push_back({a == 0 ? right(s) : s, 1.0});
    }
    return p;
  }

  Outcome sample(const State& s, Action a, Rng& /*rng*/) const {
    if (a == 0 && s[0] >= 2.0) {
      return {s, 1.0, true};
    }
    return {a == 0 ? right(s) : s, 0.0, false};
  }

  Stats stats() const { return {}; }

  static State right(const State& s) {
    State n = s;
    n[0] = s[0] + 1.0;
    return n;
  }
};

static_assert(Model<WideChain>);

// kMaxFeatures axes: the chain's three cells on axis 0, one cell on every other axis.
StateSpace wide_space() {
  std::vector<Axis> axes{Axis{0.0, 3.0, 3}};
  for (int i = 1; i < kMaxFeatures; ++i) {
    axes.push_back(Axis{-1.0, 1.0, 1});
  }
  return StateSpace(axes);
}

// A state of kMaxFeatures features: x0 first, then 0.25, 0.5, ... (inside (-1, 1)).
State wide_state(double x0) {
  State s(kMaxFeatures);
  s[0] = x0;
  for (int i = 1; i < kMaxFeatures; ++i) {
    s[i] = 0.25 * static_cast<double>(i % 4);
  }
  return s;
}

}  // namespace

static_assert(std::is_copy_constructible_v<UCT<ChainModel>> &&
              std::is_copy_assignable_v<UCT<ChainModel>> &&
              std::is_nothrow_move_constructible_v<UCT<ChainModel>> &&
              std::is_move_assignable_v<UCT<ChainModel>>);
static_assert(std::is_copy_constructible_v<ValueIteration<ChainModel>> &&
              std::is_copy_assignable_v<ValueIteration<ChainModel>> &&
              std::is_move_constructible_v<ValueIteration<ChainModel>> &&
              std::is_move_assignable_v<ValueIteration<ChainModel>>);
static_assert(std::is_copy_constructible_v<QLearning> && std::is_copy_assignable_v<QLearning> &&
              std::is_nothrow_move_constructible_v<QLearning>);
static_assert(std::is_copy_constructible_v<Dyna> && std::is_copy_assignable_v<Dyna> &&
              std::is_move_constructible_v<Dyna> && std::is_move_assignable_v<Dyna>);

TEST_CASE("UCT: a copy has the original's values, counts, settings and model and is independent",
          "[planner][uct][copy]") {
  auto uct = rtmba::test::uct_for(ChainModel{0.8, 1.0});
  Rng rng = make_rng(4);
  uct.plan(st(0.5), Budget::iterations_only(300), rng);
  const UctSnapshot before(uct);

  const UCT<ChainModel> copy(uct);
  CHECK(UctSnapshot(copy) == before);
  for (int c = 0; c < 3; ++c) {
    CHECK(copy.best_action(st(c + 0.5)) == uct.best_action(st(c + 0.5)));
    Rng ra = make_rng(8);
    Rng rb = make_rng(8);
    CHECK(copy.select_action(st(c + 0.5), rb) == uct.select_action(st(c + 0.5), ra));
  }
  CHECK(copy.model() == uct.model());
  CHECK(copy.model() != nullptr);
  CHECK(copy.stats() == uct.stats());
  CHECK(copy.ucb_constant() == uct.ucb_constant());
  CHECK(copy.config().seed == 11);

  // Planning and a model change on the original leave the copy as it was.
  uct.plan(st(0.5), Budget::iterations_only(200), rng);
  uct.set_model(std::make_shared<const ChainModel>(ChainModel{1.0, 1.0}));
  CHECK_FALSE(UctSnapshot(uct) == before);
  CHECK(UctSnapshot(copy) == before);
  CHECK(copy.stats().at("rollouts") == 300.0);
  CHECK(copy.stats().at("model_changes") == 1.0);
  CHECK(uct.stats().at("model_changes") == 2.0);
  CHECK(copy.model() != uct.model());
}

TEST_CASE("UCT: a copy with a copy of the Rng plans on bit for bit as its original",
          "[planner][uct][copy]") {
  auto uct = rtmba::test::uct_for(ChainModel{0.8, 1.0});
  Rng rng = make_rng(4);
  uct.plan(st(0.5), Budget::iterations_only(150), rng);
  // A model change whose caps are still pending in most cells travels with the copy.
  uct.set_model(std::make_shared<const ChainModel>(ChainModel{0.8, 1.0}));
  UCT<ChainModel> copy(uct);
  Rng copy_rng = rng;
  uct.plan(st(0.5), Budget::iterations_only(400), rng);
  copy.plan(st(0.5), Budget::iterations_only(400), copy_rng);
  CHECK(UctSnapshot(copy) == UctSnapshot(uct));
  CHECK(copy.stats() == uct.stats());
  CHECK(copy_rng() == rng());

  // Assignment and moves keep the same state.
  UCT<ChainModel> assigned = rtmba::test::uct_for(ChainModel{});
  assigned = uct;
  CHECK(UctSnapshot(assigned) == UctSnapshot(uct));
  UCT<ChainModel> moved(std::move(assigned));
  CHECK(UctSnapshot(moved) == UctSnapshot(uct));
  UCT<ChainModel> move_assigned = rtmba::test::uct_for(ChainModel{});
  move_assigned = std::move(moved);
  CHECK(UctSnapshot(move_assigned) == UctSnapshot(uct));
  CHECK(move_assigned.model() == uct.model());
}

TEST_CASE("ValueIteration: a copy keeps the values and cache, is independent and sweeps on alike",
          "[planner][vi][copy]") {
  ValueIterationConfig cfg;
  cfg.gamma = 0.9;
  cfg.tolerance = 1e-7;
  ValueIteration<ChainModel> vi(ChainModel::space(), 2, cfg);
  vi.set_model(std::make_shared<const ChainModel>(ChainModel{0.8, 1.0}));
  Rng rng = make_rng(1);
  vi.plan(st(2.5), Budget::iterations_only(3), rng);        // not converged yet
  vi.observe(Experience{st(0.5), 0, 0.0, st(1.5), false});  // pending until the next sweep
  const auto before = chain_values(vi);

  ValueIteration<ChainModel> copy(vi);
  CHECK(chain_values(copy) == before);
  CHECK(copy.stats() == vi.stats());
  CHECK(copy.model() == vi.model());
  for (int c = 0; c < 3; ++c) {
    CHECK(copy.best_action(st(c + 0.5)) == vi.best_action(st(c + 0.5)));
  }

  // Both sweep to convergence alike: the pending cell and the cached predictions were copied.
  Rng copy_rng = rng;
  REQUIRE(vi.plan(st(2.5), Budget::iterations_only(1000), rng).converged);
  REQUIRE(copy.plan(st(2.5), Budget::iterations_only(1000), copy_rng).converged);
  CHECK(chain_values(copy) == chain_values(vi));
  CHECK(copy.stats() == vi.stats());
  CHECK(copy.stats().at("states") == 3.0);
  CHECK(copy.stats().at("model_queries") == 6.0);

  // A new model on the original leaves the copy's values and model alone.
  const auto converged = chain_values(copy);
  vi.set_model(std::make_shared<const ChainModel>(ChainModel{1.0, 2.0}));
  REQUIRE(vi.plan(st(2.5), Budget::iterations_only(1000), rng).converged);
  CHECK(vi.value(st(0.5), 0) == Approx(1.62).margin(1e-3));
  CHECK(chain_values(copy) == converged);
  CHECK(copy.model() != vi.model());

  ValueIteration<ChainModel> assigned(ChainModel::space(), 2, cfg);
  assigned = vi;
  CHECK(chain_values(assigned) == chain_values(vi));
  CHECK(assigned.config().tolerance == 1e-7);
}

TEST_CASE("QLearning and Dyna: copies are independent and replay bit for bit",
          "[planner][qlearning][dyna][copy]") {
  const StateSpace cells = ChainModel::space();
  QLearning q(cells, 2, QLearningConfig{0.5, 0.1, 0.9, 0.0});
  q.observe(Experience{st(0.5), 1, 1.0, st(1.5), false});
  const QLearning q_copy(q);
  q.observe(Experience{st(0.5), 1, 1.0, st(1.5), false});
  CHECK(q_copy.value(st(0.5), 1) == 0.5);
  CHECK(q.value(st(0.5), 1) == 0.75);
  CHECK(q_copy.stats().at("q_backups") == 1.0);

  Dyna dyna(cells, 2);
  ExperienceMemory memory(1, 2);
  const std::vector<Experience> es{Experience{st(0.5), 0, -1.0, st(1.5), false},
                                   Experience{st(1.5), 1, -1.0, st(2.5), false},
                                   Experience{st(2.5), 0, 0.0, st(2.5), true}};
  memory.update(es);
  dyna.set_model(std::make_shared<const ExperienceMemory>(memory));
  Rng rng = make_rng(3);
  dyna.plan(st(0.5), Budget::iterations_only(100), rng);
  Dyna copy(dyna);
  Rng copy_rng = rng;
  CHECK(copy.memory() == dyna.memory());
  CHECK(chain_values(copy.q_learning()) == chain_values(dyna.q_learning()));
  dyna.plan(st(0.5), Budget::iterations_only(500), rng);
  const auto after_copy = chain_values(copy.q_learning());
  CHECK(after_copy != chain_values(dyna.q_learning()));
  copy.plan(st(0.5), Budget::iterations_only(500), copy_rng);
  CHECK(chain_values(copy.q_learning()) == chain_values(dyna.q_learning()));
  CHECK(copy.stats() == dyna.stats());
}

TEST_CASE("Planners: num_features and num_actions come from the state space and action count",
          "[planner][sizes]") {
  const StateSpace two({Axis{0.0, 1.0, 4}, Axis{0.0, 1.0, 5}});
  const UCT<ChainModel> uct(two, 3, ChainModel::rewards());
  const ValueIteration<ChainModel> vi(two, 5);
  const QLearning q(two, 4);
  const Dyna dyna(two, 6);
  CHECK(uct.num_features() == 2);
  CHECK(uct.num_actions() == 3);
  CHECK(vi.num_features() == 2);
  CHECK(vi.num_actions() == 5);
  CHECK(q.num_features() == 2);
  CHECK(q.num_actions() == 4);
  CHECK(dyna.num_features() == 2);
  CHECK(dyna.num_actions() == 6);
}

TEST_CASE("Planners: a state space of kMaxFeatures axes plans and answers like a narrow one",
          "[planner][sizes]") {
  CAPTURE(kMaxFeatures);
  const auto model = std::make_shared<const WideChain>();
  Rng rng = make_rng(2);

  UCTConfig ucfg = rtmba::test::uct_config();
  UCT<WideChain> uct(wide_space(), 2, RewardRange{0.0, 1.0}, ucfg);
  uct.set_model(model);
  CHECK(uct.num_features() == kMaxFeatures);
  uct.plan(wide_state(0.5), Budget::iterations_only(3000), rng);
  for (int c = 0; c < 3; ++c) {
    CAPTURE(c);
    CHECK(uct.best_action(wide_state(c + 0.5)) == 0);
  }
  CHECK(uct.value(wide_state(2.5), 0) == Approx(1.0).margin(1e-3));

  ValueIterationConfig vcfg;
  vcfg.gamma = 0.9;
  vcfg.tolerance = 1e-7;
  ValueIteration<WideChain> vi(wide_space(), 2, vcfg);
  vi.set_model(model);
  CHECK(vi.num_features() == kMaxFeatures);
  REQUIRE(vi.plan(wide_state(0.5), Budget::iterations_only(1000), rng).converged);
  CHECK(vi.value(wide_state(0.5), 0) == Approx(0.81).margin(1e-3));
  CHECK(vi.value(wide_state(1.5), 1) == Approx(0.81).margin(1e-3));
  CHECK(vi.stats().at("states") == 3.0);

  QLearning q(wide_space(), 2, QLearningConfig{0.5, 0.0, 0.9, 0.0});
  q.observe(Experience{wide_state(2.5), 0, 1.0, wide_state(2.5), true});
  CHECK(q.num_features() == kMaxFeatures);
  CHECK(q.value(wide_state(2.5), 0) == 0.5);
  CHECK(q.best_action(wide_state(2.5)) == 0);

  Dyna dyna(wide_space(), 2, DynaConfig{QLearningConfig{0.5, 0.0, 0.9, 0.0}, 3, 1});
  ExperienceMemory memory(kMaxFeatures, 2);
  memory.update(
      std::vector<Experience>{Experience{wide_state(2.5), 0, 1.0, wide_state(2.5), true}});
  dyna.set_model(std::make_shared<const ExperienceMemory>(memory));
  CHECK(dyna.plan(wide_state(0.5), Budget{}, rng).iterations == 3);
  CHECK(dyna.q_learning().value(wide_state(2.5), 0) == 0.875);

  // A state one feature short is refused by every planner.
  State narrow(kMaxFeatures - 1);
  for (int i = 0; i < kMaxFeatures - 1; ++i) {
    narrow[i] = 0.5;
  }
  CHECK_THROWS_AS(uct.best_action(narrow), std::invalid_argument);
  CHECK_THROWS_AS(vi.best_action(narrow), std::invalid_argument);
  CHECK_THROWS_AS(q.best_action(narrow), std::invalid_argument);
  CHECK_THROWS_AS(dyna.best_action(narrow), std::invalid_argument);
}
