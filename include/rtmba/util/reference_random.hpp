// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief The reference implementation's generator, and EnvRandom: the generator of an
/// environment, either rtmba's stream (the default) or the reference's, so that a run with the
/// reference's seed sees the reference's episodes (docs/reference.md#random-numbers).

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>

#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/random.hpp>

namespace rtmba {

/// @brief The generator of the reference implementation of Hester, Quinlan & Stone (ICRA 2012),
/// draw for draw (docs/reference.md#random-numbers): a Park–Miller linear congruential generator
/// (A = 69621, M = 2^31 - 1, by Schrage's method) behind a 32-entry Bays–Durham shuffle table,
/// with its draws computed in single precision as the reference computes them.
///
/// The reference's runner seeds it with `1 + seed`. One difference on purpose: where the
/// reference's single-precision draw rounds to exactly 1 (internal states within about 64 of
/// 2^31 - 1), uniform_discrete(i, j) returns j, not j + 1 (an index past the end).
///
/// @par Thread safety
/// Single-thread (the reference locks a mutex per draw; an environment's generator is its own).
class ReferenceRandom {
 public:
  static constexpr std::int64_t kM = 0x7fffffff;  ///< 2^31 - 1
  static constexpr std::int64_t kA = 69621;       ///< multiplier
  static constexpr std::int64_t kQ = 30845;       ///< Schrage's M / A
  static constexpr std::int64_t kR = 23902;       ///< Schrage's M % A
  static constexpr int kTableSize = 32;           ///< the shuffle table's length
  static constexpr std::int64_t kDiv = 1 + (kM - 1) / kTableSize;

  /// @brief Seeds the generator as the reference's `Random(seed)` does: 8 warm-up steps, then
  /// the table.
  /// @throws std::invalid_argument if seed is 0 or 2^31 - 1 or more, or negative (states the
  /// generator cannot leave or reach).
  explicit ReferenceRandom(std::int64_t seed = 1) : seed_(seed) {
    if (seed <= 0 || seed >= kM) {
      throw std::invalid_argument("ReferenceRandom: seed is " + std::to_string(seed) +
                                  ", expected 1 to 2147483646");
    }
    for (int i = kTableSize + 7; i >= 0; --i) {
      step();
      if (i < kTableSize) {
        table_[static_cast<std::size_t>(i)] = seed_;
      }
    }
    next_ = table_[0];
  }

  /// @brief The reference's `_u()`: a single-precision uniform in [0, 1] (1 itself about once
  /// in 3e7 draws, the reference's rounding).
  float u() {
    step();
    const auto index = static_cast<std::size_t>(next_ / kDiv);
    next_ = table_[index];
    table_[index] = seed_;
    return static_cast<float>(next_) * kScale;
  }

  /// @brief The reference's `uniform(lo, hi)`: `lo + (hi - lo) u` in single precision.
  float uniform(float lo, float hi) { return lo + (hi - lo) * u(); }

  /// @brief The reference's `uniformDiscrete(i, j)`: `i + int((j - i + 1) u)`, both ends
  /// included (j + 1, where the reference would return it, becomes j).
  int uniform_discrete(int i, int j) {
    const int x = i + static_cast<int>(static_cast<float>(j - i + 1) * u());
    return x > j ? j : x;
  }

  /// @brief The reference's `bernoulli(p)`: `u < p`.
  bool bernoulli(float p) { return u() < p; }

  /// @brief Writes the generator's whole state.
  void save(BinaryWriter& w) const {
    w.i64(seed_);
    w.i64(next_);
    for (const std::int64_t x : table_) {
      w.i64(x);
    }
  }

  /// @brief Reads what save() wrote. @throws CheckpointError if a value is outside [1, 2^31 - 2]
  /// (the generator's states), naming it.
  static ReferenceRandom read(BinaryReader& r, std::string_view what) {
    ReferenceRandom g;
    const std::string w(what);
    g.seed_ = r.i64_in(w + " state", 1, kM - 1);
    g.next_ = r.i64_in(w + " next", 1, kM - 1);
    for (std::int64_t& x : g.table_) {
      x = r.i64_in(w + " table entry", 1, kM - 1);
    }
    return g;
  }

  friend bool operator==(const ReferenceRandom&, const ReferenceRandom&) = default;

