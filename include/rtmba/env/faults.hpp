// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief The sensor faults of a real robot over any Environment: Gaussian sensor noise, an
/// observation delay of k ticks and dropped readings (docs/faults.md). The fourth fault, jitter
/// of the control period, belongs to the clock (BasicRealTime::set_period_jitter).

#include <cmath>
#include <cstdint>
#include <deque>
#include <numbers>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>

namespace rtmba {

/// @brief The sensor faults Faulty adds; all off by default.
struct FaultConfig {
  /// Gaussian noise on each feature, its standard deviation as a fraction of the feature's range
  /// (bounds().max - bounds().min), within limits::kSensorNoise; ignored if `noise_sigma` is set.
  double noise_fraction = 0.0;
  /// Per-feature standard deviations of the noise (one per feature, each finite and >= 0); empty:
  /// `noise_fraction` of each range.
  std::vector<double> noise_sigma{};
  /// The agent sees the reading of `delay` ticks ago (limits::kObservationDelay).
  int delay = 0;
  /// Probability that a tick's reading is lost: the agent sees the last reading again
  /// (limits::kDropRate).
  double drop_rate = 0.0;
  /// The faults' seed; the noise draws from derive_seed(seed, kNoiseStream), the drops from
  /// derive_seed(seed, kDropStream), so each fault has a stream of its own.
  std::uint64_t seed = 0;

  static constexpr std::uint64_t kNoiseStream = 0;  ///< the noise's stream of `seed`
  static constexpr std::uint64_t kDropStream = 1;   ///< the drops' stream of `seed`

