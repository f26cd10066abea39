// SPDX-License-Identifier: MIT
#include "cli/clock_choice.hpp"

#include <string>
#include <vector>

#include <rtmba/experiment/clock.hpp>
#include <rtmba/util/limits.hpp>

#include "cli/registry.hpp"
#include "cli/text.hpp"

namespace rtmba::cli {

std::string ClockChoice::name() const {
  switch (kind) {
    case Kind::kLockstep:
      return "lockstep";
    case Kind::kFixed:
      return "fixed";
    case Kind::kRealTime:
      break;
  }
  return "realtime";
}

void add_clock_options(Registry& registry) {
  registry.add_options({OptionSpec{
      .name = "--rt-priority",
      .kind = OptionKind::kInt,
      .group = "Experiment",
      .help = "under --clock realtime, run the world's thread (and an agent that answers at once, "
              "as the threaded ones) under SCHED_FIFO at this priority, as a robot's control "
              "loop runs; 0 leaves it an ordinary thread. Needs root, CAP_SYS_NICE or `ulimit "
              "-r` of at least the priority (docs/latency.md#real-time-priority)",
      .default_integer = 0,
      .limit = limits::kRealtimePriority}});
  for (EnvEntry& e : registry.envs) {
    e.options.push_back({"--rt-priority", {}, {}});
  }
}

void write_clock_fields(const RunConfig& cfg, nlohmann::ordered_json& j) {
  write_options(cfg, std::vector<std::string>{"--rt-priority"}, j);
}

ClockChoice choose_clock(const Registry& registry, const RunConfig& cfg) {
  const FamilyEntry& family = *registry.family(cfg.agent);
  const EnvEntry& env = *registry.env(cfg.env);
  const bool threaded = family.threaded && family.threaded(cfg);
  const std::optional<double> control_hz =
      env.control_hz ? env.control_hz(cfg) : std::optional<double>{};
  ClockChoice c;
  if (cfg.clock.empty()) {
    c.kind = control_hz ? ClockChoice::Kind::kRealTime
                        : (threaded ? ClockChoice::Kind::kFixed : ClockChoice::Kind::kLockstep);
  } else if (cfg.clock == "lockstep") {
    c.kind = ClockChoice::Kind::kLockstep;
  } else if (cfg.clock == "fixed") {
    c.kind = ClockChoice::Kind::kFixed;
  } else if (cfg.clock == "realtime") {
    c.kind = ClockChoice::Kind::kRealTime;
  } else {
    throw UsageError("--clock is '" + cfg.clock + "', expected one of " + std::string(kClockNames));
  }
  c.period_jitter = cfg.real("--period-jitter");
  if (c.period_jitter != 0.0 && c.kind != ClockChoice::Kind::kRealTime) {
    throw UsageError("--period-jitter " + str(c.period_jitter) +
                     " applies only to --clock realtime (the world's period), got --clock " +
                     c.name());
  }
  c.rt_priority = cfg.int32("--rt-priority");
  if (c.rt_priority != 0 && c.kind != ClockChoice::Kind::kRealTime) {
    throw UsageError("--rt-priority " + std::to_string(c.rt_priority) +
                     " applies only to --clock realtime (the world's thread), got --clock " +
                     c.name());
  }
  if (c.kind == ClockChoice::Kind::kLockstep) {
    if (cfg.speedup_given) {
      throw UsageError("--speedup " + str(cfg.speedup) +
                       " applies only to a paced clock (--clock fixed or realtime), got --clock "
                       "lockstep");
    }
    return c;
  }
  c.speedup = cfg.speedup;
  if (control_hz) {
    // One rate governs the world and a threaded agent's ticks: the environment's.
    if (threaded && cfg.has("--actrate") && cfg.real("--actrate") != *control_hz) {
      throw UsageError("--actrate " + str(cfg.real("--actrate")) + " contradicts --env " + cfg.env +
                       "'s control rate of " + str(*control_hz) +
                       " Hz: a threaded agent acts on every tick of the world; set the rate with "
                       "--hz alone");
    }
    c.hz = *control_hz;
  } else {
    c.hz = cfg.real("--actrate");
  }
  check_limit("--speedup", c.speedup, limits::kSpeedup);
  if (!limits::kClockHz.contains(c.hz * c.speedup)) {
    throw UsageError("--speedup " + format_number(c.speedup) + " at " + format_number(c.hz) +
                     " Hz ticks " + format_number(c.hz * c.speedup) +
                     " times per second, expected a value in " + describe(limits::kClockHz));
  }
  return c;
}

}  // namespace rtmba::cli
