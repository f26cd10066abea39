// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Sarsa: tabular Sarsa(lambda) with replacing eligibility traces over a discretized state
/// space (the reference's `--agent sarsa`).

#include <algorithm>
#include <cmath>
#include <cstddef>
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
#include <rtmba/planner/detail/dense_q_table.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/checkpoint_settings.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Parameters of Sarsa; the defaults are the reference's (docs/reference.md#sarsa).
struct SarsaConfig {
  double alpha = kDefaultQAlpha;                 ///< step size, in (0, 1]
  double epsilon = kDefaultQEpsilon;             ///< exploration rate, in [0, 1]
  double gamma = kDefaultGamma;                  ///< discount factor, in [0, 1]
  double initial_value = kDefaultQInitialValue;  ///< Q0, finite
  double lambda = kDefaultSarsaLambda;           ///< trace decay per step, in [0, 1]
};

/// @brief Tabular Sarsa(lambda) (Rummery & Niranjan 1994; Sutton & Barto, section 7.5) over the
/// cells of a StateSpace, with the reference's trace semantics (docs/reference.md#sarsa).
///
/// On-policy: the backup of a real step <s, a, r, s'> needs the action a' the agent takes at s',
/// so Sarsa chooses a' itself in `plan(s', ...)` (which SequentialAgent calls right after
/// `observe()` and right before `select_action()`), then backs up every traced (cell, action):
/// Q += alpha * e * (r + gamma Q(s', a') - Q), e *= lambda (an entry whose trace reaches exactly
/// 0 is dropped), and sets the trace of (s', a') to 1 (replacing traces). A terminal step backs
/// the traced entries up toward r alone and clears the traces; `plan()` with no step pending
/// (the episode's first action) clears them too. `select_action(s')` returns the a' that plan()
/// chose. The target r + gamma Q(s', a') is read once, before the backups (the reference reads
/// Q(s', a') again after each backup, in the order of its state pointers).
///
/// An experience that is not the step of the action last chosen (an environment's seed
/// experiences, before the first action) gets the reference's seeding backup, a one-step
/// Q-learning backup toward r + gamma max Q(s', .) (toward r when terminal), without traces.
///
/// Exploration is epsilon-greedy as QLearning's: with probability epsilon a uniform action,
/// otherwise a greedy one with a uniform tie-break. `best_action()` is greedy with ties to the
/// lowest index. With a fixed seed a run is reproducible bit for bit.
///
/// @par Thread safety
/// Thread-compatible; Sarsa learns only through the sequential protocol (observe, plan,
/// select_action on one thread, as SequentialAgent calls them): in ThreadedRTMBA, whose acting
/// thread never calls plan(), it would act epsilon-greedily without learning, so the CLI runs it
/// sequentially only.
///
/// @code
/// SequentialAgent<NoModel, Sarsa> agent(NoModel{}, Sarsa(StateSpace::uniform(b, 100), 3),
///                                       {2, 3, Budget{}, seed});
/// @endcode
class Sarsa {
 public:
  /// @brief The largest table (cells x actions) Sarsa allocates: 2^27 doubles (1 GiB).
  static constexpr std::int64_t kMaxTableEntries = detail::DenseQTable::kMaxEntries;

  /// @brief The largest reward magnitude a backup uses (as QLearning::kMaxBackupReward).
  static constexpr double kMaxBackupReward = detail::DenseQTable::kMaxBackupReward;

  /// @brief A table over `space` for `num_actions` actions, every value `cfg.initial_value`.
  /// @throws std::invalid_argument if num_actions < 1, a parameter is outside its range (named
  /// with the limit), or the table would exceed kMaxTableEntries.
  Sarsa(StateSpace space, int num_actions, SarsaConfig cfg = {})
      : table_("Sarsa", std::move(space), num_actions, cfg.initial_value), cfg_(cfg) {
    detail::check_limit(cfg.alpha, limits::kStepSize, "alpha", "Sarsa");
    detail::check_limit(cfg.epsilon, limits::kProbability, "epsilon", "Sarsa");
    detail::check_limit(cfg.gamma, limits::kDiscount, "gamma", "Sarsa");
    detail::check_limit(cfg.initial_value, limits::kInitialValue, "initial_value", "Sarsa");
    detail::check_limit(cfg.lambda, limits::kProbability, "lambda", "Sarsa");
  }

  /// @brief Accepts (and ignores) any model snapshot: Sarsa learns from real steps only.
  template <Model M>
  void set_model(std::shared_ptr<const M> /*snapshot*/) {}

  /// @brief Sets the model snapshot after loading a checkpoint (Sarsa has none).
  template <Model M>
  void adopt_model(std::shared_ptr<const M> /*snapshot*/) {}

