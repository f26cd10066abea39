// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief ValueIteration: exact planning on a model's predictions at the cells of a StateSpace.
///
/// Lock order: ValueIteration has the locks of its detail::SweepPlanner base (the mutex of the
/// ModelCache's pending cells, the model SnapshotSlot's mutex and the ValueTable's striped cell
/// locks) and no other. No thread ever holds two of them at once.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/planner/detail/sweep_planner.hpp>
#include <rtmba/planner/value_table.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/checkpoint_settings.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Parameters of ValueIteration (defaults: the reference,
/// docs/reference.md#value-iteration).
struct ValueIterationConfig {
  /// @brief The discount factor.
  double gamma = kDefaultGamma;
  /// @brief plan() stops once a sweep changes no Q value by more than this (reference MIN_ERROR).
  double tolerance = 1e-4;
  /// @brief plan() does at most this many sweeps per call (reference: 500,000).
  std::int64_t max_sweeps = 500000;
  /// @brief States more than this many model steps from a visited state are not planned on; a
  /// transition into one is treated as a self-loop (reference MAX_STEPS).
  int max_steps_away = 100;
  /// @brief A predicted successor outside the bounds by more than this many bin widths (on any
  /// feature) is replaced by the state itself (reference: by EPSILON).
  double bounds_margin_bins = 1e-3;
  /// @brief Q starts uniform in [q_init_lo, q_init_hi) (reference: U(0, 0.01)).
  double q_init_lo = 0.0;
  /// @brief See q_init_lo.
  double q_init_hi = 0.01;
  /// @brief Seeds the initial values (a pure function of seed, cell and action).
  std::uint64_t seed = 0;
};

/// @brief Value iteration over the discretized states reachable from visited ones:
/// Q(s, a) = R(s, a) + gamma * (1 - term(s, a)) * sum_s' P(s' | s, a) max_a' Q(s', a'), with the
/// model's `predict()` queried at cell centres.
///
/// The paper's exact-planning baseline (Hester, Quinlan & Stone, ICRA 2012, section IV-A: model
/// update plus value iteration to convergence every step; Sutton & Barto 1998). As in the reference
/// (docs/reference.md#value-iteration) states are the StateSpace cells within `max_steps_away`
/// model steps of a visited cell (observe() marks the cell of each real experience, plan_step() the
/// cell it plans from), successors out of bounds map to the state itself, and sweeps run in place
/// until the largest change is below `tolerance`. Unlike the reference, predictions are cached per
/// (cell, action) and re-queried only where the model can have changed: for a model satisfying
/// ReportsChanges whose version advanced by exactly one, only cells whose box meets a changed
/// region; otherwise every cached cell. A prediction with no outcomes (the model knows nothing) is
/// a self-loop; outcome probabilities are normalised to sum to 1 (the cache is
/// detail::ModelCache, shared with PolicyIteration and PrioritizedSweeping). The value queries
/// (best_action(), select_action(), values(), value()), model(), space(), num_features() and
/// num_actions() are those of detail::GridPlanner, shared with UCT.
///
/// @par Thread safety
/// Thread-compatible, plus: best_action(), select_action(), values(), value() and stats() may run
/// on any thread while plan_step(), plan(), set_model() or observe() run on another
/// (kConcurrentQueries); set_model() and observe() may also run concurrently with plan_step().
/// plan_step() and plan() must not overlap each other (kParallelPlanSteps is not declared).
/// Copying gives an independent planner with the same values, planned states, cached predictions,
/// settings, statistics and model snapshot (the locks are fresh); it may run while queries,
/// observe() and set_model() run on the original, but not plan_step() or plan() (their cache
/// belongs to the planning caller). Assigning to a planner and moving from one need exclusive
/// access to it.
///
/// @code
/// ValueIteration<RandomForest> vi(StateSpace::uniform(env.bounds(), 100), env.num_actions());
/// vi.set_model(std::make_shared<const RandomForest>(forest));
/// vi.observe(experience);
/// PlanReport r = vi.plan(state, Budget::seconds(10), rng);   // sweeps until converged
/// Action a = vi.best_action(state);
/// @endcode
template <Model M>
class ValueIteration : public detail::SweepPlanner<M, ValueIterationConfig> {
  using Base = detail::SweepPlanner<M, ValueIterationConfig>;

 public:
  /// @brief A planner for `num_actions` actions over the cells of `space`.
  /// @throws std::invalid_argument on gamma outside [0, 1) (value iteration with gamma 1 need
  /// not converge), a negative or non-finite tolerance,
  /// max_sweeps < 1, max_steps_away < 0, a negative margin, or a bad table setting.
  ValueIteration(StateSpace space, int num_actions, ValueIterationConfig cfg = {})
      : Base("ValueIteration",
             std::move(space),
             num_actions,
             cfg,
             {"tolerance", cfg.tolerance, "max_sweeps", cfg.max_sweeps}) {}

