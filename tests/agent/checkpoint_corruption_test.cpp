// SPDX-License-Identifier: MIT
// The corruption battery: tens of thousands of mutated checkpoints (every truncation, bit flips,
// spliced sections, huge counts, zero length), each refused with a CheckpointError or loaded
// into an agent that then runs; a refused file leaves the agent as it was.
#include <cstdint>
#include <cstring>
#include <exception>
#include <span>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/checkpoint.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/experiment/runner.hpp>
#include <rtmba/util/random.hpp>

#include "agent/checkpoint_agents.hpp"

using namespace rtmba;
using namespace rtmba::test;

namespace {

// Offsets of the header fields that follow the variable-length strings.
struct Layout {
  std::size_t payload_size_at = 0;  // the u64 payload size, then the u32 checksum
  std::size_t payload_at = 0;
};

Layout layout(const std::vector<std::uint8_t>& bytes) {
  const CheckpointInfo info = checkpoint_info(bytes);
  Layout l;
  l.payload_at = bytes.size() - info.payload_bytes;
  l.payload_size_at = l.payload_at - 12;
  return l;
}

// Rewrites the payload size and checksum of `b` so that the mutation reaches the payload parser.
void reseal(std::vector<std::uint8_t>& b, const Layout& l) {
  if (b.size() < l.payload_at) {
    return;
  }
  const std::uint64_t size = b.size() - l.payload_at;
  const std::uint32_t crc = crc32(std::span<const std::uint8_t>(b).subspan(l.payload_at));
  std::memcpy(b.data() + l.payload_size_at, &size, sizeof size);
  std::memcpy(b.data() + l.payload_size_at + 8, &crc, sizeof crc);
}

struct Tally {
  int refused = 0;
  int loaded = 0;
};

// Loads `bytes` into `agent`: either a CheckpointError and the agent unchanged (checked on every
// `check_every`-th refusal), or a load after which the agent runs a few steps.
template <class A>
void try_load(A& agent,
              std::span<const std::uint8_t> bytes,
              const std::vector<std::uint8_t>& before,
              MountainCar& env,
              Tally& tally) {
  bool loaded = false;
  try {
    load_checkpoint_bytes(agent, bytes);
    loaded = true;
  } catch (const CheckpointError&) {
    ++tally.refused;
    if (tally.refused % 997 == 0) {
      REQUIRE(checkpoint_bytes(agent) == before);
    }
  }
  if (loaded) {
    ++tally.loaded;
    if (agent.in_episode()) {
      (void)agent.last_action(-1.0);
    }
    env.reset();
    Action a = agent.first_action(env.sensation());
    for (int i = 0; i < 3; ++i) {
      a = agent.next_action(env.apply(a), env.sensation());
    }
    agent.last_action(-1.0);
    load_checkpoint_bytes(agent, before);  // back to the reference state
  }
}

template <class Make>
Tally battery(Make make, int flips, std::uint64_t seed) {
  MountainCar env(MountainCarConfig{.stochastic = true, .seed = 3});
  auto agent = make(env);
  (void)run_episodes(env, agent, RunnerConfig{.episodes = 2, .max_steps = 15});
  const std::vector<std::uint8_t> good = checkpoint_bytes(agent);
  const Layout l = layout(good);
  const std::size_t payload = good.size() - l.payload_at;
  Rng rng = make_rng(seed);
  Tally tally;
  std::vector<std::uint8_t> b;

  // Zero length, and every truncation of the whole file (the header refuses them).
  for (std::size_t n = 0; n < good.size(); ++n) {
    try_load(agent, std::span<const std::uint8_t>(good).first(n), good, env, tally);
  }
  // Truncated payloads with a matching header, so the payload parser meets the end: every length
  // in the first 1 KiB, then 200 spread over the rest.
  for (std::size_t n = 0; n < payload;
       n += n < 1024 ? 1 : std::max<std::size_t>(1, payload / 200)) {
    b.assign(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(l.payload_at + n));
    reseal(b, l);
    try_load(agent, b, good, env, tally);
  }
  auto position = [&] {
    // Half in the first 4 KiB of the payload (sizes, settings, the model's structure), half
    // anywhere in the file.
    if (bernoulli(rng, 0.5)) {
      return l.payload_at + uniform_index(rng, std::min<std::size_t>(payload, 4096));
    }
    return static_cast<std::size_t>(uniform_index(rng, good.size()));
  };
  // Bit flips: mostly resealed (they reach the parser), some not (the checksum refuses them).
  for (int i = 0; i < flips; ++i) {
    b = good;
    const int k = 1 + static_cast<int>(uniform_index(rng, 3));
    for (int j = 0; j < k; ++j) {
      b[position()] ^= static_cast<std::uint8_t>(1U << uniform_index(rng, 8));
    }
    if (i % 8 != 0) {
      reseal(b, l);
    }
    try_load(agent, b, good, env, tally);
  }
  // Huge and boundary counts: 8 bytes overwritten with a large value.
  const std::uint64_t kHuge[] = {~std::uint64_t{0},
                                 std::uint64_t{1} << 62U,
                                 std::uint64_t{1} << 32U,
                                 std::uint64_t{1} << 31U,
                                 0x7FFFFFFFU,
                                 0xFFFFFFFFU,
                                 std::uint64_t{1} << 20U,
                                 0};
  for (int i = 0; i < flips / 2; ++i) {
    b = good;
    const std::size_t at = position();
    if (at + 8 > b.size()) {
      continue;
    }
    const std::uint64_t v = kHuge[uniform_index(rng, std::size(kHuge))];
    std::memcpy(b.data() + at, &v, sizeof v);
    reseal(b, l);
    try_load(agent, b, good, env, tally);
  }
  // Spliced sections: a run of bytes copied over another place, or cut out, or repeated.
  for (int i = 0; i < flips / 2; ++i) {
    b = good;
    const std::size_t from = l.payload_at + uniform_index(rng, payload);
    const std::size_t to = l.payload_at + uniform_index(rng, payload);
    const std::size_t len = 1 + uniform_index(rng, 64);
    const auto kind = uniform_index(rng, 3);
    if (kind == 0) {
      for (std::size_t j = 0; j < len && from + j < b.size() && to + j < b.size(); ++j) {
        b[to + j] = good[from + j];
      }
    } else if (kind == 1) {
      const std::size_t end = std::min(b.size(), from + len);
      b.erase(b.begin() + static_cast<std::ptrdiff_t>(from),
              b.begin() + static_cast<std::ptrdiff_t>(end));
    } else {
      const std::size_t end = std::min(good.size(), from + len);
      b.insert(b.begin() + static_cast<std::ptrdiff_t>(to),
               good.begin() + static_cast<std::ptrdiff_t>(from),
               good.begin() + static_cast<std::ptrdiff_t>(end));
    }
    reseal(b, l);
    try_load(agent, b, good, env, tally);
  }
  // The agent still holds the reference state.
  REQUIRE(checkpoint_bytes(agent) == good);
  return tally;
}

}  // namespace