  /// @brief Learns from one experience: the step of the last chosen action is held until plan()
  /// chooses the next action (or, when terminal, backs the traces up toward r); any other
  /// experience gets the seeding backup.
  /// @throws std::invalid_argument / std::out_of_range on a bad state, reward or action (then
  /// nothing changes).
  void observe(const Experience& e) {
    detail::check_experience(e, num_features(), num_actions(), "Sarsa::observe");
    if (!has_chosen_ || pending_ || e.action != chosen_action_ || !(e.state == chosen_state_)) {
      // The reference's seeding backup: one-step Q-learning, no traces.
      table_.q_backup(e, cfg_.alpha, cfg_.gamma);
      ++backups_;
      return;
    }
    const double r = detail::DenseQTable::clamped_reward(e.reward);
    if (e.terminal) {
      backup_traces(r, /*decay=*/false);
      traces_.clear();
      has_chosen_ = false;
      return;
    }
    pending_ = true;
    pending_reward_ = r;
  }

  /// @brief Does nothing (Sarsa plans nothing in the background).
  void plan_step(const State& /*from*/, Rng& /*rng*/) {}

  /// @brief Chooses the action at `from` (epsilon-greedy), then backs up the pending step with
  /// it, or at an episode's start clears the traces; sets the trace of (from, action) to 1.
  /// Reports 0 iterations, converged.
  /// @throws std::invalid_argument on a bad state (then nothing changes).
  PlanReport plan(const State& from, const Budget& /*budget*/, Rng& rng) {
    const std::size_t row = table_.row(from);
    const Action a = table_.epsilon_greedy(row, cfg_.epsilon, rng);
    if (pending_) {
      const double target =
          pending_reward_ + cfg_.gamma * table_.at(row + static_cast<std::size_t>(a));
      backup_traces(target, /*decay=*/true);
      pending_ = false;
    } else {
      traces_.clear();
    }
    const std::size_t key = row + static_cast<std::size_t>(a);
    const auto it = std::find_if(traces_.begin(), traces_.end(),
                                 [key](const Trace& t) { return t.key == key; });
    if (it != traces_.end()) {
      it->weight = 1.0;
    } else {
      traces_.push_back(Trace{key, 1.0});
    }
    chosen_state_ = from;
    chosen_action_ = a;
    has_chosen_ = true;
    return PlanReport{0, true};
  }

  /// @brief The greedy action at `s`; ties go to the lowest index.
  /// @throws std::invalid_argument on a bad state.
  [[nodiscard]] Action best_action(const State& s) const { return table_.greedy(table_.row(s)); }

  /// @brief The action plan() chose at `s` if it was the last state planned from; otherwise an
  /// epsilon-greedy action (drawn from `rng`) that nothing learns from.
  /// @throws std::invalid_argument on a bad state.
  [[nodiscard]] Action select_action(const State& s, Rng& rng) const {
    const std::size_t row = table_.row(s);
    if (has_chosen_ && !pending_ && s == chosen_state_) {
      return chosen_action_;
    }
    return table_.epsilon_greedy(row, cfg_.epsilon, rng);
  }

  /// @brief Q(s, a).
  /// @throws std::invalid_argument on a bad state, std::out_of_range on a bad action.
  [[nodiscard]] double value(const State& s, Action a) const {
    return table_.value(s, a, "Sarsa::value");
  }

  /// @brief Q(s, .) for every action.
  /// @throws std::invalid_argument on a bad state.
  [[nodiscard]] std::span<const double> values(const State& s) const { return table_.values(s); }

  /// @brief The eligibility trace of (s, a) (0 if none).
  /// @throws std::invalid_argument on a bad state, std::out_of_range on a bad action.
  [[nodiscard]] double trace(const State& s, Action a) const {
    detail::check_action(a, num_actions(), "Sarsa::trace");
    const std::size_t key = table_.row(s) + static_cast<std::size_t>(a);
    for (const Trace& t : traces_) {
      if (t.key == key) {
        return t.weight;
      }
    }
    return 0.0;
  }

  /// @brief {"sarsa_backups": Q-values moved so far (one per traced entry per step, one per
  /// seeding backup), "sarsa_traces": entries with a trace now, "q_cells": cells in the table}.
  [[nodiscard]] Stats stats() const {
    return Stats{{"sarsa_backups", static_cast<double>(backups_)},
                 {"sarsa_traces", static_cast<double>(traces_.size())},
                 {"q_cells", static_cast<double>(space().size())}};
  }

  /// @brief The name of this planner type in checkpoints.
  static constexpr std::string_view kCheckpointType = "Sarsa";

