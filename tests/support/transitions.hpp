// SPDX-License-Identifier: MIT
#pragma once
// Transition generators shared by the model tests.

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include <rtmba/env/mountain_car.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/random.hpp>

namespace rtmba::test {

/// `n` uniformly random Mountain Car states (within bounds()) and actions, one deterministic step
/// each, drawn from a generator seeded with `seed`.
inline std::vector<Experience> mountain_car_transitions(int n, std::uint64_t seed) {
  MountainCar env;
  Rng rng = make_rng(seed);
  const FeatureBounds b = env.bounds();
  std::vector<Experience> out;
  out.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    State s(2);
    s[0] = uniform(rng, b.min[0], b.max[0]);
    s[1] = uniform(rng, b.min[1], b.max[1]);
    const auto a = static_cast<Action>(uniform_index(rng, 3));
    env.set_state(s);
    Experience e;
    e.state = s;
    e.action = a;
    e.reward = env.apply(a);
    e.next = env.sensation();
    e.terminal = env.terminal();
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace rtmba::test
