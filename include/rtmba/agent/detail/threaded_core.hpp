// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief ThreadedCore: the block of a ThreadedRTMBA that its background threads co-own, one
/// part per shared variable of the paper's Table I, and the threads' loops.

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <stop_token>
#include <string>
#include <utility>
#include <vector>

#include <rtmba/agent/detail/current_state.hpp>
#include <rtmba/agent/detail/error_sink.hpp>
#include <rtmba/agent/detail/input_check.hpp>
#include <rtmba/agent/detail/policy_gate.hpp>
#include <rtmba/agent/detail/update_list.hpp>
#include <rtmba/agent/threaded_config.hpp>
#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/snapshot_slot.hpp>
#include <rtmba/util/thread_priority.hpp>

namespace rtmba::detail {

// Whether a planner plans from where an action taken leads (ThreadedConfig::plan_ahead).
template <class P>
concept PlansAhead = requires(P& p, const State& s, Action a, Rng& rng) {
  p.plan_step_after(s, a, rng);
};

// The shared part of a ThreadedRTMBA checkpoint: what ThreadedCore::cut() takes under the
// locks, or what a loaded checkpoint holds.
template <class M, class P>
struct ThreadedCut {
  std::shared_ptr<const M> model;  // the snapshot the planner was given
  P planner;                       // a copy of the planner
  std::uint64_t versions = 0;      // the model versions that snapshot counts
  std::uint64_t learned = 0;       // experiences in that snapshot
  std::uint64_t dropped = 0;
  std::vector<Experience> queued;  // experiences not in it, in learning order
  std::uint64_t plan_steps = 0;
};

// Everything the background threads of a ThreadedRTMBA touch; they co-own it (a shared_ptr), so
// a thread that outlives the agent's stop() finishes safely on it.
//
// Lock order: policy, then update list, taken together only by cut(), which holds the policy
// exclusively while it reads the update list; no other thread ever holds two of these locks at
// once: every part's lock is private to it and no part calls another while holding its own. The
// other nesting is PolicyGate running a planner call under its lock, and that call takes no
// agent lock. Copying the model and calling update() happen outside every lock.
template <Model M, PlannerFor<M> P>
struct ThreadedCore {
  using Cut = ThreadedCut<M, P>;

  // A new agent's: `m` is the first snapshot, given to the planner.
  ThreadedCore(M m, P planner, ThreadedConfig c)
      : ThreadedCore(std::move(c), std::make_shared<const M>(std::move(m)), std::move(planner)) {
    policy.exclusive([&](P& p) {
      planned = model.load();
      p.set_model(planned);
    });
  }

  // A loaded checkpoint's state; no thread runs on it yet.
  ThreadedCore(Cut&& cut,
               std::uint64_t act_calls,
               std::uint64_t states_out,
               std::uint64_t rewards_out,
               ThreadedConfig c)
      : ThreadedCore(std::move(c), cut.model, std::move(cut.planner)) {
    plan_steps.store(cut.plan_steps, std::memory_order_relaxed);
    acts.store(act_calls, std::memory_order_relaxed);
    model.restore(cut.model, cut.versions);
    policy.exclusive([&](P& p) {
      planned = cut.model;
      planned_versions = cut.versions;
      given = cut.learned;
      p.adopt_model(cut.model);
    });
    updates.restore(std::move(cut.queued), cut.learned, cut.dropped);
    input.restore_counts(states_out, rewards_out);
  }

  // The consistent cut of a checkpoint: policy held exclusively, update list read under its
  // mutex inside (the lock order above).
  Cut cut() {
    return policy.exclusive([&](P& p) {
      UpdateList::Unlearned u = updates.unlearned(given);
      return Cut{planned,
                 p,
                 planned_versions,
                 given,
                 u.dropped,
                 std::move(u.items),
                 plan_steps.load(std::memory_order_acquire)};
    });
  }

