// SPDX-License-Identifier: MIT
// The names of `--explore`, one per ExploreMode (the reference's spellings), read both ways: by
// the model-based families when they parse the option and by the presets when they write it.
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <rtmba/agent/texplore.hpp>

namespace rtmba::cli {

inline constexpr std::array<std::pair<std::string_view, ExploreMode>, 4> kExploreNames{{
    {"greedy", ExploreMode::kGreedy},
    {"epsilongreedy", ExploreMode::kEpsilonGreedy},
    {"unknown", ExploreMode::kUnknown},
    {"variancenovelty", ExploreMode::kVarianceNovelty},
}};

/// The mode of an `--explore` name.
/// @throws std::logic_error if it names none (the option's choices are these names, so the
/// parser has refused it before).
[[nodiscard]] inline ExploreMode explore_mode(std::string_view name) {
  for (const auto& [n, mode] : kExploreNames) {
    if (n == name) {
      return mode;
    }
  }
  throw std::logic_error("--explore " + std::string(name) + ": not an exploration mode");
}

/// The `--explore` name of a mode.
[[nodiscard]] inline std::string explore_name(ExploreMode mode) {
  for (const auto& [name, m] : kExploreNames) {
    if (m == mode) {
      return std::string(name);
    }
  }
  throw std::logic_error("ExploreMode " + std::to_string(static_cast<int>(mode)) +
                         ": not in kExploreNames");
}

/// The names, in the table's order (the option's choices).
[[nodiscard]] inline std::vector<std::string> explore_names() {
  std::vector<std::string> out;
  out.reserve(kExploreNames.size());
  for (const auto& entry : kExploreNames) {
    out.emplace_back(entry.first);
  }
  return out;
}

}  // namespace rtmba::cli
