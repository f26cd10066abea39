// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Order statistics of latency samples (median, p99, p99.9, max).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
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

/// @brief The latencies of one episode in bounded memory: every sample up to `capacity`, then a
/// uniform sample of that many of them (reservoir sampling, Vitter's algorithm R, with a fixed
/// seed so two runs of the same samples agree), so an episode that never ends (a continuing task)
/// keeps a constant footprint. The count and the maximum are always exact.
///
/// @par Thread safety
/// Single-thread.
class LatencyLog {
 public:
  static constexpr std::size_t kDefaultCapacity = std::size_t{1} << 20;  ///< 8 MiB of samples

  /// @brief A log keeping at most `capacity` samples (at least 1).
  explicit LatencyLog(std::size_t capacity = kDefaultCapacity)
      : capacity_(std::max<std::size_t>(capacity, 1)) {}

  /// @brief Empties the log, keeping its storage.
  void clear() {
    samples_.clear();
    count_ = 0;
    max_ = 0.0;
    state_ = kSeed;
  }

  /// @brief Records one sample.
  void add(double x) {
    ++count_;
    max_ = count_ == 1 ? x : std::max(max_, x);
    if (samples_.size() < capacity_) {
      samples_.push_back(x);
      return;
    }
    // Keep the new sample with probability capacity / count, in a uniformly chosen slot.
    const std::uint64_t j = next() % count_;
    if (j < capacity_) {
      samples_[static_cast<std::size_t>(j)] = x;
    }
  }

  /// @brief The samples' summary: exact count and max; percentiles of the samples kept (all of
  /// them while count <= capacity). Reorders the kept samples.
  [[nodiscard]] LatencySummary summarize() {
    LatencySummary s = summarize_latencies(samples_);
    s.count = static_cast<std::size_t>(count_);
    s.max = max_;
    return s;
  }

  /// @brief How many samples were added since the last clear().
  [[nodiscard]] std::uint64_t count() const { return count_; }

 private:
  static constexpr std::uint64_t kSeed = 0x9E3779B97F4A7C15ULL;

  // splitmix64: a fixed, cheap stream; the choice of slots does not touch any experiment's seeds.
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31U);
  }

  std::size_t capacity_;
  std::vector<double> samples_;
  std::uint64_t count_ = 0;
  double max_ = 0.0;
  std::uint64_t state_ = kSeed;
};

}  // namespace rtmba
