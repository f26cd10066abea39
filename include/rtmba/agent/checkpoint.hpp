// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Checkpoints of whole agents: save_checkpoint() and load_checkpoint() write and read a
/// versioned, self-describing file (header, payload, CRC-32; layout in docs/checkpoints.md),
/// crash-safely, and load all or nothing.

#include <concepts>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <rtmba/util/binary_io.hpp>
#include <rtmba/version.hpp>

namespace rtmba {

/// @brief The first 8 bytes of every checkpoint file.
inline constexpr std::string_view kCheckpointMagic{"RTMBACK\0", 8};

/// @brief The format version this library writes; it reads this and every older version.
/// Version 2 adds to UCT's settings whether its cells start at a state prior
/// (UCTConfig::state_prior); a version-1 file is read as one without
/// (docs/checkpoints.md#format-version-2). Version 3 adds to RandomForest's settings how its
/// trees combine (RandomForestConfig::combo); an older file is read as the average
/// (docs/checkpoints.md#format-version-3). Version 4 stores an M5 tree's nodes, as its updates
/// are incremental; an older file's tree is rebuilt from its instances
/// (docs/checkpoints.md#format-version-4).
inline constexpr std::uint32_t kCheckpointFormatVersion = 4;

/// @brief The largest checkpoint file load_checkpoint() reads (4 GiB).
inline constexpr std::uint64_t kMaxCheckpointBytes = std::uint64_t{1} << 32U;

/// @brief Something a checkpoint can be written from: a Checkpointable agent, or a cut of one
/// taken earlier (ThreadedRTMBA::capture_checkpoint()).
template <class A>
concept CheckpointSource = requires(const A& ca, BinaryWriter& w) {
  { A::kCheckpointKind } -> std::convertible_to<std::string_view>;
  { A::checkpoint_model() } -> std::convertible_to<std::string_view>;
  { A::checkpoint_planner() } -> std::convertible_to<std::string_view>;
  { ca.config().num_features } -> std::convertible_to<int>;
  { ca.config().num_actions } -> std::convertible_to<int>;
  ca.save_state(w);
};

/// @brief An agent that can be checkpointed: SequentialAgent and ThreadedRTMBA over models and
/// planners that have save/load members (every model and planner of the library).
template <class A>
concept Checkpointable = CheckpointSource<A> && requires(A& a, BinaryReader& r) {
  a.load_state(r);
};

/// @brief What a checkpoint's header says.
struct CheckpointInfo {
  std::uint32_t format_version = 0;
  std::string library_version;
  std::string agent;    ///< "SequentialAgent" or "ThreadedRTMBA"
  std::string model;    ///< e.g. "RandomForest"
  std::string planner;  ///< e.g. "UCT"
  std::int64_t num_features = 0;
  std::int64_t num_actions = 0;
  std::uint64_t payload_bytes = 0;
  std::uint32_t payload_crc = 0;
};

namespace detail {

inline constexpr std::size_t kMaxCheckpointName = 256;

// Reads and checks the header (magic, version, checksum); leaves `r` at the payload, whose
// bytes are exactly the rest of the input.
inline CheckpointInfo read_checkpoint_header(BinaryReader& r) {
  const auto magic = r.bytes("magic", kCheckpointMagic.size());
  if (std::string_view(reinterpret_cast<const char*>(magic.data()),  // NOLINT: byte view
                       magic.size()) != kCheckpointMagic) {
    r.fail("not an rtmba checkpoint (bad magic number)");
  }
  CheckpointInfo info;
  info.format_version = r.u32("format version");
  if (info.format_version == 0 || info.format_version > kCheckpointFormatVersion) {
    r.fail("format version is " + std::to_string(info.format_version) +
           ", this library reads 1 to " + std::to_string(kCheckpointFormatVersion) +
           (info.format_version > kCheckpointFormatVersion ? " (written by a newer library)" : ""));
  }
  info.library_version = r.string("library version", kMaxCheckpointName);
  info.agent = r.string("agent kind", kMaxCheckpointName);
  info.model = r.string("model type", kMaxCheckpointName);
  info.planner = r.string("planner type", kMaxCheckpointName);
  info.num_features = r.i64("state size");
  info.num_actions = r.i64("action count");
  info.payload_bytes = r.u64("payload size");
  info.payload_crc = r.u32("payload checksum");
  if (info.payload_bytes != r.remaining()) {
    r.fail("payload size is " + std::to_string(info.payload_bytes) + " bytes but " +
           std::to_string(r.remaining()) + " follow the header (truncated or padded file)");
  }
  return info;
}

inline void check_header_fields(const BinaryReader& r,
                                const CheckpointInfo& info,
                                std::string_view agent,
                                std::string_view model,
                                std::string_view planner,
                                std::int64_t num_features,
                                std::int64_t num_actions) {
  // Appended piece by piece: GCC 12 warns falsely (-Wrestrict) on "'" + std::string(...) where
  // it inlines this into some callers.
  const auto quoted = [](std::string_view text) {
    std::string out(1, '\'');
    out += text;
    out += '\'';
    return out;
  };
  auto same = [&](std::string_view what, const std::string& file, std::string_view own) {
    if (file != own) {
      r.mismatch(what, quoted(file), quoted(own));
    }
  };
  same("agent kind", info.agent, agent);
  same("model type", info.model, model);
  same("planner type", info.planner, planner);
  if (info.num_features != num_features) {
    r.mismatch("state size", std::to_string(info.num_features), std::to_string(num_features));
  }
  if (info.num_actions != num_actions) {
    r.mismatch("action count", std::to_string(info.num_actions), std::to_string(num_actions));
  }
}

}  // namespace detail

/// @brief The header of checkpoint bytes `data`.
/// @throws CheckpointError if the bytes are not a whole checkpoint of a readable version (bad
/// magic, newer format, payload size or checksum wrong).
[[nodiscard]] inline CheckpointInfo checkpoint_info(std::span<const std::uint8_t> data,
                                                    const std::string& context = "checkpoint") {
  BinaryReader r(data, context);
  CheckpointInfo info = detail::read_checkpoint_header(r);
  const std::uint32_t crc = crc32(r.bytes("payload", r.remaining()));
  if (crc != info.payload_crc) {
    r.fail("payload checksum is " + std::to_string(crc) + " but the header says " +
           std::to_string(info.payload_crc) + " (corrupt file)");
  }
  return info;
}

/// @brief The header of checkpoint file `path` (the whole file is read and its checksum
/// checked).
/// @throws as checkpoint_info(span), or std::runtime_error naming the file and strerror.
[[nodiscard]] inline CheckpointInfo read_checkpoint_info(const std::filesystem::path& path) {
  const std::vector<std::uint8_t> data = read_file(path, kMaxCheckpointBytes);
  return checkpoint_info(data, "checkpoint '" + path.string() + "'");
}

/// @brief A checkpoint of `agent` as bytes (header + payload). With ThreadedRTMBA this is a
/// consistent cut taken while the agent runs (see ThreadedRTMBA::capture_checkpoint(), whose
/// result may be passed here on another thread).
template <CheckpointSource A>
[[nodiscard]] std::vector<std::uint8_t> checkpoint_bytes(const A& agent) {
  BinaryWriter payload;
  agent.save_state(payload);
  BinaryWriter w;
  w.bytes(std::span(reinterpret_cast<const std::uint8_t*>(kCheckpointMagic.data()),  // NOLINT
                    kCheckpointMagic.size()));
  w.u32(kCheckpointFormatVersion);
  w.string(kVersion);
  w.string(A::kCheckpointKind);
  w.string(A::checkpoint_model());
  w.string(A::checkpoint_planner());
  w.i64(agent.config().num_features);
  w.i64(agent.config().num_actions);
  w.size(payload.position());
  w.u32(crc32(payload.data()));
  w.bytes(payload.data());
  return w.take();
}

/// @brief Loads checkpoint bytes into `agent`, which must have been built with the same
/// configuration as the saved one (same kind, model and planner types, sizes and settings).
///
/// All or nothing: the header and checksum are checked, then the payload is parsed into fresh
/// objects and swapped in only when all of it has been read, so a refused checkpoint leaves the
/// agent as it was.
/// @throws CheckpointError naming both values on a mismatch (newer format, other agent kind,
/// model or planner type, state size, action count or setting), or the value and the limit on
/// corruption; `context` starts every message.
template <Checkpointable A>
void load_checkpoint_bytes(A& agent,
                           std::span<const std::uint8_t> data,
                           const std::string& context = "checkpoint") {
  BinaryReader header(data, context);
  const CheckpointInfo info = detail::read_checkpoint_header(header);
  detail::check_header_fields(header, info, A::kCheckpointKind, A::checkpoint_model(),
                              A::checkpoint_planner(), agent.config().num_features,
                              agent.config().num_actions);
  const auto payload = data.subspan(header.position());
  const std::uint32_t crc = crc32(payload);
  if (crc != info.payload_crc) {
    header.fail("payload checksum is " + std::to_string(crc) + " but the header says " +
                std::to_string(info.payload_crc) + " (corrupt file)");
  }
  BinaryReader r(payload, context);
  r.set_format_version(info.format_version);
  try {
    agent.load_state(r);
  } catch (const CheckpointError&) {
    throw;
  } catch (const std::invalid_argument& e) {  // a component refused a value it read
    r.fail(e.what());
  } catch (const std::out_of_range& e) {
    r.fail(e.what());
  } catch (const std::length_error& e) {
    r.fail(e.what());
  }
}

/// @brief Saves a checkpoint of `agent` to `path` crash-safely (atomic_write_file(): a kill at
/// any moment leaves the old file or the new one, whole).
/// @throws std::runtime_error naming the file and strerror if it cannot be written.
template <CheckpointSource A>
void save_checkpoint(const A& agent, const std::filesystem::path& path) {
  const std::vector<std::uint8_t> bytes = checkpoint_bytes(agent);
  atomic_write_file(path, bytes);
}

/// @brief Loads checkpoint file `path` into `agent` (see load_checkpoint_bytes()).
/// @throws CheckpointError (messages start with the file name) or std::runtime_error naming
/// the file and strerror if it cannot be read.
template <Checkpointable A>
void load_checkpoint(A& agent, const std::filesystem::path& path) {
  const std::vector<std::uint8_t> data = read_file(path, kMaxCheckpointBytes);
  load_checkpoint_bytes(agent, data, "checkpoint '" + path.string() + "'");
}

}  // namespace rtmba
