// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief ThreadedRTMBA: acts at once on the caller's thread while a model-learning thread and
/// one or more planning threads work in the background.
///
/// The agent is a composition of the paper's Table I, one part per shared variable, each owning
/// its guard (agent/detail/), in one block its threads co-own (detail::ThreadedCore): the update
/// list (UpdateList: a mutex, woken through an atomic counter), the current state (CurrentState:
/// a seqlock of atomics), the model (SnapshotSlot: a mutex around a `shared_ptr<const M>`), the
/// policy (PolicyGate: a shared mutex with a writer gate), the error sink (ErrorSink: a mutex and
/// atomics) and the threads' lifecycle (Workers: its own mutex). The lock order is
/// agent/detail/threaded_core.hpp's: no thread holds two agent locks but a checkpoint's cut.
///
/// The action thread takes no lock that a background thread can hold for more than a swap (the
/// update list's), no condition variable and no system call (see agent/detail/update_list.hpp).

#include <atomic>
#include <chrono>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <stop_token>
#include <string>
#include <string_view>
#include <utility>

#include <rtmba/agent/detail/input_check.hpp>
#include <rtmba/agent/detail/part_sizes.hpp>
#include <rtmba/agent/detail/threaded_core.hpp>
#include <rtmba/agent/detail/workers.hpp>
#include <rtmba/agent/threaded_checkpoint.hpp>
#include <rtmba/agent/threaded_config.hpp>
#include <rtmba/concepts.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/thread_priority.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief The real-time model-based architecture (RTMBA) of Hester, Quinlan & Stone (ICRA 2012,
/// section III): the caller's thread is the action thread; it appends the experience to the
/// update list, sets the current state and reads the policy, and never waits for learning or
/// planning. A model thread sleeps until experiences arrive, takes the whole update list, copies
/// the current immutable snapshot, updates the copy with no lock held, publishes it, hands it to
/// the planner and shows the planner each experience (`observe`). Planning threads loop on
/// `plan_step` from the latest current state, at lower OS priority than the caller.
///
/// The policy: select_action runs with no agent lock when the planner declares
/// kConcurrentQueries (its own per-state locks guard it), else between plan steps (then act()
/// may wait for the running plan_step). plan_step runs beside other plan steps when the planner
/// declares kParallelPlanSteps; set_model and observe always run alone.
///
/// Lifecycle: seed() before the threads run learns synchronously. The threads start on
/// first_action() whenever they are not running - the first one, and the first one after a
/// stop(), which therefore restarts them (learning resumes with every experience queued while
/// stopped) - or on start(); next_action() and last_action() never start them, so experiences of
/// an episode continued after stop() wait for the next first_action() or start(). stop() and the
/// destructor request a stop and join the threads
/// if they all finish within kStopWait (they finish within one plan_step once scheduled). A
/// thread that does not - the model thread inside an update(), which cannot be interrupted, or a
/// low-priority thread the OS has not yet run - is detached and finishes alone: at most one more
/// plan_step, or that update, published. All shared data lives in one block the threads co-own,
/// so this is safe even after destruction or a move, and the next model thread waits for an
/// update in flight, so batches stay in order. Experiences appended while stopped are learned
/// after the next start(). A batch whose update throws is not published (the last good snapshot
/// stays in use) and is retried together with the next experiences; after max_update_attempts
/// consecutive failures it is dropped and counted, so a poisoned batch cannot wedge the thread.
/// No experience is learned twice.
///
/// Sizes derived from the parts, refused input, bounds, moves and the stats are as for every
/// agent: see docs/agents.md.
///
/// Checkpoints (agent/checkpoint.hpp, docs/checkpoints.md): save_state() takes a consistent cut
/// while the threads run - the model snapshot the planner was given, the planner's values copied
/// between plan steps, and every experience not yet in that snapshot (the batch the model thread
/// is learning included) - without stopping them; load_state() stops the threads, swaps the
/// loaded state in and restarts them if they were running.
///
/// @par Thread safety
/// Thread-safe for stats(), health(), running(), model(), inspect_planner() and
/// wait_learned(). seed(), first_action(), next_action(), last_action(), start(), stop(),
/// save_state(), load_state(), moving and the destructor belong to one caller thread at a time
/// (the action thread).
///
/// @code
/// ThreadedRTMBA<RandomForest, UCT<RandomForest>> agent(std::move(forest), std::move(uct), {});
/// agent.seed(env.seed_experiences());              // learned before the threads start
/// Action a = agent.first_action(env.sensation());  // starts the threads
/// for (;;) {
///   const double r = env.apply(a);
///   if (env.terminal()) { agent.last_action(r); break; }
///   a = agent.next_action(r, env.sensation());
/// }
/// @endcode
template <Model M, PlannerFor<M> P>
class ThreadedRTMBA {
 public:
  /// @brief Its act() calls never wait for learning or planning, so a real-time runner may call
  /// it on the world's own thread (answers_at_once_v).
  static constexpr bool kAnswersAtOnce = true;

