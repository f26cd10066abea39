// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief PrioritizedSweeping: backups ordered by a priority queue of state-actions keyed by
/// their Bellman error, on a model's predictions at the cells of a StateSpace.
///
/// Lock order: PrioritizedSweeping has the mutex of its experienced state-actions
/// (`experienced_`) and the locks of its detail::SweepPlanner base (the mutex of the
/// ModelCache's pending cells, the model SnapshotSlot's mutex and the ValueTable's striped cell
/// locks). No thread ever holds two of them at once.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <unordered_map>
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

/// @brief Parameters of PrioritizedSweeping (defaults: the reference,
/// docs/reference.md#prioritized-sweeping).
struct PrioritizedSweepingConfig {
  /// @brief The discount factor.
  double gamma = kDefaultGamma;
  /// @brief A backed-up state-action joins the queue only if its value changed by more than
  /// this (reference MIN_ERROR: 0.01).
  double threshold = 0.01;
  /// @brief plan() pops at most this many state-actions per call (the reference empties the
  /// queue within its 10 s per step; 500,000 as ValueIteration's sweeps).
  std::int64_t max_updates = 500000;
  /// @brief States more than this many model steps from a visited state are not planned on
  /// (the reference has no horizon: every predicted state is planned on).
  int max_steps_away = std::numeric_limits<int>::max();
  /// @brief A predicted successor outside the bounds by more than this many bin widths (on any
  /// feature) is replaced by the state itself (reference: by EPSILON).
  double bounds_margin_bins = 1e-3;
  /// @brief Q starts uniform in [q_init_lo, q_init_hi), and a new state's first backup adds
  /// that draw again (reference: its backup plus U(0, 0.01)).
  double q_init_lo = 0.0;
  /// @brief See q_init_lo.
  double q_init_hi = 0.01;
  /// @brief Seeds the initial values (a pure function of seed, cell and action).
  std::uint64_t seed = 0;
};

/// @brief Prioritized sweeping over the discretized states reachable from visited ones.
///
/// Moore & Atkeson's prioritized sweeping (Machine Learning 13, 1993; Sutton & Barto 1998,
/// section 9.4) as the reference's planner of that name (docs/reference.md#prioritized-sweeping),
/// an alternative to the paper's exact value iteration baseline (Hester, Quinlan & Stone, ICRA
/// 2012, section IV-A). A backup of (s, a) sets Q(s, a) = R + gamma * (1 - term) * sum_s' P(s')
/// max_a' Q(s', a') and returns |change|. The predecessors of a state s' are the (s, a) whose
/// cached prediction reaches s' with a non-terminal outcome. After a model change every
/// re-queried (s, a) is backed up; each observed experience's (s, a) is backed up and put at
/// the front of the queue (as the reference does with the last experience). One plan_step()
/// pops the queue's first entry, whose state s' changed, and backs up every predecessor of s'
/// (in (state, action) order); those whose change exceeds `threshold` join the queue, ordered by
/// change (largest first, earlier first among equals; a state-action already queued moves to
/// its new place). plan() pops until the queue is empty (converged). The planned states and the
/// cached predictions are ValueIteration's (detail::ModelCache); every backup publishes its row
/// to the table, so the value queries (best_action(), select_action(), values(), value()) are
/// those of detail::GridPlanner.
///
/// @par Thread safety
/// As ValueIteration: best_action(), select_action(), values(), value() and stats() may run on
/// any thread while plan_step(), plan(), set_model() or observe() run on another
/// (kConcurrentQueries); set_model() and observe() may also run concurrently with plan_step().
/// plan_step() and plan() must not overlap each other. Copying may run while queries, observe()
/// and set_model() run on the original, but not plan_step() or plan().
///
/// @code
/// PrioritizedSweeping<TabularModel> ps(grid, env.num_actions());
/// ps.set_model(std::make_shared<const TabularModel>(model));
/// ps.observe(experience);
/// PlanReport r = ps.plan(state, Budget{}, rng);   // until the queue is empty
/// Action a = ps.best_action(state);
/// @endcode
template <Model M>
class PrioritizedSweeping : public detail::SweepPlanner<M, PrioritizedSweepingConfig> {
  using Base = detail::SweepPlanner<M, PrioritizedSweepingConfig>;

 public:
  /// @brief A planner for `num_actions` actions over the cells of `space`.
  /// @throws std::invalid_argument on gamma outside [0, 1), a negative or non-finite threshold,
  /// max_updates outside its limit, max_steps_away < 0, a negative margin, or a bad table
  /// setting.
  PrioritizedSweeping(StateSpace space, int num_actions, PrioritizedSweepingConfig cfg = {})
      : Base("PrioritizedSweeping",
             std::move(space),
             num_actions,
             cfg,
             {"threshold", cfg.threshold, "max_updates", cfg.max_updates}) {}