  /// @brief Whether any fault is on.
  [[nodiscard]] bool any() const {
    return noise_fraction > 0.0 || !noise_sigma.empty() || delay > 0 || drop_rate > 0.0;
  }
};

/// @brief A standard normal draw by the Box-Muller transform (written out, as every draw of
/// rtmba/util/random.hpp, so a seed gives the same numbers on every platform).
[[nodiscard]] inline double standard_normal(Rng& rng) {
  const double u1 = 1.0 - uniform01(rng);  // in (0, 1]: log(u1) is finite
  const double u2 = uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

/// @brief `E` as a robot's sensors report it: the agent sees the true sensation `delay` ticks
/// late, with Gaussian noise (clamped to bounds(), where a real sensor saturates), and each
/// tick's reading is lost with probability `drop_rate`, in which case the agent sees its last
/// reading again. Rewards, terminal(), actions and the seed experiences are the true ones: the
/// faults are in what the agent observes, not in the world.
///
/// Per tick, after the inner apply(): the true sensation enters the delay line; the reading is
/// the one `delay` ticks old (at the start of an episode, the start state); noise is drawn for
/// every feature on every tick (so the noise stream does not depend on the drops); then a drop is
/// drawn, and a dropped reading leaves sensation() as it was and counts in dropped_readings().
/// The first reading of an episode (after reset()) is never dropped: there is nothing to hold.
/// Rather than an extra state feature, a drop is flagged by the counter, which the runner records
/// per episode (EpisodeRecord::dropped_readings), so the agent learns in the state space of `E`.
///
/// With every fault off the wrapper draws nothing and sensation() is the inner one.
///
/// @par Thread safety
/// Single-thread, as every Environment.
///
/// @code
/// Faulty env(MountainCar(mc), FaultConfig{.noise_fraction = 0.01, .delay = 2, .drop_rate = 0.05,
///                                         .seed = 7});
/// auto records = run_episodes(env, agent, RunnerConfig{.episodes = 100});
/// std::uint64_t lost = *records[0].dropped_readings;
/// @endcode
template <Environment E>
class Faulty {
 public:
  /// @brief Wraps `env` (at the start of an episode) with the faults of `cfg`.
  /// @throws std::invalid_argument if a setting is outside its limit, or noise_sigma has another
  /// size than the features or a negative or non-finite entry.
  Faulty(E env, FaultConfig cfg)
      : env_(std::move(env)),
        cfg_(std::move(cfg)),
        bounds_(env_.bounds()),
        noise_rng_(make_rng(cfg_.seed, FaultConfig::kNoiseStream)),
        drop_rng_(make_rng(cfg_.seed, FaultConfig::kDropStream)) {
    detail::check_limit(cfg_.noise_fraction, limits::kSensorNoise, "noise_fraction", "Faulty");
    detail::check_limit(cfg_.delay, limits::kObservationDelay, "delay", "Faulty");
    detail::check_limit(cfg_.drop_rate, limits::kDropRate, "drop_rate", "Faulty");
    const FeatureBounds& b = bounds_;
    const auto n = static_cast<std::size_t>(b.num_features());
    if (!cfg_.noise_sigma.empty() && cfg_.noise_sigma.size() != n) {
      throw std::invalid_argument("Faulty: noise_sigma has " +
                                  std::to_string(cfg_.noise_sigma.size()) +
                                  " entries, expected one per feature: " + std::to_string(n));
    }
    sigma_.assign(n, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      const auto f = static_cast<State::Index>(i);
      if (cfg_.noise_sigma.empty()) {
        sigma_[i] = cfg_.noise_fraction * (b.max[f] - b.min[f]);
      } else {
        const double s = cfg_.noise_sigma[i];
        if (!std::isfinite(s) || s < 0.0) {
          throw std::invalid_argument("Faulty: noise_sigma[" + std::to_string(i) + "] is " +
                                      format_number(s) + ", expected a finite value >= 0");
        }
        sigma_[i] = s;
      }
      noisy_ = noisy_ || sigma_[i] > 0.0;
    }
    restart();
  }

  /// @brief What the agent sees: the delayed, noisy reading, or the last one if this tick's was
  /// dropped.
  [[nodiscard]] const State& sensation() const { return seen_; }

  /// @brief Applies `a` to the world and reads the sensors. @throws as E::apply.
  double apply(Action a) {
    const double r = env_.apply(a);
    read(env_.sensation(), true);
    return r;
  }

  /// @brief Whether the (true) episode has ended.
  [[nodiscard]] bool terminal() const { return env_.terminal(); }

  /// @brief Starts a new episode: the delay line is refilled with the start state.
  void reset() {
    env_.reset();
    restart();
  }

  [[nodiscard]] int num_actions() const { return env_.num_actions(); }

  [[nodiscard]] FeatureBounds bounds() const { return env_.bounds(); }

  [[nodiscard]] RewardRange reward_range() const { return env_.reward_range(); }

  [[nodiscard]] int max_steps() const { return env_.max_steps(); }

  /// @brief The inner seed experiences, fault-free (they are the transitions a designer gives
  /// the agent, not readings); leaves the environment reset.
  std::vector<Experience> seed_experiences() {
    std::vector<Experience> seeds = env_.seed_experiences();
    restart();
    return seeds;
  }

  /// @brief The inner environment's held action (rtmba::held_action).
  [[nodiscard]] Action held_action(Action last) const { return rtmba::held_action(env_, last); }

  /// @brief The inner environment's idle action (rtmba::idle_action).
  [[nodiscard]] Action idle_action() const { return rtmba::idle_action(env_); }

  /// @brief The inner environment's planning grid, where it has one.
  template <class... Args>
  [[nodiscard]] auto state_space(Args... args) const requires requires(const E& e) {
    e.state_space(args...);
  }

  { return env_.state_space(args...); }

  /// @brief The inner environment's own planning grid, where it is a wrapper that has one (an
  /// AnyEnvironment).
  [[nodiscard]] decltype(auto) own_grid() const requires requires(const E& e) { e.own_grid(); }

  { return env_.own_grid(); }

  /// @brief The readings lost so far, over every episode.
  [[nodiscard]] std::uint64_t dropped_readings() const { return dropped_; }

  /// @brief The faults.
  [[nodiscard]] const FaultConfig& config() const { return cfg_; }

  /// @brief The environment inside.
  [[nodiscard]] const E& inner() const { return env_; }

  /// @brief The name of save()'s section in a checkpoint: "Faults+" and the inner one's, empty if
  /// the inner environment cannot be checkpointed.
  [[nodiscard]] std::string checkpoint_name() const {
    const std::string inner = inner_checkpoint_name();
    return inner.empty() ? std::string{} : "Faults+" + inner;
  }

  /// @brief Writes the faults (compared by load()), their generators, the delay line, the
  /// reading seen and the drop count, then the inner environment's state.
  /// @throws std::logic_error if the inner environment cannot be checkpointed.
  void save(BinaryWriter& w) const {
    if constexpr (!requires(const E& e) { e.save(w); }) {
      throw std::logic_error("Faulty::save: the environment inside cannot be checkpointed");
    }
    w.f64(cfg_.noise_fraction);
    w.size(sigma_.size());
    for (const double s : sigma_) {
      w.f64(s);
    }
    w.i64(cfg_.delay);
    w.f64(cfg_.drop_rate);
    w.u64(cfg_.seed);
    write_rng(w, noise_rng_);
    write_rng(w, drop_rng_);
    w.size(line_.size());
    for (const State& s : line_) {
      write_state(w, s);
    }
    write_state(w, seen_);
    w.u64(dropped_);
    if constexpr (requires(const E& e) { e.save(w); }) {
      env_.save(w);
    }
  }

  /// @brief Reads what save() wrote; all or nothing if the inner load is (the faults' part is
  /// read and checked before the inner load, and taken after it).
  /// @throws CheckpointError if a fault setting differs from this one's (naming both values) or
  /// a state has another size than the features; std::logic_error if the inner environment
  /// cannot be checkpointed.
  void load(BinaryReader& r) {
    if constexpr (requires(E & e) { e.load(r); }) {
      const auto same = [&](const char* what, double in_file, double own) {
        if (in_file != own) {
          r.fail(std::string("Faults ") + what + " is " + format_number(in_file) +
                 " in the checkpoint but " + format_number(own) +
                 " in the environment it is loaded into");
        }
      };
      same("noise_fraction", r.finite("Faults noise_fraction"), cfg_.noise_fraction);
      const std::size_t n = r.count("Faults noise sigma", sigma_.size(), sizeof(double));
      if (n != sigma_.size()) {
        r.fail("Faults noise sigma has " + std::to_string(n) + " features, expected " +
               std::to_string(sigma_.size()));
      }
      for (const double s : sigma_) {
        same("noise sigma", r.finite("Faults noise sigma"), s);
      }
      same("delay", static_cast<double>(r.i64("Faults delay")), cfg_.delay);
      same("drop_rate", r.finite("Faults drop_rate"), cfg_.drop_rate);
      const std::uint64_t seed = r.u64("Faults seed");
      if (seed != cfg_.seed) {
        r.fail("Faults seed is " + std::to_string(seed) + " in the checkpoint but " +
               std::to_string(cfg_.seed) + " in the environment it is loaded into");
      }
      Rng noise = read_rng(r, "Faults noise generator");
      Rng drop = read_rng(r, "Faults drop generator");
      const auto length = static_cast<std::uint64_t>(cfg_.delay) + 1;
      const std::size_t m = r.count("Faults delay line", length, sizeof(double));
      if (m != length) {
        r.fail("Faults delay line holds " + std::to_string(m) + " readings, expected the delay " +
               "plus one: " + std::to_string(length));
      }
      std::deque<State> line;
      for (std::size_t i = 0; i < m; ++i) {
        line.push_back(read_state(r));
      }
      State seen = read_state(r);
      const std::uint64_t dropped = r.u64("Faults dropped readings");
      env_.load(r);
      noise_rng_ = noise;
      drop_rng_ = drop;
      line_ = std::move(line);
      seen_ = std::move(seen);
      dropped_ = dropped;
    } else {
      static_cast<void>(r);
      throw std::logic_error("Faulty::load: the environment inside cannot be checkpointed");
    }
  }

 private:
  [[nodiscard]] std::string inner_checkpoint_name() const {
    if constexpr (requires { E::kCheckpointName; }) {
      return std::string(E::kCheckpointName);
    } else if constexpr (requires(const E& e) {
                           { e.checkpoint_name() } -> std::convertible_to<std::string>;
                         }) {
      return env_.checkpoint_name();
    } else {
      return {};
    }
  }

  static void write_state(BinaryWriter& w, const State& s) {
    w.size(static_cast<std::size_t>(s.size()));
    for (const double x : s) {
      w.f64(x);
    }
  }

  [[nodiscard]] State read_state(BinaryReader& r) const {
    const std::size_t n = r.count("Faults reading", sigma_.size(), sizeof(double));
    if (n != sigma_.size()) {
      r.fail("Faults reading has " + std::to_string(n) + " features, expected " +
             std::to_string(sigma_.size()));
    }
    State s(static_cast<State::Index>(n));
    for (double& x : s) {
      x = r.finite("Faults reading");
    }
    return s;
  }

  // The start of an episode: the delay line holds the start state, whose reading is never
  // dropped.
  void restart() {
    line_.clear();
    read(env_.sensation(), false);
  }

  // One tick's reading of the true sensation `s`.
  void read(State s, bool may_drop) {
    if (line_.empty()) {
      line_.assign(static_cast<std::size_t>(cfg_.delay) + 1, s);
    } else {
      line_.push_back(std::move(s));
      line_.pop_front();
    }
    State reading = line_.front();
    if (noisy_) {
      const FeatureBounds& b = bounds_;
      for (State::Index i = 0; i < reading.size(); ++i) {
        const double x =
            reading[i] + sigma_[static_cast<std::size_t>(i)] * standard_normal(noise_rng_);
        reading[i] = x < b.min[i] ? b.min[i] : (x > b.max[i] ? b.max[i] : x);
      }
    }
    if (cfg_.drop_rate > 0.0 && bernoulli(drop_rng_, cfg_.drop_rate) && may_drop) {
      ++dropped_;
      return;
    }
    seen_ = std::move(reading);
  }

  E env_;
  FaultConfig cfg_;
  FeatureBounds bounds_;       // env_.bounds(), where noisy readings are clamped
  std::vector<double> sigma_;  // the noise's standard deviation per feature
  bool noisy_ = false;         // some sigma_ > 0
  Rng noise_rng_;
  Rng drop_rng_;
  std::deque<State> line_;  // the last delay + 1 true sensations, oldest first
  State seen_;              // what the agent sees
  std::uint64_t dropped_ = 0;
};

}  // namespace rtmba
