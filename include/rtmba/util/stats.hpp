// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Order statistics of latency samples (median, p99, p99.9, max).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace rtmba {

/// @brief Percentiles of a set of samples (seconds, when they are latencies).
struct LatencySummary {
  std::size_t count = 0;
  double p50 = 0.0;
  double p99 = 0.0;
  double p999 = 0.0;
  double max = 0.0;
};

/// @brief The q-quantile (0 <= q <= 1) of `samples` by the nearest-rank method, reordering them.
/// Returns 0 for no samples.
[[nodiscard]] inline double quantile_in_place(std::vector<double>& samples, double q) {
  if (samples.empty()) {
    return 0.0;
  }
  const auto n = samples.size();
  auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(n)));
  rank = std::clamp<std::size_t>(rank, 1, n) - 1;
  std::nth_element(samples.begin(), samples.begin() + static_cast<std::ptrdiff_t>(rank),
                   samples.end());
  return samples[rank];
}

/// @brief p50, p99, p99.9 and max of `samples` (which it reorders).
[[nodiscard]] inline LatencySummary summarize_latencies(std::vector<double>& samples) {
  LatencySummary s;
  s.count = samples.size();
  if (samples.empty()) {
    return s;
  }
  s.max = *std::max_element(samples.begin(), samples.end());
  s.p50 = quantile_in_place(samples, 0.50);
  s.p99 = quantile_in_place(samples, 0.99);
  s.p999 = quantile_in_place(samples, 0.999);
  return s;
}

}  // namespace rtmba