 private:
  static constexpr float kScale = static_cast<float>(1.0 / static_cast<double>(kM));

  void step() {
    const std::int64_t k = seed_ / kQ;
    seed_ = kA * (seed_ - k * kQ) - k * kR;
    if (seed_ < 0) {
      seed_ += kM;
    }
  }

  std::int64_t seed_;
  std::int64_t next_ = 0;
  std::array<std::int64_t, kTableSize> table_{};
};

/// @brief Which generator an environment draws from.
enum class EnvRng {
  kRtmba,      ///< rtmba's stream (util/random.hpp): draws in [0, 1), double precision
  kReference,  ///< the reference's generator seeded 1 + seed, draw for draw
};

/// @brief The generator of an environment: rtmba's stream of the environment's seed, or the
/// reference's generator seeded `1 + seed` (its runner's seeding), behind one set of draws. The
/// environments ported from the reference draw through it in the reference's order, so that
/// with EnvRng::kReference and the reference's `--seed` an episode is the reference's.
///
/// @par Thread safety
/// Single-thread.
class EnvRandom {
 public:
  /// @brief The generator `kind` for `seed`.
  /// @throws std::invalid_argument for kReference if 1 + seed is outside [1, 2^31 - 2].
  EnvRandom(EnvRng kind, std::uint64_t seed) : gen_(make(kind, seed)) {}

  /// @brief Which generator this is.
  [[nodiscard]] EnvRng kind() const {
    return std::holds_alternative<Rng>(gen_) ? EnvRng::kRtmba : EnvRng::kReference;
  }

  /// @brief Uniform in [lo, hi) (the reference's draw can reach hi, once in about 3e7).
  double uniform(double lo, double hi) {
    if (auto* g = std::get_if<ReferenceRandom>(&gen_)) {
      return g->uniform(static_cast<float>(lo), static_cast<float>(hi));
    }
    return rtmba::uniform(std::get<Rng>(gen_), lo, hi);
  }

  /// @brief An integer uniform in [lo, hi], both ends included.
  int uniform_discrete(int lo, int hi) {
    if (auto* g = std::get_if<ReferenceRandom>(&gen_)) {
      return g->uniform_discrete(lo, hi);
    }
    return static_cast<int>(uniform_int(std::get<Rng>(gen_), lo, hi));
  }

  /// @brief true with probability p.
  bool bernoulli(double p) {
    if (auto* g = std::get_if<ReferenceRandom>(&gen_)) {
      return g->bernoulli(static_cast<float>(p));
    }
    return rtmba::bernoulli(std::get<Rng>(gen_), p);
  }

  /// @brief Writes which generator this is and its state.
  void save(BinaryWriter& w) const {
    w.boolean(kind() == EnvRng::kReference);
    if (const auto* g = std::get_if<ReferenceRandom>(&gen_)) {
      g->save(w);
    } else {
      write_rng(w, std::get<Rng>(gen_));
    }
  }

  /// @brief Reads what save() wrote into a generator of the same kind; all or nothing.
  /// @throws CheckpointError if the checkpoint holds the other kind (naming both) or a bad state.
  void load(BinaryReader& r, std::string_view what) {
    const std::string w(what);
    const bool reference = r.boolean(w + " kind");
    if (reference != (kind() == EnvRng::kReference)) {
      r.fail(w + " is the " + (reference ? "reference's" : "rtmba") +
             " generator in the checkpoint but the " + (reference ? "rtmba" : "reference's") +
             " one in the environment it is loaded into");
    }
    if (reference) {
      gen_ = ReferenceRandom::read(r, what);
    } else {
      gen_ = read_rng(r, what);
    }
  }

 private:
  static std::variant<Rng, ReferenceRandom> make(EnvRng kind, std::uint64_t seed) {
    if (kind == EnvRng::kReference) {
      if (seed >= static_cast<std::uint64_t>(ReferenceRandom::kM - 1)) {
        throw std::invalid_argument(
            "EnvRandom: the reference's generator takes 1 + seed with seed "
            "0 to 2147483645, got " +
            std::to_string(seed));
      }
      return ReferenceRandom(static_cast<std::int64_t>(seed) + 1);
    }
    return make_rng(seed);
  }

  std::variant<Rng, ReferenceRandom> gen_;
};

}  // namespace rtmba
