// SPDX-License-Identifier: MIT
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <type_traits>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/planner/uct.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>

#include "planner/test_models.hpp"
#include "planner/uct_support.hpp"

using namespace rtmba;
using rtmba::test::ChainModel;
using rtmba::test::ChainValues;
using rtmba::test::st;
using rtmba::test::TwoArmModel;

namespace {

UCTConfig config() {
  return rtmba::test::uct_config();
}

template <class M>
UCT<M> planner_for(M model, UCTConfig cfg = config()) {
  return rtmba::test::uct_for(model, cfg);
}

// StepModel's half steps: queried at cell centres (0.5, 1.5, 2.5), the predicted change is +0.5
// everywhere, so a real-valued rollout from 0.25 visits cells 0, 0, 1, 1, 2 while a discrete one
// visits 0, 1, 2.
using HalfStepModel = rtmba::test::StepModel;

// A continuous random walk on [0, 1]^2 that never ends: every sampled state is a new float vector.
struct WalkModel {
  bool update(std::span<const Experience>) { return false; }

  Prediction predict(const State& s, Action) const {
    Prediction p;
    p.outcomes.push_back({s, 1.0});
    return p;
  }

  Outcome sample(const State& s, Action a, Rng& rng) const {
    State n = s;
    for (int i = 0; i < 2; ++i) {
      n[i] = std::clamp(s[i] + uniform(rng, -0.05, 0.05) + (a == 0 ? 0.01 : -0.01), 0.0, 1.0);
    }
    return {n, s[0], false};
  }

  Stats stats() const { return {}; }
};

static_assert(Model<WalkModel>);

// Two actions over [0, 1] in one cell (centre 0.5), both ending the episode: action 0 with
// reward 0, action 1 with reward 1 at or beyond 0.5 and -1 below it. At 0.2 action 0 is the
// better one; the cell centre says action 1 is.
struct CentreAliasModel {
  static constexpr int kActions = 2;

  static StateSpace space() { return StateSpace({Axis{0.0, 1.0, 1}}); }

  static RewardRange rewards() { return {-1.0, 1.0}; }

  bool update(std::span<const Experience>) { return false; }

  static double reward(const State& s, Action a) {
    if (a == 0) {
      return 0.0;
    }
    return s[0] >= 0.5 ? 1.0 : -1.0;
  }

  Prediction predict(const State& s, Action a) const {
    Prediction p;
    p.termination = 1.0;
    p.reward = reward(s, a);
    return p;
  }

  Outcome sample(const State& s, Action a, Rng&) const { return {s, reward(s, a), true}; }

  Stats stats() const { return {}; }
};

static_assert(Model<CentreAliasModel>);

// One action over [0, 2) (cells of width 1) with a wall at 0: a state below 0.1 ends the episode
// with reward 1; any other moves 2.5 to the left, beyond the wall by more than the one-bin margin,
// with reward 0 (a model that has not seen the wall and extrapolates through it).
struct ThroughWallModel {
  static constexpr int kActions = 1;

  static StateSpace space() { return StateSpace({Axis{0.0, 2.0, 2}}); }

  static RewardRange rewards() { return {0.0, 1.0}; }

  bool update(std::span<const Experience>) { return false; }

  Prediction predict(const State& s, Action) const {
    Prediction p;
    if (s[0] < 0.1) {
      p.termination = 1.0;
      p.reward = 1.0;
    } else {
      p.outcomes.push_back({st(s[0] - 2.5), 1.0});
    }
    return p;
  }

  Outcome sample(const State& s, Action, Rng&) const {
    if (s[0] < 0.1) {
      return {s, 1.0, true};
    }
    return {st(s[0] - 2.5), 0.0, false};
  }

  Stats stats() const { return {}; }
};

static_assert(Model<ThroughWallModel>);

// A model whose samples are NaN, to check that a bad sample is refused.
struct NaNModel : HalfStepModel {
  Outcome sample(const State&, Action, Rng&) const {
    return {st(std::numeric_limits<double>::quiet_NaN()), 0.0, false};
  }
};

static_assert(Model<NaNModel>);

// Discrete rollouts that add one cell per root, every cell starting at 0.
UCTConfig one_new_cell_config() {
  UCTConfig cfg = config();
  cfg.q_init_lo = cfg.q_init_hi = 0.0;
  cfg.rollout = RolloutState::kDiscrete;
  cfg.max_new_cells = 1;
  return cfg;
}

// UCT on HalfStepModel with real-valued rollouts queried at the cell centres, every cell
// starting at 0.
UCT<HalfStepModel> centre_query_planner() {
  UCTConfig cfg = config();
  cfg.q_init_lo = cfg.q_init_hi = 0.0;
  cfg.query = QueryPoint::kCellCenter;
  return planner_for(HalfStepModel{}, cfg);
}

// After one rollout of 5 steps on HalfStepModel from 0.25: the values of cells 0, 1 and 2, and
// one backup of cell 0 (its visits: the initial 1 and one, not one per occurrence).
void check_one_rollout(const UCT<HalfStepModel>& uct, double q0, double q1, double q2) {
  CHECK(uct.value(st(0.5), 0) == Approx(q0).epsilon(1e-12));
  CHECK(uct.value(st(1.5), 0) == Approx(q1).epsilon(1e-12));
  CHECK(uct.value(st(2.5), 0) == Approx(q2).epsilon(1e-12));
  CHECK(uct.visits(st(0.5)) == 2);
  CHECK(uct.stats().at("rollout_steps") == 5.0);
  CHECK(uct.stats().at("rollouts") == 1.0);
}

}  // namespace

