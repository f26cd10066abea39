// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Dyna: Q-learning plus k replayed backups of remembered transitions per step.

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include <rtmba/concepts.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/model/experience_memory.hpp>
#include <rtmba/planner/q_learning.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/snapshot_slot.hpp>
#include <rtmba/util/state_space.hpp>

namespace rtmba {

/// @brief Parameters of Dyna.
struct DynaConfig {
  QLearningConfig q;                           ///< the Q-learning part (alpha, epsilon, gamma, Q0)
  std::int64_t backups = kDefaultDynaBackups;  ///< k: backups of plan() without iteration budget
  std::int64_t batch = kDefaultDynaBatch;      ///< backups per plan_step(), at least 1
};

/// @brief Dyna-Q (Sutton 1990) as the paper's baseline has it (Hester, Quinlan & Stone, ICRA
/// 2012, section IV-A; docs/reference.md#dyna): tabular Q-learning on the real steps, plus k
/// backups per action on transitions drawn uniformly from every real transition so far.
///
/// Dyna is composed of a QLearning (its table, its backup and its epsilon-greedy policy) and the
/// latest ExperienceMemory snapshot. `observe(e)` is Q-learning's backup on the real step;
/// `plan_step()` replays `batch` uniformly sampled stored transitions (index drawn with
/// `uniform_index`, always in [0, size()): the reference's generator can return size() and
/// crash, docs/reference.md#random-numbers); `plan(from, budget)` replays up to `budget.iterations`
/// transitions, or k when the budget sets no iteration limit, stopping early when the budget's time
/// runs out (checked after each batch). The memory is a replay of samples, not a learned model, and
/// the starting state of planning does not matter.
///
/// @par Thread safety
/// Thread-compatible, like QLearning (the memory snapshot sits in a SnapshotSlot, as every
/// planner's model). Copies are independent planners with the same table, counters, settings and
/// memory snapshot; with a copy of the Rng a copy replays bit for bit as the original would.
///
/// @code
/// Dyna dyna(StateSpace::uniform(env.bounds(), 100), env.num_actions());
/// dyna.set_model(std::make_shared<const ExperienceMemory>(memory));
/// dyna.plan(s, Budget{}, rng);   // k = 1000 replayed backups
/// @endcode
class Dyna {
 public:
  /// @brief A Dyna over `space` for `num_actions` actions.
  /// @throws std::invalid_argument on a bad parameter (as QLearning), backups < 0 or batch < 1.
  Dyna(StateSpace space, int num_actions, DynaConfig cfg = {})
      : q_(std::move(space), num_actions, cfg.q), cfg_(cfg) {
    detail::check_limit(cfg.backups, limits::kDynaBackups, "backups (k)", "Dyna");
    detail::check_limit(cfg.batch, limits::kDynaBatch, "batch", "Dyna");
  }

  /// @brief Replaces the memory transitions are replayed from.
  /// @throws std::invalid_argument if the memory's feature or action count differs from the
  /// planner's (the planner is then unchanged).
  void set_model(std::shared_ptr<const ExperienceMemory> memory) {
    if (memory &&
        (memory->num_features() != num_features() || memory->num_actions() != num_actions())) {
      throw std::invalid_argument(
          "Dyna::set_model: memory has " + std::to_string(memory->num_features()) +
          " features and " + std::to_string(memory->num_actions()) + " actions, expected " +
          std::to_string(num_features()) + " and " + std::to_string(num_actions()));
    }
    memory_.store(std::move(memory));
  }

  /// @brief Q-learning's backup on a real step.
  /// @throws as QLearning::observe.
  void observe(const Experience& e) { q_.observe(e); }

  /// @brief One batch of `config().batch` replayed backups (none while the memory is empty).
  void plan_step(const State& /*from*/, Rng& rng) { replay(cfg_.batch, rng); }

