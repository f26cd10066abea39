// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief SnapshotSlot: one immutable snapshot (`std::shared_ptr<const T>`) that several threads
/// publish and read, the paper's "model" variable of Table I.

#include <cstdint>
#include <memory>
#include <mutex>
#include <utility>

namespace rtmba {

/// @brief Holds the latest immutable snapshot of a `T` behind a short mutex.
///
/// Readers copy the pointer out (`load()`) and then use the snapshot with no lock held; writers
/// build the next value outside the lock and swap it in (`store()`), and the replaced snapshot is
/// released outside the lock too, so the critical sections only copy or swap a pointer. The slot
/// counts the stores that changed the pointer (`changes()`), which planners use to notice a new
/// model. (libstdc++ 12's `std::atomic<std::shared_ptr>` trips ThreadSanitizer, hence the mutex.)
///
/// Copying or moving a slot copies or moves the snapshot it holds (a snapshot is immutable, so
/// two slots may share one) together with its change count; the mutex is never copied.
///
/// @par Thread safety
/// Thread-safe: load(), store(), changes() and copying from a slot may run on any threads at
/// once. Assigning to a slot needs outside synchronization against other use of that same slot
/// (as for any object being replaced).
///
/// @code
/// SnapshotSlot<RandomForest> slot(std::make_shared<const RandomForest>(forest));
/// std::shared_ptr<const RandomForest> now = slot.load();   // planning thread
/// RandomForest next = *now;                                // model thread: copy,
/// next.update(batch);                                      // update with no lock held,
/// slot.store(std::make_shared<const RandomForest>(std::move(next)));  // publish
/// @endcode
template <class T>
class SnapshotSlot {
 public:
  /// @brief An empty slot (load() returns null until the first store()).
  SnapshotSlot() = default;

  /// @brief A slot that holds `initial`.
  explicit SnapshotSlot(std::shared_ptr<const T> initial) : value_(std::move(initial)) {}

  SnapshotSlot(const SnapshotSlot& other) {
    std::lock_guard lk(other.mu_);
    value_ = other.value_;
    changes_ = other.changes_;
  }

  SnapshotSlot(SnapshotSlot&& other) noexcept {
    std::lock_guard lk(other.mu_);
    value_ = std::move(other.value_);
    changes_ = other.changes_;
  }

  SnapshotSlot& operator=(const SnapshotSlot& other) {
    if (this != &other) {
      auto [value, changes] = other.load_with_changes();
      std::shared_ptr<const T> old;
      {
        std::lock_guard lk(mu_);
        old = std::exchange(value_, std::move(value));
        changes_ = changes;
      }
    }
    return *this;
  }

  SnapshotSlot& operator=(SnapshotSlot&& other) noexcept {
    if (this != &other) {
      std::shared_ptr<const T> value;
      std::uint64_t changes = 0;
      {
        std::lock_guard lk(other.mu_);
        value = std::move(other.value_);
        changes = other.changes_;
      }
      std::shared_ptr<const T> old;
      {
        std::lock_guard lk(mu_);
        old = std::exchange(value_, std::move(value));
        changes_ = changes;
      }
    }
    return *this;
  }

  ~SnapshotSlot() = default;

  /// @brief The current snapshot (null if none was stored). Thread-safe.
  [[nodiscard]] std::shared_ptr<const T> load() const {
    std::lock_guard lk(mu_);
    return value_;
  }

  /// @brief The current snapshot and the number of changing stores that produced it, read
  /// together. Thread-safe.
  [[nodiscard]] std::pair<std::shared_ptr<const T>, std::uint64_t> load_with_changes() const {
    std::lock_guard lk(mu_);
    return {value_, changes_};
  }

  /// @brief Publishes `next`; returns true iff it differs from the snapshot held before (then
  /// changes() grows by one). The replaced snapshot is released after the lock. Thread-safe.
  bool store(std::shared_ptr<const T> next) {
    bool changed = false;
    {
      std::lock_guard lk(mu_);
      changed = next != value_;
      if (changed) {
        value_.swap(next);  // `next` now holds the old snapshot, released below
        ++changes_;
      }
    }
    return changed;
  }

  /// @brief Sets the value and the change count together, without counting a change: what a
  /// loaded checkpoint does to resume a planner exactly (docs/checkpoints.md).
  void restore(std::shared_ptr<const T> value, std::uint64_t changes) {
    std::shared_ptr<const T> old;
    {
      std::lock_guard lk(mu_);
      old = std::exchange(value_, std::move(value));
      changes_ = changes;
    }
  }

  /// @brief How many store() calls changed the snapshot. Thread-safe.
  [[nodiscard]] std::uint64_t changes() const {
    std::lock_guard lk(mu_);
    return changes_;
  }

 private:
  mutable std::mutex mu_;
  std::shared_ptr<const T> value_;  // guarded by mu_
  std::uint64_t changes_ = 0;       // guarded by mu_
};

}  // namespace rtmba
