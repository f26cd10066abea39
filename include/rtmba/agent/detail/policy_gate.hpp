// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief PolicyGate: the "policy" of the paper's Table I - the planner, behind a shared mutex
/// and a writer gate so that exclusive users wait for at most one plan step.
///
/// Lock order: mu_ is the only lock; the function given to exclusive(), step() or query() runs
/// under it and must not call back into the gate.

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <shared_mutex>
#include <stop_token>
#include <utility>

#include <rtmba/concepts.hpp>

namespace rtmba::detail {

/// @brief Owns a planner `P` and serializes access to it.
///
/// Planning threads run one plan step at a time through step(): with mu_ held shared when `P`
/// declares kParallelPlanSteps (several steps at once), else exclusively. exclusive() (set_model,
/// observe, non-concurrent queries) holds mu_ exclusively; while such a writer waits, planning
/// threads stop at a gate before their next step, so a writer waits for the steps already
/// running and no more. query() reads the planner with no lock when `P` declares
/// kConcurrentQueries, else through exclusive().
///
/// @par Thread safety
/// Thread-safe: every member may run on any thread.
template <class P>
class PolicyGate {
 public:
  /// @brief Takes the planner.
  explicit PolicyGate(P planner) : planner_(std::move(planner)) {}

  /// @brief Returns f(P&) run with the planner held exclusively (between plan steps).
  template <class F>
  auto exclusive(F&& f) {
    writers_waiting_.fetch_add(1, std::memory_order_acq_rel);
    std::unique_lock lk(mu_);
    writers_waiting_.fetch_sub(1, std::memory_order_acq_rel);

    struct Reopen {  // unlock, then let planning threads past the gate (also on throw)
      PolicyGate& gate;
      std::unique_lock<std::shared_mutex>& lock;

      ~Reopen() {
        lock.unlock();
        gate.gate_cv_.notify_all();
      }
    } reopen{*this, lk};

    return std::forward<F>(f)(planner_);
  }

  /// @brief Runs f(P&) as one plan step past the writer gate (mu_ shared iff P declares
  /// kParallelPlanSteps); returns false, running nothing, if `st` was stopped at the gate.
  template <class F>
  bool step(const std::stop_token& st, F&& f) {
    const auto run = [&](auto& lk) {
      if (!gate_cv_.wait(lk, st, [&] { return writers_waiting_.load() == 0; })) {
        return false;
      }
      std::forward<F>(f)(planner_);
      return true;
    };
    if constexpr (kParallelPlanner<P>) {
      std::shared_lock lk(mu_);
      return run(lk);
    } else {
      std::unique_lock lk(mu_);
      return run(lk);
    }
  }

  /// @brief Returns f(const P&): with no lock if P declares kConcurrentQueries (its queries are
  /// safe beside plan_step), else through exclusive().
  template <class F>
  auto query(F&& f) {
    if constexpr (kConcurrentPlanner<P>) {
      return std::forward<F>(f)(std::as_const(planner_));
    } else {
      return exclusive([&](P& p) { return std::forward<F>(f)(std::as_const(p)); });
    }
  }

 private:
  std::shared_mutex mu_;
  std::condition_variable_any gate_cv_;  // waits on mu_: planning threads held at the gate
  std::atomic<int> writers_waiting_{0};  // atomic: exclusive() callers waiting for mu_
  P planner_;  // guarded by mu_, except P's concurrent queries (see the class doc)
};

}  // namespace rtmba::detail