  /// @brief Records the cell of `e.state` as visited and (cell, e.action) as the state-action
  /// to put first in the queue at the next plan_step().
  /// @throws std::invalid_argument / std::out_of_range on a bad experience (nothing recorded).
  void observe(const Experience& e) {
    experienced_.push({this->visit(e, "PrioritizedSweeping::observe"), e.action});
  }

  /// @brief Re-queries the model where it changed (backing up what changed), queues the
  /// observed state-actions, then pops one queue entry and backs up its state's predecessors.
  /// A no-op before the first set_model().
  /// @throws std::invalid_argument on a bad `from` or a bad prediction (the cache stays
  /// consistent).
  void plan_step(const State& from, Rng& /*rng*/) {
    std::vector<std::pair<std::int32_t, bool>> refreshed;  // (node, new)
    const bool planned = this->refresh(
        from, "PrioritizedSweeping::plan_step",
        [&](std::int32_t node, const std::vector<ActionModel>& old) {
          relink(node, old);
          refreshed.emplace_back(node, old.empty());
        },
        [&](bool) {
          grow();
          for (const auto& [node, fresh] : refreshed) {
            back_up_node(node, fresh);
          }
        });
    if (!planned) {
      return;
    }
    for (const auto& [id, a] : experienced_.take()) {
      const std::int32_t node = this->cache().node_of(id);
      if (node >= 0) {
        back_up(node, a);
        enqueue(node, a, std::numeric_limits<double>::infinity());
      }
    }
    pop();
  }

  /// @brief Pops until the queue is empty (converged), the budget is spent or max_updates
  /// entries are popped. The iteration unit is one pop.
  PlanReport plan(const State& from, const Budget& budget, Rng& rng) {
    return this->plan_until(
        from, budget, "PrioritizedSweeping::plan", [&] { plan_step(from, rng); },
        [this] { return queue_.empty(); });
  }

  /// @brief Work counters: backups, pops (queue entries processed), queued (the queue's size),
  /// model_queries, states, max_change (the priority of the last finite pop; 0 before one),
  /// table_cells, table_bytes and table_evicted. Thread-safe.
  [[nodiscard]] Stats stats() const {
    return this->counters({{"backups", static_cast<double>(backups_.load())},
                           {"pops", static_cast<double>(pops_.load())},
                           {"queued", static_cast<double>(queued_.load())}},
                          last_priority_.load());
  }

  /// @brief The name of this planner type in checkpoints.
  static constexpr std::string_view kCheckpointType = "PrioritizedSweeping";

  /// @brief Writes the settings (checked on load), the table, the planned set with its cached
  /// predictions, the values, the queue, the observed state-actions and the statistics
  /// (docs/checkpoints.md); the predecessors follow from the predictions. A loaded planner
  /// continues exactly. Needs the plan steps paused.
  void save(BinaryWriter& w) const {
    this->save_head(w);
    w.f64s(q_);
    this->cache().save_stale(w);
    const auto experienced = experienced_.snapshot();
    w.size(experienced.size());
    for (const auto& [id, a] : experienced) {
      w.i64(id);
      w.i32(a);
    }
    w.size(queue_.size());
    for (const Entry& e : queue_) {
      w.i32(e.node);
      w.i32(e.action);
      w.f64(e.priority);
      w.u64(e.seq);
    }
    w.u64(seq_);
    w.i64(backups_.load());
    w.i64(pops_.load());
    this->cache().save_queries(w);
    w.f64(last_priority_.load());
  }

