// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief SequentialAgent: learn, plan, act — in turn, on the caller's thread.

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

#include <rtmba/agent/detail/input_check.hpp>
#include <rtmba/agent/detail/part_sizes.hpp>
#include <rtmba/concepts.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief The experiment seed a SequentialAgent uses unless told otherwise (the reference's
/// `--seed` default, docs/reference.md#experiment-runner).
inline constexpr std::uint64_t kDefaultAgentSeed = kDefaultExperimentSeed;
/// @brief The sub-stream of the agent's seed that its planner's generator is drawn from.
inline constexpr std::uint64_t kPlannerRngStream = 1;

/// @brief Parameters of a SequentialAgent.
struct SequentialAgentConfig {
  int num_features = 0;  ///< state size, in [1, kMaxFeatures]; 0: the model's or planner's
  int num_actions = 0;   ///< actions are [0, num_actions), at least 1; 0: the model's or planner's
  Budget budget{};       ///< plan() budget per step; empty = the planner's default
  std::uint64_t seed = kDefaultAgentSeed;     ///< seeds the planner's generator
  std::optional<FeatureBounds> bounds{};      ///< if set, states outside are counted (or refused)
  std::optional<RewardRange> reward_range{};  ///< if set, rewards outside are counted (or refused)
  bool strict_bounds = false;  ///< refuse (std::invalid_argument) instead of counting
  /// Epsilon-greedy (`--explore epsilongreedy`): after the planner's action, with this
  /// probability a uniformly random action instead (the reference's ModelBasedAgent); 0 (the
  /// default) draws nothing. In limits::kProbability.
  double epsilon = 0.0;
};

/// @brief The sequential architecture the paper compares RTMBA with (Hester, Quinlan & Stone,
/// ICRA 2012, section II, Fig. 1): on every step, update the model with the new experience, plan,
/// then act — all on the caller's thread, so the world waits for learning and planning.
///
/// Any Model `M` and any planner `P` for it compose: `SequentialAgent<NoModel, QLearning>` is
/// Q-learning, `SequentialAgent<ExperienceMemory, Dyna>` Dyna, and the model-based agents use
/// the same class with value iteration or UCT. Per step (`next_action(r, s)`):
///  1. the experience <s_prev, a_prev, r, s, false> goes into `M::update()`; when that returns
///     true (and always on the first update) the planner gets the new snapshot through
///     `set_model(std::shared_ptr<const M>)`;
///  2. `planner.observe(experience)` (Q-learning learns here);
///  3. `planner.plan(s, budget, rng)`;
///  4. the action is `planner.select_action(s, rng)`.
/// `first_action(s)` does steps 3 and 4; `last_action(r)` does steps 1 and 2 with the terminal
/// experience <s_prev, a_prev, r, s_prev, true> (the reference stores the previous state as
/// `next`). `seed(experiences)` learns seed transitions (model update, then one observe each)
/// before the first action. The planner co-owns an immutable snapshot: the agent updates its
/// model in place only when the planner no longer holds it, and otherwise updates a copy.
///
/// All randomness of the agent comes from one generator seeded by `config.seed`, so with an
/// iteration budget (or none, for planners whose default is a fixed amount of work) a run is
/// reproducible bit for bit. A config num_features / num_actions of 0 is taken from the model's
/// and planner's num_features() / num_actions() where they have them; two values that disagree
/// are refused. States of the wrong size or with non-finite features and non-finite rewards are
/// refused with std::invalid_argument naming the value and the limit; with config.bounds /
/// config.reward_range, inputs outside them are counted (and refused with strict_bounds);
/// calling next_action()/last_action() outside an episode throws std::logic_error. A refused
/// call leaves the agent unchanged. The stats are described in docs/agents.md. Movable (a
/// moved-from agent may only be destroyed or assigned to), not copyable.
///
/// @par Thread safety
/// Single-thread.
///
/// @code
/// SequentialAgent<ExperienceMemory, Dyna> agent(ExperienceMemory(2, 3),
///                                              Dyna(StateSpace::uniform(env.bounds(), 100), 3),
///                                              {2, 3, Budget{}, seed});
/// agent.seed(env.seed_experiences());
/// Action a = agent.first_action(env.sensation());
/// @endcode
template <Model M, PlannerFor<M> P>
class SequentialAgent {
 public:
  /// @brief An agent that owns `model` and `planner`; the planner gets the initial model at once.
  /// @throws std::invalid_argument if num_features is outside [1, kMaxFeatures], num_actions < 1,
  /// a config size disagrees with the model's or planner's, or the bounds are malformed.
  SequentialAgent(M model, P planner, SequentialAgentConfig cfg)
      : cfg_(check(std::move(cfg), model, planner)),
        input_(cfg_.num_features,
               cfg_.bounds,
               cfg_.reward_range,
               cfg_.strict_bounds,
               "SequentialAgent"),
        model_(std::make_shared<M>(std::move(model))),
        planner_(std::move(planner)),
        rng_(make_rng(cfg_.seed, kPlannerRngStream)) {
    planner_.set_model(std::shared_ptr<const M>(model_));
  }

