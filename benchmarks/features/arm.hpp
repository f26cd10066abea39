// SPDX-License-Identifier: MIT
// A planar arm of J joints reaching a target with its tip: a task of 2J state features (the J
// joint angles, then the J joint velocities) and 2J + 1 actions (0: no push; 1 + 2i: push joint i
// up; 2 + 2i: push it down), reward -1 per step, a step cap of 400. Written for the study of
// learning with many features (benchmarks/features/README.md); not part of the library.
//
// Each step a push changes the joint's velocity by kPush (clamped to +-kMaxVel), then every angle
// moves by its velocity (clamped to +-kMaxAngle, where the joint stops). The links are 1 / J long
// (the arm reaches 1 from the base at the origin); the episode ends when the tip is within
// kGoalRadius of the target. Each episode starts with the arm stretched along x, its angles
// perturbed by up to +-kStartNoise from the environment's seed, at rest.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <rtmba/types.hpp>
#include <rtmba/util/random.hpp>

namespace features {

struct ArmConfig {
  int joints = 3;
  double target_x = 0.45;
  double target_y = 0.55;
  std::uint64_t seed = 1;
  int max_steps = 400;
};

class Arm {
 public:
  static constexpr double kPush = 0.04;
  static constexpr double kMaxVel = 0.16;
  static constexpr double kMaxAngle = 1.6;
  static constexpr double kGoalRadius = 0.12;
  static constexpr double kStartNoise = 0.05;
  static constexpr int kMaxJoints = 16;

  explicit Arm(ArmConfig cfg = {}) : cfg_(cfg), rng_(rtmba::make_rng(cfg.seed)) {
    if (cfg.joints < 1 || cfg.joints > kMaxJoints) {
      throw std::invalid_argument("Arm: joints is " + std::to_string(cfg.joints) +
                                  ", expected 1 to " + std::to_string(kMaxJoints));
    }
    if (cfg.max_steps < 1) {
      throw std::invalid_argument("Arm: max_steps is " + std::to_string(cfg.max_steps) +
                                  ", expected at least 1");
    }
    reset();
  }

  [[nodiscard]] int joints() const { return cfg_.joints; }

  [[nodiscard]] rtmba::State sensation() const { return s_; }

  double apply(rtmba::Action a) {
    s_ = step(s_, a, cfg_.joints);
    return -1.0;
  }

  [[nodiscard]] bool terminal() const { return distance(s_) <= kGoalRadius; }

  void reset() {
    const int j = cfg_.joints;
    s_ = rtmba::State::Zero(2 * j);
    for (int i = 0; i < j; ++i) {
      s_[i] = rtmba::uniform(rng_, -kStartNoise, kStartNoise);
    }
  }

  [[nodiscard]] int num_actions() const { return 2 * cfg_.joints + 1; }

  [[nodiscard]] rtmba::FeatureBounds bounds() const {
    const int j = cfg_.joints;
    rtmba::FeatureBounds b{rtmba::State(2 * j), rtmba::State(2 * j)};
    for (int i = 0; i < j; ++i) {
      b.min[i] = -kMaxAngle;
      b.max[i] = kMaxAngle;
      b.min[j + i] = -kMaxVel;
      b.max[j + i] = kMaxVel;
    }
    return b;
  }

  [[nodiscard]] rtmba::RewardRange reward_range() const { return {-1.0, 0.0}; }

  [[nodiscard]] int max_steps() const { return cfg_.max_steps; }

  [[nodiscard]] std::vector<rtmba::Experience> seed_experiences() { return {}; }

  // The dynamics, as a pure function (the heuristic and the benchmarks use it).
  [[nodiscard]] static rtmba::State step(const rtmba::State& s, rtmba::Action a, int j) {
    rtmba::State n = s;
    if (a > 0) {
      const int joint = (a - 1) / 2;
      const double push = (a - 1) % 2 == 0 ? kPush : -kPush;
      n[j + joint] = std::clamp(n[j + joint] + push, -kMaxVel, kMaxVel);
    }
    for (int i = 0; i < j; ++i) {
      const double angle = n[i] + n[j + i];
      if (angle > kMaxAngle || angle < -kMaxAngle) {
        n[i] = std::clamp(angle, -kMaxAngle, kMaxAngle);
        n[j + i] = 0.0;
      } else {
        n[i] = angle;
      }
    }
    return n;
  }

  // The tip's position.
  void tip(const rtmba::State& s, double& x, double& y) const {
    const int j = cfg_.joints;
    const double link = 1.0 / j;
    double phi = 0.0;
    x = 0.0;
    y = 0.0;
    for (int i = 0; i < j; ++i) {
      phi += s[i];
      x += link * std::cos(phi);
      y += link * std::sin(phi);
    }
  }

  [[nodiscard]] double distance(const rtmba::State& s) const {
    double x = 0.0;
    double y = 0.0;
    tip(s, x, y);
    return std::hypot(cfg_.target_x - x, cfg_.target_y - y);
  }

  // A hand-written controller: Jacobian-transpose joint velocities toward the target, scaled
  // down near it; push the joint whose velocity is furthest from its wanted value (none if every
  // joint is within half a push).
  [[nodiscard]] rtmba::Action heuristic(const rtmba::State& s) const {
    const int j = cfg_.joints;
    const double link = 1.0 / j;
    double x = 0.0;
    double y = 0.0;
    tip(s, x, y);
    const double ex = cfg_.target_x - x;
    const double ey = cfg_.target_y - y;
    // Column i of the Jacobian: the sum over links k >= i of d(link k) / d(theta_i).
    std::vector<double> phi(static_cast<std::size_t>(j));
    double acc = 0.0;
    for (int i = 0; i < j; ++i) {
      acc += s[i];
      phi[static_cast<std::size_t>(i)] = acc;
    }
    int best = -1;
    double best_gap = kPush / 2.0;
    double best_sign = 0.0;
    for (int i = 0; i < j; ++i) {
      double jx = 0.0;
      double jy = 0.0;
      for (int k = i; k < j; ++k) {
        jx -= link * std::sin(phi[static_cast<std::size_t>(k)]);
        jy += link * std::cos(phi[static_cast<std::size_t>(k)]);
      }
      const double want = std::clamp(1.5 * (jx * ex + jy * ey), -kMaxVel, kMaxVel);
      const double gap = want - s[j + i];
      if (std::abs(gap) > best_gap) {
        best_gap = std::abs(gap);
        best = i;
        best_sign = gap > 0 ? 1.0 : -1.0;
      }
    }
    if (best < 0) {
      return 0;
    }
    return best_sign > 0 ? 1 + 2 * best : 2 + 2 * best;
  }

 private:
  ArmConfig cfg_;
  rtmba::Rng rng_;
  rtmba::State s_;
};

}  // namespace features
