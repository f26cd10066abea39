// SPDX-License-Identifier: MIT
// ValueTable's policy reads (best_action, select_action) take no lock: a reader completes while a
// writer sits inside update() holding the cell's stripe; a copy taken while a writer updates holds
// whole cells (run under ThreadSanitizer in CI).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/planner/value_table.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>

using namespace rtmba;

namespace {

StateSpace grid(int bins) {
  return StateSpace({Axis{0.0, 1.0, bins}, Axis{0.0, 1.0, bins}});
}

constexpr auto kHoldLimit = std::chrono::seconds(20);  // a blocked reader fails, not hangs

}  // namespace

TEST_CASE("ValueTable: select_action completes while a writer holds the cell's stripe lock",
          "[threaded][planner][value_table]") {
  constexpr int kCalls = 20000;
  constexpr std::int64_t kCell = 5;
  ValueTable t(grid(10), 3);
  t.update(kCell, [](CellView c) {
    c.q[0] = 0.0;
    c.q[1] = 2.0;
    c.q[2] = 2.0 - 0.5e-4;  // tied with action 1 within the tolerance
  });
  // A cell in the same stripe, never written: it reads as its initial values.
  std::int64_t same_stripe = kCell + 1;
  while (StripedLocks::stripe(static_cast<std::uint64_t>(same_stripe)) !=
         StripedLocks::stripe(static_cast<std::uint64_t>(kCell))) {
    ++same_stripe;
  }
  REQUIRE(same_stripe < t.size());
  std::vector<double> other_q(3);
  t.read_values(same_stripe, other_q);
  const auto other_best =
      static_cast<Action>(std::max_element(other_q.begin(), other_q.end()) - other_q.begin());

  std::atomic<bool> holding{false};
  std::atomic<bool> reader_done{false};
  std::atomic<bool> timed_out{false};
  std::thread writer([&] {
    t.update(kCell, [&](CellView c) {
      c.q[0] = 9.0;  // not published until the update ends
      holding.store(true, std::memory_order_release);
      const auto until = std::chrono::steady_clock::now() + kHoldLimit;
      while (!reader_done.load(std::memory_order_acquire)) {
        if (std::chrono::steady_clock::now() > until) {
          timed_out.store(true, std::memory_order_relaxed);
          break;
        }
        std::this_thread::yield();
      }
    });
  });
  while (!holding.load(std::memory_order_acquire)) {
    std::this_thread::yield();
  }

  Rng rng = make_rng(4);
  int picks[3] = {0, 0, 0};
  int wrong_best = 0;
  int wrong_other = 0;
  for (int i = 0; i < kCalls; ++i) {
    ++picks[t.select_action(kCell, rng)];
    wrong_best += t.best_action(kCell) != 1 ? 1 : 0;
    wrong_other += t.best_action(same_stripe) != other_best ? 1 : 0;
  }
  const bool finished_while_held = !timed_out.load(std::memory_order_relaxed);
  reader_done.store(true, std::memory_order_release);
  writer.join();

  CHECK(finished_while_held);
  CHECK(picks[0] == 0);  // the half-written update stays invisible
  CHECK(picks[1] > kCalls / 3);
  CHECK(picks[2] > kCalls / 3);
  CHECK(wrong_best == 0);
  CHECK(wrong_other == 0);
  // Once the update ends its result is what the readers see.
  CHECK(t.best_action(kCell) == 0);
  CHECK(t.select_action(kCell, rng) == 0);
}

TEST_CASE("ValueTable: readers see only whole published greedy sets while a writer flips them",
          "[threaded][planner][value_table]") {
  constexpr int kFlips = 20000;
  constexpr std::int64_t kReads = 20000;
  constexpr std::int64_t kCell = 3;
  ValueTable t(grid(4), 3);
  // Configuration A: action 0 alone is greedy. B: actions 1 and 2 tie, 1 first.
  const auto set_a = [](CellView c) {
    c.q[0] = 1.0;
    c.q[1] = 0.0;
    c.q[2] = 0.0;
  };
  const auto set_b = [](CellView c) {
    c.q[0] = 0.0;
    c.q[1] = 1.0;
    c.q[2] = 1.0;
  };
  t.update(kCell, set_a);
  // The writer flips B, A, B, A... at least kFlips times and until the reader has read kReads
  // times and seen both configurations, so the reads overlap the flips however the threads are
  // scheduled (a writer that simply flipped kFlips times could finish before the reader starts).
  std::atomic<bool> enough{false};  // set by the reader
  std::atomic<bool> done{false};    // set by the writer after its last flip
  std::atomic<bool> timed_out{false};
  std::thread writer([&] {
    const auto until = std::chrono::steady_clock::now() + kHoldLimit;
    for (int i = 0; i < kFlips || !enough.load(std::memory_order_acquire); i += 2) {
      if (std::chrono::steady_clock::now() > until) {
        timed_out.store(true, std::memory_order_relaxed);
        break;
      }
      t.update(kCell, set_b);
      t.update(kCell, set_a);
    }
    done.store(true, std::memory_order_release);
  });
  Rng rng = make_rng(6);
  std::int64_t reads = 0;
  std::int64_t torn = 0;
  bool saw_a = false;
  bool saw_b = false;
  while (!done.load(std::memory_order_acquire)) {
    const std::uint64_t mask = t.greedy_mask(kCell);
    torn += mask != 0b001U && mask != 0b110U ? 1 : 0;
    saw_a = saw_a || mask == 0b001U;
    saw_b = saw_b || mask == 0b110U;
    const Action best = t.best_action(kCell);
    torn += best != 0 && best != 1 ? 1 : 0;
    static_cast<void>(t.select_action(kCell, rng));
    ++reads;
    if (reads >= kReads && saw_a && saw_b) {
      enough.store(true, std::memory_order_release);
    }
  }
  writer.join();
  CHECK_FALSE(timed_out.load(std::memory_order_relaxed));
  CHECK(torn == 0);
  CHECK(reads >= kReads);
  CHECK(saw_a);
  CHECK(saw_b);
  CHECK(t.greedy_mask(kCell) == 0b001U);  // every flip pair ends on configuration A
  CHECK(t.best_action(kCell) == 0);
}

