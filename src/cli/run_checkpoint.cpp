// SPDX-License-Identifier: MIT
#include "cli/run_checkpoint.hpp"

#include <limits>
#include <optional>
#include <stdexcept>
#include <utility>

#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/version.hpp>

#include "cli/trial.hpp"

namespace rtmba::cli {
namespace {

// The largest run identity (a JSON text) a checkpoint may hold.
constexpr std::size_t kMaxIdentityBytes = std::size_t{1} << 20U;
constexpr std::size_t kMaxName = 256;

// The first field where `a` (the checkpoint's) and `b` (this run's) differ, as a path and both
// values; nothing if they are equal.
struct Difference {
  std::string path;
  std::string in_file;
  std::string own;
};

std::string field_path(const std::string& path, const std::string& key) {
  std::string out = path;
  if (!out.empty()) {
    out += '.';
  }
  out += key;
  return out;
}

std::optional<Difference> first_difference(const nlohmann::ordered_json& a,
                                           const nlohmann::ordered_json& b,
                                           const std::string& path) {
  if (a.is_object() && b.is_object()) {
    for (const auto& [key, value] : a.items()) {
      const std::string sub = field_path(path, key);
      if (!b.contains(key)) {
        return Difference{sub, value.dump(), "absent"};
      }
      if (auto d = first_difference(value, b.at(key), sub)) {
        return d;
      }
    }
    for (const auto& [key, value] : b.items()) {
      if (!a.contains(key)) {
        return Difference{field_path(path, key), "absent", value.dump()};
      }
    }
    return std::nullopt;
  }
  if (a != b) {
    return Difference{path, a.dump(), b.dump()};
  }
  return std::nullopt;
}

}  // namespace

nlohmann::ordered_json run_identity(nlohmann::ordered_json config) {
  for (const char* key : {"type", "version", "commit", "dirty", "episodes", "out", "trace", "save",
                          "checkpoint_every", "loaded_from"}) {
    config.erase(key);
  }
  return config;
}

RunCheckpoint capture(const Trial& trial,
                      const nlohmann::ordered_json& identity,
                      std::int64_t episodes,
                      std::int64_t trial_index) {
  RunCheckpoint c;
  c.library_version = std::string(kVersion);
  c.identity = identity;
  c.trial = trial_index;
  c.episodes = episodes;
  c.env_section = trial.env->checkpoint_name();
  BinaryWriter env;
  trial.env->save(env);
  c.env = env.take();
  c.agent = trial.agent->checkpoint();
  return c;
}

std::vector<std::uint8_t> encode(RunCheckpoint& c) {
  BinaryWriter payload;
  payload.string(c.identity.dump());
  payload.i64(c.trial);
  payload.i64(c.episodes);
  payload.string(c.env_section);
  payload.size(c.env.size());
  payload.bytes(c.env);
  payload.size(c.agent.size());
  payload.bytes(c.agent);
  c.payload_crc = crc32(payload.data());
  BinaryWriter w;
  w.bytes(std::span(reinterpret_cast<const std::uint8_t*>(kRunCheckpointMagic.data()),  // NOLINT
                    kRunCheckpointMagic.size()));
  w.u32(kRunCheckpointFormatVersion);
  w.string(c.library_version);
  w.size(payload.position());
  w.u32(c.payload_crc);
  w.bytes(payload.data());
  return w.take();
}

RunCheckpoint decode(std::span<const std::uint8_t> data, const std::string& context) {
  BinaryReader r(data, context);
  const auto magic = r.bytes("magic", kRunCheckpointMagic.size());
  if (std::string_view(reinterpret_cast<const char*>(magic.data()),  // NOLINT: byte view
                       magic.size()) != kRunCheckpointMagic) {
    r.fail("not an rtmba run checkpoint (bad magic number; `rtmba run --save` writes them)");
  }
  RunCheckpoint c;
  c.format_version = r.u32("format version");
  if (c.format_version == 0 || c.format_version > kRunCheckpointFormatVersion) {
    r.fail("run checkpoint format version is " + std::to_string(c.format_version) +
           ", this command reads 1 to " + std::to_string(kRunCheckpointFormatVersion) +
           (c.format_version > kRunCheckpointFormatVersion ? " (written by a newer rtmba)" : ""));
  }
  c.library_version = r.string("library version", kMaxName);
  const std::uint64_t size = r.u64("payload size");
  c.payload_crc = r.u32("payload checksum");
  if (size != r.remaining()) {
    r.fail("payload size is " + std::to_string(size) + " bytes but " +
           std::to_string(r.remaining()) + " follow the header (truncated or padded file)");
  }
  const auto payload = data.subspan(r.position());
  const std::uint32_t crc = crc32(payload);
  if (crc != c.payload_crc) {
    r.fail("payload checksum is " + std::to_string(crc) + " but the header says " +
           std::to_string(c.payload_crc) + " (corrupt file)");
  }
  BinaryReader p(payload, context);
  const std::string identity = p.string("run identity", kMaxIdentityBytes);
  c.identity = nlohmann::ordered_json::parse(identity, nullptr, false);
  if (!c.identity.is_object()) {
    p.fail("the run identity is not a JSON object");
  }
  c.trial = p.i64_in("trial", 0, limits::kTrials.hi - 1);
  c.episodes = p.i64_in("episodes done", 0, std::numeric_limits<int>::max());
  c.env_section = p.string("environment section", kMaxName);
  const std::size_t env_bytes = p.count("environment state size", data.size(), 1);
  const auto env = p.bytes("environment state", env_bytes);
  c.env.assign(env.begin(), env.end());
  const std::size_t agent_bytes = p.count("agent checkpoint size", data.size(), 1);
  const auto agent = p.bytes("agent checkpoint", agent_bytes);
  p.expect_end("run checkpoint");
  // The agent's checkpoint is whole: its header and its own checksum are checked here, so that
  // `rtmba checkpoint-info` refuses what `--load` would.
  static_cast<void>(checkpoint_info(agent, context + ": agent checkpoint"));
  c.agent.assign(agent.begin(), agent.end());
  return c;
}

void restore(Trial& trial,
             const RunCheckpoint& c,
             const nlohmann::ordered_json& identity,
             const std::string& context) {
  // The preset's name is recorded but not compared: the values it set are, in their own fields
  // (a checkpoint written before presets existed, or with the same values given one by one,
  // resumes).
  const auto without_preset = [](nlohmann::ordered_json j) {
    j.erase("preset");
    j.erase("preset_values");
    return j;
  };
  if (const auto d = first_difference(without_preset(c.identity), without_preset(identity), "")) {
    throw CheckpointError(context + ": it is a checkpoint of another run: " + d->path + " is " +
                          d->in_file + " in the checkpoint but " + d->own +
                          " in this run (resume with the same options)");
  }
  if (c.env_section != trial.env->checkpoint_name()) {
    throw CheckpointError(context + ": environment section is '" + c.env_section +
                          "' in the checkpoint but '" + trial.env->checkpoint_name() +
                          "' in this run");
  }
  // The agent first, then the environment: each loads all or nothing, and a refused load ends
  // the command, which discards the trial.
  trial.agent->restore(c.agent, context);
  BinaryReader r(c.env, context);
  trial.env->load(r);
  r.expect_end("environment state");
}

nlohmann::ordered_json checkpoint_json(const RunCheckpoint& c) {
  const CheckpointInfo agent = checkpoint_info(c.agent);
  nlohmann::ordered_json j = {{"type", "checkpoint"},
                              {"format_version", c.format_version},
                              {"library_version", c.library_version},
                              {"crc32", c.payload_crc},
                              {"trial", c.trial},
                              {"episodes", c.episodes},
                              {"environment", c.env_section},
                              {"agent",
                               {{"format_version", agent.format_version},
                                {"library_version", agent.library_version},
                                {"kind", agent.agent},
                                {"model", agent.model},
                                {"planner", agent.planner},
                                {"num_features", agent.num_features},
                                {"num_actions", agent.num_actions},
                                {"bytes", c.agent.size()}}},
                              {"run", c.identity}};
  return j;
}

}  // namespace rtmba::cli
