// SPDX-License-Identifier: MIT
#pragma once
// The faults of a real robot for every environment of `rtmba run` (docs/faults.md): sensor
// noise, an observation delay, dropped readings (rtmba::Faulty around the built environment) and
// jitter of the real-time clock's period (rtmba::BasicRealTime::set_period_jitter). Declared once
// here, accepted by every environment.

#include <cstdint>

#include <nlohmann/json.hpp>

#include "cli/run_config.hpp"

namespace rtmba::cli {

struct Registry;
struct BuiltEnv;

/// The stream of the environment's seed the sensor faults draw from (FaultConfig::seed).
inline constexpr std::uint64_t kFaultSeedStream = 0x4641554c54ULL;  // "FAULT"
/// The stream of the environment's seed the clock's period jitter draws from.
inline constexpr std::uint64_t kJitterSeedStream = 0x4a4954544552ULL;  // "JITTER"

/// Declares --sensor-noise, --obs-delay, --drop-rate and --period-jitter and makes every
/// environment registered so far accept them.
void add_fault_options(Registry& registry);

/// Wraps `env` in rtmba::Faulty with the sensor faults of `cfg`, seeded from `env_seed`, if any
/// is on (else leaves it untouched, so a run without faults is as before), records them in its
/// settings ("faults"), and sets the clock's period jitter and its seed.
void add_faults(const RunConfig& cfg, BuiltEnv& env, std::uint64_t env_seed);

/// Adds the four fault options to the config line.
void write_fault_fields(const RunConfig& cfg, nlohmann::ordered_json& j);

}  // namespace rtmba::cli