TEST_CASE("ValueTable: a copy taken while a writer updates holds only whole cells",
          "[threaded][planner][value_table]") {
  constexpr int kCopies = 30;
  ValueTable t(grid(40), 3);  // 1600 cells: two pages
  // Every update writes one value k to all three actions of a cell and k to its visit count, so
  // a torn cell shows unequal values or a greedy set other than all three actions.
  const auto write = [&](std::int64_t id, int k) {
    t.update(id, [&](CellView c) {
      for (double& q : c.q) {
        q = static_cast<double>(k);
      }
      c.visits = k;
    });
  };
  for (std::int64_t id = 0; id < t.size(); id += 7) {
    write(id, 1);
  }
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (int k = 2; !done.load(std::memory_order_acquire); ++k) {
      for (std::int64_t id = 0; id < t.size(); id += 7) {
        write(id, k);
      }
    }
  });
  std::int64_t torn = 0;
  for (int i = 0; i < kCopies; ++i) {
    const ValueTable copy(t);
    for (std::int64_t id = 0; id < copy.size(); id += 7) {
      torn += copy.inspect(id, [](const ConstCellView& c) {
        return c.q[0] != c.q[1] || c.q[1] != c.q[2] || c.q[0] != static_cast<double>(c.visits);
      });
      torn += copy.greedy_mask(id) != 0b111U ? 1 : 0;
    }
  }
  done.store(true, std::memory_order_release);
  writer.join();
  CHECK(torn == 0);
}

TEST_CASE("ValueTable: concurrent writers and lock-free readers of a capped sparse table",
          "[threaded][planner][value_table]") {
  // 6 features of 20 bins (6.4e7 cells), 13 actions, a cap that forces evictions and index
  // rebuilds while readers probe. A writer sets Q(id, id % 13) = 1, so a reader must see either
  // the cell's initial greedy action (not written yet, or evicted) or id % 13.
  constexpr int kActions = 13;
  constexpr std::int64_t kSpan = 4096;  // cells written: ids in [0, kSpan) * 15,625
  constexpr int kWrites = 20000;
  const StateSpace space(std::vector<Axis>(6, Axis{0.0, 1.0, 20}));
  const ValueTableConfig cfg{.q_init_lo = 0.0, .q_init_hi = 0.01, .seed = 2, .max_cells = 512};
  ValueTable t(space, kActions, cfg);
  const ValueTable fresh(space, kActions, cfg);
  const auto cell = [&](std::uint64_t r) {
    return static_cast<std::int64_t>(r % kSpan) * (space.size() / kSpan);
  };
  std::atomic<int> writers_left{2};
  std::atomic<int> bad{0};
  const auto writer = [&](std::uint64_t seed) {
    Rng rng = make_rng(seed);
    for (int i = 0; i < kWrites; ++i) {
      const std::int64_t id = cell(rng());
      t.update(id, [&](CellView c) {
        c.q[static_cast<std::size_t>(id % kActions)] = 1.0;
        ++c.visits;
      });
    }
    writers_left.fetch_sub(1);
  };
  std::thread w1(writer, 11);
  std::thread w2(writer, 12);
  std::thread reader([&] {
    Rng rng = make_rng(13);
    Rng pick = make_rng(14);
    while (writers_left.load() > 0) {
      const std::int64_t id = cell(rng());
      const Action a = t.best_action(id);
      const std::uint64_t mask = t.greedy_mask(id);
      const Action s = t.select_action(id, pick);
      const auto written = static_cast<Action>(id % kActions);
      const Action initial = fresh.best_action(id);
      if ((a != written && a != initial) ||
          (mask != (std::uint64_t{1} << written) && mask != fresh.greedy_mask(id)) ||
          (s != written && s != initial && ((fresh.greedy_mask(id) >> s) & 1U) == 0)) {
        bad.fetch_add(1);
      }
    }
  });
  w1.join();
  w2.join();
  reader.join();
  CHECK(bad.load() == 0);
  CHECK(t.allocated_cells() <= 512);
  CHECK(t.evicted_cells() > 0);
  std::int64_t held = 0;
  for (std::int64_t k = 0; k < kSpan; ++k) {
    const std::int64_t id = k * (space.size() / kSpan);
    const bool is_held = t.inspect(id, [](const ConstCellView& c) { return c.visits > 1; });
    held += is_held ? 1 : 0;
    CHECK(t.best_action(id) ==
          (is_held ? static_cast<Action>(id % kActions) : fresh.best_action(id)));
  }
  CHECK(held == t.allocated_cells());
}
