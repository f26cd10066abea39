// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief ModelCache: the model's predictions at the StateSpace cells within a horizon of the
/// visited cells, cached per (cell, action) and re-queried where the model changed; shared by the
/// exact planners (ValueIteration, PolicyIteration, PrioritizedSweeping).
///
/// Lock order: a ModelCache has one lock, the mutex of its PendingCells; it is never held while
/// another lock is taken.

#include <algorithm>
#include <cstdint>
#include <deque>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/planner/value_table.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba::detail {

/// @brief Items handed from observe() (any thread) to the planning caller under their own mutex.
/// Copying copies the items under the source's mutex; the mutex itself is fresh.
template <class T>
class PendingList {
 public:
  PendingList() = default;

  PendingList(const PendingList& other) : items_(other.copy()) {}

  PendingList& operator=(const PendingList& other) {
    if (this != &other) {
      std::vector<T> items = other.copy();
      std::lock_guard lk(mu_);
      items_.swap(items);
    }
    return *this;
  }

  ~PendingList() = default;

  // No move members are declared, so a move is this copy.

  void push(T item) {
    std::lock_guard lk(mu_);
    items_.push_back(std::move(item));
  }

  [[nodiscard]] std::vector<T> snapshot() const { return copy(); }

  void replace(std::vector<T> items) {
    std::lock_guard lk(mu_);
    items_.swap(items);
  }

  [[nodiscard]] std::vector<T> take() {
    std::vector<T> out;
    std::lock_guard lk(mu_);
    out.swap(items_);
    return out;
  }

 private:
  [[nodiscard]] std::vector<T> copy() const {
    std::lock_guard lk(mu_);
    return items_;
  }

  mutable std::mutex mu_;
  std::vector<T> items_;  // guarded by mu_
};

/// @brief The planned states (nodes) of an exact planner and the model's cached predictions at
/// their cell centres.
///
/// States are the StateSpace cells within `max_steps_away` model steps of a visited cell
/// (mark_visited() records one from any thread; update() adds the cell planned from). A
/// successor out of bounds (in_bounds) or beyond the horizon maps to the state itself; a
/// prediction with no outcomes is a self-loop; outcome probabilities are normalised to sum to 1.
/// Predictions are re-queried only where the model can have changed: for a model satisfying
/// ReportsChanges whose version advanced by exactly one, only cells whose box meets a changed
/// region; otherwise every cached cell.
///
/// @par Thread safety
/// mark_visited() and queries() may run on any thread; everything else belongs to the planning
/// caller (one at a time). Copying may run while mark_visited() runs on the original.
template <Model M>
class ModelCache {
 public:
  /// @brief One successor cell of a (node, action) and its probability.
  struct Successor {
    std::int32_t node;
    double probability;
  };

  /// @brief The cached prediction of one (node, action).
  struct ActionModel {
    double reward = 0.0;
    double continue_probability = 0.0;  // 1 - termination
    std::vector<Successor> successors;
  };

  /// @brief One planned cell.
  struct Node {
    std::int64_t id = 0;
    int depth = 0;
    bool stale = true;
    bool published = false;  // the owner's flag: its row has been written to the table
    std::vector<ActionModel> actions;
  };

  /// @brief A cache of `num_actions` actions over `space` with the given horizon; `name` (a
  /// string literal) starts the messages of errors and checkpoint fields.
  ModelCache(const char* name, const StateSpace& space, int num_actions, int max_steps_away)
      : name_(name),
        where_(std::string(name) + "::plan_step"),
        cells_(space.size()),
        num_actions_(num_actions),
        max_steps_away_(max_steps_away) {}

  /// @brief Records the cell `id` as visited (thread-safe).
  void mark_visited(std::int64_t id) { pending_.push(id); }

