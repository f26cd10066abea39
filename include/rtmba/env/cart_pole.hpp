// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief CartPole: balancing a pole on a cart (docs/reference.md#cart-pole), deterministic or
/// with force noise, computed in single precision as the reference computes it.

#include <cmath>
#include <cstdint>
#include <numbers>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/reference_random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Options of CartPole.
struct CartPoleConfig {
  /// @brief Force noise U(-5, 5) N on every push and a random start (the reference's
  /// `--stochastic`, its runner's default). false: no noise and the start (0, 0, 0, 0).
  bool stochastic = false;
  /// @brief The episode cap of the experiment protocol (the reference runner's 1000).
  int max_steps = 1000;
  /// @brief Which generator the start states and the noise draw from.
  EnvRng rng = EnvRng::kRtmba;
  /// @brief Seed of the environment's own generator.
  std::uint64_t seed = 1;
};

/// @brief Cart-pole exactly as the reference implementation of Hester, Quinlan & Stone
/// (ICRA 2012) simulates it (docs/reference.md#cart-pole): the classic Barto, Sutton & Anderson
/// dynamics, one Euler step of 0.02 s per action, in single precision.
///
/// State [cart position, cart velocity, pole angle, pole angular velocity]; actions 0 = push
/// left (-10 N), 1 = push right (+10 N). The reward is 1 per step that does not end the episode
/// and 0 on the step that does; the episode ends when |angle| > 12 degrees or |position| > 2.4.
///
/// @par Thread safety
/// Single-thread.
///
/// @code
/// CartPole env({.stochastic = true, .seed = 7});
/// while (!env.terminal()) env.apply(env.sensation()[2] > 0 ? 1 : 0);
/// @endcode
class CartPole {
 public:
  static constexpr int kNumActions = 2;                              ///< push left, push right
  static constexpr Action kLeft = 0;                                 ///< push with -kForce
  static constexpr Action kRight = 1;                                ///< push with +kForce
  static constexpr float kGravity = 9.8F;                            ///< m/s^2
  static constexpr float kCartMass = 1.0F;                           ///< kg
  static constexpr float kPoleMass = 0.1F;                           ///< kg
  static constexpr float kTotalMass = kPoleMass + kCartMass;         ///< in single precision
  static constexpr float kHalfLength = 0.5F;                         ///< half the pole's length, m
  static constexpr float kPoleMassLength = kPoleMass * kHalfLength;  ///< in single precision
  static constexpr float kForce = 10.0F;                             ///< N per push
  static constexpr float kTau = 0.02F;                               ///< seconds per step
  static constexpr float kFourThirds = static_cast<float>(4.0 / 3.0);  ///< the reference's
  /// @brief The reference's degrees-to-radians factor, 0.01745329 (truncated).
  static constexpr float kDegToRad = 0.01745329F;
  /// @brief Terminal once |angle| > kFailAngle (12 degrees), computed in double as the
  /// reference compares.
  static constexpr double kFailAngle = static_cast<double>(kDegToRad) * 12.0;
  static constexpr double kFailPosition = 2.4;  ///< terminal once |position| > kFailPosition
  static constexpr float kMaxVelocity = 3.0F;   ///< the cart's velocity is clipped to +-3
  /// @brief The pole's angular velocity is clipped to +-pi, stored as the float nearest pi
  /// (3.14159274, a little above pi).
  static constexpr float kMaxAngularVelocity = static_cast<float>(std::numbers::pi);
  static constexpr float kStartPosition = 0.5F;  ///< stochastic starts: U(-0.5, 0.5)
  static constexpr float kStartVelocity = 0.5F;  ///< stochastic starts: U(-0.5, 0.5)
  static constexpr float kStartAngle = 0.0625F;  ///< stochastic starts: U(-0.0625, 0.0625)
  static constexpr float kStartAngularVelocity = 0.0625F;  ///< U(-0.0625, 0.0625)
  static constexpr double kNoise = 0.5;  ///< the noise is kForce U(-kNoise, kNoise)
  /// @brief bounds() of the position: the reference's +-2.5 (a failing step reaches 2.46).
  static constexpr double kPositionBound = 2.5;
  /// @brief bounds() of the angle: +-0.28 rad, past what a failing step reaches (12 degrees
  /// plus one step of the largest angular velocity, 0.2723); the reference's +-12 degrees
  /// leaves out the terminal states.
  static constexpr double kAngleBound = 0.28;
  /// @brief The default planning grid: 10 bins per feature over bounds() (10^4 cells).
  static constexpr int kDefaultBins = 10;

