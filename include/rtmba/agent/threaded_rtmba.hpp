// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief ThreadedRTMBA: acts at once on the caller's thread while a model-learning thread and
/// one or more planning threads work in the background.
///
/// Lock order: there is none, because no thread ever holds two of these locks at once:
/// queue_mu_ (update list), state_mu_ (only to sleep until a current state exists),
/// snapshot_mu_ (model snapshot), planner_mu_ (the planner) and error_mu_ (error text and
/// callback bookkeeping). Each critical section copies or swaps a pointer or a vector, or runs
/// one planner call; copying the model and calling update() happen outside every lock.
///
/// The action thread takes no lock that a background thread can hold for more than a swap
/// (queue_mu_), no condition variable and no system call: it bumps an atomic counter, which the
/// planning threads check between steps and relay to the sleeping model thread
/// (std::atomic::notify_all), and it publishes the current state through a seqlock. Measured on
/// 2 loaded cores (bench_agent_latency): condition_variable_any::notify_all() takes an internal
/// mutex that the waking, lower-priority waiter holds, and stalled act() for up to 8 ms, as did
/// a state mutex; a futex wake on the action path cost 2.6 us at the median, 20 us at p99.

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <span>
#include <stdexcept>
#include <stop_token>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/thread_priority.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Consecutive failed updates of one batch after which it is dropped (see ThreadedRTMBA).
inline constexpr int kDefaultMaxUpdateAttempts = 3;
/// @brief How long stop() waits for the background threads to finish before it leaves the
/// stragglers (a model update in flight, a thread the OS has not yet scheduled) to finish alone.
inline constexpr std::chrono::milliseconds kStopWait{20};
/// @brief The default experiment seed of a ThreadedRTMBA.
inline constexpr std::uint64_t kDefaultThreadedSeed = 1;

/// @brief Configuration of a ThreadedRTMBA.
struct ThreadedConfig {
  int num_features = 0;                          ///< state size, in [1, kMaxFeatures]
  int num_actions = 0;                           ///< actions are in [0, num_actions)
  std::uint64_t seed = kDefaultThreadedSeed;     ///< action thread: stream 0; planner i: 1 + i
  int planner_threads = kDefaultPlannerThreads;  ///< in [1, kMaxPlannerThreads]
  bool lower_priority = true;                    ///< lower background threads' OS priority
  int background_nice = kBackgroundNice;         ///< their nice value, in [0, 19]
  BackgroundPolicy background_policy = BackgroundPolicy::kBatch;  ///< their scheduling class
  int max_update_attempts = kDefaultMaxUpdateAttempts;            ///< at least 1
  /// Called on a background thread, outside every lock, with each background error's message.
  /// It must not call start(), stop() or destroy the agent; exceptions it throws are ignored.
  std::function<void(const std::string&)> on_error;
};

/// @brief What went wrong in the background, if anything (ThreadedRTMBA::health()).
struct ThreadedHealth {
  bool running = false;
  std::uint64_t background_errors = 0;    ///< exceptions from update, plan_step or observe
  std::uint64_t experiences_dropped = 0;  ///< in batches that failed max_update_attempts times
  std::string last_error;                 ///< the latest error message, empty if none
  std::string priority_error;             ///< why a thread's priority was not lowered, if so

  /// @brief true iff no background error happened.
  [[nodiscard]] bool ok() const { return background_errors == 0; }
};