  // Learns `batch` into a copy of the snapshot and publishes it; throws, publishing nothing,
  // iff copying or updating the model throws. A planner error after publishing is reported.
  void learn(std::span<const Experience> batch) {
    M next = *model.load();  // copy and update with no lock held
    next.update(batch);
    const std::shared_ptr<const M> fresh = std::make_shared<const M>(std::move(next));
    model.store(fresh);
    const std::uint64_t versions = model.changes();  // only this thread stores
    try {
      policy.exclusive([&](P& p) {
        planned = fresh;
        planned_versions = versions;
        given += batch.size();
        p.set_model(fresh);
        for (const Experience& e : batch) {
          p.observe(e);
        }
      });
    } catch (...) {
      errors.report("planner set_model/observe", ErrorSink::current_error());
    }
  }

  // The model thread: learns each batch the update list hands over, until stopped.
  void model_loop(const std::stop_token& st) {
    lower_priority();
    UpdateList::Batch batch;
    while (updates.take(st, batch)) {
      std::string error;
      try {
        learn(batch.items);
      } catch (...) {
        error = ErrorSink::current_error();
      }
      const std::size_t dropped = updates.finish(batch, error.empty());
      if (!error.empty()) {
        errors.report("model update", error);
      }
      if (dropped != 0) {
        errors.report("model update", "dropped a batch of " + std::to_string(dropped) +
                                          " experiences after " +
                                          std::to_string(updates.max_attempts()) + " failures");
      }
    }
  }

  // Planning thread `index`: plan_step from the latest current state, until stopped.
  void plan_loop(const std::stop_token& st, std::uint64_t index) {
    lower_priority();
    Rng rng = make_rng(config.seed, 1 + index);
    std::uint64_t after = 0;  // plan only from a state newer than this (set after an error)
    std::uint32_t relayed = 0;
    State from;
    Action taken = -1;
    while (!st.stop_requested()) {
      updates.relay(relayed);
      const std::uint64_t version = state.read(from, taken);
      if (version <= after) {  // sleep (no spin) until the action thread publishes a state
        state.wait_newer(after, st);
        continue;
      }
      try {
        if (!policy.step(st, [&](P& p) { plan_step(p, from, taken, rng); })) {
          return;
        }
        after = 0;
        plan_steps.fetch_add(1, std::memory_order_acq_rel);
      } catch (...) {
        errors.report("plan_step", ErrorSink::current_error());
        after = version;
      }
    }
  }

  // One plan step from `from`, or, with ThreadedConfig::plan_ahead (which ThreadedRTMBA accepts
  // only with a planner that has plan_step_after), from where `taken` leads.
  void plan_step(P& p, const State& from, Action taken, Rng& rng) const {
    if constexpr (PlansAhead<P>) {
      if (config.plan_ahead && taken >= 0) {
        p.plan_step_after(from, taken, rng);
        return;
      }
    }
    p.plan_step(from, rng);
  }

  void lower_priority() {
    if (config.lower_priority) {
      PriorityResult r = lower_thread_priority(config.background_nice, config.background_policy);
      errors.note_priority(r.lowered, std::move(r.error));
    }
  }

  const ThreadedConfig config;               // immutable
  InputCheck input;                          // its own atomics (counts), else immutable
  UpdateList updates;                        // Table I "update list": its own mutex and signal
  CurrentState state;                        // Table I "current state": its own seqlock
  SnapshotSlot<M> model;                     // Table I "model": its own mutex
  PolicyGate<P> policy;                      // Table I "policy": its own shared mutex and gate
  ErrorSink errors;                          // its own mutex and atomics
  std::atomic<std::uint64_t> plan_steps{0};  // atomic
  std::atomic<std::uint64_t> acts{0};        // atomic
  // What the planner was given, for checkpoints: set together with set_model().
  std::shared_ptr<const M> planned;    // guarded by policy's mutex (inside exclusive())
  std::uint64_t planned_versions = 0;  // guarded by policy's mutex (inside exclusive())
  std::uint64_t given = 0;             // guarded by policy's mutex: experiences in planned

 private:
  // The member list both constructors share.
  ThreadedCore(ThreadedConfig c, std::shared_ptr<const M> first, P planner)
      : config(std::move(c)),
        input(config.num_features,
              config.bounds,
              config.reward_range,
              config.strict_bounds,
              "ThreadedRTMBA"),
        updates(config.max_update_attempts),
        state(config.num_features),
        model(std::move(first)),
        policy(std::move(planner)),
        errors(config.on_error) {}
};

}  // namespace rtmba::detail
