// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief The experiment runner: an Agent against an Environment for N episodes, under a clock
/// policy, with optional observer hooks.

#include <chrono>
#include <cstdint>
#include <limits>
#include <optional>
#include <stdexcept>
#include <stop_token>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/experiment/detail/agent_worker.hpp>
#include <rtmba/experiment/detail/realtime_episode.hpp>
#include <rtmba/experiment/results.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/stats.hpp>
#include <rtmba/util/thread_priority.hpp>

namespace rtmba {

/// @brief Parameters of one trial of run_episodes().
struct RunnerConfig {
  int episodes = 1;                ///< episodes to run, at least 0
  int trial = 0;                   ///< the trial index written into the records
  std::optional<int> max_steps{};  ///< step cap per episode; unset = the environment's max_steps()
  bool seed_agent = true;          ///< give the agent env.seed_experiences() before episode 0
  /// Requesting a stop ends the episode in progress after its current step and starts no other.
  std::stop_token stop{};
  /// A stop ends the episode as a step cap does, with the final discarded next_action (so the
  /// agent learns the last transition, not terminal): for a caller that ends episodes by
  /// truncation through `stop`, as the Python module does for Gymnasium's `truncated`.
  bool final_call_on_stop = false;
};

/// @brief A step cap for a task that runs until stopped (RunnerConfig::max_steps): 2^31 - 1
/// steps, 248 days at 100 Hz.
inline constexpr int kNoStepCap = std::numeric_limits<int>::max();

/// @brief An observer with no hooks (the runner's default).
struct NoObserver {};

/// @brief Optional environment hook: the readings its sensors have lost so far (Faulty), or
/// nothing for an environment without the fault. The runner records each episode's share in
/// EpisodeRecord::dropped_readings.
template <class E>
concept CountsDroppedReadings = requires(const E& e) {
  { e.dropped_readings() } -> std::convertible_to<std::optional<std::uint64_t>>;
};

/// @brief Optional observer hook: called before an episode's first action.
template <class O>
concept ObservesEpisodeStart = requires(O& o, int trial, int episode) {
  o.on_episode_start(trial, episode);
};

/// @brief Optional observer hook: called after every environment step, before the agent sees its
/// reward.
template <class O>
concept ObservesSteps = requires(O& o, const StepRecord& r) {
  o.on_step(r);
};

/// @brief Optional observer hook: called once an episode has ended (after the agent's final call).
template <class O>
concept ObservesEpisodeEnd = requires(O& o, const EpisodeRecord& r) {
  o.on_episode_end(r);
};

namespace detail {
// The world thread's real-time policy for a run under `clock` (BasicRealTime::thread_priority),
// or nothing when it asks for none. Throws std::runtime_error if the OS refuses it.
template <class Clock>
[[nodiscard]] std::optional<RealtimePriority> world_priority(const Clock& clock) {
  if (clock.thread_priority() == 0) {
    return std::nullopt;
  }
  return std::optional<RealtimePriority>(std::in_place, clock.thread_priority());
}
}  // namespace detail

/// @brief Runs `agent` in `env` for `cfg.episodes` episodes and returns one record per episode.
///
/// The loop is the reference runner's (docs/reference.md#experiment-runner): the agent first learns
/// the environment's seed experiences (if `cfg.seed_agent`); then per episode a = first_action(s0),
/// r = apply(a), steps = 1, and while the episode is not terminal and steps < max_steps, a =
/// next_action(r, s), r = apply(a), steps++. A terminal episode ends with last_action(r); one
/// stopped at the cap with a final next_action(r, s) whose action is discarded (so the agent still
/// learns the last transition). Then env.reset(). The environment must be at the start of an
/// episode when called (freshly constructed, or reset; seed_experiences() leaves it reset).
///
/// The clock policy's `tick()` runs between each decision and its apply() (Lockstep: nothing;
/// FixedRate: sleep to the next tick). Under RealTime the world does not wait: it applies an
/// action every tick, the held one while the agent is still computing, and the agent is asked
/// again once its answer has taken effect (detail::realtime_episode and
/// docs/architecture.md#real-time give the exact rewards and states a late agent receives); the
/// records then count the deadline misses. An agent with a `start()` (ThreadedRTMBA) has its
/// background threads started before the first tick, and a clock with a thread priority
/// (BasicRealTime::set_thread_priority) runs the world's thread under SCHED_FIFO for the run
/// (RealtimePriority; std::runtime_error before the first episode if the OS refuses). Observer
/// hooks are optional and found with `requires`: `on_episode_start(trial, episode)`, `on_step(const
/// StepRecord&)` (per step: state, action, reward, next state, terminal, held) and
/// `on_episode_end(const EpisodeRecord&)`; a missing hook costs nothing (no StepRecord is even
/// built). Exceptions from the agent (under RealTime also from its thread), the environment or the
/// observer propagate.
///
/// The observer and the clock are taken by forwarding reference: pass a temporary
/// (`NoObserver{}`, `FixedRate(25.0)`) or an lvalue, which the runner uses in place, so its state
/// is readable afterwards (e.g. `FixedRate::overruns()`). A clock with an `overruns()` count
/// (CountsOverruns) has each episode's share recorded in EpisodeRecord::clock_overruns.
///
/// `cfg.stop` ends the run early: the episode in progress ends after its current step (recorded
/// with `stopped`) and no further episode starts; requested before the run, it plays no episode
/// and starts nothing (no background thread, no priority). Unlike a step cap, a stop makes no final
/// next_action call (a sequential agent would plan once more before the run could end), so the
/// agent does not learn the stopped episode's last transition; a terminal one still gets its
/// last_action. A continuing task (one that
/// never terminates) runs until stopped with `cfg.max_steps = kNoStepCap`; each episode's
/// latencies are kept in bounded memory (LatencyLog).
///
/// @throws std::invalid_argument if cfg.episodes < 0 or the step cap < 1.
///
/// @par Thread safety
/// Runs on the caller's thread (and, under RealTime with an agent whose calls may block, on one
/// thread of its own for the agent's calls, joined before it returns); env, agent and observer
/// must not be used elsewhere meanwhile.
///
/// @code
/// SequentialAgent<ExperienceMemory, Dyna> agent(...);
/// std::vector<EpisodeRecord> records = run_episodes(env, agent, RunnerConfig{.episodes = 200});
/// FixedRate clock(25.0);
/// records = run_episodes(env, agent, RunnerConfig{.episodes = 10}, NoObserver{}, clock);
/// @endcode
template <Environment E, Agent A, class Observer, class C = Lockstep>

