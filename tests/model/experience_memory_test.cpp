// SPDX-License-Identifier: MIT
#include <array>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/model/experience_memory.hpp>
#include <rtmba/model/no_model.hpp>

#include "support/support.hpp"

// Checks both the exception's type and its message (Catch2 v2 has no single macro for that).
using namespace rtmba;
using rtmba::test::st;

namespace {

Experience exp_at(int i) {
  return Experience{st(i, -i), i % 3, 0.5 * i, st(i + 1, 0), false};
}

}  // namespace

TEST_CASE("ExperienceMemory: keeps every experience in order across chunk boundaries",
          "[model][experience_memory]") {
  ExperienceMemory m(2, 3);
  CHECK(m.empty());
  const int n = static_cast<int>(2 * ExperienceMemory::kChunkSize + 17);
  for (int i = 0; i < n; i += 10) {  // batches of up to 10
    std::vector<Experience> batch;
    for (int j = i; j < std::min(n, i + 10); ++j) {
      batch.push_back(exp_at(j));
    }
    CHECK(m.update(batch));
  }
  REQUIRE(m.size() == static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    CHECK(m[static_cast<std::size_t>(i)].state == exp_at(i).state);
    CHECK(m.at(static_cast<std::size_t>(i)).reward == exp_at(i).reward);
  }
  CHECK_FALSE(m.update({}));
  CHECK(m.stats().at("experiences") == n);
  CHECK_THROWS_TYPE_WITH(
      m.at(m.size()), std::out_of_range,
      Catch::Matchers::Contains("index 529") && Catch::Matchers::Contains("[0, 529)"));
}

TEST_CASE("ExperienceMemory: a copy shares storage but evolves independently",
          "[model][experience_memory]") {
  ExperienceMemory m(2, 3);
  for (int i = 0; i < 300; ++i) {
    const Experience e = exp_at(i);
    m.update(std::span<const Experience>(&e, 1));
  }
  ExperienceMemory copy = m;
  // Full chunks are shared, not copied.
  CHECK(&copy[0] == &m[0]);
  for (int i = 300; i < 600; ++i) {
    const Experience e = exp_at(i);
    copy.update(std::span<const Experience>(&e, 1));
  }
  const Experience other = exp_at(1000);
  m.update(std::span<const Experience>(&other, 1));
  CHECK(m.size() == 301);
  CHECK(copy.size() == 600);
  CHECK(m[300].state == other.state);
  CHECK(copy[300].state == exp_at(300).state);
  for (int i = 0; i < 300; ++i) {
    CHECK(m[static_cast<std::size_t>(i)].state == copy[static_cast<std::size_t>(i)].state);
  }
}

TEST_CASE("ExperienceMemory: predict is the empirical distribution of the exact (state, action)",
          "[model][experience_memory]") {
  ExperienceMemory m(2, 3);
  const State s = st(0.1, 0.2);
  const std::vector<Experience> es{
      {s, 1, -1.0, st(1, 1), false}, {s, 1, -1.0, st(1, 1), false},
      {s, 1, -3.0, st(2, 2), false}, {s, 1, 1.0, s, true},
      {s, 0, 9.0, st(5, 5), false},  {st(0.1, 0.3), 1, 9.0, s, false},
  };
  m.update(es);
  const Prediction p = m.predict(s, 1);
  CHECK(p.known);
  CHECK(p.confidence == 1.0);
  CHECK(p.termination == 0.25);
  CHECK(p.reward == Approx(-1.0));
  REQUIRE(p.outcomes.size() == 2);
  CHECK(p.outcomes[0].next == st(1, 1));
  CHECK(p.outcomes[0].probability == Approx(2.0 / 3.0));
  CHECK(p.outcomes[1].next == st(2, 2));
  CHECK(p.outcomes[1].probability == Approx(1.0 / 3.0));

  const Prediction unknown = m.predict(st(0.1, 0.2000001), 1);
  CHECK_FALSE(unknown.known);
  CHECK(unknown.outcomes.empty());

  Rng rng = make_rng(3);
  std::array<int, 3> counts{};  // next (1,1), next (2,2), terminal
  constexpr int kDraws = 40000;
  for (int i = 0; i < kDraws; ++i) {
    const Outcome o = m.sample(s, 1, rng);
    counts[o.terminal ? 2U : (o.next == st(1, 1) ? 0U : 1U)] += 1;
  }
  CHECK(std::abs(counts[0] - kDraws / 2) < 500);  // sd ~ 100
  CHECK(std::abs(counts[1] - kDraws / 4) < 450);  // sd ~ 87
  CHECK(std::abs(counts[2] - kDraws / 4) < 450);
  const Outcome none = m.sample(st(7, 7), 2, rng);
  CHECK(none.next == st(7, 7));
  CHECK_FALSE(none.terminal);
  CHECK(none.reward == 0.0);
}

TEST_CASE("ExperienceMemory: refuses a bad batch whole and names the value",
          "[model][experience_memory]") {
  ExperienceMemory m(2, 3);
  std::vector<Experience> batch{exp_at(0), exp_at(1)};
  batch[1].action = 3;
  CHECK_THROWS_TYPE_WITH(
      m.update(batch), std::out_of_range,
      Catch::Matchers::Contains("action 3") && Catch::Matchers::Contains("[0, 3)"));
  batch[1] = exp_at(1);
  batch[1].next = State(3);  // zero-filled
  CHECK_THROWS_TYPE_WITH(m.update(batch), std::invalid_argument,
                         Catch::Matchers::Contains("3 features, expected 2"));
  CHECK(m.empty());
  CHECK_THROWS_AS(ExperienceMemory(0, 3), std::invalid_argument);
  CHECK_THROWS_AS(ExperienceMemory(2, 0), std::invalid_argument);
}

TEST_CASE("NoModel: learns nothing and predicts nothing", "[model][no_model]") {
  NoModel m;
  const std::vector<Experience> batch{exp_at(0)};
  CHECK_FALSE(m.update(batch));
  CHECK_FALSE(m.predict(st(0, 0), 0).known);
  Rng rng = make_rng(1);
  const Outcome o = m.sample(st(1, 2), 0, rng);
  CHECK(o.next == st(1, 2));
  CHECK_FALSE(o.terminal);
  CHECK(m.stats().empty());
}
