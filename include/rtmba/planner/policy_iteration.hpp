// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief PolicyIteration: policy evaluation and improvement on a model's predictions at the
/// cells of a StateSpace.
///
/// Lock order: PolicyIteration has the locks of its detail::SweepPlanner base (the mutex of the
/// ModelCache's pending cells, the model SnapshotSlot's mutex and the ValueTable's striped cell
/// locks) and no other. No thread ever holds two of them at once.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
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

/// @brief Parameters of PolicyIteration (defaults: the reference,
/// docs/reference.md#policy-iteration).
struct PolicyIterationConfig {
  /// @brief The discount factor.
  double gamma = kDefaultGamma;
  /// @brief Policy evaluation ends once a sweep changes no value by more than this (reference
  /// MIN_ERROR).
  double tolerance = 1e-4;
  /// @brief plan() does at most this many sweeps (evaluation or improvement) per call, and one
  /// evaluation runs at most this many sweeps (reference MAX_LOOPS: 500,000).
  std::int64_t max_sweeps = 500000;
  /// @brief States more than this many model steps from a visited state are not planned on; a
  /// transition into one is treated as a self-loop (reference MAX_STEPS: 10).
  int max_steps_away = 10;
  /// @brief A predicted successor outside the bounds by more than this many bin widths (on any
  /// feature) is replaced by the state itself (reference: by EPSILON).
  double bounds_margin_bins = 1e-3;
  /// @brief Q starts uniform in [q_init_lo, q_init_hi); a new state's policy is its first
  /// maximum (the reference draws it uniformly).
  double q_init_lo = 0.0;
  /// @brief See q_init_lo.
  double q_init_hi = 0.01;
  /// @brief Seeds the initial values (a pure function of seed, cell and action).
  std::uint64_t seed = 0;
};

/// @brief Policy iteration over the discretized states reachable from visited ones: evaluate
/// the current policy pi, V(s) = R(s, pi(s)) + gamma * (1 - term) * sum_s' P(s') V(s'), in
/// in-place sweeps until the largest change is below `tolerance`, then improve it,
/// pi(s) = argmax_a Q(s, a), and repeat until no state changes its action.
///
/// Howard's policy iteration (Sutton & Barto 1998, section 4.3), as the reference's planner of
/// that name (docs/reference.md#policy-iteration) and an exact alternative to the paper's value
/// iteration baseline (Hester, Quinlan & Stone, ICRA 2012, section IV-A). The planned states, the
/// model's cached predictions and their re-query after a model change are ValueIteration's
/// (detail::ModelCache). One plan_step() is one sweep: an evaluation sweep while the evaluation
/// has not converged, else an improvement sweep; plan() sweeps until an improvement sweep right
/// after a converged evaluation changes no action. A state's action changes only to an action
/// strictly better than its own (so ties keep the policy, as in the reference), to the first
/// maximum. The improvement sweep publishes each state's Q(s, ·) to the table, whose greedy
/// action is then the policy up to ties; the value queries (best_action(), select_action(),
/// values(), value()) are those of detail::GridPlanner.
///
/// @par Thread safety
/// As ValueIteration: best_action(), select_action(), values(), value() and stats() may run on
/// any thread while plan_step(), plan(), set_model() or observe() run on another
/// (kConcurrentQueries); set_model() and observe() may also run concurrently with plan_step().
/// plan_step() and plan() must not overlap each other. Copying may run while queries, observe()
/// and set_model() run on the original, but not plan_step() or plan().
///
/// @code
/// PolicyIteration<RandomForest> pi(StateSpace::uniform(env.bounds(), 100), env.num_actions());
/// pi.set_model(std::make_shared<const RandomForest>(forest));
/// pi.observe(experience);
/// PlanReport r = pi.plan(state, Budget{}, rng);   // until the policy is stable
/// Action a = pi.best_action(state);
/// @endcode
template <Model M>
class PolicyIteration : public detail::SweepPlanner<M, PolicyIterationConfig> {
  using Base = detail::SweepPlanner<M, PolicyIterationConfig>;

 public:
  /// @brief A planner for `num_actions` actions over the cells of `space`.
  /// @throws std::invalid_argument on gamma outside [0, 1), a negative or non-finite tolerance,
  /// max_sweeps outside its limit, max_steps_away < 0, a negative margin, or a bad table setting.
  PolicyIteration(StateSpace space, int num_actions, PolicyIterationConfig cfg = {})
      : Base("PolicyIteration",
             std::move(space),
             num_actions,
             cfg,
             {"tolerance", cfg.tolerance, "max_sweeps", cfg.max_sweeps}) {}