static_assert(PlannerFor<UCT<ChainModel>, ChainModel>);
static_assert(kConcurrentPlanner<UCT<ChainModel>>);
static_assert(kParallelPlanner<UCT<ChainModel>>);

TEST_CASE("UCT: the UCB constant is 2 max(reward span 1) over 1 - gamma", "[planner][uct]") {
  UCT<ChainModel> a(ChainModel::space(), 2, RewardRange{-1.0, 0.0}, UCTConfig{});
  CHECK(a.ucb_constant() == Approx(200.0));
  UCT<ChainModel> b(ChainModel::space(), 2, RewardRange{-120.0, 0.0}, UCTConfig{});
  CHECK(b.ucb_constant() == Approx(24000.0));
  UCTConfig cfg;
  cfg.ucb_constant = 3.0;
  UCT<ChainModel> c(ChainModel::space(), 2, RewardRange{-120.0, 0.0}, cfg);
  CHECK(c.ucb_constant() == 3.0);
}

TEST_CASE(
    "UCT: one real-valued rollout queried at cell centres backs up the hand-computed "
    "lambda-returns",
    "[planner][uct]") {
  auto uct = centre_query_planner();
  Rng rng = make_rng(1);
  uct.plan_step(st(0.25), rng);
  // Path: cell 0 (x 0.25), cell 0 again (0.75), cell 1 (1.25), cell 1 again (1.75), cell 2
  // (2.25, terminal). lambda 0.1, gamma 0.9, alpha = 10 / (1 + 10) for a first backup; only the
  // outermost occurrence of a cell is backed up and mixes in its max Q.
  const double alpha = 10.0 / 11.0;
  const double q2 = alpha * 1.0;                 // terminal: towards its reward
  const double ret4 = 1.0;                       // passed up unchanged
  const double ret3 = 0.5 + 0.9 * ret4;          // repeat of cell 1: 1.4, no backup
  const double target2 = 0.5 + 0.9 * ret3;       // 1.76
  const double q1 = alpha * target2;             // 1.6
  const double ret2 = 0.1 * target2 + 0.9 * q1;  // 1.616
  const double ret1 = 0.5 + 0.9 * ret2;          // repeat of cell 0: 1.9544
  const double q0 = alpha * (0.5 + 0.9 * ret1);  // 2.0536
  CHECK(q1 == Approx(1.6));
  CHECK(q0 == Approx(2.0536));
  check_one_rollout(uct, q0, q1, q2);
  CHECK(uct.action_visits(st(1.5), 0) == 2);
}

TEST_CASE("UCT: a rollout from where the action taken leads writes nothing at its root",
          "[planner][uct]") {
  auto uct = centre_query_planner();
  Rng rng = make_rng(1);
  uct.plan_step_after(st(0.25), 0, rng);
  // The path of plan_step(0.25) above, cells 0, 0, 1, 1, 2, but its first step (from 0.25 to
  // 0.75) is the action taken: cell 0's outermost occurrence is the second, at 0.75, whose
  // target is 0.5 + 0.9 * 1.616 where plan_step's was 0.5 + 0.9 * 1.9544.
  const double alpha = 10.0 / 11.0;
  const double q1 = alpha * 1.76;
  const double q0 = alpha * (0.5 + 0.9 * (0.1 * 1.76 + 0.9 * q1));
  CHECK(q0 == Approx(1.7767).epsilon(1e-4));
  check_one_rollout(uct, q0, q1, alpha);
}

TEST_CASE("UCT: with max_new_cells a rollout after the action taken adds the next cell",
          "[planner][uct]") {
  UCTConfig cfg = one_new_cell_config();
  auto uct = planner_for(HalfStepModel{}, cfg);
  Rng rng = make_rng(1);
  // From 0.25 (cell 0) the action taken leads to cell 1: the rollout adds cell 1, not its root,
  // and ends at cell 2, which it may not add, with cell 2's initial value 0.
  uct.plan_step_after(st(0.25), 0, rng);
  CHECK(uct.stats().at("table_cells") == 1.0);
  CHECK(uct.stats().at("rollout_steps") == 2.0);
  CHECK(uct.value(st(0.5), 0) == 0.0);
  CHECK(uct.value(st(1.5), 0) == Approx(10.0 / 11.0 * 0.5).epsilon(1e-12));
  // The same root again adds nothing; plan_step from it would add the root.
  uct.plan_step_after(st(0.25), 0, rng);
  CHECK(uct.stats().at("table_cells") == 1.0);
  uct.plan_step(st(0.3), rng);
  CHECK(uct.stats().at("table_cells") == 2.0);
  CHECK(uct.value(st(0.5), 0) > 0.0);
}

