// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief The state size and action count of an agent, taken from its config and checked
/// against (or derived from) its model and planner where they declare them.

#include <concepts>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include <rtmba/types.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba::detail {

/// @brief `T` reports its state size through `int num_features() const`.
template <class T>
concept HasNumFeatures = requires(const T& t) {
  { t.num_features() } -> std::convertible_to<int>;
};

/// @brief `T` reports its action count through `int num_actions() const`.
template <class T>
concept HasNumActions = requires(const T& t) {
  { t.num_actions() } -> std::convertible_to<int>;
};

/// @brief An agent's sizes.
struct PartSizes {
  int num_features = 0;
  int num_actions = 0;
};

/// @brief One size from the config (0: derive) and what the model and planner declare, if they
/// do; throws std::invalid_argument naming both values when two of them disagree. Returns 0
/// when nothing gives a value (the caller's range check then refuses it).
/// @param field "num_features"; @param noun "features".
inline int resolve_size(int configured,
                        std::optional<int> model,
                        std::optional<int> planner,
                        std::string_view field,
                        std::string_view noun,
                        std::string_view who) {
  const auto refuse = [&](const std::string& first, std::string_view part, int value) {
    throw std::invalid_argument(std::string(who) + ": " + first + " but the " + std::string(part) +
                                " has " + std::to_string(value) + " " + std::string(noun));
  };
  if (configured != 0) {
    const std::string first = "config." + std::string(field) + " is " + std::to_string(configured);
    if (model && *model != configured) {
      refuse(first, "model", *model);
    }
    if (planner && *planner != configured) {
      refuse(first, "planner", *planner);
    }
    return configured;
  }
  if (model) {
    if (planner && *planner != *model) {
      refuse("the model has " + std::to_string(*model) + " " + std::string(noun), "planner",
             *planner);
    }
    return *model;
  }
  return planner.value_or(0);
}

/// @brief The agent's sizes: `features`/`actions` from its config (0: derive from the parts),
/// checked against the model's and the planner's num_features()/num_actions() where declared,
/// then against the limits (features in [1, kMaxFeatures], at least one action).
/// @throws std::invalid_argument if two of them disagree, naming both values, or if a size is
/// out of range.
template <class M, class P>
PartSizes derive_sizes(
    int features, int actions, const M& model, const P& planner, std::string_view who) {
  std::optional<int> model_features, planner_features, model_actions, planner_actions;
  if constexpr (HasNumFeatures<M>) {
    model_features = static_cast<int>(model.num_features());
  }
  if constexpr (HasNumFeatures<P>) {
    planner_features = static_cast<int>(planner.num_features());
  }
  if constexpr (HasNumActions<M>) {
    model_actions = static_cast<int>(model.num_actions());
  }
  if constexpr (HasNumActions<P>) {
    planner_actions = static_cast<int>(planner.num_actions());
  }
  const PartSizes sizes{
      resolve_size(features, model_features, planner_features, "num_features", "features", who),
      resolve_size(actions, model_actions, planner_actions, "num_actions", "actions", who)};
  check_range(sizes.num_features, 1, kMaxFeatures, "num_features", who);
  if (sizes.num_actions < 1) {
    throw std::invalid_argument(std::string(who) + ": num_actions is " +
                                std::to_string(sizes.num_actions) + ", expected at least 1");
  }
  return sizes;
}

}  // namespace rtmba::detail