  /// @brief Replaces the planner's state with what save() wrote; the model snapshot is kept
  /// (set it with adopt_model()). Needs exclusive access.
  /// @throws CheckpointError naming both values on a mismatch, or the value and the limit on
  /// corruption; then this planner is unchanged.
  void load(BinaryReader& r) {
    auto head = this->load_head(r);
    const std::size_t nn = head.cache.nodes.size();
    const int na = this->num_actions();
    std::vector<double> q;
    r.f64s("PrioritizedSweeping values", nn * static_cast<std::size_t>(na), q);
    this->cache().load_stale(r, head.cache);
    const std::int64_t cells = this->space().size();
    const std::size_t ne =
        r.count("PrioritizedSweeping experienced pairs", static_cast<std::uint64_t>(-1), 12);
    std::vector<std::pair<std::int64_t, Action>> experienced(ne);
    for (auto& [id, a] : experienced) {
      id = r.i64_in("PrioritizedSweeping experienced cell", 0, cells - 1);
      a = r.i32_in("PrioritizedSweeping experienced action", 0, na - 1);
    }
    const std::size_t nq =
        r.count("PrioritizedSweeping queue", nn * static_cast<std::size_t>(na), 24);
    std::vector<Entry> entries(nq);
    for (Entry& e : entries) {
      e.node = r.i32_in("PrioritizedSweeping queued state", 0, static_cast<std::int32_t>(nn) - 1);
      e.action = r.i32_in("PrioritizedSweeping queued action", 0, na - 1);
      e.priority = r.f64("PrioritizedSweeping priority");
      if (!(e.priority > 0.0)) {  // also refuses NaN; +infinity marks an experienced pair
        r.fail("PrioritizedSweeping priority is " + std::to_string(e.priority) +
               ", expected above 0");
      }
      e.seq = r.u64("PrioritizedSweeping queue order");
    }
    const std::uint64_t seq = r.u64("PrioritizedSweeping queue counter");
    std::set<Entry> queue;
    std::unordered_map<std::uint64_t, Entry> where;
    for (const Entry& e : entries) {
      if (e.seq >= seq) {
        r.fail("PrioritizedSweeping queue order " + std::to_string(e.seq) +
               " is not below the counter " + std::to_string(seq));
      }
      if (!where.emplace(key(e.node, e.action), e).second || !queue.insert(e).second) {
        r.fail("PrioritizedSweeping state-action " + std::to_string(e.node) + ", " +
               std::to_string(e.action) + " is queued twice");
      }
    }
    const auto count = [&r](const char* what) {
      return r.i64_in(what, 0, std::numeric_limits<std::int64_t>::max());
    };
    const std::int64_t backups = count("PrioritizedSweeping backups");
    const std::int64_t pops = count("PrioritizedSweeping pops");
    this->cache().load_queries(r, head.cache);
    const double last_priority = r.f64("PrioritizedSweeping last priority");
    this->commit_head(std::move(head));
    q_ = std::move(q);
    v_.assign(nn, 0.0);
    for (std::size_t i = 0; i < nn; ++i) {
      v_[i] = row_max(static_cast<std::int32_t>(i));
    }
    relink_all();
    experienced_.replace(std::move(experienced));
    queue_ = std::move(queue);
    where_ = std::move(where);
    seq_ = seq;
    backups_.store(backups);
    pops_.store(pops);
    queued_.store(static_cast<std::int64_t>(queue_.size()));
    last_priority_.store(last_priority);
  }

 private:
  using typename Base::ActionModel;
  using typename Base::Successor;

  using Base::cache;
  using Base::table;

  // A queued state-action: larger priority first, then earlier (smaller seq) first.
  struct Entry {
    double priority = 0.0;
    std::uint64_t seq = 0;
    std::int32_t node = 0;
    std::int32_t action = 0;

    bool operator<(const Entry& o) const {
      if (priority != o.priority) {
        return priority > o.priority;
      }
      return seq < o.seq;
    }
  };

  [[nodiscard]] std::uint64_t key(std::int32_t node, std::int32_t a) const {
    return static_cast<std::uint64_t>(node) * static_cast<std::uint64_t>(this->num_actions()) +
           static_cast<std::uint64_t>(a);
  }

  // Appends the initial values of the nodes the cache added since the last call.
  void grow() {
    this->grow_rows(q_, v_);
    preds_.resize(cache().nodes().size());
  }

