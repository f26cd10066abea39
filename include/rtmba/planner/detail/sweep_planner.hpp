// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief SweepPlanner: what the exact planners (ValueIteration, PolicyIteration,
/// PrioritizedSweeping) share on top of GridPlanner: their settings, the ModelCache of the
/// model's predictions, the backup of one cached prediction, plan()'s loop and the counters.
///
/// Lock order: a SweepPlanner has the mutex of its ModelCache's pending cells and the locks of
/// its GridPlanner base (the model SnapshotSlot's mutex, the ValueTable's striped cell locks). No
/// thread ever holds two of them at once: each critical section copies or swaps one datum and
/// releases it before any other lock is taken.

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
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

namespace rtmba::detail {

/// @brief The base of the planners that back up the model's cached predictions at the cells
/// within `max_steps_away` model steps of the visited ones. `Config` has gamma, max_steps_away,
/// bounds_margin_bins, q_init_lo, q_init_hi and seed; each planner names its own convergence
/// threshold and iteration limit (StopRule).
///
/// @par Thread safety
/// As the planners': set_model(), observe() (visit()), the value queries and the counters may
/// run on any thread while the planning caller (one at a time) plans; everything else belongs to
/// that caller. Copying may run while queries, observe() and set_model() run on the original.
template <Model M, class Config>
class SweepPlanner : public GridPlanner<M> {
  using Base = GridPlanner<M>;

 public:
  /// @brief best_action() and friends may run concurrently with the mutating members.
  static constexpr bool kConcurrentQueries = true;

  /// @brief Hands over a new model snapshot. Thread-safe with respect to plan_step(); the cache
  /// is refreshed at the start of the next plan_step().
  void set_model(std::shared_ptr<const M> model) { model_slot().store(std::move(model)); }

  /// @brief Sets the model snapshot without counting a model change (after loading a
  /// checkpoint); the cached predictions stay linked to it if they were at the save.
  void adopt_model(std::shared_ptr<const M> model) {
    cache_.adopt(model);
    Base::adopt_model(std::move(model));
  }

  /// @brief The parameters.
  [[nodiscard]] const Config& config() const { return cfg_; }

 protected:
  using Cache = ModelCache<M>;
  using ActionModel = typename Cache::ActionModel;
  using Successor = typename Cache::Successor;

  using Base::in_bounds;
  using Base::model_slot;
  using Base::table;

  /// @brief A planner's convergence threshold and iteration limit, by their settings' names.
  struct StopRule {
    const char* threshold_name;
    double threshold;
    const char* limit_name;
    std::int64_t limit;
  };

  /// @brief A planner named `name` (a string literal) for `num_actions` actions over `space`.
  /// @throws std::invalid_argument on gamma outside [0, 1), a negative or non-finite threshold,
  /// a limit outside limits::kSweeps, max_steps_away < 0, a negative margin or a bad table
  /// setting.
  SweepPlanner(const char* name, StateSpace space, int num_actions, Config cfg, StopRule stop)
      : Base(name,
             std::move(space),
             num_actions,
             cfg.bounds_margin_bins,
             ValueTableConfig{cfg.q_init_lo, cfg.q_init_hi, cfg.seed, 1}),
        cfg_(cfg),
        stop_(stop),
        name_(name),
        cache_(name, this->space(), num_actions, cfg.max_steps_away) {
    check_limit(cfg_.gamma, limits::kDiscountBelowOne, "gamma", name);
    check_range(stop_.threshold, 0.0, std::numeric_limits<double>::max(), stop_.threshold_name,
                name);
    check_limit(stop_.limit, limits::kSweeps, stop_.limit_name, name);
    check_range(cfg_.max_steps_away, 0, std::numeric_limits<int>::max(), "max_steps_away", name);
  }

  /// @brief Checks `e` (naming `where`, a string literal) and records its state's cell as
  /// visited; returns the cell. Thread-safe.
  /// @throws std::invalid_argument / std::out_of_range on a bad experience (nothing recorded).
  std::int64_t visit(const Experience& e, const char* where) {
    check_experience(e, this->num_features(), this->num_actions(), where);
    const std::int64_t id = this->space().index_unchecked(e.state);
    cache_.mark_visited(id);
    return id;
  }

  /// @brief Checks `from` (naming `where`) and brings the cache up to the latest model, calling
  /// `on_refresh(node, old_actions)` after each re-queried node, then `after(thrown)` whether
  /// the update threw (then it rethrows) or not. Returns false, doing nothing, before the first
  /// set_model().
  template <class OnRefresh, class After>
  bool refresh(const State& from, const char* where, OnRefresh&& on_refresh, After&& after) {
    check_state(from, this->num_features(), where);
    const std::shared_ptr<const M> model = model_slot().load();
    if (!model) {
      return false;
    }
    try {
      cache_.update(
          *model, model, this->space().index_unchecked(from), this->space(),
          [this](const State& s) { return in_bounds(s); }, on_refresh);
    } catch (...) {
      after(true);
      throw;
    }
    after(false);
    return true;
  }

