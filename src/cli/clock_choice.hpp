// SPDX-License-Identifier: MIT
#pragma once
// Which clock policy a run of `rtmba run` uses (--clock, --speedup), and at what rate: the world's
// own control rate where it has one (the car's --hz), else --actrate.

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "cli/run_config.hpp"

namespace rtmba::cli {

struct Registry;

/// The clock of a run: rtmba::Lockstep, FixedRate or RealTime
/// (docs/architecture.md#clock-policies).
struct ClockChoice {
  enum class Kind { kLockstep, kFixed, kRealTime };
  Kind kind = Kind::kLockstep;
  double hz = 0.0;       ///< ticks per simulated second; 0 under lockstep
  double speedup = 1.0;  ///< how many times faster than wall time the world runs
  /// --period-jitter: RealTime's period jitter (BasicRealTime::set_period_jitter); 0 = off
  double period_jitter = 0.0;
  /// the seed of the jitter's generator (add_faults: a stream of the environment's seed)
  std::uint64_t jitter_seed = 0;
  /// --rt-priority: the world thread's SCHED_FIFO priority under RealTime
  /// (BasicRealTime::set_thread_priority); 0 = an ordinary thread
  int rt_priority = 0;

  /// "lockstep", "fixed" or "realtime", as --clock names them.
  [[nodiscard]] std::string name() const;
};

/// Declares --rt-priority and lets every environment of `registry` take it (call after the
/// environments are added).
void add_clock_options(Registry& registry);

/// Writes rt_priority (--rt-priority) to the config line `j`.
void write_clock_fields(const RunConfig& cfg, nlohmann::ordered_json& j);

/// The names --clock accepts.
inline constexpr const char* kClockNames = "lockstep|fixed|realtime";

/// The clock `cfg` asks for, or its default: real time at the environment's control rate where it
/// has one (the car, for every agent, as the paper's car runs), else the fixed rate of --actrate
/// for a threaded agent and lockstep for a sequential one (as the paper's Mountain Car runs).
/// Throws UsageError for an unknown --clock, --speedup with lockstep, --period-jitter or
/// --rt-priority without --clock realtime, or a threaded agent's
/// --actrate that contradicts the environment's control rate. `cfg.agent` and `cfg.env` must
/// name entries of `registry`.
ClockChoice choose_clock(const Registry& registry, const RunConfig& cfg);

}  // namespace rtmba::cli