TEST_CASE("UCT: plan_step_after refuses an action outside the planner's", "[planner][uct]") {
  auto uct = planner_for(HalfStepModel{});
  Rng rng = make_rng(1);
  CHECK_THROWS_WITH(uct.plan_step_after(st(0.25), 1, rng),
                    Catch::Contains("the action is 1, expected 0 to 0"));
  CHECK_THROWS_WITH(uct.plan_step_after(st(0.25), -1, rng), Catch::Contains("the action is -1"));
  CHECK(uct.stats().at("rollouts") == 0.0);
}

TEST_CASE("UCT: by default a rollout queries the model at its own state and not at the cell centre",
          "[planner][uct]") {
  // On a coarse grid the centre can be far from the state
  // (docs/reference.md#uct-options-rtmba-adds).
  CHECK(UCTConfig{}.query == QueryPoint::kActual);
  auto actual = planner_for(CentreAliasModel{});
  UCTConfig centre_cfg = config();
  centre_cfg.query = QueryPoint::kCellCenter;
  auto centre = planner_for(CentreAliasModel{}, centre_cfg);
  Rng rng = make_rng(3);
  actual.plan(st(0.2), Budget::iterations_only(200), rng);
  centre.plan(st(0.2), Budget::iterations_only(200), rng);
  CHECK(actual.best_action(st(0.2)) == 0);
  CHECK(actual.value(st(0.2), 0) == Approx(0.0).margin(0.01));
  CHECK(actual.value(st(0.2), 1) == Approx(-1.0).margin(0.05));
  // The reference's centre query plans with the rewards of 0.5 for every state of the cell.
  CHECK(centre.best_action(st(0.2)) == 1);
  CHECK(centre.value(st(0.2), 1) == Approx(1.0).margin(0.05));
}

TEST_CASE("UCT: one discrete rollout backs up the hand-computed lambda-returns", "[planner][uct]") {
  UCTConfig cfg = config();
  cfg.q_init_lo = cfg.q_init_hi = 0.0;
  cfg.rollout = RolloutState::kDiscrete;
  auto uct = planner_for(HalfStepModel{}, cfg);
  Rng rng = make_rng(1);
  uct.plan_step(st(0.25), rng);
  // Path: cells 0, 1, 2 (terminal), from the centres 0.5 -> 1.0 (cell 1, centre 1.5) -> 2.0
  // (cell 2, centre 2.5).
  const double alpha = 10.0 / 11.0;
  const double target1 = 0.5 + 0.9 * 1.0;
  const double q1 = alpha * target1;
  const double ret1 = 0.1 * target1 + 0.9 * q1;
  const double q0 = alpha * (0.5 + 0.9 * ret1);
  CHECK(q0 == Approx(1.506281).epsilon(1e-6));
  CHECK(uct.value(st(0.5), 0) == Approx(q0).epsilon(1e-12));
  CHECK(uct.value(st(1.5), 0) == Approx(q1).epsilon(1e-12));
  CHECK(uct.value(st(2.5), 0) == Approx(alpha).epsilon(1e-12));
  CHECK(uct.stats().at("rollout_steps") == 3.0);
}

TEST_CASE("UCT: lambda 1 backs up plain discounted returns", "[planner][uct]") {
  UCTConfig cfg = config();
  cfg.q_init_lo = cfg.q_init_hi = 0.0;
  cfg.lambda = 1.0;
  cfg.rollout = RolloutState::kDiscrete;
  auto uct = planner_for(HalfStepModel{}, cfg);
  Rng rng = make_rng(1);
  uct.plan_step(st(0.25), rng);
  const double alpha = 10.0 / 11.0;
  CHECK(uct.value(st(0.5), 0) == Approx(alpha * (0.5 + 0.9 * (0.5 + 0.9))).epsilon(1e-12));
}

namespace {

// Depth 1 over the grid's cells (discrete rollouts), every untouched value 0.
UCTConfig depth_one_config() {
  UCTConfig cfg = config();
  cfg.q_init_lo = cfg.q_init_hi = 0.0;
  cfg.max_depth = 1;
  cfg.rollout = RolloutState::kDiscrete;
  return cfg;
}

}  // namespace

