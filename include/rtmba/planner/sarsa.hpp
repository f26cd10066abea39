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
  static constexpr std::int64_t kMaxTableEntries = std::int64_t{1} << 27;

  /// @brief The largest reward magnitude a backup uses (as QLearning::kMaxBackupReward).
  static constexpr double kMaxBackupReward = 1e100;

  /// @brief A table over `space` for `num_actions` actions, every value `cfg.initial_value`.
  /// @throws std::invalid_argument if num_actions < 1, a parameter is outside its range (named
  /// with the limit), or the table would exceed kMaxTableEntries.
  Sarsa(StateSpace space, int num_actions, SarsaConfig cfg = {})
      : space_(std::move(space)), num_actions_(num_actions), cfg_(cfg) {
    if (num_actions < 1) {
      throw std::invalid_argument("Sarsa: num_actions is " + std::to_string(num_actions) +
                                  ", expected at least 1");
    }
    detail::check_limit(cfg.alpha, limits::kStepSize, "alpha", "Sarsa");
    detail::check_limit(cfg.epsilon, limits::kProbability, "epsilon", "Sarsa");
    detail::check_limit(cfg.gamma, limits::kDiscount, "gamma", "Sarsa");
    detail::check_limit(cfg.initial_value, limits::kInitialValue, "initial_value", "Sarsa");
    detail::check_limit(cfg.lambda, limits::kProbability, "lambda", "Sarsa");
    if (space_.size() > kMaxTableEntries / num_actions) {
      throw std::invalid_argument("Sarsa: " + std::to_string(space_.size()) + " cells x " +
                                  std::to_string(num_actions) + " actions exceed the table limit " +
                                  std::to_string(kMaxTableEntries));
    }
    q_.assign(static_cast<std::size_t>(space_.size() * num_actions), cfg.initial_value);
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
    detail::check_experience(e, space_.num_features(), num_actions_, "Sarsa::observe");
    const double r = std::clamp(e.reward, -kMaxBackupReward, kMaxBackupReward);
    if (!has_chosen_ || pending_ || e.action != chosen_action_ || !(e.state == chosen_state_)) {
      seed_backup(e, r);
      return;
    }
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
    const std::size_t row = row_of(space_.index(from));
    const Action a = epsilon_greedy(row, rng);
    if (pending_) {
      const double target = pending_reward_ + cfg_.gamma * q_[row + static_cast<std::size_t>(a)];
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
  [[nodiscard]] Action best_action(const State& s) const {
    const std::size_t row = row_of(space_.index(s));
    Action best = 0;
    for (Action a = 1; a < num_actions_; ++a) {
      if (q_[row + static_cast<std::size_t>(a)] > q_[row + static_cast<std::size_t>(best)]) {
        best = a;
      }
    }
    return best;
  }

  /// @brief The action plan() chose at `s` if it was the last state planned from; otherwise an
  /// epsilon-greedy action (drawn from `rng`) that nothing learns from.
  /// @throws std::invalid_argument on a bad state.
  [[nodiscard]] Action select_action(const State& s, Rng& rng) const {
    const std::size_t row = row_of(space_.index(s));
    if (has_chosen_ && !pending_ && s == chosen_state_) {
      return chosen_action_;
    }
    return epsilon_greedy(row, rng);
  }

  /// @brief Q(s, a).
  /// @throws std::invalid_argument on a bad state, std::out_of_range on a bad action.
  [[nodiscard]] double value(const State& s, Action a) const {
    detail::check_action(a, num_actions_, "Sarsa::value");
    return q_[row_of(space_.index(s)) + static_cast<std::size_t>(a)];
  }

  /// @brief Q(s, .) for every action.
  /// @throws std::invalid_argument on a bad state.
  [[nodiscard]] std::span<const double> values(const State& s) const {
    return {q_.data() + row_of(space_.index(s)), static_cast<std::size_t>(num_actions_)};
  }

  /// @brief The eligibility trace of (s, a) (0 if none).
  /// @throws std::invalid_argument on a bad state, std::out_of_range on a bad action.
  [[nodiscard]] double trace(const State& s, Action a) const {
    detail::check_action(a, num_actions_, "Sarsa::trace");
    const std::size_t key = row_of(space_.index(s)) + static_cast<std::size_t>(a);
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
                 {"q_cells", static_cast<double>(space_.size())}};
  }

  /// @brief The name of this planner type in checkpoints.
  static constexpr std::string_view kCheckpointType = "Sarsa";

  /// @brief Writes the settings (checked on load), every Q-value, the traces, the pending step,
  /// the last chosen action and the backup count (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    SettingsCoder settings_out("Sarsa", w);
    settings(settings_out);
    w.size(q_.size());
    w.f64s(q_);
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
    r.expect_count("Sarsa values", q_.size());
    std::vector<double> q;
    r.f64s("Sarsa values", q_.size(), q);
    for (const double v : q) {
      if (!std::isfinite(v)) {
        r.fail("Sarsa value is not finite");
      }
    }
    const std::size_t n = r.count("Sarsa traces", q_.size(), 16);
    std::vector<Trace> traces(n);
    for (Trace& t : traces) {
      const std::uint64_t key = r.u64("Sarsa trace entry");
      if (key >= q_.size()) {
        r.fail("Sarsa trace entry is " + std::to_string(key) + ", expected below " +
               std::to_string(q_.size()));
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
      chosen = read_state(r, space_.num_features(), "Sarsa chosen state");
      chosen_action = r.i32_in("Sarsa chosen action", 0, num_actions_ - 1);
    }
    const bool pending = r.boolean("Sarsa step pending");
    if (pending && !has_chosen) {
      r.fail("Sarsa has a pending step but no chosen action");
    }
    const double pending_reward = r.finite("Sarsa pending reward");
    const std::int64_t backups =
        r.i64_in("Sarsa backups", 0, std::numeric_limits<std::int64_t>::max());
    q_ = std::move(q);
    traces_ = std::move(traces);
    has_chosen_ = has_chosen;
    chosen_state_ = std::move(chosen);
    chosen_action_ = chosen_action;
    pending_ = pending;
    pending_reward_ = pending_reward;
    backups_ = backups;
  }

  /// @brief The discretization of the table.
  [[nodiscard]] const StateSpace& space() const { return space_; }

  /// @brief The number of state features (the grid's axes).
  [[nodiscard]] int num_features() const { return space_.num_features(); }

  /// @brief The number of actions.
  [[nodiscard]] int num_actions() const { return num_actions_; }

  /// @brief The parameters.
  [[nodiscard]] const SarsaConfig& config() const { return cfg_; }

 private:
  struct Trace {
    std::size_t key = 0;  // row + action
    double weight = 0.0;
  };

  void settings(SettingsCoder& s) const {
    s.grid(space_, num_actions_);
    s.f64("alpha", cfg_.alpha);
    s.f64("epsilon", cfg_.epsilon);
    s.f64("gamma", cfg_.gamma);
    s.f64("initial_value", cfg_.initial_value);
    s.f64("lambda", cfg_.lambda);
  }

  [[nodiscard]] std::size_t row_of(std::int64_t cell) const {
    return static_cast<std::size_t>(cell) * static_cast<std::size_t>(num_actions_);
  }

  [[nodiscard]] double max_value(std::size_t row) const {
    double best = q_[row];
    for (std::size_t a = 1; a < static_cast<std::size_t>(num_actions_); ++a) {
      best = q_[row + a] > best ? q_[row + a] : best;
    }
    return best;
  }

  [[nodiscard]] Action epsilon_greedy(std::size_t row, Rng& rng) const {
    if (cfg_.epsilon > 0.0 && bernoulli(rng, cfg_.epsilon)) {
      return static_cast<Action>(uniform_index(rng, static_cast<std::uint64_t>(num_actions_)));
    }
    const double best = max_value(row);
    std::uint64_t ties = 0;
    for (Action a = 0; a < num_actions_; ++a) {
      ties += q_[row + static_cast<std::size_t>(a)] == best ? 1U : 0U;
    }
    std::uint64_t pick = ties > 1 ? uniform_index(rng, ties) : 0;
    for (Action a = 0; a < num_actions_; ++a) {
      if (q_[row + static_cast<std::size_t>(a)] == best && pick-- == 0) {
        return a;
      }
    }
    return 0;  // unreachable: some action attains the maximum
  }

  // Every traced entry moves by alpha * trace toward `target`; with `decay` its trace is then
  // multiplied by lambda and dropped once it is exactly 0.
  void backup_traces(double target, bool decay) {
    for (Trace& t : traces_) {
      double& q = q_[t.key];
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

  // The reference's seeding backup: one-step Q-learning, no traces.
  void seed_backup(const Experience& e, double r) {
    const std::size_t row = row_of(space_.index_unchecked(e.state));
    double target = r;
    if (!e.terminal) {
      target += cfg_.gamma * max_value(row_of(space_.index_unchecked(e.next)));
    }
    double& q = q_[row + static_cast<std::size_t>(e.action)];
    q += cfg_.alpha * (target - q);
    ++backups_;
  }

  StateSpace space_;
  int num_actions_;
  SarsaConfig cfg_;
  std::vector<double> q_;      // row-major: cell * num_actions + action
  std::vector<Trace> traces_;  // the entries with a positive trace, in the order first traced
  State chosen_state_;         // where plan() last chose an action
  Action chosen_action_ = 0;
  bool has_chosen_ = false;  // chosen_state_ / chosen_action_ are set
  bool pending_ = false;     // a step of the chosen action waits for the next action
  double pending_reward_ = 0.0;
  std::int64_t backups_ = 0;
};

}  // namespace rtmba