  /// @brief Builds the task and starts the first episode (a stochastic start draws).
  /// @throws std::invalid_argument if max_steps is outside limits::kEpisodeSteps, or the seed
  /// is outside the reference generator's range with EnvRng::kReference.
  explicit CartPole(CartPoleConfig cfg = {}) : cfg_(cfg), rng_(cfg.rng, cfg.seed) {
    detail::check_limit(cfg_.max_steps, limits::kEpisodeSteps, "max_steps", "CartPole");
    reset();
  }

  /// @brief The current observation [position, velocity, angle, angular velocity].
  [[nodiscard]] State sensation() const {
    State s(4);
    s << x_, v_, theta_, omega_;
    return s;
  }

  /// @brief Advances one 0.02-s step pushing left (0) or right (1); returns 1, or 0 if the
  /// episode has ended. The reference's order and single-precision arithmetic: noise, forces,
  /// Euler update of all four features from the old ones, the angle wrapped to [-pi, pi), the
  /// velocities clipped.
  /// @throws std::out_of_range if a is outside [0, 2).
  double apply(Action a) {
    detail::check_action(a, kNumActions, "CartPole::apply");
    float force = a == kRight ? kForce : -kForce;
    if (cfg_.stochastic) {
      // The reference's float noise = 1.0 * kForce * u (the product in double, then stored).
      const auto u = static_cast<float>(rng_.uniform(-kNoise, kNoise));
      force += static_cast<float>(1.0 * static_cast<double>(kForce) * static_cast<double>(u));
    }
    const float cos_theta = std::cos(theta_);
    const float sin_theta = std::sin(theta_);
    const float temp = (force + kPoleMassLength * omega_ * omega_ * sin_theta) / kTotalMass;
    const float theta_acc =
        (kGravity * sin_theta - cos_theta * temp) /
        (kHalfLength * (kFourThirds - kPoleMass * cos_theta * cos_theta / kTotalMass));
    const float x_acc = temp - kPoleMassLength * theta_acc * cos_theta / kTotalMass;
    x_ += kTau * v_;
    v_ += kTau * x_acc;
    theta_ += kTau * omega_;
    omega_ += kTau * theta_acc;
    constexpr double kPi = std::numbers::pi;
    while (static_cast<double>(theta_) >= kPi) {
      theta_ = static_cast<float>(static_cast<double>(theta_) - 2.0 * kPi);
    }
    while (static_cast<double>(theta_) < -kPi) {
      theta_ = static_cast<float>(static_cast<double>(theta_) + 2.0 * kPi);
    }
    if (std::fabs(v_) > kMaxVelocity) {
      v_ = v_ > 0.0F ? kMaxVelocity : -kMaxVelocity;
    }
    if (static_cast<double>(std::fabs(omega_)) > kPi) {
      omega_ = omega_ > 0.0F ? kMaxAngularVelocity : -kMaxAngularVelocity;
    }
    return terminal() ? 0.0 : 1.0;
  }

  /// @brief true once |angle| > 12 degrees or |position| > 2.4.
  [[nodiscard]] bool terminal() const {
    return static_cast<double>(std::fabs(theta_)) > kFailAngle ||
           static_cast<double>(std::fabs(x_)) > kFailPosition;
  }

  /// @brief Starts a new episode: (0, 0, 0, 0), or, stochastic, position, velocity, angle and
  /// angular velocity uniform over the start ranges, drawn in that order.
  void reset() {
    if (cfg_.stochastic) {
      x_ = draw(kStartPosition);
      v_ = draw(kStartVelocity);
      theta_ = draw(kStartAngle);
      omega_ = draw(kStartAngularVelocity);
    } else {
      x_ = v_ = theta_ = omega_ = 0.0F;
    }
  }

  /// @brief 2.
  [[nodiscard]] int num_actions() const { return kNumActions; }

  /// @brief [-2.5, -3, -0.28, -pi] .. [2.5, 3, 0.28, pi] (pi as the float the clip stores):
  /// every state an episode reaches.
  [[nodiscard]] FeatureBounds bounds() const {
    FeatureBounds b{State(4), State(4)};
    b.min << -kPositionBound, -kMaxVelocity, -kAngleBound, -kMaxAngularVelocity;
    b.max << kPositionBound, kMaxVelocity, kAngleBound, kMaxAngularVelocity;
    return b;
  }

  /// @brief [0, 1].
  [[nodiscard]] RewardRange reward_range() const { return RewardRange{0.0, 1.0}; }

  /// @brief The episode cap (config().max_steps).
  [[nodiscard]] int max_steps() const { return cfg_.max_steps; }