TEST_CASE("UCT: the depth limit bootstraps from max Q after max_depth + 1 steps",
          "[planner][uct]") {
  auto uct = planner_for(HalfStepModel{}, depth_one_config());
  Rng rng = make_rng(1);
  uct.plan_step(st(0.25), rng);
  // Steps at depth 0 (cell 0) and 1 (cell 1), then the leaf at cell 2 returns max Q = 0.
  const double alpha = 10.0 / 11.0;
  const double q1 = alpha * 0.5;
  const double ret1 = 0.1 * 0.5 + 0.9 * q1;
  CHECK(uct.stats().at("rollout_steps") == 2.0);
  CHECK(uct.value(st(1.5), 0) == Approx(q1).epsilon(1e-12));
  CHECK(uct.value(st(0.5), 0) == Approx(alpha * (0.5 + 0.9 * ret1)).epsilon(1e-12));
  CHECK(uct.value(st(2.5), 0) == 0.0);
}

TEST_CASE("UCT: a state beyond the bounds is a self-loop, or with kClamp is clamped to them",
          "[planner][uct]") {
  CHECK(UCTConfig{}.out_of_bounds == OutOfBounds::kSelfLoop);
  UCTConfig cfg = config();
  cfg.q_init_lo = cfg.q_init_hi = 0.0;
  cfg.max_depth = 3;
  auto loop = planner_for(ThroughWallModel{}, cfg);
  cfg.out_of_bounds = OutOfBounds::kClamp;
  auto clamp = planner_for(ThroughWallModel{}, cfg);
  Rng rng = make_rng(1);
  loop.plan_step(st(1.2), rng);
  clamp.plan_step(st(1.2), rng);
  // The self-loop stays at 1.2 (cell 1) for max_depth + 1 = 4 steps of reward 0 and never
  // reaches the wall's cell.
  CHECK(loop.stats().at("rollout_steps") == 4.0);
  CHECK(loop.value(st(1.2), 0) == 0.0);
  CHECK(loop.value(st(0.0), 0) == 0.0);  // untouched
  // Clamped, -1.3 becomes 0: cell 1 (reward 0), then the wall's cell ends with reward 1.
  const double alpha = 10.0 / 11.0;
  CHECK(clamp.stats().at("rollout_steps") == 2.0);
  CHECK(clamp.visits(st(0.0)) == loop.visits(st(0.0)) + 1);
  CHECK(clamp.value(st(0.0), 0) == Approx(alpha).epsilon(1e-12));
  CHECK(clamp.value(st(1.2), 0) == Approx(alpha * 0.9).epsilon(1e-12));
}

TEST_CASE("UCT: a state prior starts untouched cells at its value and the leaf bootstraps from it",
          "[planner][uct]") {
  UCTConfig cfg = depth_one_config();
  cfg.state_prior = [](const State& s) { return -s[0]; };  // -0.5, -1.5, -2.5 at the centres
  auto uct = planner_for(HalfStepModel{}, cfg);
  CHECK(uct.value(st(2.5), 0) == -2.5);
  CHECK(uct.value(st(0.1), 0) == -0.5);
  Rng rng = make_rng(1);
  uct.plan_step(st(0.25), rng);
  // As "the depth limit bootstraps ..." above, with every cell starting at its prior: the leaf
  // (cell 2, untouched) gives -2.5 instead of 0.
  const double alpha = 10.0 / 11.0;
  const double target1 = 0.5 + 0.9 * -2.5;
  const double q1 = -1.5 + alpha * (target1 - -1.5);
  const double ret1 = 0.1 * target1 + 0.9 * q1;
  CHECK(uct.value(st(1.5), 0) == Approx(q1).epsilon(1e-12));
  CHECK(uct.value(st(0.5), 0) == Approx(-0.5 + alpha * (0.5 + 0.9 * ret1 - -0.5)).epsilon(1e-12));
  CHECK(uct.value(st(2.5), 0) == -2.5);
  // A prior's values are clamped to the initial-value limit; NaN counts as 0.
  cfg.state_prior = [](const State& s) {
    return s[0] < 1.0 ? -1e300 : std::numeric_limits<double>::quiet_NaN();
  };
  auto clamped = planner_for(HalfStepModel{}, cfg);
  CHECK(clamped.value(st(0.5), 0) == limits::kInitialValue.lo);
  CHECK(clamped.value(st(1.5), 0) == 0.0);
}

TEST_CASE("UCT: a checkpoint with a state prior is refused by a planner without one",
          "[planner][uct][checkpoint]") {
  UCTConfig with = config();
  with.state_prior = [](const State& s) { return -s[0]; };
  auto a = planner_for(HalfStepModel{}, with);
  BinaryWriter w;
  a.save(w);
  const std::vector<std::uint8_t> bytes = w.take();
  auto same = planner_for(HalfStepModel{}, with);
  BinaryReader ok(bytes, "test");
  CHECK_NOTHROW(same.load(ok));
  auto without = planner_for(HalfStepModel{}, config());
  BinaryReader r(bytes, "test");
  CHECK_THROWS_WITH(without.load(r), Catch::Contains("UCT state_prior"));
}

