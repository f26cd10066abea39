// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief The four concepts everything composes through: Environment, Model, PlannerFor, Agent,
/// and the opt-in traits agents pick variants with.
///
/// Concepts check syntax only; each doc comment states the semantics a type must keep.

#include <concepts>
#include <memory>
#include <span>
#include <vector>

#include <rtmba/types.hpp>
#include <rtmba/util/random.hpp>

namespace rtmba {

/// @brief A task the agent acts in (Mountain Car, the car).
///
/// `sensation()` is the current observation; `apply(a)` advances one step and returns its reward
/// (throwing std::out_of_range for an action outside [0, num_actions())); `terminal()` says
/// whether the episode has ended; `reset()` starts a new episode; `seed_experiences()` returns
/// the transitions the agent is seeded with (the paper seeds Mountain Car with one goal
/// transition) and leaves the environment reset. `max_steps()` is the episode cap of the
/// experiment protocol. A stochastic environment owns its generator, seeded in its constructor.
/// Environments are single-thread.
template <class E>
concept Environment = requires(E& e, const E& ce, Action a) {
  { ce.sensation() } -> std::convertible_to<State>;
  { e.apply(a) } -> std::same_as<double>;
  { ce.terminal() } -> std::same_as<bool>;
  { e.reset() } -> std::same_as<void>;
  { ce.num_actions() } -> std::same_as<int>;
  { ce.bounds() } -> std::convertible_to<FeatureBounds>;
  { ce.reward_range() } -> std::same_as<RewardRange>;
  { ce.max_steps() } -> std::same_as<int>;
  { e.seed_experiences() } -> std::same_as<std::vector<Experience>>;
};

/// @brief A learned model of the world.
///
/// A copyable value type: the threaded agent copies the current snapshot, updates the copy with
/// no lock held and publishes it, so a copy must be independent of its original and should cost
/// far less than an update. `update(batch)` learns a batch of experiences and returns true iff
/// predictions may have changed; it checks every experience first and throws (leaving the model
/// unchanged) on bad input. `predict` and `sample` are const, which here means pure: safe to call
/// from several threads at once, with no mutable RNG or cache inside; randomness comes in through
/// the Rng argument. `stats()` reports the model's size (experiences, nodes...).
template <class M>
concept Model = std::copyable<M> && requires(
    M& m, const M& cm, std::span<const Experience> batch, const State& s, Action a, Rng& rng) {
  { m.update(batch) } -> std::same_as<bool>;
  { cm.predict(s, a) } -> std::same_as<Prediction>;
  { cm.sample(s, a, rng) } -> std::same_as<Outcome>;
  { cm.stats() } -> std::same_as<Stats>;
};

/// @brief Optional model hook: `version()` counts the updates that changed the model and
/// `last_changes()` says where the latest one changed predictions, so that a planner can re-query
/// only there (value iteration does). A planner that sees the version jump by more than one
/// must treat the change as global.
template <class M>
concept ReportsChanges = requires(const M& cm) {
  { cm.version() } -> std::convertible_to<std::uint64_t>;
  { cm.last_changes() } -> std::convertible_to<const ChangeSet&>;
};

/// @brief A planner that computes a policy on snapshots of a model `M`.
///
/// `set_model(snapshot)` hands over a new immutable snapshot, which the planner co-owns.
/// `plan_step(from, rng)` is one bounded unit of work (one UCT rollout, one VI sweep, a batch of
/// Dyna backups; about a millisecond at most): the threaded agent's planning thread loops on it.
/// `plan(from, budget, rng)` loops until the budget is spent (or, for exact planners, until
/// converged); the sequential agent calls it. `best_action(s)` is the greedy action (ties broken
/// towards the lowest index); `select_action(s, rng)` is the behaviour policy (greedy with a
/// random tie-break, or epsilon-greedy for the model-free planners). `observe(e)` shows the
/// planner a real step (Q-learning learns from it; value iteration records visited states).
/// Randomness comes in through the Rng argument, so each planning thread brings its own stream.
/// No agent tells a planner that it plans from a new root: `plan()` is one plan from `from`, and
/// a planner whose `plan_step` treats the first steps from a root differently notices a new root
/// itself, as a `from` that differs from the previous plan step's (UCT's UCTConfig::root_tries;
/// with kParallelPlanSteps, under its own lock, the count shared by the threads).
///
/// Concurrency is opt-in. A planner that declares `static constexpr bool kConcurrentQueries =
/// true` guards its values with per-state locks, so `best_action`, `select_action` and `stats`
/// may run on one thread while `plan_step`, `set_model` or `observe` run on another. One that
/// also declares `kParallelPlanSteps = true` allows `plan_step` (and `set_model`) from several
/// threads at once, each with its own Rng. Without these traits the threaded agent serializes
/// every call under one planner mutex.
template <class P, class M>
concept PlannerFor = Model<M> && requires(P& p,
                                          const P& cp,
                                          std::shared_ptr<const M> m,
                                          const State& s,
                                          const Experience& e,
                                          const Budget& b,
                                          Rng& rng) {
  { p.set_model(std::move(m)) } -> std::same_as<void>;
  { p.plan_step(s, rng) } -> std::same_as<void>;
  { p.plan(s, b, rng) } -> std::same_as<PlanReport>;
  { cp.best_action(s) } -> std::same_as<Action>;
  { cp.select_action(s, rng) } -> std::same_as<Action>;
  { p.observe(e) } -> std::same_as<void>;
  { cp.stats() } -> std::same_as<Stats>;
};

/// @brief An agent in the RL-Glue / TEXPLORE protocol.
///
/// `seed(experiences)` learns the environment's seed transitions before the first action;
/// `first_action(s)` starts an episode, `next_action(r, s)` gives the reward of the last action
/// and the new state and returns the next action, `last_action(r)` ends an episode on a terminal
/// step. States of the wrong size or with non-finite features are refused with
/// std::invalid_argument. `stats()` reports the agent's work counters.
template <class A>
concept Agent = requires(
    A& agent, const A& cagent, const State& s, double r, std::span<const Experience> seeds) {
  { agent.seed(seeds) } -> std::same_as<void>;
  { agent.first_action(s) } -> std::same_as<Action>;
  { agent.next_action(r, s) } -> std::same_as<Action>;
  { agent.last_action(r) } -> std::same_as<void>;
  { cagent.stats() } -> std::same_as<Stats>;
};

/// @brief Opt-in trait: `P`'s best_action()/select_action()/stats() may run concurrently with
/// plan_step()/set_model()/observe() on another thread.
template <class P>
inline constexpr bool kConcurrentPlanner = requires {
  requires P::kConcurrentQueries;
};

/// @brief Opt-in trait: `P::plan_step()` may run on several threads at once (each with its own
/// Rng), and set_model() concurrently with it. Implies nothing about queries on its own.
template <class P>
inline constexpr bool kParallelPlanner = requires {
  requires P::kParallelPlanSteps;
};

}  // namespace rtmba