/// @brief The real-time model-based architecture (RTMBA) of Hester, Quinlan & Stone (ICRA 2012,
/// section III): the caller's thread is the action thread; it appends the experience to the
/// update list, sets the current state and reads the policy, and never waits for learning or
/// planning. A model thread sleeps until experiences arrive, takes the whole update list, copies
/// the current immutable snapshot, updates the copy with no lock held, publishes it, hands it to
/// the planner and shows the planner each experience (`observe`). Planning threads loop on
/// `plan_step` from the latest current state, at lower OS priority than the caller.
///
/// Guards (the paper's Table I): update list - queue_mu_ (wake-ups: an atomic counter); current
/// state - a seqlock of atomics; model - `std::shared_ptr<const M>` behind snapshot_mu_; policy -
/// the planner's per-state locks when it declares kConcurrentQueries (select_action then takes
/// no agent lock), else planner_mu_ (then act() may wait for the running plan_step). planner_mu_ is
/// a shared mutex: plan_step holds it shared when the planner declares kParallelPlanSteps, else
/// exclusively; set_model, observe (the concept allows neither beside plan_step) and non-concurrent
/// queries hold it exclusively, and planning threads stop at a gate while such a writer waits, so a
/// writer waits for at most one plan_step.
///
/// Lifecycle: seed() before the threads run learns synchronously. The threads start on the first
/// first_action() or on start(); stop() and the destructor request a stop and join the threads
/// if they all finish within kStopWait (they finish within one plan_step once scheduled). A
/// thread that does not - the model thread inside an update(), which cannot be interrupted, or a
/// low-priority thread the OS has not yet run - is detached and finishes alone: at most one more
/// plan_step, or that update, published. All shared data lives in one block the threads co-own,
/// so this is safe even after destruction, and the next model thread waits for an update in
/// flight, so batches stay in order. Experiences appended while stopped are learned after the
/// next start(). A batch whose update throws is not published (the last good snapshot stays in
/// use) and is retried together with the next experiences; after max_update_attempts
/// consecutive failures it is dropped and counted, so a poisoned batch cannot wedge the thread.
/// No experience is learned twice.
///
/// @par Thread safety
/// Thread-safe for stats(), health(), running(), model(), inspect_planner() and
/// wait_learned(). seed(), first_action(), next_action(), last_action(), start(), stop() and the
/// destructor belong to one caller thread at a time (the action thread).
///
/// @code
/// ThreadedConfig cfg;
/// cfg.num_features = 2;
/// cfg.num_actions = 3;
/// ThreadedRTMBA<RandomForest, UCT<RandomForest>> agent(std::move(forest), std::move(uct), cfg);
/// agent.seed(env.seed_experiences());              // learned before the threads start
/// Action a = agent.first_action(env.sensation());  // starts the threads
/// while (!env.terminal()) a = agent.next_action(env.apply(a), env.sensation());
/// @endcode
template <Model M, PlannerFor<M> P>
class ThreadedRTMBA {
 public:
  /// @brief Takes the initial model (published as the first snapshot) and the planner.
  /// @throws std::invalid_argument if a config field is out of range.
  ThreadedRTMBA(M model, P planner, ThreadedConfig config)
      : core_(std::make_shared<Core>(std::move(model), std::move(planner), check(config))),
        rng_(make_rng(core_->config_.seed, 0)) {}

  ThreadedRTMBA(const ThreadedRTMBA&) = delete;
  ThreadedRTMBA& operator=(const ThreadedRTMBA&) = delete;

  ~ThreadedRTMBA() {
    {
      std::unique_lock lk(core_->error_mu_);
      core_->closed_ = true;  // no callback runs after we return
      core_->error_cv_.wait(lk, [&] { return core_->callbacks_running_ == 0; });
    }
    stop();
  }

  /// @brief Learns seed experiences: synchronously while no background update can run (model
  /// updated, snapshot published, planner given it and shown each seed), else queued. Action
  /// thread. @throws std::invalid_argument / std::out_of_range on a bad experience, or what the
  /// model's update() throws (nothing is learned then).
  void seed(std::span<const Experience> seeds) {
    for (const Experience& e : seeds) {
      detail::check_experience(e, features(), actions(), "ThreadedRTMBA::seed");
    }
    bool direct = false;
    {
      std::lock_guard lk(core_->queue_mu_);
      direct = !running_ && !core_->updating_ && core_->pending_.empty();
      if (!direct) {
        core_->pending_.emplace_back(seeds.begin(), seeds.end());
        core_->appended_ += seeds.size();
      }
    }
    if (direct) {
      core_->learn(std::vector<Experience>(seeds.begin(), seeds.end()));  // throws: unchanged
      std::lock_guard lk(core_->queue_mu_);
      core_->appended_ += seeds.size();
    }
    core_->wake_model();
    core_->queue_cv_.notify_all();
  }

