// SPDX-License-Identifier: MIT
#pragma once
// One trial of any (environment, agent) pair of the registry behind a std::function, so the
// command never names an agent or environment type.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <stop_token>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include <rtmba/agent/checkpoint.hpp>
#include <rtmba/agent/threaded_config.hpp>
#include <rtmba/concepts.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/experiment/results.hpp>
#include <rtmba/experiment/runner.hpp>

#include "cli/any_environment.hpp"
#include "cli/clock_choice.hpp"
#include "cli/run_config.hpp"

namespace rtmba::cli {

struct Registry;

/// What the command wants to hear about while a trial runs (either hook may be empty), and the
/// token that stops it (RunnerConfig::stop: the episode in progress ends after its current step,
/// recorded with `stopped`, and no other starts).
struct TrialHooks {
  std::function<void(const StepRecord&)> on_step;
  std::function<void(const EpisodeRecord&)> on_episode_end;
  std::stop_token stop;
};

/// One trial, ready to run: environment and agent are built (so construction errors surface
/// before any output is opened) and `settings` describes what they were built with.
// bugprone-exception-escape flags the implicit moves of std::function and the JSON value, which
// it cannot see to be non-throwing; nothing here declares them noexcept.
class AnyAgent;

struct Trial {  // NOLINT(bugprone-exception-escape)
  std::function<std::vector<EpisodeRecord>(const TrialHooks&)> run;
  nlohmann::ordered_json settings;      ///< effective environment and agent parameters
  std::shared_ptr<AnyEnvironment> env;  ///< the environment `run` uses
  std::shared_ptr<AnyAgent> agent;      ///< the agent `run` uses (also on its own: AnyAgent)
  ClockChoice clock{};                  ///< the clock `run` uses
};

/// An agent of the registry behind one type, so that it can be driven from outside a Trial (the
/// Python module): the Agent protocol, its background health, and episodes of it in any
/// AnyEnvironment under a clock, run with the agent's own type (so the runner picks the same
/// real-time caller as for the CLI).
///
/// @par Thread safety
/// As the agent inside: one caller at a time; stats() and health() of a threaded agent may run
/// beside the protocol calls.
class AnyAgent {
 public:
  AnyAgent() = default;
  AnyAgent(const AnyAgent&) = delete;
  AnyAgent& operator=(const AnyAgent&) = delete;
  AnyAgent(AnyAgent&&) = delete;
  AnyAgent& operator=(AnyAgent&&) = delete;
  virtual ~AnyAgent() = default;

  virtual void seed(std::span<const Experience> seeds) = 0;
  virtual Action first_action(const State& s) = 0;
  virtual Action next_action(double reward, const State& s) = 0;
  virtual void last_action(double reward) = 0;
  [[nodiscard]] virtual Stats stats() const = 0;
  /// Whether greedy_action() answers: a sequential agent's planner, or a threaded agent's whose
  /// threads have not started (one restored for `--agent savedpolicy`); not an agent that
  /// extends its states with an action history, nor the PID.
  [[nodiscard]] virtual bool has_greedy_policy() const = 0;
  /// The planner's greedy action at `s` (best_action: no exploration, nothing learned), for
  /// `--agent savedpolicy`. A threaded agent's planner is read under its lock, so call it only
  /// while its threads do not run. @throws std::logic_error if has_greedy_policy() is false.
  [[nodiscard]] virtual Action greedy_action(const State& s) const = 0;
  /// What went wrong in its background threads; empty for an agent without any.
  [[nodiscard]] virtual std::optional<ThreadedHealth> health() const = 0;
  /// Whether checkpoint() and restore() work for this agent (rtmba::Checkpointable).
  [[nodiscard]] virtual bool checkpointable() const = 0;
  /// The agent's checkpoint as bytes (rtmba::checkpoint_bytes(): header, payload, checksum).
  /// @throws std::logic_error if the agent cannot be checkpointed.
  [[nodiscard]] virtual std::vector<std::uint8_t> checkpoint() const = 0;
  /// Loads checkpoint bytes (rtmba::load_checkpoint_bytes(): all or nothing); `context` starts
  /// every error message. @throws CheckpointError on a mismatch or a corrupt checkpoint,
  /// std::logic_error if the agent cannot be checkpointed.
  virtual void restore(std::span<const std::uint8_t> data, const std::string& context) = 0;
  /// run_episodes(env, agent, rc, ...) under `clock`, reporting through `hooks`.
  virtual std::vector<EpisodeRecord> run(AnyEnvironment& env,
                                         const RunnerConfig& rc,
                                         const TrialHooks& hooks,
                                         const ClockChoice& clock) = 0;
};

/// AnyAgent holding an `A`, built in place from `make_agent()` (a threaded agent is not moved).
template <Agent A>
class AgentBox final : public AnyAgent {
  // The agent's planner answers best_action() at its own states: SequentialAgent's directly,
  // ThreadedRTMBA's under its lock (inspect_planner()).
  static constexpr bool kSequentialPolicy = requires(const A& a, const State& s) {
    a.planner().best_action(s);
  };
  static constexpr bool kThreadedPolicy = requires(const A& a) {
    a.inspect_planner([](const auto& /*planner*/) { return 0; });
  };

 public:
  template <class MakeAgent>
  explicit AgentBox(MakeAgent& make_agent) : agent_(make_agent()) {}