  /// @brief Brings the cache up to `model`: marks the nodes the model may have changed stale,
  /// adds the visited cells and `from_id`, and re-queries every stale node, calling
  /// `on_refresh(node, old_actions)` after each (new nodes have empty old actions). `space` and
  /// `in_bounds` are the planner's grid and bounds test.
  /// @throws std::invalid_argument on a bad prediction (the node stays stale and is retried).
  template <class InBounds, class OnRefresh>
  void update(const M& model,
              const std::shared_ptr<const M>& snapshot,
              std::int64_t from_id,
              const StateSpace& space,
              const InBounds& in_bounds,
              OnRefresh&& on_refresh) {
    if (snapshot != planned_model_) {
      mark_changed(model, space);
      planned_model_ = snapshot;
    }
    std::vector<std::int64_t> visited = pending_.take();
    visited.push_back(from_id);
    for (const std::int64_t id : visited) {
      reach(id, 0);
    }
    while (!stale_.empty()) {
      const std::int32_t node = stale_.front();  // first in, first out: breadth-first, so a
      stale_.pop_front();                        // node's first depth is already its lowest
      std::vector<ActionModel> old;
      try {
        old = refresh(model, node, space, in_bounds);
      } catch (...) {
        stale_.push_front(node);  // still stale: a later update retries it
        throw;
      }
      on_refresh(node, old);
    }
  }

  /// @brief The planned nodes, in the order they were added.
  [[nodiscard]] const std::vector<Node>& nodes() const { return nodes_; }

  /// @brief See nodes(); for the owner's `published` flags.
  [[nodiscard]] std::vector<Node>& nodes() { return nodes_; }

  /// @brief The node of cell `id`, or -1.
  [[nodiscard]] std::int32_t node_of(std::int64_t id) const {
    const auto it = node_of_.find(id);
    return it == node_of_.end() ? -1 : it->second;
  }

  /// @brief The number of model queries so far (thread-safe).
  [[nodiscard]] std::int64_t queries() const { return queries_.load(); }

  /// @brief The number of planned nodes (thread-safe).
  [[nodiscard]] std::int64_t states() const { return states_.load(); }

  /// @brief The pending cells, the link to the model and the nodes (docs/checkpoints.md).
  void save_nodes(BinaryWriter& w, const std::shared_ptr<const M>& current) const {
    const std::vector<std::int64_t> pending = pending_.snapshot();
    w.size(pending.size());
    for (const std::int64_t id : pending) {
      w.i64(id);
    }
    w.boolean(planned_model_ != nullptr && planned_model_ == current);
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
  }

  /// @brief The queue of stale nodes and the query count.
  void save_stale(BinaryWriter& w) const {
    w.size(stale_.size());
    for (const std::int32_t node : stale_) {
      w.i32(node);
    }
  }

  /// @brief The query count (after the owner's counters, as checkpoints order them).
  void save_queries(BinaryWriter& w) const { w.i64(queries_.load()); }

  /// @brief What load_nodes() and load_stale() parse; commit() installs it.
  struct Loaded {
    std::vector<std::int64_t> pending;
    bool planned_current = false;
    std::uint64_t planned_version = 0;
    std::vector<Node> nodes;
    std::unordered_map<std::int64_t, std::int32_t> node_of;
    std::deque<std::int32_t> stale;
    std::int64_t queries = 0;
  };

