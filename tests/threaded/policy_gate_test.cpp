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
  std::shared_ptr<std::atomic<bool>> writing = std::make_shared<std::atomic<bool>>(false);
  std::shared_ptr<std::atomic<int>> steps_during_write = std::make_shared<std::atomic<int>>(0);

  void step() {
    steps_during_write->fetch_add(writing->load() ? 1 : 0);
    steps->fetch_add(1);
  }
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

TEST_CASE("PolicyGate: a writer gets in between busy plan steps and runs alone",
          "[threaded][policy_gate]") {
  PolicyGate<Parallel> gate{Parallel{}};
  std::stop_source stop;
  std::atomic<bool> done{false};
  std::vector<std::thread> planners;
  for (int t = 0; t < 2; ++t) {
    planners.emplace_back([&] {
      while (!done.load()) {
        gate.step(stop.get_token(), [](Parallel& p) { p.step(); });
      }
    });
  }
  while (gate.query([](const Parallel& p) { return p.steps->load(); }) < 100) {
  }
  for (int i = 0; i < 200; ++i) {  // without the gate, busy readers could starve the writer
    gate.exclusive([](Parallel& p) {
      p.writing->store(true);
      p.writing->store(false);
    });
  }
  done.store(true);
  for (std::thread& t : planners) {
    t.join();
  }
  CHECK(gate.exclusive([](Parallel& p) { return p.steps_during_write->load(); }) == 0);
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