TEST_CASE("checkpoint corruption: forest + UCT refuses or survives every mutation",
          "[agent][checkpoint]") {
  const Tally t = battery([](const MountainCar& env) { return forest_uct(env); }, 600, 1);
  INFO("refused " << t.refused << ", loaded " << t.loaded);
  CHECK(t.refused + t.loaded >= 10000);
  CHECK(t.refused > 0);
  CHECK(t.loaded > 0);
}

TEST_CASE("checkpoint corruption: R-Max and Dyna refuse or survive every mutation",
          "[agent][checkpoint]") {
  const Tally r = battery([](const MountainCar& env) { return rmax(env); }, 150, 2);
  const Tally d = battery([](const MountainCar& env) { return dyna(env); }, 150, 3);
  CHECK(r.refused > 0);
  CHECK(d.refused > 0);
  CHECK(r.loaded > 0);
  CHECK(d.loaded > 0);
}

TEST_CASE("checkpoint corruption: capped models refuse or survive every mutation",
          "[agent][checkpoint]") {
  // 30 experiences under a cap of 20: the files hold forgotten counts, a forest store whose
  // first id is past 0, a tabular history and a memory that forgot.
  const Tally f = battery([](const MountainCar& env) { return forest_uct(env, 7, 20); }, 100, 4);
  const Tally r = battery([](const MountainCar& env) { return rmax(env, 20); }, 60, 5);
  const Tally d = battery([](const MountainCar& env) { return dyna(env, 20); }, 60, 6);
  CHECK(f.refused > 0);
  CHECK(r.refused > 0);
  CHECK(d.refused > 0);
  CHECK(f.loaded > 0);
  CHECK(r.loaded > 0);
  CHECK(d.loaded > 0);
}
