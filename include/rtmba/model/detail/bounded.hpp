// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief What keeps the learned models bounded (docs/models.md#bounded-models): the largest
/// declared bound a model accepts, the clamping of what it learns into its declared bounds, and
/// the forgetting rule of a model under a `max_experiences` cap.

#include <algorithm>
#include <cstddef>
#include <limits>

namespace rtmba::detail {

/// @brief The largest magnitude a model's declared state bounds and reward range may have: sums
/// and squares of the targets of 2^32 experiences within three times that stay finite.
inline constexpr double kMaxDeclaredMagnitude = 1e100;

/// @brief `x` clamped to the declared interval [lo, hi] widened on each side by its width (at
/// least 1): [lo - w, hi + w], w = max(hi - lo, 1). Values a little outside the declared bounds
/// (a next state just past them) are learned as they are; absurd ones are pulled in, so what a
/// model learns stays within 3 * kMaxDeclaredMagnitude. `clamped` is set if that changed `x`.
[[nodiscard]] inline double clamp_into(double x, double lo, double hi, bool& clamped) {
  const double w = std::max(hi - lo, 1.0);
  const double c = std::clamp(x, lo - w, hi + w);
  clamped = clamped || c != x;
  return c;
}

/// @brief `x` with an overflow to infinity turned into the largest finite value of its sign
/// (what `state + change` gives for a query far outside the bounds).
[[nodiscard]] inline double saturate(double x) {
  return std::clamp(x, std::numeric_limits<double>::lowest(), std::numeric_limits<double>::max());
}

/// @brief A capped model that holds more than its cap forgets down to cap - cap / this.
inline constexpr std::size_t kForgetFraction = 16;

/// @brief How many experiences a model holding `stored` of them, under the cap `max_experiences`
/// (0: no cap), keeps after an update: `stored` while it is within the cap, otherwise
/// max_experiences - max_experiences / kForgetFraction (the newest ones), so a forgetting pass
/// happens at most once every max_experiences / 16 experiences.
[[nodiscard]] constexpr std::size_t experiences_to_keep(std::size_t stored,
                                                        std::size_t max_experiences) {
  if (max_experiences == 0 || stored <= max_experiences) {
    return stored;
  }
  return max_experiences - max_experiences / kForgetFraction;
}

}  // namespace rtmba::detail
