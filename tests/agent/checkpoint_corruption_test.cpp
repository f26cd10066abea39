// SPDX-License-Identifier: MIT
// The corruption battery: thousands of mutated checkpoints (truncations, bit flips,
// spliced sections, huge counts, zero length, and truncations of another agent's state),
// each refused with a CheckpointError or loaded into an agent that then runs; every refused file
// leaves the agent as it was (its whole checkpoint compared before and after each refusal); and
// no load allocates more than a small multiple of the file's size (the agent's own state, which a
// load copies, included).
//
// The allocation bound is measured by replacing the global operator new/delete of the
// agent_tests program with versions that count the bytes live (malloc_usable_size, so frees
// count without a header) and their peak, in atomics, only while a load is measured. They
// allocate with malloc/aligned_alloc, which AddressSanitizer intercepts: its overflow,
// use-after-free and leak checks still apply; only its new/delete family-mismatch check is lost.
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <new>
#include <span>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/checkpoint.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/experiment/runner.hpp>
#include <rtmba/util/random.hpp>

#include "agent/checkpoint_agents.hpp"
#include <malloc.h>

using namespace rtmba;
using namespace rtmba::test;

namespace {

// Counting is on only while one thread measures a load (measured_peak()); the counters are
// atomics because the replaced operator new serves every thread of the program.
std::atomic<bool> g_counting{false};  // allocations are being counted
std::atomic<std::int64_t> g_live{0};  // bytes allocated minus bytes freed while counting
std::atomic<std::int64_t> g_peak{0};  // the largest g_live seen while counting

void count_alloc(void* p) {
  if (p == nullptr || !g_counting.load(std::memory_order_relaxed)) {
    return;
  }
  const auto n = static_cast<std::int64_t>(malloc_usable_size(p));
  const std::int64_t live = g_live.fetch_add(n, std::memory_order_relaxed) + n;
  std::int64_t peak = g_peak.load(std::memory_order_relaxed);
  while (live > peak && !g_peak.compare_exchange_weak(peak, live, std::memory_order_relaxed)) {
  }
}

void count_free(void* p) {
  if (p != nullptr && g_counting.load(std::memory_order_relaxed)) {
    g_live.fetch_sub(static_cast<std::int64_t>(malloc_usable_size(p)), std::memory_order_relaxed);
  }
}

void* counted_alloc(std::size_t n) {
  void* p = std::malloc(n == 0 ? 1 : n);
  if (p == nullptr) {
    throw std::bad_alloc();
  }
  count_alloc(p);
  return p;
}

void* counted_aligned_alloc(std::size_t n, std::align_val_t al) {
  const auto a = std::max(static_cast<std::size_t>(al), sizeof(void*));
  void* p = std::aligned_alloc(a, (std::max<std::size_t>(n, 1) + a - 1) / a * a);
  if (p == nullptr) {
    throw std::bad_alloc();
  }
  count_alloc(p);
  return p;
}

void counted_free(void* p) {
  count_free(p);
  std::free(p);
}

// Measures the peak bytes allocated at once between its construction and peak() beyond what was
// live at its construction (frees of older memory lower the live count; the peak is >= 0).
class PeakMeter {
 public:
  PeakMeter() {
    g_live.store(0);
    g_peak.store(0);
    g_counting.store(true);
  }

  PeakMeter(const PeakMeter&) = delete;
  PeakMeter& operator=(const PeakMeter&) = delete;

  ~PeakMeter() { g_counting.store(false); }

  [[nodiscard]] static std::size_t peak() { return static_cast<std::size_t>(g_peak.load()); }
};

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
  std::size_t max_peak = 0;        // the largest peak allocation of a load
  double max_ratio = 0.0;          // the largest peak / file size of a non-empty file
  std::size_t max_ratio_size = 0;  // the size of that file
};

// The allocation bound of a load: at most kPeakPerByte x the file's size + kPeakFixed bytes at
// once. A whole file's load peaks at 4.2 (forest + UCT), 7.2 (Dyna) and 15.7 (R-Max) times its
// size; the fixed part covers what a load allocates whatever the file's size (an error message,
// the copy of the agent's planner a payload is parsed into, value iteration's and Q-learning's
// tables for the whole grid: up to 104 KiB beyond 8 x the size for a resealed R-Max payload of a
// few hundred bytes). A count the loader trusted would allocate for it (2^20 to 2^64 items) and
// break the bound by far.
constexpr std::size_t kPeakPerByte = 16;
constexpr std::size_t kPeakFixed = std::size_t{128} << 10U;

