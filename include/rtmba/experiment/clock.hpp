// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Clock policies of the experiment runner: when the world advances relative to the agent.

#include <algorithm>
#include <chrono>
#include <concepts>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>

#include <rtmba/concepts.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>

namespace rtmba {

/// @brief What the runner asks of a clock policy.
///
/// `start_episode()` is called once before an episode's first action; `tick()` once per agent
/// decision, after the agent has returned its action and before the environment applies it. A
/// paced policy (`FixedRate{hz}`, docs/architecture.md#clock-policies) sleeps in `tick()` until the
/// next tick of its period, which gives a threaded agent's background threads 1/hz seconds per
/// action.
template <class C>
concept ClockPolicy = requires(C& c) {
  { c.start_episode() } -> std::same_as<void>;
  { c.tick() } -> std::same_as<void>;
};

/// @brief The world waits for the agent: every step starts as soon as the agent has answered.
///
/// The paper's simulated Mountain Car runs of the sequential methods work this way (Hester,
/// Quinlan & Stone, ICRA 2012, section IV-A), as does the reference runner (it has no clock at
/// all: docs/reference.md#experiment-runner).
///
/// @par Thread safety
/// Thread-compatible (no state).
///
/// @code
/// auto records = run_episodes(env, agent, cfg, observer, Lockstep{});
/// @endcode
struct Lockstep {
  /// @brief Does nothing.
  void start_episode() {}

  /// @brief Does nothing: the next step starts at once.
  void tick() {}
};

static_assert(ClockPolicy<Lockstep>, "Lockstep must satisfy ClockPolicy");

/// @brief Optional clock hook: the number of ticks so far that found the agent past its
/// deadline. The runner records the difference over each episode in
/// EpisodeRecord::clock_overruns (0 for a clock without the hook).
template <class C>
concept CountsOverruns = requires(const C& c) {
  { c.overruns() } -> std::convertible_to<std::uint64_t>;
};

/// @brief Optional clock hook: how late (seconds past its deadline) the latest answer of the
/// episode in progress came; reset by start_episode(). The runner records it in
/// EpisodeRecord::max_lateness_seconds (0 for a clock without the hook).
template <class C>
concept MeasuresLateness = requires(const C& c) {
  { c.max_lateness() } -> std::convertible_to<double>;
};

/// @brief Optional clock hook: the largest jitter of the control period drawn in the episode in
/// progress (BasicRealTime::max_period_jitter), or nothing when the clock has no jitter. The
/// runner records it in EpisodeRecord::max_period_jitter.
template <class C>
concept JittersPeriod = requires(const C& c) {
  { c.max_period_jitter() } -> std::convertible_to<std::optional<double>>;
};

/// @brief The time source of FixedRate: std::chrono::steady_clock, sleeping with
/// std::this_thread::sleep_until.
///
/// A time source has a `Clock` type, `now()` and `sleep_until(Clock::time_point)`; a test can
/// substitute one whose time only moves when told to, so missed deadlines are deterministic.
///
/// @par Thread safety
/// Thread-safe (no state).
struct SteadyTime {
  using Clock = std::chrono::steady_clock;

  /// @brief The current time.
  [[nodiscard]] static Clock::time_point now() { return Clock::now(); }

  /// @brief Sleeps (no spinning) until `t`.
  static void sleep_until(Clock::time_point t) { std::this_thread::sleep_until(t); }
};

/// @brief The agent gets 1/hz seconds of wall time per step: the world waits for the agent, but
/// never advances faster than `hz`.
///
/// `tick()` sleeps (no spinning) until the next multiple of the period since the episode started,
/// so a threaded agent that answers at once leaves its background threads a whole period per
/// action, as in the paper's RTMBA runs at 10, 25 and 100 Hz (section IV-A). A step that overruns
/// its period is not made up for: the schedule restarts from the late tick (counted in
/// `overruns()`), so a slow agent is never followed by a burst of unpaced steps.
///
/// @tparam Time the time source (SteadyTime; tests substitute a controllable one).
///
/// @par Thread safety
/// Single-thread.
///
/// @code
/// FixedRate clock(25.0);
/// auto records = run_episodes(env, agent, cfg, observer, clock);
/// std::uint64_t late = clock.overruns();  // also per episode: records[i].clock_overruns
/// @endcode
template <class Time = SteadyTime>
class BasicFixedRate {
 public:
  using Clock = typename Time::Clock;

  /// @brief A clock ticking at `hz` steps per second, reading and sleeping through `time`.
  /// @throws std::invalid_argument unless hz is within limits::kClockHz ([0.01, 100000]: a tick
  /// at most 100 s apart).
  explicit BasicFixedRate(double hz, Time time = Time{}) : hz_(hz), time_(std::move(time)) {
    detail::check_limit(hz, limits::kClockHz, "hz", "FixedRate");
    period_ = std::chrono::duration_cast<typename Clock::duration>(
        std::chrono::duration<double>(1.0 / hz));
  }

  /// @brief Restarts the schedule: the first tick is one period from now.
  void start_episode() {
    next_ = time_.now() + period_;
    max_lateness_ = {};
  }