  /// @brief Takes the initial model (published as the first snapshot) and the planner.
  /// @throws std::invalid_argument if a config field is out of range or disagrees with the
  /// model or planner.
  ThreadedRTMBA(M model, P planner, ThreadedConfig config)
      : core_(std::make_shared<Core>(
            std::move(model), std::move(planner), check(std::move(config), model, planner))),
        rng_(make_rng(core_->config.seed, 0)) {}

  ThreadedRTMBA(const ThreadedRTMBA&) = delete;
  ThreadedRTMBA& operator=(const ThreadedRTMBA&) = delete;
  ThreadedRTMBA(ThreadedRTMBA&&) noexcept = default;

  /// @brief Shuts this agent down as the destructor does, then takes over `other`.
  ThreadedRTMBA& operator=(ThreadedRTMBA&& other) noexcept {
    if (this != &other) {
      shutdown();
      core_ = std::move(other.core_);
      rng_ = std::move(other.rng_);
      prev_state_ = std::move(other.prev_state_);
      prev_action_ = other.prev_action_;
      workers_ = std::move(other.workers_);
    }
    return *this;
  }

  ~ThreadedRTMBA() { shutdown(); }

  /// @brief Learns seed experiences: synchronously while no background update can run (model
  /// updated, snapshot published, planner given it and shown each seed), else queued. Action
  /// thread. @throws std::invalid_argument / std::out_of_range on a bad experience, or what the
  /// model's update() throws (nothing is learned then).
  void seed(std::span<const Experience> seeds) {
    detail::Outside out;
    for (const Experience& e : seeds) {
      core_->input.experience(e, actions(), "ThreadedRTMBA::seed", out);
    }
    if (!workers_.running() && core_->updates.begin_direct()) {
      try {
        core_->learn(seeds);
      } catch (...) {
        core_->updates.end_direct(0);
        throw;
      }
      core_->updates.end_direct(seeds.size());
    } else {
      core_->updates.append(seeds);
    }
    core_->input.commit(out);
  }

  /// @brief Starts an episode in state `s` (and the threads, when they are not running: the
  /// first time and after stop()) and returns an action. Action thread.
  /// @throws std::invalid_argument on a bad state (then the threads are not started).
  Action first_action(const State& s) {
    detail::Outside out;
    core_->input.state(s, "ThreadedRTMBA::first_action", out);
    if (!workers_.running()) {
      start();
    }
    const Action a = act(s);
    core_->input.commit(out);
    return a;
  }

  /// @brief Queues <previous state, action, reward, s> and returns the action for `s`. Action
  /// thread. @throws std::invalid_argument on a bad state or reward, std::logic_error outside an
  /// episode.
  Action next_action(double reward, const State& s) {
    const State& prev = in_episode("next_action");
    detail::Outside out;
    core_->input.state(s, "ThreadedRTMBA::next_action", out);
    core_->input.reward(reward, "ThreadedRTMBA::next_action", out);
    core_->updates.append(Experience{prev, prev_action_, reward, s, false});
    core_->input.commit(out);
    return act(s);
  }

  /// @brief Ends the episode: queues the terminal experience (next = the previous state, as the
  /// reference). The planning threads keep planning. Action thread.
  void last_action(double reward) {
    const State& prev = in_episode("last_action");
    detail::Outside out;
    core_->input.reward(reward, "ThreadedRTMBA::last_action", out);
    core_->updates.append(Experience{prev, prev_action_, reward, prev, true});
    core_->updates.wake();  // no new state follows, so wake the model thread directly
    core_->input.commit(out);
    prev_state_.reset();
  }

  /// @brief Starts the model thread and the planning threads (no-op if running). Action thread.
  void start() {
    workers_.start(1 + core_->config.planner_threads,
                   [core = core_](const std::stop_token& st, int i) {
                     if (i == 0) {
                       core->model_loop(st);
                     } else {
                       core->plan_loop(st, static_cast<std::uint64_t>(i - 1));
                     }
                   });
  }

  /// @brief Stops the threads and returns within about kStopWait (see the class doc). Action
  /// thread.
  void stop() { workers_.stop(); }

