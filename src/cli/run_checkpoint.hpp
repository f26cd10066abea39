// SPDX-License-Identifier: MIT
#pragma once
// The checkpoint file of `rtmba run --save` / `--load` (docs/checkpoints.md#rtmba-run):
// one file, written whole, holding what the command needs to continue a run exactly: the run's
// identity (its configuration minus what may change between the two halves), the trial and the
// episodes done, the environment's generator and episode state, and the agent's library
// checkpoint (rtmba::checkpoint_bytes), all under one CRC-32.

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include <rtmba/agent/checkpoint.hpp>

namespace rtmba::cli {

struct Trial;

/// The first 8 bytes of a run checkpoint.
inline constexpr std::string_view kRunCheckpointMagic{"RTMBARUN", 8};

/// The run checkpoint format this command writes; it reads this and every older one.
inline constexpr std::uint32_t kRunCheckpointFormatVersion = 1;

/// What a run checkpoint holds.
// bugprone-exception-escape flags the implicit moves of the JSON value, which it cannot see to be
// non-throwing; nothing here declares them noexcept.
struct RunCheckpoint {  // NOLINT(bugprone-exception-escape)
  std::uint32_t format_version = kRunCheckpointFormatVersion;
  std::string library_version;    ///< rtmba::kVersion of the writer
  std::uint32_t payload_crc = 0;  ///< CRC-32 of the payload (set by encode and decode)
  /// The run's configuration line without the fields a resumed run may change (run_identity()).
  nlohmann::ordered_json identity;
  std::int64_t trial = 0;
  std::int64_t episodes = 0;        ///< episodes done: the next episode's index
  std::string env_section;          ///< AnyEnvironment::checkpoint_name()
  std::vector<std::uint8_t> env;    ///< AnyEnvironment::save()
  std::vector<std::uint8_t> agent;  ///< AnyAgent::checkpoint(): a whole library checkpoint
};

/// The configuration line `config` without the fields a resumed run may change: "episodes",
/// "out", "trace", the version fields and the checkpoint options themselves.
nlohmann::ordered_json run_identity(nlohmann::ordered_json config);

/// The checkpoint of `trial` (its environment and agent, which must be between episodes) after
/// `episodes` episodes. @throws std::logic_error if either cannot be checkpointed.
RunCheckpoint capture(const Trial& trial,
                      const nlohmann::ordered_json& identity,
                      std::int64_t episodes,
                      std::int64_t trial_index);

/// The bytes of `c` (header, payload, CRC-32); sets c.payload_crc.
std::vector<std::uint8_t> encode(RunCheckpoint& c);

/// Reads run checkpoint bytes: magic, format version, payload size and checksum, every length
/// against the bytes left, and the agent's checkpoint header and checksum
/// (rtmba::checkpoint_info). @throws CheckpointError starting with `context`.
RunCheckpoint decode(std::span<const std::uint8_t> data, const std::string& context);

/// Loads `c` into `trial` (built from the same configuration): refuses a checkpoint of another
/// run (CheckpointError naming the first field that differs and both values, from `identity`,
/// this run's), then loads the agent's checkpoint and the environment's state, each all or
/// nothing. @throws CheckpointError starting with `context`.
void restore(Trial& trial,
             const RunCheckpoint& c,
             const nlohmann::ordered_json& identity,
             const std::string& context);

/// The header of `c` as one JSON object (`rtmba checkpoint-info`).
nlohmann::ordered_json checkpoint_json(const RunCheckpoint& c);

}  // namespace rtmba::cli
