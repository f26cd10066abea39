// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief The random number generator and seeding scheme of every stochastic component.
///
/// One experiment seed derives one independent stream per component (each tree, each thread,
/// the environment...) with `derive_seed(seed, stream)`. The draws below are written out by hand
/// rather than through `std::uniform_*_distribution`, whose algorithms differ between standard
/// libraries, so a seed gives the same run on every platform. Unlike the reference's generator
/// (docs/reference.md#random-numbers) `uniform01` is in [0, 1) and `uniform_index(n)` in [0, n):
/// never out of range.

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

namespace rtmba {

/// @brief The generator every component uses: 64-bit Mersenne Twister (fully specified by the
/// standard, so its sequence is the same everywhere).
using Rng = std::mt19937_64;

/// @brief SplitMix64 finalizer: a bijective 64-bit mix with good avalanche.
[[nodiscard]] constexpr std::uint64_t splitmix64(std::uint64_t x) noexcept {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30U)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27U)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31U);
}

/// @brief The seed of sub-stream `stream` of `seed`: distinct streams give unrelated sequences.
[[nodiscard]] constexpr std::uint64_t derive_seed(std::uint64_t seed,
                                                  std::uint64_t stream) noexcept {
  return splitmix64(splitmix64(seed) ^ splitmix64(stream + 0x632be59bd9b4e019ULL));
}

/// @brief A generator for sub-stream `stream` of `seed`.
[[nodiscard]] inline Rng make_rng(std::uint64_t seed, std::uint64_t stream = 0) {
  return Rng(derive_seed(seed, stream));
}

/// @brief A double uniform in [0, 1) from the top 53 bits of one draw.
[[nodiscard]] inline double uniform01(Rng& rng) {
  return static_cast<double>(rng() >> 11U) * 0x1.0p-53;
}

/// @brief A double uniform in [lo, hi) (hi itself is never returned when lo < hi).
[[nodiscard]] inline double uniform(Rng& rng, double lo, double hi) {
  const double x = lo + (hi - lo) * uniform01(rng);
  return x < hi ? x : std::nextafter(hi, lo);
}

namespace detail {
__extension__ using Uint128 =
    unsigned __int128;  // g++/clang builtin; __extension__ silences -Wpedantic
}  // namespace detail

/// @brief An index uniform in [0, n), by Lemire's multiply-and-reject method (unbiased).
/// @throws std::invalid_argument if n == 0.
[[nodiscard]] inline std::uint64_t uniform_index(Rng& rng, std::uint64_t n) {
  if (n == 0) {
    throw std::invalid_argument("uniform_index: n must be at least 1, got 0");
  }
  detail::Uint128 m = static_cast<detail::Uint128>(rng()) * n;
  auto low = static_cast<std::uint64_t>(m);
  if (low < n) {
    const std::uint64_t threshold = (0 - n) % n;
    while (low < threshold) {
      m = static_cast<detail::Uint128>(rng()) * n;
      low = static_cast<std::uint64_t>(m);
    }
  }
  return static_cast<std::uint64_t>(m >> 64U);
}

/// @brief An integer uniform in [lo, hi], both inclusive.
[[nodiscard]] inline std::int64_t uniform_int(Rng& rng, std::int64_t lo, std::int64_t hi) {
  if (hi < lo) {
    throw std::invalid_argument("uniform_int: hi (" + std::to_string(hi) + ") < lo (" +
                                std::to_string(lo) + ")");
  }
  const auto span = static_cast<std::uint64_t>(hi - lo) + 1U;
  return lo + static_cast<std::int64_t>(uniform_index(rng, span));
}

/// @brief true with probability p.
[[nodiscard]] inline bool bernoulli(Rng& rng, double p) {
  return uniform01(rng) < p;
}

}  // namespace rtmba