  /// @brief plan(): `step()` (one plan_step) until `done()`, the budget is spent or the stop
  /// rule's limit is reached; converged if `done()` with planned states. Checks `from` (naming
  /// `where`).
  template <class Step, class Done>
  PlanReport plan_until(
      const State& from, const Budget& budget, const char* where, Step&& step, Done&& done) {
    check_state(from, this->num_features(), where);
    const auto start = std::chrono::steady_clock::now();
    PlanReport report;
    const std::int64_t limit = std::min(budget.iterations.value_or(stop_.limit), stop_.limit);
    while (report.iterations < limit) {
      if (budget.time && std::chrono::steady_clock::now() - start >= *budget.time) {
        break;
      }
      step();
      ++report.iterations;
      if (cache_.nodes().empty() || done()) {
        report.converged = !cache_.nodes().empty();
        break;
      }
    }
    return report;
  }

  /// @brief R(s, a) + gamma * (1 - term) * sum_s' P(s') v(s') for one cached prediction.
  [[nodiscard]] double backup(const ActionModel& am, const std::vector<double>& v) const {
    double future = 0.0;
    for (const Successor& s : am.successors) {
      future += s.probability * v[static_cast<std::size_t>(s.node)];
    }
    return am.reward + cfg_.gamma * am.continue_probability * future;
  }

  /// @brief Appends to `q` (node * num_actions + a) and `v` (max_a q per node) the initial
  /// values of the nodes the cache added since `v` was last grown.
  void grow_rows(std::vector<double>& q, std::vector<double>& v) const {
    const auto na = static_cast<std::size_t>(this->num_actions());
    for (std::size_t i = v.size(); i < cache_.nodes().size(); ++i) {
      const std::int64_t id = cache_.nodes()[i].id;
      for (std::size_t a = 0; a < na; ++a) {
        q.push_back(table().initial_value(id, static_cast<Action>(a)));
      }
      v.push_back(*std::max_element(q.end() - static_cast<std::ptrdiff_t>(na), q.end()));
    }
  }

  /// @brief The planner's own counters `own` with model_queries, states, max_change,
  /// table_cells, table_bytes and table_evicted.
  [[nodiscard]] Stats counters(Stats own, double max_change) const {
    own.emplace("model_queries", static_cast<double>(cache_.queries()));
    own.emplace("states", static_cast<double>(cache_.states()));
    own.emplace("max_change", max_change);
    own.emplace("table_cells", static_cast<double>(table().allocated_cells()));
    own.emplace("table_bytes", static_cast<double>(table().memory_bytes()));
    own.emplace("table_evicted", static_cast<double>(table().evicted_cells()));
    return own;
  }

  /// @brief The settings checked on load, in the checkpoint's order: the grid, gamma, the stop
  /// rule, max_steps_away, the initial values' range and the seed.
  void settings(SettingsCoder& s) const {
    s.grid(this->space(), this->num_actions());
    s.f64("gamma", cfg_.gamma);
    s.f64(stop_.threshold_name, stop_.threshold);
    s.i64(stop_.limit_name, stop_.limit);
    s.i64("max_steps_away", cfg_.max_steps_away);
    s.f64("q_init_lo", cfg_.q_init_lo);
    s.f64("q_init_hi", cfg_.q_init_hi);
    s.i64("seed", static_cast<std::int64_t>(cfg_.seed));
  }

  /// @brief The start of every save(): the settings, the table and the planned nodes with their
  /// cached predictions.
  void save_head(BinaryWriter& w) const {
    SettingsCoder out(name_, w);
    settings(out);
    this->save_grid(w);
    cache_.save_nodes(w, model_slot().load());
  }

  /// @brief What load_head() parsed, for the derived load() to commit (cannot throw).
  struct LoadedHead {
    typename Base::LoadedGrid grid;
    typename Cache::Loaded cache;
  };

  /// @brief Parses what save_head() wrote, changing nothing.
  /// @throws CheckpointError on a mismatch or corruption.
  [[nodiscard]] LoadedHead load_head(BinaryReader& r) const {
    SettingsCoder in(name_, r);
    settings(in);
    LoadedHead head{this->load_grid(r), {}};
    cache_.load_nodes(r, head.cache);
    return head;
  }

  /// @brief Installs what load_head() and the derived load() parsed into `head`.
  void commit_head(LoadedHead&& head) noexcept {
    this->commit_grid(std::move(head.grid));
    cache_.commit(std::move(head.cache));
  }

  /// @brief The planned states and the cached predictions.
  [[nodiscard]] Cache& cache() { return cache_; }

  /// @brief See cache().
  [[nodiscard]] const Cache& cache() const { return cache_; }

 private:
  // Set at construction (or by a copy, a move or an assignment, with exclusive access), read-only
  // after. The values and the snapshot live in the base.
  Config cfg_;
  StopRule stop_;
  const char* name_;

  // The planned states and the cached predictions (the pending cells are thread-safe; the rest
  // is owned by the plan_step() caller).
  Cache cache_;
};

}  // namespace rtmba::detail