  void seed(std::span<const Experience> seeds) override { agent_.seed(seeds); }

  Action first_action(const State& s) override { return agent_.first_action(s); }

  Action next_action(double reward, const State& s) override {
    return agent_.next_action(reward, s);
  }

  void last_action(double reward) override { agent_.last_action(reward); }

  [[nodiscard]] Stats stats() const override { return agent_.stats(); }

  [[nodiscard]] bool has_greedy_policy() const override {
    return kSequentialPolicy || kThreadedPolicy;
  }

  [[nodiscard]] Action greedy_action(const State& s) const override {
    if constexpr (kSequentialPolicy) {
      return agent_.planner().best_action(s);
    } else if constexpr (kThreadedPolicy) {
      return agent_.inspect_planner([&s](const auto& p) { return p.best_action(s); });
    } else {
      throw std::logic_error(
          "this agent has no greedy policy to act from (only a sequential or threaded agent's "
          "planner gives one)");
    }
  }

  [[nodiscard]] std::optional<ThreadedHealth> health() const override {
    if constexpr (requires { agent_.health(); }) {
      return agent_.health();
    } else {
      return std::nullopt;
    }
  }

  [[nodiscard]] bool checkpointable() const override { return Checkpointable<A>; }

  [[nodiscard]] std::vector<std::uint8_t> checkpoint() const override {
    if constexpr (Checkpointable<A>) {
      return checkpoint_bytes(agent_);
    } else {
      throw std::logic_error(not_checkpointable());
    }
  }

  void restore(std::span<const std::uint8_t> data, const std::string& context) override {
    if constexpr (Checkpointable<A>) {
      load_checkpoint_bytes(agent_, data, context);
    } else {
      throw std::logic_error(context + ": " + not_checkpointable());
    }
  }

  std::vector<EpisodeRecord> run(AnyEnvironment& env,
                                 const RunnerConfig& rc,
                                 const TrialHooks& hooks,
                                 const ClockChoice& clock) override {
    struct EndObserver {
      const TrialHooks* hooks;

      void on_episode_end(const EpisodeRecord& r) const {
        if (hooks->on_episode_end) {
          hooks->on_episode_end(r);
        }
      }
    };

    // The step hook is compiled in only when someone listens: no StepRecord otherwise.
    struct StepObserver : EndObserver {
      void on_step(const StepRecord& r) const { this->hooks->on_step(r); }
    };

    auto go = [&](auto& obs) {
      switch (clock.kind) {
        case ClockChoice::Kind::kFixed:
          return run_episodes(env, agent_, rc, obs, FixedRate(clock.hz * clock.speedup));
        case ClockChoice::Kind::kRealTime: {
          RealTime real_time(clock.hz, clock.speedup);
          if (clock.period_jitter != 0.0) {
            real_time.set_period_jitter(clock.period_jitter, clock.jitter_seed);
          }
          real_time.set_thread_priority(clock.rt_priority);
          return run_episodes(env, agent_, rc, obs, real_time);
        }
        case ClockChoice::Kind::kLockstep:
          break;
      }
      return run_episodes(env, agent_, rc, obs, Lockstep{});
    };
    if (hooks.on_step) {
      StepObserver obs{{&hooks}};
      return go(obs);
    }
    EndObserver obs{&hooks};
    return go(obs);
  }

 private:
  static std::string not_checkpointable() {
    return "this agent cannot be checkpointed (see docs/checkpoints.md for the agents that can)";
  }

  A agent_;
};

/// Runs `env` and the agent `make_agent()` returns (constructed in place: a threaded agent cannot
/// move) as a Trial of `episodes` episodes under `clock`.
template <class MakeAgent>
Trial bind_trial(AnyEnvironment env,
                 MakeAgent make_agent,
                 int trial,
                 int episodes,
                 nlohmann::ordered_json settings,
                 const ClockChoice& clock) {
  using A = decltype(make_agent());
  static_assert(Agent<A>);
  Trial t;
  t.env = std::make_shared<AnyEnvironment>(std::move(env));
  t.agent = std::make_shared<AgentBox<A>>(make_agent);
  t.clock = clock;
  t.settings = std::move(settings);
  t.run = [env_ptr = t.env, agent = t.agent, trial, episodes, clock](const TrialHooks& hooks) {
    RunnerConfig rc{episodes, trial, std::nullopt, true};
    rc.stop = hooks.stop;
    return agent->run(*env_ptr, rc, hooks, clock);
  };
  return t;
}

/// The seed trial `trial` of experiment seed `seed` builds its environment with: `seed + trial`
/// with --reference-rng (the reference runner's seeding, one trial per seed;
/// docs/reference.md#random-numbers), else trial_seeds(seed, trial).env.
std::uint64_t env_seed_of(const RunConfig& cfg, std::uint64_t seed, int trial);

/// Builds trial `trial` of `cfg` from the registry's entries for cfg.agent and cfg.env, with the
/// seeds of rtmba::trial_seeds(cfg.seed, trial) (the environment's: env_seed_of()). Validates `cfg`
/// first. Throws UsageError or std::invalid_argument on bad settings.
Trial make_trial(const Registry& registry, const RunConfig& cfg, int trial);

}  // namespace rtmba::cli