TEST_CASE("UCT: two-armed deterministic values approach the rewards after 2000 rollouts",
          "[planner][uct]") {
  auto uct = planner_for(TwoArmModel{1.0, 0.5});
  Rng rng = make_rng(5);
  const PlanReport r = uct.plan(st(0.5), Budget::iterations_only(2000), rng);
  CHECK(r.iterations == 2000);
  CHECK_FALSE(r.converged);
  // Each arm is pulled hundreds of times; with alpha = 10 / (n + 10) the initial error shrinks
  // like n! 10! / (n + 10)!, far below the tolerance.
  CHECK(uct.value(st(0.5), 0) == Approx(1.0).margin(1e-6));
  CHECK(uct.value(st(0.5), 1) == Approx(0.5).margin(1e-6));
  CHECK(uct.action_visits(st(0.5), 1) > 100);
  CHECK(uct.best_action(st(0.5)) == 0);
}

TEST_CASE("UCT: two-armed stochastic values approach the expected rewards after 5000 rollouts",
          "[planner][uct]") {
  auto uct = planner_for(TwoArmModel{0.6, 0.5});
  Rng rng = make_rng(5);
  uct.plan(st(0.5), Budget::iterations_only(5000), rng);
  // Arm 0 pays Bernoulli(0.6) (sd 0.49). With alpha = 10 / (n + 10) the weights of the last
  // samples grow like k^9, an effective sample of about 0.19 n; with n >= 2000 pulls the
  // standard error is about 0.025, so 0.1 is four standard errors.
  CAPTURE(uct.action_visits(st(0.5), 0), uct.action_visits(st(0.5), 1));
  CHECK(uct.action_visits(st(0.5), 0) >= 2000);
  CHECK(uct.value(st(0.5), 0) == Approx(0.6).margin(0.1));
  CHECK(uct.value(st(0.5), 1) == Approx(0.5).margin(1e-6));
}

TEST_CASE("UCT: the table never outgrows the grid on a continuous model", "[planner][uct]") {
  const StateSpace space({Axis{0.0, 1.0, 10}, Axis{0.0, 1.0, 10}});
  UCT<WalkModel> uct(space, 2, RewardRange{0.0, 1.0}, config());
  uct.set_model(std::make_shared<const WalkModel>());
  Rng rng = make_rng(3);
  const State s = st(0.5, 0.5);
  uct.plan(s, Budget::iterations_only(500), rng);
  const double bytes = uct.stats().at("table_bytes");
  uct.plan(s, Budget::iterations_only(1500), rng);
  // 2000 rollouts of 201 steps: ~400,000 distinct float vectors, at most 100 cells.
  CHECK(uct.stats().at("rollout_steps") == 2000.0 * 201.0);
  CHECK(uct.stats().at("table_cells") <= 100.0);
  CHECK(uct.stats().at("table_bytes") == bytes);
  CHECK(bytes < 100000.0);
}

TEST_CASE("UCT: with max_new_cells a rollout adds one cell and ends at the next it may not add",
          "[planner][uct]") {
  UCTConfig cfg = one_new_cell_config();
  auto uct = planner_for(HalfStepModel{}, cfg);
  Rng rng = make_rng(1);
  const double alpha = 10.0 / 11.0;
  // The first rollout from 0.25 adds cell 0 (its root), steps to cell 1, which the table does
  // not hold and it may not add: it ends there with cell 1's initial value, 0.
  uct.plan_step(st(0.25), rng);
  CHECK(uct.stats().at("table_cells") == 1.0);
  CHECK(uct.stats().at("rollout_steps") == 1.0);
  const double q0 = alpha * 0.5;
  CHECK(uct.value(st(0.5), 0) == Approx(q0).epsilon(1e-12));
  // The next rollouts from the same root may add nothing: the same path, no new cell.
  uct.plan_step(st(0.25), rng);
  CHECK(uct.stats().at("table_cells") == 1.0);
  CHECK(uct.stats().at("rollout_steps") == 2.0);
  CHECK(uct.value(st(0.5), 0) == Approx(q0 + (10.0 / 12.0) * (0.5 - q0)).epsilon(1e-12));
  // A new root (cell 1) adds itself; the rollout ends at cell 2, not held.
  uct.plan_step(st(1.2), rng);
  CHECK(uct.stats().at("table_cells") == 2.0);
  CHECK(uct.value(st(1.5), 0) == Approx(q0).epsilon(1e-12));
  // Back at 0.25 (a new root again), the rollout passes cells 0 and 1 and adds cell 2, whose
  // step ends the episode with reward 1.
  uct.plan_step(st(0.25), rng);
  CHECK(uct.stats().at("table_cells") == 3.0);
  CHECK(uct.value(st(2.5), 0) == Approx(alpha).epsilon(1e-12));
  // plan() counts its own rollouts: one call adds at most max_new_cells cells.
  cfg.max_new_cells = 2;
  auto fresh = planner_for(HalfStepModel{}, cfg);
  fresh.plan(st(0.25), Budget::iterations_only(10), rng);
  CHECK(fresh.stats().at("table_cells") == 2.0);
  CHECK(fresh.value(st(2.5), 0) == 0.0);
}