  /// @brief Sleeps until the current tick's deadline, then schedules the next one.
  void tick() {
    const auto now = time_.now();
    if (now > next_) {
      ++overruns_;
      max_lateness_ = std::max(max_lateness_, now - next_);
      next_ = now + period_;
      return;
    }
    time_.sleep_until(next_);
    next_ += period_;
  }

  /// @brief The rate in steps per second.
  [[nodiscard]] double hz() const { return hz_; }

  /// @brief The number of ticks that found the agent later than its deadline, over every episode
  /// this clock has run.
  [[nodiscard]] std::uint64_t overruns() const { return overruns_; }

  /// @brief How far past its deadline the latest answer of the current episode came, in seconds
  /// (0 if every answer was on time).
  [[nodiscard]] double max_lateness() const {
    return std::chrono::duration<double>(max_lateness_).count();
  }

 private:
  double hz_;
  Time time_;
  typename Clock::duration period_{};
  typename Clock::time_point next_{};
  typename Clock::duration max_lateness_{};
  std::uint64_t overruns_ = 0;
};

/// @brief The FixedRate clock policy on the steady clock (see BasicFixedRate).
using FixedRate = BasicFixedRate<>;

static_assert(ClockPolicy<FixedRate>, "FixedRate must satisfy ClockPolicy");
static_assert(CountsOverruns<FixedRate>, "FixedRate must report its overruns");
static_assert(MeasuresLateness<FixedRate>, "FixedRate must report its lateness");

/// @brief The world does not wait: it advances every 1/hz seconds of (simulated) time whether or
/// not the agent has answered, as a robot's does (Hester, Quinlan & Stone, ICRA 2012, section
/// IV-B: the car keeps moving while a sequential agent thinks).
///
/// This clock is a description that run_episodes() recognises (IsRealTime) and runs with its own
/// loop, documented in docs/architecture.md#real-time: the world ticks on the caller's thread
/// every period; an agent whose calls may block is called on a thread of its own beside it, and
/// each tick on which it has not answered applies the held action (a deadline miss). An agent
/// that declares its calls never block (`static constexpr bool kAnswersAtOnce = true`, as
/// ThreadedRTMBA does) is called on the world's thread right after each tick.
///
/// `speedup` k runs the simulated world k times faster than wall time: the wall period is
/// 1/(hz k) seconds (a 20 Hz car at speedup 5 ticks every 10 ms). The agent's own computation is
/// not scaled, so it has k times less simulated time per decision.
///
/// @tparam Time the time source (SteadyTime). It must be thread-safe (the agent's thread reads
/// it). It may define `agent_called()` and `agent_answered()`, which the runner calls when it
/// hands the agent a call and once the answer is posted; a simulated time source uses them to
/// advance its time only when the agent has answered or waits on the time source itself.
///
/// @par Thread safety
/// The clock itself is used by the world's thread only (its period jitter, set_period_jitter(),
/// is drawn there); see Time for the time source.
///
/// @code
/// auto records = run_episodes(car, agent, cfg, NoObserver{}, RealTime(20.0));
/// std::uint64_t missed = records[0].deadline_misses;  // ticks the agent had not answered
/// @endcode
template <class Time = SteadyTime>
class BasicRealTime {
 public:
  using Clock = typename Time::Clock;

  /// @brief A world ticking `hz` times per simulated second, `speedup` times faster than wall
  /// time.
  /// @throws std::invalid_argument unless speedup is within limits::kSpeedup ([0.01, 1000]) and
  /// hz * speedup within limits::kClockHz ([0.01, 100000]).
  explicit BasicRealTime(double hz, double speedup = 1.0, Time time = Time{})
      : hz_(hz), speedup_(speedup), time_(std::move(time)) {
    detail::check_limit(speedup, limits::kSpeedup, "speedup", "RealTime");
    if (!limits::kClockHz.contains(hz * speedup)) {
      throw std::invalid_argument("RealTime: hz is " + format_number(hz) + " at speedup " +
                                  format_number(speedup) + ": " +
                                  limit_message("hz * speedup", hz * speedup, limits::kClockHz));
    }
    period_ = std::chrono::duration_cast<typename Clock::duration>(
        std::chrono::duration<double>(1.0 / (hz * speedup)));
  }

  /// @brief Part of ClockPolicy (the runner's real-time loop keeps its own schedule); restarts
  /// max_period_jitter().
  void start_episode() { max_jitter_ = 0.0; }

  /// @brief Part of ClockPolicy; the runner's real-time loop keeps its own schedule.
  void tick() {}

  /// @brief The world's rate in ticks per simulated second.
  [[nodiscard]] double hz() const { return hz_; }

  /// @brief How many times faster than wall time the world runs.
  [[nodiscard]] double speedup() const { return speedup_; }

  /// @brief The wall time between two ticks: 1/(hz speedup) seconds.
  [[nodiscard]] typename Clock::duration period() const { return period_; }

  /// @brief The time source (shared by the world's thread and the agent's).
  [[nodiscard]] Time& time() { return time_; }

