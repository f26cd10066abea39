// SPDX-License-Identifier: MIT
// Policy iteration and prioritized sweeping queried while another thread plans and a third
// observes and swaps models (run under ThreadSanitizer in CI).
#include <atomic>
#include <cmath>
#include <cstdint>
#include <memory>
#include <thread>

#include <catch2/catch.hpp>

#include <rtmba/planner/policy_iteration.hpp>
#include <rtmba/planner/prioritized_sweeping.hpp>

#include "planner/test_models.hpp"

using namespace rtmba;
using rtmba::test::ChainModel;
using rtmba::test::st;

namespace {

// 300 plan steps on one thread, 200 observe + set_model on another, queries on this one; then
// planning to convergence reaches the deterministic chain's V* = (0.81, 0.9, 1).
template <class P>
void exercise(P& p, const char* counter) {
  p.set_model(std::make_shared<const ChainModel>(ChainModel{}));
  std::atomic<bool> done{false};
  std::thread planner([&] {
    Rng rng = make_rng(5);
    for (int i = 0; i < 300; ++i) {
      p.plan_step(st(2.5), rng);
    }
    done.store(true);
  });
  std::thread learner([&] {
    for (int i = 0; i < 200; ++i) {
      p.observe(Experience{st(0.5), 0, 0.0, st(1.5), false});
      p.set_model(std::make_shared<const ChainModel>(ChainModel{}));
      std::this_thread::yield();
    }
  });
  std::int64_t bad = 0;
  Rng rng = make_rng(8);
  while (!done.load()) {
    for (int c = 0; c < 3; ++c) {
      const Action a = p.best_action(st(c + 0.5));
      const Action b = p.select_action(st(c + 0.5), rng);
      bad += (a < 0 || a > 1 || b < 0 || b > 1 || !std::isfinite(p.value(st(c + 0.5), 0)));
    }
    bad += !(p.stats().at(counter) >= 0.0);
  }
  planner.join();
  learner.join();
  CHECK(bad == 0);
  Rng r = make_rng(1);
  REQUIRE(p.plan(st(0.5), Budget{}, r).converged);
  CHECK(p.value(st(0.5), 0) == Approx(0.81).margin(1e-3));
  CHECK(p.value(st(1.5), 0) == Approx(0.9).margin(1e-3));
  CHECK(p.value(st(2.5), 1) == Approx(0.9).margin(1e-3));
}

}  // namespace

TEST_CASE("PolicyIteration: queries and observe and set_model run while another thread sweeps",
          "[threaded][planner][pi]") {
  PolicyIterationConfig cfg;
  cfg.gamma = 0.9;
  cfg.tolerance = 1e-7;
  PolicyIteration<ChainModel> pi(ChainModel::space(), 2, cfg);
  exercise(pi, "evaluation_sweeps");
  CHECK(pi.policy_action(st(0.5)) == 0);
}

TEST_CASE("PrioritizedSweeping: queries and observe and set_model run while another thread pops",
          "[threaded][planner][sweeping]") {
  PrioritizedSweepingConfig cfg;
  cfg.gamma = 0.9;
  cfg.threshold = 1e-9;
  cfg.q_init_hi = 0.0;
  PrioritizedSweeping<ChainModel> ps(ChainModel::space(), 2, cfg);
  exercise(ps, "pops");
  CHECK(ps.stats().at("queued") == 0.0);
}
