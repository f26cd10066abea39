// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief ValueIteration: exact planning on a model's predictions at the cells of a StateSpace.
///
/// Lock order: ValueIteration has the mutex of its detail::ModelCache's pending cells and the
/// locks of its detail::GridPlanner base: the mutex of the model SnapshotSlot and the ValueTable's
/// striped cell locks. No thread ever holds two of them at once: each critical section copies or
/// swaps one datum and releases it before any other lock is taken.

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
#include <rtmba/planner/detail/grid_planner.hpp>
#include <rtmba/planner/detail/model_cache.hpp>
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
class ValueIteration : public detail::GridPlanner<M> {
  using Base = detail::GridPlanner<M>;

 public:
  /// @brief best_action() and friends may run concurrently with the mutating members.
  static constexpr bool kConcurrentQueries = true;

  /// @brief A planner for `num_actions` actions over the cells of `space`.
  /// @throws std::invalid_argument on gamma outside [0, 1) (value iteration with gamma 1 need
  /// not converge), a negative or non-finite tolerance,
  /// max_sweeps < 1, max_steps_away < 0, a negative margin, or a bad table setting.
  ValueIteration(StateSpace space, int num_actions, ValueIterationConfig cfg = {})
      : Base("ValueIteration",
             std::move(space),
             num_actions,
             cfg.bounds_margin_bins,
             ValueTableConfig{cfg.q_init_lo, cfg.q_init_hi, cfg.seed, 1}),
        cfg_(cfg),
        cache_("ValueIteration", this->space(), num_actions, cfg.max_steps_away) {
    detail::check_limit(cfg_.gamma, limits::kDiscountBelowOne, "gamma", "ValueIteration");
    detail::check_range(cfg_.tolerance, 0.0, std::numeric_limits<double>::max(), "tolerance",
                        "ValueIteration");
    detail::check_limit(cfg_.max_sweeps, limits::kSweeps, "max_sweeps", "ValueIteration");
    detail::check_range(cfg_.max_steps_away, 0, std::numeric_limits<int>::max(), "max_steps_away",
                        "ValueIteration");
  }

  /// @brief Hands over a new model snapshot. Thread-safe with respect to plan_step(); the cache
  /// is refreshed at the start of the next plan_step().
  void set_model(std::shared_ptr<const M> model) { model_slot().store(std::move(model)); }

  /// @brief Records the cell of `e.state` as visited (a state to plan from).
  /// @throws std::invalid_argument / std::out_of_range on a bad experience (nothing recorded).
  void observe(const Experience& e) {
    detail::check_experience(e, this->num_features(), this->num_actions(),
                             "ValueIteration::observe");
    cache_.mark_visited(this->space().index_unchecked(e.state));
  }

  /// @brief One sweep over the planned states (after re-querying the model where it changed and
  /// adding newly visited and newly reachable states). A no-op before the first set_model().
  /// @throws std::invalid_argument on a bad `from` or a prediction with a non-finite or
  /// wrongly sized value (the values stay as they were; the cache stays consistent).
  void plan_step(const State& from, Rng& /*rng*/) {
    detail::check_state(from, this->num_features(), "ValueIteration::plan_step");
    const std::shared_ptr<const M> model = model_slot().load();
    if (!model) {
      return;
    }
    try {
      cache_.update(
          *model, model, this->space().index_unchecked(from), this->space(),
          [this](const State& s) { return in_bounds(s); },
          [](std::int32_t, const std::vector<ActionModel>&) {});
    } catch (...) {
      grow();
      throw;
    }
    grow();
    sweep();
  }

  /// @brief Sweeps until converged (the largest change is below tolerance), the budget is spent
  /// or max_sweeps sweeps are done. The iteration unit is one sweep.
  PlanReport plan(const State& from, const Budget& budget, Rng& rng) {
    detail::check_state(from, this->num_features(), "ValueIteration::plan");
    const auto start = std::chrono::steady_clock::now();
    PlanReport report;
    const std::int64_t limit =
        std::min(budget.iterations.value_or(cfg_.max_sweeps), cfg_.max_sweeps);
    while (report.iterations < limit) {
      if (budget.time && std::chrono::steady_clock::now() - start >= *budget.time) {
        break;
      }
      plan_step(from, rng);
      ++report.iterations;
      if (cache_.nodes().empty() || last_change_.load() < cfg_.tolerance) {
        report.converged = !cache_.nodes().empty();
        break;
      }
    }
    return report;
  }

  /// @brief Work counters: sweeps, model_queries (predict calls), states (planned cells),
  /// max_change (of the last sweep), table_cells, table_bytes and table_evicted. Thread-safe.
  [[nodiscard]] Stats stats() const {
    return Stats{{"sweeps", static_cast<double>(sweeps_.load())},
                 {"model_queries", static_cast<double>(cache_.queries())},
                 {"states", static_cast<double>(cache_.states())},
                 {"max_change", last_change_.load()},
                 {"table_cells", static_cast<double>(table().allocated_cells())},
                 {"table_bytes", static_cast<double>(table().memory_bytes())},
                 {"table_evicted", static_cast<double>(table().evicted_cells())}};
  }

  /// @brief The name of this planner type in checkpoints.
  static constexpr std::string_view kCheckpointType = "ValueIteration";

