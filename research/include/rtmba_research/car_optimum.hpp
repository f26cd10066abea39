// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief The optimal-control reference of the car's velocity task: the best return an episode
/// of CarVelocity can get from its start state, found by dynamic programming over the task's own
/// deterministic dynamics (research/docs/car_study.md#the-optimum).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

#include <rtmba/env/car_velocity.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/validate.hpp>

/// The car study's code (research/): built and tested with the project, never installed.
namespace rtmba::research {

/// @brief Resolution of solve_car_optimum(): the cells of its state deduplication.
///
/// Per step the solver keeps one state per cell, the one with the best return so far. Two states
/// are in the same cell when their pedal targets are equal and their velocity (and, with the lag
/// model, the true brake position and the brake actuator's velocity) fall in the same cell of
/// these widths. Smaller cells give a return closer to the true optimum (the kept trajectories
/// are real ones, so the result never exceeds it) at more cost: research/docs/car_study.md reports
/// how the return converges.
struct CarOptimumConfig {
  double velocity_cell = 0.002;        ///< m/s, in [1e-5, 1]
  double brake_cell = 0.002;           ///< lag only: true brake position, in [1e-5, 1]
  double brake_velocity_cell = 0.005;  ///< lag only: brake actuator velocity (1/s), in [1e-5, 1]
  std::size_t max_states = 0;  ///< beam: keep at most this many best states per step; 0 = all
};

/// @brief The result of solve_car_optimum().
struct CarOptimum {
  double episode_return = 0.0;  ///< sum of the rewards of the best action sequence found
  std::vector<Action> actions;  ///< that sequence, one action per step
  std::size_t max_states = 0;   ///< the most states kept at one step
  std::size_t expansions = 0;   ///< apply() calls made (the first pass's included)
};

/// @brief The beam of solve_car_optimum()'s first pass, whose return prunes the full search.
inline constexpr std::size_t kCarOptimumFirstPass = 256;

namespace detail {

// One kept state of the search: the observed velocity and pedal targets, the hidden brake
// actuator, the return so far and how it was reached (index into the previous step's states).
struct CarOptimumNode {
  double velocity = 0.0;
  double throttle_target = 0.0;
  double brake_target = 0.0;
  double true_brake = 0.0;
  double brake_velocity = 0.0;
  double ret = 0.0;
};

struct CarOptimumLink {
  std::int32_t parent = -1;
  Action action = 0;
};

inline void check_cell(double width, const char* what) {
  rtmba::detail::check_range(width, 1e-5, 1.0, what, "solve_car_optimum");
}

// The cell of `n` as one integer: pedal levels (5 x 11), velocity, true brake, brake velocity.
inline std::uint64_t car_optimum_key(const CarOptimumNode& n, const CarOptimumConfig& cfg) {
  const auto cell = [](double x, double width, double offset) {
    return static_cast<std::uint64_t>(std::floor((x + offset) / width));
  };
  constexpr double kLevels = 10.0;
  const auto thr = static_cast<std::uint64_t>(std::lround(n.throttle_target * kLevels));
  const auto brk = static_cast<std::uint64_t>(std::lround(n.brake_target * kLevels));
  // Bounds: velocity [0, 12], brake [0, 1], brake velocity within [-3, 3] (kBrakeVelocityGain
  // times an error in [-1, 1]); each cell count fits its field at widths >= 1e-5.
  constexpr double kBrakeVelocityOffset = 4.0;
  const std::uint64_t v = cell(n.velocity, cfg.velocity_cell, 0.0);  // < 2^21
  const std::uint64_t b = cell(n.true_brake, cfg.brake_cell, 0.0);   // < 2^17
  const std::uint64_t bv = cell(n.brake_velocity, cfg.brake_velocity_cell, kBrakeVelocityOffset);
  constexpr unsigned kPedalBits = 6;
  constexpr unsigned kVelocityBits = 21;
  constexpr unsigned kBrakeBits = 17;
  return (((bv << kBrakeBits | b) << kVelocityBits | v) << kPedalBits) | (thr * 11 + brk);
}

}  // namespace detail

/// @brief The best return of the next `steps` steps of `start` (a CarVelocity at the state to
/// start from, with its configuration: rate, lag), by dynamic programming over its deterministic
/// dynamics: from every kept state each of the five actions is simulated with CarVelocity::apply()
/// itself (the state restored with set_state() and set_brake_actuator()), and of the states that
/// fall in one cell (CarOptimumConfig) only the one with the best return so far is kept.
///
/// The returned actions replayed on a copy of `start` give exactly the returned return: it is an
/// achievable return, a lower bound of the optimum that approaches it as the cells shrink.
/// `start`'s hidden brake actuator (true_brake(), brake_velocity()) is part of its start state.
/// @throws std::invalid_argument if steps < 0, a cell width is outside [1e-5, 1], or the start
/// velocity is outside [0, 12].
///
/// @par Thread safety
/// Reads `start` only; safe to call concurrently on different (or unchanging) environments.
[[nodiscard]] inline CarOptimum solve_car_optimum(const CarVelocity& start,
                                                  int steps,
                                                  const CarOptimumConfig& cfg = {}) {
  if (steps < 0) {
    throw std::invalid_argument("solve_car_optimum: steps is " + std::to_string(steps) +
                                ", expected at least 0");
  }
  detail::check_cell(cfg.velocity_cell, "velocity_cell");
  detail::check_cell(cfg.brake_cell, "brake_cell");
  detail::check_cell(cfg.brake_velocity_cell, "brake_velocity_cell");
  CarVelocity sim = start;
  const State s0 = start.sensation();
  const double target = s0[0];
  detail::CarOptimumNode root;
  root.velocity = s0[1];
  root.throttle_target = s0[2];
  root.brake_target = s0[3];
  root.true_brake = start.true_brake();
  root.brake_velocity = start.brake_velocity();
  rtmba::detail::check_range(root.velocity, 0.0, CarVelocity::kMaxVelocity, "start velocity",
                             "solve_car_optimum");

  const bool lag = start.config().brake_lag;
  // An upper bound of the rest of an episode: the velocity changes by at most max_dv per step
  // (full throttle up, full brake at the top speed down), so after k steps its error is at least
  // |v - v*| - k max_dv.
  const double hz = start.config().control_hz;
  const double max_dv =
      std::max(CarVelocity::kIdleAccel + CarVelocity::kGravity * CarVelocity::kMaxThrottle,
               CarVelocity::kGravity * CarVelocity::kMaxBrake + CarVelocity::kDragCoeff *
                                                                    CarVelocity::kMaxVelocity *
                                                                    CarVelocity::kMaxVelocity) /
      hz;
  const auto optimistic_rest = [&](double v, int rest) {
    const double d = std::abs(v - target);
    const double k = std::min(static_cast<double>(rest), std::ceil(d / max_dv));
    return CarVelocity::kRewardScale * (k * d - max_dv * k * (k - 1.0) / 2.0);
  };
  // The return of a cheap first pass (a narrow beam) is achievable: states that cannot beat it
  // are dropped (exact pruning: the bound above never underestimates).
  double achieved = -std::numeric_limits<double>::infinity();
  CarOptimum first_pass;  // its result, if it ran
  bool have_first_pass = false;
  if (cfg.max_states == 0 || cfg.max_states > kCarOptimumFirstPass) {
    CarOptimumConfig first = cfg;
    first.max_states = kCarOptimumFirstPass;
    first_pass = solve_car_optimum(start, steps, first);
    have_first_pass = true;
    achieved = first_pass.episode_return;
  }
  constexpr double kSlack = 1e-6;  // rounding of the sums: the achieving path itself survives

  CarOptimum out;
  out.expansions = have_first_pass ? first_pass.expansions : 0;
  std::vector<detail::CarOptimumNode> frontier{root};
  std::vector<std::vector<detail::CarOptimumLink>> links;  // per step, per kept state
  links.reserve(static_cast<std::size_t>(steps));
  std::vector<detail::CarOptimumNode> next;
  std::vector<detail::CarOptimumLink> next_links;
  std::unordered_map<std::uint64_t, std::size_t> cells;
  State s(4);
  out.max_states = 1;
  for (int t = 0; t < steps; ++t) {
    next.clear();
    next_links.clear();
    cells.clear();
    cells.reserve(frontier.size() * 2);
    for (std::size_t i = 0; i < frontier.size(); ++i) {
      const detail::CarOptimumNode& n = frontier[i];
      for (Action a = 0; a < CarVelocity::kNumActions; ++a) {
        s << target, n.velocity, n.throttle_target, n.brake_target;
        sim.set_state(s);
        sim.set_brake_actuator(n.true_brake, n.brake_velocity);
        const double r = sim.apply(a);
        ++out.expansions;
        const State after = sim.sensation();
        detail::CarOptimumNode m;
        m.velocity = after[1];
        m.throttle_target = after[2];
        m.brake_target = after[3];
        // Without lag the next step puts the brake at its target: the actuator is no state.
        m.true_brake = lag ? sim.true_brake() : m.brake_target;
        m.brake_velocity = lag ? sim.brake_velocity() : 0.0;
        m.ret = n.ret + r;
        if (m.ret + optimistic_rest(m.velocity, steps - t - 1) < achieved - kSlack) {
          continue;  // cannot beat a return already achieved
        }
        const auto [it, fresh] = cells.try_emplace(detail::car_optimum_key(m, cfg), next.size());
        if (fresh) {
          next.push_back(m);
          next_links.push_back({static_cast<std::int32_t>(i), a});
        } else if (m.ret > next[it->second].ret) {
          next[it->second] = m;
          next_links[it->second] = {static_cast<std::int32_t>(i), a};
        }
      }
    }
    if (cfg.max_states > 0 && next.size() > cfg.max_states) {
      // Keep the max_states best (ties by index: deterministic).
      std::vector<std::size_t> order(next.size());
      for (std::size_t k = 0; k < order.size(); ++k) {
        order[k] = k;
      }
      std::nth_element(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(cfg.max_states),
                       order.end(), [&](std::size_t x, std::size_t y) {
                         return next[x].ret > next[y].ret || (next[x].ret == next[y].ret && x < y);
                       });
      order.resize(cfg.max_states);
      std::sort(order.begin(), order.end());
      std::vector<detail::CarOptimumNode> kept;
      std::vector<detail::CarOptimumLink> kept_links;
      kept.reserve(order.size());
      kept_links.reserve(order.size());
      for (const std::size_t k : order) {
        kept.push_back(next[k]);
        kept_links.push_back(next_links[k]);
      }
      next.swap(kept);
      next_links.swap(kept_links);
    }
    out.max_states = std::max(out.max_states, next.size());
    frontier.swap(next);
    links.push_back(next_links);
    if (frontier.empty()) {
      break;
    }
  }
  // A cell keeps the state with the best return so far, but the states it merges are not
  // identical (their velocities differ within the cell, and with lag the brake's hidden state
  // is binned too), so the one kept can have a worse future than one it displaced: the full pass
  // can end below the first pass's achieved return, or lose (by the pruning above) every state
  // that could reach it. Either way the first pass's trajectory, real and achieved, is the
  // answer then.
  const auto better_kept = [&]() {
    double ret = -std::numeric_limits<double>::infinity();
    for (const detail::CarOptimumNode& n : frontier) {
      ret = std::max(ret, n.ret);
    }
    return ret;
  };
  if (have_first_pass && (frontier.empty() || better_kept() < first_pass.episode_return)) {
    first_pass.expansions = out.expansions;
    first_pass.max_states = std::max(first_pass.max_states, out.max_states);
    return first_pass;
  }
  std::size_t best = 0;
  for (std::size_t i = 1; i < frontier.size(); ++i) {
    if (frontier[i].ret > frontier[best].ret) {
      best = i;
    }
  }
  out.episode_return = frontier[best].ret;
  out.actions.assign(static_cast<std::size_t>(steps), CarVelocity::kNothing);
  for (int t = steps - 1; t >= 0; --t) {
    const detail::CarOptimumLink& l = links[static_cast<std::size_t>(t)][best];
    out.actions[static_cast<std::size_t>(t)] = l.action;
    best = static_cast<std::size_t>(l.parent);
  }
  return out;
}

/// @brief The start states of the first `episodes` episodes that `rtmba run` (run_episodes())
/// plays on a CarVelocity built with `cfg`: the environment is built, gives its seed experiences
/// (which draw from its generator), and is reset after each episode. Element k is the environment
/// at the start of episode k, ready for solve_car_optimum().
/// @throws std::invalid_argument if episodes < 0 (and as CarVelocity's constructor).
[[nodiscard]] inline std::vector<CarVelocity> car_episode_starts(const CarVelocityConfig& cfg,
                                                                 int episodes) {
  if (episodes < 0) {
    throw std::invalid_argument("car_episode_starts: episodes is " + std::to_string(episodes) +
                                ", expected at least 0");
  }
  CarVelocity env(cfg);
  static_cast<void>(env.seed_experiences());
  std::vector<CarVelocity> starts;
  starts.reserve(static_cast<std::size_t>(episodes));
  for (int e = 0; e < episodes; ++e) {
    starts.push_back(env);
    env.reset();
  }
  return starts;
}

}  // namespace rtmba::research