TEST_CASE("UCT: max_new_cells bounds the table's growth per root, however many rollouts",
          "[planner][uct]") {
  const StateSpace space({Axis{0.0, 1.0, 1000}, Axis{0.0, 1.0, 1000}});
  const auto cells_after = [&](std::int32_t max_new) {
    UCTConfig cfg = config();
    cfg.max_new_cells = max_new;
    cfg.max_depth = 50;
    UCT<WalkModel> uct(space, 2, RewardRange{0.0, 1.0}, cfg);
    uct.set_model(std::make_shared<const WalkModel>());
    Rng rng = make_rng(3);
    for (int root = 0; root < 10; ++root) {
      const State s = st(0.3 + 0.04 * root, 0.5);
      for (int i = 0; i < 200; ++i) {
        uct.plan_step(s, rng);
      }
    }
    CHECK(uct.stats().at("rollouts") == 2000.0);
    return uct.stats().at("table_cells");
  };
  // 10 roots x at most 5 cells each, where the reference's rollouts write thousands.
  CHECK(cells_after(5) <= 50.0);
  CHECK(cells_after(5) >= 10.0);
  CHECK(cells_after(0) > 2000.0);
}

TEST_CASE("UCT: a new snapshot caps the visit counts at 10 per action and 10 times the actions",
          "[planner][uct]") {
  auto uct = planner_for(TwoArmModel{1.0, 0.5});
  Rng rng = make_rng(5);
  uct.plan(st(0.5), Budget::iterations_only(500), rng);
  REQUIRE(uct.visits(st(0.5)) == 501);
  const auto same = std::make_shared<const TwoArmModel>(TwoArmModel{1.0, 0.5});
  uct.set_model(same);
  CHECK(uct.visits(st(0.5)) == 20);
  CHECK(uct.action_visits(st(0.5), 0) == 10);
  CHECK(uct.action_visits(st(0.5), 1) == 10);
  uct.plan(st(0.5), Budget::iterations_only(1), rng);
  CHECK(uct.visits(st(0.5)) == 21);
  uct.set_model(same);  // the same snapshot again is no model change
  CHECK(uct.visits(st(0.5)) == 21);
  CHECK(uct.stats().at("model_changes") == 2.0);
  // The values survive the change.
  CHECK(uct.value(st(0.5), 0) == Approx(1.0).margin(1e-6));
}

TEST_CASE("UCT: root tries re-estimate an action UCB1 has stopped trying", "[planner][uct]") {
  // Exploration constant 0 makes UCB1 greedy; both arms start at 2 (above both rewards), so each
  // is tried once, and then arm 0 (reward 1) stays ahead of arm 1 (reward 0.5) and arm 1 is never
  // tried again: when the model changes to pay 2 on arm 1, its value stays what the old model
  // made it. root_tries 3 starts every plan with arms 0, 1, 0, 1, 0, 1 and so finds the change.
  for (const int tries : {0, 3}) {
    UCTConfig cfg = config();
    cfg.ucb_constant = 0.0;
    cfg.q_init_lo = 2.0;
    cfg.q_init_hi = 2.0;
    cfg.root_tries = tries;
    auto uct = planner_for(TwoArmModel{1.0, 0.5}, cfg);
    Rng rng = make_rng(5);
    uct.plan(st(0.5), Budget::iterations_only(100), rng);
    REQUIRE(uct.best_action(st(0.5)) == 0);
    // N(s, a) starts at 1: arm 1 was tried once, or three times.
    CHECK(uct.action_visits(st(0.5), 1) == 1 + (tries == 0 ? 1 : tries));
    const double old_value = uct.value(st(0.5), 1);
    CHECK(old_value < 1.0);
    uct.set_model(std::make_shared<const TwoArmModel>(TwoArmModel{1.0, 2.0}));
    uct.plan(st(0.5), Budget::iterations_only(100), rng);
    CAPTURE(tries, old_value, uct.value(st(0.5), 1));
    if (tries == 0) {
      CHECK(uct.action_visits(st(0.5), 1) == 2);
      CHECK(uct.value(st(0.5), 1) == old_value);
      CHECK(uct.best_action(st(0.5)) == 0);
    } else {
      CHECK(uct.action_visits(st(0.5), 1) >= 4 + tries);
      CHECK(uct.value(st(0.5), 1) > 1.0);
      CHECK(uct.best_action(st(0.5)) == 1);
    }
  }
}