  requires ClockPolicy<std::remove_reference_t<C>> std::vector<EpisodeRecord> run_episodes(
      E& env, A& agent, const RunnerConfig& cfg, Observer&& observer, C&& clock = C{}) {
    using O = std::remove_reference_t<Observer>;
    using Clock = std::remove_reference_t<C>;
    const int max_steps = cfg.max_steps.value_or(env.max_steps());
    detail::check_limit(cfg.episodes, limits::kEpisodes, "episodes", "run_episodes");
    detail::check_limit(max_steps, limits::kEpisodeSteps, "max_steps", "run_episodes");
    using WallClock = std::chrono::steady_clock;
    std::vector<EpisodeRecord> records;
    records.reserve(static_cast<std::size_t>(cfg.episodes));
    LatencyLog latencies;
    if (cfg.seed_agent) {
      const std::vector<Experience> seeds = env.seed_experiences();
      agent.seed(seeds);
    }

    // Plays every episode; `play(rec, apply)` runs one episode's steps under the clock.
    const auto run_all = [&](auto&& play) {
      for (int episode = 0; episode < cfg.episodes && !cfg.stop.stop_requested(); ++episode) {
        if constexpr (ObservesEpisodeStart<O>) {
          observer.on_episode_start(cfg.trial, episode);
        }
        std::uint64_t overruns_before = 0;
        if constexpr (CountsOverruns<Clock>) {
          overruns_before = static_cast<std::uint64_t>(clock.overruns());
        }
        clock.start_episode();
        std::optional<std::uint64_t> dropped_before;
        if constexpr (CountsDroppedReadings<E>) {
          dropped_before = env.dropped_readings();
        }
        const auto t0 = WallClock::now();
        EpisodeRecord rec;
        rec.trial = cfg.trial;
        rec.episode = episode;
        latencies.clear();

        // One step: apply `a` in the current state, report it, and accumulate the return.
        const auto apply = [&](Action a, bool held) {
          if constexpr (ObservesSteps<O>) {
            StepRecord s;
            s.trial = cfg.trial;
            s.episode = episode;
            s.step = rec.steps;
            s.state = env.sensation();
            s.action = a;
            s.reward = env.apply(a);
            s.next_state = env.sensation();
            s.terminal = env.terminal();
            s.held = held;
            ++rec.steps;
            rec.episode_return += s.reward;
            observer.on_step(s);
            return s.reward;
          } else {
            static_cast<void>(held);
            const double r = env.apply(a);
            ++rec.steps;
            rec.episode_return += r;
            return r;
          }
        };
        play(rec, apply);
        rec.stopped = cfg.stop.stop_requested() && !rec.terminal && rec.steps < max_steps;
        rec.wall_seconds = std::chrono::duration<double>(WallClock::now() - t0).count();
        rec.act_latency = latencies.summarize();
        rec.agent_stats = agent.stats();
        if constexpr (CountsOverruns<Clock>) {
          rec.clock_overruns = static_cast<std::uint64_t>(clock.overruns()) - overruns_before;
        }
        if constexpr (MeasuresLateness<Clock>) {
          rec.max_lateness_seconds = static_cast<double>(clock.max_lateness());
        }
        if constexpr (JittersPeriod<Clock>) {
          rec.max_period_jitter = clock.max_period_jitter();
        }
        if constexpr (CountsDroppedReadings<E>) {
          const std::optional<std::uint64_t> dropped = env.dropped_readings();
          if (dropped && dropped_before) {
            rec.dropped_readings = *dropped - *dropped_before;
          }
        }
        env.reset();
        if constexpr (ObservesEpisodeEnd<O>) {
          observer.on_episode_end(rec);
        }
        records.push_back(std::move(rec));
      }
    };

    if constexpr (is_real_time_v<Clock>) {
      // Stopped before the first episode: no episode would run, so no thread starts and no
      // priority is raised.
      if (cfg.stop.stop_requested()) {
        return records;
      }
      using Time = std::remove_reference_t<decltype(clock.time())>;
      const auto play_with = [&](auto& caller) {
        run_all([&](EpisodeRecord& rec, const auto& apply) {
          detail::realtime_episode(
              env, caller, clock.time(), clock.period(), [&] { return clock.next_period(); },
              max_steps, cfg.stop, cfg.final_call_on_stop, latencies, rec, apply);
        });
      };
      // The agent's background threads start before the first tick: the first act() does not
      // pay for creating them, and they do not inherit the world's real-time policy.
      if constexpr (requires { agent.start(); }) {
        agent.start();
      }
      if constexpr (answers_at_once_v<A>) {
        detail::InlineCaller<A, Time> caller(agent, clock.time());
        const std::optional<RealtimePriority> priority = detail::world_priority(clock);
        play_with(caller);
      } else {
        // The agent's thread starts before the world's priority is raised: it keeps its policy.
        detail::AgentWorker<A, Time> caller(agent, clock.time());
        const std::optional<RealtimePriority> priority = detail::world_priority(clock);
        play_with(caller);
      }
    } else {
      run_all([&](EpisodeRecord& rec, const auto& apply) {
        // Every decision is timed: the act() latency a robot's control loop would see, which is
        // the agent's call alone. The sensation is read before the clock starts, as a robot reads
        // its sensors before it asks the agent (through a type-erased environment, a cold read
        // costs microseconds: docs/latency.md). The clock decides when the world applies the
        // answer; the world waits for it.
        const auto decide = [&](auto&& call) {
          const auto start = WallClock::now();
          const Action a = call();
          latencies.add(std::chrono::duration<double>(WallClock::now() - start).count());
          clock.tick();
          return a;
        };
        const auto done = [&] {
          return env.terminal() || rec.steps >= max_steps || cfg.stop.stop_requested();
        };
        State s = env.sensation();
        double r = apply(decide([&] { return agent.first_action(s); }), false);
        while (!done()) {
          s = env.sensation();
          r = apply(decide([&] { return agent.next_action(r, s); }), false);
        }
        rec.terminal = env.terminal();
        if (rec.terminal) {
          agent.last_action(r);
        } else if (cfg.final_call_on_stop || !cfg.stop.stop_requested()) {
          static_cast<void>(agent.next_action(r, env.sensation()));
        }
      });
    }
    return records;
  }

/// @brief run_episodes() with no observer and the Lockstep clock.
template <Environment E, Agent A>
std::vector<EpisodeRecord> run_episodes(E& env, A& agent, const RunnerConfig& cfg) {
  return run_episodes(env, agent, cfg, NoObserver{});
}

}  // namespace rtmba