  /// @brief Starts an episode in state `s` (and the threads, the first time) and returns an
  /// action. Action thread. @throws std::invalid_argument on a bad state.
  Action first_action(const State& s) {
    detail::check_state(s, features(), "ThreadedRTMBA::first_action");
    if (!started_) {
      start();
    }
    return act(s);
  }

  /// @brief Queues <previous state, action, reward, s> and returns the action for `s`. Action
  /// thread. @throws std::invalid_argument on a bad state or reward, std::logic_error outside an
  /// episode.
  Action next_action(double reward, const State& s) {
    detail::check_state(s, features(), "ThreadedRTMBA::next_action");
    detail::check_finite(reward, "reward", "ThreadedRTMBA::next_action");
    push(Experience{in_episode("next_action"), prev_action_, reward, s, false});
    return act(s);
  }

  /// @brief Ends the episode: queues the terminal experience (next = the previous state, as the
  /// reference). The planning threads keep planning. Action thread.
  void last_action(double reward) {
    detail::check_finite(reward, "reward", "ThreadedRTMBA::last_action");
    const State& prev = in_episode("last_action");
    push(Experience{prev, prev_action_, reward, prev, true});
    core_->wake_model();  // no new state follows, so wake the model thread directly
    prev_state_.reset();
  }

  /// @brief Starts the model thread and the planning threads (no-op if running). Action thread.
  void start() {
    if (running_) {
      return;
    }
    started_ = true;
    running_ = true;
    alive_ = std::make_shared<int>(0);  // this run's threads (earlier ones may linger)
    try {
      auto core = core_;
      auto alive = alive_;
      core_->enter(*alive_);
      model_thread_ = std::jthread([core, alive](std::stop_token st) {
        core->model_loop(st);
        core->exit(*alive);
      });
      for (int i = 0; i < core_->config_.planner_threads; ++i) {
        core_->enter(*alive_);
        plan_threads_.emplace_back([core, alive, i](std::stop_token st) {
          core->plan_loop(st, static_cast<std::uint64_t>(i));
          core->exit(*alive);
        });
      }
    } catch (...) {
      core_->exit(*alive_);  // the thread that failed to start
      stop();
      throw;
    }
  }

  /// @brief Stops the threads and returns within about kStopWait (see the class doc). Action
  /// thread.
  void stop() {
    if (!running_) {
      return;
    }
    model_thread_.request_stop();
    for (std::jthread& t : plan_threads_) {
      t.request_stop();
    }
    bool finished = false;
    {
      std::unique_lock lk(core_->queue_mu_);
      finished = core_->queue_cv_.wait_for(lk, kStopWait, [&] { return *alive_ == 0; });
    }
    const auto finish = [finished](std::jthread& t) {
      if (!t.joinable()) {
        return;
      }
      if (finished) {
        t.join();  // it has left its loop and is only returning
      } else {
        t.detach();
      }
    };
    finish(model_thread_);
    for (std::jthread& t : plan_threads_) {
      finish(t);
    }
    plan_threads_.clear();
    running_ = false;
  }

  /// @brief Whether the background threads run. Thread-safe.
  [[nodiscard]] bool running() const { return running_; }

  /// @brief Work counters: experiences_learned, model_versions (snapshots published by the model
  /// thread), plan_steps, act_calls, background_errors, experiences_dropped, priority_lowered /
  /// priority_failures (background threads whose priority was / was not lowered),
  /// planner_threads; then the planner's ("planner." + name) and the latest snapshot's
  /// ("model." + name). Thread-safe.
  [[nodiscard]] Stats stats() const {
    const Core& c = *core_;
    Stats out{{"experiences_learned", static_cast<double>(c.learned_.load())},
              {"model_versions", static_cast<double>(c.versions_.load())},
              {"plan_steps", static_cast<double>(c.plan_steps_.load())},
              {"act_calls", static_cast<double>(c.acts_.load())},
              {"background_errors", static_cast<double>(c.errors_.load())},
              {"experiences_dropped", static_cast<double>(c.dropped_.load())},
              {"priority_lowered", static_cast<double>(c.threads_lowered_.load())},
              {"priority_failures", static_cast<double>(c.priority_failures_.load())},
              {"planner_threads", static_cast<double>(c.config_.planner_threads)}};
    Stats planner;
    if constexpr (kConcurrentPlanner<P>) {
      planner = std::as_const(c.planner_).stats();
    } else {
      planner = core_->exclusive([](P& p) { return std::as_const(p).stats(); });
    }
    for (const auto& [k, v] : planner) {
      out.emplace("planner." + k, v);
    }
    for (const auto& [k, v] : model()->stats()) {
      out.emplace("model." + k, v);
    }
    return out;
  }

