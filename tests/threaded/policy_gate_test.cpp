// SPDX-License-Identifier: MIT
// Unit tests of the policy gate (agent/detail/policy_gate.hpp), alone.

#include <atomic>
#include <latch>
#include <memory>
#include <stdexcept>
#include <stop_token>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/detail/policy_gate.hpp>

#include "threaded/blocked.hpp"

namespace {

using rtmba::detail::PolicyGate;

// Stand-in planners (movable, as the gate takes its planner by value).
struct Serial {
  int steps = 0;  // plain: the gate must serialize every step
  std::shared_ptr<std::atomic<int>> inside = std::make_shared<std::atomic<int>>(0);
  std::shared_ptr<std::atomic<int>> max_inside = std::make_shared<std::atomic<int>>(0);

  void step() {
    const int now = inside->fetch_add(1) + 1;
    int prev = max_inside->load();
    while (now > prev && !max_inside->compare_exchange_weak(prev, now)) {
    }
    ++steps;
    inside->fetch_sub(1);
  }
};

struct Parallel {
  static constexpr bool kParallelPlanSteps = true;
  std::shared_ptr<std::atomic<int>> steps = std::make_shared<std::atomic<int>>(0);

  void step() { steps->fetch_add(1); }
};

struct Concurrent {
  static constexpr bool kConcurrentQueries = true;
  int value = 3;
};

}  // namespace

TEST_CASE("PolicyGate: exclusive and query return the function's value",
          "[threaded][policy_gate]") {
  PolicyGate<Serial> serial{Serial{}};
  CHECK(serial.exclusive([](Serial& p) { return ++p.steps; }) == 1);
  CHECK(serial.query([](const Serial& p) { return p.steps; }) == 1);
  PolicyGate<Concurrent> concurrent{Concurrent{}};
  CHECK(concurrent.query([](const Concurrent& p) { return p.value; }) == 3);
}

TEST_CASE("PolicyGate: plan steps of a serial planner never overlap", "[threaded][policy_gate]") {
  PolicyGate<Serial> gate{Serial{}};
  std::stop_source stop;
  std::atomic<int> refused{0};  // Catch's assertions stay on the test's thread
  std::vector<std::thread> planners;
  for (int t = 0; t < 3; ++t) {
    planners.emplace_back([&] {
      for (int i = 0; i < 2000; ++i) {
        refused.fetch_add(gate.step(stop.get_token(), [](Serial& p) { p.step(); }) ? 0 : 1);
      }
    });
  }
  for (std::thread& t : planners) {
    t.join();
  }
  CHECK(refused.load() == 0);
  gate.exclusive([](Serial& p) {
    CHECK(p.steps == 6000);
    CHECK(p.max_inside->load() == 1);
  });
}

TEST_CASE("PolicyGate: plan steps of a parallel planner run together", "[threaded][policy_gate]") {
  PolicyGate<Parallel> gate{Parallel{}};
  std::stop_source stop;
  std::latch both_inside(2);  // passes only if two steps hold the gate at once
  std::atomic<int> refused{0};
  std::vector<std::thread> planners;
  for (int t = 0; t < 2; ++t) {
    planners.emplace_back([&] {
      refused.fetch_add(gate.step(stop.get_token(),
                                  [&](Parallel& p) {
                                    both_inside.arrive_and_wait();
                                    p.step();
                                  })
                            ? 0
                            : 1);
    });
  }
  for (std::thread& t : planners) {
    t.join();
  }
  CHECK(refused.load() == 0);
  CHECK(gate.exclusive([](Parallel& p) { return p.steps->load(); }) == 2);
}

// The next three force their interleavings (threaded/blocked.hpp): a thread waits for another
// until it is past its call or asleep in it, so a gate that let a writer or a plan step through
// is caught every time, and a correct one is never waited on for long.

TEST_CASE("PolicyGate: a writer waits for the plan steps in progress and then runs alone",
          "[threaded][policy_gate]") {
  PolicyGate<Parallel> gate{Parallel{}};
  std::stop_source stop;
  std::atomic<int> inside{0};    // plan steps in progress
  std::atomic<int> overlaps{0};  // writer runs that saw a plan step in progress
  rtmba::test::Announced writer;
  std::vector<std::thread> planners;
  for (int t = 0; t < 2; ++t) {
    planners.emplace_back([&] {
      gate.step(stop.get_token(), [&](Parallel& /*p*/) {
        inside.fetch_add(1);
        // Both steps stay in until the writer has run (a gate that let it in beside them) or
        // sleeps in exclusive(), waiting for them.
        while (!writer.past.load() && !writer.blocked()) {
          std::this_thread::yield();
        }
        inside.fetch_sub(1);
      });
    });
  }
  while (inside.load() < 2) {  // both plan steps are in progress
    std::this_thread::yield();
  }
  std::thread w([&] {
    writer.announce();
    gate.exclusive([&](Parallel& /*p*/) { overlaps.fetch_add(inside.load() != 0 ? 1 : 0); });
    writer.past.store(true);
  });
  w.join();
  for (std::thread& t : planners) {
    t.join();
  }
  CHECK(overlaps.load() == 0);
  CHECK(writer.past.load());
}