  /// @brief Writes the settings (checked on load), every Q-value, the traces, the pending step,
  /// the last chosen action and the backup count (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    SettingsCoder settings_out("Sarsa", w);
    settings(settings_out);
    table_.save(w);
    w.size(traces_.size());
    for (const Trace& t : traces_) {
      w.u64(t.key);
      w.f64(t.weight);
    }
    w.boolean(has_chosen_);
    if (has_chosen_) {
      write_state(w, chosen_state_);
      w.i32(chosen_action_);
    }
    w.boolean(pending_);
    w.f64(pending_reward_);
    w.i64(backups_);
  }

  /// @brief Replaces the learned state with what save() wrote; the settings must equal this
  /// learner's.
  /// @throws CheckpointError naming both values on a mismatch, or the value and the limit on
  /// corruption; then this learner is unchanged.
  void load(BinaryReader& r) {
    SettingsCoder settings_in("Sarsa", r);
    settings(settings_in);
    std::vector<double> q = table_.read(r, "Sarsa");
    const std::size_t n = r.count("Sarsa traces", table_.size(), 16);
    std::vector<Trace> traces(n);
    for (Trace& t : traces) {
      const std::uint64_t key = r.u64("Sarsa trace entry");
      if (key >= table_.size()) {
        r.fail("Sarsa trace entry is " + std::to_string(key) + ", expected below " +
               std::to_string(table_.size()));
      }
      t.key = static_cast<std::size_t>(key);
      t.weight = r.finite("Sarsa trace");
      if (t.weight <= 0.0 || t.weight > 1.0) {
        r.fail("Sarsa trace is " + std::to_string(t.weight) + ", expected in (0, 1]");
      }
    }
    const bool has_chosen = r.boolean("Sarsa has a chosen action");
    State chosen;
    Action chosen_action = 0;
    if (has_chosen) {
      chosen = read_state(r, num_features(), "Sarsa chosen state");
      chosen_action = r.i32_in("Sarsa chosen action", 0, num_actions() - 1);
    }
    const bool pending = r.boolean("Sarsa step pending");
    if (pending && !has_chosen) {
      r.fail("Sarsa has a pending step but no chosen action");
    }
    const double pending_reward = r.finite("Sarsa pending reward");
    const std::int64_t backups =
        r.i64_in("Sarsa backups", 0, std::numeric_limits<std::int64_t>::max());
    table_.replace(std::move(q));
    traces_ = std::move(traces);
    has_chosen_ = has_chosen;
    chosen_state_ = std::move(chosen);
    chosen_action_ = chosen_action;
    pending_ = pending;
    pending_reward_ = pending_reward;
    backups_ = backups;
  }

  /// @brief The discretization of the table.
  [[nodiscard]] const StateSpace& space() const { return table_.space(); }

  /// @brief The number of state features (the grid's axes).
  [[nodiscard]] int num_features() const { return space().num_features(); }

  /// @brief The number of actions.
  [[nodiscard]] int num_actions() const { return table_.num_actions(); }

  /// @brief The parameters.
  [[nodiscard]] const SarsaConfig& config() const { return cfg_; }

 private:
  struct Trace {
    std::size_t key = 0;  // row + action
    double weight = 0.0;
  };

  void settings(SettingsCoder& s) const {
    s.grid(space(), num_actions());
    s.f64("alpha", cfg_.alpha);
    s.f64("epsilon", cfg_.epsilon);
    s.f64("gamma", cfg_.gamma);
    s.f64("initial_value", cfg_.initial_value);
    s.f64("lambda", cfg_.lambda);
  }

  // Every traced entry moves by alpha * trace toward `target`; with `decay` its trace is then
  // multiplied by lambda and dropped once it is exactly 0.
  void backup_traces(double target, bool decay) {
    for (Trace& t : traces_) {
      double& q = table_.at(t.key);
      q += cfg_.alpha * t.weight * (target - q);
      ++backups_;
      if (decay) {
        t.weight *= cfg_.lambda;
      }
    }
    if (decay) {
      std::erase_if(traces_, [](const Trace& t) { return t.weight == 0.0; });
    }
  }

  detail::DenseQTable table_;
  SarsaConfig cfg_;
  std::vector<Trace> traces_;  // the entries with a positive trace, in the order first traced
  State chosen_state_;         // where plan() last chose an action
  Action chosen_action_ = 0;
  bool has_chosen_ = false;  // chosen_state_ / chosen_action_ are set
  bool pending_ = false;     // a step of the chosen action waits for the next action
  double pending_reward_ = 0.0;
  std::int64_t backups_ = 0;
};

}  // namespace rtmba