  /// @brief Background errors and priority status. Thread-safe.
  [[nodiscard]] ThreadedHealth health() const {
    ThreadedHealth h{running_, core_->errors_.load(), core_->dropped_.load(), {}, {}};
    std::lock_guard lk(core_->error_mu_);
    h.last_error = core_->last_error_;
    h.priority_error = core_->priority_error_;
    return h;
  }

  /// @brief The latest published model snapshot. Thread-safe.
  [[nodiscard]] std::shared_ptr<const M> model() const {
    std::lock_guard lk(core_->snapshot_mu_);
    return core_->snapshot_;
  }

  /// @brief Returns f(const P&) run with the planner held exclusively (between plan steps).
  /// Thread-safe.
  template <class F>
  auto inspect_planner(F&& f) const {
    return core_->exclusive([&](P& p) { return std::forward<F>(f)(std::as_const(p)); });
  }

  /// @brief Waits until every appended experience is learned or dropped; false on timeout (a
  /// failed batch waits for the next experience to be retried). Thread-safe.
  bool wait_learned(std::chrono::nanoseconds timeout) const {
    std::unique_lock lk(core_->queue_mu_);
    return core_->queue_cv_.wait_for(lk, timeout, [&] {
      return core_->learned_.load() + core_->dropped_.load() == core_->appended_;
    });
  }

 private:
  // Everything the background threads touch; they co-own it (see the class doc on stop()).
  struct Core {
    Core(M model, P planner, ThreadedConfig config)
        : config_(std::move(config)),
          snapshot_(std::make_shared<const M>(std::move(model))),
          planner_(std::move(planner)) {
      planner_.set_model(snapshot_);
    }

    // Runs f(planner_) holding planner_mu_ exclusively; the gate keeps planning threads out.
    template <class F>
    auto exclusive(F&& f) {
      writers_waiting_.fetch_add(1, std::memory_order_acq_rel);
      std::unique_lock lk(planner_mu_);
      writers_waiting_.fetch_sub(1, std::memory_order_acq_rel);

      struct Reopen {  // unlock, then let planning threads past the gate (also on throw)
        Core& c;
        std::unique_lock<std::shared_mutex>& lock;

        ~Reopen() {
          lock.unlock();
          c.planner_cv_.notify_all();
        }
      } reopen{*this, lk};

      return f(planner_);
    }

    void report(std::string_view where, std::string_view what) {
      errors_.fetch_add(1, std::memory_order_acq_rel);
      std::string message = std::string(where) + ": " + std::string(what);
      {
        std::lock_guard lk(error_mu_);
        last_error_ = message;
        if (closed_ || !config_.on_error) {
          return;
        }
        ++callbacks_running_;
      }
      try {
        config_.on_error(message);
      } catch (...) {  // the callback's failure must not end the thread
      }
      {
        std::lock_guard lk(error_mu_);
        --callbacks_running_;
      }
      error_cv_.notify_all();
    }

    // Counting a run's threads (`alive` is guarded by queue_mu_).
    void enter(int& alive) {
      std::lock_guard lk(queue_mu_);
      ++alive;
    }

    void exit(int& alive) {
      {
        std::lock_guard lk(queue_mu_);
        --alive;
      }
      queue_cv_.notify_all();
    }

    void wake_model() {
      queue_signal_.fetch_add(1, std::memory_order_release);
      queue_signal_.notify_all();  // no system call unless the model thread sleeps
    }

    // The action thread's wake-up: no system call. A planning thread relays it between steps
    // (within one plan_step), or right after it wakes for the state published just after this.
    void signal_model() { queue_signal_.fetch_add(1, std::memory_order_release); }