  /// @brief Parses what save_nodes() wrote.
  /// @throws CheckpointError on corruption.
  void load_nodes(BinaryReader& r, Loaded& out) const {
    const std::string nm(name_);
    const std::int64_t cells = cells_;
    const auto na = static_cast<std::size_t>(num_actions_);
    const std::size_t np = r.count(nm + " pending cells", static_cast<std::uint64_t>(-1), 8);
    out.pending.resize(np);
    for (std::int64_t& id : out.pending) {
      id = r.i64_in(nm + " pending cell", 0, cells - 1);
    }
    out.planned_current = r.boolean(nm + " planned model is current");
    out.planned_version = r.u64(nm + " planned version");
    const std::size_t nn =
        r.count(nm + " nodes", static_cast<std::uint64_t>(std::numeric_limits<std::int32_t>::max()),
                8 + 4 + 3 + 16 * na);
    out.nodes.resize(nn);
    out.node_of.reserve(nn);
    for (std::size_t i = 0; i < nn; ++i) {
      Node& n = out.nodes[i];
      n.id = r.i64_in(nm + " node cell", 0, cells - 1);
      n.depth = r.i32_in(nm + " node depth", 0, max_steps_away_);
      n.stale = r.boolean(nm + " node stale");
      n.published = r.boolean(nm + " node published");
      if (!out.node_of.emplace(n.id, static_cast<std::int32_t>(i)).second) {
        r.fail(nm + " node cell " + std::to_string(n.id) + " appears twice");
      }
      if (r.boolean(nm + " node has predictions")) {
        n.actions.resize(na);
        for (ActionModel& am : n.actions) {
          am.reward = r.finite(nm + " predicted reward");
          am.continue_probability = r.finite(nm + " continue probability");
          if (am.continue_probability < 0.0 || am.continue_probability > 1.0) {
            r.fail(nm + " continue probability is " + std::to_string(am.continue_probability) +
                   ", expected [0, 1]");
          }
          const std::size_t ns = r.count(nm + " successors", nn, 12);
          am.successors.resize(ns);
          for (Successor& su : am.successors) {
            su.node = r.i32_in(nm + " successor", 0, static_cast<std::int32_t>(nn) - 1);
            su.probability = r.finite(nm + " successor probability");
          }
        }
      } else if (!n.stale) {
        r.fail(nm + " node " + std::to_string(i) + " has no predictions but is not stale");
      }
    }
  }

  /// @brief Parses what save_stale() wrote.
  /// @throws CheckpointError on corruption.
  void load_stale(BinaryReader& r, Loaded& out) const {
    const std::string nm(name_);
    const std::size_t nn = out.nodes.size();
    const std::size_t ns = r.count(nm + " stale nodes", nn, 4);
    std::vector<bool> queued(nn, false);
    for (std::size_t i = 0; i < ns; ++i) {
      const std::int32_t node = r.i32_in(nm + " stale node", 0, static_cast<std::int32_t>(nn) - 1);
      if (queued[static_cast<std::size_t>(node)] ||
          !out.nodes[static_cast<std::size_t>(node)].stale) {
        r.fail(nm + " stale node " + std::to_string(node) + " is queued twice or not marked stale");
      }
      queued[static_cast<std::size_t>(node)] = true;
      out.stale.push_back(node);
    }
    for (std::size_t i = 0; i < nn; ++i) {
      if (out.nodes[i].stale && !queued[i]) {
        r.fail(nm + " node " + std::to_string(i) + " is stale but not queued");
      }
    }
  }

  /// @brief Parses what save_queries() wrote.
  void load_queries(BinaryReader& r, Loaded& out) const {
    out.queries =
        r.i64_in(std::string(name_) + " queries", 0, std::numeric_limits<std::int64_t>::max());
  }

  /// @brief Installs a parsed checkpoint (cannot throw).
  void commit(Loaded&& l) noexcept {
    pending_.replace(std::move(l.pending));
    planned_current_on_adopt_ = l.planned_current;
    planned_model_ = nullptr;
    planned_version_ = l.planned_version;
    nodes_ = std::move(l.nodes);
    node_of_ = std::move(l.node_of);
    stale_ = std::move(l.stale);
    queries_.store(l.queries);
    states_.store(static_cast<std::int64_t>(nodes_.size()));
  }

  /// @brief Links a loaded cache to the model adopted after the load, if it was linked at the
  /// save.
  void adopt(const std::shared_ptr<const M>& model) {
    if (planned_current_on_adopt_) {
      planned_model_ = model;
      planned_current_on_adopt_ = false;
    }
  }