  /// @brief Replays up to `budget.iterations` transitions (k if unset), stopping early once
  /// `budget.time` has elapsed; returns the backups done (never converged).
  PlanReport plan(const State& /*from*/, const Budget& budget, Rng& rng) {
    const std::int64_t total = budget.iterations.value_or(cfg_.backups);
    if (!budget.time) {
      return PlanReport{replay(total, rng), false};
    }
    const auto deadline = std::chrono::steady_clock::now() + *budget.time;
    std::int64_t done = 0;
    while (done < total) {
      const std::int64_t n = replay(std::min(cfg_.batch, total - done), rng);
      if (n == 0) {
        break;
      }
      done += n;
      if (std::chrono::steady_clock::now() >= deadline) {
        break;
      }
    }
    return PlanReport{done, false};
  }

  /// @brief The greedy action (ties to the lowest index).
  [[nodiscard]] Action best_action(const State& s) const { return q_.best_action(s); }

  /// @brief The epsilon-greedy action (uniform tie-break).
  [[nodiscard]] Action select_action(const State& s, Rng& rng) const {
    return q_.select_action(s, rng);
  }

  /// @brief Q-learning's counters (its "q_backups" counts real and replayed backups) plus
  /// {"dyna_backups": replayed backups so far}.
  [[nodiscard]] Stats stats() const {
    Stats s = q_.stats();
    s["dyna_backups"] = static_cast<double>(replayed_);
    return s;
  }

  /// @brief The Q-learning part (its table and parameters).
  /// @brief The name of this planner type in checkpoints.
  static constexpr std::string_view kCheckpointType = "Dyna";

  /// @brief Writes the settings (checked on load), the Q-learner and the replay count
  /// (docs/checkpoints.md); the memory is the agent's model and saved with it.
  void save(BinaryWriter& w) const {
    w.i64(cfg_.backups);
    w.i64(cfg_.batch);
    q_.save(w);
    w.i64(replayed_);
  }

  /// @brief Replaces the Q-values and counters with what save() wrote; the memory snapshot is
  /// kept (set it with adopt_model()).
  /// @throws CheckpointError naming both values on a mismatch; then this planner is unchanged.
  void load(BinaryReader& r) {
    r.same_i64("Dyna backups", cfg_.backups);
    r.same_i64("Dyna batch", cfg_.batch);
    QLearning q = q_;
    q.load(r);
    const std::int64_t replayed =
        r.i64_in("Dyna replayed", 0, std::numeric_limits<std::int64_t>::max());
    q_ = std::move(q);
    replayed_ = replayed;
  }

  /// @brief Sets the memory snapshot without counting a change (after loading a checkpoint).
  void adopt_model(std::shared_ptr<const ExperienceMemory> memory) { set_model(std::move(memory)); }

  [[nodiscard]] const QLearning& q_learning() const { return q_; }

  /// @brief The parameters.
  [[nodiscard]] const DynaConfig& config() const { return cfg_; }

  /// @brief The number of state features (the grid's axes).
  [[nodiscard]] int num_features() const { return q_.num_features(); }

  /// @brief The number of actions.
  [[nodiscard]] int num_actions() const { return q_.num_actions(); }

  /// @brief The memory snapshot in use (null before set_model()).
  [[nodiscard]] std::shared_ptr<const ExperienceMemory> memory() const { return memory_.load(); }

 private:
  // `n` backups of uniformly drawn stored transitions; returns how many were done.
  std::int64_t replay(std::int64_t n, Rng& rng) {
    const std::shared_ptr<const ExperienceMemory> memory = memory_.load();
    if (!memory || memory->empty() || n <= 0) {
      return 0;
    }
    const auto size = static_cast<std::uint64_t>(memory->size());
    for (std::int64_t i = 0; i < n; ++i) {
      q_.backup_unchecked((*memory)[static_cast<std::size_t>(uniform_index(rng, size))]);
    }
    replayed_ += n;
    return n;
  }

  QLearning q_;
  DynaConfig cfg_;
  SnapshotSlot<ExperienceMemory> memory_;  // thread-safe (its own mutex)
  std::int64_t replayed_ = 0;
};

static_assert(PlannerFor<Dyna, ExperienceMemory>, "Dyna must be a planner for ExperienceMemory");

}  // namespace rtmba