    // Planning threads: pass a new signal on to the model thread.
    void relay(std::uint32_t& relayed) {
      const std::uint32_t now = queue_signal_.load(std::memory_order_acquire);
      if (now != relayed) {
        relayed = now;
        queue_signal_.notify_all();
      }
    }

    // Seqlock writer (the action thread only): never waits.
    void publish_state(const State& s) {
      const std::uint64_t seq = state_seq_.load(std::memory_order_relaxed);
      state_seq_.store(seq + 1, std::memory_order_relaxed);  // odd: being written
      for (int i = 0; i < config_.num_features; ++i) {
        state_x_[static_cast<std::size_t>(i)].store(s[i], std::memory_order_release);
      }
      state_seq_.store(seq + 2, std::memory_order_seq_cst);
      if (state_sleepers_.load(std::memory_order_seq_cst) > 0) {  // rare: see plan_loop
        { std::lock_guard lk(state_mu_); }
        state_cv_.notify_all();
      }
    }

    // Seqlock reader: the state and its version (0: none yet); retries only while the action
    // thread is inside the few stores of publish_state().
    std::uint64_t read_state(State& out) const {
      out.resize(config_.num_features);
      for (;;) {
        const std::uint64_t seq = state_seq_.load(std::memory_order_acquire);
        for (int i = 0; i < config_.num_features; ++i) {
          out[i] = state_x_[static_cast<std::size_t>(i)].load(std::memory_order_acquire);
        }
        if ((seq & 1U) == 0 && state_seq_.load(std::memory_order_relaxed) == seq) {
          return seq / 2;
        }
      }
    }

    void lower_priority() {
      if (!config_.lower_priority) {
        return;
      }
      PriorityResult r = lower_thread_priority(config_.background_nice, config_.background_policy);
      if (r) {
        threads_lowered_.fetch_add(1, std::memory_order_acq_rel);
        return;
      }
      priority_failures_.fetch_add(1, std::memory_order_acq_rel);
      std::lock_guard lk(error_mu_);
      priority_error_ = std::move(r.error);
    }

    // Learns `batch` into a copy of the snapshot and publishes it; throws, publishing nothing,
    // iff copying or updating the model throws. A planner error after publishing is reported.
    void learn(const std::vector<Experience>& batch) {
      std::shared_ptr<const M> current;
      {
        std::lock_guard lk(snapshot_mu_);
        current = snapshot_;
      }
      M next = *current;  // copy and update with no lock held
      next.update(std::span<const Experience>(batch));
      std::shared_ptr<const M> fresh = std::make_shared<const M>(std::move(next));
      current = fresh;
      {
        std::lock_guard lk(snapshot_mu_);
        snapshot_.swap(current);  // the old model is released below, outside the lock
      }
      versions_.fetch_add(1, std::memory_order_acq_rel);
      try {
        exclusive([&](P& p) {
          p.set_model(fresh);
          for (const Experience& e : batch) {
            p.observe(e);
          }
        });
      } catch (...) {
        report("planner set_model/observe", current_error());
      }
      learned_.fetch_add(batch.size(), std::memory_order_acq_rel);
    }

    void model_loop(std::stop_token st) {
      lower_priority();
      std::vector<Experience> batch;
      std::vector<Chunk> chunks;  // the update list, taken whole
      const std::stop_callback wake(st, [this] { wake_model(); });
      for (;;) {
        const std::uint32_t signal = queue_signal_.load(std::memory_order_acquire);
        {
          std::unique_lock lk(queue_mu_);
          if (st.stop_requested()) {
            return;
          }
          if (updating_ || pending_.empty()) {  // nothing to do, or a detached update runs
            lk.unlock();
            queue_signal_.wait(signal, std::memory_order_acquire);
            continue;
          }
          chunks.swap(pending_);
          batch.swap(carry_);
          updating_ = true;
        }
        // Flatten outside the lock: a failed batch first, then the list.
        for (const Chunk& c : chunks) {
          batch.insert(batch.end(), c.begin(), c.end());
        }
        std::string error;
        try {
          learn(batch);
        } catch (...) {
          error = current_error();
        }
        std::size_t dropped = 0;
        {
          std::lock_guard lk(queue_mu_);
          updating_ = false;
          for (Chunk& c : chunks) {  // recycle: the action thread reuses their memory
            if (spare_.size() < kSpareChunks) {
              c.clear();
              spare_.push_back(std::move(c));
            }
          }
          chunks.clear();
          if (error.empty()) {
            failures_ = 0;
          } else if (++failures_ >= config_.max_update_attempts) {
            dropped = batch.size();
            dropped_.fetch_add(dropped, std::memory_order_acq_rel);
            failures_ = 0;
          } else {
            carry_.swap(batch);  // retried by whichever model thread runs next
          }
          batch.clear();
        }
        wake_model();  // a successor model thread may wait for this one
        queue_cv_.notify_all();
        if (!error.empty()) {
          report("model update", error);
        }
        if (dropped != 0) {
          report("model update", "dropped a batch of " + std::to_string(dropped) +
                                     " experiences after " +
                                     std::to_string(config_.max_update_attempts) + " failures");
        }
      }
    }