  /// @brief Records the cell of `e.state` as visited (a state to plan from).
  /// @throws std::invalid_argument / std::out_of_range on a bad experience (nothing recorded).
  void observe(const Experience& e) { this->visit(e, "PolicyIteration::observe"); }

  /// @brief One sweep (after re-querying the model where it changed and adding newly visited
  /// and reachable states; any such change restarts the evaluation): an evaluation sweep, or an
  /// improvement sweep once the evaluation has converged. A no-op before the first set_model().
  /// @throws std::invalid_argument on a bad `from` or a bad prediction (the values stay as they
  /// were; the cache stays consistent).
  void plan_step(const State& from, Rng& /*rng*/) {
    bool changed = false;
    const bool planned = this->refresh(
        from, "PolicyIteration::plan_step",
        [&changed](std::int32_t, const std::vector<ActionModel>&) { changed = true; },
        [&](bool thrown) {
          grow();
          if (changed || thrown) {
            evaluating_ = true;
            evaluation_sweeps_ = 0;
            stable_ = false;
          }
        });
    if (!planned) {
      return;
    }
    if (evaluating_) {
      evaluate();
    } else {
      improve();
    }
  }

  /// @brief Sweeps until the policy is stable (converged), the budget is spent or max_sweeps
  /// sweeps are done. The iteration unit is one sweep.
  PlanReport plan(const State& from, const Budget& budget, Rng& rng) {
    return this->plan_until(
        from, budget, "PolicyIteration::plan", [&] { plan_step(from, rng); },
        [this] { return stable_; });
  }

  /// @brief Work counters: evaluation_sweeps, improvement_sweeps, policy_changes (state actions
  /// changed by improvements), model_queries, states, max_change (of the last evaluation sweep),
  /// table_cells, table_bytes and table_evicted. Thread-safe.
  [[nodiscard]] Stats stats() const {
    return this->counters({{"evaluation_sweeps", static_cast<double>(eval_total_.load())},
                           {"improvement_sweeps", static_cast<double>(improvements_.load())},
                           {"policy_changes", static_cast<double>(policy_changes_.load())}},
                          last_change_.load());
  }

  /// @brief The name of this planner type in checkpoints.
  static constexpr std::string_view kCheckpointType = "PolicyIteration";

  /// @brief Writes the settings (checked on load), the table, the planned set with its cached
  /// predictions, the policy, the values, the phase and the statistics (docs/checkpoints.md), so
  /// a loaded planner continues exactly. Needs the plan steps paused.
  void save(BinaryWriter& w) const {
    this->save_head(w);
    w.size(policy_.size());
    for (const std::int32_t a : policy_) {
      w.i32(a);
    }
    w.f64s(v_);
    this->cache().save_stale(w);
    w.boolean(evaluating_);
    w.boolean(stable_);
    w.i64(evaluation_sweeps_);
    w.i64(eval_total_.load());
    w.i64(improvements_.load());
    w.i64(policy_changes_.load());
    this->cache().save_queries(w);
    w.f64(last_change_.load());
  }

  /// @brief Replaces the planner's state with what save() wrote; the model snapshot is kept
  /// (set it with adopt_model()). Needs exclusive access.
  /// @throws CheckpointError naming both values on a mismatch, or the value and the limit on
  /// corruption; then this planner is unchanged.
  void load(BinaryReader& r) {
    auto head = this->load_head(r);
    const std::size_t nn = head.cache.nodes.size();
    const std::size_t np = r.count("PolicyIteration policy", nn, 4);
    if (np != nn) {
      r.fail("PolicyIteration policy has " + std::to_string(np) + " states, expected " +
             std::to_string(nn));
    }
    std::vector<std::int32_t> policy(np);
    for (std::int32_t& a : policy) {
      a = r.i32_in("PolicyIteration policy action", 0, this->num_actions() - 1);
    }
    std::vector<double> v;
    r.f64s("PolicyIteration values", nn, v);
    this->cache().load_stale(r, head.cache);
    const bool evaluating = r.boolean("PolicyIteration evaluating");
    const bool stable = r.boolean("PolicyIteration stable");
    const auto count = [&r](const char* what) {
      return r.i64_in(what, 0, std::numeric_limits<std::int64_t>::max());
    };
    const std::int64_t phase_sweeps = count("PolicyIteration evaluation sweeps in phase");
    const std::int64_t eval_total = count("PolicyIteration evaluation sweeps");
    const std::int64_t improvements = count("PolicyIteration improvement sweeps");
    const std::int64_t changes = count("PolicyIteration policy changes");
    this->cache().load_queries(r, head.cache);
    const double last_change = r.f64("PolicyIteration last change");
    this->commit_head(std::move(head));
    policy_ = std::move(policy);
    v_ = std::move(v);
    evaluating_ = evaluating;
    stable_ = stable;
    evaluation_sweeps_ = phase_sweeps;
    eval_total_.store(eval_total);
    improvements_.store(improvements);
    policy_changes_.store(changes);
    last_change_.store(last_change);
  }

