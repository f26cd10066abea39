// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief The checkpoint record of one Experience (docs/checkpoints.md): written and read by
/// every part that saves experiences (ExperienceMemory, ThreadedRTMBA's update list).

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>

namespace rtmba {

/// @brief The fewest bytes one experience record of `features` features takes (a terminal one
/// without a next state), for BinaryReader::count().
[[nodiscard]] constexpr std::size_t experience_min_bytes(int features) {
  return static_cast<std::size_t>(features) * sizeof(double) + sizeof(std::int32_t) +
         sizeof(double) + 2;
}

/// @brief Writes one experience: the state, action, reward, terminal flag, whether a next state
/// follows, and the next state if it has one.
inline void write_experience(BinaryWriter& w, const Experience& e) {
  write_state(w, e.state);
  w.i32(e.action);
  w.f64(e.reward);
  w.boolean(e.terminal);
  w.boolean(e.next.size() != 0);
  if (e.next.size() != 0) {
    write_state(w, e.next);
  }
}

/// @brief Reads the experience `index` that write_experience() wrote; `what` names it in
/// messages ("experience", "queued experience"). Refuses an action outside [0, actions), a
/// non-finite feature or reward, and a non-terminal experience without a next state.
/// @throws CheckpointError naming the field, its value and the limit.
inline Experience read_experience(
    BinaryReader& r, int features, int actions, std::string_view what, std::size_t index) {
  const std::string w(what);
  Experience e;
  e.state = read_state(r, features, w + " state");
  e.action = r.i32_in(w + " action", 0, actions - 1);
  e.reward = r.finite(w + " reward");
  e.terminal = r.boolean(w + " terminal");
  const bool has_next = r.boolean(w + " has next");
  if (!has_next && !e.terminal) {
    r.fail(w + " " + std::to_string(index) + " is not terminal but has no next state");
  }
  if (has_next) {
    e.next = read_state(r, features, w + " next state");
  }
  return e;
}

}  // namespace rtmba
