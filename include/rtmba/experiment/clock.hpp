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

#include <rtmba/defaults.hpp>

namespace rtmba {

/// @brief What the runner asks of a clock policy.
///
/// `start_episode()` is called once before an episode's first action; `tick()` once per agent
/// decision, after the agent has returned its action and before the environment applies it. A
/// paced policy (DESIGN.md's `FixedRate{hz}`) sleeps in `tick()` until the next tick of its
/// period, which gives a threaded agent's background threads 1/hz seconds per action.
template <class C>
concept ClockPolicy = requires(C& c) {
  { c.start_episode() } -> std::same_as<void>;
  { c.tick() } -> std::same_as<void>;
};

/// @brief The world waits for the agent: every step starts as soon as the agent has answered.
///
/// The paper's simulated Mountain Car runs of the sequential methods work this way (Hester,
/// Quinlan & Stone, ICRA 2012, section V), as does the reference runner (SPEC B.5: it has no
/// clock at all).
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

/// @brief The agent gets 1/hz seconds of wall time per step: the world waits for the agent, but
/// never advances faster than `hz`.
///
/// `tick()` sleeps (no spinning) until the next multiple of the period since the episode started,
/// so a threaded agent that answers at once leaves its background threads a whole period per
/// action, as in the paper's RTMBA runs at 10, 25 and 100 Hz (section V-A). A step that overruns
/// its period is not made up for: the schedule restarts from the late tick (counted in
/// `overruns()`), so a slow agent is never followed by a burst of unpaced steps.
///
/// @par Thread safety
/// Single-thread.
///
/// @code
/// auto records = run_episodes(env, agent, cfg, observer, FixedRate{25.0});
/// @endcode
class FixedRate {
 public:
  using Clock = std::chrono::steady_clock;

  /// @brief A clock ticking at `hz` steps per second.
  /// @throws std::invalid_argument unless 0 < hz <= 100000.
  explicit FixedRate(double hz) : hz_(hz) {
    if (!(hz > 0.0 && hz <= kMaxHz)) {
      throw std::invalid_argument("FixedRate: hz is " + std::to_string(hz) +
                                  ", expected a rate in (0, " + std::to_string(kMaxHz) + "]");
    }
    period_ = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / hz));
  }

  /// @brief Restarts the schedule: the first tick is one period from now.
  void start_episode() { next_ = Clock::now() + period_; }

  /// @brief Sleeps until the current tick's deadline, then schedules the next one.
  void tick() {
    const auto now = Clock::now();
    if (now > next_) {
      ++overruns_;
      next_ = now + period_;
      return;
    }
    std::this_thread::sleep_until(next_);
    next_ += period_;
  }

  /// @brief The rate in steps per second.
  [[nodiscard]] double hz() const { return hz_; }

  /// @brief The number of ticks that found the agent later than its deadline.
  [[nodiscard]] std::uint64_t overruns() const { return overruns_; }

 private:
  static constexpr double kMaxHz = kMaxClockHz;

  double hz_;
  Clock::duration period_{};
  Clock::time_point next_{};
  std::uint64_t overruns_ = 0;
};

static_assert(ClockPolicy<FixedRate>, "FixedRate must satisfy ClockPolicy");

}  // namespace rtmba