  /// @brief The policy's action at `s` (a planned state's; else the table's first maximum).
  /// Not thread-safe with plan_step().
  /// @throws std::invalid_argument on a bad state.
  [[nodiscard]] Action policy_action(const State& s) const {
    const std::int32_t node = this->cache().node_of(this->space().index(s));
    return node < 0 ? this->best_action(s) : policy_[static_cast<std::size_t>(node)];
  }

 private:
  using typename Base::ActionModel;

  // A new node's policy is the first maximum of its initial values, its value that maximum.
  void grow() {
    const auto na = static_cast<std::size_t>(this->num_actions());
    const auto& nodes = this->cache().nodes();
    for (std::size_t i = v_.size(); i < nodes.size(); ++i) {
      const std::int64_t id = nodes[i].id;
      std::size_t best = 0;
      double best_q = this->table().initial_value(id, 0);
      for (std::size_t a = 1; a < na; ++a) {
        const double q = this->table().initial_value(id, static_cast<Action>(a));
        if (q > best_q) {
          best = a;
          best_q = q;
        }
      }
      policy_.push_back(static_cast<std::int32_t>(best));
      v_.push_back(best_q);
    }
  }

  // One in-place evaluation sweep of the current policy.
  void evaluate() {
    const auto& nodes = this->cache().nodes();
    double largest = 0.0;
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      const double nv = this->backup(nodes[i].actions[static_cast<std::size_t>(policy_[i])], v_);
      largest = std::max(largest, std::abs(nv - v_[i]));
      v_[i] = nv;
    }
    last_change_.store(largest);
    eval_total_.add(1);
    ++evaluation_sweeps_;
    if (largest < this->config().tolerance || evaluation_sweeps_ >= this->config().max_sweeps) {
      evaluating_ = false;
    }
  }

  // One improvement sweep; publishes each state's Q(s, ·) to the table.
  void improve() {
    const auto na = static_cast<std::size_t>(this->num_actions());
    auto& nodes = this->cache().nodes();
    std::vector<double> q(na);
    std::int64_t changes = 0;
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      auto& n = nodes[i];
      std::size_t best = 0;
      for (std::size_t a = 0; a < na; ++a) {
        q[a] = this->backup(n.actions[a], v_);
        if (q[a] > q[best]) {
          best = a;
        }
      }
      const auto own = static_cast<std::size_t>(policy_[i]);
      if (q[best] > q[own]) {
        policy_[i] = static_cast<std::int32_t>(best);
        v_[i] = q[best];
        ++changes;
      }
      this->table().update(n.id, [&](CellView c) { std::copy(q.begin(), q.end(), c.q.begin()); });
      n.published = true;
    }
    improvements_.add(1);
    policy_changes_.add(changes);
    if (changes == 0) {
      stable_ = true;
    } else {
      evaluating_ = true;
      evaluation_sweeps_ = 0;
    }
  }

  // Owned by the plan_step() caller (plan_step calls never overlap); policy_action() reads them
  // only when no plan step runs.
  std::vector<std::int32_t> policy_;    // per node
  std::vector<double> v_;               // V of the policy, per node
  bool evaluating_ = true;              // the evaluation has not converged yet
  bool stable_ = false;                 // the last improvement changed no action
  std::int64_t evaluation_sweeps_ = 0;  // sweeps of the current evaluation

  // Statistics, written by plan_step(), read by stats() on any thread.
  detail::RelaxedAtomic<std::int64_t> eval_total_;
  detail::RelaxedAtomic<std::int64_t> improvements_;
  detail::RelaxedAtomic<std::int64_t> policy_changes_;
  detail::RelaxedAtomic<double> last_change_{std::numeric_limits<double>::infinity()};
};

}  // namespace rtmba
