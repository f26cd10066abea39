// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief GridPlanner: what UCT and ValueIteration share: the grid (StateSpace) and the
/// ValueTable over it, the model snapshot, the bounds margin and the value queries.
///
/// Lock order: a GridPlanner has the mutex of its SnapshotSlot and the striped cell locks of its
/// ValueTable. No thread holds two of them at once: each critical section copies or swaps one
/// pointer or one cell and releases its lock before another is taken.

#include <cstddef>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/planner/value_table.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/snapshot_slot.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba::detail {

/// @brief The base of the planners that keep one row of action values per StateSpace cell
/// (UCT, ValueIteration): the ValueTable, the latest model snapshot, the bounds margin and the
/// queries on the values.
///
/// Copying gives an independent base with the same values, visit counts and snapshot pointer
/// (the table's cells are copied under their stripes; the locks are fresh).
///
/// @par Thread safety
/// best_action(), select_action(), values(), value(), model() and the size queries may run on any
/// thread while the derived planner plans or swaps models; the ValueTable and the SnapshotSlot
/// guard themselves.
template <Model M>
class GridPlanner {
 public:
  /// @brief The greedy action at `s`, ties to the lowest index. Thread-safe and wait-free (no
  /// lock: ValueTable's atomic per-cell summary).
  /// @throws std::invalid_argument on a state of the wrong size or with a non-finite feature.
  [[nodiscard]] Action best_action(const State& s) const {
    return table_.best_action(space().index(s));
  }

  /// @brief A greedy action at `s`, uniform among the actions within ValueTable::kTieTolerance
  /// (1e-4) of the best (the reference's random_max_element). Thread-safe and wait-free (no lock:
  /// ValueTable's atomic per-cell greedy mask), so the action thread never waits for a planning
  /// thread.
  /// @throws std::invalid_argument on a bad state.
  [[nodiscard]] Action select_action(const State& s, Rng& rng) const {
    return table_.select_action(space().index(s), rng);
  }

  /// @brief Q(s, ·). Thread-safe.
  /// @throws std::invalid_argument on a bad state.
  [[nodiscard]] std::vector<double> values(const State& s) const {
    std::vector<double> q(static_cast<std::size_t>(num_actions()));
    table_.read_values(space().index(s), q);
    return q;
  }

  /// @brief Q(s, a). Thread-safe.
  /// @throws std::out_of_range if a is not an action; std::invalid_argument on a bad state.
  [[nodiscard]] double value(const State& s, Action a) const {
    if (a < 0 || a >= num_actions()) {  // the message is built only on error
      check_action(a, num_actions(), std::string(name_) + "::value");
    }
    return table_.value(space().index(s), a);
  }

  /// @brief The model snapshot in use (null before the first set_model()). Thread-safe.
  [[nodiscard]] std::shared_ptr<const M> model() const { return snapshot_.load(); }

  /// @brief The grid planned over.
  [[nodiscard]] const StateSpace& space() const { return table_.space(); }

  /// @brief The number of state features (the grid's axes).
  [[nodiscard]] int num_features() const { return table_.space().num_features(); }

  /// @brief The number of actions.
  [[nodiscard]] int num_actions() const { return table_.num_actions(); }

 protected:
  /// @brief A table for `num_actions` actions over `space`, initialised as `table_cfg` says; a
  /// successor counts as in bounds up to `margin_bins` bin widths outside them. `name` (a string
  /// literal) starts the messages of the errors thrown here.
  /// @throws std::invalid_argument on a negative or non-finite margin or a bad table setting.
  GridPlanner(const char* name,
              StateSpace space,
              int num_actions,
              double margin_bins,
              ValueTableConfig table_cfg)
      : name_(name), table_(std::move(space), num_actions, std::move(table_cfg)) {
    check_range(margin_bins, 0.0, std::numeric_limits<double>::max(), "bounds_margin_bins", name_);
    const StateSpace& sp = table_.space();
    margin_.reserve(static_cast<std::size_t>(sp.num_features()));
    for (int i = 0; i < sp.num_features(); ++i) {
      margin_.push_back(margin_bins * sp.axis(i).width());
    }
  }

  GridPlanner(const GridPlanner&) = default;
  GridPlanner& operator=(const GridPlanner&) = default;
  GridPlanner(GridPlanner&&) noexcept = default;
  GridPlanner& operator=(GridPlanner&&) noexcept = default;
  ~GridPlanner() = default;

  /// @brief Whether every feature of `s` lies within the bounds widened by the margin.
  [[nodiscard]] bool in_bounds(const State& s) const {
    const StateSpace& sp = space();
    for (int i = 0; i < sp.num_features(); ++i) {
      const Axis& ax = sp.axis(i);
      const double m = margin_[static_cast<std::size_t>(i)];
      if (!(s[i] >= ax.lo - m && s[i] <= ax.hi + m)) {
        return false;
      }
    }
    return true;
  }

  /// @brief The values (thread-safe: striped locks, wait-free policy reads).
  // Checkpoints (docs/checkpoints.md): the values and the snapshot's change count (UCT's visit
  // cap epoch). The model itself is saved by the agent and handed back with adopt_model().
  void save_grid(BinaryWriter& w) const {
    table_.save(w);
    w.u64(snapshot_.changes());
  }

  // Parses what save_grid() wrote; commit_grid() installs it (cannot throw).
  struct LoadedGrid {
    ValueTable table;
    std::uint64_t changes = 0;
  };

  [[nodiscard]] LoadedGrid load_grid(BinaryReader& r) const {
    ValueTable t = table_.loaded(r);
    const std::uint64_t changes = r.u64("planner model changes");
    return LoadedGrid{std::move(t), changes};
  }

  void commit_grid(LoadedGrid&& g) noexcept {
    table_ = std::move(g.table);
    snapshot_.restore(snapshot_.load(), g.changes);
  }

 public:
  /// @brief Sets the model snapshot without counting a model change (after loading a
  /// checkpoint, so that the resumed planner continues exactly; docs/checkpoints.md).
  void adopt_model(std::shared_ptr<const M> model) {
    snapshot_.restore(std::move(model), snapshot_.changes());
  }

 protected:
  [[nodiscard]] ValueTable& table() { return table_; }

  /// @brief See table().
  [[nodiscard]] const ValueTable& table() const { return table_; }

  /// @brief The latest model snapshot and the count of its changes (thread-safe).
  [[nodiscard]] SnapshotSlot<M>& model_slot() { return snapshot_; }

  /// @brief See model_slot().
  [[nodiscard]] const SnapshotSlot<M>& model_slot() const { return snapshot_; }

 private:
  // name_ and margin_: set at construction (or by a copy, a move or an assignment, with
  // exclusive access), read-only after, so any thread reads them without a lock.
  const char* name_;
  std::vector<double> margin_;  // per feature: margin_bins * bin width
  ValueTable table_;            // thread-safe (striped locks; wait-free policy reads)
  SnapshotSlot<M> snapshot_;    // thread-safe (its own mutex)
};

}  // namespace rtmba::detail
