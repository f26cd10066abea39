// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief One episode under RealTime: the world ticks on schedule, the agent answers when it can
/// (docs/architecture.md#real-time).

#include <algorithm>
#include <chrono>
#include <optional>
#include <stop_token>
#include <type_traits>
#include <utility>

#include <rtmba/concepts.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/experiment/detail/agent_worker.hpp>
#include <rtmba/experiment/results.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/stats.hpp>

namespace rtmba::detail {

/// @brief The real-time runner's caller for an agent whose calls never block: each call is made
/// at once on the world's thread, with the interface of AgentWorker.
///
/// @par Thread safety
/// Single-thread (the world's).
template <Agent A, class Time>
class InlineCaller {
 public:
  using TimePoint = typename Time::Clock::time_point;
  using Request = RealTimeCall;
  using Answer = RealTimeAnswer<TimePoint>;

  InlineCaller(A& agent, Time& time) : agent_(agent), time_(time) {}

  void request(const Request& r) { answer_ = answer_call(agent_, r, time_); }

  std::optional<Answer> take(TimePoint deadline) {
    if (!answer_ || answer_->at > deadline) {
      return std::nullopt;
    }
    return std::exchange(answer_, std::nullopt);
  }

  [[nodiscard]] bool busy() const { return answer_.has_value(); }

 private:
  A& agent_;
  Time& time_;
  std::optional<Answer> answer_;
};

/// @brief Plays one episode under RealTime with `caller` (InlineCaller or AgentWorker) and
/// fills the deadline fields of `rec`; `apply(action, held)` applies one tick's action to the
/// world and returns its reward (it counts the step into `rec` and reports it).
///
/// Every period of `time` the world applies an action (`next_period()` gives each: the nominal
/// `period`, or with jitter one drawn around it; lateness is judged against `period`): the agent's
/// answer if it came at or before that tick, else the held action (a deadline miss; before the
/// episode's first answer, the idle action). An answer takes effect on the first tick after it
/// arrives; the agent is then asked again with the state of that tick and the sum of the rewards of
/// every tick since the state it last decided in, held ones included. When the episode ends on a
/// tick (terminal, the step cap, or `stop`), a call still in progress is waited for at tick
/// boundaries and its answer discarded; then the agent gets last_action(that sum) if terminal, else
/// (unless stopped: a stop makes no final call unless `final_call_on_stop`) a discarded
/// next_action(that sum, state), also through `caller` and waited for at tick boundaries.
template <Environment E, class Caller, class Time, class NextPeriod, class Apply>
void realtime_episode(E& env,
                      Caller& caller,
                      Time& time,
                      typename Time::Clock::duration period,
                      NextPeriod&& next_period,
                      int max_steps,
                      const std::stop_token& stop,
                      bool final_call_on_stop,
                      LatencyLog& latencies,
                      EpisodeRecord& rec,
                      Apply&& apply) {
  using TimePoint = typename Time::Clock::time_point;
  TimePoint tick = time.now() + next_period();  // when the world next applies an action
  TimePoint asked = time.now();                 // when the call in progress was made
  TimePoint deadline = tick;                    // the first tick after `asked`: the call's deadline
  const auto account = [&](const auto& answer) {
    latencies.add(answer.seconds);
    if (answer.at > deadline) {
      ++rec.late_answers;
      rec.max_lateness_seconds = std::max(
          rec.max_lateness_seconds, std::chrono::duration<double>(answer.at - deadline).count());
    }
  };
  Action actuator = idle_action(env);
  bool answered = false;  // an answer of this episode has taken effect
  double reward_since_asked = 0.0;
  using Kind = RealTimeCall::Kind;
  caller.request({Kind::kFirst, 0.0, env.sensation()});
  for (;;) {
    time.sleep_until(tick);
    if (time.now() - tick > period) {
      ++rec.clock_overruns;  // the world itself ran late: this machine cannot keep the rate
    }
    const auto answer = caller.take(tick);
    if (answer) {
      account(*answer);
      actuator = answer->action;
      answered = true;
    } else {
      // A tick before the call was even made (the world itself ran late) is held, but not the
      // agent's miss.
      rec.deadline_misses += asked < tick ? 1 : 0;
      ++rec.held_steps;
      actuator = answered ? held_action(env, actuator) : idle_action(env);
    }
    reward_since_asked += apply(actuator, !answer);
    tick += next_period();
    if (env.terminal() || rec.steps >= max_steps || stop.stop_requested()) {
      break;
    }
    if (answer) {
      asked = time.now();
      deadline = tick;
      if (deadline <= asked) {  // the world runs late: the call's deadline is a later tick
        deadline += period * ((asked - deadline) / period + 1);
      }
      caller.request({Kind::kNext, reward_since_asked, env.sensation()});
      reward_since_asked = 0.0;
    }
  }
  // Waits, tick by tick, for the call in progress (if any) and returns its answer. It looks only
  // after a tick has passed, so the next episode starts on the first tick after the answer
  // whatever the race between the two threads.
  const auto wait_for_answer = [&] {
    decltype(caller.take(tick)) answer;
    while (!answer && caller.busy()) {
      time.sleep_until(tick);
      tick += next_period();
      answer = caller.take(TimePoint::max());
    }
    return answer;
  };
  if (const auto late = wait_for_answer()) {
    account(*late);  // its answer has no tick left to take effect on
  }
  rec.terminal = env.terminal();
  // The episode's last call, made on the agent's thread like the others (the world keeps
  // ticking meanwhile, with nothing left to apply).
  if (rec.terminal) {
    caller.request({Kind::kLast, reward_since_asked, State{}});
  } else if (stop.stop_requested() && !final_call_on_stop) {
    return;  // a stop makes no final call: the run ends as soon as the call in progress has
  } else {
    caller.request({Kind::kNext, reward_since_asked, env.sensation()});
  }
  static_cast<void>(wait_for_answer());
}

}  // namespace rtmba::detail