  /// @brief Records the cell of `e.state` as visited (a state to plan from).
  /// @throws std::invalid_argument / std::out_of_range on a bad experience (nothing recorded).
  void observe(const Experience& e) { this->visit(e, "ValueIteration::observe"); }

  /// @brief One sweep over the planned states (after re-querying the model where it changed and
  /// adding newly visited and newly reachable states). A no-op before the first set_model().
  /// @throws std::invalid_argument on a bad `from` or a prediction with a non-finite or
  /// wrongly sized value (the values stay as they were; the cache stays consistent).
  void plan_step(const State& from, Rng& /*rng*/) {
    if (this->refresh(
            from, "ValueIteration::plan_step", [](std::int32_t, const std::vector<ActionModel>&) {},
            [this](bool) { this->grow_rows(q_, v_); })) {
      sweep();
    }
  }

  /// @brief Sweeps until converged (the largest change is below tolerance), the budget is spent
  /// or max_sweeps sweeps are done. The iteration unit is one sweep.
  PlanReport plan(const State& from, const Budget& budget, Rng& rng) {
    return this->plan_until(
        from, budget, "ValueIteration::plan", [&] { plan_step(from, rng); },
        [this] { return last_change_.load() < this->config().tolerance; });
  }

  /// @brief Work counters: sweeps, model_queries (predict calls), states (planned cells),
  /// max_change (of the last sweep), table_cells, table_bytes and table_evicted. Thread-safe.
  [[nodiscard]] Stats stats() const {
    return this->counters({{"sweeps", static_cast<double>(sweeps_.load())}}, last_change_.load());
  }

  /// @brief The name of this planner type in checkpoints.
  static constexpr std::string_view kCheckpointType = "ValueIteration";

  /// @brief Writes the settings (checked on load), the table, the planned set with its cached
  /// predictions, the pending and stale cells and the statistics (docs/checkpoints.md), so a
  /// loaded planner continues exactly. Needs the plan steps paused.
  void save(BinaryWriter& w) const {
    this->save_head(w);
    w.f64s(q_);
    w.f64s(v_);
    this->cache().save_stale(w);
    w.i64(sweeps_.load());
    this->cache().save_queries(w);
    w.f64(last_change_.load());
  }

  /// @brief Replaces the planner's state with what save() wrote; the model snapshot is kept
  /// (set it with adopt_model(), which also restores the cache's link to it). Needs exclusive
  /// access.
  /// @throws CheckpointError naming both values on a mismatch, or the value and the limit on
  /// corruption; then this planner is unchanged.
  void load(BinaryReader& r) {
    auto head = this->load_head(r);
    const std::size_t nn = head.cache.nodes.size();
    const auto na = static_cast<std::size_t>(this->num_actions());
    std::vector<double> q;
    std::vector<double> v;
    r.f64s("ValueIteration values", nn * na, q);
    r.f64s("ValueIteration node values", nn, v);
    this->cache().load_stale(r, head.cache);
    const std::int64_t sweeps =
        r.i64_in("ValueIteration sweeps", 0, std::numeric_limits<std::int64_t>::max());
    this->cache().load_queries(r, head.cache);
    const double last_change = r.f64("ValueIteration last change");
    this->commit_head(std::move(head));
    q_ = std::move(q);
    v_ = std::move(v);
    sweeps_.store(sweeps);
    last_change_.store(last_change);
  }

 private:
  using typename Base::ActionModel;

  // One in-place (Gauss-Seidel) sweep; publishes each changed row to the table.
  void sweep() {
    const auto na = static_cast<std::size_t>(this->num_actions());
    auto& nodes = this->cache().nodes();
    double largest = 0.0;
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      auto& n = nodes[i];
      double* q = &q_[i * na];
      double row_change = 0.0;
      double best = -std::numeric_limits<double>::infinity();
      for (std::size_t a = 0; a < na; ++a) {
        const double nq = this->backup(n.actions[a], v_);
        row_change = std::max(row_change, std::abs(nq - q[a]));
        q[a] = nq;
        best = std::max(best, nq);
      }
      v_[i] = best;
      largest = std::max(largest, row_change);
      if (row_change > 0.0 || !n.published) {
        this->table().update(n.id, [&](CellView c) { std::copy(q, q + na, c.q.begin()); });
        n.published = true;
      }
    }
    last_change_.store(largest);
    sweeps_.add(1);
  }

  // Owned by the plan_step() caller (plan_step calls never overlap); no other member reads them.
  std::vector<double> q_;  // node * num_actions + a
  std::vector<double> v_;  // max_a q_ per node

  // Statistics, written by plan_step(), read by stats() on any thread.
  detail::RelaxedAtomic<std::int64_t> sweeps_;
  detail::RelaxedAtomic<double> last_change_{std::numeric_limits<double>::infinity()};
};

}  // namespace rtmba
