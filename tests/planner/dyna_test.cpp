// SPDX-License-Identifier: MIT
#include <chrono>
#include <cmath>
#include <cstdint>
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
  // Dyna's own replay choices, read back from the values they change: transition i starts in
  // its own cell (state i, action 0), is terminal and has reward 1, so its backups touch only
  // Q(i, 0), and after c of them (alpha, Q0 = 0) Q(i, 0) = 1 - (1 - alpha)^c exactly in real
  // arithmetic. Each count is recovered as c = log(1 - Q) / log(1 - alpha); with alpha = 1e-6
  // and c <= 1e6 the rounding error of the backups (~1e-10 in Q) moves c by under 1e-3, so the
  // rounded counts are exact and must sum to the replays done. Replays of transitions outside
  // the memory could not land in these cells.
  //
  // The expectation is independent of Dyna's code: uniform choices give counts ~ Multinomial(N,
  // 1/n). Pearson's chi-square over the n counts has n - 1 degrees of freedom; the test fails
  // above its 99.9% quantile (fixed seed, so the run is the same every time; a Dyna that skipped
  // the last transition, favoured the newest or replayed only the first fails by orders of
  // magnitude: a count of 0 alone adds N/n to the statistic).
  constexpr double kAlpha = 1e-6;
  constexpr std::int64_t kReplays = 1000000;
  // chi-square 99.9% quantiles for 1..6 degrees of freedom.
  const std::vector<double> chi2_999{10.828, 13.816, 16.266, 18.467, 20.515, 22.458};
  for (int n : {1, 2, 3, 5, 7}) {
    CAPTURE(n);
    std::vector<Experience> es;
    for (int i = 0; i < n; ++i) {
      es.push_back(Experience{st(i), 0, 1.0, st(i), true});
    }
    Dyna dyna(cells(n), 2, DynaConfig{QLearningConfig{kAlpha, 0.0, 0.9, 0.0}, 0, 1000});
    dyna.set_model(memory_of(es));
    Rng rng = make_rng(42, static_cast<std::uint64_t>(n));
    REQUIRE(dyna.plan(st(0), Budget::iterations_only(kReplays), rng).iterations == kReplays);

    std::vector<double> counts;
    double total = 0.0;
    for (int i = 0; i < n; ++i) {
      const double q = dyna.q_learning().value(st(i), 0);
      const double c = std::log1p(-q) / std::log1p(-kAlpha);
      CAPTURE(i, q, c);
      CHECK(std::abs(c - std::round(c)) < 1e-2);  // an integer count, up to rounding
      counts.push_back(std::round(c));
      total += std::round(c);
      CHECK(dyna.q_learning().value(st(i), 1) == 0.0);  // action 1 is never replayed
    }
    CHECK(total == static_cast<double>(kReplays));
    const double expected = static_cast<double>(kReplays) / n;
    double chi2 = 0.0;
    for (const double c : counts) {
      chi2 += (c - expected) * (c - expected) / expected;
    }
    CAPTURE(counts, chi2);
    if (n == 1) {
      CHECK(counts[0] == static_cast<double>(kReplays));
    } else {
      CHECK(chi2 < chi2_999[static_cast<std::size_t>(n - 2)]);
    }
  }
}

TEST_CASE("Dyna: replays follow the memory as it grows", "[planner][dyna]") {
  // After set_model() with a larger memory the new transitions are replayed too, uniformly
  // with the old ones (read back as in the test above): 1 transition, 100,000 replays; then 4
  // transitions, 400,000 replays, of which about 100,000 go to each.
  constexpr double kAlpha = 1e-6;
  const auto count = [&](const Dyna& d, int i) {
    return std::round(std::log1p(-d.q_learning().value(st(i), 0)) / std::log1p(-kAlpha));
  };
  std::vector<Experience> es{Experience{st(0), 0, 1.0, st(0), true}};
  Dyna dyna(cells(4), 2, DynaConfig{QLearningConfig{kAlpha, 0.0, 0.9, 0.0}, 0, 1000});
  dyna.set_model(memory_of(es));
  Rng rng = make_rng(7);
  dyna.plan(st(0), Budget::iterations_only(100000), rng);
  CHECK(count(dyna, 0) == 100000.0);
  for (int i = 1; i < 4; ++i) {
    es.push_back(Experience{st(i), 0, 1.0, st(i), true});
  }
  dyna.set_model(memory_of(es));
  dyna.plan(st(0), Budget::iterations_only(400000), rng);
  double chi2 = 0.0;  // over the 400,000 new replays, 3 degrees of freedom
  double total = 0.0;
  for (int i = 0; i < 4; ++i) {
    const double c = count(dyna, i) - (i == 0 ? 100000.0 : 0.0);
    total += c;
    chi2 += (c - 100000.0) * (c - 100000.0) / 100000.0;
  }
  CHECK(total == 400000.0);
  CHECK(chi2 < 16.266);  // the chi-square 99.9% quantile for 3 degrees of freedom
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
