// SPDX-License-Identifier: MIT
#include <chrono>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/model/experience_memory.hpp>
#include <rtmba/planner/dyna.hpp>

#include "support/support.hpp"

using namespace rtmba;
using rtmba::test::st;

namespace {

StateSpace cells(int n) {
  return StateSpace({Axis{-0.5, n - 0.5, n}});
}

std::shared_ptr<const ExperienceMemory> memory_of(const std::vector<Experience>& es,
                                                  int actions = 2) {
  ExperienceMemory m(1, actions);
  m.update(es);
  return std::make_shared<const ExperienceMemory>(m);
}

}  // namespace

TEST_CASE("Dyna: default k is 1000 backups per step with Q-learning's defaults",
          "[planner][dyna]") {
  const DynaConfig cfg;
  CHECK(cfg.backups == 1000);
  CHECK(cfg.q.alpha == 0.3);
  CHECK(cfg.q.epsilon == 0.1);
  CHECK(cfg.q.gamma == 0.99);
  Dyna dyna(cells(3), 2);
  const Experience e{st(0), 1, -1.0, st(1), false};
  dyna.set_model(memory_of({e}));
  Rng rng = make_rng(1);
  const PlanReport rep = dyna.plan(st(0), Budget{}, rng);
  CHECK(rep.iterations == 1000);
  CHECK(dyna.stats().at("dyna_backups") == 1000.0);
  dyna.plan_step(st(0), rng);
  CHECK(dyna.stats().at("dyna_backups") == 1000.0 + static_cast<double>(kDefaultDynaBatch));
  CHECK(dyna.plan(st(0), Budget::iterations_only(7), rng).iterations == 7);
}

TEST_CASE("Dyna: replayed backups match a hand computation on a one-transition memory",
          "[planner][dyna]") {
  // A self-loop with reward 1; alpha 0.5, gamma 0.5. With one stored transition every sample
  // is that transition, so the values are exact.
  Dyna dyna(cells(2), 2, DynaConfig{QLearningConfig{0.5, 0.0, 0.5, 0.0}, 2, 1});
  const Experience e{st(0), 0, 1.0, st(0), false};
  dyna.observe(e);  // real backup: 0 + 0.5 (1 + 0 - 0) = 0.5
  CHECK(dyna.q_learning().value(st(0), 0) == 0.5);
  dyna.set_model(memory_of({e}));
  Rng rng = make_rng(5);
  CHECK(dyna.plan(st(0), Budget{}, rng).iterations == 2);
  // 0.5 + 0.5 (1 + 0.25 - 0.5) = 0.875; 0.875 + 0.5 (1 + 0.4375 - 0.875) = 1.15625
  CHECK(dyna.q_learning().value(st(0), 0) == 1.15625);
  CHECK(dyna.q_learning().value(st(0), 1) == 0.0);
  // A terminal transition replays with r only.
  Dyna term(cells(2), 2, DynaConfig{QLearningConfig{0.5, 0.0, 0.5, 0.0}, 3, 1});
  term.observe(Experience{st(1), 1, 4.0, st(1), false});  // Q(1,1) = 2
  term.set_model(memory_of({Experience{st(0), 1, 1.0, st(1), true}}));
  term.plan(st(0), Budget{}, rng);  // 0.5, 0.75, 0.875: Q(1,1) = 2 never enters
  CHECK(term.q_learning().value(st(0), 1) == 0.875);
}

TEST_CASE("Dyna: replays are uniform over the memory and never out of range", "[planner][dyna]") {
  for (int n = 1; n <= 3; ++n) {
    CAPTURE(n);
    std::vector<Experience> es;
    for (int i = 0; i < n; ++i) {
      es.push_back(Experience{st(i), i % 2, -1.0 - i, st((i + 1) % n), i == n - 1});
    }
    Dyna dyna(cells(3), 2, DynaConfig{QLearningConfig{0.01, 0.0, 0.9, 0.0}, 0, 1000});
    dyna.set_model(memory_of(es));
    // The twin replays the same draws by hand: same seed, same index formula.
    QLearning twin(cells(3), 2, QLearningConfig{0.01, 0.0, 0.9, 0.0});
    Rng rng = make_rng(42, static_cast<std::uint64_t>(n));
    Rng twin_rng = rng;
    constexpr std::int64_t kSamples = 1000000;
    std::vector<std::int64_t> counts(static_cast<std::size_t>(n), 0);
    bool in_range = true;
    for (std::int64_t i = 0; i < kSamples; ++i) {
      const std::uint64_t idx = uniform_index(twin_rng, static_cast<std::uint64_t>(n));
      in_range = in_range && idx < static_cast<std::uint64_t>(n);
      ++counts[idx];
      twin.backup_unchecked(es[idx]);
    }
    CHECK(in_range);
    CHECK(dyna.plan(st(0), Budget::iterations_only(kSamples), rng).iterations == kSamples);
    for (std::int64_t c : counts) {
      CHECK(std::abs(static_cast<double>(c) / kSamples - 1.0 / n) < 0.003);
    }
    for (int s = 0; s < 3; ++s) {
      for (Action a = 0; a < 2; ++a) {
        CHECK(dyna.q_learning().value(st(s), a) == twin.value(st(s), a));
      }
    }
  }
}

TEST_CASE("Dyna: plans nothing without a memory and stops on its time budget", "[planner][dyna]") {
  Dyna dyna(cells(3), 2);
  Rng rng = make_rng(1);
  CHECK(dyna.plan(st(0), Budget{}, rng).iterations == 0);
  dyna.set_model(std::make_shared<const ExperienceMemory>(1, 2));
  CHECK(dyna.plan(st(0), Budget{}, rng).iterations == 0);
  dyna.set_model(memory_of({Experience{st(0), 1, -1.0, st(1), false}}));
  Budget b;
  b.time = std::chrono::nanoseconds(0);
  b.iterations = 1000000;
  // An expired deadline stops after the first batch.
  CHECK(dyna.plan(st(0), b, rng).iterations == kDefaultDynaBatch);
}

TEST_CASE("Dyna: refuses a memory of another shape and bad parameters", "[planner][dyna]") {
  Dyna dyna(cells(3), 2);
  CHECK_THROWS_TYPE_WITH(dyna.set_model(std::make_shared<const ExperienceMemory>(1, 3)),
                         std::invalid_argument, Catch::Matchers::Contains("3 actions"));
  CHECK(dyna.memory() == nullptr);
  CHECK_THROWS_TYPE_WITH(Dyna(cells(3), 2, DynaConfig{QLearningConfig{}, -1, 64}),
                         std::invalid_argument, Catch::Matchers::Contains("is -1"));
  CHECK_THROWS_AS(Dyna(cells(3), 2, DynaConfig{QLearningConfig{}, 10, 0}), std::invalid_argument);
}
