// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief ValueIteration: exact planning on a model's predictions at the cells of a StateSpace.
///
/// Lock order: ValueIteration has the mutex of its PendingCells (`pending_`) and the locks of its
/// detail::GridPlanner base: the mutex of the model SnapshotSlot and the ValueTable's striped cell
/// locks. No thread ever holds two of them at once: each critical section copies or swaps one
/// datum and releases it before any other lock is taken.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <memory>
#include <mutex>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/planner/detail/grid_planner.hpp>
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
/// a self-loop; outcome probabilities are normalised to sum to 1. The value queries (best_action(),
/// select_action(), values(), value()), model(), space(), num_features() and num_actions() are
/// those of detail::GridPlanner, shared with UCT.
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
        cfg_(cfg) {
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
    pending_.push(this->space().index_unchecked(e.state));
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
    if (model != planned_model_) {
      mark_changed(*model);
      planned_model_ = model;
    }
    std::vector<std::int64_t> visited = pending_.take();
    visited.push_back(this->space().index_unchecked(from));
    for (const std::int64_t id : visited) {
      reach(id, 0);
    }
    refresh_stale(*model);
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
      if (nodes_.empty() || last_change_.load() < cfg_.tolerance) {
        report.converged = !nodes_.empty();
        break;
      }
    }
    return report;
  }

  /// @brief Work counters: sweeps, model_queries (predict calls), states (planned cells),
  /// max_change (of the last sweep), table_cells and table_bytes. Thread-safe.
  [[nodiscard]] Stats stats() const {
    return Stats{{"sweeps", static_cast<double>(sweeps_.load())},
                 {"model_queries", static_cast<double>(queries_.load())},
                 {"states", static_cast<double>(states_.load())},
                 {"max_change", last_change_.load()},
                 {"table_cells", static_cast<double>(table().allocated_cells())},
                 {"table_bytes", static_cast<double>(table().memory_bytes())}};
  }

  /// @brief The parameters.
  /// @brief The name of this planner type in checkpoints.
  static constexpr std::string_view kCheckpointType = "ValueIteration";

  /// @brief Writes the settings (checked on load), the table, the planned set with its cached
  /// predictions, the pending and stale cells and the statistics (docs/checkpoints.md), so a
  /// loaded planner continues exactly. Needs the plan steps paused.
  void save(BinaryWriter& w) const {
    SettingsCoder settings_out("ValueIteration", w);
    settings(settings_out);
    this->save_grid(w);
    const std::vector<std::int64_t> pending = pending_.snapshot();
    w.size(pending.size());
    for (const std::int64_t id : pending) {
      w.i64(id);
    }
    w.boolean(planned_model_ != nullptr && planned_model_ == model_slot().load());
    w.u64(planned_version_);
    w.size(nodes_.size());
    for (const Node& n : nodes_) {
      w.i64(n.id);
      w.i32(n.depth);
      w.boolean(n.stale);
      w.boolean(n.published);
      w.boolean(!n.actions.empty());
      for (const ActionModel& am : n.actions) {
        w.f64(am.reward);
        w.f64(am.continue_probability);
        w.size(am.successors.size());
        for (const Successor& su : am.successors) {
          w.i32(su.node);
          w.f64(su.probability);
        }
      }
    }
    w.f64s(q_);
    w.f64s(v_);
    w.size(stale_.size());
    for (const std::int32_t node : stale_) {
      w.i32(node);
    }
    w.i64(sweeps_.load());
    w.i64(queries_.load());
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
    const std::int64_t cells = this->space().size();
    const auto na = static_cast<std::size_t>(this->num_actions());
    const std::size_t np =
        r.count("ValueIteration pending cells", static_cast<std::uint64_t>(-1), 8);
    std::vector<std::int64_t> pending(np);
    for (std::int64_t& id : pending) {
      id = r.i64_in("ValueIteration pending cell", 0, cells - 1);
    }
    const bool planned_current = r.boolean("ValueIteration planned model is current");
    const std::uint64_t planned_version = r.u64("ValueIteration planned version");
    const std::size_t nn = r.count(
        "ValueIteration nodes",
        static_cast<std::uint64_t>(std::numeric_limits<std::int32_t>::max()), 8 + 4 + 3 + 16 * na);
    std::vector<Node> nodes(nn);
    std::unordered_map<std::int64_t, std::int32_t> node_of;
    node_of.reserve(nn);
    for (std::size_t i = 0; i < nn; ++i) {
      Node& n = nodes[i];
      n.id = r.i64_in("ValueIteration node cell", 0, cells - 1);
      n.depth = r.i32_in("ValueIteration node depth", 0, cfg_.max_steps_away);
      n.stale = r.boolean("ValueIteration node stale");
      n.published = r.boolean("ValueIteration node published");
      if (!node_of.emplace(n.id, static_cast<std::int32_t>(i)).second) {
        r.fail("ValueIteration node cell " + std::to_string(n.id) + " appears twice");
      }
      if (r.boolean("ValueIteration node has predictions")) {
        n.actions.resize(na);
        for (ActionModel& am : n.actions) {
          am.reward = r.finite("ValueIteration predicted reward");
          am.continue_probability = r.finite("ValueIteration continue probability");
          if (am.continue_probability < 0.0 || am.continue_probability > 1.0) {
            r.fail("ValueIteration continue probability is " +
                   std::to_string(am.continue_probability) + ", expected [0, 1]");
          }
          const std::size_t ns = r.count("ValueIteration successors", nn, 12);
          am.successors.resize(ns);
          for (Successor& su : am.successors) {
            su.node = r.i32_in("ValueIteration successor", 0, static_cast<std::int32_t>(nn) - 1);
            su.probability = r.finite("ValueIteration successor probability");
          }
        }
      } else if (!n.stale) {
        r.fail("ValueIteration node " + std::to_string(i) + " has no predictions but is not stale");
      }
    }
    std::vector<double> q;
    std::vector<double> v;
    r.f64s("ValueIteration values", nn * na, q);
    r.f64s("ValueIteration node values", nn, v);
    const std::size_t ns = r.count("ValueIteration stale nodes", nn, 4);
    std::deque<std::int32_t> stale;
    std::vector<bool> queued(nn, false);
    for (std::size_t i = 0; i < ns; ++i) {
      const std::int32_t node =
          r.i32_in("ValueIteration stale node", 0, static_cast<std::int32_t>(nn) - 1);
      if (queued[static_cast<std::size_t>(node)] || !nodes[static_cast<std::size_t>(node)].stale) {
        r.fail("ValueIteration stale node " + std::to_string(node) +
               " is queued twice or not marked stale");
      }
      queued[static_cast<std::size_t>(node)] = true;
      stale.push_back(node);
    }
    for (std::size_t i = 0; i < nn; ++i) {
      if (nodes[i].stale && !queued[i]) {
        r.fail("ValueIteration node " + std::to_string(i) + " is stale but not queued");
      }
    }
    const std::int64_t sweeps =
        r.i64_in("ValueIteration sweeps", 0, std::numeric_limits<std::int64_t>::max());
    const std::int64_t queries =
        r.i64_in("ValueIteration queries", 0, std::numeric_limits<std::int64_t>::max());
    const double last_change = r.f64("ValueIteration last change");
    this->commit_grid(std::move(grid));
    pending_.replace(std::move(pending));
    planned_current_on_adopt_ = planned_current;
    planned_model_ = nullptr;
    planned_version_ = planned_version;
    nodes_ = std::move(nodes);
    node_of_ = std::move(node_of);
    q_ = std::move(q);
    v_ = std::move(v);
    stale_ = std::move(stale);
    sweeps_.store(sweeps);
    queries_.store(queries);
    states_.store(static_cast<std::int64_t>(nodes_.size()));
    last_change_.store(last_change);
  }

  /// @brief Sets the model snapshot without counting a model change (after loading a
  /// checkpoint); the cached predictions stay linked to it if they were at the save.
  void adopt_model(std::shared_ptr<const M> model) {
    if (planned_current_on_adopt_) {
      planned_model_ = model;
      planned_current_on_adopt_ = false;
    }
    Base::adopt_model(std::move(model));
  }

  [[nodiscard]] const ValueIterationConfig& config() const { return cfg_; }

 private:
  struct Successor {
    std::int32_t node;
    double probability;
  };

  struct ActionModel {
    double reward = 0.0;
    double continue_probability = 0.0;  // 1 - termination
    std::vector<Successor> successors;
  };

  struct Node {
    std::int64_t id = 0;
    int depth = 0;
    bool stale = true;
    bool published = false;  // its row has been written to the table at least once
    std::vector<ActionModel> actions;
  };

  using Base::in_bounds;
  using Base::model_slot;
  using Base::table;

  // The cells observe() marked since the last plan_step(), handed over under their own mutex.
  // Copying copies the cells under the source's mutex; the mutex itself is fresh.
  class PendingCells {
   public:
    PendingCells() = default;

    PendingCells(const PendingCells& other) : cells_(other.copy()) {}

    PendingCells& operator=(const PendingCells& other) {
      if (this != &other) {
        std::vector<std::int64_t> cells = other.copy();
        std::lock_guard lk(mu_);
        cells_.swap(cells);
      }
      return *this;
    }

    ~PendingCells() = default;

    // No move members are declared, so a move is this copy.

    void push(std::int64_t id) {
      std::lock_guard lk(mu_);
      cells_.push_back(id);
    }

    [[nodiscard]] std::vector<std::int64_t> snapshot() const { return copy(); }

    void replace(std::vector<std::int64_t> cells) {
      std::lock_guard lk(mu_);
      cells_.swap(cells);
    }

    [[nodiscard]] std::vector<std::int64_t> take() {
      std::vector<std::int64_t> out;
      std::lock_guard lk(mu_);
      out.swap(cells_);
      return out;
    }

   private:
    [[nodiscard]] std::vector<std::int64_t> copy() const {
      std::lock_guard lk(mu_);
      return cells_;
    }

    mutable std::mutex mu_;
    std::vector<std::int64_t> cells_;  // guarded by mu_
  };

  // Adds cell `id` at `depth` steps from a visited cell, or lowers its depth (a lower depth can
  // reach further, so its successors are resolved again). Returns its node index.
  std::int32_t reach(std::int64_t id, int depth) {
    const auto [it, added] = node_of_.try_emplace(id, static_cast<std::int32_t>(nodes_.size()));
    if (added) {
      Node n;
      n.id = id;
      n.depth = depth;
      nodes_.push_back(std::move(n));
      for (int a = 0; a < this->num_actions(); ++a) {
        q_.push_back(table().initial_value(id, a));
      }
      v_.push_back(*std::max_element(q_.end() - this->num_actions(), q_.end()));
      stale_.push_back(it->second);
      states_.store(static_cast<std::int64_t>(nodes_.size()));
    } else if (depth < nodes_[static_cast<std::size_t>(it->second)].depth) {
      Node& n = nodes_[static_cast<std::size_t>(it->second)];
      n.depth = depth;
      mark_stale(it->second);
    }
    return it->second;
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

  void mark_stale(std::int32_t node) {
    Node& n = nodes_[static_cast<std::size_t>(node)];
    if (!n.stale) {
      n.stale = true;
      stale_.push_back(node);
    }
  }

  // Decides which cached predictions a new snapshot may have changed.
  void mark_changed(const M& model) {
    bool all = true;
    std::vector<Region> regions;
    if constexpr (ReportsChanges<M>) {
      const auto version = static_cast<std::uint64_t>(model.version());
      if (planned_model_ && version == planned_version_) {
        return;  // same version: no prediction changed
      }
      if (planned_model_ && version == planned_version_ + 1U) {
        const ChangeSet& changes = model.last_changes();
        all = changes.all;
        regions = changes.regions;
      }
      planned_version_ = version;
    }
    const StateSpace& sp = this->space();
    for (std::size_t i = 0; i < nodes_.size(); ++i) {
      if (all || touches(sp, nodes_[i].id, regions)) {
        mark_stale(static_cast<std::int32_t>(i));
      }
    }
  }

  // Whether the box of cell `id` meets one of `regions`.
  static bool touches(const StateSpace& sp, std::int64_t id, const std::vector<Region>& regions) {
    if (regions.empty()) {
      return false;
    }
    const State c = sp.center(id);
    for (const Region& r : regions) {
      bool meets = r.lo.size() == c.size() && r.hi.size() == c.size();
      for (State::Index i = 0; meets && i < c.size(); ++i) {
        const double half = sp.axis(static_cast<int>(i)).width() / 2.0;
        meets = r.lo[i] <= c[i] + half && r.hi[i] >= c[i] - half;
      }
      if (meets) {
        return true;
      }
    }
    return false;
  }

  // Re-queries every stale node; new successors join the planned set (and the queue) as found.
  void refresh_stale(const M& model) {
    while (!stale_.empty()) {
      const std::int32_t node = stale_.front();  // first in, first out: breadth-first, so a
      stale_.pop_front();                        // node's first depth is already its lowest
      try {
        refresh(model, node);
      } catch (...) {
        stale_.push_front(node);  // still stale: a later plan_step retries it
        throw;
      }
    }
  }

  // Queries the model for every action of `node` and resolves its successors.
  void refresh(const M& model, std::int32_t node) {
    {
      Node& n0 = nodes_[static_cast<std::size_t>(node)];
      const std::int64_t id = n0.id;
      const int depth = n0.depth;
      const State centre = this->space().center(id);
      std::vector<ActionModel> actions(static_cast<std::size_t>(this->num_actions()));
      std::vector<std::pair<std::int64_t, double>> cells;
      for (int a = 0; a < this->num_actions(); ++a) {
        const Prediction p = model.predict(centre, a);
        queries_.add(1);
        ActionModel& am = actions[static_cast<std::size_t>(a)];
        detail::check_finite(p.reward, "predicted reward", "ValueIteration::plan_step");
        detail::check_range(p.termination, 0.0, 1.0, "predicted termination",
                            "ValueIteration::plan_step");
        am.reward = p.reward;
        am.continue_probability = 1.0 - p.termination;
        cells.clear();
        double total = 0.0;
        for (const Transition& t : p.outcomes) {
          detail::check_state(t.next, this->num_features(), "ValueIteration::plan_step");
          detail::check_range(t.probability, 0.0, std::numeric_limits<double>::max(),
                              "outcome probability", "ValueIteration::plan_step");
          total += t.probability;
          cells.emplace_back(in_bounds(t.next) ? this->space().index_unchecked(t.next) : id,
                             t.probability);
        }
        if (!(total > 0.0)) {
          cells.assign(1, {id, 1.0});
          total = 1.0;
        }
        std::sort(cells.begin(), cells.end());
        for (const auto& [cell, prob] : cells) {
          std::int32_t succ = node;
          if (cell != id && depth < cfg_.max_steps_away) {
            succ = reach(cell, depth + 1);
          } else if (cell != id) {
            const auto found = node_of_.find(cell);  // beyond the horizon unless already planned
            succ = found != node_of_.end() ? found->second : node;
          }
          if (!am.successors.empty() && am.successors.back().node == succ) {
            am.successors.back().probability += prob / total;
          } else {
            am.successors.push_back({succ, prob / total});
          }
        }
      }
      // reach() may have grown nodes_, so index again.
      Node& n = nodes_[static_cast<std::size_t>(node)];
      n.actions = std::move(actions);
      n.stale = false;
    }
  }

  // One in-place (Gauss-Seidel) sweep; publishes each changed row to the table.
  void sweep() {
    const auto na = static_cast<std::size_t>(this->num_actions());
    double largest = 0.0;
    for (std::size_t i = 0; i < nodes_.size(); ++i) {
      const Node& n = nodes_[i];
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
        nodes_[i].published = true;
      }
    }
    last_change_.store(largest);
    sweeps_.add(1);
  }

  // Set at construction (or by a copy, a move or an assignment, with exclusive access), read-only
  // after. The values and the snapshot live in the base.
  ValueIterationConfig cfg_;

  PendingCells pending_;  // thread-safe (its own mutex)

  // Owned by the plan_step() caller (plan_step calls never overlap); no other member reads them.
  std::shared_ptr<const M> planned_model_;  // the snapshot the cache was built from
  std::uint64_t planned_version_ = 0;
  bool planned_current_on_adopt_ = false;  // a loaded cache belongs to the next adopted model
  std::unordered_map<std::int64_t, std::int32_t> node_of_;  // cell id -> node
  std::vector<Node> nodes_;
  std::vector<double> q_;           // node * num_actions + a
  std::vector<double> v_;           // max_a q_ per node
  std::deque<std::int32_t> stale_;  // nodes whose predictions must be re-queried

  // Statistics, written by plan_step(), read by stats() on any thread.
  detail::RelaxedAtomic<std::int64_t> sweeps_;
  detail::RelaxedAtomic<std::int64_t> queries_;
  detail::RelaxedAtomic<std::int64_t> states_;
  detail::RelaxedAtomic<double> last_change_{std::numeric_limits<double>::infinity()};
};

}  // namespace rtmba