  /// @brief Writes the settings (checked on load), the table, the planned set with its cached
  /// predictions, the pending and stale cells and the statistics (docs/checkpoints.md), so a
  /// loaded planner continues exactly. Needs the plan steps paused.
  void save(BinaryWriter& w) const {
    SettingsCoder settings_out("ValueIteration", w);
    settings(settings_out);
    this->save_grid(w);
    cache_.save_nodes(w, model_slot().load());
    w.f64s(q_);
    w.f64s(v_);
    cache_.save_stale(w);
    w.i64(sweeps_.load());
    cache_.save_queries(w);
    w.f64(last_change_.load());
  }

  /// @brief Replaces the planner's state with what save() wrote; the model snapshot is kept
  /// (set it with adopt_model(), which also restores the cache's link to it). Needs exclusive
  /// access.
  /// @throws CheckpointError naming both values on a mismatch, or the value and the limit on
  /// corruption; then this planner is unchanged.
  void load(BinaryReader& r) {
    SettingsCoder settings_in("ValueIteration", r);
    settings(settings_in);
    auto grid = this->load_grid(r);
    typename Cache::Loaded loaded;
    cache_.load_nodes(r, loaded);
    const std::size_t nn = loaded.nodes.size();
    const auto na = static_cast<std::size_t>(this->num_actions());
    std::vector<double> q;
    std::vector<double> v;
    r.f64s("ValueIteration values", nn * na, q);
    r.f64s("ValueIteration node values", nn, v);
    cache_.load_stale(r, loaded);
    const std::int64_t sweeps =
        r.i64_in("ValueIteration sweeps", 0, std::numeric_limits<std::int64_t>::max());
    cache_.load_queries(r, loaded);
    const double last_change = r.f64("ValueIteration last change");
    this->commit_grid(std::move(grid));
    cache_.commit(std::move(loaded));
    q_ = std::move(q);
    v_ = std::move(v);
    sweeps_.store(sweeps);
    last_change_.store(last_change);
  }

  /// @brief Sets the model snapshot without counting a model change (after loading a
  /// checkpoint); the cached predictions stay linked to it if they were at the save.
  void adopt_model(std::shared_ptr<const M> model) {
    cache_.adopt(model);
    Base::adopt_model(std::move(model));
  }

  /// @brief The parameters.
  [[nodiscard]] const ValueIterationConfig& config() const { return cfg_; }

 private:
  using Cache = detail::ModelCache<M>;
  using ActionModel = typename Cache::ActionModel;
  using Successor = typename Cache::Successor;

  using Base::in_bounds;
  using Base::model_slot;
  using Base::table;

  // Appends the initial values of the nodes the cache added since the last call.
  void grow() {
    const auto na = static_cast<std::size_t>(this->num_actions());
    for (std::size_t i = v_.size(); i < cache_.nodes().size(); ++i) {
      const std::int64_t id = cache_.nodes()[i].id;
      for (std::size_t a = 0; a < na; ++a) {
        q_.push_back(table().initial_value(id, static_cast<Action>(a)));
      }
      v_.push_back(*std::max_element(q_.end() - static_cast<std::ptrdiff_t>(na), q_.end()));
    }
  }

  void settings(SettingsCoder& s) const {
    s.grid(this->space(), this->num_actions());
    s.f64("gamma", cfg_.gamma);
    s.f64("tolerance", cfg_.tolerance);
    s.i64("max_sweeps", cfg_.max_sweeps);
    s.i64("max_steps_away", cfg_.max_steps_away);
    s.f64("q_init_lo", cfg_.q_init_lo);
    s.f64("q_init_hi", cfg_.q_init_hi);
    s.i64("seed", static_cast<std::int64_t>(cfg_.seed));
  }

  // One in-place (Gauss-Seidel) sweep; publishes each changed row to the table.
  void sweep() {
    const auto na = static_cast<std::size_t>(this->num_actions());
    auto& nodes = cache_.nodes();
    double largest = 0.0;
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      auto& n = nodes[i];
      double* q = &q_[i * na];
      double row_change = 0.0;
      double best = -std::numeric_limits<double>::infinity();
      for (std::size_t a = 0; a < na; ++a) {
        const ActionModel& am = n.actions[a];
        double future = 0.0;
        for (const Successor& s : am.successors) {
          future += s.probability * v_[static_cast<std::size_t>(s.node)];
        }
        const double nq = am.reward + cfg_.gamma * am.continue_probability * future;
        row_change = std::max(row_change, std::abs(nq - q[a]));
        q[a] = nq;
        best = std::max(best, nq);
      }
      v_[i] = best;
      largest = std::max(largest, row_change);
      if (row_change > 0.0 || !n.published) {
        table().update(n.id, [&](CellView c) { std::copy(q, q + na, c.q.begin()); });
        n.published = true;
      }
    }
    last_change_.store(largest);
    sweeps_.add(1);
  }

  // Set at construction (or by a copy, a move or an assignment, with exclusive access), read-only
  // after. The values and the snapshot live in the base.
  ValueIterationConfig cfg_;

  // The planned states and the cached predictions (the pending cells are thread-safe; the rest
  // is owned by the plan_step() caller, as q_ and v_).
  detail::ModelCache<M> cache_;

  // Owned by the plan_step() caller (plan_step calls never overlap); no other member reads them.
  std::vector<double> q_;  // node * num_actions + a
  std::vector<double> v_;  // max_a q_ per node

  // Statistics, written by plan_step(), read by stats() on any thread.
  detail::RelaxedAtomic<std::int64_t> sweeps_;
  detail::RelaxedAtomic<double> last_change_{std::numeric_limits<double>::infinity()};
};

}  // namespace rtmba
