// SPDX-License-Identifier: MIT
// Planners queried while other threads plan and swap models (run under ThreadSanitizer in CI).
#include <atomic>
#include <cmath>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/planner/uct.hpp>
#include <rtmba/planner/value_iteration.hpp>

#include "planner/test_models.hpp"
#include "planner/uct_support.hpp"

using namespace rtmba;
using rtmba::test::ChainModel;
using rtmba::test::st;

TEST_CASE("UCT: planning threads share the root tries of one state", "[threaded][planner][uct]") {
  // root_tries 50 over 2 arms: the first 100 plan steps from a state, of all threads together,
  // take arms 0, 1, 0, 1, ...: arm 1 exactly 50 times, whatever the interleaving (counted per
  // thread, 4 threads of 25 would take it 4 x 12 times).
  constexpr int kThreads = 4;
  constexpr int kStepsEach = 25;
  UCTConfig cfg = rtmba::test::uct_config();
  cfg.root_tries = 50;
  auto uct = rtmba::test::uct_for(rtmba::test::TwoArmModel{1.0, 0.5}, cfg);
  const auto plan_from = [&](double from) {
    std::vector<std::thread> threads;
    for (int t = 0; t < kThreads; ++t) {
      threads.emplace_back([&, t] {
        Rng rng = make_rng(3, static_cast<std::uint64_t>(t));
        for (int i = 0; i < kStepsEach; ++i) {
          uct.plan_step(st(from), rng);
        }
      });
    }
    for (std::thread& t : threads) {
      t.join();
    }
  };
  plan_from(0.5);
  CHECK(uct.action_visits(st(0.5), 0) == 51);  // N(s, a) starts at 1
  CHECK(uct.action_visits(st(0.5), 1) == 51);
  plan_from(0.25);  // a new root in the same cell: 50 more turns each
  CHECK(uct.action_visits(st(0.5), 1) == 101);
  CHECK(uct.stats().at("rollouts") == 2.0 * kThreads * kStepsEach);
}

TEST_CASE("UCT: root means are read wait-free while planning threads change the root",
          "[threaded][planner][uct]") {
  // Two threads plan from roots that change every few steps while the main thread queries the
  // root's greedy action: every answer is an action; once the threads stop, the root of the
  // last steps (arm 0 pays 1, arm 1 0.5, every rollout's return exactly its reward) acts on its
  // means.
  constexpr int kThreads = 2;
  constexpr int kStepsEach = 2000;
  UCTConfig cfg = rtmba::test::uct_config();
  cfg.root_min_rollouts = 3;
  auto uct = rtmba::test::uct_for(rtmba::test::TwoArmModel{1.0, 0.5}, cfg);
  std::atomic<int> done{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      Rng rng = make_rng(4, static_cast<std::uint64_t>(t));
      for (int i = 0; i < kStepsEach; ++i) {
        uct.plan_step(st(0.25 + 0.5 * ((i / 50) % 2)), rng);
      }
      done.fetch_add(1);
    });
  }
  Rng rng = make_rng(5);
  do {  // at least once, even if the threads are done before this thread gets to run
    const Action a = uct.select_action(st(0.25), rng);
    const Action b = uct.best_action(st(0.75));
    CHECK((a == 0 || a == 1));
    CHECK((b == 0 || b == 1));
  } while (done.load() < kThreads);
  for (std::thread& t : threads) {
    t.join();
  }
  // The last 50 steps of each thread were from 0.75 (steps 1950-1999): its means are 1 and 0.5.
  CHECK(uct.best_action(st(0.75)) == 0);
  CHECK(uct.stats().at("rollouts") == double{kThreads * kStepsEach});
}