TEST_CASE("UCT: plan_step takes the root's turns from each new state it is given",
          "[planner][uct]") {
  UCTConfig cfg = config();
  cfg.ucb_constant = 0.0;
  cfg.q_init_lo = 2.0;
  cfg.q_init_hi = 2.0;
  cfg.root_tries = 2;
  auto uct = planner_for(TwoArmModel{1.0, 0.5}, cfg);
  Rng rng = make_rng(5);
  const auto steps = [&](double from, int n) {
    for (int i = 0; i < n; ++i) {
      uct.plan_step(st(from), rng);
    }
  };
  // The first root_tries x |A| = 4 plan steps from a state take arms 0, 1, 0, 1; then UCB1's
  // (greedy: arm 0, whose value stays ahead).
  steps(0.5, 50);
  REQUIRE(uct.action_visits(st(0.5), 1) == 3);  // N(s, a) starts at 1
  steps(0.5, 10);                               // the same root: no turn
  CHECK(uct.action_visits(st(0.5), 1) == 3);
  // Another state (in the same, only cell) is a new root: arm 1 twice more.
  steps(0.25, 10);
  CHECK(uct.action_visits(st(0.5), 1) == 5);
  // And so is the first state again, after the other: arm 0, then arm 1.
  steps(0.5, 1);
  CHECK(uct.action_visits(st(0.5), 1) == 5);
  steps(0.5, 1);
  CHECK(uct.action_visits(st(0.5), 1) == 6);
  // A copy goes on counting from the same root (third turn: arm 0, fourth: arm 1).
  auto copy = uct;
  Rng copy_rng = rng;
  copy.plan_step(st(0.5), copy_rng);
  copy.plan_step(st(0.5), copy_rng);
  CHECK(copy.action_visits(st(0.5), 1) == 7);
  // A loaded planner's next root is new, even the same state: four turns, arm 1 twice (its
  // count would have gone on at the third turn, arm 1 once).
  BinaryWriter w;
  uct.save(w);
  const std::vector<std::uint8_t> bytes = w.take();
  BinaryReader r(bytes, "test");
  uct.load(r);
  steps(0.5, 4);
  CHECK(uct.action_visits(st(0.5), 1) == 8);
  CHECK(uct.stats().at("rollouts") == 76.0);
  // plan() counts its own rollouts: every call takes the turns, the same root or not.
  uct.plan(st(0.5), Budget::iterations_only(4), rng);
  CHECK(uct.action_visits(st(0.5), 1) == 10);
  uct.plan(st(0.5), Budget::iterations_only(4), rng);
  CHECK(uct.action_visits(st(0.5), 1) == 12);
}

TEST_CASE("UCT: with root_min_rollouts the root acts on its own mean returns, not its cell's",
          "[planner][uct]") {
  // CentreAliasModel's one cell holds 0.2, where action 0 (reward 0) beats action 1 (-1), and
  // 0.8, where action 1 (1) beats action 0. 200 rollouts from 0.8 make the cell's Q(a1) near 1.
  // Then 10 rollouts from 0.2, all root tries (a0, a1, a0, ...: five each, returns 0 and -1),
  // pull Q(a1) down by only a few steps of 10 / (N + 10): the cell still says action 1, while
  // the root's means are exactly 0 and -1.
  for (const int min_rollouts : {0, 5, 6}) {
    UCTConfig cfg = config();
    cfg.ucb_constant = 1.0;
    cfg.root_tries = 5;
    cfg.root_min_rollouts = min_rollouts;
    auto uct = planner_for(CentreAliasModel{}, cfg);
    Rng rng = make_rng(8);
    uct.plan(st(0.8), Budget::iterations_only(200), rng);
    uct.plan(st(0.2), Budget::iterations_only(10), rng);
    const std::vector<double> q = uct.values(st(0.2));
    CAPTURE(min_rollouts, q[0], q[1]);
    REQUIRE(q[1] > q[0] + 0.1);
    // 5 rollouts of each action from 0.2: enough for min_rollouts 5, not for 6.
    const Action at_root = min_rollouts == 5 ? 0 : 1;
    CHECK(uct.best_action(st(0.2)) == at_root);
    CHECK(uct.select_action(st(0.2), rng) == at_root);
    CHECK(uct.best_action(st(0.8)) == 1);  // not the root: the cell's
    // A copy keeps the root's means; a loaded planner has no root yet.
    const auto copy = uct;
    CHECK(copy.best_action(st(0.2)) == at_root);
    BinaryWriter w;
    uct.save(w);
    const std::vector<std::uint8_t> bytes = w.take();
    BinaryReader r(bytes, "test");
    uct.load(r);
    CHECK(uct.best_action(st(0.2)) == 1);
    // A new root forgets the old one's means.
    auto moved_on = copy;
    moved_on.plan(st(0.8), Budget::iterations_only(1), rng);
    CHECK(moved_on.best_action(st(0.2)) == 1);
  }
}