  [[nodiscard]] double row_max(std::int32_t node) const {
    const auto na = static_cast<std::size_t>(this->num_actions());
    const auto begin =
        q_.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(node) * na);
    return *std::max_element(begin, begin + static_cast<std::ptrdiff_t>(na));
  }

  // Moves (node, a) from the predecessor lists of its old successors to those of its new ones.
  void relink(std::int32_t node, const std::vector<ActionModel>& old) {
    preds_.resize(cache().nodes().size());
    for (std::size_t a = 0; a < old.size(); ++a) {
      const std::uint64_t k = key(node, static_cast<std::int32_t>(a));
      for (const Successor& s : old[a].successors) {
        auto& list = preds_[static_cast<std::size_t>(s.node)];
        const auto it = std::lower_bound(list.begin(), list.end(), k);
        if (it != list.end() && *it == k) {
          list.erase(it);
        }
      }
    }
    link(node);
  }

  // Adds (node, a) to the predecessor list of each of its successors (non-terminal ones only).
  void link(std::int32_t node) {
    const auto& actions = cache().nodes()[static_cast<std::size_t>(node)].actions;
    for (std::size_t a = 0; a < actions.size(); ++a) {
      if (!(actions[a].continue_probability > 0.0)) {
        continue;
      }
      const std::uint64_t k = key(node, static_cast<std::int32_t>(a));
      for (const Successor& s : actions[a].successors) {
        auto& list = preds_[static_cast<std::size_t>(s.node)];
        const auto it = std::lower_bound(list.begin(), list.end(), k);
        if (it == list.end() || *it != k) {
          list.insert(it, k);
        }
      }
    }
  }

  // The predecessor lists from the cached predictions (after a load): the same sets, in the
  // same (sorted) order, as the incremental relinks left.
  void relink_all() {
    preds_.assign(cache().nodes().size(), {});
    for (std::size_t i = 0; i < cache().nodes().size(); ++i) {
      link(static_cast<std::int32_t>(i));
    }
  }

  // Backs up (node, a); publishes the row; returns |change|.
  double back_up(std::int32_t node, Action a, double extra = 0.0) {
    const auto na = static_cast<std::size_t>(this->num_actions());
    const auto& n = cache().nodes()[static_cast<std::size_t>(node)];
    const double nq = this->backup(n.actions[static_cast<std::size_t>(a)], v_) + extra;
    double* row = &q_[static_cast<std::size_t>(node) * na];
    const double change = std::abs(nq - row[a]);
    row[a] = nq;
    v_[static_cast<std::size_t>(node)] = row_max(node);
    table().update(n.id, [&](CellView c) { std::copy(row, row + na, c.q.begin()); });
    cache().nodes()[static_cast<std::size_t>(node)].published = true;
    backups_.add(1);
    return change;
  }

  // Backs up every action of a re-queried node (a new one also gets its initial draw again, as
  // the reference adds U(0, 0.01) after a new state's first backup) and queues those that moved
  // by more than the threshold.
  void back_up_node(std::int32_t node, bool fresh) {
    if (cache().nodes()[static_cast<std::size_t>(node)].actions.empty()) {
      return;  // its refresh failed; it stays stale
    }
    const std::int64_t id = cache().nodes()[static_cast<std::size_t>(node)].id;
    for (Action a = 0; a < this->num_actions(); ++a) {
      const double change = back_up(node, a, fresh ? table().initial_value(id, a) : 0.0);
      if (change > this->config().threshold) {
        enqueue(node, a, change);
      }
    }
  }

  // Queues (node, a) with `priority`, moving it if already queued.
  void enqueue(std::int32_t node, Action a, double priority) {
    const std::uint64_t k = key(node, a);
    const auto it = where_.find(k);
    if (it != where_.end()) {
      queue_.erase(it->second);
      where_.erase(it);
    }
    const Entry e{priority, seq_++, node, a};
    queue_.insert(e);
    where_.emplace(k, e);
    queued_.store(static_cast<std::int64_t>(queue_.size()));
  }

  // Pops the first entry and backs up the predecessors of its state.
  void pop() {
    if (queue_.empty()) {
      return;
    }
    const Entry e = *queue_.begin();
    queue_.erase(queue_.begin());
    where_.erase(key(e.node, e.action));
    pops_.add(1);
    if (std::isfinite(e.priority)) {
      last_priority_.store(e.priority);
    }
    const std::vector<std::uint64_t> preds = preds_[static_cast<std::size_t>(e.node)];
    const auto na = static_cast<std::uint64_t>(this->num_actions());
    for (const std::uint64_t k : preds) {
      const auto p = static_cast<std::int32_t>(k / na);
      const auto a = static_cast<Action>(k % na);
      const double change = back_up(p, a);
      if (change > this->config().threshold) {
        enqueue(p, a, change);
      }
    }
    queued_.store(static_cast<std::int64_t>(queue_.size()));
  }

  // The observed (cell, action) pairs not yet queued: thread-safe (its own mutex).
  detail::PendingList<std::pair<std::int64_t, Action>> experienced_;

  // Owned by the plan_step() caller (plan_step calls never overlap); no other member reads them.
  std::vector<double> q_;                           // node * num_actions + a
  std::vector<double> v_;                           // max_a q_ per node
  std::vector<std::vector<std::uint64_t>> preds_;   // per node: sorted keys of its predecessors
  std::set<Entry> queue_;                           // the priority queue
  std::unordered_map<std::uint64_t, Entry> where_;  // key -> its queue entry
  std::uint64_t seq_ = 0;                           // the next entry's order

  // Statistics, written by plan_step(), read by stats() on any thread.
  detail::RelaxedAtomic<std::int64_t> backups_;
  detail::RelaxedAtomic<std::int64_t> pops_;
  detail::RelaxedAtomic<std::int64_t> queued_;
  detail::RelaxedAtomic<double> last_priority_{0.0};
};

}  // namespace rtmba