  /// @brief Whether the background threads run. Thread-safe.
  [[nodiscard]] bool running() const { return workers_.running(); }

  /// @brief Work counters (docs/agents.md), then the planner's ("planner." + name) and the
  /// latest snapshot's ("model." + name). Thread-safe.
  [[nodiscard]] Stats stats() const {
    Core& c = *core_;
    Stats out{{"experiences_learned", static_cast<double>(c.updates.learned())},
              {"model_versions", static_cast<double>(c.model.changes())},
              {"plan_steps", static_cast<double>(c.plan_steps.load())},
              {"act_calls", static_cast<double>(c.acts.load())},
              {"background_errors", static_cast<double>(c.errors.errors())},
              {"experiences_dropped", static_cast<double>(c.updates.dropped())},
              {"priority_lowered", static_cast<double>(c.errors.priority_lowered())},
              {"priority_failures", static_cast<double>(c.errors.priority_failures())},
              {"planner_threads", static_cast<double>(c.config.planner_threads)}};
    c.input.add_stats(out);
    for (const auto& [k, v] : c.policy.query([](const P& p) { return p.stats(); })) {
      out.emplace("planner." + k, v);
    }
    for (const auto& [k, v] : model()->stats()) {
      out.emplace("model." + k, v);
    }
    return out;
  }

  /// @brief Background errors and priority status. Thread-safe.
  [[nodiscard]] ThreadedHealth health() const {
    const Core& c = *core_;
    return ThreadedHealth{running(), c.errors.errors(), c.updates.dropped(), c.errors.last_error(),
                          c.errors.priority_error()};
  }

  /// @brief The latest published model snapshot. Thread-safe.
  [[nodiscard]] std::shared_ptr<const M> model() const { return core_->model.load(); }

  /// @brief Returns f(const P&) run with the planner held exclusively (between plan steps).
  /// Thread-safe.
  template <class F>
  auto inspect_planner(F&& f) const {
    return core_->policy.exclusive([&](P& p) { return std::forward<F>(f)(std::as_const(p)); });
  }

  /// @brief Waits until every appended experience is learned or dropped; false on timeout (a
  /// failed batch waits for the next experience to be retried). Thread-safe.
  [[nodiscard]] bool wait_learned(std::chrono::nanoseconds timeout) const {
    return core_->updates.wait_learned(timeout);
  }

  /// @brief The parameters (num_features and num_actions as derived). Thread-safe.
  [[nodiscard]] const ThreadedConfig& config() const { return core_->config; }

  /// @brief The agent kind written in checkpoint headers (docs/checkpoints.md).
  static constexpr std::string_view kCheckpointKind = "ThreadedRTMBA";

  /// @brief The model type written in checkpoint headers.
  static constexpr std::string_view checkpoint_model() { return M::kCheckpointType; }

  /// @brief The planner type written in checkpoint headers.
  static constexpr std::string_view checkpoint_planner() { return P::kCheckpointType; }

  /// @brief Takes a consistent cut of the running agent (docs/checkpoints.md) for
  /// checkpoint_bytes() or save_checkpoint(), which may then run on any thread while this agent
  /// acts. Action thread, between act() calls; the background threads keep running.
  ///
  /// The cut is taken with the policy held exclusively (plan steps and the model thread's
  /// set_model/observe wait at the gate; act() runs on this same thread, so it never waits): the
  /// snapshot the planner was last given (a shared pointer, not copied), a copy of the planner,
  /// and - under the update list's mutex - every experience that snapshot has not learned, in
  /// learning order: the batch the model thread is learning (unless its update is already
  /// published), a failed batch carried over, then the list. So each experience is in the cut
  /// exactly once, in the model or queued. The cost on this thread is the wait for the plan
  /// steps already running (as for any exclusive use of the planner), the planner's copy and the
  /// queue's; serializing is left to the caller.
  [[nodiscard]] ThreadedCheckpoint<M, P> capture_checkpoint() const {
    const auto [states_out, rewards_out] = core_->input.counts();
    return Checkpoint(core_->config, core_->cut(), rng_, prev_state_, prev_action_,
                      core_->acts.load(std::memory_order_acquire), states_out, rewards_out);
  }

  /// @brief Writes the checkpoint payload of capture_checkpoint() (capture and serialization on
  /// this thread: use capture_checkpoint() to serialize elsewhere). Action thread.
  void save_state(BinaryWriter& w) const { capture_checkpoint().save_state(w); }