  SequentialAgent(const SequentialAgent&) = delete;
  SequentialAgent& operator=(const SequentialAgent&) = delete;
  SequentialAgent(SequentialAgent&&) noexcept(std::is_nothrow_move_constructible_v<P>) = default;
  SequentialAgent& operator=(SequentialAgent&&) noexcept(std::is_nothrow_move_assignable_v<P>) =
      default;
  ~SequentialAgent() = default;

  /// @brief Learns seed experiences (model update, then planner.observe() for each).
  /// @throws as the model's update() and the planner's observe() on a bad experience.
  void seed(std::span<const Experience> seeds) {
    detail::Outside out;
    for (const Experience& e : seeds) {
      input_.experience(e, cfg_.num_actions, "SequentialAgent::seed", out);
    }
    learn(seeds);
    input_.commit(out);
  }

  /// @brief Starts an episode in state `s`: plans from it and returns the first action.
  /// @throws std::invalid_argument on a bad state.
  Action first_action(const State& s) {
    detail::Outside out;
    input_.state(s, "SequentialAgent::first_action", out);
    const auto t0 = Clock::now();
    const Action a = plan_and_act(s);
    in_episode_ = true;
    input_.commit(out);
    record_step(t0);
    return a;
  }

  /// @brief Learns <s_prev, a_prev, r, s>, plans from `s` and returns the next action.
  /// @throws std::invalid_argument on a bad state or reward; std::logic_error outside an episode.
  Action next_action(double r, const State& s) {
    require_episode("next_action");
    detail::Outside out;
    input_.state(s, "SequentialAgent::next_action", out);
    input_.reward(r, "SequentialAgent::next_action", out);
    const auto t0 = Clock::now();
    const Experience e{prev_state_, prev_action_, r, s, false};
    learn(std::span<const Experience>(&e, 1));
    input_.commit(out);
    const Action a = plan_and_act(s);
    record_step(t0);
    return a;
  }

  /// @brief Ends the episode on a terminal step of reward `r`: learns the terminal experience.
  /// @throws std::invalid_argument on a non-finite reward; std::logic_error outside an episode.
  void last_action(double r) {
    require_episode("last_action");
    detail::Outside out;
    input_.reward(r, "SequentialAgent::last_action", out);
    const Experience e{prev_state_, prev_action_, r, prev_state_, true};
    learn(std::span<const Experience>(&e, 1));
    input_.commit(out);
    in_episode_ = false;
  }

  /// @brief Always true at once: this agent learns every experience before its call returns.
  /// (The same call as ThreadedRTMBA::wait_learned, so code can wait on either agent.)
  [[nodiscard]] bool wait_learned(std::chrono::nanoseconds /*timeout*/) const { return true; }