 private:
  // Adds cell `id` at `depth` steps from a visited cell, or lowers its depth (a lower depth can
  // reach further, so its successors are resolved again). Returns its node index.
  std::int32_t reach(std::int64_t id, int depth) {
    const auto [it, added] = node_of_.try_emplace(id, static_cast<std::int32_t>(nodes_.size()));
    if (added) {
      Node n;
      n.id = id;
      n.depth = depth;
      nodes_.push_back(std::move(n));
      stale_.push_back(it->second);
      states_.store(static_cast<std::int64_t>(nodes_.size()));
    } else if (depth < nodes_[static_cast<std::size_t>(it->second)].depth) {
      nodes_[static_cast<std::size_t>(it->second)].depth = depth;
      mark_stale(it->second);
    }
    return it->second;
  }

  void mark_stale(std::int32_t node) {
    Node& n = nodes_[static_cast<std::size_t>(node)];
    if (!n.stale) {
      n.stale = true;
      stale_.push_back(node);
    }
  }

  // Decides which cached predictions a new snapshot may have changed.
  void mark_changed(const M& model, const StateSpace& sp) {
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

  // Queries the model for every action of `node` and resolves its successors; returns the
  // predictions it replaced.
  template <class InBounds>
  std::vector<ActionModel> refresh(const M& model,
                                   std::int32_t node,
                                   const StateSpace& space,
                                   const InBounds& in_bounds) {
    const std::string_view where = where_;
    const std::int64_t id = nodes_[static_cast<std::size_t>(node)].id;
    const int depth = nodes_[static_cast<std::size_t>(node)].depth;
    const State centre = space.center(id);
    const int nf = space.num_features();
    std::vector<ActionModel> actions(static_cast<std::size_t>(num_actions_));
    std::vector<std::pair<std::int64_t, double>> cells;
    for (int a = 0; a < num_actions_; ++a) {
      const Prediction p = model.predict(centre, a);
      queries_.add(1);
      ActionModel& am = actions[static_cast<std::size_t>(a)];
      check_finite(p.reward, "predicted reward", where);
      check_range(p.termination, 0.0, 1.0, "predicted termination", where);
      am.reward = p.reward;
      am.continue_probability = 1.0 - p.termination;
      cells.clear();
      double total = 0.0;
      for (const Transition& t : p.outcomes) {
        check_state(t.next, nf, where);
        check_range(t.probability, 0.0, std::numeric_limits<double>::max(), "outcome probability",
                    where);
        total += t.probability;
        cells.emplace_back(in_bounds(t.next) ? space.index_unchecked(t.next) : id, t.probability);
      }
      if (!(total > 0.0)) {
        cells.assign(1, {id, 1.0});
        total = 1.0;
      }
      std::sort(cells.begin(), cells.end());
      for (const auto& [cell, prob] : cells) {
        std::int32_t succ = node;
        if (cell != id && depth < max_steps_away_) {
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
    std::vector<ActionModel> old = std::move(n.actions);
    n.actions = std::move(actions);
    n.stale = false;
    return old;
  }

  // Set at construction (or by a copy, a move or an assignment, with exclusive access),
  // read-only after.
  const char* name_;
  std::string where_;  // "<name>::plan_step", the origin of prediction errors
  std::int64_t cells_;
  int num_actions_;
  int max_steps_away_;

  PendingList<std::int64_t> pending_;  // thread-safe (its own mutex)

  // Owned by the planning caller (its calls never overlap); no other thread reads them.
  std::shared_ptr<const M> planned_model_;  // the snapshot the cache was built from
  std::uint64_t planned_version_ = 0;
  bool planned_current_on_adopt_ = false;  // a loaded cache belongs to the next adopted model
  std::unordered_map<std::int64_t, std::int32_t> node_of_;  // cell id -> node
  std::vector<Node> nodes_;
  std::deque<std::int32_t> stale_;  // nodes whose predictions must be re-queried

  // Statistics, written by the planning caller, read by stats() on any thread.
  RelaxedAtomic<std::int64_t> queries_;
  RelaxedAtomic<std::int64_t> states_;
};

}  // namespace rtmba::detail