  /// @brief The reference's 4 seed transitions (docs/reference.md#cart-pole), from fixed states
  /// (stochastic: with the force noise), then a reset.
  std::vector<Experience> seed_experiences() {
    std::vector<Experience> seeds;
    seeds.reserve(4);
    seeds.push_back(experience_from(-2.4F, -0.1F, 0.0F, 0.0F, kLeft));
    seeds.push_back(experience_from(2.4F, 0.2F, 0.1F, 0.2F, kRight));
    seeds.push_back(experience_from(0.4F, 0.3F, 0.2F, 0.3F, kLeft));
    seeds.push_back(experience_from(-0.3F, 0.05F, -0.2F, -0.4F, kRight));
    reset();
    return seeds;
  }

  /// @brief Puts the cart at `s` (tests, debugging), each feature rounded to single precision
  /// as the reference stores it.
  /// @throws std::invalid_argument if s is not 4 finite features inside bounds().
  void set_state(const State& s) {
    constexpr std::string_view where = "CartPole::set_state";
    detail::check_state(s, 4, where);
    const FeatureBounds b = bounds();
    const char* names[] = {"position", "velocity", "angle", "angular velocity"};
    for (int i = 0; i < 4; ++i) {
      detail::check_range(s[i], b.min[i], b.max[i], names[i], where);
    }
    x_ = static_cast<float>(s[0]);
    v_ = static_cast<float>(s[1]);
    theta_ = static_cast<float>(s[2]);
    omega_ = static_cast<float>(s[3]);
  }

  /// @brief A grid of `bins` bins per feature over bounds() (default 10).
  [[nodiscard]] StateSpace state_space(int bins = kDefaultBins) const {
    return StateSpace::uniform(bounds(), bins);
  }

  /// @brief The configuration.
  [[nodiscard]] const CartPoleConfig& config() const { return cfg_; }

  /// @brief The name of save()'s section in a checkpoint.
  static constexpr std::string_view kCheckpointName = "CartPole";

  /// @brief Writes the configuration (compared by load()), the generator and the state, so that
  /// a loaded copy goes on exactly as this one would (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    w.boolean(cfg_.stochastic);
    w.i64(cfg_.max_steps);
    w.u64(cfg_.seed);
    rng_.save(w);
    for (const float f : {x_, v_, theta_, omega_}) {
      w.f64(f);
    }
  }

  /// @brief Reads what save() wrote; all or nothing (a throwing load leaves the task as it was).
  /// @throws CheckpointError if a setting or the generator's kind differs from this task's
  /// (naming both values) or a feature is outside bounds() or not a single-precision value.
  void load(BinaryReader& r) {
    const auto same = [&](const char* what, auto in_file, auto own) {
      if (in_file != own) {
        r.fail(std::string("CartPole ") + what + " is " + std::to_string(in_file) +
               " in the checkpoint but " + std::to_string(own) +
               " in the environment it is loaded into");
      }
    };
    same("stochastic", static_cast<int>(r.boolean("CartPole stochastic")),
         static_cast<int>(cfg_.stochastic));
    same("max_steps", r.i64("CartPole max_steps"), static_cast<std::int64_t>(cfg_.max_steps));
    same("seed", r.u64("CartPole seed"), cfg_.seed);
    EnvRandom rng = rng_;
    rng.load(r, "CartPole generator");
    const FeatureBounds b = bounds();
    const char* names[] = {"position", "velocity", "angle", "angular velocity"};
    float f[4];
    for (int i = 0; i < 4; ++i) {
      const double x = r.finite(std::string("CartPole ") + names[i]);
      if (x < b.min[i] || x > b.max[i] || static_cast<double>(static_cast<float>(x)) != x) {
        r.fail(std::string("CartPole ") + names[i] + " is " + std::to_string(x) +
               ", expected a single-precision value in [" + std::to_string(b.min[i]) + ", " +
               std::to_string(b.max[i]) + "]");
      }
      f[i] = static_cast<float>(x);
    }
    rng_ = rng;
    x_ = f[0];
    v_ = f[1];
    theta_ = f[2];
    omega_ = f[3];
  }

 private:
  // The reference's uniform(-half, half), a single-precision draw.
  float draw(float half) {
    return static_cast<float>(rng_.uniform(-static_cast<double>(half), half));
  }

  Experience experience_from(float x, float v, float theta, float omega, Action a) {
    x_ = x;
    v_ = v;
    theta_ = theta;
    omega_ = omega;
    Experience e;
    e.state = sensation();
    e.action = a;
    e.reward = apply(a);
    e.terminal = terminal();
    e.next = sensation();
    return e;
  }

  CartPoleConfig cfg_;
  EnvRandom rng_;
  float x_ = 0.0F;      // cart position
  float v_ = 0.0F;      // cart velocity
  float theta_ = 0.0F;  // pole angle
  float omega_ = 0.0F;  // pole angular velocity
};

static_assert(Environment<CartPole>, "CartPole must satisfy rtmba::Environment");

}  // namespace rtmba
