// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief The real-time runner's agent thread: it makes the agent's blocking calls beside the
/// world's tick loop, which never waits for them (docs/architecture.md#real-time).

#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>

namespace rtmba::detail {

/// @brief One call the real-time runner makes of an agent: first_action(state),
/// next_action(reward, state) or last_action(reward) (whose "action" is 0).
struct RealTimeCall {
  enum class Kind { kFirst, kNext, kLast };
  Kind kind = Kind::kNext;
  double reward = 0.0;
  State state;

  /// @brief Makes the call of `agent`.
  template <Agent A>
  Action make(A& agent) const {
    switch (kind) {
      case Kind::kFirst:
        return agent.first_action(state);
      case Kind::kNext:
        return agent.next_action(reward, state);
      case Kind::kLast:
        break;
    }
    agent.last_action(reward);
    return 0;
  }
};

/// @brief An agent's answer to a RealTimeCall: the action, when it came (on the runner's time
/// source) and how long the call took (seconds).
template <class TimePoint>
struct RealTimeAnswer {
  Action action = 0;
  TimePoint at{};
  double seconds = 0.0;
};

/// @brief Makes `call` of `agent`, timed, and stamps the answer with `time.now()`.
template <Agent A, class Time>
RealTimeAnswer<typename Time::Clock::time_point> answer_call(A& agent,
                                                             const RealTimeCall& call,
                                                             Time& time) {
  RealTimeAnswer<typename Time::Clock::time_point> a;
  const auto start = std::chrono::steady_clock::now();
  a.action = call.make(agent);
  a.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  a.at = time.now();
  return a;
}

/// @brief Calls `agent.first_action` / `agent.next_action` on a thread of its own, one call at a
/// time, and posts each answer with the time it was given.
///
/// Lock order: the worker's one mutex `mutex_`; the time source's hooks are called without it.
///
/// @par Thread safety
/// request(), take() and busy() are for one thread (the world's); the agent is used only by the
/// worker's thread between a request() and the take() of its answer, and only by the world's
/// thread otherwise (the handover goes through `mutex_`).
template <Agent A, class Time>
class AgentWorker {
 public:
  using TimePoint = typename Time::Clock::time_point;

  /// @brief What the world asks: first_action, next_action or last_action.
  using Request = RealTimeCall;
  using Answer = RealTimeAnswer<TimePoint>;

  /// @brief Starts the thread; it waits for the first request.
  AgentWorker(A& agent, Time& time) : agent_(agent), time_(time), thread_([this] { loop(); }) {}

  AgentWorker(const AgentWorker&) = delete;
  AgentWorker& operator=(const AgentWorker&) = delete;
  AgentWorker(AgentWorker&&) = delete;
  AgentWorker& operator=(AgentWorker&&) = delete;

  /// @brief Lets the call in progress (if any) finish, then joins the thread.
  ~AgentWorker() {
    {
      std::lock_guard lock(mutex_);
      quit_ = true;
    }
    wake_.notify_one();
    thread_.join();
  }

  /// @brief Hands the agent a call. Precondition: no call is in progress (!busy()).
  void request(Request r) {
    if constexpr (requires { time_.agent_called(); }) {
      time_.agent_called();
    }
    {
      std::lock_guard lock(mutex_);
      request_ = std::move(r);
      busy_ = true;
    }
    wake_.notify_one();
  }

  /// @brief The answer, if the agent has given it at or before `deadline`; rethrows (on this
  /// thread) what the agent's call threw.
  std::optional<Answer> take(TimePoint deadline) {
    std::lock_guard lock(mutex_);
    if (error_) {
      busy_ = false;
      std::rethrow_exception(std::exchange(error_, nullptr));
    }
    if (!answer_ || answer_->at > deadline) {
      return std::nullopt;
    }
    busy_ = false;
    return std::exchange(answer_, std::nullopt);
  }

  /// @brief True from request() until its answer (or error) has been taken.
  [[nodiscard]] bool busy() const {
    std::lock_guard lock(mutex_);
    return busy_;
  }

 private:
  void loop() {
    std::unique_lock lock(mutex_);
    for (;;) {
      wake_.wait(lock, [this] { return quit_ || request_.has_value(); });
      if (quit_) {
        return;
      }
      Request r = std::move(*request_);
      request_.reset();
      lock.unlock();
      Answer a;
      std::exception_ptr error;
      try {
        a = answer_call(agent_, r, time_);
      } catch (...) {
        error = std::current_exception();
      }
      lock.lock();
      if (error) {
        error_ = error;
      } else {
        answer_ = a;
      }
      lock.unlock();
      if constexpr (requires { time_.agent_answered(); }) {
        time_.agent_answered();
      }
      lock.lock();
    }
  }

  A& agent_;    // used by the worker's thread during a call, see the class comment
  Time& time_;  // thread-safe by RealTime's requirement
  mutable std::mutex mutex_;
  std::condition_variable wake_;    // request_ or quit_ changed; guarded by mutex_
  std::optional<Request> request_;  // guarded by mutex_
  std::optional<Answer> answer_;    // guarded by mutex_
  std::exception_ptr error_;        // guarded by mutex_
  bool busy_ = false;               // guarded by mutex_
  bool quit_ = false;               // guarded by mutex_
  std::thread thread_;              // started last: every member above exists when it runs
};

}  // namespace rtmba::detail