TEST_CASE("UCT: the same seeds and iteration budget give bit-identical values", "[planner][uct]") {
  auto a = planner_for(ChainModel{0.8, 1.0});
  auto b = planner_for(ChainModel{0.8, 1.0});
  // Initial values depend only on (seed, cell, action), not on what was touched first.
  CHECK(b.value(st(2.5), 1) == a.value(st(2.5), 1));
  Rng ra = make_rng(4);
  Rng rb = make_rng(4);
  a.plan(st(0.5), Budget::iterations_only(300), ra);
  b.plan(st(0.5), Budget::iterations_only(300), rb);
  for (int c = 0; c < 3; ++c) {
    CHECK(a.values(st(c + 0.5)) == b.values(st(c + 0.5)));
  }
  UCTConfig other = config();
  other.seed = 12;
  auto d = planner_for(ChainModel{0.8, 1.0}, other);
  CHECK(d.value(st(2.5), 1) != a.value(st(2.5), 1));
  CHECK(d.value(st(2.5), 1) >= 0.0);
  CHECK(d.value(st(2.5), 1) < 0.01);
}

TEST_CASE("UCT: a time budget does at least one rollout and stops", "[planner][uct]") {
  auto uct = planner_for(ChainModel{});
  Rng rng = make_rng(1);
  const PlanReport r = uct.plan(st(0.5), Budget::seconds(0.005), rng);
  CHECK(r.iterations >= 1);
  CHECK(uct.stats().at("rollouts") == static_cast<double>(r.iterations));
  Budget both = Budget::seconds(10.0);
  both.iterations = 7;
  CHECK(uct.plan(st(0.5), both, rng).iterations == 7);
}

TEST_CASE("UCT: an empty budget plans for the default time up to the rollout cap",
          "[planner][uct]") {
  UCTConfig cfg = config();
  cfg.default_plan_time = std::chrono::milliseconds(2);
  cfg.max_rollouts_per_plan = 50;
  auto uct = planner_for(TwoArmModel{}, cfg);
  Rng rng = make_rng(1);
  const PlanReport r = uct.plan(st(0.5), Budget{}, rng);
  CHECK(r.iterations >= 1);
  CHECK(r.iterations <= 50);
  CHECK(uct.plan(st(0.5), Budget::seconds(10.0), rng).iterations == 50);
}

TEST_CASE("UCT: a moved planner keeps its values and model", "[planner][uct]") {
  STATIC_REQUIRE(std::is_move_constructible_v<UCT<TwoArmModel>>);
  auto uct = planner_for(TwoArmModel{1.0, 0.5});
  Rng rng = make_rng(1);
  uct.plan(st(0.5), Budget::iterations_only(100), rng);
  UCT<TwoArmModel> moved(std::move(uct));
  CHECK(moved.value(st(0.5), 0) == Approx(1.0).margin(1e-6));
  CHECK(moved.plan(st(0.5), Budget::iterations_only(5), rng).iterations == 5);
  CHECK(moved.stats().at("rollouts") == 105.0);
}

TEST_CASE("UCT: without a model planning does nothing", "[planner][uct]") {
  UCT<ChainModel> uct(ChainModel::space(), 2, ChainModel::rewards(), config());
  Rng rng = make_rng(1);
  uct.plan_step(st(0.5), rng);
  CHECK(uct.plan(st(0.5), Budget::seconds(0.01), rng).iterations == 0);
  CHECK(uct.stats().at("rollouts") == 0.0);
}

TEST_CASE("UCT: refuses bad input", "[planner][uct]") {
  auto uct = planner_for(ChainModel{});
  Rng rng = make_rng(1);
  const State two = st(0.5, 0.5);
  const State nan = st(std::numeric_limits<double>::quiet_NaN());
  CHECK_THROWS_AS(uct.best_action(two), std::invalid_argument);
  CHECK_THROWS_AS(uct.select_action(nan, rng), std::invalid_argument);
  CHECK_THROWS_AS(uct.plan_step(two, rng), std::invalid_argument);
  CHECK_THROWS_AS(uct.plan_step(nan, rng), std::invalid_argument);
  CHECK_THROWS_AS(uct.value(st(0.5), 2), std::out_of_range);
  CHECK_THROWS_AS(uct.action_visits(st(0.5), -1), std::out_of_range);
  CHECK_THROWS_AS(uct.observe(Experience{st(0.5), 3, 0.0, st(0.5), false}), std::out_of_range);
  CHECK(uct.stats().at("rollouts") == 0.0);
  UCTConfig bad = config();
  bad.gamma = 1.0;
  CHECK_THROWS_AS(UCT<ChainModel>(ChainModel::space(), 2, ChainModel::rewards(), bad),
                  std::invalid_argument);
  bad = config();
  bad.lambda = -0.1;
  CHECK_THROWS_AS(UCT<ChainModel>(ChainModel::space(), 2, ChainModel::rewards(), bad),
                  std::invalid_argument);
  CHECK_THROWS_AS(UCT<ChainModel>(ChainModel::space(), 2, RewardRange{1.0, 0.0}, config()),
                  std::invalid_argument);

  auto broken = planner_for(NaNModel{});
  const double before = broken.value(st(0.5), 0);
  CHECK_THROWS_AS(broken.plan_step(st(0.5), rng), std::invalid_argument);
  CHECK(broken.value(st(0.5), 0) == before);
  CHECK(broken.stats().at("rollouts") == 0.0);
}