  /// @brief Jitter of the control period, a fault of a real robot's clock (docs/faults.md): from
  /// now on each period is drawn uniformly in [1 - fraction, 1 + fraction) times period(), from
  /// a generator seeded with `seed`. 0 (the default) turns it off: every period is period() and
  /// nothing is drawn.
  /// @throws std::invalid_argument unless fraction is within limits::kPeriodJitter ([0, 1)).
  void set_period_jitter(double fraction, std::uint64_t seed) {
    detail::check_limit(fraction, limits::kPeriodJitter, "period_jitter", "RealTime");
    jitter_ = fraction;
    jitter_rng_.seed(seed);
    max_jitter_ = 0.0;
  }

  /// @brief The jitter fraction (0: off).
  [[nodiscard]] double period_jitter() const { return jitter_; }

  /// @brief Runs the world's thread under SCHED_FIFO at `priority` (1 to 99) for each
  /// run_episodes() with this clock, as a robot's control loop runs, and restores its policy
  /// after; 0 (the default) leaves the thread's policy alone (docs/latency.md#real-time-priority).
  /// The agent's background threads are started before the first tick and never inherit it
  /// (drop_realtime_policy()); an agent whose calls may block is called on a thread of its own,
  /// which keeps its ordinary policy.
  /// @throws std::invalid_argument unless priority is within limits::kRealtimePriority ([0,
  /// 99]). Whether the OS allows it is checked by run_episodes(), which throws
  /// std::runtime_error before the first episode if not (RealtimePriority).
  void set_thread_priority(int priority) {
    detail::check_limit(priority, limits::kRealtimePriority, "thread_priority", "RealTime");
    thread_priority_ = priority;
  }

  /// @brief The world thread's SCHED_FIFO priority (0: the thread's policy is left alone).
  [[nodiscard]] int thread_priority() const { return thread_priority_; }

  /// @brief The wall time to the next tick: period(), or with jitter a period drawn around it.
  /// Called by the runner's real-time loop on the world's thread only.
  [[nodiscard]] typename Clock::duration next_period() {
    if (jitter_ == 0.0) {
      return period_;
    }
    const double f = jitter_ * (2.0 * uniform01(jitter_rng_) - 1.0);
    const auto p = std::chrono::duration_cast<typename Clock::duration>(
        std::chrono::duration<double>(period_) * (1.0 + f));
    const double deviation = std::chrono::duration<double>(p - period_).count() /
                             std::chrono::duration<double>(period_).count();
    max_jitter_ = std::max(max_jitter_, deviation < 0.0 ? -deviation : deviation);
    return p;
  }

  /// @brief With jitter, the largest |period / period() - 1| drawn since the episode started;
  /// without, nothing.
  [[nodiscard]] std::optional<double> max_period_jitter() const {
    return jitter_ == 0.0 ? std::nullopt : std::optional<double>(max_jitter_);
  }

  /// @brief Slowest world: 100 times slower than wall time.
  static constexpr double kMinSpeedup = limits::kSpeedup.lo;
  /// @brief Fastest world.
  static constexpr double kMaxSpeedup = limits::kSpeedup.hi;

 private:
  double hz_;
  double speedup_;
  Time time_;
  typename Clock::duration period_{};
  // The jitter, its generator and the episode's largest deviation: used by the world's thread
  // only (next_period(), start_episode()), so no lock.
  double jitter_ = 0.0;
  Rng jitter_rng_;
  double max_jitter_ = 0.0;
  int thread_priority_ = 0;  // read by the world's thread only (run_episodes())
};

/// @brief The RealTime clock policy on the steady clock (see BasicRealTime).
using RealTime = BasicRealTime<>;

/// @brief True for the real-time clocks (BasicRealTime over any time source).
template <class C>
inline constexpr bool is_real_time_v = false;

template <class Time>
inline constexpr bool is_real_time_v<BasicRealTime<Time>> = true;

static_assert(ClockPolicy<RealTime>, "RealTime must satisfy ClockPolicy");

/// @brief True if `A` declares that its calls never block (`static constexpr bool
/// kAnswersAtOnce = true`): the real-time runner then calls it on the world's thread.
template <class A>
inline constexpr bool answers_at_once_v = requires {
  requires std::remove_cvref_t<A>::kAnswersAtOnce;
};

/// @brief The action the actuators apply on a tick the agent has not answered, after `last` was
/// applied: `env.held_action(last)` if the environment defines it (the car: leave the pedals
/// where they are), else `last` again (Mountain Car: the motor keeps pushing).
template <Environment E>
[[nodiscard]] Action held_action(const E& env, Action last) {
  if constexpr (requires {
                  { env.held_action(last) } -> std::convertible_to<Action>;
                }) {
    return env.held_action(last);
  } else {
    return last;
  }
}

/// @brief The action the actuators apply before the agent's first answer of an episode:
/// `env.idle_action()` if the environment defines it, else action 0.
template <Environment E>
[[nodiscard]] Action idle_action(const E& env) {
  if constexpr (requires {
                  { env.idle_action() } -> std::convertible_to<Action>;
                }) {
    return env.idle_action();
  } else {
    return 0;
  }
}

}  // namespace rtmba