    void plan_loop(std::stop_token st, std::uint64_t index) {
      lower_priority();
      Rng rng = make_rng(config_.seed, 1 + index);
      std::uint64_t after = 0;  // plan only from a state newer than this (set after an error)
      std::uint32_t relayed = 0;
      while (!st.stop_requested()) {
        relay(relayed);
        State from;
        std::uint64_t version = read_state(from);
        if (version <= after) {  // sleep (no spin) until the action thread publishes a state
          std::unique_lock lk(state_mu_);
          state_sleepers_.fetch_add(1, std::memory_order_seq_cst);
          state_cv_.wait(lk, st,
                         [&] { return state_seq_.load(std::memory_order_seq_cst) / 2 > after; });
          state_sleepers_.fetch_sub(1, std::memory_order_seq_cst);
          continue;
        }
        try {
          if (!plan_step(st, from, rng)) {
            return;
          }
          after = 0;
          plan_steps_.fetch_add(1, std::memory_order_acq_rel);
        } catch (...) {
          report("plan_step", current_error());
          after = version;
        }
      }
    }

    // One plan_step past the writer gate: planner_mu_ shared if P allows parallel steps.
    bool plan_step(const std::stop_token& st, const State& from, Rng& rng) {
      const auto step = [&](auto& lk) {
        if (!planner_cv_.wait(lk, st, [&] { return writers_waiting_.load() == 0; })) {
          return false;
        }
        planner_.plan_step(from, rng);
        return true;
      };
      if constexpr (kParallelPlanner<P>) {
        std::shared_lock lk(planner_mu_);
        return step(lk);
      } else {
        std::unique_lock lk(planner_mu_);
        return step(lk);
      }
    }

    // The message of the exception being handled (never empty).
    static std::string current_error() {
      try {
        throw;
      } catch (const std::exception& e) {
        return e.what()[0] != '\0' ? e.what() : "exception";
      } catch (...) {
        return "unknown exception";
      }
    }

    const ThreadedConfig config_;

    std::mutex queue_mu_;
    std::condition_variable_any queue_cv_;  // waits on queue_mu_ (wait_learned only)
    // The update list is kept in chunks, so appending never copies or faults in a big vector.
    using Chunk = std::vector<Experience>;
    static constexpr std::size_t kChunk = 256;      // experiences per chunk
    static constexpr std::size_t kSpareChunks = 8;  // empty chunks kept for reuse
    std::vector<Chunk> pending_;                    // guarded by queue_mu_; no empty chunk
    std::vector<Chunk> spare_;                      // guarded by queue_mu_; empty, reserved
    bool updating_ = false;          // guarded by queue_mu_: a batch is being learned
    std::vector<Experience> carry_;  // guarded by queue_mu_: a failed batch, retried first
    int failures_ = 0;               // guarded by queue_mu_: consecutive failures of carry_
    std::uint64_t appended_ = 0;     // guarded by queue_mu_
    std::atomic<std::uint32_t> queue_signal_{0};  // atomic: bumped to wake the model thread