// Loads `bytes` into `agent`, which holds the checkpoint `before` (the caller's invariant, kept
// here): either a CheckpointError and the agent's whole checkpoint still `before` (checked on
// every refusal), or a load after which the agent runs a few steps and is loaded back to
// `before` (checked too, so that no refusal is ever measured from a state a reset produced).
template <class A>
void try_load(A& agent,
              std::span<const std::uint8_t> bytes,
              const std::vector<std::uint8_t>& before,
              MountainCar& env,
              Tally& tally) {
  bool loaded = false;
  std::size_t peak = 0;
  {
    const PeakMeter meter;
    try {
      load_checkpoint_bytes(agent, bytes);
      loaded = true;
    } catch (const CheckpointError&) {
      loaded = false;
    }
    peak = PeakMeter::peak();
  }
  if (peak > kPeakPerByte * bytes.size() + kPeakFixed) {
    FAIL_CHECK("loading " << bytes.size() << " bytes allocated " << peak
                          << " at once, beyond the bound " << kPeakPerByte << " x size + "
                          << kPeakFixed);
  }
  tally.max_peak = std::max(tally.max_peak, peak);
  if (!bytes.empty()) {
    const double ratio = static_cast<double>(peak) / static_cast<double>(bytes.size());
    if (ratio > tally.max_ratio) {
      tally.max_ratio = ratio;
      tally.max_ratio_size = bytes.size();
    }
  }
  if (!loaded) {
    ++tally.refused;
    if (checkpoint_bytes(agent) != before) {
      FAIL("refused file " << tally.refused << " (" << bytes.size()
                           << " bytes) changed the agent it was loaded into");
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
    REQUIRE(checkpoint_bytes(agent) == before);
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

  // Zero length and truncations of the whole file (the header refuses them): every length up to
  // the first 1 KiB of the payload, then 200 spread over the rest (each of those meets the same
  // check, the payload size the header gives).
  for (std::size_t n = 0; n < good.size();
       n += n < l.payload_at + 1024 ? 1 : std::max<std::size_t>(1, payload / 200)) {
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
  // Truncations of another agent's state (the same agent after two more episodes: the same
  // header, other model, values and counters), resealed, at every length in the first 1 KiB of
  // the payload and 200 spread over the rest: a loader that committed any part of the file
  // before it refused the rest would leave that part in the agent.
  {
    auto other = make(env);
    (void)run_episodes(env, other, RunnerConfig{.episodes = 4, .max_steps = 15});
    const std::vector<std::uint8_t> theirs = checkpoint_bytes(other);
    REQUIRE(theirs != good);
    const Layout lt = layout(theirs);
    const std::size_t their_payload = theirs.size() - lt.payload_at;
    for (std::size_t n = 0; n < their_payload;
         n += n < 1024 ? 1 : std::max<std::size_t>(1, their_payload / 200)) {
      b.assign(theirs.begin(), theirs.begin() + static_cast<std::ptrdiff_t>(lt.payload_at + n));
      reseal(b, lt);
      try_load(agent, b, good, env, tally);
    }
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
  // A whole file's load is within the bound too (the measured expansion above).
  {
    const PeakMeter meter;
    load_checkpoint_bytes(agent, good);
    const std::size_t peak = PeakMeter::peak();
    INFO("loading the whole file of "
         << good.size() << " bytes allocated " << peak << " at once; the worst mutated file "
         << tally.max_peak << ", the worst peak per byte " << tally.max_ratio << " (a file of "
         << tally.max_ratio_size << " bytes)");
    CHECK(peak <= kPeakPerByte * good.size() + kPeakFixed);
    CHECK(peak > good.size());  // the meter sees the load's allocations
  }
  return tally;
}

}  // namespace

// Every form of the global operator new/delete is replaced, so that no allocation of one form is
// freed by another.
void* operator new(std::size_t n) {
  return counted_alloc(n);
}

void* operator new[](std::size_t n) {
  return counted_alloc(n);
}

void* operator new(std::size_t n, const std::nothrow_t& /*tag*/) noexcept {
  try {
    return counted_alloc(n);
  } catch (const std::bad_alloc&) {
    return nullptr;
  }
}

void* operator new[](std::size_t n, const std::nothrow_t& tag) noexcept {
  return operator new(n, tag);
}

void* operator new(std::size_t n, std::align_val_t al) {
  return counted_aligned_alloc(n, al);
}

void* operator new[](std::size_t n, std::align_val_t al) {
  return counted_aligned_alloc(n, al);
}

void* operator new(std::size_t n, std::align_val_t al, const std::nothrow_t& /*tag*/) noexcept {
  try {
    return counted_aligned_alloc(n, al);
  } catch (const std::bad_alloc&) {
    return nullptr;
  }
}

void* operator new[](std::size_t n, std::align_val_t al, const std::nothrow_t& tag) noexcept {
  return operator new(n, al, tag);
}

void operator delete(void* p) noexcept {
  counted_free(p);
}

void operator delete[](void* p) noexcept {
  counted_free(p);
}

void operator delete(void* p, std::size_t /*n*/) noexcept {
  counted_free(p);
}

void operator delete[](void* p, std::size_t /*n*/) noexcept {
  counted_free(p);
}

void operator delete(void* p, const std::nothrow_t& /*tag*/) noexcept {
  counted_free(p);
}

void operator delete[](void* p, const std::nothrow_t& /*tag*/) noexcept {
  counted_free(p);
}

void operator delete(void* p, std::align_val_t /*al*/) noexcept {
  counted_free(p);
}

void operator delete[](void* p, std::align_val_t /*al*/) noexcept {
  counted_free(p);
}

void operator delete(void* p, std::size_t /*n*/, std::align_val_t /*al*/) noexcept {
  counted_free(p);
}

void operator delete[](void* p, std::size_t /*n*/, std::align_val_t /*al*/) noexcept {
  counted_free(p);
}

void operator delete(void* p, std::align_val_t /*al*/, const std::nothrow_t& /*tag*/) noexcept {
  counted_free(p);
}

void operator delete[](void* p, std::align_val_t /*al*/, const std::nothrow_t& /*tag*/) noexcept {
  counted_free(p);
}

TEST_CASE("checkpoint corruption: forest + UCT refuses or survives every mutation",
          "[agent][checkpoint]") {
  const Tally t = battery([](const MountainCar& env) { return forest_uct(env); }, 600, 1);
  INFO("refused " << t.refused << ", loaded " << t.loaded);
  CHECK(t.refused + t.loaded >= 4000);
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