TEST_CASE("PolicyGate: a plan step that comes while a writer runs waits for it",
          "[threaded][policy_gate]") {
  for (const bool parallel : {true, false}) {
    CAPTURE(parallel);
    std::atomic<bool> writing{false};  // the writer's function is running
    std::atomic<int> overlaps{0};      // plan steps that ran while it did
    rtmba::test::Announced planner;
    std::stop_source stop;
    const auto write_while_a_step_comes = [&](auto& gate) {
      std::thread t;
      gate.exclusive([&](auto& /*p*/) {
        writing.store(true);
        t = std::thread([&] {
          planner.announce();
          gate.step(stop.get_token(),
                    [&](auto& /*p*/) { overlaps.fetch_add(writing.load() ? 1 : 0); });
          planner.past.store(true);
        });
        // The step has run (a gate that let it past the writer) or sleeps at the gate.
        (void)planner.wait_past_or_blocked();
        writing.store(false);
      });
      t.join();
    };
    if (parallel) {
      PolicyGate<Parallel> gate{Parallel{}};
      write_while_a_step_comes(gate);
    } else {
      PolicyGate<Serial> gate{Serial{}};
      write_while_a_step_comes(gate);
    }
    CHECK(overlaps.load() == 0);
    CHECK(planner.past.load());
  }
}

TEST_CASE("PolicyGate: a writer gets in although plan steps overlap without a gap",
          "[threaded][policy_gate]") {
  // Two planning threads hand the gate over like a baton: a step leaves only on its thread's
  // turn and while the other thread's step is in progress, so the shared lock is never free and a
  // reader-preferring lock alone would keep the writer out for good. The gate must hold the next
  // step back while a writer waits (the step then sleeps at the gate, and the one in progress
  // leaves). Each thread stops after kCap steps begun once the writer waits, so a starved writer
  // fails the test instead of hanging it.
  constexpr int kCap = 2000;
  PolicyGate<Parallel> gate{Parallel{}};
  std::stop_source stop;
  std::atomic<int> inside{0};            // plan steps in progress
  std::atomic<int> turn{0};              // the planning thread whose step may leave next
  std::atomic<int> steps{0};             // plan steps begun
  std::atomic<int> steps_after_call{0};  // plan steps begun once the writer called exclusive()
  std::atomic<int> steps_at_write{-1};   // steps_after_call when the writer's function ran
  std::atomic<int> inside_at_write{-1};  // plan steps in progress then
  rtmba::test::Announced writer;
  rtmba::test::Announced planners_at[2];  // each planning thread, announced before each step
  std::vector<std::thread> planners;
  for (int t = 0; t < 2; ++t) {
    planners.emplace_back([&, t] {
      rtmba::test::Announced& me = planners_at[t];
      const rtmba::test::Announced& other = planners_at[1 - t];
      me.announce();
      while (!writer.past.load() && steps_after_call.load() < kCap) {
        gate.step(stop.get_token(), [&](Parallel& /*p*/) {
          inside.fetch_add(1);
          steps.fetch_add(1);
          steps_after_call.fetch_add(writer.calling.load() ? 1 : 0);
          // Leave on this thread's turn once the other thread's step is in progress too (then
          // pass the turn), or once the other thread sleeps at the gate; or once the writer is
          // done (or the cap is reached).
          while (!writer.past.load() && steps_after_call.load() < kCap &&
                 !(turn.load() == t && (inside.load() == 2 || other.blocked()))) {
            std::this_thread::yield();
          }
          turn.store(1 - t);
          inside.fetch_sub(1);
        });
      }
      me.past.store(true);
    });
  }
  while (steps.load() < 100) {  // the baton is passing
    std::this_thread::yield();
  }
  std::thread w([&] {
    writer.announce();
    gate.exclusive([&](Parallel& /*p*/) {
      steps_at_write.store(steps_after_call.load());
      inside_at_write.store(inside.load());
    });
    writer.past.store(true);
  });
  w.join();
  for (std::thread& t : planners) {
    t.join();
  }
  INFO("plan steps begun after the writer called: " << steps_at_write.load());
  CHECK(steps_at_write.load() >= 0);
  CHECK(steps_at_write.load() < kCap);
  CHECK(inside_at_write.load() == 0);
}

TEST_CASE("PolicyGate: exclusive reopens the gate when the function throws",
          "[threaded][policy_gate]") {
  PolicyGate<Serial> gate{Serial{}};
  CHECK_THROWS_AS(gate.exclusive([](Serial& /*p*/) -> int { throw std::runtime_error("x"); }),
                  std::runtime_error);
  std::stop_source stop;
  bool stepped = false;
  std::thread planner([&] { stepped = gate.step(stop.get_token(), [](Serial& p) { p.step(); }); });
  planner.join();
  CHECK(stepped);
  CHECK(gate.query([](const Serial& p) { return p.steps; }) == 1);
}