    // The current state: a seqlock written by the action thread alone.
    std::atomic<std::uint64_t> state_seq_{0};  // atomic: odd while written; version = seq / 2
    std::array<std::atomic<double>, kMaxFeatures> state_x_{};  // atomic: the features
    std::mutex state_mu_;                                      // for state_cv_ only
    std::condition_variable_any state_cv_;  // waits on state_mu_: planners sleeping for a state
    std::atomic<int> state_sleepers_{0};    // atomic: planners inside that wait

    std::mutex snapshot_mu_;
    std::shared_ptr<const M> snapshot_;  // guarded by snapshot_mu_

    std::shared_mutex planner_mu_;
    std::condition_variable_any planner_cv_;  // waits on planner_mu_ (the writer gate)
    std::atomic<int> writers_waiting_{0};     // atomic: exclusive() callers waiting
    P planner_;  // guarded by planner_mu_, except concurrent queries (see the class doc)

    std::mutex error_mu_;
    std::condition_variable_any error_cv_;  // waits on error_mu_
    std::string last_error_;                // guarded by error_mu_
    std::string priority_error_;            // guarded by error_mu_
    bool closed_ = false;                   // guarded by error_mu_: the agent is being destroyed
    int callbacks_running_ = 0;             // guarded by error_mu_

    // atomics: counters readable from any thread
    std::atomic<std::uint64_t> learned_{0}, versions_{0}, plan_steps_{0}, acts_{0}, errors_{0},
        dropped_{0};
    std::atomic<int> threads_lowered_{0}, priority_failures_{0};
  };

  static ThreadedConfig check(ThreadedConfig c) {
    constexpr std::string_view kWhere = "ThreadedRTMBA";
    detail::check_range(c.num_features, 1, kMaxFeatures, "num_features", kWhere);
    detail::check_range(c.num_actions, 1, std::numeric_limits<int>::max(), "num_actions", kWhere);
    detail::check_range(c.planner_threads, 1, kMaxPlannerThreads, "planner_threads", kWhere);
    detail::check_range(c.background_nice, 0, kMaxNice, "background_nice", kWhere);
    detail::check_range(c.max_update_attempts, 1, std::numeric_limits<int>::max(),
                        "max_update_attempts", kWhere);
    return c;
  }

  [[nodiscard]] int features() const { return core_->config_.num_features; }

  [[nodiscard]] int actions() const { return core_->config_.num_actions; }

  const State& in_episode(std::string_view where) const {
    if (!prev_state_) {
      throw std::logic_error("ThreadedRTMBA::" + std::string(where) + " outside an episode");
    }
    return *prev_state_;
  }

  void push(Experience e) {
    {
      std::lock_guard lk(core_->queue_mu_);
      auto& list = core_->pending_;
      if (list.empty() || list.back().size() >= Core::kChunk) {
        if (core_->spare_.empty()) {
          list.emplace_back().reserve(Core::kChunk);
        } else {
          list.push_back(std::move(core_->spare_.back()));
          core_->spare_.pop_back();
        }
      }
      list.back().push_back(std::move(e));
      ++core_->appended_;
    }
    core_->signal_model();
  }

  Action act(const State& s) {
    core_->publish_state(s);
    Action a = 0;
    if constexpr (kConcurrentPlanner<P>) {
      a = std::as_const(core_->planner_).select_action(s, rng_);
    } else {
      a = core_->exclusive([&](P& p) { return std::as_const(p).select_action(s, rng_); });
    }
    detail::check_action(a, actions(), "ThreadedRTMBA: the planner's select_action");
    prev_state_ = s;
    prev_action_ = a;
    core_->acts_.fetch_add(1, std::memory_order_acq_rel);
    return a;
  }

  std::shared_ptr<Core> core_;        // co-owned by the background threads
  Rng rng_;                           // action thread only
  std::optional<State> prev_state_;   // action thread only; empty outside an episode
  Action prev_action_ = 0;            // action thread only
  bool started_ = false;              // action thread only
  std::atomic<bool> running_{false};  // atomic: written by the action thread, read by any
  std::shared_ptr<int> alive_;        // *alive_ guarded by core_->queue_mu_: this run's threads
  // Declared last: destroyed (joined) first.
  std::jthread model_thread_;
  std::vector<std::jthread> plan_threads_;
};

}  // namespace rtmba