  /// @brief Replaces the learned state with a payload written by save_state() of an agent
  /// built with the same configuration (sizes and seed; the planner thread count may differ).
  /// Action thread; the threads may run or not.
  ///
  /// All or nothing: the payload is parsed into fresh objects (the planner copied between plan
  /// steps and loaded) while the threads keep running, so a refused payload leaves the agent as
  /// it was. Then the threads are stopped (as stop()), the loaded state is swapped in as a new
  /// shared block (a straggler thread finishes alone on the old one), and the threads are
  /// restarted if they were running; they plan from the loaded model and values, from the saved
  /// previous state if an episode was in progress, and learn the queued experiences first. The
  /// background error count and health start afresh.
  /// @throws CheckpointError naming both values on a mismatch, or the value and the limit on
  /// corruption; std::system_error if the threads cannot be restarted (the state is loaded,
  /// the threads stopped: first_action() or start() retries).
  void load_state(BinaryReader& r) {
    Checkpoint ck = Checkpoint::read(r, core_->config, *core_->model.load(),
                                     core_->policy.exclusive([](P& p) { return p; }));
    auto fresh = std::make_shared<Core>(std::move(ck.cut_), ck.acts_, ck.states_out_,
                                        ck.rewards_out_, core_->config);
    if (ck.prev_state_) {
      fresh->state.publish(*ck.prev_state_);  // the planning threads plan from where it was
    }
    // Commit: nothing below throws but restarting the threads.
    const bool was_running = workers_.running();
    shutdown();
    core_ = std::move(fresh);
    rng_ = ck.rng_;
    prev_state_ = std::move(ck.prev_state_);
    prev_action_ = ck.prev_action_;
    if (was_running) {
      start();
    }
  }

 private:
  using Core = detail::ThreadedCore<M, P>;
  using Checkpoint = ThreadedCheckpoint<M, P>;

  static ThreadedConfig check(ThreadedConfig c, const M& model, const P& planner) {
    constexpr std::string_view kWhere = "ThreadedRTMBA";
    const detail::PartSizes sizes =
        detail::derive_sizes(c.num_features, c.num_actions, model, planner, kWhere);
    c.num_features = sizes.num_features;
    c.num_actions = sizes.num_actions;
    detail::check_limit(c.planner_threads, limits::kPlannerThreads, "planner_threads", kWhere);
    detail::check_range(c.background_nice, 0, kMaxNice, "background_nice", kWhere);
    detail::check_range(c.max_update_attempts, 1, std::numeric_limits<int>::max(),
                        "max_update_attempts", kWhere);
    detail::check_limit(c.epsilon, limits::kProbability, "epsilon", kWhere);
    if constexpr (!detail::PlansAhead<P>) {
      if (c.plan_ahead) {
        throw std::invalid_argument(
            "ThreadedRTMBA: plan_ahead needs a planner that plans from an action taken "
            "(UCT::plan_step_after), and this planner has none");
      }
    }
    return c;
  }

  [[nodiscard]] int actions() const { return core_->config.num_actions; }

  [[nodiscard]] const State& in_episode(std::string_view where) const {
    if (!prev_state_) {
      throw std::logic_error("ThreadedRTMBA::" + std::string(where) + " outside an episode");
    }
    return *prev_state_;
  }

  Action act(const State& s) {
    const bool ahead = core_->config.plan_ahead;  // immutable after construction
    if (!ahead) {
      core_->state.publish(s);
    }
    Action a = core_->policy.query([&](const P& p) { return p.select_action(s, rng_); });
    detail::check_action(a, actions(), "ThreadedRTMBA: the planner's select_action");
    // config is immutable after construction; rng_ is the action thread's own.
    if (const double eps = core_->config.epsilon; eps > 0.0 && bernoulli(rng_, eps)) {
      a = static_cast<Action>(uniform_index(rng_, static_cast<std::uint64_t>(actions())));
    }
    if (ahead) {
      core_->state.publish(s, a);
    }
    prev_state_ = s;
    prev_action_ = a;
    core_->acts.fetch_add(1, std::memory_order_acq_rel);
    return a;
  }

  // The destructor's work: no error callback runs after this, and the threads are stopped.
  void shutdown() noexcept {
    if (core_) {
      core_->errors.close();
    }
    workers_.stop();
  }

  std::shared_ptr<Core> core_;          // co-owned by the background threads; null once moved from
  Rng rng_;                             // action thread only
  std::optional<State> prev_state_;     // action thread only; empty outside an episode
  Action prev_action_ = 0;              // action thread only
  detail::Workers workers_{kStopWait};  // its own guards (see Workers)
};

}  // namespace rtmba