  /// @brief The agent's counters, named as ThreadedRTMBA's (see docs/agents.md), then the
  /// planner's ("planner." + name) and the model's ("model." + name). Cumulative.
  [[nodiscard]] Stats stats() const {
    Stats out;
    for (const auto& [k, v] : planner_.stats()) {
      out["planner." + k] = v;
    }
    for (const auto& [k, v] : model_->stats()) {
      out["model." + k] = v;
    }
    out["act_calls"] = static_cast<double>(steps_);
    out["experiences_learned"] = static_cast<double>(experiences_);
    out["model_versions"] = static_cast<double>(model_updates_);
    out["plan_steps"] = static_cast<double>(plan_iterations_);
    out["step_seconds_total"] = step_seconds_total_;
    out["step_seconds_mean"] = steps_ > 0 ? step_seconds_total_ / static_cast<double>(steps_) : 0.0;
    out["step_seconds_max"] = step_seconds_max_;
    input_.add_stats(out);
    return out;
  }

  /// @brief The current model (the newest, possibly newer than the planner's snapshot).
  [[nodiscard]] const M& model() const { return *model_; }

  /// @brief The planner.
  [[nodiscard]] const P& planner() const { return planner_; }

  /// @brief The parameters.
  [[nodiscard]] const SequentialAgentConfig& config() const { return cfg_; }

  /// @brief true between first_action() and last_action().
  [[nodiscard]] bool in_episode() const { return in_episode_; }

  /// @brief The agent kind written in checkpoint headers (docs/checkpoints.md).
  static constexpr std::string_view kCheckpointKind = "SequentialAgent";

  /// @brief The model type written in checkpoint headers.
  static constexpr std::string_view checkpoint_model() { return M::kCheckpointType; }

  /// @brief The planner type written in checkpoint headers.
  static constexpr std::string_view checkpoint_planner() { return P::kCheckpointType; }

  /// @brief Writes the checkpoint payload: the settings (checked on load), the model, the
  /// planner, the generator, the episode state and every counter (docs/checkpoints.md). Use
  /// save_checkpoint() (agent/checkpoint.hpp) for a file with a header and a checksum.
  void save_state(BinaryWriter& w) const {
    w.i64(cfg_.num_features);
    w.i64(cfg_.num_actions);
    w.u64(cfg_.seed);
    w.i64(cfg_.budget.iterations.value_or(-1));
    w.i64(cfg_.budget.time ? cfg_.budget.time->count() : -1);
    model_->save(w);
    planner_.save(w);
    write_rng(w, rng_);
    w.boolean(prev_state_.size() != 0);
    if (prev_state_.size() != 0) {
      write_state(w, prev_state_);
    }
    w.i32(prev_action_);
    w.boolean(in_episode_);
    w.boolean(updated_once_);
    w.i64(steps_);
    w.i64(experiences_);
    w.i64(model_updates_);
    w.i64(plan_iterations_);
    w.f64(step_seconds_total_);
    w.f64(step_seconds_max_);
    const auto [states_out, rewards_out] = input_.counts();
    w.u64(states_out);
    w.u64(rewards_out);
  }

  /// @brief Replaces the learned state with a payload written by save_state() of an agent
  /// built with the same configuration. All or nothing: the payload is parsed into fresh
  /// objects first, so a refused payload leaves this agent as it was.
  /// @throws CheckpointError naming both values on a mismatch, or the value and the limit on
  /// corruption.
  void load_state(BinaryReader& r) {
    r.same_i64("agent num_features", cfg_.num_features);
    r.same_i64("agent num_actions", cfg_.num_actions);
    r.same_u64("agent seed", cfg_.seed);
    r.same_i64("agent budget iterations", cfg_.budget.iterations.value_or(-1));
    r.same_i64("agent budget time (ns)", cfg_.budget.time ? cfg_.budget.time->count() : -1);
    auto model = std::make_shared<M>(*model_);
    model->load(r);
    P planner = planner_;
    planner.load(r);
    Rng rng = read_rng(r, "agent generator");
    State prev;
    if (r.boolean("agent has a previous state")) {
      prev = read_state(r, cfg_.num_features, "agent previous state");
    }
    const Action prev_action = r.i32_in("agent previous action", 0, cfg_.num_actions - 1);
    const bool in_episode = r.boolean("agent in episode");
    if (in_episode && prev.size() == 0) {
      r.fail("agent is in an episode but has no previous state");
    }
    const bool updated_once = r.boolean("agent updated once");
    constexpr std::int64_t kBig = std::numeric_limits<std::int64_t>::max();
    const std::int64_t steps = r.i64_in("agent act calls", 0, kBig);
    const std::int64_t experiences = r.i64_in("agent experiences", 0, kBig);
    const std::int64_t model_updates = r.i64_in("agent model versions", 0, kBig);
    const std::int64_t plan_iterations = r.i64_in("agent plan steps", 0, kBig);
    const double step_total = r.finite("agent step seconds total");
    const double step_max = r.finite("agent step seconds max");
    const std::uint64_t states_out = r.u64("agent states out of bounds");
    const std::uint64_t rewards_out = r.u64("agent rewards out of range");
    r.expect_end("agent payload");
    // Commit: nothing below throws.
    model_ = std::move(model);
    planner_ = std::move(planner);
    planner_.adopt_model(std::shared_ptr<const M>(model_));
    rng_ = rng;
    prev_state_ = std::move(prev);
    prev_action_ = prev_action;
    in_episode_ = in_episode;
    updated_once_ = updated_once;
    steps_ = steps;
    experiences_ = experiences;
    model_updates_ = model_updates;
    plan_iterations_ = plan_iterations;
    step_seconds_total_ = step_total;
    step_seconds_max_ = step_max;
    input_.restore_counts(states_out, rewards_out);
  }