TEST_CASE("UCT: two planning threads and a model swapper while the main thread queries",
          "[threaded][planner][uct]") {
  constexpr int kThreads = 2;
  constexpr int kRolloutsEach = 1500;
  UCTConfig cfg;
  cfg.gamma = 0.9;
  cfg.seed = 21;
  UCT<ChainModel> uct(ChainModel::space(), 2, ChainModel::rewards(), cfg);
  const auto m1 = std::make_shared<const ChainModel>(ChainModel{});
  const auto m2 = std::make_shared<const ChainModel>(ChainModel{});
  uct.set_model(m1);

  std::atomic<int> planners_done{0};
  std::atomic<int> swaps{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      Rng rng = make_rng(99, static_cast<std::uint64_t>(t));
      for (int i = 0; i < kRolloutsEach; ++i) {
        uct.plan_step(st(0.5 + (i % 3)), rng);
      }
      planners_done.fetch_add(1);
    });
  }
  threads.emplace_back([&] {
    while (planners_done.load() < kThreads) {
      uct.set_model(swaps.load() % 2 == 0 ? m2 : m1);
      swaps.fetch_add(1);
      std::this_thread::yield();
    }
  });

  Rng rng = make_rng(7);
  std::int64_t queries = 0;
  std::int64_t bad = 0;
  while (planners_done.load() < kThreads) {
    for (int c = 0; c < 3; ++c) {
      const Action a = uct.best_action(st(c + 0.5));
      const Action b = uct.select_action(st(c + 0.5), rng);
      const std::vector<double> q = uct.values(st(c + 0.5));
      bad += (a < 0 || a > 1 || b < 0 || b > 1 || !std::isfinite(q[0]) || !std::isfinite(q[1]));
      bad += uct.visits(st(c + 0.5)) < 1;
      ++queries;
    }
    bad += uct.stats().at("rollouts") > kThreads * kRolloutsEach;
  }
  for (std::thread& t : threads) {
    t.join();
  }
  CAPTURE(queries, swaps.load());
  CHECK(bad == 0);
  CHECK(uct.stats().at("rollouts") == kThreads * kRolloutsEach);
  CHECK(uct.stats().at("model_changes") == 1.0 + swaps.load());
  CHECK(uct.value(st(2.5), 0) == Approx(1.0).margin(0.02));
  CHECK(uct.best_action(st(2.5)) == 0);
}

TEST_CASE("ValueIteration: queries and observe and set_model run while another thread sweeps",
          "[threaded][planner][vi]") {
  ValueIterationConfig cfg;
  cfg.gamma = 0.9;
  ValueIteration<ChainModel> vi(ChainModel::space(), 2, cfg);
  const auto model = std::make_shared<const ChainModel>(ChainModel{});
  vi.set_model(model);

  std::atomic<bool> done{false};
  std::thread planner([&] {
    Rng rng = make_rng(5);
    for (int i = 0; i < 300; ++i) {
      vi.plan_step(st(2.5), rng);
    }
    done.store(true);
  });
  std::thread learner([&] {
    for (int i = 0; i < 200; ++i) {  // all 200, so cell 0 is visited however threads interleave
      vi.observe(Experience{st(0.5), 0, 0.0, st(1.5), false});
      vi.set_model(std::make_shared<const ChainModel>(ChainModel{}));
      std::this_thread::yield();
    }
  });

  std::int64_t bad = 0;
  Rng rng = make_rng(8);
  while (!done.load()) {
    for (int c = 0; c < 3; ++c) {
      const Action a = vi.best_action(st(c + 0.5));
      const Action b = vi.select_action(st(c + 0.5), rng);
      bad += (a < 0 || a > 1 || b < 0 || b > 1 || !std::isfinite(vi.value(st(c + 0.5), 0)));
    }
    bad += vi.stats().at("sweeps") > 300.0;
  }
  planner.join();
  learner.join();
  CHECK(bad == 0);
  CHECK(vi.stats().at("sweeps") == 300.0);
  Rng r = make_rng(1);
  REQUIRE(vi.plan(st(2.5), Budget::iterations_only(1000), r).converged);
  CHECK(vi.value(st(0.5), 0) == Approx(0.81).margin(1e-3));
  CHECK(vi.value(st(2.5), 1) == Approx(0.9).margin(1e-3));
}
