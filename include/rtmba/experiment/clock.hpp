// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Clock policies of the experiment runner: when the world advances relative to the agent.

#include <chrono>
#include <concepts>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>

#include <rtmba/defaults.hpp>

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
  /// @throws std::invalid_argument unless 0 < hz <= 100000.
  explicit BasicFixedRate(double hz, Time time = Time{}) : hz_(hz), time_(std::move(time)) {
    if (!(hz > 0.0 && hz <= kMaxHz)) {
      throw std::invalid_argument("FixedRate: hz is " + std::to_string(hz) +
                                  ", expected a rate in (0, " + std::to_string(kMaxHz) + "]");
    }
    period_ = std::chrono::duration_cast<typename Clock::duration>(
        std::chrono::duration<double>(1.0 / hz));
  }

  /// @brief Restarts the schedule: the first tick is one period from now.
  void start_episode() { next_ = time_.now() + period_; }

  /// @brief Sleeps until the current tick's deadline, then schedules the next one.
  void tick() {
    const auto now = time_.now();
    if (now > next_) {
      ++overruns_;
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

 private:
  static constexpr double kMaxHz = kMaxClockHz;

  double hz_;
  Time time_;
  typename Clock::duration period_{};
  typename Clock::time_point next_{};
  std::uint64_t overruns_ = 0;
};

/// @brief The FixedRate clock policy on the steady clock (see BasicFixedRate).
using FixedRate = BasicFixedRate<>;

static_assert(ClockPolicy<FixedRate>, "FixedRate must satisfy ClockPolicy");
static_assert(CountsOverruns<FixedRate>, "FixedRate must report its overruns");

}  // namespace rtmba