 private:
  using Clock = std::chrono::steady_clock;

  static SequentialAgentConfig check(SequentialAgentConfig c, const M& model, const P& planner) {
    constexpr std::string_view kWhere = "SequentialAgent";
    const detail::PartSizes sizes =
        detail::derive_sizes(c.num_features, c.num_actions, model, planner, kWhere);
    c.num_features = sizes.num_features;
    c.num_actions = sizes.num_actions;
    detail::check_limit(c.epsilon, limits::kProbability, "epsilon", kWhere);
    return c;
  }

  void require_episode(const char* what) const {
    if (!in_episode_) {
      throw std::logic_error(std::string("SequentialAgent::") + what +
                             ": no episode in progress (call first_action first)");
    }
  }

  void learn(std::span<const Experience> batch) {
    if (batch.empty()) {
      return;
    }
    // Update in place only when the planner no longer co-owns the model; otherwise update a
    // copy, so the planner's snapshot stays immutable. Either way a throwing update leaves the
    // current model as it was (Model's strong guarantee).
    std::shared_ptr<M> target = model_.use_count() == 1 ? model_ : std::make_shared<M>(*model_);
    const bool changed = target->update(batch);
    model_ = std::move(target);
    if (changed || !updated_once_) {
      planner_.set_model(std::shared_ptr<const M>(model_));
      updated_once_ = true;
      ++model_updates_;
    }
    for (const Experience& e : batch) {
      planner_.observe(e);
    }
    experiences_ += static_cast<std::int64_t>(batch.size());
  }

  Action plan_and_act(const State& s) {
    const PlanReport report = planner_.plan(s, cfg_.budget, rng_);
    plan_iterations_ += report.iterations;
    Action a = planner_.select_action(s, rng_);
    if (cfg_.epsilon > 0.0 && bernoulli(rng_, cfg_.epsilon)) {
      a = static_cast<Action>(uniform_index(rng_, static_cast<std::uint64_t>(cfg_.num_actions)));
    }
    prev_state_ = s;
    prev_action_ = a;
    return a;
  }

  void record_step(Clock::time_point t0) {
    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    step_seconds_total_ += dt;
    step_seconds_max_ = std::max(step_seconds_max_, dt);
    ++steps_;
  }

  SequentialAgentConfig cfg_;
  detail::InputCheck input_;
  std::shared_ptr<M> model_;
  P planner_;
  Rng rng_;
  State prev_state_;
  Action prev_action_ = 0;
  bool in_episode_ = false;
  bool updated_once_ = false;
  std::int64_t steps_ = 0;
  std::int64_t experiences_ = 0;
  std::int64_t model_updates_ = 0;
  std::int64_t plan_iterations_ = 0;
  double step_seconds_total_ = 0.0;
  double step_seconds_max_ = 0.0;
};

}  // namespace rtmba
