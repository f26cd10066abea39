// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Input checks shared by environments, models, planners and agents. Each throws an
/// exception whose message names the offending value and the limit it broke.

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

#include <rtmba/types.hpp>
#include <rtmba/util/limits.hpp>

namespace rtmba::detail {

/// @brief Throws std::invalid_argument unless `s` has `features` finite coefficients.
/// @param where the caller's name, put first in the message ("RandomForest::update").
inline void check_state(const State& s, int features, std::string_view where) {
  if (s.size() != features) {
    throw std::invalid_argument(std::string(where) + ": state has " + std::to_string(s.size()) +
                                " features, expected " + std::to_string(features));
  }
  for (int i = 0; i < s.size(); ++i) {
    if (!std::isfinite(s[i])) {
      std::ostringstream os;
      os << where << ": state feature " << i << " is " << s[i] << ", expected a finite number";
      throw std::invalid_argument(os.str());
    }
  }
}

/// @brief Throws std::out_of_range unless 0 <= a < num_actions.
inline void check_action(Action a, int num_actions, std::string_view where) {
  if (a < 0 || a >= num_actions) {
    throw std::out_of_range(std::string(where) + ": action " + std::to_string(a) +
                            " is outside [0, " + std::to_string(num_actions) + ")");
  }
}

/// @brief Throws std::invalid_argument unless `x` is finite.
inline void check_finite(double x, std::string_view what, std::string_view where) {
  if (!std::isfinite(x)) {
    std::ostringstream os;
    os << where << ": " << what << " is " << x << ", expected a finite number";
    throw std::invalid_argument(os.str());
  }
}

/// @brief Throws std::invalid_argument unless lo <= x <= hi, with the message of
/// detail::check_limit ("<where>: <what> is <x>, expected a value in [lo, hi]"). Named limits
/// live in rtmba/util/limits.hpp; this is for limits that depend on other settings.
inline void check_range(
    double x, double lo, double hi, std::string_view what, std::string_view where) {
  check_limit<double>(x, Limit<double>{lo, hi}, what, where);
}

/// @brief Checks every field of an experience (both states, the action and the reward).
inline void check_experience(const Experience& e,
                             int features,
                             int num_actions,
                             std::string_view where) {
  check_state(e.state, features, where);
  check_action(e.action, num_actions, where);
  check_finite(e.reward, "reward", where);
  if (!e.terminal || e.next.size() != 0) {
    check_state(e.next, features, where);
  }
}

}  // namespace rtmba::detail
